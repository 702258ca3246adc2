//! The motor topics: [`MotorCommand`] (service `sge/motor/command`, core →
//! motor) and [`MotorStatus`] (service `sge/motor/status`, motor → core).
//!
//! Motor validates every command (known action, deadline not passed, sequence
//! number newer than the last one) and answers each with statuses carrying the
//! same `command_seq`: `Accepted` or `Rejected`, then `Executing`, then
//! `Completed` or `Stopped`. Both user headers are
//! [`SampleHeader`](crate::SampleHeader)s.
//!
//! # Examples
//!
//! ```
//! use sge_types::{FixedStr, MotorCommand, MotorState, MotorStatus, RejectReason};
//!
//! let now = 10_000_000_000;
//! let command = MotorCommand {
//!     command_seq: 42,
//!     issued_at_ns: now,
//!     deadline_ns: now + 100_000_000,     // start within 100 ms or reject
//!     duration_ns: 3_000_000_000,         // R7.5: 3 s per action
//!     action: FixedStr::new("Button-Press").unwrap(),
//!     target_object: FixedStr::new("button").unwrap(),
//! };
//!
//! let status = MotorStatus {
//!     command_seq: command.command_seq,
//!     state: MotorState::Rejected.into(),
//!     reject_reason: RejectReason::DeadlinePassed.into(),
//!     action: command.action,
//!     ..MotorStatus::EMPTY
//! };
//! assert_eq!(status.state(), Ok(MotorState::Rejected));
//! assert_eq!(status.reject_reason(), Ok(RejectReason::DeadlinePassed));
//! ```

use crate::wire_enum::wire_enum;
use crate::{FixedStr, ZeroCopySend};

wire_enum! {
    /// Where a command is in its life (the `state` byte of [`MotorStatus`]).
    pub enum MotorState, error UnknownMotorState {
        /// Validated and queued; execution starts next.
        Accepted = 0,
        /// The manipulator is executing the action.
        Executing = 1,
        /// The action finished normally (`finished_at_ns` is set).
        Completed = 2,
        /// Refused before execution; `reject_reason` says why.
        Rejected = 3,
        /// Interrupted during execution (robot stopped); `reject_reason` says
        /// why.
        Stopped = 4,
    }
}

wire_enum! {
    /// Why a command was rejected or stopped (the `reject_reason` byte of
    /// [`MotorStatus`]).
    pub enum RejectReason, error UnknownRejectReason {
        /// Not rejected (states `Accepted`, `Executing`, `Completed`).
        None = 0,
        /// The action name is not one the manipulator knows.
        UnknownAction = 1,
        /// `command_seq` is not newer than the last command seen.
        StaleSequence = 2,
        /// `deadline_ns` had passed when the command was received.
        DeadlinePassed = 3,
        /// Another command is still executing.
        Busy = 4,
        /// Emergency stop engaged.
        EmergencyStop = 5,
        /// The core's heartbeat stopped arriving (robot stopped).
        HeartbeatLost = 6,
        /// More than [`MAX_COMMANDS_PER_SECOND`] commands arrived within
        /// 1 s: refused unexecuted (a storm, or a foreign publisher).
        RateLimited = 7,
    }
}

/// The most commands a second a core sends and a motor accepts (over any
/// 1 s window): the core holds a decision that would pass it, the motor
/// refuses a command over it as [`RejectReason::RateLimited`]. Actions take
/// seconds (R7.5), so only a storm reaches it: a device that refuses every
/// command, or a foreign publisher.
pub const MAX_COMMANDS_PER_SECOND: u32 = 5;

/// A request to perform one primitive action.
///
/// Layout (size 88, align 8): `command_seq` @0, `issued_at_ns` @8,
/// `deadline_ns` @16, `duration_ns` @24, `action` @32, `target_object` @64.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
#[type_name("sge::MotorCommand")]
#[repr(C)]
pub struct MotorCommand {
    /// Strictly increasing per core instance; motor rejects a command whose
    /// `command_seq` is not newer than the last.
    pub command_seq: u64,
    /// `CLOCK_MONOTONIC` ns when the core decided on the action.
    pub issued_at_ns: u64,
    /// `CLOCK_MONOTONIC` ns after which the command must not be started.
    pub deadline_ns: u64,
    /// Intended duration of the action in ns (the learner's `action_seconds`).
    pub duration_ns: u64,
    /// Action name, e.g. "Button-Press", "Slider-Left" (R10.1).
    pub action: FixedStr<32>,
    /// Name of the object acted on (e.g. "button"), empty if implied.
    pub target_object: FixedStr<24>,
}

impl MotorCommand {
    /// All fields zero or empty.
    pub const EMPTY: Self = Self {
        command_seq: 0,
        issued_at_ns: 0,
        deadline_ns: 0,
        duration_ns: 0,
        action: FixedStr::EMPTY,
        target_object: FixedStr::EMPTY,
    };
}

/// The state of one command, as reported by motor.
///
/// Layout (size 64, align 8): `command_seq` @0, `started_at_ns` @8,
/// `finished_at_ns` @16, `state` @24, `reject_reason` @25, `_pad` @26,
/// `command_run_id` @28, `action` @32.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
#[type_name("sge::MotorStatus")]
#[repr(C)]
pub struct MotorStatus {
    /// `command_seq` of the command this status is about.
    pub command_seq: u64,
    /// `CLOCK_MONOTONIC` ns when execution started; 0 if it never started.
    pub started_at_ns: u64,
    /// `CLOCK_MONOTONIC` ns when execution ended (completed, stopped) or the
    /// command was rejected; 0 while not finished.
    pub finished_at_ns: u64,
    /// A [`MotorState`] wire value; read it with [`MotorStatus::state`].
    pub state: u8,
    /// A [`RejectReason`] wire value; read it with
    /// [`MotorStatus::reject_reason`].
    pub reject_reason: u8,
    /// Always 0; makes the padding explicit.
    pub _pad: [u8; 2],
    /// The `run_id` of the command this status answers (from the command's
    /// [`SampleHeader`](crate::SampleHeader)): a core counts only the
    /// statuses of its own commands.
    pub command_run_id: u32,
    /// Action name of the command (copied from it).
    pub action: FixedStr<32>,
}

impl MotorStatus {
    /// Command 0, `Accepted`, no reason, no times.
    pub const EMPTY: Self = Self {
        command_seq: 0,
        started_at_ns: 0,
        finished_at_ns: 0,
        state: MotorState::Accepted.as_u8(),
        reject_reason: RejectReason::None.as_u8(),
        _pad: [0; 2],
        command_run_id: 0,
        action: FixedStr::EMPTY,
    };

    /// The state, validated.
    ///
    /// # Errors
    /// [`UnknownMotorState`] if `state` is not a known value.
    pub fn state(&self) -> Result<MotorState, UnknownMotorState> {
        MotorState::try_from(self.state)
    }

    /// The reject reason, validated.
    ///
    /// # Errors
    /// [`UnknownRejectReason`] if `reject_reason` is not a known value.
    pub fn reject_reason(&self) -> Result<RejectReason, UnknownRejectReason> {
        RejectReason::try_from(self.reject_reason)
    }
}

const _: () = assert!(size_of::<MotorCommand>() == 88 && align_of::<MotorCommand>() == 8);
const _: () = assert!(size_of::<MotorStatus>() == 64 && align_of::<MotorStatus>() == 8);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enums_round_trip_and_reject_unknown() {
        for &s in MotorState::ALL {
            assert_eq!(MotorState::try_from(s.as_u8()), Ok(s));
        }
        for &r in RejectReason::ALL {
            assert_eq!(RejectReason::try_from(r.as_u8()), Ok(r));
        }
        for b in 0..=255u8 {
            assert_eq!(MotorState::try_from(b).is_ok(), b <= 4);
            assert_eq!(RejectReason::try_from(b).is_ok(), b <= 7);
        }
        let garbage = MotorStatus {
            state: 77,
            reject_reason: 200,
            ..MotorStatus::EMPTY
        };
        assert_eq!(garbage.state(), Err(UnknownMotorState(77)));
        assert_eq!(garbage.reject_reason(), Err(UnknownRejectReason(200)));
    }
}
