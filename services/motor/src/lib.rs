//! `sge-motor`: validates every `sge/motor/command`, executes it through the
//! manipulator HAL ([`sge_hal::manipulator::Manipulator`]), reports
//! `sge/motor/status`, renders `sge/face/cue` through the face HAL
//! ([`sge_hal::face::Face`]), and stops the robot when an execution passes
//! its deadline or the core's heartbeat stops.
//!
//! - [`validate`]: the checks and their reject reasons (pure).
//! - [`motor`]: the state machine, [`Motor::step`].
//! - [`sim`]: the simulated manipulator (forwards to `sge/sim/actuation`,
//!   completes on `sge/sim/actuation_done`).
//! - [`run()`]: the WaitSet loop. `main.rs` is only the command line.
//!
//! # Examples
//!
//! A command for an unknown action is rejected with its reason:
//!
//! ```
//! use std::time::Duration;
//! use sge_hal::face::SimFace;
//! use sge_hal::manipulator::TimedManipulator;
//! use sge_ipc::{topic, Publisher, Subscriber, TestPrefix};
//! use sge_motor::{Motor, MotorInputs};
//! use sge_types::{FixedStr, MotorCommand, MotorState, RejectReason};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-motor-lib-doc", t.config())?;
//! let inputs = MotorInputs::create(&node)?;
//! let mut motor = Motor::new(&node, TimedManipulator::new(["Button-Press"]),
//!                            SimFace::new(2_500), Duration::from_secs(1), 0)?;
//! let mut commands = Publisher::create(&node, &topic::MOTOR_COMMAND, 0)?;
//! let status = Subscriber::create(&node, &topic::MOTOR_STATUS)?;
//! commands.send_copy(MotorCommand { command_seq: 1, deadline_ns: u64::MAX,
//!     action: FixedStr::new("Juggle")?, ..MotorCommand::EMPTY }, 0)?;
//! motor.step(&inputs, sge_ipc::now_ns());
//! let s = status.receive()?.expect("a status");
//! assert_eq!(s.state(), Ok(MotorState::Rejected));
//! assert_eq!(s.reject_reason(), Ok(RejectReason::UnknownAction));
//! assert_eq!(motor.counters().rejected_for(RejectReason::UnknownAction), 1);
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod motor;
pub mod run;
pub mod sim;
pub mod validate;

pub use motor::{Motor, MotorCounters, MotorInputs};
pub use run::run;
pub use sim::SimManipulator;
