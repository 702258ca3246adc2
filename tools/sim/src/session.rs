//! One in-process session: box → percepts → learner → action → box, on a
//! simulated clock (SGE-SPEC R10.5, R10.6).
//!
//! The clock advances in the learner's time steps (1/30 s); the box is sensed
//! every `sensor_period_s`; each action takes `action_seconds`. A teacher, if
//! any, sees what a person in the room sees (the box, the robot's actions, its
//! cues) and speaks sentences of the R9 grammar, which go through the same
//! parser as the speech service's. Everything is determined by the seed and
//! the spec: a session replays bit for bit.
//!
//! # Examples
//! ```
//! use sge_sim::session::{run_session, SessionSpec};
//! let spec = SessionSpec { seed: 7, minutes: 2.0, ..SessionSpec::default() };
//! let a = run_session(&spec, None, |_| {}).unwrap();
//! let b = run_session(&spec, None, |_| {}).unwrap();
//! assert_eq!(serde_json::to_string(&a.log).unwrap(), serde_json::to_string(&b.log).unwrap());
//! ```

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use sge_hal::puzzle_box::{ActionError, BoxSpec, BoxState, ObjectObservation, PuzzleBox};
use sge_hal::speech::grammar::{Grammar, GrammarBuildError};
use sge_learner::{Behavior, Decision, EventKind, Learner, LearnerConfig, LearnerEvent};

use sge_sim_teacher::{Seen, SessionTeacher};
use sge_step::glue;

/// What a session runs.
#[derive(Debug, Clone)]
pub struct SessionSpec {
    /// The learner's seed.
    pub seed: u64,
    /// Session length in minutes of simulated time (R10.5 decision: 25).
    pub minutes: f64,
    /// The learner's configuration.
    pub learner: LearnerConfig,
    /// The box.
    pub spec: BoxSpec,
    /// Labels of the goal states whose entries are logged (R10.4, R10.6).
    pub goals: Vec<String>,
    /// How often the box is sensed (s).
    pub sensor_period_s: f64,
    /// "self" or "guide" (for the log).
    pub condition: String,
    /// How the robot's actions push the box around on the table.
    pub nudge: Nudge,
    /// Where the box starts.
    pub initial: InitialState,
}

/// The box's state when a session starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum InitialState {
    /// The box file's initial state (R10.2: white, both right, closed, silent).
    BoxDefault,
    /// A state drawn with the session's seed among the states reachable from
    /// the box's initial state in which none of the logged goals holds and no
    /// pulse variable sounds: the paper's subjects played with the box before
    /// the robot was turned on, so sessions started wherever they left it.
    RandomNonGoal,
}

/// The robot's manipulation pushes the light box on the table now and then
/// (a simulated physical effect, not a box rule): after an action, with
/// `probability`, the box moves by a normal offset of `sigma_mm` per table
/// axis, kept within `limit_mm` of its home. The box's parts then show new
/// locations (R1.3), which is what task generalization over locations is for
/// (paper §3.5). Set `probability = 0` for a box that never moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Nudge {
    /// Chance per action that the box moves.
    pub probability: f64,
    /// Standard deviation of a move per table axis (mm).
    pub sigma_mm: f64,
    /// Largest distance from home per axis (mm).
    pub limit_mm: f64,
}

impl Default for Nudge {
    fn default() -> Self {
        Self {
            probability: 0.006,
            sigma_mm: 50.0,
            limit_mm: 100.0,
        }
    }
}

impl Nudge {
    /// The box's next placement after one action, drawing from `rng`.
    pub fn next(&self, at: [f64; 3], rng: &mut impl rand::Rng) -> [f64; 3] {
        if self.probability <= 0.0 || rng.gen::<f64>() >= self.probability {
            return at;
        }
        let mut out = at;
        for x in out.iter_mut().take(2) {
            // Box–Muller from two uniforms: no extra dependency, deterministic.
            let (u1, u2): (f64, f64) = (rng.gen::<f64>().max(1e-12), rng.gen());
            let n = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            *x = (*x + n * self.sigma_mm).clamp(-self.limit_mm, self.limit_mm);
        }
        out
    }
}

impl Default for SessionSpec {
    fn default() -> Self {
        Self {
            seed: 1,
            minutes: 25.0,
            learner: LearnerConfig::default(),
            spec: BoxSpec::paper(),
            goals: vec!["blue".into(), "open".into(), "song".into()],
            sensor_period_s: 0.1,
            condition: "self".into(),
            nudge: Nudge::default(),
            initial: InitialState::BoxDefault,
        }
    }
}

/// Why a session could not run.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The learner rejected its configuration or the box's actions.
    #[error("cannot build the learner: {0}")]
    Learner(#[from] sge_learner::learner::LearnerNewError),
    /// The box refused an action (a rule loop in the box file).
    #[error("the box failed: {0}")]
    Box(#[from] ActionError),
    /// The box's phrases do not make a grammar.
    #[error("cannot build the grammar of this box: {0}")]
    Grammar(#[from] GrammarBuildError),
}

/// One action of the session (R10.6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionRecord {
    /// Start time (s).
    pub at: f64,
    /// Action name.
    pub action: String,
    /// The behavior that chose it.
    pub behavior: Behavior,
    /// The task being executed, if any.
    pub task: Option<u32>,
    /// A human suggestion?
    pub suggested: bool,
    /// The box's variables that changed.
    pub changed: Vec<String>,
}

/// One utterance (R10.6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UtteranceRecord {
    /// Time (s).
    pub at: f64,
    /// The text spoken.
    pub text: String,
    /// The act it parsed to.
    pub act: String,
}

/// The box entered a goal state (R10.6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalEntry {
    /// Time (s).
    pub at: f64,
    /// The goal's label.
    pub goal: String,
    /// Actions performed so far, this one included.
    pub actions: usize,
}

/// A task creation or generalization (R10.6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskRecord {
    /// Time (s).
    pub at: f64,
    /// "created" or "generalized".
    pub kind: String,
    /// The new task.
    pub task: u32,
    /// For a generalization, the tasks it replaced.
    pub from: Vec<u32>,
    /// Its goal.
    pub goal: String,
}

/// A task of the final task set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskSummary {
    /// Id.
    pub id: u32,
    /// Goal, rendered.
    pub goal: String,
    /// Labels.
    pub labels: Vec<String>,
    /// Attempts (R3.4).
    pub attempts: u32,
    /// Successes.
    pub successes: u32,
    /// Initiation patterns.
    pub initiation: usize,
    /// The logged goals it is related to (R10.4).
    pub related: Vec<String>,
}

/// The session log (R10.6).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SessionLog {
    /// "self" or "guide".
    pub condition: String,
    /// The seed.
    pub seed: u64,
    /// The box's name.
    pub box_name: String,
    /// Simulated minutes.
    pub minutes: f64,
    /// Every action.
    pub actions: Vec<ActionRecord>,
    /// Every utterance.
    pub utterances: Vec<UtteranceRecord>,
    /// Every goal-state entry.
    pub goal_entries: Vec<GoalEntry>,
    /// Every task creation and generalization.
    pub tasks: Vec<TaskRecord>,
    /// Behavior selections, per behavior (novelty, mastery, explore).
    pub behavior_counts: [u32; 3],
    /// Cue counts by name.
    pub cue_counts: std::collections::BTreeMap<String, u32>,
    /// Attempts and successes over the session.
    pub attempts: (u32, u32),
    /// The final task set.
    pub final_tasks: Vec<TaskSummary>,
    /// Where the box stood on the table at the end (mm).
    pub final_placement_mm: [f64; 3],
    /// Times the robot's actions pushed the box on the table ([`Nudge`]).
    #[serde(default)]
    pub nudges: u32,
}

impl SessionLog {
    /// Actions performed until the first entry into any logged goal state.
    pub fn actions_to_first_goal(&self) -> Option<usize> {
        self.goal_entries.iter().map(|g| g.actions).min()
    }
}

/// What a session shows as it runs (for traces and progress).
#[derive(Debug, Clone, Copy)]
pub enum TraceItem<'a> {
    /// A learner event.
    Learner(&'a LearnerEvent),
    /// The box after an action: `variable: before → after` for each change.
    Box {
        /// Time (s).
        at: f64,
        /// The action.
        action: &'a str,
        /// The box before.
        before: &'a BoxState,
        /// The box after.
        after: &'a BoxState,
    },
    /// The teacher spoke.
    Said(&'a UtteranceRecord),
    /// The box entered a goal state.
    Goal(&'a GoalEntry),
}

/// A finished session.
pub struct SessionOutcome {
    /// The log.
    pub log: SessionLog,
    /// The learner at the end (its task set, for post-evaluation).
    pub learner: Learner,
}

/// Runs one session; `observer` sees every learner event as it happens.
pub fn run_session(
    spec: &SessionSpec,
    teacher: Option<&mut dyn SessionTeacher>,
    observer: impl FnMut(TraceItem<'_>),
) -> Result<SessionOutcome, SessionError> {
    let mut run = Running::start(spec, teacher, observer)?;
    let dt = run.cfg.tick_s;
    let steps = (spec.minutes * 60.0 / dt).round() as u64;
    let sense_every = ((spec.sensor_period_s / dt).round() as u64).max(1);
    for i in 0..=steps {
        let now = i as f64 * dt;
        // Finish the running action: the box changes, the robot senses, learns.
        if let Some((d, _)) = run.acting.take_if(|(_, end)| now >= *end) {
            run.finish_action(now, &d)?;
        }
        // What the completion showed (eye contact, expressions) is seen before the next decision.
        run.pass_events();
        if i % sense_every == 0 {
            run.world.observe_into(&mut run.obs);
            run.leo.perceive(now, &glue::readings(&run.obs));
        }
        run.hear_teacher(now);
        run.decide(now);
        run.pass_events();
    }
    Ok(run.finish())
}

/// A session as it runs: the learner, the box, the log so far, and who
/// watches (the teacher, the observer).
struct Running<'a, 't, O> {
    spec: &'a SessionSpec,
    teacher: Option<&'t mut dyn SessionTeacher>,
    observer: O,
    /// The learner's configuration.
    cfg: LearnerConfig,
    leo: Learner,
    grammar: Grammar,
    world: PuzzleBox,
    /// Draws where the box starts and how the robot nudges it.
    table_rng: ChaCha8Rng,
    log: SessionLog,
    /// The box's observations, reused.
    obs: Vec<ObjectObservation>,
    /// The action being performed, and when it ends (s).
    acting: Option<(Decision, f64)>,
    /// The teacher's sentences of one step, reused.
    said: Vec<String>,
    /// The learner's events of one step, reused.
    events: Vec<LearnerEvent>,
}

impl<'a, 't, O: FnMut(TraceItem<'_>)> Running<'a, 't, O> {
    /// The session before its first step: the learner, the grammar, the box
    /// where it starts ([`InitialState`]), an empty log.
    fn start(
        spec: &'a SessionSpec,
        teacher: Option<&'t mut dyn SessionTeacher>,
        observer: O,
    ) -> Result<Self, SessionError> {
        let cfg = spec.learner.clone();
        let leo = Learner::new(cfg.clone(), glue::actions(&spec.spec), spec.seed)?;
        let grammar = Grammar::from_box(&spec.spec, "Leo")?;
        let mut world = PuzzleBox::new(spec.spec.clone());
        let mut table_rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(spec.seed ^ 0x7AB1E);
        if spec.initial == InitialState::RandomNonGoal {
            place_at_random_non_goal(spec, &mut world, &mut table_rng)?;
        }
        let log = SessionLog {
            condition: spec.condition.clone(),
            seed: spec.seed,
            box_name: spec.spec.name().to_owned(),
            minutes: spec.minutes,
            ..SessionLog::default()
        };
        Ok(Self {
            spec,
            teacher,
            observer,
            cfg,
            leo,
            grammar,
            world,
            table_rng,
            log,
            obs: Vec::new(),
            acting: None,
            said: Vec::new(),
            events: Vec::new(),
        })
    }

    /// Ends the action `d`: the box changes (and may be nudged), the robot
    /// senses and learns, the log, the observer and the teacher see it.
    fn finish_action(&mut self, now: f64, d: &Decision) -> Result<(), SessionError> {
        let spec = self.spec;
        let before = self.world.state();
        let out = self.world.apply_index(d.action)?;
        let placement = spec
            .nudge
            .next(self.world.placement_mm(), &mut self.table_rng);
        self.log.nudges += u32::from(placement != self.world.placement_mm());
        self.world.set_placement_mm(placement);
        self.world.observe_into(&mut self.obs);
        self.leo.perceive(now, &glue::readings(&self.obs));
        self.leo.action_completed(now);
        self.log.actions.push(ActionRecord {
            at: d.started_at,
            action: spec.spec.actions()[d.action].name.clone(),
            behavior: d.behavior,
            task: d.task.map(|t| t.0),
            suggested: d.suggested,
            changed: spec
                .spec
                .changed_names(out.changed)
                .into_iter()
                .map(str::to_owned)
                .collect(),
        });
        let after = self.world.state();
        let name = &spec.spec.actions()[d.action].name;
        (self.observer)(TraceItem::Box {
            at: now,
            action: name,
            before: &before,
            after: &after,
        });
        self.log_goal_entries(now, &before, &after);
        if let Some(t) = self.teacher.as_deref_mut() {
            t.see(
                now,
                &spec.spec,
                Seen::ActionEnded {
                    action: d.action,
                    before,
                    after,
                },
            );
        }
        Ok(())
    }

    /// Logs (and shows) each logged goal the box entered from `before` to
    /// `after`.
    fn log_goal_entries(&mut self, now: f64, before: &BoxState, after: &BoxState) {
        let spec = self.spec;
        for g in &spec.goals {
            let holds = |s: &BoxState| spec.spec.label_holds(g, s).unwrap_or(false);
            if holds(after) && !holds(before) {
                self.log.goal_entries.push(GoalEntry {
                    at: now,
                    goal: g.clone(),
                    actions: self.log.actions.len(),
                });
                if let Some(e) = self.log.goal_entries.last() {
                    (self.observer)(TraceItem::Goal(e));
                }
            }
        }
    }

    /// Takes the learner's new events: each is logged, a cue is shown to
    /// the teacher, and the observer sees them all.
    fn pass_events(&mut self) {
        let spec = self.spec;
        self.events.clear();
        self.events.extend(self.leo.drain_events());
        for e in &self.events {
            record(&mut self.log, e);
            if let (Some(t), EventKind::Cue(c)) = (self.teacher.as_deref_mut(), &e.kind) {
                t.see(e.at, &spec.spec, Seen::Cue(c));
            }
            (self.observer)(TraceItem::Learner(e));
        }
    }

    /// What the teacher says now: each sentence parsed, logged, shown and
    /// heard by the learner.
    fn hear_teacher(&mut self, now: f64) {
        let spec = self.spec;
        if let Some(t) = self.teacher.as_deref_mut() {
            self.said.clear();
            t.speak(now, &spec.spec, &self.world.state(), &mut self.said);
            for text in &self.said {
                let act = glue::scaffold(self.grammar.parse(text), text);
                self.log.utterances.push(UtteranceRecord {
                    at: now,
                    text: text.clone(),
                    act: act.kind_name().to_owned(),
                });
                if let Some(u) = self.log.utterances.last() {
                    (self.observer)(TraceItem::Said(u));
                }
                self.leo.hear(now, act);
            }
        }
    }

    /// Advances the learner; when idle, the action it decides on starts
    /// (the teacher sees it) and runs for `action_seconds`.
    fn decide(&mut self, now: f64) {
        if self.acting.is_none() {
            if let Some(d) = self.leo.advance(now) {
                if let Some(t) = self.teacher.as_deref_mut() {
                    t.see(
                        now,
                        &self.spec.spec,
                        Seen::ActionStarted { action: d.action },
                    );
                }
                self.acting = Some((d, now + self.cfg.action_seconds));
            }
        } else {
            self.leo.advance(now);
        }
    }

    /// The finished session: its log with the final task set and the box's
    /// placement, and the learner.
    fn finish(self) -> SessionOutcome {
        let mut log = self.log;
        log.final_tasks = final_tasks(&self.spec.spec, &self.spec.goals, &self.leo);
        log.final_placement_mm = self.world.placement_mm();
        SessionOutcome {
            log,
            learner: self.leo,
        }
    }
}

/// [`InitialState::RandomNonGoal`]: puts the box in a state drawn with
/// `table_rng` among the reachable ones where no logged goal holds and no
/// pulse variable sounds (left as it is when there is none).
fn place_at_random_non_goal(
    spec: &SessionSpec,
    world: &mut PuzzleBox,
    table_rng: &mut ChaCha8Rng,
) -> Result<(), SessionError> {
    let pulses: Vec<usize> = (0..spec.spec.variables().len())
        .filter(|&i| spec.spec.variables()[i].pulse)
        .collect();
    let candidates: Vec<BoxState> = spec
        .spec
        .reachable(&spec.spec.initial_state(), 32)?
        .into_iter()
        .map(|(s, _)| s)
        .filter(|s| {
            pulses
                .iter()
                .all(|&i| s.get(i) == Some(spec.spec.variables()[i].initial))
        })
        .filter(|s| {
            spec.goals
                .iter()
                .all(|g| spec.spec.label_holds(g, s) != Some(true))
        })
        .collect();
    if !candidates.is_empty() {
        let i = rand::Rng::gen_range(table_rng, 0..candidates.len());
        world
            .set_state(&candidates[i])
            .map_err(|e| SessionError::Box(ActionError::InvalidState(e)))?;
    }
    Ok(())
}

/// The session log's final task set (R10.6): every task of `leo` with the
/// `goals` it is related to (R10.4). `sge study` calls it on the learner it
/// rebuilds from the core's checkpoint.
pub fn final_tasks(spec: &BoxSpec, goals: &[String], leo: &Learner) -> Vec<TaskSummary> {
    leo.tasks()
        .iter()
        .map(|t| TaskSummary {
            id: t.id.0,
            goal: leo.describe_goal(&t.goal),
            labels: t.labels.clone(),
            attempts: t.attempts,
            successes: t.successes,
            initiation: t.initiation.len(),
            related: goals
                .iter()
                .filter(|g| glue::related(spec, leo, t, g))
                .cloned()
                .collect(),
        })
        .collect()
}

fn record(log: &mut SessionLog, e: &LearnerEvent) {
    match &e.kind {
        EventKind::BehaviorSelected { behavior, .. } => {
            let i = Behavior::ALL
                .iter()
                .position(|b| b == behavior)
                .unwrap_or(2);
            log.behavior_counts[i] += 1;
        }
        EventKind::TaskCreated { task, goal, .. } => log.tasks.push(TaskRecord {
            at: e.at,
            kind: "created".into(),
            task: task.0,
            from: Vec::new(),
            goal: goal.clone(),
        }),
        EventKind::TaskGeneralized {
            from, into, goal, ..
        } => log.tasks.push(TaskRecord {
            at: e.at,
            kind: "generalized".into(),
            task: into.0,
            from: from.iter().map(|t| t.0).collect(),
            goal: goal.clone(),
        }),
        EventKind::AttemptResult { success, .. } => {
            log.attempts.0 += 1;
            log.attempts.1 += u32::from(*success);
        }
        EventKind::Cue(c) => *log.cue_counts.entry(c.kind.name().to_owned()).or_insert(0) += 1,
        _ => {}
    }
}
