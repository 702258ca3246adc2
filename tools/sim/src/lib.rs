//! # sge-sim
//!
//! The simulation: in-process sessions of the learner on the simulated
//! puzzle box ([`session`], with the simulated teacher of `sge-sim-teacher`
//! and the box-learner glue of `sge-step`), the post-evaluation
//! ([`evaluation`]), the paper's experiment ([`experiment`]) and the
//! comparisons beyond it ([`comparisons`]), the calibration sweep
//! ([`calibration`]), seed sweeps ([`sweep`]), their statistics ([`stats`]),
//! and the readable session transcript ([`transcript`]).
//!
//! It knows nothing of the command line, the charts or the IPC: those are
//! in `sge-lab` and the services.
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
pub mod session;
pub mod stats;
pub mod sweep;
pub mod transcript;
