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

mod checkpoint;
mod command;
mod counters;
mod io;
mod options;
mod publish;

pub use self::checkpoint::{CheckpointStatus, RetryPolicy};
use std::path::PathBuf;
use std::time::Duration;

use sge_ipc::{IpcNode, SetupError};
use sge_learner::learner::LearnerNewError;
use sge_learner::{Behavior, Learner, PerceptReading};

use crate::perception::{recycle, Observations, Perception, PerceptionStats};
use crate::wire;

use self::command::Pending;
use self::counters::RateLimit;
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
}
sge_ipc::setup_error_conversions!(CoreSetupError);

/// The core: the learner, its perception, its publishers and its state.
pub struct Core {
    learner: Learner,
    perception: Perception,
    obs: Observations,
    readings: Vec<PerceptReading<'static>>,
    event_buf: Vec<sge_learner::LearnerEvent>,
    outputs: Outputs,
    start_ns: u64,
    next_command_seq: u64,
    pending: Option<Pending>,
    foreign_busy: Option<command::ForeignBusy>,
    behavior: Option<Behavior>,
    /// The learner state last published on `sge/belief/state`.
    published_state: Option<sge_learner::state::StateId>,
    next_heartbeat_ns: u64,
    heartbeat_seq: u64,
    heartbeat_period_ns: u64,
    settle_ns: u64,
    checkpoint: Option<PathBuf>,
    checkpoint_dirty: bool,
    checkpoint_writer: Option<checkpoint::CheckpointWriter>,
    checkpoint_refused: Option<PathBuf>,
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

impl Core {
    /// A core with its publishers; restores the checkpoint if one exists.
    ///
    /// # Errors
    /// [`CoreSetupError`] if a publisher or the learner cannot be created.
    /// An unreadable checkpoint is not an error: it is logged and moved
    /// aside, and the core starts without tasks.
    pub fn new(node: &IpcNode, opts: CoreOptions) -> Result<Self, CoreSetupError> {
        let outputs = Outputs::create(node, opts.source_id)?;
        let mut learner = Learner::new(
            opts.learner_config,
            sge_sim::glue::actions(&opts.box_spec),
            opts.seed,
        )?;
        let restored = opts
            .checkpoint
            .as_deref()
            .map(|path| checkpoint::restore(&mut learner, path));
        let (restored_tasks, checkpoint_refused) = match restored {
            Some(checkpoint::Restored::Tasks(n)) => (n, None),
            Some(checkpoint::Restored::Refused(aside)) => (0, Some(aside.unwrap_or_default())),
            None => (0, None),
        };
        let checkpoint_writer = opts
            .checkpoint
            .clone()
            .map(|p| checkpoint::CheckpointWriter::spawn(p, opts.checkpoint_retry))
            .transpose()
            .map_err(CoreSetupError::Writer)?;
        let start_ns = sge_ipc::now_ns();
        Ok(Self {
            learner,
            perception: opts.perception,
            obs: Observations::default(),
            readings: Vec::with_capacity(64),
            event_buf: Vec::with_capacity(16),
            outputs,
            start_ns,
            // Strictly above any earlier core's numbers on this machine.
            next_command_seq: start_ns,
            pending: None,
            foreign_busy: None,
            behavior: None,
            published_state: None,
            next_heartbeat_ns: start_ns,
            heartbeat_seq: 0,
            heartbeat_period_ns: duration_ns(opts.heartbeat_period).max(1),
            settle_ns: duration_ns(opts.settle),
            checkpoint: opts.checkpoint,
            checkpoint_dirty: false,
            checkpoint_writer,
            checkpoint_refused,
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

    /// Ends the run: saves a last checkpoint if the task set changed since
    /// the last save, logs the summary, and returns it.
    pub fn finish(mut self) -> CoreSummary {
        let ckpt = self.finish_checkpoint();
        let summary = CoreSummary {
            checkpoint: ckpt,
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
