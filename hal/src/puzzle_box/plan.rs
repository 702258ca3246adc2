//! Planning over the box model: breadth-first search for a shortest action
//! sequence to a goal, and the states reachable within a depth (simulated
//! teachers, post-evaluation suites, R10.7). Uses only the transition
//! function [`BoxSpec::step`].

use std::collections::{HashMap, HashSet, VecDeque};

use super::sim::ActionError;
use super::spec::BoxSpec;
use super::state::BoxState;

impl BoxSpec {
    /// Breadth-first search over the box model for a shortest action sequence
    /// from `from` to a state where `goal` holds, of at most `max_depth`
    /// actions. Deterministic: actions are expanded in file order, so among
    /// shortest paths the first in that order is returned. `Ok(Some(vec![]))`
    /// when `from` already satisfies `goal`; `Ok(None)` when no state within
    /// `max_depth` does.
    pub fn shortest_path<G>(
        &self,
        from: &BoxState,
        goal: G,
        max_depth: usize,
    ) -> Result<Option<Vec<usize>>, ActionError>
    where
        G: Fn(&BoxSpec, &BoxState) -> bool,
    {
        self.check_state(from)?;
        if goal(self, from) {
            return Ok(Some(Vec::new()));
        }
        // state -> (parent state, action taken from the parent)
        let mut parents: HashMap<BoxState, (BoxState, usize)> = HashMap::new();
        let mut queue = VecDeque::from([(*from, 0usize)]);
        parents.insert(*from, (*from, usize::MAX));
        while let Some((s, depth)) = queue.pop_front() {
            if depth >= max_depth {
                continue;
            }
            for a in 0..self.actions.len() {
                let (next, _) = self.step(&s, a)?;
                if parents.contains_key(&next) {
                    continue;
                }
                parents.insert(next, (s, a));
                if goal(self, &next) {
                    let mut path = vec![a];
                    let mut cur = s;
                    while cur != *from {
                        let Some(&(parent, action)) = parents.get(&cur) else {
                            break;
                        };
                        path.push(action);
                        cur = parent;
                    }
                    path.reverse();
                    return Ok(Some(path));
                }
                queue.push_back((next, depth + 1));
            }
        }
        Ok(None)
    }

    /// Every state reachable from `from` within `max_depth` actions, with its
    /// distance (fewest actions), in breadth-first order (actions in file
    /// order). `from` itself comes first at distance 0. Used to build
    /// post-evaluation suites of near and far initial states (R10.7).
    pub fn reachable(
        &self,
        from: &BoxState,
        max_depth: usize,
    ) -> Result<Vec<(BoxState, usize)>, ActionError> {
        self.check_state(from)?;
        let mut seen = HashSet::from([*from]);
        let mut out = vec![(*from, 0usize)];
        let mut next_index = 0;
        while let Some(&(s, depth)) = out.get(next_index) {
            next_index += 1;
            if depth >= max_depth {
                continue;
            }
            for a in 0..self.actions.len() {
                let (next, _) = self.step(&s, a)?;
                if seen.insert(next) {
                    out.push((next, depth + 1));
                }
            }
        }
        Ok(out)
    }
}
