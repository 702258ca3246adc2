//! The learner: beliefs, drives, behaviors, tasks and transparency in one
//! deterministic state machine (R1–R9).
//!
//! The caller owns the world and the clock. It feeds percept readings with
//! [`Learner::perceive`], scaffolding with [`Learner::hear`], and advances the
//! learner's time with [`Learner::advance`], which returns the next action to
//! perform when the robot is idle. When the action is done (and the new
//! percepts fed) the caller reports [`Learner::action_completed`]; that
//! experience is learned by every task (R4). Events and cues accumulate and are
//! taken with [`Learner::drain_events`]. A seed and these inputs fully
//! determine every output.
//!
//! One concern a file: this one holds the [`Learner`], perception (R1) and
//! the decision loop (R5, R7); `acting` the action in progress, task
//! executions and experience (R3.3, R4, R7.2, R7.3); `novelty` the Novelty
//! behavior and generalization (R2, R3.2, R6, R7.1); `social` the human's
//! scaffolding (R9) with `label_evidence` (R9.3); `transitions` (R5.2),
//! `perceived` (R1.5), `redirects` (R6), `idle_cues` (R8) and `types` (the
//! public [`ActionSpec`], [`Decision`], [`LearnerNewError`]).
//!
//! # Examples
//! ```
//! use sge_learner::{ActionSpec, Learner, LearnerConfig, PerceptReading};
//! let actions = vec![ActionSpec::new("Toggle", Some("lamp"))];
//! let mut leo = Learner::new(LearnerConfig::default(), actions, 7).unwrap();
//! let mut on = false;
//! let mut now = 0.0;
//! for _ in 0..40 {
//!     let value = if on { "on" } else { "off" };
//!     let r = [PerceptReading { source: "lamp", location_mm: None, percept: "state", value, match_value: 1.0 }];
//!     leo.perceive(now, &r);
//!     if let Some(d) = leo.advance(now) {
//!         on = !on; // the world executes the action
//!         now += 3.0;
//!         let value = if on { "on" } else { "off" };
//!         let r = [PerceptReading { source: "lamp", location_mm: None, percept: "state", value, match_value: 1.0 }];
//!         leo.perceive(now, &r);
//!         leo.action_completed(now);
//!         assert_eq!(d.action, 0);
//!     }
//!     now += 1.0;
//! }
//! assert!(!leo.tasks().is_empty()); // it made tasks of "on" and "off"
//! ```

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::behavior::{Availability, Behavior};
use crate::belief::{BeliefStore, PerceptReading, PerceptionReport};
use crate::config::LearnerConfig;
use crate::drives::Motivation;
use crate::event::{EventKind, LearnerEvent};
use crate::goal::Goal;
use crate::state::{State, StateId, StateTable};
use crate::task::{Task, TaskId, TaskSet};
use crate::transparency::{CueKind, TransparencyCue};
use crate::vocab::Vocabulary;

mod acting;
mod idle_cues;
mod label_evidence;
mod novelty;
mod perceived;
mod redirects;
mod social;
mod transitions;
mod types;

use acting::Doing;
use idle_cues::IdleCues;
use perceived::Perceived;
use redirects::Redirects;
use social::Social;
use transitions::Transitions;
pub use types::{ActionSpec, Decision, LearnerNewError};

/// The Socially Guided Exploration learner.
///
/// Its state, by concern: the beliefs and the state they make (R1), the tasks
/// (R3, R4) and their generalization redirects (R6), the drives (R5) and the
/// transitions they count, what the robot can do and is doing (R3.3, R7), the
/// human's pending scaffolding (R9), and the idle cues (R8).
#[derive(Debug, Clone)]
pub struct Learner {
    cfg: LearnerConfig,
    /// Every decision's randomness (behaviors, ties, termination).
    rng: ChaCha8Rng,
    vocab: Vocabulary,
    perception: Perceived,
    tasks: TaskSet,
    redirect: Redirects,
    motivation: Motivation,
    transitions: Transitions,
    doing: Doing,
    social: Social,
    idle: IdleCues,
    now: f64,
    events: Vec<LearnerEvent>,
}

impl Learner {
    /// A learner for a robot with `actions`, seeded with `seed`.
    pub fn new(
        cfg: LearnerConfig,
        actions: Vec<ActionSpec>,
        seed: u64,
    ) -> Result<Self, LearnerNewError> {
        cfg.validate()?;
        if actions.is_empty() {
            return Err(LearnerNewError::NoActions);
        }
        for (i, a) in actions.iter().enumerate() {
            if actions[..i].iter().any(|b| b.name == a.name) {
                return Err(LearnerNewError::DuplicateAction(a.name.clone()));
            }
        }
        let mut states = StateTable::default();
        let mut tasks = TaskSet::new(actions.len());
        let (current, _) = states.intern(&State::default());
        tasks.on_new_state(&states, current);
        Ok(Self {
            perception: Perceived::new(&cfg, states, current),
            motivation: Motivation::new(&cfg),
            rng: ChaCha8Rng::seed_from_u64(seed),
            idle: IdleCues::new(seed, cfg.idle_cue_interval_s),
            vocab: Vocabulary::default(),
            tasks,
            redirect: Redirects::default(),
            transitions: Transitions::default(),
            doing: Doing::new(actions),
            social: Social::default(),
            now: f64::NEG_INFINITY,
            events: Vec::new(),
            cfg,
        })
    }

    // ----- accessors -----

    /// The configuration.
    pub fn config(&self) -> &LearnerConfig {
        &self.cfg
    }

    /// The robot's actions.
    pub fn actions(&self) -> &[ActionSpec] {
        &self.doing.actions
    }

    /// How often each action was executed (R7.3).
    pub fn executed_counts(&self) -> &[u64] {
        &self.doing.executed
    }

    /// The tasks.
    pub fn tasks(&self) -> &[Task] {
        self.tasks.tasks()
    }

    /// The task set with its caches.
    pub fn task_set(&self) -> &TaskSet {
        &self.tasks
    }

    /// The vocabulary of percept names and values.
    pub fn vocab(&self) -> &Vocabulary {
        &self.vocab
    }

    /// The belief store.
    pub fn beliefs(&self) -> &BeliefStore {
        &self.perception.beliefs
    }

    /// Every interned state.
    pub fn states(&self) -> &StateTable {
        &self.perception.states
    }

    /// The current state's id.
    pub fn current_state(&self) -> StateId {
        self.perception.current
    }

    /// (Novelty, Mastery) drive values.
    pub fn drives(&self) -> (f64, f64) {
        (self.motivation.novelty(), self.motivation.mastery())
    }

    /// True when no action is in progress.
    pub fn is_idle(&self) -> bool {
        self.doing.acting.is_none()
    }

    /// The task being executed, if any.
    pub fn executing(&self) -> Option<TaskId> {
        self.doing.execution.as_ref().map(|e| e.task)
    }

    /// A goal rendered with this learner's vocabulary.
    pub fn describe_goal(&self, g: &Goal) -> String {
        g.display(&self.vocab)
    }

    /// The current id of a task that may have been generalized into another.
    pub fn resolve(&self, id: TaskId) -> TaskId {
        self.redirect.resolve(id)
    }

    /// The greedy action of a task in a state (ties: lowest index), if relevant.
    pub fn greedy_action(&self, task: TaskId, s: StateId) -> Option<usize> {
        let q = self.tasks.q(task, s)?;
        let mut best = 0;
        for (i, v) in q.iter().enumerate() {
            if *v > q[best] {
                best = i;
            }
        }
        Some(best)
    }

    /// Takes the accumulated events.
    pub fn drain_events(&mut self) -> std::vec::Drain<'_, LearnerEvent> {
        self.events.drain(..)
    }

    /// True when some expectation of `task` has `percept = value` (R10.4).
    pub fn task_expects(&self, task: &Task, percept: &str, value: &str) -> bool {
        match (self.vocab.get(percept), self.vocab.get(value)) {
            (Some(k), Some(v)) => task.goal.expects(k, v),
            _ => false,
        }
    }

    fn emit(&mut self, kind: EventKind) {
        self.events.push(LearnerEvent { at: self.now, kind });
    }

    fn cue(&mut self, kind: CueKind, target: Option<String>) {
        let duration_s = if kind.is_expression() {
            self.cfg.expression_seconds
        } else {
            0.0
        };
        let cue = TransparencyCue {
            kind,
            target,
            at: self.now,
            duration_s,
        };
        self.emit(EventKind::Cue(cue));
    }

    fn set_now(&mut self, now: f64) {
        if now > self.now {
            self.now = now;
        }
    }

    // ----- perception (R1) -----

    /// Merges percept readings at learner time `now` (R1.1–R1.3).
    pub fn perceive(&mut self, now: f64, readings: &[PerceptReading<'_>]) -> PerceptionReport {
        self.set_now(now);
        let rep = self
            .perception
            .beliefs
            .update(&mut self.vocab, self.now, readings);
        if rep.changed {
            // A confirmation of the known state needs no new snapshot; a
            // belief about to go stale is caught by `next_stale_at`.
            self.perception.state_dirty = true;
        }
        self.refresh_state();
        rep
    }

    /// Re-snapshots the belief set when it changed or a belief may have gone stale (R1.5).
    fn refresh_state(&mut self) {
        if self.perception.is_current(self.now)
            || self
                .perception
                .still_current(self.now, self.cfg.belief_timeout_s)
        {
            return;
        }
        let snap = self
            .perception
            .snapshot(self.now, self.cfg.belief_timeout_s);
        let (id, new) = self.perception.states.intern(&snap);
        if new {
            self.tasks.on_new_state(&self.perception.states, id);
        }
        if id != self.perception.current {
            let prev = self.perception.current;
            self.perception.current = id;
            if self.doing.acting.is_none() {
                // A change nobody's action caused (the human, the box itself):
                // a transition for Novelty (R5.2), not an experience.
                self.record_transition(prev, None, id);
            }
        }
    }

    fn record_transition(&mut self, s1: StateId, action: Option<usize>, s2: StateId) {
        if self.transitions.record(s1, action, s2).is_none() {
            return;
        }
        // R5.2: every state change counts toward its frequency.
        self.motivation
            .on_transition(self.now, (s1.0, s2.0), self.cfg.novelty_t_max_s);
        self.transitions.novelty_at_transition = self.motivation.novelty();
    }

    // ----- time and decisions (R5, R7) -----

    /// Advances the learner's clock to `now`: drives step (R5), stale beliefs
    /// leave (R1.5), pending social triggers expire, intermittent cues fire.
    /// When idle, returns the next action to perform (R7).
    pub fn advance(&mut self, now: f64) -> Option<Decision> {
        self.set_now(now);
        self.refresh_state();
        let target = self.tasks.mean_relevant_confidence(self.perception.current);
        self.motivation.advance(&self.cfg, self.now, target);
        self.expire_pending();
        self.idle_cues();
        if self.doing.acting.is_some() || self.now < self.doing.ready_at {
            return None;
        }
        if let Some(d) = self.continue_execution() {
            return Some(d);
        }
        // At most one Novelty run per call, then an action.
        for _ in 0..3 {
            let av = self.availability();
            let weights = av.weights(&self.cfg);
            let u: f64 = self.rng.gen();
            let behavior = av.choose(&self.cfg, u);
            self.emit(EventKind::BehaviorSelected { behavior, weights });
            let (novelty, mastery) = self.drives();
            self.emit(EventKind::Drives { novelty, mastery });
            match behavior {
                Behavior::Novelty => self.run_novelty(),
                Behavior::Mastery => {
                    if let Some(d) = self.start_mastery() {
                        return Some(d);
                    }
                }
                Behavior::Explore => return Some(self.run_explore()),
            }
        }
        Some(self.run_explore())
    }

    fn availability(&self) -> Availability {
        let (novelty, mastery) = self.drives();
        let unconsumed = self.transitions.unconsumed();
        let relevant = self
            .tasks
            .relevant_in(self.perception.current)
            .next()
            .is_some();
        Availability {
            // "Rising": the drive is in an event's active period (R5.2), climbing
            // or held at 1.0, and at or above its value at the last transition.
            novelty: self.cfg.novelty_enabled
                && unconsumed
                && novelty >= self.cfg.novelty_available_threshold
                && self.now < self.motivation.novelty_active_until()
                && novelty >= self.transitions.novelty_at_transition,
            mastery: mastery < self.cfg.mastery_low_threshold && relevant,
            explore: novelty < self.cfg.novelty_low_threshold
                || mastery >= self.cfg.mastery_high_threshold,
            social_novelty: self.social.pending_label.is_some(),
            social_mastery: self.social.pending_test.is_some(),
            social_explore: self.social.pending_suggestion.is_some(),
        }
    }

    /// R8: the intermittent idle cues due by now.
    fn idle_cues(&mut self) {
        self.idle
            .fire_due(self.now, self.cfg.idle_cue_interval_s, &mut self.events);
    }

    // ----- checkpoint support (`crate::checkpoint`) -----

    /// The vocabulary and the task set, mutably, with the state table (to
    /// re-intern and insert checkpointed tasks with their caches).
    pub(crate) fn checkpoint_parts(&mut self) -> (&mut Vocabulary, &mut TaskSet, &StateTable) {
        (&mut self.vocab, &mut self.tasks, &self.perception.states)
    }
}
