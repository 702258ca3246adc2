//! What the page knows of the loaded box: its objects (to draw and to point
//! at), the canonical sentences of its R9 grammar (the completions and the
//! suggestion buttons) and the feedback sentences, all from
//! [`Grammar::from_box`], the same grammar `sge-speech` parses with.
//!
//! # Examples
//!
//! ```
//! use sge_console::info::BoxInfo;
//!
//! let info = BoxInfo::load(None, "Leo").unwrap(); // the paper box
//! assert!(info.is_object("lid"));
//! assert!(!info.is_object("Lid"));
//! assert_eq!(info.feedback_sentence("positive"), Some("Good job"));
//! assert_eq!(info.feedback_sentence("negative"), Some("No"));
//! assert_eq!(info.feedback_sentence("maybe"), None);
//! ```

use std::path::Path;

use serde::Serialize;
use sge_hal::puzzle_box::BoxLoadError;
use sge_hal::puzzle_box::{BoxSpec, PerceptSource};
use sge_hal::speech::grammar::GrammarBuildError;
use sge_hal::speech::grammar::{Feedback, Grammar, Utterance};

/// One object of the box.
#[derive(Debug, Clone, Serialize)]
pub struct ObjectInfo {
    /// Its name (what pointing acts and gaze cues carry).
    pub name: String,
    /// Its position in the box frame, mm.
    pub location_mm: [f64; 3],
    /// Its constant percepts (`type = button`): how a belief is matched to it.
    pub constants: Vec<(String, String)>,
    /// The names of its state percepts (`color`).
    pub state_percepts: Vec<String>,
}

/// One canonical sentence of the grammar.
#[derive(Debug, Clone, Serialize)]
pub struct SentenceInfo {
    /// The text, e.g. `Leo, try to press the button`.
    pub text: String,
    /// Its act's kind (`action_suggestion`, `task_label`, …).
    pub kind: &'static str,
    /// The action an action suggestion names, else empty.
    pub action: String,
}

/// The box, its grammar's sentences and the feedback sentences.
#[derive(Debug, Clone, Serialize)]
pub struct BoxInfo {
    /// The box's name.
    pub name: String,
    /// The robot's name in the grammar.
    pub robot: String,
    /// Its objects, in the box's order.
    pub objects: Vec<ObjectInfo>,
    /// Every canonical sentence of the grammar.
    pub sentences: Vec<SentenceInfo>,
    /// The sentence of the "Good job" button (positive feedback).
    pub positive: String,
    /// The sentence of the "No" button (negative feedback).
    pub negative: String,
    /// Whether push-to-talk is on (`--audio-socket`).
    pub audio: bool,
}

/// Why the page's box information could not be made.
#[derive(Debug, thiserror::Error)]
pub enum BoxInfoError {
    /// The box file is unusable.
    #[error("cannot load the box file {path}: {source}")]
    Box {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: Box<BoxLoadError>,
    },
    /// The box's phrases do not make a grammar.
    #[error("cannot build the grammar of the box: {0}")]
    Grammar(#[from] GrammarBuildError),
    /// A feedback button's sentence is not feedback in this grammar.
    #[error("{text:?} is not {want} feedback in this box's grammar: {got}")]
    Feedback {
        /// The sentence.
        text: String,
        /// The feedback it should be.
        want: &'static str,
        /// What it parses to.
        got: String,
    },
}

impl BoxInfo {
    /// From a box file (default: the paper box) and the robot's name.
    ///
    /// # Errors
    /// An unreadable box file, or a grammar that cannot be built from it, or
    /// one in which "Good job" / "No" are not feedback.
    pub fn load(box_file: Option<&Path>, robot_name: &str) -> Result<BoxInfo, BoxInfoError> {
        let spec = match box_file {
            Some(p) => BoxSpec::load(p).map_err(|source| BoxInfoError::Box {
                path: p.to_path_buf(),
                source: Box::new(source),
            })?,
            None => BoxSpec::paper(),
        };
        let grammar = Grammar::from_box(&spec, robot_name)?;
        Self::from_parts(&spec, &grammar)
    }

    /// From a loaded box and its grammar.
    ///
    /// # Errors
    /// "Good job" or "No" are not feedback in this grammar.
    pub fn from_parts(spec: &BoxSpec, grammar: &Grammar) -> Result<BoxInfo, BoxInfoError> {
        let objects = spec
            .objects()
            .iter()
            .map(|o| ObjectInfo {
                name: o.name.clone(),
                location_mm: o.location_mm,
                constants: o
                    .percepts
                    .iter()
                    .filter_map(|p| match &p.source {
                        PerceptSource::Constant(v) => Some((p.name.clone(), v.clone())),
                        PerceptSource::Variable(_) => None,
                    })
                    .collect(),
                state_percepts: o
                    .percepts
                    .iter()
                    .filter(|p| matches!(p.source, PerceptSource::Variable(_)))
                    .map(|p| p.name.clone())
                    .collect(),
            })
            .collect();
        let sentences = grammar
            .sentences()
            .into_iter()
            .map(|s| SentenceInfo {
                kind: s.utterance.kind(),
                action: match &s.utterance {
                    Utterance::ActionSuggestion { action } => action.clone(),
                    _ => String::new(),
                },
                text: s.text,
            })
            .collect();
        let check = |text: &str, want: Feedback| -> Result<String, BoxInfoError> {
            match grammar.parse(text) {
                Ok(Utterance::Feedback(f)) if f == want => Ok(text.to_string()),
                other => Err(BoxInfoError::Feedback {
                    text: text.to_string(),
                    want: match want {
                        Feedback::Positive => "positive",
                        Feedback::Negative => "negative",
                    },
                    got: format!("{other:?}"),
                }),
            }
        };
        Ok(BoxInfo {
            name: spec.name().to_string(),
            robot: grammar.robot_name().to_string(),
            objects,
            sentences,
            positive: check("Good job", Feedback::Positive)?,
            negative: check("No", Feedback::Negative)?,
            audio: false,
        })
    }

    /// With push-to-talk on or off.
    pub fn with_audio(mut self, on: bool) -> BoxInfo {
        self.audio = on;
        self
    }

    /// Whether `name` is an object of the box (exact, case-sensitive: the
    /// name the core matches).
    pub fn is_object(&self, name: &str) -> bool {
        self.objects.iter().any(|o| o.name == name)
    }

    /// The sentence of feedback `kind` (`positive` or `negative`).
    pub fn feedback_sentence(&self, kind: &str) -> Option<&str> {
        match kind {
            "positive" => Some(&self.positive),
            "negative" => Some(&self.negative),
            _ => None,
        }
    }
}
