//! What the core counts ([`CoreCounters`]) and what a run ends with
//! ([`CoreSummary`]).

use crate::perception::PerceptionStats;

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
    /// Commands the motor refused `Busy` (sent again after a backoff; not
    /// failed actions).
    pub busy_refusals: u64,
    /// Decisions held because the motor was busy with another core's
    /// command.
    pub commands_held: u64,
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

impl CoreCounters {
    /// Takes the schedule's counters (steps, inputs, commands, actions).
    pub(super) fn absorb(&mut self, s: &sge_sim::schedule::ScheduleCounters) {
        self.steps = s.steps;
        self.mocap_frames = s.mocap_frames;
        self.detection_samples = s.detection_samples;
        self.sound_samples = s.sound_samples;
        self.utterances = s.utterances;
        self.bad_utterances = s.bad_utterances;
        self.statuses = s.statuses;
        self.bad_statuses = s.bad_statuses;
        self.foreign_statuses = s.foreign_statuses;
        self.perceptions = s.perceptions;
        self.commands_sent = s.commands_sent;
        self.actions_completed = s.actions_completed;
        self.actions_failed = s.actions_failed;
        self.command_timeouts = s.command_timeouts;
        self.busy_refusals = s.busy_refusals;
        self.commands_held = s.commands_held;
    }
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
