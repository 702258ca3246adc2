//! What the core publishes besides commands: learner events, face cues,
//! the belief state when it changed, the heartbeat, the trace (the step's
//! record and the tasks it changed); and the rate-limited warning when
//! publishing fails.

use sge_ipc::PublishError;
use sge_learner::transparency::TransparencyCue;
use sge_learner::EventKind;
use sge_types::learner::NO_TASK;
use sge_types::{BeliefState, FaceCue, Heartbeat, LearnerEvent as WireEvent, LearnerEventKind};

use super::Core;
use sge_step::wire::{self, fit};

impl Core {
    pub(super) fn publish_failed(&mut self, topic: &str, e: &PublishError, now_ns: u64) {
        self.counters.publish_errors += 1;
        if let Some(s) = self.warn_publish.allow(now_ns) {
            tracing::warn!(topic, error = %e, suppressed = s, "publish failed");
        }
    }

    /// Publishes the learner's new events, in order: each on
    /// `sge/learner/event`, a cue on `sge/face/cue`.
    pub(super) fn publish_events(&mut self, now_ns: u64) {
        let born = self.schedule.observations().newest_born_ns().max(1);
        let mut events = std::mem::take(&mut self.event_buf);
        events.extend(self.schedule.learner_mut().drain_events());
        if events.is_empty() {
            self.event_buf = events;
            return;
        }
        let (novelty, mastery) = self.schedule.learner().drives();
        let task_count = self.schedule.learner().tasks().len() as u32;
        for e in events.drain(..) {
            let base = WireEvent {
                at_ns: self.schedule.clock_ns(e.at),
                novelty: novelty as f32,
                mastery: mastery as f32,
                task_count,
                behavior: wire::behavior(self.schedule.behavior()).into(),
                ..WireEvent::EMPTY
            };
            if let Some(ev) = self.wire_event(&e.kind, base, born, now_ns) {
                self.send_event(ev, born, now_ns);
            }
        }
        self.event_buf = events;
    }

    /// The wire event of one learner event (`base` filled in), with what
    /// the event changes in the core (the checkpoint is due, the schedule's
    /// behavior); `None` for a cue, which goes out on `sge/face/cue` here,
    /// and for the events that are not sent.
    fn wire_event(
        &mut self,
        kind: &EventKind,
        base: WireEvent,
        born: u64,
        now_ns: u64,
    ) -> Option<WireEvent> {
        match kind {
            EventKind::Cue(cue) => {
                self.publish_cue(cue, born, now_ns);
                None
            }
            EventKind::TaskCreated { task, label, .. } => {
                self.checkpoint_dirty = true;
                Some(WireEvent {
                    kind: LearnerEventKind::TaskCreated.into(),
                    task_id: task.0,
                    label: label.as_deref().map(fit).unwrap_or_default(),
                    ..base
                })
            }
            EventKind::TaskGeneralized { from, into, .. } => {
                self.checkpoint_dirty = true;
                Some(WireEvent {
                    kind: LearnerEventKind::TaskGeneralized.into(),
                    task_id: into.0,
                    merged_from: [from[0].0, from[1].0],
                    ..base
                })
            }
            EventKind::AttemptResult {
                task,
                success,
                confidence,
                ..
            } => {
                self.checkpoint_dirty = true;
                Some(WireEvent {
                    kind: LearnerEventKind::AttemptResult.into(),
                    task_id: task.0,
                    success: u8::from(*success),
                    confidence: *confidence as f32,
                    ..base
                })
            }
            EventKind::Drives { novelty, mastery } => Some(WireEvent {
                kind: LearnerEventKind::DriveValues.into(),
                novelty: *novelty as f32,
                mastery: *mastery as f32,
                ..base
            }),
            EventKind::BehaviorSelected { behavior, .. } => {
                self.schedule.set_behavior(*behavior);
                Some(WireEvent {
                    kind: LearnerEventKind::BehaviorSelected.into(),
                    behavior: wire::behavior(Some(*behavior)).into(),
                    task_id: wire::task_id(self.schedule.learner().executing()),
                    ..base
                })
            }
            EventKind::TaskLabelled { task, label } => {
                self.checkpoint_dirty = true;
                Some(WireEvent {
                    kind: LearnerEventKind::TaskLabelled.into(),
                    task_id: task.0,
                    label: fit(label),
                    ..base
                })
            }
            EventKind::ActionCompleted { action, .. } => Some(WireEvent {
                kind: LearnerEventKind::ActionCompleted.into(),
                action: self
                    .schedule
                    .learner()
                    .actions()
                    .get(*action)
                    .map(|a| fit(&a.name))
                    .unwrap_or_default(),
                task_id: self.schedule.learner().executing().map_or(NO_TASK, |t| t.0),
                ..base
            }),
            _ => None,
        }
    }

    /// Sends a transparency cue on `sge/face/cue` (counted, or warned of).
    fn publish_cue(&mut self, cue: &TransparencyCue, born: u64, now_ns: u64) {
        let face = FaceCue::new(
            wire::cue(cue.kind),
            cue.target.as_deref().map(fit).unwrap_or_default(),
            (cue.duration_s * 1000.0).clamp(0.0, u32::MAX as f64) as u32,
            self.schedule.clock_ns(cue.at),
        );
        match self.outputs.cue.send_copy(face, born) {
            Ok(_) | Err(PublishError::Notify { .. }) => self.counters.cues += 1,
            Err(err) => self.publish_failed("sge/face/cue", &err, now_ns),
        }
    }

    /// Sends a learner event on `sge/learner/event` (counted, or warned of).
    fn send_event(&mut self, ev: WireEvent, born: u64, now_ns: u64) {
        match self.outputs.event.send_copy(ev, born) {
            Ok(_) | Err(PublishError::Notify { .. }) => self.counters.events += 1,
            Err(err) => self.publish_failed("sge/learner/event", &err, now_ns),
        }
    }

    pub(super) fn publish_belief_state(&mut self, now_ns: u64) {
        // The learner interns its state by value (R1.4) and has just been
        // advanced to now: an unchanged id means an unchanged snapshot, so
        // the 8 KB snapshot is only built when there is something to send.
        let state = self.schedule.learner().current_state();
        if self.published_state == Some(state) {
            return;
        }
        let t = self.schedule.learner_time(now_ns);
        let born = self.schedule.observations().newest_born_ns().max(1);
        // Built where it is sent: in the loaned shared memory, no copy.
        let learner = self.schedule.learner();
        let mut stats = wire::SnapshotStats::default();
        let sent = self
            .outputs
            .belief
            .send_with(born, |out: &mut BeliefState| {
                stats = wire::snapshot(learner, t, out);
            });
        self.counters.snapshot_overflow +=
            u64::from(stats.beliefs_dropped) + u64::from(stats.percepts_dropped);
        match sent {
            Ok(_) | Err(PublishError::Notify { .. }) => {
                self.counters.belief_states += 1;
                self.published_state = Some(state);
            }
            Err(e) => self.publish_failed("sge/belief/state", &e, now_ns),
        }
    }

    /// A subscriber of `sge/belief/state` that joined since the last step
    /// (`sge echo`, a console) gets the current belief state now, not when
    /// the state next changes, which can be seconds away (issue 23).
    pub(super) fn serve_late_subscribers(&mut self, now_ns: u64) {
        if let Err(e) = self.outputs.belief.serve_late_subscribers() {
            self.publish_failed("sge/belief/state", &e, now_ns);
        }
    }

    pub(super) fn beat(&mut self, now_ns: u64) {
        let beat = Heartbeat::new(now_ns, self.heartbeat_seq);
        match self.outputs.heartbeat.send_copy(beat, now_ns) {
            Ok(_) | Err(PublishError::Notify { .. }) => {
                self.heartbeat_seq += 1;
                self.counters.heartbeats += 1;
            }
            Err(e) => self.publish_failed("sge/core/heartbeat", &e, now_ns),
        }
        self.next_heartbeat_ns = now_ns.saturating_add(self.heartbeat_period_ns);
    }

    /// The step's record on `sge/core/step`, then every task it changed on
    /// `sge/core/task`.
    pub(super) fn publish_trace(&mut self, now_ns: u64) {
        let born = self.schedule.observations().newest_born_ns().max(1);
        let step = *self.schedule.trace();
        match self.outputs.step.send_copy(step, born) {
            Ok(_) | Err(PublishError::Notify { .. }) => self.counters.trace_steps += 1,
            Err(e) => self.publish_failed("sge/core/step", &e, now_ns),
        }
        for i in 0..self.schedule.changed_tasks().len() {
            let task = self.schedule.changed_tasks()[i];
            match self.outputs.task.send_copy(task, born) {
                Ok(_) | Err(PublishError::Notify { .. }) => self.counters.trace_tasks += 1,
                Err(e) => self.publish_failed("sge/core/task", &e, now_ns),
            }
        }
    }
}
