//! The core's loop: one thread, no locks. Either an iceoryx2 WaitSet sleeps
//! until a subscriber's event, the tick or the heartbeat interval wakes it,
//! or (`spin`) the loop busy-polls every subscriber. Each wake runs one
//! [`Core::step`]. SIGINT / SIGTERM (iceoryx2's signal handling) or the
//! caller's stop flag end the loop; the summary is logged and returned.
//!
//! # Examples
//!
//! ```
//! use std::sync::atomic::AtomicBool;
//! use std::time::Duration;
//! use sge_core::{run, CoreOptions, LoopOptions};
//! use sge_ipc::TestPrefix;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-core-run-doc", t.config())?;
//! // A stop flag already set: one pass, then the loop ends.
//! let stop = AtomicBool::new(true);
//! let summary = run(&node, CoreOptions::paper_box()?, LoopOptions::default(), &stop)?;
//! assert_eq!(summary.tasks, 0);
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
use sge_ipc::{IpcNode, SubscriberOpenError};

use crate::core::{Core, CoreOptions, CoreSetupError, CoreSummary, Inputs};

/// How the loop waits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoopOptions {
    /// Busy-poll instead of sleeping in a WaitSet.
    pub spin: bool,
    /// The learner's tick: the longest time between two steps.
    pub tick: Duration,
}

impl Default for LoopOptions {
    /// WaitSet, 33 ms tick.
    fn default() -> Self {
        Self {
            spin: false,
            tick: Duration::from_millis(33),
        }
    }
}

/// Running the core failed.
#[derive(Debug, thiserror::Error)]
pub enum CoreRunError {
    /// A subscriber could not be created.
    #[error(transparent)]
    Subscriber(#[from] SubscriberOpenError),
    /// The core could not be set up.
    #[error(transparent)]
    Setup(#[from] CoreSetupError),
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

/// Subscribes, sets up the core and runs it until SIGINT/SIGTERM or until
/// `stop` is set (checked at every wake, so at least once per tick).
///
/// # Errors
/// [`CoreRunError`] if setup or waiting fails.
pub fn run(
    node: &IpcNode,
    opts: CoreOptions,
    loop_opts: LoopOptions,
    stop: &AtomicBool,
) -> Result<CoreSummary, CoreRunError> {
    let inputs = Inputs::create(node)?;
    let heartbeat = opts.heartbeat_period;
    let mut core = Core::new(node, opts)?;
    tracing::info!(
        spin = loop_opts.spin,
        tick_ms = loop_opts.tick.as_millis() as u64,
        actions = core.learner().actions().len(),
        restored_tasks = core.restored_tasks(),
        "sge-core running"
    );
    if loop_opts.spin {
        spin(node, &inputs, &mut core, loop_opts, stop);
    } else {
        wait(&inputs, &mut core, loop_opts, heartbeat, stop)?;
    }
    Ok(core.finish())
}

fn listeners(inputs: &Inputs) -> [&Listener<ipc::Service>; 5] {
    [
        inputs.mocap.listener(),
        inputs.detections.listener(),
        inputs.sound.listener(),
        inputs.utterance.listener(),
        inputs.status.listener(),
    ]
}

fn wait(
    inputs: &Inputs,
    core: &mut Core,
    loop_opts: LoopOptions,
    heartbeat: Duration,
    stop: &AtomicBool,
) -> Result<(), CoreRunError> {
    let ws = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(CoreRunError::WaitSet)?;
    let mut guards = Vec::with_capacity(5);
    for l in listeners(inputs) {
        guards.push(ws.attach_notification(l).map_err(CoreRunError::Attach)?);
    }
    let _tick = ws
        .attach_interval(loop_opts.tick)
        .map_err(CoreRunError::Attach)?;
    let _heartbeat = ws
        .attach_interval(heartbeat)
        .map_err(CoreRunError::Attach)?;
    core.step(inputs, sge_ipc::now_ns());
    while !stop.load(Ordering::Relaxed) {
        // Every attachment is served by the one step below: the callback
        // only notes that something woke us.
        let r = ws
            .wait_and_process_once(|_| CallbackProgression::Continue)
            .map_err(CoreRunError::Wait)?;
        match r {
            WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt => {
                tracing::info!("termination requested");
                break;
            }
            WaitSetRunResult::StopRequest | WaitSetRunResult::AllEventsHandled => {}
        }
        core.step(inputs, sge_ipc::now_ns());
    }
    Ok(())
}

fn spin(
    node: &IpcNode,
    inputs: &Inputs,
    core: &mut Core,
    loop_opts: LoopOptions,
    stop: &AtomicBool,
) {
    // Checking for SIGINT/SIGTERM costs a syscall: once per millisecond.
    const SIGNAL_CHECK_NS: u64 = 1_000_000;
    let mut next_signal_check = 0;
    let _ = loop_opts.tick; // every spin is a step: the tick is implied
    loop {
        let now = sge_ipc::now_ns();
        core.step(inputs, now);
        if now >= next_signal_check {
            next_signal_check = now + SIGNAL_CHECK_NS;
            if stop.load(Ordering::Relaxed) {
                break;
            }
            if node.wait(Duration::ZERO).is_err() {
                tracing::info!("termination requested");
                break;
            }
        }
        std::hint::spin_loop();
    }
}
