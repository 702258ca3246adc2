//! # sge-tools
//!
//! The `sge` command's library: what an experiment writes ([`summary`], the
//! Markdown and SVG [`report`]), the multi-process runtime ([`run`]), mock
//! sensors ([`mock`]) and the device diagnostics. The simulation itself
//! (sessions, teachers, the experiment, statistics) is the `sge-sim` crate.
//!
//! # Examples
//! ```
//! use sge_sim::experiment::{run_experiment, ExperimentSpec};
//! use sge_tools::summary::to_json;
//! let spec = ExperimentSpec { sessions: 1, minutes: 1.0, ..ExperimentSpec::default() };
//! let out = run_experiment(&spec, |_| {}).unwrap();
//! assert_eq!(to_json(&spec, &out, 0.0).session_results.len(), 2);
//! ```

// Only the supervisor signals process groups (kill(2), prctl); every use is
// marked `#[allow(unsafe_code)]`.
#![deny(unsafe_code)]

pub mod bench;
pub mod bridge;
pub mod chaos;
pub mod console;
pub mod deploy;
pub mod diag_camera;
pub mod diag_speech;
pub mod diag_vicon;
pub mod experiment_cmd;
pub mod introspect;
pub mod mock;
pub mod report;
pub mod run;
pub mod study;
pub mod summary;
