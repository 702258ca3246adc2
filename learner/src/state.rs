//! States and state patterns (R1.4, R3.5).
//!
//! A [`State`] is a snapshot of the belief set, compared and hashed by value
//! (belief id + feature map), never by address or time (R1.4). A
//! [`StatePattern`] is a state with some features removed by generalization
//! (R3.5); it names no belief ids, so one pattern covers the same arrangement of
//! objects whatever ids the belief system gave them. A concrete state matches a
//! pattern when each pattern belief can be given its own state belief that has
//! all of the pattern belief's features. The [`StateTable`] interns concrete
//! states into dense [`StateId`]s, so that the learning loop (R4) indexes arrays
//! instead of hashing states.
//!
//! # Examples
//! ```
//! use sge_learner::state::{State, StateBelief, StateTable};
//! use sge_learner::{belief::BeliefId, feature::FeatureMap, vocab::Symbol};
//! let b = |id, v| StateBelief { id: BeliefId(id), features: FeatureMap::from_pairs([(Symbol(0), Symbol(v))]) };
//! let s = State::new(vec![b(1, 10), b(2, 11)]);
//! let mut table = StateTable::default();
//! let (id, new) = table.intern(&s);
//! assert!(new);
//! assert_eq!(table.intern(&s.clone()), (id, false)); // by value (R1.4)
//! assert!(s.to_pattern().matches(&s));
//! ```

use std::collections::HashMap;

use crate::belief_id::BeliefId;
use crate::feature::FeatureMap;
use crate::vocab::Vocabulary;

/// One belief inside a state.
#[derive(
    Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct StateBelief {
    /// The belief's stable id.
    pub id: BeliefId,
    /// Its features at snapshot time.
    pub features: FeatureMap,
}

/// A snapshot of the belief set (R1.4); beliefs sorted by id.
#[derive(
    Debug,
    Clone,
    Default,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    serde::Serialize,
    serde::Deserialize,
)]
pub struct State {
    beliefs: Vec<StateBelief>,
}

impl State {
    /// Builds a state; beliefs are sorted by id (duplicates keep the first).
    pub fn new(mut beliefs: Vec<StateBelief>) -> Self {
        beliefs.sort_by_key(|b| b.id);
        beliefs.dedup_by_key(|b| b.id);
        Self { beliefs }
    }

    /// The beliefs, sorted by id.
    pub fn beliefs(&self) -> &[StateBelief] {
        &self.beliefs
    }

    /// The belief with a given id.
    pub fn belief(&self, id: BeliefId) -> Option<&StateBelief> {
        self.beliefs
            .binary_search_by_key(&id, |b| b.id)
            .ok()
            .map(|i| &self.beliefs[i])
    }

    /// This state as a pattern with every feature kept.
    pub fn to_pattern(&self) -> StatePattern {
        StatePattern::new(self.beliefs.iter().map(|b| b.features.clone()).collect())
    }

    /// Renders the state for traces.
    pub fn display(&self, vocab: &Vocabulary) -> String {
        self.beliefs
            .iter()
            .map(|b| format!("b{}{{{}}}", b.id.0, b.features.display(vocab)))
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// A state with some features removed (R3.5); pattern beliefs carry no ids.
#[derive(
    Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct StatePattern {
    beliefs: Vec<FeatureMap>,
}

impl StatePattern {
    /// Builds a pattern (beliefs sorted, so equal patterns compare equal).
    pub fn new(mut beliefs: Vec<FeatureMap>) -> Self {
        beliefs.sort();
        Self { beliefs }
    }

    /// The pattern's beliefs.
    pub fn beliefs(&self) -> &[FeatureMap] {
        &self.beliefs
    }

    /// Total number of features: the most specific pattern has the most (R3.5).
    pub fn specificity(&self) -> usize {
        self.beliefs.iter().map(FeatureMap::len).sum()
    }

    /// True when `s` matches: an injective assignment of pattern beliefs to
    /// state beliefs exists, each state belief having all features of its
    /// pattern belief (R3.5).
    pub fn matches(&self, s: &State) -> bool {
        if self.beliefs.len() > s.beliefs.len() {
            return false;
        }
        let mut used = vec![false; s.beliefs.len()];
        Self::assign(&self.beliefs, s, &mut used)
    }

    fn assign(rest: &[FeatureMap], s: &State, used: &mut [bool]) -> bool {
        let Some((first, rest)) = rest.split_first() else {
            return true;
        };
        for (i, b) in s.beliefs.iter().enumerate() {
            if !used[i] && b.features.contains_all(first) {
                used[i] = true;
                if Self::assign(rest, s, used) {
                    return true;
                }
                used[i] = false;
            }
        }
        false
    }

    /// Removes features from the pattern beliefs selected by `select` (R6.3).
    pub fn without(
        &self,
        select: impl Fn(&FeatureMap) -> bool,
        keys: &[crate::vocab::Symbol],
    ) -> StatePattern {
        StatePattern::new(
            self.beliefs
                .iter()
                .map(|b| {
                    let mut b2 = b.clone();
                    if select(b) {
                        for k in keys {
                            b2.remove(*k);
                        }
                    }
                    b2
                })
                .collect(),
        )
    }

    /// Renders the pattern for traces.
    pub fn display(&self, vocab: &Vocabulary) -> String {
        self.beliefs
            .iter()
            .map(|b| format!("{{{}}}", b.display(vocab)))
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// Dense id of an interned concrete state.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct StateId(pub u32);

/// Interns concrete states (R1.4): equal states get equal ids.
#[derive(Debug, Clone, Default)]
pub struct StateTable {
    states: Vec<State>,
    index: HashMap<State, StateId>,
}

impl StateTable {
    /// Returns the id of `s` and whether it was new.
    pub fn intern(&mut self, s: &State) -> (StateId, bool) {
        if let Some(id) = self.index.get(s) {
            return (*id, false);
        }
        let id = StateId(self.states.len() as u32);
        self.states.push(s.clone());
        self.index.insert(s.clone(), id);
        (id, true)
    }

    /// The state of an id.
    pub fn get(&self, id: StateId) -> &State {
        &self.states[id.0 as usize]
    }

    /// The id of a state seen before.
    pub fn id_of(&self, s: &State) -> Option<StateId> {
        self.index.get(s).copied()
    }

    /// Number of interned states.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// True when no state was interned.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// All interned states in id order.
    pub fn iter(&self) -> impl Iterator<Item = (StateId, &State)> {
        self.states
            .iter()
            .enumerate()
            .map(|(i, s)| (StateId(i as u32), s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vocab::Symbol;

    fn fm(p: &[(u32, u32)]) -> FeatureMap {
        FeatureMap::from_pairs(p.iter().map(|&(k, v)| (Symbol(k), Symbol(v))))
    }

    #[test]
    fn patterns_match_by_injective_assignment() {
        // R3.5: every pattern feature equals the state's feature; two pattern
        // beliefs cannot both use the same state belief.
        let s = State::new(vec![
            StateBelief {
                id: BeliefId(1),
                features: fm(&[(0, 1), (1, 5)]),
            },
            StateBelief {
                id: BeliefId(2),
                features: fm(&[(0, 2), (1, 5)]),
            },
        ]);
        assert!(StatePattern::new(vec![fm(&[(1, 5)]), fm(&[(1, 5)])]).matches(&s));
        assert!(!StatePattern::new(vec![fm(&[(0, 1)]), fm(&[(0, 1)])]).matches(&s));
        assert!(StatePattern::new(vec![fm(&[(0, 2)])]).matches(&s));
        assert!(!StatePattern::new(vec![fm(&[(0, 3)])]).matches(&s));
        assert!(StatePattern::new(vec![]).matches(&s));
        let p = s.to_pattern();
        assert_eq!(p.specificity(), 4);
        assert!(p.matches(&s));
    }

    #[test]
    fn states_are_compared_by_value_not_order() {
        // R1.4
        let a = State::new(vec![
            StateBelief {
                id: BeliefId(2),
                features: fm(&[(0, 2)]),
            },
            StateBelief {
                id: BeliefId(1),
                features: fm(&[(0, 1)]),
            },
        ]);
        let b = State::new(vec![
            StateBelief {
                id: BeliefId(1),
                features: fm(&[(0, 1)]),
            },
            StateBelief {
                id: BeliefId(2),
                features: fm(&[(0, 2)]),
            },
        ]);
        let mut t = StateTable::default();
        assert_eq!(t.intern(&a).0, t.intern(&b).0);
        assert_eq!(t.len(), 1);
    }
}
