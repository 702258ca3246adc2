//! Cleaning up after crashed processes and after tests, in one place:
//! [`remove_stale_nodes`] (iceoryx2 dead-node detection), and the files of
//! a prefix ([`is_prefix_file`], [`prefix_files`], [`remove_prefix_files`]).
//!
//! `kill -9` of a node leaves its shared memory in `/dev/shm` and its node
//! files under the iceoryx2 root directory (default `/tmp/iceoryx2`).
//! iceoryx2 cleans up dead nodes when a node is created or dropped and when a
//! service is opened; a supervisor should also call [`remove_stale_nodes`].
//! Each prefix keeps one tiny `<prefix><hash>_node.<version>.global_mgmt`
//! file in `/dev/shm` even after a clean exit; the supervisor and the tests
//! remove their own prefix's files, and only those: a file is a prefix's
//! when its name is the prefix followed by one of iceoryx2's shapes
//! ([`is_prefix_file`]), never merely when it starts with the prefix.
//!
//! # Examples
//!
//! ```
//! use sge_ipc::{prefix_files, remove_stale_nodes, TestPrefix};
//!
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-cleanup-doc", t.config()).unwrap();
//! assert!(!prefix_files(t.prefix().as_str()).is_empty());
//! assert_eq!(remove_stale_nodes(t.config()).unwrap().removed, 0); // nobody died
//! drop(node);
//! ```

use std::path::{Path, PathBuf};

use iceoryx2::prelude::*;

use crate::nodes::{list_nodes, NodeListError};
use crate::prefix::{Prefix, PrefixError};

/// Where iceoryx2 0.10 keeps its non-shm files on Linux (`global.root-path`).
pub const ICEORYX2_ROOT_DIR: &str = "/tmp/iceoryx2";
/// Where POSIX shared memory lives on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// What [`remove_stale_nodes`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct StaleCleanup {
    /// Dead nodes whose resources were removed.
    pub removed: u32,
    /// Dead nodes whose resources could not be removed (permissions, another
    /// cleaner at work, another iceoryx2 version): still listed afterwards.
    pub failed: u32,
}

impl std::ops::AddAssign for StaleCleanup {
    fn add_assign(&mut self, o: Self) {
        self.removed += o.removed;
        self.failed += o.failed;
    }
}

/// Removes the resources of every dead node of `cfg`'s domain (a process
/// that died without cleaning up, e.g. by SIGKILL). A node whose cleanup
/// fails (another process is cleaning it, permissions) is logged and
/// counted in [`StaleCleanup::failed`].
///
/// # Errors
/// [`NodeListError`] if the nodes cannot be listed.
pub fn remove_stale_nodes(cfg: &Config) -> Result<StaleCleanup, NodeListError> {
    let mut removed = 0u32;
    Node::<ipc::Service>::list(cfg, |state| {
        if let NodeState::Dead(view) = state {
            match view.try_remove_stale_resources() {
                Ok(()) => removed = removed.saturating_add(1),
                Err(e) => tracing::warn!(error = ?e, "could not remove a dead node's resources"),
            }
        }
        CallbackProgression::Continue
    })
    .map_err(NodeListError)?;
    let failed = list_nodes(cfg)?.iter().filter(|n| !n.alive).count();
    Ok(StaleCleanup {
        removed,
        failed: u32::try_from(failed).unwrap_or(u32::MAX),
    })
}

/// Whether `name` is a file iceoryx2 0.10 made for `prefix`: the prefix
/// followed by one of the shapes iceoryx2 uses — a 40-digit lowercase hex
/// hash then `.` or `_` (services, their data segments, connections, the
/// global management segment), decimal digits then `.` (node monitors,
/// events, port tags), or `node.` (node details). A plain `starts_with`
/// would also match the files of a longer prefix: the default `sge_` is the
/// start of every test prefix `sge_st_…`. With the prefix rule of
/// [`Prefix::new`] (ends in `_`, no `.`, at most 40 characters) no file of
/// another valid prefix has one of these shapes after this prefix.
pub fn is_prefix_file(name: &str, prefix: &str) -> bool {
    let Some(rest) = name.strip_prefix(prefix) else {
        return false;
    };
    let b = rest.as_bytes();
    let hash = b.len() > 40
        && b[..40]
            .iter()
            .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase())
        && matches!(b[40], b'.' | b'_');
    let digits = b.iter().take_while(|c| c.is_ascii_digit()).count();
    let id = digits > 0 && b.get(digits) == Some(&b'.');
    hash || id || rest.starts_with("node.")
}

/// The files of `prefix` ([`is_prefix_file`]) in `/dev/shm` and (up to four
/// folders deep) under the iceoryx2 root folder, sorted. Empty for an
/// invalid prefix.
pub fn prefix_files(prefix: &str) -> Vec<PathBuf> {
    prefix_files_in(prefix, &[Path::new(SHM_DIR), Path::new(ICEORYX2_ROOT_DIR)])
}

/// [`prefix_files`] in the given folders (for tests).
pub fn prefix_files_in(prefix: &str, dirs: &[&Path]) -> Vec<PathBuf> {
    let mut found = Vec::new();
    if Prefix::new(prefix).is_err() {
        return found;
    }
    for dir in dirs {
        find_in(dir, prefix, &mut found, 0);
    }
    found.sort();
    found
}

/// Removes every file of `prefix` ([`prefix_files`]) from `/dev/shm` and
/// the iceoryx2 root folder, and the node folders this leaves empty;
/// returns what it removed. Only call this when no node of the prefix is
/// alive (after [`list_nodes`]).
///
/// # Errors
/// [`PrefixError`] for an invalid prefix (nothing is removed).
pub fn remove_prefix_files(prefix: &str) -> Result<Vec<PathBuf>, PrefixError> {
    remove_prefix_files_in(prefix, &[Path::new(SHM_DIR), Path::new(ICEORYX2_ROOT_DIR)])
}

/// [`remove_prefix_files`] in the given folders (for tests).
///
/// # Errors
/// [`PrefixError`] for an invalid prefix (nothing is removed).
pub fn remove_prefix_files_in(prefix: &str, dirs: &[&Path]) -> Result<Vec<PathBuf>, PrefixError> {
    Prefix::new(prefix)?;
    let mut removed = Vec::new();
    for path in prefix_files_in(prefix, dirs) {
        if std::fs::remove_file(&path).is_ok() {
            // A node's folder (named by its id) holds only that node's
            // files: remove it once empty (remove_dir fails otherwise).
            let node_folder = path.parent().filter(|p| {
                p.parent()
                    .and_then(Path::file_name)
                    .is_some_and(|n| n == "nodes")
            });
            if let Some(folder) = node_folder {
                let _ = std::fs::remove_dir(folder);
            }
            removed.push(path);
        }
    }
    Ok(removed)
}

fn find_in(dir: &Path, prefix: &str, found: &mut Vec<PathBuf>, depth: u32) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let Ok(ft) = e.file_type() else { continue };
        let path = e.path();
        if ft.is_dir() {
            if depth < 4 {
                find_in(&path, prefix, found, depth + 1);
            }
        } else if is_prefix_file(&e.file_name().to_string_lossy(), prefix) {
            found.push(path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: &str = "0354a209029e7d094a819e2d4030ea331e6caaf0";

    /// Every shape of file iceoryx2 0.10 makes after a prefix.
    fn shapes() -> Vec<String> {
        vec![
            format!("{H}.service"),
            format!("{H}.service_tag"),
            format!("{H}_1029966333863531795085587910702.data"),
            format!("{H}_554597358740884004476643446830__mgmt.data"),
            format!("{H}_1_2.connection"),
            format!("{H}_node.0_10_0.global_mgmt"),
            "316912871198058640116847480878.event".into(),
            "158456335067107720523822402522.node_monitor".into(),
            "2345.event".into(),
            "node.details".into(),
        ]
    }

    #[test]
    fn prefix_files_are_recognized_by_their_iceoryx2_shape() {
        for rest in shapes() {
            assert!(is_prefix_file(&format!("sge_{rest}"), "sge_"), "{rest}");
            // The same file of a longer prefix is not the default prefix's.
            assert!(
                !is_prefix_file(&format!("sge_st_1_x_{rest}"), "sge_"),
                "{rest}"
            );
        }
        for other in [
            "sge_",
            "sge_x",
            "sge_12_abc",
            "sge_1_2.event",
            "iox2_node.details",
        ] {
            assert!(!is_prefix_file(other, "sge_"), "{other}");
        }
    }

    /// The prefixes `x_1_` and `x_12_` (and `x_` beside both) never touch
    /// each other's files: each removal takes exactly its own.
    #[test]
    fn neighbouring_prefixes_never_touch_each_others_files() {
        let root = std::env::temp_dir().join(format!("sge-ipc-neighbours-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let prefixes = ["x_1_", "x_12_", "x_", "x_1_2_"];
        for p in prefixes {
            let node_dir = root.join("nodes").join(format!("{p}9"));
            std::fs::create_dir_all(&node_dir).unwrap();
            for rest in shapes() {
                std::fs::write(root.join(format!("{p}{rest}")), b"x").unwrap();
            }
            std::fs::write(node_dir.join(format!("{p}node.details")), b"x").unwrap();
        }
        let per_prefix = shapes().len() + 1;
        for p in prefixes {
            let mine = prefix_files_in(p, &[&root]);
            assert_eq!(mine.len(), per_prefix, "{p}: {mine:?}");
            for f in &mine {
                let name = f.file_name().unwrap().to_string_lossy().to_string();
                let owner = prefixes
                    .iter()
                    .filter(|q| name.starts_with(**q))
                    .max_by_key(|q| q.len())
                    .unwrap();
                assert_eq!(*owner, p, "{p} claims {name}");
            }
        }
        // Removing one prefix's files leaves every other's in place.
        let removed = remove_prefix_files_in("x_1_", &[&root]).unwrap();
        assert_eq!(removed.len(), per_prefix);
        assert!(prefix_files_in("x_1_", &[&root]).is_empty());
        for p in ["x_12_", "x_", "x_1_2_"] {
            assert_eq!(prefix_files_in(p, &[&root]).len(), per_prefix, "{p}");
        }
        assert!(
            !root.join("nodes").join("x_1_9").exists(),
            "emptied node folder removed"
        );
        assert!(root.join("nodes").join("x_12_9").exists());
        assert!(remove_prefix_files_in("x_1", &[&root]).is_err());
        assert!(prefix_files_in("", &[&root]).is_empty());
        let _ = std::fs::remove_dir_all(root);
    }

    /// The same with real iceoryx2 files: two live prefixes `…_1_` and
    /// `…_12_`, one removed, the other's node and service still there.
    #[test]
    fn real_iceoryx2_files_of_neighbouring_prefixes_stay_apart() {
        let base = format!("sge_ut_nb_{}_", std::process::id());
        let (a, b) = (format!("{base}1_"), format!("{base}12_"));
        let cfg_b = crate::config_for(&b).unwrap();
        let node_b = crate::node("sge-cleanup-b", &cfg_b).unwrap();
        let _sub_b = crate::Subscriber::create(&node_b, &crate::topic::CORE_HEARTBEAT).unwrap();
        let files_b = prefix_files(&b);
        assert!(files_b.len() >= 2, "{files_b:?}");
        {
            let cfg_a = crate::config_for(&a).unwrap();
            let node_a = crate::node("sge-cleanup-a", &cfg_a).unwrap();
            let _sub = crate::Subscriber::create(&node_a, &crate::topic::CORE_HEARTBEAT).unwrap();
            assert!(prefix_files(&a).iter().all(|f| !files_b.contains(f)));
        }
        remove_prefix_files(&a).unwrap();
        assert!(prefix_files(&a).is_empty());
        assert_eq!(prefix_files(&b), files_b, "{b}'s files were touched");
        assert_eq!(crate::list_nodes(&cfg_b).unwrap().len(), 1);
        drop(_sub_b);
        drop(node_b);
        remove_prefix_files(&b).unwrap();
        assert!(prefix_files(&b).is_empty(), "{:?}", prefix_files(&b));
    }

    #[test]
    fn files_of_a_prefix_are_found_and_removed() {
        let prefix = format!("sge_ut_files_{}_", std::process::id());
        let cfg = crate::config_for(&prefix).unwrap();
        {
            let node = crate::node("sge-cleanup-test", &cfg).unwrap();
            let _sub = crate::Subscriber::create(&node, &crate::topic::CORE_HEARTBEAT).unwrap();
            assert!(prefix_files(&prefix).len() >= 2);
        }
        remove_prefix_files(&prefix).unwrap();
        assert!(prefix_files(&prefix).is_empty());
        assert!(prefix_files("").is_empty());
    }
}
