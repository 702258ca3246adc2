//! The motor's loop: a WaitSet over the command, heartbeat and cue
//! listeners, any extra listeners of the manipulator (the simulator's
//! `sge/sim/actuation_done`), and a poll interval that drives the watchdog.
//! One [`Motor::step`] per wake; SIGINT / SIGTERM or the stop flag end it.
//!
//! # Examples
//!
//! ```
//! use std::sync::atomic::AtomicBool;
//! use std::time::Duration;
//! use sge_hal::face::SimFace;
//! use sge_hal::manipulator::TimedManipulator;
//! use sge_motor::{run, Motor, MotorInputs};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = sge_ipc::TestPrefix::new();
//! let node = sge_ipc::node("sge-motor-run-doc", t.config())?;
//! let inputs = MotorInputs::create(&node)?;
//! let motor = Motor::new(&node, TimedManipulator::new(["A"]), SimFace::new(2_500), Duration::from_secs(1), 0)?;
//! let stop = AtomicBool::new(true); // already set: one pass
//! let counters = run(motor, &inputs, &[], Duration::from_millis(10), &stop)?;
//! assert_eq!(counters.commands, 0);
//! # Ok(())
//! # }
//! ```

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::{
    WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError, WaitSetRunResult,
};
use sge_hal::face::Face;
use sge_hal::manipulator::Manipulator;

use crate::motor::{Motor, MotorCounters, MotorInputs};

/// Running the motor loop failed.
#[derive(Debug, thiserror::Error)]
pub enum MotorRunError {
    /// The WaitSet could not be created.
    #[error("cannot create the WaitSet: {0:?}")]
    WaitSet(WaitSetCreateError),
    /// A listener or interval could not be attached.
    #[error("cannot attach to the WaitSet: {0:?}")]
    Attach(WaitSetAttachmentError),
    /// Waiting failed.
    #[error("WaitSet wait failed: {0:?}")]
    Wait(WaitSetRunError),
}

/// Runs `motor` until SIGINT/SIGTERM or `stop`; `extra` listeners (e.g. the
/// simulator's actuation-done) also wake it, `poll` bounds the time between
/// two steps (the watchdog's resolution). Returns the final counters.
///
/// # Errors
/// [`MotorRunError`].
pub fn run<M: Manipulator, F: Face>(
    mut motor: Motor<M, F>,
    inputs: &MotorInputs,
    extra: &[&Listener<ipc::Service>],
    poll: Duration,
    stop: &AtomicBool,
) -> Result<MotorCounters, MotorRunError> {
    let ws = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(MotorRunError::WaitSet)?;
    let mut guards = Vec::with_capacity(3 + extra.len());
    for l in [
        inputs.command.listener(),
        inputs.heartbeat.listener(),
        inputs.cue.listener(),
    ]
    .into_iter()
    .chain(extra.iter().copied())
    {
        guards.push(ws.attach_notification(l).map_err(MotorRunError::Attach)?);
    }
    let _tick = ws.attach_interval(poll).map_err(MotorRunError::Attach)?;
    motor.step(inputs, sge_ipc::now_ns());
    while !stop.load(Ordering::Relaxed) {
        let r = ws
            .wait_and_process_once(|_| CallbackProgression::Continue)
            .map_err(MotorRunError::Wait)?;
        if matches!(
            r,
            WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt
        ) {
            tracing::info!("termination requested");
            break;
        }
        for l in extra {
            // Their samples are read by the manipulator; clear the wake-ups.
            let _ = l.try_wait(|_| {});
        }
        motor.step(inputs, sge_ipc::now_ns());
    }
    Ok(motor.finish())
}
