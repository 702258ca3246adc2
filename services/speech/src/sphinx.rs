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
//! Rejection: a grammar-constrained decoder forces every sound onto some
//! sentence. So each utterance is decoded twice: by the grammar search, and
//! by a garbage search: PocketSphinx's phone recognizer (`allphone` with the
//! model's phone language model `en-us-phone.lm.bin`), or, without that
//! file, a free JSGF loop over the model's 39 phones (one-phone pseudo-words
//! `sge_aa`, `sge_b`, … added to the dictionary). In-grammar speech scores
//! better under the grammar; other speech tends to score better under the
//! free phones (the separation is only partial: docs/speech.md has the
//! measured trade-off). When the garbage score beats the grammar's by more
//! than [`SphinxOptions::reject_margin`] per frame (10 ms), or the grammar
//! search reaches no final state, the hypothesis is
//! [`Hypothesis::rejected`] (published as `DidNotParse`). (A single search
//! with a weighted `/1/ <utterance> | /w/ <garbage>` alternative did not
//! work with this PocketSphinx: the weight had no visible effect, and the
//! phone loop won for every `w` tried.)

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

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
    /// The phone language model (`en-us-phone.lm.bin`), the garbage model
    /// of the rejection when present.
    pub phone_lm: Option<PathBuf>,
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
        let phone_lm = Some(dir.join("en-us-phone.lm.bin")).filter(|p| p.is_file());
        Ok(SphinxModel {
            hmm,
            dict,
            phone_lm,
        })
    }
}

/// Decoder options.
#[derive(Debug, Clone, PartialEq)]
pub struct SphinxOptions {
    /// Reject when the garbage (free phone loop) search's score beats the
    /// grammar's by more than this per frame (PocketSphinx's scaled log
    /// units); `None` turns rejection off (every sound is forced onto a
    /// sentence, and only one search runs).
    pub reject_margin: Option<f64>,
    /// Keep the temporary JSGF and dictionary files (for debugging).
    pub keep_files: bool,
    /// Let PocketSphinx log to stderr (it is verbose; off: `-logfn /dev/null`).
    pub decoder_log: bool,
}

impl Default for SphinxOptions {
    fn default() -> Self {
        SphinxOptions {
            reject_margin: Some(DEFAULT_REJECT_MARGIN),
            keep_files: false,
            decoder_log: false,
        }
    }
}

/// The default [`SphinxOptions::reject_margin`] (tuned on espeak-ng speech,
/// docs/speech.md).
pub const DEFAULT_REJECT_MARGIN: f64 = 12.0;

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
    /// Out-of-grammar speech (see the module docs): published as
    /// `DidNotParse`.
    pub rejected: bool,
    /// The grammar search's path score (scaled log, larger is better; 0
    /// when it reached no final state).
    pub score: i32,
    /// How much better the garbage loop scored, per frame (`None` without
    /// rejection or without a grammar hypothesis).
    pub garbage_margin: Option<f64>,
    /// 1 − margin / (2 × [`SphinxOptions::reject_margin`]), clamped to 0..=1:
    /// 0.5 at the rejection threshold; 1 without rejection.
    pub confidence: f32,
    /// Audio samples in the utterance.
    pub samples: usize,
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

/// A PocketSphinx decoder constrained by the R9 grammar, with the garbage
/// search for rejection. Not `Send` (the C decoder): make one per thread.
pub struct Recognizer {
    decoder: PsDecoder,
    grammar_search: String,
    reject_margin: Option<f64>,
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
            // the grammar search loses "… make it <goal>" paths (93 % → 95 %
            // right acts on the espeak-ng test set, docs/speech.md).
            "-beam".into(),
            "1e-80".into(),
            "-pbeam".into(),
            "1e-80".into(),
            "-wbeam".into(),
            "1e-60".into(),
            // The garbage (allphone) search: context-independent phones, fast.
            "-allphone_ci".into(),
            "yes".into(),
        ];
        if !options.decoder_log {
            args.extend(["-logfn".into(), "/dev/null".into()]);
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
        if options.reject_margin.is_some() {
            let added = match &model.phone_lm {
                Some(lm) => decoder.set_allphone_file(GARBAGE_SEARCH, lm.as_os_str()),
                None => decoder.set_jsgf_file(GARBAGE_SEARCH, garbage_path.as_os_str()),
            };
            added.map_err(|_| RecognizerInitError::Config(args.clone()))?;
            // Adding a search does not switch to it; make sure.
            decoder
                .set_search(&grammar_search)
                .map_err(|_| RecognizerInitError::Config(args))?;
        }
        Ok(Recognizer {
            decoder,
            grammar_search,
            reject_margin: options.reject_margin,
            _files: files,
            in_utterance: false,
            heard_speech: false,
            buffer: Vec::new(),
        })
    }

    /// Runs the current search over a whole utterance: (hypothesis, score,
    /// frames).
    fn decode_whole(&mut self, samples: &[i16]) -> Result<(String, i32, i32), DecodeError> {
        self.decoder
            .start_utt(None)
            .map_err(|_| DecodeError("start_utt"))?;
        self.decoder
            .process_raw(samples, false, true)
            .map_err(|_| DecodeError("process_raw"))?;
        self.decoder.end_utt().map_err(|_| DecodeError("end_utt"))?;
        Ok(self.current_hyp())
    }

    fn current_hyp(&self) -> (String, i32, i32) {
        let (text, score) = match self.decoder.get_hyp() {
            Some((h, _, s)) => (h.split_whitespace().collect::<Vec<_>>().join(" "), s),
            None => (String::new(), 0),
        };
        (text, score, self.decoder.get_n_frames())
    }

    /// The garbage search's score over `samples`, then back to the grammar.
    fn garbage_score(&mut self, samples: &[i16]) -> Result<i32, DecodeError> {
        self.decoder
            .set_search(GARBAGE_SEARCH)
            .map_err(|_| DecodeError("set_search garbage"))?;
        let decoded = self.decode_whole(samples);
        let back = self.decoder.set_search(&self.grammar_search);
        let (_, score, _) = decoded?;

        back.map_err(|_| DecodeError("set_search grammar"))?;
        Ok(score)
    }

    /// Builds the hypothesis from the grammar search's result, running the
    /// garbage search over the same samples for rejection.
    fn judge(
        &mut self,
        (text, score, frames): (String, i32, i32),
        samples: &[i16],
    ) -> Result<Hypothesis, DecodeError> {
        let mut h = Hypothesis {
            text,
            rejected: false,
            score,
            garbage_margin: None,
            confidence: 1.0,
            samples: samples.len(),
        };
        if h.text.is_empty() {
            // No final state reached (or nothing but silence): not a sentence.
            h.rejected = true;
            h.confidence = 0.0;
        } else if let Some(threshold) = self.reject_margin {
            let garbage = self.garbage_score(samples)?;
            let margin = f64::from(garbage.saturating_sub(score)) / f64::from(frames.max(1));
            h.garbage_margin = Some(margin);
            h.confidence = (1.0 - margin / (2.0 * threshold)).clamp(0.0, 1.0) as f32;
            h.rejected = margin > threshold;
        }
        if h.rejected {
            tracing::debug!(words = %h.text, margin = ?h.garbage_margin, "sphinx hypothesis rejected");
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
        let result = self.current_hyp();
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

    #[test]
    fn a_missing_model_says_what_to_install() {
        let e = SphinxModel::locate(Some(Path::new("/nonexistent/model"))).unwrap_err();
        assert!(
            e.to_string().contains("apt-get install pocketsphinx-en-us"),
            "{e}"
        );
    }
}
