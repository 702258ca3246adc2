//! [`SphinxRecognizer`]: a PocketSphinx decoder on the R9 grammar's JSGF,
//! with the garbage search for rejection, as a [`Recognizer`] of 16 kHz
//! audio.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use pocketsphinx::{CmdLn, PsDecoder, PsDecoderSearchExt};

use super::ffi::{best_path, nbest};
use super::jsgf::{garbage_jsgf, jsgf_words, GARBAGE_PREFIX, PHONES};
use super::segments::{competitor_gap, evidence, worst_word_margin, Segment};
use super::{SphinxModel, SphinxOptions};
use crate::speech::grammar::Grammar;
use crate::speech::model::dictionary_entries;
use crate::speech::recognizer::{
    Alternative, Hypothesis, Recognizer, NO_SPEECH_TEXT, REJECTED_TEXT,
};
use crate::speech::reject::Rejection;
use crate::speech::vad::{self, Vad};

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
pub struct DecodeError(pub(super) &'static str);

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
    /// The n-best list (distinct word strings, best first; grammar search
    /// with rejection only).
    alternatives: Vec<super::ffi::Alternative>,
}

/// Hypotheses read from PocketSphinx's n-best iterator (duplicates
/// included) and distinct ones kept.
const NBEST_READ: usize = 30;
const NBEST_KEEP: usize = 10;

/// A PocketSphinx decoder constrained by the R9 grammar, with the garbage
/// search for rejection. Not `Send` (the C decoder): make one per thread.
pub struct SphinxRecognizer {
    decoder: PsDecoder,
    grammar_search: String,
    /// The grammar the JSGF came from: the n-best competitor is the best
    /// hypothesis that parses to another act.
    grammar: Grammar,
    rejection: Option<Rejection>,
    /// Whether the n-best list is read ([`SphinxOptions::nbest`]).
    nbest: bool,
    _files: TempFiles,
    /// The stream's voice-activity detector: only its segments are decoded.
    vad: Vad,
    vad_config: vad::VadConfig,
}

fn path_arg(p: &Path) -> Result<String, RecognizerInitError> {
    p.to_str()
        .filter(|s| !s.contains('\0'))
        .map(str::to_string)
        .ok_or_else(|| RecognizerInitError::Config(vec![p.display().to_string()]))
}

/// The files a decoder reads: the grammar, the garbage grammar, the
/// dictionary of their words and the filler dictionary.
struct GrammarPaths {
    jsgf: PathBuf,
    garbage: PathBuf,
    dict: PathBuf,
    filler: PathBuf,
}

/// Checks every word of `jsgf` against the model's dictionary and writes
/// the decoder's files to the temporary folder (removed with the returned
/// [`TempFiles`] unless `options.keep_files`).
fn write_grammar_files(
    jsgf: &str,
    model: &SphinxModel,
    options: &SphinxOptions,
) -> Result<(TempFiles, GrammarPaths), RecognizerInitError> {
    let words = jsgf_words(jsgf);
    let (mut dict_lines, missing) = dictionary_entries(&model.dict, &words).map_err(|source| {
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
    std::fs::write(&jsgf_path, jsgf)?;
    std::fs::write(&garbage_path, garbage_jsgf())?;
    std::fs::write(&dict_path, dict_lines.join("\n") + "\n")?;
    std::fs::write(&filler_path, "<s> SIL\n</s> SIL\n<sil> SIL\n")?;
    if options.keep_files {
        tracing::info!(jsgf = %jsgf_path.display(), dict = %dict_path.display(), "sphinx grammar files kept");
    }
    Ok((
        files,
        GrammarPaths {
            jsgf: jsgf_path,
            garbage: garbage_path,
            dict: dict_path,
            filler: filler_path,
        },
    ))
}

/// The decoder's command line for `model` and the files of `paths`.
fn decoder_args(
    model: &SphinxModel,
    paths: &GrammarPaths,
) -> Result<Vec<String>, RecognizerInitError> {
    Ok(vec![
        "sge-speech".into(),
        "-hmm".into(),
        path_arg(&model.hmm)?,
        "-dict".into(),
        path_arg(&paths.dict)?,
        // Fillers: silence only. The model's [NOISE]/[SPEECH] fillers
        // swallow whole words of synthetic speech ("let's make").
        "-fdict".into(),
        path_arg(&paths.filler)?,
        "-jsgf".into(),
        path_arg(&paths.jsgf)?,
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
        // No PocketSphinx voice-activity detection: our detector
        // (`speech::vad`) cuts the stream, and every utterance is decoded
        // whole. PocketSphinx's detector dropped silence frames from the
        // grammar search only (the phone loop's frames no longer lined up:
        // hidden speech read 0 or 1), and its streaming mode aborted on
        // speech after 1.5 s of quiet (`acmod->n_feat_frame <=
        // acmod->n_feat_alloc`, docs/speech.md).
        "-remove_silence".into(),
        "no".into(),
    ])
}

impl SphinxRecognizer {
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
    ) -> Result<SphinxRecognizer, RecognizerInitError> {
        let jsgf = grammar.to_jsgf();
        if !jsgf.contains("public <utterance>") {
            return Err(RecognizerInitError::Jsgf);
        }
        let (files, paths) = write_grammar_files(&jsgf, model, options)?;
        let mut args = decoder_args(model, &paths)?;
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
                .set_jsgf_file(GARBAGE_SEARCH, paths.garbage.as_os_str())
                .map_err(|_| RecognizerInitError::Config(args.clone()))?;
            // Adding a search does not switch to it; make sure.
            decoder
                .set_search(&grammar_search)
                .map_err(|_| RecognizerInitError::Config(args))?;
        }
        drop(log);
        Ok(SphinxRecognizer {
            decoder,
            grammar_search,
            grammar: grammar.clone(),
            rejection: options.rejection,
            nbest: options.nbest || options.rejection.is_some_and(|r| r.competitor_gap > 0.0),
            _files: files,
            vad: Vad::new(options.vad),
            vad_config: options.vad,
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
        let mut alternatives: Vec<super::ffi::Alternative> = Vec::new();
        if self.nbest
            && !path.is_empty()
            && self.decoder.get_search() == Some(self.grammar_search.as_str())
        {
            for a in nbest(&self.decoder, NBEST_READ) {
                let w = a.words.split_whitespace().collect::<Vec<_>>().join(" ");
                if alternatives.len() < NBEST_KEEP && !alternatives.iter().any(|b| b.words == w) {
                    alternatives.push(super::ffi::Alternative { words: w, ..a });
                }
            }
        }
        Decoded {
            words,
            score,
            frames: u32::try_from(self.decoder.get_n_frames().max(0)).unwrap_or(0),
            path,
            alternatives,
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
            alternatives: Vec::new(),
        };
        if h.words.is_empty() {
            // No final state reached (or nothing but silence): not a sentence.
            h.rejected = true;
            h.confidence = 0.0;
        } else if let Some(rejection) = self.rejection {
            let garbage = self.garbage(samples)?;
            let mut e = evidence(
                (grammar.score, &grammar.path),
                (garbage.score, &garbage.path),
                grammar.frames,
            );
            let act = self.grammar.parse(&h.words).ok();
            let same_act: Vec<(i32, bool)> = grammar
                .alternatives
                .iter()
                .map(|a| (a.score, self.grammar.parse(&a.words).ok() == act))
                .collect();
            e.competitor_gap = competitor_gap(grammar.score, &same_act, grammar.frames);
            h.evidence = Some(e);
            h.alternatives = grammar
                .alternatives
                .iter()
                .map(|a| Alternative {
                    words: a.words.clone(),
                    score: a.score,
                    worst_word_margin: worst_word_margin(&a.path, &garbage.path),
                })
                .collect();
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

    /// Decodes and judges the VAD's segments, in order.
    fn decode_segments(
        &mut self,
        segments: Vec<vad::Segment>,
        on_utterance: &mut dyn FnMut(Hypothesis),
    ) -> Result<(), DecodeError> {
        for seg in segments {
            let result = self.decode_whole(&seg.samples)?;
            on_utterance(self.judge(result, &seg.samples)?);
        }
        Ok(())
    }

    /// The voice-activity detector's counters for the stream so far.
    pub fn vad_counters(&self) -> vad::VadCounters {
        self.vad.counters()
    }
}

/// The hypothesis of audio in which the detector found no speech.
fn no_speech(samples: usize) -> Hypothesis {
    Hypothesis {
        text: NO_SPEECH_TEXT.to_string(),
        words: String::new(),
        rejected: true,
        score: 0,
        evidence: None,
        confidence: 0.0,
        samples,
        alternatives: Vec::new(),
    }
}

impl Recognizer for SphinxRecognizer {
    type Input = [i16];
    type Error = DecodeError;

    /// Decodes one whole utterance (e.g. a WAV file): the span from the
    /// first to the last speech segment the voice-activity detector finds
    /// ([`vad::segments`], primed on the whole recording). Without speech
    /// the hypothesis is rejected with [`NO_SPEECH_TEXT`] and nothing is
    /// decoded.
    ///
    /// # Errors
    /// [`DecodeError`].
    fn recognize(&mut self, samples: &[i16]) -> Result<Hypothesis, DecodeError> {
        let segments = vad::segments(samples, self.vad_config);
        let (Some(first), Some(last)) = (segments.first(), segments.last()) else {
            return Ok(no_speech(samples.len()));
        };
        let start = usize::try_from(first.start)
            .unwrap_or(usize::MAX)
            .min(samples.len());
        let end = usize::try_from(last.start)
            .unwrap_or(usize::MAX)
            .saturating_add(last.samples.len())
            .min(samples.len());
        let span = &samples[start..end.max(start)];
        let result = self.decode_whole(span)?;
        self.judge(result, span)
    }

    /// Feeds a chunk of a stream: the voice-activity detector
    /// ([`crate::speech::vad`]) cuts it into utterances (silence and steady
    /// noise are dropped there), and each utterance that ends in this chunk
    /// is decoded whole and passed to `on_utterance`. Any chunk size.
    ///
    /// # Errors
    /// [`DecodeError`].
    fn feed(
        &mut self,
        chunk: &[i16],
        on_utterance: &mut dyn FnMut(Hypothesis),
    ) -> Result<(), DecodeError> {
        let mut segments = Vec::new();
        self.vad.push(chunk, &mut |s| segments.push(s));
        self.decode_segments(segments, on_utterance)
    }

    /// Ends the stream: an utterance still open is decoded and passed on.
    ///
    /// # Errors
    /// [`DecodeError`].
    fn finish(&mut self, on_utterance: &mut dyn FnMut(Hypothesis)) -> Result<(), DecodeError> {
        let mut segments = Vec::new();
        self.vad.finish(&mut |s| segments.push(s));
        self.decode_segments(segments, on_utterance)
    }
}
