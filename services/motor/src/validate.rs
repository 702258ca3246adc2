//! Command validation: every `MotorCommand` is checked before the robot
//! moves. In order: the action is known (and its name valid UTF-8), the
//! sequence number is strictly greater than the last accepted one, the
//! deadline has not passed, a core heartbeat is alive, the manipulator is
//! not busy. The first failed check is the reject reason.
//!
//! # Examples
//!
//! ```
//! use sge_motor::validate::{Checks, CommandValidator};
//! use sge_types::{FixedStr, MotorCommand, RejectReason};
//!
//! let mut v = CommandValidator::default();
//! let cmd = MotorCommand {
//!     command_seq: 5,
//!     issued_at_ns: 100,
//!     deadline_ns: 1_000,
//!     duration_ns: 300,
//!     action: FixedStr::new("Button-Press").unwrap(),
//!     ..MotorCommand::EMPTY
//! };
//! let ok = Checks { now_ns: 200, heartbeat_alive: true, busy: false };
//! assert_eq!(v.validate(&cmd, ok, |a| a == "Button-Press"), Ok("Button-Press"));
//! // The same sequence number again is stale.
//! assert_eq!(v.validate(&cmd, ok, |_| true), Err(RejectReason::StaleSequence));
//! ```

use sge_types::{MotorCommand, RejectReason};

/// The state a command is checked against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Checks {
    /// Arrival time, ns.
    pub now_ns: u64,
    /// A core heartbeat arrived within the timeout.
    pub heartbeat_alive: bool,
    /// The manipulator is executing another command.
    pub busy: bool,
}

/// Remembers the last accepted sequence number.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CommandValidator {
    last_accepted: Option<u64>,
}

impl CommandValidator {
    /// The last accepted `command_seq`.
    pub fn last_accepted(&self) -> Option<u64> {
        self.last_accepted
    }

    /// Checks `cmd`; on success records its sequence number as accepted and
    /// returns the action name.
    ///
    /// # Errors
    /// The [`RejectReason`] of the first failed check: `UnknownAction`,
    /// `StaleSequence`, `DeadlinePassed`, `HeartbeatLost`, `Busy`.
    pub fn validate<'c>(
        &mut self,
        cmd: &'c MotorCommand,
        checks: Checks,
        knows: impl Fn(&str) -> bool,
    ) -> Result<&'c str, RejectReason> {
        let action = match cmd.action.try_as_str() {
            Ok(a) if !a.is_empty() && knows(a) => a,
            _ => return Err(RejectReason::UnknownAction),
        };
        if self
            .last_accepted
            .is_some_and(|last| cmd.command_seq <= last)
        {
            return Err(RejectReason::StaleSequence);
        }
        if checks.now_ns > cmd.deadline_ns {
            return Err(RejectReason::DeadlinePassed);
        }
        if !checks.heartbeat_alive {
            return Err(RejectReason::HeartbeatLost);
        }
        if checks.busy {
            return Err(RejectReason::Busy);
        }
        self.last_accepted = Some(cmd.command_seq);
        Ok(action)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sge_types::FixedStr;

    fn cmd(seq: u64, action: &str) -> MotorCommand {
        MotorCommand {
            command_seq: seq,
            issued_at_ns: 0,
            deadline_ns: 1_000,
            duration_ns: 100,
            action: FixedStr::new(action).unwrap(),
            ..MotorCommand::EMPTY
        }
    }

    const OK: Checks = Checks {
        now_ns: 500,
        heartbeat_alive: true,
        busy: false,
    };

    fn known(a: &str) -> bool {
        a == "Slider-Left"
    }

    #[test]
    fn each_rejection_reason() {
        let mut v = CommandValidator::default();
        assert_eq!(
            v.validate(&cmd(1, "Fly"), OK, known),
            Err(RejectReason::UnknownAction)
        );
        assert_eq!(
            v.validate(&cmd(1, ""), OK, known),
            Err(RejectReason::UnknownAction)
        );
        let mut garbage = cmd(1, "Slider-Left");
        garbage.action.bytes[0] = 0xff;
        assert_eq!(
            v.validate(&garbage, OK, |_| true),
            Err(RejectReason::UnknownAction)
        );
        let late = Checks {
            now_ns: 1_001,
            ..OK
        };
        assert_eq!(
            v.validate(&cmd(1, "Slider-Left"), late, known),
            Err(RejectReason::DeadlinePassed)
        );
        // Exactly at the deadline is still in time.
        let at = Checks {
            now_ns: 1_000,
            ..OK
        };
        let no_beat = Checks {
            heartbeat_alive: false,
            ..at
        };
        assert_eq!(
            v.validate(&cmd(1, "Slider-Left"), no_beat, known),
            Err(RejectReason::HeartbeatLost)
        );
        let busy = Checks { busy: true, ..at };
        assert_eq!(
            v.validate(&cmd(1, "Slider-Left"), busy, known),
            Err(RejectReason::Busy)
        );
        // Rejections do not consume the sequence number.
        assert_eq!(v.last_accepted(), None);
        assert_eq!(
            v.validate(&cmd(1, "Slider-Left"), at, known),
            Ok("Slider-Left")
        );
        assert_eq!(v.last_accepted(), Some(1));
        assert_eq!(
            v.validate(&cmd(1, "Slider-Left"), OK, known),
            Err(RejectReason::StaleSequence)
        );
        assert_eq!(
            v.validate(&cmd(0, "Slider-Left"), OK, known),
            Err(RejectReason::StaleSequence)
        );
        assert_eq!(
            v.validate(&cmd(7, "Slider-Left"), OK, known),
            Ok("Slider-Left")
        );
    }
}
