//! Synthetic task sets for benchmarks and allocation tests of the learning
//! update (R4.4).
//!
//! Builds `n_states` random states of six beliefs with four percepts each,
//! `n_tasks` tasks whose goals come from random state changes, extends every
//! task over the states by warming it up with the experience stream, and
//! returns the stream of experiences to replay.
//!
//! # Examples
//! ```
//! use sge_learner::testing::SyntheticTasks;
//! let mut s = SyntheticTasks::new(100, 64, 5);
//! let updated = s.replay(1_000);
//! assert!(updated > 0);
//! ```

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::belief::BeliefId;
use crate::config::LearnerConfig;
use crate::feature::FeatureMap;
use crate::goal::Goal;
use crate::state::{State, StateBelief, StateId, StateTable};
use crate::task::TaskSet;
use crate::vocab::Symbol;

/// A task set in steady state and a stream of experiences over known states.
pub struct SyntheticTasks {
    /// The configuration used.
    pub cfg: LearnerConfig,
    /// The interned states.
    pub states: StateTable,
    /// The tasks.
    pub tasks: TaskSet,
    /// Experiences `(s1, a, s2)` to replay.
    pub experiences: Vec<(StateId, usize, StateId)>,
    next: usize,
}

impl SyntheticTasks {
    /// `n_tasks` tasks over `n_states` states, 5 actions, seeded.
    pub fn new(n_tasks: usize, n_states: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cfg = LearnerConfig::default();
        let mut states = StateTable::default();
        let n_actions = 5;
        let mut tasks = TaskSet::new(n_actions);
        let mut ids = Vec::new();
        while ids.len() < n_states.max(2) {
            let s = State::new(
                (0..6u32)
                    .map(|b| StateBelief {
                        id: BeliefId(b),
                        features: FeatureMap::from_pairs([
                            (Symbol(0), Symbol(100 + b)),
                            (Symbol(1), Symbol(200 + rng.gen_range(0..3))),
                            (Symbol(2), Symbol(300 + rng.gen_range(0..2))),
                            (Symbol(3), Symbol(400)),
                        ]),
                    })
                    .collect(),
            );
            let (id, new) = states.intern(&s);
            if new {
                tasks.on_new_state(&states, id);
                ids.push(id);
            }
        }
        let experiences: Vec<_> = (0..4096)
            .map(|_| {
                (
                    ids[rng.gen_range(0..ids.len())],
                    rng.gen_range(0..n_actions),
                    ids[rng.gen_range(0..ids.len())],
                )
            })
            .collect();
        let mut made = 0;
        for &(s1, _, s2) in experiences.iter().cycle() {
            if made == n_tasks {
                break;
            }
            if let Some(g) = Goal::infer(states.get(s1), states.get(s2)) {
                tasks.create(&cfg, &states, g, s1, 0.0);
                made += 1;
            }
        }
        let mut me = Self {
            cfg,
            states,
            tasks,
            experiences,
            next: 0,
        };
        me.warm_up();
        me
    }

    /// Replays the stream until an entire pass extends no initiation set.
    pub fn warm_up(&mut self) {
        loop {
            let mut extended = 0;
            for i in 0..self.experiences.len() {
                let (s1, a, s2) = self.experiences[i];
                extended += self
                    .tasks
                    .learn(&self.cfg, &self.states, s1, a, s2, None)
                    .extended;
            }
            if extended == 0 {
                break;
            }
        }
    }

    /// Applies the next `n` experiences of the stream (R4); returns the number of task updates.
    pub fn replay(&mut self, n: usize) -> u64 {
        let mut updated = 0u64;
        for _ in 0..n {
            let (s1, a, s2) = self.experiences[self.next];
            self.next = (self.next + 1) % self.experiences.len();
            updated += u64::from(
                self.tasks
                    .learn(&self.cfg, &self.states, s1, a, s2, None)
                    .updated,
            );
        }
        updated
    }

    /// Applies one experience (R4).
    pub fn one(&mut self) -> crate::task::ExperienceReport {
        let (s1, a, s2) = self.experiences[self.next];
        self.next = (self.next + 1) % self.experiences.len();
        self.tasks.learn(&self.cfg, &self.states, s1, a, s2, None)
    }
}
