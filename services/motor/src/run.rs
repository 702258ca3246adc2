//! The motor's loop: a [`WaitLoop`] over the command, heartbeat and cue
//! listeners, any extra listeners of the manipulator (the simulator's
//! `sge/sim/actuation_done`), and a poll interval that drives the watchdog.
//! One [`Motor::step`] per wake; SIGINT / SIGTERM or the [`Stop`] end it.
//!
//! # Examples
//!
//! ```
//! use std::time::Duration;
//! use sge_hal::face::SimFace;
//! use sge_hal::manipulator::TimedManipulator;
//! use sge_ipc::Stop;
//! use sge_motor::{run, Motor, MotorInputs};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = sge_ipc::TestPrefix::new();
//! let node = sge_ipc::node("sge-motor-run-doc", t.config())?;
//! let inputs = MotorInputs::create(&node)?;
//! let motor = Motor::new(&node, TimedManipulator::new(["A"]), SimFace::new(2_500), Duration::from_secs(1), 0)?;
//! let stop = Stop::new();
//! stop.request(); // already set: the loop ends at once
//! let counters = run(motor, &inputs, &[], Duration::from_millis(10), &stop)?;
//! assert_eq!(counters.commands, 0);
//! # Ok(())
//! # }
//! ```

use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use sge_hal::face::Face;
use sge_hal::manipulator::Manipulator;
use sge_ipc::{SetupError, Stop, WaitLoop};

use crate::motor::{Motor, MotorCounters, MotorInputs};

/// Runs `motor` until SIGINT/SIGTERM or `stop`; `extra` listeners (e.g. the
/// simulator's actuation-done) also wake it, `poll` bounds the time between
/// two steps (the watchdog's resolution). Returns the final counters.
///
/// # Errors
/// [`SetupError`] if the WaitSet cannot be set up or waiting fails.
pub fn run<M: Manipulator, F: Face>(
    mut motor: Motor<M, F>,
    inputs: &MotorInputs,
    extra: &[&Listener<ipc::Service>],
    poll: Duration,
    stop: &Stop,
) -> Result<MotorCounters, SetupError> {
    WaitLoop::new()
        .listeners([
            inputs.command.listener(),
            inputs.heartbeat.listener(),
            inputs.cue.listener(),
        ])
        .listeners(extra.iter().copied())
        .interval(poll)
        .step_first()
        .run(stop, |wake| {
            if wake.count > 0 {
                for l in extra {
                    // Their samples are read by the manipulator; clear the
                    // wake-ups.
                    let _ = l.try_wait(|_| {});
                }
            }
            motor.step(inputs, sge_ipc::now_ns());
        })?;
    Ok(motor.finish())
}
