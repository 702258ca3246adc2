//! State transitions as the drives and the Novelty behavior see them: every
//! change of the current state is numbered (R5.2), and the Novelty behavior
//! consumes the latest one at most once (R7.1).

use crate::state::StateId;

/// One change of the current state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Transition {
    /// The state before.
    pub(super) s1: StateId,
    /// The robot's action that caused it; `None` for a change nobody's action caused.
    pub(super) action: Option<usize>,
    /// The state after.
    pub(super) s2: StateId,
    /// Its number, counting from 1.
    pub(super) seq: u64,
}

/// The latest transition and the Novelty behavior's bookkeeping over them.
#[derive(Debug, Clone, Default)]
pub(super) struct Transitions {
    /// The latest transition.
    pub(super) last: Option<Transition>,
    /// Transitions so far (the latest one's `seq`).
    pub(super) seq: u64,
    /// The latest transition the Novelty behavior has taken.
    pub(super) novelty_done_seq: u64,
    /// The Novelty drive just after the latest transition (R7.1 "rising").
    pub(super) novelty_at_transition: f64,
}

impl Transitions {
    /// Records `s1 → s2` as the latest transition; `None` when the state did
    /// not change (no transition, R5.2).
    pub(super) fn record(
        &mut self,
        s1: StateId,
        action: Option<usize>,
        s2: StateId,
    ) -> Option<Transition> {
        if s1 == s2 {
            return None;
        }
        self.seq += 1;
        let t = Transition {
            s1,
            action,
            s2,
            seq: self.seq,
        };
        self.last = Some(t);
        Some(t)
    }

    /// True while the latest transition has not been taken by the Novelty
    /// behavior (R7.1: Novelty is available once per change).
    pub(super) fn unconsumed(&self) -> bool {
        self.last.is_some_and(|t| t.seq > self.novelty_done_seq)
    }

    /// The Novelty behavior took `t`: if it is the latest, it is consumed.
    pub(super) fn consume(&mut self, t: &Transition) {
        if let Some(last) = self.last {
            if t.seq == last.seq {
                self.novelty_done_seq = last.seq;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // R5.2: only a change of state is a transition; transitions are numbered.
    #[test]
    fn only_changes_are_numbered_transitions() {
        let mut t = Transitions::default();
        assert_eq!(t.record(StateId(1), Some(0), StateId(1)), None);
        assert_eq!(t.seq, 0);
        let a = t.record(StateId(1), Some(2), StateId(3)).expect("a change");
        assert_eq!(
            (a.s1, a.action, a.s2, a.seq),
            (StateId(1), Some(2), StateId(3), 1)
        );
        let b = t.record(StateId(3), None, StateId(1)).expect("a change");
        assert_eq!(b.seq, 2);
        assert_eq!(t.last, Some(b));
    }

    // R7.1: the Novelty behavior is available once per change.
    #[test]
    fn novelty_consumes_the_latest_transition_once() {
        let mut t = Transitions::default();
        assert!(!t.unconsumed());
        let a = t.record(StateId(0), None, StateId(1)).expect("a change");
        assert!(t.unconsumed());
        let b = t.record(StateId(1), None, StateId(2)).expect("a change");
        t.consume(&a); // an older transition (a bound label's) leaves the latest unconsumed
        assert!(t.unconsumed());
        t.consume(&b);
        assert!(!t.unconsumed());
        assert_eq!(t.novelty_done_seq, 2);
    }
}
