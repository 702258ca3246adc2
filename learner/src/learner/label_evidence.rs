//! The label evidence table (R9.3): which goal features each label was heard
//! with, so that several labels for one change attach to the goal beliefs
//! they belong to.

use std::collections::BTreeMap;

use crate::goal::{Goal, GoalBelief};
use crate::vocab::Symbol;

/// Stands for "any value" in the label evidence table (R9.3).
const ANY_VALUE: Symbol = Symbol(u32::MAX);

/// Label → (percept, value) → times heard together; `(percept, ANY_VALUE)`
/// counts the percept name alone.
#[derive(Debug, Clone, Default)]
pub(super) struct LabelEvidence(BTreeMap<String, BTreeMap<(Symbol, Symbol), u32>>);

impl LabelEvidence {
    /// `label` was attached to a task whose goal expects `features`.
    pub(super) fn record(&mut self, label: &str, features: Vec<(Symbol, Symbol)>) {
        let ev = self.0.entry(label.to_owned()).or_default();
        for f in features {
            *ev.entry(f).or_insert(0) += 1;
            *ev.entry((f.0, ANY_VALUE)).or_insert(0) += 1;
        }
    }

    /// The goal belief `label` co-occurred with most in earlier labels (R9.3);
    /// `None` without evidence or on a tie.
    pub(super) fn best_goal_belief(&self, label: &str, goal: &Goal) -> Option<GoalBelief> {
        let ev = self.0.get(label)?;
        // Exact feature matches count double; the percept name alone counts once.
        let get = |f: &(Symbol, Symbol)| ev.get(f).copied().unwrap_or(0);
        let score = |x: &GoalBelief| {
            x.expectation
                .iter()
                .map(|f| 2 * get(f) + get(&(f.0, ANY_VALUE)))
                .sum::<u32>()
        };
        let mut best: Option<(&GoalBelief, u32)> = None;
        let mut tie = false;
        for x in goal.beliefs() {
            let s = score(x);
            match best {
                Some((_, bs)) if s == bs => tie = true,
                Some((_, bs)) if s < bs => {}
                _ => {
                    best = Some((x, s));
                    tie = false;
                }
            }
        }
        match best {
            Some((x, s)) if s > 0 && !tie => Some(x.clone()),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::feature::FeatureMap;

    fn belief(object: u32, expect: (u32, u32)) -> GoalBelief {
        GoalBelief {
            criteria: FeatureMap::from_pairs([(Symbol(0), Symbol(object))]),
            expectation: FeatureMap::from_pairs([(Symbol(expect.0), Symbol(expect.1))]),
        }
    }

    // R9.3: a label attaches to the goal belief whose features it was heard with.
    #[test]
    fn a_label_picks_the_goal_belief_it_was_heard_with() {
        let light_red = belief(1, (5, 10)); // light: color=red
        let lid_open = belief(2, (6, 20)); // lid: state=open
        let goal = Goal::new(vec![light_red.clone(), lid_open.clone()]);
        let mut ev = LabelEvidence::default();
        assert_eq!(ev.best_goal_belief("red", &goal), None, "no evidence yet");
        ev.record("red", vec![(Symbol(5), Symbol(10))]);
        assert_eq!(ev.best_goal_belief("red", &goal), Some(light_red.clone()));
        ev.record("open", vec![(Symbol(6), Symbol(20))]);
        assert_eq!(ev.best_goal_belief("open", &goal), Some(lid_open));
        // The percept name alone counts: "bright" was heard with color=blue.
        ev.record("bright", vec![(Symbol(5), Symbol(11))]);
        assert_eq!(ev.best_goal_belief("bright", &goal), Some(light_red));
    }

    // R9.3: evidence for both goal beliefs alike decides nothing.
    #[test]
    fn a_tie_attaches_to_no_single_belief() {
        let goal = Goal::new(vec![belief(1, (5, 10)), belief(2, (6, 20))]);
        let mut ev = LabelEvidence::default();
        ev.record(
            "both",
            vec![(Symbol(5), Symbol(10)), (Symbol(6), Symbol(20))],
        );
        assert_eq!(ev.best_goal_belief("both", &goal), None);
        assert_eq!(ev.best_goal_belief("never-heard", &goal), None);
    }
}
