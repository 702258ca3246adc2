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

use std::collections::BTreeMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::behavior::{Availability, Behavior};
use crate::belief::{BeliefStore, PerceptReading, PerceptionReport};
use crate::config::LearnerConfig;
use crate::drives::Motivation;
use crate::event::{EventKind, LearnerEvent, ScaffoldProblem};
use crate::generalize::generalize_all;
use crate::goal::{Goal, GoalBelief};
use crate::scaffold::{Polarity, Scaffold};
use crate::state::{State, StateId, StateTable};
use crate::task::{Task, TaskId, TaskSet};
use crate::transparency::{CueKind, TransparencyCue};
use crate::vocab::{Symbol, Vocabulary};

/// Stands for "any value" in the label evidence table (R9.3).
const ANY_VALUE: Symbol = Symbol(u32::MAX);

/// One of the robot's primitive actions, as the learner knows it: a name and
/// the object it acts on (for the "look at the object acted on" cue).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ActionSpec {
    /// The action's name.
    pub name: String,
    /// The source name of the object it acts on.
    pub object: Option<String>,
}

impl ActionSpec {
    /// An action named `name` acting on `object`.
    pub fn new(name: &str, object: Option<&str>) -> Self {
        Self {
            name: name.to_owned(),
            object: object.map(str::to_owned),
        }
    }
}

/// Why a learner could not be built.
#[derive(Debug, thiserror::Error)]
pub enum LearnerNewError {
    /// The configuration is out of range.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigLoadError),
    /// The robot has no action.
    #[error("the robot must have at least one action")]
    NoActions,
    /// Two actions share a name.
    #[error("duplicate action name {0:?}")]
    DuplicateAction(String),
}

/// The next action the learner wants performed.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// Index into the learner's actions.
    pub action: usize,
    /// The behavior that chose it.
    pub behavior: Behavior,
    /// The task being executed, if any.
    pub task: Option<TaskId>,
    /// True when it is a human-suggested action.
    pub suggested: bool,
    /// Learner time at which it starts.
    pub started_at: f64,
}

#[derive(Debug, Clone)]
struct Acting {
    action: usize,
    s1: StateId,
    task: Option<TaskId>,
    suggested: bool,
    /// R9.2: feedback heard during the action.
    shaping: f64,
    /// A label heard during the action names the change it completes.
    labels_heard: Vec<String>,
}

#[derive(Debug, Clone, Copy)]
struct Transition {
    s1: StateId,
    action: Option<usize>,
    s2: StateId,
    seq: u64,
}

#[derive(Debug, Clone)]
struct Execution {
    task: TaskId,
    steps: u32,
    /// A human task test: outside `S_task` the robot tries actions instead of giving up.
    test: bool,
}

#[derive(Debug, Clone)]
struct BoundLabel {
    labels: Vec<String>,
    transition: Transition,
    at: f64,
}

#[derive(Debug, Clone, Copy)]
struct LastExperience {
    s1: StateId,
    action: usize,
    task: Option<TaskId>,
    at: f64,
    shaped: bool,
}

#[derive(Debug, Clone, Copy)]
struct LastAttempt {
    task: TaskId,
    at: f64,
    success: bool,
    judged: bool,
}

/// The Socially Guided Exploration learner.
#[derive(Debug, Clone)]
pub struct Learner {
    cfg: LearnerConfig,
    rng: ChaCha8Rng,
    cue_rng: ChaCha8Rng,
    vocab: Vocabulary,
    beliefs: BeliefStore,
    states: StateTable,
    tasks: TaskSet,
    motivation: Motivation,
    actions: Vec<ActionSpec>,
    executed: Vec<u64>,
    now: f64,
    current: StateId,
    state_dirty: bool,
    next_stale_at: f64,
    acting: Option<Acting>,
    execution: Option<Execution>,
    last_transition: Option<Transition>,
    transition_seq: u64,
    novelty_done_seq: u64,
    novelty_at_transition: f64,
    pending_suggestion: Option<(usize, f64)>,
    pending_test: Option<(TaskId, f64)>,
    pending_label: Option<BoundLabel>,
    pending_pre_label: Option<(String, f64, u64)>,
    last_experience: Option<LastExperience>,
    last_attempt: Option<LastAttempt>,
    redirect: BTreeMap<TaskId, TaskId>,
    label_evidence: BTreeMap<String, BTreeMap<(Symbol, Symbol), u32>>,
    next_idle_cue_at: f64,
    ready_at: f64,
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
            beliefs: BeliefStore::new(&cfg),
            motivation: Motivation::new(&cfg),
            rng: ChaCha8Rng::seed_from_u64(seed),
            cue_rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5EED_C0E5),
            vocab: Vocabulary::default(),
            states,
            tasks,
            executed: vec![0; actions.len()],
            actions,
            now: f64::NEG_INFINITY,
            current,
            state_dirty: false,
            next_stale_at: f64::INFINITY,
            acting: None,
            execution: None,
            last_transition: None,
            transition_seq: 0,
            novelty_done_seq: 0,
            novelty_at_transition: 0.0,
            pending_suggestion: None,
            pending_test: None,
            pending_label: None,
            pending_pre_label: None,
            last_experience: None,
            last_attempt: None,
            redirect: BTreeMap::new(),
            label_evidence: BTreeMap::new(),
            next_idle_cue_at: cfg.idle_cue_interval_s,
            ready_at: f64::NEG_INFINITY,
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
        &self.actions
    }

    /// How often each action was executed (R7.3).
    pub fn executed_counts(&self) -> &[u64] {
        &self.executed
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
        &self.beliefs
    }

    /// Every interned state.
    pub fn states(&self) -> &StateTable {
        &self.states
    }

    /// The current state's id.
    pub fn current_state(&self) -> StateId {
        self.current
    }

    /// (Novelty, Mastery) drive values.
    pub fn drives(&self) -> (f64, f64) {
        (self.motivation.novelty(), self.motivation.mastery())
    }

    /// True when no action is in progress.
    pub fn is_idle(&self) -> bool {
        self.acting.is_none()
    }

    /// The task being executed, if any.
    pub fn executing(&self) -> Option<TaskId> {
        self.execution.as_ref().map(|e| e.task)
    }

    /// A goal rendered with this learner's vocabulary.
    pub fn describe_goal(&self, g: &Goal) -> String {
        g.display(&self.vocab)
    }

    /// The current id of a task that may have been generalized into another.
    pub fn resolve(&self, mut id: TaskId) -> TaskId {
        while let Some(n) = self.redirect.get(&id) {
            id = *n;
        }
        id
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
        let rep = self.beliefs.update(&mut self.vocab, self.now, readings);
        if rep.changed {
            // A confirmation of the known state needs no new snapshot; a
            // belief about to go stale is caught by `next_stale_at`.
            self.state_dirty = true;
        }
        self.refresh_state();
        rep
    }

    /// Re-snapshots the belief set when it changed or a belief may have gone stale (R1.5).
    fn refresh_state(&mut self) {
        if !self.state_dirty && self.now <= self.next_stale_at {
            return;
        }
        self.state_dirty = false;
        let snap = self.beliefs.snapshot(self.now);
        self.next_stale_at = self
            .beliefs
            .beliefs()
            .iter()
            .filter(|b| !self.beliefs.is_stale(b, self.now))
            .map(|b| b.refreshed_at + self.cfg.belief_timeout_s)
            .fold(f64::INFINITY, f64::min);
        let (id, new) = self.states.intern(&snap);
        if new {
            self.tasks.on_new_state(&self.states, id);
        }
        if id != self.current {
            let prev = self.current;
            self.current = id;
            if self.acting.is_none() {
                // A change nobody's action caused (the human, the box itself):
                // a transition for Novelty (R5.2), not an experience.
                self.record_transition(prev, None, id);
            }
        }
    }

    fn record_transition(&mut self, s1: StateId, action: Option<usize>, s2: StateId) {
        if s1 == s2 {
            return;
        }
        self.transition_seq += 1;
        let t = Transition {
            s1,
            action,
            s2,
            seq: self.transition_seq,
        };
        self.last_transition = Some(t);
        // R5.2: every state change counts toward its frequency.
        self.motivation
            .on_transition(self.now, (s1.0, s2.0), self.cfg.novelty_t_max_s);
        self.novelty_at_transition = self.motivation.novelty();
    }

    // ----- time and decisions (R5, R7) -----

    /// Advances the learner's clock to `now`: drives step (R5), stale beliefs
    /// leave (R1.5), pending social triggers expire, intermittent cues fire.
    /// When idle, returns the next action to perform (R7).
    pub fn advance(&mut self, now: f64) -> Option<Decision> {
        self.set_now(now);
        self.refresh_state();
        let target = self.tasks.mean_relevant_confidence(self.current);
        self.motivation.advance(&self.cfg, self.now, target);
        self.expire_pending();
        self.idle_cues();
        if self.acting.is_some() || self.now < self.ready_at {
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
        let unconsumed = self
            .last_transition
            .is_some_and(|t| t.seq > self.novelty_done_seq);
        let relevant = self.tasks.relevant_in(self.current).next().is_some();
        Availability {
            // "Rising": the drive is in an event's active period (R5.2), climbing
            // or held at 1.0, and at or above its value at the last transition.
            novelty: self.cfg.novelty_enabled
                && unconsumed
                && novelty >= self.cfg.novelty_available_threshold
                && self.now < self.motivation.novelty_active_until()
                && novelty >= self.novelty_at_transition,
            mastery: mastery < self.cfg.mastery_low_threshold && relevant,
            explore: novelty < self.cfg.novelty_low_threshold
                || mastery >= self.cfg.mastery_high_threshold,
            social_novelty: self.pending_label.is_some(),
            social_mastery: self.pending_test.is_some(),
            social_explore: self.pending_suggestion.is_some(),
        }
    }

    fn expire_pending(&mut self) {
        let limit = self.cfg.social_trigger_timeout_s;
        let now = self.now;
        if let Some((a, at)) = self.pending_suggestion {
            if now - at > limit {
                self.pending_suggestion = None;
                let act = Scaffold::SuggestAction {
                    action: self.actions[a].name.clone(),
                };
                self.emit(EventKind::ScaffoldRejected {
                    act,
                    problem: ScaffoldProblem::Expired,
                });
            }
        }
        if let Some((t, at)) = self.pending_test {
            if now - at > limit {
                self.pending_test = None;
                let label = self
                    .tasks
                    .get(self.resolve(t))
                    .and_then(|t| t.labels.first().cloned())
                    .unwrap_or_default();
                self.emit(EventKind::ScaffoldRejected {
                    act: Scaffold::Test { label },
                    problem: ScaffoldProblem::Expired,
                });
            }
        }
        if let Some(l) = &self.pending_label {
            if now - l.at > limit {
                let act = Scaffold::Label {
                    labels: l.labels.clone(),
                };
                self.pending_label = None;
                self.emit(EventKind::ScaffoldRejected {
                    act,
                    problem: ScaffoldProblem::Expired,
                });
            }
        }
        if let Some((label, at, _)) = &self.pending_pre_label {
            if now - at > self.cfg.pre_label_timeout_s {
                let act = Scaffold::PreLabel {
                    label: label.clone(),
                };
                self.pending_pre_label = None;
                self.emit(EventKind::ScaffoldRejected {
                    act,
                    problem: ScaffoldProblem::Expired,
                });
            }
        }
    }

    fn idle_cues(&mut self) {
        if self.cfg.idle_cue_interval_s <= 0.0 {
            return;
        }
        while self.now >= self.next_idle_cue_at {
            let at = self.next_idle_cue_at;
            let kind = [CueKind::Blink, CueKind::GazeShift, CueKind::BodyMotion]
                [self.cue_rng.gen_range(0..3)];
            let cue = TransparencyCue {
                kind,
                target: None,
                at,
                duration_s: 0.0,
            };
            self.events.push(LearnerEvent {
                at,
                kind: EventKind::Cue(cue),
            });
            self.next_idle_cue_at +=
                self.cfg.idle_cue_interval_s * (0.5 + self.cue_rng.gen::<f64>());
        }
    }

    fn start_action(
        &mut self,
        action: usize,
        behavior: Behavior,
        task: Option<TaskId>,
        suggested: bool,
    ) -> Decision {
        self.executed[action] += 1;
        self.acting = Some(Acting {
            action,
            s1: self.current,
            task,
            suggested,
            shaping: 0.0,
            labels_heard: Vec::new(),
        });
        let name = self.actions[action].name.clone();
        self.emit(EventKind::ActionStarted {
            action,
            name,
            behavior,
            task,
            suggested,
        });
        // R8: executing an action → look at the object acted on.
        let object = self.actions[action].object.clone();
        self.cue(CueKind::LookAtObject, object);
        Decision {
            action,
            behavior,
            task,
            suggested,
            started_at: self.now,
        }
    }

    /// R7.3: a pending suggestion first, else uniformly among the least executed actions.
    fn run_explore(&mut self) -> Decision {
        if let Some((a, _)) = self.pending_suggestion.take() {
            return self.start_action(a, Behavior::Explore, None, true);
        }
        let min = self.executed.iter().copied().min().unwrap_or(0);
        let least: Vec<usize> = (0..self.executed.len())
            .filter(|&i| self.executed[i] == min)
            .collect();
        let a = least[self.rng.gen_range(0..least.len())];
        self.start_action(a, Behavior::Explore, None, false)
    }

    /// R7.2: the tested task, or a relevant task uniformly at random.
    fn start_mastery(&mut self) -> Option<Decision> {
        let (task, test) = match self.pending_test.take() {
            Some((t, _)) => (self.resolve(t), true),
            None => {
                let relevant: Vec<TaskId> = self
                    .tasks
                    .tasks()
                    .iter()
                    .filter(|t| self.tasks.relevant(t.id, self.current))
                    .map(|t| t.id)
                    .collect();
                if relevant.is_empty() {
                    return None;
                }
                (relevant[self.rng.gen_range(0..relevant.len())], false)
            }
        };
        self.tasks.get(task)?;
        self.emit(EventKind::AttemptStarted { task, test });
        // R8: Mastery triggers a task execution → concentration.
        self.cue(CueKind::Concentration, None);
        self.execution = Some(Execution {
            task,
            steps: 0,
            test,
        });
        if self.tasks.goal_true(task, self.current) {
            self.end_attempt(true);
            return None;
        }
        if !test && !self.tasks.relevant(task, self.current) {
            self.end_attempt(false);
            return None;
        }
        self.continue_execution()
    }

    /// R3.3: the next greedy action of the task being executed (ties at random).
    fn continue_execution(&mut self) -> Option<Decision> {
        let exec = self.execution.as_ref()?;
        let (task, test) = (self.resolve(exec.task), exec.test);
        let Some(q) = self
            .tasks
            .get(task)
            .and_then(|t| self.tasks.q(t.id, self.current))
        else {
            if test && self.tasks.get(task).is_some() {
                // Decision (R3.3, R9): asked to "make it X" from a state the
                // task has no policy for, the robot takes the human's pending
                // suggestion, else tries the least executed action, rather
                // than giving up; intra-option learning (R4) then learns from
                // wherever that leads.
                if let Some((a, _)) = self.pending_suggestion.take() {
                    return Some(self.start_action(a, Behavior::Mastery, Some(task), true));
                }
                let min = self.executed.iter().copied().min().unwrap_or(0);
                let least: Vec<usize> = (0..self.executed.len())
                    .filter(|&i| self.executed[i] == min)
                    .collect();
                let a = least[self.rng.gen_range(0..least.len())];
                return Some(self.start_action(a, Behavior::Mastery, Some(task), false));
            }
            self.end_attempt(false);
            return None;
        };
        let max = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let best: Vec<usize> = (0..q.len()).filter(|&i| q[i] == max).collect();
        let a = best[self.rng.gen_range(0..best.len())];
        Some(self.start_action(a, Behavior::Mastery, Some(task), false))
    }

    fn end_attempt(&mut self, success: bool) {
        let Some(exec) = self.execution.take() else {
            return;
        };
        let task = self.resolve(exec.task);
        let Some(t) = self.tasks.get_mut(task) else {
            return;
        };
        t.attempts += 1;
        if success {
            t.successes += 1;
        }
        let confidence = t.confidence();
        self.emit(EventKind::AttemptResult {
            task,
            success,
            steps: exec.steps,
            confidence,
        });
        self.cue(
            if success {
                CueKind::Happy
            } else {
                CueKind::Sad
            },
            None,
        );
        self.last_attempt = Some(LastAttempt {
            task,
            at: self.now,
            success,
            judged: false,
        });
    }

    // ----- experience (R4) -----

    /// Reports that the action returned by [`Learner::advance`] is done; the
    /// percepts of its result must have been fed before. Every task learns from
    /// the experience (R4); a task execution checks its termination (R3.3).
    pub fn action_completed(&mut self, now: f64) {
        self.set_now(now);
        self.refresh_state();
        let Some(acting) = self.acting.take() else {
            return;
        };
        let (s1, a, s2) = (acting.s1, acting.action, self.current);
        self.record_transition(s1, Some(a), s2);
        let shaping = acting
            .task
            .filter(|_| acting.shaping != 0.0)
            .map(|t| (t, acting.shaping));
        if let Some((task, term)) = shaping {
            self.emit(EventKind::Shaped { task, term });
        }
        let rep = self
            .tasks
            .learn(&self.cfg, &self.states, s1, a, s2, shaping);
        self.emit(EventKind::ActionCompleted {
            action: a,
            changed: s1 != s2,
            updated: rep.updated,
            extended: rep.extended,
        });
        self.last_experience = Some(LastExperience {
            s1,
            action: a,
            task: acting.task,
            at: self.now,
            shaped: shaping.is_some(),
        });
        if !acting.labels_heard.is_empty() {
            self.bind_label(acting.labels_heard);
        }
        if let Some(exec) = self.execution.as_mut() {
            exec.steps += 1;
            let (steps, task, test) = (exec.steps, exec.task, exec.test);
            let task = self.resolve(task);
            let (goal, relevant, confidence) = match self.tasks.get(task) {
                Some(t) => (
                    self.tasks.goal_true(task, s2),
                    self.tasks.relevant(task, s2),
                    t.confidence(),
                ),
                None => (false, false, 0.0),
            };
            if goal {
                self.end_attempt(true);
            } else if (!relevant && !test)
                || steps >= self.cfg.max_steps
                || self.rng.gen::<f64>() < self.cfg.p_terminate
            {
                self.end_attempt(false);
            } else if confidence < self.cfg.unconfident_threshold {
                // R8: unconfident execution → glance to the human more often.
                self.cue(CueKind::GlanceToHuman, None);
            }
        }
        if acting.suggested {
            // R8: a suggested action taken → look to the human after it.
            self.cue(CueKind::LookToHuman, None);
        }
        // R8: ready for input: eye contact, and a pause for the human.
        self.cue(CueKind::EyeContact, None);
        self.ready_at = self.now + self.cfg.ready_pause_s;
        self.check_pre_label();
    }

    /// Reports that the action returned by [`Learner::advance`] could not be
    /// performed (rejected, timed out): no experience, the attempt is abandoned.
    pub fn action_failed(&mut self, now: f64) {
        self.set_now(now);
        if let Some(a) = self.acting.take() {
            self.executed[a.action] = self.executed[a.action].saturating_sub(1);
            self.execution = None;
            self.cue(CueKind::Confusion, None);
        }
    }

    // ----- Novelty behavior (R7.1, R3.2, R6) -----

    fn run_novelty(&mut self) {
        let (transition, labels) = match self.pending_label.take() {
            Some(l) => (Some(l.transition), l.labels),
            None => (self.last_transition, Vec::new()),
        };
        let Some(t) = transition else { return };
        if let Some(last) = self.last_transition {
            if t.seq == last.seq {
                self.novelty_done_seq = last.seq;
            }
        }
        let (s1, s2) = (t.s1, t.s2);
        let Some(goal) = Goal::infer(self.states.get(s1), self.states.get(s2)) else {
            return;
        };
        if labels.len() > 1 && goal.beliefs().len() > 1 {
            // R9.3: several labels attach to the goal beliefs they match.
            let mut whole = Vec::new();
            for label in labels {
                match self.best_goal_belief(&label, &goal) {
                    Some(x) => {
                        let sub = Goal::new(vec![x]);
                        let id = self.find_or_create(sub, t);
                        self.attach_label(id, &label);
                    }
                    None => whole.push(label),
                }
            }
            if !whole.is_empty() {
                let id = self.find_or_create(goal.clone(), t);
                for l in whole {
                    self.attach_label(id, &l);
                }
            }
        } else {
            let id = self.find_or_create(goal.clone(), t);
            for l in labels {
                self.attach_label(id, &l);
            }
        }
    }

    /// The goal belief a label co-occurred with most in earlier labels (R9.3).
    fn best_goal_belief(&self, label: &str, goal: &Goal) -> Option<GoalBelief> {
        let ev = self.label_evidence.get(label)?;
        // Exact feature matches count double; the percept name alone counts once.
        let get = |f: &(Symbol, Symbol)| ev.get(f).copied().unwrap_or(0);
        let score = |x: &GoalBelief| {
            x.expectation
                .iter()
                .map(|f| 2 * get(f) + get(&(f.0, ANY_VALUE)))
                .sum::<u32>()
        };
        let mut best: Option<(&GoalBelief, u32)> = None;
        let mut tie = false;
        for x in goal.beliefs() {
            let s = score(x);
            match best {
                Some((_, bs)) if s == bs => tie = true,
                Some((_, bs)) if s < bs => {}
                _ => {
                    best = Some((x, s));
                    tie = false;
                }
            }
        }
        match best {
            Some((x, s)) if s > 0 && !tie => Some(x.clone()),
            _ => None,
        }
    }

    fn find_or_create(&mut self, goal: Goal, t: Transition) -> TaskId {
        if let Some(id) = self.tasks.find_covering_goal(&goal) {
            return id;
        }
        // R3.2: S_task = {s1}, Q(s1,·) = 0.1, then the experience is applied.
        let id = self
            .tasks
            .create(&self.cfg, &self.states, goal, t.s1, self.now);
        if let Some(a) = t.action {
            self.tasks
                .learn_one(&self.cfg, &self.states, id, t.s1, a, t.s2);
        }
        let goal_text = self
            .tasks
            .get(id)
            .map(|t| self.describe_goal(&t.goal))
            .unwrap_or_default();
        self.emit(EventKind::TaskCreated {
            task: id,
            goal: goal_text,
            label: None,
        });
        // R8: novel event → surprise.
        self.cue(CueKind::Surprise, None);
        self.generalize();
        self.resolve(id)
    }

    /// R6: generalize after every task creation.
    fn generalize(&mut self) {
        for g in generalize_all(&mut self.tasks, &self.cfg, &self.states, self.now) {
            self.redirect.insert(g.from[0], g.into);
            self.redirect.insert(g.from[1], g.into);
            let goal = self
                .tasks
                .get(g.into)
                .map(|t| self.describe_goal(&t.goal))
                .unwrap_or_default();
            self.emit(EventKind::TaskGeneralized {
                from: g.from,
                into: g.into,
                case: g.case,
                goal,
            });
        }
    }

    fn attach_label(&mut self, id: TaskId, label: &str) {
        let id = self.resolve(id);
        let Some(t) = self.tasks.get_mut(id) else {
            return;
        };
        if !t.labels.iter().any(|l| l == label) {
            t.labels.push(label.to_owned());
        }
        let features: Vec<(Symbol, Symbol)> = t
            .goal
            .beliefs()
            .iter()
            .flat_map(|x| x.expectation.iter().copied())
            .collect();
        let ev = self.label_evidence.entry(label.to_owned()).or_default();
        for f in features {
            *ev.entry(f).or_insert(0) += 1;
            *ev.entry((f.0, ANY_VALUE)).or_insert(0) += 1;
        }
        self.emit(EventKind::TaskLabelled {
            task: id,
            label: label.to_owned(),
        });
    }

    /// Binds labels to the latest completed change (R7.1), making the Novelty
    /// behavior socially available; confusion when there is nothing to label.
    fn bind_label(&mut self, labels: Vec<String>) {
        match self.last_transition {
            Some(t) => {
                match self.pending_label.as_mut() {
                    // More labels for the same change: several labels of one state (R9.3).
                    Some(p) if p.transition.seq == t.seq => {
                        for l in labels {
                            if !p.labels.contains(&l) {
                                p.labels.push(l);
                            }
                        }
                    }
                    _ => {
                        if let Some(old) = self.pending_label.take() {
                            // A label for an older change, not taken yet: replaced, and said so.
                            let act = Scaffold::Label { labels: old.labels };
                            self.emit(EventKind::ScaffoldRejected {
                                act,
                                problem: ScaffoldProblem::Expired,
                            });
                        }
                        self.pending_label = Some(BoundLabel {
                            labels,
                            transition: t,
                            at: self.now,
                        });
                    }
                }
                // R8: "Look Leo, it's X" → subtle nod + happy expression.
                self.cue(CueKind::NodHappy, None);
            }
            None => {
                self.reject(Scaffold::Label { labels }, ScaffoldProblem::NothingToLabel);
            }
        }
    }

    fn reject(&mut self, act: Scaffold, problem: ScaffoldProblem) {
        self.emit(EventKind::ScaffoldRejected { act, problem });
        // R8: confusion gesture.
        self.cue(CueKind::Confusion, None);
    }

    fn labelled_tasks(&self, label: &str) -> Vec<TaskId> {
        self.tasks.with_label(label).map(|t| t.id).collect()
    }

    // ----- scaffolding (R9) -----

    /// Takes one scaffolding act heard at learner time `now` (R9).
    pub fn hear(&mut self, now: f64, act: Scaffold) {
        self.set_now(now);
        self.emit(EventKind::ScaffoldReceived(act.clone()));
        match act {
            Scaffold::DidNotParse { .. } => self.reject(act, ScaffoldProblem::DidNotParse),
            Scaffold::SuggestAction { ref action } => {
                match self.actions.iter().position(|a| a.name == *action) {
                    Some(i) => self.pending_suggestion = Some((i, self.now)),
                    None => self.reject(act, ScaffoldProblem::UnknownAction),
                }
            }
            Scaffold::Label { ref labels } => {
                if labels.is_empty() {
                    self.reject(act, ScaffoldProblem::UnknownLabel);
                } else if let Some(acting) = self.acting.as_mut() {
                    // Context 3: during the action it names the change the action completes.
                    acting.labels_heard.extend(labels.iter().cloned());
                } else {
                    self.bind_label(labels.clone());
                }
            }
            Scaffold::Test { ref label } => match self.labelled_tasks(label).first() {
                Some(&t) => self.pending_test = Some((t, self.now)),
                None => self.reject(act, ScaffoldProblem::UnknownLabel),
            },
            Scaffold::PreLabel { label } => {
                self.pending_pre_label = Some((label, self.now, self.transition_seq));
                self.cue(CueKind::NodHappy, None);
            }
            Scaffold::Feedback(p) => self.feedback(p),
            Scaffold::Point { ref object } => {
                match self.beliefs.belief_of_source(&self.vocab, object) {
                    Some(_) => self.cue(CueKind::LookAtObject, Some(object.clone())),
                    None => self.reject(act, ScaffoldProblem::UnknownObject),
                }
            }
            Scaffold::Query { ref label } => {
                let tasks = self.labelled_tasks(label);
                if tasks.is_empty() {
                    self.reject(act, ScaffoldProblem::UnknownLabel);
                } else {
                    let yes = tasks.iter().any(|t| {
                        self.tasks
                            .get(*t)
                            .is_some_and(|t| self.tasks.goal_true(t.id, self.current))
                    });
                    self.cue(if yes { CueKind::Nod } else { CueKind::Shake }, None);
                }
            }
            Scaffold::HumanPresent => self.cue(CueKind::GazeFollowHuman, None),
        }
        self.check_pre_label();
    }

    /// R9.2: feedback shapes the reward of the experience it refers to and
    /// counts as the verdict on a task attempt that just ended.
    fn feedback(&mut self, p: Polarity) {
        let term = p.sign() * self.cfg.shaping_weight;
        let window = self.cfg.feedback_window_s;
        if let Some(acting) = self.acting.as_mut() {
            if acting.task.is_some() {
                acting.shaping = term;
            }
        } else if let Some(le) = self.last_experience {
            if let (Some(task), false, true) = (le.task, le.shaped, self.now - le.at <= window) {
                let task = self.resolve(task);
                if term != 0.0 && self.tasks.shape(&self.cfg, task, le.s1, le.action, term) {
                    self.emit(EventKind::Shaped { task, term });
                }
                if let Some(le) = self.last_experience.as_mut() {
                    le.shaped = true;
                }
            }
        }
        let mut nod = false;
        if let Some(la) = self.last_attempt {
            if !la.judged && self.now - la.at <= window {
                let verdict = p == Polarity::Positive;
                let task = self.resolve(la.task);
                if let Some(t) = self.tasks.get_mut(task) {
                    if verdict != la.success {
                        if verdict {
                            t.successes += 1;
                        } else {
                            t.successes = t.successes.saturating_sub(1);
                        }
                    }
                }
                self.emit(EventKind::AttemptVerdict {
                    task,
                    success: verdict,
                });
                nod = verdict;
                if let Some(la) = self.last_attempt.as_mut() {
                    la.judged = true;
                }
            }
        }
        if nod {
            // R8: task done and the human says "Good!" → nod.
            self.cue(CueKind::Nod, None);
        }
        // R8: feedback from the human → happy / sad.
        self.cue(
            if p == Polarity::Positive {
                CueKind::Happy
            } else {
                CueKind::Sad
            },
            None,
        );
        if p == Polarity::Positive {
            self.confirm_pre_label();
        }
    }

    /// R9.3: a pre-label binds to the next change that achieves a task already
    /// carrying that label, or that the teacher confirms with positive feedback.
    fn check_pre_label(&mut self) {
        let Some((label, _, seq)) = self.pending_pre_label.clone() else {
            return;
        };
        let Some(t) = self.last_transition else {
            return;
        };
        if t.seq <= seq {
            return;
        }
        let achieved = self
            .labelled_tasks(&label)
            .iter()
            .any(|id| self.tasks.goal_true(*id, t.s2));
        if achieved {
            self.pending_pre_label = None;
            self.bind_label(vec![label]);
        }
    }

    fn confirm_pre_label(&mut self) {
        let Some((label, _, seq)) = self.pending_pre_label.clone() else {
            return;
        };
        if self.last_transition.is_some_and(|t| t.seq > seq) {
            self.pending_pre_label = None;
            self.bind_label(vec![label]);
        }
    }

    // ----- checkpoint support (`crate::checkpoint`) -----

    /// The vocabulary and the task set, mutably, with the state table (to
    /// re-intern and insert checkpointed tasks with their caches).
    pub(crate) fn checkpoint_parts(&mut self) -> (&mut Vocabulary, &mut TaskSet, &StateTable) {
        (&mut self.vocab, &mut self.tasks, &self.states)
    }
}
