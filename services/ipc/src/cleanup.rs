//! Cleaning up after crashed processes: [`remove_stale_nodes`] (iceoryx2
//! dead-node detection), and the files of a prefix ([`prefix_shm_files`],
//! [`remove_prefix_files`]) for tests.
//!
//! `kill -9` of a node leaves its shared memory in `/dev/shm` and its node
//! files under the iceoryx2 root directory (default `/tmp/iceoryx2`).
//! iceoryx2 cleans up dead nodes when a node is created or dropped and when a
//! service is opened; a supervisor should also call [`remove_stale_nodes`].
//! Each prefix keeps one tiny `<prefix>..._node.<version>.global_mgmt` file in
//! `/dev/shm` even after a clean exit; tests remove their own prefix's files.
//!
//! # Examples
//!
//! ```
//! use sge_ipc::{prefix_shm_files, remove_stale_nodes, TestPrefix};
//!
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-cleanup-doc", t.config()).unwrap();
//! assert!(!prefix_shm_files(t.prefix().as_str()).is_empty());
//! assert_eq!(remove_stale_nodes(t.config()).unwrap(), 0); // nobody died
//! drop(node);
//! ```

use std::path::{Path, PathBuf};

use iceoryx2::node::NodeListFailure;
use iceoryx2::prelude::*;

/// The default iceoryx2 root directory (node and service description files).
pub const ICEORYX2_ROOT_DIR: &str = "/tmp/iceoryx2";
/// Where POSIX shared memory lives on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// Listing the nodes of a domain failed.
#[derive(Debug, thiserror::Error)]
#[error("cannot list iceoryx2 nodes: {0:?}; check permissions of /dev/shm and /tmp/iceoryx2")]
pub struct StaleCleanupError(pub NodeListFailure);

/// Removes the resources of every dead node of `cfg`'s domain (a process that
/// died without cleaning up); returns how many dead nodes were removed.
/// Nodes whose cleanup fails (e.g. another process is cleaning them) are
/// logged and not counted.
///
/// # Errors
/// [`StaleCleanupError`] if the nodes cannot be listed.
pub fn remove_stale_nodes(cfg: &Config) -> Result<usize, StaleCleanupError> {
    let mut removed = 0;
    Node::<ipc::Service>::list(cfg, |state| {
        if let NodeState::Dead(view) = state {
            match view.try_remove_stale_resources() {
                Ok(()) => removed += 1,
                Err(e) => tracing::warn!(error = ?e, "could not remove a dead node's resources"),
            }
        }
        CallbackProgression::Continue
    })
    .map_err(StaleCleanupError)?;
    Ok(removed)
}

/// Every file whose name starts with `prefix`, in `/dev/shm` and (up to three
/// levels deep) under `/tmp/iceoryx2`. Sorted.
pub fn prefix_shm_files(prefix: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if prefix.is_empty() {
        return out;
    }
    collect(Path::new(SHM_DIR), prefix, 0, &mut out);
    collect(Path::new(ICEORYX2_ROOT_DIR), prefix, 3, &mut out);
    out.sort();
    out
}

fn collect(dir: &Path, prefix: &str, depth: usize, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let is_dir = entry.file_type().map(|t| t.is_dir()).unwrap_or(false);
        if is_dir {
            if depth > 0 {
                collect(&path, prefix, depth - 1, out);
            }
        } else if entry.file_name().to_string_lossy().starts_with(prefix) {
            out.push(path);
        }
    }
}

/// Removes [`prefix_shm_files`]`(prefix)`; returns how many were removed.
/// For tests, after all nodes of the prefix are gone. Does nothing for an
/// empty prefix.
pub fn remove_prefix_files(prefix: &str) -> usize {
    prefix_shm_files(prefix)
        .iter()
        .filter(|p| std::fs::remove_file(p).is_ok())
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TestPrefix;

    #[test]
    fn files_of_a_prefix_are_found_and_removed() {
        let t = TestPrefix::new();
        let prefix = t.prefix().as_str().to_string();
        {
            let node = crate::node("sge-cleanup-test", t.config()).unwrap();
            let _sub = crate::Subscriber::create(&node, &crate::topic::CORE_HEARTBEAT).unwrap();
            assert!(prefix_shm_files(&prefix).len() >= 2);
        }
        remove_prefix_files(&prefix);
        assert!(prefix_shm_files(&prefix).is_empty());
        assert!(prefix_shm_files("").is_empty());
    }
}
