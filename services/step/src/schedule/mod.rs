//! The core's schedule, pure: wire samples in, learner calls and motor
//! commands out, with the step's clock given by the caller. The live core
//! (`sge-core`) and the learner replay (`sge replay --learner`) run this
//! same code, so a replay that feeds the recorded samples at the recorded
//! step clocks reproduces the live learner exactly.
//!
//! A [`Schedule::step`] at `now_ns`:
//! 1. drains the sensors (mocap, detections, sound, in that order) from the
//!    [`Feed`] into the latest [`Observations`] and, if any was new, feeds
//!    the learner the readings of every fresh source;
//! 2. hears the utterances (bad ones counted, never fatal);
//! 3. reads the motor statuses: `Completed` for the current command starts
//!    the settle time, after which the latest observations are perceived and
//!    `action_completed` is called; `Rejected` / `Stopped` (or no final
//!    status in time) is `action_failed`; `Busy` is retried with backoff;
//! 4. advances the learner; a decision becomes a `MotorCommand` given to
//!    the [`CommandSink`];
//! 5. digests the task set ([`digest`]) and lists the tasks that changed.
//!
//! What the step consumed, its clock and the digest are its [`CoreStep`]
//! record ([`Schedule::trace`]), which the live core publishes on
//! `sge/core/step`, and the changed tasks are [`Schedule::changed_tasks`]
//! (`sge/core/task`).
//!
//! # Examples
//!
//! ```
//! use sge_step::perception::Perception;
//! use sge_step::schedule::{CommandSink, Feed, Schedule, ScheduleOptions};
//! use sge_types::{CameraDetections, MocapFrame, MotorCommand, MotorStatus, SampleHeader,
//!     SoundLevel, Utterance};
//!
//! struct Nothing;
//! impl Feed for Nothing {
//!     fn mocap(&mut self, _: &mut dyn FnMut(&SampleHeader, &MocapFrame)) {}
//!     fn detections(&mut self, _: &mut dyn FnMut(&SampleHeader, &CameraDetections)) {}
//!     fn sound(&mut self, _: &mut dyn FnMut(&SampleHeader, &SoundLevel)) {}
//!     fn utterances(&mut self, _: &mut dyn FnMut(&SampleHeader, &Utterance)) {}
//!     fn statuses(&mut self, _: &mut dyn FnMut(&SampleHeader, &MotorStatus)) {}
//! }
//! struct Keep(Vec<MotorCommand>);
//! impl CommandSink for Keep {
//!     fn send(&mut self, c: &MotorCommand, _born_ns: u64) -> bool {
//!         self.0.push(*c);
//!         true
//!     }
//! }
//! let opts = ScheduleOptions::paper_box(Perception::puzzle_box().unwrap());
//! let mut s = Schedule::new(opts, 1_000).unwrap();
//! let mut sent = Keep(Vec::new());
//! s.step(2_000, &mut Nothing, &mut sent);
//! assert_eq!(s.trace().step, 1);
//! assert_eq!(s.trace().start_ns, 1_000);
//! // With nothing perceived the learner explores: a command, seq = start.
//! assert_eq!(sent.0.len(), 1);
//! assert_eq!(sent.0[0].command_seq, 1_000);
//! ```

mod command;
pub mod digest;

use std::time::Duration;

use sge_hal::puzzle_box::BoxSpec;
use sge_learner::learner::LearnerNewError;
use sge_learner::{Behavior, Learner, LearnerConfig, PerceptReading};
use sge_types::trace::{input, ConsumedInput};
use sge_types::{
    CameraDetections, CoreStep, MocapFrame, MotorCommand, MotorStatus, SampleHeader, SoundLevel,
    TaskSummary, Utterance,
};

use crate::perception::{recycle, Observations, Perception, PerceptionStats};
use crate::wire;

use self::command::Pending;
pub use self::command::{BUSY_GIVE_UP_NS, BUSY_RETRY_FIRST_NS, BUSY_RETRY_MAX_NS};

/// Where a step's samples come from: each method calls `f` for every new
/// sample of its input, oldest first (a subscriber's drain, or a
/// recording).
pub trait Feed {
    /// `sge/mocap/frame`.
    fn mocap(&mut self, f: &mut dyn FnMut(&SampleHeader, &MocapFrame));
    /// `sge/camera/detections`.
    fn detections(&mut self, f: &mut dyn FnMut(&SampleHeader, &CameraDetections));
    /// `sge/sim/sound`.
    fn sound(&mut self, f: &mut dyn FnMut(&SampleHeader, &SoundLevel));
    /// `sge/speech/utterance`.
    fn utterances(&mut self, f: &mut dyn FnMut(&SampleHeader, &Utterance));
    /// `sge/motor/status`.
    fn statuses(&mut self, f: &mut dyn FnMut(&SampleHeader, &MotorStatus));
}

/// Where the step's motor commands go.
pub trait CommandSink {
    /// Publishes `command`, its header born at `born_ns`; `false` if it
    /// could not be sent (the learner is then told the action failed).
    fn send(&mut self, command: &MotorCommand, born_ns: u64) -> bool;
}

/// How the schedule is set up.
#[derive(Debug, Clone)]
pub struct ScheduleOptions {
    /// The box whose actions the robot has.
    pub box_spec: BoxSpec,
    /// Observations → percept readings.
    pub perception: Perception,
    /// The learner's parameters.
    pub learner_config: LearnerConfig,
    /// The learner's seed.
    pub seed: u64,
    /// After `Completed`, how long to keep perceiving before the experience
    /// is learned.
    pub settle: Duration,
    /// The run this core belongs to ([`sge_ipc`'s `SGE_RUN_ID`], 0 on its
    /// own): only the motor statuses of this run, about commands of this
    /// run, are read; the others are counted as foreign.
    pub run_id: u32,
}

impl ScheduleOptions {
    /// The paper box, default learner, seed 1, 200 ms settle time.
    pub fn paper_box(perception: Perception) -> Self {
        Self {
            box_spec: BoxSpec::paper(),
            perception,
            learner_config: LearnerConfig::default(),
            seed: 1,
            settle: Duration::from_millis(200),
            run_id: 0,
        }
    }

    /// Digest of what decides the learner's behavior besides its inputs:
    /// the learner configuration, the actions and the perception.
    pub fn config_digest(&self) -> u64 {
        let mut h = wire::Fnv::default();
        h.write(format!("{:?}", self.learner_config).as_bytes());
        h.write(format!("{:?}", crate::glue::actions(&self.box_spec)).as_bytes());
        h.write(format!("{:?}", self.perception).as_bytes());
        h.write(&self.settle.as_nanos().to_le_bytes());
        h.finish()
    }
}

/// What the schedule counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ScheduleCounters {
    /// Steps run.
    pub steps: u64,
    /// Mocap frames received.
    pub mocap_frames: u64,
    /// Detection samples received.
    pub detection_samples: u64,
    /// Sound samples received.
    pub sound_samples: u64,
    /// Utterances heard.
    pub utterances: u64,
    /// Utterances refused (unknown kind, bad UTF-8, missing field).
    pub bad_utterances: u64,
    /// Motor status samples received.
    pub statuses: u64,
    /// Status samples with an unknown state byte.
    pub bad_statuses: u64,
    /// Status samples about a command other than the current one.
    pub foreign_statuses: u64,
    /// Status samples of another run (or of none): another graph's motor,
    /// a mock, a foreign client. Never read as the motor's answer.
    pub other_run_statuses: u64,
    /// Percept reading sets fed to the learner.
    pub perceptions: u64,
    /// Commands published.
    pub commands_sent: u64,
    /// Commands that could not be published.
    pub command_send_failures: u64,
    /// Actions completed (experiences learned).
    pub actions_completed: u64,
    /// Actions failed (rejected, stopped, timed out).
    pub actions_failed: u64,
    /// Commands that got no final status in time.
    pub command_timeouts: u64,
    /// Commands the motor refused `Busy`.
    pub busy_refusals: u64,
    /// Decisions held because the motor was busy with another command.
    pub commands_held: u64,
    /// Decisions held by the back-off after failed actions.
    pub commands_backed_off: u64,
    /// Decisions held because [`sge_types::motor::MAX_COMMANDS_PER_SECOND`]
    /// commands were sent within the last second (the ceiling was hit).
    pub commands_rate_limited: u64,
    /// The longest run of failed actions in a row.
    pub longest_failure_streak: u64,
}

/// The core's schedule: the learner, its perception and the command in
/// flight (see the module docs).
#[derive(Debug)]
pub struct Schedule {
    learner: Learner,
    perception: Perception,
    obs: Observations,
    readings: Vec<PerceptReading<'static>>,
    start_ns: u64,
    next_command_seq: u64,
    pending: Option<Pending>,
    foreign_busy: Option<command::ForeignBusy>,
    behavior: Option<Behavior>,
    settle_ns: u64,
    counters: ScheduleCounters,
    perception_stats: PerceptionStats,
    warn_input: crate::wire::RateLimit,
    trace: CoreStep,
    sends_in_step: u32,
    tasks: digest::TaskDigests,
    run_id: u32,
    /// Failed actions in a row (reset by a completed one).
    failure_streak: u32,
    /// No new command before this (the back-off after a failure).
    hold_until_ns: u64,
    /// The command rate ceiling (`MAX_COMMANDS_PER_SECOND`).
    ceiling: sge_hal::manipulator::CommandCeiling<
        { sge_types::motor::MAX_COMMANDS_PER_SECOND as usize },
    >,
}

impl Schedule {
    /// A schedule whose learner time 0 and first `command_seq` are
    /// `start_ns`.
    ///
    /// # Errors
    /// [`LearnerNewError`] if the learner refuses the configuration or the
    /// actions.
    pub fn new(opts: ScheduleOptions, start_ns: u64) -> Result<Self, LearnerNewError> {
        let config_digest = opts.config_digest();
        let learner = Learner::new(
            opts.learner_config,
            crate::glue::actions(&opts.box_spec),
            opts.seed,
        )?;
        Ok(Self {
            learner,
            perception: opts.perception,
            obs: Observations::default(),
            readings: Vec::with_capacity(64),
            start_ns,
            next_command_seq: start_ns,
            pending: None,
            foreign_busy: None,
            behavior: None,
            settle_ns: u64::try_from(opts.settle.as_nanos()).unwrap_or(u64::MAX),
            counters: ScheduleCounters::default(),
            perception_stats: PerceptionStats::default(),
            warn_input: crate::wire::RateLimit::default(),
            trace: CoreStep {
                start_ns,
                seed: opts.seed,
                config_digest,
                ..CoreStep::EMPTY
            },
            sends_in_step: 0,
            tasks: digest::TaskDigests::default(),
            run_id: opts.run_id,
            failure_streak: 0,
            hold_until_ns: 0,
            ceiling: sge_hal::manipulator::CommandCeiling::new(),
        })
    }

    /// Records that `n` tasks were restored into the learner before the
    /// first step (see [`Schedule::learner_mut`]).
    pub fn set_restored_tasks(&mut self, n: usize) {
        self.trace.restored_tasks = u32::try_from(n).unwrap_or(u32::MAX);
    }

    /// The learner.
    pub fn learner(&self) -> &Learner {
        &self.learner
    }

    /// The learner, mutably (to restore a checkpoint, drain its events).
    pub fn learner_mut(&mut self) -> &mut Learner {
        &mut self.learner
    }

    /// The latest observations.
    pub fn observations(&self) -> &Observations {
        &self.obs
    }

    /// The behavior of the last decision or selection.
    pub fn behavior(&self) -> Option<Behavior> {
        self.behavior
    }

    /// Sets the behavior (a `BehaviorSelected` event seen by the caller).
    pub fn set_behavior(&mut self, b: Behavior) {
        self.behavior = Some(b);
    }

    /// The counters so far.
    pub fn counters(&self) -> &ScheduleCounters {
        &self.counters
    }

    /// Perception's counters so far.
    pub fn perception_stats(&self) -> &PerceptionStats {
        &self.perception_stats
    }

    /// The command in flight, if any.
    pub fn pending_command(&self) -> Option<u64> {
        self.pending.map(|p| p.seq)
    }

    /// The record of the last step.
    pub fn trace(&self) -> &CoreStep {
        &self.trace
    }

    /// The tasks the last step changed or removed.
    pub fn changed_tasks(&self) -> &[TaskSummary] {
        self.tasks.changed()
    }

    /// Every task of the learner now, summarized.
    pub fn task_summaries(&self) -> Vec<TaskSummary> {
        digest::summaries(&self.learner, self.trace.step)
    }

    /// Learner time: seconds since `start_ns`.
    pub fn learner_time(&self, now_ns: u64) -> f64 {
        now_ns.saturating_sub(self.start_ns) as f64 * 1e-9
    }

    /// Learner time back on the monotonic clock, ns.
    pub fn clock_ns(&self, t: f64) -> u64 {
        if t.is_finite() && t > 0.0 {
            self.start_ns.saturating_add((t * 1e9) as u64)
        } else {
            self.start_ns
        }
    }

    /// One step at `now_ns` (see the module docs). Never panics on input.
    pub fn step(&mut self, now_ns: u64, feed: &mut dyn Feed, sink: &mut dyn CommandSink) {
        self.counters.steps += 1;
        self.trace.step = self.counters.steps;
        self.trace.now_ns = now_ns;
        self.trace.inputs = [ConsumedInput::EMPTY; input::COUNT];
        self.trace.send_failures = 0;
        self.sends_in_step = 0;
        let t = self.learner_time(now_ns);
        if self.drain_sensors(feed, now_ns) {
            self.perceive(now_ns);
        }
        self.hear(feed, now_ns);
        self.read_status(feed, now_ns);
        self.finish_settled(now_ns);
        self.check_timeout(now_ns, sink);
        if let Some(d) = self.learner.advance(t) {
            self.behavior = Some(d.behavior);
            self.send_command(d.action, now_ns, sink);
        }
        let (digest, count) = self.tasks.update(&self.learner, self.trace.step);
        self.trace.tasks_digest = digest;
        self.trace.task_count = count;
    }

    fn drain_sensors(&mut self, feed: &mut dyn Feed, now_ns: u64) -> bool {
        let mut any = false;
        let obs = &mut self.obs;
        let c = &mut self.counters;
        let inputs = &mut self.trace.inputs;
        feed.mocap(&mut |h, f| {
            obs.set_mocap(f, now_ns, h.born_at_ns);
            c.mocap_frames += 1;
            consumed(&mut inputs[input::MOCAP], h);
            any = true;
        });
        feed.detections(&mut |h, d| {
            obs.set_detections(d, now_ns, h.born_at_ns);
            c.detection_samples += 1;
            consumed(&mut inputs[input::DETECTIONS], h);
            any = true;
        });
        feed.sound(&mut |h, s| {
            obs.set_sound(s, now_ns, h.born_at_ns);
            c.sound_samples += 1;
            consumed(&mut inputs[input::SOUND], h);
            any = true;
        });
        any
    }

    /// Feeds the readings of every fresh source to the learner.
    fn perceive(&mut self, now_ns: u64) {
        let t = self.learner_time(now_ns);
        let mut buf = recycle(std::mem::take(&mut self.readings));
        self.perception
            .readings(&self.obs, now_ns, &mut buf, &mut self.perception_stats);
        self.learner.perceive(t, &buf);
        self.counters.perceptions += 1;
        self.readings = recycle(buf);
    }

    fn hear(&mut self, feed: &mut dyn Feed, now_ns: u64) {
        let t = self.learner_time(now_ns);
        let learner = &mut self.learner;
        let c = &mut self.counters;
        let warn = &mut self.warn_input;
        let slot = &mut self.trace.inputs[input::UTTERANCE];
        feed.utterances(&mut |h, u| {
            consumed(slot, h);
            match wire::scaffold_of(u) {
                Ok((point, act)) => {
                    c.utterances += 1;
                    if let Some(object) = point {
                        learner.hear(t, sge_learner::Scaffold::Point { object });
                    }
                    learner.hear(t, act);
                }
                Err(e) => {
                    c.bad_utterances += 1;
                    if let Some(s) = warn.allow(now_ns) {
                        tracing::warn!(error = %e, suppressed = s, "bad utterance sample");
                    }
                }
            }
        });
    }
}

/// Counts one consumed sample of an input.
fn consumed(slot: &mut ConsumedInput, h: &SampleHeader) {
    *slot = ConsumedInput::new(slot.count.saturating_add(1), h.sequence, h.published_at_ns);
}

#[cfg(test)]
mod tests;
