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

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::puzzle_box::BoxSpec;

/// The paper's robot name, used by [`Grammar::paper`].
pub const DEFAULT_ROBOT_NAME: &str = "Leo";

/// **\[decision\]** Most labels in one "it's X, and it's Y" utterance (R9.3).
pub const MAX_LABELS: usize = 4;

/// **\[decision\]** Longest excerpt of the input kept in a [`ParseError`], in
/// characters (a 10 kB garbage string does not become a 10 kB log line).
pub const MAX_ERROR_TEXT_CHARS: usize = 200;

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
    /// labels (one, or up to [`MAX_LABELS`], R9.3).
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
        /// The input, cut to [`MAX_ERROR_TEXT_CHARS`] characters.
        text: String,
    },
    /// A task label with more than [`MAX_LABELS`] labels.
    #[error("too many labels ({count}) in \"{text}\"; at most {max} per utterance")]
    TooManyLabels {
        /// The input, cut to [`MAX_ERROR_TEXT_CHARS`] characters.
        text: String,
        /// Labels said.
        count: usize,
        /// [`MAX_LABELS`].
        max: usize,
    },
}

/// Why a [`Grammar`] could not be built from its data.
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

enum Miss {
    NoMatch,
    TooManyLabels(usize),
}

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
                    let taken = label_entries
                        .iter()
                        .chain(std::iter::once(&entry))
                        .any(|e| {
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
            label_entries.push(entry);
        }

        let longest = |it: &mut dyn Iterator<Item = usize>| it.max().unwrap_or(0);
        let a = longest(&mut action_entries.iter().map(|e| e.phrase.keys.len()));
        let l = longest(
            &mut label_entries
                .iter()
                .flat_map(|e| e.phrases.iter().map(|p| p.keys.len())),
        );
        let g = longest(
            &mut label_entries
                .iter()
                .flat_map(|e| e.goals.iter().map(|p| p.keys.len())),
        );
        // An upper bound on the words of any accepted sentence (see parse).
        let max_tokens = 8 + robot.keys.len() + MAX_LABELS * (l + 3) + a + g;

        let grammar = Grammar {
            robot,
            actions: action_entries,
            labels: label_entries,
            max_tokens,
        };
        for s in grammar.sentences() {
            match grammar.parse(&s.text) {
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
        Ok(grammar)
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

    /// Parses one utterance's text. Never panics; every failure is a
    /// [`ParseError`] (R9.1).
    pub fn parse(&self, text: &str) -> Result<Utterance, ParseError> {
        let tokens = tokens(text);
        if tokens.is_empty() {
            return Err(ParseError::Empty);
        }
        let result = if tokens.len() > self.max_tokens {
            Err(Miss::NoMatch)
        } else {
            let t: Vec<&str> = tokens.iter().map(String::as_str).collect();
            self.parse_tokens(&t)
        };
        result.map_err(|miss| {
            let error = match miss {
                Miss::NoMatch => ParseError::DidNotParse {
                    text: excerpt(text),
                },
                Miss::TooManyLabels(count) => ParseError::TooManyLabels {
                    text: excerpt(text),
                    count,
                    max: MAX_LABELS,
                },
            };
            tracing::debug!(%error, "utterance not in grammar");
            error
        })
    }

    /// Parses raw bytes (e.g. a recognizer's output read from a pipe);
    /// invalid UTF-8 becomes U+FFFD, which separates words like punctuation,
    /// then the text is parsed as usual.
    pub fn parse_bytes(&self, bytes: &[u8]) -> Result<Utterance, ParseError> {
        self.parse(&String::from_utf8_lossy(bytes))
    }

    fn parse_tokens(&self, t: &[&str]) -> Result<Utterance, Miss> {
        let robot = &self.robot.keys;
        // Feedback.
        if strip(t, &["good"])
            .and_then(|r| strip(r, robot))
            .is_some_and(<[&str]>::is_empty)
        {
            return Ok(Utterance::Feedback(Feedback::Positive));
        }
        if POSITIVE.contains(&t) {
            return Ok(Utterance::Feedback(Feedback::Positive));
        }
        if NEGATIVE.contains(&t) {
            return Ok(Utterance::Feedback(Feedback::Negative));
        }
        // Task label: look [<robot>] <its> <label> ...
        if let Some(r) = strip(t, &["look"]) {
            let r = strip(r, robot).unwrap_or(r);
            return self
                .label_list(r)
                .map(|labels| Utterance::TaskLabel { labels });
        }
        let after_robot = strip(t, robot).unwrap_or(t);
        // Action suggestion and task test: [<robot>] try to ...
        if let Some(r) = strip(after_robot, &TRY_TO) {
            if let Some(goal) = strip(r, &MAKE_IT).and_then(|g| self.goal_exact(g)) {
                return Ok(Utterance::TaskTest { label: goal });
            }
            return self
                .actions
                .iter()
                .find(|e| eq(r, &e.phrase.keys))
                .map(|e| Utterance::ActionSuggestion {
                    action: e.action.clone(),
                })
                .ok_or(Miss::NoMatch);
        }
        // Query: [<robot>] is it <label>
        if let Some(r) = strip(after_robot, &IS_IT) {
            return self
                .label_exact(r)
                .map(|label| Utterance::Query { label })
                .ok_or(Miss::NoMatch);
        }
        // Pre-label: <robot> and "now", each at most once, in either order,
        // then let's make it <goal>.
        let mut r = t;
        let (mut had_robot, mut had_now) = (false, false);
        loop {
            if !had_robot {
                if let Some(x) = strip(r, robot) {
                    r = x;
                    had_robot = true;
                    continue;
                }
            }
            if !had_now {
                if let Some(x) = strip(r, &["now"]) {
                    r = x;
                    had_now = true;
                    continue;
                }
            }
            break;
        }
        if let Some(g) = strip(r, &LETS_MAKE_IT).or_else(|| strip(r, &LET_US_MAKE_IT)) {
            return self
                .goal_exact(g)
                .map(|label| Utterance::PreLabel { label })
                .ok_or(Miss::NoMatch);
        }
        Err(Miss::NoMatch)
    }

    /// `<its> <label> ( (and [<its>] | <its>) <label> )*`, at most
    /// [`MAX_LABELS`] labels.
    fn label_list(&self, r: &[&str]) -> Result<Vec<String>, Miss> {
        let mut r = strip_its(r).ok_or(Miss::NoMatch)?;
        let mut labels: Vec<String> = Vec::new();
        let mut count = 0;
        loop {
            let (label, rest) = self.label_prefix(r).ok_or(Miss::NoMatch)?;
            count += 1;
            if !labels.iter().any(|l| l == label) {
                labels.push(label.to_string());
            }
            r = rest;
            if r.is_empty() {
                break;
            }
            let mut separated = false;
            if let Some(x) = strip(r, &["and"]) {
                r = x;
                separated = true;
            }
            if let Some(x) = strip_its(r) {
                r = x;
                separated = true;
            }
            if !separated {
                return Err(Miss::NoMatch);
            }
        }
        if count > MAX_LABELS {
            return Err(Miss::TooManyLabels(count));
        }
        Ok(labels)
    }

    /// The label whose (it's-)phrase is the longest prefix of `r`.
    fn label_prefix<'a, 'b>(&self, r: &'a [&'b str]) -> Option<(&str, &'a [&'b str])> {
        self.labels
            .iter()
            .flat_map(|e| e.phrases.iter().map(move |p| (e, p)))
            .filter_map(|(e, p)| {
                strip(r, &p.keys).map(|rest| (e.label.as_str(), p.keys.len(), rest))
            })
            .max_by_key(|(_, len, _)| *len)
            .map(|(label, _, rest)| (label, rest))
    }

    fn label_exact(&self, r: &[&str]) -> Option<String> {
        self.labels
            .iter()
            .find(|e| e.phrases.iter().any(|p| eq(r, &p.keys)))
            .map(|e| e.label.clone())
    }

    fn goal_exact(&self, r: &[&str]) -> Option<String> {
        self.labels
            .iter()
            .find(|e| e.goals.iter().any(|p| eq(r, &p.keys)))
            .map(|e| e.label.clone())
    }

    /// Every canonical sentence of the grammar with its act: each action
    /// phrase, label phrase and goal phrase in each template, the five
    /// feedback sentences, and every ordered pair of distinct labels in both
    /// multi-label forms. (Optional words, "it is" for "it's", and lists of 3–4
    /// labels are accepted by [`parse`](Self::parse) too but not enumerated.)
    pub fn sentences(&self) -> Vec<Sentence> {
        let robot = &self.robot.text;
        let mut out = Vec::new();
        let mut add = |text: String, utterance: Utterance| out.push(Sentence { text, utterance });
        for e in &self.actions {
            add(
                format!("{robot}, try to {}", e.phrase.text),
                Utterance::ActionSuggestion {
                    action: e.action.clone(),
                },
            );
        }
        for e in &self.labels {
            for p in &e.phrases {
                add(
                    format!("Look {robot}, it's {}", p.text),
                    Utterance::TaskLabel {
                        labels: vec![e.label.clone()],
                    },
                );
            }
        }
        for e in &self.labels {
            for g in &e.goals {
                add(
                    format!("{robot}, try to make it {}", g.text),
                    Utterance::TaskTest {
                        label: e.label.clone(),
                    },
                );
            }
        }
        let positive = Utterance::Feedback(Feedback::Positive);
        let negative = Utterance::Feedback(Feedback::Negative);
        add(format!("Good {robot}"), positive.clone());
        add("Good job".into(), positive.clone());
        add("Well done".into(), positive);
        add("No".into(), negative.clone());
        add("Not quite".into(), negative);
        for e in &self.labels {
            for g in &e.goals {
                let u = Utterance::PreLabel {
                    label: e.label.clone(),
                };
                add(format!("{robot}, let's make it {}", g.text), u.clone());
                add(format!("Now let's make it {}", g.text), u);
            }
        }
        for e in &self.labels {
            for p in &e.phrases {
                add(
                    format!("{robot}, is it {}?", p.text),
                    Utterance::Query {
                        label: e.label.clone(),
                    },
                );
            }
        }
        for a in &self.labels {
            for b in &self.labels {
                if a.label == b.label {
                    continue;
                }
                let (Some(pa), Some(pb)) = (a.phrases.first(), b.phrases.first()) else {
                    continue;
                };
                let u = Utterance::TaskLabel {
                    labels: vec![a.label.clone(), b.label.clone()],
                };
                add(
                    format!("Look {robot}, it's {}, and it's {}", pa.text, pb.text),
                    u.clone(),
                );
                add(format!("Look {robot}, it's {} and {}", pa.text, pb.text), u);
            }
        }
        out
    }

    /// The canonical sentence for an act (what a simulated teacher says), or
    /// `None` when the act is not speech ([`Utterance::Point`]) or names an
    /// action or label this grammar does not have.
    pub fn render(&self, utterance: &Utterance) -> Option<String> {
        let robot = &self.robot.text;
        let label_phrase = |label: &str| {
            self.labels
                .iter()
                .find(|e| e.label == label)
                .and_then(|e| e.phrases.first())
                .map(|p| p.text.as_str())
        };
        let goal_phrase = |label: &str| {
            self.labels
                .iter()
                .find(|e| e.label == label)
                .and_then(|e| e.goals.first())
                .map(|p| p.text.as_str())
        };
        match utterance {
            Utterance::ActionSuggestion { action } => self
                .actions
                .iter()
                .find(|e| e.action == *action)
                .map(|e| format!("{robot}, try to {}", e.phrase.text)),
            Utterance::TaskLabel { labels } => {
                if labels.is_empty() || labels.len() > MAX_LABELS {
                    return None;
                }
                let phrases: Option<Vec<&str>> = labels.iter().map(|l| label_phrase(l)).collect();
                Some(format!(
                    "Look {robot}, it's {}",
                    phrases?.join(", and it's ")
                ))
            }
            Utterance::TaskTest { label } => {
                goal_phrase(label).map(|g| format!("{robot}, try to make it {g}"))
            }
            Utterance::PreLabel { label } => {
                goal_phrase(label).map(|g| format!("{robot}, let's make it {g}"))
            }
            Utterance::Query { label } => {
                label_phrase(label).map(|p| format!("{robot}, is it {p}?"))
            }
            Utterance::Feedback(Feedback::Positive) => Some(format!("Good {robot}")),
            Utterance::Feedback(Feedback::Negative) => Some("No".to_string()),
            Utterance::Point { .. } => None,
        }
    }

    /// The same language as a JSGF grammar (`#JSGF V1.0; grammar sge;
    /// public <utterance> = …;`), generated from this grammar's data, words
    /// lowercase, for constraining a speech recognizer (CMU Sphinx).
    pub fn to_jsgf(&self) -> String {
        fn alternatives<'a>(items: impl Iterator<Item = &'a Phrase>) -> String {
            let mut seen: Vec<String> = Vec::new();
            for p in items {
                let s = p.jsgf();
                if !seen.contains(&s) {
                    seen.push(s);
                }
            }
            if seen.is_empty() {
                "<VOID>".to_string()
            } else {
                seen.join(" | ")
            }
        }
        let actions = alternatives(self.actions.iter().map(|e| &e.phrase));
        let labels = alternatives(self.labels.iter().flat_map(|e| e.phrases.iter()));
        let goals = alternatives(self.labels.iter().flat_map(|e| e.goals.iter()));
        let robot = self.robot.jsgf();
        let mut more = String::new();
        for _ in 1..MAX_LABELS {
            more = if more.is_empty() {
                "[<more_label>]".to_string()
            } else {
                format!("[<more_label> {more}]")
            };
        }
        format!(
            "#JSGF V1.0;\n\
             \n\
             grammar sge;\n\
             \n\
             // Generated by sge_hal::speech::grammar::Grammar::to_jsgf (SGE-SPEC R9).\n\
             \n\
             public <utterance> = <action_suggestion> | <task_label> | <task_test> | <pre_label> | <query> | <feedback>;\n\
             \n\
             <robot> = {robot};\n\
             <its> = it's | its | it is;\n\
             <action> = {actions};\n\
             <label> = {labels};\n\
             <goal> = {goals};\n\
             <action_suggestion> = [<robot>] try to <action>;\n\
             <task_label> = look [<robot>] <its> <label> {more};\n\
             <more_label> = (and [<its>] | <its>) <label>;\n\
             <task_test> = [<robot>] try to make it <goal>;\n\
             <pre_label> = [<robot>] <lets> make it <goal> | [<robot>] now <lets> make it <goal> | now <robot> <lets> make it <goal>;\n\
             <lets> = let's | let us;\n\
             <query> = [<robot>] is it <label>;\n\
             <feedback> = good <robot> | good job | well done | no | not quite;\n"
        )
    }
}

/// Lowercase words of `text`: letters and digits; apostrophes inside a word
/// are kept (JSGF form, `it's`); everything else separates words.
fn words(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut current = String::new();
    let mut flush = |current: &mut String| {
        let w = current.trim_end_matches('\'');
        if !w.is_empty() {
            out.push(w.to_string());
        }
        current.clear();
    };
    for c in text.chars() {
        if c.is_alphanumeric() {
            current.extend(c.to_lowercase());
        } else if is_apostrophe(c) {
            if !current.is_empty() {
                current.push('\'');
            }
        } else {
            flush(&mut current);
        }
    }
    flush(&mut current);
    out
}

fn is_apostrophe(c: char) -> bool {
    matches!(c, '\'' | '\u{2019}' | '\u{2018}' | '\u{02bc}' | '`')
}

/// The match key of a word: without apostrophes (`it's` → `its`).
fn key(word: &str) -> String {
    word.chars().filter(|&c| c != '\'').collect()
}

/// Match keys of `text`.
fn tokens(text: &str) -> Vec<String> {
    words(text).iter().map(|w| key(w)).collect()
}

fn eq<P: AsRef<str>>(t: &[&str], pattern: &[P]) -> bool {
    t.len() == pattern.len() && t.iter().zip(pattern).all(|(a, b)| *a == b.as_ref())
}

fn strip<'a, 'b, P: AsRef<str>>(t: &'a [&'b str], prefix: &[P]) -> Option<&'a [&'b str]> {
    if t.len() >= prefix.len() && eq(&t[..prefix.len()], prefix) {
        Some(&t[prefix.len()..])
    } else {
        None
    }
}

fn strip_its<'a, 'b>(t: &'a [&'b str]) -> Option<&'a [&'b str]> {
    strip(t, &["its"]).or_else(|| strip(t, &["it", "is"]))
}

fn excerpt(text: &str) -> String {
    let mut chars = text.chars();
    let head: String = chars.by_ref().take(MAX_ERROR_TEXT_CHARS).collect();
    if chars.next().is_some() {
        format!("{head}…")
    } else {
        head
    }
}

#[cfg(test)]
mod tests;
