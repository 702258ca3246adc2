//! One run of a graph, from the prefix check to the summary: [`run`].

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::attach::{AttachError, Attachment};
use crate::graph::{self, Condition, Graph, Vars};
use crate::monitor;
use crate::progress::Progress;
use crate::reporter::{describe_with_cause, Reporter};
use crate::summary::{self, RunSummary};
use crate::supervise::{Event, Launch, Output, ShutdownReport, Supervisor};
use crate::{liveness, locate, lock};
use sge_ipc::Stop;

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
    /// `{vicon_port}`: the UDP port of the simulated world's Vicon stream;
    /// 0 (the default) = a free port chosen at start, private to this run
    /// (two graphs on one machine never share it). The robot graph names
    /// the real Vicon's port in its own arguments.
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
    /// Housekeeping at the start: keep this many run folders of each
    /// prefix in the temp folder ([`crate::runs::housekeep`]); `None`
    /// keeps all (`sge run --keep-logs`).
    pub keep_runs: Option<usize>,
}

impl RunOptions {
    /// The defaults: default prefix, a free Vicon port, temp run folder,
    /// binaries next to `sge`, build allowed, progress on, 3 s grace.
    pub fn new(graph: Graph, condition: Condition) -> Self {
        Self {
            graph,
            condition,
            seconds: None,
            prefix: sge_ipc::Prefix::default_text(),
            vicon_port: 0,
            checkpoint: None,
            run_dir: None,
            bin_dir: None,
            build: true,
            progress: true,
            grace: Duration::from_secs(3),
            keep_runs: Some(crate::runs::DEFAULT_KEEP_RUNS),
        }
    }
}

/// Why a run could not start or went wrong.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Bad prefix.
    #[error(transparent)]
    Prefix(#[from] sge_ipc::PrefixError),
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
    NodeList(#[from] sge_ipc::NodeListError),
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
    Spawn(#[from] crate::supervise::SpawnError),
    /// An attachment (a recorder, a live view) could not start.
    #[error("cannot start {name}: {source}")]
    Attach {
        /// The attachment's name.
        name: String,
        /// Its error.
        source: AttachError,
    },
    /// The supervisor's own node failed.
    #[error(transparent)]
    Monitor(#[from] monitor::MonitorError),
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

/// Runs the graph until `opts.seconds` pass, `stop` is triggered, or every
/// process is down for good; see the module docs for the steps.
///
/// # Errors
/// [`RunError`] if the run cannot start (prefix in use, missing binary,
/// spawn failure). Once the processes run, problems (crashes, a failing
/// subscriber) are reported and counted, and the run still ends with a
/// clean shutdown and a [`RunSummary`].
pub fn run(opts: &RunOptions, stop: &Stop) -> Result<RunSummary, RunError> {
    run_attached(opts, stop, &mut [])
}

/// [`run`] with observers attached from above ([`Attachment`]): each is
/// started once the supervisor's node has created the graph's services,
/// told when the processes are about to stop and when they have stopped.
///
/// # Errors
/// As [`run`], and [`RunError::Attach`] if an attachment cannot start.
pub fn run_attached(
    opts: &RunOptions,
    stop: &Stop,
    attachments: &mut [&mut dyn Attachment],
) -> Result<RunSummary, RunError> {
    check_seconds(opts.seconds)?;
    let mut reporter = Reporter {
        on: opts.progress,
        tty: std::io::stderr().is_terminal(),
        line_shown: false,
    };
    let cfg = sge_ipc::config_for(&opts.prefix)?;
    let selected: Vec<&graph::ProcessSpec> = opts.graph.processes_for(opts.condition).collect();

    // 1. No other graph on the prefix; clean up after the dead.
    // Atomic: of two runs started at once on one prefix, one gets the lock.
    let _lock = lock::PrefixLock::acquire(&opts.prefix).map_err(|e| RunError::PrefixInUse {
        prefix: opts.prefix.clone(),
        nodes: e.to_string(),
    })?;
    let mut cleanup = claim_prefix(opts, &cfg, &selected, &mut reporter)?;
    // 2. Binaries, run folder, substitutions.
    let mut plan = plan_launches(opts, &selected)?;
    // 3. Our own node first, then every process.
    let mut monitor = monitor::Monitor::new(&cfg, plan.run_id)?;
    // Recorders and live views: right after the monitor created the
    // services (docs/introspection.md).
    let launches = std::mem::take(&mut plan.launches);
    let started = start_attachments(attachments, &opts.prefix).and_then(|()| {
        start_processes(opts, launches, (&plan.run_dir, plan.run_id), &mut reporter)
    });
    let (mut sup, t0) = match started {
        Ok(s) => s,
        Err(e) => {
            // Nothing of a failed start stays behind: the processes already
            // started are stopped (the supervisor's drop), then our node,
            // the attachments, the dead nodes and the prefix's files go.
            drop(monitor);
            for a in attachments.iter_mut() {
                a.before_shutdown();
                a.after_shutdown();
            }
            clean_up_failed_start(&cfg, &opts.prefix);
            return Err(e);
        }
    };
    // Once the graph runs: the temp folder's old run folders and stale
    // lock files (never delaying the start).
    housekeep(opts, &mut reporter);

    // 4. Supervise.
    let mut progress = Progress::default();
    let mut supervision = Supervision {
        sup: &mut sup,
        monitor: &mut monitor,
        progress: &mut progress,
        reporter: &mut reporter,
        cfg: &cfg,
        stale: &mut cleanup.stale,
        monitor_failed: false,
        run_dir: &plan.run_dir,
        topic_errors: Vec::new(),
        liveness: liveness::Liveness::for_sensors(),
    };
    // A source of the graph is watched from the graph's start, not from its
    // first sample: one that never sends is reported silent too.
    let published: Vec<&str> = selected
        .iter()
        .flat_map(|p| p.publishes.iter().map(|port| port.topic.as_str()))
        .collect();
    supervision.liveness.expect(&published, t0);
    let stopped_by = supervision.until_stop(t0, opts.seconds, stop);
    let monitor_failed = supervision.monitor_failed;
    let topic_errors = std::mem::take(&mut supervision.topic_errors);
    let liveness = supervision.liveness.finish(Instant::now());
    reporter.end_line();

    // 5. Stop.
    if !monitor_failed {
        let _ = monitor.drain(&mut progress);
    }
    let shutdown = shut_down(&mut sup, attachments, &mut reporter, opts, stop, stopped_by);
    let samples: BTreeMap<String, u64> = monitor
        .samples()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    drop(monitor);
    clean_up_after(&cfg, &opts.prefix, &mut cleanup)?;
    let elapsed_s = t0.elapsed().as_secs_f64();

    let ended = Ended {
        stopped_by,
        elapsed_s,
        shutdown,
        samples,
        topic_errors,
        liveness,
    };
    Ok(summarize(opts, &plan, progress, &sup, &cleanup, ended))
}

/// Refuses a `--seconds` that is not a positive, finite number.
/// Keeps the newest `keep_runs` run folders of each prefix and removes
/// stale lock files; what is removed or cannot be is told as an event.
fn housekeep(opts: &RunOptions, reporter: &mut Reporter) {
    let Some(keep) = opts.keep_runs else { return };
    match crate::runs::housekeep(&std::env::temp_dir(), keep) {
        Ok(h) => {
            if !h.folders_removed.is_empty() || !h.locks_removed.is_empty() {
                reporter.event(&format!(
                    "housekeeping: removed {} old run folder(s) and {} stale lock file(s) (keeping {keep} per prefix; --keep-logs keeps all)",
                    h.folders_removed.len(),
                    h.locks_removed.len()
                ));
            }
            for f in h.failures {
                reporter.event(&format!("housekeeping: {f}"));
            }
        }
        Err(e) => reporter.event(&format!("housekeeping: cannot list the temp folder: {e}")),
    }
}

fn check_seconds(seconds: Option<f64>) -> Result<(), RunError> {
    if let Some(s) = seconds {
        if !(s > 0.0 && s.is_finite()) {
            return Err(RunError::Seconds(s));
        }
    }
    Ok(())
}

/// Starts every attachment, in order, on the run's prefix.
fn start_attachments(
    attachments: &mut [&mut dyn Attachment],
    prefix: &str,
) -> Result<(), RunError> {
    for a in attachments.iter_mut() {
        a.start(prefix).map_err(|source| RunError::Attach {
            name: a.name().to_string(),
            source,
        })?;
    }
    Ok(())
}

/// After a start that failed: removes the dead nodes of the prefix and, if
/// nobody of it is alive, its files.
fn clean_up_failed_start(cfg: &iceoryx2::config::Config, prefix: &str) {
    let _ = sge_ipc::remove_stale_nodes(cfg);
    if sge_ipc::list_nodes(cfg).is_ok_and(|v| v.iter().all(|n| !n.alive)) {
        let _ = sge_ipc::remove_prefix_files(prefix);
    }
}

/// Step 3's second half: starts every process of `launches` and reports them;
/// returns the supervisor and the time of the start.
fn start_processes(
    opts: &RunOptions,
    launches: Vec<Launch>,
    (run_dir, run_id): (&Path, u32),
    reporter: &mut Reporter,
) -> Result<(Supervisor, Instant), RunError> {
    // Logs go to files: no ANSI colours (tracing-subscriber honours NO_COLOR).
    let base_env = [
        ("SGE_IOX2_PREFIX".to_string(), opts.prefix.clone()),
        (sge_ipc::RUN_ID_ENV.to_string(), run_id.to_string()),
        ("NO_COLOR".to_string(), "1".to_string()),
    ];
    let t0 = Instant::now();
    let sup = Supervisor::start(launches, &base_env)?;
    let names: Vec<String> = sup.pids().into_iter().map(|(n, _)| n).collect();
    reporter.event(&format!(
        "{} processes started ({}), prefix {}, condition {}, logs in {}",
        names.len(),
        names.join(", "),
        opts.prefix,
        opts.condition.name(),
        run_dir.display()
    ));
    Ok((sup, t0))
}

/// Step 5's shutdown: tells the attachments before and after, and stops
/// every process (a further signal skips the grace period).
fn shut_down(
    sup: &mut Supervisor,
    attachments: &mut [&mut dyn Attachment],
    reporter: &mut Reporter,
    opts: &RunOptions,
    stop: &Stop,
    stopped_by: &str,
) -> ShutdownReport {
    // A recorder ends here, while every publisher is alive: iceoryx2 drops
    // the samples of a publisher that is gone which a subscriber has not
    // taken yet, so a recorder still behind (a loaded machine) would lose the
    // run's last samples if it were stopped after the processes. Its last
    // drain follows the monitor's, so it keeps what the summary counts.
    for a in attachments.iter_mut() {
        a.before_shutdown();
    }
    reporter.event(&format!("stopping ({stopped_by})"));
    // One more signal than the one that stopped us skips the grace period.
    let signals_at_stop = stop.count().min(1);
    let shutdown = sup.shutdown_unless(opts.grace, || stop.count() > signals_at_stop);
    for a in attachments.iter_mut() {
        a.after_shutdown();
    }
    shutdown
}

/// Step 5's cleanup: removes the stale nodes and, if nobody is left, the
/// prefix's files, adding them to `cleanup`.
fn clean_up_after(
    cfg: &iceoryx2::config::Config,
    prefix: &str,
    cleanup: &mut Cleanup,
) -> Result<(), RunError> {
    if let Ok(c) = sge_ipc::remove_stale_nodes(cfg) {
        cleanup.stale += c;
    }
    let nobody_left = sge_ipc::list_nodes(cfg).is_ok_and(|v| v.iter().all(|n| !n.alive));
    if nobody_left {
        cleanup.files_removed += sge_ipc::remove_prefix_files(prefix)?.len();
    }
    Ok(())
}

/// How the run ended: what steps 4 and 5 measured for the summary.
struct Ended {
    stopped_by: &'static str,
    elapsed_s: f64,
    shutdown: ShutdownReport,
    samples: BTreeMap<String, u64>,
    topic_errors: Vec<String>,
    liveness: Vec<liveness::LivenessRecord>,
}

/// The run's summary: the progress counts, the processes' records, and
/// the tasks of the checkpoint file the run left.
fn summarize(
    opts: &RunOptions,
    plan: &LaunchPlan,
    progress: Progress,
    sup: &Supervisor,
    cleanup: &Cleanup,
    ended: Ended,
) -> RunSummary {
    let checkpoint = &plan.checkpoint;
    let ckpt = sge_learner::checkpoint::TaskCheckpoint::load(checkpoint);
    let tasks = summary::merge_tasks(&progress.tasks, ckpt.as_ref().ok());
    let tasks_not_on_disk = summary::tasks_not_on_disk(&progress.tasks, ckpt.as_ref().ok());
    let checkpoints_refused: Vec<String> = summary::refused_checkpoints(checkpoint)
        .into_iter()
        .filter(|f| !plan.refused_before.contains(f))
        .collect();
    RunSummary {
        prefix: opts.prefix.clone(),
        condition: opts.condition.name(),
        elapsed_s: ended.elapsed_s,
        stopped_by: ended.stopped_by,
        actions_executed: progress.actions_executed,
        actions_refused: progress.actions_refused,
        run_id: plan.run_id,
        foreign_statuses: progress.foreign_statuses,
        foreign_learner_events: progress.foreign_learner_events,
        rate_limited: progress.rate_limited,
        longest_failure_streak: progress.longest_failure_streak,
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
        samples: ended.samples,
        samples_note: "samples received by the supervisor's own subscribers (node sge-run); \
                       samples sent before they connected, or dropped from their buffers, are not counted",
        invalid_samples: progress.invalid_samples,
        stale_nodes_removed: cleanup.stale.removed,
        files_removed: cleanup.files_removed,
        shutdown: ended.shutdown,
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
        tasks_not_on_disk,
        topic_errors: ended.topic_errors,
        liveness: ended.liveness,
        checkpoints_refused,
        run_dir: plan.run_dir.display().to_string(),
        vicon_port: plan.vicon_port,
    }
}

/// What the start-up cleanup removed.
struct Cleanup {
    stale: sge_ipc::StaleCleanup,
    files_removed: usize,
}

/// Step 1: refuses the prefix if another graph runs on it (a live `sge-run`
/// node, or a live node named like one of our binaries; observers such as
/// recorders, tests or iox2 may stay), then removes the dead nodes' stale
/// resources and, if nobody is alive, the prefix's leftover files.
fn claim_prefix(
    opts: &RunOptions,
    cfg: &iceoryx2::config::Config,
    selected: &[&graph::ProcessSpec],
    reporter: &mut Reporter,
) -> Result<Cleanup, RunError> {
    let ours = |name: &str| {
        name == monitor::SUPERVISOR_NODE
            || selected.iter().any(|p| {
                Path::new(&p.binary)
                    .file_name()
                    .is_some_and(|b| b.to_string_lossy() == name)
            })
    };
    let rivals: Vec<String> = sge_ipc::list_nodes(cfg)?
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
    let stale = sge_ipc::remove_stale_nodes(cfg)?;
    let anyone_alive = sge_ipc::list_nodes(cfg)?.iter().any(|n| n.alive);
    let files_removed = if anyone_alive {
        0
    } else {
        sge_ipc::remove_prefix_files(&opts.prefix)?.len()
    };
    if stale.removed > 0 || files_removed > 0 {
        reporter.event(&format!(
            "removed {} stale nodes and {files_removed} leftover files of prefix {}",
            stale.removed, opts.prefix
        ));
    }
    Ok(Cleanup {
        stale,
        files_removed,
    })
}

/// What step 2 prepared: every process's launch, and the run's paths.
struct LaunchPlan {
    launches: Vec<Launch>,
    run_dir: PathBuf,
    checkpoint: PathBuf,
    /// Refused checkpoints already there at start (not this run's).
    refused_before: Vec<String>,
    vicon_port: u16,
    /// This run's identity, given to every process as `SGE_RUN_ID`.
    run_id: u32,
    /// `run.lock` of the run folder, held while the run goes on.
    _run_lock: crate::runs::RunDirLock,
}

/// Step 2: finds (or builds) the binaries, makes the run folder, picks the
/// Vicon port and expands every process's arguments and environment.
fn plan_launches(
    opts: &RunOptions,
    selected: &[&graph::ProcessSpec],
) -> Result<LaunchPlan, RunError> {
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
    let run_lock = crate::runs::RunDirLock::acquire(&run_dir, opts.run_dir.is_some())
        .map_err(prepare("locking the run folder"))?;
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
    for p in selected {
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
    Ok(LaunchPlan {
        launches,
        run_dir,
        refused_before: summary::refused_checkpoints(&checkpoint),
        checkpoint,
        vicon_port,
        run_id: sge_ipc::new_run_id(),
        _run_lock: run_lock,
    })
}

/// Step 4's state: the supervisor, the monitor and what they report to.
struct Supervision<'a> {
    sup: &'a mut Supervisor,
    monitor: &'a mut monitor::Monitor,
    progress: &'a mut Progress,
    reporter: &'a mut Reporter,
    cfg: &'a iceoryx2::config::Config,
    stale: &'a mut sge_ipc::StaleCleanup,
    monitor_failed: bool,
    run_dir: &'a Path,
    topic_errors: Vec<String>,
    liveness: liveness::Liveness,
}

impl Supervision<'_> {
    /// Restarts crashed processes per policy (cleaning the dead node's
    /// resources first) and prints the progress line once a second, until
    /// `seconds` pass, `stop` is triggered or every process is down for
    /// good; returns which of these ended it.
    fn until_stop(&mut self, t0: Instant, seconds: Option<f64>, stop: &Stop) -> &'static str {
        let deadline = seconds.map(|s| t0 + Duration::from_secs_f64(s));
        let mut next_line = t0 + Duration::from_secs(1);
        loop {
            if stop.count() > 0 {
                return "signal";
            }
            let now = Instant::now();
            if deadline.is_some_and(|d| now >= d) {
                return "time";
            }
            let events = self.sup.poll(now);
            for e in &events {
                self.reporter.event(&describe_with_cause(e, self.run_dir));
            }
            for e in self.monitor.take_open_errors() {
                self.reporter.event(&format!("cannot open a topic: {e}"));
                self.topic_errors.push(e);
            }
            let crashed = events
                .iter()
                .any(|e| matches!(e, Event::Exited { exit, .. } if !exit.success));
            if crashed {
                if let Ok(c) = sge_ipc::remove_stale_nodes(self.cfg) {
                    *self.stale += c;
                }
            }
            if self.sup.all_down() {
                return "all-exited";
            }
            if !self.monitor_failed {
                if let Err(e) = self.monitor.drain(self.progress) {
                    self.reporter
                        .event(&format!("{e}; progress counts stop here"));
                    self.monitor_failed = true;
                }
                for c in self.liveness.update(&self.monitor.samples(), now) {
                    self.reporter.event(&c.to_string());
                }
                for (topic, n) in self.monitor.take_publisher_deaths() {
                    self.liveness.publisher_died(topic, n);
                }
            }
            if now >= next_line {
                next_line += Duration::from_secs(1);
                self.reporter
                    .progress(&self.progress.line(now.duration_since(t0).as_secs_f64()));
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

#[cfg(test)]
mod tests;
