//! [`LearnerEvent`] (service `sge/learner/event`): what the learner did, for
//! tools, recorders and the session log (SGE-SPEC R10.6).
//!
//! One layout for every kind; the fields a kind does not use are zero, empty,
//! or [`NO_TASK`]. `novelty`, `mastery` and `task_count` are filled for every
//! kind. The user header is a [`SampleHeader`](crate::SampleHeader).
//!
//! | kind | fields used |
//! |---|---|
//! | `TaskCreated` | `task_id`, `behavior`, `label` (if created by a label) |
//! | `TaskGeneralized` | `task_id` (the result), `merged_from` (the two replaced tasks) |
//! | `AttemptResult` | `task_id`, `behavior`, `success`, `confidence` (after the update) |
//! | `DriveValues` | `behavior` (the running one) |
//! | `BehaviorSelected` | `behavior`, `task_id` (the task Mastery executes), `action` (Explore's pending action) |
//! | `TaskLabelled` | `task_id`, `label` |
//! | `ActionCompleted` | `action`, `behavior`, `task_id` (if executing a task) |
//!
//! # Examples
//!
//! ```
//! use sge_types::{learner::NO_TASK, LearnerBehavior, LearnerEvent, LearnerEventKind};
//!
//! // R6.4: tasks 4 and 9 were replaced by their generalization, task 12.
//! let event = LearnerEvent {
//!     kind: LearnerEventKind::TaskGeneralized.into(),
//!     behavior: LearnerBehavior::Novelty.into(),
//!     task_id: 12,
//!     merged_from: [4, 9],
//!     task_count: 6,
//!     novelty: 0.71,
//!     mastery: 0.2,
//!     at_ns: 90_000_000_000,
//!     ..LearnerEvent::EMPTY
//! };
//! assert_eq!(event.kind(), Ok(LearnerEventKind::TaskGeneralized));
//! assert_eq!(LearnerEvent::EMPTY.task_id, NO_TASK);
//! ```

use crate::wire_enum::wire_enum;
use crate::{FixedStr, ZeroCopySend};

/// The `task_id` / `merged_from` value meaning "no task".
pub const NO_TASK: u32 = u32::MAX;

wire_enum! {
    /// What happened (the `kind` byte of [`LearnerEvent`]).
    pub enum LearnerEventKind, error UnknownLearnerEventKind {
        /// A new task was created (R3.2, R7.1).
        TaskCreated = 0,
        /// Two tasks were replaced by their generalization (R6.4).
        TaskGeneralized = 1,
        /// A task execution or a human task test ended (R3.3, R3.4).
        AttemptResult = 2,
        /// Periodic drive values (R5).
        DriveValues = 3,
        /// The arbiter selected a behavior (R7).
        BehaviorSelected = 4,
        /// A label was attached to a task (R7.1, R9.3).
        TaskLabelled = 5,
        /// A primitive action finished (an experience, R4).
        ActionCompleted = 6,
    }
}

wire_enum! {
    /// A learning behavior (the `behavior` byte of [`LearnerEvent`], R7).
    pub enum LearnerBehavior, error UnknownLearnerBehavior {
        /// No behavior running or not applicable.
        None = 0,
        /// The Novelty behavior (R7.1).
        Novelty = 1,
        /// The Mastery behavior (R7.2).
        Mastery = 2,
        /// The Explore behavior (R7.3).
        Explore = 3,
    }
}

/// One learner event.
///
/// Layout (size 88, align 8): `at_ns` @0, `task_id` @8, `merged_from` @12,
/// `novelty` @20, `mastery` @24, `confidence` @28, `task_count` @32, `kind`
/// @36, `behavior` @37, `success` @38, `_pad` @39, `label` @40, `action` @56.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sge::LearnerEvent")]
#[repr(C)]
pub struct LearnerEvent {
    /// Time of the event on the learner's clock (`CLOCK_MONOTONIC` ns on the
    /// robot, simulated ns in experiments).
    pub at_ns: u64,
    /// The task the event is about (for `TaskGeneralized`: the resulting
    /// task), or [`NO_TASK`].
    pub task_id: u32,
    /// `TaskGeneralized`: the two tasks that were replaced; otherwise
    /// `[NO_TASK, NO_TASK]`.
    pub merged_from: [u32; 2],
    /// Novelty drive value in [0, 1] at `at_ns`.
    pub novelty: f32,
    /// Mastery drive value in [0, 1] at `at_ns`.
    pub mastery: f32,
    /// Confidence `C` of `task_id` (R3.4), 0 if not applicable.
    pub confidence: f32,
    /// Number of tasks after the event.
    pub task_count: u32,
    /// A [`LearnerEventKind`] wire value; read it with [`LearnerEvent::kind`].
    pub kind: u8,
    /// A [`LearnerBehavior`] wire value; read it with
    /// [`LearnerEvent::behavior`].
    pub behavior: u8,
    /// `AttemptResult`: 1 if the goal was reached, 0 if not; 0 otherwise.
    pub success: u8,
    /// Always 0; makes the padding explicit.
    pub _pad: u8,
    /// Task label (e.g. "blue"), empty if none.
    pub label: FixedStr<16>,
    /// Action name (e.g. "Switch-Left"), empty if none.
    pub action: FixedStr<32>,
}

impl LearnerEvent {
    /// A `DriveValues` event at time 0 with every other field zero, empty or
    /// [`NO_TASK`]; start from this with struct update syntax.
    pub const EMPTY: Self = Self {
        at_ns: 0,
        task_id: NO_TASK,
        merged_from: [NO_TASK; 2],
        novelty: 0.0,
        mastery: 0.0,
        confidence: 0.0,
        task_count: 0,
        kind: LearnerEventKind::DriveValues.as_u8(),
        behavior: LearnerBehavior::None.as_u8(),
        success: 0,
        _pad: 0,
        label: FixedStr::EMPTY,
        action: FixedStr::EMPTY,
    };

    /// The event kind, validated.
    ///
    /// # Errors
    /// [`UnknownLearnerEventKind`] if `kind` is not a known value.
    pub fn kind(&self) -> Result<LearnerEventKind, UnknownLearnerEventKind> {
        LearnerEventKind::try_from(self.kind)
    }

    /// The behavior, validated.
    ///
    /// # Errors
    /// [`UnknownLearnerBehavior`] if `behavior` is not a known value.
    pub fn behavior(&self) -> Result<LearnerBehavior, UnknownLearnerBehavior> {
        LearnerBehavior::try_from(self.behavior)
    }
}

impl Default for LearnerEvent {
    fn default() -> Self {
        Self::EMPTY
    }
}

const _: () = assert!(size_of::<LearnerEvent>() == 88 && align_of::<LearnerEvent>() == 8);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enums_round_trip_and_reject_unknown() {
        for &k in LearnerEventKind::ALL {
            assert_eq!(LearnerEventKind::try_from(k.as_u8()), Ok(k));
        }
        for &b in LearnerBehavior::ALL {
            assert_eq!(LearnerBehavior::try_from(b.as_u8()), Ok(b));
        }
        for v in 0..=255u8 {
            assert_eq!(LearnerEventKind::try_from(v).is_ok(), v <= 6);
            assert_eq!(LearnerBehavior::try_from(v).is_ok(), v <= 3);
        }
        let garbage = LearnerEvent {
            kind: 7,
            behavior: 4,
            ..LearnerEvent::EMPTY
        };
        assert_eq!(garbage.kind(), Err(UnknownLearnerEventKind(7)));
        assert_eq!(garbage.behavior(), Err(UnknownLearnerBehavior(4)));
    }
}
