//! Goals: inferred from a state change, evaluated in a state (R2, paper §3.1.2, Fig. 3).
//!
//! A goal `G` is a set of goal beliefs `x = (crit(x), expt(x))`: the criteria
//! say which beliefs the goal is about, the expectation what they should be.
//!
//! # Examples
//! The paper's Fig. 3: a push button changes from OFF to ON.
//! ```
//! use sge_learner::goal::Goal;
//! use sge_learner::state::{State, StateBelief};
//! use sge_learner::{belief::BeliefId, feature::FeatureMap, vocab::Vocabulary};
//! let mut v = Vocabulary::default();
//! let mut b = |id, f: &[(&str, &str)]| StateBelief {
//!     id: BeliefId(id),
//!     features: FeatureMap::from_pairs(f.iter().map(|(k, x)| (v.intern(k), v.intern(x)))),
//! };
//! let slide = [("location", "10"), ("toy", "box"), ("type", "slide"), ("state", "on")];
//! let s1 = State::new(vec![b(1, &slide), b(2, &[("location", "5"), ("toy", "box"), ("type", "push"), ("state", "off")])]);
//! let s2 = State::new(vec![b(1, &slide), b(2, &[("location", "5"), ("toy", "box"), ("type", "push"), ("state", "on")])]);
//! let g = Goal::infer(&s1, &s2).unwrap();
//! assert_eq!(g.beliefs().len(), 1);
//! assert!(g.is_true(&s2) && !g.is_true(&s1));
//! ```

use crate::feature::FeatureMap;
use crate::state::State;
use crate::vocab::Vocabulary;

/// One goal belief `x`: criteria and expectation percepts (R2.1).
#[derive(
    Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct GoalBelief {
    /// `crit(x)`: which beliefs the expectation applies to.
    pub criteria: FeatureMap,
    /// `expt(x)`: the expected feature values.
    pub expectation: FeatureMap,
}

impl GoalBelief {
    /// True when `features` match all criteria.
    pub fn applies_to(&self, features: &FeatureMap) -> bool {
        features.contains_all(&self.criteria)
    }
}

/// A goal: a set of goal beliefs (R2.3: equality is set equality).
#[derive(
    Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct Goal {
    beliefs: Vec<GoalBelief>,
}

impl Goal {
    /// Builds a goal from goal beliefs; kept sorted and deduplicated so that
    /// equal sets compare equal (R2.3).
    pub fn new(mut beliefs: Vec<GoalBelief>) -> Self {
        beliefs.sort();
        beliefs.dedup();
        Self { beliefs }
    }

    /// The goal beliefs.
    pub fn beliefs(&self) -> &[GoalBelief] {
        &self.beliefs
    }

    /// R2.1: the goal of the change `s1 → s2`, or `None` when no belief changed.
    ///
    /// For each belief of `s1` whose counterpart (same id) in `s2` differs: the
    /// percepts with equal values are criteria, the changed ones (with their
    /// `s2` values) and the ones new in `s2` are expectations. **Decision**: a
    /// percept that disappears is neither (absence cannot be expected), and
    /// beliefs that appear or disappear make no goal belief (they have no
    /// counterpart to compare with).
    pub fn infer(s1: &State, s2: &State) -> Option<Goal> {
        let mut out = Vec::new();
        for bi in s1.beliefs() {
            let Some(bj) = s2.belief(bi.id) else { continue };
            if bi.features == bj.features {
                continue;
            }
            let mut crit = FeatureMap::new();
            let mut expt = FeatureMap::new();
            for &(k, v) in bi.features.iter() {
                match bj.features.get(k) {
                    Some(v2) if v2 == v => {
                        crit.set(k, v);
                    }
                    Some(v2) => {
                        expt.set(k, v2);
                    }
                    None => {}
                }
            }
            for &(k, v) in bj.features.iter() {
                if bi.features.get(k).is_none() {
                    expt.set(k, v);
                }
            }
            if !expt.is_empty() {
                out.push(GoalBelief {
                    criteria: crit,
                    expectation: expt,
                });
            }
        }
        if out.is_empty() {
            None
        } else {
            Some(Goal::new(out))
        }
    }

    /// R2.2: true when, for every goal belief, at least one belief of `s`
    /// matches all criteria (**decision**: no vacuous truth) and every belief
    /// matching all criteria also matches all expectations.
    pub fn is_true(&self, s: &State) -> bool {
        !self.beliefs.is_empty()
            && self.beliefs.iter().all(|x| {
                let mut any = false;
                for b in s.beliefs() {
                    if x.applies_to(&b.features) {
                        if !b.features.contains_all(&x.expectation) {
                            return false;
                        }
                        any = true;
                    }
                }
                any
            })
    }

    /// True when this goal is `other` or a generalization of it (R6.2): the
    /// goal beliefs pair up one to one with equal expectations, and each of
    /// this goal's criteria is among the paired criteria of `other`.
    pub fn generalizes(&self, other: &Goal) -> bool {
        fn assign(a: &[GoalBelief], b: &[GoalBelief], used: &mut [bool]) -> bool {
            let Some((x, rest)) = a.split_first() else {
                return true;
            };
            for (j, y) in b.iter().enumerate() {
                if !used[j]
                    && x.expectation == y.expectation
                    && y.criteria.contains_all(&x.criteria)
                {
                    used[j] = true;
                    if assign(rest, b, used) {
                        return true;
                    }
                    used[j] = false;
                }
            }
            false
        }
        self.beliefs.len() == other.beliefs.len()
            && assign(
                &self.beliefs,
                &other.beliefs,
                &mut vec![false; other.beliefs.len()],
            )
    }

    /// True when some expectation of the goal has percept `key` = `value`
    /// (R10.4: a task is related to a goal whose feature is in its `expt`).
    pub fn expects(&self, key: crate::vocab::Symbol, value: crate::vocab::Symbol) -> bool {
        self.beliefs
            .iter()
            .any(|x| x.expectation.get(key) == Some(value))
    }

    /// Renders the goal as `{crit: …; expt: …}` per goal belief.
    pub fn display(&self, vocab: &Vocabulary) -> String {
        self.beliefs
            .iter()
            .map(|x| {
                format!(
                    "{{crit: {}; expt: {}}}",
                    x.criteria.display(vocab),
                    x.expectation.display(vocab)
                )
            })
            .collect::<Vec<_>>()
            .join(" ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::BeliefId;
    use crate::state::StateBelief;
    use crate::vocab::Symbol;
    use proptest::prelude::*;

    fn st(v: &mut Vocabulary, beliefs: &[(u32, &[(&str, &str)])]) -> State {
        State::new(
            beliefs
                .iter()
                .map(|(id, f)| StateBelief {
                    id: BeliefId(*id),
                    features: FeatureMap::from_pairs(
                        f.iter().map(|(k, x)| (v.intern(k), v.intern(x))),
                    ),
                })
                .collect(),
        )
    }

    #[test]
    fn fig3_two_beliefs_one_changed_give_one_goal_belief() {
        // R2.1, paper Fig. 3.
        let mut v = Vocabulary::default();
        let slide: &[(&str, &str)] = &[
            ("location", "10"),
            ("toy", "box"),
            ("type", "slide"),
            ("state", "on"),
        ];
        let s1 = st(
            &mut v,
            &[
                (1, slide),
                (
                    2,
                    &[
                        ("location", "5"),
                        ("toy", "box"),
                        ("type", "push"),
                        ("state", "off"),
                    ],
                ),
            ],
        );
        let s2 = st(
            &mut v,
            &[
                (1, slide),
                (
                    2,
                    &[
                        ("location", "5"),
                        ("toy", "box"),
                        ("type", "push"),
                        ("state", "on"),
                    ],
                ),
            ],
        );
        let g = Goal::infer(&s1, &s2).unwrap();
        assert_eq!(g.beliefs().len(), 1);
        let x = &g.beliefs()[0];
        let f = |v: &mut Vocabulary, p: &[(&str, &str)]| {
            FeatureMap::from_pairs(p.iter().map(|(k, x)| (v.intern(k), v.intern(x))))
        };
        assert_eq!(
            x.criteria,
            f(
                &mut v,
                &[("location", "5"), ("toy", "box"), ("type", "push")]
            )
        );
        assert_eq!(x.expectation, f(&mut v, &[("state", "on")]));
        assert!(g.is_true(&s2)); // R2.2
        assert!(!g.is_true(&s1));
    }

    #[test]
    fn no_change_no_goal_and_new_percepts_are_expected() {
        // R2.1
        let mut v = Vocabulary::default();
        let s1 = st(&mut v, &[(1, &[("type", "lid")])]);
        assert!(Goal::infer(&s1, &s1).is_none());
        let s2 = st(&mut v, &[(1, &[("type", "lid"), ("state", "open")])]);
        let g = Goal::infer(&s1, &s2).unwrap();
        assert_eq!(g.beliefs()[0].expectation.len(), 1);
        assert_eq!(g.beliefs()[0].criteria.len(), 1);
    }

    #[test]
    fn absent_object_never_achieves_a_goal() {
        // R2.2 decision: at least one belief must match the criteria.
        let mut v = Vocabulary::default();
        let s1 = st(&mut v, &[(1, &[("type", "lid"), ("state", "closed")])]);
        let s2 = st(&mut v, &[(1, &[("type", "lid"), ("state", "open")])]);
        let g = Goal::infer(&s1, &s2).unwrap();
        let empty = st(&mut v, &[(7, &[("type", "button")])]);
        assert!(!g.is_true(&empty));
        // Every matching belief must match the expectation.
        let two = st(
            &mut v,
            &[
                (1, &[("type", "lid"), ("state", "open")]),
                (2, &[("type", "lid"), ("state", "closed")]),
            ],
        );
        assert!(!g.is_true(&two));
    }

    #[test]
    fn goal_equality_is_set_equality() {
        // R2.3
        let x = |a: u32, b: u32| GoalBelief {
            criteria: FeatureMap::from_pairs([(Symbol(0), Symbol(a))]),
            expectation: FeatureMap::from_pairs([(Symbol(1), Symbol(b))]),
        };
        assert_eq!(
            Goal::new(vec![x(1, 2), x(3, 4)]),
            Goal::new(vec![x(3, 4), x(1, 2), x(1, 2)])
        );
        assert_ne!(Goal::new(vec![x(1, 2)]), Goal::new(vec![x(1, 3)]));
    }

    fn arb_state() -> impl Strategy<Value = Vec<Vec<(u32, u32)>>> {
        // Up to 5 beliefs, each up to 5 of 6 percept names with values 0..4.
        prop::collection::vec(prop::collection::vec((0u32..6, 0u32..4), 0..5), 1..5)
    }

    fn build(raw: &[Vec<(u32, u32)>]) -> State {
        State::new(
            raw.iter()
                .enumerate()
                .map(|(i, f)| StateBelief {
                    id: BeliefId(i as u32),
                    features: FeatureMap::from_pairs(
                        f.iter().map(|&(k, x)| (Symbol(k), Symbol(100 + x))),
                    ),
                })
                .collect(),
        )
    }

    proptest! {
        #[test]
        fn inferred_goal_is_true_in_s2_and_false_in_s1(a in arb_state(), b in arb_state()) {
            // R2.1/R2.2 property: a goal inferred from s1→s2 holds in s2, not in s1,
            // whenever the beliefs are distinguishable by their unchanged percepts.
            let s1 = build(&a);
            // s2: same ids as s1 (counterparts), features from b where present.
            let s2 = State::new(s1.beliefs().iter().enumerate().map(|(i, bi)| StateBelief {
                id: bi.id,
                features: match b.get(i) {
                    Some(f) => FeatureMap::from_pairs(f.iter().map(|&(k, x)| (Symbol(k), Symbol(100 + x)))),
                    None => bi.features.clone(),
                },
            }).collect());
            if let Some(g) = Goal::infer(&s1, &s2) {
                // Precondition of the property: in s2, no other belief matches a goal
                // belief's criteria while contradicting its expectation (otherwise
                // R2.2 rightly says "not achieved"); likewise unique in s1.
                let unique = g.beliefs().iter().all(|x| {
                    s2.beliefs().iter().filter(|b| x.applies_to(&b.features)).all(|b| b.features.contains_all(&x.expectation))
                });
                if unique {
                    prop_assert!(g.is_true(&s2));
                }
                prop_assert!(!g.is_true(&s1));
            }
        }
    }
}
