//! # sge-sim
//!
//! The simulation, shared by the `sge` command and the `sge-teacher`
//! service, and independent of both: simulated teachers ([`teacher`]),
//! in-process sessions of the learner on the simulated puzzle box
//! ([`session`]), the glue between the box's observations, the speech
//! grammar and the learner ([`glue`]), the post-evaluation
//! ([`evaluation`]), the paper's experiment ([`experiment`]) and the
//! comparisons beyond it ([`comparisons`]), seed sweeps ([`sweep`]), their statistics ([`stats`]),
//! and the readable session trace ([`trace`]).
//!
//! It knows nothing of the command line, the charts or the IPC: those are
//! in `sge-tools` and the services.
//!
//! # Examples
//! ```
//! use sge_sim::session::{run_session, SessionSpec};
//! let spec = SessionSpec { minutes: 1.0, ..SessionSpec::default() };
//! let out = run_session(&spec, None, |_| {}).unwrap();
//! assert!(out.log.actions.len() >= 13); // 60 s at 3 s per action + 1.5 s pause
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod calibration;
pub mod comparisons;
pub mod evaluation;
pub mod experiment;
pub mod glue;
pub mod perception;
pub mod schedule;
pub mod session;
pub mod stats;
pub mod sweep;
pub mod teacher;
pub mod trace;
pub mod wire;
