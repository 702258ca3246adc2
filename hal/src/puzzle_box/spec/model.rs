//! The validated model of a box: variables, actions, rules, objects and
//! labels by index, with look-ups and state conversions.

use std::collections::BTreeMap;

use super::super::state::{BoxState, ChangedVars, StateError};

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
    pub(in crate::puzzle_box) name: String,
    pub(in crate::puzzle_box) description: String,
    pub(in crate::puzzle_box) max_rule_firings: u32,
    pub(in crate::puzzle_box) variables: Vec<VariableSpec>,
    pub(in crate::puzzle_box) actions: Vec<ActionSpec>,
    pub(in crate::puzzle_box) rules: Vec<RuleSpec>,
    pub(in crate::puzzle_box) objects: Vec<ObjectSpec>,
    pub(in crate::puzzle_box) labels: Vec<LabelSpec>,
}

impl BoxSpec {
    /// The box's name (`name` in the file).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The free-text description (may be empty).
    pub fn description(&self) -> &str {
        &self.description
    }

    /// Bound on rule firings within one action ([`DEFAULT_MAX_RULE_FIRINGS`](super::DEFAULT_MAX_RULE_FIRINGS)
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

pub(in crate::puzzle_box) fn bindings_hold(bindings: &[Binding], state: &BoxState) -> bool {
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
