//! The core's loop: one thread, no locks. Either the service skeleton's
//! [`WaitLoop`] sleeps until a subscriber's event, the tick or the heartbeat
//! interval wakes it, or (`spin`) the loop busy-polls every subscriber
//! (created without listeners: no syscall per spin). Each
//! wake runs one [`Core::step`]. SIGINT / SIGTERM (iceoryx2's termination
//! request) or the caller's [`Stop`] end the loop (an interrupted wait does
//! not); the summary is logged and returned.
//!
//! # Examples
//!
//! ```
//! use sge_core::{run, CoreOptions, LoopOptions};
//! use sge_ipc::{Stop, TestPrefix};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-core-run-doc", t.config())?;
//! // A stop already requested: the loop ends at once.
//! let stop = Stop::new();
//! stop.request();
//! let summary = run(&node, CoreOptions::paper_box()?, LoopOptions::default(), &stop)?;
//! assert_eq!(summary.tasks, 0);
//! # Ok(())
//! # }
//! ```

use std::time::Duration;

use sge_ipc::{IpcNode, SetupError, Stop, WaitLoop};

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
    /// The core could not be set up.
    #[error(transparent)]
    Setup(#[from] CoreSetupError),
    /// A subscriber could not be created, or the WaitSet failed.
    #[error(transparent)]
    Ipc(#[from] SetupError),
}
sge_ipc::setup_error_conversions!(CoreRunError);

/// Subscribes, sets up the core and runs it until SIGINT/SIGTERM or until
/// `stop` is requested (checked at every wake, so at least once per tick).
///
/// # Errors
/// [`CoreRunError`] if setup or waiting fails.
pub fn run(
    node: &IpcNode,
    opts: CoreOptions,
    loop_opts: LoopOptions,
    stop: &Stop,
) -> Result<CoreSummary, CoreRunError> {
    // Polling subscribers have no listener: a spin makes no syscall.
    let inputs = if loop_opts.spin {
        Inputs::create_polling(node)?
    } else {
        Inputs::create(node)?
    };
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
        spin(&inputs, &mut core, stop);
    } else {
        // Every attachment is served by the one step.
        WaitLoop::new()
            .listeners(inputs.listeners())
            .interval(loop_opts.tick)
            .interval(heartbeat)
            .step_first()
            .run(stop, |_| core.step(&inputs, sge_ipc::now_ns()))?;
    }
    Ok(core.finish())
}

/// Every spin is a step (the tick is implied); the subscribers have no
/// listeners, so a spin that finds nothing makes no syscall (an empty
/// `receive` is a read of shared memory). The stop flag and SIGINT/SIGTERM
/// are checked once per millisecond (the check goes through iceoryx2's
/// process-wide signal state, which can block; docs/architecture.md).
fn spin(inputs: &Inputs, core: &mut Core, stop: &Stop) {
    const SIGNAL_CHECK_NS: u64 = 1_000_000;
    let mut next_signal_check = 0;
    loop {
        let now = sge_ipc::now_ns();
        core.step(inputs, now);
        if now >= next_signal_check {
            next_signal_check = now + SIGNAL_CHECK_NS;
            if stop.is_requested() {
                break;
            }
            if stop.should_stop() {
                tracing::info!("termination requested");
                break;
            }
        }
        std::hint::spin_loop();
    }
}
