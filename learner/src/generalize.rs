//! Task generalization (R6, paper §3.5, Fig. 5).
//!
//! Attempted every time a task is added: two tasks with *similar* goals (the
//! same expectations, criteria differing in 1 to 4 percepts, R6.1) are replaced
//! by one general task. Its goal keeps only the shared criteria (R6.2). If the
//! two policies agree once the generalized percepts are removed from their
//! state patterns, the general task uses those reduced patterns with the
//! element-wise max of the Q rows (Fig. 5a); otherwise it keeps both tasks'
//! patterns and rows as they are (Fig. 5b) (R6.3). Labels are kept and
//! attempt counts summed; this repeats until no similar pair is left (R6.4).
//! **Decision**: a generalization that would lose a known goal state of
//! either task (a state where `G1` or `G2` is true but `G_gen` is not) is not
//! made, so generalization never loses a goal state.
//!
//! # Examples
//! ```
//! use sge_learner::generalize::similar_goals;
//! use sge_learner::goal::{Goal, GoalBelief};
//! use sge_learner::{feature::FeatureMap, vocab::Symbol};
//! let x = |loc| GoalBelief {
//!     criteria: FeatureMap::from_pairs([(Symbol(0), Symbol(1)), (Symbol(2), Symbol(loc))]),
//!     expectation: FeatureMap::from_pairs([(Symbol(3), Symbol(4))]),
//! };
//! let (g1, g2) = (Goal::new(vec![x(10)]), Goal::new(vec![x(11)]));
//! let sim = similar_goals(&g1, &g2, 4).unwrap();
//! assert_eq!(sim.goal.beliefs()[0].criteria.len(), 1); // the location is generalized away
//! ```

use std::collections::BTreeMap;

use crate::config::LearnerConfig;
use crate::feature::FeatureMap;
use crate::goal::{Goal, GoalBelief};
use crate::state::{StatePattern, StateTable};
use crate::task::{Task, TaskId, TaskSet};
use crate::vocab::Symbol;

/// Two similar goals and their generalization (R6.1, R6.2).
#[derive(Debug, Clone, PartialEq)]
pub struct SimilarGoals {
    /// `G_gen`.
    pub goal: Goal,
    /// For each generalized goal belief: the criteria percepts it dropped.
    pub dropped: Vec<(GoalBelief, Vec<Symbol>)>,
    /// Total number of differing criteria percepts.
    pub difference: usize,
}

/// Which case of Fig. 5 a generalization took (R6.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum PolicyCase {
    /// Fig. 5a: similar policies; patterns reduced, rows maxed.
    Similar,
    /// Fig. 5b: different policies; patterns and rows kept.
    Different,
    /// The two goals were equal (R2.3): patterns united as in Fig. 5b.
    SameGoal,
}

/// One generalization step (R6.4).
#[derive(Debug, Clone, PartialEq)]
pub struct Generalization {
    /// The replaced tasks.
    pub from: [TaskId; 2],
    /// The general task.
    pub into: TaskId,
    /// Fig. 5a or 5b.
    pub case: PolicyCase,
}

/// R6.1: the pairing of goal beliefs with identical expectations whose total
/// criteria difference is smallest; similar when that difference is in
/// `1..=max_diff`. Returns `None` when the goals are not similar (including
/// when they are equal: difference 0).
pub fn similar_goals(g1: &Goal, g2: &Goal, max_diff: usize) -> Option<SimilarGoals> {
    let (a, b) = (g1.beliefs(), g2.beliefs());
    if a.len() != b.len() || a.is_empty() {
        return None;
    }
    let mut best: Option<(usize, Vec<usize>)> = None;
    let mut used = vec![false; b.len()];
    let mut perm = Vec::with_capacity(a.len());
    search(a, b, &mut used, &mut perm, 0, &mut best);
    let (diff, perm) = best?;
    if diff == 0 || diff > max_diff {
        return None;
    }
    let mut dropped = Vec::new();
    for (i, &j) in perm.iter().enumerate() {
        let (x1, x2) = (&a[i], &b[j]);
        let crit = x1.criteria.intersection(&x2.criteria);
        let keys: Vec<Symbol> = x1
            .criteria
            .iter()
            .chain(x2.criteria.iter())
            .map(|f| f.0)
            .filter(|k| crit.get(*k).is_none())
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        dropped.push((
            GoalBelief {
                criteria: crit,
                expectation: x1.expectation.clone(),
            },
            keys,
        ));
    }
    Some(SimilarGoals {
        goal: Goal::new(dropped.iter().map(|d| d.0.clone()).collect()),
        dropped,
        difference: diff,
    })
}

fn search(
    a: &[GoalBelief],
    b: &[GoalBelief],
    used: &mut [bool],
    perm: &mut Vec<usize>,
    diff: usize,
    best: &mut Option<(usize, Vec<usize>)>,
) {
    if best.as_ref().is_some_and(|(d, _)| *d <= diff) {
        return;
    }
    let i = perm.len();
    if i == a.len() {
        *best = Some((diff, perm.clone()));
        return;
    }
    for j in 0..b.len() {
        if used[j] || a[i].expectation != b[j].expectation {
            continue;
        }
        used[j] = true;
        perm.push(j);
        search(
            a,
            b,
            used,
            perm,
            diff + a[i].criteria.difference_count(&b[j].criteria),
            best,
        );
        perm.pop();
        used[j] = false;
    }
}

fn greedy(row: &[f64]) -> usize {
    let mut best = 0;
    for (i, v) in row.iter().enumerate() {
        if *v > row[best] {
            best = i;
        }
    }
    best
}

fn max_into(acc: &mut [f64], row: &[f64]) {
    for (x, y) in acc.iter_mut().zip(row) {
        *x = x.max(*y);
    }
}

/// Patterns of a task mapped through `f`, rows of equal results maxed.
fn rows_by_pattern(
    t: &Task,
    n: usize,
    f: impl Fn(&StatePattern) -> StatePattern,
) -> BTreeMap<StatePattern, Vec<f64>> {
    let mut out: BTreeMap<StatePattern, Vec<f64>> = BTreeMap::new();
    for (r, p) in t.initiation.iter().enumerate() {
        let row = t.q_row(n, r);
        match out.get_mut(&f(p)) {
            Some(acc) => max_into(acc, row),
            None => {
                out.insert(f(p), row.to_vec());
            }
        }
    }
    out
}

/// R6.2/R6.3: builds the general task of `t1` and `t2` (not inserted).
pub fn generalize_pair(
    t1: &Task,
    t2: &Task,
    sim: Option<&SimilarGoals>,
    n: usize,
    id: TaskId,
    now: f64,
) -> (Task, PolicyCase) {
    let reduce = |p: &StatePattern| match sim {
        Some(sim) => {
            let mut p = p.clone();
            for (x, keys) in &sim.dropped {
                p = p.without(|b: &FeatureMap| b.contains_all(&x.criteria), keys);
            }
            p
        }
        None => p.clone(),
    };
    let r1 = rows_by_pattern(t1, n, reduce);
    let r2 = rows_by_pattern(t2, n, reduce);
    let agree = r1
        .iter()
        .all(|(p, row)| r2.get(p).is_none_or(|row2| greedy(row) == greedy(row2)));
    let (case, mut rows) = match (sim, agree) {
        (None, _) => (PolicyCase::SameGoal, rows_by_pattern(t1, n, Clone::clone)),
        (Some(_), true) => (PolicyCase::Similar, r1),
        (Some(_), false) => (PolicyCase::Different, rows_by_pattern(t1, n, Clone::clone)),
    };
    let other = if case == PolicyCase::Similar {
        r2
    } else {
        rows_by_pattern(t2, n, Clone::clone)
    };
    for (p, row) in other {
        match rows.get_mut(&p) {
            Some(acc) => max_into(acc, &row),
            None => {
                rows.insert(p, row);
            }
        }
    }
    let mut labels = t1.labels.clone();
    for l in &t2.labels {
        if !labels.contains(l) {
            labels.push(l.clone());
        }
    }
    let goal = sim.map_or_else(|| t1.goal.clone(), |s| s.goal.clone());
    let mut initiation = Vec::with_capacity(rows.len());
    let mut q = Vec::with_capacity(rows.len() * n);
    for (p, row) in rows {
        initiation.push(p);
        q.extend(row);
    }
    let t = Task {
        id,
        goal,
        initiation,
        q,
        labels,
        attempts: t1.attempts + t2.attempts,
        successes: t1.successes + t2.successes,
        created_at: now,
        generalized_from: vec![t1.id, t2.id],
    };
    (t, case)
}

/// R6 decision: a generalization is made only if `G_gen` is true in every
/// known state where `G1` or `G2` is true. Without this guard, goals about
/// different kinds of object (a slider and a switch both moved left) would
/// generalize to a goal that no state achieves ("every part of the box is
/// left"), because R2.2 asks every belief matching the criteria to match the
/// expectation.
fn keeps_goal_states(
    g: &Goal,
    tasks: &TaskSet,
    t1: TaskId,
    t2: TaskId,
    states: &StateTable,
) -> bool {
    states
        .iter()
        .all(|(id, s)| !(tasks.goal_true(t1, id) || tasks.goal_true(t2, id)) || g.is_true(s))
}

/// R6.4: replaces similar (or equal-goal) pairs by their generalization until
/// none is left; returns the steps taken in order.
pub fn generalize_all(
    tasks: &mut TaskSet,
    cfg: &LearnerConfig,
    states: &StateTable,
    now: f64,
) -> Vec<Generalization> {
    let mut steps = Vec::new();
    if !cfg.generalization_enabled {
        return steps;
    }
    loop {
        let list = tasks.tasks();
        let mut found = None;
        'search: for i in 0..list.len() {
            for j in i + 1..list.len() {
                let (a, b) = (&list[i], &list[j]);
                if a.goal == b.goal {
                    found = Some((a.id, b.id, None));
                    break 'search;
                }
                if let Some(sim) = similar_goals(&a.goal, &b.goal, cfg.generalization_max_diff) {
                    if keeps_goal_states(&sim.goal, tasks, a.id, b.id, states) {
                        found = Some((a.id, b.id, Some(sim)));
                        break 'search;
                    }
                }
            }
        }
        let Some((id1, id2, sim)) = found else { break };
        let id = tasks.fresh_id();
        let n = tasks.n_actions();
        let (t, case) = {
            let (Some(t1), Some(t2)) = (tasks.get(id1), tasks.get(id2)) else {
                break;
            };
            generalize_pair(t1, t2, sim.as_ref(), n, id, now)
        };
        tasks.remove(id1);
        tasks.remove(id2);
        tasks.insert(t, states);
        steps.push(Generalization {
            from: [id1, id2],
            into: id,
            case,
        });
    }
    steps
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::BeliefId;
    use crate::state::{State, StateBelief};
    use crate::vocab::Vocabulary;
    use proptest::prelude::*;

    /// The paper's red-button example (§3.5, Fig. 5).
    struct Fig5 {
        v: Vocabulary,
        table: StateTable,
        tasks: TaskSet,
        cfg: LearnerConfig,
    }

    impl Fig5 {
        fn new() -> Self {
            Self {
                v: Vocabulary::default(),
                table: StateTable::default(),
                tasks: TaskSet::new(2),
                cfg: LearnerConfig::default(),
            }
        }
        fn state(&mut self, loc: &str, on: &str) -> crate::state::StateId {
            let f = [
                ("object", "object"),
                ("color", "red"),
                ("type", "button"),
                ("location", loc),
                ("state", on),
            ];
            let s = State::new(vec![StateBelief {
                id: BeliefId(1),
                features: FeatureMap::from_pairs(
                    f.iter().map(|(k, x)| (self.v.intern(k), self.v.intern(x))),
                ),
            }]);
            let (id, new) = self.table.intern(&s);
            if new {
                self.tasks.on_new_state(&self.table, id);
            }
            id
        }
        /// A task "turn ON the red button at `loc`", learned with action `a`.
        fn task(&mut self, loc: &str, a: usize) -> TaskId {
            let (s1, s2) = (self.state(loc, "off"), self.state(loc, "on"));
            let g = Goal::infer(self.table.get(s1), self.table.get(s2)).unwrap();
            let t = self.tasks.create(&self.cfg, &self.table, g, s1, 0.0);
            self.tasks.learn(&self.cfg, &self.table, s1, a, s2, None);
            t
        }
    }

    #[test]
    fn fig5a_similar_policies_generalize_location_from_all_patterns() {
        // R6.1–R6.3, Fig. 5(a): press in both places.
        let mut f = Fig5::new();
        let t1 = f.task("(1,2,3)", 0);
        let t2 = f.task("(4,5,6)", 0);
        let steps = generalize_all(&mut f.tasks, &f.cfg, &f.table, 1.0);
        assert_eq!(steps.len(), 1);
        assert_eq!(steps[0].from, [t1, t2]);
        assert_eq!(steps[0].case, PolicyCase::Similar);
        assert_eq!(f.tasks.len(), 1);
        let g = &f.tasks.tasks()[0];
        let loc = f.v.get("location").unwrap();
        assert!(
            g.goal.beliefs()[0].criteria.get(loc).is_none(),
            "G_gen drops the location"
        );
        assert_eq!(g.initiation.len(), 1, "one reduced pattern");
        assert!(g.initiation[0].beliefs()[0].get(loc).is_none());
        assert!((g.q_row(2, 0)[0] - 0.55).abs() < 1e-12);
        // The general task initiates with a red button anywhere, and any red button ON achieves it.
        let s_new = f.state("(7,8,9)", "off");
        let s_new_on = f.state("(7,8,9)", "on");
        let g = f.tasks.tasks()[0].id;
        assert!(f.tasks.relevant(g, s_new));
        assert!(f.tasks.goal_true(g, s_new_on));
    }

    #[test]
    fn fig5b_different_policies_keep_both_patterns() {
        // R6.3, Fig. 5(b): press at (1,2,3), flip at (4,5,6).
        let mut f = Fig5::new();
        f.task("(1,2,3)", 0);
        f.task("(4,5,6)", 1);
        let steps = generalize_all(&mut f.tasks, &f.cfg, &f.table, 1.0);
        assert_eq!(steps.len(), 1);
        assert_eq!(steps[0].case, PolicyCase::Different);
        let g = &f.tasks.tasks()[0];
        let loc = f.v.get("location").unwrap();
        assert!(g.goal.beliefs()[0].criteria.get(loc).is_none());
        assert_eq!(g.initiation.len(), 2, "S_task,gen = S_task,1 ∪ S_task,2");
        let s1 = f.state("(1,2,3)", "off");
        let s2 = f.state("(4,5,6)", "off");
        let g = f.tasks.tasks()[0].id;
        let q1 = f.tasks.q(g, s1).unwrap();
        let q2 = f.tasks.q(g, s2).unwrap();
        assert!(
            q1[0] > q1[1] && q2[1] > q2[0],
            "in loc 1 press, in loc 2 flip"
        );
    }

    #[test]
    fn labels_and_counts_are_kept() {
        // R6.4
        let mut f = Fig5::new();
        let t1 = f.task("(1,2,3)", 0);
        let t2 = f.task("(4,5,6)", 0);
        {
            let a = f.tasks.get_mut(t1).unwrap();
            a.labels.push("on".into());
            a.attempts = 2;
            a.successes = 1;
        }
        {
            let b = f.tasks.get_mut(t2).unwrap();
            b.labels.push("lit".into());
            b.attempts = 3;
            b.successes = 3;
        }
        generalize_all(&mut f.tasks, &f.cfg, &f.table, 1.0);
        let g = &f.tasks.tasks()[0];
        assert_eq!(g.labels, vec!["on".to_string(), "lit".to_string()]);
        assert_eq!((g.attempts, g.successes), (5, 4));
        assert_eq!(g.generalized_from, vec![t1, t2]);
    }

    #[test]
    fn different_expectations_or_too_many_differences_are_not_similar() {
        // R6.1: identical expt required; at most 4 differing criteria.
        let x = |crit: &[(u32, u32)], e: u32| GoalBelief {
            criteria: FeatureMap::from_pairs(crit.iter().map(|&(k, v)| (Symbol(k), Symbol(v)))),
            expectation: FeatureMap::from_pairs([(Symbol(99), Symbol(e))]),
        };
        let g = |c: &[(u32, u32)], e| Goal::new(vec![x(c, e)]);
        assert!(similar_goals(&g(&[(1, 1)], 5), &g(&[(1, 2)], 6), 4).is_none());
        assert!(
            similar_goals(&g(&[(1, 1)], 5), &g(&[(1, 1)], 5), 4).is_none(),
            "equal is not similar"
        );
        let many1 = [(1, 1), (2, 1), (3, 1), (4, 1), (5, 1)];
        let many2 = [(1, 2), (2, 2), (3, 2), (4, 2), (5, 1)];
        assert_eq!(
            similar_goals(&g(&many1, 5), &g(&many2, 5), 4)
                .unwrap()
                .difference,
            4
        );
        let many3 = [(1, 2), (2, 2), (3, 2), (4, 2), (5, 2)];
        assert!(similar_goals(&g(&many1, 5), &g(&many3, 5), 4).is_none());
        assert!(
            similar_goals(&g(&many1, 5), &g(&many3, 5), 5).is_some(),
            "the 4 is configurable"
        );
    }

    type Criteria = Vec<(u32, u32)>;

    fn arb_goal_pair() -> impl Strategy<Value = (Criteria, Criteria, u32)> {
        (
            prop::collection::vec((0u32..5, 0u32..3), 1..5),
            prop::collection::vec((0u32..5, 0u32..3), 1..5),
            0u32..3,
        )
    }

    proptest! {
        #[test]
        fn generalization_never_loses_a_goal_state((c1, c2, e) in arb_goal_pair(), states in prop::collection::vec(prop::collection::vec((0u32..6, 0u32..3), 0..6), 1..4)) {
            // R6.2 property: in a state where one belief at most matches the
            // generalized criteria (one object of its kind), a state achieving
            // G1 or G2 achieves G_gen; and T_gen covers every initiation pattern
            // of T1 and T2.
            let mk = |c: &[(u32, u32)]| Goal::new(vec![GoalBelief {
                criteria: FeatureMap::from_pairs(c.iter().map(|&(k, v)| (Symbol(k), Symbol(10 + v)))),
                expectation: FeatureMap::from_pairs([(Symbol(5), Symbol(10 + e))]),
            }]);
            let (g1, g2) = (mk(&c1), mk(&c2));
            let Some(sim) = similar_goals(&g1, &g2, 4) else { return Ok(()) };
            for raw in &states {
                let s = State::new(vec![StateBelief {
                    id: BeliefId(1),
                    features: FeatureMap::from_pairs(raw.iter().map(|&(k, v)| (Symbol(k), Symbol(10 + v)))),
                }]);
                if g1.is_true(&s) || g2.is_true(&s) {
                    prop_assert!(sim.goal.is_true(&s));
                }
            }
            // Through the task set: generalize two tasks built on these goals,
            // with the random states known, and check that no goal state and no
            // initiation state is lost.
            let mut table = StateTable::default();
            for raw in &states {
                let s = State::new(vec![StateBelief {
                    id: BeliefId(1),
                    features: FeatureMap::from_pairs(raw.iter().map(|&(k, v)| (Symbol(k), Symbol(10 + v)))),
                }]);
                table.intern(&s);
            }
            let mut tasks = TaskSet::new(2);
            for (id, _) in table.iter() {
                tasks.on_new_state(&table, id);
            }
            let cfg = LearnerConfig::default();
            let mut ids = vec![];
            for (g, raw) in [(&g1, &c1), (&g2, &c2)] {
                let s = State::new(vec![StateBelief { id: BeliefId(1), features: FeatureMap::from_pairs(raw.iter().map(|&(k, v)| (Symbol(k), Symbol(10 + v)))) }]);
                let (sid, new) = table.intern(&s);
                if new { tasks.on_new_state(&table, sid); }
                ids.push(sid);
                tasks.create(&cfg, &table, g.clone(), sid, 0.0);
            }
            let goal_states: Vec<_> = table.iter().filter(|(id, _)| tasks.tasks().iter().any(|t| tasks.goal_true(t.id, *id))).map(|(id, _)| id).collect();
            let steps = generalize_all(&mut tasks, &cfg, &table, 0.0);
            if !steps.is_empty() {
                prop_assert_eq!(tasks.len(), 1);
                for sid in ids {
                    let t0 = tasks.tasks()[0].id;
                    prop_assert!(tasks.relevant(t0, sid) || tasks.goal_true(t0, sid));
                }
            }
            for sid in goal_states {
                prop_assert!(tasks.tasks().iter().any(|t| tasks.goal_true(t.id, sid)), "goal state lost");
            }
        }
    }
}
