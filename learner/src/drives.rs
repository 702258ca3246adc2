//! The motivation system: Novelty and Mastery drives (R5, paper §3.2).
//!
//! Each drive lives in [0, 1], starts at 0.5 and moves by at most the drift
//! magnitude (0.001) per time step (R5.1). Time comes from outside: the caller
//! passes its clock to [`Motivation::advance`], which runs every whole time
//! step up to that instant, so the drives are the same for the same inputs
//! whatever the caller's timing.
//!
//! # Examples
//! ```
//! use sge_learner::drives::Motivation;
//! use sge_learner::LearnerConfig;
//! let cfg = LearnerConfig::default();
//! let mut m = Motivation::new(&cfg);
//! m.on_transition(0.0, (0, 1), 30.0);      // a first-seen change: active for 30 s (R5.2)
//! m.advance(&cfg, 0.0, None);              // the first call sets the step grid
//! m.advance(&cfg, 0.99, None);             // 30 steps of 1/30 s in all
//! assert!((m.novelty() - 0.53).abs() < 1e-9);
//! ```

use std::collections::HashMap;

use crate::config::LearnerConfig;

/// One drive: a value in [0, 1] (R5.1).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Drive {
    value: f64,
}

impl Drive {
    /// A drive at `initial`.
    pub fn new(initial: f64) -> Self {
        Self {
            value: initial.clamp(0.0, 1.0),
        }
    }

    /// The drive's value.
    pub fn value(&self) -> f64 {
        self.value
    }

    /// Moves toward `target` by at most `max_step` (R5.1), staying in [0, 1].
    pub fn step_toward(&mut self, target: f64, max_step: f64) {
        let t = target.clamp(0.0, 1.0);
        let d = (t - self.value).clamp(-max_step, max_step);
        self.value = (self.value + d).clamp(0.0, 1.0);
    }
}

/// The two drives and what they depend on.
#[derive(Debug, Clone)]
pub struct Motivation {
    novelty: Drive,
    mastery: Drive,
    /// R5.2: the Novelty drive drifts up until this learner time.
    active_until: f64,
    /// R5.2: how often each transition `(s1, s2)` was seen this session.
    frequency: HashMap<(u32, u32), u32>,
    /// Time of the next motivation step.
    next_step_at: Option<f64>,
    steps: u64,
}

impl Motivation {
    /// Both drives at their initial value (R5.1).
    pub fn new(cfg: &LearnerConfig) -> Self {
        Self {
            novelty: Drive::new(cfg.drive_initial),
            mastery: Drive::new(cfg.drive_initial),
            active_until: f64::NEG_INFINITY,
            frequency: HashMap::new(),
            next_step_at: None,
            steps: 0,
        }
    }

    /// The Novelty drive's value.
    pub fn novelty(&self) -> f64 {
        self.novelty.value()
    }

    /// The Mastery drive's value.
    pub fn mastery(&self) -> f64 {
        self.mastery.value()
    }

    /// Learner time until which Novelty is active.
    pub fn novelty_active_until(&self) -> f64 {
        self.active_until
    }

    /// Motivation steps run so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// R5.2: a state transition at `now`; returns `dchg = 1 / frequency`.
    /// The active period is `dchg · t_max` from `now`, extended, never
    /// shortened, by overlapping events.
    pub fn on_transition(&mut self, now: f64, key: (u32, u32), t_max: f64) -> f64 {
        let f = self.frequency.entry(key).or_insert(0);
        *f += 1;
        let dchg = 1.0 / f64::from(*f);
        self.active_until = self.active_until.max(now + dchg * t_max);
        dchg
    }

    /// How often a transition was seen.
    pub fn frequency(&self, key: (u32, u32)) -> u32 {
        self.frequency.get(&key).copied().unwrap_or(0)
    }

    /// Runs every motivation step up to `now` (R5). `mastery_target` is the
    /// mean confidence of the relevant tasks (R5.3), `None` when none is relevant.
    /// Returns the number of steps run.
    pub fn advance(&mut self, cfg: &LearnerConfig, now: f64, mastery_target: Option<f64>) -> u32 {
        let next = *self.next_step_at.get_or_insert(now);
        let mut t = next;
        let mut n = 0;
        while t <= now {
            // R5.2: toward 1 while active, else toward 0.
            let target = if t < self.active_until { 1.0 } else { 0.0 };
            self.novelty.step_toward(target, cfg.drive_drift);
            // R5.3: toward the mean relevant confidence, else drift to 0.
            self.mastery
                .step_toward(mastery_target.unwrap_or(0.0), cfg.drive_drift);
            n += 1;
            self.steps += 1;
            t = next + f64::from(n) * cfg.tick_s;
        }
        self.next_step_at = Some(t);
        n
    }

    /// Time of the next motivation step, if any step ran.
    pub fn next_step_at(&self) -> Option<f64> {
        self.next_step_at
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drift_is_at_most_one_thousandth_per_step() {
        // R5.1: drift magnitude 0.001 = the maximum change in one step.
        let cfg = LearnerConfig::default();
        // Per single step, exactly: run step by step.
        let mut m = Motivation::new(&cfg);
        m.on_transition(0.0, (1, 2), cfg.novelty_t_max_s);
        let mut t = 0.0;
        let mut prev = m.novelty();
        for _ in 0..100 {
            let n = m.advance(&cfg, t, Some(1.0));
            assert!(n <= 1);
            assert!((m.novelty() - prev).abs() <= 0.001 + 1e-12);
            assert!(m.mastery() <= 0.5 + 0.001 * m.steps() as f64 + 1e-9);
            prev = m.novelty();
            t += cfg.tick_s;
        }
    }

    #[test]
    fn drives_start_at_half_and_stay_in_unit_range() {
        // R5.1
        let cfg = LearnerConfig::default();
        let mut m = Motivation::new(&cfg);
        assert_eq!((m.novelty(), m.mastery()), (0.5, 0.5));
        m.advance(&cfg, 0.0, None); // the first call sets the step grid's origin
        m.advance(&cfg, 100.0, None);
        assert_eq!((m.novelty(), m.mastery()), (0.0, 0.0));
        m.on_transition(100.0, (0, 1), 1e6);
        m.advance(&cfg, 1000.0, Some(5.0));
        assert_eq!((m.novelty(), m.mastery()), (1.0, 1.0));
    }

    #[test]
    fn novelty_active_time_is_t_max_over_frequency() {
        // R5.2: t = dchg · t_max, dchg = 1 / frequency(s1, s2).
        let cfg = LearnerConfig::default();
        let mut m = Motivation::new(&cfg);
        for f in 1..=5u32 {
            let now = 1000.0 * f64::from(f);
            let d = m.on_transition(now, (3, 4), cfg.novelty_t_max_s);
            assert_eq!(d, 1.0 / f64::from(f));
            assert!((m.novelty_active_until() - (now + 30.0 / f64::from(f))).abs() < 1e-9);
            assert_eq!(m.frequency((3, 4)), f);
        }
        // Another transition has its own count.
        assert_eq!(m.on_transition(9000.0, (4, 3), cfg.novelty_t_max_s), 1.0);
        // Overlap extends to the latest end, never shortens.
        let mut m = Motivation::new(&cfg);
        m.on_transition(0.0, (1, 2), 30.0); // until 30
        m.on_transition(1.0, (1, 2), 30.0); // 1 + 15 = 16 < 30
        assert_eq!(m.novelty_active_until(), 30.0);
    }

    #[test]
    fn novelty_rises_during_the_active_time_and_falls_after() {
        // R5.2 measured through the drive itself: a first-seen change keeps the
        // drive rising for 30 s (900 steps), then it drifts down.
        let cfg = LearnerConfig::default();
        let mut m = Motivation::new(&cfg);
        m.advance(&cfg, 0.0, None); // one step at t=0: 0.499
        m.on_transition(0.0, (1, 2), cfg.novelty_t_max_s);
        let mut rising_steps = 0;
        let mut prev = m.novelty();
        let mut t = 0.0;
        for _ in 0..3000 {
            t += cfg.tick_s;
            m.advance(&cfg, t, None);
            if m.novelty() > prev {
                rising_steps += 1;
            }
            prev = m.novelty();
        }
        // Active for 30 s at 30 steps/s, saturating at 1.0 after 501 steps.
        assert_eq!(rising_steps, 501);
        assert!(m.novelty() < 0.5);
        let mut m = Motivation::new(&cfg);
        m.on_transition(0.0, (1, 2), 0.19); // active 0.19 s: 6 steps (t = 0, 1/30, ..., 5/30)
        m.advance(&cfg, 0.0, None);
        m.advance(&cfg, 9.5 * cfg.tick_s, None);
        // 6 steps up from 0.5, then 4 steps down.
        assert!((m.novelty() - 0.502).abs() < 1e-9, "{}", m.novelty());
    }

    #[test]
    fn mastery_follows_the_mean_confidence() {
        // R5.3: moves toward the average by ≤ 0.001 per step; toward 0 when no task is relevant.
        let cfg = LearnerConfig::default();
        let mut m = Motivation::new(&cfg);
        m.advance(&cfg, 0.0, Some(0.75));
        m.advance(&cfg, 100.0, Some(0.75));
        assert!((m.mastery() - 0.75).abs() < 1e-12);
        m.advance(&cfg, 100.0 + 10.0 * cfg.tick_s + 1e-9, None);
        // 10 or 11 steps down, depending on where the step grid falls.
        assert!((0.7389..=0.7401).contains(&m.mastery()), "{}", m.mastery());
    }
}
