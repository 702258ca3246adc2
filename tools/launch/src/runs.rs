//! The run folders of `sge run` in the temp folder, and their housekeeping.
//!
//! Every `sge run` without `--run-dir` makes `<temp>/sge-run-<prefix><pid>`
//! (its process logs, its default checkpoint) and takes the prefix's lock
//! `<temp>/sge-run-<prefix>.lock` ([`crate::lock`]). While it runs it holds
//! `run.lock` inside its folder ([`RunDirLock`]), so anyone can tell a
//! running run's folder from a finished one without disturbing it.
//!
//! [`housekeep`] keeps the newest `keep` folders of each prefix
//! ([`DEFAULT_KEEP_RUNS`]; `sge run --keep-runs N`, `--keep-logs` keeps all)
//! and removes the lock files of prefixes no run holds. It never removes the
//! folder of a running run (its `run.lock` is held, or, for a folder older
//! than `run.lock`, its pid is alive), a folder named with `--run-dir`
//! (marked [`NAMED_MARKER`]), or anything another user owns.
//!
//! # Examples
//! ```
//! use sge_launch::runs::{housekeep, run_folders};
//!
//! let root = std::env::temp_dir().join(format!("sge-runs-doc-{}", std::process::id()));
//! for pid in [4000001, 4000002, 4000003] {
//!     std::fs::create_dir_all(root.join(format!("sge-run-demo_{pid}"))).unwrap();
//! }
//! let report = housekeep(&root, 2).unwrap();
//! assert_eq!(report.folders_removed.len(), 1);
//! assert_eq!(run_folders(&root, Some("demo_")).len(), 2);
//! std::fs::remove_dir_all(root).unwrap();
//! ```

use std::fs::{File, OpenOptions};
use std::os::fd::AsRawFd;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// How many run folders of each prefix [`housekeep`] keeps by default.
pub const DEFAULT_KEEP_RUNS: usize = 10;
/// The file inside a run folder that the run holds locked while it runs.
pub const RUN_LOCK_FILE: &str = "run.lock";
/// The file marking a folder named with `--run-dir`: housekeeping leaves it.
pub const NAMED_MARKER: &str = ".sge-run-dir-named";
/// The start of every run folder's and lock file's name.
pub const RUN_PREFIX: &str = "sge-run-";

/// One run folder in the temp folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunFolder {
    /// The folder.
    pub path: PathBuf,
    /// The run's iceoryx2 prefix.
    pub prefix: String,
    /// The pid of its `sge run`.
    pub pid: u32,
    /// When the run started: the time of its `run.lock` (made at the
    /// start, never written), else of the folder.
    pub modified: SystemTime,
    /// Its run is still going.
    pub running: bool,
    /// Named with `--run-dir` (never removed by housekeeping).
    pub named: bool,
}

/// The prefix and pid of a run folder's or lock file's name, if it has
/// that shape: `sge-run-<prefix><pid>`, the prefix valid and ending in `_`.
pub fn parse_run_name(name: &str) -> Option<(String, u32)> {
    let rest = name.strip_prefix(RUN_PREFIX)?;
    let cut = rest.rfind('_')? + 1;
    let (prefix, pid) = rest.split_at(cut);
    if pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    sge_ipc::Prefix::new(prefix).ok()?;
    Some((prefix.to_owned(), pid.parse().ok()?))
}

fn my_uid() -> u32 {
    #[allow(unsafe_code)]
    // SAFETY: geteuid(2) takes nothing and cannot fail.
    unsafe {
        libc::geteuid()
    }
}

/// Whether a process `pid` exists (ours or another user's).
pub(crate) fn pid_alive(pid: u32) -> bool {
    let Ok(pid) = i32::try_from(pid) else {
        return false;
    };
    #[allow(unsafe_code)]
    // SAFETY: kill(2) with signal 0 sends nothing; it only checks the pid.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

#[allow(unsafe_code)] // flock(2)
fn try_flock(file: &File, how: i32) -> bool {
    // SAFETY: flock on a file descriptor we own; no memory is passed.
    unsafe { libc::flock(file.as_raw_fd(), how | libc::LOCK_NB) == 0 }
}

/// Whether the run of folder `dir` (named for `pid`) is still going: its
/// `run.lock` is held; a folder without one (made before `run.lock`
/// existed) counts as running while `pid` is alive.
pub fn is_running(dir: &Path, pid: u32) -> bool {
    match File::open(dir.join(RUN_LOCK_FILE)) {
        // A shared lock conflicts only with the run's exclusive one, and is
        // let go at once: the run is never disturbed.
        Ok(f) => !try_flock(&f, libc::LOCK_SH),
        Err(_) => pid_alive(pid),
    }
}

/// The run folders under `root` (the temp folder) owned by this user, of
/// `prefix` or of every prefix, newest first.
pub fn run_folders(root: &Path, prefix: Option<&str>) -> Vec<RunFolder> {
    let Ok(entries) = std::fs::read_dir(root) else {
        return Vec::new();
    };
    let uid = my_uid();
    let mut out: Vec<RunFolder> = entries
        .filter_map(Result::ok)
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let (p, pid) = parse_run_name(&name)?;
            if prefix.is_some_and(|want| want != p) {
                return None;
            }
            // Not followed: a link or another user's folder is not ours.
            let meta = std::fs::symlink_metadata(e.path()).ok()?;
            if !meta.is_dir() || meta.uid() != uid {
                return None;
            }
            let path = e.path();
            let started = std::fs::symlink_metadata(path.join(RUN_LOCK_FILE))
                .and_then(|m| m.modified())
                .or_else(|_| meta.modified())
                .unwrap_or(SystemTime::UNIX_EPOCH);
            Some(RunFolder {
                running: is_running(&path, pid),
                named: path.join(NAMED_MARKER).exists(),
                modified: started,
                prefix: p,
                pid,
                path,
            })
        })
        .collect();
    out.sort_by(|a, b| b.modified.cmp(&a.modified).then(b.pid.cmp(&a.pid)));
    out
}

/// What [`housekeep`] removed, and what it could not.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Housekeeping {
    /// Run folders removed.
    pub folders_removed: Vec<PathBuf>,
    /// Stale prefix lock files removed.
    pub locks_removed: Vec<PathBuf>,
    /// What could not be removed, and why.
    pub failures: Vec<String>,
}

/// Keeps the newest `keep` finished-or-running folders of each prefix
/// under `root` and removes the older ones that are neither running nor
/// named; removes the prefix lock files (`sge-run-<prefix>.lock`) that no
/// run holds. Only this user's files are touched.
///
/// # Errors
/// The I/O error if `root` cannot be listed.
pub fn housekeep(root: &Path, keep: usize) -> std::io::Result<Housekeeping> {
    let mut report = Housekeeping::default();
    let mut seen: std::collections::BTreeMap<String, usize> = Default::default();
    for f in run_folders(root, None) {
        let n = seen.entry(f.prefix.clone()).or_default();
        *n += 1;
        if *n <= keep || f.running || f.named {
            continue;
        }
        match std::fs::remove_dir_all(&f.path) {
            Ok(()) => report.folders_removed.push(f.path),
            Err(e) => report
                .failures
                .push(format!("cannot remove {}: {e}", f.path.display())),
        }
    }
    let uid = my_uid();
    for e in std::fs::read_dir(root)?.filter_map(Result::ok) {
        let Some(name) = e.file_name().into_string().ok() else {
            continue;
        };
        let Some(prefix) = name
            .strip_prefix(RUN_PREFIX)
            .and_then(|n| n.strip_suffix(".lock"))
        else {
            continue;
        };
        if sge_ipc::Prefix::new(prefix).is_err() {
            continue;
        }
        let owned =
            std::fs::symlink_metadata(e.path()).is_ok_and(|m| m.is_file() && m.uid() == uid);
        if owned && remove_stale_lock(&e.path()) {
            report.locks_removed.push(e.path());
        }
    }
    Ok(report)
}

/// Removes a prefix lock file if no run holds it: takes the lock, unlinks
/// the file while holding it, lets go. A run that opened the file just
/// before sees it unlinked after its own `flock` and opens a new one
/// ([`PrefixLock::acquire`](crate::lock::PrefixLock::acquire)).
fn remove_stale_lock(path: &Path) -> bool {
    let Ok(file) = OpenOptions::new().read(true).write(true).open(path) else {
        return false;
    };
    if !try_flock(&file, libc::LOCK_EX) {
        return false;
    }
    std::fs::remove_file(path).is_ok()
}

/// Takes `run.lock` of a run folder for the whole run (released on drop,
/// or by the kernel when the process ends), and marks a folder named with
/// `--run-dir` so that housekeeping leaves it.
#[derive(Debug)]
pub struct RunDirLock {
    _file: File,
}

impl RunDirLock {
    /// Takes the lock of `dir`; `named`: the user named the folder.
    ///
    /// # Errors
    /// The I/O error if the files cannot be made, or `WouldBlock` if a run
    /// already uses the folder.
    pub fn acquire(dir: &Path, named: bool) -> std::io::Result<Self> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(dir.join(RUN_LOCK_FILE))?;
        if !try_flock(&file, libc::LOCK_EX) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::WouldBlock,
                format!("another sge run uses the run folder {}", dir.display()),
            ));
        }
        if named {
            std::fs::write(dir.join(NAMED_MARKER), "named with sge run --run-dir\n")?;
        }
        Ok(Self { _file: file })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    struct Root(PathBuf);
    impl Root {
        fn new(name: &str) -> Self {
            let p = std::env::temp_dir().join(format!("sge-runs-{}-{name}", std::process::id()));
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).unwrap();
            Self(p)
        }
        fn run(&self, prefix: &str, pid: u32) -> PathBuf {
            let d = self.0.join(format!("sge-run-{prefix}{pid}"));
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join("core.log"), "x\n").unwrap();
            // Dead, whatever the pid: a released run.lock, started
            // `pid` seconds after the epoch (a clear order).
            drop(RunDirLock::acquire(&d, false).unwrap());
            started_at(&d, pid);
            d
        }
    }
    impl Drop for Root {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// Sets the start time of run folder `d` to `secs` after the epoch.
    pub(crate) fn started_at(d: &Path, secs: u32) {
        let f = File::options()
            .write(true)
            .open(d.join(RUN_LOCK_FILE))
            .unwrap();
        f.set_modified(SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(secs.into()))
            .unwrap();
    }

    #[test]
    fn names_parse_to_prefix_and_pid() {
        assert_eq!(
            parse_run_name("sge-run-sge_123"),
            Some(("sge_".into(), 123))
        );
        assert_eq!(
            parse_run_name("sge-run-sge_t_9_2_77"),
            Some(("sge_t_9_2_".into(), 77))
        );
        for bad in [
            "sge-run-sge_.lock",
            "sge-run-doc-12",
            "sge-run-sge_",
            "other_1",
            "sge-run-a/b_1",
        ] {
            assert_eq!(parse_run_name(bad), None, "{bad}");
        }
    }

    #[test]
    fn the_newest_n_of_each_prefix_stay_and_running_or_named_folders_are_never_removed() {
        let root = Root::new("keep");
        // Oldest first.
        let a: Vec<PathBuf> = (1..=5).map(|i| root.run("p_", 4_100_000 + i)).collect();
        let other = root.run("q_", 4_100_100);
        // The oldest is still running: its run.lock is held.
        let _running = RunDirLock::acquire(&a[0], false).unwrap();
        // The second oldest was named with --run-dir (marking it changes
        // the folder's time, not the run's start).
        drop(RunDirLock::acquire(&a[1], true).unwrap());
        let newest_pid = 4_100_005;
        assert_eq!(run_folders(&root.0, Some("p_"))[0].pid, newest_pid);
        let report = housekeep(&root.0, 2).unwrap();
        assert!(report.failures.is_empty(), "{:?}", report.failures);
        assert_eq!(report.folders_removed, vec![a[2].clone()]);
        for kept in [&a[0], &a[1], &a[3], &a[4], &other] {
            assert!(kept.exists(), "{} removed", kept.display());
        }
        let listed = run_folders(&root.0, Some("p_"));
        assert!(listed[listed.len() - 1].running || listed.iter().any(|f| f.running));
        assert!(listed.iter().any(|f| f.named));
    }

    #[test]
    fn stale_lock_files_go_and_held_ones_stay() {
        let root = Root::new("locks");
        let stale = root.0.join("sge-run-dead_.lock");
        std::fs::write(&stale, "4100200\n").unwrap();
        let held = root.0.join("sge-run-live_.lock");
        std::fs::write(&held, "1\n").unwrap();
        let f = File::open(&held).unwrap();
        assert!(try_flock(&f, libc::LOCK_EX));
        let unrelated = root.0.join("sge-run-x.lock");
        std::fs::write(&unrelated, "").unwrap();
        let report = housekeep(&root.0, 10).unwrap();
        assert_eq!(report.locks_removed, vec![stale.clone()]);
        assert!(!stale.exists());
        assert!(held.exists());
        assert!(unrelated.exists());
    }

    #[test]
    fn a_folder_without_run_lock_counts_as_running_while_its_pid_lives() {
        let root = Root::new("old");
        let me = root.0.join(format!("sge-run-o_{}", std::process::id()));
        std::fs::create_dir_all(&me).unwrap();
        assert!(is_running(&me, std::process::id()));
        let dead = root.0.join("sge-run-o_4199999");
        std::fs::create_dir_all(&dead).unwrap();
        // No such pid (above the default pid_max of 4194304).
        assert!(!is_running(&dead, 4_199_999));
        let report = housekeep(&root.0, 0).unwrap();
        assert_eq!(report.folders_removed, vec![dead]);
        assert!(me.exists());
    }
}
