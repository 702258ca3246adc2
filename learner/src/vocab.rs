//! Interned names: percept names and percept values become small integers.
//!
//! The learner compares and hashes states by value (R1.4) millions of times
//! per second; interning every percept name and value once keeps those
//! comparisons to integer compares. A [`Vocabulary`] belongs to one learner.
//!
//! # Examples
//! ```
//! use sge_learner::vocab::Vocabulary;
//! let mut v = Vocabulary::default();
//! let color = v.intern("color");
//! assert_eq!(v.intern("color"), color);
//! assert_eq!(v.name(color), "color");
//! assert_eq!(v.get("size"), None);
//! ```

use std::collections::HashMap;

/// An interned string (a percept name or a percept value).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct Symbol(pub u32);

/// A two-way table between strings and [`Symbol`]s.
#[derive(Debug, Default, Clone, serde::Serialize, serde::Deserialize)]
pub struct Vocabulary {
    names: Vec<String>,
    #[serde(skip)]
    index: HashMap<String, Symbol>,
}

impl Vocabulary {
    /// Returns the symbol of `name`, adding it if it is new.
    pub fn intern(&mut self, name: &str) -> Symbol {
        if let Some(s) = self.index.get(name) {
            return *s;
        }
        let s = Symbol(self.names.len() as u32);
        self.names.push(name.to_owned());
        self.index.insert(name.to_owned(), s);
        s
    }

    /// Returns the symbol of `name` if it was interned before.
    pub fn get(&self, name: &str) -> Option<Symbol> {
        self.index.get(name).copied()
    }

    /// Returns the string of a symbol (`"?"` for a symbol of another vocabulary).
    pub fn name(&self, s: Symbol) -> &str {
        self.names
            .get(s.0 as usize)
            .map(String::as_str)
            .unwrap_or("?")
    }

    /// Number of interned strings.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// True when nothing is interned.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Rebuilds the reverse index after deserialisation.
    pub fn rebuild_index(&mut self) {
        self.index = self
            .names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), Symbol(i as u32)))
            .collect();
    }
}
