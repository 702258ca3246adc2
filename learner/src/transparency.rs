//! Transparency cues: how the robot shows its learning state (R8, paper §3.6, Table 1).
//!
//! The learner decides which cue fits each context; the face/motor side
//! renders it and the teacher can see it. Facial expressions are held for
//! `expression_seconds` (2–3 s), then the face returns to neutral.
//!
//! # Examples
//! ```
//! use sge_learner::transparency::{CueKind, TransparencyCue};
//! let c = TransparencyCue { kind: CueKind::Surprise, target: None, at: 12.0, duration_s: 2.5 };
//! assert!(c.kind.is_expression());
//! assert_eq!(CueKind::Nod.name(), "nod");
//! ```

/// The cues of R8's table.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum CueKind {
    /// Look at an object (the human points to it, or the robot acts on it).
    LookAtObject,
    /// Gaze follows the human present in the workspace.
    GazeFollowHuman,
    /// Look to the human after a suggested action was taken.
    LookToHuman,
    /// Glance to the human during an unconfident task execution.
    GlanceToHuman,
    /// Eye contact: ready for input (an action finished).
    EyeContact,
    /// Nod: a task is done and the human said "Good!", or "yes" to a question.
    Nod,
    /// Head shake: "no" to a yes/no question.
    Shake,
    /// Subtle head nod with a happy expression: a label was taken.
    NodHappy,
    /// Confusion gesture: speech did not parse, unknown object or label, nothing to label.
    Confusion,
    /// Surprise (brows/ears up, mouth open): the Novelty behavior created a task.
    Surprise,
    /// Concentration (brows/ears down): Mastery triggers a task execution.
    Concentration,
    /// Happy (mouth open, ears up): an attempt succeeded, or positive feedback.
    Happy,
    /// Sad (mouth closed, ears down): an attempt failed, or negative feedback.
    Sad,
    /// Intermittent blink.
    Blink,
    /// Intermittent gaze shift.
    GazeShift,
    /// Intermittent body motion.
    BodyMotion,
}

impl CueKind {
    /// Every cue, in declaration order.
    pub const ALL: [CueKind; 16] = [
        CueKind::LookAtObject,
        CueKind::GazeFollowHuman,
        CueKind::LookToHuman,
        CueKind::GlanceToHuman,
        CueKind::EyeContact,
        CueKind::Nod,
        CueKind::Shake,
        CueKind::NodHappy,
        CueKind::Confusion,
        CueKind::Surprise,
        CueKind::Concentration,
        CueKind::Happy,
        CueKind::Sad,
        CueKind::Blink,
        CueKind::GazeShift,
        CueKind::BodyMotion,
    ];

    /// True for facial expressions, which are held for a while then released.
    pub fn is_expression(self) -> bool {
        matches!(
            self,
            CueKind::NodHappy
                | CueKind::Confusion
                | CueKind::Surprise
                | CueKind::Concentration
                | CueKind::Happy
                | CueKind::Sad
        )
    }

    /// A stable lowercase name (traces, logs, the wire enum's documentation).
    pub fn name(self) -> &'static str {
        match self {
            CueKind::LookAtObject => "look-at-object",
            CueKind::GazeFollowHuman => "gaze-follow-human",
            CueKind::LookToHuman => "look-to-human",
            CueKind::GlanceToHuman => "glance-to-human",
            CueKind::EyeContact => "eye-contact",
            CueKind::Nod => "nod",
            CueKind::Shake => "shake",
            CueKind::NodHappy => "nod-happy",
            CueKind::Confusion => "confusion",
            CueKind::Surprise => "surprise",
            CueKind::Concentration => "concentration",
            CueKind::Happy => "happy",
            CueKind::Sad => "sad",
            CueKind::Blink => "blink",
            CueKind::GazeShift => "gaze-shift",
            CueKind::BodyMotion => "body-motion",
        }
    }
}

/// One cue the learner emits.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TransparencyCue {
    /// Which cue.
    pub kind: CueKind,
    /// The object to look at, by its source name, if the cue has one.
    pub target: Option<String>,
    /// Learner time at which it is emitted (s).
    pub at: f64,
    /// How long it is held (s); 0 for glances and gaze changes.
    pub duration_s: f64,
}
