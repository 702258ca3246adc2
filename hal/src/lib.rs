//! # Examples
//!
//! ```
//! use sge_hal::puzzle_box::{BoxSpec, PuzzleBox};
//! use sge_hal::speech::grammar::{Grammar, Utterance};
//!
//! // A simulated teacher's suggestion, parsed and carried out on the
//! // simulated paper box.
//! let grammar = Grammar::paper();
//! let mut puzzle = PuzzleBox::new(BoxSpec::paper());
//! if let Utterance::ActionSuggestion { action } = grammar.parse("Leo, try to press the button")? {
//!     puzzle.apply(&action)?;
//! }
//! assert_eq!(puzzle.value("light"), Some("red"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! `sge-hal`: the devices of the SGE runtime behind small interfaces, with
//! simulated implementations (ARCHITECTURE.md, "hal/").
//!
//! - [`puzzle_box`]: the puzzle box as data (a rules table in TOML) plus its
//!   simulator and a breadth-first planner over it (SGE-SPEC R10.1–R10.3).
//! - [`speech`]: the teacher's grammar (SGE-SPEC R9) — text to scaffolding
//!   act, the enumeration of its sentences, and JSGF for the recognizer.
//! - [`vicon`]: the Vicon Tracker UDP object stream — packet parser and
//!   encoder, a stateful receiver (frame order, gaps, rate), a UDP socket.
//! - [`camera`]: the [`camera::FrameSource`] trait, synthetic frames of the
//!   puzzle box, and the LED colour detector.
//! - [`manipulator`]: the [`manipulator::Manipulator`] trait (execute / poll /
//!   stop, non-blocking) and a timed reference implementation.
//! - [`face`]: the [`face::Face`] trait for transparency cues and the
//!   simulated [`face::SimFace`] (counts, logs, holds expressions).
//!
//! This crate has no IPC (no iceoryx2) and knows nothing of the learner; the
//! services wire it to topics.

#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![cfg_attr(not(test), warn(clippy::unwrap_used, clippy::expect_used))]

pub mod camera;
pub mod face;
pub mod manipulator;
pub mod puzzle_box;
pub mod speech;
pub mod vicon;
