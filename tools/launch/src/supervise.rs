//! The process supervisor of `sge run`: starts each process in its own
//! process group, restarts crashed ones per policy with exponential backoff,
//! and stops them all without leaving an orphan or a zombie.
//!
//! Knows nothing about iceoryx2: [`Supervisor::poll`] reports exits and
//! restarts as [`Event`]s, and the caller cleans up after crashed nodes.
//!
//! # Stopping
//! [`Supervisor::shutdown`] sends SIGTERM to every child's process group,
//! waits up to the grace period for every group to empty, sends SIGKILL to
//! the groups still there, and reaps every child. Each child also gets
//! `PR_SET_PDEATHSIG = SIGTERM`, so even a SIGKILLed supervisor leaves no
//! service running. Dropping a `Supervisor` without `shutdown` kills and
//! reaps everything at once.
//!
//! # Examples
//!
//! ```
//! use std::time::{Duration, Instant};
//! use sge_launch::graph::{Backoff, RestartPolicy};
//! use sge_launch::supervise::{Launch, Output, Supervisor};
//!
//! let launch = Launch {
//!     name: "sleeper".into(),
//!     program: "/bin/sh".into(),
//!     args: vec!["-c".into(), "exec sleep 30".into()],
//!     env: vec![],
//!     restart: RestartPolicy::OnFailure,
//!     max_restarts: 3,
//!     backoff: Backoff {
//!         base: Duration::from_millis(100),
//!         max: Duration::from_secs(1),
//!         stable_after: Duration::from_secs(10),
//!     },
//!     output: Output::Null,
//! };
//! let mut sup = Supervisor::start(vec![launch], &[]).unwrap();
//! let pid = sup.pids()[0].1.unwrap();
//! assert!(sup.poll(Instant::now()).is_empty()); // still running
//! let report = sup.shutdown(Duration::from_secs(3));
//! assert_eq!(report.terminated, ["sleeper"]);    // SIGTERM was enough
//! // Reaped: the pid no longer exists.
//! assert_eq!(unsafe { libc::kill(pid as i32, 0) }, -1);
//! ```

use std::fs::OpenOptions;
use std::io::Write;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::graph::{Backoff, RestartPolicy};

/// Where a child's stdout and stderr go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Output {
    /// The supervisor's own stdout and stderr.
    Inherit,
    /// Discarded.
    Null,
    /// Appended to this file (both streams; a marker line per start).
    File(PathBuf),
}

/// Everything needed to start (and restart) one process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Launch {
    /// The process's name in the graph.
    pub name: String,
    /// The executable.
    pub program: PathBuf,
    /// Arguments, substitutions applied.
    pub args: Vec<String>,
    /// Extra environment variables for this process.
    pub env: Vec<(String, String)>,
    /// When to restart it.
    pub restart: RestartPolicy,
    /// Restarts allowed in this run.
    pub max_restarts: u32,
    /// Delays between restarts.
    pub backoff: Backoff,
    /// Where its output goes.
    pub output: Output,
}

/// How a process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ExitInfo {
    /// The exit code, if it exited.
    pub code: Option<i32>,
    /// The signal that killed it, if one did.
    pub signal: Option<i32>,
    /// Exit code 0.
    pub success: bool,
}

impl ExitInfo {
    fn of(status: ExitStatus) -> Self {
        Self {
            code: status.code(),
            signal: status.signal(),
            success: status.success(),
        }
    }
}

impl std::fmt::Display for ExitInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.code, self.signal) {
            (Some(c), _) => write!(f, "exit code {c}"),
            (None, Some(9)) => write!(f, "killed by SIGKILL"),
            (None, Some(15)) => write!(f, "killed by SIGTERM"),
            (None, Some(6)) => write!(f, "killed by SIGABRT"),
            (None, Some(11)) => write!(f, "killed by SIGSEGV"),
            (None, Some(s)) => write!(f, "killed by signal {s}"),
            (None, None) => write!(f, "unknown exit"),
        }
    }
}

/// Where one process is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// Running.
    Running,
    /// Exited; will be started again at the given time.
    Backoff(Instant),
    /// Exited and not restarted (policy, or the run is stopping).
    Exited(ExitInfo),
    /// Exited and not restarted because `max_restarts` was used up.
    GaveUp(ExitInfo),
    /// Could not be started again (the spawn itself failed) and
    /// `max_restarts` is used up.
    SpawnFailed,
    /// Was running (or waiting for a restart) until [`Supervisor::shutdown`]
    /// stopped it; the exit status, if it was reaped.
    Stopped(Option<ExitInfo>),
}

/// What [`Supervisor::poll`] observed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Event {
    /// A process exited; `restart_in` is the backoff delay if it will be
    /// started again.
    Exited {
        /// The process.
        name: String,
        /// Its pid.
        pid: u32,
        /// How it ended.
        exit: ExitInfo,
        /// The delay before the restart, `None` if it stays down.
        restart_in: Option<Duration>,
    },
    /// A process was started again.
    Restarted {
        /// The process.
        name: String,
        /// Its new pid.
        pid: u32,
        /// Restarts so far, this one included.
        restarts: u32,
    },
    /// A restart failed at spawn time (counted as a restart).
    RestartFailed {
        /// The process.
        name: String,
        /// What went wrong.
        error: String,
    },
    /// The process used up `max_restarts` and stays down.
    GaveUp {
        /// The process.
        name: String,
    },
}

/// Why the graph could not be started.
#[derive(Debug, thiserror::Error)]
pub enum SpawnError {
    /// The operating system refused to start the process.
    #[error("cannot start {name} ({program}): {source}")]
    Spawn {
        /// The process.
        name: String,
        /// The executable.
        program: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The log file could not be opened.
    #[error("cannot open the log file {path} for {name}: {source}")]
    Log {
        /// The process.
        name: String,
        /// The log file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
}

/// What [`Supervisor::shutdown`] had to do.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct ShutdownReport {
    /// Processes that ended after SIGTERM within the grace period.
    pub terminated: Vec<String>,
    /// Processes (or their groups) that needed SIGKILL.
    pub killed: Vec<String>,
    /// Processes that were already down.
    pub already_down: Vec<String>,
}

/// One process's record for the summary.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ProcessRecord {
    /// The process's name.
    pub name: String,
    /// The executable.
    pub program: String,
    /// Restarts performed.
    pub restarts: u32,
    /// Every exit before the shutdown, in order.
    pub exits: Vec<ExitInfo>,
    /// `running`, `stopped` (running until the shutdown stopped it),
    /// `exited` (ended and not restarted by policy), `gave-up` or
    /// `spawn-failed`.
    pub final_state: &'static str,
    /// Every pid it had, in order.
    pub pids: Vec<u32>,
    /// Its restart policy: a process that `exited` under `on-failure` or
    /// `always` stayed down although it should run.
    pub restart: RestartPolicy,
    /// The last error line of its log when it last ended, if it ended.
    pub cause: Option<String>,
    /// Crash-looping at the end: its last [`CRASH_LOOP_EXITS`] or more starts
    /// each ended before `stable_after`, it has not run that long since,
    /// and it still had restarts left (a port held by another graph, a
    /// device that is not there). A problem of the run.
    pub crash_looping: bool,
}

/// Quick exits in a row that make a process crash-looping (see
/// [`ProcessRecord::crash_looping`]).
pub const CRASH_LOOP_EXITS: u32 = 3;

struct Supervised {
    launch: Launch,
    child: Option<Child>,
    started_at: Instant,
    state: State,
    restarts: u32,
    /// Consecutive quick exits (the backoff exponent).
    streak: u32,
    exits: Vec<ExitInfo>,
    pids: Vec<u32>,
}

/// The running graph's processes.
pub struct Supervisor {
    procs: Vec<Supervised>,
    base_env: Vec<(String, String)>,
    parent: u32,
    /// Stops the groups if the supervisor dies ([`crate::guard`]).
    guard: Option<crate::guard::Guard>,
}

impl std::fmt::Debug for Supervisor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Supervisor")
            .field("pids", &self.pids())
            .finish()
    }
}

#[allow(unsafe_code)] // kill(2)
fn signal_group(pgid: u32, sig: i32) -> bool {
    let Ok(pgid) = i32::try_from(pgid) else {
        return false;
    };
    // SAFETY: kill has no memory-safety preconditions; a negative pid names
    // the process group that the child leads (it was started with
    // process_group(0)).
    unsafe { libc::kill(-pgid, sig) == 0 }
}

/// Whether a process group still has a live member: a process in it that is
/// not a zombie. (`kill(-pgid, 0)` counts zombies too, and orphaned zombies
/// wait for init to reap them, which in some containers takes forever.)
pub fn group_alive(pgid: u32) -> bool {
    if !signal_group(pgid, 0) {
        return false;
    }
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return true; // no /proc: trust kill()
    };
    dir.flatten().any(|e| {
        let Some(pid) = e.file_name().to_str().and_then(|n| n.parse::<u32>().ok()) else {
            return false;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            return false;
        };
        // "pid (comm) state ppid pgrp ..."; comm may contain anything, so
        // split after the last ')'.
        let Some((_, rest)) = stat.rsplit_once(')') else {
            return false;
        };
        let mut f = rest.split_whitespace();
        let state = f.next();
        let pgrp = f.nth(1).and_then(|g| g.parse::<u32>().ok());
        pgrp == Some(pgid) && !matches!(state, Some("Z" | "X"))
    })
}

/// The last line of a process log that says why it ended (an `ERROR` log
/// line, a Rust main's `Error:`, a panic), cut to 300 bytes; read from the last
/// 64 KiB of the file.
pub fn log_cause(log: &std::path::Path) -> Option<String> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(log).ok()?;
    let len = f.metadata().ok()?.len();
    f.seek(SeekFrom::Start(len.saturating_sub(64 << 10))).ok()?;
    let mut buf = Vec::new();
    f.read_to_end(&mut buf).ok()?;
    let text = String::from_utf8_lossy(&buf);
    let line = text
        .lines()
        .rev()
        .find(|l| l.contains("ERROR") || l.starts_with("Error:") || l.contains("panicked at"))?;
    let line = line.trim();
    let mut end = line.len().min(300);
    while !line.is_char_boundary(end) {
        end -= 1;
    }
    Some(line[..end].to_owned())
}

impl Supervisor {
    /// Starts every process, in order. `base_env` goes to every child (e.g.
    /// `SGE_IOX2_PREFIX`), then each process's own `env`.
    ///
    /// # Errors
    /// [`SpawnError`] if a process cannot be started; the ones already
    /// started are stopped and reaped before this returns.
    pub fn start(launches: Vec<Launch>, base_env: &[(String, String)]) -> Result<Self, SpawnError> {
        let mut sup = Self {
            procs: Vec::with_capacity(launches.len()),
            base_env: base_env.to_vec(),
            parent: std::process::id(),
            guard: match crate::guard::Guard::start() {
                Ok(g) => Some(g),
                Err(e) => {
                    eprintln!(
                        "sge run: cannot start the group guard ({e}); if sge run is killed, \
                         processes started by the graph's processes may stay behind"
                    );
                    None
                }
            },
        };
        for launch in launches {
            let child = sup.spawn(&launch, 0)?; // on error, Drop stops the others
            let pid = child.id();
            if let Some(g) = &mut sup.guard {
                g.watch(pid);
            }
            sup.procs.push(Supervised {
                launch,
                child: Some(child),
                started_at: Instant::now(),
                state: State::Running,
                restarts: 0,
                streak: 0,
                exits: Vec::new(),
                pids: vec![pid],
            });
        }
        Ok(sup)
    }

    fn spawn(&self, launch: &Launch, restart: u32) -> Result<Child, SpawnError> {
        let mut cmd = Command::new(&launch.program);
        cmd.args(&launch.args)
            .envs(self.base_env.iter().map(|(k, v)| (k, v)))
            .envs(launch.env.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::null())
            // Its own process group: a terminal's Ctrl-C reaches only us, and
            // we stop the child (and anything it started) as one group.
            .process_group(0);
        match &launch.output {
            Output::Inherit => {}
            Output::Null => {
                cmd.stdout(Stdio::null()).stderr(Stdio::null());
            }
            Output::File(path) => {
                let log_err = |source| SpawnError::Log {
                    name: launch.name.clone(),
                    path: path.display().to_string(),
                    source,
                };
                let mut file = OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(path)
                    .map_err(log_err)?;
                let _ = writeln!(
                    file,
                    "--- sge run: starting {} (start {}) ---",
                    launch.name,
                    restart + 1
                );
                let err = file.try_clone().map_err(log_err)?;
                cmd.stdout(file).stderr(err);
            }
        }
        let parent = self.parent;
        // Real-time settings of the graph (crate::deploy::rt), applied in the
        // child before exec so that every thread inherits them.
        let rt =
            crate::deploy::rt::ChildRt::from_env(&launch.env).map_err(|e| SpawnError::Spawn {
                name: launch.name.clone(),
                program: launch.program.display().to_string(),
                source: std::io::Error::other(e),
            })?;
        #[allow(unsafe_code)] // pre_exec: PR_SET_PDEATHSIG in the child
        // SAFETY: the closure runs in the forked child before exec and calls
        // only async-signal-safe functions (prctl, getppid, _exit,
        // sched_setaffinity, sched_setscheduler).
        unsafe {
            cmd.pre_exec(move || {
                // The supervisor's own iceoryx2 files and sockets (opened
                // without O_CLOEXEC) must not live on in the child: its node
                // would look alive after its death.
                crate::fds::cloexec_above_stdio();
                // If the supervisor dies (even by SIGKILL), the child gets
                // SIGTERM and shuts down like on Ctrl-C.
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                // The supervisor may have died before the prctl.
                if libc::getppid() as u32 != parent {
                    libc::_exit(0);
                }
                rt.apply()
            });
        }
        cmd.spawn().map_err(|source| SpawnError::Spawn {
            name: launch.name.clone(),
            program: launch.program.display().to_string(),
            source,
        })
    }

    /// Checks every child: records exits, schedules restarts per policy and
    /// performs the ones whose backoff has passed. Call it a few times a
    /// second.
    pub fn poll(&mut self, now: Instant) -> Vec<Event> {
        let mut events = Vec::new();
        for i in 0..self.procs.len() {
            let p = &mut self.procs[i];
            let status = match (p.state, p.child.as_mut()) {
                (State::Running, Some(child)) => match child.try_wait() {
                    Ok(Some(status)) => Some(ExitInfo::of(status)),
                    Ok(None) => None,
                    // ECHILD cannot happen for our own child; treat as gone.
                    Err(_) => Some(ExitInfo {
                        code: None,
                        signal: None,
                        success: false,
                    }),
                },
                _ => None,
            };
            if let Some(exit) = status {
                let p = &mut self.procs[i];
                let pid = p.child.take().map_or(0, |c| c.id());
                // Anything the child left in its group goes with it.
                signal_group(pid, libc::SIGKILL);
                p.exits.push(exit);
                let wants = p.launch.restart.restarts_after(exit.success);
                let restart_in = if !wants {
                    p.state = State::Exited(exit);
                    None
                } else if p.restarts >= p.launch.max_restarts {
                    p.state = State::GaveUp(exit);
                    None
                } else {
                    let ran = now.saturating_duration_since(p.started_at);
                    p.streak = if ran >= p.launch.backoff.stable_after {
                        1
                    } else {
                        p.streak + 1
                    };
                    let delay = p.launch.backoff.delay(p.streak);
                    p.state = State::Backoff(now + delay);
                    Some(delay)
                };
                events.push(Event::Exited {
                    name: p.launch.name.clone(),
                    pid,
                    exit,
                    restart_in,
                });
                if matches!(p.state, State::GaveUp(_)) {
                    events.push(Event::GaveUp {
                        name: p.launch.name.clone(),
                    });
                }
            }
            if let State::Backoff(at) = self.procs[i].state {
                if now >= at {
                    self.restart(i, now, &mut events);
                }
            }
        }
        events
    }

    fn restart(&mut self, i: usize, now: Instant, events: &mut Vec<Event>) {
        let restarts = self.procs[i].restarts + 1;
        let result = self.spawn(&self.procs[i].launch, restarts);
        let p = &mut self.procs[i];
        p.restarts = restarts;
        match result {
            Ok(child) => {
                let pid = child.id();
                if let Some(g) = &mut self.guard {
                    g.watch(pid);
                }
                p.child = Some(child);
                p.pids.push(pid);
                p.started_at = now;
                p.state = State::Running;
                events.push(Event::Restarted {
                    name: p.launch.name.clone(),
                    pid,
                    restarts,
                });
            }
            Err(e) => {
                events.push(Event::RestartFailed {
                    name: p.launch.name.clone(),
                    error: e.to_string(),
                });
                if p.restarts >= p.launch.max_restarts {
                    p.state = State::SpawnFailed;
                    events.push(Event::GaveUp {
                        name: p.launch.name.clone(),
                    });
                } else {
                    p.streak += 1;
                    p.state = State::Backoff(now + p.launch.backoff.delay(p.streak));
                }
            }
        }
    }

    /// Each process's name and current pid (`None` while it is down).
    pub fn pids(&self) -> Vec<(String, Option<u32>)> {
        self.procs
            .iter()
            .map(|p| (p.launch.name.clone(), p.child.as_ref().map(Child::id)))
            .collect()
    }

    /// Each process's name and state.
    pub fn states(&self) -> Vec<(String, State)> {
        self.procs
            .iter()
            .map(|p| (p.launch.name.clone(), p.state))
            .collect()
    }

    /// Restarts per process, in graph order.
    pub fn restarts(&self) -> Vec<(String, u32)> {
        self.procs
            .iter()
            .map(|p| (p.launch.name.clone(), p.restarts))
            .collect()
    }

    /// `true` when no process runs or waits for a restart.
    pub fn all_down(&self) -> bool {
        self.procs
            .iter()
            .all(|p| !matches!(p.state, State::Running | State::Backoff(_)))
    }

    /// The summary record of every process.
    pub fn records(&self) -> Vec<ProcessRecord> {
        self.procs
            .iter()
            .map(|p| ProcessRecord {
                name: p.launch.name.clone(),
                program: p.launch.program.display().to_string(),
                restarts: p.restarts,
                exits: p.exits.clone(),
                final_state: match p.state {
                    State::Running | State::Backoff(_) => "running",
                    State::Stopped(_) => "stopped",
                    State::Exited(_) => "exited",
                    State::GaveUp(_) => "gave-up",
                    State::SpawnFailed => "spawn-failed",
                },
                pids: p.pids.clone(),
                restart: p.launch.restart,
                cause: match (&p.launch.output, p.exits.is_empty()) {
                    (Output::File(log), false) => log_cause(log),
                    _ => None,
                },
                crash_looping: p.streak >= CRASH_LOOP_EXITS
                    && match p.state {
                        State::Running | State::Stopped(_) => {
                            p.started_at.elapsed() < p.launch.backoff.stable_after
                        }
                        State::Backoff(_) => true,
                        // Down for good: a problem of its own ("stayed down").
                        State::Exited(_) | State::GaveUp(_) | State::SpawnFailed => false,
                    },
            })
            .collect()
    }

    /// Stops every process: SIGTERM to each process group, up to `grace` for
    /// all groups to empty, SIGKILL to the rest, then reaps every child. No
    /// restart happens after this is called.
    pub fn shutdown(&mut self, grace: Duration) -> ShutdownReport {
        self.shutdown_unless(grace, || false)
    }

    /// [`Supervisor::shutdown`], but the grace period ends early as soon as
    /// `hurry()` returns `true` (e.g. a second Ctrl-C).
    pub fn shutdown_unless(&mut self, grace: Duration, hurry: impl Fn() -> bool) -> ShutdownReport {
        let mut report = ShutdownReport::default();
        // Pending restarts are cancelled.
        for p in &mut self.procs {
            if let State::Backoff(_) = p.state {
                p.state = State::Stopped(None);
            }
        }
        let mut live: Vec<usize> = Vec::new();
        for (i, p) in self.procs.iter().enumerate() {
            match &p.child {
                Some(c) => {
                    signal_group(c.id(), libc::SIGTERM);
                    live.push(i);
                }
                None => report.already_down.push(p.launch.name.clone()),
            }
        }
        // pgid of each live child; the group may outlive its leader.
        let groups: Vec<(usize, u32)> = live
            .iter()
            .filter_map(|&i| self.procs[i].child.as_ref().map(|c| (i, c.id())))
            .collect();
        let deadline = Instant::now() + grace;
        loop {
            for &(i, _) in &groups {
                let p = &mut self.procs[i];
                if let Some(child) = p.child.as_mut() {
                    if let Ok(Some(status)) = child.try_wait() {
                        p.child = None;
                        p.state = State::Stopped(Some(ExitInfo::of(status)));
                    }
                }
            }
            let remaining = groups
                .iter()
                .any(|&(i, pgid)| self.procs[i].child.is_some() || group_alive(pgid));
            if !remaining || Instant::now() >= deadline || hurry() {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        for &(i, pgid) in &groups {
            let p = &mut self.procs[i];
            let needed_kill = p.child.is_some() || group_alive(pgid);
            if needed_kill {
                signal_group(pgid, libc::SIGKILL);
                report.killed.push(p.launch.name.clone());
            } else {
                report.terminated.push(p.launch.name.clone());
            }
            if let Some(mut child) = p.child.take() {
                // After SIGKILL this returns promptly; it reaps the zombie.
                let _ = child.kill();
                p.state = State::Stopped(child.wait().ok().map(ExitInfo::of));
            }
        }
        // Killed grandchildren are reaped by init, a moment later: wait for
        // their groups to empty (at most 1 s; SIGKILL cannot be refused).
        let end = Instant::now() + Duration::from_secs(1);
        while groups.iter().any(|&(_, g)| group_alive(g)) && Instant::now() < end {
            std::thread::sleep(Duration::from_millis(5));
        }
        if let Some(g) = &mut self.guard {
            g.release();
        }
        report
    }
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        if self.procs.iter().any(|p| p.child.is_some()) {
            self.shutdown(Duration::ZERO);
        }
    }
}

#[cfg(test)]
mod tests;
