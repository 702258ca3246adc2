//! What the core counts ([`CoreCounters`]) and what a run ends with
//! ([`CoreSummary`]).

use sge_step::perception::PerceptionStats;

/// What the core counted; logged at exit.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CoreCounters {
    /// The schedule's counters: steps, inputs, commands, actions
    /// (`sge_step::schedule`, shared with `sge replay --learner`).
    pub schedule: sge_step::schedule::ScheduleCounters,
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
    /// Step records published on `sge/core/step`.
    pub trace_steps: u64,
    /// Task summaries published on `sge/core/task`.
    pub trace_tasks: u64,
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
    /// The checkpoint writer's figures at exit (`None` without a checkpoint
    /// path); `final_on_disk` false means the final task set is not saved.
    pub checkpoint: Option<super::CheckpointStatus>,
}
