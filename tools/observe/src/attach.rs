//! `sge run --record FILE` and `sge run --foxglove`: the recorder and the
//! live view attached to a run through the supervisor's interface
//! ([`sge_launch::Attachment`]); the options are [`AttachArgs`], flattened
//! into `sge run`'s.
//!
//! # Examples
//!
//! ```
//! use clap::Parser;
//! use sge_observe::attach::AttachArgs;
//!
//! #[derive(Parser)]
//! struct Cli {
//!     #[command(flatten)]
//!     attach: AttachArgs,
//! }
//! let cli = Cli::parse_from(["sge", "--record", "out.mcap", "--foxglove", "--foxglove-port", "0"]);
//! let mut set = cli.attach.attachments();
//! assert_eq!(set.all().len(), 2);
//! let cli = Cli::parse_from(["sge"]);
//! assert!(cli.attach.attachments().all().is_empty());
//! ```

use std::path::PathBuf;

use sge_launch::{AttachError, Attachment};

use crate::live::{parse_bind, LiveOptions, LiveView, DEFAULT_BIND, DEFAULT_PORT};
use crate::record::{RecordOptions, Recorder};

/// The options of `sge run` that attach observers to the run.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct AttachArgs {
    /// Record every topic into this MCAP file.
    #[arg(long, value_name = "OUT.mcap")]
    pub record: Option<PathBuf>,
    /// Serve the live view for Foxglove over WebSocket: in Foxglove, Open
    /// connection → the ws:// URL printed at the start.
    #[arg(long)]
    pub foxglove: bool,
    /// Port of the live view (default 0: a free one, printed; Foxglove
    /// proposes 8765).
    #[arg(long, default_value_t = DEFAULT_PORT)]
    pub foxglove_port: u16,
    /// Address of the live view: a host (127.0.0.1: this machine only;
    /// 0.0.0.0: every interface) or host:port.
    #[arg(long, default_value = DEFAULT_BIND)]
    pub foxglove_bind: String,
}

/// The attachments one `sge run` asked for.
#[derive(Debug, Default)]
pub struct AttachSet {
    /// `--record`.
    pub record: Option<RecordAttachment>,
    /// `--foxglove`.
    pub live: Option<LiveAttachment>,
}

impl AttachSet {
    /// Every attachment, in the order the supervisor calls them.
    pub fn all(&mut self) -> Vec<&mut dyn Attachment> {
        let mut v: Vec<&mut dyn Attachment> = Vec::new();
        if let Some(r) = &mut self.record {
            v.push(r);
        }
        if let Some(l) = &mut self.live {
            v.push(l);
        }
        v
    }
}

impl AttachArgs {
    /// The attachments these options ask for (none started yet).
    pub fn attachments(&self) -> AttachSet {
        AttachSet {
            record: self.record.clone().map(RecordAttachment::new),
            live: self
                .foxglove
                .then(|| LiveAttachment::new(&self.foxglove_bind, self.foxglove_port)),
        }
    }
}

/// `sge run --record FILE`: every topic into an MCAP file, from before the
/// first process starts to the supervisor's last drain.
#[derive(Debug)]
pub struct RecordAttachment {
    out: PathBuf,
    recorder: Option<Recorder>,
}

impl RecordAttachment {
    /// A recorder into `out`, not started.
    pub fn new(out: PathBuf) -> Self {
        Self {
            out,
            recorder: None,
        }
    }
}

impl Attachment for RecordAttachment {
    fn name(&self) -> &str {
        "the recorder (--record)"
    }

    fn start(&mut self, prefix: &str) -> Result<(), AttachError> {
        let r = Recorder::start(RecordOptions::new(prefix, &self.out))?;
        eprintln!("sge run: recording every topic into {}", self.out.display());
        self.recorder = Some(r);
        Ok(())
    }

    /// Stops the recorder while every publisher is alive and prints its
    /// summary on stderr; an error is printed, not returned: the run's own
    /// summary still comes.
    fn before_shutdown(&mut self) {
        let Some(rec) = self.recorder.take() else {
            return;
        };
        match rec.finish() {
            Ok(s) => eprint!("{}", s.text()),
            Err(e) => eprintln!("sge run --record: {e}"),
        }
    }
}

/// `sge run --foxglove`: the live view of every topic, until the processes
/// stopped.
#[derive(Debug)]
pub struct LiveAttachment {
    bind: String,
    live: Option<LiveView>,
}

impl LiveAttachment {
    /// A live view at `bind` (a host, or host:port; a host alone takes
    /// `port`), not started.
    pub fn new(bind: &str, port: u16) -> Self {
        let bind = match parse_bind(bind, port) {
            Ok((host, port)) => format!("{host}:{port}"),
            // Refused, naming what was given, when the live view starts.
            Err(_) => bind.to_string(),
        };
        Self { bind, live: None }
    }
}

impl Attachment for LiveAttachment {
    fn name(&self) -> &str {
        "the live view (--foxglove)"
    }

    fn start(&mut self, prefix: &str) -> Result<(), AttachError> {
        let (host, port) = parse_bind(&self.bind, DEFAULT_PORT)?;
        let live = LiveView::start(LiveOptions {
            host,
            port,
            ..LiveOptions::new(prefix)
        })?;
        eprintln!(
            "sge run: live view for Foxglove on {} (Open connection → Foxglove WebSocket)",
            live.url()
        );
        self.live = Some(live);
        Ok(())
    }

    /// Stops the live view and prints its summary on stderr; an error is
    /// printed, not returned.
    fn after_shutdown(&mut self) {
        let Some(live) = self.live.take() else {
            return;
        };
        match live.finish() {
            Ok(s) => eprint!("{}", s.text()),
            Err(e) => eprintln!("sge run --foxglove: {e}"),
        }
    }
}
