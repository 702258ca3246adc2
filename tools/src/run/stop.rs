//! The stop request of `sge run`: SIGINT, SIGTERM and SIGHUP counted by a
//! signal thread; the first stops the run gracefully, a second skips the
//! grace period.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// Counts SIGINT/SIGTERM/SIGHUP arrivals: the first stops the run
/// gracefully, a second one skips the grace period.
#[derive(Debug, Clone, Default)]
pub struct StopSignal(Arc<AtomicUsize>);

impl StopSignal {
    /// A stop signal that only [`StopSignal::trigger`] sets (no handler).
    pub fn new() -> Self {
        Self::default()
    }

    /// Installs handlers for SIGINT, SIGTERM and SIGHUP (crate
    /// `signal-hook`, a thread that counts arrivals).
    ///
    /// iceoryx2 installs its own process-wide handler for these signals the
    /// first time it needs it (e.g. when it zeroes a new shared-memory
    /// segment), replacing whatever was there. So this first makes iceoryx2
    /// install its handler, then installs ours on top; `signal-hook` chains
    /// to the previous handler, so both see every signal.
    ///
    /// # Errors
    /// The OS error if the handlers cannot be installed.
    pub fn install() -> Result<Self, std::io::Error> {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        let _ = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
        let stop = Self::new();
        let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])?;
        let count = Arc::clone(&stop.0);
        std::thread::Builder::new()
            .name("sge-run-signals".into())
            .spawn(move || {
                for _ in signals.forever() {
                    count.fetch_add(1, Ordering::SeqCst);
                }
            })?;
        Ok(stop)
    }

    /// Counts one stop request, as a signal would.
    pub fn trigger(&self) {
        self.0.fetch_add(1, Ordering::SeqCst);
    }

    /// Stop requests so far.
    pub fn count(&self) -> usize {
        self.0.load(Ordering::SeqCst)
    }
}
