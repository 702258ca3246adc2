//! Validation: raw box file → [`BoxSpec`], with a [`BoxLoadError`] naming
//! the first problem.

use std::collections::{BTreeMap, HashSet};

use super::super::state::{ChangedVars, MAX_VALUES, MAX_VARIABLES};
use super::raw::{RawAction, RawBox, RawLabel, RawObject, RawVariable};
use super::{
    ActionSpec, Binding, BoxLoadError, BoxSpec, Effect, LabelSpec, ObjectSpec, PerceptSource,
    PerceptSpec, RuleSpec, VariableSpec, BOX_FORMAT_VERSION,
};

pub(super) fn validate(raw: RawBox) -> Result<BoxSpec, BoxLoadError> {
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

    let spec = BoxSpec {
        name: raw.name,
        description: raw.description,
        max_rule_firings: raw.max_rule_firings,
        variables,
        actions,
        rules,
        objects,
        labels,
    };
    fits_the_wire(&spec)?;
    Ok(spec)
}

/// Every name the graph carries fits its wire field (`sge-types`): an
/// action in `sge::MotorCommand.action`, an object in
/// `sge::MotorCommand.target_object`, a percept's name and value in a
/// `sge::BeliefState` percept, a label in a `sge::ScaffoldAct`. A box whose
/// name does not fit could load and never run (the motor would refuse the
/// cut action as unknown): it is refused here, naming the field.
fn fits_the_wire(spec: &BoxSpec) -> Result<(), BoxLoadError> {
    use sge_types::{MotorCommand, PerceptValue, ScaffoldAct};
    fn room<const N: usize>(_: &sge_types::FixedStr<N>) -> usize {
        sge_types::FixedStr::<N>::CAPACITY
    }
    let command = MotorCommand::EMPTY;
    let act = ScaffoldAct::EMPTY;
    let percept = PerceptValue::EMPTY;
    let check = |kind: &'static str, name: &str, field: &'static str, max: usize| {
        if name.len() > max {
            Err(BoxLoadError::DoesNotFitTheWire {
                kind,
                name: name.to_string(),
                bytes: name.len(),
                max,
                field,
            })
        } else {
            Ok(())
        }
    };
    for a in &spec.actions {
        check(
            "action",
            &a.name,
            "sge::MotorCommand.action",
            room(&command.action),
        )?;
    }
    for o in &spec.objects {
        check(
            "object",
            &o.name,
            "sge::MotorCommand.target_object",
            room(&command.target_object),
        )?;
        for p in &o.percepts {
            check(
                "percept",
                &p.name,
                "sge::BeliefState percept name",
                room(&percept.name),
            )?;
            let values: Vec<&str> = match &p.source {
                PerceptSource::Constant(v) => vec![v.as_str()],
                PerceptSource::Variable(i) => spec.variables[*i]
                    .values
                    .iter()
                    .map(String::as_str)
                    .collect(),
            };
            for v in values {
                check(
                    "percept value",
                    v,
                    "sge::BeliefState percept value",
                    room(&percept.value),
                )?;
            }
        }
    }
    for l in &spec.labels {
        check(
            "label",
            &l.name,
            "sge::ScaffoldAct.labels",
            room(&act.labels[0]),
        )?;
    }
    Ok(())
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
