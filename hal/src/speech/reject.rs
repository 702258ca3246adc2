//! The rejection of out-of-grammar speech: the thresholds ([`Rejection`],
//! a plain struct) and their command-line form ([`RejectArgs`], shared by
//! `sge-speech` and `sge speech recognize|say`; its clap derive is behind
//! this crate's `clap` feature).
//!
//! # Examples
//!
//! ```
//! use sge_hal::speech::{RejectArgs, Rejection, DEFAULT_REJECT_MARGIN};
//!
//! let args = RejectArgs::default();
//! assert_eq!(args.rejection(), Some(Rejection::default()));
//! assert_eq!(Rejection::default().margin, DEFAULT_REJECT_MARGIN);
//! let off = RejectArgs { no_reject: true, ..RejectArgs::default() };
//! assert_eq!(off.rejection(), None); // every sound forced onto a sentence
//! ```

/// The default rejection margin (`--reject-margin`; tuned on espeak-ng
/// speech, docs/speech.md).
pub const DEFAULT_REJECT_MARGIN: f64 = 9.0;

/// The default hidden-speech threshold (`--reject-hidden`; tuned on
/// espeak-ng speech, docs/speech.md).
pub const DEFAULT_REJECT_HIDDEN: f64 = 0.3;

/// The default per-word margin threshold (`--reject-word-margin`; tuned on
/// espeak-ng speech with `sge speech eval`, docs/speech.md).
pub const DEFAULT_REJECT_WORD_MARGIN: f64 = 35.0;

/// The default smallest word posterior (`--reject-word-posterior`; 0: off;
/// measured with `sge speech eval`, docs/speech.md).
pub const DEFAULT_REJECT_WORD_POSTERIOR: f64 = 0.0;

/// The default n-best competitor gap (`--reject-competitor-gap`; 0: off;
/// measured with `sge speech eval`, docs/speech.md).
pub const DEFAULT_REJECT_COMPETITOR_GAP: f64 = 0.0;

/// The rejection thresholds (see [`Evidence`](super::Evidence) and the
/// `sphinx` module's docs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Rejection {
    /// Reject when the phone loop's score beats the grammar's by more than
    /// this per frame (PocketSphinx's scaled log units).
    pub margin: f64,
    /// Reject when more than this fraction of the phone loop's speech frames
    /// are silence to the grammar search (0..=1).
    pub hidden_speech: f64,
    /// Reject when, over the frames of one word of the grammar's path, the
    /// phone loop's acoustic score beats the word's by more than this per
    /// frame ([`Evidence::worst_word_margin`](super::Evidence::worst_word_margin)).
    pub word_margin: f64,
    /// Reject when a word of the grammar's path has a lattice posterior
    /// below this ([`Evidence::min_word_posterior`](super::Evidence::min_word_posterior); 0: off).
    pub word_posterior: f64,
    /// Reject when an n-best hypothesis that means another act scores
    /// within this of the best, per frame
    /// ([`Evidence::competitor_gap`](super::Evidence::competitor_gap); 0: off).
    pub competitor_gap: f64,
}

impl Default for Rejection {
    fn default() -> Self {
        Rejection {
            margin: DEFAULT_REJECT_MARGIN,
            hidden_speech: DEFAULT_REJECT_HIDDEN,
            word_margin: DEFAULT_REJECT_WORD_MARGIN,
            word_posterior: DEFAULT_REJECT_WORD_POSTERIOR,
            competitor_gap: DEFAULT_REJECT_COMPETITOR_GAP,
        }
    }
}

/// Parses a fraction in 0..=1 (`--reject-hidden`).
///
/// # Errors
/// A message when `s` is not a number in 0..=1.
pub fn parse_fraction(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|e| format!("{s:?}: {e}"))?;
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is not a fraction in 0..=1"))
    }
}

/// The Sphinx rejection options (`sge-speech`, `sge speech recognize|say|eval`).
/// Each threshold not given is the model's: the ones an adapted model's
/// manifest holds ([`crate::speech::adapt::Manifest::rejection`]: what
/// `sge speech enroll --reject-…` stored with it), else the defaults
/// ([`Rejection::default`]).
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct RejectArgs {
    /// Sphinx rejection threshold: per-frame score advantage of the free
    /// phone search over the grammar above which speech is "did not parse".
    /// Lower rejects more out-of-grammar speech and more real sentences
    /// (default 9, or the model's own; `sge speech eval --sweep` measures
    /// the trade-off).
    #[cfg_attr(feature = "clap", arg(long))]
    pub reject_margin: Option<f64>,
    /// Sphinx rejection threshold: the fraction of the phone search's speech
    /// that the grammar search explains as silence above which speech is
    /// "did not parse" (0..=1; default 0.3, or the model's own).
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse_fraction))]
    pub reject_hidden: Option<f64>,
    /// Sphinx rejection threshold: the per-frame acoustic advantage of the
    /// free phone search over the grammar on its worst word above which
    /// speech is "did not parse" (catches one wrong word: "press the lever"
    /// forced onto "press the button"; default 35, or the model's own).
    #[cfg_attr(feature = "clap", arg(long))]
    pub reject_word_margin: Option<f64>,
    /// Sphinx rejection threshold: the smallest lattice posterior a word of
    /// the heard sentence may have (0..=1; default 0: off).
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse_fraction))]
    pub reject_word_posterior: Option<f64>,
    /// Sphinx rejection threshold: reject when an n-best hypothesis meaning
    /// another act ("it's blue" for "it's closed") scores within this of
    /// the best, per frame (default 0: off).
    #[cfg_attr(feature = "clap", arg(long))]
    pub reject_competitor_gap: Option<f64>,
    /// Sphinx: no rejection (every sound is forced onto a sentence).
    #[cfg_attr(feature = "clap", arg(long))]
    pub no_reject: bool,
}

impl RejectArgs {
    /// The recognizer's rejection over the default thresholds (`None`
    /// with `--no-reject`).
    pub fn rejection(&self) -> Option<Rejection> {
        self.rejection_over(Rejection::default())
    }

    /// The recognizer's rejection: the thresholds given, the others from
    /// `model` (the model's own, [`crate::speech::adapt::Manifest::rejection`]);
    /// `None` with `--no-reject`.
    pub fn rejection_over(&self, model: Rejection) -> Option<Rejection> {
        (!self.no_reject).then_some(Rejection {
            margin: self.reject_margin.unwrap_or(model.margin),
            hidden_speech: self.reject_hidden.unwrap_or(model.hidden_speech),
            word_margin: self.reject_word_margin.unwrap_or(model.word_margin),
            word_posterior: self.reject_word_posterior.unwrap_or(model.word_posterior),
            competitor_gap: self.reject_competitor_gap.unwrap_or(model.competitor_gap),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thresholds_not_given_are_the_models() {
        let given = RejectArgs {
            reject_margin: Some(7.0),
            ..RejectArgs::default()
        };
        let own = Rejection {
            margin: 5.0,
            hidden_speech: 0.2,
            word_margin: 20.0,
            word_posterior: 0.1,
            competitor_gap: 0.0,
        };
        let r = given.rejection_over(own).unwrap();
        assert_eq!(r.margin, 7.0);
        assert_eq!(
            (r.hidden_speech, r.word_margin, r.word_posterior),
            (0.2, 20.0, 0.1)
        );
        assert_eq!(
            given.rejection().unwrap().word_margin,
            DEFAULT_REJECT_WORD_MARGIN
        );
        let off = RejectArgs {
            no_reject: true,
            ..given
        };
        assert_eq!(off.rejection_over(own), None);
    }

    #[test]
    fn fractions_outside_0_1_are_refused() {
        assert_eq!(parse_fraction("0.3"), Ok(0.3));
        assert_eq!(parse_fraction("1"), Ok(1.0));
        assert!(parse_fraction("1.5").unwrap_err().contains("0..=1"));
        assert!(parse_fraction("-0.1").is_err());
        assert!(parse_fraction("NaN").is_err());
        assert!(parse_fraction("x").is_err());
    }
}
