//! The paper's experiment: N SELF and N GUIDE sessions, the post-evaluation
//! and the six measures of Table 2 (SGE-SPEC R10.5–R10.8).
//!
//! Sessions run in parallel on all cores (rayon); each has its own seed,
//! derived from the experiment's seed, the condition and the session index,
//! so the whole experiment replays from one seed.
//!
//! # Examples
//! ```
//! use sge_tools::experiment::{run_experiment, ExperimentSpec};
//! let spec = ExperimentSpec { sessions: 2, minutes: 3.0, ..ExperimentSpec::default() };
//! let out = run_experiment(&spec, |_| {}).unwrap();
//! assert_eq!(out.self_results.len(), 2);
//! assert_eq!(out.guide_results.len(), 2);
//! assert_eq!(out.measures().len(), 6);
//! ```

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sge_hal::puzzle_box::BoxSpec;
use sge_learner::LearnerConfig;

use crate::evaluation::{evaluate, test_suite, SuiteError, SuiteState, Trial};
use crate::session::{run_session, SessionError, SessionLog, SessionSpec};
use crate::teacher::{SimulatedTeacher, TeacherConfig, TeacherNewError, TeacherStyle};

/// The six measures of Table 2, in order: (name, title, paper SELF, paper GUIDE, SELF expected greater).
pub const MEASURES: [(&str, &str, f64, f64, bool); 6] = [
    ("actions_to_first_goal", "Actions to reach the first goal in the session", 11.2, 3.56, true),
    ("task_set_size", "Size of the resulting task set", 10.4, 7.55, true),
    ("tasks_for_blue", "Tasks related to T_Blue", 0.833, 1.333, false),
    ("tasks_for_open", "Tasks related to T_Open", 1.0, 1.77, false),
    ("init_states_reaching_open", "Initial states from which T_Open is reached", 0.58, 1.56, false),
    ("actions_to_blue_post", "Actions to reach T_Blue in post-evaluation (mean over the suite states reached; the cap when none is)", 2.66, 1.69, true),
];

/// What an experiment runs.
#[derive(Debug, Clone)]
pub struct ExperimentSpec {
    /// Sessions per condition.
    pub sessions: usize,
    /// The experiment's seed.
    pub seed: u64,
    /// Minutes per session (R10.5: 25).
    pub minutes: f64,
    /// The GUIDE condition's teacher.
    pub teacher: TeacherStyle,
    /// The box.
    pub spec: BoxSpec,
    /// The learner's configuration (ablations change it).
    pub learner: LearnerConfig,
    /// The goals: the first two are the measures' "blue" and "open"; a third
    /// (T_Song) is reported beside them.
    pub goals: Vec<String>,
    /// Post-evaluation: most actions per trial.
    pub max_eval_actions: usize,
    /// Where each session's box starts.
    pub initial: crate::session::InitialState,
}

impl Default for ExperimentSpec {
    fn default() -> Self {
        Self {
            sessions: 10,
            seed: 1,
            minutes: 25.0,
            teacher: TeacherStyle::Paper,
            spec: BoxSpec::paper(),
            learner: Self::learner_defaults(),
            goals: vec!["blue".into(), "open".into(), "song".into()],
            max_eval_actions: 10,
            initial: crate::session::InitialState::RandomNonGoal,
        }
    }
}

impl ExperimentSpec {
    /// The learner configuration of the paper's experiment: the spec's
    /// defaults with the timing of the paper's robot. R7.5 decision: one
    /// manual action of Leo (reach, manipulate the box, return, then eye
    /// contact) takes `action_seconds = 20` s here, not the runtime default of
    /// 3 s. At 3 s the simulated robot performs 333 actions in a 25-minute
    /// session and explores the whole box by itself, so SELF learns more than
    /// GUIDE and none of Table 2's differences appear; at 20 s (about 70
    /// actions) the session is as short in actions as the paper's, and the
    /// measures land near the paper's (see `docs/experiment.md`).
    pub fn learner_defaults() -> LearnerConfig {
        LearnerConfig {
            action_seconds: 20.0,
            ..LearnerConfig::default()
        }
    }
}

/// Why an experiment could not run.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// A session failed.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The teacher could not be built.
    #[error(transparent)]
    Teacher(#[from] TeacherNewError),
    /// A post-evaluation suite could not be built.
    #[error(transparent)]
    Suite(#[from] SuiteError),
    /// The post-evaluation failed.
    #[error("post-evaluation failed: {0}")]
    Eval(#[from] sge_hal::puzzle_box::ActionError),
    /// Fewer than two goals.
    #[error("an experiment needs at least two goals (the box's labels), got {0:?}")]
    Goals(Vec<String>),
}

/// One session's results.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SessionResult {
    /// "self" or "guide".
    pub condition: String,
    /// Index within the condition.
    pub index: usize,
    /// The learner's seed.
    pub seed: u64,
    /// The six measures, in [`MEASURES`] order.
    pub measures: [f64; 6],
    /// Post-evaluation trials per goal.
    pub trials: Vec<(String, Vec<Trial>)>,
    /// Tasks related to each goal (R10.4).
    pub related: Vec<(String, usize)>,
    /// Tasks in the set at the end of each minute.
    pub tasks_per_minute: Vec<f64>,
    /// Goal-state encounters so far at the end of each minute.
    pub goals_per_minute: Vec<f64>,
    /// Utterances per robot action by kind: suggestion, label, test, positive, negative.
    pub teacher_rates: Option<[f64; 5]>,
    /// The session log (R10.6).
    pub log: SessionLog,
}

/// A finished experiment.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ExperimentOutcome {
    /// SELF sessions.
    pub self_results: Vec<SessionResult>,
    /// GUIDE sessions.
    pub guide_results: Vec<SessionResult>,
    /// The suites used (goal, states).
    pub suites: Vec<(String, Vec<SuiteState>)>,
}

impl ExperimentOutcome {
    /// Per measure: (name, title, SELF values, GUIDE values, paper SELF, paper GUIDE, SELF expected greater).
    #[allow(clippy::type_complexity)]
    pub fn measures(
        &self,
    ) -> Vec<(
        &'static str,
        &'static str,
        Vec<f64>,
        Vec<f64>,
        f64,
        f64,
        bool,
    )> {
        MEASURES
            .iter()
            .enumerate()
            .map(|(i, (n, t, ps, pg, dir))| {
                let v = |r: &[SessionResult]| r.iter().map(|s| s.measures[i]).collect::<Vec<_>>();
                (
                    *n,
                    *t,
                    v(&self.self_results),
                    v(&self.guide_results),
                    *ps,
                    *pg,
                    *dir,
                )
            })
            .collect()
    }
}

/// splitmix64: independent seeds from one.
pub fn derive_seed(seed: u64, stream: u64, index: u64) -> u64 {
    let mut z = seed
        ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ index.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Runs one session of a condition and evaluates it.
pub fn run_one(
    spec: &ExperimentSpec,
    suites: &[(String, Vec<SuiteState>)],
    guided: bool,
    style: TeacherStyle,
    index: usize,
) -> Result<SessionResult, ExperimentError> {
    let stream = if guided { 2 } else { 1 };
    let seed = derive_seed(spec.seed, stream, index as u64);
    let session = SessionSpec {
        seed,
        minutes: spec.minutes,
        learner: spec.learner.clone(),
        spec: spec.spec.clone(),
        goals: spec.goals.clone(),
        initial: spec.initial,
        condition: if guided {
            "guide".into()
        } else {
            "self".into()
        },
        ..SessionSpec::default()
    };
    let mut teacher = if guided {
        let mut cfg = TeacherConfig::style(style);
        cfg.curriculum = spec.goals.iter().take(2).cloned().collect();
        Some(SimulatedTeacher::new(
            cfg,
            &spec.spec,
            derive_seed(spec.seed, 3, index as u64),
        )?)
    } else {
        None
    };
    let out = run_session(
        &session,
        teacher
            .as_mut()
            .map(|t| t as &mut dyn crate::session::SessionTeacher),
        |_| {},
    )?;
    let log = out.log;
    let leo = out.learner;
    let related: Vec<(String, usize)> = spec
        .goals
        .iter()
        .map(|g| {
            (
                g.clone(),
                leo.tasks()
                    .iter()
                    .filter(|t| crate::glue::related(&spec.spec, &leo, t, g))
                    .count(),
            )
        })
        .collect();
    let mut trials = Vec::new();
    for (goal, suite) in suites {
        trials.push((
            goal.clone(),
            evaluate(
                &leo,
                &spec.spec,
                goal,
                suite,
                [0.0; 3],
                spec.max_eval_actions,
            )?,
        ));
    }
    let cap = spec.max_eval_actions as f64;
    let reached = |g: &str| {
        trials
            .iter()
            .find(|(n, _)| n == g)
            .map_or(0, |(_, t)| t.iter().filter(|t| t.actions.is_some()).count())
    };
    let mean_actions = |g: &str| {
        let v: Vec<f64> = trials
            .iter()
            .find(|(n, _)| n == g)
            .map(|(_, t)| {
                t.iter()
                    .filter_map(|t| t.actions.map(|a| a as f64))
                    .collect()
            })
            .unwrap_or_default();
        if v.is_empty() {
            cap
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let (ga, gb) = (&spec.goals[0], &spec.goals[1]);
    let first = log
        .actions_to_first_goal()
        .map_or(log.actions.len() as f64 + 1.0, |n| n as f64);
    let measures = [
        first,
        log.final_tasks.len() as f64,
        related[0].1 as f64,
        related[1].1 as f64,
        reached(gb) as f64,
        mean_actions(ga),
    ];
    let minutes = spec.minutes.ceil() as usize;
    let mut tasks_per_minute = vec![0.0; minutes];
    let mut goals_per_minute = vec![0.0; minutes];
    for (m, slot) in tasks_per_minute.iter_mut().enumerate() {
        let end = (m + 1) as f64 * 60.0;
        let created = log
            .tasks
            .iter()
            .filter(|t| t.at <= end && t.kind == "created")
            .count() as f64;
        let merged = log
            .tasks
            .iter()
            .filter(|t| t.at <= end && t.kind == "generalized")
            .count() as f64;
        *slot = created - merged;
        goals_per_minute[m] = log.goal_entries.iter().filter(|g| g.at <= end).count() as f64;
    }
    let teacher_rates = teacher.as_ref().map(|t| {
        let n = f64::from(t.actions_seen.max(1));
        t.said.map(|c| f64::from(c) / n)
    });
    Ok(SessionResult {
        condition: session.condition,
        index,
        seed,
        measures,
        trials,
        related,
        tasks_per_minute,
        goals_per_minute,
        teacher_rates,
        log,
    })
}

/// The post-evaluation suites of the experiment's goals (R10.7).
pub fn suites(spec: &ExperimentSpec) -> Result<Vec<(String, Vec<SuiteState>)>, ExperimentError> {
    if spec.goals.len() < 2 {
        return Err(ExperimentError::Goals(spec.goals.clone()));
    }
    spec.goals
        .iter()
        .map(|g| Ok((g.clone(), test_suite(&spec.spec, g)?)))
        .collect()
}

/// Runs `n` sessions of one condition in parallel; `tick` is called after each.
pub fn run_condition(
    spec: &ExperimentSpec,
    suites: &[(String, Vec<SuiteState>)],
    guided: bool,
    style: TeacherStyle,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<SessionResult>, ExperimentError> {
    (0..spec.sessions)
        .into_par_iter()
        .map(|i| {
            let r = run_one(spec, suites, guided, style, i);
            tick();
            r
        })
        .collect()
}

/// Runs the whole experiment: SELF and GUIDE with the spec's teacher.
pub fn run_experiment(
    spec: &ExperimentSpec,
    tick: impl Fn(()) + Sync,
) -> Result<ExperimentOutcome, ExperimentError> {
    let suites = suites(spec)?;
    let t = || tick(());
    let self_results = run_condition(spec, &suites, false, spec.teacher, &t)?;
    let guide_results = run_condition(spec, &suites, true, spec.teacher, &t)?;
    Ok(ExperimentOutcome {
        self_results,
        guide_results,
        suites,
    })
}
