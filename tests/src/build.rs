//! The binaries under test: built once per test binary with Cargo, in the
//! profile and target folder of the running test.
//!
//! `cargo test --workspace` builds other packages' `[[bin]]`s only as unit
//! test harnesses, not as the binaries themselves, so a system test first
//! calls [`bin`] (or [`ensure_built`]), which runs
//! `cargo build --bins -p PKG… <profile> --target-dir <target>` for the
//! packages not built yet by this test binary, and waits for it.
//!
//! # Examples
//!
//! ```no_run
//! // The `sge` command, built in this test's profile if needed.
//! let sge = sge_tests::build::bin("sge-tools", "sge");
//! assert!(sge.ends_with("sge"));
//! ```

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

/// The workspace root (the parent of this crate's folder).
pub fn workspace_root() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    here.parent().unwrap_or(here).to_path_buf()
}

/// The folder of this profile's binaries: `target/debug` when the test runs
/// from `target/debug/deps`, `target/release` for `--release`, ….
/// `CARGO_TARGET_DIR` is honoured; the running test's own path decides the
/// profile.
pub fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap_or_default();
    // target/<profile>/deps/<test-binary>
    let from_exe = exe
        .parent()
        .filter(|d| d.file_name().is_some_and(|n| n == "deps"))
        .and_then(Path::parent)
        .map(Path::to_path_buf);
    if let Some(dir) = from_exe {
        return dir;
    }
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("target"));
    target.join("debug")
}

/// The Cargo arguments selecting the profile whose output folder is
/// `dir` (`release` → `--release`, `debug` → `--profile dev`, else
/// `--profile NAME`).
pub fn profile_args(dir: &Path) -> Vec<String> {
    match dir.file_name().and_then(|n| n.to_str()) {
        Some("release") => vec!["--release".into()],
        Some("debug") | None => vec!["--profile".into(), "dev".into()],
        Some(other) => vec!["--profile".into(), other.into()],
    }
}

static BUILT: Mutex<BTreeSet<String>> = Mutex::new(BTreeSet::new());

/// Builds the binaries of `packages` (once per test binary and package).
///
/// # Panics
/// If Cargo fails: the test cannot run without its binaries, and the build
/// output above the panic says why.
pub fn ensure_built(packages: &[&str]) {
    let mut built = BUILT.lock().unwrap_or_else(|e| e.into_inner());
    let missing: Vec<&str> = packages
        .iter()
        .copied()
        .filter(|p| !built.contains(*p))
        .collect();
    if missing.is_empty() {
        return;
    }
    let dir = profile_dir();
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(workspace_root()).args(["build", "--bins"]);
    for p in &missing {
        cmd.args(["-p", p]);
    }
    cmd.args(profile_args(&dir));
    if let Some(target) = dir.parent() {
        cmd.arg("--target-dir").arg(target);
    }
    eprintln!("sge-tests: building {missing:?}: {cmd:?}");
    let status = cmd
        .status()
        .expect("cannot run cargo to build the binaries");
    assert!(status.success(), "building {missing:?} failed: {status}");
    built.extend(missing.iter().map(|p| p.to_string()));
}

/// The path of binary `name` of package `package`, built if needed.
///
/// # Panics
/// If the build fails or does not produce the binary.
pub fn bin(package: &str, name: &str) -> PathBuf {
    ensure_built(&[package]);
    let path = profile_dir().join(name);
    assert!(path.is_file(), "{} was not built", path.display());
    path
}

/// Every service package of the default graph, plus `sge-tools` (the `sge`
/// command).
pub const GRAPH_PACKAGES: &[&str] = &[
    "sge-tools",
    "sge-world",
    "sge-vicon",
    "sge-camera",
    "sge-speech",
    "sge-core",
    "sge-motor",
    "sge-teacher",
];
