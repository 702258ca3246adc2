//! The belief id (R1.2), shared by the belief store ([`crate::belief`]) and
//! the state snapshots ([`crate::state`]) so that neither depends on the other
//! for it: `belief` → `state` → `belief_id`, one way down.

/// A belief's stable id (R1.2): the same object keeps its id across time.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct BeliefId(pub u32);
