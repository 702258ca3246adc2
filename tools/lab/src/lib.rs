//! # sge-lab
//!
//! The researcher's commands, above the simulation (`sge-sim`) and the
//! supervisor (`sge-launch`):
//!
//! - [`session`]: `sge session`, one in-process session with its transcript;
//! - [`experiment`]: `sge experiment`, one seed or a seed sweep, the JSON
//!   [`results`] and the Markdown/SVG [`report`];
//! - [`study`]: `sge study`, the experiment with people (a recorded graph,
//!   the console, the session log) and `sge study report`;
//! - [`ticker`]: a bar on a terminal, a line per finished session off one;
//! - [`inputs`]: the box, learner-configuration and teacher-style inputs
//!   these commands share.
//!
//! # Examples
//! ```
//! use sge_sim::experiment::{run_experiment, ExperimentSpec};
//! use sge_lab::results::to_json;
//! let spec = ExperimentSpec { sessions: 1, minutes: 1.0, ..ExperimentSpec::default() };
//! let out = run_experiment(&spec, |_| {}).unwrap();
//! assert_eq!(to_json(&spec, &out, 0.0).session_results.len(), 2);
//! ```
#![forbid(unsafe_code)]

pub mod experiment;
pub mod inputs;
pub mod report;
pub mod results;
pub mod session;
pub mod study;
pub mod ticker;
