//! The prefix lock: one `sge run` per iceoryx2 prefix, checked atomically.
//!
//! Listing live nodes is not enough: two runs started at the same instant
//! both see no rival and both start. The lock is `flock(LOCK_EX | LOCK_NB)`
//! on `<temp>/sge-run-<prefix>.lock`, taken before anything else and held
//! (the open file) for the whole run; the kernel drops it when the process
//! ends, even by SIGKILL, so a crashed run never holds a stale lock. The
//! holder's pid is written into the file for the error message. The file
//! of a prefix no run holds is removed by the next run's housekeeping
//! ([`crate::runs`]).
//!
//! # Examples
//!
//! ```
//! use sge_launch::lock::PrefixLock;
//!
//! let prefix = format!("sge_doc_lock_{}_", std::process::id());
//! let held = PrefixLock::acquire(&prefix).unwrap();
//! assert!(PrefixLock::acquire(&prefix).is_err()); // a second run is refused
//! drop(held);
//! assert!(PrefixLock::acquire(&prefix).is_ok());
//! ```

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// The lock could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another run holds it.
    #[error("sge-run (pid {holder}) holds the prefix lock {path}")]
    Held {
        /// The lock file.
        path: String,
        /// The pid written by the holder (`?` if unreadable).
        holder: String,
    },
    /// The lock file could not be opened or locked.
    #[error("cannot lock {path}: {source}")]
    Io {
        /// The lock file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
}

/// The held lock of one prefix; released on drop (or when the process ends).
#[derive(Debug)]
pub struct PrefixLock {
    _file: File,
    path: PathBuf,
}

impl PrefixLock {
    /// The lock file of `prefix`.
    pub fn path_for(prefix: &str) -> PathBuf {
        std::env::temp_dir().join(format!("sge-run-{prefix}.lock"))
    }

    /// Takes the lock of `prefix` without waiting.
    ///
    /// # Errors
    /// [`LockError::Held`] if another process holds it, [`LockError::Io`]
    /// if the file cannot be opened or locked.
    pub fn acquire(prefix: &str) -> Result<Self, LockError> {
        Self::acquire_at(Self::path_for(prefix))
    }

    /// Takes the lock file `path` without waiting (see [`acquire`](Self::acquire)).
    ///
    /// Housekeeping removes the lock files no run holds
    /// ([`crate::runs::housekeep`]: lock, unlink, let go). So that two runs
    /// never hold two different files of one path, a lock is kept only if
    /// the path still names the locked file afterwards; else the file is
    /// opened again. A refusal by a holder whose pid is dead is such a
    /// removal in progress, and is retried briefly too.
    ///
    /// # Errors
    /// As [`acquire`](Self::acquire).
    pub fn acquire_at(path: PathBuf) -> Result<Self, LockError> {
        let mut tries = 0;
        loop {
            tries += 1;
            match Self::try_once(&path)? {
                Attempt::Held(lock) => return Ok(lock),
                Attempt::Unlinked => continue,
                Attempt::Refused(holder) => {
                    let holder_dead = holder
                        .parse::<u32>()
                        .is_ok_and(|pid| !crate::runs::pid_alive(pid));
                    if holder_dead && tries < 50 {
                        // Housekeeping holds it for a few microseconds.
                        std::thread::sleep(std::time::Duration::from_millis(2));
                        continue;
                    }
                    return Err(LockError::Held {
                        path: path.display().to_string(),
                        holder: if holder.is_empty() {
                            "?".into()
                        } else {
                            holder
                        },
                    });
                }
            }
        }
    }

    fn try_once(path: &Path) -> Result<Attempt, LockError> {
        let io = |source| LockError::Io {
            path: path.display().to_string(),
            source,
        };
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(io)?;
        if !try_flock(&file) {
            let err = std::io::Error::last_os_error();
            if err.raw_os_error() != Some(libc::EWOULDBLOCK) {
                return Err(io(err));
            }
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            return Ok(Attempt::Refused(holder.trim().to_owned()));
        }
        let same = match (file.metadata(), std::fs::metadata(path)) {
            (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
            _ => false,
        };
        if !same {
            return Ok(Attempt::Unlinked);
        }
        file.set_len(0).map_err(io)?;
        file.seek(SeekFrom::Start(0)).map_err(io)?;
        writeln!(file, "{}", std::process::id()).map_err(io)?;
        Ok(Attempt::Held(Self {
            _file: file,
            path: path.to_path_buf(),
        }))
    }

    /// The lock file.
    pub fn path(&self) -> &std::path::Path {
        &self.path
    }
}

/// One try at the lock.
enum Attempt {
    Held(PrefixLock),
    /// The file was removed between open and flock: open it again.
    Unlinked,
    /// Another process holds it; its pid as written.
    Refused(String),
}

#[allow(unsafe_code)] // flock(2)
fn try_flock(file: &File) -> bool {
    // SAFETY: flock on a file descriptor we own; no memory is passed.
    unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) == 0 }
}
