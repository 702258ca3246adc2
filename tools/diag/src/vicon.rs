//! `sge vicon listen`: what is arriving on the Vicon UDP port — objects,
//! rates, gaps and error counts by kind (docs/ingest.md).
//!
//! ```text
//! sge vicon listen [--bind 0.0.0.0:51001] [--seconds 5] [--json]
//! ```
//!
//! It binds the port itself, so stop `sge-vicon` first (or send to another
//! port). Nothing is published.
//!
//! # Examples
//!
//! ```
//! use std::time::Duration;
//! use sge_hal::vicon::{encode, faults, ViconUdpSource};
//! use sge_diag::vicon::listen;
//!
//! let source = ViconUdpSource::bind("127.0.0.1:0".parse()?, Duration::from_millis(10))?;
//! let to = source.local_addr()?;
//! let tx = std::net::UdpSocket::bind("127.0.0.1:0")?;
//! for f in 1..=3 {
//!     tx.send_to(&encode(&faults::sample_packet(f)), to)?;
//! }
//! tx.send_to(b"junk", to)?;
//! let report = listen(&source, Duration::from_millis(200))?;
//! assert_eq!(report.accepted, 3);
//! assert_eq!(report.errors["truncated"], 1);
//! assert_eq!(report.objects.len(), 4); // button, lid, slider, switch
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

use serde::Serialize;
use sge_hal::vicon::{ViconReceiver, ViconUdpSource, MAX_DATAGRAM};

type Result<T, E = ListenError> = std::result::Result<T, E>;

/// Why `sge vicon listen` failed.
#[derive(Debug, thiserror::Error)]
pub enum ListenError {
    /// `--seconds` out of range.
    #[error("--seconds must be in (0, 3600], got {0}")]
    Seconds(f64),
    /// The port could not be bound (the message says who holds it).
    #[error(transparent)]
    Bind(#[from] sge_hal::vicon::ViconBindError),
    /// Receiving failed.
    #[error("UDP receive failed: {0}")]
    Receive(#[source] std::io::Error),
    /// JSON output could not be made.
    #[error("cannot encode JSON: {0}")]
    Json(#[from] serde_json::Error),
}

/// `sge vicon …`.
#[derive(Debug, clap::Args)]
pub struct ViconCli {
    /// The diagnostic.
    #[command(subcommand)]
    pub command: ViconCommand,
}

/// Vicon diagnostics.
#[derive(Debug, clap::Subcommand)]
pub enum ViconCommand {
    /// Listens on the object-stream port and reports what arrives.
    Listen {
        /// UDP address to listen on.
        #[arg(long, default_value = sge_hal::vicon::DEFAULT_VICON_ADDR)]
        bind: SocketAddr,
        /// How long, seconds.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
}

/// One object seen.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ObjectSeen {
    /// Its name.
    pub name: String,
    /// Accepted datagrams that carried it.
    pub samples: u64,
    /// Its last translation, mm.
    pub last_translation_mm: [f64; 3],
    /// Its last rotation, Euler XYZ rad.
    pub last_euler_xyz_rad: [f64; 3],
}

/// What [`listen`] saw.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ListenReport {
    /// The address listened on.
    pub bind: String,
    /// Listening time, seconds.
    pub elapsed_s: f64,
    /// Datagrams read.
    pub datagrams: u64,
    /// Datagrams accepted.
    pub accepted: u64,
    /// Distinct frames accepted.
    pub frames: u64,
    /// Frames per second over the listening time.
    pub mean_rate_hz: f64,
    /// The receiver's smoothed arrival rate at the end.
    pub rate_hz: f64,
    /// Frame numbers skipped.
    pub missed_frames: u64,
    /// Number of skips.
    pub gap_events: u64,
    /// The largest skip.
    pub largest_gap: u64,
    /// Sender restarts detected.
    pub restarts: u64,
    /// First and last accepted frame numbers.
    pub frame_range: Option<(u32, u32)>,
    /// Errors by kind (every kind, zeros included).
    pub errors: BTreeMap<String, u64>,
    /// Objects by name.
    pub objects: Vec<ObjectSeen>,
    /// Senders by address, datagrams each.
    pub senders: BTreeMap<String, u64>,
}

/// Reads datagrams from `source` for `duration` and sums them up.
///
/// # Errors
/// The socket's error.
pub fn listen(source: &ViconUdpSource, duration: Duration) -> Result<ListenReport> {
    let mut rx = ViconReceiver::new();
    let mut buf = [0u8; MAX_DATAGRAM];
    let mut objects: BTreeMap<String, ObjectSeen> = BTreeMap::new();
    let mut senders: BTreeMap<String, u64> = BTreeMap::new();
    let mut first = None;
    let mut last = None;
    let start = Instant::now();
    while start.elapsed() < duration {
        let Some((n, from)) = source.recv(&mut buf).map_err(ListenError::Receive)? else {
            continue;
        };
        *senders.entry(from.to_string()).or_default() += 1;
        let now = u64::try_from(start.elapsed().as_nanos()).unwrap_or(u64::MAX);
        if let Ok(p) = rx.receive(&buf[..n], now) {
            first.get_or_insert(p.frame_number);
            last = Some(p.frame_number);
            for o in p.objects() {
                let e = objects
                    .entry(o.name().to_string())
                    .or_insert_with(|| ObjectSeen {
                        name: o.name().to_string(),
                        samples: 0,
                        last_translation_mm: [0.0; 3],
                        last_euler_xyz_rad: [0.0; 3],
                    });
                e.samples += 1;
                e.last_translation_mm = o.translation_mm;
                e.last_euler_xyz_rad = o.euler_xyz_rad;
            }
        }
    }
    let elapsed_s = start.elapsed().as_secs_f64();
    let s = rx.stats();
    Ok(ListenReport {
        bind: source
            .local_addr()
            .map(|a| a.to_string())
            .unwrap_or_default(),
        elapsed_s,
        datagrams: s.datagrams,
        accepted: s.accepted,
        frames: s.frames,
        mean_rate_hz: if elapsed_s > 0.0 {
            s.frames as f64 / elapsed_s
        } else {
            0.0
        },
        rate_hz: s.rate_hz,
        missed_frames: s.missed_frames,
        gap_events: s.gap_events,
        largest_gap: s.largest_gap,
        restarts: s.restarts,
        frame_range: first.zip(last),
        errors: s.errors.iter().map(|(k, n)| (k.to_string(), n)).collect(),
        objects: objects.into_values().collect(),
        senders,
    })
}

/// The report as text.
pub fn render_text(r: &ListenReport) -> String {
    let mut out = format!(
        "listened on {} for {:.1} s: {} datagrams, {} accepted, {} frames\n\
         rate {:.1} Hz (mean), {:.1} Hz (last, smoothed); missed {} frames in {} gaps (largest {}), {} restarts\n",
        r.bind,
        r.elapsed_s,
        r.datagrams,
        r.accepted,
        r.frames,
        r.mean_rate_hz,
        r.rate_hz,
        r.missed_frames,
        r.gap_events,
        r.largest_gap,
        r.restarts
    );
    if let Some((a, b)) = r.frame_range {
        out += &format!("frames {a}..={b}\n");
    }
    out += "errors:";
    for (k, n) in &r.errors {
        out += &format!(" {k}={n}");
    }
    out += "\n";
    if r.objects.is_empty() {
        out += "no objects seen (is the sender pointed at this address?)\n";
    }
    for o in &r.objects {
        let t = o.last_translation_mm;
        let e = o.last_euler_xyz_rad;
        out += &format!(
            "  {:<24} {:>7} samples  t = ({:.1}, {:.1}, {:.1}) mm  rot = ({:.3}, {:.3}, {:.3}) rad\n",
            o.name, o.samples, t[0], t[1], t[2], e[0], e[1], e[2]
        );
    }
    for (s, n) in &r.senders {
        out += &format!("  from {s}: {n} datagrams\n");
    }
    out
}

/// Runs `sge vicon …`.
///
/// # Errors
/// Bad arguments or a busy port (with the advice of
/// [`ViconBindError`](sge_hal::vicon::ViconBindError)).
pub fn command(cli: &ViconCli) -> Result<()> {
    match &cli.command {
        ViconCommand::Listen {
            bind,
            seconds,
            json,
        } => {
            if !(*seconds > 0.0 && *seconds <= 3600.0) {
                return Err(ListenError::Seconds(*seconds));
            }
            let source = ViconUdpSource::bind(*bind, Duration::from_millis(50))?;
            let report = listen(&source, Duration::from_secs_f64(*seconds))?;
            if *json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print!("{}", render_text(&report));
            }
        }
    }
    Ok(())
}
