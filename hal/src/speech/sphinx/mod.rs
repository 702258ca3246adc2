//! The Sphinx backend (feature `sphinx`): 16 kHz audio → CMU PocketSphinx,
//! constrained by the JSGF that [`Grammar::to_jsgf`](crate::speech::grammar::Grammar::to_jsgf) generates from the R9
//! grammar → hypotheses, which go through the same [`Grammar::parse`](crate::speech::grammar::Grammar::parse) as
//! typed text; a second, free phone search rejects out-of-grammar speech.
//!
//! # Examples
//!
//! ```no_run
//! use sge_hal::speech::grammar::Grammar;
//! use sge_hal::speech::sphinx::{SphinxModel, SphinxOptions, SphinxRecognizer};
//! use sge_hal::speech::Recognizer;
//!
//! // Needs the Debian model: apt-get install pocketsphinx-en-us.
//! let model = SphinxModel::locate(None)?;
//! let grammar = Grammar::paper();
//! let mut recognizer = SphinxRecognizer::new(&grammar, &model, &SphinxOptions::default())?;
//! let samples = sge_hal::speech::audio::read_wav("press.wav".as_ref())?;
//! let hyp = recognizer.recognize(&samples)?;
//! println!("{} (rejected: {})", hyp.text, hyp.rejected);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Rejection
//!
//! Only speech reaches the decoder: the voice-activity detector
//! ([`crate::speech::vad`]) drops silence and steady noise, and cuts a
//! stream into utterances, each decoded whole (`-remove_silence no`: no
//! PocketSphinx detector, no streaming search).
//!
//! A grammar-constrained decoder forces every sound onto some sentence. So
//! each utterance is decoded twice: by the grammar search, and by a garbage
//! search, a free JSGF loop over the model's 39 phones (one-phone
//! pseudo-words `sge_aa`, `sge_b`, … added to the dictionary). Three measures
//! of the pair ([`Evidence`](super::Evidence)) decide:
//!
//! - the **margin**: how much better the phone loop scored than the grammar,
//!   per 10 ms frame. In-grammar speech fits a sentence almost as well as
//!   free phones; other speech fits it worse.
//! - the **hidden speech**: the fraction of the frames the phone loop hears
//!   as speech that the grammar search explains as silence. Forced onto a
//!   short sentence, a longer out-of-grammar phrase leaves whole words to
//!   the grammar's optional silences.
//! - the **worst word margin**: the margin over the frames of each word of
//!   the grammar's path (acoustic scores from `ps_seg_prob`), the largest
//!   one. A phrase one word away from a sentence ("press the lever") is
//!   close to it over the whole utterance but far on that word.
//!
//! Two word confidences are measured too, with thresholds off by default
//! (on the tuning voices neither beat the three above, docs/speech.md):
//! the smallest lattice word posterior of the best path (`ps_seg_prob`;
//! it reads 1 for every word of this JSGF search), and the n-best
//! competitor gap, how close the best n-best hypothesis meaning another
//! act comes to the best path (the grammar's confusable pairs: "it's
//! closed" / "it's blue").
//!
//! The hypothesis is [`Hypothesis::rejected`](super::Hypothesis::rejected) (published as `DidNotParse`)
//! when the grammar search reaches no final state, or any measure passes
//! its [`Rejection`](super::Rejection) threshold. The thresholds were tuned on espeak-ng
//! speech (`sge speech eval --sweep`, docs/speech.md has the measured
//! trade-off on tuning and held-out voices); tune them again for a real
//! microphone and teacher.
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

//!
//! # Layout
//!
//! `jsgf` (the grammar's words, the garbage loop, the dictionary subset),
//! `segments` (best paths → [`Evidence`](super::Evidence)), `ffi` (the
//! PocketSphinx calls the `pocketsphinx` crate gets wrong: the only unsafe
//! code of this crate), `decoder` ([`SphinxRecognizer`]), `spoken`
//! ([`recognize_spoken`]: espeak-ng → recognizer, for rate measurements),
//! [`eval`] (`sge speech eval`: voices × speeds × noise, one long-lived
//! recognizer, the tables).

use std::path::{Path, PathBuf};

mod decoder;
pub mod eval;
mod ffi;
mod jsgf;
mod segments;
mod spoken;
#[cfg(test)]
mod tests;

pub use super::model::dictionary_entries;
pub use decoder::{DecodeError, RecognizerInitError, SphinxRecognizer};
pub use jsgf::{garbage_jsgf, jsgf_words};
pub use spoken::{recognize_spoken, SpokenError};

use super::reject::Rejection;

pub use super::model::DEBIAN_MODEL_DIR;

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
        let dir = super::model::model_dir(dir);
        let hmm = dir.join("en-us");
        let dict = dir.join("cmudict-en-us.dict");
        for f in [hmm.join("mdef"), hmm.join("means"), dict.clone()] {
            if !f.is_file() {
                return Err(SphinxModelError::Missing { dir, missing: f });
            }
        }
        Ok(SphinxModel { hmm, dict })
    }

    /// The model folder (the acoustic model's parent).
    pub fn dir(&self) -> &Path {
        self.hmm.parent().unwrap_or(Path::new("."))
    }

    /// The model's own rejection thresholds: an adapted model's (its
    /// manifest, [`crate::speech::adapt::Manifest::rejection`]), else the
    /// defaults. A recognizer's `--reject-*` options override them
    /// ([`crate::speech::RejectArgs::rejection_over`]).
    ///
    /// # Errors
    /// A malformed manifest, naming it.
    pub fn rejection(&self) -> Result<Rejection, String> {
        crate::speech::adapt::Manifest::rejection_of(self.dir())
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
    /// The voice-activity detector in front of the decoder.
    pub vad: crate::speech::vad::VadConfig,
    /// Let PocketSphinx log to stderr (it is verbose). Process-wide: the
    /// first decoder created without it silences the log of every decoder
    /// of the process (module docs).
    pub decoder_log: bool,
    /// Read PocketSphinx's n-best list after each grammar search
    /// ([`Hypothesis::alternatives`](crate::speech::recognizer::Hypothesis::alternatives),
    /// [`Evidence::competitor_gap`](crate::speech::recognizer::Evidence::competitor_gap)).
    /// Off by default: it did not improve rejection (docs/speech.md) and it
    /// triples the decoding time. On whenever the rejection's
    /// `competitor_gap` is set, and in `sge speech eval`.
    pub nbest: bool,
}

impl Default for SphinxOptions {
    /// Rejection on with the default thresholds; no files kept, no log.
    fn default() -> Self {
        SphinxOptions {
            rejection: Some(Rejection::default()),
            keep_files: false,
            vad: crate::speech::vad::VadConfig::default(),
            decoder_log: false,
            nbest: false,
        }
    }
}
