//! The Novelty behavior (R7.1): a goal inferred from the latest (or a
//! labelled) change (R2), the task for it found or created (R3.2), labels
//! attached (R9.3), and generalization after every new task (R6).

use super::transitions::Transition;
use super::Learner;
use crate::event::EventKind;
use crate::generalize::generalize_all;
use crate::goal::Goal;
use crate::task::TaskId;
use crate::transparency::CueKind;
use crate::vocab::Symbol;

impl Learner {
    pub(super) fn run_novelty(&mut self) {
        let (transition, labels) = match self.social.pending_label.take() {
            Some(l) => (Some(l.transition), l.labels),
            None => (self.transitions.last, Vec::new()),
        };
        let Some(t) = transition else { return };
        self.transitions.consume(&t);
        let (s1, s2) = (t.s1, t.s2);
        let Some(goal) = Goal::infer(
            self.perception.states.get(s1),
            self.perception.states.get(s2),
        ) else {
            return;
        };
        if labels.len() > 1 && goal.beliefs().len() > 1 {
            // R9.3: several labels attach to the goal beliefs they match.
            let mut whole = Vec::new();
            for label in labels {
                match self.social.label_evidence.best_goal_belief(&label, &goal) {
                    Some(x) => {
                        let sub = Goal::new(vec![x]);
                        let id = self.find_or_create(sub, t);
                        self.attach_label(id, &label);
                    }
                    None => whole.push(label),
                }
            }
            if !whole.is_empty() {
                let id = self.find_or_create(goal.clone(), t);
                for l in whole {
                    self.attach_label(id, &l);
                }
            }
        } else {
            let id = self.find_or_create(goal.clone(), t);
            for l in labels {
                self.attach_label(id, &l);
            }
        }
    }

    fn find_or_create(&mut self, goal: Goal, t: Transition) -> TaskId {
        if let Some(id) = self.tasks.find_covering_goal(&goal) {
            return id;
        }
        // R3.2: S_task = {s1}, Q(s1,·) = 0.1, then the experience is applied.
        let id = self
            .tasks
            .create(&self.cfg, &self.perception.states, goal, t.s1, self.now);
        if let Some(a) = t.action {
            self.tasks
                .learn_one(&self.cfg, &self.perception.states, id, t.s1, a, t.s2);
        }
        let goal_text = self
            .tasks
            .get(id)
            .map(|t| self.describe_goal(&t.goal))
            .unwrap_or_default();
        self.emit(EventKind::TaskCreated {
            task: id,
            goal: goal_text,
            label: None,
        });
        // R8: novel event → surprise.
        self.cue(CueKind::Surprise, None);
        self.generalize();
        self.resolve(id)
    }

    /// R6: generalize after every task creation.
    fn generalize(&mut self) {
        for g in generalize_all(
            &mut self.tasks,
            &self.cfg,
            &self.perception.states,
            self.now,
        ) {
            self.redirect.merged(g.from, g.into);
            let goal = self
                .tasks
                .get(g.into)
                .map(|t| self.describe_goal(&t.goal))
                .unwrap_or_default();
            self.emit(EventKind::TaskGeneralized {
                from: g.from,
                into: g.into,
                case: g.case,
                goal,
            });
        }
    }

    pub(super) fn attach_label(&mut self, id: TaskId, label: &str) {
        let id = self.resolve(id);
        let Some(t) = self.tasks.get_mut(id) else {
            return;
        };
        if !t.labels.iter().any(|l| l == label) {
            t.labels.push(label.to_owned());
        }
        let features: Vec<(Symbol, Symbol)> = t
            .goal
            .beliefs()
            .iter()
            .flat_map(|x| x.expectation.iter().copied())
            .collect();
        self.social.label_evidence.record(label, features);
        self.emit(EventKind::TaskLabelled {
            task: id,
            label: label.to_owned(),
        });
    }
}
