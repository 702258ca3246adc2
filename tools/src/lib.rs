//! # sge-tools
//!
//! The `sge` command's library: in-process sessions of the learner on the
//! simulated puzzle box ([`session`]), the glue between the box's
//! observations, the speech grammar and the learner ([`glue`]), and the
//! readable session trace ([`trace`]).
//!
//! # Examples
//! ```
//! use sge_tools::session::{run_session, SessionSpec};
//! let spec = SessionSpec { minutes: 1.0, ..SessionSpec::default() };
//! let out = run_session(&spec, None, |_| {}).unwrap();
//! assert!(out.log.actions.len() >= 13); // 60 s at 3 s per action + 1.5 s pause
//! ```

pub mod diag_camera;
pub mod diag_speech;
pub mod diag_vicon;
pub mod evaluation;
pub mod experiment;
pub mod glue;
pub mod mock;
pub mod report;
pub mod run;
pub mod session;
pub mod stats;
pub mod summary;
pub mod teacher;
pub mod trace;
