//! The pending action: a decision becomes a `MotorCommand`, then the motor
//! status (or the lack of it by the deadline) ends it as completed (after
//! the settle time) or failed.
//!
//! The motor may be busy with a command that is not ours: a core restarted
//! mid-action finds the motor still executing its predecessor's command
//! (the motor repeats `Executing` every 200 ms while
//! it executes, so a new core learns it within that time). While it is, the core holds its decision
//! instead of sending it; a `Busy` refusal is not a failed action either: the
//! same action is sent again after a backoff (100 ms doubling to 2 s). Only
//! when the motor stays busy past [`BUSY_GIVE_UP_NS`] does the action fail.
//!
//! A failed action of any kind (rejected, stopped, timed out, not sent)
//! backs the next command off: [`FAIL_BACKOFF_FIRST_NS`] doubling to
//! [`FAIL_BACKOFF_MAX_NS`], reset by a completed action. And no command is
//! sent while [`MAX_COMMANDS_PER_SECOND`] were sent within the last second
//! (the motor refuses more too). A device that refuses every command at once
//! therefore sees a few commands a second at first and one per
//! [`FAIL_BACKOFF_MAX_NS`] after, never a storm.

use sge_types::motor::MAX_COMMANDS_PER_SECOND;
use sge_types::trace::input;
use sge_types::{MotorCommand, MotorState, RejectReason};

use super::{CommandSink, Feed, Schedule};
use crate::wire::fit;

/// The first delay before a command refused `Busy` is sent again.
pub const BUSY_RETRY_FIRST_NS: u64 = 100_000_000;
/// The longest delay between two sends of a command refused `Busy`.
pub const BUSY_RETRY_MAX_NS: u64 = 2_000_000_000;
/// An action still not accepted this long after the decision fails (the
/// motor is stuck busy, or a foreign command never ends).
pub const BUSY_GIVE_UP_NS: u64 = 30_000_000_000;
/// The hold before the next command after one failed action.
pub const FAIL_BACKOFF_FIRST_NS: u64 = 200_000_000;
/// The longest hold after failed actions in a row.
pub const FAIL_BACKOFF_MAX_NS: u64 = 5_000_000_000;

/// Where the command in flight is: held (the motor is busy with another
/// command; sent at `retry_at_ns`), sent, or completed and settling (the
/// sensors' view of the result still on its way).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Held { retry_at_ns: u64 },
    Sent,
    Settling { until_ns: u64 },
}

/// The command in flight.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pending {
    /// Its `command_seq` (of the last send).
    pub(crate) seq: u64,
    /// The learner's action index.
    action: usize,
    /// When the learner decided it.
    decided_ns: u64,
    /// The next backoff after a `Busy` refusal.
    backoff_ns: u64,
    /// No final status by then: the action failed.
    give_up_ns: u64,
    phase: Phase,
}

/// A command of someone else (a dead core's) that the motor is executing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct ForeignBusy {
    seq: u64,
    /// Stop waiting for its final status then (the motor's own deadline
    /// watchdog has ended it by then).
    until_ns: u64,
}

/// `Completed`, `Rejected` or `Stopped`: the command is over.
fn is_final(state: MotorState) -> bool {
    matches!(
        state,
        MotorState::Completed | MotorState::Rejected | MotorState::Stopped
    )
}

impl Schedule {
    pub(super) fn read_status(&mut self, feed: &mut dyn Feed, now_ns: u64) {
        // Statuses are few; handled one by one after the drain.
        let mut finished: Option<(u64, MotorState, RejectReason)> = None;
        let pending = self.pending;
        let mut foreign = self.foreign_busy;
        let foreign_wait_ns = self.action_ns().saturating_mul(4);
        let c = &mut self.counters;
        let warn = &mut self.warn_input;
        let slot = &mut self.trace.inputs[input::STATUS];
        let run_id = self.run_id;
        feed.statuses(&mut |h, s| {
            super::consumed(slot, h);
            c.statuses += 1;
            // Another run's motor, a mock, a foreign client: never the
            // answer to our command.
            if h.run_id != run_id || s.command_run_id != run_id {
                c.other_run_statuses += 1;
                return;
            }
            let state = match s.state() {
                Ok(state) => state,
                Err(e) => {
                    c.bad_statuses += 1;
                    if let Some(n) = warn.allow(now_ns) {
                        tracing::warn!(error = %e, suppressed = n, "bad motor status sample");
                    }
                    return;
                }
            };
            let reason = s.reject_reason().unwrap_or(RejectReason::None);
            match pending {
                Some(p) if p.seq == s.command_seq => {
                    // A held command's last send was refused already.
                    let ours = !matches!(p.phase, Phase::Held { .. });
                    if ours && is_final(state) && finished.is_none() {
                        finished = Some((s.command_seq, state, reason));
                        if state != MotorState::Completed {
                            tracing::info!(
                                seq = s.command_seq,
                                state = state.name(),
                                reason = reason.name(),
                                "command not completed"
                            );
                        }
                    }
                }
                _ => {
                    c.foreign_statuses += 1;
                    // The motor works on a command that is not ours: wait
                    // for its end before sending.
                    match state {
                        MotorState::Accepted | MotorState::Executing => {
                            if foreign.is_none_or(|f| f.seq != s.command_seq) {
                                tracing::info!(
                                    seq = s.command_seq,
                                    "the motor is busy with another command; waiting for it"
                                );
                            }
                            foreign = Some(ForeignBusy {
                                seq: s.command_seq,
                                until_ns: now_ns.saturating_add(foreign_wait_ns),
                            });
                        }
                        _ if foreign.is_some_and(|f| f.seq == s.command_seq) => foreign = None,
                        _ => {}
                    }
                }
            }
        });
        self.foreign_busy = foreign;
        match finished {
            Some((_, MotorState::Completed, _)) => {
                if let Some(p) = &mut self.pending {
                    if p.phase == Phase::Sent {
                        p.phase = Phase::Settling {
                            until_ns: now_ns.saturating_add(self.settle_ns),
                        };
                    }
                }
            }
            Some((_, MotorState::Rejected, RejectReason::Busy)) => self.hold_after_busy(now_ns),
            Some(_) => self.fail_pending(now_ns),
            None => {}
        }
    }

    /// A `Busy` refusal: not a failed action; the same action is sent again
    /// after the backoff (unless the motor stayed busy too long).
    fn hold_after_busy(&mut self, now_ns: u64) {
        self.counters.busy_refusals += 1;
        let Some(p) = &mut self.pending else { return };
        if now_ns.saturating_sub(p.decided_ns) > BUSY_GIVE_UP_NS {
            tracing::warn!(seq = p.seq, "the motor stayed busy; action failed");
            self.fail_pending(now_ns);
            return;
        }
        p.phase = Phase::Held {
            retry_at_ns: now_ns.saturating_add(p.backoff_ns),
        };
        p.backoff_ns = p.backoff_ns.saturating_mul(2).min(BUSY_RETRY_MAX_NS);
    }

    pub(super) fn finish_settled(&mut self, now_ns: u64) {
        let Some(p) = self.pending else { return };
        if let Phase::Settling { until_ns } = p.phase {
            if now_ns >= until_ns {
                self.pending = None;
                self.perceive(now_ns);
                self.learner.action_completed(self.learner_time(now_ns));
                self.counters.actions_completed += 1;
                self.failure_streak = 0;
            }
        }
    }

    /// One more failed action: the next command waits the back-off.
    fn back_off(&mut self, now_ns: u64) {
        self.failure_streak = self.failure_streak.saturating_add(1);
        self.counters.longest_failure_streak = self
            .counters
            .longest_failure_streak
            .max(u64::from(self.failure_streak));
        let doublings = self.failure_streak.saturating_sub(1).min(32);
        let hold = FAIL_BACKOFF_FIRST_NS
            .saturating_mul(1u64 << doublings)
            .min(FAIL_BACKOFF_MAX_NS);
        self.hold_until_ns = now_ns.saturating_add(hold);
    }

    /// The earliest time a new command may be sent: after the back-off, and
    /// one second after the oldest of the last `MAX_COMMANDS_PER_SECOND`
    /// sends when they all fall within the last second.
    fn next_send_ns(&self, now_ns: u64) -> (u64, bool) {
        let rate_at = self.ceiling.next_allowed(now_ns);
        let by_rate = rate_at > now_ns && rate_at > self.hold_until_ns;
        (self.hold_until_ns.max(rate_at), by_rate)
    }

    /// Fails a sent command without a final status in time; sends a held
    /// command once the motor is free and its backoff has passed.
    pub(super) fn check_timeout(&mut self, now_ns: u64, sink: &mut dyn CommandSink) {
        if self.foreign_busy.is_some_and(|f| now_ns >= f.until_ns) {
            tracing::warn!("no final status of the motor's other command; assuming it ended");
            self.foreign_busy = None;
        }
        let Some(p) = self.pending else { return };
        match p.phase {
            Phase::Sent if now_ns > p.give_up_ns => {
                self.counters.command_timeouts += 1;
                tracing::warn!(seq = p.seq, "no final motor status in time; action failed");
                self.fail_pending(now_ns);
            }
            Phase::Held { retry_at_ns } if now_ns >= retry_at_ns => {
                if now_ns.saturating_sub(p.decided_ns) > BUSY_GIVE_UP_NS {
                    self.counters.command_timeouts += 1;
                    tracing::warn!("the motor stayed busy; action failed");
                    self.fail_pending(now_ns);
                } else if self.foreign_busy.is_none() {
                    self.send_when_allowed(p.action, now_ns, sink);
                }
            }
            _ => {}
        }
    }

    fn fail_pending(&mut self, now_ns: u64) {
        if self.pending.take().is_some() {
            self.learner.action_failed(self.learner_time(now_ns));
            self.counters.actions_failed += 1;
            self.back_off(now_ns);
        }
    }

    fn action_ns(&self) -> u64 {
        let s = self.learner.config().action_seconds;
        if s.is_finite() && s > 0.0 {
            (s * 1e9) as u64
        } else {
            0
        }
    }

    /// The learner decided `action`: sent at once, or held while the motor
    /// is busy with another command.
    pub(super) fn send_command(&mut self, action: usize, now_ns: u64, sink: &mut dyn CommandSink) {
        if self.learner.actions().get(action).is_none() {
            return;
        }
        self.pending = Some(Pending {
            seq: 0,
            action,
            decided_ns: now_ns,
            backoff_ns: BUSY_RETRY_FIRST_NS,
            give_up_ns: u64::MAX,
            phase: Phase::Held { retry_at_ns: 0 },
        });
        if self.foreign_busy.is_some() {
            self.counters.commands_held += 1;
            return;
        }
        self.send_when_allowed(action, now_ns, sink);
    }

    /// Publishes the pending action now, or holds it until the back-off
    /// and the rate ceiling allow it.
    fn send_when_allowed(&mut self, action: usize, now_ns: u64, sink: &mut dyn CommandSink) {
        let (allowed_ns, by_rate) = self.next_send_ns(now_ns);
        if now_ns < allowed_ns {
            if let Some(p) = &mut self.pending {
                let first_hold = p.phase
                    != (Phase::Held {
                        retry_at_ns: allowed_ns,
                    });
                p.phase = Phase::Held {
                    retry_at_ns: allowed_ns,
                };
                if first_hold {
                    if by_rate {
                        self.counters.commands_rate_limited += 1;
                        tracing::warn!(
                            ceiling = MAX_COMMANDS_PER_SECOND,
                            "command rate ceiling reached; holding the next command"
                        );
                    } else {
                        self.counters.commands_backed_off += 1;
                    }
                }
            }
            return;
        }
        self.publish_command(action, now_ns, sink);
    }

    /// Publishes the pending action under a new `command_seq`.
    fn publish_command(&mut self, action: usize, now_ns: u64, sink: &mut dyn CommandSink) {
        let Some(spec) = self.learner.actions().get(action) else {
            return;
        };
        let duration_ns = self.action_ns();
        let seq = self.next_command_seq;
        self.next_command_seq += 1;
        let command = MotorCommand {
            command_seq: seq,
            issued_at_ns: now_ns,
            deadline_ns: now_ns.saturating_add(duration_ns.saturating_mul(2)),
            duration_ns,
            action: fit(&spec.name),
            target_object: spec.object.as_deref().map(fit).unwrap_or_default(),
        };
        let born = self.obs.newest_born_ns().max(1);
        let bit = self.sends_in_step;
        self.sends_in_step += 1;
        // Allowed by `send_when_allowed`: always admitted here.
        let _ = self.ceiling.admit(now_ns);
        if sink.send(&command, born) {
            self.counters.commands_sent += 1;
            if let Some(p) = &mut self.pending {
                p.seq = seq;
                p.give_up_ns = command.deadline_ns.saturating_add(duration_ns);
                p.phase = Phase::Sent;
            }
            tracing::debug!(seq, action = %spec.name, "command sent");
        } else {
            if bit < 8 {
                self.trace.send_failures |= 1 << bit;
            }
            self.counters.command_send_failures += 1;
            // The learner thinks it acts: tell it the action failed.
            self.fail_pending(now_ns);
        }
    }
}
