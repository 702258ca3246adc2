//! The core's trace, for an exact replay of its learner (`sge replay
//! --learner`): [`CoreStep`] (service `sge/core/step`), one per step of the
//! core, says when the step ran and which samples of each input it consumed;
//! [`TaskSummary`] (service `sge/core/task`) is a task of the learner after a
//! step that changed it.
//!
//! A step's result depends on its clock and on what it drained from each
//! input: a replay that feeds the same samples to the same learner at the
//! same step clocks makes the same decisions. `tasks_digest` (of the whole
//! task set after the step) lets the replay find the first step at which it
//! parts from the recording.
//!
//! # Examples
//!
//! ```
//! use sge_types::trace::{input, ConsumedInput, CoreStep};
//!
//! let mut step = CoreStep::EMPTY;
//! step.step = 1;
//! step.inputs[input::MOCAP] = ConsumedInput::new(3, 17, 1_000);
//! assert_eq!(step.inputs[input::MOCAP].count, 3);
//! assert_eq!(step.inputs[input::STATUS], ConsumedInput::EMPTY);
//! assert_eq!(input::NAMES[input::MOCAP], "sge/mocap/frame");
//! ```

use crate::{FixedStr, ZeroCopySend};

/// The core's inputs, in the order a step drains them (indices of
/// [`CoreStep::inputs`]).
pub mod input {
    /// `sge/mocap/frame`.
    pub const MOCAP: usize = 0;
    /// `sge/camera/detections`.
    pub const DETECTIONS: usize = 1;
    /// `sge/sim/sound`.
    pub const SOUND: usize = 2;
    /// `sge/speech/utterance`.
    pub const UTTERANCE: usize = 3;
    /// `sge/motor/status`.
    pub const STATUS: usize = 4;
    /// How many inputs a step records.
    pub const COUNT: usize = 5;
    /// The service of each input, by index.
    pub const NAMES: [&str; COUNT] = [
        crate::services::MOCAP_FRAME,
        crate::services::CAMERA_DETECTIONS,
        crate::services::SIM_SOUND,
        crate::services::SPEECH_UTTERANCE,
        crate::services::MOTOR_STATUS,
    ];
}

/// What one step consumed of one input: how many samples, and the header of
/// the last one (`sequence` and `published_at_ns` identify it in a
/// recording).
///
/// Layout (size 24, align 8): `last_sequence` @0, `last_published_at_ns` @8,
/// `count` @16, `_pad` @20.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
#[type_name("sge::ConsumedInput")]
#[repr(C)]
pub struct ConsumedInput {
    /// `SampleHeader::sequence` of the last sample consumed (0 if none).
    pub last_sequence: u64,
    /// `SampleHeader::published_at_ns` of the last sample consumed.
    pub last_published_at_ns: u64,
    /// Samples consumed in this step.
    pub count: u32,
    /// Always 0.
    pub _pad: u32,
}

impl ConsumedInput {
    /// Nothing consumed.
    pub const EMPTY: Self = Self {
        last_sequence: 0,
        last_published_at_ns: 0,
        count: 0,
        _pad: 0,
    };

    /// `count` samples, the last with this sequence number and publish time.
    pub const fn new(count: u32, last_sequence: u64, last_published_at_ns: u64) -> Self {
        Self {
            last_sequence,
            last_published_at_ns,
            count,
            _pad: 0,
        }
    }
}

/// One step of the core.
///
/// Layout (size 184, align 8): `step` @0, `now_ns` @8, `start_ns` @16,
/// `seed` @24, `config_digest` @32, `tasks_digest` @40, `inputs` @48 (5 ×
/// [`ConsumedInput`]), `task_count` @168, `restored_tasks` @172,
/// `send_failures` @176, `_pad` @177.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
#[type_name("sge::CoreStep")]
#[repr(C)]
pub struct CoreStep {
    /// Steps since the core started, the first is 1.
    pub step: u64,
    /// The step's clock (`CLOCK_MONOTONIC` ns).
    pub now_ns: u64,
    /// The core's start (learner time 0; the first `command_seq`).
    pub start_ns: u64,
    /// The learner's seed.
    pub seed: u64,
    /// Digest of the learner configuration, the box's actions and the
    /// perception.
    pub config_digest: u64,
    /// Digest of the task set after the step.
    pub tasks_digest: u64,
    /// What the step consumed of each input ([`input`] indices).
    pub inputs: [ConsumedInput; input::COUNT],
    /// Tasks after the step.
    pub task_count: u32,
    /// Tasks restored from a checkpoint at start.
    pub restored_tasks: u32,
    /// Bit `i`: the step's `i`-th motor command could not be published.
    pub send_failures: u8,
    /// Always 0.
    pub _pad: [u8; 7],
}

impl CoreStep {
    /// All fields zero.
    pub const EMPTY: Self = Self {
        step: 0,
        now_ns: 0,
        start_ns: 0,
        seed: 0,
        config_digest: 0,
        tasks_digest: 0,
        inputs: [ConsumedInput::EMPTY; input::COUNT],
        task_count: 0,
        restored_tasks: 0,
        send_failures: 0,
        _pad: [0; 7],
    };
}

/// Labels a [`TaskSummary`] carries.
pub const MAX_TASK_LABELS: usize = 4;

/// One task of the learner after a step that changed it (or removed it).
///
/// Layout (size 256, align 8): `step` @0, `digest` @8, `q_sum` @16, `q_max`
/// @24, `created_at_s` @32, `task_id` @40, `attempts` @44, `successes` @48,
/// `patterns` @52, `q_entries` @56, `label_count` @60, `removed` @61,
/// `goal_truncated` @62, `_pad` @63, `labels` @64, `goal` @128.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("sge::TaskSummary")]
#[repr(C)]
pub struct TaskSummary {
    /// The [`CoreStep::step`] after which the task is so.
    pub step: u64,
    /// Digest of the whole task (goal, patterns, Q values, labels, counts).
    pub digest: u64,
    /// Sum of the Q values.
    pub q_sum: f64,
    /// The largest Q value (0 without any).
    pub q_max: f64,
    /// Learner time at creation, s.
    pub created_at_s: f64,
    /// The task's id.
    pub task_id: u32,
    /// Attempts counted for confidence.
    pub attempts: u32,
    /// Successful attempts.
    pub successes: u32,
    /// Initiation patterns (rows of Q).
    pub patterns: u32,
    /// Q values (patterns × actions).
    pub q_entries: u32,
    /// Valid entries of `labels` (the task may have more: see `digest`).
    pub label_count: u8,
    /// 1: the task left the set in this step (merged by generalization).
    pub removed: u8,
    /// 1: `goal` is cut at its capacity.
    pub goal_truncated: u8,
    /// Always 0.
    pub _pad: u8,
    /// The first labels.
    pub labels: [FixedStr<16>; MAX_TASK_LABELS],
    /// The goal as text (the learner's `describe_goal`).
    pub goal: FixedStr<128>,
}

impl TaskSummary {
    /// All fields zero.
    pub const EMPTY: Self = Self {
        step: 0,
        digest: 0,
        q_sum: 0.0,
        q_max: 0.0,
        created_at_s: 0.0,
        task_id: 0,
        attempts: 0,
        successes: 0,
        patterns: 0,
        q_entries: 0,
        label_count: 0,
        removed: 0,
        goal_truncated: 0,
        _pad: 0,
        labels: [FixedStr::EMPTY; MAX_TASK_LABELS],
        goal: FixedStr::EMPTY,
    };

    /// The valid labels (at most [`MAX_TASK_LABELS`]; a count over it is
    /// clamped).
    pub fn labels(&self) -> &[FixedStr<16>] {
        &self.labels[..usize::from(self.label_count).min(MAX_TASK_LABELS)]
    }
}

const _: () = assert!(size_of::<ConsumedInput>() == 24 && align_of::<ConsumedInput>() == 8);
const _: () = assert!(size_of::<CoreStep>() == 184 && align_of::<CoreStep>() == 8);
const _: () = assert!(size_of::<TaskSummary>() == 256 && align_of::<TaskSummary>() == 8);
