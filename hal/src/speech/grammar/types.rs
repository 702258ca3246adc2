//! The grammar's public types: the acts an utterance parses to, the errors,
//! and the phrases a grammar is built from.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Positive or negative feedback from the teacher.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Feedback {
    /// "Good Leo", "Good job", "Well done".
    Positive,
    /// "No", "Not quite".
    Negative,
}

/// A scaffolding act of the teacher (SGE-SPEC R9).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Utterance {
    /// "Leo, try to press the button": do this action next.
    ActionSuggestion {
        /// The action name (e.g. `Button-Press`).
        action: String,
    },
    /// "Look Leo, it's blue": the current state is an example of these
    /// labels (one, or up to [`MAX_LABELS`](super::MAX_LABELS), R9.3).
    TaskLabel {
        /// Canonical labels, in the order said, without repeats.
        labels: Vec<String>,
    },
    /// "Leo, try to make it blue": perform the task of this label.
    TaskTest {
        /// Canonical label.
        label: String,
    },
    /// "Leo, let's make it blue" (R9.3): the next achieved change is an
    /// example of this label.
    PreLabel {
        /// Canonical label.
        label: String,
    },
    /// "Leo, is it blue?" (R8 yes/no row): answer with a nod or a shake.
    Query {
        /// Canonical label.
        label: String,
    },
    /// Feedback on the robot's last action or task attempt (R9.2).
    Feedback(Feedback),
    /// The teacher points at an object (from the camera/VICON hand pose, not
    /// speech).
    Point {
        /// The object pointed at.
        object: String,
    },
}

impl Utterance {
    /// A short stable name of the act's kind, for logs and counters.
    pub fn kind(&self) -> &'static str {
        match self {
            Utterance::ActionSuggestion { .. } => "action_suggestion",
            Utterance::TaskLabel { .. } => "task_label",
            Utterance::TaskTest { .. } => "task_test",
            Utterance::PreLabel { .. } => "pre_label",
            Utterance::Query { .. } => "query",
            Utterance::Feedback(_) => "feedback",
            Utterance::Point { .. } => "point",
        }
    }
}

/// Why a text is not a scaffolding act (R9.1: the caller shows the confusion
/// cue, R8).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ParseError {
    /// No words at all: only spaces, punctuation or symbols.
    #[error("empty utterance: nothing to parse")]
    Empty,
    /// Not a sentence of the grammar.
    #[error("did not parse: \"{text}\" is not in the grammar (e.g. \"Leo, try to press the button\", \"Look Leo, it's blue\")")]
    DidNotParse {
        /// The input, cut to [`MAX_ERROR_TEXT_CHARS`](super::MAX_ERROR_TEXT_CHARS) characters.
        text: String,
    },
    /// A task label with more than [`MAX_LABELS`](super::MAX_LABELS) labels.
    #[error("too many labels ({count}) in \"{text}\"; at most {max} per utterance")]
    TooManyLabels {
        /// The input, cut to [`MAX_ERROR_TEXT_CHARS`](super::MAX_ERROR_TEXT_CHARS) characters.
        text: String,
        /// Labels said.
        count: usize,
        /// [`MAX_LABELS`](super::MAX_LABELS).
        max: usize,
    },
}

/// Why a [`Grammar`](super::Grammar) could not be built from its data.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum GrammarBuildError {
    /// The robot's name has no words.
    #[error("the robot's name has no words")]
    EmptyRobotName,
    /// An action or label phrase has no words.
    #[error("{what} has an empty phrase")]
    EmptyPhrase {
        /// E.g. `action Button-Press`.
        what: String,
    },
    /// Two actions (or two labels) share a phrase.
    #[error("{kind} phrase `{phrase}` is used twice")]
    DuplicatePhrase {
        /// `action`, `label` or `goal`.
        kind: &'static str,
        /// The phrase, normalised.
        phrase: String,
    },
    /// Two labels share a name.
    #[error("label `{label}` is declared twice")]
    DuplicateLabel {
        /// The label.
        label: String,
    },
    /// A label that is not one lowercase word.
    #[error("label `{label}` must be one lowercase word (a-z, 0-9, '-', '_')")]
    InvalidLabelName {
        /// The label.
        label: String,
    },
    /// An action name that is empty.
    #[error("the action for phrase `{phrase}` has an empty name")]
    EmptyActionName {
        /// The phrase.
        phrase: String,
    },
    /// Some sentence of the grammar parses to another act than its own: the
    /// phrases overlap with the templates or with each other.
    #[error("ambiguous grammar: \"{sentence}\" should mean {expected} but parses as {got}")]
    Ambiguous {
        /// The sentence.
        sentence: String,
        /// Its act.
        expected: String,
        /// What it parsed as.
        got: String,
    },
}

/// One action phrase: "Leo, try to `<phrase>`" suggests `action`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ActionPhrase {
    /// The words, e.g. `press the button`.
    pub phrase: String,
    /// The action name, e.g. `Button-Press`.
    pub action: String,
}

/// The words for one label.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LabelPhrases {
    /// Canonical label: one lowercase word.
    pub label: String,
    /// Words after "it's" / "is it" (e.g. `a song`); the first is canonical.
    pub phrases: Vec<String>,
    /// Words after "make it" (e.g. `play a song`); the first is canonical.
    pub goal_phrases: Vec<String>,
}

impl LabelPhrases {
    /// A label said as itself in every template ("it's blue", "make it blue").
    pub fn simple(label: &str) -> LabelPhrases {
        LabelPhrases {
            label: label.to_string(),
            phrases: vec![label.to_string()],
            goal_phrases: vec![label.to_string()],
        }
    }
}

/// A sentence of the grammar in canonical text form, with its act.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sentence {
    /// E.g. `Leo, try to press the button`.
    pub text: String,
    /// What it parses to.
    pub utterance: Utterance,
}
