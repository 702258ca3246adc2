//! The box file format (TOML), its validation, and the validated model.

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde::Deserialize;
use thiserror::Error;

use super::state::{BoxState, ChangedVars, StateError, MAX_VALUES, MAX_VARIABLES};

/// The box file format version this crate reads (`format = 1`).
pub const BOX_FORMAT_VERSION: u32 = 1;

/// **\[decision\]** SGE-SPEC R10.2: default bound on rule firings within one
/// action (`max_rule_firings`), beyond which the action fails with
/// [`ActionError::RuleLoop`](super::ActionError::RuleLoop) instead of hanging.
pub const DEFAULT_MAX_RULE_FIRINGS: u32 = 64;

/// The paper's box file, embedded at build time.
pub const PAPER_BOX_TOML: &str = include_str!("../../boxes/paper.toml");

/// The second, different box (two levers, a dial, a drawer, a chime).
pub const LEVER_BOX_TOML: &str = include_str!("../../boxes/lever.toml");

// ----------------------------------------------------------------- raw format

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBox {
    #[serde(default = "default_format")]
    format: u32,
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default = "default_max_rule_firings")]
    max_rule_firings: u32,
    #[serde(default)]
    variables: Vec<RawVariable>,
    #[serde(default)]
    actions: Vec<RawAction>,
    #[serde(default)]
    rules: Vec<RawRule>,
    #[serde(default)]
    objects: Vec<RawObject>,
    #[serde(default)]
    labels: Vec<RawLabel>,
}

fn default_format() -> u32 {
    BOX_FORMAT_VERSION
}

fn default_max_rule_firings() -> u32 {
    DEFAULT_MAX_RULE_FIRINGS
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVariable {
    name: String,
    values: Vec<String>,
    initial: String,
    #[serde(default)]
    pulse: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAction {
    name: String,
    object: String,
    phrase: String,
    effect: RawEffect,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEffect {
    cycle: Option<String>,
    set: Option<BTreeMap<String, String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRule {
    name: Option<String>,
    #[serde(default)]
    when: BTreeMap<String, String>,
    #[serde(default)]
    changed: Vec<String>,
    then: BTreeMap<String, String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    name: String,
    location_mm: [f64; 3],
    #[serde(default)]
    percepts: BTreeMap<String, String>,
    #[serde(default)]
    state_percepts: BTreeMap<String, String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLabel {
    name: String,
    phrases: Option<Vec<String>>,
    goal_phrases: Option<Vec<String>>,
    #[serde(default)]
    when: BTreeMap<String, String>,
}

// -------------------------------------------------------------- validated model

/// One state variable of a box (e.g. `light` with five colours).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VariableSpec {
    /// Variable name, unique in the box.
    pub name: String,
    /// The values it can take, in file order (a `cycle` steps through them).
    pub values: Vec<String>,
    /// Index into `values` of the initial (and, for pulses, rest) value.
    pub initial: u8,
    /// A pulse returns to its initial value at the start of every action
    /// (R10.2: the song stops at the next action).
    pub pulse: bool,
}

impl VariableSpec {
    /// The initial value as text.
    pub fn initial_value(&self) -> &str {
        self.values
            .get(usize::from(self.initial))
            .map_or("", String::as_str)
    }

    /// Index of `value` in `values`.
    pub fn value_index(&self, value: &str) -> Option<u8> {
        self.values
            .iter()
            .position(|v| v == value)
            .and_then(|i| u8::try_from(i).ok())
    }
}

/// `variable = value`, by indices into the box's variables and that
/// variable's values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Binding {
    /// Index into [`BoxSpec::variables`].
    pub variable: usize,
    /// Index into that variable's `values`.
    pub value: u8,
}

/// What an action does to the box before the rules run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Effect {
    /// Step the variable to its next value, wrapping around (the button).
    Cycle {
        /// Index into [`BoxSpec::variables`].
        variable: usize,
    },
    /// Set variables to fixed values (the slider and switch moves).
    Set {
        /// The assignments, all applied at once.
        assignments: Vec<Binding>,
    },
}

/// One robot action (R10.1), e.g. `Button-Press`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ActionSpec {
    /// Action name, unique in the box; what motor commands carry.
    pub name: String,
    /// The object acted on (an [`ObjectSpec::name`]); the robot looks at it
    /// while acting (R8).
    pub object: String,
    /// The words of the action suggestion "Leo, try to `<phrase>`" (R9).
    pub phrase: String,
    /// What the action does.
    pub effect: Effect,
}

/// A rule of the box's rules table (R10.2, R10.3).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RuleSpec {
    /// Optional name, used in diagnostics.
    pub name: Option<String>,
    /// Conditions that must all hold.
    pub when: Vec<Binding>,
    /// Edge trigger: if not empty, at least one of these variables must differ
    /// from its value at the start of the action (after pulses reset).
    pub changed: ChangedVars,
    /// Assignments made when the rule fires.
    pub then: Vec<Binding>,
}

/// Where a percept's value comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PerceptSource {
    /// Always this value (e.g. `type = "button"`).
    Constant(String),
    /// The current value of this variable (index into [`BoxSpec::variables`]).
    Variable(usize),
}

/// One percept an object shows the robot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PerceptSpec {
    /// Percept name, unique within the object (e.g. `color`).
    pub name: String,
    /// Where its value comes from.
    pub source: PerceptSource,
}

/// One physical part of the box as the robot perceives it.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectSpec {
    /// Object name, unique in the box.
    pub name: String,
    /// Position in millimetres in the box frame (finite).
    pub location_mm: [f64; 3],
    /// The object's percepts, sorted by name.
    pub percepts: Vec<PerceptSpec>,
}

/// A word the teacher uses for some box states (R9 task labels).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LabelSpec {
    /// Canonical label: one lowercase word (`open`, `song`, `blue`).
    pub name: String,
    /// Words after "it's" in "Look Leo, it's `<phrase>`" (e.g. `a song`).
    pub phrases: Vec<String>,
    /// Words after "make it" in "Leo, try to make it `<phrase>`" (e.g.
    /// `play a song`).
    pub goal_phrases: Vec<String>,
    /// The states the label describes (all must hold); for simulated teachers
    /// only, never for the learner (R10.3).
    pub when: Vec<Binding>,
}

/// A validated puzzle box: state variables, actions, rules, perceivable
/// objects and the teacher's label vocabulary (SGE-SPEC R10.1–R10.3).
///
/// Built only through [`BoxSpec::from_toml_str`], [`BoxSpec::load`],
/// [`BoxSpec::paper`] or [`BoxSpec::lever`], so every index inside is valid.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSpec {
    pub(super) name: String,
    pub(super) description: String,
    pub(super) max_rule_firings: u32,
    pub(super) variables: Vec<VariableSpec>,
    pub(super) actions: Vec<ActionSpec>,
    pub(super) rules: Vec<RuleSpec>,
    pub(super) objects: Vec<ObjectSpec>,
    pub(super) labels: Vec<LabelSpec>,
}

// ------------------------------------------------------------------- errors

/// Why a box file could not be loaded.
#[derive(Debug, Error)]
pub enum BoxLoadError {
    /// The file could not be read.
    #[error("cannot read box file `{}`: {source}", .path.display())]
    Io {
        /// The path given.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not TOML, a missing key, a wrong type, or an unknown key.
    #[error(
        "box file `{origin}` is not a valid box description (see hal/boxes/README.md): {source}"
    )]
    Toml {
        /// The path, or `<string>`.
        origin: String,
        /// The TOML error, with line and column.
        source: toml::de::Error,
    },
    /// `format` is not [`BOX_FORMAT_VERSION`].
    #[error("box file format {found} is not supported; this build reads format {supported}")]
    UnsupportedFormat {
        /// The `format` in the file.
        found: u32,
        /// [`BOX_FORMAT_VERSION`].
        supported: u32,
    },
    /// A name (box, variable, value, action, object, percept, label) is empty.
    #[error("{what} has an empty name")]
    EmptyName {
        /// What it is, e.g. `variable #2`.
        what: String,
    },
    /// Two items of one kind share a name.
    #[error("duplicate {kind} `{name}`")]
    DuplicateName {
        /// `variable`, `action`, `action phrase`, `object`, `label`, …
        kind: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A variable without values.
    #[error("variable `{variable}` has no values")]
    NoValues {
        /// The variable.
        variable: String,
    },
    /// A variable lists one value twice.
    #[error("variable `{variable}` lists value `{value}` twice")]
    DuplicateValue {
        /// The variable.
        variable: String,
        /// The repeated value.
        value: String,
    },
    /// `initial` is not one of `values`.
    #[error("initial value `{initial}` of variable `{variable}` is not one of its values: {}", .values.join(", "))]
    InitialNotInValues {
        /// The variable.
        variable: String,
        /// The initial value given.
        initial: String,
        /// The variable's values.
        values: Vec<String>,
    },
    /// More variables than [`MAX_VARIABLES`].
    #[error("the box declares {count} variables; at most {max} are supported")]
    TooManyVariables {
        /// Number declared.
        count: usize,
        /// [`MAX_VARIABLES`].
        max: usize,
    },
    /// More values than [`MAX_VALUES`].
    #[error("variable `{variable}` declares {count} values; at most {max} are supported")]
    TooManyValues {
        /// The variable.
        variable: String,
        /// Number declared.
        count: usize,
        /// [`MAX_VALUES`].
        max: usize,
    },
    /// No `[[actions]]`.
    #[error("the box declares no actions; add at least one [[actions]] table")]
    NoActions,
    /// A rule, effect, object or label names an undeclared variable.
    #[error("{context}: unknown variable `{variable}`; declared variables are: {}", .known.join(", "))]
    UnknownVariable {
        /// Where, e.g. `rule #2 (lid-opens) when`.
        context: String,
        /// The name used.
        variable: String,
        /// The declared variables.
        known: Vec<String>,
    },
    /// A rule, effect or label uses a value the variable does not have.
    #[error("{context}: `{value}` is not a value of variable `{variable}`; its values are: {}", .values.join(", "))]
    UnknownValue {
        /// Where.
        context: String,
        /// The variable.
        variable: String,
        /// The value used.
        value: String,
        /// The variable's values.
        values: Vec<String>,
    },
    /// An effect with neither or both of `cycle` and `set`, or an empty `set`.
    #[error("action `{action}`: bad effect: {reason}")]
    BadEffect {
        /// The action.
        action: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// An action names an undeclared object.
    #[error("action `{action}` acts on unknown object `{object}`; declared objects are: {}", .known.join(", "))]
    UnknownObject {
        /// The action.
        action: String,
        /// The object named.
        object: String,
        /// The declared objects.
        known: Vec<String>,
    },
    /// An object declares a percept name twice (constant and state).
    #[error("object `{object}` declares percept `{percept}` twice")]
    DuplicatePercept {
        /// The object.
        object: String,
        /// The percept.
        percept: String,
    },
    /// An object location with NaN or infinity.
    #[error("object `{object}` has a non-finite location_mm")]
    NonFiniteLocation {
        /// The object.
        object: String,
    },
    /// A rule with an empty `then`.
    #[error("{rule} has an empty `then`; a rule must set at least one variable")]
    EmptyRule {
        /// The rule, e.g. `rule #3 (song-plays)`.
        rule: String,
    },
    /// `max_rule_firings = 0`.
    #[error("max_rule_firings must be at least 1")]
    ZeroRuleFirings,
    /// An action or label phrase without words.
    #[error("{what} has an empty phrase")]
    EmptyPhrase {
        /// E.g. `action Button-Press`.
        what: String,
    },
    /// A label name that is not one lowercase word.
    #[error("label `{label}` must be one lowercase word (a-z, 0-9, '-', '_')")]
    InvalidLabelName {
        /// The label.
        label: String,
    },
}

// ------------------------------------------------------------------ loading

impl BoxSpec {
    /// Parses and validates a box description (format: `hal/boxes/README.md`).
    pub fn from_toml_str(text: &str) -> Result<BoxSpec, BoxLoadError> {
        Self::from_toml_str_at(text, "<string>")
    }

    /// Reads, parses and validates a box file.
    pub fn load(path: impl AsRef<Path>) -> Result<BoxSpec, BoxLoadError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| BoxLoadError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str_at(&text, &path.display().to_string())
    }

    /// The paper's puzzle box (`hal/boxes/paper.toml`, embedded).
    pub fn paper() -> BoxSpec {
        static PAPER: OnceLock<BoxSpec> = OnceLock::new();
        PAPER
            .get_or_init(|| {
                #[allow(clippy::expect_used)] // Embedded at build time; a unit test loads it.
                BoxSpec::from_toml_str_at(PAPER_BOX_TOML, "boxes/paper.toml")
                    .expect("the embedded boxes/paper.toml is valid")
            })
            .clone()
    }

    /// The lever cabinet (`hal/boxes/lever.toml`, embedded): a box unlike the
    /// paper's, to show the learner does not know the box.
    pub fn lever() -> BoxSpec {
        static LEVER: OnceLock<BoxSpec> = OnceLock::new();
        LEVER
            .get_or_init(|| {
                #[allow(clippy::expect_used)] // Embedded at build time; a unit test loads it.
                BoxSpec::from_toml_str_at(LEVER_BOX_TOML, "boxes/lever.toml")
                    .expect("the embedded boxes/lever.toml is valid")
            })
            .clone()
    }

    fn from_toml_str_at(text: &str, origin: &str) -> Result<BoxSpec, BoxLoadError> {
        let raw: RawBox = toml::from_str(text).map_err(|source| BoxLoadError::Toml {
            origin: origin.to_string(),
            source,
        })?;
        validate(raw)
    }
}

fn validate(raw: RawBox) -> Result<BoxSpec, BoxLoadError> {
    if raw.format != BOX_FORMAT_VERSION {
        return Err(BoxLoadError::UnsupportedFormat {
            found: raw.format,
            supported: BOX_FORMAT_VERSION,
        });
    }
    non_empty(&raw.name, || "the box".to_string())?;
    if raw.max_rule_firings == 0 {
        return Err(BoxLoadError::ZeroRuleFirings);
    }

    let variables = validate_variables(raw.variables)?;
    let vars = VarTable(&variables);

    if raw.actions.is_empty() {
        return Err(BoxLoadError::NoActions);
    }
    let objects = validate_objects(raw.objects, &vars)?;
    let object_names: Vec<String> = objects.iter().map(|o| o.name.clone()).collect();
    let actions = validate_actions(raw.actions, &vars, &object_names)?;

    let mut rules = Vec::with_capacity(raw.rules.len());
    for (i, r) in raw.rules.into_iter().enumerate() {
        let ctx = match &r.name {
            Some(n) => format!("rule #{} ({n})", i + 1),
            None => format!("rule #{}", i + 1),
        };
        let when = vars.bindings(&r.when, &format!("{ctx} when"))?;
        let mut changed = ChangedVars::NONE;
        for name in &r.changed {
            changed.insert(vars.index(name, &format!("{ctx} changed"))?);
        }
        if r.then.is_empty() {
            return Err(BoxLoadError::EmptyRule { rule: ctx });
        }
        let then = vars.bindings(&r.then, &format!("{ctx} then"))?;
        rules.push(RuleSpec {
            name: r.name,
            when,
            changed,
            then,
        });
    }

    let labels = validate_labels(raw.labels, &vars)?;

    Ok(BoxSpec {
        name: raw.name,
        description: raw.description,
        max_rule_firings: raw.max_rule_firings,
        variables,
        actions,
        rules,
        objects,
        labels,
    })
}

fn non_empty(name: &str, what: impl FnOnce() -> String) -> Result<(), BoxLoadError> {
    if name.trim().is_empty() {
        Err(BoxLoadError::EmptyName { what: what() })
    } else {
        Ok(())
    }
}

/// Words of a phrase, lowercased, for duplicate detection.
fn phrase_key(phrase: &str) -> String {
    phrase
        .split(|c: char| !c.is_alphanumeric() && c != '\'')
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .collect::<Vec<_>>()
        .join(" ")
}

fn check_unique<'a>(
    seen: &mut HashSet<&'a str>,
    kind: &'static str,
    name: &'a str,
) -> Result<(), BoxLoadError> {
    if seen.insert(name) {
        Ok(())
    } else {
        Err(BoxLoadError::DuplicateName {
            kind,
            name: name.to_string(),
        })
    }
}

fn validate_variables(raw: Vec<RawVariable>) -> Result<Vec<VariableSpec>, BoxLoadError> {
    if raw.len() > MAX_VARIABLES {
        return Err(BoxLoadError::TooManyVariables {
            count: raw.len(),
            max: MAX_VARIABLES,
        });
    }
    {
        let mut seen = HashSet::new();
        for (i, v) in raw.iter().enumerate() {
            non_empty(&v.name, || format!("variable #{}", i + 1))?;
            check_unique(&mut seen, "variable", &v.name)?;
        }
    }
    let mut out = Vec::with_capacity(raw.len());
    for v in raw {
        if v.values.is_empty() {
            return Err(BoxLoadError::NoValues { variable: v.name });
        }
        if v.values.len() > MAX_VALUES {
            return Err(BoxLoadError::TooManyValues {
                variable: v.name,
                count: v.values.len(),
                max: MAX_VALUES,
            });
        }
        let mut seen = HashSet::new();
        for value in &v.values {
            non_empty(value, || format!("a value of variable `{}`", v.name))?;
            if !seen.insert(value.as_str()) {
                return Err(BoxLoadError::DuplicateValue {
                    variable: v.name.clone(),
                    value: value.clone(),
                });
            }
        }
        let Some(initial) = v
            .values
            .iter()
            .position(|x| *x == v.initial)
            .and_then(|i| u8::try_from(i).ok())
        else {
            return Err(BoxLoadError::InitialNotInValues {
                variable: v.name,
                initial: v.initial,
                values: v.values,
            });
        };
        out.push(VariableSpec {
            name: v.name,
            values: v.values,
            initial,
            pulse: v.pulse,
        });
    }
    Ok(out)
}

fn validate_objects(
    raw: Vec<RawObject>,
    vars: &VarTable<'_>,
) -> Result<Vec<ObjectSpec>, BoxLoadError> {
    let mut seen = HashSet::new();
    for (i, o) in raw.iter().enumerate() {
        non_empty(&o.name, || format!("object #{}", i + 1))?;
        check_unique(&mut seen, "object", &o.name)?;
    }
    let mut out = Vec::with_capacity(raw.len());
    for o in raw {
        if !o.location_mm.iter().all(|x| x.is_finite()) {
            return Err(BoxLoadError::NonFiniteLocation { object: o.name });
        }
        let mut percepts = Vec::with_capacity(o.percepts.len() + o.state_percepts.len());
        for (name, value) in o.percepts {
            non_empty(&name, || format!("a percept of object `{}`", o.name))?;
            percepts.push(PerceptSpec {
                name,
                source: PerceptSource::Constant(value),
            });
        }
        for (name, variable) in o.state_percepts {
            non_empty(&name, || format!("a state percept of object `{}`", o.name))?;
            if percepts.iter().any(|p| p.name == name) {
                return Err(BoxLoadError::DuplicatePercept {
                    object: o.name,
                    percept: name,
                });
            }
            let ctx = format!("object `{}` state percept `{name}`", o.name);
            let index = vars.index(&variable, &ctx)?;
            percepts.push(PerceptSpec {
                name,
                source: PerceptSource::Variable(index),
            });
        }
        percepts.sort_by(|a, b| a.name.cmp(&b.name));
        out.push(ObjectSpec {
            name: o.name,
            location_mm: o.location_mm,
            percepts,
        });
    }
    // Observations come out in this (deterministic) order.
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

fn validate_actions(
    raw: Vec<RawAction>,
    vars: &VarTable<'_>,
    objects: &[String],
) -> Result<Vec<ActionSpec>, BoxLoadError> {
    let mut names = HashSet::new();
    let mut phrases = HashSet::new();
    let keys: Vec<String> = raw.iter().map(|a| phrase_key(&a.phrase)).collect();
    for (i, (a, key)) in raw.iter().zip(&keys).enumerate() {
        non_empty(&a.name, || format!("action #{}", i + 1))?;
        check_unique(&mut names, "action", &a.name)?;
        if key.is_empty() {
            return Err(BoxLoadError::EmptyPhrase {
                what: format!("action `{}`", a.name),
            });
        }
        check_unique(&mut phrases, "action phrase", key)?;
    }
    let mut out = Vec::with_capacity(raw.len());
    for a in raw {
        if !objects.contains(&a.object) {
            return Err(BoxLoadError::UnknownObject {
                action: a.name,
                object: a.object,
                known: objects.to_vec(),
            });
        }
        let effect = match (a.effect.cycle, a.effect.set) {
            (Some(var), None) => Effect::Cycle {
                variable: vars.index(&var, &format!("action `{}` effect cycle", a.name))?,
            },
            (None, Some(set)) => {
                if set.is_empty() {
                    return Err(BoxLoadError::BadEffect {
                        action: a.name,
                        reason: "`set` is empty; it must set at least one variable",
                    });
                }
                Effect::Set {
                    assignments: vars.bindings(&set, &format!("action `{}` effect set", a.name))?,
                }
            }
            (Some(_), Some(_)) => {
                return Err(BoxLoadError::BadEffect {
                    action: a.name,
                    reason: "give either `cycle` or `set`, not both",
                })
            }
            (None, None) => {
                return Err(BoxLoadError::BadEffect {
                    action: a.name,
                    reason:
                        "missing `cycle = \"<variable>\"` or `set = { <variable> = \"<value>\" }`",
                })
            }
        };
        out.push(ActionSpec {
            name: a.name,
            object: a.object,
            phrase: a.phrase,
            effect,
        });
    }
    Ok(out)
}

fn validate_labels(
    raw: Vec<RawLabel>,
    vars: &VarTable<'_>,
) -> Result<Vec<LabelSpec>, BoxLoadError> {
    let mut names = HashSet::new();
    let mut out = Vec::with_capacity(raw.len());
    for l in &raw {
        check_unique(&mut names, "label", &l.name)?;
    }
    let mut label_phrases = HashSet::new();
    let mut goal_phrases = HashSet::new();
    for l in raw {
        let valid = !l.name.is_empty()
            && l.name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_');
        if !valid {
            return Err(BoxLoadError::InvalidLabelName { label: l.name });
        }
        let phrases = l.phrases.unwrap_or_else(|| vec![l.name.clone()]);
        let goals = l.goal_phrases.unwrap_or_else(|| phrases.clone());
        for (list, seen, kind) in [
            (&phrases, &mut label_phrases, "label phrase"),
            (&goals, &mut goal_phrases, "label goal phrase"),
        ] {
            if list.is_empty() {
                return Err(BoxLoadError::EmptyPhrase {
                    what: format!("label `{}` ({kind}s)", l.name),
                });
            }
            for p in list {
                let key = phrase_key(p);
                if key.is_empty() {
                    return Err(BoxLoadError::EmptyPhrase {
                        what: format!("label `{}`", l.name),
                    });
                }
                if !seen.insert(key.clone()) {
                    return Err(BoxLoadError::DuplicateName { kind, name: key });
                }
            }
        }
        let when = vars.bindings(&l.when, &format!("label `{}` when", l.name))?;
        out.push(LabelSpec {
            name: l.name,
            phrases,
            goal_phrases: goals,
            when,
        });
    }
    Ok(out)
}

/// Name → index look-ups over validated variables, with load errors.
struct VarTable<'a>(&'a [VariableSpec]);

impl VarTable<'_> {
    fn known(&self) -> Vec<String> {
        self.0.iter().map(|v| v.name.clone()).collect()
    }

    fn index(&self, name: &str, context: &str) -> Result<usize, BoxLoadError> {
        self.0
            .iter()
            .position(|v| v.name == name)
            .ok_or_else(|| BoxLoadError::UnknownVariable {
                context: context.to_string(),
                variable: name.to_string(),
                known: self.known(),
            })
    }

    fn bindings(
        &self,
        map: &BTreeMap<String, String>,
        context: &str,
    ) -> Result<Vec<Binding>, BoxLoadError> {
        let mut out = Vec::with_capacity(map.len());
        for (var, value) in map {
            let variable = self.index(var, context)?;
            let spec = &self.0[variable];
            let Some(value) = spec.value_index(value) else {
                return Err(BoxLoadError::UnknownValue {
                    context: context.to_string(),
                    variable: var.clone(),
                    value: value.clone(),
                    values: spec.values.clone(),
                });
            };
            out.push(Binding { variable, value });
        }
        Ok(out)
    }
}

// ---------------------------------------------------------------- accessors

impl BoxSpec {
    /// The box's name (`name` in the file).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The free-text description (may be empty).
    pub fn description(&self) -> &str {
        &self.description
    }

    /// Bound on rule firings within one action ([`DEFAULT_MAX_RULE_FIRINGS`]
    /// unless the file sets `max_rule_firings`).
    pub fn max_rule_firings(&self) -> u32 {
        self.max_rule_firings
    }

    /// State variables, in file order (the order of [`BoxState`] indices).
    pub fn variables(&self) -> &[VariableSpec] {
        &self.variables
    }

    /// The robot's actions, in file order (the order of action indices).
    pub fn actions(&self) -> &[ActionSpec] {
        &self.actions
    }

    /// The rules table, in file order (the order they are tried in).
    pub fn rules(&self) -> &[RuleSpec] {
        &self.rules
    }

    /// Perceivable objects, sorted by name.
    pub fn objects(&self) -> &[ObjectSpec] {
        &self.objects
    }

    /// The teacher's label vocabulary, in file order.
    pub fn labels(&self) -> &[LabelSpec] {
        &self.labels
    }

    /// Index of the action named `name`.
    pub fn action_index(&self, name: &str) -> Option<usize> {
        self.actions.iter().position(|a| a.name == name)
    }

    /// Index of the variable named `name`.
    pub fn variable_index(&self, name: &str) -> Option<usize> {
        self.variables.iter().position(|v| v.name == name)
    }

    /// The label named `name`.
    pub fn label(&self, name: &str) -> Option<&LabelSpec> {
        self.labels.iter().find(|l| l.name == name)
    }

    /// The initial state (R10.2: white, switch right, slider right, lid
    /// closed, silent for the paper's box).
    pub fn initial_state(&self) -> BoxState {
        let mut s = self.blank_state();
        for (i, v) in self.variables.iter().enumerate() {
            s.set(i, v.initial);
        }
        s
    }

    fn blank_state(&self) -> BoxState {
        // Validation bounds the variable count by MAX_VARIABLES.
        BoxState::zeroed(self.variables.len())
    }

    /// Checks that `state` belongs to this box (length and value ranges).
    pub fn check_state(&self, state: &BoxState) -> Result<(), StateError> {
        if state.len() != self.variables.len() {
            return Err(StateError::WrongLength {
                box_name: self.name.clone(),
                expected: self.variables.len(),
                got: state.len(),
            });
        }
        for (v, &index) in self.variables.iter().zip(state.as_slice()) {
            if usize::from(index) >= v.values.len() {
                return Err(StateError::ValueOutOfRange {
                    variable: v.name.clone(),
                    index,
                    count: v.values.len(),
                });
            }
        }
        Ok(())
    }

    /// The value of variable `variable` in `state`, as text.
    pub fn value_of<'a>(&'a self, state: &BoxState, variable: &str) -> Option<&'a str> {
        let i = self.variable_index(variable)?;
        self.value_at(state, i)
    }

    /// The value of variable index `variable` in `state`, as text.
    pub fn value_at<'a>(&'a self, state: &BoxState, variable: usize) -> Option<&'a str> {
        let v = self.variables.get(variable)?;
        let index = state.get(variable)?;
        v.values.get(usize::from(index)).map(String::as_str)
    }

    /// `state` as `(variable, value)` pairs in variable order.
    pub fn state_to_map(&self, state: &BoxState) -> BTreeMap<String, String> {
        (0..self.variables.len())
            .filter_map(|i| {
                let value = self.value_at(state, i)?;
                Some((self.variables[i].name.clone(), value.to_string()))
            })
            .collect()
    }

    /// A state from readable `variable → value` pairs; variables not given
    /// take their initial values.
    pub fn state_from_map<K, V>(
        &self,
        pairs: impl IntoIterator<Item = (K, V)>,
    ) -> Result<BoxState, StateError>
    where
        K: AsRef<str>,
        V: AsRef<str>,
    {
        let mut s = self.initial_state();
        for (k, v) in pairs {
            let (k, v) = (k.as_ref(), v.as_ref());
            let Some(i) = self.variable_index(k) else {
                return Err(StateError::UnknownVariable {
                    variable: k.to_string(),
                    known: self.variables.iter().map(|x| x.name.clone()).collect(),
                });
            };
            let spec = &self.variables[i];
            let Some(value) = spec.value_index(v) else {
                return Err(StateError::UnknownValue {
                    variable: k.to_string(),
                    value: v.to_string(),
                    values: spec.values.clone(),
                });
            };
            s.set(i, value);
        }
        Ok(s)
    }

    /// `state` as one line, `switch=right slider=right light=white …`.
    pub fn describe(&self, state: &BoxState) -> String {
        (0..self.variables.len())
            .map(|i| {
                format!(
                    "{}={}",
                    self.variables[i].name,
                    self.value_at(state, i).unwrap_or("?")
                )
            })
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// Names of the variables in `changed`.
    pub fn changed_names(&self, changed: ChangedVars) -> Vec<&str> {
        changed
            .iter()
            .filter_map(|i| self.variables.get(i).map(|v| v.name.as_str()))
            .collect()
    }

    /// Whether label `label`'s `when` holds in `state` (`None`: no such
    /// label). For simulated teachers; the learner never sees this (R10.3).
    pub fn label_holds(&self, label: &str, state: &BoxState) -> Option<bool> {
        let l = self.label(label)?;
        Some(bindings_hold(&l.when, state))
    }

    /// The labels whose `when` holds in `state`, in file order.
    pub fn labels_holding(&self, state: &BoxState) -> Vec<&str> {
        self.labels
            .iter()
            .filter(|l| bindings_hold(&l.when, state))
            .map(|l| l.name.as_str())
            .collect()
    }

    /// A goal test over states, `variable = value` for every pair, e.g. for
    /// [`BoxSpec::shortest_path`](Self::shortest_path).
    pub fn matcher<K, V>(
        &self,
        pairs: impl IntoIterator<Item = (K, V)>,
    ) -> Result<StateMatcher, StateError>
    where
        K: AsRef<str>,
        V: AsRef<str>,
    {
        let mut bindings = Vec::new();
        for (k, v) in pairs {
            let (k, v) = (k.as_ref(), v.as_ref());
            let Some(variable) = self.variable_index(k) else {
                return Err(StateError::UnknownVariable {
                    variable: k.to_string(),
                    known: self.variables.iter().map(|x| x.name.clone()).collect(),
                });
            };
            let spec = &self.variables[variable];
            let Some(value) = spec.value_index(v) else {
                return Err(StateError::UnknownValue {
                    variable: k.to_string(),
                    value: v.to_string(),
                    values: spec.values.clone(),
                });
            };
            bindings.push(Binding { variable, value });
        }
        Ok(StateMatcher { bindings })
    }
}

pub(super) fn bindings_hold(bindings: &[Binding], state: &BoxState) -> bool {
    bindings
        .iter()
        .all(|b| state.get(b.variable) == Some(b.value))
}

/// A conjunction of `variable = value` conditions, built by
/// [`BoxSpec::matcher`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StateMatcher {
    bindings: Vec<Binding>,
}

impl StateMatcher {
    /// Whether every condition holds in `state`.
    pub fn matches(&self, state: &BoxState) -> bool {
        bindings_hold(&self.bindings, state)
    }

    /// The conditions.
    pub fn bindings(&self) -> &[Binding] {
        &self.bindings
    }
}
