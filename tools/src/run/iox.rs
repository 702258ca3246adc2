//! The supervisor's iceoryx2 side: the config of a prefix, stale-node
//! cleanup, removal of a prefix's leftover files, the `iox2` config file,
//! and the [`Monitor`] whose subscribers feed the progress line.
//!
//! The monitor's subscribers are `sge_ipc::Subscriber`s: the services are
//! opened (or created) with the QoS of `sge_ipc::topic`, the one table of
//! limits, so the monitor connects before the first sample and never asks
//! for other limits than the services. It is one more node and one more
//! subscriber (and listener) on each of its four topics: the limits there
//! leave room for it (docs/runtime.md).
//!
//! # Examples
//!
//! ```
//! use sge_tools::run::iox;
//!
//! // The config `iox2` needs to see a graph started with `--prefix demo_`.
//! let toml = iox::iox2_config_toml("demo_").unwrap();
//! assert!(toml.contains("prefix = \"demo_\""));
//! assert!(iox::validate_prefix("bad/prefix").is_err());
//!
//! // Dead-node cleanup on a prefix nobody uses: nothing to do.
//! let cfg = iox::config_for("sge_doctest_iox_").unwrap();
//! let report = iox::remove_stale_nodes(&cfg).unwrap();
//! assert_eq!(report.removed, 0);
//! ```

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
#[cfg(test)]
use sge_types::services;
use sge_types::{FaceCue, LearnerEvent, MotorStatus, Utterance};

use super::progress::Progress;

/// The node name of the supervisor (`sge run`).
pub const SUPERVISOR_NODE: &str = "sge-run";

/// Where iceoryx2 0.10 keeps its non-shm files on Linux (`global.root-path`).
pub const ROOT_PATH: &str = "/tmp/iceoryx2";
/// Where POSIX shared memory lives on Linux.
pub const SHM_PATH: &str = "/dev/shm";

/// Why a prefix cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PrefixError {
    /// Empty, too long, or with characters other than ASCII letters, digits,
    /// `_`, `-` and `.`.
    #[error("invalid iceoryx2 prefix {0:?}: use 1 to 64 ASCII letters, digits, '_', '-' or '.'")]
    Invalid(String),
}

/// Checks that `prefix` is a usable iceoryx2 file-name prefix.
///
/// # Errors
/// [`PrefixError::Invalid`].
pub fn validate_prefix(prefix: &str) -> Result<(), PrefixError> {
    let ok = !prefix.is_empty()
        && prefix.len() <= 64
        && prefix
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'))
        && !prefix.starts_with('.');
    if ok {
        Ok(())
    } else {
        Err(PrefixError::Invalid(prefix.to_string()))
    }
}

/// The iceoryx2 config of every node of a graph with this prefix: the
/// global config with `global.prefix` replaced.
///
/// # Errors
/// [`PrefixError::Invalid`].
pub fn config_for(prefix: &str) -> Result<Config, PrefixError> {
    validate_prefix(prefix)?;
    let mut cfg = Config::global_config().clone();
    cfg.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|_| PrefixError::Invalid(prefix.to_string()))?;
    Ok(cfg)
}

/// The content of `config/iceoryx2.toml` with which `iox2` (iceoryx2-cli
/// 0.10) sees the nodes and services of a graph with this prefix.
///
/// # Errors
/// [`PrefixError::Invalid`].
pub fn iox2_config_toml(prefix: &str) -> Result<String, PrefixError> {
    validate_prefix(prefix)?;
    Ok(format!(
        "# iceoryx2 config for the sge graph started with --prefix {prefix}\n\
         # Save as ./config/iceoryx2.toml (or ~/.config/iceoryx2/iceoryx2.toml)\n\
         # and run `iox2 node list` / `iox2 service list` from that folder.\n\
         # Every setting not given here keeps the iceoryx2 default.\n\
         [global]\n\
         prefix = \"{prefix}\"\n"
    ))
}

/// A node of the prefix, as [`list_nodes`] found it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    /// The node name ("sge-core"), empty if it has none or is inaccessible.
    pub name: String,
    /// Its process id, if readable.
    pub pid: Option<u32>,
    /// `true` if its process is alive.
    pub alive: bool,
}

/// Why the nodes of a prefix could not be listed.
#[derive(Debug, Clone, thiserror::Error)]
#[error("cannot list the iceoryx2 nodes of the prefix: {0:?}")]
pub struct NodeListError(pub iceoryx2::node::NodeListFailure);

fn info_of<V: NodeView>(view: &V, alive: bool) -> NodeInfo {
    let details = view.details();
    NodeInfo {
        name: details
            .as_ref()
            .map(|d| d.name().to_string())
            .unwrap_or_default(),
        pid: details
            .as_ref()
            .and_then(|d| u32::try_from(d.process_id().value()).ok()),
        alive,
    }
}

/// Every node of the prefix of `cfg`, alive or dead.
///
/// # Errors
/// [`NodeListError`] if the node directory cannot be read.
pub fn list_nodes(cfg: &Config) -> Result<Vec<NodeInfo>, NodeListError> {
    let mut out = Vec::new();
    Node::<ipc::Service>::list(cfg, |state| {
        match &state {
            NodeState::Alive(v) => out.push(info_of(v, true)),
            NodeState::Dead(v) => out.push(info_of(v, false)),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => out.push(NodeInfo {
                name: String::new(),
                pid: None,
                alive: false,
            }),
        }
        CallbackProgression::Continue
    })
    .map_err(NodeListError)?;
    Ok(out)
}

/// What [`remove_stale_nodes`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct StaleCleanup {
    /// Dead nodes whose resources were removed.
    pub removed: u32,
    /// Dead nodes whose resources could not be removed (permissions, another
    /// cleaner at work, another iceoryx2 version).
    pub failed: u32,
}

impl std::ops::AddAssign for StaleCleanup {
    fn add_assign(&mut self, o: Self) {
        self.removed += o.removed;
        self.failed += o.failed;
    }
}

/// Removes the stale resources of every dead node of the prefix of `cfg`
/// (a node whose process died without cleaning up, e.g. by SIGKILL), with
/// `sge_ipc::remove_stale_nodes`; `failed` counts the dead nodes still
/// listed afterwards (permissions, another cleaner at work, another
/// iceoryx2 version).
///
/// # Errors
/// [`NodeListError`] if the node directory cannot be read.
pub fn remove_stale_nodes(cfg: &Config) -> Result<StaleCleanup, NodeListError> {
    let removed = sge_ipc::remove_stale_nodes(cfg).map_err(|e| NodeListError(e.0))?;
    let failed = list_nodes(cfg)?.iter().filter(|n| !n.alive).count();
    Ok(StaleCleanup {
        removed: u32::try_from(removed).unwrap_or(u32::MAX),
        failed: u32::try_from(failed).unwrap_or(u32::MAX),
    })
}

/// Whether `name` is a file iceoryx2 0.10 made for `prefix`: the prefix
/// followed by one of the shapes iceoryx2 uses — a 40-digit hex hash then
/// `.` or `_` (services, their data segments, connections, the global
/// management segment), decimal digits then `.` (node monitors, events, port
/// tags), or `node.` (node details). A plain `starts_with` would also match
/// the files of a longer prefix: the default `sge_` is the start of every
/// test prefix `sge_st_…`.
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

/// Removes every file of `prefix` ([`is_prefix_file`]) from `/dev/shm` and
/// from the iceoryx2 root folder (`/tmp/iceoryx2`, recursively), and the
/// node folders this leaves empty. Only call this when no node of the
/// prefix is alive.
///
/// # Errors
/// [`PrefixError::Invalid`].
pub fn remove_prefix_files(prefix: &str) -> Result<Vec<PathBuf>, PrefixError> {
    remove_prefix_files_in(prefix, &[Path::new(SHM_PATH), Path::new(ROOT_PATH)])
}

/// [`remove_prefix_files`] with explicit folders (for tests).
///
/// # Errors
/// [`PrefixError::Invalid`].
pub fn remove_prefix_files_in(prefix: &str, dirs: &[&Path]) -> Result<Vec<PathBuf>, PrefixError> {
    validate_prefix(prefix)?;
    let mut removed = Vec::new();
    for dir in dirs {
        let mut found = Vec::new();
        find_in(dir, prefix, &mut found, 0);
        for path in found {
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
    }
    Ok(removed)
}

/// Files of `prefix` ([`is_prefix_file`]) in `/dev/shm` and the iceoryx2
/// root folder.
pub fn prefix_files(prefix: &str) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for dir in [Path::new(SHM_PATH), Path::new(ROOT_PATH)] {
        find_in(dir, prefix, &mut found, 0);
    }
    found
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

struct Topic<T: std::fmt::Debug + ZeroCopySend + 'static> {
    topic: sge_ipc::topic::Topic<T>,
    sub: Option<sge_ipc::Subscriber<T>>,
    received: u64,
    /// Why the subscriber could not be created, not yet reported.
    open_error: Option<String>,
    /// The last reason reported (each new reason is reported once).
    reported: Option<String>,
    /// Notifier-dead events seen (a publisher died), not yet taken.
    publisher_deaths: u64,
}

impl<T: std::fmt::Debug + ZeroCopySend + 'static> Topic<T> {
    fn new(topic: sge_ipc::topic::Topic<T>) -> Self {
        Self {
            topic,
            sub: None,
            received: 0,
            open_error: None,
            reported: None,
            publisher_deaths: 0,
        }
    }

    fn service(&self) -> &'static str {
        self.topic.name
    }

    fn try_open(&mut self, node: &Node<ipc::Service>) {
        if self.sub.is_none() {
            match sge_ipc::Subscriber::create(node, &self.topic) {
                Ok(s) => self.sub = Some(s),
                Err(e) => {
                    let reason = e.to_string();
                    if self.reported.as_deref() != Some(reason.as_str()) {
                        self.open_error = Some(reason);
                    }
                }
            }
        }
    }

    /// A reason the subscriber could not be created, once per new reason.
    fn take_open_error(&mut self) -> Option<String> {
        let e = self.open_error.take()?;
        self.reported = Some(e.clone());
        Some(e)
    }

    fn drain(&mut self, mut f: impl FnMut(&T)) -> Result<(), MonitorError> {
        let Some(sub) = &self.sub else {
            return Ok(());
        };
        // Before the drain (which clears the events): a publisher's death.
        let mut deaths = 0;
        let _ = sub.listener().try_wait(|event| {
            if event.id == sge_ipc::topic::NOTIFIER_DEAD_EVENT {
                deaths += event.count;
            }
        });
        self.publisher_deaths += deaths;
        let n = sub.drain(|_, v| f(v)).map_err(|e| MonitorError::Receive {
            service: self.topic.name,
            reason: format!("{e:?}"),
        })?;
        self.received += n as u64;
        Ok(())
    }
}

/// A topic the monitor only counts.
trait Counted {
    fn try_open(&mut self, node: &Node<ipc::Service>);
    fn take_open_error(&mut self) -> Option<String>;
    fn take_publisher_deaths(&mut self) -> u64;
    fn count(&mut self) -> Result<(), MonitorError>;
    fn service(&self) -> &'static str;
    fn received(&self) -> u64;
    fn connected(&self) -> bool;
}

impl<T: std::fmt::Debug + ZeroCopySend + 'static> Counted for Topic<T> {
    fn try_open(&mut self, node: &Node<ipc::Service>) {
        Topic::try_open(self, node);
    }
    fn take_open_error(&mut self) -> Option<String> {
        Topic::take_open_error(self)
    }
    fn take_publisher_deaths(&mut self) -> u64 {
        std::mem::take(&mut self.publisher_deaths)
    }
    fn count(&mut self) -> Result<(), MonitorError> {
        self.drain(|_| {})
    }
    fn service(&self) -> &'static str {
        Topic::service(self)
    }
    fn received(&self) -> u64 {
        self.received
    }
    fn connected(&self) -> bool {
        self.sub.is_some()
    }
}

/// The fixed-size topics the monitor counts without reading them.
fn counted_topics() -> Vec<Box<dyn Counted>> {
    use sge_ipc::topic as t;
    vec![
        Box::new(Topic::new(t::MOCAP_FRAME)),
        Box::new(Topic::new(t::CAMERA_DETECTIONS)),
        Box::new(Topic::new(t::BELIEF_STATE)),
        Box::new(Topic::new(t::MOTOR_COMMAND)),
        Box::new(Topic::new(t::CORE_HEARTBEAT)),
        Box::new(Topic::new(t::SIM_ACTUATION)),
        Box::new(Topic::new(t::SIM_ACTUATION_DONE)),
        Box::new(Topic::new(t::SIM_SOUND)),
        Box::new(Topic::new(t::SPEECH_TEXT)),
        // Created before the recorder starts, so `--record` has the core's
        // trace from its first step (`sge replay --learner`).
        Box::new(Topic::new(t::CORE_STEP)),
        Box::new(Topic::new(t::CORE_TASK)),
    ]
}

/// Why the monitor failed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum MonitorError {
    /// The supervisor's node could not be created.
    #[error("cannot create the supervisor's iceoryx2 node: {0}")]
    Node(String),
    /// Receiving failed.
    #[error("receiving from {service} failed: {reason}")]
    Receive {
        /// The topic.
        service: &'static str,
        /// iceoryx2's reason.
        reason: String,
    },
}

/// The supervisor's node (`sge-run`) with one subscriber on each of
/// `sge/learner/event`, `sge/motor/status`, `sge/speech/utterance` and
/// `sge/face/cue` (read for the progress line), and one on every other
/// fixed-size topic (counted only), opened as soon as the services exist.
/// The camera frame topic is not subscribed (its subscriber slots are kept
/// for the frame's real consumers); `sge/camera/detections` counts one
/// sample per processed frame.
pub struct Monitor {
    node: Node<ipc::Service>,
    events: Topic<LearnerEvent>,
    status: Topic<MotorStatus>,
    utterances: Topic<Utterance>,
    cues: Topic<FaceCue>,
    counted: Vec<Box<dyn Counted>>,
    last_open: Option<Instant>,
}

impl std::fmt::Debug for Monitor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Monitor").finish_non_exhaustive()
    }
}

impl Monitor {
    /// Creates the node and the subscribers. Its signal handling is off:
    /// `sge run` handles SIGINT and SIGTERM itself.
    ///
    /// # Errors
    /// [`MonitorError::Node`].
    pub fn new(cfg: &Config) -> Result<Self, MonitorError> {
        let name =
            NodeName::new(SUPERVISOR_NODE).map_err(|e| MonitorError::Node(format!("{e:?}")))?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(cfg)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| MonitorError::Node(format!("{e:?}")))?;
        let mut m = Self {
            node,
            events: Topic::new(sge_ipc::topic::LEARNER_EVENT),
            status: Topic::new(sge_ipc::topic::MOTOR_STATUS),
            utterances: Topic::new(sge_ipc::topic::SPEECH_UTTERANCE),
            cues: Topic::new(sge_ipc::topic::FACE_CUE),
            counted: counted_topics(),
            last_open: None,
        };
        m.open_missing();
        Ok(m)
    }

    fn open_missing(&mut self) {
        self.last_open = Some(Instant::now());
        self.events.try_open(&self.node);
        self.status.try_open(&self.node);
        self.utterances.try_open(&self.node);
        self.cues.try_open(&self.node);
        for c in &mut self.counted {
            c.try_open(&self.node);
        }
    }

    /// Retries the subscribers that could not be created (at most every
    /// 200 ms) and feeds every waiting sample into `progress`.
    ///
    /// # Errors
    /// [`MonitorError::Receive`] if a subscriber fails (not for one that
    /// could not be created: that one is retried).
    pub fn drain(&mut self, progress: &mut Progress) -> Result<(), MonitorError> {
        let retry = self
            .last_open
            .is_none_or(|t| t.elapsed() >= Duration::from_millis(200));
        if retry && !self.unconnected().is_empty() {
            self.open_missing();
        }
        self.events.drain(|e| progress.learner_event(e))?;
        self.status.drain(|s| progress.motor_status(s))?;
        self.utterances.drain(|u| progress.utterance(u))?;
        self.cues.drain(|c| progress.face_cue(c))?;
        for c in &mut self.counted {
            c.count()?;
        }
        Ok(())
    }

    /// Topics whose subscriber could not be created, with the reason (a
    /// foreign client created the service with other limits, …); each new
    /// reason of a topic once.
    pub fn take_open_errors(&mut self) -> Vec<String> {
        let mut out = Vec::new();
        for e in [
            self.events.take_open_error(),
            self.status.take_open_error(),
            self.utterances.take_open_error(),
            self.cues.take_open_error(),
        ]
        .into_iter()
        .flatten()
        {
            out.push(e);
        }
        out.extend(self.counted.iter_mut().filter_map(|c| c.take_open_error()));
        out
    }

    /// Publishers that died per counted topic since the last call
    /// (iceoryx2's notifier-dead event), topics with none left out.
    pub fn take_publisher_deaths(&mut self) -> Vec<(&'static str, u64)> {
        self.counted
            .iter_mut()
            .map(|c| (c.service(), c.take_publisher_deaths()))
            .filter(|(_, n)| *n > 0)
            .collect()
    }

    /// Samples received per topic.
    pub fn samples(&self) -> Vec<(&'static str, u64)> {
        let mut v = vec![
            (self.events.service(), self.events.received),
            (self.status.service(), self.status.received),
            (self.utterances.service(), self.utterances.received),
            (self.cues.service(), self.cues.received),
        ];
        v.extend(self.counted.iter().map(|c| (c.service(), c.received())));
        v
    }

    /// The topics not (yet) connected.
    pub fn unconnected(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.events.sub.is_none() {
            v.push(self.events.service());
        }
        if self.status.sub.is_none() {
            v.push(self.status.service());
        }
        if self.utterances.sub.is_none() {
            v.push(self.utterances.service());
        }
        if self.cues.sub.is_none() {
            v.push(self.cues.service());
        }
        v.extend(
            self.counted
                .iter()
                .filter(|c| !c.connected())
                .map(|c| c.service()),
        );
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes_are_validated() {
        for ok in ["sge_", "sge_st_123_x_", "a", "A-b.c_1"] {
            assert!(validate_prefix(ok).is_ok(), "{ok}");
        }
        for bad in ["", "a/b", "a b", ".hidden", "ü", &"x".repeat(65)] {
            assert!(validate_prefix(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn prefix_files_are_recognized_by_their_iceoryx2_shape() {
        let h = "0354a209029e7d094a819e2d4030ea331e6caaf0";
        for rest in [
            format!("{h}.service"),
            format!("{h}.service_tag"),
            format!("{h}_1029966333863531795085587910702.data"),
            format!("{h}_554597358740884004476643446830__mgmt.data"),
            format!("{h}_1_2.connection"),
            format!("{h}_node.0_10_0.global_mgmt"),
            "316912871198058640116847480878.event".into(),
            "158456335067107720523822402522.node_monitor".into(),
            "node.details".into(),
        ] {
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

    #[test]
    fn prefix_files_removes_only_that_prefix() {
        let root = std::env::temp_dir().join(format!("sge-iox-files-{}", std::process::id()));
        let node_dir = root.join("nodes").join("1234");
        std::fs::create_dir_all(&node_dir).unwrap();
        let h = "0354a209029e7d094a819e2d4030ea331e6caaf0";
        let ours = [format!("pfx_{h}.service"), "pfx_42.event".to_string()];
        let theirs = [
            format!("pfx_st_9_{h}.service"),
            "other_42.event".to_string(),
        ];
        for f in ours.iter().chain(&theirs) {
            std::fs::write(root.join(f), b"x").unwrap();
        }
        std::fs::write(node_dir.join("pfx_node.details"), b"x").unwrap();
        let mut removed = remove_prefix_files_in("pfx_", &[&root]).unwrap();
        removed.sort();
        assert_eq!(removed.len(), 3, "{removed:?}");
        assert!(!node_dir.exists(), "the emptied node folder is removed");
        assert!(root.join("nodes").exists());
        for f in &theirs {
            assert!(root.join(f).exists(), "{f} removed");
        }
        assert!(remove_prefix_files_in("", &[&root]).is_err());
        let _ = std::fs::remove_dir_all(root);
    }

    #[test]
    fn monitor_counts_what_it_receives() {
        let prefix = format!("sge_ut_mon_{}_", std::process::id());
        let cfg = config_for(&prefix).unwrap();
        let mut mon = Monitor::new(&cfg).unwrap();
        let mut progress = Progress::default();
        assert!(mon.unconnected().is_empty());

        // A service's publisher, with the QoS of the topic table.
        let node = NodeBuilder::new()
            .config(&cfg)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .unwrap();
        let mut publisher =
            sge_ipc::Publisher::create(&node, &sge_ipc::topic::MOTOR_STATUS, 7).unwrap();
        for _ in 0..3 {
            let s = MotorStatus {
                state: sge_types::MotorState::Completed.into(),
                ..MotorStatus::EMPTY
            };
            publisher.send_copy(s, 0).unwrap();
        }
        mon.drain(&mut progress).unwrap();
        assert_eq!(progress.actions_executed, 3);
        assert!(mon.samples().contains(&(services::MOTOR_STATUS, 3)));
        drop(publisher);
        drop(node);
        drop(mon);
        let _ = remove_prefix_files(&prefix);
        assert!(
            prefix_files(&prefix).is_empty(),
            "{:?}",
            prefix_files(&prefix)
        );
    }
}
