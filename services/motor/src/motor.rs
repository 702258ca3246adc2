//! The motor service's state and its one step: heartbeats, face cues,
//! commands (validated, executed through a [`Manipulator`]), the watchdog.
//!
//! Statuses per command: `Rejected` (with the reason), or `Accepted`, then
//! `Executing`, then `Completed` or `Stopped`. The watchdog stops the
//! manipulator and reports `Stopped` when an execution passes its deadline
//! (`DeadlinePassed`) or no core heartbeat arrived for the timeout
//! (`HeartbeatLost`); a device failure is reported `Stopped` with reason
//! `None`. Without a live heartbeat no command starts (`HeartbeatLost`).
//!
//! # Examples
//!
//! ```
//! use std::time::Duration;
//! use sge_hal::face::SimFace;
//! use sge_hal::manipulator::TimedManipulator;
//! use sge_ipc::{topic, Publisher, Subscriber, TestPrefix};
//! use sge_motor::{Motor, MotorInputs};
//! use sge_types::{FixedStr, Heartbeat, MotorCommand, MotorState, MotorStatus};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-motor-doc", t.config())?;
//! let inputs = MotorInputs::create(&node)?;
//! let arm = TimedManipulator::new(["Button-Press"]);
//! let mut motor = Motor::new(&node, arm, SimFace::new(2_500), Duration::from_secs(1), 0)?;
//! let mut beat = Publisher::create(&node, &topic::CORE_HEARTBEAT, 0)?;
//! let mut command = Publisher::create(&node, &topic::MOTOR_COMMAND, 0)?;
//! let status = Subscriber::create(&node, &topic::MOTOR_STATUS)?;
//!
//! let now = sge_ipc::now_ns();
//! beat.send_copy(Heartbeat::new(now, 0), now)?;
//! command.send_copy(MotorCommand { command_seq: 1, issued_at_ns: now, deadline_ns: now + 2_000_000_000,
//!     duration_ns: 0, action: FixedStr::new("Button-Press")?, ..MotorCommand::EMPTY }, now)?;
//! motor.step(&inputs, sge_ipc::now_ns());
//! let mut states = Vec::new();
//! status.drain(|_, s| states.push(s.state()))?;
//! assert_eq!(states, [Ok(MotorState::Accepted), Ok(MotorState::Executing), Ok(MotorState::Completed)]);
//! # Ok(())
//! # }
//! ```

use std::time::Duration;

use sge_hal::face::{CueRequest, Face};
use sge_hal::manipulator::CommandCeiling;
use sge_hal::manipulator::{ActionRequest, ExecuteError, Manipulator, Progress};
use sge_ipc::{
    topic, IpcNode, PublishError, Publisher, SetupError, Subscriber, SubscriberOpenError,
};
use sge_types::motor::MAX_COMMANDS_PER_SECOND;
use sge_types::{FaceCue, Heartbeat, MotorCommand, MotorState, MotorStatus, RejectReason};

use crate::validate::{Checks, CommandValidator};

/// The motor's subscribers (separate from [`Motor`] so a WaitSet can hold
/// their listeners while the motor is borrowed mutably).
#[derive(Debug)]
pub struct MotorInputs {
    /// `sge/motor/command`.
    pub command: Subscriber<MotorCommand>,
    /// `sge/core/heartbeat`.
    pub heartbeat: Subscriber<Heartbeat>,
    /// `sge/face/cue`.
    pub cue: Subscriber<FaceCue>,
}

impl MotorInputs {
    /// Subscribes to the motor's input topics.
    ///
    /// # Errors
    /// [`SubscriberOpenError`].
    pub fn create(node: &IpcNode) -> Result<Self, SubscriberOpenError> {
        Ok(Self {
            command: Subscriber::create(node, &topic::MOTOR_COMMAND)?,
            heartbeat: Subscriber::create(node, &topic::CORE_HEARTBEAT)?,
            cue: Subscriber::create(node, &topic::FACE_CUE)?,
        })
    }
}

/// What the motor counted; logged at exit.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MotorCounters {
    /// Commands received.
    pub commands: u64,
    /// Commands accepted.
    pub accepted: u64,
    /// Rejections per [`RejectReason`] wire value (index 0 unused).
    pub rejected: [u64; 8],
    /// Executions completed.
    pub completed: u64,
    /// Executions stopped: deadline passed.
    pub stopped_deadline: u64,
    /// Executions stopped: heartbeat lost.
    pub stopped_heartbeat: u64,
    /// Executions the device gave up on.
    pub device_failures: u64,
    /// Times the heartbeat was lost (alive → lost transitions).
    pub heartbeat_losses: u64,
    /// Heartbeats received.
    pub heartbeats: u64,
    /// Face cues rendered.
    pub cues: u64,
    /// Face cues with an unknown cue byte, or that the face refused.
    pub bad_cues: u64,
    /// Status samples that could not be published.
    pub publish_errors: u64,
    /// `Executing` statuses repeated during long executions.
    pub status_repeats: u64,
}

impl MotorCounters {
    /// Rejections for `reason`.
    pub fn rejected_for(&self, reason: RejectReason) -> u64 {
        self.rejected
            .get(usize::from(reason.as_u8()))
            .copied()
            .unwrap_or(0)
    }
}

#[derive(Debug, Clone, Copy)]
struct Current {
    command: MotorCommand,
    /// The run of the command (its header's `run_id`), echoed in every
    /// status about it.
    run_id: u32,
    started_ns: u64,
    /// When `Executing` is published again.
    repeat_at_ns: u64,
}

/// While executing, `Executing` is published again this often, so a core
/// restarted mid-action learns at once that the motor is busy (and waits
/// instead of sending commands that would be refused `Busy`).
pub const EXECUTING_REPEAT_NS: u64 = 200_000_000;

/// The motor service's state over a manipulator `M` and a face `F`.
#[derive(Debug)]
pub struct Motor<M: Manipulator, F: Face> {
    manipulator: M,
    face: F,
    validator: CommandValidator,
    status: Publisher<MotorStatus>,
    current: Option<Current>,
    last_heartbeat_ns: Option<u64>,
    heartbeat_alive: bool,
    heartbeat_timeout_ns: u64,
    counters: MotorCounters,
    /// The rate ceiling of executions (`MAX_COMMANDS_PER_SECOND`).
    ceiling: CommandCeiling<{ MAX_COMMANDS_PER_SECOND as usize }>,
}

impl<M: Manipulator, F: Face> Motor<M, F> {
    /// A motor publishing `sge/motor/status` (headers with `source_id`).
    ///
    /// # Errors
    /// [`SetupError`] if the status publisher cannot be created.
    pub fn new(
        node: &IpcNode,
        manipulator: M,
        face: F,
        heartbeat_timeout: Duration,
        source_id: u32,
    ) -> Result<Self, SetupError> {
        Ok(Self {
            manipulator,
            face,
            validator: CommandValidator::default(),
            status: Publisher::create(node, &topic::MOTOR_STATUS, source_id)?,
            current: None,
            last_heartbeat_ns: None,
            heartbeat_alive: false,
            heartbeat_timeout_ns: u64::try_from(heartbeat_timeout.as_nanos()).unwrap_or(u64::MAX),
            counters: MotorCounters::default(),
            ceiling: CommandCeiling::new(),
        })
    }

    /// The counters so far.
    pub fn counters(&self) -> &MotorCounters {
        &self.counters
    }

    /// The manipulator.
    pub fn manipulator(&self) -> &M {
        &self.manipulator
    }

    /// The face.
    pub fn face(&self) -> &F {
        &self.face
    }

    /// The command executing, if any.
    pub fn executing(&self) -> Option<u64> {
        self.current.map(|c| c.command.command_seq)
    }

    /// One step at `now_ns`: heartbeats, cues, commands, progress, watchdog.
    pub fn step(&mut self, inputs: &MotorInputs, now_ns: u64) {
        let mut beats = 0;
        let _ = inputs.heartbeat.drain(|_, _| beats += 1);
        if beats > 0 {
            self.counters.heartbeats += beats;
            self.last_heartbeat_ns = Some(now_ns);
            if !self.heartbeat_alive {
                tracing::info!("core heartbeat alive");
            }
            self.heartbeat_alive = true;
        }
        self.check_heartbeat(now_ns);

        let face = &mut self.face;
        let c = &mut self.counters;
        let _ = inputs.cue.drain(|_, cue| match cue.cue() {
            Ok(kind) => {
                let target = cue
                    .target_object
                    .try_as_str()
                    .ok()
                    .filter(|t| !t.is_empty());
                let request = CueRequest {
                    cue: kind,
                    target_object: target,
                    hold_ms: cue.duration_ms,
                };
                match face.show(&request, now_ns) {
                    Ok(()) => c.cues += 1,
                    Err(e) => {
                        c.bad_cues += 1;
                        tracing::warn!(error = %e, "face refused a cue");
                    }
                }
            }
            Err(e) => {
                c.bad_cues += 1;
                tracing::warn!(error = %e, "bad face cue sample");
            }
        });

        // Commands are handled one at a time, in order.
        inputs.command.clear_events();
        loop {
            match inputs.command.receive() {
                Ok(Some(sample)) => {
                    let (cmd, run_id) = (*sample.payload(), sample.user_header().run_id);
                    drop(sample);
                    self.on_command(&cmd, run_id, now_ns);
                }
                Ok(None) => break,
                Err(e) => {
                    tracing::warn!(error = ?e, "receive command failed");
                    break;
                }
            }
        }

        self.poll_manipulator(now_ns);
        self.watchdog(now_ns);
        self.repeat_executing(now_ns);
        self.face.poll(now_ns);
    }

    fn check_heartbeat(&mut self, now_ns: u64) {
        let alive = self
            .last_heartbeat_ns
            .is_some_and(|t| now_ns.saturating_sub(t) <= self.heartbeat_timeout_ns);
        if self.heartbeat_alive && !alive {
            self.counters.heartbeat_losses += 1;
            tracing::warn!("core heartbeat lost: stopping the robot");
            if let Err(e) = self.manipulator.stop() {
                tracing::error!(error = %e, "stop failed");
            }
            if let Some(cur) = self.current.take() {
                self.counters.stopped_heartbeat += 1;
                self.publish(
                    &cur.command,
                    cur.run_id,
                    MotorState::Stopped,
                    RejectReason::HeartbeatLost,
                    cur.started_ns,
                    now_ns,
                );
            }
        }
        self.heartbeat_alive = alive;
    }

    fn on_command(&mut self, cmd: &MotorCommand, run_id: u32, now_ns: u64) {
        self.counters.commands += 1;
        let checks = Checks {
            now_ns,
            heartbeat_alive: self.heartbeat_alive,
            busy: self.current.is_some() || self.manipulator.is_busy(),
        };
        let manipulator = &self.manipulator;
        let action = match self
            .validator
            .validate(cmd, checks, |a| manipulator.knows(a))
        {
            Ok(a) => a,
            Err(reason) => return self.reject(cmd, run_id, reason, now_ns),
        };
        // The ceiling: no more than MAX_COMMANDS_PER_SECOND executions
        // begin within any second, whoever sends them.
        if !self.ceiling.admit(now_ns) {
            return self.reject(cmd, run_id, RejectReason::RateLimited, now_ns);
        }
        let target = cmd
            .target_object
            .try_as_str()
            .ok()
            .filter(|t| !t.is_empty());
        let request = ActionRequest {
            command_seq: cmd.command_seq,
            action,
            target_object: target,
            duration_ns: cmd.duration_ns,
            deadline_ns: cmd.deadline_ns,
        };
        self.counters.accepted += 1;
        self.publish(cmd, run_id, MotorState::Accepted, RejectReason::None, 0, 0);
        match self.manipulator.execute(&request, now_ns) {
            Ok(()) => {
                self.current = Some(Current {
                    command: *cmd,
                    run_id,
                    started_ns: now_ns,
                    repeat_at_ns: now_ns.saturating_add(EXECUTING_REPEAT_NS),
                });
                self.publish(
                    cmd,
                    run_id,
                    MotorState::Executing,
                    RejectReason::None,
                    now_ns,
                    0,
                );
                tracing::debug!(seq = cmd.command_seq, action, "executing");
            }
            Err(e) => {
                let reason = match e {
                    ExecuteError::UnknownAction(_) => RejectReason::UnknownAction,
                    ExecuteError::Busy(_) => RejectReason::Busy,
                    ExecuteError::Device(_) => RejectReason::EmergencyStop,
                };
                tracing::warn!(seq = cmd.command_seq, error = %e, "manipulator refused");
                self.reject(cmd, run_id, reason, now_ns);
            }
        }
    }

    fn reject(&mut self, cmd: &MotorCommand, run_id: u32, reason: RejectReason, now_ns: u64) {
        if let Some(n) = self.counters.rejected.get_mut(usize::from(reason.as_u8())) {
            *n += 1;
        }
        tracing::info!(
            seq = cmd.command_seq,
            reason = reason.name(),
            "command rejected"
        );
        self.publish(cmd, run_id, MotorState::Rejected, reason, 0, now_ns);
    }

    fn poll_manipulator(&mut self, now_ns: u64) {
        let Some(cur) = self.current else {
            // Idle: still let the device report (and drop) stray results.
            let _ = self.manipulator.poll(now_ns);
            return;
        };
        match self.manipulator.poll(now_ns) {
            Progress::Completed {
                command_seq,
                finished_at_ns,
            } if command_seq == cur.command.command_seq => {
                self.current = None;
                self.counters.completed += 1;
                self.publish(
                    &cur.command,
                    cur.run_id,
                    MotorState::Completed,
                    RejectReason::None,
                    cur.started_ns,
                    finished_at_ns,
                );
            }
            Progress::Failed {
                command_seq,
                finished_at_ns,
            } if command_seq == cur.command.command_seq => {
                self.current = None;
                self.counters.device_failures += 1;
                self.publish(
                    &cur.command,
                    cur.run_id,
                    MotorState::Stopped,
                    RejectReason::None,
                    cur.started_ns,
                    finished_at_ns,
                );
            }
            Progress::Idle => {
                // The device forgot the action (should not happen): report
                // it stopped rather than wait for the deadline.
                self.current = None;
                self.counters.device_failures += 1;
                self.publish(
                    &cur.command,
                    cur.run_id,
                    MotorState::Stopped,
                    RejectReason::None,
                    cur.started_ns,
                    now_ns,
                );
            }
            _ => {}
        }
    }

    /// Publishes `Executing` again for the current command when due.
    fn repeat_executing(&mut self, now_ns: u64) {
        let Some(cur) = &mut self.current else { return };
        if now_ns < cur.repeat_at_ns {
            return;
        }
        cur.repeat_at_ns = now_ns.saturating_add(EXECUTING_REPEAT_NS);
        let (command, run_id, started) = (cur.command, cur.run_id, cur.started_ns);
        self.counters.status_repeats += 1;
        self.publish(
            &command,
            run_id,
            MotorState::Executing,
            RejectReason::None,
            started,
            0,
        );
    }

    fn watchdog(&mut self, now_ns: u64) {
        let Some(cur) = self.current else { return };
        if now_ns > cur.command.deadline_ns {
            tracing::warn!(
                seq = cur.command.command_seq,
                "execution passed its deadline: stopping"
            );
            if let Err(e) = self.manipulator.stop() {
                tracing::error!(error = %e, "stop failed");
            }
            self.current = None;
            self.counters.stopped_deadline += 1;
            self.publish(
                &cur.command,
                cur.run_id,
                MotorState::Stopped,
                RejectReason::DeadlinePassed,
                cur.started_ns,
                now_ns,
            );
        }
    }

    fn publish(
        &mut self,
        cmd: &MotorCommand,
        command_run_id: u32,
        state: MotorState,
        reason: RejectReason,
        started_at_ns: u64,
        finished_at_ns: u64,
    ) {
        let status = MotorStatus {
            command_seq: cmd.command_seq,
            started_at_ns,
            finished_at_ns,
            state: state.into(),
            reject_reason: reason.into(),
            command_run_id,
            action: cmd.action,
            ..MotorStatus::EMPTY
        };
        // born_at: the command's issue time, so the core can measure the
        // command → status round trip from the samples.
        match self.status.send_copy(status, cmd.issued_at_ns) {
            Ok(_) | Err(PublishError::Notify { .. }) => {}
            Err(e) => {
                self.counters.publish_errors += 1;
                tracing::warn!(error = %e, "status not published");
            }
        }
    }

    /// Ends the run: stops the manipulator, returns the face to neutral,
    /// logs the counters (every rejection reason) and returns them.
    pub fn finish(mut self) -> MotorCounters {
        if let Err(e) = self.manipulator.stop() {
            tracing::error!(error = %e, "stop at exit failed");
        }
        let _ = self.face.neutral();
        let c = self.counters;
        tracing::info!(
            commands = c.commands,
            accepted = c.accepted,
            completed = c.completed,
            rejected_unknown_action = c.rejected_for(RejectReason::UnknownAction),
            rejected_stale_sequence = c.rejected_for(RejectReason::StaleSequence),
            rejected_deadline_passed = c.rejected_for(RejectReason::DeadlinePassed),
            rejected_busy = c.rejected_for(RejectReason::Busy),
            rejected_emergency_stop = c.rejected_for(RejectReason::EmergencyStop),
            rejected_heartbeat_lost = c.rejected_for(RejectReason::HeartbeatLost),
            rejected_rate_limited = c.rejected_for(RejectReason::RateLimited),
            stopped_deadline = c.stopped_deadline,
            stopped_heartbeat = c.stopped_heartbeat,
            device_failures = c.device_failures,
            heartbeat_losses = c.heartbeat_losses,
            cues = c.cues,
            bad_cues = c.bad_cues,
            publish_errors = c.publish_errors,
            "sge-motor summary"
        );
        c
    }
}
