//! `sge mock …`: small mock publishers with one misbehaviour each, for
//! fault-injection tests of the sensor services (docs/ingest.md).
//!
//! Every Vicon mock sends only to `--to` (default loopback
//! `127.0.0.1:51001`, where `sge-vicon` listens in the default graph) and
//! is bounded in count or time; `frames` publishes on the prefix given.
//!
//! ```text
//! sge mock vicon-replay rec.sgevpkt [--to ADDR] [--speed 1]
//! sge mock vicon-malformed --kind truncated|size-mismatch|unknown-item|non-finite|bad-name|stale|all [--to ADDR] [--count 60]
//! sge mock vicon-flood [--rate-x 10] [--seconds 5] [--to ADDR]
//! sge mock vicon-record --bind 0.0.0.0:51001 --seconds 10 --out rec.sgevpkt
//! sge mock frames --width 4000 --height 3000 [--count 5] [--prefix sge_]
//! sge mock topic TOPIC --behavior nominal|garbage|flood|silent|crash-after|hang-after-init|ignore-sigterm|slow-consumer [--seconds 5] [--rate-x 10]
//! ```
//!
//! # Examples
//!
//! ```
//! use sge_rig::mock::parse_kinds;
//! use sge_hal::vicon::faults::Malformation;
//! assert_eq!(parse_kinds("all").unwrap().len(), 6);
//! assert_eq!(parse_kinds("stale").unwrap(), vec![Malformation::Stale]);
//! assert!(parse_kinds("nonsense").is_err());
//! ```

use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::error::{RigError, Step};

use clap::{Args, Subcommand};
use sge_hal::camera::{render_scene, BoxScene, LedColour};
use sge_hal::vicon::faults::{self, Malformation, NOMINAL_RATE_HZ};
use sge_hal::vicon::record::{self, PacketReader, PacketWriter};
use sge_hal::vicon::ViconUdpSource;

type Result<T, E = RigError> = std::result::Result<T, E>;

pub mod topic;

/// The longest any timed mock runs, seconds.
pub const MAX_SECONDS: f64 = 3600.0;
/// The most datagrams or frames a counted mock sends.
pub const MAX_COUNT: u64 = 1_000_000;

/// `sge mock`.
#[derive(Debug, Args)]
pub struct MockArgs {
    /// Which mock.
    #[command(subcommand)]
    pub command: MockCommand,
}

/// The mocks.
#[derive(Debug, Subcommand)]
pub enum MockCommand {
    /// Replays a packet file (see `vicon-record`) at its original rate or faster.
    ViconReplay {
        /// The packet file.
        file: PathBuf,
        /// Where to send.
        #[arg(long, default_value = "127.0.0.1:51001")]
        to: SocketAddr,
        /// Speed-up: 1 = the recorded spacing, 10 = ten times faster, 0 = as fast as possible.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
    },
    /// Sends malformed datagrams of one kind (or all), each after a good one.
    ViconMalformed {
        /// truncated, size-mismatch, unknown-item, non-finite, bad-name, stale or all.
        #[arg(long, default_value = "all")]
        kind: String,
        /// Where to send.
        #[arg(long, default_value = "127.0.0.1:51001")]
        to: SocketAddr,
        /// Malformed datagrams to send (each preceded by a good one; one more good one ends).
        #[arg(long, default_value_t = 60)]
        count: u64,
        /// Milliseconds between datagrams.
        #[arg(long, default_value_t = 10)]
        period_ms: u64,
        /// Frame number of the first good datagram.
        #[arg(long, default_value_t = 1)]
        first_frame: u32,
    },
    /// Sends good packets at a multiple of the nominal 100 Hz.
    ViconFlood {
        /// Multiple of 100 Hz.
        #[arg(long, default_value_t = 10.0)]
        rate_x: f64,
        /// How long, seconds.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// Where to send.
        #[arg(long, default_value = "127.0.0.1:51001")]
        to: SocketAddr,
    },
    /// Records the datagrams arriving on an address into a packet file.
    ViconRecord {
        /// Address to listen on (stop sge-vicon first, or record on another port).
        #[arg(long)]
        bind: SocketAddr,
        /// How long, seconds.
        #[arg(long)]
        seconds: f64,
        /// The packet file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// A mock publisher (or never-reading subscriber) on any fixed-size topic
    /// of the registry, with one misbehaviour.
    Topic {
        /// The topic, e.g. sge/mocap/frame (`sge graph --topics` lists them).
        topic: String,
        /// What the mock does.
        #[arg(long, value_enum, default_value = "nominal")]
        behavior: topic::Behavior,
        /// Stop after this many seconds.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// `flood`: times the topic's nominal rate (10, 100).
        #[arg(long, default_value_t = 10.0)]
        rate_x: f64,
        /// `crash-after`: samples before the abort.
        #[arg(long, default_value_t = 10)]
        count: u64,
        /// `silent`: seconds of nominal samples before the silence.
        #[arg(long, default_value_t = 1.0)]
        lead_s: f64,
        /// `silent`: seconds without samples.
        #[arg(long, default_value_t = 3.0)]
        silent_s: f64,
        /// The node's name (e.g. the real publisher's, for a stale restart).
        #[arg(long)]
        node_name: Option<String>,
        /// iceoryx2 prefix (default: env SGE_IOX2_PREFIX, else `sge_`).
        #[arg(long)]
        prefix: Option<String>,
    },
    /// Publishes synthetic camera frames of a chosen size on `sge/sim/camera_raw`.
    Frames {
        /// Width in pixels.
        #[arg(long)]
        width: u32,
        /// Height in pixels.
        #[arg(long)]
        height: u32,
        /// Frames to publish.
        #[arg(long, default_value_t = 10)]
        count: u64,
        /// Milliseconds between frames.
        #[arg(long, default_value_t = 100)]
        period_ms: u64,
        /// LED colour drawn (white, red, yellow, green, blue).
        #[arg(long, default_value = "red")]
        light: String,
        /// iceoryx2 prefix (default: env SGE_IOX2_PREFIX, else `sge_`).
        #[arg(long)]
        prefix: Option<String>,
    },
}

/// Parses `--kind`: one kind's name, or `all`.
///
/// # Errors
/// An unknown name, with the list of valid ones.
pub fn parse_kinds(kind: &str) -> Result<Vec<Malformation>> {
    if kind == "all" {
        return Ok(Malformation::ALL.to_vec());
    }
    match Malformation::from_cli_name(kind) {
        Some(m) => Ok(vec![m]),
        None => {
            let names: Vec<&str> = Malformation::ALL.iter().map(|m| m.cli_name()).collect();
            Err(RigError::Usage(format!(
                "unknown --kind {kind:?}: expected one of {} or all",
                names.join(", ")
            )))
        }
    }
}

fn check_seconds(s: f64) -> Result<Duration> {
    if !(s > 0.0 && s <= MAX_SECONDS) {
        return Err(RigError::Usage(format!(
            "--seconds must be in (0, {MAX_SECONDS}], got {s}"
        )));
    }
    Ok(Duration::from_secs_f64(s))
}

fn check_count(n: u64) -> Result<u64> {
    if n > MAX_COUNT {
        return Err(RigError::Usage(format!(
            "--count must be at most {MAX_COUNT}, got {n}"
        )));
    }
    Ok(n)
}

fn sender_for(to: SocketAddr) -> Result<UdpSocket> {
    let local: SocketAddr = if to.is_ipv4() {
        "0.0.0.0:0".parse::<SocketAddr>()?
    } else {
        "[::]:0".parse::<SocketAddr>()?
    };
    UdpSocket::bind(local).step(format!("cannot open a UDP socket to send to {to}"))
}

/// Runs `sge mock …`; prints a one-line summary on stdout.
///
/// # Errors
/// Bad arguments, files or sockets.
pub fn command(args: &MockArgs) -> Result<()> {
    match &args.command {
        MockCommand::ViconReplay { file, to, speed } => vicon_replay(file, *to, *speed),
        MockCommand::ViconMalformed {
            kind,
            to,
            count,
            period_ms,
            first_frame,
        } => vicon_malformed(kind, *to, *count, *period_ms, *first_frame),
        MockCommand::ViconFlood {
            rate_x,
            seconds,
            to,
        } => vicon_flood(*rate_x, *seconds, *to),
        MockCommand::ViconRecord { bind, seconds, out } => vicon_record(*bind, *seconds, out),
        MockCommand::Topic {
            topic,
            behavior,
            seconds,
            rate_x,
            count,
            lead_s,
            silent_s,
            node_name,
            prefix,
        } => {
            let m = topic::TopicMock {
                topic: topic.clone(),
                behavior: *behavior,
                seconds: *seconds,
                rate_x: *rate_x,
                count: check_count(*count)?,
                lead_s: *lead_s,
                silent_s: *silent_s,
                node_name: node_name.clone(),
                prefix: prefix.clone(),
            };
            topic_mock(&m)
        }
        MockCommand::Frames {
            width,
            height,
            count,
            period_ms,
            light,
            prefix,
        } => frames_mock(
            *width,
            *height,
            *count,
            *period_ms,
            light,
            prefix.as_deref(),
        ),
    }
}

/// `sge mock vicon-replay`: replays a packet file to `to`.
fn vicon_replay(file: &Path, to: SocketAddr, speed: f64) -> Result<()> {
    if !(speed.is_finite() && speed >= 0.0) {
        return Err(RigError::Usage(format!(
            "--speed must be ≥ 0 (0 = as fast as possible), got {speed}"
        )));
    }
    let f = std::fs::File::open(file)
        .step(format!("cannot open the packet file {}", file.display()))?;
    let reader = PacketReader::new(std::io::BufReader::new(f))
        .step(format!("reading {}", file.display()))?;
    let sock = sender_for(to)?;
    let s = record::replay(reader, &sock, to, speed, &|| false)
        .step(format!("replaying {} to {to}", file.display()))?;
    println!(
        "vicon-replay: {} datagrams ({} bytes) to {to} in {:.3} s, at most {:.2} ms late",
        s.packets, s.bytes, s.elapsed_s, s.max_late_ms
    );
    Ok(())
}

/// `sge mock vicon-malformed`: malformed datagrams of the kinds named, each
/// after a good one.
fn vicon_malformed(
    kind: &str,
    to: SocketAddr,
    count: u64,
    period_ms: u64,
    first_frame: u32,
) -> Result<()> {
    let kinds = parse_kinds(kind)?;
    let sock = sender_for(to)?;
    let r = faults::send_malformed(
        &sock,
        to,
        &kinds,
        check_count(count)?,
        first_frame,
        Duration::from_millis(period_ms),
    )
    .step(format!("sending to {to}"))?;
    let per_kind: Vec<String> = Malformation::ALL
        .iter()
        .zip(r.bad_sent)
        .filter(|(_, n)| *n > 0)
        .map(|(m, n)| format!("{}={n}", m.kind_name()))
        .collect();
    println!(
        "vicon-malformed: {} good and {} bad datagrams to {to} ({})",
        r.good_sent,
        r.bad_total(),
        per_kind.join(" ")
    );
    Ok(())
}

/// `sge mock vicon-flood`: good packets at `rate_x` × 100 Hz for `seconds`.
fn vicon_flood(rate_x: f64, seconds: f64, to: SocketAddr) -> Result<()> {
    if !(rate_x.is_finite() && rate_x > 0.0 && rate_x <= 1000.0) {
        return Err(RigError::Usage(format!(
            "--rate-x must be in (0, 1000], got {rate_x}"
        )));
    }
    let duration = check_seconds(seconds)?;
    let sock = sender_for(to)?;
    let r = faults::flood(
        &sock,
        to,
        rate_x * NOMINAL_RATE_HZ,
        duration,
        MAX_COUNT * 100,
        1,
    )
    .step(format!("sending to {to}"))?;
    println!(
        "vicon-flood: {} datagrams (frames {}..={}) to {to} in {:.3} s = {:.0} Hz ({:.1}× nominal)",
        r.sent,
        r.first_frame,
        r.last_frame,
        r.elapsed_s,
        r.achieved_hz,
        r.achieved_hz / NOMINAL_RATE_HZ
    );
    Ok(())
}

/// `sge mock vicon-record`: the datagrams arriving on `bind` into `out`.
fn vicon_record(bind: SocketAddr, seconds: f64, out: &Path) -> Result<()> {
    let duration = check_seconds(seconds)?;
    let source = ViconUdpSource::bind(bind, Duration::from_millis(50))?;
    let f = std::fs::File::create(out).step(format!("cannot create {}", out.display()))?;
    let mut w = PacketWriter::new(std::io::BufWriter::new(f))?;
    let s = record::record(&source, &mut w, duration, &|| false)
        .step(format!("recording into {}", out.display()))?;
    w.finish().step(format!("writing {}", out.display()))?;
    println!(
        "vicon-record: {} datagrams ({} bytes) from {bind} into {}",
        s.packets,
        s.bytes,
        out.display()
    );
    Ok(())
}

/// `sge mock topic`: runs the topic mock `m`.
fn topic_mock(m: &topic::TopicMock) -> Result<()> {
    let r = topic::run(m)?;
    println!(
        "topic {} ({:?}): {} samples sent, {} failed",
        m.topic, m.behavior, r.sent, r.failed
    );
    Ok(())
}

/// `sge mock frames`: `count` rendered frames of `width × height`.
fn frames_mock(
    width: u32,
    height: u32,
    count: u64,
    period_ms: u64,
    light: &str,
    prefix: Option<&str>,
) -> Result<()> {
    let light = LedColour::from_name(light).ok_or_else(|| {
        RigError::Usage(format!(
            "unknown --light {light:?}: white, red, yellow, green or blue"
        ))
    })?;
    let n = publish_frames(
        prefix,
        width,
        height,
        check_count(count)?,
        Duration::from_millis(period_ms),
        Some(light),
        Duration::from_millis(500),
    )?;
    println!(
        "frames: {n} frames of {width}×{height} ({} bytes each) on sge/sim/camera_raw",
        u64::from(width) * u64::from(height) * 3
    );
    Ok(())
}

/// Publishes `count` rendered box frames of `width × height` on
/// `sge/sim/camera_raw` (node `sge-mock-frames`), `period` apart, rendered
/// into the loaned slice, then keeps the publisher for `linger` (a frame
/// whose publisher is gone can no longer be read). Returns the frames sent.
///
/// # Errors
/// A zero size, or an IPC failure.
pub fn publish_frames(
    prefix: Option<&str>,
    width: u32,
    height: u32,
    count: u64,
    period: Duration,
    light: Option<LedColour>,
    linger: Duration,
) -> Result<u64> {
    let len = (width as usize)
        .checked_mul(height as usize)
        .and_then(|p| p.checked_mul(3))
        .filter(|l| *l > 0 && *l <= u32::MAX as usize)
        .ok_or_else(|| {
            RigError::Usage(format!("frame size {width}×{height} is empty or too large"))
        })?;
    let prefix = sge_ipc::Prefix::resolve(prefix)?;
    let node = sge_ipc::node("sge-mock-frames", &prefix.config())?;
    let mut publisher =
        sge_ipc::FramePublisher::create(&node, &sge_ipc::topic::SIM_CAMERA_RAW, len, 99)?;
    let scene = BoxScene::for_size(width, height);
    let mut sent = 0;
    for i in 0..count {
        let loan = publisher
            .loan(len)
            .step(format!("cannot loan a {len}-byte frame"))?;
        let mut sample = loan.write_from_fn(|_| 0);
        render_scene(&scene, light, sample.payload_mut()).step("cannot render")?;
        let info = sge_ipc::FrameInfo::rgb3(width, height, i);
        publisher.send(sample, info, sge_ipc::now_ns())?;
        sent += 1;
        if i + 1 < count {
            std::thread::sleep(period);
        }
    }
    std::thread::sleep(linger);
    Ok(sent)
}

#[cfg(test)]
mod tests {
    use super::*;

    // `sge mock frames` against the camera pipeline is a system test:
    // tests/tests/mock_frames.rs (sge-tools depends on no service crate).

    #[test]
    fn bounds_are_enforced() {
        assert!(check_seconds(0.0).is_err());
        assert!(check_seconds(MAX_SECONDS + 1.0).is_err());
        assert!(check_count(MAX_COUNT + 1).is_err());
        assert!(publish_frames(None, 0, 10, 1, Duration::ZERO, None, Duration::ZERO).is_err());
    }
}
