//! The layout's rules, checked from the manifests and the sources (see
//! docs/architecture.md): who may depend on whom, and how large a source
//! file may grow. A new dependency or file that breaks a rule fails here,
//! naming it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The workspace root (this crate is `tests/`).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// A workspace crate: its folder and its normal (non-dev) dependencies.
#[derive(Debug)]
struct Crate {
    dir: PathBuf,
    deps: Vec<String>,
}

/// Every member of the workspace by package name.
fn crates() -> BTreeMap<String, Crate> {
    let root = root();
    let ws: toml::Table =
        toml::from_str(&std::fs::read_to_string(root.join("Cargo.toml")).unwrap())
            .expect("the workspace Cargo.toml parses");
    let members = ws["workspace"]["members"].as_array().expect("members");
    let mut out = BTreeMap::new();
    for m in members {
        let dir = root.join(m.as_str().unwrap());
        let text = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
        let manifest: toml::Table = toml::from_str(&text).unwrap();
        let name = manifest["package"]["name"].as_str().unwrap().to_string();
        let deps = manifest
            .get("dependencies")
            .and_then(|d| d.as_table())
            .map(|t| t.keys().cloned().collect())
            .unwrap_or_default();
        out.insert(name, Crate { dir, deps });
    }
    out
}

/// Whether the crate lives under `services/`.
fn is_service(c: &Crate) -> bool {
    c.dir.strip_prefix(root()).unwrap().starts_with("services")
}

#[test]
fn dependencies_point_down() {
    let all = crates();
    let workspace: Vec<&String> = all.keys().collect();
    let ours = |c: &Crate| -> Vec<String> {
        c.deps
            .iter()
            .filter(|d| workspace.contains(d))
            .cloned()
            .collect()
    };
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
                deps.is_empty() && !c.deps.iter().any(|d| d.starts_with("iceoryx2")),
                format!("sge-learner depends on {:?}", c.deps),
            ),
            // Devices: wire types only, never iceoryx2.
            "sge-hal" => rule(
                deps.iter().all(|d| d == "sge-types")
                    && !c.deps.iter().any(|d| d.starts_with("iceoryx2")),
                format!("sge-hal depends on {:?}", c.deps),
            ),
            // The simulation: learner, hal, types; no IPC, no command line.
            "sge-sim" => rule(
                deps.iter()
                    .all(|d| ["sge-types", "sge-learner", "sge-hal"].contains(&d.as_str()))
                    && !c.deps.iter().any(|d| {
                        d.starts_with("iceoryx2")
                            || ["clap", "indicatif", "plotters"].contains(&d.as_str())
                    }),
                format!("sge-sim depends on {:?}", c.deps),
            ),
            // The command: no service crate but sge-ipc.
            "sge-tools" => {
                let services: Vec<&String> = deps
                    .iter()
                    .filter(|d| is_service(&all[*d]) && d.as_str() != "sge-ipc")
                    .collect();
                rule(
                    services.is_empty(),
                    format!("sge-tools depends on the service crates {services:?}"),
                );
            }
            // A service: never the command crate, never another service but sge-ipc.
            _ if is_service(c) => {
                let bad: Vec<&String> = deps
                    .iter()
                    .filter(|d| {
                        d.as_str() == "sge-tools"
                            || (is_service(&all[*d]) && d.as_str() != "sge-ipc")
                    })
                    .collect();
                rule(bad.is_empty(), format!("service {name} depends on {bad:?}"));
            }
            _ => {}
        }
    }
    assert!(
        broken.is_empty(),
        "layout rules broken:\n{}",
        broken.join("\n")
    );
    // The rules did look at the crates they name.
    for name in [
        "sge-types",
        "sge-learner",
        "sge-hal",
        "sge-sim",
        "sge-tools",
        "sge-ipc",
        "sge-core",
    ] {
        assert!(all.contains_key(name), "{name} is not a workspace member");
    }
}

/// The longest a source file of ours may be, tests aside.
const MAX_LINES: usize = 800;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().to_string();
        if p.is_dir() {
            if !["target", ".git", "fuzz", "tests", "benches", "examples"].contains(&name.as_str())
            {
                rust_files(&p, out);
            }
        } else if name.ends_with(".rs") && name != "tests.rs" {
            out.push(p);
        }
    }
}

#[test]
fn no_source_file_is_over_800_lines() {
    let mut files = Vec::new();
    for c in crates().values() {
        rust_files(&c.dir.join("src"), &mut files);
    }
    assert!(files.len() > 50, "found only {} files", files.len());
    let long: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let n = std::fs::read_to_string(f).ok()?.lines().count();
            (n > MAX_LINES)
                .then(|| format!("{} ({n} lines)", f.strip_prefix(root()).unwrap().display()))
        })
        .collect();
    assert!(
        long.is_empty(),
        "split these by concern (tests may move to a tests.rs beside them):\n{}",
        long.join("\n")
    );
}
