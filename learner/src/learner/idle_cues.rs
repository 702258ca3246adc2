//! Intermittent idle cues (R8): blinks, gaze shifts and body motion at
//! jittered intervals, from their own random stream so that they never
//! change the learner's decisions.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::event::{EventKind, LearnerEvent};
use crate::transparency::{CueKind, TransparencyCue};

/// The idle-cue schedule.
#[derive(Debug, Clone)]
pub(super) struct IdleCues {
    rng: ChaCha8Rng,
    next_at: f64,
}

impl IdleCues {
    /// The schedule of a learner seeded with `seed`; the first cue at `interval_s`.
    pub(super) fn new(seed: u64, interval_s: f64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5EED_C0E5),
            next_at: interval_s,
        }
    }

    /// Pushes every cue due by `now` onto `events`, each at its own time; the
    /// next one comes `interval_s × U[0.5, 1.5)` later. Nothing when
    /// `interval_s ≤ 0` (idle cues off).
    pub(super) fn fire_due(&mut self, now: f64, interval_s: f64, events: &mut Vec<LearnerEvent>) {
        if interval_s <= 0.0 {
            return;
        }
        while now >= self.next_at {
            let at = self.next_at;
            let kind =
                [CueKind::Blink, CueKind::GazeShift, CueKind::BodyMotion][self.rng.gen_range(0..3)];
            let cue = TransparencyCue {
                kind,
                target: None,
                at,
                duration_s: 0.0,
            };
            events.push(LearnerEvent {
                at,
                kind: EventKind::Cue(cue),
            });
            self.next_at += interval_s * (0.5 + self.rng.gen::<f64>());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cues(events: &[LearnerEvent]) -> Vec<(f64, CueKind)> {
        events
            .iter()
            .map(|e| match &e.kind {
                EventKind::Cue(c) => (c.at, c.kind),
                other => panic!("not a cue: {other:?}"),
            })
            .collect()
    }

    // R8: idle cues come at jittered intervals, each stamped with its own time.
    #[test]
    fn cues_fire_at_jittered_intervals_in_order() {
        let mut idle = IdleCues::new(3, 4.0);
        let mut events = Vec::new();
        idle.fire_due(3.9, 4.0, &mut events);
        assert!(events.is_empty());
        idle.fire_due(40.0, 4.0, &mut events);
        let got = cues(&events);
        assert!(got.len() >= 7 && got.len() <= 20, "{got:?}");
        assert_eq!(got[0].0, 4.0);
        for w in got.windows(2) {
            let gap = w[1].0 - w[0].0;
            assert!((2.0..6.0).contains(&gap), "gap {gap}");
        }
        for (_, kind) in &got {
            assert!(matches!(
                kind,
                CueKind::Blink | CueKind::GazeShift | CueKind::BodyMotion
            ));
        }
        assert!(got.iter().all(|(at, _)| *at <= 40.0));
    }

    // R8: the same seed gives the same cues; interval 0 turns them off.
    #[test]
    fn cues_replay_from_the_seed_and_can_be_off() {
        let run = |seed| {
            let mut idle = IdleCues::new(seed, 2.0);
            let mut events = Vec::new();
            idle.fire_due(30.0, 2.0, &mut events);
            cues(&events)
        };
        assert_eq!(run(9), run(9));
        let mut off = IdleCues::new(9, 0.0);
        let mut events = Vec::new();
        off.fire_due(1e6, 0.0, &mut events);
        assert!(events.is_empty());
    }
}
