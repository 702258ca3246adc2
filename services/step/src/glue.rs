//! Glue between the puzzle box, the speech grammar and the learner.
//!
//! The learner knows only percepts and action names (SGE-SPEC R10.3); the box
//! knows only its variables. This module turns one into the other: box
//! observations into percept readings, box actions into learner actions,
//! parsed utterances into scaffolding acts, and a teacher's label into the
//! percept it names (to count the tasks "related" to a goal, R10.4); and
//! back: the core's belief snapshots into the box state they show
//! ([`state_from_beliefs`], for the teacher service and `sge study`).
//!
//! # Examples
//! ```
//! use sge_hal::puzzle_box::PuzzleBox;
//! use sge_hal::speech::grammar::Grammar;
//! use sge_step::glue;
//! let b = PuzzleBox::new(sge_hal::puzzle_box::BoxSpec::paper());
//! let obs = b.observe();
//! let readings = glue::readings(&obs);
//! assert!(readings.iter().any(|r| r.percept == "color" && r.value == "white"));
//! let act = glue::scaffold(Grammar::paper().parse("Look Leo, it's Blue"), "Look Leo, it's Blue");
//! assert_eq!(act, sge_learner::Scaffold::Label { labels: vec!["blue".into()] });
//! ```

use sge_hal::puzzle_box::{BoxSpec, BoxState, ObjectObservation, PerceptSource};
use sge_hal::speech::grammar::{Feedback, ParseError, Utterance};
use sge_learner::{ActionSpec, Learner, PerceptReading, Polarity, Scaffold, Task};
use sge_types::BeliefState;

/// The learner's view of the box's actions: names and the objects acted on.
pub fn actions(spec: &BoxSpec) -> Vec<ActionSpec> {
    spec.actions()
        .iter()
        .map(|a| ActionSpec::new(&a.name, Some(&a.object)))
        .collect()
}

/// Percept readings of a set of observations (match value 1: the simulator
/// is a perfect classifier).
pub fn readings(obs: &[ObjectObservation]) -> Vec<PerceptReading<'_>> {
    let mut out = Vec::with_capacity(obs.len() * 4);
    for o in obs {
        for (p, v) in &o.percepts {
            out.push(PerceptReading {
                source: &o.object,
                location_mm: Some(o.location_mm),
                percept: p,
                value: v,
                match_value: 1.0,
            });
        }
    }
    out
}

/// A parsed utterance as a scaffolding act; a parse error is a
/// [`Scaffold::DidNotParse`] carrying the text (R9.1).
pub fn scaffold(parsed: Result<Utterance, ParseError>, text: &str) -> Scaffold {
    match parsed {
        Ok(Utterance::ActionSuggestion { action }) => Scaffold::SuggestAction { action },
        Ok(Utterance::TaskLabel { labels }) => Scaffold::Label { labels },
        Ok(Utterance::TaskTest { label }) => Scaffold::Test { label },
        Ok(Utterance::PreLabel { label }) => Scaffold::PreLabel { label },
        Ok(Utterance::Query { label }) => Scaffold::Query { label },
        Ok(Utterance::Feedback(Feedback::Positive)) => Scaffold::Feedback(Polarity::Positive),
        Ok(Utterance::Feedback(Feedback::Negative)) => Scaffold::Feedback(Polarity::Negative),
        Ok(Utterance::Point { object }) => Scaffold::Point { object },
        Err(_) => Scaffold::DidNotParse {
            text: text.to_owned(),
        },
    }
}

/// The percepts (`name = value`) a label's box condition shows the robot:
/// for each variable binding of the label, every object percept that reports
/// that variable.
pub fn label_percepts(spec: &BoxSpec, label: &str) -> Vec<(String, String)> {
    let Some(l) = spec.labels().iter().find(|l| l.name == label) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for b in &l.when {
        let value = &spec.variables()[b.variable].values[b.value as usize];
        for o in spec.objects() {
            for p in &o.percepts {
                if p.source == PerceptSource::Variable(b.variable) {
                    out.push((p.name.clone(), value.clone()));
                }
            }
        }
    }
    out
}

/// R10.4: a task is related to a goal when the goal's feature is in its expectation.
pub fn related(spec: &BoxSpec, learner: &Learner, task: &Task, label: &str) -> bool {
    let percepts = label_percepts(spec, label);
    !percepts.is_empty()
        && percepts
            .iter()
            .all(|(p, v)| learner.task_expects(task, p, v))
}

/// The visible box state from a belief snapshot: starting from `prev`,
/// every fresh belief that matches one box object sets that object's state
/// variables from its state percepts.
///
/// A belief matches an object when none of the object's constant percepts
/// contradicts it (same name, other value) and it carries at least one of
/// the object's state percepts; among several candidates the one with the
/// most matching constant percepts wins, and a tie is ambiguous (skipped).
/// Values that are not values of the variable are ignored.
pub fn state_from_beliefs(spec: &BoxSpec, beliefs: &BeliefState, prev: &BoxState) -> BoxState {
    let mut state = *prev;
    for b in beliefs.beliefs() {
        if b.stale != 0 {
            continue;
        }
        let percept = |name: &str| {
            b.percepts()
                .iter()
                .find(|p| p.name == name)
                .and_then(|p| p.value.try_as_str().ok())
        };
        let mut best: Option<(usize, usize)> = None; // (object, score)
        let mut tie = false;
        for (i, o) in spec.objects().iter().enumerate() {
            let mut score = 0;
            let mut conflict = false;
            let mut has_state = false;
            for p in &o.percepts {
                match &p.source {
                    PerceptSource::Constant(c) => match percept(&p.name) {
                        Some(v) if v == c => score += 1,
                        Some(_) => conflict = true,
                        None => {}
                    },
                    PerceptSource::Variable(_) => has_state |= percept(&p.name).is_some(),
                }
            }
            if conflict || !has_state {
                continue;
            }
            match best {
                Some((_, s)) if s > score => {}
                Some((_, s)) if s == score => tie = true,
                _ => {
                    best = Some((i, score));
                    tie = false;
                }
            }
        }
        let Some((object, _)) = best else { continue };
        if tie {
            // Ambiguous: two objects fit equally well; it sets nothing.
            continue;
        }
        for p in &spec.objects()[object].percepts {
            if let PerceptSource::Variable(v) = p.source {
                if let Some(value) = percept(&p.name) {
                    if let Some(index) = spec.variables()[v].value_index(value) {
                        state.set(v, index);
                    }
                }
            }
        }
    }
    state
}

/// The context a checkpoint of a learner on `spec` records and is checked
/// against ([`sge_learner::checkpoint::CheckpointContext`]): the box's name,
/// its percept names (sorted, once each) and the learner configuration's
/// digest.
pub fn checkpoint_context(
    spec: &BoxSpec,
    config: &sge_learner::LearnerConfig,
) -> sge_learner::checkpoint::CheckpointContext {
    let mut percepts: Vec<String> = spec
        .objects()
        .iter()
        .flat_map(|o| o.percepts.iter().map(|p| p.name.clone()))
        .collect();
    percepts.sort();
    percepts.dedup();
    sge_learner::checkpoint::CheckpointContext {
        domain: spec.name().to_string(),
        percepts,
        config_digest: config.digest(),
    }
}
