//! # sge-observe
//!
//! Looking at a running graph from outside, and keeping what it said:
//! `sge echo`, `sge hz`, `sge top`, `sge record`, `sge replay` (with
//! `--learner`) and `sge foxglove` (docs/introspection.md).
//!
//! Every tool finds the graph by its iceoryx2 prefix (`--prefix`, else env
//! `SGE_IOX2_PREFIX`, else `sge_`), decodes samples with the `sge-types`
//! registry ([`decode`]) and opens the topics without ever creating them
//! ([`tap`]).
//!
//! - [`decode`]: the registry types as bytes, JSON and text lines.
//! - [`tap`]: a subscriber on any registry topic that yields raw samples.
//! - [`echo`], [`hz`]: print samples; measure rate, jitter, gaps and age.
//! - [`top`]: the live terminal view (ratatui).
//! - [`record`]: MCAP recording with bounded memory.
//! - [`replay`]: publish a recording into a live graph.
//! - [`live`]: the live view in Foxglove (`sge run --foxglove`, `sge foxglove`).
//! - [`learner_replay`]: `sge replay --learner`, the recorded session re-run
//!   against a fresh learner, with the task sets diffed.
//! - [`attach`]: `sge run --record` / `--foxglove`, attached to a run
//!   through the supervisor's [`sge_launch::Attachment`].
//!
//! # Examples
//!
//! ```
//! use sge_observe::Observer;
//!
//! let prefix = format!("sge_doc_observer_{}_", std::process::id());
//! let obs = Observer::new("sge-doc-observer", Some(&prefix)).unwrap();
//! // No graph runs there: opening a topic says so, and creates nothing.
//! let err = obs.tap("sge/mocap/frame").err().unwrap();
//! assert!(err.to_string().contains(&format!("no such topic sge/mocap/frame on prefix {prefix}")));
//! drop(obs);
//! // The node leaves its prefix's management file behind: remove it.
//! sge_ipc::remove_prefix_files(&prefix).unwrap();
//! assert!(sge_ipc::prefix_files(&prefix).is_empty());
//! ```
// Only the registry decoders read samples' bytes (`decode.rs`); each use is
// marked `#[allow(unsafe_code)]` with its reason.
#![deny(unsafe_code)]

pub mod attach;
pub mod decode;
pub mod echo;
pub mod hz;
pub mod learner_replay;
pub mod live;
pub mod mcap_info;
pub mod mcap_schema;
pub mod pub_json;
pub mod record;
pub mod replay;
pub mod tap;
pub mod top;
pub mod topic;

use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use sge_ipc::Prefix;

pub use tap::{open_tap, RawSample, Tap, TapError};

/// Why an observer could not start.
#[derive(Debug, thiserror::Error)]
pub enum ObserverError {
    /// The prefix is unusable.
    #[error(transparent)]
    Prefix(#[from] sge_ipc::PrefixError),
    /// The node could not be created.
    #[error("cannot create the iceoryx2 node {name}: {reason}")]
    Node {
        /// The node name.
        name: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// The WaitSet could not be created or attached.
    #[error("cannot set up the WaitSet: {0}")]
    WaitSet(String),
}

/// An observer's node on the graph of a prefix.
pub struct Observer {
    prefix: Prefix,
    node: Node<ipc::Service>,
}

impl std::fmt::Debug for Observer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Observer")
            .field("prefix", &self.prefix.as_str())
            .finish_non_exhaustive()
    }
}

impl Observer {
    /// A node named `name` on `prefix` (else env `SGE_IOX2_PREFIX`, else
    /// `sge_`). SIGINT and SIGTERM end the tool's wait loop, not the process.
    ///
    /// # Errors
    /// [`ObserverError`].
    pub fn new(name: &str, prefix: Option<&str>) -> Result<Self, ObserverError> {
        let prefix = Prefix::resolve(prefix)?;
        let node = sge_ipc::node(name, &prefix.config()).map_err(|e| ObserverError::Node {
            name: name.to_string(),
            reason: e.to_string(),
        })?;
        Ok(Self { prefix, node })
    }

    /// The prefix.
    pub fn prefix(&self) -> &str {
        self.prefix.as_str()
    }

    /// The node.
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// A tap on `service`.
    ///
    /// # Errors
    /// [`TapError`].
    pub fn tap(&self, service: &str) -> Result<Box<dyn Tap>, TapError> {
        open_tap(&self.node, service, self.prefix.as_str())
    }
}

/// Why a watch loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WatchEnd {
    /// The deadline passed.
    Time,
    /// SIGINT or SIGTERM.
    Signal,
    /// The callback asked to stop.
    Done,
}

/// Waits for samples on `taps` until `deadline`, a signal, or `on_wake`
/// returns `false`; `on_wake` is called after every wake-up (a sample's
/// event, or at the latest every `poll` — taps without an event service
/// are polled at that period) and drains what it wants.
///
/// # Errors
/// [`ObserverError::WaitSet`].
pub fn watch(
    taps: &[Box<dyn Tap>],
    deadline: Option<Instant>,
    poll: Duration,
    mut on_wake: impl FnMut() -> bool,
) -> Result<WatchEnd, ObserverError> {
    let ws = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| ObserverError::WaitSet(format!("{e:?}")))?;
    let mut guards = Vec::new();
    for t in taps {
        if let Some(l) = t.listener() {
            guards.push(
                ws.attach_notification(l)
                    .map_err(|e| ObserverError::WaitSet(format!("{e:?}")))?,
            );
        }
    }
    loop {
        if !on_wake() {
            return Ok(WatchEnd::Done);
        }
        let now = Instant::now();
        let mut timeout = poll;
        if let Some(d) = deadline {
            if now >= d {
                return Ok(WatchEnd::Time);
            }
            timeout = timeout.min(d - now);
        }
        if guards.is_empty() {
            // Nothing to wait on (no tap, or none with an event service):
            // iceoryx2 refuses an empty WaitSet, so sleep out the period.
            std::thread::sleep(timeout);
            continue;
        }
        match ws.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout) {
            Ok(WaitSetRunResult::Interrupt | WaitSetRunResult::TerminationRequest) => {
                return Ok(WatchEnd::Signal)
            }
            Ok(_) => {}
            Err(e) => return Err(ObserverError::WaitSet(format!("{e:?}"))),
        }
    }
}
