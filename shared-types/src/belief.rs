//! [`BeliefState`] (service `sge/belief/state`): a snapshot of the core's
//! belief set (SGE-SPEC R1), for tools, recorders and teachers.
//!
//! At most [`MAX_BELIEFS`] beliefs of at most [`MAX_PERCEPTS`] percepts each;
//! the whole sample is 8,464 bytes (asserted below 20 KB). The user header is
//! a [`SampleHeader`](crate::SampleHeader) with `born_at_ns` of the newest
//! sensor sample merged into this state.
//!
//! # Examples
//!
//! ```
//! use sge_types::{BeliefSnapshot, BeliefState, FixedStr, PerceptValue};
//!
//! let mut lid = BeliefSnapshot::new(3);
//! lid.try_push(PerceptValue {
//!     name: FixedStr::new("type").unwrap(),
//!     value: FixedStr::new("lid").unwrap(),
//! })
//! .unwrap();
//! lid.try_push(PerceptValue::new("state", "closed").unwrap()).unwrap();
//!
//! let mut state = BeliefState::new(0x9e37_79b9_7f4a_7c15);
//! state.try_push(lid).unwrap();
//! assert_eq!(state.beliefs()[0].percepts()[1].value, "closed");
//! assert!(!state.beliefs()[0].is_stale());
//! ```

use crate::{CapacityExceeded, FixedStr, FixedStrError, ZeroCopySend};

/// Capacity of [`BeliefState::beliefs`].
pub const MAX_BELIEFS: usize = 16;
/// Capacity of [`BeliefSnapshot::percepts`].
pub const MAX_PERCEPTS: usize = 16;

/// One entry of a belief's feature map: percept name → discrete value (R1.3).
///
/// Layout (size 32, align 1): `name` @0, `value` @16.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
#[type_name("sge::PerceptValue")]
#[repr(C)]
pub struct PerceptValue {
    /// Percept name (e.g. "color", "state", "location").
    pub name: FixedStr<16>,
    /// Discrete value (e.g. "red", "on"; locations quantised to the grid).
    pub value: FixedStr<16>,
}

impl PerceptValue {
    /// Empty name and value.
    pub const EMPTY: Self = Self {
        name: FixedStr::EMPTY,
        value: FixedStr::EMPTY,
    };

    /// Builds a pair from two strings.
    ///
    /// # Errors
    /// [`FixedStrError`] if either is longer than 16 bytes or contains NUL.
    pub const fn new(name: &str, value: &str) -> Result<Self, FixedStrError> {
        let name = match FixedStr::new(name) {
            Ok(n) => n,
            Err(e) => return Err(e),
        };
        let value = match FixedStr::new(value) {
            Ok(v) => v,
            Err(e) => return Err(e),
        };
        Ok(Self { name, value })
    }
}

/// One belief (an object) of the snapshot.
///
/// Layout (size 528, align 4): `belief_id` @0, `percept_count` @4, `stale` @8,
/// `_pad` @9, `percepts` @16 (16 × 32 bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
#[type_name("sge::BeliefSnapshot")]
#[repr(C)]
pub struct BeliefSnapshot {
    /// Stable id of the belief across time (R1.2).
    pub belief_id: u32,
    /// Number of leading entries of `percepts` in use (≤ 16; larger values are
    /// clamped by [`BeliefSnapshot::percepts`]).
    pub percept_count: u32,
    /// 1 if the belief timed out (R1.5) and is no longer part of the learner's
    /// state; 0 if fresh. Any other value: treat as stale.
    pub stale: u8,
    /// Always 0; makes the padding explicit.
    pub _pad: [u8; 7],
    /// The feature map; entries at and after `percept_count` are unused.
    pub percepts: [PerceptValue; MAX_PERCEPTS],
}

impl BeliefSnapshot {
    /// Belief 0, fresh, no percepts.
    pub const EMPTY: Self = Self::new(0);

    /// A fresh belief with no percepts.
    pub const fn new(belief_id: u32) -> Self {
        Self {
            belief_id,
            percept_count: 0,
            stale: 0,
            _pad: [0; 7],
            percepts: [PerceptValue::EMPTY; MAX_PERCEPTS],
        }
    }

    /// `true` unless `stale == 0`.
    pub const fn is_stale(&self) -> bool {
        self.stale != 0
    }

    /// The percepts in use: the first `min(percept_count, 16)` entries.
    pub fn percepts(&self) -> &[PerceptValue] {
        let n = (self.percept_count as usize).min(MAX_PERCEPTS);
        &self.percepts[..n]
    }

    /// Appends a percept.
    ///
    /// # Errors
    /// [`CapacityExceeded`] if 16 percepts are already held.
    pub fn try_push(&mut self, percept: PerceptValue) -> Result<(), CapacityExceeded> {
        let n = self.percept_count as usize;
        if n >= MAX_PERCEPTS {
            return Err(CapacityExceeded {
                capacity: MAX_PERCEPTS,
            });
        }
        self.percepts[n] = percept;
        self.percept_count += 1;
        Ok(())
    }
}

/// A snapshot of the belief set (a state `s`, R1.4, plus stale beliefs).
///
/// Layout (size 8464, align 8): `state_id` @0, `belief_count` @8, `_pad` @12,
/// `beliefs` @16 (16 × 528 bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, ZeroCopySend)]
#[type_name("sge::BeliefState")]
#[repr(C)]
pub struct BeliefState {
    /// Value identity of the state (hash or interned id of the fresh beliefs'
    /// ids and feature maps, R1.4): equal states have equal ids.
    pub state_id: u64,
    /// Number of leading entries of `beliefs` in use (≤ 16; larger values are
    /// clamped by [`BeliefState::beliefs`]).
    pub belief_count: u32,
    /// Always 0; makes the padding explicit.
    pub _pad: u32,
    /// The beliefs; entries at and after `belief_count` are unused.
    pub beliefs: [BeliefSnapshot; MAX_BELIEFS],
}

impl BeliefState {
    /// State 0 with no beliefs.
    pub const EMPTY: Self = Self::new(0);

    /// A state with no beliefs.
    pub const fn new(state_id: u64) -> Self {
        Self {
            state_id,
            belief_count: 0,
            _pad: 0,
            beliefs: [BeliefSnapshot::EMPTY; MAX_BELIEFS],
        }
    }

    /// The beliefs in use: the first `min(belief_count, 16)` entries.
    pub fn beliefs(&self) -> &[BeliefSnapshot] {
        let n = (self.belief_count as usize).min(MAX_BELIEFS);
        &self.beliefs[..n]
    }

    /// Appends a belief.
    ///
    /// # Errors
    /// [`CapacityExceeded`] if 16 beliefs are already held.
    pub fn try_push(&mut self, belief: BeliefSnapshot) -> Result<(), CapacityExceeded> {
        let n = self.belief_count as usize;
        if n >= MAX_BELIEFS {
            return Err(CapacityExceeded {
                capacity: MAX_BELIEFS,
            });
        }
        self.beliefs[n] = belief;
        self.belief_count += 1;
        Ok(())
    }
}

impl Default for BeliefState {
    fn default() -> Self {
        Self::EMPTY
    }
}

const _: () = assert!(size_of::<PerceptValue>() == 32 && align_of::<PerceptValue>() == 1);
const _: () = assert!(size_of::<BeliefSnapshot>() == 528 && align_of::<BeliefSnapshot>() == 4);
const _: () = assert!(size_of::<BeliefState>() == 8464 && align_of::<BeliefState>() == 8);
// The snapshot must stay small enough to copy and to keep on a stack.
const _: () = assert!(size_of::<BeliefState>() < 20 * 1024);
