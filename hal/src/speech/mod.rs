//! # Examples
//!
//! ```
//! use sge_hal::speech::grammar::{Feedback, Grammar, Utterance};
//!
//! let grammar = Grammar::paper();
//! assert_eq!(
//!     grammar.parse("Leo, try to press the button!")?,
//!     Utterance::ActionSuggestion { action: "Button-Press".into() }
//! );
//! assert_eq!(grammar.parse("good job")?, Utterance::Feedback(Feedback::Positive));
//! assert!(grammar.parse("Leo, dance").is_err()); // R9.1: never silent
//! # Ok::<(), sge_hal::speech::grammar::ParseError>(())
//! ```
//!
//! Speech input (SGE-SPEC R9): the teacher's grammar and its parser. The
//! recognizers ([`Recognizer`]: the text backend [`TextRecognizer`] and,
//! with the `sphinx` feature, CMU Sphinx in `sphinx`) produce text;
//! [`grammar`] turns text into scaffolding acts and generates the JSGF
//! grammar the recognizer is constrained with; [`act`] makes the wire act.
//!
//! - [`recognizer`]: the [`Recognizer`] trait, [`Hypothesis`], the rejection
//!   [`Evidence`].
//! - [`reject`]: the rejection thresholds ([`Rejection`]) and their
//!   command-line form ([`RejectArgs`], clap derive with the `clap` feature).
//! - [`audio`]: 16 kHz mono PCM from WAV files, stdin or the microphone.
//! - [`synth`]: text spoken by espeak-ng (the mock teacher's voice).
//! - [`vad`]: the voice-activity detector and endpointer in front of the
//!   recognizer (silence and steady noise never reach the grammar search).
//! - [`adapt`]: MLLR speaker adaptation of the Sphinx model from enrolment
//!   sentences (`sge speech enroll`; runs Debian's SphinxTrain tools).
//! - [`model`]: where the Sphinx model folder is, its dictionary.
//! - [`sentence`]: the one rule for a typed sentence (console, stdin, topic).
//! - `sphinx` (feature `sphinx`): the PocketSphinx recognizer.

pub mod act;
pub mod adapt;
pub mod audio;
pub mod grammar;
pub mod model;
pub mod recognizer;
pub mod reject;
pub mod sentence;
#[cfg(feature = "sphinx")]
pub mod sphinx;
pub mod synth;
pub mod vad;

pub use act::{act_from, fixed_text, utterance_from_text};
pub use recognizer::{
    Alternative, Evidence, Hypothesis, Recognizer, TextRecognizer, NO_SPEECH_TEXT, REJECTED_TEXT,
};
pub use reject::{
    RejectArgs, Rejection, DEFAULT_REJECT_COMPETITOR_GAP, DEFAULT_REJECT_HIDDEN,
    DEFAULT_REJECT_MARGIN, DEFAULT_REJECT_WORD_MARGIN, DEFAULT_REJECT_WORD_POSTERIOR,
};
