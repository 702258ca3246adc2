//! Compact value types for box states and sets of changed variables.

use std::fmt;

use thiserror::Error;

/// Most state variables a box may declare (the width of [`ChangedVars`]).
pub const MAX_VARIABLES: usize = 16;

/// Most values one state variable may declare.
pub const MAX_VALUES: usize = 64;

/// A complete state of a box: one value index per state variable, in the order
/// of [`BoxSpec::variables`](super::BoxSpec::variables).
///
/// `Copy`, hashed and ordered by value, so planners can keep millions of them
/// in sets and queues without allocating. A `BoxState` means something only
/// together with the [`BoxSpec`](super::BoxSpec) it came from; use
/// [`BoxSpec::state_to_map`](super::BoxSpec::state_to_map) and
/// [`BoxSpec::state_from_map`](super::BoxSpec::state_from_map) for a readable
/// form.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BoxState {
    len: u8,
    values: [u8; MAX_VARIABLES],
}

impl BoxState {
    /// Builds a state from raw value indices (no check against any box; see
    /// [`BoxSpec::check_state`](super::BoxSpec::check_state)).
    pub fn from_indices(indices: &[u8]) -> Result<BoxState, StateError> {
        if indices.len() > MAX_VARIABLES {
            return Err(StateError::TooManyVariables {
                count: indices.len(),
                max: MAX_VARIABLES,
            });
        }
        let mut values = [0u8; MAX_VARIABLES];
        values[..indices.len()].copy_from_slice(indices);
        Ok(BoxState {
            // Cannot truncate: bounded by MAX_VARIABLES above.
            len: indices.len() as u8,
            values,
        })
    }

    /// A state of `len` variables (clamped to [`MAX_VARIABLES`]), all at
    /// value index 0.
    pub(crate) fn zeroed(len: usize) -> BoxState {
        let len = len.min(MAX_VARIABLES);
        BoxState {
            // Cannot truncate: clamped to MAX_VARIABLES above.
            len: len as u8,
            values: [0u8; MAX_VARIABLES],
        }
    }

    /// The value indices, one per variable.
    pub fn as_slice(&self) -> &[u8] {
        &self.values[..usize::from(self.len)]
    }

    /// Number of variables.
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    /// `true` for the state of a box without variables.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The value index of variable `variable`, if it exists.
    pub fn get(&self, variable: usize) -> Option<u8> {
        self.as_slice().get(variable).copied()
    }

    /// Sets variable `variable` to value index `value`; returns `false` (and
    /// changes nothing) when there is no such variable.
    pub fn set(&mut self, variable: usize, value: u8) -> bool {
        if variable < self.len() {
            self.values[variable] = value;
            true
        } else {
            false
        }
    }

    /// The variables whose values differ between `self` and `other` (only the
    /// variables both states have).
    pub fn diff(&self, other: &BoxState) -> ChangedVars {
        let mut changed = ChangedVars::NONE;
        for (i, (a, b)) in self.as_slice().iter().zip(other.as_slice()).enumerate() {
            if a != b {
                changed.insert(i);
            }
        }
        changed
    }
}

impl fmt::Debug for BoxState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_tuple("BoxState").field(&self.as_slice()).finish()
    }
}

/// A set of variable indices (bit `i` = variable `i`), e.g. the variables an
/// action changed. `Copy` and allocation-free.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct ChangedVars(u16);

impl ChangedVars {
    /// The empty set.
    pub const NONE: ChangedVars = ChangedVars(0);

    /// Adds variable `variable` (ignored when `variable >= MAX_VARIABLES`).
    pub fn insert(&mut self, variable: usize) {
        if variable < MAX_VARIABLES {
            self.0 |= 1 << variable;
        }
    }

    /// Whether variable `variable` is in the set.
    pub fn contains(&self, variable: usize) -> bool {
        variable < MAX_VARIABLES && self.0 & (1 << variable) != 0
    }

    /// `true` when no variable is in the set.
    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }

    /// Number of variables in the set.
    pub fn len(&self) -> usize {
        self.0.count_ones() as usize
    }

    /// Whether the two sets share a variable.
    pub fn intersects(&self, other: ChangedVars) -> bool {
        self.0 & other.0 != 0
    }

    /// The variable indices in increasing order.
    pub fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        let bits = self.0;
        (0..MAX_VARIABLES).filter(move |i| bits & (1 << i) != 0)
    }

    /// The raw bit mask (bit `i` = variable `i`).
    pub fn bits(&self) -> u16 {
        self.0
    }
}

impl fmt::Debug for ChangedVars {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_set().entries(self.iter()).finish()
    }
}

/// Why a [`BoxState`] (or a readable state map) does not fit a box.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum StateError {
    /// More raw indices than [`MAX_VARIABLES`].
    #[error("a box state holds at most {max} variables, got {count}")]
    TooManyVariables {
        /// Number of indices given.
        count: usize,
        /// [`MAX_VARIABLES`].
        max: usize,
    },
    /// The state has another number of variables than the box (it comes from
    /// another box).
    #[error("state has {got} variables but box `{box_name}` has {expected}; was it made for another box?")]
    WrongLength {
        /// The box's name.
        box_name: String,
        /// The box's number of variables.
        expected: usize,
        /// The state's number of variables.
        got: usize,
    },
    /// A value index past the end of the variable's value list.
    #[error(
        "value index {index} is out of range for variable `{variable}`, which has {count} values"
    )]
    ValueOutOfRange {
        /// The variable.
        variable: String,
        /// The offending index.
        index: u8,
        /// Number of values of the variable.
        count: usize,
    },
    /// A readable state names a variable the box does not have.
    #[error("unknown variable `{variable}`; the box's variables are: {}", .known.join(", "))]
    UnknownVariable {
        /// The name given.
        variable: String,
        /// The box's variable names.
        known: Vec<String>,
    },
    /// A readable state gives a value the variable does not have.
    #[error("unknown value `{value}` for variable `{variable}`; its values are: {}", .values.join(", "))]
    UnknownValue {
        /// The variable.
        variable: String,
        /// The value given.
        value: String,
        /// The variable's values.
        values: Vec<String>,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_round_trips_indices_and_bounds() {
        let s = BoxState::from_indices(&[1, 0, 3]).unwrap();
        assert_eq!(s.as_slice(), &[1, 0, 3]);
        assert_eq!(s.len(), 3);
        assert_eq!(s.get(2), Some(3));
        assert_eq!(s.get(3), None);
        let mut t = s;
        assert!(t.set(0, 0));
        assert!(!t.set(5, 0));
        let d = s.diff(&t);
        assert!(d.contains(0) && d.len() == 1);
        assert!(BoxState::from_indices(&[0; MAX_VARIABLES + 1]).is_err());
    }

    #[test]
    fn changed_vars_set_operations() {
        let mut c = ChangedVars::NONE;
        assert!(c.is_empty());
        c.insert(3);
        c.insert(15);
        c.insert(16); // ignored, out of range
        assert_eq!(c.iter().collect::<Vec<_>>(), vec![3, 15]);
        assert!(!c.contains(16));
        let mut d = ChangedVars::NONE;
        d.insert(15);
        assert!(c.intersects(d));
    }
}
