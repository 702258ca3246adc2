//! `sge study`: the paper's experiment with people (docs/console.md,
//! "Running a study").
//!
//! `sge study --participant ID --condition guide|self --minutes 25 --out DIR`
//! runs one session: the process graph of `sge run` (through its library
//! API, [`sge_launch::run`]), recorded into MCAP (`--record`), the teacher's
//! console (`sge console`, spawned from this executable when a person
//! teaches: `--teacher none`), and the study's own subscribers
//! ([`capture`]) that build the session log ([`log`]). At the end it
//! rebuilds the learner from the core's checkpoint and computes Table 2's
//! measures and Table 3's teacher rates with the simulated experiment's own
//! code ([`sge_sim::experiment::evaluate_session`],
//! [`sge_sim::experiment::teacher_rates`]); everything goes into `DIR/ID/`
//! ([`files`]). Ctrl-C or SIGTERM stop the graph cleanly and the files are
//! still written, marked incomplete.
//!
//! `sge study report DIR…` aggregates participants as `sge experiment`
//! aggregates sessions ([`report`]).
//!
//! # Examples
//! ```
//! use clap::Parser;
//! use sge_lab::study::{StudyArgs, StudyCommand};
//!
//! #[derive(Parser)]
//! struct Cli {
//!     #[command(flatten)]
//!     study: StudyArgs,
//! }
//! let cli = Cli::parse_from(["sge", "--participant", "p1", "--condition", "guide",
//!                            "--minutes", "0.5", "--out", "/tmp/study"]);
//! assert_eq!(cli.study.session.participant.as_deref(), Some("p1"));
//! assert_eq!(cli.study.session.seconds().unwrap(), 30.0);
//! let cli = Cli::parse_from(["sge", "report", "/tmp/study", "--compare-sim", "30"]);
//! assert!(matches!(cli.study.command, Some(StudyCommand::Report(ref r)) if r.compare_sim == Some(30)));
//! ```

pub mod capture;
pub mod files;
pub mod log;
pub mod report;
pub mod session;

use std::path::PathBuf;

/// Who teaches in a study session: `sge run --teacher`'s choice (`sim`:
/// the simulated teacher stands in for the participant, to try the set-up;
/// `none`: a person teaches at the console).
pub use sge_launch::cli::TeacherMode as StudyTeacher;

/// "sim" or "none".
pub fn teacher_name(t: StudyTeacher) -> &'static str {
    match t {
        StudyTeacher::Sim => "sim",
        StudyTeacher::None => "none",
    }
}

/// The options of `sge study`.
#[derive(Debug, Clone, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct StudyArgs {
    /// `sge study report DIR…`.
    #[command(subcommand)]
    pub command: Option<StudyCommand>,
    /// One session.
    #[command(flatten)]
    pub session: SessionArgs,
}

/// The subcommands of `sge study`.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum StudyCommand {
    /// Aggregate participants like `sge experiment`: Table 2 with Welch t-tests, Table 3.
    Report(report::ReportArgs),
}

/// The options of one study session.
#[derive(Debug, Clone, clap::Args)]
pub struct SessionArgs {
    /// The participant's id (letters, digits, `-`, `_`; names the folder DIR/ID).
    #[arg(long, required = true)]
    pub participant: Option<String>,
    /// SELF (the robot alone) or GUIDE (a teacher).
    #[arg(long, value_enum, default_value = "guide")]
    pub condition: sge_launch::graph::Condition,
    /// Session length in minutes (the paper: 25); fractions allowed.
    #[arg(long, default_value_t = 25.0)]
    pub minutes: f64,
    /// Where the participants' folders go.
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// The iceoryx2 prefix (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// The console's address (started when --teacher none, or when given).
    #[arg(long)]
    pub listen: Option<String>,
    /// Push-to-talk in the console: the Unix socket where the graph's
    /// `sge-speech --backend sphinx --audio unix:PATH` reads audio (a graph
    /// given with --graph).
    #[arg(long, value_name = "PATH")]
    pub audio_socket: Option<PathBuf>,
    /// The learner's seed (the core's --seed).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Who teaches in GUIDE: `none` (a person at the console) or `sim` (the
    /// simulated teacher, to try the set-up).
    #[arg(long, value_enum, default_value = "none")]
    pub teacher: StudyTeacher,
    /// The process graph (default: the shipped simulated graph).
    #[arg(long)]
    pub graph: Option<PathBuf>,
    /// Where the service binaries are (default: next to this executable).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// No progress line on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// Why `sge study` failed.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A bad option.
    #[error("{0}")]
    Usage(String),
    /// The graph could not run.
    #[error(transparent)]
    Run(#[from] sge_launch::cli::RunCommandError),
    /// A file could not be written or read.
    #[error(transparent)]
    File(#[from] files::StudyFileError),
    /// The console could not be started.
    #[error("{0}")]
    Console(String),
    /// The measures could not be computed.
    #[error("computing the measures: {0}")]
    Measures(String),
}

impl SessionArgs {
    /// The session's length in seconds.
    ///
    /// # Errors
    /// [`StudyError::Usage`] unless `--minutes` is positive and finite.
    pub fn seconds(&self) -> Result<f64, StudyError> {
        if !(self.minutes > 0.0 && self.minutes.is_finite()) {
            return Err(StudyError::Usage(format!(
                "--minutes must be a positive number, got {}",
                self.minutes
            )));
        }
        Ok(self.minutes * 60.0)
    }
}

/// A participant id: 1–64 letters, digits, `-` or `_` (it names a folder).
///
/// # Errors
/// [`StudyError::Usage`] naming what is wrong.
pub fn check_participant(id: &str) -> Result<(), StudyError> {
    let ok = !id.is_empty()
        && id.len() <= 64
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(())
    } else {
        Err(StudyError::Usage(format!(
            "--participant {id:?}: use 1 to 64 letters, digits, '-' or '_' (it names the folder)"
        )))
    }
}

/// Runs `sge study` (a session, or `report`). Returns `false` when the
/// session was incomplete (the exit code should then be non-zero).
///
/// # Errors
/// [`StudyError`].
pub fn command(args: &StudyArgs) -> Result<bool, StudyError> {
    match &args.command {
        Some(StudyCommand::Report(r)) => report::command(r).map(|()| true),
        None => {
            let out = session::run_session(&args.session)?;
            Ok(out.complete)
        }
    }
}
