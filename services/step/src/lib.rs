//! # sge-step
//!
//! The core's step, pure: what `sge-core` does with each wake, and what
//! `sge replay --learner` repeats from a recording. It owns no port, no
//! thread and no clock: samples come in through a [`schedule::Feed`],
//! commands go out through a [`schedule::CommandSink`], and the step's
//! time is an argument.
//!
//! - [`glue`]: the puzzle box ↔ learner binding (actions, readings,
//!   scaffolds from parsed utterances, goal relatedness, the box state a
//!   belief snapshot shows);
//! - [`perception`]: mocap bodies, camera detections and sound levels into
//!   percept readings, by the rules of a perception file
//!   (`perception/puzzle_box.toml` for the paper's box);
//! - [`schedule`]: one step of the core (sensors, utterances, motor
//!   statuses, the learner's decision, the task-set digest);
//! - [`wire`]: learner types ↔ wire types, every wire field validated.
//!
//! # Examples
//! ```
//! use sge_step::perception::Perception;
//! use sge_step::schedule::{Schedule, ScheduleOptions};
//! let opts = ScheduleOptions::paper_box(Perception::puzzle_box().unwrap());
//! let s = Schedule::new(opts, 1_000).unwrap();
//! assert_eq!(s.trace().start_ns, 1_000);
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod glue;
pub mod perception;
pub mod schedule;
pub mod wire;
