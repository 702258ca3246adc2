//! `sge-vicon`: the Vicon Tracker UDP object stream → `sge/mocap/frame`.
//!
//! Binds `--bind` (default `0.0.0.0:51001`), reads the object stream through
//! the [`MotionCapture`] driver `sge_hal::vicon::ViconCapture` (the UDP
//! socket and the pure parser/receiver of `sge-hal`), and publishes each
//! accepted datagram as one
//! `sge::MocapFrame` built in loaned shared memory, with `born_at_ns` = the
//! datagram's arrival time. A frame that Vicon splits over several
//! datagrams (same frame number) becomes several samples with that frame
//! number.
//!
//! Bad datagrams are counted by kind ([`ViconStats::errors`]) and logged at
//! most once per second per kind (warn); the rate, gaps and error totals are
//! logged every `--stats-period-s` at debug level.
//!
//! # Examples
//!
//! ```
//! use clap::Parser;
//! use sge_ipc::Stop;
//! use sge_vicon::{ViconArgs, ViconService};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = sge_ipc::TestPrefix::new();
//! let args = ViconArgs::parse_from(["sge-vicon", "--prefix", t.prefix().as_str(), "--bind", "127.0.0.1:0"]);
//! let service = ViconService::new(&args)?;
//! let addr = service.local_addr()?; // the ephemeral port
//! assert!(addr.port() != 0);
//! let stop = Stop::new();
//! stop.request(); // stop at once
//! let stats = service.run(&stop)?;
//! assert_eq!(stats.datagrams, 0);
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

use std::net::SocketAddr;
use std::time::Duration;

use sge_hal::vicon::{
    MocapEvent, MotionCapture, ViconBindError, ViconCapture, ViconPacket, ViconParseError,
    ViconStats,
};
use sge_ipc::{topic, Publisher, SetupError, Stop};
use sge_types::{FixedStr, MocapFrame, RigidBody};

/// Command-line arguments of `sge-vicon`.
#[derive(Debug, Clone, clap::Parser)]
#[command(
    name = "sge-vicon",
    about = "Vicon UDP object stream -> sge/mocap/frame"
)]
pub struct ViconArgs {
    /// iceoryx2 prefix (default: env SGE_IOX2_PREFIX, else `sge_`).
    #[arg(long)]
    pub prefix: Option<String>,
    /// UDP address to receive the object stream on.
    #[arg(long, default_value = sge_hal::vicon::DEFAULT_VICON_ADDR)]
    pub bind: SocketAddr,
    /// `source_id` stamped into every sample header.
    #[arg(long, default_value_t = 0)]
    pub source_id: u32,
    /// Period of the rate/gap/error report (debug level), seconds.
    #[arg(long, default_value_t = 5)]
    pub stats_period_s: u64,
}

/// Why the service could not start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ViconServiceError {
    /// The UDP port.
    #[error(transparent)]
    Bind(#[from] ViconBindError),
    /// The prefix, the node or the publisher.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The socket failed while running.
    #[error("UDP receive failed: {0}")]
    Recv(std::io::Error),
}
sge_ipc::setup_error_conversions!(ViconServiceError);

/// The [`KindLimiter`] slot of publish failures (after the parse kinds).
pub const PUBLISH_ERROR_KIND: usize = ViconParseError::KIND_NAMES.len();

/// Logs each error kind at most once per `interval_ns`: the kinds of
/// [`ViconParseError::KIND_NAMES`] and [`PUBLISH_ERROR_KIND`].
#[derive(Debug, Clone)]
pub struct KindLimiter {
    last: [Option<u64>; PUBLISH_ERROR_KIND + 1],
    interval_ns: u64,
}

impl KindLimiter {
    /// A limiter of one log per kind per `interval_ns`.
    pub fn new(interval_ns: u64) -> Self {
        Self {
            last: [None; PUBLISH_ERROR_KIND + 1],
            interval_ns,
        }
    }

    /// `true` if an error of `kind` may be logged at `now_ns`.
    pub fn allow(&mut self, kind: usize, now_ns: u64) -> bool {
        let Some(slot) = self.last.get_mut(kind) else {
            return false;
        };
        match *slot {
            Some(t) if now_ns.saturating_sub(t) < self.interval_ns => false,
            _ => {
                *slot = Some(now_ns);
                true
            }
        }
    }
}

/// Fills `frame` (loaned memory) from `packet`.
pub fn fill_frame(frame: &mut MocapFrame, packet: &ViconPacket) {
    frame.frame_number = packet.frame_number;
    frame.body_count = 0;
    for o in packet.objects() {
        // Names are validated by the parser (≤ 23 bytes, UTF-8, no NUL).
        let name = FixedStr::new(o.name()).unwrap_or_default();
        let _ = frame.try_push(RigidBody::new(
            name,
            o.translation_mm,
            o.rotation_quat(),
            o.euler_xyz_rad,
        ));
    }
}

/// What a [`ViconService`] did: the receiver's statistics (datagrams,
/// accepted, frames, gaps, rate, errors by kind) plus the publishing side.
///
/// Every datagram read from the socket is counted once in
/// `receiver.datagrams` and ends as exactly one of: accepted
/// (`receiver.accepted`) or an error of one kind (`receiver.errors`); every
/// accepted one is either published or a publish error. Datagrams the
/// kernel dropped before the socket read them (a full receive buffer) are
/// not seen here: compare with the sender's count.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ViconServiceStats {
    /// The receiver's counters.
    pub receiver: ViconStats,
    /// Samples sent on `sge/mocap/frame`.
    pub published: u64,
    /// Accepted datagrams that could not be published.
    pub publish_errors: u64,
    /// Wall time of the run, seconds.
    pub elapsed_s: f64,
}

/// The vicon process: socket, receiver and publisher.
pub struct ViconService {
    /// Keeps the node (and so its ports) alive.
    _node: sge_ipc::IpcNode,
    /// The socket and the receiver (frame order, statistics).
    capture: ViconCapture,
    publisher: Publisher<MocapFrame>,
    stats_period_ns: u64,
}

impl ViconService {
    /// Binds the socket first (the usual failure: a busy port), then creates
    /// the node `sge-vicon` and its publisher.
    ///
    /// # Errors
    /// [`ViconServiceError`]; a busy port says what to do.
    pub fn new(args: &ViconArgs) -> Result<Self, ViconServiceError> {
        let capture = ViconCapture::bind(args.bind, Duration::from_millis(50), sge_ipc::now_ns)?;
        let (prefix, node) = sge_ipc::open_node("sge-vicon", args.prefix.as_deref())?;
        let publisher = Publisher::create(&node, &topic::MOCAP_FRAME, args.source_id)?;
        tracing::info!(bind = %args.bind, prefix = %prefix, "vicon ready");
        Ok(Self {
            _node: node,
            capture,
            publisher,
            stats_period_ns: args.stats_period_s.max(1) * 1_000_000_000,
        })
    }

    /// The bound address (the real port when `:0` was asked for).
    ///
    /// # Errors
    /// The OS error.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.capture.local_addr()
    }

    /// Receives and publishes until SIGINT/SIGTERM or `stop`; returns the
    /// receiver's statistics ([`run_with_stats`](Self::run_with_stats) also
    /// returns the publishing side).
    ///
    /// # Errors
    /// [`ViconServiceError::Recv`] if the socket fails.
    pub fn run(self, stop: &Stop) -> Result<ViconStats, ViconServiceError> {
        Ok(self.run_with_stats(stop)?.receiver)
    }

    /// Like [`run`](Self::run), returning [`ViconServiceStats`].
    ///
    /// # Errors
    /// [`ViconServiceError::Recv`] if the socket fails.
    pub fn run_with_stats(mut self, stop: &Stop) -> Result<ViconServiceStats, ViconServiceError> {
        let mut limiter = KindLimiter::new(1_000_000_000);
        let started = sge_ipc::now_ns();
        let mut next_stats = started + self.stats_period_ns;
        let mut publish_errors = 0u64;
        let mut published = 0u64;
        loop {
            // Also installs and checks iceoryx2's SIGINT/SIGTERM handling
            // (once per datagram or 50 ms socket timeout).
            if stop.should_stop() {
                break;
            }
            let read = self.capture.read().map_err(ViconServiceError::Recv)?;
            let now = read.at_ns;
            match read.event {
                MocapEvent::Idle => {}
                MocapEvent::Frame(packet) => {
                    let sent = self
                        .publisher
                        .send_with(now, |frame| fill_frame(frame, &packet));
                    match sent {
                        Ok(_) => published += 1,
                        Err(e) => {
                            publish_errors += 1;
                            if limiter.allow(PUBLISH_ERROR_KIND, now) {
                                tracing::warn!(error = %e, publish_errors, "cannot publish a mocap frame");
                            }
                        }
                    }
                }
                MocapEvent::Rejected { error, from } => {
                    log_error(&error, self.capture.stats(), &mut limiter, now, from)
                }
            }
            if now >= next_stats {
                next_stats = now + self.stats_period_ns;
                let s = self.capture.stats();
                tracing::debug!(
                    rate_hz = s.rate_hz,
                    frames = s.frames,
                    missed_frames = s.missed_frames,
                    gap_events = s.gap_events,
                    largest_gap = s.largest_gap,
                    errors = s.errors.total(),
                    published,
                    publish_errors,
                    "vicon stream"
                );
            }
        }
        let stats = ViconServiceStats {
            receiver: *self.capture.stats(),
            published,
            publish_errors,
            elapsed_s: sge_ipc::now_ns().saturating_sub(started) as f64 / 1e9,
        };
        tracing::info!(?stats, "vicon stopped");
        Ok(stats)
    }
}

fn log_error(
    e: &ViconParseError,
    stats: &ViconStats,
    limiter: &mut KindLimiter,
    now: u64,
    from: SocketAddr,
) {
    let kind = e.kind_index();
    if limiter.allow(kind, now) {
        tracing::warn!(
            kind = e.kind_name(),
            count = stats.errors.0[kind],
            %from,
            error = %e,
            "bad Vicon datagram dropped (logged at most once per second per kind)"
        );
    }
}
