//! `sge run`: start the multi-process graph, supervise it, show its
//! progress, stop it cleanly, and sum it up.
//!
//! The steps of [`run`]:
//! 1. refuse a prefix on which another graph runs (a live `sge-run` node or
//!    a live node named like one of the graph's binaries; observers are
//!    fine), then remove the stale resources of the prefix's dead nodes and,
//!    if no node of the prefix is alive, its leftover files;
//! 2. find the binaries next to `sge` (building them if needed, see
//!    [`locate`]);
//! 3. start every process of the graph for the condition, each in its own
//!    process group, with `SGE_IOX2_PREFIX` set ([`supervise`]);
//! 4. until `--seconds` pass or SIGINT/SIGTERM arrives: restart crashed
//!    processes per policy (cleaning the dead node's resources first), and
//!    print a progress line on stderr once a second, from the supervisor's
//!    own subscribers ([`iox::Monitor`], [`progress`]);
//! 5. SIGTERM every group, SIGKILL what is left after the grace period,
//!    reap every child, remove stale resources and the prefix's files, and
//!    return the [`Summary`].
//!
//! # Examples
//!
//! A graph of stand-in processes, stopped after half a second:
//!
//! ```
//! use std::time::Duration;
//! use sge_tools::run::{graph::{Condition, Graph}, run, RunOptions, StopSignal};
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
//! let summary = run(&opts, &StopSignal::new()).unwrap();
//! assert_eq!(summary.stopped_by, "time");
//! assert_eq!(summary.processes[0].restarts, 0);
//! assert_eq!(summary.processes[0].final_state, "stopped");
//! assert_eq!(summary.shutdown.terminated, ["sleeper"]);
//! std::fs::remove_dir_all(dir).unwrap();
//! ```

pub mod cli;
pub mod graph;
pub mod iox;
pub mod locate;
pub mod progress;
pub mod supervise;

use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde::Serialize;

use graph::{Condition, Graph, Vars};
use progress::Progress;
use supervise::{Event, Launch, Output, ProcessRecord, ShutdownReport, Supervisor};

/// The default iceoryx2 prefix: env `SGE_IOX2_PREFIX`, else `sge_`.
pub fn default_prefix() -> String {
    std::env::var("SGE_IOX2_PREFIX")
        .ok()
        .filter(|p| !p.is_empty())
        .unwrap_or_else(|| "sge_".into())
}

/// The Vicon object-stream port of the real system.
pub const DEFAULT_VICON_PORT: u16 = 51001;

/// What to run and how.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The process graph.
    pub graph: Graph,
    /// SELF or GUIDE (GUIDE adds the processes marked `only_in = "guide"`).
    pub condition: Condition,
    /// Stop after this many wall-clock seconds; `None` = until a signal.
    pub seconds: Option<f64>,
    /// The iceoryx2 prefix of every node.
    pub prefix: String,
    /// `{vicon_port}`; 0 = a free UDP port chosen at start.
    pub vicon_port: u16,
    /// `{checkpoint}`; `None` = `checkpoint.bin` in the run folder (a fresh
    /// learner every run).
    pub checkpoint: Option<PathBuf>,
    /// The run folder (process logs, default checkpoint); `None` = a new
    /// folder `sge-run-<prefix><pid>` in the temp folder.
    pub run_dir: Option<PathBuf>,
    /// Where binaries without a `/` are; `None` = next to this executable.
    pub bin_dir: Option<PathBuf>,
    /// Build missing binaries with Cargo when run from the workspace.
    pub build: bool,
    /// Print the progress line and events on stderr.
    pub progress: bool,
    /// How long processes get between SIGTERM and SIGKILL.
    pub grace: Duration,
}

impl RunOptions {
    /// The defaults: default prefix, Vicon port 51001, temp run folder,
    /// binaries next to `sge`, build allowed, progress on, 3 s grace.
    pub fn new(graph: Graph, condition: Condition) -> Self {
        Self {
            graph,
            condition,
            seconds: None,
            prefix: default_prefix(),
            vicon_port: DEFAULT_VICON_PORT,
            checkpoint: None,
            run_dir: None,
            bin_dir: None,
            build: true,
            progress: true,
            grace: Duration::from_secs(3),
        }
    }
}

/// Counts SIGINT/SIGTERM/SIGHUP arrivals: the first stops the run
/// gracefully, a second one skips the grace period.
#[derive(Debug, Clone, Default)]
pub struct StopSignal(Arc<AtomicUsize>);

impl StopSignal {
    /// A stop signal that only [`StopSignal::trigger`] sets (no handler).
    pub fn new() -> Self {
        Self::default()
    }

    /// Installs handlers for SIGINT, SIGTERM and SIGHUP (crate
    /// `signal-hook`, a thread that counts arrivals).
    ///
    /// iceoryx2 installs its own process-wide handler for these signals the
    /// first time it needs it (e.g. when it zeroes a new shared-memory
    /// segment), replacing whatever was there. So this first makes iceoryx2
    /// install its handler, then installs ours on top; `signal-hook` chains
    /// to the previous handler, so both see every signal.
    ///
    /// # Errors
    /// The OS error if the handlers cannot be installed.
    pub fn install() -> Result<Self, std::io::Error> {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        let _ = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
        let stop = Self::new();
        let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])?;
        let count = Arc::clone(&stop.0);
        std::thread::Builder::new()
            .name("sge-run-signals".into())
            .spawn(move || {
                for _ in signals.forever() {
                    count.fetch_add(1, Ordering::SeqCst);
                }
            })?;
        Ok(stop)
    }

    /// Counts one stop request, as a signal would.
    pub fn trigger(&self) {
        self.0.fetch_add(1, Ordering::SeqCst);
    }

    /// Stop requests so far.
    pub fn count(&self) -> usize {
        self.0.load(Ordering::SeqCst)
    }
}

/// A task in the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskSummary {
    /// The task's id.
    pub id: u32,
    /// Its labels (from the learner events).
    pub labels: Vec<String>,
    /// Its goal, from the core's checkpoint (`None` if the checkpoint could
    /// not be read).
    pub goal: Option<String>,
    /// The two tasks it generalizes, if it is a generalization.
    pub generalized_from: Option<[u32; 2]>,
    /// Attempts seen.
    pub attempts: u32,
    /// Successful attempts seen.
    pub successes: u32,
    /// Where the task is known from: `events`, `checkpoint`, or both
    /// (`events+checkpoint`).
    pub source: &'static str,
}

/// The goal of every task of a checkpoint, rendered as
/// `{crit: …; expt: …}`, by task id.
pub fn checkpoint_goals(ckpt: &sge_learner::checkpoint::TaskCheckpoint) -> BTreeMap<u32, String> {
    // The checkpoint's Symbol(i) is vocabulary[i]: interning the strings in
    // order rebuilds that numbering.
    let mut vocab = sge_learner::vocab::Vocabulary::default();
    for w in &ckpt.vocabulary {
        vocab.intern(w);
    }
    ckpt.tasks
        .iter()
        .map(|t| (t.id.0, t.goal.display(&vocab)))
        .collect()
}

/// Merges the task set seen in learner events with the core's checkpoint
/// (which has the goals, and the tasks restored from an earlier run).
fn merge_tasks(
    seen: &BTreeMap<u32, progress::TaskSeen>,
    ckpt: Option<&sge_learner::checkpoint::TaskCheckpoint>,
) -> Vec<TaskSummary> {
    let mut out: BTreeMap<u32, TaskSummary> = seen
        .values()
        .map(|t| {
            (
                t.id,
                TaskSummary {
                    id: t.id,
                    labels: t.labels.clone(),
                    goal: None,
                    generalized_from: t.generalized_from,
                    attempts: t.attempts,
                    successes: t.successes,
                    source: "events",
                },
            )
        })
        .collect();
    if let Some(ckpt) = ckpt {
        let goals = checkpoint_goals(ckpt);
        for t in &ckpt.tasks {
            let e = out.entry(t.id.0).or_insert_with(|| TaskSummary {
                id: t.id.0,
                labels: Vec::new(),
                goal: None,
                generalized_from: match t.generalized_from.as_slice() {
                    [a, b] => Some([a.0, b.0]),
                    _ => None,
                },
                attempts: t.attempts,
                successes: t.successes,
                source: "checkpoint",
            });
            if e.source == "events" {
                e.source = "events+checkpoint";
            }
            e.goal = goals.get(&t.id.0).cloned();
            for l in &t.labels {
                if !e.labels.contains(l) {
                    e.labels.push(l.clone());
                }
            }
        }
    }
    out.into_values().collect()
}

/// What a run did; `sge run --json` writes it.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The iceoryx2 prefix.
    pub prefix: String,
    /// `self` or `guide`.
    pub condition: &'static str,
    /// Wall-clock seconds from the first start to the end of the shutdown.
    pub elapsed_s: f64,
    /// `time` (`--seconds` passed), `signal`, or `all-exited`.
    pub stopped_by: &'static str,
    /// Actions the robot executed (`Completed` motor statuses seen).
    pub actions_executed: u64,
    /// Commands motor rejected or stopped.
    pub actions_refused: u64,
    /// `ActionCompleted` learner events seen.
    pub learner_actions: u64,
    /// Utterances seen.
    pub utterances: u64,
    /// Of these, the ones that did not parse.
    pub utterances_not_parsed: u64,
    /// The task set at the end, from the learner events (goals from the
    /// checkpoint where readable).
    pub tasks: Vec<TaskSummary>,
    /// Tasks created and generalizations seen.
    pub tasks_created: u64,
    /// Generalizations seen.
    pub generalizations: u64,
    /// Final Novelty and Mastery drive values.
    pub drives: Option<(f32, f32)>,
    /// The last transparency cue.
    pub last_cue: Option<String>,
    /// Cues by name.
    pub cues: BTreeMap<String, u64>,
    /// Every process: restarts, exits, pids.
    pub processes: Vec<ProcessRecord>,
    /// Samples per topic, as the supervisor's own subscribers received
    /// them (see `samples_note`).
    pub samples: BTreeMap<String, u64>,
    /// What `samples` counts.
    pub samples_note: &'static str,
    /// Samples with invalid enum bytes.
    pub invalid_samples: u64,
    /// Stale nodes removed (before start, after crashes, after the stop).
    pub stale_nodes_removed: u32,
    /// Leftover files of the prefix removed at the end.
    pub files_removed: usize,
    /// How the processes ended.
    pub shutdown: ShutdownReport,
    /// The checkpoint file passed to the core.
    pub checkpoint: String,
    /// Tasks in the checkpoint at the end, `None` if it could not be read.
    pub checkpoint_tasks: Option<usize>,
    /// Why the checkpoint could not be read (missing, corrupt), if so.
    pub checkpoint_error: Option<String>,
    /// The run folder (logs).
    pub run_dir: String,
    /// The Vicon port used.
    pub vicon_port: u16,
}

impl Summary {
    /// Total restarts of all processes.
    pub fn restarts(&self) -> u32 {
        self.processes.iter().map(|p| p.restarts).sum()
    }

    /// Processes that used up their restarts or could not be restarted.
    pub fn failed_processes(&self) -> Vec<&str> {
        self.processes
            .iter()
            .filter(|p| matches!(p.final_state, "gave-up" | "spawn-failed"))
            .map(|p| p.name.as_str())
            .collect()
    }

    /// Writes the summary as pretty JSON.
    ///
    /// # Errors
    /// [`SummaryWriteError`].
    pub fn write_json(&self, path: &Path) -> Result<(), SummaryWriteError> {
        let text = serde_json::to_string_pretty(self).map_err(SummaryWriteError::Json)?;
        std::fs::write(path, text).map_err(|source| SummaryWriteError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// The human-readable end-of-run summary.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let mut line = |t: String| {
            s.push_str(&t);
            s.push('\n');
        };
        line(format!(
            "run: condition {}, prefix {}, {:.1} s, stopped by {}",
            self.condition, self.prefix, self.elapsed_s, self.stopped_by
        ));
        line(format!(
            "actions executed: {} (refused {}; learner experiences {})   utterances: {} ({} did not parse)",
            self.actions_executed,
            self.actions_refused,
            self.learner_actions,
            self.utterances,
            self.utterances_not_parsed
        ));
        if let Some((n, m)) = self.drives {
            line(format!("final drives: novelty {n:.3}, mastery {m:.3}"));
        }
        line(format!(
            "tasks: {} created, {} generalizations, {} in the final set",
            self.tasks_created,
            self.generalizations,
            self.tasks.len()
        ));
        for t in &self.tasks {
            let labels = if t.labels.is_empty() {
                String::new()
            } else {
                format!("  labels {:?}", t.labels)
            };
            line(format!(
                "  #{:<3} {}/{} attempts  {}{}",
                t.id,
                t.successes,
                t.attempts,
                t.goal
                    .as_deref()
                    .unwrap_or("(goal not in a readable checkpoint)"),
                labels
            ));
        }
        let procs: Vec<String> = self
            .processes
            .iter()
            .map(|p| format!("{} {} ({})", p.name, p.restarts, p.final_state))
            .collect();
        line(format!("restarts: {}", procs.join(", ")));
        let samples: Vec<String> = self
            .samples
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        line(format!("samples seen: {}", samples.join(", ")));
        line(format!(
            "shutdown: {} stopped on SIGTERM, {} killed; {} stale nodes and {} leftover files removed",
            self.shutdown.terminated.len(),
            self.shutdown.killed.len(),
            self.stale_nodes_removed,
            self.files_removed
        ));
        match (&self.checkpoint_tasks, &self.checkpoint_error) {
            (Some(n), _) => line(format!("checkpoint: {} ({n} tasks)", self.checkpoint)),
            (None, Some(e)) => line(format!("checkpoint: {e}")),
            (None, None) => {}
        }
        line(format!("logs: {}", self.run_dir));
        s
    }
}

/// Why the summary could not be written.
#[derive(Debug, thiserror::Error)]
pub enum SummaryWriteError {
    /// Serialization failed.
    #[error("cannot serialize the summary: {0}")]
    Json(serde_json::Error),
    /// The file could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Why a run could not start or went wrong.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Bad prefix.
    #[error(transparent)]
    Prefix(#[from] iox::PrefixError),
    /// Another graph runs on the prefix.
    #[error(
        "iceoryx2 prefix {prefix:?} is in use by live nodes ({nodes}): another graph is running. \
         Stop it, or pass another --prefix"
    )]
    PrefixInUse {
        /// The prefix.
        prefix: String,
        /// The nodes, as `name (pid)`.
        nodes: String,
    },
    /// Listing nodes failed.
    #[error(transparent)]
    NodeList(#[from] iox::NodeListError),
    /// A binary is missing.
    #[error(transparent)]
    Locate(#[from] locate::LocateError),
    /// A substitution failed.
    #[error("process {name}: {source}")]
    Substitute {
        /// The process.
        name: String,
        /// The error.
        source: graph::SubstituteError,
    },
    /// The run folder or a free port could not be made.
    #[error("cannot prepare the run ({what}): {source}")]
    Prepare {
        /// What was being done.
        what: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A process could not be started.
    #[error(transparent)]
    Spawn(#[from] supervise::SpawnError),
    /// The supervisor's own node failed.
    #[error(transparent)]
    Monitor(#[from] iox::MonitorError),
    /// `--seconds` is not a positive number.
    #[error("--seconds must be a positive number, got {0}")]
    Seconds(f64),
}

/// A free UDP port on 127.0.0.1 (bound to port 0, then released).
///
/// # Errors
/// The OS error if no socket can be bound.
pub fn free_udp_port() -> Result<u16, std::io::Error> {
    let s = std::net::UdpSocket::bind("127.0.0.1:0")?;
    Ok(s.local_addr()?.port())
}

fn prepare(what: &str) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Prepare {
        what: what.to_string(),
        source,
    }
}

/// Where the progress line and event messages go.
struct Reporter {
    on: bool,
    tty: bool,
    line_shown: bool,
}

impl Reporter {
    fn event(&mut self, msg: &str) {
        if !self.on {
            return;
        }
        let mut err = std::io::stderr().lock();
        if self.line_shown {
            let _ = write!(err, "\r\x1b[K");
            self.line_shown = false;
        }
        let _ = writeln!(err, "sge run: {msg}");
    }

    fn progress(&mut self, line: &str) {
        if !self.on {
            return;
        }
        let mut err = std::io::stderr().lock();
        if self.tty {
            let _ = write!(err, "\r\x1b[K{line}");
            self.line_shown = true;
        } else {
            let _ = writeln!(err, "{line}");
        }
        let _ = err.flush();
    }

    fn end_line(&mut self) {
        if self.on && self.line_shown {
            let _ = writeln!(std::io::stderr());
            self.line_shown = false;
        }
    }
}

fn describe(event: &Event) -> String {
    match event {
        Event::Exited {
            name,
            pid,
            exit,
            restart_in: Some(d),
        } => format!(
            "{name} (pid {pid}) ended: {exit}; restarting in {} ms",
            d.as_millis()
        ),
        Event::Exited {
            name,
            pid,
            exit,
            restart_in: None,
        } => format!("{name} (pid {pid}) ended: {exit}; not restarted"),
        Event::Restarted {
            name,
            pid,
            restarts,
        } => format!("{name} restarted (pid {pid}, restart {restarts})"),
        Event::RestartFailed { name, error } => format!("{name}: restart failed: {error}"),
        Event::GaveUp { name } => format!("{name}: no restarts left; it stays down"),
    }
}

/// Runs the graph until `opts.seconds` pass, `stop` is triggered, or every
/// process is down for good; see the module docs for the steps.
///
/// # Errors
/// [`RunError`] if the run cannot start (prefix in use, missing binary,
/// spawn failure). Once the processes run, problems (crashes, a failing
/// subscriber) are reported and counted, and the run still ends with a
/// clean shutdown and a [`Summary`].
pub fn run(opts: &RunOptions, stop: &StopSignal) -> Result<Summary, RunError> {
    if let Some(s) = opts.seconds {
        if !(s > 0.0 && s.is_finite()) {
            return Err(RunError::Seconds(s));
        }
    }
    let mut reporter = Reporter {
        on: opts.progress,
        tty: std::io::stderr().is_terminal(),
        line_shown: false,
    };
    let cfg = iox::config_for(&opts.prefix)?;

    // 1. No other graph may run on the prefix (a live `sge-run` node, or a
    //    live node named like one of our binaries); observers such as
    //    recorders, tests or iox2 may. Then clean up after the dead.
    let selected: Vec<&graph::ProcessSpec> = opts.graph.processes_for(opts.condition).collect();
    let ours = |name: &str| {
        name == iox::SUPERVISOR_NODE
            || selected.iter().any(|p| {
                Path::new(&p.binary)
                    .file_name()
                    .is_some_and(|b| b.to_string_lossy() == name)
            })
    };
    let rivals: Vec<String> = iox::list_nodes(&cfg)?
        .into_iter()
        .filter(|n| n.alive && ours(&n.name))
        .map(|n| match n.pid {
            Some(pid) => format!("{} (pid {pid})", n.name),
            None => n.name,
        })
        .collect();
    if !rivals.is_empty() {
        return Err(RunError::PrefixInUse {
            prefix: opts.prefix.clone(),
            nodes: rivals.join(", "),
        });
    }
    let mut stale = iox::remove_stale_nodes(&cfg)?;
    let anyone_alive = iox::list_nodes(&cfg)?.iter().any(|n| n.alive);
    let mut files_removed = if anyone_alive {
        0
    } else {
        iox::remove_prefix_files(&opts.prefix)?.len()
    };
    if stale.removed > 0 || files_removed > 0 {
        reporter.event(&format!(
            "removed {} stale nodes and {files_removed} leftover files of prefix {}",
            stale.removed, opts.prefix
        ));
    }

    // 2. Binaries, run folder, substitutions.
    let bin_dir = match &opts.bin_dir {
        Some(d) => d.clone(),
        None => locate::exe_dir()?,
    };
    let programs = locate::resolve(selected.iter().copied(), &bin_dir, opts.build)?;
    let run_dir = match &opts.run_dir {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("sge-run-{}{}", opts.prefix, std::process::id())),
    };
    std::fs::create_dir_all(&run_dir).map_err(prepare("creating the run folder"))?;
    let checkpoint = opts
        .checkpoint
        .clone()
        .unwrap_or_else(|| run_dir.join("checkpoint.bin"));
    let vicon_port = if opts.vicon_port == 0 {
        free_udp_port().map_err(prepare("finding a free UDP port"))?
    } else {
        opts.vicon_port
    };
    let vars = Vars {
        prefix: opts.prefix.clone(),
        vicon_port,
        checkpoint: checkpoint.display().to_string(),
        condition: opts.condition,
        run_dir: run_dir.display().to_string(),
    };
    let mut launches = Vec::with_capacity(selected.len());
    for p in &selected {
        let sub = |source| RunError::Substitute {
            name: p.name.clone(),
            source,
        };
        launches.push(Launch {
            name: p.name.clone(),
            program: programs[&p.name].clone(),
            args: p.expand_args(&vars).map_err(sub)?,
            env: p.expand_env(&vars).map_err(sub)?,
            restart: p.restart,
            max_restarts: p.max_restarts,
            backoff: p.backoff,
            output: Output::File(run_dir.join(format!("{}.log", p.name))),
        });
    }

    // 3. Our own node first, then every process.
    let mut monitor = iox::Monitor::new(&cfg)?;
    // Logs go to files: no ANSI colours (tracing-subscriber honours NO_COLOR).
    let base_env = [
        ("SGE_IOX2_PREFIX".to_string(), opts.prefix.clone()),
        ("NO_COLOR".to_string(), "1".to_string()),
    ];
    let t0 = Instant::now();
    let mut sup = Supervisor::start(launches, &base_env)?;
    let names: Vec<String> = sup.pids().into_iter().map(|(n, _)| n).collect();
    reporter.event(&format!(
        "{} processes started ({}), prefix {}, condition {}, logs in {}",
        names.len(),
        names.join(", "),
        opts.prefix,
        opts.condition.name(),
        run_dir.display()
    ));

    // 4. Supervise.
    let mut progress = Progress::default();
    let deadline = opts.seconds.map(|s| t0 + Duration::from_secs_f64(s));
    let mut next_line = t0 + Duration::from_secs(1);
    let mut monitor_failed = false;
    let stopped_by = loop {
        if stop.count() > 0 {
            break "signal";
        }
        let now = Instant::now();
        if deadline.is_some_and(|d| now >= d) {
            break "time";
        }
        let events = sup.poll(now);
        for e in &events {
            reporter.event(&describe(e));
        }
        let crashed = events
            .iter()
            .any(|e| matches!(e, Event::Exited { exit, .. } if !exit.success));
        if crashed {
            if let Ok(c) = iox::remove_stale_nodes(&cfg) {
                stale += c;
            }
        }
        if sup.all_down() {
            break "all-exited";
        }
        if !monitor_failed {
            if let Err(e) = monitor.drain(&mut progress) {
                reporter.event(&format!("{e}; progress counts stop here"));
                monitor_failed = true;
            }
        }
        if now >= next_line {
            next_line += Duration::from_secs(1);
            reporter.progress(&progress.line(now.duration_since(t0).as_secs_f64()));
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    reporter.end_line();

    // 5. Stop.
    if !monitor_failed {
        let _ = monitor.drain(&mut progress);
    }
    reporter.event(&format!("stopping ({stopped_by})"));
    // One more signal than the one that stopped us skips the grace period.
    let signals_at_stop = stop.count().min(1);
    let shutdown = sup.shutdown_unless(opts.grace, || stop.count() > signals_at_stop);
    let samples: BTreeMap<String, u64> = monitor
        .samples()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    drop(monitor);
    if let Ok(c) = iox::remove_stale_nodes(&cfg) {
        stale += c;
    }
    let nobody_left = iox::list_nodes(&cfg).is_ok_and(|v| v.iter().all(|n| !n.alive));
    if nobody_left {
        files_removed += iox::remove_prefix_files(&opts.prefix)?.len();
    }
    let elapsed_s = t0.elapsed().as_secs_f64();

    let ckpt = sge_learner::checkpoint::TaskCheckpoint::load(&checkpoint);
    let tasks = merge_tasks(&progress.tasks, ckpt.as_ref().ok());
    Ok(Summary {
        prefix: opts.prefix.clone(),
        condition: opts.condition.name(),
        elapsed_s,
        stopped_by,
        actions_executed: progress.actions_executed,
        actions_refused: progress.actions_refused,
        learner_actions: progress.learner_actions,
        utterances: progress.utterances,
        utterances_not_parsed: progress.utterances_not_parsed,
        tasks,
        tasks_created: progress.tasks_created,
        generalizations: progress.generalizations,
        drives: progress.drives,
        last_cue: progress.last_cue.clone(),
        cues: progress.cues.clone(),
        processes: sup.records(),
        samples,
        samples_note: "samples received by the supervisor's own subscribers (node sge-run); \
                       samples sent before they connected, or dropped from their buffers, are not counted",
        invalid_samples: progress.invalid_samples,
        stale_nodes_removed: stale.removed,
        files_removed,
        shutdown,
        checkpoint: checkpoint.display().to_string(),
        checkpoint_tasks: ckpt.as_ref().ok().map(|c| c.tasks.len()),
        checkpoint_error: ckpt.as_ref().err().map(|e| {
            if checkpoint.exists() {
                e.to_string()
            } else {
                format!(
                    "{} not written (the core saves it when its task set changes)",
                    checkpoint.display()
                )
            }
        }),
        run_dir: run_dir.display().to_string(),
        vicon_port,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stand_in_graph(crash_script: &str) -> Graph {
        Graph::parse(&format!(
            r#"
            [defaults]
            backoff_base_ms = 50
            backoff_max_ms = 100
            [[process]]
            name = "steady"
            binary = "/bin/sh"
            args = ["-c", "echo \"$SGE_IOX2_PREFIX {{prefix}} {{vicon_port}} {{condition}}\" > {{run_dir}}/steady.args; exec sleep 30"]
            [[process]]
            name = "crashy"
            binary = "/bin/sh"
            args = ["-c", "{crash_script}"]
            max_restarts = 2
            [[process]]
            name = "guide-only"
            binary = "/bin/sh"
            args = ["-c", "exec sleep 30"]
            only_in = "guide"
        "#
        ))
        .unwrap()
    }

    fn opts(graph: Graph, name: &str, cond: Condition) -> (RunOptions, PathBuf) {
        let dir = std::env::temp_dir().join(format!("sge-run-ut-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let o = RunOptions {
            seconds: Some(1.5),
            prefix: format!("sge_ut_{name}_{}_", std::process::id()),
            vicon_port: 0,
            run_dir: Some(dir.clone()),
            progress: false,
            grace: Duration::from_millis(500),
            ..RunOptions::new(graph, cond)
        };
        (o, dir)
    }

    fn alive(pid: u32) -> bool {
        // SAFETY: signal 0 only checks for existence.
        unsafe { libc::kill(pid as i32, 0) == 0 }
    }

    #[test]
    fn run_supervises_substitutes_and_stops_cleanly() {
        let (o, dir) = opts(stand_in_graph("exit 1"), "full", Condition::SelfLearning);
        let s = run(&o, &StopSignal::new()).unwrap();
        assert_eq!(s.stopped_by, "time");
        assert!(s.elapsed_s >= 1.5 && s.elapsed_s < 4.0, "{}", s.elapsed_s);
        // SELF: the guide-only process is not started.
        let names: Vec<&str> = s.processes.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["steady", "crashy"]);
        assert_eq!(s.processes[0].restarts, 0);
        assert_eq!(s.processes[1].restarts, 2);
        assert_eq!(s.processes[1].final_state, "gave-up");
        assert_eq!(s.failed_processes(), ["crashy"]);
        assert_eq!(s.shutdown.terminated, ["steady"]);
        // Substitutions and the prefix environment variable.
        let args = std::fs::read_to_string(dir.join("steady.args")).unwrap();
        assert_eq!(
            args.trim(),
            format!("{p} {p} {} self", s.vicon_port, p = o.prefix)
        );
        assert!(dir.join("steady.log").exists() && dir.join("crashy.log").exists());
        // No process left behind.
        for p in &s.processes {
            for &pid in &p.pids {
                assert!(!alive(pid), "{} pid {pid} survived", p.name);
            }
        }
        // Nothing of the prefix left in /dev/shm or /tmp/iceoryx2.
        assert!(iox::prefix_files(&o.prefix).is_empty());
        let json = serde_json::to_value(&s).unwrap();
        assert_eq!(json["processes"][1]["restarts"], 2);
        assert!(json["samples"]
            .as_object()
            .unwrap()
            .contains_key("sge/learner/event"));
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn guide_adds_its_processes_and_a_signal_stops_the_run() {
        let (mut o, dir) = opts(stand_in_graph("exec sleep 30"), "sig", Condition::Guide);
        o.seconds = None;
        let stop = StopSignal::new();
        let trigger = stop.clone();
        let t = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(700));
            trigger.trigger();
        });
        let s = run(&o, &stop).unwrap();
        t.join().unwrap();
        assert_eq!(s.stopped_by, "signal");
        assert_eq!(s.processes.len(), 3);
        assert_eq!(s.restarts(), 0);
        assert_eq!(s.shutdown.terminated.len(), 3);
        assert!(s.text().contains("stopped by signal"));
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn a_second_signal_skips_the_grace_period() {
        let g = Graph::parse(
            "[[process]]\nname=\"stubborn\"\nbinary=\"/bin/sh\"\nargs=[\"-c\",\"trap '' TERM; while true; do sleep 0.1; done\"]",
        )
        .unwrap();
        let (mut o, dir) = opts(g, "twice", Condition::SelfLearning);
        o.seconds = None;
        o.grace = Duration::from_secs(30);
        let stop = StopSignal::new();
        let trigger = stop.clone();
        let t = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(400));
            trigger.trigger(); // the run stops, SIGTERM is ignored ...
            std::thread::sleep(Duration::from_millis(500));
            trigger.trigger(); // ... the second "Ctrl-C" kills at once
        });
        let t0 = Instant::now();
        let s = run(&o, &stop).unwrap();
        t.join().unwrap();
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "waited for the grace period"
        );
        assert_eq!(s.shutdown.killed, ["stubborn"]);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn run_ends_when_every_process_is_down_for_good() {
        let g = Graph::parse(
            "[[process]]\nname=\"once\"\nbinary=\"/bin/sh\"\nargs=[\"-c\",\"exit 0\"]\nrestart=\"never\"",
        )
        .unwrap();
        let (mut o, dir) = opts(g, "once", Condition::SelfLearning);
        o.seconds = Some(20.0);
        let s = run(&o, &StopSignal::new()).unwrap();
        assert_eq!(s.stopped_by, "all-exited");
        assert!(s.elapsed_s < 5.0);
        assert_eq!(s.shutdown.already_down, ["once"]);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn bad_options_are_rejected_before_anything_starts() {
        let (mut o, _) = opts(stand_in_graph("exit 1"), "bad", Condition::SelfLearning);
        o.seconds = Some(-1.0);
        assert!(matches!(
            run(&o, &StopSignal::new()),
            Err(RunError::Seconds(_))
        ));
        o.seconds = Some(1.0);
        o.prefix = "bad/prefix".into();
        assert!(matches!(
            run(&o, &StopSignal::new()),
            Err(RunError::Prefix(_))
        ));
    }

    #[test]
    fn a_prefix_with_another_graph_is_refused_but_observers_are_fine() {
        use iceoryx2::prelude::*;
        let prefix = format!("sge_ut_busy_{}_", std::process::id());
        let cfg = iox::config_for(&prefix).unwrap();
        let node = |name: &str| {
            NodeBuilder::new()
                .name(&NodeName::new(name).unwrap())
                .config(&cfg)
                .signal_handling_mode(SignalHandlingMode::Disabled)
                .create::<ipc::Service>()
                .unwrap()
        };
        let observer = node("a-recorder");
        let (mut o, dir) = opts(
            stand_in_graph("exec sleep 30"),
            "busy",
            Condition::SelfLearning,
        );
        o.prefix = prefix.clone();
        o.seconds = Some(0.3);
        let s = run(&o, &StopSignal::new()).unwrap();
        assert_eq!(s.stopped_by, "time");
        // A node named like a process of the graph: another graph runs.
        let rival = node("sh");
        let err = run(&o, &StopSignal::new()).unwrap_err();
        assert!(matches!(err, RunError::PrefixInUse { .. }), "{err}");
        assert!(err.to_string().contains("sh (pid"), "{err}");
        drop(rival);
        let supervisor = node(iox::SUPERVISOR_NODE);
        assert!(matches!(
            run(&o, &StopSignal::new()),
            Err(RunError::PrefixInUse { .. })
        ));
        drop((supervisor, observer));
        let _ = iox::remove_prefix_files(&prefix);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn summary_tasks_merge_events_with_the_checkpoint_goals() {
        use sge_learner::{ActionSpec, Learner, LearnerConfig, PerceptReading};
        // A learner that toggles a lamp learns tasks (as in the checkpoint docs).
        let mut leo = Learner::new(
            LearnerConfig::default(),
            vec![ActionSpec::new("Toggle", Some("lamp"))],
            7,
        )
        .unwrap();
        let (mut on, mut now) = (false, 0.0);
        let reading = |on: bool| {
            [PerceptReading {
                source: "lamp",
                location_mm: None,
                percept: "state",
                value: if on { "on" } else { "off" },
                match_value: 1.0,
            }]
        };
        for _ in 0..40 {
            leo.perceive(now, &reading(on));
            if leo.advance(now).is_some() {
                on = !on;
                now += 3.0;
                leo.perceive(now, &reading(on));
                leo.action_completed(now);
            }
            now += 1.0;
        }
        let ckpt = leo.export_tasks();
        assert!(!ckpt.tasks.is_empty());
        let goals = checkpoint_goals(&ckpt);
        let first = ckpt.tasks[0].id.0;
        assert!(goals[&first].contains("state"), "{}", goals[&first]);
        // Events saw the first task with a label, and one task the checkpoint
        // does not have.
        let mut seen = BTreeMap::new();
        for (id, label) in [(first, "lamp-on"), (999, "")] {
            seen.insert(
                id,
                progress::TaskSeen {
                    id,
                    labels: if label.is_empty() {
                        vec![]
                    } else {
                        vec![label.into()]
                    },
                    ..progress::TaskSeen::default()
                },
            );
        }
        let merged = merge_tasks(&seen, Some(&ckpt));
        assert_eq!(merged.len(), ckpt.tasks.len() + 1);
        let t = merged.iter().find(|t| t.id == first).unwrap();
        assert_eq!(t.source, "events+checkpoint");
        assert_eq!(t.goal.as_deref(), Some(goals[&first].as_str()));
        assert_eq!(t.labels, ["lamp-on"]);
        let e = merged.iter().find(|t| t.id == 999).unwrap();
        assert_eq!((e.source, e.goal.as_deref()), ("events", None));
        assert!(merge_tasks(&seen, None).iter().all(|t| t.goal.is_none()));
    }
}
