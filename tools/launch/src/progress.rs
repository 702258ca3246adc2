//! What `sge run` shows and sums up: counts and the task set, built from the
//! samples the supervisor's own subscribers receive.
//!
//! Pure bookkeeping (no iceoryx2): [`Progress`] takes each sample of
//! `sge/learner/event`, `sge/motor/status`, `sge/speech/utterance` and
//! `sge/face/cue` and keeps what the progress line and the summary need.
//! Counts are what *these* subscribers saw: a sample sent while the
//! supervisor's subscriber was not yet connected, or dropped from its buffer,
//! is not counted.
//!
//! # Examples
//!
//! ```
//! use sge_launch::progress::Progress;
//! use sge_types::{FixedStr, LearnerEvent, LearnerEventKind, MotorState, MotorStatus};
//!
//! let mut p = Progress::default();
//! p.motor_status(&MotorStatus { state: MotorState::Completed.into(), ..MotorStatus::EMPTY });
//! p.learner_event(&LearnerEvent {
//!     kind: LearnerEventKind::TaskCreated.into(),
//!     task_id: 1,
//!     task_count: 1,
//!     label: FixedStr::new("blue").unwrap(),
//!     ..LearnerEvent::EMPTY
//! });
//! assert_eq!(p.actions_executed, 1);
//! assert_eq!(p.tasks[&1].labels, ["blue"]);
//! assert!(p.line(3.0).contains("actions 1"));
//! ```

use std::collections::BTreeMap;

use serde::Serialize;
use sge_types::learner::NO_TASK;
use sge_types::{
    FaceCue, LearnerEvent, LearnerEventKind, MotorState, MotorStatus, SampleHeader, ScaffoldKind,
    Utterance,
};

/// A task as the learner events described it.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TaskSeen {
    /// The task's id.
    pub id: u32,
    /// Labels attached to it (creation by label, `TaskLabelled`), no
    /// duplicates.
    pub labels: Vec<String>,
    /// For a generalization: the two tasks it replaced.
    pub generalized_from: Option<[u32; 2]>,
    /// Attempts (`AttemptResult` events) and successes.
    pub attempts: u32,
    /// Successful attempts.
    pub successes: u32,
    /// Confidence after the last attempt.
    pub confidence: f32,
}

/// Counts and state for the progress line and the summary.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Progress {
    /// `sge/motor/status` samples with state `Completed`: actions the robot
    /// executed.
    pub actions_executed: u64,
    /// `sge/motor/status` samples with state `Rejected` or `Stopped`.
    pub actions_refused: u64,
    /// `ActionCompleted` learner events (the learner's count of experiences).
    pub learner_actions: u64,
    /// `sge/speech/utterance` samples.
    pub utterances: u64,
    /// Of these, the ones that did not parse.
    pub utterances_not_parsed: u64,
    /// The current task set (created, minus the ones replaced by a
    /// generalization), by id.
    pub tasks: BTreeMap<u32, TaskSeen>,
    /// Task creations seen (`TaskCreated`).
    pub tasks_created: u64,
    /// Generalizations seen (`TaskGeneralized`).
    pub generalizations: u64,
    /// `task_count` of the last learner event.
    pub learner_task_count: u32,
    /// Novelty and Mastery of the last learner event.
    pub drives: Option<(f32, f32)>,
    /// The last transparency cue's name.
    pub last_cue: Option<String>,
    /// Cues by name.
    pub cues: BTreeMap<String, u64>,
    /// Samples with an invalid enum byte (counted, otherwise ignored).
    pub invalid_samples: u64,
    /// `sge/motor/status` samples that are not this run's answers to this
    /// run's commands (another graph's motor, a mock, a foreign client):
    /// counted here, never as actions.
    pub foreign_statuses: u64,
    /// `sge/learner/event` samples of another run (or of none): never part
    /// of the task set or the counts.
    pub foreign_learner_events: u64,
    /// Commands the motor refused over its rate ceiling
    /// (`RejectReason::RateLimited`).
    pub rate_limited: u64,
    /// Failed actions (refused or stopped) since the last completed one.
    pub failure_streak: u64,
    /// The longest such run.
    pub longest_failure_streak: u64,
}

impl Progress {
    /// Takes one `sge/learner/event` sample.
    pub fn learner_event(&mut self, e: &LearnerEvent) {
        let Ok(kind) = e.kind() else {
            self.invalid_samples += 1;
            return;
        };
        self.drives = Some((e.novelty, e.mastery));
        self.learner_task_count = e.task_count;
        let label = e.label.as_str().to_string();
        match kind {
            LearnerEventKind::TaskCreated => {
                self.tasks_created += 1;
                let t = self.task(e.task_id);
                if !label.is_empty() && !t.labels.contains(&label) {
                    t.labels.push(label);
                }
            }
            LearnerEventKind::TaskGeneralized => {
                self.generalizations += 1;
                let mut labels = Vec::new();
                for id in e.merged_from {
                    if let Some(old) = self.tasks.remove(&id) {
                        labels.extend(old.labels);
                    }
                }
                let t = self.task(e.task_id);
                t.generalized_from = Some(e.merged_from);
                for l in labels {
                    if !t.labels.contains(&l) {
                        t.labels.push(l);
                    }
                }
            }
            LearnerEventKind::TaskLabelled => {
                let t = self.task(e.task_id);
                if !label.is_empty() && !t.labels.contains(&label) {
                    t.labels.push(label);
                }
            }
            LearnerEventKind::AttemptResult => {
                let t = self.task(e.task_id);
                t.attempts += 1;
                t.successes += u32::from(e.success == 1);
                t.confidence = e.confidence;
            }
            LearnerEventKind::ActionCompleted => self.learner_actions += 1,
            LearnerEventKind::DriveValues | LearnerEventKind::BehaviorSelected => {}
        }
    }

    fn task(&mut self, id: u32) -> &mut TaskSeen {
        // NO_TASK never names a task; keep it out of the set.
        let id = if id == NO_TASK { u32::MAX - 1 } else { id };
        self.tasks.entry(id).or_insert_with(|| TaskSeen {
            id,
            ..TaskSeen::default()
        })
    }

    /// Takes one `sge/motor/status` sample of this run (see
    /// [`Progress::motor_status_of`]).
    pub fn motor_status(&mut self, s: &MotorStatus) {
        match s.state() {
            Ok(MotorState::Completed) => {
                self.actions_executed += 1;
                self.failure_streak = 0;
            }
            Ok(MotorState::Rejected | MotorState::Stopped) => {
                self.actions_refused += 1;
                if s.reject_reason() == Ok(sge_types::RejectReason::RateLimited) {
                    self.rate_limited += 1;
                }
                self.failure_streak += 1;
                self.longest_failure_streak = self.longest_failure_streak.max(self.failure_streak);
            }
            Ok(_) => {}
            Err(_) => self.invalid_samples += 1,
        }
    }

    /// Takes one `sge/motor/status` sample with its header: counted as an
    /// action only when the motor of run `run_id` answered a command of run
    /// `run_id`; else it is foreign.
    pub fn motor_status_of(&mut self, run_id: u32, h: &SampleHeader, s: &MotorStatus) {
        if h.run_id == run_id && s.command_run_id == run_id {
            self.motor_status(s);
        } else {
            self.foreign_statuses += 1;
        }
    }

    /// Takes one `sge/learner/event` sample with its header: only run
    /// `run_id`'s core's events count.
    pub fn learner_event_of(&mut self, run_id: u32, h: &SampleHeader, e: &LearnerEvent) {
        if h.run_id == run_id {
            self.learner_event(e);
        } else {
            self.foreign_learner_events += 1;
        }
    }

    /// Takes one `sge/speech/utterance` sample.
    pub fn utterance(&mut self, u: &Utterance) {
        self.utterances += 1;
        match ScaffoldKind::try_from(u.act.kind) {
            Ok(ScaffoldKind::DidNotParse) => self.utterances_not_parsed += 1,
            Ok(_) => {}
            Err(_) => self.invalid_samples += 1,
        }
    }

    /// Takes one `sge/face/cue` sample.
    pub fn face_cue(&mut self, c: &FaceCue) {
        match c.cue() {
            Ok(cue) => {
                let name = cue.name().to_string();
                *self.cues.entry(name.clone()).or_insert(0) += 1;
                self.last_cue = Some(name);
            }
            Err(_) => self.invalid_samples += 1,
        }
    }

    /// The one-line progress display at `elapsed_s` seconds into the run.
    pub fn line(&self, elapsed_s: f64) -> String {
        let drives = match self.drives {
            Some((n, m)) => format!("novelty {n:.2} mastery {m:.2}"),
            None => "drives -".into(),
        };
        format!(
            "[{elapsed_s:>6.0}s] actions {}  utterances {}  tasks {}  {drives}  cue {}",
            self.actions_executed,
            self.utterances,
            self.tasks.len(),
            self.last_cue.as_deref().unwrap_or("-"),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sge_types::{FixedStr, ScaffoldAct, TransparencyCue};

    fn ev(kind: LearnerEventKind, task: u32) -> LearnerEvent {
        LearnerEvent {
            kind: kind.into(),
            task_id: task,
            ..LearnerEvent::EMPTY
        }
    }

    #[test]
    fn task_set_follows_creation_generalization_and_labels() {
        let mut p = Progress::default();
        p.learner_event(&ev(LearnerEventKind::TaskCreated, 1));
        p.learner_event(&LearnerEvent {
            label: FixedStr::new("blue").unwrap(),
            ..ev(LearnerEventKind::TaskCreated, 2)
        });
        p.learner_event(&LearnerEvent {
            label: FixedStr::new("open").unwrap(),
            ..ev(LearnerEventKind::TaskLabelled, 1)
        });
        // R6.4: 1 and 2 are replaced by 3, which keeps both labels.
        p.learner_event(&LearnerEvent {
            merged_from: [1, 2],
            task_count: 1,
            novelty: 0.5,
            mastery: 0.25,
            ..ev(LearnerEventKind::TaskGeneralized, 3)
        });
        p.learner_event(&LearnerEvent {
            success: 1,
            confidence: 1.0,
            ..ev(LearnerEventKind::AttemptResult, 3)
        });
        assert_eq!(p.tasks.keys().copied().collect::<Vec<_>>(), [3]);
        let t = &p.tasks[&3];
        assert_eq!(t.labels, ["open", "blue"]);
        assert_eq!(t.generalized_from, Some([1, 2]));
        assert_eq!((t.attempts, t.successes), (1, 1));
        assert_eq!(p.tasks_created, 2);
        assert_eq!(p.generalizations, 1);
        assert_eq!(p.drives, Some((0.0, 0.0))); // the last event's values
                                                // Duplicated labels are kept once.
        p.learner_event(&LearnerEvent {
            label: FixedStr::new("blue").unwrap(),
            ..ev(LearnerEventKind::TaskLabelled, 3)
        });
        assert_eq!(p.tasks[&3].labels.len(), 2);
    }

    #[test]
    fn counts_and_invalid_bytes() {
        let mut p = Progress::default();
        for state in [
            MotorState::Accepted,
            MotorState::Executing,
            MotorState::Completed,
            MotorState::Rejected,
        ] {
            p.motor_status(&MotorStatus {
                state: state.into(),
                ..MotorStatus::EMPTY
            });
        }
        p.motor_status(&MotorStatus {
            state: 99,
            ..MotorStatus::EMPTY
        });
        p.utterance(&Utterance {
            act: ScaffoldAct::new(ScaffoldKind::PositiveFeedback),
            ..Utterance::EMPTY
        });
        p.utterance(&Utterance::EMPTY); // DidNotParse
        p.face_cue(&FaceCue::new(
            TransparencyCue::Surprise,
            FixedStr::EMPTY,
            0,
            0,
        ));
        p.face_cue(&FaceCue {
            cue: 200,
            ..FaceCue::EMPTY
        });
        p.learner_event(&LearnerEvent {
            kind: 42,
            ..LearnerEvent::EMPTY
        });
        p.learner_event(&ev(LearnerEventKind::ActionCompleted, NO_TASK));
        assert_eq!(p.actions_executed, 1);
        assert_eq!(p.actions_refused, 1);
        assert_eq!(p.learner_actions, 1);
        assert_eq!((p.utterances, p.utterances_not_parsed), (2, 1));
        assert_eq!(p.last_cue.as_deref(), Some("Surprise"));
        assert_eq!(p.invalid_samples, 3);
        assert!(p.tasks.is_empty());
        let line = p.line(12.0);
        assert!(
            line.contains("actions 1") && line.contains("cue Surprise"),
            "{line}"
        );
    }

    /// Only this run's motor answering this run's commands counts; a
    /// flood of statuses or events from elsewhere is counted apart.
    #[test]
    fn foreign_statuses_and_events_are_counted_apart() {
        let mut p = Progress::default();
        let ours = SampleHeader {
            run_id: 7,
            ..SampleHeader::EMPTY
        };
        let theirs = SampleHeader::EMPTY; // run 0: a mock
        let done = |command_run_id| MotorStatus {
            state: MotorState::Completed.into(),
            command_run_id,
            ..MotorStatus::EMPTY
        };
        p.motor_status_of(7, &ours, &done(7));
        for _ in 0..1000 {
            p.motor_status_of(7, &theirs, &done(7));
            p.motor_status_of(7, &ours, &done(3)); // another run's command
        }
        p.learner_event_of(7, &theirs, &ev(LearnerEventKind::TaskCreated, 9));
        p.learner_event_of(7, &ours, &ev(LearnerEventKind::TaskCreated, 1));
        assert_eq!(p.actions_executed, 1);
        assert_eq!(p.foreign_statuses, 2000);
        assert_eq!(p.foreign_learner_events, 1);
        assert_eq!(p.tasks.keys().copied().collect::<Vec<_>>(), [1]);
    }

    #[test]
    fn refusals_in_a_row_and_rate_limits_are_counted() {
        let mut p = Progress::default();
        let refused = |reason: sge_types::RejectReason| MotorStatus {
            state: MotorState::Rejected.into(),
            reject_reason: reason.into(),
            ..MotorStatus::EMPTY
        };
        for _ in 0..3 {
            p.motor_status(&refused(sge_types::RejectReason::UnknownAction));
        }
        p.motor_status(&MotorStatus {
            state: MotorState::Completed.into(),
            ..MotorStatus::EMPTY
        });
        p.motor_status(&refused(sge_types::RejectReason::RateLimited));
        assert_eq!((p.longest_failure_streak, p.failure_streak), (3, 1));
        assert_eq!(p.rate_limited, 1);
    }
}
