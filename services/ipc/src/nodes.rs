//! The nodes of a domain: [`list_nodes`], alive or dead, with name and pid.
//! Used by the supervisor (is the prefix free?), the observers and `doctor`.
//!
//! # Examples
//!
//! ```
//! let t = sge_ipc::TestPrefix::new();
//! let node = sge_ipc::node("sge-nodes-doc", t.config()).unwrap();
//! let nodes = sge_ipc::list_nodes(t.config()).unwrap();
//! assert_eq!(nodes.len(), 1);
//! assert_eq!(nodes[0].name, "sge-nodes-doc");
//! assert!(nodes[0].alive);
//! assert_eq!(nodes[0].pid, Some(std::process::id()));
//! drop(node);
//! ```

use iceoryx2::node::{NodeListFailure, NodeView};
use iceoryx2::prelude::*;

/// A node of the domain, as [`list_nodes`] found it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    /// The node name ("sge-core"), empty if it has none or is inaccessible.
    pub name: String,
    /// Its process id, if readable.
    pub pid: Option<u32>,
    /// `true` if its process is alive.
    pub alive: bool,
}

/// Why the nodes of a domain could not be listed.
#[derive(Debug, Clone, thiserror::Error)]
#[error(
    "cannot list the iceoryx2 nodes of the prefix: {0:?}; check the permissions of /dev/shm \
     and /tmp/iceoryx2"
)]
pub struct NodeListError(pub NodeListFailure);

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

/// Every node of the domain of `cfg`, alive or dead.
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
