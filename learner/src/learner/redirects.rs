//! Task ids after generalization (R6): a generalized task replaces two, and
//! references to either (a pending test, an attempt being judged) follow it.

use std::collections::BTreeMap;

use crate::task::TaskId;

/// Replaced task → the task that replaced it.
#[derive(Debug, Clone, Default)]
pub(super) struct Redirects(BTreeMap<TaskId, TaskId>);

impl Redirects {
    /// The current id of `id`, following every replacement.
    pub(super) fn resolve(&self, mut id: TaskId) -> TaskId {
        while let Some(n) = self.0.get(&id) {
            id = *n;
        }
        id
    }

    /// R6: the tasks `from` were generalized into `into`.
    pub(super) fn merged(&mut self, from: [TaskId; 2], into: TaskId) {
        self.0.insert(from[0], into);
        self.0.insert(from[1], into);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // R6: a task generalized twice resolves to the latest generalization.
    #[test]
    fn resolve_follows_chains_of_generalizations() {
        let mut r = Redirects::default();
        assert_eq!(r.resolve(TaskId(1)), TaskId(1));
        r.merged([TaskId(1), TaskId(2)], TaskId(3));
        assert_eq!(r.resolve(TaskId(2)), TaskId(3));
        r.merged([TaskId(3), TaskId(4)], TaskId(5));
        assert_eq!(r.resolve(TaskId(1)), TaskId(5));
        assert_eq!(r.resolve(TaskId(4)), TaskId(5));
        assert_eq!(r.resolve(TaskId(5)), TaskId(5));
    }
}
