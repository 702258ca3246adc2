//! The core's state and its one step: drain every input, update the beliefs,
//! let the learner decide, publish what changed. Everything is owned by the
//! one thread that calls [`Core::step`]; nothing is shared.
//!
//! A step, at `now_ns`:
//! 1. Copies the newest mocap frame, camera detections and sound level out of
//!    shared memory ([`Observations`]), and feeds the learner the readings
//!    of every fresh source ([`Perception::readings`]) into a reused buffer.
//! 2. Hears utterances (bad ones are counted, never fatal).
//! 3. Reads motor status: `Completed` for the current command starts a short
//!    settle time (so the sensors' view of the result arrives through its own
//!    path), after which the latest observations are perceived and
//!    `action_completed` is called; `Rejected` / `Stopped` (or no final
//!    status by the deadline plus the action's duration) is
//!    `action_failed`.
//! 4. Advances the learner; a decision becomes a `MotorCommand`
//!    (`command_seq` strictly increasing, also across restarts: it starts at
//!    the core's start time in ns).
//! 5. Publishes learner events, face cues, the belief state when it changed;
//!    saves a checkpoint when the task set changed. (The heartbeat, when
//!    due, is published first of all, so motor sees the core alive before
//!    its first command.)
//!
//! # Examples
//!
//! ```
//! use sge_core::{Core, CoreOptions, Inputs};
//! use sge_ipc::TestPrefix;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-core-doc", t.config())?;
//! let inputs = Inputs::create(&node)?;
//! let mut core = Core::new(&node, CoreOptions::paper_box()?)?;
//! core.step(&inputs, sge_ipc::now_ns());
//! assert_eq!(core.counters().heartbeats, 1); // the first step beats at once
//! let summary = core.finish();
//! assert_eq!(summary.tasks, 0);
//! # Ok(())
//! # }
//! ```

use std::path::{Path, PathBuf};
use std::time::Duration;

use sge_hal::puzzle_box::BoxSpec;
use sge_ipc::{topic, IpcNode, PublishError, Publisher, Subscriber, SubscriberOpenError};
use sge_learner::checkpoint::{CheckpointLoadError, TaskCheckpoint};
use sge_learner::learner::LearnerNewError;
use sge_learner::{ActionSpec, Behavior, EventKind, Learner, LearnerConfig, PerceptReading};
use sge_types::learner::NO_TASK;
use sge_types::{
    BeliefState, CameraDetections, FaceCue, Heartbeat, LearnerEvent as WireEvent, LearnerEventKind,
    MocapFrame, MotorCommand, MotorState, MotorStatus, SoundLevel, Utterance,
};

use crate::perception::{recycle, Observations, Perception, PerceptionLoadError, PerceptionStats};
use crate::wire::{self, fit};

/// How the core is set up.
#[derive(Debug, Clone)]
pub struct CoreOptions {
    /// The box whose actions the robot has (action name + object acted on).
    pub box_spec: BoxSpec,
    /// Observations → percept readings.
    pub perception: Perception,
    /// The learner's parameters.
    pub learner_config: LearnerConfig,
    /// The learner's seed.
    pub seed: u64,
    /// Where task checkpoints are kept (restored at start if present);
    /// `None`: no checkpoints.
    pub checkpoint: Option<PathBuf>,
    /// The `source_id` in every header the core publishes.
    pub source_id: u32,
    /// Heartbeat period.
    pub heartbeat_period: Duration,
    /// After `Completed`, how long to keep perceiving before the experience
    /// is learned (the sensor path may deliver the result a little later).
    pub settle: Duration,
}

impl CoreOptions {
    /// The paper box with the shipped perception, default learner, seed 1,
    /// no checkpoint, heartbeat every 100 ms, 200 ms settle time (the camera
    /// runs at 10 Hz: its view of a result can take 100 ms and more).
    ///
    /// # Errors
    /// [`PerceptionLoadError`] if the shipped perception file is broken (a
    /// test guards against it).
    pub fn paper_box() -> Result<Self, PerceptionLoadError> {
        Ok(Self {
            box_spec: BoxSpec::paper(),
            perception: Perception::puzzle_box()?,
            learner_config: LearnerConfig::default(),
            seed: 1,
            checkpoint: None,
            source_id: 0,
            heartbeat_period: Duration::from_millis(100),
            settle: Duration::from_millis(200),
        })
    }
}

/// The core's subscribers. Separate from [`Core`] so that a WaitSet can hold
/// their listeners while the core is borrowed mutably.
#[derive(Debug)]
pub struct Inputs {
    /// `sge/mocap/frame`.
    pub mocap: Subscriber<MocapFrame>,
    /// `sge/camera/detections`.
    pub detections: Subscriber<CameraDetections>,
    /// `sge/sim/sound`.
    pub sound: Subscriber<SoundLevel>,
    /// `sge/speech/utterance`.
    pub utterance: Subscriber<Utterance>,
    /// `sge/motor/status`.
    pub status: Subscriber<MotorStatus>,
}

impl Inputs {
    /// Subscribes to every input topic.
    ///
    /// # Errors
    /// [`SubscriberOpenError`].
    pub fn create(node: &IpcNode) -> Result<Self, SubscriberOpenError> {
        Ok(Self {
            mocap: Subscriber::create(node, &topic::MOCAP_FRAME)?,
            detections: Subscriber::create(node, &topic::CAMERA_DETECTIONS)?,
            sound: Subscriber::create(node, &topic::SIM_SOUND)?,
            utterance: Subscriber::create(node, &topic::SPEECH_UTTERANCE)?,
            status: Subscriber::create(node, &topic::MOTOR_STATUS)?,
        })
    }
}

struct Outputs {
    command: Publisher<MotorCommand>,
    belief: Publisher<BeliefState>,
    cue: Publisher<FaceCue>,
    event: Publisher<WireEvent>,
    heartbeat: Publisher<Heartbeat>,
}

/// Setting up the core failed.
#[derive(Debug, thiserror::Error)]
pub enum CoreSetupError {
    /// A publisher could not be created.
    #[error(transparent)]
    Publisher(#[from] sge_ipc::PublisherOpenError),
    /// The learner refused the configuration or the actions.
    #[error("cannot create the learner: {0}")]
    Learner(#[from] LearnerNewError),
}

/// What the core counted; logged at exit.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CoreCounters {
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
    /// Percept reading sets fed to the learner.
    pub perceptions: u64,
    /// Commands published.
    pub commands_sent: u64,
    /// Actions completed (experiences learned).
    pub actions_completed: u64,
    /// Actions failed (rejected, stopped, timed out).
    pub actions_failed: u64,
    /// Commands that got no final status in time.
    pub command_timeouts: u64,
    /// Belief states published.
    pub belief_states: u64,
    /// Learner events published.
    pub events: u64,
    /// Face cues published.
    pub cues: u64,
    /// Heartbeats published.
    pub heartbeats: u64,
    /// Publishing failed.
    pub publish_errors: u64,
    /// Checkpoints saved.
    pub checkpoints_saved: u64,
    /// Checkpoint saves that failed.
    pub checkpoint_errors: u64,
    /// Beliefs or percepts that did not fit `sge/belief/state`.
    pub snapshot_overflow: u64,
}

/// The end of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CoreSummary {
    /// Counters.
    pub counters: CoreCounters,
    /// Perception's counters.
    pub perception: PerceptionStats,
    /// Tasks at exit.
    pub tasks: usize,
    /// Tasks restored from the checkpoint at start.
    pub restored_tasks: usize,
}

/// At most one warning per second per kind; the others are counted and
/// reported with the next warning.
#[derive(Debug, Clone, Copy, Default)]
struct RateLimit {
    next_ns: u64,
    suppressed: u64,
}

impl RateLimit {
    fn allow(&mut self, now_ns: u64) -> Option<u64> {
        if now_ns >= self.next_ns {
            self.next_ns = now_ns.saturating_add(1_000_000_000);
            let s = self.suppressed;
            self.suppressed = 0;
            Some(s)
        } else {
            self.suppressed += 1;
            None
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Sent,
    Settling { until_ns: u64 },
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    seq: u64,
    give_up_ns: u64,
    phase: Phase,
}

/// The core: the learner, its perception, its publishers and its state.
pub struct Core {
    learner: Learner,
    perception: Perception,
    obs: Observations,
    readings: Vec<PerceptReading<'static>>,
    event_buf: Vec<sge_learner::LearnerEvent>,
    outputs: Outputs,
    belief: Box<BeliefState>,
    start_ns: u64,
    next_command_seq: u64,
    pending: Option<Pending>,
    behavior: Option<Behavior>,
    /// The learner state last published on `sge/belief/state`.
    published_state: Option<sge_learner::state::StateId>,
    next_heartbeat_ns: u64,
    heartbeat_seq: u64,
    heartbeat_period_ns: u64,
    settle_ns: u64,
    checkpoint: Option<PathBuf>,
    checkpoint_dirty: bool,
    restored_tasks: usize,
    counters: CoreCounters,
    perception_stats: PerceptionStats,
    warn_input: RateLimit,
    warn_publish: RateLimit,
}

impl core::fmt::Debug for Core {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Core")
            .field("tasks", &self.learner.tasks().len())
            .field("pending", &self.pending)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

fn learner_actions(spec: &BoxSpec) -> Vec<ActionSpec> {
    spec.actions()
        .iter()
        .map(|a| ActionSpec::new(&a.name, Some(&a.object)))
        .collect()
}

/// Moves an unreadable checkpoint aside (so the next save does not destroy
/// it) and returns the new name.
fn move_aside(path: &Path) -> Option<PathBuf> {
    let aside = path.with_extension(format!("corrupt-{}", sge_ipc::now_ns()));
    std::fs::rename(path, &aside).ok().map(|_| aside)
}

impl Core {
    /// A core with its publishers; restores the checkpoint if one exists.
    ///
    /// # Errors
    /// [`CoreSetupError`] if a publisher or the learner cannot be created.
    /// An unreadable checkpoint is not an error: it is logged and moved
    /// aside, and the core starts without tasks.
    pub fn new(node: &IpcNode, opts: CoreOptions) -> Result<Self, CoreSetupError> {
        let sid = opts.source_id;
        let outputs = Outputs {
            command: Publisher::create(node, &topic::MOTOR_COMMAND, sid)?,
            belief: Publisher::create(node, &topic::BELIEF_STATE, sid)?,
            cue: Publisher::create(node, &topic::FACE_CUE, sid)?,
            event: Publisher::create(node, &topic::LEARNER_EVENT, sid)?,
            heartbeat: Publisher::create(node, &topic::CORE_HEARTBEAT, sid)?,
        };
        let mut learner = Learner::new(
            opts.learner_config,
            learner_actions(&opts.box_spec),
            opts.seed,
        )?;
        let mut restored_tasks = 0;
        if let Some(path) = &opts.checkpoint {
            match TaskCheckpoint::load(path).and_then(|c| learner.import_tasks(c)) {
                Ok(n) => {
                    restored_tasks = n;
                    tracing::info!(path = %path.display(), tasks = n, "restored checkpoint");
                }
                Err(CheckpointLoadError::Io { source, .. })
                    if source.kind() == std::io::ErrorKind::NotFound =>
                {
                    tracing::info!(path = %path.display(), "no checkpoint yet; starting without tasks");
                }
                Err(e) => {
                    let aside = move_aside(path);
                    tracing::error!(
                        path = %path.display(),
                        moved_to = ?aside,
                        error = %e,
                        "cannot restore the checkpoint; starting without tasks"
                    );
                }
            }
        }
        let start_ns = sge_ipc::now_ns();
        Ok(Self {
            learner,
            perception: opts.perception,
            obs: Observations::default(),
            readings: Vec::with_capacity(64),
            event_buf: Vec::with_capacity(16),
            outputs,
            belief: Box::new(BeliefState::EMPTY),
            start_ns,
            // Strictly above any earlier core's numbers on this machine.
            next_command_seq: start_ns,
            pending: None,
            behavior: None,
            published_state: None,
            next_heartbeat_ns: start_ns,
            heartbeat_seq: 0,
            heartbeat_period_ns: duration_ns(opts.heartbeat_period).max(1),
            settle_ns: duration_ns(opts.settle),
            checkpoint: opts.checkpoint,
            checkpoint_dirty: false,
            restored_tasks,
            counters: CoreCounters::default(),
            perception_stats: PerceptionStats::default(),
            warn_input: RateLimit::default(),
            warn_publish: RateLimit::default(),
        })
    }

    /// The learner.
    pub fn learner(&self) -> &Learner {
        &self.learner
    }

    /// The counters so far.
    pub fn counters(&self) -> &CoreCounters {
        &self.counters
    }

    /// Perception's counters so far.
    pub fn perception_stats(&self) -> &PerceptionStats {
        &self.perception_stats
    }

    /// Tasks restored from the checkpoint at start.
    pub fn restored_tasks(&self) -> usize {
        self.restored_tasks
    }

    /// The command in flight, if any.
    pub fn pending_command(&self) -> Option<u64> {
        self.pending.map(|p| p.seq)
    }

    /// Learner time: monotonic seconds since the core started.
    fn learner_time(&self, now_ns: u64) -> f64 {
        now_ns.saturating_sub(self.start_ns) as f64 * 1e-9
    }

    /// Learner time back on the monotonic clock, ns.
    fn clock_ns(&self, t: f64) -> u64 {
        if t.is_finite() && t > 0.0 {
            self.start_ns.saturating_add((t * 1e9) as u64)
        } else {
            self.start_ns
        }
    }

    /// One step at `now_ns` (see the module docs). Never panics on input.
    pub fn step(&mut self, inputs: &Inputs, now_ns: u64) {
        self.counters.steps += 1;
        let t = self.learner_time(now_ns);
        // First, so that motor has seen a live heartbeat before the first
        // command. A wake by the heartbeat interval may come a hair early.
        let slack = self.heartbeat_period_ns / 10;
        if now_ns.saturating_add(slack) >= self.next_heartbeat_ns {
            self.beat(now_ns);
        }
        if self.drain_sensors(inputs, now_ns) {
            self.perceive(now_ns);
        }
        self.hear(inputs, now_ns);
        self.read_status(inputs, now_ns);
        self.finish_settled(now_ns);
        self.check_timeout(now_ns);
        if let Some(d) = self.learner.advance(t) {
            self.behavior = Some(d.behavior);
            self.send_command(d.action, now_ns);
        }
        self.publish_events(now_ns);
        self.publish_belief_state(now_ns);
        if self.checkpoint_dirty {
            self.save_checkpoint();
        }
    }

    fn drain_sensors(&mut self, inputs: &Inputs, now_ns: u64) -> bool {
        let mut any = false;
        let obs = &mut self.obs;
        let c = &mut self.counters;
        let r = inputs.mocap.drain(|h, f| {
            obs.set_mocap(f, now_ns, h.born_at_ns);
            c.mocap_frames += 1;
            any = true;
        });
        let r2 = inputs.detections.drain(|h, d| {
            obs.set_detections(d, now_ns, h.born_at_ns);
            c.detection_samples += 1;
            any = true;
        });
        let r3 = inputs.sound.drain(|h, s| {
            obs.set_sound(s, now_ns, h.born_at_ns);
            c.sound_samples += 1;
            any = true;
        });
        for (name, r) in [
            (inputs.mocap.name(), r),
            (inputs.detections.name(), r2),
            (inputs.sound.name(), r3),
        ] {
            if let Err(e) = r {
                if let Some(s) = self.warn_input.allow(now_ns) {
                    tracing::warn!(topic = name, error = ?e, suppressed = s, "receive failed");
                }
            }
        }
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

    fn hear(&mut self, inputs: &Inputs, now_ns: u64) {
        let t = self.learner_time(now_ns);
        let learner = &mut self.learner;
        let c = &mut self.counters;
        let warn = &mut self.warn_input;
        let r = inputs.utterance.drain(|_, u| match wire::scaffold_of(u) {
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
        });
        if let Err(e) = r {
            if let Some(s) = self.warn_input.allow(now_ns) {
                tracing::warn!(error = ?e, suppressed = s, "receive utterance failed");
            }
        }
    }

    fn read_status(&mut self, inputs: &Inputs, now_ns: u64) {
        // Statuses are few; handled one by one after the drain.
        let mut finished: Option<(u64, MotorState)> = None;
        let pending = self.pending;
        let c = &mut self.counters;
        let warn = &mut self.warn_input;
        let r = inputs.status.drain(|_, s| {
            c.statuses += 1;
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
            match pending {
                Some(p) if p.seq == s.command_seq => {
                    if matches!(
                        state,
                        MotorState::Completed | MotorState::Rejected | MotorState::Stopped
                    ) && finished.is_none()
                    {
                        finished = Some((s.command_seq, state));
                        if state != MotorState::Completed {
                            tracing::info!(
                                seq = s.command_seq,
                                state = state.name(),
                                reason = ?s.reject_reason(),
                                "command not completed"
                            );
                        }
                    }
                }
                _ => c.foreign_statuses += 1,
            }
        });
        if let Err(e) = r {
            if let Some(s) = self.warn_input.allow(now_ns) {
                tracing::warn!(error = ?e, suppressed = s, "receive status failed");
            }
        }
        match finished {
            Some((_, MotorState::Completed)) => {
                if let Some(p) = &mut self.pending {
                    if p.phase == Phase::Sent {
                        p.phase = Phase::Settling {
                            until_ns: now_ns.saturating_add(self.settle_ns),
                        };
                    }
                }
            }
            Some(_) => self.fail_pending(now_ns),
            None => {}
        }
    }

    fn finish_settled(&mut self, now_ns: u64) {
        let Some(p) = self.pending else { return };
        if let Phase::Settling { until_ns } = p.phase {
            if now_ns >= until_ns {
                self.pending = None;
                self.perceive(now_ns);
                self.learner.action_completed(self.learner_time(now_ns));
                self.counters.actions_completed += 1;
            }
        }
    }

    fn check_timeout(&mut self, now_ns: u64) {
        if let Some(p) = self.pending {
            if p.phase == Phase::Sent && now_ns > p.give_up_ns {
                self.counters.command_timeouts += 1;
                tracing::warn!(seq = p.seq, "no final motor status in time; action failed");
                self.fail_pending(now_ns);
            }
        }
    }

    fn fail_pending(&mut self, now_ns: u64) {
        if self.pending.take().is_some() {
            self.learner.action_failed(self.learner_time(now_ns));
            self.counters.actions_failed += 1;
        }
    }

    fn send_command(&mut self, action: usize, now_ns: u64) {
        let Some(spec) = self.learner.actions().get(action) else {
            return;
        };
        let duration_ns = (self.learner.config().action_seconds * 1e9) as u64;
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
        match self.outputs.command.send_copy(command, born) {
            Ok(_) | Err(PublishError::Notify { .. }) => {
                self.counters.commands_sent += 1;
                self.pending = Some(Pending {
                    seq,
                    give_up_ns: command.deadline_ns.saturating_add(duration_ns),
                    phase: Phase::Sent,
                });
                tracing::debug!(seq, action = %spec.name, "command sent");
            }
            Err(e) => {
                self.publish_failed("sge/motor/command", &e, now_ns);
                // The learner thinks it acts: tell it the action failed.
                self.learner.action_failed(self.learner_time(now_ns));
                self.counters.actions_failed += 1;
            }
        }
    }

    fn publish_failed(&mut self, topic: &str, e: &PublishError, now_ns: u64) {
        self.counters.publish_errors += 1;
        if let Some(s) = self.warn_publish.allow(now_ns) {
            tracing::warn!(topic, error = %e, suppressed = s, "publish failed");
        }
    }

    fn publish_events(&mut self, now_ns: u64) {
        let born = self.obs.newest_born_ns().max(1);
        let mut events = std::mem::take(&mut self.event_buf);
        events.extend(self.learner.drain_events());
        if events.is_empty() {
            self.event_buf = events;
            return;
        }
        let (novelty, mastery) = self.learner.drives();
        let task_count = self.learner.tasks().len() as u32;
        for e in events.drain(..) {
            let base = WireEvent {
                at_ns: self.clock_ns(e.at),
                novelty: novelty as f32,
                mastery: mastery as f32,
                task_count,
                behavior: wire::behavior(self.behavior).into(),
                ..WireEvent::EMPTY
            };
            let out = match &e.kind {
                EventKind::Cue(cue) => {
                    let face = FaceCue::new(
                        wire::cue(cue.kind),
                        cue.target.as_deref().map(fit).unwrap_or_default(),
                        (cue.duration_s * 1000.0).clamp(0.0, u32::MAX as f64) as u32,
                        self.clock_ns(cue.at),
                    );
                    match self.outputs.cue.send_copy(face, born) {
                        Ok(_) | Err(PublishError::Notify { .. }) => self.counters.cues += 1,
                        Err(err) => self.publish_failed("sge/face/cue", &err, now_ns),
                    }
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
                    self.behavior = Some(*behavior);
                    Some(WireEvent {
                        kind: LearnerEventKind::BehaviorSelected.into(),
                        behavior: wire::behavior(Some(*behavior)).into(),
                        task_id: wire::task_id(self.learner.executing()),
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
                        .learner
                        .actions()
                        .get(*action)
                        .map(|a| fit(&a.name))
                        .unwrap_or_default(),
                    task_id: self.learner.executing().map_or(NO_TASK, |t| t.0),
                    ..base
                }),
                _ => None,
            };
            if let Some(ev) = out {
                match self.outputs.event.send_copy(ev, born) {
                    Ok(_) | Err(PublishError::Notify { .. }) => self.counters.events += 1,
                    Err(err) => self.publish_failed("sge/learner/event", &err, now_ns),
                }
            }
        }
        self.event_buf = events;
    }

    fn publish_belief_state(&mut self, now_ns: u64) {
        // The learner interns its state by value (R1.4) and has just been
        // advanced to now: an unchanged id means an unchanged snapshot, so
        // the 8 KB snapshot is only built when there is something to send.
        let state = self.learner.current_state();
        if self.published_state == Some(state) {
            return;
        }
        let t = self.learner_time(now_ns);
        let stats = wire::snapshot(&self.learner, t, &mut self.belief);
        self.counters.snapshot_overflow +=
            u64::from(stats.beliefs_dropped) + u64::from(stats.percepts_dropped);
        let born = self.obs.newest_born_ns().max(1);
        let snapshot: &BeliefState = &self.belief;
        match self
            .outputs
            .belief
            .send_with(born, |out: &mut BeliefState| *out = *snapshot)
        {
            Ok(_) | Err(PublishError::Notify { .. }) => {
                self.counters.belief_states += 1;
                self.published_state = Some(state);
            }
            Err(e) => self.publish_failed("sge/belief/state", &e, now_ns),
        }
    }

    fn beat(&mut self, now_ns: u64) {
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

    fn save_checkpoint(&mut self) {
        self.checkpoint_dirty = false;
        let Some(path) = &self.checkpoint else { return };
        match self.learner.export_tasks().save_atomic(path) {
            Ok(()) => {
                self.counters.checkpoints_saved += 1;
                tracing::debug!(path = %path.display(), tasks = self.learner.tasks().len(), "checkpoint saved");
            }
            Err(e) => {
                self.counters.checkpoint_errors += 1;
                tracing::error!(path = %path.display(), error = %e, "checkpoint not saved");
            }
        }
    }

    /// Ends the run: saves a last checkpoint if the task set changed since
    /// the last save, logs the summary, and returns it.
    pub fn finish(mut self) -> CoreSummary {
        if self.checkpoint_dirty {
            self.save_checkpoint();
        }
        let summary = CoreSummary {
            counters: self.counters,
            perception: self.perception_stats,
            tasks: self.learner.tasks().len(),
            restored_tasks: self.restored_tasks,
        };
        tracing::info!(
            tasks = summary.tasks,
            restored = summary.restored_tasks,
            counters = ?summary.counters,
            perception = ?summary.perception,
            "sge-core summary"
        );
        summary
    }
}

fn duration_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}
