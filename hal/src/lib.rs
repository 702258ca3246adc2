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
//!   act, the enumeration of its sentences, and JSGF for the recognizer;
//!   the [`speech::Recognizer`] trait (text, and CMU Sphinx with the
//!   `sphinx` feature), audio I/O and espeak-ng synthesis.
//! - [`vicon`]: the Vicon Tracker UDP object stream — packet parser and
//!   encoder, a stateful receiver (frame order, gaps, rate), a UDP socket,
//!   and the [`vicon::MotionCapture`] trait over them.
//! - [`camera`]: the [`camera::FrameSource`] trait, synthetic frames of the
//!   puzzle box, the LED colour detector, YUYV/MJPEG conversion, and the
//!   V4L2 camera with the `v4l` feature.
//! - [`manipulator`]: the [`manipulator::Manipulator`] trait (execute / poll /
//!   stop, non-blocking) and a timed reference implementation.
//! - [`link`]: a robot controller (arm and face) over a documented
//!   line-based TCP protocol with acknowledgements and deadlines.
//! - [`face`]: the [`face::Face`] trait for transparency cues and the
//!   simulated [`face::SimFace`] (counts, logs, holds expressions).
//!
//! This crate has no IPC (no iceoryx2) and knows nothing of the learner; the
//! services wire it to topics.
//!
//! Cargo features (all off by default): `sphinx` (CMU PocketSphinx; apt-get
//! install libpocketsphinx-dev pocketsphinx-en-us), `v4l` (V4L2 capture;
//! needs libclang-dev to build), `clap` (clap derives on the options a
//! service and the `sge` command share).

// No unsafe code, except the PocketSphinx calls of `speech::sphinx` (its
// `ffi` module, feature `sphinx`).
#![cfg_attr(not(feature = "sphinx"), forbid(unsafe_code))]
#![cfg_attr(feature = "sphinx", deny(unsafe_code))]
#![deny(missing_docs)]
#![cfg_attr(not(test), warn(clippy::unwrap_used, clippy::expect_used))]

pub mod camera;
pub mod face;
pub mod link;
pub mod manipulator;
pub mod puzzle_box;
pub mod speech;
pub mod vicon;
