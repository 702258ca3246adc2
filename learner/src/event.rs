//! What the learner reports: the session log of R10.6 and the samples of `sge/learner/event`.
//!
//! # Examples
//! ```
//! use sge_learner::event::{EventKind, LearnerEvent};
//! let e = LearnerEvent { at: 3.0, kind: EventKind::Drives { novelty: 0.6, mastery: 0.2 } };
//! assert_eq!(e.kind.name(), "drives");
//! ```

use crate::behavior::Behavior;
use crate::generalize::PolicyCase;
use crate::scaffold::Scaffold;
use crate::task::TaskId;
use crate::transparency::TransparencyCue;

/// Why a scaffolding act could not be used.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ScaffoldProblem {
    /// The utterance was outside the grammar (R9.1).
    DidNotParse,
    /// A suggested action the robot does not have.
    UnknownAction,
    /// A pointed-at object no belief corresponds to.
    UnknownObject,
    /// A test or query of a label no task carries.
    UnknownLabel,
    /// A label with no recent change to name ("label without point").
    NothingToLabel,
    /// A social trigger that was not taken in time.
    Expired,
}

/// One event.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LearnerEvent {
    /// Learner time (s).
    pub at: f64,
    /// What happened.
    pub kind: EventKind,
}

/// The kinds of event.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum EventKind {
    /// The arbiter chose a behavior (R7.4), with the weights it sampled from.
    BehaviorSelected {
        /// The behavior.
        behavior: Behavior,
        /// [Novelty, Mastery, Explore] weights.
        weights: [f64; 3],
    },
    /// An action was started.
    ActionStarted {
        /// Action index.
        action: usize,
        /// Action name.
        name: String,
        /// The behavior that chose it.
        behavior: Behavior,
        /// The task being executed, if any.
        task: Option<TaskId>,
        /// True when it was a human suggestion.
        suggested: bool,
    },
    /// An action completed and was learned from (R4).
    ActionCompleted {
        /// Action index.
        action: usize,
        /// Whether the state changed.
        changed: bool,
        /// Tasks whose Q row was updated.
        updated: u32,
        /// Tasks whose initiation set grew.
        extended: u32,
    },
    /// A new task (R3.2).
    TaskCreated {
        /// Its id.
        task: TaskId,
        /// Its goal, rendered.
        goal: String,
        /// A label given at creation, if any.
        label: Option<String>,
    },
    /// Two tasks replaced by a general one (R6).
    TaskGeneralized {
        /// The replaced tasks.
        from: [TaskId; 2],
        /// The general task.
        into: TaskId,
        /// Fig. 5a or 5b.
        case: PolicyCase,
        /// Its goal, rendered.
        goal: String,
    },
    /// A label attached to a task.
    TaskLabelled {
        /// The task.
        task: TaskId,
        /// The label.
        label: String,
    },
    /// A task execution started (R3.3).
    AttemptStarted {
        /// The task.
        task: TaskId,
        /// True for a human task test.
        test: bool,
    },
    /// A task execution ended (R3.3, R3.4).
    AttemptResult {
        /// The task.
        task: TaskId,
        /// Whether the goal was reached.
        success: bool,
        /// Actions taken.
        steps: u32,
        /// Confidence after the update.
        confidence: f64,
    },
    /// The teacher's feedback overrode an attempt's outcome (R9.2).
    AttemptVerdict {
        /// The task.
        task: TaskId,
        /// The teacher's verdict.
        success: bool,
    },
    /// Drive values (emitted with every behavior selection).
    Drives {
        /// Novelty drive.
        novelty: f64,
        /// Mastery drive.
        mastery: f64,
    },
    /// A transparency cue (R8).
    Cue(TransparencyCue),
    /// A scaffolding act was received.
    ScaffoldReceived(Scaffold),
    /// A scaffolding act could not be used.
    ScaffoldRejected {
        /// The act.
        act: Scaffold,
        /// Why.
        problem: ScaffoldProblem,
    },
    /// Feedback shaped a task's value (R9.2).
    Shaped {
        /// The task.
        task: TaskId,
        /// The shaping term added.
        term: f64,
    },
}

impl EventKind {
    /// A short name.
    pub fn name(&self) -> &'static str {
        match self {
            EventKind::BehaviorSelected { .. } => "behavior",
            EventKind::ActionStarted { .. } => "action-started",
            EventKind::ActionCompleted { .. } => "action-completed",
            EventKind::TaskCreated { .. } => "task-created",
            EventKind::TaskGeneralized { .. } => "task-generalized",
            EventKind::TaskLabelled { .. } => "task-labelled",
            EventKind::AttemptStarted { .. } => "attempt-started",
            EventKind::AttemptResult { .. } => "attempt-result",
            EventKind::AttemptVerdict { .. } => "attempt-verdict",
            EventKind::Drives { .. } => "drives",
            EventKind::Cue(_) => "cue",
            EventKind::ScaffoldReceived(_) => "scaffold",
            EventKind::ScaffoldRejected { .. } => "scaffold-rejected",
            EventKind::Shaped { .. } => "shaped",
        }
    }
}
