//! The skeleton every service process shares, so that each service is only
//! its configuration, its ports and its step:
//!
//! - [`SetupError`]: the one error type of node, port and WaitSet setup
//!   (typed iceoryx2 errors, no strings). A service's own error enum embeds
//!   it with `#[from]` and keeps only its own variants;
//!   [`setup_error_conversions!`](crate::setup_error_conversions) lets `?`
//!   convert the port errors straight into that enum.
//! - [`open_node`]: the prefix (`--prefix`, else env, else `sge_`) and the
//!   named node in it.
//! - [`init_tracing`]: the logging of a service binary (`RUST_LOG`, default
//!   `info`, to stderr).
//! - [`Stop`] ([`crate::stop`]): the one stop convention.
//! - [`WaitLoop`]: the WaitSet loop: listeners and intervals attached, the
//!   service's step called on every wake, until [`Stop`] or a termination
//!   request. An interrupted wait (`EINTR`, e.g. after SIGSTOP/SIGCONT or
//!   any other handled signal) is *not* a stop: the loop waits again.
//!
//! Nothing here takes a lock of its own: [`Stop`] is an atomic flag, the
//! loop is one thread. (iceoryx2 itself takes its signal handler's mutex
//! when it checks for a termination request: in every WaitSet wait and in
//! [`Stop::should_stop`].)
//!
//! # Examples
//!
//! A service's skeleton: a node, a subscriber, a loop that drains it on
//! every wake and stops itself after the first sample.
//!
//! ```
//! use std::time::Duration;
//! use sge_ipc::{topic, LoopEnd, Publisher, Stop, Subscriber, WaitLoop};
//! use sge_types::Heartbeat;
//!
//! #[derive(Debug, thiserror::Error)]
//! enum MyError {
//!     #[error(transparent)]
//!     Setup(#[from] sge_ipc::SetupError),
//! }
//! sge_ipc::setup_error_conversions!(MyError);
//!
//! fn run(prefix: &str, stop: &Stop) -> Result<usize, MyError> {
//!     let (_prefix, node) = sge_ipc::open_node("sge-doc-service", Some(prefix))?;
//!     let beats = Subscriber::create(&node, &topic::CORE_HEARTBEAT)?; // `?`: the macro
//!     let mut publisher = Publisher::create(&node, &topic::CORE_HEARTBEAT, 0)?;
//!     let _ = publisher.send_copy(Heartbeat::new(sge_ipc::now_ns(), 0), sge_ipc::now_ns());
//!     let mut got = 0;
//!     let end = WaitLoop::new()
//!         .listener(beats.listener())
//!         .timeout(Duration::from_millis(100))
//!         .run(stop, |_wake| {
//!             got += beats.drain(|_, _| {}).unwrap_or(0);
//!             if got > 0 {
//!                 stop.request();
//!             }
//!         })?;
//!     assert_eq!(end, LoopEnd::Stopped);
//!     Ok(got)
//! }
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = sge_ipc::TestPrefix::new();
//! assert_eq!(run(t.prefix().as_str(), &Stop::new())?, 1);
//! # Ok(())
//! # }
//! ```

use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::{
    WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError, WaitSetRunResult,
};

use crate::{
    IpcNode, NodeCreateError, Prefix, PrefixError, PublisherOpenError, Stop, SubscriberOpenError,
};

/// Setting up (or waiting in) the iceoryx2 side of a service failed: the
/// prefix, the node, a port, the WaitSet. Every variant wraps the typed
/// error and keeps its message.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The prefix is not a valid iceoryx2 prefix.
    #[error(transparent)]
    Prefix(#[from] PrefixError),
    /// The node could not be created.
    #[error(transparent)]
    Node(#[from] NodeCreateError),
    /// A publisher (and its notifier) could not be created.
    #[error(transparent)]
    Publisher(#[from] PublisherOpenError),
    /// A subscriber (and its listener) could not be created.
    #[error(transparent)]
    Subscriber(#[from] SubscriberOpenError),
    /// The WaitSet could not be created.
    #[error("cannot create the iceoryx2 WaitSet: {0:?}")]
    WaitSet(#[from] WaitSetCreateError),
    /// A listener or an interval could not be attached to the WaitSet.
    #[error("cannot attach to the iceoryx2 WaitSet: {0:?}")]
    Attach(#[from] WaitSetAttachmentError),
    /// Waiting in the WaitSet failed.
    #[error("iceoryx2 WaitSet wait failed: {0:?}")]
    Wait(#[from] WaitSetRunError),
}

/// Implements `From<E>` for the given error type (which must implement
/// `From<`[`SetupError`]`>`, e.g. through a `#[from] SetupError` variant)
/// for every error that [`SetupError`] wraps: [`PrefixError`],
/// [`NodeCreateError`], [`PublisherOpenError`], [`SubscriberOpenError`] and
/// the three WaitSet errors. Then `?` on `Publisher::create` & co. converts
/// straight into the service's error.
///
/// ```
/// #[derive(Debug, thiserror::Error)]
/// enum WorldError {
///     #[error(transparent)]
///     Setup(#[from] sge_ipc::SetupError),
///     #[error("bad frame size")]
///     FrameSize,
/// }
/// sge_ipc::setup_error_conversions!(WorldError);
///
/// let e: WorldError = sge_ipc::Prefix::new("a/b").unwrap_err().into();
/// assert!(matches!(e, WorldError::Setup(sge_ipc::SetupError::Prefix(_))));
/// ```
#[macro_export]
macro_rules! setup_error_conversions {
    ($error:ty) => {
        $crate::setup_error_conversions!(@one $error, $crate::PrefixError);
        $crate::setup_error_conversions!(@one $error, $crate::NodeCreateError);
        $crate::setup_error_conversions!(@one $error, $crate::PublisherOpenError);
        $crate::setup_error_conversions!(@one $error, $crate::SubscriberOpenError);
        $crate::setup_error_conversions!(@one $error, $crate::iceoryx2::waitset::WaitSetCreateError);
        $crate::setup_error_conversions!(@one $error, $crate::iceoryx2::waitset::WaitSetAttachmentError);
        $crate::setup_error_conversions!(@one $error, $crate::iceoryx2::waitset::WaitSetRunError);
    };
    (@one $error:ty, $from:ty) => {
        impl ::core::convert::From<$from> for $error {
            fn from(e: $from) -> Self {
                <$error as ::core::convert::From<$crate::SetupError>>::from(
                    $crate::SetupError::from(e),
                )
            }
        }
    };
}

/// The prefix of a process (`prefix_arg` = its `--prefix`, else env
/// `SGE_IOX2_PREFIX`, else `sge_`, see [`Prefix::resolve`]) and the node
/// `name` in it.
///
/// # Errors
/// [`SetupError::Prefix`] or [`SetupError::Node`].
pub fn open_node(name: &str, prefix_arg: Option<&str>) -> Result<(Prefix, IpcNode), SetupError> {
    let prefix = Prefix::resolve(prefix_arg)?;
    let node = crate::node(name, &prefix.config())?;
    Ok((prefix, node))
}

/// Installs the logging of a service binary: a `tracing` fmt subscriber
/// with the `RUST_LOG` filter (default `info`) writing to stderr. Call once,
/// first thing in `main`; a second call (or another subscriber already
/// installed) leaves the first in place. With `SGE_MLOCKALL=1` it then
/// locks the process's memory, or exits with the reason (code 78).
///
/// Each event is written with one `write` while holding the stderr lock
/// (std's `Stderr` is a reentrant mutex): keep per-sample logging at debug
/// level on a hot path.
pub fn init_tracing(service_name: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let installed = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init()
        .is_ok();
    if installed {
        tracing::debug!(service = service_name, "logging to stderr");
    }
    // The graph's `mlockall = true` (crate::realtime): never a silent no-op.
    match crate::realtime::apply_mlockall_from_env() {
        Ok(true) => tracing::info!(service = service_name, "memory locked (mlockall)"),
        Ok(false) => {}
        Err(e) => {
            tracing::error!(service = service_name, "{e}");
            eprintln!("{service_name}: {e}");
            std::process::exit(78); // EX_CONFIG
        }
    }
}

/// The exit code of a service's `main` for `result`: success, or its
/// error logged (an `ERROR` line the supervisor shows as the cause) and
/// printed on stderr as one line, each cause once, and exit code 1. Never a
/// backtrace, whatever `RUST_BACKTRACE` says.
///
/// ```
/// let e: Result<(), std::io::Error> = Err(std::io::Error::other("the port is taken"));
/// assert_eq!(sge_ipc::service::error_line(e.as_ref().unwrap_err()), "the port is taken");
/// ```
pub fn exit_code<E>(service_name: &str, result: Result<(), E>) -> std::process::ExitCode
where
    E: AsRef<dyn std::error::Error + Send + Sync + 'static>,
{
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            let line = error_line(e.as_ref());
            tracing::error!(service = service_name, "{line}");
            eprintln!("{service_name}: error: {line}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// An error and its causes on one line, each cause once (a message often
/// holds its cause's text already).
pub fn error_line(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let c_text = c.to_string();
        if !text.contains(&c_text) {
            text = format!("{text}: {c_text}");
        }
        cause = c.source();
    }
    text
}

/// Why a [`WaitLoop`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopEnd {
    /// [`Stop::request`] was called (or [`Stop::should_stop`] saw a signal).
    Stopped,
    /// iceoryx2 reported SIGINT/SIGTERM (latched into the [`Stop`]).
    TerminationRequest,
}

/// What the step of a [`WaitLoop`] sees and may change for the next wait.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wake {
    /// Wakes so far, counting this one (0 for the first step of
    /// [`WaitLoop::step_first`]).
    pub count: u64,
    /// Interrupted waits so far (`EINTR`: a signal that is not a
    /// termination request); they do not call the step.
    pub interrupts: u64,
    timeout: Duration,
}

impl Wake {
    /// Sleeps at most `timeout` before the next step (for this one wait;
    /// then the loop's [`timeout`](WaitLoop::timeout) again).
    pub fn sleep_at_most(&mut self, timeout: Duration) {
        self.timeout = self.timeout.min(timeout);
    }
}

/// The WaitSet loop of a service: attaches `listeners` and `intervals`,
/// then sleeps until one of them (or the timeout) wakes it and calls the
/// step, until the [`Stop`] is requested or iceoryx2 reports a termination
/// request.
///
/// [`run`](Self::run):
/// 1. ends at once if [`Stop::should_stop`] (this also installs iceoryx2's
///    signal handler before the first wait);
/// 2. calls the step once if [`step_first`](Self::step_first);
/// 3. loops: ends if the stop flag is set; waits (at most the timeout);
///    ends on `TerminationRequest`; on `Interrupt` (EINTR) waits again
///    without a step; otherwise calls the step.
///
/// The step must consume what woke it (drain the subscribers, or
/// `Listener::try_wait` for listeners it does not drain), or the WaitSet
/// wakes again at once.
#[derive(Debug)]
pub struct WaitLoop<'a> {
    listeners: Vec<&'a Listener<ipc::Service>>,
    intervals: Vec<Duration>,
    timeout: Duration,
    step_first: bool,
}

impl Default for WaitLoop<'_> {
    fn default() -> Self {
        Self::new()
    }
}

impl<'a> WaitLoop<'a> {
    /// No attachments, no timeout, no first step.
    pub fn new() -> Self {
        Self {
            listeners: Vec::new(),
            intervals: Vec::new(),
            timeout: Duration::MAX,
            step_first: false,
        }
    }

    /// Wakes on `listener`'s notifications (e.g. `Subscriber::listener`).
    pub fn listener(mut self, listener: &'a Listener<ipc::Service>) -> Self {
        self.listeners.push(listener);
        self
    }

    /// Wakes on each of `listeners`.
    pub fn listeners(
        mut self,
        listeners: impl IntoIterator<Item = &'a Listener<ipc::Service>>,
    ) -> Self {
        self.listeners.extend(listeners);
        self
    }

    /// Wakes every `period` (an iceoryx2 interval attachment).
    pub fn interval(mut self, period: Duration) -> Self {
        self.intervals.push(period);
        self
    }

    /// Sleeps at most `timeout` per wait (so the stop flag is checked at
    /// least that often); default: no timeout (`Duration::MAX`).
    pub fn timeout(mut self, timeout: Duration) -> Self {
        self.timeout = timeout;
        self
    }

    /// Calls the step once before the first wait.
    pub fn step_first(mut self) -> Self {
        self.step_first = true;
        self
    }

    /// Runs the loop (see the type docs).
    ///
    /// # Errors
    /// [`SetupError::WaitSet`], [`SetupError::Attach`] (also when nothing is
    /// attached: [`WaitSetRunError::NoAttachments`] as
    /// [`SetupError::Wait`]) or [`SetupError::Wait`].
    pub fn run(self, stop: &Stop, mut step: impl FnMut(&mut Wake)) -> Result<LoopEnd, SetupError> {
        let waitset = WaitSetBuilder::new().create::<ipc::Service>()?;
        let mut notifications = Vec::with_capacity(self.listeners.len());
        for l in &self.listeners {
            notifications.push(waitset.attach_notification(*l)?);
        }
        let mut ticks = Vec::with_capacity(self.intervals.len());
        for period in &self.intervals {
            ticks.push(waitset.attach_interval(*period)?);
        }
        if stop.should_stop() {
            return Ok(LoopEnd::Stopped);
        }
        let mut wake = Wake {
            count: 0,
            interrupts: 0,
            timeout: self.timeout,
        };
        if self.step_first {
            step(&mut wake);
        }
        loop {
            if stop.is_requested() {
                return Ok(LoopEnd::Stopped);
            }
            // Every attachment is served by the one step: the callback only
            // notes that something woke us.
            let result = waitset.wait_and_process_once_with_timeout(
                |_| CallbackProgression::Continue,
                wake.timeout,
            )?;
            match result {
                WaitSetRunResult::TerminationRequest => {
                    tracing::info!("termination requested");
                    stop.request();
                    return Ok(LoopEnd::TerminationRequest);
                }
                WaitSetRunResult::Interrupt => {
                    // EINTR is not a stop: a SIGINT/SIGTERM is reported as
                    // TerminationRequest by the next wait.
                    wake.interrupts += 1;
                    tracing::debug!(interrupts = wake.interrupts, "wait interrupted");
                    continue;
                }
                WaitSetRunResult::StopRequest | WaitSetRunResult::AllEventsHandled => {}
            }
            wake.count += 1;
            wake.timeout = self.timeout;
            step(&mut wake);
        }
    }
}

#[cfg(test)]
mod tests;
