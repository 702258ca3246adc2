//! # sge-diag
//!
//! Device diagnostics for setting up a robot, each usable alone and by
//! `sge doctor`:
//!
//! - [`vicon`]: `sge vicon listen`, what arrives on the Vicon object stream;
//! - [`camera`]: `sge camera probe`, frames from a V4L2 device or the
//!   simulated source, with PNG snapshots;
//! - [`speech`]: `sge speech recognize|say|eval|prompts|enroll`, the
//!   recognizer on files, voices and noise, and speaker adaptation.
//!
//! # Examples
//!
//! ```
//! use clap::Parser;
//! use sge_diag::vicon::{ViconCli, ViconCommand};
//! #[derive(Parser)]
//! struct Cli {
//!     #[command(flatten)]
//!     vicon: ViconCli,
//! }
//! let cli = Cli::try_parse_from(["sge", "listen", "--seconds", "1"]).unwrap();
//! assert!(matches!(cli.vicon.command, ViconCommand::Listen { seconds, .. } if seconds == 1.0));
//! ```
#![forbid(unsafe_code)]

pub mod camera;
pub mod speech;
pub mod vicon;
