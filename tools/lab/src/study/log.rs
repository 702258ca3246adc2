//! The session log of a study session, built from what the graph publishes.
//!
//! [`SessionRecorder`] takes the samples of `sge/learner/event`,
//! `sge/speech/utterance`, `sge/belief/state`, `sge/motor/status` and
//! `sge/face/cue` (pure bookkeeping, no iceoryx2) and keeps the simulated
//! experiment's session log, [`SessionLog`] (SGE-SPEC R10.6), so that the
//! measures of a human session come out of the same code as the simulated
//! ones ([`sge_sim::experiment::evaluate_session`]):
//!
//! - an **action** per `ActionCompleted` learner event: its name, the
//!   behavior of the last `BehaviorSelected`, the task being executed, and
//!   the box variables that changed between the action's start (its first
//!   `sge/motor/status` sample) and its completion, as the belief snapshots
//!   show them ([`sge_step::glue::state_from_beliefs`]). Whether an action was
//!   a suggestion is not on the wire: `suggested` is always false;
//! - an **utterance** per `sge/speech/utterance` sample, its act named as the
//!   learner names it (`suggestion`, `label`, `feedback+`, `did-not-parse`…);
//! - a **goal entry** whenever the box state rebuilt from the beliefs enters
//!   a goal state, with the actions started so far (the action under way
//!   included), as the simulated session counts them;
//! - task creations and generalizations (their goal: the task's label, the
//!   only name on the wire), attempts, behavior and cue counts.
//!
//! Times are seconds since the session started. A sample with an invalid
//! field is counted in [`SessionRecorder::invalid_samples`] and otherwise
//! ignored.
//!
//! # Examples
//! ```
//! use sge_hal::puzzle_box::BoxSpec;
//! use sge_lab::study::log::SessionRecorder;
//! use sge_types::{FixedStr, LearnerEvent, LearnerEventKind};
//!
//! let mut rec = SessionRecorder::new(BoxSpec::paper(), vec!["blue".into(), "open".into()], 0);
//! rec.learner_event(&LearnerEvent {
//!     at_ns: 2_000_000_000,
//!     kind: LearnerEventKind::ActionCompleted.into(),
//!     action: FixedStr::new("Button-Press").unwrap(),
//!     ..LearnerEvent::EMPTY
//! });
//! let log = rec.log("guide", 1, 0.5);
//! assert_eq!(log.actions.len(), 1);
//! assert_eq!(log.actions[0].at, 2.0);
//! ```

use sge_hal::puzzle_box::{BoxSpec, BoxState};
use sge_learner::transparency::CueKind;
use sge_learner::Behavior;
use sge_sim::session::{ActionRecord, GoalEntry, SessionLog, TaskRecord, UtteranceRecord};
use sge_types::learner::NO_TASK;
use sge_types::{
    BeliefState, FaceCue, LearnerBehavior, LearnerEvent, LearnerEventKind, MotorState, MotorStatus,
    TransparencyCue, Utterance,
};

/// Builds a [`SessionLog`] from the graph's samples; see the module docs.
#[derive(Debug, Clone)]
pub struct SessionRecorder {
    spec: BoxSpec,
    goals: Vec<String>,
    t0_ns: u64,
    log: SessionLog,
    state: BoxState,
    /// The box state when the running action started.
    action_start: Option<BoxState>,
    behavior: Option<Behavior>,
    /// Motor command sequence numbers seen, in order (actions started).
    commands: Vec<u64>,
    /// Samples with an invalid field (counted, otherwise ignored).
    pub invalid_samples: u64,
    /// Belief snapshots taken.
    pub belief_samples: u64,
}

impl SessionRecorder {
    /// A recorder for a session on `spec` logging the entries into `goals`,
    /// whose time 0 is `t0_ns` on `CLOCK_MONOTONIC` (the wire's clock).
    pub fn new(spec: BoxSpec, goals: Vec<String>, t0_ns: u64) -> Self {
        let state = spec.initial_state();
        Self {
            spec,
            goals,
            t0_ns,
            log: SessionLog::default(),
            state,
            action_start: None,
            behavior: None,
            commands: Vec::new(),
            invalid_samples: 0,
            belief_samples: 0,
        }
    }

    fn secs(&self, ns: u64) -> f64 {
        ns.saturating_sub(self.t0_ns) as f64 / 1e9
    }

    /// The box state the beliefs show now.
    pub fn box_state(&self) -> BoxState {
        self.state
    }

    /// Robot actions started so far (distinct motor commands).
    pub fn actions_started(&self) -> usize {
        self.commands.len()
    }

    /// Takes one `sge/learner/event` sample.
    pub fn learner_event(&mut self, e: &LearnerEvent) {
        let Ok(kind) = e.kind() else {
            self.invalid_samples += 1;
            return;
        };
        let at = self.secs(e.at_ns);
        let task = (e.task_id != NO_TASK).then_some(e.task_id);
        match kind {
            LearnerEventKind::BehaviorSelected => {
                let Ok(b) = e.behavior() else {
                    self.invalid_samples += 1;
                    return;
                };
                let b = match b {
                    LearnerBehavior::Novelty => Behavior::Novelty,
                    LearnerBehavior::Mastery => Behavior::Mastery,
                    LearnerBehavior::Explore => Behavior::Explore,
                    LearnerBehavior::None => return,
                };
                if let Some(i) = Behavior::ALL.iter().position(|x| *x == b) {
                    self.log.behavior_counts[i] += 1;
                }
                self.behavior = Some(b);
            }
            LearnerEventKind::ActionCompleted => {
                let before = self.action_start.take().unwrap_or(self.state);
                let changed = self
                    .spec
                    .changed_names(before.diff(&self.state))
                    .into_iter()
                    .map(str::to_owned)
                    .collect();
                self.log.actions.push(ActionRecord {
                    at,
                    action: e.action.as_str().to_owned(),
                    behavior: self.behavior.unwrap_or(Behavior::Explore),
                    task,
                    suggested: false,
                    changed,
                });
            }
            LearnerEventKind::TaskCreated => self.log.tasks.push(TaskRecord {
                at,
                kind: "created".into(),
                task: e.task_id,
                from: Vec::new(),
                goal: e.label.as_str().to_owned(),
            }),
            LearnerEventKind::TaskGeneralized => self.log.tasks.push(TaskRecord {
                at,
                kind: "generalized".into(),
                task: e.task_id,
                from: e.merged_from.to_vec(),
                goal: e.label.as_str().to_owned(),
            }),
            LearnerEventKind::AttemptResult => {
                self.log.attempts.0 += 1;
                self.log.attempts.1 += u32::from(e.success == 1);
            }
            LearnerEventKind::DriveValues | LearnerEventKind::TaskLabelled => {}
        }
    }

    /// Takes one `sge/speech/utterance` sample, received at `at_ns`.
    pub fn utterance(&mut self, u: &Utterance, at_ns: u64) {
        let act = match sge_step::wire::scaffold_of(u) {
            Ok((_, s)) => s.kind_name().to_owned(),
            Err(_) => {
                self.invalid_samples += 1;
                return;
            }
        };
        self.log.utterances.push(UtteranceRecord {
            at: self.secs(at_ns),
            text: u.text.as_str().to_owned(),
            act,
        });
    }

    /// Takes one `sge/motor/status` sample: a new command is an action
    /// started (the box state then is its "before").
    pub fn motor_status(&mut self, s: &MotorStatus) {
        let Ok(state) = s.state() else {
            self.invalid_samples += 1;
            return;
        };
        let live = matches!(
            state,
            MotorState::Accepted | MotorState::Executing | MotorState::Completed
        );
        if live && !self.commands.contains(&s.command_seq) {
            self.commands.push(s.command_seq);
            self.action_start = Some(self.state);
        }
    }

    /// Takes one `sge/belief/state` sample received at `at_ns`: the box
    /// state it shows, and the goal states entered.
    pub fn beliefs(&mut self, b: &BeliefState, at_ns: u64) {
        self.belief_samples += 1;
        let before = self.state;
        self.state = sge_step::glue::state_from_beliefs(&self.spec, b, &before);
        for g in &self.goals {
            let holds = |s: &BoxState| self.spec.label_holds(g, s).unwrap_or(false);
            if holds(&self.state) && !holds(&before) {
                self.log.goal_entries.push(GoalEntry {
                    at: self.secs(at_ns),
                    goal: g.clone(),
                    actions: self.commands.len(),
                });
            }
        }
    }

    /// Takes one `sge/face/cue` sample.
    pub fn face_cue(&mut self, c: &FaceCue) {
        match TransparencyCue::try_from(c.cue) {
            Ok(cue) => {
                let name = cue_name(cue);
                *self.log.cue_counts.entry(name.to_owned()).or_insert(0) += 1;
            }
            Err(_) => self.invalid_samples += 1,
        }
    }

    /// The log so far, for `condition`, `seed` and `minutes` (the final
    /// task set is filled in from the checkpoint afterwards).
    pub fn log(&self, condition: &str, seed: u64, minutes: f64) -> SessionLog {
        SessionLog {
            condition: condition.to_owned(),
            seed,
            box_name: self.spec.name().to_owned(),
            minutes,
            ..self.log.clone()
        }
    }
}

/// The learner's name of a wire cue, as the simulated session's cue counts
/// name them (the inverse of [`sge_step::wire::cue`]).
fn cue_name(cue: TransparencyCue) -> &'static str {
    CueKind::ALL
        .into_iter()
        .find(|k| sge_step::wire::cue(*k) == cue)
        .map_or(cue.name(), CueKind::name)
}

#[cfg(test)]
mod tests;
