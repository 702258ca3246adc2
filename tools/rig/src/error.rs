//! The error of the rig's commands ([`RigError`]: `sge bench`, `sge chaos`,
//! `sge mock`, `sge bridge-bench`) and the [`Step`] helper that keeps each
//! step's typed error as its source.

/// Why a rig command could not run.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// A step failed: what was being done, and the typed error of the
    /// library that failed (iceoryx2, the OS, the chart backend, …).
    #[error("{what}: {source}")]
    Step {
        /// What was being done.
        what: String,
        /// The error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The options do not make a run (the message names the option).
    #[error("{0}")]
    Usage(String),
    /// The system under test did not do what the command needs (a peer
    /// that ended, a service that never answered), with how to see why.
    #[error("{0}")]
    Failed(String),
    /// The OS refused (a socket, a process, a file).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A node, port or WaitSet of ours could not be set up.
    #[error(transparent)]
    Ipc(#[from] sge_ipc::SetupError),
    /// A sample could not be published.
    #[error(transparent)]
    Publish(#[from] sge_ipc::PublishError),
    /// JSON could not be made or read.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A Vicon port could not be bound (the message says who holds it).
    #[error(transparent)]
    ViconBind(#[from] sge_hal::vicon::ViconBindError),
    /// An address does not parse.
    #[error(transparent)]
    Addr(#[from] std::net::AddrParseError),
}

sge_ipc::setup_error_conversions!(RigError);

/// `.step("what")?`: a step's error, kept typed as the source of
/// [`RigError::Step`].
///
/// ```
/// use sge_rig::error::{RigError, Step};
/// let e = "x".parse::<u32>().step("parsing the count").unwrap_err();
/// assert!(matches!(e, RigError::Step { .. }));
/// assert_eq!(e.to_string(), "parsing the count: invalid digit found in string");
/// ```
pub trait Step<T> {
    /// The value, or [`RigError::Step`] naming `what`.
    ///
    /// # Errors
    /// [`RigError::Step`].
    fn step(self, what: impl Into<String>) -> Result<T, RigError>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> Step<T> for Result<T, E> {
    fn step(self, what: impl Into<String>) -> Result<T, RigError> {
        self.map_err(|e| RigError::Step {
            what: what.into(),
            source: Box::new(e),
        })
    }
}

/// `.or_failed("what is missing")?`: a value that must be there, else
/// [`RigError::Failed`].
pub trait OrFailed<T> {
    /// The value, or [`RigError::Failed`] saying `what`.
    ///
    /// # Errors
    /// [`RigError::Failed`].
    fn or_failed(self, what: impl Into<String>) -> Result<T, RigError>;
}

impl<T> OrFailed<T> for Option<T> {
    fn or_failed(self, what: impl Into<String>) -> Result<T, RigError> {
        self.ok_or_else(|| RigError::Failed(what.into()))
    }
}
