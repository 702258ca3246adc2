//! Feature maps: a belief's discrete `percept name → value` map (R1.3).
//!
//! # Examples
//! ```
//! use sge_learner::feature::FeatureMap;
//! use sge_learner::vocab::Symbol;
//! let m = FeatureMap::from_pairs([(Symbol(2), Symbol(7)), (Symbol(1), Symbol(5))]);
//! assert_eq!(m.get(Symbol(1)), Some(Symbol(5)));
//! let sub = FeatureMap::from_pairs([(Symbol(2), Symbol(7))]);
//! assert!(m.contains_all(&sub));
//! ```

use crate::vocab::{Symbol, Vocabulary};

/// One feature: (percept name, percept value).
pub type Feature = (Symbol, Symbol);

/// A map from percept name to value, kept sorted by name, at most one value per name.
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
pub struct FeatureMap(Vec<Feature>);

impl FeatureMap {
    /// An empty map.
    pub fn new() -> Self {
        Self(Vec::new())
    }

    /// Builds a map from pairs; a later pair with the same name wins.
    pub fn from_pairs(pairs: impl IntoIterator<Item = Feature>) -> Self {
        let mut m = Self::new();
        for (k, v) in pairs {
            m.set(k, v);
        }
        m
    }

    /// Sets `key` to `value`; returns whether the map changed.
    pub fn set(&mut self, key: Symbol, value: Symbol) -> bool {
        match self.0.binary_search_by_key(&key, |f| f.0) {
            Ok(i) => std::mem::replace(&mut self.0[i].1, value) != value,
            Err(i) => {
                self.0.insert(i, (key, value));
                true
            }
        }
    }

    /// Removes `key`, returning its value.
    pub fn remove(&mut self, key: Symbol) -> Option<Symbol> {
        match self.0.binary_search_by_key(&key, |f| f.0) {
            Ok(i) => Some(self.0.remove(i).1),
            Err(_) => None,
        }
    }

    /// The value of `key`.
    pub fn get(&self, key: Symbol) -> Option<Symbol> {
        self.0
            .binary_search_by_key(&key, |f| f.0)
            .ok()
            .map(|i| self.0[i].1)
    }

    /// True when every feature of `other` is in `self` with the same value.
    pub fn contains_all(&self, other: &FeatureMap) -> bool {
        // Both sorted: one merge pass.
        let mut it = self.0.iter();
        'outer: for (k, v) in &other.0 {
            for (k2, v2) in it.by_ref() {
                if k2 == k {
                    if v2 == v {
                        continue 'outer;
                    }
                    return false;
                }
                if k2 > k {
                    return false;
                }
            }
            return false;
        }
        true
    }

    /// Number of features.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// True when the map has no feature.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The features, sorted by name.
    pub fn iter(&self) -> impl Iterator<Item = &Feature> {
        self.0.iter()
    }

    /// Number of percepts on which two maps differ: a name present in only one
    /// map, or present in both with different values (R6.1).
    pub fn difference_count(&self, other: &FeatureMap) -> usize {
        let (mut i, mut j, mut n) = (0, 0, 0);
        let (a, b) = (&self.0, &other.0);
        while i < a.len() && j < b.len() {
            match a[i].0.cmp(&b[j].0) {
                std::cmp::Ordering::Less => {
                    n += 1;
                    i += 1;
                }
                std::cmp::Ordering::Greater => {
                    n += 1;
                    j += 1;
                }
                std::cmp::Ordering::Equal => {
                    if a[i].1 != b[j].1 {
                        n += 1;
                    }
                    i += 1;
                    j += 1;
                }
            }
        }
        n + (a.len() - i) + (b.len() - j)
    }

    /// The features both maps have with equal values (R6.2).
    pub fn intersection(&self, other: &FeatureMap) -> FeatureMap {
        FeatureMap(
            self.0
                .iter()
                .filter(|(k, v)| other.get(*k) == Some(*v))
                .copied()
                .collect(),
        )
    }

    /// Renders the map as `name=value, ...` with a vocabulary.
    pub fn display(&self, vocab: &Vocabulary) -> String {
        self.0
            .iter()
            .map(|(k, v)| format!("{}={}", vocab.name(*k), vocab.name(*v)))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(p: &[(u32, u32)]) -> FeatureMap {
        FeatureMap::from_pairs(p.iter().map(|&(k, v)| (Symbol(k), Symbol(v))))
    }

    #[test]
    fn contains_all_is_subset_with_equal_values() {
        let a = m(&[(1, 1), (2, 2), (3, 3)]);
        assert!(a.contains_all(&m(&[])));
        assert!(a.contains_all(&m(&[(1, 1), (3, 3)])));
        assert!(!a.contains_all(&m(&[(1, 1), (3, 4)])));
        assert!(!a.contains_all(&m(&[(4, 1)])));
        assert!(!a.contains_all(&m(&[(0, 1)])));
    }

    #[test]
    fn difference_counts_missing_and_changed() {
        // R6.1: a key present in only one side, or with different values.
        let a = m(&[(1, 1), (2, 2), (3, 3)]);
        let b = m(&[(1, 1), (2, 9), (4, 4)]);
        assert_eq!(a.difference_count(&b), 3);
        assert_eq!(a.difference_count(&a), 0);
        assert_eq!(a.intersection(&b), m(&[(1, 1)]));
    }
}
