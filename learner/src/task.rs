//! Task Option Policies (R3, paper §3.1.3) and intra-option learning (R4, §3.4).
//!
//! A task `T = (S_task, G, Q, labels, stats)`. `S_task` holds state patterns
//! (R3.5); `Q` has one row of action values per pattern. For speed the task
//! set keeps, per interned concrete state and per task, whether the goal is
//! true there and which pattern row (the most specific match) covers it, laid
//! out state-major: the learning loop over all tasks (R4) reads two or three
//! contiguous arrays front to back plus each task's own Q row. These caches are
//! filled when a state or a pattern is new, so that learning from one
//! experience in steady state allocates nothing (R4.4).
//!
//! # Examples
//! ```
//! use sge_learner::task::TaskSet;
//! use sge_learner::goal::Goal;
//! use sge_learner::state::{State, StateBelief, StateTable};
//! use sge_learner::{belief::BeliefId, feature::FeatureMap, vocab::Symbol, LearnerConfig};
//! let cfg = LearnerConfig::default();
//! let st = |v| State::new(vec![StateBelief { id: BeliefId(1), features: FeatureMap::from_pairs([(Symbol(0), Symbol(v))]) }]);
//! let mut table = StateTable::default();
//! let mut tasks = TaskSet::new(2);
//! let (s1, _) = table.intern(&st(10));
//! let (s2, _) = table.intern(&st(11));
//! tasks.on_new_state(&table, s1);
//! tasks.on_new_state(&table, s2);
//! let goal = Goal::infer(table.get(s1), table.get(s2)).unwrap();
//! let t = tasks.create(&cfg, &table, goal, s1, 0.0);   // R3.2
//! tasks.learn(&cfg, &table, s1, 1, s2, None);          // R4
//! assert!(tasks.q(t, s1).unwrap()[1] > 0.1);
//! assert!(tasks.goal_true(t, s2) && tasks.relevant(t, s1));
//! ```

use crate::config::LearnerConfig;
use crate::goal::Goal;
use crate::state::{State, StateId, StatePattern, StateTable};

/// A task's id, unique within one learner.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct TaskId(pub u32);

/// Marker for "no pattern row covers this state".
const NO_ROW: u32 = u32::MAX;

/// A Task Option Policy (R3.1).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Task {
    /// The task's id.
    pub id: TaskId,
    /// `G`: the goal; `S_goal` is where it is true.
    pub goal: Goal,
    /// `S_task`: the initiation set as state patterns (R3.5).
    pub initiation: Vec<StatePattern>,
    /// `Q`: row-major, one row of `n_actions` values per initiation pattern.
    pub q: Vec<f64>,
    /// Human labels (R6.4: a task may carry several).
    pub labels: Vec<String>,
    /// Attempts counted for confidence (R3.4).
    pub attempts: u32,
    /// Successful attempts (R3.4).
    pub successes: u32,
    /// Learner time at creation (s).
    pub created_at: f64,
    /// Ids of the tasks this one was generalized from (empty if created directly).
    pub generalized_from: Vec<TaskId>,
}

impl Task {
    /// A task with an empty goal and no pattern (a base for building one).
    pub(crate) fn empty(id: TaskId) -> Task {
        Task {
            id,
            goal: Goal::new(Vec::new()),
            initiation: Vec::new(),
            q: Vec::new(),
            labels: Vec::new(),
            attempts: 0,
            successes: 0,
            created_at: 0.0,
            generalized_from: Vec::new(),
        }
    }

    /// R3.4: `C = successes / attempts`, 0 when never attempted.
    pub fn confidence(&self) -> f64 {
        if self.attempts == 0 {
            0.0
        } else {
            f64::from(self.successes) / f64::from(self.attempts)
        }
    }

    /// The action values of pattern row `r`.
    pub fn q_row(&self, n_actions: usize, r: usize) -> &[f64] {
        &self.q[r * n_actions..(r + 1) * n_actions]
    }

    /// The most specific initiation pattern matching `s` (R3.5).
    fn best_row(&self, s: &State) -> u32 {
        let mut best: Option<(usize, usize)> = None;
        for (i, p) in self.initiation.iter().enumerate() {
            let spec = p.specificity();
            if best.is_some_and(|(_, bs)| bs >= spec) {
                continue;
            }
            if p.matches(s) {
                best = Some((i, spec));
            }
        }
        best.map_or(NO_ROW, |(i, _)| i as u32)
    }
}

/// What one experience did to the task set (R4).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ExperienceReport {
    /// Tasks whose Q row was updated (R4.3).
    pub updated: u32,
    /// Tasks whose initiation set grew (R4.2).
    pub extended: u32,
}

/// The caches of one interned state, one entry per task (by task index).
#[derive(Debug, Clone, Default)]
struct StateCache {
    /// Is the task's goal true in this state?
    goal: Vec<bool>,
    /// The task's most specific covering row, or `NO_ROW`.
    row: Vec<u32>,
}

/// The set `Tasks` and its caches over the interned states.
#[derive(Debug, Clone)]
pub struct TaskSet {
    tasks: Vec<Task>,
    /// Per interned state (by `StateId`), per task index.
    cache: Vec<StateCache>,
    n_actions: usize,
    next_id: u32,
}

impl TaskSet {
    /// An empty set for a robot with `n_actions` actions.
    pub fn new(n_actions: usize) -> Self {
        Self {
            tasks: Vec::new(),
            cache: Vec::new(),
            n_actions,
            next_id: 1,
        }
    }

    /// Number of actions per Q row.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// The tasks in creation order.
    pub fn tasks(&self) -> &[Task] {
        &self.tasks
    }

    /// Number of tasks.
    pub fn len(&self) -> usize {
        self.tasks.len()
    }

    /// True when there is no task.
    pub fn is_empty(&self) -> bool {
        self.tasks.is_empty()
    }

    fn index(&self, id: TaskId) -> Option<usize> {
        self.tasks.iter().position(|t| t.id == id)
    }

    /// A task by id.
    pub fn get(&self, id: TaskId) -> Option<&Task> {
        self.tasks.iter().find(|t| t.id == id)
    }

    /// A task by id, mutable (its goal and patterns must not change: the caches depend on them).
    pub fn get_mut(&mut self, id: TaskId) -> Option<&mut Task> {
        self.tasks.iter_mut().find(|t| t.id == id)
    }

    /// True when task `id`'s goal is true in interned state `s`.
    pub fn goal_true(&self, id: TaskId, s: StateId) -> bool {
        self.index(id).is_some_and(|i| self.goal_true_at(i, s))
    }

    /// True when `s ∈ S_task` of task `id` (R3.5).
    pub fn relevant(&self, id: TaskId, s: StateId) -> bool {
        self.index(id).is_some_and(|i| self.relevant_at(i, s))
    }

    /// [`TaskSet::goal_true`] by task index (the order of [`TaskSet::tasks`]).
    pub fn goal_true_at(&self, index: usize, s: StateId) -> bool {
        self.cache
            .get(s.0 as usize)
            .and_then(|c| c.goal.get(index))
            .copied()
            .unwrap_or(false)
    }

    /// [`TaskSet::relevant`] by task index.
    pub fn relevant_at(&self, index: usize, s: StateId) -> bool {
        self.row_at(index, s).is_some()
    }

    fn row_at(&self, index: usize, s: StateId) -> Option<usize> {
        match self.cache.get(s.0 as usize).and_then(|c| c.row.get(index)) {
            Some(&r) if r != NO_ROW => Some(r as usize),
            _ => None,
        }
    }

    /// The action values of task `id` in `s`, if `s ∈ S_task`.
    pub fn q(&self, id: TaskId, s: StateId) -> Option<&[f64]> {
        let i = self.index(id)?;
        let r = self.row_at(i, s)?;
        Some(self.tasks[i].q_row(self.n_actions, r))
    }

    /// The task whose goal equals `g` (R2.3).
    pub fn find_goal(&self, g: &Goal) -> Option<TaskId> {
        self.tasks.iter().find(|t| t.goal == *g).map(|t| t.id)
    }

    /// The task whose goal is `g` or a generalization of it (R7.1: "a task
    /// with this goal exists"; decision: a general task covers its specific
    /// instances, so they are not created again only to be generalized away).
    pub fn find_covering_goal(&self, g: &Goal) -> Option<TaskId> {
        self.find_goal(g).or_else(|| {
            self.tasks
                .iter()
                .find(|t| t.goal.generalizes(g))
                .map(|t| t.id)
        })
    }

    /// The tasks carrying `label`.
    pub fn with_label<'a>(&'a self, label: &'a str) -> impl Iterator<Item = &'a Task> + 'a {
        self.tasks
            .iter()
            .filter(move |t| t.labels.iter().any(|l| l == label))
    }

    /// Adds the caches of one newly interned state (ids are dense, in order).
    pub fn on_new_state(&mut self, states: &StateTable, s: StateId) {
        debug_assert_eq!(self.cache.len(), s.0 as usize);
        let state = states.get(s);
        self.cache.push(StateCache {
            goal: self.tasks.iter().map(|t| t.goal.is_true(state)).collect(),
            row: self.tasks.iter().map(|t| t.best_row(state)).collect(),
        });
    }

    /// R3.2: a new task for the change `s1 → s2` with goal `g`: `S_task = {s1}`,
    /// `Q(s1, ·) = initial_q`. The caller then applies the experience (R4).
    pub fn create(
        &mut self,
        cfg: &LearnerConfig,
        states: &StateTable,
        goal: Goal,
        s1: StateId,
        now: f64,
    ) -> TaskId {
        let id = self.fresh_id();
        self.insert(
            Task {
                goal,
                created_at: now,
                ..Task::empty(id)
            },
            states,
        );
        let i = self.tasks.len() - 1;
        self.add_pattern(i, cfg.initial_q, states.get(s1).to_pattern(), states);
        id
    }

    /// Inserts a fully built task (generalization, checkpoint restore) and fills its caches.
    pub fn insert(&mut self, t: Task, states: &StateTable) {
        self.next_id = self.next_id.max(t.id.0 + 1);
        for (sid, state) in states.iter().take(self.cache.len()) {
            let c = &mut self.cache[sid.0 as usize];
            c.goal.push(t.goal.is_true(state));
            c.row.push(t.best_row(state));
        }
        self.tasks.push(t);
    }

    /// Removes a task.
    pub fn remove(&mut self, id: TaskId) -> Option<Task> {
        let i = self.index(id)?;
        for c in &mut self.cache {
            c.goal.remove(i);
            c.row.remove(i);
        }
        Some(self.tasks.remove(i))
    }

    /// The id [`TaskSet::fresh_id`] will return next (for checkpoints).
    pub fn next_id(&self) -> TaskId {
        TaskId(self.next_id)
    }

    /// Makes every later fresh id at least `id` (restoring a checkpoint's
    /// next id, so ids of removed tasks are not reused).
    pub fn reserve_ids_below(&mut self, id: TaskId) {
        self.next_id = self.next_id.max(id.0);
    }

    /// A fresh task id.
    pub fn fresh_id(&mut self) -> TaskId {
        let id = TaskId(self.next_id);
        self.next_id += 1;
        id
    }

    /// Adds an initiation pattern to task `i` with every action at
    /// `initial_q` (or finds an equal one) and updates the row caches (R4.2).
    fn add_pattern(
        &mut self,
        i: usize,
        initial_q: f64,
        p: StatePattern,
        states: &StateTable,
    ) -> u32 {
        let t = &mut self.tasks[i];
        if let Some(r) = t.initiation.iter().position(|x| *x == p) {
            return r as u32;
        }
        let row = t.initiation.len() as u32;
        let spec = p.specificity();
        for (sid, s) in states.iter().take(self.cache.len()) {
            let cur = self.cache[sid.0 as usize].row[i];
            let better = cur == NO_ROW || t.initiation[cur as usize].specificity() < spec;
            if better && p.matches(s) {
                self.cache[sid.0 as usize].row[i] = row;
            }
        }
        t.initiation.push(p);
        t.q.extend(std::iter::repeat_n(initial_q, self.n_actions));
        row
    }

    /// R4: every task learns from the experience `(s1, a, s2)`.
    ///
    /// R4.1 reward `r = 1` if `G` is true in `s2`, plus the R9.2 shaping term
    /// for the one task it names. R4.2 extend: if `G` is true in `s2` or
    /// `s2 ∈ S_task`, add `s1` (decision: unless `G` is true in `s1`). R4.3
    /// update: `Q[s1,a] += α (r + γ max Q[s2,·] − Q[s1,a])` with the max taken as
    /// 0 when `s2` is a goal state or outside `S_task`.
    ///
    /// In steady state (no pattern to add) this allocates nothing.
    pub fn learn(
        &mut self,
        cfg: &LearnerConfig,
        states: &StateTable,
        s1: StateId,
        a: usize,
        s2: StateId,
        shaping: Option<(TaskId, f64)>,
    ) -> ExperienceReport {
        let mut rep = ExperienceReport::default();
        let (i1, i2) = (s1.0 as usize, s2.0 as usize);
        let n = self.n_actions;
        if a >= n || i1 >= self.cache.len() || i2 >= self.cache.len() {
            return rep;
        }
        // R4.2 Extend (rare after warm-up: a pass over three arrays).
        for i in 0..self.tasks.len() {
            let (c1, c2) = (&self.cache[i1], &self.cache[i2]);
            if c1.row[i] == NO_ROW && (c2.goal[i] || c2.row[i] != NO_ROW) && !c1.goal[i] {
                self.add_pattern(i, cfg.initial_q, states.get(s1).to_pattern(), states);
                rep.extended += 1;
            }
        }
        // R4.1 reward, R4.3 update.
        let shaped = shaping.and_then(|(id, w)| self.index(id).map(|i| (i, w)));
        let (rows1, rows2, goals2) = (
            &self.cache[i1].row,
            &self.cache[i2].row,
            &self.cache[i2].goal,
        );
        let (alpha, gamma) = (cfg.alpha, cfg.gamma);
        for (i, t) in self.tasks.iter_mut().enumerate() {
            let row1 = rows1[i];
            if row1 == NO_ROW {
                continue;
            }
            let g2 = goals2[i];
            let row2 = rows2[i];
            let mut r = if g2 { 1.0 } else { 0.0 };
            if let Some((si, w)) = shaped {
                if si == i {
                    r += w;
                }
            }
            let next = if g2 || row2 == NO_ROW {
                0.0
            } else {
                let b = row2 as usize * n;
                t.q[b..b + n]
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max)
            };
            let q = &mut t.q[row1 as usize * n + a];
            *q += alpha * (r + gamma * next - *q);
            rep.updated += 1;
        }
        rep
    }

    /// R3.2: applies one experience to one task only (a task just created
    /// from that experience). Returns whether it was updated.
    pub fn learn_one(
        &mut self,
        cfg: &LearnerConfig,
        states: &StateTable,
        id: TaskId,
        s1: StateId,
        a: usize,
        s2: StateId,
    ) -> bool {
        let Some(i) = self.index(id) else {
            return false;
        };
        let (i1, i2) = (s1.0 as usize, s2.0 as usize);
        let n = self.n_actions;
        if a >= n || i1 >= self.cache.len() || i2 >= self.cache.len() {
            return false;
        }
        let (g1, g2, row2) = (
            self.cache[i1].goal[i],
            self.cache[i2].goal[i],
            self.cache[i2].row[i],
        );
        let mut row1 = self.cache[i1].row[i];
        if row1 == NO_ROW && (g2 || row2 != NO_ROW) && !g1 {
            row1 = self.add_pattern(i, cfg.initial_q, states.get(s1).to_pattern(), states);
        }
        if row1 == NO_ROW {
            return false;
        }
        let t = &mut self.tasks[i];
        let r = if g2 { 1.0 } else { 0.0 };
        let next = if g2 || row2 == NO_ROW {
            0.0
        } else {
            t.q_row(n, row2 as usize)
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let q = &mut t.q[row1 as usize * n + a];
        *q += cfg.alpha * (r + cfg.gamma * next - *q);
        true
    }

    /// R9.2 after the fact: adds `α · term` to `Q[s1, a]` of one task (feedback
    /// that arrives right after the action it refers to). Returns whether the
    /// task had a row for `s1`.
    pub fn shape(
        &mut self,
        cfg: &LearnerConfig,
        id: TaskId,
        s1: StateId,
        a: usize,
        term: f64,
    ) -> bool {
        let n = self.n_actions;
        let Some(i) = self.index(id) else {
            return false;
        };
        match self.row_at(i, s1) {
            Some(r) if a < n => {
                self.tasks[i].q[r * n + a] += cfg.alpha * term;
                true
            }
            _ => false,
        }
    }

    /// Mean confidence of the tasks relevant in `s` (R5.3), `None` if none is.
    pub fn mean_relevant_confidence(&self, s: StateId) -> Option<f64> {
        let (mut sum, mut n) = (0.0, 0u32);
        for (i, t) in self.tasks.iter().enumerate() {
            if self.relevant_at(i, s) {
                sum += t.confidence();
                n += 1;
            }
        }
        (n > 0).then(|| sum / f64::from(n))
    }

    /// The tasks relevant in `s`, in task order.
    pub fn relevant_in(&self, s: StateId) -> impl Iterator<Item = &Task> + '_ {
        self.tasks
            .iter()
            .enumerate()
            .filter(move |(i, _)| self.relevant_at(*i, s))
            .map(|(_, t)| t)
    }

    /// Rebuilds every cache from the tasks and the state table (after a restore).
    pub fn rebuild_caches(&mut self, states: &StateTable) {
        self.cache.clear();
        for (sid, _) in states.iter() {
            self.on_new_state(states, sid);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::BeliefId;
    use crate::feature::FeatureMap;
    use crate::state::{State, StateBelief};
    use crate::vocab::Symbol;

    fn st(v: u32) -> State {
        State::new(vec![StateBelief {
            id: BeliefId(1),
            features: FeatureMap::from_pairs([(Symbol(0), Symbol(v))]),
        }])
    }

    fn setup(n: u32) -> (StateTable, TaskSet, Vec<StateId>) {
        let mut table = StateTable::default();
        let mut tasks = TaskSet::new(2);
        let ids = (0..n)
            .map(|v| {
                let (id, _) = table.intern(&st(v));
                tasks.on_new_state(&table, id);
                id
            })
            .collect();
        (table, tasks, ids)
    }

    #[test]
    fn new_task_initialises_q_then_learns_the_creating_experience() {
        // R3.2: Q(s1,·)=0.1, then (s1,a,s2) is applied, so (s1,a) gets higher.
        let cfg = LearnerConfig::default();
        let (table, mut tasks, s) = setup(2);
        let g = Goal::infer(table.get(s[0]), table.get(s[1])).unwrap();
        let t = tasks.create(&cfg, &table, g, s[0], 0.0);
        assert_eq!(tasks.q(t, s[0]).unwrap(), &[0.1, 0.1]);
        tasks.learn(&cfg, &table, s[0], 1, s[1], None);
        // R4.3 with numbers: 0.1 + 0.5 * (1 + 0.9*0 - 0.1) = 0.55.
        let q = tasks.q(t, s[0]).unwrap();
        assert!((q[1] - 0.55).abs() < 1e-12, "{q:?}");
        assert_eq!(q[0], 0.1);
    }

    #[test]
    fn q_update_bootstraps_from_the_next_task_state() {
        // R4.3: Q[s1,a] += α (r + γ max_a' Q[s2,a'] − Q[s1,a]), r = 0 when G false in s2.
        let cfg = LearnerConfig::default();
        let (table, mut tasks, s) = setup(3);
        // Goal: value 2. Task relevant in s1 (value 1) after creation.
        let g = Goal::infer(table.get(s[1]), table.get(s[2])).unwrap();
        let t = tasks.create(&cfg, &table, g, s[1], 0.0);
        tasks.learn(&cfg, &table, s[1], 0, s[2], None); // Q[s1,0] = 0.55
                                                        // Experience s0 -a1-> s1: s1 ∈ S_task, so R4.2 adds s0, then R4.3:
                                                        // Q[s0,1] = 0.1 + 0.5 * (0 + 0.9 * 0.55 - 0.1) = 0.2975.
        let rep = tasks.learn(&cfg, &table, s[0], 1, s[1], None);
        assert_eq!(
            rep,
            ExperienceReport {
                updated: 1,
                extended: 1
            }
        );
        let q = tasks.q(t, s[0]).unwrap();
        assert!((q[1] - 0.2975).abs() < 1e-12, "{q:?}");
    }

    #[test]
    fn goal_states_are_not_added_and_unrelated_states_are_not_updated() {
        // R4.2 decision: s1 with G already true is a goal state, not a task state.
        let cfg = LearnerConfig::default();
        let (table, mut tasks, s) = setup(4);
        let g = Goal::infer(table.get(s[0]), table.get(s[1])).unwrap();
        let t = tasks.create(&cfg, &table, g, s[0], 0.0);
        tasks.learn(&cfg, &table, s[1], 0, s[1], None);
        assert!(!tasks.relevant(t, s[1]));
        // s2 -> s3: neither is goal nor in S_task: no extension, no update.
        let rep = tasks.learn(&cfg, &table, s[2], 0, s[3], None);
        assert_eq!(rep, ExperienceReport::default());
    }

    #[test]
    fn shaping_adds_to_the_reward_of_the_named_task_only() {
        // R9.2: r + w for the executed task.
        let cfg = LearnerConfig::default();
        let (table, mut tasks, s) = setup(3);
        let g = Goal::infer(table.get(s[0]), table.get(s[1])).unwrap();
        let t = tasks.create(&cfg, &table, g, s[0], 0.0);
        tasks.learn(&cfg, &table, s[0], 0, s[2], Some((t, -0.5)));
        // 0.1 + 0.5 * (0 - 0.5 + 0 - 0.1) = -0.2
        let q = tasks.q(t, s[0]).unwrap();
        assert!((q[0] + 0.2).abs() < 1e-12, "{q:?}");
    }

    #[test]
    fn confidence_is_successes_over_attempts() {
        // R3.4
        let cfg = LearnerConfig::default();
        let (table, mut tasks, s) = setup(2);
        let g = Goal::infer(table.get(s[0]), table.get(s[1])).unwrap();
        let t = tasks.create(&cfg, &table, g, s[0], 0.0);
        assert_eq!(tasks.get(t).unwrap().confidence(), 0.0);
        let task = tasks.get_mut(t).unwrap();
        task.attempts = 4;
        task.successes = 3;
        assert_eq!(task.confidence(), 0.75);
        assert_eq!(tasks.mean_relevant_confidence(s[0]), Some(0.75));
        assert_eq!(tasks.mean_relevant_confidence(s[1]), None);
    }
}
