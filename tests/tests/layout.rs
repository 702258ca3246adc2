//! The layout's rules, checked from `cargo metadata` and the sources (see
//! docs/architecture.md, "Rules"): floors by folder, the lean supervisor,
//! the thin `sge`, embedded files inside their crate, one unit-test
//! convention, anyhow only in binaries, the size caps. A new dependency or
//! file that breaks a rule fails here, naming it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde_json::Value;

/// The workspace root (this crate is `tests/`).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// The host's target triple (`rustc -vV`).
fn host() -> String {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let out = Command::new(rustc)
        .arg("-vV")
        .output()
        .expect("rustc -vV runs");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("host: "))
        .expect("rustc -vV names the host")
        .to_string()
}

/// `cargo metadata` of the workspace with the graph resolved for this
/// host (the platform the runtime is built for), once.
fn metadata() -> &'static Value {
    static META: OnceLock<Value> = OnceLock::new();
    META.get_or_init(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let out = Command::new(cargo)
            .args(["metadata", "--format-version", "1", "--offline"])
            .args(["--filter-platform", &host()])
            .current_dir(root())
            .output()
            .expect("cargo metadata runs");
        assert!(
            out.status.success(),
            "cargo metadata failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON")
    })
}

/// A workspace package.
#[derive(Debug)]
struct Crate {
    id: String,
    /// Its folder, relative to the root (`tools/launch`).
    dir: PathBuf,
    /// Its dependencies on workspace packages, by kind ("normal", "dev", "build").
    deps: Vec<(String, String)>,
    /// Every dependency's name, ours or not, normal ones only.
    normal: Vec<String>,
    /// Target kinds: "lib", "bin", "test", …, with their source files.
    targets: Vec<(String, PathBuf)>,
}

/// Every workspace member by package name.
fn crates() -> BTreeMap<String, Crate> {
    let meta = metadata();
    let members: BTreeSet<&str> = meta["workspace_members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    let root = root();
    let packages = meta["packages"].as_array().unwrap();
    let names: BTreeSet<String> = packages
        .iter()
        .filter(|p| members.contains(p["id"].as_str().unwrap()))
        .map(|p| p["name"].as_str().unwrap().to_string())
        .collect();
    let mut out = BTreeMap::new();
    for p in packages {
        let id = p["id"].as_str().unwrap();
        if !members.contains(id) {
            continue;
        }
        let manifest = PathBuf::from(p["manifest_path"].as_str().unwrap());
        let dir = manifest
            .parent()
            .unwrap()
            .strip_prefix(&root)
            .unwrap()
            .to_path_buf();
        let mut deps = Vec::new();
        let mut normal = Vec::new();
        for d in p["dependencies"].as_array().unwrap() {
            let name = d["name"].as_str().unwrap().to_string();
            let kind = d["kind"].as_str().unwrap_or("normal").to_string();
            if kind == "normal" {
                normal.push(name.clone());
            }
            if names.contains(&name) {
                deps.push((name, kind));
            }
        }
        let targets = p["targets"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|t| {
                let src = PathBuf::from(t["src_path"].as_str().unwrap());
                t["kind"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(move |k| (k.as_str().unwrap().to_string(), src.clone()))
                    .collect::<Vec<_>>()
            })
            .collect();
        out.insert(
            p["name"].as_str().unwrap().to_string(),
            Crate {
                id: id.to_string(),
                dir,
                deps,
                normal,
                targets,
            },
        );
    }
    out
}

/// The floors, lowest first: a crate's floor is the first folder of its path.
const FLOORS: [(&str, u8); 7] = [
    ("shared-types", 1),
    ("learner", 1),
    ("hal", 2),
    ("services", 3),
    ("tools", 4),
    ("tests", 5),
    // The workspace root is no crate's folder.
    ("", 0),
];

fn floor(dir: &Path) -> u8 {
    let top = dir
        .components()
        .next()
        .map(|c| c.as_os_str().to_string_lossy().to_string())
        .unwrap_or_default();
    FLOORS
        .iter()
        .find(|(f, _)| *f == top)
        .map(|(_, n)| *n)
        .unwrap_or_else(|| panic!("{} is in no floor's folder", dir.display()))
}

#[test]
fn every_crate_sits_in_a_floor_folder_and_depends_on_none_above_it() {
    let all = crates();
    assert!(all.len() >= 20, "found only {} crates", all.len());
    let mut broken = Vec::new();
    for (name, c) in &all {
        let mine = floor(&c.dir);
        assert!(mine > 0, "{name} sits at the workspace root");
        for (dep, kind) in &c.deps {
            let theirs = floor(&all[dep].dir);
            if theirs > mine {
                broken.push(format!(
                    "{name} ({}, floor {mine}) depends ({kind}) on {dep} ({}, floor {theirs})",
                    c.dir.display(),
                    all[dep].dir.display()
                ));
            }
        }
    }
    assert!(
        broken.is_empty(),
        "upward dependencies:\n{}",
        broken.join("\n")
    );
    // The top level is the design's: crates only in the floor folders.
    let tops: BTreeSet<String> = all
        .values()
        .map(|c| {
            c.dir
                .components()
                .next()
                .unwrap()
                .as_os_str()
                .to_string_lossy()
                .to_string()
        })
        .collect();
    let want: BTreeSet<String> = [
        "shared-types",
        "learner",
        "hal",
        "services",
        "tools",
        "tests",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    assert_eq!(tops, want);
}

#[test]
fn the_rules_within_each_floor_hold() {
    let all = crates();
    fn ours(c: &Crate) -> Vec<&str> {
        c.deps
            .iter()
            .filter(|(_, k)| k != "dev")
            .map(|(d, _)| d.as_str())
            .collect()
    }
    let iox = |c: &Crate| c.normal.iter().any(|d| d.starts_with("iceoryx2"));
    let mut broken = Vec::new();
    let mut rule = |ok: bool, what: String| {
        if !ok {
            broken.push(what);
        }
    };
    for (name, c) in &all {
        let deps = ours(c);
        match name.as_str() {
            // Wire types: nothing of ours.
            "sge-types" => rule(deps.is_empty(), format!("sge-types depends on {deps:?}")),
            // The learner is pure: nothing of ours, no IPC.
            "sge-learner" => rule(
                deps.is_empty() && !iox(c),
                format!("sge-learner depends on {:?}", c.normal),
            ),
            // Devices: wire types only, never iceoryx2.
            "sge-hal" => rule(
                deps.iter().all(|d| *d == "sge-types") && !iox(c),
                format!("sge-hal depends on {:?}", c.normal),
            ),
            // The core's step and the simulated teacher: pure libraries
            // below the processes (no IPC).
            "sge-step" | "sge-sim-teacher" => rule(
                !iox(c)
                    && deps
                        .iter()
                        .all(|d| floor(&all[*d].dir) < 3 || *d == "sge-step"),
                format!("{name} depends on {:?}", c.normal),
            ),
            // The simulation: no IPC, no command line, no charts.
            "sge-sim" => rule(
                !iox(c)
                    && !c
                        .normal
                        .iter()
                        .any(|d| ["clap", "indicatif", "plotters"].contains(&d.as_str())),
                format!("sge-sim depends on {:?}", c.normal),
            ),
            // A process crate of services/: only the floor's libraries.
            _ if floor(&c.dir) == 3 && !["sge-ipc"].contains(&name.as_str()) => {
                let bad: Vec<&&str> = deps
                    .iter()
                    .filter(|d| {
                        floor(&all[**d].dir) == 3
                            && !["sge-ipc", "sge-step", "sge-sim-teacher"].contains(*d)
                    })
                    .collect();
                rule(
                    bad.is_empty(),
                    format!("service {name} depends on the process crates {bad:?}"),
                );
            }
            // Nothing depends on the binary crate.
            _ => {}
        }
        rule(
            !deps.contains(&"sge"),
            format!("{name} depends on the `sge` binary crate"),
        );
    }
    assert!(
        broken.is_empty(),
        "layout rules broken:\n{}",
        broken.join("\n")
    );
}

/// The packages the resolved graph reaches from `id` by normal (and
/// build) dependencies, for the platform cargo resolved.
fn closure(id: &str) -> BTreeSet<String> {
    let resolve = &metadata()["resolve"]["nodes"];
    let nodes: BTreeMap<&str, &Value> = resolve
        .as_array()
        .unwrap()
        .iter()
        .map(|n| (n["id"].as_str().unwrap(), n))
        .collect();
    let mut seen = BTreeSet::new();
    let mut todo = vec![id.to_string()];
    while let Some(n) = todo.pop() {
        if !seen.insert(n.clone()) {
            continue;
        }
        for d in nodes[n.as_str()]["deps"].as_array().unwrap() {
            let runtime = d["dep_kinds"]
                .as_array()
                .unwrap()
                .iter()
                .any(|k| k["kind"].is_null() || k["kind"] == "build");
            if runtime {
                todo.push(d["pkg"].as_str().unwrap().to_string());
            }
        }
    }
    seen
}

fn package_name(id: &str) -> String {
    metadata()["packages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["id"] == id)
        .map(|p| p["name"].as_str().unwrap().to_string())
        .unwrap()
}

/// The heavy crates the supervisor must never link.
const HEAVY: [&str; 6] = ["zenoh", "axum", "foxglove", "ratatui", "mcap", "plotters"];

#[test]
fn the_supervisor_links_none_of_the_heavy_crates() {
    let all = crates();
    let launch = &all["sge-launch"];
    let reach: BTreeSet<String> = closure(&launch.id)
        .iter()
        .map(|id| package_name(id))
        .collect();
    let heavy: Vec<&&str> = HEAVY.iter().filter(|h| reach.contains(**h)).collect();
    assert!(heavy.is_empty(), "sge-launch links {heavy:?}");
    // The check does see them where they are.
    let sge: BTreeSet<String> = closure(&all["sge"].id)
        .iter()
        .map(|id| package_name(id))
        .collect();
    for h in HEAVY {
        assert!(
            sge.contains(h),
            "sge does not link {h}: is the check looking?"
        );
    }
    assert!(
        reach.len() < sge.len() / 2,
        "{} of {}",
        reach.len(),
        sge.len()
    );
}

#[test]
fn the_sge_crate_is_a_thin_binary() {
    let all = crates();
    let sge = &all["sge"];
    let kinds: Vec<&str> = sge
        .targets
        .iter()
        .filter(|(k, _)| k != "test")
        .map(|(k, _)| k.as_str())
        .collect();
    assert_eq!(kinds, ["bin"], "sge has targets {kinds:?}");
    let src = root().join(&sge.dir).join("src");
    let files: Vec<String> = std::fs::read_dir(&src)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .collect();
    assert_eq!(
        files,
        ["main.rs"],
        "sge/src holds {files:?}: work belongs in a library crate"
    );
    let main = std::fs::read_to_string(src.join("main.rs")).unwrap();
    // Argument types, the exit-code table and dispatch: no command's work.
    assert!(
        main.lines().count() < 250,
        "main.rs is {} lines",
        main.lines().count()
    );
    for f in main_fns(&main) {
        assert!(
            ["checked", "dispatch", "main", "from"].contains(&f.as_str()),
            "main.rs defines fn {f}: move its work into the command's library crate"
        );
    }
}

/// The names of the functions `text` defines.
fn main_fns(text: &str) -> Vec<String> {
    text.lines()
        .filter_map(|l| {
            let l = l.trim_start();
            let rest = l
                .strip_prefix("fn ")
                .or_else(|| l.strip_prefix("pub fn "))?;
            Some(rest.split(['(', '<']).next()?.to_string())
        })
        .collect()
}

/// Every `.rs` file of the workspace's crates (the fuzz workspace aside).
fn all_rust_files() -> Vec<(String, PathBuf)> {
    let mut out = Vec::new();
    for (name, c) in crates() {
        let mut files = Vec::new();
        rust_files(&root().join(&c.dir), &mut files, &root().join(&c.dir));
        out.extend(files.into_iter().map(|f| (name.clone(), f)));
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>, crate_dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().to_string();
        if p.is_dir() {
            // Another crate's folder (services/core inside services/) is
            // its own crate's; target and fuzz are not ours.
            let nested_crate = p != crate_dir && p.join("Cargo.toml").exists();
            if !["target", ".git", "fuzz"].contains(&name.as_str()) && !nested_crate {
                rust_files(&p, out, crate_dir);
            }
        } else if name.ends_with(".rs") {
            out.push(p);
        }
    }
}

/// The literal path of every `include_str!`/`include_bytes!` in `text`.
fn includes(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for mac in ["include_str!(", "include_bytes!("] {
        let mut rest = text;
        while let Some(i) = rest.find(mac) {
            rest = &rest[i + mac.len()..];
            let arg = rest.split(')').next().unwrap_or("").trim();
            out.push(arg.to_string());
        }
    }
    out
}

#[test]
fn embedded_files_stay_inside_their_crate() {
    let all = crates();
    let mut broken = Vec::new();
    let mut seen = 0;
    for (name, file) in all_rust_files() {
        if file.ends_with("tests/tests/layout.rs") {
            continue; // this file names the macros in strings
        }
        let text = std::fs::read_to_string(&file).unwrap();
        for arg in includes(&text) {
            seen += 1;
            let Some(lit) = arg.strip_prefix('"').and_then(|a| a.strip_suffix('"')) else {
                broken.push(format!(
                    "{}: include of a non-literal path {arg}",
                    file.display()
                ));
                continue;
            };
            let mut path = file.parent().unwrap().to_path_buf();
            for part in Path::new(lit).components() {
                match part {
                    std::path::Component::ParentDir => {
                        path.pop();
                    }
                    std::path::Component::Normal(p) => path.push(p),
                    _ => {}
                }
            }
            let crate_dir = root().join(&all[&name].dir);
            if !path.starts_with(&crate_dir) {
                broken.push(format!(
                    "{} embeds {lit}, outside {}",
                    file.strip_prefix(root()).unwrap().display(),
                    all[&name].dir.display()
                ));
            }
        }
    }
    assert!(
        seen >= 5,
        "found only {seen} includes: is the scan looking?"
    );
    assert!(broken.is_empty(), "{}", broken.join("\n"));
}

#[test]
fn unit_tests_follow_one_convention() {
    // A module's unit tests are its module `tests`: inline, or the file
    // `tests.rs` in the module's folder. No `#[path]`, no `x_tests.rs`.
    let mut broken = Vec::new();
    for (_, file) in all_rust_files() {
        let text = std::fs::read_to_string(&file).unwrap();
        let rel = file.strip_prefix(root()).unwrap().display().to_string();
        for (n, line) in text.lines().enumerate() {
            let l = line.trim_start();
            if l.starts_with("#[path") {
                broken.push(format!("{rel}:{}: {l}", n + 1));
            }
            if l.starts_with("mod ") && l.contains("_tests") {
                broken.push(format!("{rel}:{}: {l}", n + 1));
            }
        }
        let name = file.file_name().unwrap().to_string_lossy().to_string();
        if name.ends_with("_tests.rs") {
            broken.push(format!(
                "{rel}: a test file beside its module: move it to tests.rs"
            ));
        }
    }
    assert!(broken.is_empty(), "{}", broken.join("\n"));
}

#[test]
fn anyhow_is_only_in_binaries() {
    let mut broken = Vec::new();
    let mut bins = 0;
    for (name, c) in crates() {
        let bin_sources: Vec<&PathBuf> = c
            .targets
            .iter()
            .filter(|(k, _)| k == "bin")
            .map(|(_, p)| p)
            .collect();
        bins += bin_sources.len();
        let src = root().join(&c.dir).join("src");
        let mut files = Vec::new();
        rust_files(&src, &mut files, &src);
        for f in files {
            if bin_sources.iter().any(|b| **b == f) {
                continue;
            }
            let text = std::fs::read_to_string(&f).unwrap();
            if text.contains("anyhow") {
                broken.push(format!(
                    "{name}: {}",
                    f.strip_prefix(root()).unwrap().display()
                ));
            }
        }
    }
    assert!(bins >= 8, "found {bins} binaries");
    assert!(
        broken.is_empty(),
        "libraries return typed errors (an enum per operation); anyhow is for a binary's main:\n{}",
        broken.join("\n")
    );
}

/// The longest a source file of ours may be, tests aside.
const MAX_LINES: usize = 800;

#[test]
fn no_source_file_is_over_800_lines() {
    let mut files = Vec::new();
    for c in crates().values() {
        let src = root().join(&c.dir).join("src");
        rust_files(&src, &mut files, &src);
    }
    assert!(files.len() > 50, "found only {} files", files.len());
    let long: Vec<String> = files
        .iter()
        .filter(|f| f.file_name().is_some_and(|n| n != "tests.rs"))
        .filter_map(|f| {
            let n = std::fs::read_to_string(f).ok()?.lines().count();
            (n > MAX_LINES)
                .then(|| format!("{} ({n} lines)", f.strip_prefix(root()).unwrap().display()))
        })
        .collect();
    assert!(
        long.is_empty(),
        "split these by concern (tests may move to the module's tests.rs):\n{}",
        long.join("\n")
    );
}

#[test]
fn long_functions_are_refused_by_clippy() {
    // clippy::too_many_lines is on for every crate ([workspace.lints]) at
    // the threshold of clippy.toml; a crate's own clippy.toml repeats it.
    let ws = std::fs::read_to_string(root().join("Cargo.toml")).unwrap();
    assert!(
        ws.contains("too_many_lines = \"warn\""),
        "the lint is not on"
    );
    let mut configs = vec![root().join("clippy.toml")];
    for c in crates().values() {
        let own = root().join(&c.dir).join("clippy.toml");
        if own.exists() {
            configs.push(own);
        }
    }
    for cfg in configs {
        let text =
            std::fs::read_to_string(&cfg).unwrap_or_else(|e| panic!("{}: {e}", cfg.display()));
        let threshold: usize = text
            .lines()
            .find_map(|l| l.strip_prefix("too-many-lines-threshold"))
            .and_then(|v| v.trim_start_matches([' ', '=']).trim().parse().ok())
            .unwrap_or_else(|| panic!("{} sets no too-many-lines-threshold", cfg.display()));
        assert!(threshold <= 120, "{}: {threshold}", cfg.display());
    }
}

#[test]
fn a_module_name_means_one_thing() {
    // File modules whose name is in more than one crate: each such name
    // has one meaning across the workspace (docs/architecture.md).
    let shared_meaning: BTreeMap<&str, &str> = [
        ("lib", "a crate's root"),
        ("main", "a binary's root"),
        ("mod", "a module folder's root"),
        ("tests", "a module's unit tests"),
        ("common", "an integration-test folder's shared fixture"),
        ("run", "a service process's loop"),
        ("camera", "the camera (device, wire type, diagnostic)"),
        ("vicon", "the Vicon object stream (device, diagnostic)"),
        ("speech", "speech (device, wire type, diagnostic)"),
        ("face", "the face and its cues (device, wire type)"),
        ("motor", "the motor (wire type, process)"),
        ("belief", "beliefs (learner, wire type)"),
        ("learner", "the learner (its state, wire type)"),
        ("trace", "the core's input trace (wire type, its decoding)"),
        ("sim", "the simulated world (box, world process, wire type)"),
        ("report", "a Markdown/SVG report (bench, experiment, study)"),
        ("session", "one learning session (in process, a study's)"),
        ("stats", "statistics of measurements"),
        ("summary", "what a command did, at its end (run, bridge)"),
        ("bench", "a benchmark command"),
        ("checkpoint", "the task checkpoint"),
        ("record", "recording samples (Vicon packets, MCAP)"),
        ("live", "a view of the live graph (console, Foxglove)"),
        ("experiment", "the paper's experiment"),
        ("log", "a session's log"),
        ("config", "configuration of its module"),
        ("files", "the files a command writes"),
        ("mock", "mock publishers"),
        ("chaos", "fault injection"),
        ("tap", "a raw subscriber on any topic"),
        ("io", "the core's ports"),
        (
            "attach",
            "observers attached to a run (the interface, its observers)",
        ),
        (
            "capture",
            "taking a source's samples in (a mocap device, a study's topics)",
        ),
        (
            "check",
            "checking an input before it is used (a graph, recordings)",
        ),
        ("error", "a module's error types"),
        (
            "eval",
            "the speech recognizer's evaluation (the runner, its command)",
        ),
        ("state", "the state of its owner (the box, the learner)"),
        ("topic", "the registry's topics (their QoS, a mock of any)"),
        ("types", "a module's plain data types"),
        (
            "validate",
            "validating an input (a box file, a motor command)",
        ),
    ]
    .into_iter()
    .collect();
    let mut by_name: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (name, file) in all_rust_files() {
        let rel = file.strip_prefix(root()).unwrap().to_path_buf();
        if rel
            .components()
            .any(|c| c.as_os_str() == "tests" || c.as_os_str() == "benches")
        {
            continue;
        }
        let stem = file.file_stem().unwrap().to_string_lossy().to_string();
        by_name.entry(stem).or_default().insert(name);
    }
    let unexplained: Vec<String> = by_name
        .iter()
        .filter(|(stem, crates)| crates.len() > 1 && !shared_meaning.contains_key(stem.as_str()))
        .map(|(stem, crates)| format!("{stem}.rs in {crates:?}"))
        .collect();
    assert!(
        unexplained.is_empty(),
        "module names used by several crates with no shared meaning:\n{}",
        unexplained.join("\n")
    );
    for banned in ["iox", "summary_cmd", "experiment_cmd"] {
        assert!(!by_name.contains_key(banned), "a module named {banned}");
    }
}
