//! `sge chaos`: a closed-loop GUIDE run of the real graph (`sge run`, a
//! child process) with faults injected at seeded random times, and the
//! checks afterwards.
//!
//! Faults, one at a time, about every `seconds / count` s:
//!
//! | kind | what |
//! |---|---|
//! | `kill` | SIGKILL of a random service (`sge run` restarts it); the time until its new process runs is a recovery |
//! | `stop` | SIGSTOP of a random service for 1.5–2.5 s, then SIGCONT (a freeze: longer than the motor's 1 s heartbeat timeout when it is the core) |
//! | `flood` | `sge mock topic` flooding a sensor topic at 10× or 100× its rate for 2 s |
//! | `garbage` | `sge mock topic` sending invalid samples on a sensor or speech topic for 2 s |
//! | `silent` | SIGSTOP of a sensor source (vicon, camera) for 3 s: its topic goes silent past its deadline |
//! | `disk` | the checkpoint folder renamed away for 3 s: saves fail and are retried (a full or read-only disk does not stop root; a missing folder does) |
//!
//! Whenever the core is killed or frozen while the motor executes, the time
//! from the fault to the motor's `Stopped` status is measured. Afterwards:
//! tasks the learner had that are not on disk (`tasks_lost`, from the run's
//! summary), processes left over (`orphans`: every pid the run had, and any
//! process naming the prefix), files of the prefix left after the standard
//! cleanup (`leftover_shm`), restarts and refusals.
//!
//! # Examples
//!
//! ```
//! use sge_rig::chaos::{parse_faults, FaultKind, Rng};
//! assert_eq!(parse_faults("kill,stop").unwrap(), [FaultKind::Kill, FaultKind::Stop]);
//! assert!(parse_faults("kill,nope").is_err());
//! let (mut a, mut b) = (Rng::new(1), Rng::new(1));
//! assert_eq!(a.next_u64(), b.next_u64()); // seeded: the same schedule every time
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use crate::error::{RigError, Step};

use serde::Serialize;
use sge_types::{MotorState, RejectReason};

type Result<T, E = RigError> = std::result::Result<T, E>;

/// The kinds of fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// SIGKILL of a service.
    Kill,
    /// SIGSTOP, then SIGCONT.
    Stop,
    /// A mock flooding a sensor topic.
    Flood,
    /// A mock sending invalid samples.
    Garbage,
    /// A sensor source frozen past its deadline.
    Silent,
    /// The checkpoint folder gone for a while.
    Disk,
}

impl FaultKind {
    /// Every kind.
    pub const ALL: [FaultKind; 6] = [
        FaultKind::Kill,
        FaultKind::Stop,
        FaultKind::Flood,
        FaultKind::Garbage,
        FaultKind::Silent,
        FaultKind::Disk,
    ];

    /// Its name on the command line and in the JSON.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Kill => "kill",
            FaultKind::Stop => "stop",
            FaultKind::Flood => "flood",
            FaultKind::Garbage => "garbage",
            FaultKind::Silent => "silent",
            FaultKind::Disk => "disk",
        }
    }
}

/// Parses `--faults kill,stop,…` (`all` for every kind).
///
/// # Errors
/// An unknown kind, with the list of known ones.
pub fn parse_faults(s: &str) -> Result<Vec<FaultKind>> {
    if s == "all" {
        return Ok(FaultKind::ALL.to_vec());
    }
    let mut out = Vec::new();
    for w in s.split(',').map(str::trim).filter(|w| !w.is_empty()) {
        let Some(k) = FaultKind::ALL.iter().find(|k| k.name() == w) else {
            return Err(RigError::Usage(format!(
                "unknown fault {w:?}: kill, stop, flood, garbage, silent, disk or all"
            )));
        };
        if !out.contains(k) {
            out.push(*k);
        }
    }
    if out.is_empty() {
        return Err(RigError::Usage("--faults names no fault".into()));
    }
    Ok(out)
}

/// splitmix64: a small seeded generator (the schedule must repeat per seed).
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n` > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }

    /// Uniform in `[lo, hi)`.
    pub fn range_f64(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// `sge chaos`.
#[derive(Debug, Clone, clap::Args)]
pub struct ChaosArgs {
    /// Seconds of faults (the run lasts this plus its start and stop).
    #[arg(long, default_value_t = 120.0)]
    pub seconds: f64,
    /// The seed of the fault schedule.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Fault kinds: kill,stop,flood,garbage,silent,disk or all.
    #[arg(long, default_value = "all")]
    pub faults: String,
    /// Faults to inject (default: one per 5 s, at least 20).
    #[arg(long)]
    pub count: Option<usize>,
    /// Write the result as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Where the binaries are (default: next to `sge`).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// Keep the run folder (logs, checkpoint, summary).
    #[arg(long)]
    pub keep: bool,
}

/// One injected fault.
#[derive(Debug, Clone, Serialize)]
pub struct FaultRecord {
    /// Seconds after the first fault could be injected.
    pub at_s: f64,
    /// Its kind.
    pub kind: FaultKind,
    /// The process or topic it hit.
    pub target: String,
    /// Whether it was injected (a mock that found no slot, a process not
    /// found: refused, not counted as injected).
    pub injected: bool,
    /// Detail (recovery time, motor stop, mock output).
    pub note: String,
}

/// The result of `sge chaos` (`--json`).
#[derive(Debug, Clone, Serialize)]
pub struct ChaosReport {
    /// The seed.
    pub seed: u64,
    /// Seconds of faults asked for.
    pub seconds: f64,
    /// Wall-clock seconds of the whole run.
    pub elapsed_s: f64,
    /// Faults injected.
    pub faults_injected: usize,
    /// Injected faults per kind.
    pub faults_by_kind: BTreeMap<&'static str, usize>,
    /// Faults that could not be injected.
    pub faults_refused: usize,
    /// Tasks of the learner's final set not in the checkpoint on disk.
    pub tasks_lost: usize,
    /// Tasks in the final set.
    pub tasks_final: usize,
    /// Processes of the run still alive after it ended.
    pub orphans: usize,
    /// Files of the prefix left after the standard cleanup.
    pub leftover_shm: usize,
    /// Motor stop times after the core died or froze mid-action, ms.
    pub motor_stop_ms: Vec<f64>,
    /// Their 99th percentile (`None` if none was measured).
    pub motor_stop_ms_p99: Option<f64>,
    /// The motor's heartbeat timeout, ms: the deadline of a stop.
    pub motor_stop_deadline_ms: f64,
    /// Core faults mid-action after which the motor did not stop within the
    /// deadline plus 500 ms.
    pub motor_stop_late: usize,
    /// Restarts of all processes (`sge run`'s summary).
    pub restarts: u64,
    /// Time from a kill to the new process, ms.
    pub recovery_ms: Vec<f64>,
    /// Their 99th percentile.
    pub recovery_ms_p99: Option<f64>,
    /// Commands the motor refused or stopped (`sge run`'s summary).
    pub actions_refused: u64,
    /// Actions the robot executed.
    pub actions_executed: u64,
    /// Sensor silences `sge run` detected past their deadlines.
    pub silences_detected: u64,
    /// `sge run`'s exit code.
    pub run_exit_code: Option<i32>,
    /// `sge run`'s problems (processes that stayed down, tasks not on disk).
    pub run_problems: Vec<String>,
    /// Every fault.
    pub faults: Vec<FaultRecord>,
    /// The run folder.
    pub run_dir: String,
    /// No task lost, no orphan, no leftover file, no late motor stop, the
    /// run ended cleanly, and at least one fault was injected.
    pub passed: bool,
}

/// The 99th percentile (nearest rank) of `v`.
pub fn p99(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let rank = ((0.99 * s.len() as f64).ceil() as usize).clamp(1, s.len());
    Some(s[rank - 1])
}

/// The services of the default graph in GUIDE, as `comm` names of the
/// processes (from the graph model, `sge_launch::graph`).
fn services() -> Result<Vec<String>> {
    Ok(sge_launch::graph::Graph::default_graph()
        .step("the default graph")?
        .binary_names(sge_launch::graph::Condition::Guide))
}

mod inject;

/// Runs `sge chaos`; prints a summary, writes the JSON; `Ok(passed)`.
///
/// # Errors
/// Bad arguments, or the run could not be started.
pub fn command(args: &ChaosArgs) -> Result<bool> {
    if !(args.seconds.is_finite() && args.seconds >= 5.0 && args.seconds <= 86_400.0) {
        return Err(RigError::Usage(format!(
            "--seconds must be in [5, 86400], got {}",
            args.seconds
        )));
    }
    let kinds = parse_faults(&args.faults)?;
    // iceoryx2's own "no config file loaded" line is noise here.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let count = args
        .count
        .unwrap_or_else(|| ((args.seconds / 5.0) as usize).max(20));
    let report = inject::run(args, &kinds, count)?;
    println!("{}", text(&report));
    if let Some(p) = &args.json {
        let json = serde_json::to_string_pretty(&report)?;
        std::fs::write(p, json).step(format!("writing {}", p.display()))?;
        println!("chaos report written to {}", p.display());
    }
    Ok(report.passed)
}

fn text(r: &ChaosReport) -> String {
    let by: Vec<String> = r
        .faults_by_kind
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    let ms = |v: Option<f64>| v.map_or("-".to_owned(), |x| format!("{x:.0} ms"));
    format!(
        "chaos: seed {}, {:.0} s, {} faults injected ({}), {} refused\n\
         tasks lost {} (of {} final), orphans {}, leftover files {}\n\
         motor stop p99 {} over {} core faults mid-action (deadline {:.0} ms, {} late)\n\
         restarts {}, recovery p99 {}, actions executed {}, refused {}, silences detected {}\n\
         sge run exit {:?}{}\n\
         {}",
        r.seed,
        r.elapsed_s,
        r.faults_injected,
        by.join(", "),
        r.faults_refused,
        r.tasks_lost,
        r.tasks_final,
        r.orphans,
        r.leftover_shm,
        ms(r.motor_stop_ms_p99),
        r.motor_stop_ms.len(),
        r.motor_stop_deadline_ms,
        r.motor_stop_late,
        r.restarts,
        ms(r.recovery_ms_p99),
        r.actions_executed,
        r.actions_refused,
        r.silences_detected,
        r.run_exit_code,
        if r.run_problems.is_empty() {
            String::new()
        } else {
            format!("; problems: {}", r.run_problems.join("; "))
        },
        if r.passed { "PASSED" } else { "FAILED" }
    )
}

/// A child process of the chaos run (sge run, a mock).
fn spawn(program: &Path, args: &[String], log: &Path) -> Result<Child> {
    let out = std::fs::File::create(log).step(format!("creating {}", log.display()))?;
    let err = out.try_clone()?;
    Command::new(program)
        .args(args)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn()
        .step(format!("starting {}", program.display()))
}

/// A final motor status for the motor's current command, as chaos sees it.
fn is_stop(state: MotorState, reason: RejectReason) -> bool {
    state == MotorState::Stopped && reason == RejectReason::HeartbeatLost
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p99_is_the_nearest_rank() {
        assert_eq!(p99(&[]), None);
        assert_eq!(p99(&[5.0]), Some(5.0));
        let v: Vec<f64> = (1..=200).map(f64::from).collect();
        assert_eq!(p99(&v), Some(198.0));
    }

    #[test]
    fn the_schedule_is_seeded() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let mut c = Rng::new(8);
        let xa: Vec<usize> = (0..20).map(|_| a.below(6)).collect();
        let xb: Vec<usize> = (0..20).map(|_| b.below(6)).collect();
        let xc: Vec<usize> = (0..20).map(|_| c.below(6)).collect();
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
        assert!(xa.iter().all(|&x| x < 6));
        let f = a.range_f64(1.5, 2.5);
        assert!((1.5..2.5).contains(&f));
    }
}
