//! `sge session`: one in-process session on the simulated puzzle box at
//! simulated-time speed, with its readable transcript on stdout.
//!
//! # Examples
//! ```
//! use clap::Parser;
//! use sge_lab::session::SessionArgs;
//!
//! #[derive(Parser)]
//! struct Cli {
//!     #[command(flatten)]
//!     session: SessionArgs,
//! }
//! let cli = Cli::parse_from(["sge", "--minutes", "1", "--quiet"]);
//! let spec = cli.session.spec().unwrap();
//! assert_eq!(spec.minutes, 1.0);
//! assert_eq!(spec.condition, "self");
//! ```

use std::io::Write;
use std::path::PathBuf;

use sge_sim::experiment::default_goals;
use sge_sim::session::{run_session, SessionError, SessionSpec};
use sge_sim::transcript::{summary, Trace};
use sge_sim_teacher::{
    SessionTeacher, SimulatedTeacher, TeacherConfig, TeacherNewError, TeacherStyle,
};

use crate::inputs::{load_box, load_config, teacher_style, InputError};

/// Who is in the room.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Condition {
    /// The robot alone (SELF).
    #[value(name = "self")]
    SelfLearning,
    /// With a simulated teacher (GUIDE).
    #[value(name = "guide")]
    Guide,
}

/// The options of `sge session`.
#[derive(Debug, Clone, clap::Args)]
pub struct SessionArgs {
    /// Who is in the room.
    #[arg(long, value_enum, default_value = "self")]
    pub condition: Condition,
    /// The learner's seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Minutes of simulated time.
    #[arg(long, default_value_t = 25.0)]
    pub minutes: f64,
    /// A puzzle box file (TOML). Default: the paper's box.
    #[arg(long = "box")]
    pub box_file: Option<PathBuf>,
    /// A learner configuration file (TOML; every field of LearnerConfig).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write the session log as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Print only the summary, not the trace.
    #[arg(long)]
    pub quiet: bool,
    /// Also show the intermittent cues (blinks, gaze shifts, body motion).
    #[arg(long)]
    pub idle_cues: bool,
    /// The teacher's style (GUIDE).
    #[arg(long, default_value = "paper", value_parser = teacher_style())]
    pub teacher: TeacherStyle,
}

/// Why `sge session` failed.
#[derive(Debug, thiserror::Error)]
pub enum SessionCommandError {
    /// `--minutes` is not a positive number.
    #[error("--minutes must be a positive number, got {0}")]
    Minutes(f64),
    /// A box or learner configuration file is unusable.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The simulated teacher cannot teach this box.
    #[error(transparent)]
    Teacher(#[from] TeacherNewError),
    /// The session could not run.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The session log could not be encoded.
    #[error("cannot encode the session log as JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// `--json` could not be written.
    #[error("cannot write {path}: {source}; check that its folder exists and is writable")]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

impl SessionArgs {
    /// The session these options ask for.
    ///
    /// # Errors
    /// [`SessionCommandError::Minutes`] or [`SessionCommandError::Input`].
    pub fn spec(&self) -> Result<SessionSpec, SessionCommandError> {
        if !(self.minutes > 0.0 && self.minutes.is_finite()) {
            return Err(SessionCommandError::Minutes(self.minutes));
        }
        let spec = load_box(self.box_file.as_deref())?;
        let learner = load_config(self.config.as_deref())?;
        let goals = default_goals(&spec);
        Ok(SessionSpec {
            seed: self.seed,
            minutes: self.minutes,
            learner,
            goals,
            condition: match self.condition {
                Condition::SelfLearning => "self".into(),
                Condition::Guide => "guide".into(),
            },
            spec,
            ..SessionSpec::default()
        })
    }
}

/// Runs `sge session`: the transcript (unless `--quiet`) and the summary on
/// stdout, the session log to `--json`.
///
/// # Errors
/// [`SessionCommandError`].
pub fn command(args: &SessionArgs) -> Result<(), SessionCommandError> {
    let session = args.spec()?;
    let mut trace = Trace::new(&session.spec, args.idle_cues);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let mut lines = Vec::new();
    let mut sim_teacher = match args.condition {
        Condition::SelfLearning => None,
        Condition::Guide => Some(SimulatedTeacher::new(
            TeacherConfig::teaching(args.teacher, &session.goals),
            &session.spec,
            args.seed ^ 0x7EAC,
        )?),
    };
    let outcome = run_session(
        &session,
        sim_teacher.as_mut().map(|t| t as &mut dyn SessionTeacher),
        |item| {
            if !args.quiet {
                trace.line(item, &mut lines);
                for l in lines.drain(..) {
                    let _ = writeln!(out, "{l}");
                }
            }
        },
    )?;
    drop(out);
    for line in summary(&session.goals, &outcome) {
        println!("{line}");
    }
    if let Some(p) = &args.json {
        let text = serde_json::to_string_pretty(&outcome.log)?;
        std::fs::write(p, text).map_err(|source| SessionCommandError::Write {
            path: p.clone(),
            source,
        })?;
        println!("session log written to {}", p.display());
    }
    Ok(())
}
