//! The paper's experiment: N SELF and N GUIDE sessions, the post-evaluation
//! and the six measures of Table 2 (SGE-SPEC R10.5–R10.8).
//!
//! Sessions run in parallel on all cores (rayon); each has its own seed,
//! derived from the experiment's seed, the condition and the session index,
//! so the whole experiment replays from one seed.
//!
//! # Examples
//! ```
//! use sge_sim::experiment::{run_experiment, ExperimentSpec};
//! let spec = ExperimentSpec { sessions: 2, minutes: 3.0, ..ExperimentSpec::default() };
//! let out = run_experiment(&spec, |_| {}).unwrap();
//! assert_eq!(out.self_results.len(), 2);
//! assert_eq!(out.guide_results.len(), 2);
//! assert_eq!(out.measures().len(), sge_sim::experiment::N_MEASURES);
//! ```

#[cfg(feature = "parallel")]
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sge_hal::puzzle_box::BoxSpec;
use sge_learner::{Learner, LearnerConfig};

use crate::evaluation::{evaluate, test_suite, SuiteError, SuiteState, Trial};
use crate::session::{run_session, SessionError, SessionLog, SessionSpec};
use sge_sim_teacher::{SimulatedTeacher, TeacherConfig, TeacherNewError, TeacherStyle};

/// A published value of Table 2: the two means and the t statistic with
/// 19 degrees of freedom (10 SELF sessions, 9 GUIDE participants).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PaperValue {
    /// The paper's SELF mean.
    pub self_mean: f64,
    /// The paper's GUIDE mean.
    pub guide_mean: f64,
    /// The paper's t(19), sign as published (SELF − GUIDE).
    pub t: f64,
}

/// The paper's sample sizes: 10 SELF sessions, 9 GUIDE participants (§5.1).
pub const PAPER_N: (usize, usize) = (10, 9);

impl PaperValue {
    /// Cohen's d recovered from the published t: for two independent samples
    /// with a pooled variance, `t = d / sqrt(1/n1 + 1/n2)`, so
    /// `d = |t| · sqrt(1/10 + 1/9)`, positive in the paper's direction.
    pub fn d(&self) -> f64 {
        let (n1, n2) = (PAPER_N.0 as f64, PAPER_N.1 as f64);
        self.t.abs() * (1.0 / n1 + 1.0 / n2).sqrt()
    }
}

/// One measure of the experiment, named after the goals it is about.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasureDef {
    /// Machine name, e.g. `tasks_for_blue` (from the chosen goals).
    pub name: String,
    /// Readable title.
    pub title: String,
    /// The hypothesis from the paper's argument (§5.1, §6), for any box:
    /// SELF's mean is the greater.
    pub expect_self_greater: bool,
    /// The paper's published value for the measure in this role (its goals
    /// T_Blue and T_Open were the first and second taught), if it published one.
    pub paper: Option<PaperValue>,
    /// One of Table 2's six measures (counts toward "all six").
    pub scored: bool,
    /// The sentence of the paper the direction comes from.
    pub argument: String,
}

/// Number of measures per session (Table 2's six, then the first goal's reachability).
pub const N_MEASURES: usize = 7;

/// The measures of an experiment teaching `goals` (the first two are the
/// measured ones: the paper's T_Blue and T_Open roles). The first six are
/// Table 2's, in its order; the seventh is the first goal's reachability
/// in the post-evaluation, which the paper reports as no difference ("though
/// we didn't find this particular difference for the TBlue goal") and gives
/// no number for, so it is reported but not scored.
///
/// Directions come from the paper's argument, not from its numbers: guidance
/// reaches goals sooner, gives a smaller set more related to the taught goals,
/// whose tasks reach the goals from more states in fewer actions.
pub fn measure_defs(goals: &[String]) -> Vec<MeasureDef> {
    let a = goals.first().map_or("a", String::as_str);
    let b = goals.get(1).map_or("b", String::as_str);
    let pv = |self_mean, guide_mean, t| {
        Some(PaperValue {
            self_mean,
            guide_mean,
            t,
        })
    };
    let m = |name: String, title: String, self_greater, paper, scored, argument: &str| MeasureDef {
        name,
        title,
        expect_self_greater: self_greater,
        paper,
        scored,
        argument: argument.to_owned(),
    };
    vec![
        m(
            "actions_to_first_goal".into(),
            "Actions to reach the first goal in the session".into(),
            true,
            pv(11.2, 3.56, 2.11),
            true,
            "the human teacher is able to guide the robot to the desired goal states faster than it discovers them on its own",
        ),
        m(
            "task_set_size".into(),
            "Size of the resulting task set".into(),
            true,
            pv(10.4, 7.55, 7.18),
            true,
            "The task sets resulting from guidance are smaller",
        ),
        m(
            format!("tasks_for_{a}"),
            format!("Tasks related to {a}"),
            false,
            pv(0.833, 1.333, -2.58),
            true,
            "In the GUIDE condition, the resulting Tasks sets were more related to the experiment goals",
        ),
        m(
            format!("tasks_for_{b}"),
            format!("Tasks related to {b}"),
            false,
            pv(1.0, 1.77, -1.83),
            true,
            "In the GUIDE condition, the resulting Tasks sets were more related to the experiment goals",
        ),
        m(
            format!("init_states_reaching_{b}"),
            format!("Suite states from which {b} is reached"),
            false,
            pv(0.58, 1.56, -2.88),
            true,
            "resulting in fewer tasks that were learned faster and generalized better to new starting states",
        ),
        m(
            format!("actions_to_{a}_post"),
            format!("Actions to reach {a} in post-evaluation (mean over the suite states reached; sessions reaching none left out)"),
            true,
            pv(2.66, 1.69, 2.19),
            true,
            "the resulting representation of these tasks is more useful at a later time",
        ),
        m(
            format!("init_states_reaching_{a}"),
            format!("Suite states from which {a} is reached"),
            false,
            None,
            false,
            "generalized better to new starting states (the paper found no difference for T_Blue and gives no number)",
        ),
    ]
}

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
    /// How the robot's actions push the box on the table.
    pub nudge: crate::session::Nudge,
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
            // Calibration: the paper says nothing of the box moving on
            // the table, so the experiment's box stays put (the nudges are
            // swept in the report's calibration table).
            nudge: crate::session::Nudge {
                probability: 0.0,
                ..crate::session::Nudge::default()
            },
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

/// The goals logged for a box: the paper's three (`blue`, `open`, `song`)
/// if the box has those labels, else all its labels.
pub fn default_goals(spec: &BoxSpec) -> Vec<String> {
    let names: Vec<String> = spec.labels().iter().map(|l| l.name.clone()).collect();
    let paper: Vec<String> = ["blue", "open", "song"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    if paper.iter().all(|g| names.contains(g)) {
        paper
    } else {
        names
    }
}

/// The goals an experiment on a box teaches and measures by default: the
/// first three [`default_goals`] that have a post-evaluation suite.
pub fn experiment_goals(spec: &BoxSpec) -> Vec<String> {
    default_goals(spec)
        .into_iter()
        .filter(|g| test_suite(spec, g).is_ok())
        .take(3)
        .collect()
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
    /// The measures, in [`measure_defs`] order; `None` where a session has
    /// no value (actions to the first goal in post-evaluation when no suite
    /// state reached it).
    pub measures: Vec<Option<f64>>,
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
    /// Utterances by kind (as above) and context: after eye contact, after
    /// an expression, during the action (Table 4).
    pub teacher_contexts: Option<[[u32; 3]; 5]>,
    /// Times the teacher took up a goal of its curriculum (the first time
    /// and every return to it), per curriculum goal.
    pub teacher_rounds: Option<Vec<(String, u32)>>,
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

/// One measure's values over both conditions.
#[derive(Debug, Clone)]
pub struct MeasureValues {
    /// The measure.
    pub def: MeasureDef,
    /// SELF sessions' values (`None`: no value for that session).
    pub self_values: Vec<Option<f64>>,
    /// GUIDE sessions' values.
    pub guide_values: Vec<Option<f64>>,
}

impl MeasureValues {
    /// The values that exist, SELF then GUIDE.
    pub fn present(&self) -> (Vec<f64>, Vec<f64>) {
        let f = |v: &[Option<f64>]| v.iter().flatten().copied().collect::<Vec<_>>();
        (f(&self.self_values), f(&self.guide_values))
    }

    /// Sessions without a value, SELF then GUIDE.
    pub fn missing(&self) -> (usize, usize) {
        let f = |v: &[Option<f64>]| v.iter().filter(|x| x.is_none()).count();
        (f(&self.self_values), f(&self.guide_values))
    }
}

impl ExperimentOutcome {
    /// Every session of several runs (a seed sweep's) in one outcome, with
    /// the first run's suites (every seed of a sweep uses the same ones).
    pub fn pooled<'a>(runs: impl IntoIterator<Item = &'a ExperimentOutcome> + Clone) -> Self {
        Self {
            self_results: runs
                .clone()
                .into_iter()
                .flat_map(|o| o.self_results.iter().cloned())
                .collect(),
            guide_results: runs
                .clone()
                .into_iter()
                .flat_map(|o| o.guide_results.iter().cloned())
                .collect(),
            suites: runs
                .into_iter()
                .next()
                .map(|o| o.suites.clone())
                .unwrap_or_default(),
        }
    }

    /// Every measure of [`measure_defs`] of `goals` with its values.
    pub fn measures_for(&self, goals: &[String]) -> Vec<MeasureValues> {
        measure_defs(goals)
            .into_iter()
            .enumerate()
            .map(|(i, def)| {
                let v = |r: &[SessionResult]| {
                    r.iter()
                        .map(|s| s.measures.get(i).copied().flatten())
                        .collect::<Vec<_>>()
                };
                MeasureValues {
                    def,
                    self_values: v(&self.self_results),
                    guide_values: v(&self.guide_results),
                }
            })
            .collect()
    }

    /// [`Self::measures_for`] the outcome's own goals (the suites' goals).
    pub fn measures(&self) -> Vec<MeasureValues> {
        let goals: Vec<String> = self.suites.iter().map(|(g, _)| g.clone()).collect();
        self.measures_for(&goals)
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
        nudge: spec.nudge,
        condition: if guided {
            "guide".into()
        } else {
            "self".into()
        },
        ..SessionSpec::default()
    };
    let mut teacher = if guided {
        let mut cfg = TeacherConfig::teaching(style, &spec.goals);
        // One clock: the teacher expects the actions to last what they last.
        cfg.action_seconds = spec.learner.action_seconds;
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
            .map(|t| t as &mut dyn sge_sim_teacher::SessionTeacher),
        |_| {},
    )?;
    let ev = evaluate_session(spec, suites, &out.log, &out.learner)?;
    let teacher_rates = teacher
        .as_ref()
        .map(|t| teacher_rates(t.said, t.actions_seen));
    let teacher_contexts = teacher.as_ref().map(|t| t.said_contexts);
    let teacher_rounds = teacher.as_ref().map(|t| t.rounds());
    Ok(SessionResult {
        condition: session.condition,
        index,
        seed,
        measures: ev.measures,
        trials: ev.trials,
        related: ev.related,
        tasks_per_minute: ev.tasks_per_minute,
        goals_per_minute: ev.goals_per_minute,
        teacher_rates,
        teacher_contexts,
        teacher_rounds,
        log: out.log,
    })
}

/// What [`evaluate_session`] derives from one finished session.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluated {
    /// The measures, in [`measure_defs`] order (see [`SessionResult::measures`]).
    pub measures: Vec<Option<f64>>,
    /// Post-evaluation trials per goal.
    pub trials: Vec<(String, Vec<Trial>)>,
    /// Tasks related to each goal (R10.4).
    pub related: Vec<(String, usize)>,
    /// Tasks in the set at the end of each minute.
    pub tasks_per_minute: Vec<f64>,
    /// Goal-state entries so far at the end of each minute.
    pub goals_per_minute: Vec<f64>,
}

/// The post-evaluation (R10.7) and the measures of Table 2 of one finished
/// session: its log (R10.6) and the learner holding its final task set.
/// The simulated experiment ([`run_one`]) and a study session with a
/// person (`sge study`, whose learner is rebuilt from the core's
/// checkpoint) both go through here. `spec` gives the box, the goals (the
/// first two are the measured ones), the post-evaluation's action limit and
/// the session's minutes (for the per-minute curves).
pub fn evaluate_session(
    spec: &ExperimentSpec,
    suites: &[(String, Vec<SuiteState>)],
    log: &SessionLog,
    leo: &Learner,
) -> Result<Evaluated, ExperimentError> {
    if spec.goals.len() < 2 {
        return Err(ExperimentError::Goals(spec.goals.clone()));
    }
    let related: Vec<(String, usize)> = spec
        .goals
        .iter()
        .map(|g| {
            (
                g.clone(),
                leo.tasks()
                    .iter()
                    .filter(|t| sge_step::glue::related(&spec.spec, leo, t, g))
                    .count(),
            )
        })
        .collect();
    let mut trials = Vec::new();
    for (goal, suite) in suites {
        trials.push((
            goal.clone(),
            evaluate(
                leo,
                &spec.spec,
                goal,
                suite,
                [0.0; 3],
                spec.max_eval_actions,
            )?,
        ));
    }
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
        // The paper: "whether or not the set could reach the goal state
        // and if so the number of actions needed": a mean over the reached
        // trials; a set that reached none has no value (reported apart).
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    let (ga, gb) = (&spec.goals[0], &spec.goals[1]);
    let related_to = |g: &str| related.iter().find(|(n, _)| n == g).map_or(0, |r| r.1);
    let first = log
        .actions_to_first_goal()
        .map_or(log.actions.len() as f64 + 1.0, |n| n as f64);
    let measures = vec![
        Some(first),
        Some(log.final_tasks.len() as f64),
        Some(related_to(ga) as f64),
        Some(related_to(gb) as f64),
        Some(reached(gb) as f64),
        mean_actions(ga),
        Some(reached(ga) as f64),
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
    Ok(Evaluated {
        measures,
        trials,
        related,
        tasks_per_minute,
        goals_per_minute,
    })
}

/// Table 3's kinds of scaffolding, in [`SessionResult::teacher_rates`]
/// order: suggestion, label, test, positive, negative.
pub const TEACHER_KINDS: [&str; 5] = [
    "suggestions",
    "labels",
    "tests",
    "positive feedback",
    "negative feedback",
];

/// The Table 3 kind (index into [`TEACHER_KINDS`]) of an utterance's act,
/// named as in the session log ([`sge_learner::Scaffold::kind_name`]): a
/// pre-label counts as a label (the simulated teacher counts it so); points,
/// queries and sentences that did not parse are not Table 3 kinds.
pub fn teacher_kind(act: &str) -> Option<usize> {
    match act {
        "suggestion" => Some(0),
        "label" | "pre-label" => Some(1),
        "test" => Some(2),
        "feedback+" => Some(3),
        "feedback-" => Some(4),
        _ => None,
    }
}

/// Utterances of the session log per Table 3 kind ([`teacher_kind`]).
pub fn said_by_kind(log: &SessionLog) -> [u32; 5] {
    let mut said = [0; 5];
    for u in &log.utterances {
        if let Some(k) = teacher_kind(&u.act) {
            said[k] += 1;
        }
    }
    said
}

/// Table 3: utterances per robot action by kind, from the counts per kind
/// and the robot actions the teacher saw (at least one, so no division by 0).
pub fn teacher_rates(said: [u32; 5], actions: u32) -> [f64; 5] {
    let n = f64::from(actions.max(1));
    said.map(|c| f64::from(c) / n)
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

/// Runs `n` sessions of one condition (in parallel with the `parallel`
/// feature, the default); `tick` is called after each.
pub fn run_condition(
    spec: &ExperimentSpec,
    suites: &[(String, Vec<SuiteState>)],
    guided: bool,
    style: TeacherStyle,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<SessionResult>, ExperimentError> {
    #[cfg(feature = "parallel")]
    let sessions = (0..spec.sessions).into_par_iter();
    #[cfg(not(feature = "parallel"))]
    let sessions = 0..spec.sessions;
    sessions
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table3_counts_from_the_log_are_the_simulated_teachers_own() {
        // `sge study` counts a person's utterances from the session log;
        // for the simulated teacher that count must be the one it keeps.
        let ex = ExperimentSpec {
            sessions: 1,
            minutes: 6.0,
            ..ExperimentSpec::default()
        };
        let session = SessionSpec {
            minutes: ex.minutes,
            learner: ex.learner.clone(),
            goals: ex.goals.clone(),
            condition: "guide".into(),
            ..SessionSpec::default()
        };
        let mut cfg = TeacherConfig::teaching(TeacherStyle::Paper, &ex.goals);
        cfg.action_seconds = ex.learner.action_seconds;
        let mut t = SimulatedTeacher::new(cfg, &ex.spec, 5).unwrap();
        let out = run_session(
            &session,
            Some(&mut t as &mut dyn sge_sim_teacher::SessionTeacher),
            |_| {},
        )
        .unwrap();
        assert!(t.said.iter().sum::<u32>() > 3, "{:?}", t.said);
        assert_eq!(said_by_kind(&out.log), t.said);
        let rates = teacher_rates(t.said, t.actions_seen);
        assert_eq!(rates[0], f64::from(t.said[0]) / f64::from(t.actions_seen));
        assert_eq!(teacher_rates([2, 0, 0, 0, 0], 0), [2.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(teacher_kind("pre-label"), Some(1));
        assert_eq!(teacher_kind("did-not-parse"), None);
    }

    #[test]
    fn evaluate_session_is_what_run_one_reports() {
        let ex = ExperimentSpec {
            sessions: 1,
            minutes: 4.0,
            ..ExperimentSpec::default()
        };
        let suites = suites(&ex).unwrap();
        let r = run_one(&ex, &suites, false, ex.teacher, 0).unwrap();
        let session = SessionSpec {
            seed: r.seed,
            minutes: ex.minutes,
            learner: ex.learner.clone(),
            goals: ex.goals.clone(),
            initial: ex.initial,
            nudge: ex.nudge,
            ..SessionSpec::default()
        };
        let out = run_session(&session, None, |_| {}).unwrap();
        let ev = evaluate_session(&ex, &suites, &out.log, &out.learner).unwrap();
        assert_eq!(ev.measures, r.measures);
        assert_eq!(ev.trials, r.trials);
        assert_eq!(ev.tasks_per_minute.len(), 4);
    }

    #[test]
    fn the_paper_box_has_the_papers_goals() {
        let spec = BoxSpec::paper();
        assert_eq!(default_goals(&spec), ["blue", "open", "song"]);
        assert_eq!(experiment_goals(&spec), ["blue", "open", "song"]);
        assert_eq!(ExperimentSpec::default().goals, experiment_goals(&spec));
    }

    #[test]
    fn another_box_has_all_its_labels_and_measures_the_evaluable_ones() {
        let spec = BoxSpec::lever();
        let labels: Vec<String> = spec.labels().iter().map(|l| l.name.clone()).collect();
        assert_eq!(default_goals(&spec), labels);
        let goals = experiment_goals(&spec);
        assert!(goals.len() <= 3);
        assert!(goals.iter().all(|g| test_suite(&spec, g).is_ok()));
        let evaluable: Vec<String> = labels
            .into_iter()
            .filter(|g| test_suite(&spec, g).is_ok())
            .take(3)
            .collect();
        assert_eq!(goals, evaluable);
        assert_eq!(goals.len(), 2, "the lever box has two evaluable labels");
    }
}
