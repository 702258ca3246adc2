//! Post-evaluation of a learned task set (SGE-SPEC R10.7).
//!
//! For each goal, a test suite of five initial states computed from the box
//! model (never hand-picked, so any box file works): every state reachable
//! from the box's initial state in which no pulse variable is sounding and the
//! goal does not hold is a candidate; its distance is the fewest actions to the
//! goal. Three **near** states (1–2 actions) and two **far** states (more than
//! 2) are chosen deterministically, spread evenly over the candidates sorted by
//! (distance, description). A task set reaches the goal from a state when an
//! agent using only its tasks gets there: in each state it executes the
//! action with the highest value among the tasks related to the goal (R10.4)
//! that are relevant there (then the most confident task), never repeating an
//! action already tried in the same state (it changed nothing), up to
//! `max_actions`.
//!
//! # Examples
//! ```
//! use sge_hal::puzzle_box::BoxSpec;
//! use sge_sim::evaluation::test_suite;
//! let suite = test_suite(&BoxSpec::paper(), "open").unwrap();
//! assert_eq!(suite.len(), 5);
//! assert!(suite[..3].iter().all(|c| (1..=2).contains(&c.distance)));
//! assert!(suite[3..].iter().all(|c| c.distance > 2));
//! ```

use serde::{Deserialize, Serialize};
use sge_hal::puzzle_box::{ActionError, BoxSpec, BoxState, PuzzleBox};
use sge_learner::Learner;

use sge_step::glue;

/// One initial state of a test suite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SuiteState {
    /// The box state.
    #[serde(skip)]
    pub state: Option<BoxState>,
    /// Its readable description.
    pub description: String,
    /// Fewest actions to the goal.
    pub distance: usize,
}

/// Why a suite could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    /// The goal is not a label of the box.
    #[error("the box has no label {0:?}")]
    UnknownGoal(String),
    /// The box model failed.
    #[error(transparent)]
    Box(#[from] ActionError),
    /// Not enough near or far states exist.
    #[error("goal {goal:?}: only {near} near and {far} far initial states exist (need 3 and 2)")]
    TooFew {
        /// The goal.
        goal: String,
        /// Near candidates.
        near: usize,
        /// Far candidates.
        far: usize,
    },
}

fn spread<T: Clone>(v: &[T], k: usize) -> Vec<T> {
    (0..k).map(|i| v[i * v.len() / k].clone()).collect()
}

/// R10.7: the five initial states of `goal`'s suite: three near, then two far.
pub fn test_suite(spec: &BoxSpec, goal: &str) -> Result<Vec<SuiteState>, SuiteError> {
    if spec.label_holds(goal, &spec.initial_state()).is_none() {
        return Err(SuiteError::UnknownGoal(goal.to_owned()));
    }
    let pulses: Vec<usize> = (0..spec.variables().len())
        .filter(|&i| spec.variables()[i].pulse)
        .collect();
    let mut cands = Vec::new();
    for (s, _) in spec.reachable(&spec.initial_state(), 16)? {
        if pulses
            .iter()
            .any(|&i| s.get(i) != Some(spec.variables()[i].initial))
        {
            continue;
        }
        if spec.label_holds(goal, &s) == Some(true) {
            continue;
        }
        if let Some(p) =
            spec.shortest_path(&s, |sp, st| sp.label_holds(goal, st).unwrap_or(false), 16)?
        {
            cands.push(SuiteState {
                description: spec.describe(&s),
                state: Some(s),
                distance: p.len(),
            });
        }
    }
    cands.sort_by(|a, b| (a.distance, &a.description).cmp(&(b.distance, &b.description)));
    let near: Vec<_> = cands
        .iter()
        .filter(|c| (1..=2).contains(&c.distance))
        .cloned()
        .collect();
    let far: Vec<_> = cands.iter().filter(|c| c.distance > 2).cloned().collect();
    if near.len() < 3 || far.len() < 2 {
        return Err(SuiteError::TooFew {
            goal: goal.to_owned(),
            near: near.len(),
            far: far.len(),
        });
    }
    let mut out = spread(&near, 3);
    out.extend(spread(&far, 2));
    Ok(out)
}

/// The outcome of one suite state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// The suite state's description.
    pub from: String,
    /// Its distance to the goal.
    pub distance: usize,
    /// Actions used, if the goal was reached.
    pub actions: Option<usize>,
}

/// R10.7: runs the suite with the learner's task set (the learner is cloned:
/// nothing it knows changes). The box stands at `placement_mm` (the
/// experiment uses the box's home placement: the standard test set-up,
/// whatever the session did to the box).
pub fn evaluate(
    learner: &Learner,
    spec: &BoxSpec,
    goal: &str,
    suite: &[SuiteState],
    placement_mm: [f64; 3],
    max_actions: usize,
) -> Result<Vec<Trial>, ActionError> {
    let mut out = Vec::new();
    for start in suite {
        let Some(state) = start.state else { continue };
        let mut leo = learner.clone();
        let mut world = PuzzleBox::new(spec.clone());
        world.set_placement_mm(placement_mm);
        if world.set_state(&state).is_err() {
            continue;
        }
        let mut obs = Vec::new();
        let mut now = 1e9; // after the session: beliefs are refreshed at once
        let mut reached = None;
        let mut tried: Vec<(sge_learner::state::StateId, usize)> = Vec::new();
        for step in 0..=max_actions {
            world.observe_into(&mut obs);
            leo.perceive(now, &glue::readings(&obs));
            if spec.label_holds(goal, &world.state()) == Some(true) {
                reached = Some(step);
                break;
            }
            if step == max_actions {
                break;
            }
            let s = leo.current_state();
            let tasks = leo.task_set();
            // Over the related tasks relevant here, the action with the
            // highest value (ties: the more confident task, then the older
            // one, then the lower action index), leaving out actions already
            // tried in this very state: they changed nothing.
            let mut best: Option<(f64, f64, std::cmp::Reverse<u32>, std::cmp::Reverse<usize>)> =
                None;
            for t in tasks
                .tasks()
                .iter()
                .filter(|t| glue::related(spec, &leo, t, goal))
            {
                let Some(q) = tasks.q(t.id, s) else { continue };
                for (a, v) in q.iter().enumerate() {
                    if tried.contains(&(s, a)) {
                        continue;
                    }
                    let key = (
                        *v,
                        t.confidence(),
                        std::cmp::Reverse(t.id.0),
                        std::cmp::Reverse(a),
                    );
                    if best.is_none_or(|b| key.partial_cmp(&b) == Some(std::cmp::Ordering::Greater))
                    {
                        best = Some(key);
                    }
                }
            }
            let Some((_, _, _, std::cmp::Reverse(a))) = best else {
                break;
            };
            tried.push((s, a));
            world.apply_index(a)?;
            now += 1.0;
        }
        out.push(Trial {
            from: start.description.clone(),
            distance: start.distance,
            actions: reached,
        });
    }
    Ok(out)
}
