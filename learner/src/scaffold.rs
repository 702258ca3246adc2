//! Scaffolding input from the human teacher (R9, paper §3.7, §4.2).
//!
//! The speech system turns an utterance into a [`Scaffold`] act (the grammar
//! and its parser live with the speech devices, in `sge-hal`); the learner
//! only sees the act. Anything that did not parse still arrives, as
//! [`Scaffold::DidNotParse`], so the robot shows confusion (R9.1).
//!
//! # Examples
//! ```
//! use sge_learner::scaffold::{Polarity, Scaffold};
//! let a = Scaffold::Label { labels: vec!["blue".into()] };
//! assert_eq!(a.kind_name(), "label");
//! assert_eq!(Scaffold::Feedback(Polarity::Positive).kind_name(), "feedback+");
//! ```

/// The sign of feedback.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Polarity {
    /// "Good Leo", "Good job", "Well done".
    Positive,
    /// "No", "Not quite".
    Negative,
}

impl Polarity {
    /// +1 or −1.
    pub fn sign(self) -> f64 {
        match self {
            Polarity::Positive => 1.0,
            Polarity::Negative => -1.0,
        }
    }
}

/// One scaffolding act.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Scaffold {
    /// "Leo, try to press the button": an action suggestion (Explore, R7.3).
    SuggestAction {
        /// The robot action's name.
        action: String,
    },
    /// "Look Leo, it's Blue" (one or more labels, R9.3): names the latest change (Novelty, R7.1).
    Label {
        /// Canonical labels.
        labels: Vec<String>,
    },
    /// "Leo, try to make it Blue": a task test (Mastery, R7.2).
    Test {
        /// The label of the task to test.
        label: String,
    },
    /// "Leo, let's make it Blue": names the goal of the next achieved change (R9.3).
    PreLabel {
        /// The label.
        label: String,
    },
    /// Positive or negative feedback (R9.2).
    Feedback(Polarity),
    /// The human points at an object (attention).
    Point {
        /// The object's source name.
        object: String,
    },
    /// "Leo, is it Blue?": a yes/no question (R8: nod / shake).
    Query {
        /// The label asked about.
        label: String,
    },
    /// The human is present at a place in the workspace (gaze follows).
    HumanPresent,
    /// An utterance outside the grammar (R9.1).
    DidNotParse {
        /// What was heard.
        text: String,
    },
}

impl Scaffold {
    /// A short name of the act's kind.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Scaffold::SuggestAction { .. } => "suggestion",
            Scaffold::Label { .. } => "label",
            Scaffold::Test { .. } => "test",
            Scaffold::PreLabel { .. } => "pre-label",
            Scaffold::Feedback(Polarity::Positive) => "feedback+",
            Scaffold::Feedback(Polarity::Negative) => "feedback-",
            Scaffold::Point { .. } => "point",
            Scaffold::Query { .. } => "query",
            Scaffold::HumanPresent => "human-present",
            Scaffold::DidNotParse { .. } => "did-not-parse",
        }
    }
}
