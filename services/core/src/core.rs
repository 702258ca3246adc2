//! The core's state and its one step: drain every input, update the beliefs,
//! let the learner decide, publish what changed. Everything is owned by the
//! one thread that calls [`Core::step`]; nothing is shared.
//!
//! Steps 1–4 below are [`sge_step::schedule::Schedule::step`], pure (the
//! clock is the step's argument), which `sge replay --learner` runs too; the
//! core adds the ports, the heartbeat, the publishing and the checkpoint,
//! and publishes each step's record on `sge/core/step` and the tasks it
//! changed on `sge/core/task` (when [`CoreOptions::trace`] is on), so that a
//! recording can be replayed exactly.
//!
//! A step, at `now_ns`:
//! 1. Copies the newest mocap frame, camera detections and sound level out of
//!    shared memory ([`Observations`]), and feeds the learner the readings
//!    of every fresh source ([`sge_step::perception::Perception::readings`]) into a reused buffer.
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

mod checkpoint;
mod counters;
mod io;
mod options;
mod publish;

pub use self::checkpoint::{CheckpointStatus, RetryPolicy};
use std::path::PathBuf;
use std::time::Duration;

use sge_ipc::{IpcNode, PublishError, SetupError};
use sge_learner::learner::LearnerNewError;
use sge_learner::Learner;
use sge_step::schedule::{CommandSink, Feed, Schedule, ScheduleOptions};
use sge_step::wire::RateLimit;
use sge_types::{
    CameraDetections, MocapFrame, MotorCommand, MotorStatus, SampleHeader, SoundLevel, Utterance,
};

use sge_step::perception::PerceptionStats;

pub use self::counters::{CoreCounters, CoreSummary};
pub use self::io::Inputs;
use self::io::Outputs;
pub use self::options::CoreOptions;

/// Setting up the core failed.
#[derive(Debug, thiserror::Error)]
pub enum CoreSetupError {
    /// A publisher could not be created.
    #[error(transparent)]
    Ipc(#[from] SetupError),
    /// The learner refused the configuration or the actions.
    #[error("cannot create the learner: {0}")]
    Learner(#[from] LearnerNewError),
    /// The checkpoint writer thread could not be started.
    #[error("cannot start the checkpoint writer thread: {0}")]
    Writer(std::io::Error),
    /// The checkpoint was learned with another box or learner configuration.
    #[error("checkpoint {path}: {what}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What differs (the load error's message).
        what: String,
    },
}
sge_ipc::setup_error_conversions!(CoreSetupError);

/// The core: the schedule (learner, perception, command in flight), its
/// publishers and its state.
pub struct Core {
    schedule: Schedule,
    event_buf: Vec<sge_learner::LearnerEvent>,
    outputs: Outputs,
    /// The learner state last published on `sge/belief/state`.
    published_state: Option<sge_learner::state::StateId>,
    next_heartbeat_ns: u64,
    heartbeat_seq: u64,
    heartbeat_period_ns: u64,
    checkpoint: Option<PathBuf>,
    checkpoint_dirty: bool,
    checkpoint_writer: Option<checkpoint::CheckpointWriter>,
    checkpoint_refused: Option<PathBuf>,
    /// What every checkpoint this core writes records (and restores check).
    checkpoint_context: sge_learner::checkpoint::CheckpointContext,
    restored_tasks: usize,
    trace: bool,
    counters: CoreCounters,
    warn_input: RateLimit,
    warn_publish: RateLimit,
}

impl core::fmt::Debug for Core {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Core")
            .field("tasks", &self.schedule.learner().tasks().len())
            .field("pending", &self.schedule.pending_command())
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

impl Core {
    /// A core with its publishers; restores the checkpoint if one exists.
    ///
    /// # Errors
    /// [`CoreSetupError`] if a publisher or the learner cannot be created.
    /// An unreadable checkpoint is not an error: it is logged and moved
    /// aside, and the core starts without tasks. A sound checkpoint of
    /// another box or learner configuration is [`CoreSetupError::Checkpoint`]:
    /// the core does not start on it.
    pub fn new(node: &IpcNode, opts: CoreOptions) -> Result<Self, CoreSetupError> {
        let outputs = Outputs::create(node, opts.source_id)?;
        let start_ns = sge_ipc::now_ns();
        let checkpoint_context =
            sge_step::glue::checkpoint_context(&opts.box_spec, &opts.learner_config);
        let mut schedule = Schedule::new(
            ScheduleOptions {
                box_spec: opts.box_spec,
                perception: opts.perception,
                learner_config: opts.learner_config,
                seed: opts.seed,
                settle: opts.settle,
                // The run the supervisor gave this process (0 on its own).
                run_id: sge_ipc::run_id(),
            },
            start_ns,
        )?;
        let restored = opts
            .checkpoint
            .as_deref()
            .map(|path| checkpoint::restore(schedule.learner_mut(), path, &checkpoint_context));
        let (restored_tasks, checkpoint_refused) = match restored {
            Some(checkpoint::Restored::Tasks(n)) => (n, None),
            Some(checkpoint::Restored::Refused(aside)) => (0, Some(aside.unwrap_or_default())),
            Some(checkpoint::Restored::OtherContext(what)) => {
                return Err(CoreSetupError::Checkpoint {
                    path: opts.checkpoint.clone().unwrap_or_default(),
                    what,
                })
            }
            None => (0, None),
        };
        schedule.set_restored_tasks(restored_tasks);
        let checkpoint_writer = opts
            .checkpoint
            .clone()
            .map(|p| checkpoint::CheckpointWriter::spawn(p, opts.checkpoint_retry))
            .transpose()
            .map_err(CoreSetupError::Writer)?;
        Ok(Self {
            schedule,
            event_buf: Vec::with_capacity(16),
            outputs,
            published_state: None,
            next_heartbeat_ns: start_ns,
            heartbeat_seq: 0,
            heartbeat_period_ns: duration_ns(opts.heartbeat_period).max(1),
            checkpoint: opts.checkpoint,
            checkpoint_dirty: false,
            checkpoint_writer,
            checkpoint_refused,
            checkpoint_context,
            restored_tasks,
            trace: opts.trace,
            counters: CoreCounters::default(),
            warn_input: RateLimit::default(),
            warn_publish: RateLimit::default(),
        })
    }

    /// The learner.
    pub fn learner(&self) -> &Learner {
        self.schedule.learner()
    }

    /// The schedule (learner, perception, command in flight).
    pub fn schedule(&self) -> &Schedule {
        &self.schedule
    }

    /// The counters so far.
    pub fn counters(&self) -> &CoreCounters {
        &self.counters
    }

    /// Perception's counters so far.
    pub fn perception_stats(&self) -> &PerceptionStats {
        self.schedule.perception_stats()
    }

    /// Tasks restored from the checkpoint at start.
    pub fn restored_tasks(&self) -> usize {
        self.restored_tasks
    }

    /// The command in flight, if any.
    pub fn pending_command(&self) -> Option<u64> {
        self.schedule.pending_command()
    }

    /// One step at `now_ns` (see the module docs). Never panics on input.
    pub fn step(&mut self, inputs: &Inputs, now_ns: u64) {
        // First, so that motor has seen a live heartbeat before the first
        // command. A wake by the heartbeat interval may come a hair early.
        let slack = self.heartbeat_period_ns / 10;
        if now_ns.saturating_add(slack) >= self.next_heartbeat_ns {
            self.beat(now_ns);
        }
        let mut feed = LiveFeed {
            inputs,
            warn: &mut self.warn_input,
            now_ns,
        };
        let mut sink = LiveSink {
            outputs: &mut self.outputs,
            counters: &mut self.counters,
            warn: &mut self.warn_publish,
            now_ns,
        };
        self.schedule.step(now_ns, &mut feed, &mut sink);
        self.counters.schedule = *self.schedule.counters();
        self.publish_events(now_ns);
        self.publish_belief_state(now_ns);
        self.serve_late_subscribers(now_ns);
        if self.trace {
            self.publish_trace(now_ns);
        }
        if self.checkpoint_dirty {
            self.save_checkpoint();
        }
    }

    /// Ends the run: saves a last checkpoint if the task set changed since
    /// the last save, logs the summary, and returns it.
    pub fn finish(mut self) -> CoreSummary {
        let ckpt = self.finish_checkpoint();
        let summary = CoreSummary {
            checkpoint: ckpt,
            counters: self.counters,
            perception: *self.schedule.perception_stats(),
            tasks: self.schedule.learner().tasks().len(),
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

/// The subscribers as the schedule's [`Feed`]; a failed receive is warned
/// about (rate-limited), the samples before it are used.
struct LiveFeed<'a> {
    inputs: &'a Inputs,
    warn: &'a mut RateLimit,
    now_ns: u64,
}

impl LiveFeed<'_> {
    fn check(&mut self, topic: &str, r: Result<usize, sge_ipc::iceoryx2::port::ReceiveError>) {
        if let Err(e) = r {
            if let Some(s) = self.warn.allow(self.now_ns) {
                tracing::warn!(topic, error = ?e, suppressed = s, "receive failed");
            }
        }
    }
}

impl Feed for LiveFeed<'_> {
    fn mocap(&mut self, f: &mut dyn FnMut(&SampleHeader, &MocapFrame)) {
        let r = self.inputs.mocap.drain(f);
        self.check(self.inputs.mocap.name(), r);
    }
    fn detections(&mut self, f: &mut dyn FnMut(&SampleHeader, &CameraDetections)) {
        let r = self.inputs.detections.drain(f);
        self.check(self.inputs.detections.name(), r);
    }
    fn sound(&mut self, f: &mut dyn FnMut(&SampleHeader, &SoundLevel)) {
        let r = self.inputs.sound.drain(f);
        self.check(self.inputs.sound.name(), r);
    }
    fn utterances(&mut self, f: &mut dyn FnMut(&SampleHeader, &Utterance)) {
        let r = self.inputs.utterance.drain(f);
        self.check(self.inputs.utterance.name(), r);
    }
    fn statuses(&mut self, f: &mut dyn FnMut(&SampleHeader, &MotorStatus)) {
        let r = self.inputs.status.drain(f);
        self.check(self.inputs.status.name(), r);
    }
}

/// `sge/motor/command` as the schedule's [`CommandSink`].
struct LiveSink<'a> {
    outputs: &'a mut Outputs,
    counters: &'a mut CoreCounters,
    warn: &'a mut RateLimit,
    now_ns: u64,
}

impl CommandSink for LiveSink<'_> {
    fn send(&mut self, command: &MotorCommand, born_ns: u64) -> bool {
        match self.outputs.command.send_copy(*command, born_ns) {
            Ok(_) | Err(PublishError::Notify { .. }) => true,
            Err(e) => {
                self.counters.publish_errors += 1;
                if let Some(s) = self.warn.allow(self.now_ns) {
                    tracing::warn!(topic = "sge/motor/command", error = %e, suppressed = s, "publish failed");
                }
                false
            }
        }
    }
}
