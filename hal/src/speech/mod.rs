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
//! recognizer drivers (CMU Sphinx, the console) produce text; [`grammar`]
//! turns text into scaffolding acts and generates the JSGF grammar the
//! recognizer is constrained with.

pub mod grammar;
