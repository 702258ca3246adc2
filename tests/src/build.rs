//! The binaries under test: built once per test binary with Cargo, in the
//! profile and target folder of the running test.
//!
//! A system test first calls [`bin`] (or [`ensure_built`]), which runs
//! `cargo test --workspace --no-run <profile> --target-dir <target>` once per
//! test binary and waits for it: the workspace's test build, which builds
//! every binary of the workspace (needed when only this crate's tests run)
//! and, under `cargo test --workspace`, is already done ([`build_args`]).
//!
//! # Examples
//!
//! ```no_run
//! // The `sge` command, built in this test's profile if needed.
//! let sge = sge_tests::build::bin("sge");
//! assert!(sge.ends_with("sge"));
//! ```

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

/// A Cargo command (the running Cargo's, else `cargo` on the path) in the
/// workspace root.
pub fn cargo() -> Command {
    let mut cmd = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    cmd.current_dir(workspace_root());
    cmd
}

static BUILT: Mutex<bool> = Mutex::new(false);

/// The Cargo arguments of the one build of the binaries:
/// `cargo test --workspace --no-run` in this test's profile and target
/// folder.
///
/// Every package with a `[[bin]]` has integration tests, and Cargo builds a
/// package's binaries (`target/<profile>/NAME`) for its integration tests,
/// so the test build of the workspace builds them all, and under
/// `cargo test --workspace` (CI) it is the very build just done: nothing is
/// compiled again. A `cargo build` of the binaries would not be: it
/// resolves and hashes dependencies differently (dev-dependencies, host
/// and target proc-macro crates), and compiled a second copy of nearly
/// every crate; one package subset per test made three or four copies,
/// which filled CI's disk (`tests/tests/build_reuse.rs`).
pub fn build_args(dir: &Path) -> Vec<String> {
    let mut args: Vec<String> = ["test", "--workspace", "--no-run"]
        .map(String::from)
        .to_vec();
    args.extend(profile_args(dir));
    if let Some(target) = dir.parent() {
        args.push("--target-dir".into());
        args.push(target.display().to_string());
    }
    args
}

/// Builds every binary of the workspace, once per test binary (see
/// [`build_args`] for why all of them, not only the ones a test runs).
///
/// # Panics
/// If Cargo fails: the test cannot run without its binaries, and the build
/// output above the panic says why.
pub fn ensure_built() {
    let mut built = BUILT.lock().unwrap_or_else(|e| e.into_inner());
    if *built {
        return;
    }
    let mut cmd = cargo();
    cmd.args(build_args(&profile_dir()));
    eprintln!("sge-tests: building the workspace's binaries: {cmd:?}");
    let status = cmd
        .status()
        .expect("cannot run cargo to build the binaries");
    assert!(status.success(), "building the binaries failed: {status}");
    *built = true;
}

/// The path of the workspace binary `name` (`sge`, `sge-vicon`, …), built
/// if needed.
///
/// # Panics
/// If the build fails or does not produce the binary.
pub fn bin(name: &str) -> PathBuf {
    ensure_built();
    let path = profile_dir().join(name);
    assert!(path.is_file(), "{} was not built", path.display());
    path
}
