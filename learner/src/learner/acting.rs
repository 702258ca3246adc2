//! Acting: the action in progress, task executions (R3.3), the Mastery
//! (R7.2) and Explore (R7.3) behaviors' choices, and the experience an action
//! completes (R4).

use rand::Rng;

use super::social::{LastAttempt, LastExperience};
use super::{ActionSpec, Decision, Learner};
use crate::behavior::Behavior;
use crate::event::EventKind;
use crate::state::StateId;
use crate::task::TaskId;
use crate::transparency::CueKind;

/// What the robot can do and is doing.
#[derive(Debug, Clone)]
pub(super) struct Doing {
    /// The robot's actions.
    pub(super) actions: Vec<ActionSpec>,
    /// How often each action was executed (R7.3).
    pub(super) executed: Vec<u64>,
    /// The action in progress.
    pub(super) acting: Option<Acting>,
    /// The task being executed (R3.3).
    pub(super) execution: Option<Execution>,
    /// No decision before this time: the pause for the human after an action (R8).
    pub(super) ready_at: f64,
}

impl Doing {
    /// Nothing done yet with `actions`.
    pub(super) fn new(actions: Vec<ActionSpec>) -> Self {
        Self {
            executed: vec![0; actions.len()],
            actions,
            acting: None,
            execution: None,
            ready_at: f64::NEG_INFINITY,
        }
    }
}

/// The action in progress.
#[derive(Debug, Clone)]
pub(super) struct Acting {
    pub(super) action: usize,
    pub(super) s1: StateId,
    pub(super) task: Option<TaskId>,
    pub(super) suggested: bool,
    /// R9.2: feedback heard during the action.
    pub(super) shaping: f64,
    /// A label heard during the action names the change it completes.
    pub(super) labels_heard: Vec<String>,
}

/// A task execution in progress (R3.3).
#[derive(Debug, Clone)]
pub(super) struct Execution {
    pub(super) task: TaskId,
    pub(super) steps: u32,
    /// A human task test: outside `S_task` the robot tries actions instead of giving up.
    pub(super) test: bool,
}

/// R7.3: the actions executed least often, in index order.
pub(super) fn least_executed(executed: &[u64]) -> Vec<usize> {
    let min = executed.iter().copied().min().unwrap_or(0);
    (0..executed.len())
        .filter(|&i| executed[i] == min)
        .collect()
}

/// R3.3: the greedy actions of a Q row (every action tied at the maximum), in index order.
pub(super) fn greedy_ties(q: &[f64]) -> Vec<usize> {
    let max = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (0..q.len()).filter(|&i| q[i] == max).collect()
}

impl Learner {
    pub(super) fn start_action(
        &mut self,
        action: usize,
        behavior: Behavior,
        task: Option<TaskId>,
        suggested: bool,
    ) -> Decision {
        self.doing.executed[action] += 1;
        self.doing.acting = Some(Acting {
            action,
            s1: self.perception.current,
            task,
            suggested,
            shaping: 0.0,
            labels_heard: Vec::new(),
        });
        let name = self.doing.actions[action].name.clone();
        self.emit(EventKind::ActionStarted {
            action,
            name,
            behavior,
            task,
            suggested,
        });
        // R8: executing an action → look at the object acted on.
        let object = self.doing.actions[action].object.clone();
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
    pub(super) fn run_explore(&mut self) -> Decision {
        if let Some((a, _)) = self.social.pending_suggestion.take() {
            return self.start_action(a, Behavior::Explore, None, true);
        }
        let least = least_executed(&self.doing.executed);
        let a = least[self.rng.gen_range(0..least.len())];
        self.start_action(a, Behavior::Explore, None, false)
    }

    /// R7.2: the tested task, or a relevant task uniformly at random.
    pub(super) fn start_mastery(&mut self) -> Option<Decision> {
        let (task, test) = match self.social.pending_test.take() {
            Some((t, _)) => (self.resolve(t), true),
            None => {
                let relevant: Vec<TaskId> = self
                    .tasks
                    .tasks()
                    .iter()
                    .filter(|t| self.tasks.relevant(t.id, self.perception.current))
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
        self.doing.execution = Some(Execution {
            task,
            steps: 0,
            test,
        });
        if self.tasks.goal_true(task, self.perception.current) {
            self.end_attempt(true);
            return None;
        }
        if !test && !self.tasks.relevant(task, self.perception.current) {
            self.end_attempt(false);
            return None;
        }
        self.continue_execution()
    }

    /// R3.3: the next greedy action of the task being executed (ties at random).
    pub(super) fn continue_execution(&mut self) -> Option<Decision> {
        let exec = self.doing.execution.as_ref()?;
        let (task, test) = (self.resolve(exec.task), exec.test);
        let Some(q) = self
            .tasks
            .get(task)
            .and_then(|t| self.tasks.q(t.id, self.perception.current))
        else {
            if test && self.tasks.get(task).is_some() {
                // Decision (R3.3, R9): asked to "make it X" from a state the
                // task has no policy for, the robot takes the human's pending
                // suggestion, else tries the least executed action, rather
                // than giving up; intra-option learning (R4) then learns from
                // wherever that leads.
                if let Some((a, _)) = self.social.pending_suggestion.take() {
                    return Some(self.start_action(a, Behavior::Mastery, Some(task), true));
                }
                let least = least_executed(&self.doing.executed);
                let a = least[self.rng.gen_range(0..least.len())];
                return Some(self.start_action(a, Behavior::Mastery, Some(task), false));
            }
            self.end_attempt(false);
            return None;
        };
        let best = greedy_ties(q);
        let a = best[self.rng.gen_range(0..best.len())];
        Some(self.start_action(a, Behavior::Mastery, Some(task), false))
    }

    pub(super) fn end_attempt(&mut self, success: bool) {
        let Some(exec) = self.doing.execution.take() else {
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
        self.social.last_attempt = Some(LastAttempt {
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
        let Some(acting) = self.doing.acting.take() else {
            return;
        };
        let (s1, a, s2) = (acting.s1, acting.action, self.perception.current);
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
            .learn(&self.cfg, &self.perception.states, s1, a, s2, shaping);
        self.emit(EventKind::ActionCompleted {
            action: a,
            changed: s1 != s2,
            updated: rep.updated,
            extended: rep.extended,
        });
        self.social.last_experience = Some(LastExperience {
            s1,
            action: a,
            task: acting.task,
            at: self.now,
            shaped: shaping.is_some(),
        });
        if !acting.labels_heard.is_empty() {
            self.bind_label(acting.labels_heard);
        }
        if let Some(exec) = self.doing.execution.as_mut() {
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
        self.doing.ready_at = self.now + self.cfg.ready_pause_s;
        self.check_pre_label();
    }

    /// Reports that the action returned by [`Learner::advance`] could not be
    /// performed (rejected, timed out): no experience, the attempt is abandoned.
    pub fn action_failed(&mut self, now: f64) {
        self.set_now(now);
        if let Some(a) = self.doing.acting.take() {
            self.doing.executed[a.action] = self.doing.executed[a.action].saturating_sub(1);
            self.doing.execution = None;
            self.cue(CueKind::Confusion, None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // R7.3: Explore chooses among the least executed actions.
    #[test]
    fn least_executed_are_every_action_at_the_minimum() {
        assert_eq!(least_executed(&[0, 0, 0]), vec![0, 1, 2]);
        assert_eq!(least_executed(&[3, 1, 2, 1]), vec![1, 3]);
        assert_eq!(least_executed(&[5]), vec![0]);
        assert!(least_executed(&[]).is_empty());
    }

    // R3.3: a task execution takes a greedy action; ties are all candidates.
    #[test]
    fn greedy_ties_are_every_action_at_the_maximum() {
        assert_eq!(greedy_ties(&[0.1, 0.5, 0.2]), vec![1]);
        assert_eq!(greedy_ties(&[0.1, 0.1, 0.1]), vec![0, 1, 2]);
        assert_eq!(greedy_ties(&[-1.0, 0.3, 0.3]), vec![1, 2]);
    }
}
