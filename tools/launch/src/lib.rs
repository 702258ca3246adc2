//! # sge-launch
//!
//! The supervisor of the runtime, and everything `sge run` needs to start,
//! supervise and stop a process graph: the graph file model ([`graph`]) and
//! its check ([`check`]), the binaries ([`locate`]), the prefix's lock
//! ([`lock`]), the run folders and their housekeeping ([`runs`]), `sge
//! logs` ([`logs`]), the process table with restarts and the group guard
//! ([`supervise`]), the supervisor's own node ([`monitor`]) with the
//! progress line ([`progress`]), sensor liveness ([`liveness`]), the
//! summary ([`summary`]), and on a robot the doctor, the real-time settings
//! and the systemd unit ([`deploy`]). Observers attach from above through
//! [`Attachment`] ([`attach`]); this crate links no web server, zenoh,
//! Foxglove, TUI, MCAP or chart library (`tests/tests/layout.rs` checks).
//!
//! `sge run` starts the multi-process graph, supervise it, show its
//! progress, stop it cleanly, and sum it up.
//!
//! The steps of [`run`]:
//! 1. refuse a prefix on which another graph runs (another run holds the
//!    prefix's lock file, [`lock`]; a live `sge-run` node or a live node
//!    named like one of the graph's binaries; observers are fine), then remove the stale resources of the prefix's dead nodes and,
//!    if no node of the prefix is alive, its leftover files;
//! 2. find the binaries next to `sge` (building them if needed, see
//!    [`locate`]);
//! 3. start every process of the graph for the condition, each in its own
//!    process group, with `SGE_IOX2_PREFIX` set ([`supervise`]);
//! 4. until `--seconds` pass or SIGINT/SIGTERM arrives: restart crashed
//!    processes per policy (cleaning the dead node's resources first), and
//!    print a progress line on stderr once a second, from the supervisor's
//!    own subscribers ([`Monitor`](crate::monitor::Monitor), [`progress`]);
//! 5. SIGTERM every group, SIGKILL what is left after the grace period,
//!    reap every child, remove stale resources and the prefix's files, and
//!    return the [`RunSummary`].
//!
//! # Examples
//!
//! A graph of stand-in processes, stopped after half a second:
//!
//! ```
//! use std::time::Duration;
//! use sge_launch::{graph::{Condition, Graph}, run, RunOptions};
//! use sge_ipc::Stop;
//!
//! let graph = Graph::parse(r#"
//!     [[process]]
//!     name = "sleeper"
//!     binary = "/bin/sh"
//!     args = ["-c", "exec sleep 30"]
//! "#).unwrap();
//! let dir = std::env::temp_dir().join(format!("sge-run-doc-{}", std::process::id()));
//! let opts = RunOptions {
//!     seconds: Some(0.5),
//!     prefix: format!("sge_doctest_run_{}_", std::process::id()),
//!     run_dir: Some(dir.clone()),   // logs: dir/sleeper.log
//!     progress: false,
//!     ..RunOptions::new(graph, Condition::SelfLearning)
//! };
//! let summary = run(&opts, &Stop::new()).unwrap();
//! assert_eq!(summary.stopped_by, "time");
//! assert_eq!(summary.processes[0].restarts, 0);
//! assert_eq!(summary.processes[0].final_state, "stopped");
//! assert_eq!(summary.shutdown.terminated, ["sleeper"]);
//! std::fs::remove_dir_all(dir).unwrap();
//! ```

// Only the supervisor signals process groups (kill(2), prctl) and sets
// real-time attributes; every use is marked `#[allow(unsafe_code)]`.
#![deny(unsafe_code)]

pub mod attach;
pub mod check;
pub mod cli;
pub mod deploy;
mod fds;
pub mod graph;
mod guard;
mod launch;
pub mod liveness;
pub mod locate;
pub mod lock;
pub mod logs;
pub mod monitor;
pub mod progress;
mod reporter;
pub mod runs;
pub mod summary;
pub mod supervise;

pub use attach::{AttachError, Attachment};
pub use launch::{free_udp_port, run, run_attached, RunError, RunOptions, DEFAULT_VICON_PORT};
pub use summary::{checkpoint_goals, RunSummary, SummaryWriteError, TaskSummary};
