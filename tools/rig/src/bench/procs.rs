//! The `memory` and `idle` suites: the real graph started by `sge run`
//! (SELF, this binary, its own prefix), its processes read from `/proc`.
//!
//! Memory per process: `Rss`, `Pss`, and the private part
//! `Pss_Anon + Pss_File` (`/proc/PID/smaps_rollup`), and the size of the
//! shared memory it maps (`/dev/shm` mappings in `/proc/PID/maps`). The
//! graph's total counts each shared-memory file once, whole (touched or
//! not), plus every process's private part: an upper bound of what the
//! graph costs the machine.
//!
//! CPU per process: `utime + stime` (`/proc/PID/stat`) over the window,
//! as a percentage of one core.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::error::{RigError, Step};

use serde::Serialize;

type Result<T, E = RigError> = std::result::Result<T, E>;

/// Memory of one process.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ProcessMemory {
    /// The process (its executable's name).
    pub name: String,
    /// Resident set, MB (shared pages included).
    pub rss_mb: f64,
    /// Proportional set, MB (shared pages split among their users).
    pub pss_mb: f64,
    /// Private: `Pss_Anon + Pss_File`, MB.
    pub private_mb: f64,
    /// Shared memory mapped (`/dev/shm`), MB of virtual size.
    pub shm_mapped_mb: f64,
}

/// The graph's memory at one camera size.
#[derive(Debug, Clone, Serialize)]
pub struct MemoryAtSize {
    /// Camera frame width.
    pub width: u32,
    /// Camera frame height.
    pub height: u32,
    /// Every process of the graph (and `sge run`).
    pub per_process: Vec<ProcessMemory>,
    /// Every shared-memory file of the graph's prefix once, MB.
    pub shm_total_mb: f64,
    /// `shm_total_mb` + every process's `private_mb`.
    pub total_mb: f64,
}

/// The memory suite.
#[derive(Debug, Clone, Serialize)]
pub struct MemorySuite {
    /// 320×240, 640×480, 1920×1080.
    pub sizes: Vec<MemoryAtSize>,
}

/// CPU of one process.
#[derive(Debug, Clone, Serialize)]
pub struct ProcessCpu {
    /// The process.
    pub name: String,
    /// Percent of one core over the window.
    pub cpu_percent: f64,
}

/// The idle suite.
#[derive(Debug, Clone, Serialize)]
pub struct IdleSuite {
    /// The window, s.
    pub seconds: f64,
    /// What ran: the default graph, SELF, event mode (no `--spin`).
    pub graph: String,
    /// Every process of the graph (and `sge run`).
    pub cpu_percent: Vec<ProcessCpu>,
}

/// The camera sizes of the memory suite.
pub const CAMERA_SIZES: &[(u32, u32)] = &[(320, 240), (640, 480), (1920, 1080)];

/// The default graph with the camera and the world at `width × height`.
fn graph_at(width: u32, height: u32) -> Result<String> {
    let (w, h) = (width.to_string(), height.to_string());
    sge_launch::graph::with_extra_args(
        sge_launch::graph::DEFAULT_GRAPH,
        &["camera", "world"],
        &["--width", &w, "--height", &h],
    )
    .step("the default graph")
}

/// A running `sge run`; stopped (SIGTERM, then waited) when dropped.
struct Graph {
    child: Child,
    dir: PathBuf,
}

impl Graph {
    fn start(prefix: &str, graph_text: &str, seconds: f64) -> Result<Self> {
        let dir = std::env::temp_dir().join(format!("{prefix}bench_graph"));
        std::fs::create_dir_all(&dir)?;
        let file = dir.join("graph.toml");
        std::fs::write(&file, graph_text)?;
        let exe = sge_launch::locate::sge_exe().step("locating the sge executable")?;
        let child = Command::new(exe)
            .args(["run", "--condition", "self", "--prefix", prefix])
            .arg("--graph")
            .arg(&file)
            .args(["--seconds", &format!("{seconds}")])
            .arg("--checkpoint")
            .arg(dir.join("core.ckpt"))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .step("starting `sge run`")?;
        Ok(Self { child, dir })
    }

    /// The graph's processes (children of `sge run`) once `n` are up.
    fn wait_for(&mut self, n: usize, timeout: Duration) -> Result<Vec<(u32, String)>> {
        let deadline = Instant::now() + timeout;
        loop {
            let kids = children(self.child.id());
            if kids.len() >= n {
                return Ok(kids);
            }
            if let Some(status) = self.child.try_wait()? {
                return Err(RigError::Failed(format!(
                    "`sge run` ended early ({status}); run it by hand to see why"
                )));
            }
            if Instant::now() > deadline {
                return Err(RigError::Failed(format!(
                    "only {} of {n} graph processes started in {timeout:?}",
                    kids.len()
                )));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Graph {
    fn drop(&mut self) {
        // SAFETY-free: `kill` via the command line would need a process; the
        // child is ours, so `Child::kill` (SIGKILL) is the fallback only.
        let pid = self.child.id() as i32;
        if matches!(self.child.try_wait(), Ok(None)) {
            terminate(pid);
            let deadline = Instant::now() + Duration::from_secs(10);
            while matches!(self.child.try_wait(), Ok(None)) && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// SIGTERM to our own child (the supervisor stops its processes on it;
/// `sge bridge` sums up on it).
#[allow(unsafe_code)]
pub fn terminate(pid: i32) {
    // SAFETY: kill(2) with a pid of a child this process started and has
    // not reaped yet (so the pid is not reused); no memory is involved.
    unsafe {
        libc::kill(pid, libc::SIGTERM);
    }
}

/// Clock ticks per second (`sysconf(_SC_CLK_TCK)`, 100 if unknown).
#[allow(unsafe_code)]
fn clock_ticks() -> f64 {
    // SAFETY: sysconf reads a constant of the system; no memory is involved.
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 {
        t as f64
    } else {
        100.0
    }
}

/// The pids and names of `parent`'s children.
fn children(parent: u32) -> Vec<(u32, String)> {
    let mut out = Vec::new();
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return out;
    };
    for e in dir.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        if let Some((ppid, name)) = stat_of(pid).map(|s| (s.ppid, s.name)) {
            if ppid == parent {
                out.push((pid, name));
            }
        }
    }
    out.sort();
    out
}

struct Stat {
    name: String,
    ppid: u32,
    ticks: u64,
}

/// CPU seconds (user + system) `pid` has used so far.
pub fn cpu_seconds(pid: u32) -> Option<f64> {
    stat_of(pid).map(|s| s.ticks as f64 / clock_ticks())
}

/// `/proc/PID/stat`: the name (in parentheses, may hold spaces), the
/// parent, utime + stime.
fn stat_of(pid: u32) -> Option<Stat> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let open = text.find('(')?;
    let close = text.rfind(')')?;
    let name = text.get(open + 1..close)?.to_string();
    let rest: Vec<&str> = text.get(close + 2..)?.split_whitespace().collect();
    // After the name: state(0) ppid(1) … utime(11) stime(12).
    let ppid = rest.get(1)?.parse().ok()?;
    let utime: u64 = rest.get(11)?.parse().ok()?;
    let stime: u64 = rest.get(12)?.parse().ok()?;
    Some(Stat {
        name,
        ppid,
        ticks: utime + stime,
    })
}

fn kb_field(text: &str, field: &str) -> f64 {
    text.lines()
        .find(|l| l.starts_with(field) && l[field.len()..].starts_with(':'))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(0.0)
}

/// The memory of `pid`, and the shared-memory files it maps.
fn memory_of(pid: u32, name: &str) -> Option<(ProcessMemory, BTreeSet<PathBuf>)> {
    let roll = std::fs::read_to_string(format!("/proc/{pid}/smaps_rollup")).ok()?;
    let maps = std::fs::read_to_string(format!("/proc/{pid}/maps")).ok()?;
    let mut shm_bytes = 0u64;
    let mut files = BTreeSet::new();
    for line in maps.lines() {
        let mut f = line.split_whitespace();
        let (Some(range), Some(path)) = (f.next(), f.nth(4)) else {
            continue;
        };
        if !path.starts_with("/dev/shm/") {
            continue;
        }
        if let Some((a, b)) = range.split_once('-') {
            if let (Ok(a), Ok(b)) = (u64::from_str_radix(a, 16), u64::from_str_radix(b, 16)) {
                shm_bytes += b.saturating_sub(a);
            }
        }
        files.insert(PathBuf::from(path));
    }
    let mb = |kb: f64| kb / 1024.0;
    Some((
        ProcessMemory {
            name: name.to_string(),
            rss_mb: mb(kb_field(&roll, "Rss")),
            pss_mb: mb(kb_field(&roll, "Pss")),
            private_mb: mb(kb_field(&roll, "Pss_Anon") + kb_field(&roll, "Pss_File")),
            shm_mapped_mb: shm_bytes as f64 / 1_048_576.0,
        },
        files,
    ))
}

/// Processes of the default SELF graph.
const SELF_PROCESSES: usize = 6;

fn file_mb(p: &Path) -> f64 {
    std::fs::metadata(p).map_or(0.0, |m| m.len() as f64 / 1_048_576.0)
}

/// The memory suite: the graph at each of [`CAMERA_SIZES`].
///
/// # Errors
/// The graph does not start.
pub fn memory(prefix: &str, quick: bool) -> Result<MemorySuite> {
    let settle = Duration::from_secs(if quick { 2 } else { 5 });
    let mut sizes = Vec::new();
    for (i, &(w, h)) in CAMERA_SIZES.iter().enumerate() {
        let p = format!("{prefix}m{i}_");
        let mut graph = Graph::start(&p, &graph_at(w, h)?, 60.0)?;
        graph.wait_for(SELF_PROCESSES, Duration::from_secs(30))?;
        std::thread::sleep(settle);
        let mut rows = Vec::new();
        let mut files = BTreeSet::new();
        let run_pid = graph.child.id();
        let mut pids = children(run_pid);
        pids.push((run_pid, "sge run".into()));
        for (pid, name) in pids {
            if let Some((m, f)) = memory_of(pid, &name) {
                rows.push(m);
                files.extend(f);
            }
        }
        let shm_total_mb: f64 = files.iter().map(|f| file_mb(f)).sum();
        let total_mb = shm_total_mb + rows.iter().map(|r| r.private_mb).sum::<f64>();
        sizes.push(MemoryAtSize {
            width: w,
            height: h,
            per_process: rows,
            shm_total_mb,
            total_mb,
        });
        drop(graph);
        clean(&p);
    }
    Ok(MemorySuite { sizes })
}

/// The idle suite: CPU per process of the default SELF graph over 10 s
/// (2 s with `quick`), after 3 s of start-up.
///
/// # Errors
/// The graph does not start.
pub fn idle(prefix: &str, quick: bool) -> Result<IdleSuite> {
    let window = Duration::from_secs(if quick { 2 } else { 10 });
    let p = format!("{prefix}idle_");
    let mut graph = Graph::start(&p, sge_launch::graph::DEFAULT_GRAPH, 60.0)?;
    graph.wait_for(SELF_PROCESSES, Duration::from_secs(30))?;
    std::thread::sleep(Duration::from_secs(3));
    let run_pid = graph.child.id();
    let mut pids = children(run_pid);
    pids.push((run_pid, "sge run".into()));
    let before: BTreeMap<u32, (String, u64)> = pids
        .iter()
        .filter_map(|(pid, name)| stat_of(*pid).map(|s| (*pid, (name.clone(), s.ticks))))
        .collect();
    let t0 = Instant::now();
    std::thread::sleep(window);
    let dt = t0.elapsed().as_secs_f64();
    let hz = clock_ticks();
    let mut rows = Vec::new();
    for (pid, (name, t_before)) in before {
        if let Some(s) = stat_of(pid) {
            rows.push(ProcessCpu {
                name,
                cpu_percent: (s.ticks.saturating_sub(t_before)) as f64 / hz / dt * 100.0,
            });
        }
    }
    drop(graph);
    clean(&p);
    Ok(IdleSuite {
        seconds: dt,
        graph: "default graph, SELF, event mode (the simulated world streams and the learner acts)"
            .into(),
        cpu_percent: rows,
    })
}

fn clean(prefix: &str) {
    if let Ok(p) = sge_ipc::Prefix::new(prefix) {
        let _ = sge_ipc::remove_stale_nodes(&p.config());
        let _ = sge_ipc::remove_prefix_files(prefix);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_graph_gets_the_camera_size() {
        let text = graph_at(640, 480).unwrap();
        let g: toml::Value = toml::from_str(&text).unwrap();
        let procs = g["process"].as_array().unwrap();
        for name in ["camera", "world"] {
            let p = procs
                .iter()
                .find(|p| p["name"].as_str() == Some(name))
                .unwrap();
            let args: Vec<&str> = p["args"]
                .as_array()
                .unwrap()
                .iter()
                .filter_map(|a| a.as_str())
                .collect();
            assert!(
                args.windows(2).any(|w| w == ["--width", "640"]),
                "{name}: {args:?}"
            );
            assert!(
                args.windows(2).any(|w| w == ["--height", "480"]),
                "{name}: {args:?}"
            );
        }
    }

    #[test]
    fn this_process_is_read_from_proc() {
        let me = std::process::id();
        let s = stat_of(me).expect("own stat");
        assert!(!s.name.is_empty());
        let (m, _) = memory_of(me, "test").expect("own memory");
        assert!(m.rss_mb > 0.0 && m.pss_mb > 0.0, "{m:?}");
        assert!(kb_field("Rss:  2048 kB\nPss: 1 kB", "Rss") == 2048.0);
        assert_eq!(kb_field("Pss_Anon: 5 kB", "Pss"), 0.0);
    }
}
