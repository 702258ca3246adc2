//! The Sphinx backend (feature `sphinx`): 16 kHz audio → CMU PocketSphinx,
//! constrained by the JSGF that [`Grammar::to_jsgf`] generates from the R9
//! grammar → hypotheses, which go through the same [`Grammar::parse`] as
//! typed text; a second, free phone search rejects out-of-grammar speech.
//!
//! # Examples
//!
//! ```no_run
//! use sge_hal::speech::grammar::Grammar;
//! use sge_speech::sphinx::{Recognizer, SphinxModel, SphinxOptions};
//!
//! // Needs the Debian model: apt-get install pocketsphinx-en-us.
//! let model = SphinxModel::locate(None)?;
//! let grammar = Grammar::paper();
//! let mut recognizer = Recognizer::new(&grammar, &model, &SphinxOptions::default())?;
//! let samples = sge_speech::audio::read_wav("press.wav".as_ref())?;
//! let hyp = recognizer.recognize(&samples)?;
//! println!("{} (rejected: {})", hyp.text, hyp.rejected);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Rejection
//!
//! A grammar-constrained decoder forces every sound onto some sentence. So
//! each utterance is decoded twice: by the grammar search, and by a garbage
//! search, a free JSGF loop over the model's 39 phones (one-phone
//! pseudo-words `sge_aa`, `sge_b`, … added to the dictionary). Two measures
//! of the pair ([`Evidence`]) decide:
//!
//! - the **margin**: how much better the phone loop scored than the grammar,
//!   per 10 ms frame. In-grammar speech fits a sentence almost as well as
//!   free phones; other speech fits it worse.
//! - the **hidden speech**: the fraction of the frames the phone loop hears
//!   as speech that the grammar search explains as silence. Forced onto a
//!   short sentence, a longer out-of-grammar phrase leaves whole words to
//!   the grammar's optional silences.
//!
//! The hypothesis is [`Hypothesis::rejected`] (published as `DidNotParse`)
//! when the grammar search reaches no final state, or either measure passes
//! its [`Rejection`] threshold. The thresholds were tuned on espeak-ng
//! speech (`examples/reject_tune.rs`, docs/speech.md has the measured
//! trade-off); tune them again for a real microphone and teacher.
//!
//! Tried and dropped (docs/speech.md): one search with a weighted
//! `/1/ <utterance> | /w/ <garbage>` alternative (JSGF weights have no
//! visible effect in this PocketSphinx); PocketSphinx's `allphone` phone
//! recognizer as the garbage search (worse separation); the general English
//! trigram LM (five times slower, and poor on synthetic speech).
//!
//! # Process-wide state
//!
//! PocketSphinx's log file is one global of the C library: a decoder created
//! with `-logfn` closes the previous log file, which other decoders may be
//! writing to at that moment (heap corruption when several threads create
//! decoders). So decoders are created one at a time (a global lock), and
//! only the first decoder of the process that asks for silence
//! ([`SphinxOptions::decoder_log`] off) sends the log to `/dev/null`; the
//! setting then holds for every decoder of the process.

use std::collections::{BTreeMap, BTreeSet};
use std::ffi::{c_char, c_int, c_void, CStr};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use pocketsphinx::{CmdLn, PsDecoder, PsDecoderSearchExt};
use sge_hal::speech::grammar::Grammar;

/// Where Debian's `pocketsphinx-en-us` puts the model.
pub const DEBIAN_MODEL_DIR: &str = "/usr/share/pocketsphinx/model/en-us";

/// The text of a rejected hypothesis (it parses to nothing: `DidNotParse`).
pub const REJECTED_TEXT: &str = "(speech not in the grammar)";

/// Prefix of the garbage pseudo-words.
const GARBAGE_PREFIX: &str = "sge_";

/// The phones of the en-us acoustic model (CMUdict set, no stress).
const PHONES: [&str; 39] = [
    "AA", "AE", "AH", "AO", "AW", "AY", "B", "CH", "D", "DH", "EH", "ER", "EY", "F", "G", "HH",
    "IH", "IY", "JH", "K", "L", "M", "N", "NG", "OW", "OY", "P", "R", "S", "SH", "T", "TH", "UH",
    "UW", "V", "W", "Y", "Z", "ZH",
];

/// The acoustic model and pronunciation dictionary.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SphinxModel {
    /// The acoustic model directory (has `mdef`, `means`, …).
    pub hmm: PathBuf,
    /// The pronunciation dictionary.
    pub dict: PathBuf,
}

/// Why the model could not be found.
#[derive(Debug, thiserror::Error)]
pub enum SphinxModelError {
    /// A file is missing.
    #[error(
        "the CMU Sphinx model is missing: no {missing} (looked in {dir}). \
         Install it with `apt-get install pocketsphinx-en-us`, or pass --model DIR \
         (or set SGE_SPHINX_MODEL) to a directory with en-us/ (acoustic model) and \
         cmudict-en-us.dict"
    )]
    Missing {
        /// The model directory.
        dir: PathBuf,
        /// The missing file.
        missing: PathBuf,
    },
}

impl SphinxModel {
    /// The model in `dir` (default: env `SGE_SPHINX_MODEL`, else
    /// [`DEBIAN_MODEL_DIR`]): `dir/en-us/mdef` and `dir/cmudict-en-us.dict`.
    ///
    /// # Errors
    /// [`SphinxModelError::Missing`] saying what to install.
    pub fn locate(dir: Option<&Path>) -> Result<SphinxModel, SphinxModelError> {
        let dir: PathBuf = match dir {
            Some(d) => d.to_path_buf(),
            None => std::env::var_os("SGE_SPHINX_MODEL")
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from(DEBIAN_MODEL_DIR)),
        };
        let hmm = dir.join("en-us");
        let dict = dir.join("cmudict-en-us.dict");
        for f in [hmm.join("mdef"), hmm.join("means"), dict.clone()] {
            if !f.is_file() {
                return Err(SphinxModelError::Missing { dir, missing: f });
            }
        }
        Ok(SphinxModel { hmm, dict })
    }
}

/// The rejection thresholds (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rejection {
    /// Reject when the phone loop's score beats the grammar's by more than
    /// this per frame (PocketSphinx's scaled log units).
    pub margin: f64,
    /// Reject when more than this fraction of the phone loop's speech frames
    /// are silence to the grammar search (0..=1).
    pub hidden_speech: f64,
}

pub use crate::{DEFAULT_REJECT_HIDDEN, DEFAULT_REJECT_MARGIN};

impl Default for Rejection {
    fn default() -> Self {
        Rejection {
            margin: DEFAULT_REJECT_MARGIN,
            hidden_speech: DEFAULT_REJECT_HIDDEN,
        }
    }
}

/// Decoder options.
#[derive(Debug, Clone, PartialEq)]
pub struct SphinxOptions {
    /// Out-of-grammar rejection; `None` turns it off (every sound is forced
    /// onto a sentence, and only the grammar search runs).
    pub rejection: Option<Rejection>,
    /// Keep the temporary JSGF and dictionary files (for debugging).
    pub keep_files: bool,
    /// Let PocketSphinx log to stderr (it is verbose). Process-wide: the
    /// first decoder created without it silences the log of every decoder
    /// of the process (module docs).
    pub decoder_log: bool,
}

impl Default for SphinxOptions {
    /// Rejection on with the default thresholds; no files kept, no log.
    fn default() -> Self {
        SphinxOptions {
            rejection: Some(Rejection::default()),
            keep_files: false,
            decoder_log: false,
        }
    }
}

/// Why a recognizer could not be built.
#[derive(Debug, thiserror::Error)]
pub enum RecognizerInitError {
    /// The dictionary file.
    #[error("cannot read the dictionary {path}: {source}")]
    Dictionary {
        /// The dictionary.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// Words of the grammar the dictionary cannot pronounce.
    #[error(
        "the grammar has words missing from the dictionary {dict}: {words:?}. Change the \
         box's phrases, or add the words with their phones to a copy of the dictionary \
         (--model DIR)"
    )]
    MissingWords {
        /// The dictionary.
        dict: PathBuf,
        /// The missing words.
        words: Vec<String>,
    },
    /// The generated JSGF does not have the expected public rule.
    #[error("the generated JSGF has no `public <utterance> =` rule")]
    Jsgf,
    /// Writing the temporary files.
    #[error("cannot write the temporary grammar files: {0}")]
    Io(#[from] std::io::Error),
    /// PocketSphinx refused the configuration (its log has the reason: set
    /// [`SphinxOptions::decoder_log`]).
    #[error("PocketSphinx refused the configuration {0:?}")]
    Config(Vec<String>),
}

/// Why decoding failed.
#[derive(Debug, thiserror::Error)]
#[error("PocketSphinx failed while decoding ({0})")]
pub struct DecodeError(&'static str);

/// One recognized utterance.
#[derive(Debug, Clone, PartialEq)]
pub struct Hypothesis {
    /// The grammar search's words, or [`REJECTED_TEXT`] when rejected.
    pub text: String,
    /// The grammar search's words even when rejected (empty when it reached
    /// no final state): for diagnostics and tuning.
    pub words: String,
    /// Out-of-grammar speech (see the module docs): published as
    /// `DidNotParse`.
    pub rejected: bool,
    /// The grammar search's path score (scaled log, larger is better; 0
    /// when it reached no final state).
    pub score: i32,
    /// What the rejection measured (`None` without rejection, or when the
    /// grammar search reached no final state).
    pub evidence: Option<Evidence>,
    /// How far the utterance is from rejection: the smaller of
    /// 1 − margin / (2 × [`Rejection::margin`]) and
    /// 1 − hidden / (2 × [`Rejection::hidden_speech`]), clamped to 0..=1, so
    /// 0.5 at a threshold; 1 without rejection, 0 without a grammar path.
    pub confidence: f32,
    /// Audio samples in the utterance.
    pub samples: usize,
}

/// The two searches' results over one utterance, from which the rejection
/// measures are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Evidence {
    /// The grammar search's path score.
    pub grammar_score: i32,
    /// The phone loop's path score.
    pub garbage_score: i32,
    /// Frames (10 ms) in the utterance.
    pub frames: u32,
    /// Frames the phone loop labels as speech (a phone, not silence).
    pub speech_frames: u32,
    /// Of those, frames the grammar search labels as silence.
    pub hidden_frames: u32,
}

impl Evidence {
    /// How much better the phone loop scored than the grammar, per frame.
    pub fn margin(&self) -> f64 {
        (f64::from(self.garbage_score) - f64::from(self.grammar_score))
            / f64::from(self.frames.max(1))
    }

    /// The fraction of the phone loop's speech that the grammar search
    /// explains as silence (0 when the phone loop heard no speech).
    pub fn hidden_speech(&self) -> f64 {
        f64::from(self.hidden_frames) / f64::from(self.speech_frames.max(1))
    }

    /// Whether `rejection` rejects this utterance.
    pub fn rejects(&self, rejection: &Rejection) -> bool {
        self.margin() > rejection.margin || self.hidden_speech() > rejection.hidden_speech
    }

    /// The confidence (see [`Hypothesis::confidence`]).
    pub fn confidence(&self, rejection: &Rejection) -> f32 {
        let by_margin = 1.0 - self.margin() / (2.0 * rejection.margin);
        let by_hidden = 1.0 - self.hidden_speech() / (2.0 * rejection.hidden_speech);
        by_margin.min(by_hidden).clamp(0.0, 1.0) as f32
    }
}

/// One word of a search's best path: the word and its first and last frame
/// (inclusive).
#[derive(Debug, Clone, PartialEq, Eq)]
struct Segment {
    /// The word (`<sil>`, `<s>`, `</s>` for silence, `(NULL)` for a
    /// grammar's empty transition).
    word: String,
    /// First frame.
    start: i32,
    /// Last frame.
    end: i32,
}

/// Marks `frames` frames: `true` where a segment whose word passes `keep`
/// lies.
fn frame_mask(segments: &[Segment], frames: u32, keep: impl Fn(&str) -> bool) -> Vec<bool> {
    let mut mask = vec![false; frames as usize];
    for s in segments.iter().filter(|s| keep(&s.word)) {
        let start = usize::try_from(s.start.max(0)).unwrap_or(0);
        let end = usize::try_from(s.end.saturating_add(1).max(0)).unwrap_or(0);
        for m in mask.iter_mut().take(end).skip(start) {
            *m = true;
        }
    }
    mask
}

/// Whether a segment's word is speech (not silence, not an empty
/// transition).
fn is_speech_word(word: &str) -> bool {
    !matches!(word, "<sil>" | "<s>" | "</s>" | "(NULL)" | "")
}

/// The rejection measures from the two searches' scores and best paths.
fn evidence(grammar: (i32, &[Segment]), garbage: (i32, &[Segment]), frames: u32) -> Evidence {
    let heard = frame_mask(garbage.1, frames, |w| w.starts_with(GARBAGE_PREFIX));
    let explained = frame_mask(grammar.1, frames, is_speech_word);
    let speech_frames = heard.iter().filter(|&&h| h).count();
    let hidden_frames = heard
        .iter()
        .zip(&explained)
        .filter(|&(&h, &e)| h && !e)
        .count();
    Evidence {
        grammar_score: grammar.0,
        garbage_score: garbage.0,
        frames,
        speech_frames: u32::try_from(speech_frames).unwrap_or(u32::MAX),
        hidden_frames: u32::try_from(hidden_frames).unwrap_or(u32::MAX),
    }
}

/// Words of a JSGF grammar's rule bodies (no rule names, operators, weights
/// or tags).
pub fn jsgf_words(jsgf: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in jsgf.lines() {
        let line = line.trim();
        if line.starts_with("//") || line.starts_with('#') || line.starts_with("grammar") {
            continue;
        }
        let Some((_, body)) = line.split_once('=') else {
            continue;
        };
        for tok in body.split(|c: char| c.is_whitespace() || "|[]()*+;".contains(c)) {
            // Rule references `<x>`, weights `/w/`, tags `{t}`.
            if tok.is_empty() || tok.starts_with(['<', '/', '{']) {
                continue;
            }
            out.insert(tok.to_string());
        }
    }
    out
}

/// The garbage search's JSGF: a free loop over one-phone pseudo-words.
pub fn garbage_jsgf() -> String {
    let phones: Vec<String> = PHONES
        .iter()
        .map(|p| format!("{GARBAGE_PREFIX}{}", p.to_lowercase()))
        .collect();
    format!(
        "#JSGF V1.0;\n\ngrammar sge_garbage;\n\n\
         // Rejection (sge_speech::sphinx): any speech as a string of phones.\n\
         public <sge_garbage> = <sge_phone>+;\n\
         <sge_phone> = {};\n",
        phones.join(" | ")
    )
}

/// Reads the pronunciations of `words` from a CMUdict-format dictionary
/// (`word PH ON ES`, variants `word(2) …`). Returns the dictionary lines for
/// the words and the words it lacks.
///
/// # Errors
/// The file's I/O error.
pub fn dictionary_entries(
    dict: &Path,
    words: &BTreeSet<String>,
) -> std::io::Result<(Vec<String>, Vec<String>)> {
    let text = std::fs::read_to_string(dict)?;
    let mut found: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for line in text.lines() {
        let Some((head, _)) = line.split_once(char::is_whitespace) else {
            continue;
        };
        let base = head.split_once('(').map_or(head, |(b, _)| b);
        if let Some(w) = words.get(base) {
            found.entry(w.as_str()).or_default().push(line);
        }
    }
    let missing = words
        .iter()
        .filter(|w| !found.contains_key(w.as_str()))
        .cloned()
        .collect();
    let lines = found.into_values().flatten().map(str::to_string).collect();
    Ok((lines, missing))
}

/// The PocketSphinx calls the `pocketsphinx` crate does not wrap correctly
/// for the linked library. Debian ships PocketSphinx 5prealpha, whose
/// `ps_seg_iter` takes only the decoder (the crate's bindings declare the
/// 0.8 signature), and the crate's `SegIter` reads each segment after
/// advancing, i.e. after the last one was freed (a crash).
mod ffi {
    use std::ffi::{c_char, c_int, c_void};
    extern "C" {
        pub fn ps_seg_iter(ps: *mut c_void) -> *mut c_void;
        pub fn ps_seg_next(seg: *mut c_void) -> *mut c_void;
        pub fn ps_seg_word(seg: *mut c_void) -> *const c_char;
        pub fn ps_seg_frames(seg: *mut c_void, sf: *mut c_int, ef: *mut c_int);
    }
}

// `PsDecoder` is a struct of one field, the `ps_decoder_t` pointer.
const _: () = assert!(std::mem::size_of::<PsDecoder>() == std::mem::size_of::<*mut c_void>());

/// The C decoder behind `d`.
fn raw_decoder(d: &PsDecoder) -> *mut c_void {
    // SAFETY: `PsDecoder`'s only field is the decoder pointer (the size is
    // asserted above); reading it copies the pointer, ownership stays in `d`.
    unsafe { std::ptr::read((d as *const PsDecoder).cast::<*mut c_void>()) }
}

/// The current search's best path after an utterance, word by word.
fn best_path(d: &PsDecoder) -> Vec<Segment> {
    let raw = raw_decoder(d);
    let mut out = Vec::new();
    // SAFETY: `raw` is the live decoder, borrowed for the whole walk; the
    // iterator is walked to its end, where `ps_seg_next` frees it and
    // returns null; each word is copied out before advancing.
    unsafe {
        let mut seg = ffi::ps_seg_iter(raw);
        while !seg.is_null() {
            let w: *const c_char = ffi::ps_seg_word(seg);
            let word = if w.is_null() {
                String::new()
            } else {
                CStr::from_ptr(w).to_string_lossy().into_owned()
            };
            let (mut start, mut end): (c_int, c_int) = (0, 0);
            ffi::ps_seg_frames(seg, &mut start, &mut end);
            out.push(Segment { word, start, end });
            seg = ffi::ps_seg_next(seg);
        }
    }
    out
}

/// Temporary files that live as long as the decoder.
struct TempFiles {
    paths: Vec<PathBuf>,
    keep: bool,
}

impl Drop for TempFiles {
    fn drop(&mut self) {
        if !self.keep {
            for p in &self.paths {
                let _ = std::fs::remove_file(p);
            }
        }
    }
}

/// Name of the garbage search.
const GARBAGE_SEARCH: &str = "sge_garbage";

/// PocketSphinx's log file, a global of the C library (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LogState {
    /// No decoder has set `-logfn`: the log goes to stderr.
    Stderr,
    /// A decoder set `-logfn /dev/null`; no other decoder may set it again.
    Silenced,
}

/// Held while a decoder is created (module docs).
static DECODER_INIT: Mutex<LogState> = Mutex::new(LogState::Stderr);

/// One search's result over an utterance.
struct Decoded {
    words: String,
    score: i32,
    frames: u32,
    path: Vec<Segment>,
}

/// A PocketSphinx decoder constrained by the R9 grammar, with the garbage
/// search for rejection. Not `Send` (the C decoder): make one per thread.
pub struct Recognizer {
    decoder: PsDecoder,
    grammar_search: String,
    rejection: Option<Rejection>,
    _files: TempFiles,
    in_utterance: bool,
    heard_speech: bool,
    /// The open stream utterance's samples (decoded again by the garbage
    /// search when it ends).
    buffer: Vec<i16>,
}

fn path_arg(p: &Path) -> Result<String, RecognizerInitError> {
    p.to_str()
        .filter(|s| !s.contains('\0'))
        .map(str::to_string)
        .ok_or_else(|| RecognizerInitError::Config(vec![p.display().to_string()]))
}

impl Recognizer {
    /// Generates the JSGF from `grammar` ([`Grammar::to_jsgf`]), checks every
    /// word against the dictionary, writes the JSGF, the garbage JSGF and a
    /// dictionary of just their words to temporary files, and starts a
    /// decoder on them.
    ///
    /// # Errors
    /// [`RecognizerInitError`]; words missing from the dictionary are
    /// [`RecognizerInitError::MissingWords`].
    pub fn new(
        grammar: &Grammar,
        model: &SphinxModel,
        options: &SphinxOptions,
    ) -> Result<Recognizer, RecognizerInitError> {
        let jsgf = grammar.to_jsgf();
        if !jsgf.contains("public <utterance>") {
            return Err(RecognizerInitError::Jsgf);
        }
        let words = jsgf_words(&jsgf);
        let (mut dict_lines, missing) =
            dictionary_entries(&model.dict, &words).map_err(|source| {
                RecognizerInitError::Dictionary {
                    path: model.dict.clone(),
                    source,
                }
            })?;
        if !missing.is_empty() {
            return Err(RecognizerInitError::MissingWords {
                dict: model.dict.clone(),
                words: missing,
            });
        }
        for p in PHONES {
            dict_lines.push(format!("{GARBAGE_PREFIX}{} {p}", p.to_lowercase()));
        }
        static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let stem = std::env::temp_dir().join(format!("sge-speech-{}-{n}", std::process::id()));
        let jsgf_path = stem.with_extension("gram");
        let garbage_path = stem.with_extension("garbage.gram");
        let dict_path = stem.with_extension("dict");
        let filler_path = stem.with_extension("filler");
        let files = TempFiles {
            paths: vec![
                jsgf_path.clone(),
                garbage_path.clone(),
                dict_path.clone(),
                filler_path.clone(),
            ],
            keep: options.keep_files,
        };
        std::fs::write(&jsgf_path, &jsgf)?;
        std::fs::write(&garbage_path, garbage_jsgf())?;
        std::fs::write(&dict_path, dict_lines.join("\n") + "\n")?;
        std::fs::write(&filler_path, "<s> SIL\n</s> SIL\n<sil> SIL\n")?;
        if options.keep_files {
            tracing::info!(jsgf = %jsgf_path.display(), dict = %dict_path.display(), "sphinx grammar files kept");
        }
        let mut args: Vec<String> = vec![
            "sge-speech".into(),
            "-hmm".into(),
            path_arg(&model.hmm)?,
            "-dict".into(),
            path_arg(&dict_path)?,
            // Fillers: silence only. The model's [NOISE]/[SPEECH] fillers
            // swallow whole words of synthetic speech ("let's make").
            "-fdict".into(),
            path_arg(&filler_path)?,
            "-jsgf".into(),
            path_arg(&jsgf_path)?,
            "-samprate".into(),
            "16000".into(),
            // Wider beams than the defaults (1e-48, 1e-48, 7e-29): with them
            // the grammar search loses "… make it <goal>" paths
            // (docs/speech.md).
            "-beam".into(),
            "1e-80".into(),
            "-pbeam".into(),
            "1e-80".into(),
            "-wbeam".into(),
            "1e-60".into(),
            // A bonus per phone (default 1: none). Without it the grammar
            // search prefers short sentences whose optional silences swallow
            // words ("leo, let's make it blue" heard as "leo is it blue":
            // 95 % → 99 % right acts without rejection, docs/speech.md).
            "-pip".into(),
            "5".into(),
        ];
        let mut log = DECODER_INIT.lock().unwrap_or_else(PoisonError::into_inner);
        let silence_log = !options.decoder_log && *log == LogState::Stderr;
        if silence_log {
            args.extend(["-logfn".into(), "/dev/null".into()]);
            // Whether or not the decoder then starts, the log may point at
            // the new file: never close it again.
            *log = LogState::Silenced;
        } else if options.decoder_log && *log == LogState::Silenced {
            tracing::warn!("PocketSphinx's log was already silenced by an earlier decoder of this process (it is process-wide)");
        }
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let config =
            CmdLn::init(true, &refs).map_err(|_| RecognizerInitError::Config(args.clone()))?;
        // `PsDecoder::init` panics on a null decoder; the files it reads were
        // checked above, so this only fails on a corrupt model.
        let mut decoder =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| PsDecoder::init(config)))
                .map_err(|_| RecognizerInitError::Config(args.clone()))?;
        let grammar_search = decoder
            .get_search()
            .map(str::to_string)
            .ok_or_else(|| RecognizerInitError::Config(args.clone()))?;
        if options.rejection.is_some() {
            decoder
                .set_jsgf_file(GARBAGE_SEARCH, garbage_path.as_os_str())
                .map_err(|_| RecognizerInitError::Config(args.clone()))?;
            // Adding a search does not switch to it; make sure.
            decoder
                .set_search(&grammar_search)
                .map_err(|_| RecognizerInitError::Config(args))?;
        }
        drop(log);
        Ok(Recognizer {
            decoder,
            grammar_search,
            rejection: options.rejection,
            _files: files,
            in_utterance: false,
            heard_speech: false,
            buffer: Vec::new(),
        })
    }

    /// Runs the current search over a whole utterance.
    fn decode_whole(&mut self, samples: &[i16]) -> Result<Decoded, DecodeError> {
        self.decoder
            .start_utt(None)
            .map_err(|_| DecodeError("start_utt"))?;
        self.decoder
            .process_raw(samples, false, true)
            .map_err(|_| DecodeError("process_raw"))?;
        self.decoder.end_utt().map_err(|_| DecodeError("end_utt"))?;
        Ok(self.current_result())
    }

    /// The current search's result after `end_utt`.
    fn current_result(&self) -> Decoded {
        let (words, score) = match self.decoder.get_hyp() {
            Some((h, _, s)) => (h.split_whitespace().collect::<Vec<_>>().join(" "), s),
            None => (String::new(), 0),
        };
        // The path is only needed for the rejection's hidden speech.
        let path = if words.is_empty() || self.rejection.is_none() {
            Vec::new()
        } else {
            best_path(&self.decoder)
        };
        Decoded {
            words,
            score,
            frames: u32::try_from(self.decoder.get_n_frames().max(0)).unwrap_or(0),
            path,
        }
    }

    /// The garbage search over `samples`, then back to the grammar.
    fn garbage(&mut self, samples: &[i16]) -> Result<Decoded, DecodeError> {
        self.decoder
            .set_search(GARBAGE_SEARCH)
            .map_err(|_| DecodeError("set_search garbage"))?;
        let decoded = self.decode_whole(samples);
        let back = self.decoder.set_search(&self.grammar_search);
        let decoded = decoded?;
        back.map_err(|_| DecodeError("set_search grammar"))?;
        Ok(decoded)
    }

    /// Builds the hypothesis from the grammar search's result, running the
    /// garbage search over the same samples for rejection.
    fn judge(&mut self, grammar: Decoded, samples: &[i16]) -> Result<Hypothesis, DecodeError> {
        let mut h = Hypothesis {
            text: grammar.words.clone(),
            words: grammar.words,
            rejected: false,
            score: grammar.score,
            evidence: None,
            confidence: 1.0,
            samples: samples.len(),
        };
        if h.words.is_empty() {
            // No final state reached (or nothing but silence): not a sentence.
            h.rejected = true;
            h.confidence = 0.0;
        } else if let Some(rejection) = self.rejection {
            let garbage = self.garbage(samples)?;
            let e = evidence(
                (grammar.score, &grammar.path),
                (garbage.score, &garbage.path),
                grammar.frames,
            );
            h.evidence = Some(e);
            h.confidence = e.confidence(&rejection);
            h.rejected = e.rejects(&rejection);
        }
        if h.rejected {
            tracing::debug!(
                words = %h.words,
                margin = ?h.evidence.map(|e| e.margin()),
                hidden_speech = ?h.evidence.map(|e| e.hidden_speech()),
                "sphinx hypothesis rejected"
            );
            h.text = REJECTED_TEXT.to_string();
        }
        Ok(h)
    }

    /// Decodes one whole utterance (e.g. a WAV file).
    ///
    /// # Errors
    /// [`DecodeError`].
    pub fn recognize(&mut self, samples: &[i16]) -> Result<Hypothesis, DecodeError> {
        if self.in_utterance {
            self.decoder.end_utt().map_err(|_| DecodeError("end_utt"))?;
            self.in_utterance = false;
            self.buffer.clear();
        }
        let result = self.decode_whole(samples)?;
        self.judge(result, samples)
    }

    /// Feeds a chunk of a stream; PocketSphinx's voice activity detector
    /// (`get_in_speech`) cuts it into utterances, and each one that ends in
    /// this chunk is passed to `on_utterance`.
    ///
    /// # Errors
    /// [`DecodeError`].
    pub fn feed(
        &mut self,
        chunk: &[i16],
        on_utterance: &mut dyn FnMut(Hypothesis),
    ) -> Result<(), DecodeError> {
        if !self.in_utterance {
            self.decoder
                .start_utt(None)
                .map_err(|_| DecodeError("start_utt"))?;
            self.in_utterance = true;
            self.heard_speech = false;
            self.buffer.clear();
        }
        self.decoder
            .process_raw(chunk, false, false)
            .map_err(|_| DecodeError("process_raw"))?;
        self.buffer.extend_from_slice(chunk);
        if self.decoder.get_in_speech() {
            self.heard_speech = true;
        } else if self.heard_speech {
            on_utterance(self.end_stream_utterance()?);
        } else if self.buffer.len() > 30 * crate::audio::SAMPLE_RATE as usize {
            // Long silence: restart so the buffer stays bounded.
            self.decoder.end_utt().map_err(|_| DecodeError("end_utt"))?;
            self.in_utterance = false;
        }
        Ok(())
    }

    fn end_stream_utterance(&mut self) -> Result<Hypothesis, DecodeError> {
        self.decoder.end_utt().map_err(|_| DecodeError("end_utt"))?;
        self.in_utterance = false;
        let result = self.current_result();
        let samples = std::mem::take(&mut self.buffer);
        let h = self.judge(result, &samples);
        self.buffer = samples;
        self.buffer.clear();
        h
    }

    /// Ends the stream: an utterance still open is decoded and passed on.
    ///
    /// # Errors
    /// [`DecodeError`].
    pub fn finish(&mut self, on_utterance: &mut dyn FnMut(Hypothesis)) -> Result<(), DecodeError> {
        if self.in_utterance {
            if self.heard_speech {
                on_utterance(self.end_stream_utterance()?);
            } else {
                self.decoder.end_utt().map_err(|_| DecodeError("end_utt"))?;
                self.in_utterance = false;
            }
        }
        Ok(())
    }
}

/// Why [`recognize_spoken`] stopped.
#[derive(Debug, thiserror::Error)]
pub enum SpokenError {
    /// A recognizer could not be built.
    #[error(transparent)]
    Init(#[from] RecognizerInitError),
    /// espeak-ng or sox failed.
    #[error(transparent)]
    Synth(#[from] crate::synth::SynthError),
    /// Decoding failed.
    #[error(transparent)]
    Decode(#[from] DecodeError),
}

/// Speaks every `(text, voice)` job with espeak-ng ([`crate::synth::say`])
/// and recognizes it, on `threads` recognizers in parallel (one per thread,
/// at least one); the hypotheses come back in job order. For measuring
/// recognition and rejection rates (tests/sphinx_rate.rs,
/// examples/reject_tune.rs).
///
/// # Errors
/// The first [`SpokenError`] any thread met (the others then stop).
pub fn recognize_spoken(
    grammar: &Grammar,
    model: &SphinxModel,
    options: &SphinxOptions,
    jobs: &[(String, crate::synth::Voice)],
    threads: usize,
) -> Result<Vec<Hypothesis>, SpokenError> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<Option<Hypothesis>>> = Mutex::new(vec![None; jobs.len()]);
    let failed: Mutex<Option<SpokenError>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| {
                let run = || -> Result<(), SpokenError> {
                    let mut rec = Recognizer::new(grammar, model, options)?;
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some((text, voice)) = jobs.get(i) else {
                            return Ok(());
                        };
                        let samples = crate::synth::say(text, voice)?;
                        let h = rec.recognize(&samples)?;
                        out.lock().unwrap_or_else(PoisonError::into_inner)[i] = Some(h);
                    }
                };
                if let Err(e) = run() {
                    // The other threads take no further job.
                    next.store(jobs.len(), Ordering::Relaxed);
                    failed
                        .lock()
                        .unwrap_or_else(PoisonError::into_inner)
                        .get_or_insert(e);
                }
            });
        }
    });
    if let Some(e) = failed.into_inner().unwrap_or_else(PoisonError::into_inner) {
        return Err(e);
    }
    // No thread failed, so every job was decoded.
    Ok(out
        .into_inner()
        .unwrap_or_else(PoisonError::into_inner)
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .expect("every job decoded when no thread failed"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jsgf_words_are_the_grammars_words() {
        let g = Grammar::paper();
        let words = jsgf_words(&g.to_jsgf());
        for w in [
            "leo", "try", "to", "press", "button", "it's", "let's", "good", "job",
        ] {
            assert!(words.contains(w), "{w} in {words:?}");
        }
        assert!(!words.iter().any(|w| w.contains('<') || w.contains('|')));
        let garbage = jsgf_words(&garbage_jsgf());
        assert_eq!(garbage.len(), PHONES.len());
        assert!(garbage.contains("sge_aa") && garbage.contains("sge_zh"));
    }

    #[test]
    fn missing_words_are_reported() {
        let p = std::env::temp_dir().join(format!("sge-dict-test-{}.dict", std::process::id()));
        std::fs::write(&p, "leo L IY OW\ntry T R AY\ntry(2) T R AY\n").unwrap();
        let words: BTreeSet<String> = ["leo", "try", "zork"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let (lines, missing) = dictionary_entries(&p, &words).unwrap();
        assert_eq!(lines.len(), 3);
        assert_eq!(missing, vec!["zork".to_string()]);
        std::fs::remove_file(&p).unwrap();
    }

    fn seg(word: &str, start: i32, end: i32) -> Segment {
        Segment {
            word: word.into(),
            start,
            end,
        }
    }

    #[test]
    fn hidden_speech_is_phone_loop_speech_the_grammar_calls_silence() {
        // 100 frames; the phone loop hears speech in 10..=69 (60 frames);
        // the grammar explains 10..=39 as words and 40..=69 as silence.
        let garbage = [
            seg("<sil>", 0, 9),
            seg("sge_l", 10, 29),
            seg("sge_iy", 30, 69),
            seg("<sil>", 70, 99),
        ];
        let grammar = [
            seg("<s>", 0, 9),
            seg("leo", 10, 39),
            seg("(NULL)", 40, 40),
            seg("<sil>", 40, 69),
            seg("</s>", 70, 99),
        ];
        let e = evidence((-5000, &grammar), (-4000, &garbage), 100);
        assert_eq!((e.speech_frames, e.hidden_frames), (60, 30));
        assert_eq!(e.hidden_speech(), 0.5);
        assert_eq!(e.margin(), 10.0);
        let r = Rejection {
            margin: 12.0,
            hidden_speech: 0.6,
        };
        assert!(!e.rejects(&r));
        assert!(e.rejects(&Rejection { margin: 9.0, ..r }));
        assert!(e.rejects(&Rejection {
            hidden_speech: 0.4,
            ..r
        }));
        // The smaller of 1 − 10/24 and 1 − 0.5/1.2.
        let c = e.confidence(&r);
        assert!((c - (1.0 - 10.0 / 24.0) as f32).abs() < 1e-6, "{c}");
    }

    #[test]
    fn segments_outside_the_utterance_are_clamped() {
        let garbage = [seg("sge_aa", -5, 3), seg("sge_b", 8, 500)];
        let e = evidence((0, &[]), (0, &garbage), 10);
        assert_eq!((e.frames, e.speech_frames, e.hidden_frames), (10, 6, 6));
        assert_eq!(e.hidden_speech(), 1.0);
        let silent = evidence((0, &[]), (0, &[]), 0);
        assert_eq!((silent.hidden_speech(), silent.margin()), (0.0, 0.0));
    }

    #[test]
    fn a_missing_model_says_what_to_install() {
        let e = SphinxModel::locate(Some(Path::new("/nonexistent/model"))).unwrap_err();
        assert!(
            e.to_string().contains("apt-get install pocketsphinx-en-us"),
            "{e}"
        );
    }
}
