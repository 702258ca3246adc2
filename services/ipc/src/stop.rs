//! The one stop convention of every process of ours: [`Stop`], a cloneable
//! handle that counts stop requests.
//!
//! - A service polls [`Stop::should_stop`] (or runs a
//!   [`WaitLoop`](crate::WaitLoop), which checks it before every wait): it
//!   is `true` after [`Stop::request`] or once iceoryx2 saw SIGINT/SIGTERM.
//! - A command that must tell the first signal from the second (`sge run`:
//!   the first stops gracefully, the second skips the grace period) or
//!   that must also stop on SIGHUP calls [`Stop::install_handlers`]: a
//!   thread counts every SIGINT, SIGTERM and SIGHUP into [`Stop::count`].
//!
//! Nothing here takes a lock of its own: the state is two atomics.
//! (iceoryx2 takes its signal handler's mutex when
//! [`Stop::should_stop`] asks it for a termination request: call that at a
//! bounded rate in a busy loop.)
//!
//! # Examples
//!
//! ```
//! let stop = sge_ipc::Stop::new();
//! let other = stop.clone();
//! assert!(!stop.should_stop());
//! other.request();
//! assert!(stop.is_requested() && stop.should_stop());
//! assert_eq!(stop.count(), 1);
//! ```

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use iceoryx2_bb_posix::signal::SignalHandler;

#[derive(Debug, Default)]
struct State {
    /// Requests: [`Stop::request`] calls and, with the handlers installed,
    /// every SIGINT/SIGTERM/SIGHUP.
    requests: AtomicUsize,
    /// iceoryx2 reported a termination request (latched, counted apart so
    /// that one signal seen by both our handler and iceoryx2's is one).
    terminated: AtomicBool,
}

/// A stop request shared by every clone (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct Stop(Arc<State>);

impl Stop {
    /// No stop requested yet; no signal handler of ours installed.
    pub fn new() -> Self {
        Self::default()
    }

    /// A [`Stop`] that counts SIGINT, SIGTERM and SIGHUP (crate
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
    pub fn install_handlers() -> Result<Self, std::io::Error> {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        let _ = SignalHandler::termination_requested();
        let stop = Self::new();
        let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])?;
        let state = Arc::clone(&stop.0);
        std::thread::Builder::new()
            .name("sge-signals".into())
            .spawn(move || {
                for _ in signals.forever() {
                    state.requests.fetch_add(1, Ordering::SeqCst);
                }
            })?;
        Ok(stop)
    }

    /// Asks the run to stop (at its next check); counts one request, as a
    /// signal would.
    pub fn request(&self) {
        self.0.requests.fetch_add(1, Ordering::SeqCst);
    }

    /// Requests so far: [`request`](Self::request) calls and, after
    /// [`install_handlers`](Self::install_handlers), signals. One atomic load.
    pub fn count(&self) -> usize {
        self.0.requests.load(Ordering::SeqCst)
    }

    /// `true` once a stop was requested or a termination request was seen
    /// by [`should_stop`](Self::should_stop). Atomic loads only.
    pub fn is_requested(&self) -> bool {
        self.count() > 0 || self.0.terminated.load(Ordering::SeqCst)
    }

    /// `true` if a stop was requested or iceoryx2 saw SIGINT/SIGTERM (which
    /// is then latched, so every clone sees it). The first call installs
    /// iceoryx2's signal handler. Takes iceoryx2's signal-handler mutex:
    /// call it at a bounded rate (e.g. once per millisecond) in a busy loop.
    pub fn should_stop(&self) -> bool {
        if self.is_requested() {
            return true;
        }
        if SignalHandler::termination_requested() {
            self.0.terminated.store(true, Ordering::SeqCst);
            return true;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_are_counted_and_shared_by_clones() {
        let stop = Stop::new();
        let other = stop.clone();
        assert!(!stop.is_requested());
        assert_eq!(stop.count(), 0);
        other.request();
        other.request();
        assert_eq!(stop.count(), 2);
        assert!(stop.is_requested() && stop.should_stop());
    }

    #[test]
    fn a_latched_termination_is_not_a_counted_request() {
        let stop = Stop::new();
        stop.0.terminated.store(true, Ordering::SeqCst);
        assert!(stop.is_requested());
        assert_eq!(stop.count(), 0);
    }
}
