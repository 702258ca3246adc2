//! The `sge run` command line: [`RunArgs`] (clap) and [`command`], which
//! `main` calls.
//!
//! # Examples
//!
//! ```
//! use clap::Parser;
//! use sge_launch::cli::RunArgs;
//!
//! #[derive(Parser)]
//! struct Cli {
//!     #[command(flatten)]
//!     run: RunArgs,
//! }
//! let cli = Cli::parse_from(["sge", "--condition", "self", "--seconds", "30", "--prefix", "demo_"]);
//! let opts = cli.run.options().unwrap();
//! assert_eq!(opts.seconds, Some(30.0));
//! assert_eq!(opts.prefix, "demo_");
//! // The default graph, SELF: no teacher.
//! assert!(opts.graph.processes_for(opts.condition).all(|p| p.name != "teacher"));
//! // GUIDE without the simulated teacher: a person teaches (sge console).
//! let cli = Cli::parse_from(["sge", "--condition", "guide", "--teacher", "none"]);
//! let opts = cli.run.options().unwrap();
//! assert!(opts.graph.processes_for(opts.condition).all(|p| p.name != "teacher"));
//! assert!(opts.graph.processes_for(opts.condition).any(|p| p.name == "speech"));
//! ```

use std::path::PathBuf;
use std::time::Duration;

use crate::check::{check, CheckReport};
use crate::graph::{Condition, Graph, GraphLoadError, DEFAULT_GRAPH};
use sge_ipc::{Prefix, PrefixError, Stop};

use crate::{run_attached, Attachment, RunError, RunOptions, SummaryWriteError};

/// The options of `sge run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// The process graph: a TOML file, or `default` / `robot` (the shipped graphs; default: `default`).
    #[arg(long)]
    pub graph: Option<PathBuf>,
    /// SELF (the robot alone) or GUIDE (with the simulated teacher).
    #[arg(long, value_enum, default_value = "guide")]
    pub condition: Condition,
    /// Who teaches in GUIDE: `sim` (the graph's GUIDE-only processes, the
    /// simulated teacher) or `none` (leave those out: a person teaches
    /// through `sge console` or `sge-speech`).
    #[arg(long, value_enum, default_value = "sim")]
    pub teacher: TeacherMode,
    /// Stop after this many seconds (default: run until Ctrl-C or SIGTERM).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Write the run summary as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// The iceoryx2 prefix of every node (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// UDP port of the simulated Vicon object stream, world → vicon (default
    /// 0: a free port, private to this run; the robot graph names its own).
    #[arg(long, default_value_t = 0)]
    pub vicon_port: u16,
    /// The core's checkpoint file (default: a new one in the run folder, so
    /// every run starts with a fresh learner; pass a path to resume).
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Folder for process logs and the default checkpoint (default: a new
    /// sge-run-<prefix><pid> folder in the temp folder).
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Keep this many run folders of each prefix in the temp folder; older
    /// finished ones (and lock files no run holds) are removed at the start.
    #[arg(long, default_value_t = crate::runs::DEFAULT_KEEP_RUNS, value_name = "N")]
    pub keep_runs: usize,
    /// Keep every run folder: no housekeeping.
    #[arg(long)]
    pub keep_logs: bool,
    /// Where the service binaries are (default: next to this executable).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// Never build missing service binaries; fail instead.
    #[arg(long)]
    pub no_build: bool,
    /// No progress line on stderr.
    #[arg(long)]
    pub quiet: bool,
    /// Milliseconds between SIGTERM and SIGKILL at the stop.
    #[arg(long, default_value_t = 3000)]
    pub grace_ms: u64,
    /// Print the iceoryx2 config file with which `iox2` sees this prefix, and exit.
    #[arg(long)]
    pub print_iox2_config: bool,
    /// Print the default graph file, and exit.
    #[arg(long)]
    pub print_graph: bool,
    /// Validate the graph's connections (every subscription has a
    /// publisher, types match the sge-types registry, no unknown topic),
    /// print the result, and exit (non-zero on a problem).
    #[arg(long)]
    pub check: bool,
}

/// `sge run --teacher`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TeacherMode {
    /// The graph as written: in GUIDE its `only_in = "guide"` processes
    /// (the simulated teacher) run.
    Sim,
    /// The `only_in = "guide"` processes are left out: a person teaches.
    None,
}

/// Why `sge run` failed.
#[derive(Debug, thiserror::Error)]
pub enum RunCommandError {
    /// The graph file is unusable.
    #[error(transparent)]
    Graph(#[from] GraphLoadError),
    /// The prefix is unusable.
    #[error(transparent)]
    Prefix(#[from] PrefixError),
    /// Signal handlers could not be installed.
    #[error("cannot install the SIGINT/SIGTERM handlers: {0}")]
    Signals(std::io::Error),
    /// The run failed to start.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The summary could not be written.
    #[error(transparent)]
    Summary(#[from] SummaryWriteError),
    /// The graph's connections do not hold together (`sge run --check`).
    #[error("{0}")]
    Topology(CheckReport),
    /// Binaries of the graph are missing or cannot run (`sge run --check`).
    #[error("{}", .0.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n"))]
    Binaries(Vec<crate::locate::BinaryProblem>),
    /// A device or real-time setting the graph needs is missing (the
    /// required checks of `sge doctor`, crate::deploy).
    #[error(transparent)]
    Preflight(#[from] crate::deploy::PreflightError),
}

impl RunArgs {
    /// The [`RunOptions`] these arguments ask for.
    ///
    /// # Errors
    /// [`RunCommandError::Graph`] if the graph file is unusable.
    pub fn options(&self) -> Result<RunOptions, RunCommandError> {
        let mut graph = match &self.graph {
            // `robot` / `default`: the shipped graphs (crate::deploy).
            Some(p) => crate::deploy::load_graph(p)?,
            None => Graph::default_graph()?,
        };
        if self.teacher == TeacherMode::None {
            graph
                .processes
                .retain(|p| p.only_in != Some(Condition::Guide));
        }
        Ok(RunOptions {
            seconds: self.seconds,
            prefix: self.prefix.clone().unwrap_or_else(Prefix::default_text),
            vicon_port: self.vicon_port,
            checkpoint: self.checkpoint.clone(),
            run_dir: self.run_dir.clone(),
            bin_dir: self.bin_dir.clone(),
            build: !self.no_build,
            progress: !self.quiet,
            grace: Duration::from_millis(self.grace_ms),
            keep_runs: (!self.keep_logs).then_some(self.keep_runs),
            ..RunOptions::new(graph, self.condition)
        })
    }
}

/// Runs `sge run` with the observers of `attachments` (`--record`,
/// `--foxglove`: built above this crate): prints the summary on stdout and
/// writes `--json`. Returns `false` if the run had a problem (a process
/// used up its restarts, …): the exit code should then be non-zero.
///
/// # Errors
/// [`RunCommandError`].
pub fn command(
    args: &RunArgs,
    attachments: &mut [&mut dyn Attachment],
) -> Result<bool, RunCommandError> {
    let prefix = args.prefix.clone().unwrap_or_else(Prefix::default_text);
    // A bad prefix is refused before anything is printed or started.
    Prefix::new(&prefix)?;
    if args.print_iox2_config {
        print!("{}", sge_ipc::iox2_config_toml(&prefix)?);
        return Ok(true);
    }
    if args.print_graph {
        print!("{DEFAULT_GRAPH}");
        return Ok(true);
    }
    let opts = args.options()?;
    let report = check(&opts.graph);
    if args.check {
        println!("{report}");
        if !report.is_ok() {
            return Err(RunCommandError::Topology(report));
        }
        // The binaries too: each exists, is a file, may be executed.
        let bin_dir = match &opts.bin_dir {
            Some(d) => d.clone(),
            None => crate::locate::exe_dir().map_err(RunError::from)?,
        };
        let problems = crate::locate::check_binaries(
            opts.graph.processes_for(opts.condition),
            &bin_dir,
            opts.build,
        );
        return if problems.is_empty() {
            println!("binaries: every process's program is there and executable");
            Ok(true)
        } else {
            Err(RunCommandError::Binaries(problems))
        };
    }
    if !report.is_ok() {
        return Err(RunCommandError::Topology(report));
    }
    // iceoryx2's own log (e.g. "no config file loaded") would break the
    // progress line; IOX2_LOG_LEVEL=info brings it back.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    // Devices and real-time settings: refuse to start, naming each cause.
    crate::deploy::preflight_for_run(&opts)?;
    let stop = Stop::install_handlers().map_err(RunCommandError::Signals)?;
    if !args.quiet {
        let until = match opts.seconds {
            Some(s) => format!("for {s} s (Ctrl-C stops earlier)"),
            None => "until Ctrl-C".into(),
        };
        let teacher = match args.teacher {
            TeacherMode::None => " without the simulated teacher",
            TeacherMode::Sim => "",
        };
        eprintln!(
            "sge run: condition {}{teacher}, prefix {}, {until}",
            opts.condition.name(),
            opts.prefix
        );
    }
    let summary = run_attached(&opts, &stop, attachments)?;
    print!("{}", summary.text());
    if let Some(p) = &args.json {
        summary.write_json(p)?;
        println!("summary written to {}", p.display());
    }
    let problems = summary.problems();
    for p in &problems {
        eprintln!("sge run: {p}");
    }
    Ok(problems.is_empty())
}

/// The options of `sge graph`: look at a process graph without running it.
#[derive(Debug, Clone, clap::Args)]
pub struct GraphArgs {
    /// The process graph: a TOML file, or `default` / `robot` (the shipped graphs; default: `default`).
    #[arg(long)]
    pub graph: Option<PathBuf>,
    /// Print the graph in Graphviz DOT (`sge graph --dot | dot -Tsvg > graph.svg`).
    #[arg(long)]
    pub dot: bool,
    /// List every topic of the sge-types registry with the type a graph file names it by.
    #[arg(long)]
    pub topics: bool,
}

/// Runs `sge graph`: `--dot` prints DOT, `--topics` the registry, and
/// without either the check report ([`check`]). Returns `false` if the
/// graph has a problem.
///
/// # Errors
/// [`RunCommandError::Graph`] if the graph file is unusable.
pub fn graph_command(args: &GraphArgs) -> Result<bool, RunCommandError> {
    if args.topics {
        print!("{}", crate::check::topic_list());
        return Ok(true);
    }
    let graph = match &args.graph {
        Some(p) => crate::deploy::load_graph(p)?,
        None => Graph::default_graph()?,
    };
    let report = check(&graph);
    if args.dot {
        print!("{}", crate::check::dot(&graph));
        if !report.is_ok() {
            eprint!("{report}");
        }
    } else {
        println!("{report}");
    }
    Ok(report.is_ok())
}
