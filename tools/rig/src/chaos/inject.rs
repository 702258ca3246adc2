//! The chaos run itself: start `sge run`, inject the faults, watch the
//! motor, stop, check (see the parent module).

use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::{Duration, Instant};

use crate::error::{RigError, Step};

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

    fn inject(&mut self, kind: FaultKind) -> (String, bool, String) {
        match kind {
            FaultKind::Kill => {
                let candidates: Vec<String> = self
                    .services
                    .iter()
                    .filter(|s| self.kills.get(*s).copied().unwrap_or(0) < 4)
                    .cloned()
                    .collect();
                // A third of the kills hit the core mid-action.
                let target = if candidates.iter().any(|c| c == "sge-core") && self.rng.below(3) == 0
                {
                    self.motor.wait_executing(Duration::from_secs(5));
                    "sge-core".to_string()
                } else {
                    candidates[self.rng.below(candidates.len())].clone()
                };
                let target = target.as_str();
                let Some(pid) = self.find(target) else {
                    return (target.into(), false, "not running".into());
                };
                let measuring = target == "sge-core" && self.motor.core_hit(false);
                if !signal(pid, libc::SIGKILL) {
                    return (target.into(), false, "kill failed".into());
                }
                *self.kills.entry(target.to_string()).or_default() += 1;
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
                if measuring {
                    note.push_str("; motor was executing");
                }
                (target.into(), true, note)
            }
            FaultKind::Stop | FaultKind::Silent => {
                let (target, hold) = if kind == FaultKind::Stop {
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
                };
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
            FaultKind::Flood => {
                let topics = ["sge/mocap/frame", "sge/sim/sound", "sge/speech/text"];
                let t = topics[self.rng.below(topics.len())];
                let x = ["10", "100"][self.rng.below(2)];
                let (ok, line) =
                    self.mock(t, &["--behavior", "flood", "--rate-x", x, "--seconds", "2"]);
                (format!("{t} ×{x}"), ok, line)
            }
            FaultKind::Garbage => {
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
            FaultKind::Disk => {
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
    }
}

/// The chaos run (see the module docs).
pub(super) fn run(args: &ChaosArgs, kinds: &[FaultKind], count: usize) -> Result<ChaosReport> {
    let t_start = Instant::now();
    let pid = std::process::id();
    let prefix = format!("sge_chaos_{pid}_");
    let dir = std::env::temp_dir().join(format!("sge-chaos-{pid}"));
    let _ = std::fs::remove_dir_all(&dir);
    let ckpt_dir = dir.join("ckpt");
    std::fs::create_dir_all(&ckpt_dir).step(format!("creating {}", ckpt_dir.display()))?;
    let ckpt = ckpt_dir.join("core.ckpt");
    let run_dir = dir.join("run");
    let json = dir.join("run.json");
    let sge = sge_launch::locate::sge_exe().step("locating sge")?;
    let path = |p: &Path| p.display().to_string();
    let mut run_args: Vec<String> = [
        "run",
        "--condition",
        "guide",
        "--prefix",
        &prefix,
        "--checkpoint",
        &path(&ckpt),
        "--json",
        &path(&json),
        "--run-dir",
        &path(&run_dir),
        "--vicon-port",
        "0",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    if let Some(b) = &args.bin_dir {
        run_args.extend(["--bin-dir".into(), path(b), "--no-build".into()]);
    }
    let mut run = spawn(&sge, &run_args, &dir.join("run.log"))?;
    let run_pid = run.id();
    eprintln!(
        "sge chaos: sge run (pid {run_pid}) on prefix {prefix}, folder {}",
        dir.display()
    );
    // Up: every service, then a first completed action.
    let up = Instant::now() + Duration::from_secs(600);
    let services = services()?;
    while children(run_pid).len() < services.len() {
        if let Ok(Some(st)) = run.try_wait() {
            return Err(RigError::Failed(format!(
                "sge run ended at start ({st}); see {}",
                dir.join("run.log").display()
            )));
        }
        if Instant::now() > up {
            let _ = run.kill();
            return Err(RigError::Failed(format!(
                "the graph did not come up in 600 s; see {}",
                dir.join("run.log").display()
            )));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let cfg = sge_ipc::config_for(&prefix)?;
    let node = sge_ipc::node("sge-chaos", &cfg).step("creating the chaos node")?;
    let motor = MotorWatch {
        status: Subscriber::create(&node, &topic::MOTOR_STATUS).step("subscribing")?,
        executing: None,
        pending: None,
        stops_ms: Vec::new(),
        late: 0,
        completed: 0,
    };
    let mut ctx = Ctx {
        run_pid,
        sge: &sge,
        prefix: &prefix,
        dir: &dir,
        ckpt_dir: &ckpt_dir,
        motor,
        rng: Rng::new(args.seed),
        services,
        kills: Default::default(),
        recovery_ms: Vec::new(),
        mocks: 0,
    };
    let first = Instant::now() + Duration::from_secs(120);
    while ctx.motor.completed == 0 && Instant::now() < first {
        ctx.motor.watch_for(Duration::from_millis(50));
    }
    // The schedule: kinds in shuffled rounds, evenly spaced with jitter.
    let mut order = Vec::with_capacity(count);
    while order.len() < count {
        let mut round = kinds.to_vec();
        for i in (1..round.len()).rev() {
            round.swap(i, ctx.rng.below(i + 1));
        }
        order.extend(round);
    }
    order.truncate(count);
    let interval = args.seconds / (count as f64 + 1.0);
    let t0 = Instant::now();
    let mut faults = Vec::with_capacity(count);
    for (i, kind) in order.iter().enumerate() {
        let jitter = ctx.rng.range_f64(-0.3, 0.3) * interval;
        let due = t0 + Duration::from_secs_f64(((i as f64 + 1.0) * interval + jitter).max(0.0));
        while Instant::now() < due {
            ctx.motor.watch_for(Duration::from_millis(20));
        }
        let at_s = t0.elapsed().as_secs_f64();
        let (target, injected, note) = ctx.inject(*kind);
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
    let end = t0 + Duration::from_secs_f64(args.seconds);
    while Instant::now() < end {
        ctx.motor.watch_for(Duration::from_millis(20));
    }
    // Stop the run; its summary says what is on disk.
    signal(run_pid, libc::SIGTERM);
    let stop_end = Instant::now() + Duration::from_secs(60);
    let exit = loop {
        ctx.motor.pump();
        if let Ok(Some(st)) = run.try_wait() {
            break Some(st);
        }
        if Instant::now() > stop_end {
            let _ = run.kill();
            break run.wait().ok();
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    ctx.motor.pump();
    let MotorWatch {
        stops_ms,
        late,
        status,
        ..
    } = ctx.motor;
    let recovery_ms = ctx.recovery_ms;
    drop(status);
    drop(node);
    let summary: serde_json::Value = std::fs::read_to_string(&json)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(serde_json::Value::Null);
    let arr = |v: &serde_json::Value| v.as_array().cloned().unwrap_or_default();
    let u = |v: &serde_json::Value| v.as_u64().unwrap_or(0);
    let procs = arr(&summary["processes"]);
    let mut orphans: Vec<u32> = procs
        .iter()
        .flat_map(|p| arr(&p["pids"]))
        .filter_map(|p| p.as_u64().and_then(|p| u32::try_from(p).ok()))
        .filter(|&p| is_live(p))
        .collect();
    for p in naming(&prefix) {
        if !orphans.contains(&p) {
            orphans.push(p);
        }
    }
    // The standard cleanup; what it cannot remove is left over. (iceoryx2
    // keeps one `…_node.<version>.global_mgmt` file per prefix even after a
    // clean exit, docs IPC-NOTES: not a leftover of a process.)
    let _ = sge_ipc::remove_stale_nodes(&cfg);
    let leftover: Vec<PathBuf> = sge_ipc::prefix_files(&prefix)
        .into_iter()
        .filter(|p| !p.to_string_lossy().ends_with(".global_mgmt"))
        .collect();
    if !leftover.is_empty() {
        eprintln!("sge chaos: left over after the cleanup: {leftover:?}");
    }
    let _ = sge_ipc::remove_prefix_files(&prefix);
    let run_log = std::fs::read_to_string(dir.join("run.log")).unwrap_or_default();
    let run_problems: Vec<String> = run_log
        .lines()
        .filter_map(|l| l.strip_prefix("PROBLEM: "))
        .map(str::to_owned)
        .collect();
    let mut by_kind = std::collections::BTreeMap::new();
    for f in faults.iter().filter(|f| f.injected) {
        *by_kind.entry(f.kind.name()).or_insert(0) += 1;
    }
    let injected = faults.iter().filter(|f| f.injected).count();
    let tasks_lost = if summary.is_null() {
        usize::MAX
    } else {
        arr(&summary["tasks_not_on_disk"]).len()
    };
    let report = ChaosReport {
        seed: args.seed,
        seconds: args.seconds,
        elapsed_s: t_start.elapsed().as_secs_f64(),
        faults_injected: injected,
        faults_by_kind: by_kind,
        faults_refused: faults.len() - injected,
        tasks_lost,
        tasks_final: arr(&summary["tasks"]).len(),
        orphans: orphans.len(),
        leftover_shm: leftover.len(),
        motor_stop_ms_p99: p99(&stops_ms),
        motor_stop_ms: stops_ms,
        motor_stop_deadline_ms: MOTOR_TIMEOUT_MS,
        motor_stop_late: late,
        restarts: procs.iter().map(|p| u(&p["restarts"])).sum(),
        recovery_ms_p99: p99(&recovery_ms),
        recovery_ms,
        actions_refused: u(&summary["actions_refused"]),
        actions_executed: u(&summary["actions_executed"]),
        silences_detected: arr(&summary["liveness"])
            .iter()
            .map(|l| u(&l["silences"]))
            .sum(),
        run_exit_code: exit.and_then(|s| s.code()),
        run_problems,
        faults,
        run_dir: dir.display().to_string(),
        passed: false,
    };
    let passed = report.tasks_lost == 0
        && report.orphans == 0
        && report.leftover_shm == 0
        && report.motor_stop_late == 0
        && report.run_exit_code == Some(0)
        && report.faults_injected > 0;
    if !args.keep && passed {
        let _ = std::fs::remove_dir_all(&dir);
    }
    Ok(ChaosReport { passed, ..report })
}
