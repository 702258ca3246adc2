//! Scaffolding (R9): what the human said that is still pending (a suggested
//! action, a task test, a label for a change, a pre-label), what feedback can
//! still refer to, and the label evidence table.

use super::label_evidence::LabelEvidence;
use super::transitions::Transition;
use super::Learner;
use crate::event::{EventKind, ScaffoldProblem};
use crate::scaffold::{Polarity, Scaffold};
use crate::state::StateId;
use crate::task::TaskId;
use crate::transparency::CueKind;

/// The scaffolding state: social triggers waiting for a behavior (R7), and
/// what the teacher's feedback may refer to (R9.2).
#[derive(Debug, Clone, Default)]
pub(super) struct Social {
    /// A suggested action and when it was heard: Explore is socially available (R7.3).
    pub(super) pending_suggestion: Option<(usize, f64)>,
    /// A task test and when it was heard: Mastery is socially available (R7.2).
    pub(super) pending_test: Option<(TaskId, f64)>,
    /// Labels bound to a change: Novelty is socially available (R7.1).
    pub(super) pending_label: Option<BoundLabel>,
    /// A pre-label, when it was heard, and the transition count then (R9.3).
    pub(super) pending_pre_label: Option<(String, f64, u64)>,
    /// The latest experience, for feedback after the action (R9.2).
    pub(super) last_experience: Option<LastExperience>,
    /// The latest task attempt, for the teacher's verdict (R9.2).
    pub(super) last_attempt: Option<LastAttempt>,
    /// Which goal features each label was heard with (R9.3).
    pub(super) label_evidence: LabelEvidence,
}

/// Labels bound to a change, waiting for the Novelty behavior.
#[derive(Debug, Clone)]
pub(super) struct BoundLabel {
    pub(super) labels: Vec<String>,
    pub(super) transition: Transition,
    pub(super) at: f64,
}

/// The latest experience `(s1, a)`, for feedback heard after it.
#[derive(Debug, Clone, Copy)]
pub(super) struct LastExperience {
    pub(super) s1: StateId,
    pub(super) action: usize,
    pub(super) task: Option<TaskId>,
    pub(super) at: f64,
    pub(super) shaped: bool,
}

/// The latest task attempt, for the teacher's verdict.
#[derive(Debug, Clone, Copy)]
pub(super) struct LastAttempt {
    pub(super) task: TaskId,
    pub(super) at: f64,
    pub(super) success: bool,
    pub(super) judged: bool,
}

impl Learner {
    pub(super) fn expire_pending(&mut self) {
        let limit = self.cfg.social_trigger_timeout_s;
        let now = self.now;
        if let Some((a, at)) = self.social.pending_suggestion {
            if now - at > limit {
                self.social.pending_suggestion = None;
                let act = Scaffold::SuggestAction {
                    action: self.doing.actions[a].name.clone(),
                };
                self.emit(EventKind::ScaffoldRejected {
                    act,
                    problem: ScaffoldProblem::Expired,
                });
            }
        }
        if let Some((t, at)) = self.social.pending_test {
            if now - at > limit {
                self.social.pending_test = None;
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
        if let Some(l) = &self.social.pending_label {
            if now - l.at > limit {
                let act = Scaffold::Label {
                    labels: l.labels.clone(),
                };
                self.social.pending_label = None;
                self.emit(EventKind::ScaffoldRejected {
                    act,
                    problem: ScaffoldProblem::Expired,
                });
            }
        }
        if let Some((label, at, _)) = &self.social.pending_pre_label {
            if now - at > self.cfg.pre_label_timeout_s {
                let act = Scaffold::PreLabel {
                    label: label.clone(),
                };
                self.social.pending_pre_label = None;
                self.emit(EventKind::ScaffoldRejected {
                    act,
                    problem: ScaffoldProblem::Expired,
                });
            }
        }
    }

    /// Binds labels to the latest completed change (R7.1), making the Novelty
    /// behavior socially available; confusion when there is nothing to label.
    pub(super) fn bind_label(&mut self, labels: Vec<String>) {
        match self.transitions.last {
            Some(t) => {
                match self.social.pending_label.as_mut() {
                    // More labels for the same change: several labels of one state (R9.3).
                    Some(p) if p.transition.seq == t.seq => {
                        for l in labels {
                            if !p.labels.contains(&l) {
                                p.labels.push(l);
                            }
                        }
                    }
                    _ => {
                        if let Some(old) = self.social.pending_label.take() {
                            // A label for an older change, not taken yet: replaced, and said so.
                            let act = Scaffold::Label { labels: old.labels };
                            self.emit(EventKind::ScaffoldRejected {
                                act,
                                problem: ScaffoldProblem::Expired,
                            });
                        }
                        self.social.pending_label = Some(BoundLabel {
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
                match self.doing.actions.iter().position(|a| a.name == *action) {
                    Some(i) => self.social.pending_suggestion = Some((i, self.now)),
                    None => self.reject(act, ScaffoldProblem::UnknownAction),
                }
            }
            Scaffold::Label { ref labels } => {
                if labels.is_empty() {
                    self.reject(act, ScaffoldProblem::UnknownLabel);
                } else if let Some(acting) = self.doing.acting.as_mut() {
                    // Context 3: during the action it names the change the action completes.
                    acting.labels_heard.extend(labels.iter().cloned());
                } else {
                    self.bind_label(labels.clone());
                }
            }
            Scaffold::Test { ref label } => match self.labelled_tasks(label).first() {
                Some(&t) => self.social.pending_test = Some((t, self.now)),
                None => self.reject(act, ScaffoldProblem::UnknownLabel),
            },
            Scaffold::PreLabel { label } => {
                self.social.pending_pre_label = Some((label, self.now, self.transitions.seq));
                self.cue(CueKind::NodHappy, None);
            }
            Scaffold::Feedback(p) => self.feedback(p),
            Scaffold::Point { ref object } => {
                match self
                    .perception
                    .beliefs
                    .belief_of_source(&self.vocab, object)
                {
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
                            .is_some_and(|t| self.tasks.goal_true(t.id, self.perception.current))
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
        if let Some(acting) = self.doing.acting.as_mut() {
            if acting.task.is_some() {
                acting.shaping = term;
            }
        } else if let Some(le) = self.social.last_experience {
            if let (Some(task), false, true) = (le.task, le.shaped, self.now - le.at <= window) {
                let task = self.resolve(task);
                if term != 0.0 && self.tasks.shape(&self.cfg, task, le.s1, le.action, term) {
                    self.emit(EventKind::Shaped { task, term });
                }
                if let Some(le) = self.social.last_experience.as_mut() {
                    le.shaped = true;
                }
            }
        }
        let mut nod = false;
        if let Some(la) = self.social.last_attempt {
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
                if let Some(la) = self.social.last_attempt.as_mut() {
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
    pub(super) fn check_pre_label(&mut self) {
        let Some((label, _, seq)) = self.social.pending_pre_label.clone() else {
            return;
        };
        let Some(t) = self.transitions.last else {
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
            self.social.pending_pre_label = None;
            self.bind_label(vec![label]);
        }
    }

    fn confirm_pre_label(&mut self) {
        let Some((label, _, seq)) = self.social.pending_pre_label.clone() else {
            return;
        };
        if self.transitions.last.is_some_and(|t| t.seq > seq) {
            self.social.pending_pre_label = None;
            self.bind_label(vec![label]);
        }
    }
}
