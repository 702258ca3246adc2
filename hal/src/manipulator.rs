//! The robot's arm and hands behind one small trait, [`Manipulator`]: start
//! an action ([`Manipulator::execute`], returns at once), watch it
//! ([`Manipulator::poll`], non-blocking), and [`Manipulator::stop`] it. A
//! control loop that must also watch heartbeats and deadlines never blocks
//! inside the device.
//!
//! [`TimedManipulator`] is the simplest implementation: it knows a list of
//! action names and finishes each action after its duration on the clock the
//! caller passes in (no real time, no I/O). The motor service's simulated
//! manipulator (forwarding to the simulator over IPC) lives in the motor
//! crate, because this crate has no IPC.
//!
//! # Examples
//!
//! ```
//! use sge_hal::manipulator::{ActionRequest, Manipulator, Progress, TimedManipulator};
//!
//! let mut arm = TimedManipulator::new(["Button-Press", "Slider-Left"]);
//! assert!(arm.knows("Button-Press") && !arm.knows("Fly"));
//!
//! let ms = 1_000_000;
//! let request = ActionRequest {
//!     command_seq: 1,
//!     action: "Button-Press",
//!     target_object: Some("button"),
//!     duration_ns: 3_000 * ms,
//!     deadline_ns: 6_000 * ms,
//! };
//! arm.execute(&request, 0).unwrap();
//! assert_eq!(arm.poll(1_000 * ms), Progress::Running { command_seq: 1 });
//! assert_eq!(
//!     arm.poll(3_000 * ms),
//!     Progress::Completed { command_seq: 1, finished_at_ns: 3_000 * ms }
//! );
//! assert_eq!(arm.poll(3_001 * ms), Progress::Idle);
//!
//! // Stopping interrupts the motion at once.
//! arm.execute(&ActionRequest { command_seq: 2, ..request }, 4_000 * ms).unwrap();
//! arm.stop().unwrap();
//! assert_eq!(arm.poll(4_500 * ms), Progress::Idle);
//! ```

/// One action to perform, as the motor service validated it. Borrowed: the
/// manipulator copies what it keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ActionRequest<'a> {
    /// The command this action executes (reported back in [`Progress`]).
    pub command_seq: u64,
    /// Action name (e.g. `Button-Press`).
    pub action: &'a str,
    /// The object acted on, if named.
    pub target_object: Option<&'a str>,
    /// Intended duration, ns.
    pub duration_ns: u64,
    /// `CLOCK_MONOTONIC` ns by which the action must be finished (the motor
    /// service stops it after that).
    pub deadline_ns: u64,
}

/// What the manipulator is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// Nothing to report: no action, or the last result was already reported.
    Idle,
    /// The action of `command_seq` is in progress.
    Running {
        /// The command being executed.
        command_seq: u64,
    },
    /// The action of `command_seq` finished normally. Reported once; the
    /// manipulator is idle afterwards.
    Completed {
        /// The command that finished.
        command_seq: u64,
        /// When it finished, ns.
        finished_at_ns: u64,
    },
    /// The device gave up on the action of `command_seq` (fault, blocked
    /// motion). Reported once; the manipulator is idle afterwards.
    Failed {
        /// The command that failed.
        command_seq: u64,
        /// When it failed, ns.
        finished_at_ns: u64,
    },
}

/// Why [`Manipulator::execute`] did not start an action.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ExecuteError {
    /// The manipulator does not know this action.
    #[error("unknown action {0:?}; the manipulator knows only the box's actions")]
    UnknownAction(String),
    /// Another action is still in progress.
    #[error("busy with command {0}; wait for it to finish or stop it")]
    Busy(u64),
    /// The device refused or is unreachable.
    #[error("manipulator device error: {0}")]
    Device(String),
}

/// The action name of a stop request on the simulator's actuation topic
/// (`sge/sim/actuation`): the world cancels the executing action with that
/// `command_seq` (any, for `command_seq` 0) without applying it and answers
/// `Stopped`. Not a box action name (those have no `!`).
pub const SIM_STOP_ACTION: &str = "!stop";

/// [`Manipulator::stop`] could not confirm the stop.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("manipulator did not confirm the stop: {0}; use the emergency stop")]
pub struct StopError(pub String);

/// A robot arm (or a simulation of one) driven from a non-blocking loop.
pub trait Manipulator {
    /// `true` if the manipulator can perform `action`.
    fn knows(&self, action: &str) -> bool;

    /// Starts `request` at `now_ns` and returns at once.
    ///
    /// # Errors
    /// [`ExecuteError`]; nothing started.
    fn execute(&mut self, request: &ActionRequest<'_>, now_ns: u64) -> Result<(), ExecuteError>;

    /// The progress at `now_ns`, without blocking. A `Completed` or `Failed`
    /// is reported once.
    fn poll(&mut self, now_ns: u64) -> Progress;

    /// Stops any motion now; the current action (if any) is abandoned and
    /// not reported by [`Manipulator::poll`]. Idempotent.
    ///
    /// # Errors
    /// [`StopError`] if the device did not confirm.
    fn stop(&mut self) -> Result<(), StopError>;

    /// `true` while an action is in progress (started, not yet reported
    /// finished by `poll`, not stopped).
    fn is_busy(&self) -> bool;
}

/// A manipulator that completes every known action after its duration on the
/// caller's clock.
#[derive(Debug, Clone)]
pub struct TimedManipulator {
    actions: Vec<String>,
    current: Option<(u64, u64)>,
    stops: u64,
}

impl TimedManipulator {
    /// A manipulator that knows `actions`.
    pub fn new<I, S>(actions: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        Self {
            actions: actions.into_iter().map(Into::into).collect(),
            current: None,
            stops: 0,
        }
    }

    /// How often [`Manipulator::stop`] was called.
    pub fn stops(&self) -> u64 {
        self.stops
    }
}

impl Manipulator for TimedManipulator {
    fn knows(&self, action: &str) -> bool {
        self.actions.iter().any(|a| a == action)
    }

    fn execute(&mut self, request: &ActionRequest<'_>, now_ns: u64) -> Result<(), ExecuteError> {
        if !self.knows(request.action) {
            return Err(ExecuteError::UnknownAction(request.action.to_owned()));
        }
        if let Some((seq, _)) = self.current {
            return Err(ExecuteError::Busy(seq));
        }
        self.current = Some((
            request.command_seq,
            now_ns.saturating_add(request.duration_ns),
        ));
        Ok(())
    }

    fn poll(&mut self, now_ns: u64) -> Progress {
        match self.current {
            None => Progress::Idle,
            Some((command_seq, done_at)) if now_ns >= done_at => {
                self.current = None;
                Progress::Completed {
                    command_seq,
                    finished_at_ns: now_ns,
                }
            }
            Some((command_seq, _)) => Progress::Running { command_seq },
        }
    }

    fn stop(&mut self) -> Result<(), StopError> {
        self.current = None;
        self.stops += 1;
        Ok(())
    }

    fn is_busy(&self) -> bool {
        self.current.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn req(seq: u64, action: &str) -> ActionRequest<'_> {
        ActionRequest {
            command_seq: seq,
            action,
            target_object: None,
            duration_ns: 100,
            deadline_ns: 1_000,
        }
    }

    #[test]
    fn refuses_unknown_actions_and_a_second_action() {
        let mut m = TimedManipulator::new(["A"]);
        assert_eq!(
            m.execute(&req(1, "B"), 0),
            Err(ExecuteError::UnknownAction("B".into()))
        );
        m.execute(&req(1, "A"), 0).unwrap();
        assert!(m.is_busy());
        assert_eq!(m.execute(&req(2, "A"), 10), Err(ExecuteError::Busy(1)));
        assert_eq!(
            m.poll(100),
            Progress::Completed {
                command_seq: 1,
                finished_at_ns: 100
            }
        );
        assert!(!m.is_busy());
        m.stop().unwrap();
        assert_eq!(m.stops(), 1);
    }
}

/// The command rate ceiling of a manipulator: at most `N` commands begin
/// within any second (`sge_types::motor::MAX_COMMANDS_PER_SECOND`). The core
/// holds a decision until [`CommandCeiling::next_allowed`]; the motor
/// refuses a command that [`CommandCeiling::admit`] does not admit. Time is
/// passed in (ns); the ceiling reads no clock.
///
/// ```
/// use sge_hal::manipulator::CommandCeiling;
/// let mut c = CommandCeiling::<3>::new();
/// let ms = 1_000_000;
/// assert!(c.admit(0) && c.admit(10 * ms) && c.admit(20 * ms));
/// assert!(!c.admit(30 * ms)); // a fourth within the second
/// assert_eq!(c.next_allowed(30 * ms), 1_000 * ms);
/// assert!(c.admit(1_000 * ms));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandCeiling<const N: usize> {
    /// When the last `N` admitted commands began (the first `filled`).
    times: [u64; N],
    /// How many of `times` hold a command (at most `N`).
    filled: usize,
    /// Where the next admitted command goes: the oldest once full.
    next: usize,
}

/// The ceiling's window.
const CEILING_WINDOW_NS: u64 = 1_000_000_000;

impl<const N: usize> CommandCeiling<N> {
    /// No command yet.
    pub const fn new() -> Self {
        Self {
            times: [0; N],
            filled: 0,
            next: 0,
        }
    }

    /// The earliest time from `now_ns` at which a command may begin: `now_ns`
    /// unless `N` began within the last second.
    pub fn next_allowed(&self, now_ns: u64) -> u64 {
        if self.filled < N {
            return now_ns;
        }
        let oldest = self.times[self.next];
        if now_ns.saturating_sub(oldest) < CEILING_WINDOW_NS {
            oldest.saturating_add(CEILING_WINDOW_NS)
        } else {
            now_ns
        }
    }

    /// Records a command beginning at `now_ns` if the ceiling allows it;
    /// `false` (nothing recorded) if `N` began within the last second.
    pub fn admit(&mut self, now_ns: u64) -> bool {
        if N == 0 || self.next_allowed(now_ns) > now_ns {
            return false;
        }
        self.times[self.next] = now_ns;
        self.next = (self.next + 1) % N;
        self.filled = (self.filled + 1).min(N);
        true
    }
}

impl<const N: usize> Default for CommandCeiling<N> {
    fn default() -> Self {
        Self::new()
    }
}
