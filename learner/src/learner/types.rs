//! The learner's public types: an action as the learner knows it, the
//! decision it returns, and why it could not be built.

use crate::behavior::Behavior;
use crate::task::TaskId;

/// One of the robot's primitive actions, as the learner knows it: a name and
/// the object it acts on (for the "look at the object acted on" cue).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ActionSpec {
    /// The action's name.
    pub name: String,
    /// The source name of the object it acts on.
    pub object: Option<String>,
}

impl ActionSpec {
    /// An action named `name` acting on `object`.
    pub fn new(name: &str, object: Option<&str>) -> Self {
        Self {
            name: name.to_owned(),
            object: object.map(str::to_owned),
        }
    }
}

/// Why a learner could not be built.
#[derive(Debug, thiserror::Error)]
pub enum LearnerNewError {
    /// The configuration is out of range.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigLoadError),
    /// The robot has no action.
    #[error("the robot must have at least one action")]
    NoActions,
    /// Two actions share a name.
    #[error("duplicate action name {0:?}")]
    DuplicateAction(String),
}

/// The next action the learner wants performed.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// Index into the learner's actions.
    pub action: usize,
    /// The behavior that chose it.
    pub behavior: Behavior,
    /// The task being executed, if any.
    pub task: Option<TaskId>,
    /// True when it is a human-suggested action.
    pub suggested: bool,
    /// Learner time at which it starts.
    pub started_at: f64,
}
