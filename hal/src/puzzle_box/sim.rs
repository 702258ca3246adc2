//! The box's transition function, the simulator and observations (planning
//! over the transition function: `plan`).

use thiserror::Error;

use super::spec::{bindings_hold, BoxSpec, Effect, PerceptSource, RuleSpec};
use super::state::{BoxState, ChangedVars, StateError};

/// Why an action could not be carried out.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ActionError {
    /// No action of that name.
    #[error("unknown action `{name}`; the box's actions are: {}", .known.join(", "))]
    UnknownAction {
        /// The name given.
        name: String,
        /// The box's action names.
        known: Vec<String>,
    },
    /// An action index past the end of the action list.
    #[error("action index {index} is out of range; the box has {count} actions")]
    UnknownActionIndex {
        /// The index given.
        index: usize,
        /// Number of actions.
        count: usize,
    },
    /// The rules kept firing: the box file has rules that undo each other.
    #[error("action `{action}`: the rules fired more than {bound} times without settling (rules that undo each other?); last rule fired: {last_rule}")]
    RuleLoop {
        /// The action being applied.
        action: String,
        /// The box's `max_rule_firings`.
        bound: u32,
        /// The last rule that fired.
        last_rule: String,
    },
    /// The state given to [`BoxSpec::step`] does not belong to this box.
    #[error("invalid state: {0}")]
    InvalidState(#[from] StateError),
}

/// What one action did (R10.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ActionOutcome {
    /// Index of the action applied (into [`BoxSpec::actions`]).
    pub action: usize,
    /// The state before the action.
    pub before: BoxState,
    /// The state after the action and all rule firings.
    pub after: BoxState,
    /// The variables whose value differs between `before` and `after`
    /// (including a pulse returning to rest). Empty for an action that changed
    /// nothing — which is still an action and an experience (R10.2).
    pub changed: ChangedVars,
}

impl ActionOutcome {
    /// `true` when the action changed at least one variable.
    pub fn changed_anything(&self) -> bool {
        !self.changed.is_empty()
    }
}

impl BoxSpec {
    /// The pure transition function: the state after action `action` from
    /// `state`, and the variables that changed. Does not mutate anything;
    /// planners and the simulator share it.
    ///
    /// Semantics (R10.2, **\[decision\]**s documented in `hal/boxes/README.md`):
    /// 1. pulse variables return to their initial value;
    /// 2. the action's effect is applied;
    /// 3. rules are tried in file order; the first that fires (its `when`
    ///    holds, its `changed` trigger holds, and its `then` would change
    ///    something) is applied and the scan restarts from the first rule;
    ///    this ends when no rule fires, or fails with
    ///    [`ActionError::RuleLoop`] after `max_rule_firings` firings.
    pub fn step(
        &self,
        state: &BoxState,
        action: usize,
    ) -> Result<(BoxState, ChangedVars), ActionError> {
        self.check_state(state)?;
        let spec = self
            .actions
            .get(action)
            .ok_or(ActionError::UnknownActionIndex {
                index: action,
                count: self.actions.len(),
            })?;
        let before = *state;
        let mut s = before;
        for (i, v) in self.variables.iter().enumerate() {
            if v.pulse {
                s.set(i, v.initial);
            }
        }
        let start = s;
        match &spec.effect {
            Effect::Cycle { variable } => {
                let count = self.variables[*variable].values.len();
                let current = usize::from(s.get(*variable).unwrap_or(0));
                // `count` ≤ MAX_VALUES, so the next index fits in u8.
                s.set(*variable, ((current + 1) % count) as u8);
            }
            Effect::Set { assignments } => {
                for b in assignments {
                    s.set(b.variable, b.value);
                }
            }
        }
        let mut firings = 0u32;
        'settle: loop {
            for rule in &self.rules {
                if rule_fires(rule, &s, &start) {
                    firings += 1;
                    if firings > self.max_rule_firings {
                        let error = ActionError::RuleLoop {
                            action: spec.name.clone(),
                            bound: self.max_rule_firings,
                            last_rule: rule.name.clone().unwrap_or_else(|| "(unnamed)".into()),
                        };
                        tracing::warn!(box_name = %self.name, %error, "box rules do not settle");
                        return Err(error);
                    }
                    for b in &rule.then {
                        s.set(b.variable, b.value);
                    }
                    continue 'settle;
                }
            }
            break;
        }
        Ok((s, s.diff(&before)))
    }
}

fn rule_fires(rule: &RuleSpec, s: &BoxState, start: &BoxState) -> bool {
    bindings_hold(&rule.when, s)
        && (rule.changed.is_empty() || rule.changed.intersects(s.diff(start)))
        && rule.then.iter().any(|b| s.get(b.variable) != Some(b.value))
}

/// What the robot perceives of one object of the box.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObjectObservation {
    /// The object's name.
    pub object: String,
    /// Its position in millimetres in the box frame.
    pub location_mm: [f64; 3],
    /// `(percept, value)` pairs sorted by percept: the constant percepts and
    /// the state percepts with the current values.
    pub percepts: Vec<(String, String)>,
}

impl ObjectObservation {
    /// The value of percept `name`.
    pub fn percept(&self, name: &str) -> Option<&str> {
        self.percepts
            .iter()
            .find(|(p, _)| p == name)
            .map(|(_, v)| v.as_str())
    }
}

/// The simulated puzzle box: a [`BoxSpec`] plus its current state.
#[derive(Debug, Clone)]
pub struct PuzzleBox {
    spec: BoxSpec,
    state: BoxState,
    actions_taken: u64,
    placement_mm: [f64; 3],
}

impl PuzzleBox {
    /// A box in its initial state.
    pub fn new(spec: BoxSpec) -> PuzzleBox {
        let state = spec.initial_state();
        PuzzleBox {
            spec,
            state,
            actions_taken: 0,
            placement_mm: [0.0; 3],
        }
    }

    /// The box description.
    pub fn spec(&self) -> &BoxSpec {
        &self.spec
    }

    /// Back to the initial state and placement; the action counter restarts at 0.
    pub fn reset(&mut self) {
        self.state = self.spec.initial_state();
        self.actions_taken = 0;
        self.placement_mm = [0.0; 3];
    }

    /// Applies the action named `action`. On error nothing changes.
    pub fn apply(&mut self, action: &str) -> Result<ActionOutcome, ActionError> {
        let Some(index) = self.spec.action_index(action) else {
            return Err(ActionError::UnknownAction {
                name: action.to_string(),
                known: self.spec.actions.iter().map(|a| a.name.clone()).collect(),
            });
        };
        self.apply_index(index)
    }

    /// Applies the action with index `action` (file order). On error nothing
    /// changes.
    pub fn apply_index(&mut self, action: usize) -> Result<ActionOutcome, ActionError> {
        let before = self.state;
        let (after, changed) = self.spec.step(&before, action)?;
        self.state = after;
        self.actions_taken += 1;
        tracing::debug!(
            box_name = %self.spec.name,
            action = %self.spec.actions[action].name,
            changed = ?self.spec.changed_names(changed),
            "box action"
        );
        Ok(ActionOutcome {
            action,
            before,
            after,
            changed,
        })
    }

    /// The current value of variable `variable`.
    pub fn value(&self, variable: &str) -> Option<&str> {
        self.spec.value_of(&self.state, variable)
    }

    /// The current state.
    pub fn state(&self) -> BoxState {
        self.state
    }

    /// Puts the box in `state` (e.g. a post-evaluation initial state).
    pub fn set_state(&mut self, state: &BoxState) -> Result<(), StateError> {
        self.spec.check_state(state)?;
        self.state = *state;
        Ok(())
    }

    /// Where the box stands on the table: an offset (mm) added to every
    /// object's location in the observations. The box's rules do not depend
    /// on it; a robot pushing the box around moves it.
    pub fn placement_mm(&self) -> [f64; 3] {
        self.placement_mm
    }

    /// Moves the box on the table (see [`placement_mm`](Self::placement_mm)).
    /// Non-finite offsets are refused and leave the box where it was.
    pub fn set_placement_mm(&mut self, offset: [f64; 3]) -> bool {
        if offset.iter().all(|x| x.is_finite()) {
            self.placement_mm = offset;
            true
        } else {
            false
        }
    }

    /// Number of actions applied since creation or the last reset.
    pub fn actions_taken(&self) -> u64 {
        self.actions_taken
    }

    /// What the robot perceives now: one observation per object, sorted by
    /// object name.
    pub fn observe(&self) -> Vec<ObjectObservation> {
        let mut out = Vec::with_capacity(self.spec.objects.len());
        self.observe_into(&mut out);
        out
    }

    /// Like [`observe`](Self::observe), but reuses `out` and its strings: once
    /// `out` has held one observation of this box, later calls do not
    /// allocate.
    pub fn observe_into(&self, out: &mut Vec<ObjectObservation>) {
        out.truncate(self.spec.objects.len());
        while out.len() < self.spec.objects.len() {
            out.push(ObjectObservation::default());
        }
        for (obs, obj) in out.iter_mut().zip(&self.spec.objects) {
            assign(&mut obs.object, &obj.name);
            for (l, (o, p)) in obs
                .location_mm
                .iter_mut()
                .zip(obj.location_mm.iter().zip(self.placement_mm))
            {
                *l = o + p;
            }
            obs.percepts.truncate(obj.percepts.len());
            while obs.percepts.len() < obj.percepts.len() {
                obs.percepts.push((String::new(), String::new()));
            }
            for ((name, value), p) in obs.percepts.iter_mut().zip(&obj.percepts) {
                assign(name, &p.name);
                let v = match &p.source {
                    PerceptSource::Constant(c) => c.as_str(),
                    PerceptSource::Variable(i) => self.spec.value_at(&self.state, *i).unwrap_or(""),
                };
                assign(value, v);
            }
        }
    }
}

fn assign(target: &mut String, value: &str) {
    if target != value {
        target.clear();
        target.push_str(value);
    }
}
