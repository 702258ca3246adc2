//! [`CoreOptions`]: how the core is set up.

use std::path::PathBuf;
use std::time::Duration;

use sge_hal::puzzle_box::BoxSpec;
use sge_learner::LearnerConfig;

use sge_step::perception::{Perception, PerceptionLoadError};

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
    /// How a failed checkpoint save is retried.
    pub checkpoint_retry: super::RetryPolicy,
    /// The `source_id` in every header the core publishes.
    pub source_id: u32,
    /// Heartbeat period.
    pub heartbeat_period: Duration,
    /// After `Completed`, how long to keep perceiving before the experience
    /// is learned (the sensor path may deliver the result a little later).
    pub settle: Duration,
    /// Publish the trace (`sge/core/step` every step, `sge/core/task` for
    /// every changed task) for `sge replay --learner`. Off for busy-polling
    /// (a record per spin would flood the topic).
    pub trace: bool,
}

impl CoreOptions {
    /// The paper box with the shipped perception, default learner, seed 1,
    /// no checkpoint, heartbeat every 100 ms, 200 ms settle time (the camera
    /// runs at 10 Hz: its view of a result can take 100 ms and more), the
    /// trace on.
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
            checkpoint_retry: super::RetryPolicy::default(),
            source_id: 0,
            heartbeat_period: Duration::from_millis(100),
            settle: Duration::from_millis(200),
            trace: true,
        })
    }
}
