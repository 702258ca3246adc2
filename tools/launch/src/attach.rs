//! The interface through which observers attach to a run from above: a
//! recorder (`sge run --record`), a live view (`sge run --foxglove`), a
//! study's capture. The supervisor calls an [`Attachment`] at three moments
//! of the run and knows nothing else of it, so this crate links no MCAP
//! writer, web server or Foxglove SDK.
//!
//! # Examples
//!
//! ```
//! use sge_launch::{graph::{Condition, Graph}, run_attached, AttachError, Attachment, RunOptions};
//!
//! /// Counts the moments it is called at.
//! #[derive(Default)]
//! struct Moments(Vec<&'static str>);
//! impl Attachment for Moments {
//!     fn name(&self) -> &str { "moments" }
//!     fn start(&mut self, _prefix: &str) -> Result<(), AttachError> {
//!         self.0.push("start");
//!         Ok(())
//!     }
//!     fn before_shutdown(&mut self) { self.0.push("before"); }
//!     fn after_shutdown(&mut self) { self.0.push("after"); }
//! }
//!
//! let graph = Graph::parse("[[process]]\nname = \"s\"\nbinary = \"/bin/sh\"\nargs = [\"-c\", \"exec sleep 30\"]").unwrap();
//! let dir = std::env::temp_dir().join(format!("sge-attach-doc-{}", std::process::id()));
//! let opts = RunOptions {
//!     seconds: Some(0.2),
//!     prefix: format!("sge_doc_attach_{}_", std::process::id()),
//!     run_dir: Some(dir.clone()),
//!     progress: false,
//!     ..RunOptions::new(graph, Condition::SelfLearning)
//! };
//! let mut m = Moments::default();
//! run_attached(&opts, &sge_ipc::Stop::new(), &mut [&mut m]).unwrap();
//! assert_eq!(m.0, ["start", "before", "after"]);
//! std::fs::remove_dir_all(dir).unwrap();
//! ```

/// Why an attachment could not start: its own typed error, boxed (the
/// supervisor only reports it; a caller may downcast it).
pub type AttachError = Box<dyn std::error::Error + Send + Sync>;

/// Something that attaches to a run from above (see the module docs).
pub trait Attachment {
    /// What it is, for messages ("the recorder (--record)").
    fn name(&self) -> &str;

    /// Called once the supervisor's own node has created the graph's
    /// services, before any process starts, so the attachment sees the
    /// first sample of every topic. An error stops the run before it
    /// starts.
    ///
    /// # Errors
    /// The attachment's own error ([`AttachError`]).
    fn start(&mut self, prefix: &str) -> Result<(), AttachError>;

    /// Called after the supervisor's last drain, while every process still
    /// runs (iceoryx2 drops the samples of a publisher that is gone which a
    /// subscriber has not taken yet: a recorder ends here).
    fn before_shutdown(&mut self) {}

    /// Called after every process of the graph stopped.
    fn after_shutdown(&mut self) {}
}
