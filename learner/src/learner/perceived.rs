//! The beliefs and the state they make (R1): the belief store, every state
//! interned so far, the current state, and when it must be re-snapshotted.

use crate::belief::BeliefStore;
use crate::config::LearnerConfig;
use crate::state::{State, StateId, StateTable};

/// The learner's view of the world.
#[derive(Debug, Clone)]
pub(super) struct Perceived {
    /// Object beliefs (R1.2).
    pub(super) beliefs: BeliefStore,
    /// Every interned state.
    pub(super) states: StateTable,
    /// The current state.
    pub(super) current: StateId,
    /// The belief set changed since the last snapshot.
    pub(super) state_dirty: bool,
    /// When the next belief goes stale (R1.5): the state must be re-snapshotted then.
    pub(super) next_stale_at: f64,
}

impl Perceived {
    /// No beliefs yet; `states` holds `current`.
    pub(super) fn new(cfg: &LearnerConfig, states: StateTable, current: StateId) -> Self {
        Self {
            beliefs: BeliefStore::new(cfg),
            states,
            current,
            state_dirty: false,
            next_stale_at: f64::INFINITY,
        }
    }

    /// True when the current state still holds at `now`: no belief changed
    /// and none went stale since the last snapshot.
    pub(super) fn is_current(&self, now: f64) -> bool {
        !self.state_dirty && now <= self.next_stale_at
    }

    /// True when a snapshot at `now` would give the current state again:
    /// no belief changed since the last snapshot and the fresh beliefs are
    /// exactly those of the current state (every belief that may have gone
    /// stale was refreshed in time). Then the next staleness time is
    /// recomputed as [`snapshot`](Self::snapshot) would, without building
    /// the state: the periodic re-check of R1.5 allocates nothing.
    pub(super) fn still_current(&mut self, now: f64, belief_timeout_s: f64) -> bool {
        if self.state_dirty {
            return false;
        }
        let store = &self.beliefs;
        let fresh = store.beliefs().iter().filter(|b| !store.is_stale(b, now));
        let known = self.states.get(self.current).beliefs();
        if !fresh.map(|b| b.id).eq(known.iter().map(|b| b.id)) {
            return false;
        }
        self.next_stale_at = self.next_stale_after(now, belief_timeout_s);
        true
    }

    fn next_stale_after(&self, now: f64, belief_timeout_s: f64) -> f64 {
        self.beliefs
            .beliefs()
            .iter()
            .filter(|b| !self.beliefs.is_stale(b, now))
            .map(|b| b.refreshed_at + belief_timeout_s)
            .fold(f64::INFINITY, f64::min)
    }

    /// The state the beliefs make at `now` (R1.4, stale beliefs left out,
    /// R1.5), and when the next of them goes stale, for beliefs that time out
    /// after `belief_timeout_s`.
    pub(super) fn snapshot(&mut self, now: f64, belief_timeout_s: f64) -> State {
        self.state_dirty = false;
        let snap = self.beliefs.snapshot(now);
        self.next_stale_at = self.next_stale_after(now, belief_timeout_s);
        snap
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::PerceptReading;
    use crate::vocab::Vocabulary;

    // R1.5: a belief not refreshed within its timeout leaves the state, and
    // the state is re-snapshotted exactly when that happens.
    #[test]
    fn the_state_is_refreshed_when_a_belief_goes_stale() {
        let cfg = LearnerConfig::default();
        let mut states = StateTable::default();
        let (empty, _) = states.intern(&State::default());
        let mut p = Perceived::new(&cfg, states, empty);
        assert!(p.is_current(0.0));
        let mut vocab = Vocabulary::default();
        let r = [PerceptReading {
            source: "lamp",
            location_mm: None,
            percept: "state",
            value: "on",
            match_value: 1.0,
        }];
        let rep = p.beliefs.update(&mut vocab, 0.0, &r);
        assert!(rep.changed);
        p.state_dirty = true;
        assert!(!p.is_current(0.0));
        let snap = p.snapshot(0.0, cfg.belief_timeout_s);
        assert_eq!(snap.beliefs().len(), 1);
        assert_eq!(p.next_stale_at, cfg.belief_timeout_s);
        assert!(p.is_current(cfg.belief_timeout_s));
        let later = cfg.belief_timeout_s + 0.5;
        assert!(!p.is_current(later), "the belief went stale");
        assert!(p.snapshot(later, cfg.belief_timeout_s).beliefs().is_empty());
        assert_eq!(p.next_stale_at, f64::INFINITY);
        assert!(p.is_current(1e9));
    }

    // R1.5 without a snapshot: a belief refreshed in time keeps the state;
    // one that went stale does not.
    #[test]
    fn a_refreshed_belief_keeps_the_state_without_a_snapshot() {
        let cfg = LearnerConfig::default();
        let timeout = cfg.belief_timeout_s;
        let mut states = StateTable::default();
        let (empty, _) = states.intern(&State::default());
        let mut p = Perceived::new(&cfg, states, empty);
        let mut vocab = Vocabulary::default();
        let r = [PerceptReading {
            source: "lamp",
            location_mm: None,
            percept: "state",
            value: "on",
            match_value: 1.0,
        }];
        assert!(p.still_current(0.0, timeout), "no beliefs, empty state");
        p.beliefs.update(&mut vocab, 0.0, &r);
        p.state_dirty = true;
        assert!(!p.still_current(0.0, timeout), "a change needs a snapshot");
        let snap = p.snapshot(0.0, timeout);
        let (id, _) = p.states.intern(&snap);
        p.current = id;
        // Refreshed at 0.8, checked after the first deadline.
        assert!(!p.beliefs.update(&mut vocab, 0.8, &r).changed);
        let later = timeout + 0.1;
        assert!(!p.is_current(later));
        assert!(p.still_current(later, timeout));
        assert_eq!(p.next_stale_at, 0.8 + timeout);
        assert!(p.is_current(later));
        // Not refreshed again: stale, the state must change.
        assert!(!p.still_current(0.8 + timeout + 0.1, timeout));
    }
}
