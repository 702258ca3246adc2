//! # sge-tests
//!
//! System tests of the SGE runtime: they start the real binaries (built by
//! [`build`] in the test's own profile) in a private iceoryx2 prefix per test
//! ([`graph::Graph`]) and look at them from the outside: their samples,
//! checkpoints, `sge run`'s JSON summary, and `/proc` ([`procs`]).
//!
//! The tests are in `tests/tests/*.rs`; `tests/README.md` lists each one
//! with its wall time.
//!
//! # Examples
//!
//! ```no_run
//! use sge_tests::{build, graph::Graph};
//!
//! let mut g = Graph::new("example");
//! let sge = build::bin("sge");
//! let json = g.path("summary.json");
//! let prefix = g.prefix().to_string();
//! let pid = g.spawn(
//!     "run",
//!     &sge,
//!     &["run", "--seconds", "5", "--prefix", &prefix, "--json", json.to_str().unwrap()],
//! );
//! assert!(pid > 0);
//! assert!(g.wait("run", std::time::Duration::from_secs(20)).unwrap().success());
//! ```

// `procs` sends signals with kill(2); nothing else is unsafe.
#![deny(unsafe_code)]

pub mod build;
pub mod graph;
pub mod ports;
pub mod procs;

/// Reads a JSON file (an `sge run --json` summary).
///
/// # Panics
/// If the file is missing or not JSON, with the path in the message.
pub fn read_json(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()))
}

/// The last `lines` lines of every `*.log` file in `dir`, each under a
/// `==> name <==` header (for failure messages).
pub fn tail_logs(dir: &std::path::Path, lines: usize) -> String {
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "log"))
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    let mut out = String::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap_or_default();
        let all: Vec<&str> = text.lines().collect();
        let start = all.len().saturating_sub(lines);
        out.push_str(&format!("==> {} <==\n", f.display()));
        for l in &all[start..] {
            out.push_str(l);
            out.push('\n');
        }
    }
    out
}

/// Writes, into the test folder of `g`, the shipped default graph (as
/// `sge run --print-graph` prints it) with one change: the core gets a
/// learner config of 1 s actions and 0.5 s pauses (`fast.toml`), so that a
/// 30 s run holds about 18 actions instead of 6. Returns the graph's path.
///
/// # Panics
/// If `sge` cannot print the graph or the core's line is not found.
pub fn fast_default_graph(g: &graph::Graph) -> std::path::PathBuf {
    let sge = build::bin("sge");
    let out = std::process::Command::new(&sge)
        .args(["run", "--print-graph"])
        .output()
        .expect("sge run --print-graph");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).expect("UTF-8 graph");
    let fast = g.path("fast.toml");
    std::fs::write(&fast, "action_seconds = 1.0\nready_pause_s = 0.5\n").expect("write fast.toml");
    let core_args = r#""--checkpoint", "{checkpoint}"]"#;
    assert_eq!(
        text.matches(core_args).count(),
        1,
        "the core's args changed:\n{text}"
    );
    let text = text.replace(
        core_args,
        &format!(
            r#""--checkpoint", "{{checkpoint}}", "--config", "{}"]"#,
            fast.display()
        ),
    );
    let path = g.path("graph.toml");
    std::fs::write(&path, text).expect("write graph.toml");
    path
}

/// The files of one `sge run` started by [`spawn_guide_run`].
#[derive(Debug, Clone)]
pub struct RunFiles {
    /// The `--json` summary.
    pub json: std::path::PathBuf,
    /// The core's checkpoint.
    pub checkpoint: std::path::PathBuf,
    /// The `--run-dir` (one log per process).
    pub run_dir: std::path::PathBuf,
}

/// Starts `sge run` (process name `run` in `g`) on the fast default graph in
/// GUIDE for `seconds`, with this graph's prefix, a free Vicon port, and the
/// already built binaries. Returns the run's pid and its files.
pub fn spawn_guide_run(g: &mut graph::Graph, seconds: u64) -> (u32, RunFiles) {
    spawn_guide_run_with(g, seconds, &[])
}

/// [`spawn_guide_run`] with more `sge run` arguments, e.g.
/// `["--teacher", "none"]` (GUIDE without the simulated teacher).
pub fn spawn_guide_run_with(g: &mut graph::Graph, seconds: u64, extra: &[&str]) -> (u32, RunFiles) {
    let files = RunFiles {
        json: g.path("summary.json"),
        checkpoint: g.path("core.ckpt"),
        run_dir: g.path("run"),
    };
    let bin_dir = build::profile_dir();
    let graph = fast_default_graph(g);
    let sge = build::bin("sge");
    let prefix = g.prefix().to_string();
    let seconds = seconds.to_string();
    let path = |p: &std::path::Path| p.to_str().expect("UTF-8 test path").to_owned();
    let args = [
        "run".to_owned(),
        "--graph".to_owned(),
        path(&graph),
        "--condition".to_owned(),
        "guide".to_owned(),
        "--seconds".to_owned(),
        seconds,
        "--prefix".to_owned(),
        prefix,
        "--vicon-port".to_owned(),
        "0".to_owned(),
        "--checkpoint".to_owned(),
        path(&files.checkpoint),
        "--json".to_owned(),
        path(&files.json),
        "--run-dir".to_owned(),
        path(&files.run_dir),
        "--bin-dir".to_owned(),
        path(&bin_dir),
        "--no-build".to_owned(),
    ];
    let mut args: Vec<&str> = args.iter().map(String::as_str).collect();
    args.extend_from_slice(extra);
    let pid = g.spawn("run", &sge, &args);
    (pid, files)
}
