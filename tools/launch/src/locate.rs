//! Finding the service binaries of a graph: next to the running `sge`
//! executable, and built there with Cargo when they are missing and `sge`
//! runs from its workspace (so `cargo run --release --bin sge -- run` works
//! on a fresh clone).
//!
//! # Examples
//!
//! ```
//! use std::path::Path;
//! use sge_launch::locate::profile_args;
//!
//! // `sge` in target/release → the services are built with --release.
//! assert_eq!(profile_args(Path::new("/w/target/release")), ["--release"]);
//! assert_eq!(profile_args(Path::new("/w/target/debug")), ["--profile", "dev"]);
//! assert_eq!(profile_args(Path::new("/w/target/bench")), ["--profile", "bench"]);
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::graph::ProcessSpec;

/// Why the binaries could not be found or built.
#[derive(Debug, thiserror::Error)]
pub enum LocateError {
    /// The running executable's folder is unknown.
    #[error("cannot find the folder of the sge executable: {0}")]
    CurrentExe(std::io::Error),
    /// Binaries are missing and `sge` is not running from its workspace.
    #[error(
        "missing next to sge in {dir}: {missing}. Build the services first: \
         `cargo build --release --workspace` (or the profile sge was built with)",
        missing = .missing.join(", ")
    )]
    Missing {
        /// The folder searched.
        dir: String,
        /// The binaries not found.
        missing: Vec<String>,
    },
    /// A binary given as a path does not exist.
    #[error("process {name}: the binary {path} does not exist")]
    MissingPath {
        /// The process.
        name: String,
        /// The path from the graph.
        path: String,
    },
    /// A binary exists but cannot be run (a directory, not executable).
    #[error(transparent)]
    Unusable(#[from] BinaryProblem),
    /// The automatic build ran and failed (or could not start).
    #[error(
        "building the services failed ({command}): {reason}. Fix the build, or run \
         `cargo build --release --workspace` yourself"
    )]
    Build {
        /// The command line that was run.
        command: String,
        /// Exit status or spawn error.
        reason: String,
    },
    /// The build succeeded but some binaries are still missing (a package
    /// does not build a binary of that name).
    #[error(
        "after the build, still missing in {dir}: {missing}. Does each graph \
         `package` build a binary named like `binary`?",
        missing = .missing.join(", ")
    )]
    StillMissing {
        /// The folder searched.
        dir: String,
        /// The binaries not found.
        missing: Vec<String>,
    },
}

/// What is wrong with a process's binary (`sge run --check` lists them all;
/// `sge run` refuses to start on the first).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BinaryProblem {
    /// Nothing at the path.
    #[error("process {name}: the binary {path} does not exist")]
    Missing {
        /// The process.
        name: String,
        /// The path.
        path: String,
    },
    /// A directory where the program should be.
    #[error("process {name}: {path} is a directory, not a program")]
    Directory {
        /// The process.
        name: String,
        /// The path.
        path: String,
    },
    /// A file nobody may execute.
    #[error("process {name}: {path} is not executable (chmod +x {path})")]
    NotExecutable {
        /// The process.
        name: String,
        /// The path.
        path: String,
    },
    /// Not in the binaries' folder, and `sge run` could not build it.
    #[error(
        "process {name}: {binary} is not in {dir}; build the services (`cargo build --release \
         --workspace`) or pass --bin-dir"
    )]
    NotFound {
        /// The process.
        name: String,
        /// The binary's name.
        binary: String,
        /// The folder searched.
        dir: String,
    },
}

/// What is wrong with `path` as the program of process `name`, if anything.
pub fn binary_problem(name: &str, path: &Path) -> Option<BinaryProblem> {
    use std::os::unix::fs::PermissionsExt;
    let p = || (name.to_string(), path.display().to_string());
    match std::fs::metadata(path) {
        Err(_) => {
            let (name, path) = p();
            Some(BinaryProblem::Missing { name, path })
        }
        Ok(m) if m.is_dir() => {
            let (name, path) = p();
            Some(BinaryProblem::Directory { name, path })
        }
        Ok(m) if m.permissions().mode() & 0o111 == 0 => {
            let (name, path) = p();
            Some(BinaryProblem::NotExecutable { name, path })
        }
        Ok(_) => None,
    }
}

/// Every problem with the binaries of `processes` (paths as given; bare
/// names in `bin_dir`, where a missing one is fine if `sge run` would
/// build it: `build` and `bin_dir` in a workspace `sge` runs from).
pub fn check_binaries<'a>(
    processes: impl IntoIterator<Item = &'a ProcessSpec>,
    bin_dir: &Path,
    build: bool,
) -> Vec<BinaryProblem> {
    let buildable = build && workspace_of(bin_dir).is_some_and(|r| invoked_from(&r));
    let mut out = Vec::new();
    for p in processes {
        let path = if p.binary_is_path() {
            PathBuf::from(&p.binary)
        } else {
            bin_dir.join(&p.binary)
        };
        match binary_problem(&p.name, &path) {
            Some(BinaryProblem::Missing { .. }) if !p.binary_is_path() && buildable => {}
            Some(BinaryProblem::Missing { name, .. }) if !p.binary_is_path() => {
                out.push(BinaryProblem::NotFound {
                    name,
                    binary: p.binary.clone(),
                    dir: bin_dir.display().to_string(),
                });
            }
            Some(problem) => out.push(problem),
            None => {}
        }
    }
    out
}

/// The Cargo arguments that select the profile whose output folder is
/// `exe_dir` (`target/release` → `--release`, `target/debug` →
/// `--profile dev`, `target/NAME` → `--profile NAME`).
pub fn profile_args(exe_dir: &Path) -> Vec<String> {
    match exe_dir.file_name().and_then(|n| n.to_str()) {
        Some("release") => vec!["--release".into()],
        Some("debug") | None => vec!["--profile".into(), "dev".into()],
        Some(other) => vec!["--profile".into(), other.into()],
    }
}

/// The Cargo workspace that built the executable in `exe_dir`
/// (`ROOT/target/PROFILE`): `ROOT` if its `Cargo.toml` has `[workspace]`.
pub fn workspace_of(exe_dir: &Path) -> Option<PathBuf> {
    let root = exe_dir.parent()?.parent()?;
    let manifest = std::fs::read_to_string(root.join("Cargo.toml")).ok()?;
    manifest
        .lines()
        .any(|l| l.trim() == "[workspace]")
        .then(|| root.to_path_buf())
}

/// Whether `sge` was started from within `root`: by Cargo (`CARGO` is set)
/// or from a current directory inside it.
fn invoked_from(root: &Path) -> bool {
    if std::env::var_os("CARGO").is_some() {
        return true;
    }
    let (Ok(cwd), Ok(root)) = (std::env::current_dir(), root.canonicalize()) else {
        return false;
    };
    cwd.canonicalize().is_ok_and(|c| c.starts_with(root))
}

/// The running `sge` executable, for starting itself again (bench peers,
/// chaos mocks). When the file was replaced while `sge` runs (a rebuild),
/// Linux names the old one `PATH (deleted)`; the new file at `PATH` is
/// then the one to start.
///
/// # Errors
/// The OS error of [`std::env::current_exe`].
pub fn sge_exe() -> std::io::Result<PathBuf> {
    let exe = std::env::current_exe()?;
    if exe.exists() {
        return Ok(exe);
    }
    let text = exe.to_string_lossy();
    match text.strip_suffix(" (deleted)") {
        Some(original) if Path::new(original).exists() => Ok(PathBuf::from(original)),
        _ => Ok(exe),
    }
}

/// The folder of the running executable.
///
/// # Errors
/// [`LocateError::CurrentExe`].
pub fn exe_dir() -> Result<PathBuf, LocateError> {
    let exe = sge_exe().map_err(LocateError::CurrentExe)?;
    exe.parent().map(Path::to_path_buf).ok_or_else(|| {
        LocateError::CurrentExe(std::io::Error::other("the executable has no parent folder"))
    })
}

/// The executable of every process, by process name. Binaries given as
/// paths must exist; the others are looked up in `bin_dir`. If some are
/// missing and `build` is true and `bin_dir` is `ROOT/target/PROFILE` of a
/// workspace `sge` was started from, runs `cargo build PROFILE -p …` for the
/// missing ones once, telling the user on stderr.
///
/// # Errors
/// [`LocateError`] with what is missing and how to build it.
pub fn resolve<'a>(
    processes: impl IntoIterator<Item = &'a ProcessSpec>,
    bin_dir: &Path,
    build: bool,
) -> Result<BTreeMap<String, PathBuf>, LocateError> {
    let processes: Vec<&ProcessSpec> = processes.into_iter().collect();
    let mut found = BTreeMap::new();
    let mut missing: Vec<&ProcessSpec> = Vec::new();
    for p in &processes {
        if p.binary_is_path() {
            let path = PathBuf::from(&p.binary);
            match binary_problem(&p.name, &path) {
                Some(BinaryProblem::Missing { .. }) => {
                    return Err(LocateError::MissingPath {
                        name: p.name.clone(),
                        path: p.binary.clone(),
                    })
                }
                Some(problem) => return Err(problem.into()),
                None => {}
            }
            found.insert(p.name.clone(), path);
        } else {
            let path = bin_dir.join(&p.binary);
            match binary_problem(&p.name, &path) {
                None => {
                    found.insert(p.name.clone(), path);
                }
                Some(BinaryProblem::Missing { .. }) => missing.push(p),
                Some(problem) => return Err(problem.into()),
            }
        }
    }
    if missing.is_empty() {
        return Ok(found);
    }
    let names =
        |v: &[&ProcessSpec]| -> Vec<String> { v.iter().map(|p| p.binary.clone()).collect() };
    let dir = bin_dir.display().to_string();
    let root = workspace_of(bin_dir).filter(|r| build && invoked_from(r));
    let Some(root) = root else {
        return Err(LocateError::Missing {
            dir,
            missing: names(&missing),
        });
    };
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut packages: Vec<&str> = missing.iter().map(|p| p.package.as_str()).collect();
    packages.sort_unstable();
    packages.dedup();
    let mut args: Vec<String> = vec!["build".into()];
    args.extend(profile_args(bin_dir));
    for p in &packages {
        args.push("-p".into());
        args.push((*p).to_string());
    }
    if let Some(target) = bin_dir.parent() {
        args.push("--target-dir".into());
        args.push(target.display().to_string());
    }
    let command = format!("cargo {}", args.join(" "));
    eprintln!(
        "sge run: {} missing next to sge; building (once): {command}",
        names(&missing).join(", ")
    );
    let status = Command::new(&cargo)
        .args(&args)
        .current_dir(&root)
        .status()
        .map_err(|e| LocateError::Build {
            command: command.clone(),
            reason: e.to_string(),
        })?;
    if !status.success() {
        return Err(LocateError::Build {
            command,
            reason: status.to_string(),
        });
    }
    let mut still = Vec::new();
    for p in missing {
        let path = bin_dir.join(&p.binary);
        if path.is_file() {
            found.insert(p.name.clone(), path);
        } else {
            still.push(p.binary.clone());
        }
    }
    if still.is_empty() {
        Ok(found)
    } else {
        Err(LocateError::StillMissing {
            dir,
            missing: still,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::Graph;

    #[test]
    fn missing_binaries_give_the_build_command() {
        let g = Graph::parse(
            "[[process]]\nname=\"a\"\nbinary=\"sge-not-there\"\n[[process]]\nname=\"b\"\nbinary=\"/bin/sh\"",
        )
        .unwrap();
        let dir = std::env::temp_dir().join(format!("sge-locate-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // Not a workspace's target/PROFILE folder: no build attempted.
        let err = resolve(&g.processes, &dir, true).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("sge-not-there"), "{msg}");
        assert!(msg.contains("cargo build --release --workspace"), "{msg}");
        // A present file that cannot be executed is named as such.
        std::fs::write(dir.join("sge-not-there"), b"").unwrap();
        let err = resolve(&g.processes, &dir, false).unwrap_err();
        assert!(
            matches!(
                err,
                LocateError::Unusable(BinaryProblem::NotExecutable { .. })
            ),
            "{err}"
        );
        // Present executable binaries are found.
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::Permissions::from_mode(0o755);
            std::fs::set_permissions(dir.join("sge-not-there"), mode).unwrap();
        }
        let found = resolve(&g.processes, &dir, false).unwrap();
        assert_eq!(found["a"], dir.join("sge-not-there"));
        assert_eq!(found["b"], PathBuf::from("/bin/sh"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_missing_path_binary_is_an_error() {
        let g = Graph::parse("[[process]]\nname=\"a\"\nbinary=\"./nope/x\"").unwrap();
        let err = resolve(&g.processes, Path::new("/"), true).unwrap_err();
        assert!(matches!(err, LocateError::MissingPath { .. }), "{err}");
    }

    #[test]
    fn workspace_is_found_from_the_target_folder() {
        // This crate's own workspace: tools/launch/../../Cargo.toml has [workspace].
        let root = Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .and_then(Path::parent)
            .unwrap();
        assert_eq!(
            workspace_of(&root.join("target").join("release")).as_deref(),
            Some(root)
        );
        assert_eq!(workspace_of(Path::new("/usr/bin")), None);
    }
}
