//! # Examples
//!
//! ```
//! use sge_hal::speech::grammar::{Grammar, ParseError, Utterance};
//!
//! // The paper's grammar (SGE-SPEC R9), built from the paper box's action
//! // phrases and label words.
//! let grammar = Grammar::paper();
//!
//! // Case, punctuation and spacing do not matter.
//! assert_eq!(
//!     grammar.parse("  LOOK leo ... it's A SONG ")?,
//!     Utterance::TaskLabel { labels: vec!["song".into()] }
//! );
//! assert_eq!(
//!     grammar.parse("Leo, try to make it play a song.")?,
//!     Utterance::TaskTest { label: "song".into() }
//! );
//! // R9.3 extensions: several labels at once, and pre-labels.
//! assert_eq!(
//!     grammar.parse("Look Leo, it's open, and it's green")?,
//!     Utterance::TaskLabel { labels: vec!["open".into(), "green".into()] }
//! );
//! assert_eq!(
//!     grammar.parse("Now let's make it blue")?,
//!     Utterance::PreLabel { label: "blue".into() }
//! );
//! // R9.1: anything else is a clear error, never a silent drop.
//! assert!(matches!(
//!     grammar.parse("Look Leo, it's purple"),
//!     Err(ParseError::DidNotParse { .. })
//! ));
//!
//! // Every canonical sentence with its act (for tests, speech synthesis,
//! // simulated teachers) and the same language as JSGF for the recognizer.
//! let sentences = grammar.sentences();
//! assert!(sentences.iter().any(|s| s.text == "Leo, try to press the button"));
//! assert!(grammar.to_jsgf().starts_with("#JSGF V1.0;"));
//!
//! // A grammar for another box: its own phrases and labels, same templates.
//! use sge_hal::speech::grammar::{ActionPhrase, LabelPhrases};
//! let custom = Grammar::new(
//!     "Robo",
//!     [ActionPhrase { phrase: "ring the bell".into(), action: "Ring".into() }],
//!     [LabelPhrases::simple("loud")],
//! )
//! .unwrap();
//! assert_eq!(
//!     custom.parse("robo, try to ring the bell")?,
//!     Utterance::ActionSuggestion { action: "Ring".into() }
//! );
//! # Ok::<(), ParseError>(())
//! ```
//!
//! The R9 grammar and its parser: text → scaffolding act ([`Utterance`]).
//!
//! The sentence templates are the paper's (§3.7, §4.2); what fills them —
//! the robot's name, the action phrases and the label words — is data,
//! normally taken from a [`BoxSpec`] ([`Grammar::from_box`]). Accepted
//! forms, with `<robot>` the robot's name (optional where shown in
//! brackets), `<its>` = "it's" | "its" | "it is":
//!
//! | form | act |
//! |---|---|
//! | `[<robot>] try to <action phrase>` | [`Utterance::ActionSuggestion`] |
//! | `look [<robot>] <its> <label>` (then up to 3 × `and [<its>] <label>` or `<its> <label>`) | [`Utterance::TaskLabel`] |
//! | `[<robot>] try to make it <goal phrase>` | [`Utterance::TaskTest`] |
//! | `good <robot>` \| `good job` \| `well done` | [`Feedback::Positive`] |
//! | `no` \| `not quite` | [`Feedback::Negative`] |
//! | `[<robot>] [now] let's make it <goal phrase>` (also `let us`, `now <robot> …`) | [`Utterance::PreLabel`] (R9.3) |
//! | `[<robot>] is it <label>` | [`Utterance::Query`] (R8 yes/no) |
//!
//! Matching is on lowercase words: any character that is not a letter or a
//! digit separates words, except apostrophes, which are dropped ("it's" =
//! "its"). Pointing ([`Utterance::Point`]) is not speech; the camera
//! produces it.
//!
//! One concern a file: this one builds the [`Grammar`]; `types` holds the
//! acts and errors ([`Utterance`], [`ParseError`], …), `parse` the parser,
//! `generate` the sentences, [`Grammar::render`] and the JSGF, `words` the
//! tokenizer.

use crate::puzzle_box::BoxSpec;

mod generate;
mod parse;
mod types;
pub(crate) mod words;

pub use types::{
    ActionPhrase, Feedback, GrammarBuildError, LabelPhrases, ParseError, Sentence, Utterance,
};
use words::{key, words};

/// The paper's robot name, used by [`Grammar::paper`].
pub const DEFAULT_ROBOT_NAME: &str = "Leo";

/// **\[decision\]** Most labels in one "it's X, and it's Y" utterance (R9.3).
pub const MAX_LABELS: usize = 4;

/// **\[decision\]** Longest excerpt of the input kept in a [`ParseError`], in
/// characters (a 10 kB garbage string does not become a 10 kB log line).
pub const MAX_ERROR_TEXT_CHARS: usize = 200;

/// A phrase: its display text, its JSGF words, and its match keys.
#[derive(Debug, Clone)]
struct Phrase {
    text: String,
    words: Vec<String>,
    keys: Vec<String>,
}

impl Phrase {
    fn new(text: &str) -> Phrase {
        let words = words(text);
        let keys = words.iter().map(|w| key(w)).collect();
        Phrase {
            text: text.trim().to_string(),
            words,
            keys,
        }
    }

    fn jsgf(&self) -> String {
        self.words.join(" ")
    }
}

#[derive(Debug, Clone)]
struct ActionEntry {
    phrase: Phrase,
    action: String,
}

#[derive(Debug, Clone)]
struct LabelEntry {
    label: String,
    phrases: Vec<Phrase>,
    goals: Vec<Phrase>,
}

/// The teacher's grammar (R9): sentence templates filled with a robot name,
/// action phrases and label words. Parses text into [`Utterance`]s,
/// enumerates its sentences and writes itself as JSGF.
#[derive(Debug, Clone)]
pub struct Grammar {
    robot: Phrase,
    actions: Vec<ActionEntry>,
    labels: Vec<LabelEntry>,
    max_tokens: usize,
}

// Fixed words of the templates.
const TRY_TO: [&str; 2] = ["try", "to"];
const MAKE_IT: [&str; 2] = ["make", "it"];
const IS_IT: [&str; 2] = ["is", "it"];
const LETS_MAKE_IT: [&str; 3] = ["lets", "make", "it"];
const LET_US_MAKE_IT: [&str; 4] = ["let", "us", "make", "it"];
const POSITIVE: [&[&str]; 2] = [&["good", "job"], &["well", "done"]];
const NEGATIVE: [&[&str]; 2] = [&["no"], &["not", "quite"]];

impl Grammar {
    /// Builds a grammar from a robot name, action phrases and label words.
    /// Fails when the data is empty where it must not be, or ambiguous (every
    /// sentence of [`sentences`](Self::sentences) must parse back to its own
    /// act).
    pub fn new(
        robot_name: &str,
        actions: impl IntoIterator<Item = ActionPhrase>,
        labels: impl IntoIterator<Item = LabelPhrases>,
    ) -> Result<Grammar, GrammarBuildError> {
        let robot = Phrase::new(robot_name);
        if robot.keys.is_empty() {
            return Err(GrammarBuildError::EmptyRobotName);
        }
        let action_entries = action_entries(actions)?;
        let label_entries = label_entries(labels)?;
        let max_tokens = max_tokens(&robot, &action_entries, &label_entries);
        let grammar = Grammar {
            robot,
            actions: action_entries,
            labels: label_entries,
            max_tokens,
        };
        grammar.check_unambiguous()?;
        Ok(grammar)
    }

    /// Fails unless every sentence of [`sentences`](Self::sentences)
    /// parses back to its own act (the first one that does not is named).
    fn check_unambiguous(&self) -> Result<(), GrammarBuildError> {
        for s in self.sentences() {
            match self.parse(&s.text) {
                Ok(u) if u == s.utterance => {}
                other => {
                    return Err(GrammarBuildError::Ambiguous {
                        sentence: s.text,
                        expected: format!("{:?}", s.utterance),
                        got: match other {
                            Ok(u) => format!("{u:?}"),
                            Err(e) => e.to_string(),
                        },
                    })
                }
            }
        }
        Ok(())
    }

    /// The grammar for a box: its actions' phrases and its labels
    /// ([`BoxSpec::actions`], [`BoxSpec::labels`]).
    pub fn from_box(spec: &BoxSpec, robot_name: &str) -> Result<Grammar, GrammarBuildError> {
        Grammar::new(
            robot_name,
            spec.actions().iter().map(|a| ActionPhrase {
                phrase: a.phrase.clone(),
                action: a.name.clone(),
            }),
            spec.labels().iter().map(|l| LabelPhrases {
                label: l.name.clone(),
                phrases: l.phrases.clone(),
                goal_phrases: l.goal_phrases.clone(),
            }),
        )
    }

    /// Exactly the paper's grammar (R9): robot "Leo", the paper box's five
    /// action phrases and eight labels.
    pub fn paper() -> Grammar {
        static PAPER: std::sync::OnceLock<Grammar> = std::sync::OnceLock::new();
        PAPER
            .get_or_init(|| {
                #[allow(clippy::expect_used)] // Embedded data; a unit test builds it.
                Grammar::from_box(&BoxSpec::paper(), DEFAULT_ROBOT_NAME)
                    .expect("the paper box's phrases form an unambiguous grammar")
            })
            .clone()
    }

    /// The robot's name as given (e.g. `Leo`).
    pub fn robot_name(&self) -> &str {
        &self.robot.text
    }

    /// `(phrase, action)` pairs, in the order given.
    pub fn action_phrases(&self) -> impl Iterator<Item = (&str, &str)> {
        self.actions
            .iter()
            .map(|e| (e.phrase.text.as_str(), e.action.as_str()))
    }

    /// Canonical labels, in the order given.
    pub fn labels(&self) -> impl Iterator<Item = &str> {
        self.labels.iter().map(|e| e.label.as_str())
    }
}

/// The action entries, in the order given; fails on an empty phrase or
/// action name, or a phrase given twice.
fn action_entries(
    actions: impl IntoIterator<Item = ActionPhrase>,
) -> Result<Vec<ActionEntry>, GrammarBuildError> {
    let mut action_entries: Vec<ActionEntry> = Vec::new();
    for a in actions {
        let phrase = Phrase::new(&a.phrase);
        if phrase.keys.is_empty() {
            return Err(GrammarBuildError::EmptyPhrase {
                what: format!("action `{}`", a.action),
            });
        }
        if a.action.trim().is_empty() {
            return Err(GrammarBuildError::EmptyActionName { phrase: a.phrase });
        }
        if action_entries.iter().any(|e| e.phrase.keys == phrase.keys) {
            return Err(GrammarBuildError::DuplicatePhrase {
                kind: "action",
                phrase: phrase.keys.join(" "),
            });
        }
        action_entries.push(ActionEntry {
            phrase,
            action: a.action,
        });
    }
    Ok(action_entries)
}

/// The label entries, in the order given; fails on an invalid or repeated
/// label name, or on a phrase that is empty or taken ([`label_entry`]).
fn label_entries(
    labels: impl IntoIterator<Item = LabelPhrases>,
) -> Result<Vec<LabelEntry>, GrammarBuildError> {
    let mut label_entries: Vec<LabelEntry> = Vec::new();
    for l in labels {
        let valid = !l.label.is_empty()
            && l.label
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_');
        if !valid {
            return Err(GrammarBuildError::InvalidLabelName { label: l.label });
        }
        if label_entries.iter().any(|e| e.label == l.label) {
            return Err(GrammarBuildError::DuplicateLabel { label: l.label });
        }
        let entry = label_entry(&l, &label_entries)?;
        label_entries.push(entry);
    }
    Ok(label_entries)
}

/// One label's entry: its label phrases, then its goal phrases; fails when
/// a list is empty, or a phrase is empty or taken by an earlier one of its
/// kind (of `earlier` labels or of this one).
fn label_entry(l: &LabelPhrases, earlier: &[LabelEntry]) -> Result<LabelEntry, GrammarBuildError> {
    let mut entry = LabelEntry {
        label: l.label.clone(),
        phrases: Vec::new(),
        goals: Vec::new(),
    };
    for (kind, list) in [("label", &l.phrases), ("goal", &l.goal_phrases)] {
        if list.is_empty() {
            return Err(GrammarBuildError::EmptyPhrase {
                what: format!("label `{}` ({kind} phrases)", l.label),
            });
        }
        for text in list {
            let phrase = Phrase::new(text);
            if phrase.keys.is_empty() {
                return Err(GrammarBuildError::EmptyPhrase {
                    what: format!("label `{}`", l.label),
                });
            }
            let taken = earlier.iter().chain(std::iter::once(&entry)).any(|e| {
                let same = if kind == "label" {
                    &e.phrases
                } else {
                    &e.goals
                };
                same.iter().any(|p| p.keys == phrase.keys)
            });
            if taken {
                return Err(GrammarBuildError::DuplicatePhrase {
                    kind,
                    phrase: phrase.keys.join(" "),
                });
            }
            if kind == "label" {
                entry.phrases.push(phrase);
            } else {
                entry.goals.push(phrase);
            }
        }
    }
    Ok(entry)
}

/// An upper bound on the words of any accepted sentence (see parse).
fn max_tokens(robot: &Phrase, actions: &[ActionEntry], labels: &[LabelEntry]) -> usize {
    let longest = |it: &mut dyn Iterator<Item = usize>| it.max().unwrap_or(0);
    let a = longest(&mut actions.iter().map(|e| e.phrase.keys.len()));
    let l = longest(
        &mut labels
            .iter()
            .flat_map(|e| e.phrases.iter().map(|p| p.keys.len())),
    );
    let g = longest(
        &mut labels
            .iter()
            .flat_map(|e| e.goals.iter().map(|p| p.keys.len())),
    );
    8 + robot.keys.len() + MAX_LABELS * (l + 3) + a + g
}

#[cfg(test)]
mod tests;
