//! Digests of the learner's tasks, the same in every process and run: a
//! task's digest covers its id, goal, initiation patterns, every Q value (by
//! its bits), labels, attempts, successes, creation time and origin; the
//! task set's digest combines the task digests in order. The live core
//! publishes them (`sge/core/step`, `sge/core/task`), the learner replay
//! recomputes them: equal digests mean equal task sets.
//!
//! Computing them allocates nothing in steady state (the step's allocation
//! budget, `services/core/tests/step_allocations.rs`); a summary
//! ([`summary`]), made only for a task that changed, does.
//!
//! # Examples
//!
//! ```
//! use sge_learner::{ActionSpec, Learner, LearnerConfig};
//! use sge_step::schedule::digest::{set_digest, task_digest};
//!
//! let leo = Learner::new(LearnerConfig::default(), vec![ActionSpec::new("Press", Some("button"))], 1).unwrap();
//! // No tasks yet: the digest of the empty set, the same every time.
//! assert_eq!(set_digest(&leo), set_digest(&leo));
//! assert!(leo.tasks().iter().map(task_digest).next().is_none());
//! ```

use sge_learner::feature::FeatureMap;
use sge_learner::{Learner, Task};
use sge_types::trace::MAX_TASK_LABELS;
use sge_types::TaskSummary;

use crate::wire::fit;

/// A word-at-a-time mixing hash (stable: no per-process seed).
#[derive(Debug, Clone, Copy)]
struct Mix(u64);

impl Mix {
    fn new() -> Self {
        Self(0x243f_6a88_85a3_08d3)
    }
    fn word(&mut self, w: u64) {
        self.0 = (self.0.rotate_left(23) ^ w).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }
    fn bytes(&mut self, b: &[u8]) {
        self.word(b.len() as u64);
        for c in b.chunks(8) {
            let mut w = [0u8; 8];
            w[..c.len()].copy_from_slice(c);
            self.word(u64::from_le_bytes(w));
        }
    }
    fn features(&mut self, f: &FeatureMap) {
        self.word(f.len() as u64);
        for (k, v) in f.iter() {
            self.word(u64::from(k.0) << 32 | u64::from(v.0));
        }
    }
    fn finish(self) -> u64 {
        let mut x = self.0;
        x ^= x >> 31;
        x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
        x ^ (x >> 29)
    }
}

/// The digest of one task.
pub fn task_digest(t: &Task) -> u64 {
    let mut h = Mix::new();
    h.word(u64::from(t.id.0));
    h.word(t.goal.beliefs().len() as u64);
    for b in t.goal.beliefs() {
        h.features(&b.criteria);
        h.features(&b.expectation);
    }
    h.word(t.initiation.len() as u64);
    for p in &t.initiation {
        h.word(p.beliefs().len() as u64);
        for f in p.beliefs() {
            h.features(f);
        }
    }
    h.word(t.q.len() as u64);
    for q in &t.q {
        h.word(q.to_bits());
    }
    h.word(t.labels.len() as u64);
    for l in &t.labels {
        h.bytes(l.as_bytes());
    }
    h.word(u64::from(t.attempts) << 32 | u64::from(t.successes));
    h.word(t.created_at.to_bits());
    h.word(t.generalized_from.len() as u64);
    for g in &t.generalized_from {
        h.word(u64::from(g.0));
    }
    h.finish()
}

/// The digest of the whole task set (the task digests in order).
pub fn set_digest(learner: &Learner) -> u64 {
    let mut h = Mix::new();
    h.word(learner.tasks().len() as u64);
    for t in learner.tasks() {
        h.word(task_digest(t));
    }
    h.finish()
}

/// The wire summary of `t` after step `step`.
pub fn summary(learner: &Learner, t: &Task, step: u64) -> TaskSummary {
    let goal = learner.describe_goal(&t.goal);
    let mut labels = [sge_types::FixedStr::EMPTY; MAX_TASK_LABELS];
    for (slot, l) in labels.iter_mut().zip(&t.labels) {
        *slot = fit(l);
    }
    TaskSummary {
        step,
        digest: task_digest(t),
        q_sum: t.q.iter().sum(),
        q_max: t
            .q
            .iter()
            .copied()
            .fold(None, |m: Option<f64>, q| Some(m.map_or(q, |m| m.max(q))))
            .unwrap_or(0.0),
        created_at_s: t.created_at,
        task_id: t.id.0,
        attempts: t.attempts,
        successes: t.successes,
        patterns: u32::try_from(t.initiation.len()).unwrap_or(u32::MAX),
        q_entries: u32::try_from(t.q.len()).unwrap_or(u32::MAX),
        label_count: t.labels.len().min(MAX_TASK_LABELS) as u8,
        removed: 0,
        goal_truncated: u8::from(goal.len() > 128),
        _pad: 0,
        labels,
        goal: fit(&goal),
    }
}

/// Every task of `learner`, summarized after step `step`.
pub fn summaries(learner: &Learner, step: u64) -> Vec<TaskSummary> {
    learner
        .tasks()
        .iter()
        .map(|t| summary(learner, t, step))
        .collect()
}

/// The task digests of the last step, to list what a step changed.
#[derive(Debug, Default)]
pub(super) struct TaskDigests {
    /// `(task id, digest)` after the last step, in task order.
    last: Vec<(u32, u64)>,
    /// Reused buffer for the new digests.
    now: Vec<(u32, u64)>,
    /// The tasks the last step changed or removed.
    changed: Vec<TaskSummary>,
}

impl TaskDigests {
    /// Digests the task set after step `step`; returns the set's digest and
    /// size, and keeps the summaries of the tasks that changed.
    pub(super) fn update(&mut self, learner: &Learner, step: u64) -> (u64, u32) {
        self.changed.clear();
        self.now.clear();
        let mut h = Mix::new();
        h.word(learner.tasks().len() as u64);
        for t in learner.tasks() {
            let d = task_digest(t);
            h.word(d);
            self.now.push((t.id.0, d));
        }
        if self.now != self.last {
            for t in learner.tasks() {
                let d = self.now.iter().find(|(id, _)| *id == t.id.0).map(|x| x.1);
                if !self.last.iter().any(|x| Some(*x) == d.map(|d| (t.id.0, d))) {
                    self.changed.push(summary(learner, t, step));
                }
            }
            for (id, _) in &self.last {
                if !self.now.iter().any(|(n, _)| n == id) {
                    self.changed.push(TaskSummary {
                        step,
                        task_id: *id,
                        removed: 1,
                        ..TaskSummary::EMPTY
                    });
                }
            }
            std::mem::swap(&mut self.last, &mut self.now);
        }
        let count = u32::try_from(learner.tasks().len()).unwrap_or(u32::MAX);
        (h.finish(), count)
    }

    /// The tasks the last update changed or removed.
    pub(super) fn changed(&self) -> &[TaskSummary] {
        &self.changed
    }
}
