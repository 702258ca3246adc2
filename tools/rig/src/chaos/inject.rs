//! The chaos run itself: start `sge run`, inject the faults, watch the
//! motor, stop, check (see the parent module).

use std::path::{Path, PathBuf};
use std::process::{Child, ExitStatus};
use std::time::{Duration, Instant};

use crate::error::{RigError, Step};

use iceoryx2::prelude::Config;
use sge_ipc::{topic, Subscriber};
use sge_types::{MotorState, MotorStatus, RejectReason};

use super::{is_stop, p99, services, spawn, ChaosArgs, ChaosReport, FaultKind, FaultRecord, Rng};

type Result<T, E = RigError> = std::result::Result<T, E>;

/// The motor's heartbeat timeout in the default graph, ms.
const MOTOR_TIMEOUT_MS: f64 = 1000.0;

/// `(pid, comm)` of the live children of `ppid` (Linux `/proc`).
fn children(ppid: u32) -> Vec<(u32, String)> {
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    dir.flatten()
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .filter_map(|pid| {
            let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
            let open = stat.find('(')?;
            let (head, rest) = stat.rsplit_once(')')?;
            let comm = head.get(open + 1..)?.to_owned();
            let mut f = rest.split_whitespace();
            let state = f.next()?;
            let pp: u32 = f.next()?.parse().ok()?;
            (pp == ppid && state != "Z" && state != "X").then_some((pid, comm))
        })
        .collect()
}

fn is_live(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            s.rsplit_once(')')
                .map(|(_, r)| r.trim_start().starts_with(['Z', 'X']))
        })
        .is_some_and(|zombie| !zombie)
}

/// Processes (not us) whose command line names `prefix`.
fn naming(prefix: &str) -> Vec<u32> {
    let me = std::process::id();
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    dir.flatten()
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .filter(|&pid| pid != me && is_live(pid))
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .is_ok_and(|c| String::from_utf8_lossy(&c).contains(prefix))
        })
        .collect()
}

#[allow(unsafe_code)] // kill(2)
fn signal(pid: u32, sig: i32) -> bool {
    // SAFETY: kill has no memory-safety preconditions.
    i32::try_from(pid).is_ok_and(|p| unsafe { libc::kill(p, sig) == 0 })
}

/// A measurement of the motor's stop after a core fault mid-action.
struct PendingStop {
    seq: u64,
    at: Instant,
    /// The core stays down past the motor's timeout: it must stop.
    must_stop: bool,
}

/// What chaos sees of the motor.
struct MotorWatch {
    status: Subscriber<MotorStatus>,
    executing: Option<u64>,
    pending: Option<PendingStop>,
    stops_ms: Vec<f64>,
    late: usize,
    completed: u64,
}

impl MotorWatch {
    /// Watches the motor's status on `status`.
    fn new(status: Subscriber<MotorStatus>) -> Self {
        Self {
            status,
            executing: None,
            pending: None,
            stops_ms: Vec::new(),
            late: 0,
            completed: 0,
        }
    }

    fn pump(&mut self) {
        let (mut executing, mut pending) = (self.executing, self.pending.take());
        let (mut stops, mut completed) = (Vec::new(), 0);
        let _ = self.status.drain(|_, s| {
            let (Ok(state), reason) = (s.state(), s.reject_reason().unwrap_or(RejectReason::None))
            else {
                return;
            };
            match state {
                MotorState::Accepted | MotorState::Executing => executing = Some(s.command_seq),
                _ => {
                    if state == MotorState::Completed {
                        completed += 1;
                    }
                    if executing == Some(s.command_seq) {
                        executing = None;
                    }
                    if let Some(p) = &pending {
                        if p.seq == s.command_seq {
                            if is_stop(state, reason) {
                                stops.push(p.at.elapsed().as_secs_f64() * 1e3);
                            }
                            pending = None;
                        }
                    }
                }
            }
        });
        self.stops_ms.extend(stops);
        self.completed += completed;
        self.executing = executing;
        if let Some(p) = &pending {
            let limit = Duration::from_secs_f64((MOTOR_TIMEOUT_MS + 500.0) / 1e3);
            if p.at.elapsed() > limit {
                if p.must_stop {
                    self.late += 1;
                }
                pending = None;
            }
        }
        self.pending = pending;
    }

    /// The core is hit now: measure the motor's stop if it executes.
    fn core_hit(&mut self, must_stop: bool) -> bool {
        self.pump();
        match self.executing {
            Some(seq) => {
                self.pending = Some(PendingStop {
                    seq,
                    at: Instant::now(),
                    must_stop,
                });
                true
            }
            None => false,
        }
    }

    /// Pumps until the motor executes a command (at most `max`).
    fn wait_executing(&mut self, max: Duration) {
        let end = Instant::now() + max;
        self.pump();
        while self.executing.is_none() && Instant::now() < end {
            std::thread::sleep(Duration::from_millis(5));
            self.pump();
        }
    }

    /// Pumps until the motor completes a first action (at most `max`).
    fn wait_first_completed(&mut self, max: Duration) {
        let first = Instant::now() + max;
        while self.completed == 0 && Instant::now() < first {
            self.watch_for(Duration::from_millis(50));
        }
    }

    /// Pumps for `d`.
    fn watch_for(&mut self, d: Duration) {
        let end = Instant::now() + d;
        while Instant::now() < end {
            self.pump();
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

struct Ctx<'a> {
    run_pid: u32,
    sge: &'a Path,
    prefix: &'a str,
    dir: &'a Path,
    ckpt_dir: &'a Path,
    motor: MotorWatch,
    rng: Rng,
    /// The graph's services, as `comm` names.
    services: Vec<String>,
    kills: std::collections::BTreeMap<String, u32>,
    recovery_ms: Vec<f64>,
    mocks: u32,
}

impl Ctx<'_> {
    fn find(&self, comm: &str) -> Option<u32> {
        children(self.run_pid)
            .into_iter()
            .find(|(_, c)| c == comm)
            .map(|(p, _)| p)
    }

    fn mock(&mut self, topic: &str, extra: &[&str]) -> (bool, String) {
        self.mocks += 1;
        let log = self.dir.join(format!("mock-{}.log", self.mocks));
        let mut args: Vec<String> = ["mock", "topic", topic, "--prefix", self.prefix]
            .iter()
            .map(|s| s.to_string())
            .collect();
        args.extend(extra.iter().map(|s| s.to_string()));
        let mut child: Child = match spawn(self.sge, &args, &log) {
            Ok(c) => c,
            Err(e) => return (false, e.to_string()),
        };
        let end = Instant::now() + Duration::from_secs(30);
        let status = loop {
            self.motor.pump();
            if let Ok(Some(st)) = child.try_wait() {
                break Some(st);
            }
            if Instant::now() > end {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let out = std::fs::read_to_string(&log).unwrap_or_default();
        let line = out.lines().last().unwrap_or("").to_owned();
        (status.is_some_and(|s| s.success()), line)
    }

    /// Injects the faults of `order` evenly spaced with jitter over
    /// `seconds`, watching the motor until the end; returns the records.
    fn inject_all(&mut self, order: &[FaultKind], count: usize, seconds: f64) -> Vec<FaultRecord> {
        let interval = seconds / (count as f64 + 1.0);
        let t0 = Instant::now();
        let mut faults = Vec::with_capacity(count);
        for (i, kind) in order.iter().enumerate() {
            let jitter = self.rng.range_f64(-0.3, 0.3) * interval;
            let due = t0 + Duration::from_secs_f64(((i as f64 + 1.0) * interval + jitter).max(0.0));
            while Instant::now() < due {
                self.motor.watch_for(Duration::from_millis(20));
            }
            let at_s = t0.elapsed().as_secs_f64();
            let (target, injected, note) = self.inject(*kind);
            eprintln!(
                "sge chaos: [{at_s:>6.1}s] {} {target}: {}{note}",
                kind.name(),
                if injected { "" } else { "NOT INJECTED: " }
            );
            faults.push(FaultRecord {
                at_s,
                kind: *kind,
                target,
                injected,
                note,
            });
        }
        let end = t0 + Duration::from_secs_f64(seconds);
        while Instant::now() < end {
            self.motor.watch_for(Duration::from_millis(20));
        }
        faults
    }

    /// Injects one fault of `kind`: (target, injected, note).
    fn inject(&mut self, kind: FaultKind) -> (String, bool, String) {
        match kind {
            FaultKind::Kill => self.inject_kill(),
            FaultKind::Stop | FaultKind::Silent => self.inject_freeze(kind),
            FaultKind::Flood => self.inject_flood(),
            FaultKind::Garbage => self.inject_garbage(),
            FaultKind::Disk => self.inject_disk(),
        }
    }

    /// The service a kill hits: a third of the kills hit the core
    /// mid-action, the rest a service killed fewer than 4 times.
    fn kill_target(&mut self) -> String {
        let candidates: Vec<String> = self
            .services
            .iter()
            .filter(|s| self.kills.get(*s).copied().unwrap_or(0) < 4)
            .cloned()
            .collect();
        // A third of the kills hit the core mid-action.
        if candidates.iter().any(|c| c == "sge-core") && self.rng.below(3) == 0 {
            self.motor.wait_executing(Duration::from_secs(5));
            "sge-core".to_string()
        } else {
            candidates[self.rng.below(candidates.len())].clone()
        }
    }

    /// `kill`: SIGKILL of a service, then the time until it runs again.
    fn inject_kill(&mut self) -> (String, bool, String) {
        let target = self.kill_target();
        let target = target.as_str();
        let Some(pid) = self.find(target) else {
            return (target.into(), false, "not running".into());
        };
        let measuring = target == "sge-core" && self.motor.core_hit(false);
        if !signal(pid, libc::SIGKILL) {
            return (target.into(), false, "kill failed".into());
        }
        *self.kills.entry(target.to_string()).or_default() += 1;
        let mut note = self.wait_restart(target, pid);
        if measuring {
            note.push_str("; motor was executing");
        }
        (target.into(), true, note)
    }

    /// Waits (at most 30 s) for `target` to run again as a process other
    /// than `pid`, recording the recovery; the note says how it went.
    fn wait_restart(&mut self, target: &str, pid: u32) -> String {
        let t0 = Instant::now();
        let end = t0 + Duration::from_secs(30);
        let mut note = String::from("not back in 30 s");
        while Instant::now() < end {
            self.motor.pump();
            if self.find(target).is_some_and(|p| p != pid) {
                let ms = t0.elapsed().as_secs_f64() * 1e3;
                self.recovery_ms.push(ms);
                note = format!("back after {ms:.0} ms");
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        note
    }

    /// The process a freeze hits and for how long, s: `stop` hits a
    /// random service (half the time the core mid-action) for 1.5–2.5 s,
    /// `silent` a sensor source for 3 s.
    fn freeze_target(&mut self, kind: FaultKind) -> (String, f64) {
        if kind == FaultKind::Stop {
            // Half the freezes hit the core mid-action: the
            // motor's stop is measured then.
            let core = self.rng.below(2) == 0;
            if core {
                self.motor.wait_executing(Duration::from_secs(5));
            }
            (
                if core {
                    "sge-core".to_string()
                } else {
                    self.services[self.rng.below(self.services.len())].clone()
                },
                self.rng.range_f64(1.5, 2.5),
            )
        } else {
            (
                ["sge-vicon", "sge-camera"][self.rng.below(2)].to_string(),
                3.0,
            )
        }
    }

    /// `stop` and `silent`: SIGSTOP of a process, SIGCONT after the hold.
    fn inject_freeze(&mut self, kind: FaultKind) -> (String, bool, String) {
        let (target, hold) = self.freeze_target(kind);
        let target = target.as_str();
        let Some(pid) = self.find(target) else {
            return (target.into(), false, "not running".into());
        };
        // Frozen past the motor's 1 s timeout: it must stop.
        let measuring = target == "sge-core" && self.motor.core_hit(true);
        if !signal(pid, libc::SIGSTOP) {
            return (target.into(), false, "SIGSTOP failed".into());
        }
        self.motor.watch_for(Duration::from_secs_f64(hold));
        signal(pid, libc::SIGCONT);
        let mut note = format!("frozen {hold:.1} s");
        if measuring {
            note.push_str("; motor was executing");
        }
        (target.into(), true, note)
    }

    /// `flood`: a mock flooding a sensor topic at 10× or 100× for 2 s.
    fn inject_flood(&mut self) -> (String, bool, String) {
        let topics = ["sge/mocap/frame", "sge/sim/sound", "sge/speech/text"];
        let t = topics[self.rng.below(topics.len())];
        let x = ["10", "100"][self.rng.below(2)];
        let (ok, line) = self.mock(t, &["--behavior", "flood", "--rate-x", x, "--seconds", "2"]);
        (format!("{t} ×{x}"), ok, line)
    }

    /// `garbage`: a mock sending invalid samples on a topic for 2 s.
    fn inject_garbage(&mut self) -> (String, bool, String) {
        let topics = [
            "sge/mocap/frame",
            "sge/camera/detections",
            "sge/sim/sound",
            "sge/speech/text",
            "sge/speech/utterance",
        ];
        let t = topics[self.rng.below(topics.len())];
        let (ok, line) = self.mock(t, &["--behavior", "garbage", "--seconds", "2"]);
        (t.into(), ok, line)
    }

    /// `disk`: the checkpoint folder renamed away for 3 s.
    fn inject_disk(&mut self) -> (String, bool, String) {
        let away = self.ckpt_dir.with_extension("away");
        if std::fs::rename(self.ckpt_dir, &away).is_err() {
            return ("checkpoint folder".into(), false, "rename failed".into());
        }
        self.motor.watch_for(Duration::from_secs(3));
        let back = std::fs::rename(&away, self.ckpt_dir).is_ok();
        (
            "checkpoint folder".into(),
            true,
            if back {
                "gone for 3 s".into()
            } else {
                "could not be put back".into()
            },
        )
    }
}

/// The run's folder (logs, checkpoint, summary) and its iceoryx2 prefix.
struct Folder {
    prefix: String,
    dir: PathBuf,
    /// The checkpoint folder (renamed away by `disk`).
    ckpt_dir: PathBuf,
    ckpt: PathBuf,
    run_dir: PathBuf,
    /// `sge run --json`: the run's summary.
    json: PathBuf,
}

impl Folder {
    /// A fresh folder and prefix named after this process.
    fn create() -> Result<Self> {
        let pid = std::process::id();
        let prefix = format!("sge_chaos_{pid}_");
        let dir = std::env::temp_dir().join(format!("sge-chaos-{pid}"));
        let _ = std::fs::remove_dir_all(&dir);
        let ckpt_dir = dir.join("ckpt");
        std::fs::create_dir_all(&ckpt_dir).step(format!("creating {}", ckpt_dir.display()))?;
        let ckpt = ckpt_dir.join("core.ckpt");
        let run_dir = dir.join("run");
        let json = dir.join("run.json");
        Ok(Self {
            prefix,
            dir,
            ckpt_dir,
            ckpt,
            run_dir,
            json,
        })
    }

    /// The log of `sge run`.
    fn run_log(&self) -> PathBuf {
        self.dir.join("run.log")
    }

    /// The arguments of `sge run`: a GUIDE run on the prefix, into the folder.
    fn run_args(&self, bin_dir: Option<&Path>) -> Vec<String> {
        let path = |p: &Path| p.display().to_string();
        let mut run_args: Vec<String> = [
            "run",
            "--condition",
            "guide",
            "--prefix",
            &self.prefix,
            "--checkpoint",
            &path(&self.ckpt),
            "--json",
            &path(&self.json),
            "--run-dir",
            &path(&self.run_dir),
            "--vicon-port",
            "0",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        if let Some(b) = bin_dir {
            run_args.extend(["--bin-dir".into(), path(b), "--no-build".into()]);
        }
        run_args
    }
}

/// Waits (at most 600 s) until `sge run` has every service of the graph
/// up; returns the services.
fn wait_for_graph(run: &mut Child, run_pid: u32, log: &Path) -> Result<Vec<String>> {
    let up = Instant::now() + Duration::from_secs(600);
    let services = services()?;
    while children(run_pid).len() < services.len() {
        if let Ok(Some(st)) = run.try_wait() {
            return Err(RigError::Failed(format!(
                "sge run ended at start ({st}); see {}",
                log.display()
            )));
        }
        if Instant::now() > up {
            let _ = run.kill();
            return Err(RigError::Failed(format!(
                "the graph did not come up in 600 s; see {}",
                log.display()
            )));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(services)
}

/// The schedule: `count` faults, the kinds in shuffled rounds.
fn schedule(rng: &mut Rng, kinds: &[FaultKind], count: usize) -> Vec<FaultKind> {
    let mut order = Vec::with_capacity(count);
    while order.len() < count {
        let mut round = kinds.to_vec();
        for i in (1..round.len()).rev() {
            round.swap(i, rng.below(i + 1));
        }
        order.extend(round);
    }
    order.truncate(count);
    order
}

/// Stops the run (SIGTERM, SIGKILL after 60 s), watching the motor;
/// returns its exit status.
fn stop_run(run: &mut Child, run_pid: u32, motor: &mut MotorWatch) -> Option<ExitStatus> {
    signal(run_pid, libc::SIGTERM);
    let stop_end = Instant::now() + Duration::from_secs(60);
    let exit = loop {
        motor.pump();
        if let Ok(Some(st)) = run.try_wait() {
            break Some(st);
        }
        if Instant::now() > stop_end {
            let _ = run.kill();
            break run.wait().ok();
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    motor.pump();
    exit
}

/// What chaos measured during the run.
struct Measured {
    faults: Vec<FaultRecord>,
    stops_ms: Vec<f64>,
    late: usize,
    recovery_ms: Vec<f64>,
    exit: Option<ExitStatus>,
}

/// What the run left behind and said, read after it stopped.
struct Aftermath {
    /// The run's summary (`Null` if it wrote none).
    summary: serde_json::Value,
    orphans: usize,
    leftover: usize,
    run_problems: Vec<String>,
}

/// A JSON array's items (none if it is not an array).
fn json_array(v: &serde_json::Value) -> Vec<serde_json::Value> {
    v.as_array().cloned().unwrap_or_default()
}

/// A JSON unsigned number (0 if it is not one).
fn json_u64(v: &serde_json::Value) -> u64 {
    v.as_u64().unwrap_or(0)
}

/// The run's summary, `Null` if it is missing or does not parse.
fn read_summary(json: &Path) -> serde_json::Value {
    std::fs::read_to_string(json)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(serde_json::Value::Null)
}

/// Processes left over: every pid of the summary still live, and any
/// process naming the prefix.
fn find_orphans(summary: &serde_json::Value, prefix: &str) -> Vec<u32> {
    let procs = json_array(&summary["processes"]);
    let mut orphans: Vec<u32> = procs
        .iter()
        .flat_map(|p| json_array(&p["pids"]))
        .filter_map(|p| p.as_u64().and_then(|p| u32::try_from(p).ok()))
        .filter(|&p| is_live(p))
        .collect();
    for p in naming(prefix) {
        if !orphans.contains(&p) {
            orphans.push(p);
        }
    }
    orphans
}

/// Runs the standard cleanup of the prefix; returns the files it could not
/// remove (then removes every file of the prefix).
fn leftover_files(cfg: &Config, prefix: &str) -> Vec<PathBuf> {
    // The standard cleanup; what it cannot remove is left over. (iceoryx2
    // keeps one `…_node.<version>.global_mgmt` file per prefix even after a
    // clean exit, docs IPC-NOTES: not a leftover of a process.)
    let _ = sge_ipc::remove_stale_nodes(cfg);
    let leftover: Vec<PathBuf> = sge_ipc::prefix_files(prefix)
        .into_iter()
        .filter(|p| !p.to_string_lossy().ends_with(".global_mgmt"))
        .collect();
    if !leftover.is_empty() {
        eprintln!("sge chaos: left over after the cleanup: {leftover:?}");
    }
    let _ = sge_ipc::remove_prefix_files(prefix);
    leftover
}

/// The `PROBLEM: ` lines of the run's log.
fn run_problems(log: &Path) -> Vec<String> {
    let run_log = std::fs::read_to_string(log).unwrap_or_default();
    run_log
        .lines()
        .filter_map(|l| l.strip_prefix("PROBLEM: "))
        .map(str::to_owned)
        .collect()
}

/// Reads what the run left: its summary, orphans, leftover files, problems.
fn aftermath(folder: &Folder, cfg: &Config) -> Aftermath {
    let summary = read_summary(&folder.json);
    let orphans = find_orphans(&summary, &folder.prefix).len();
    let leftover = leftover_files(cfg, &folder.prefix).len();
    let run_problems = run_problems(&folder.run_log());
    Aftermath {
        summary,
        orphans,
        leftover,
        run_problems,
    }
}

/// The report (not yet judged: `passed` is false).
fn report(
    args: &ChaosArgs,
    t_start: Instant,
    dir: &Path,
    m: Measured,
    a: Aftermath,
) -> ChaosReport {
    let Measured {
        faults,
        stops_ms,
        late,
        recovery_ms,
        exit,
    } = m;
    let summary = &a.summary;
    let mut by_kind = std::collections::BTreeMap::new();
    for f in faults.iter().filter(|f| f.injected) {
        *by_kind.entry(f.kind.name()).or_insert(0) += 1;
    }
    let injected = faults.iter().filter(|f| f.injected).count();
    let tasks_lost = if summary.is_null() {
        usize::MAX
    } else {
        json_array(&summary["tasks_not_on_disk"]).len()
    };
    ChaosReport {
        seed: args.seed,
        seconds: args.seconds,
        elapsed_s: t_start.elapsed().as_secs_f64(),
        faults_injected: injected,
        faults_by_kind: by_kind,
        faults_refused: faults.len() - injected,
        tasks_lost,
        tasks_final: json_array(&summary["tasks"]).len(),
        orphans: a.orphans,
        leftover_shm: a.leftover,
        motor_stop_ms_p99: p99(&stops_ms),
        motor_stop_ms: stops_ms,
        motor_stop_deadline_ms: MOTOR_TIMEOUT_MS,
        motor_stop_late: late,
        restarts: json_array(&summary["processes"])
            .iter()
            .map(|p| json_u64(&p["restarts"]))
            .sum(),
        recovery_ms_p99: p99(&recovery_ms),
        recovery_ms,
        actions_refused: json_u64(&summary["actions_refused"]),
        actions_executed: json_u64(&summary["actions_executed"]),
        silences_detected: json_array(&summary["liveness"])
            .iter()
            .map(|l| json_u64(&l["silences"]))
            .sum(),
        run_exit_code: exit.and_then(|s| s.code()),
        run_problems: a.run_problems,
        faults,
        run_dir: dir.display().to_string(),
        passed: false,
    }
}

/// Whether the run passed: nothing lost or left over, the motor stopped in
/// time, a clean exit, and at least one fault injected.
fn passed(report: &ChaosReport) -> bool {
    report.tasks_lost == 0
        && report.orphans == 0
        && report.leftover_shm == 0
        && report.motor_stop_late == 0
        && report.run_exit_code == Some(0)
        && report.faults_injected > 0
}

/// The chaos run (see the module docs).
pub(super) fn run(args: &ChaosArgs, kinds: &[FaultKind], count: usize) -> Result<ChaosReport> {
    let t_start = Instant::now();
    let folder = Folder::create()?;
    let sge = sge_launch::locate::sge_exe().step("locating sge")?;
    let run_args = folder.run_args(args.bin_dir.as_deref());
    let mut run = spawn(&sge, &run_args, &folder.run_log())?;
    let run_pid = run.id();
    eprintln!(
        "sge chaos: sge run (pid {run_pid}) on prefix {}, folder {}",
        folder.prefix,
        folder.dir.display()
    );
    // Up: every service, then a first completed action.
    let services = wait_for_graph(&mut run, run_pid, &folder.run_log())?;
    let cfg = sge_ipc::config_for(&folder.prefix)?;
    let node = sge_ipc::node("sge-chaos", &cfg).step("creating the chaos node")?;
    let motor =
        MotorWatch::new(Subscriber::create(&node, &topic::MOTOR_STATUS).step("subscribing")?);
    let mut ctx = Ctx {
        run_pid,
        sge: &sge,
        prefix: &folder.prefix,
        dir: &folder.dir,
        ckpt_dir: &folder.ckpt_dir,
        motor,
        rng: Rng::new(args.seed),
        services,
        kills: Default::default(),
        recovery_ms: Vec::new(),
        mocks: 0,
    };
    ctx.motor.wait_first_completed(Duration::from_secs(120));
    // The schedule: kinds in shuffled rounds, evenly spaced with jitter.
    let order = schedule(&mut ctx.rng, kinds, count);
    let faults = ctx.inject_all(&order, count, args.seconds);
    // Stop the run; its summary says what is on disk.
    let exit = stop_run(&mut run, run_pid, &mut ctx.motor);
    let MotorWatch {
        stops_ms,
        late,
        status,
        ..
    } = ctx.motor;
    let recovery_ms = ctx.recovery_ms;
    drop(status);
    drop(node);
    let measured = Measured {
        faults,
        stops_ms,
        late,
        recovery_ms,
        exit,
    };
    let report = report(
        args,
        t_start,
        &folder.dir,
        measured,
        aftermath(&folder, &cfg),
    );
    let passed = passed(&report);
    if !args.keep && passed {
        let _ = std::fs::remove_dir_all(&folder.dir);
    }
    Ok(ChaosReport { passed, ..report })
}
