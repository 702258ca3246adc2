//! Malformed datagrams on purpose: one per defect kind of the format, for
//! fault-injection tests (`sge mock vicon-malformed`, the service tests).
//!
//! # Examples
//!
//! ```
//! use sge_hal::vicon::faults::{malformed, Malformation};
//! use sge_hal::vicon::{encode, ViconObject, ViconPacket, ViconReceiver};
//!
//! let mut good = ViconPacket::new(10);
//! good.try_push(ViconObject::new("lid", [0.0, 150.0, 100.0], [0.0; 3])?)?;
//! let mut rx = ViconReceiver::new();
//! rx.receive(&encode(&good), 0)?;
//! for (i, m) in Malformation::ALL.iter().enumerate() {
//!     let bad = malformed(*m, &good, i as u32);
//!     let err = rx.receive(&bad, 0).unwrap_err();
//!     assert_eq!(err.kind_name(), m.kind_name()); // exactly the kind it injects
//! }
//! assert_eq!(rx.stats().errors.total(), Malformation::ALL.len() as u64);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use super::{
    encode, ViconObject, ViconPacket, HEADER_LEN, ITEM_HEADER_LEN, NAME_LEN, OBJECT_ITEM_LEN,
};

/// The nominal rate of the object stream (the simulated world's and a
/// typical Tracker setting): 100 Hz.
pub const NOMINAL_RATE_HZ: f64 = 100.0;

/// One misbehaviour of a sender.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Malformation {
    /// The datagram is cut short (inside the header or an item).
    Truncated,
    /// An item's data size is not 72.
    SizeMismatch,
    /// An item id other than 0.
    UnknownItem,
    /// A NaN or infinite pose value.
    NonFinite,
    /// An object name that is not UTF-8 (even variants) or fills all 24
    /// bytes without a NUL, i.e. is too long (odd variants).
    BadName,
    /// A frame number one older than the good packet's (send it after the
    /// good one).
    Stale,
}

impl Malformation {
    /// Every malformation, in the order of the command line's `--kind`.
    pub const ALL: [Malformation; 6] = [
        Malformation::Truncated,
        Malformation::SizeMismatch,
        Malformation::UnknownItem,
        Malformation::NonFinite,
        Malformation::BadName,
        Malformation::Stale,
    ];

    /// The command-line name (`truncated`, `size-mismatch`, `unknown-item`,
    /// `non-finite`, `bad-name`, `stale`).
    pub fn cli_name(self) -> &'static str {
        match self {
            Malformation::Truncated => "truncated",
            Malformation::SizeMismatch => "size-mismatch",
            Malformation::UnknownItem => "unknown-item",
            Malformation::NonFinite => "non-finite",
            Malformation::BadName => "bad-name",
            Malformation::Stale => "stale",
        }
    }

    /// The malformation of a command-line name.
    pub fn from_cli_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.cli_name() == name)
    }

    /// The receiver's error kind it produces
    /// ([`ViconParseError::kind_name`](super::ViconParseError::kind_name)).
    pub fn kind_name(self) -> &'static str {
        match self {
            Malformation::Truncated => "truncated",
            Malformation::SizeMismatch => "size_mismatch",
            Malformation::UnknownItem => "unknown_item_id",
            Malformation::NonFinite => "non_finite",
            Malformation::BadName => "bad_name",
            Malformation::Stale => "stale_frame",
        }
    }
}

/// The datagram of `good` damaged by `m`; `variant` varies where the damage
/// goes (which item, which field, how short). `good` should hold at least
/// one object (an empty packet can only be truncated or stale; the other
/// kinds then fall back to truncation). A [`Malformation::Stale`] datagram
/// is only stale once `good` (or a later frame) has been received.
pub fn malformed(m: Malformation, good: &ViconPacket, variant: u32) -> Vec<u8> {
    let mut b = encode(good);
    let items = good.objects().len();
    if items == 0 && !matches!(m, Malformation::Stale) {
        b.truncate(HEADER_LEN - 1);
        return b;
    }
    let v = variant as usize;
    let item = v % items.max(1);
    let at = HEADER_LEN + item * OBJECT_ITEM_LEN;
    match m {
        Malformation::Truncated => {
            // Somewhere in 0..len-1, never the full length.
            let cut = (v * 37 + 1) % b.len();
            b.truncate(cut);
        }
        Malformation::SizeMismatch => {
            let size: u16 = if v.is_multiple_of(2) { 71 } else { 200 };
            b[at + 1..at + 3].copy_from_slice(&size.to_le_bytes());
        }
        Malformation::UnknownItem => {
            b[at] = 1 + (v % 254) as u8;
        }
        Malformation::NonFinite => {
            let field = v % 6;
            let value = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][v % 3];
            let f = at + ITEM_HEADER_LEN + NAME_LEN + 8 * field;
            b[f..f + 8].copy_from_slice(&value.to_le_bytes());
        }
        Malformation::BadName => {
            let name = at + ITEM_HEADER_LEN;
            if v.is_multiple_of(2) {
                b[name] = 0xff; // never valid in UTF-8
                b[name + 1] = 0xfe;
            } else {
                b[name..name + NAME_LEN].fill(b'x'); // 24 bytes, no NUL
            }
        }
        Malformation::Stale => {
            let frame = good.frame_number.wrapping_sub(1);
            b[..4].copy_from_slice(&frame.to_le_bytes());
        }
    }
    b
}

/// A well-formed packet of frame `frame`: the paper box's four moving parts
/// (`button`, `lid`, `slider`, `switch`) at their home poses.
pub fn sample_packet(frame: u32) -> ViconPacket {
    let mut p = ViconPacket::new(frame);
    for (name, t) in [
        ("button", [-200.0, 0.0, 30.0]),
        ("lid", [0.0, 150.0, 100.0]),
        ("slider", [30.0, 0.0, 30.0]),
        ("switch", [-70.0, 0.0, 30.0]),
    ] {
        if let Ok(o) = ViconObject::new(name, t, [0.0; 3]) {
            let _ = p.try_push(o);
        }
    }
    p
}

/// What [`send_malformed`] sent.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct MalformedReport {
    /// Good datagrams sent (one before each bad one, and one at the end).
    pub good_sent: u64,
    /// Frame numbers of the good datagrams, in order.
    pub good_frames: Vec<u32>,
    /// Bad datagrams sent, per malformation, in [`Malformation::ALL`] order.
    pub bad_sent: [u64; 6],
}

impl MalformedReport {
    /// Bad datagrams sent in total.
    pub fn bad_total(&self) -> u64 {
        self.bad_sent.iter().sum()
    }
}

/// Sends `count` malformed datagrams from `socket` to `to`, cycling through
/// `kinds`, each right after a good one (frames `first_frame`,
/// `first_frame + 1`, …), then one last good datagram; `period` apart.
/// An empty `kinds` sends only good datagrams.
///
/// # Errors
/// The socket's send error.
pub fn send_malformed(
    socket: &UdpSocket,
    to: SocketAddr,
    kinds: &[Malformation],
    count: u64,
    first_frame: u32,
    period: Duration,
) -> io::Result<MalformedReport> {
    let mut report = MalformedReport::default();
    let mut frame = first_frame;
    let send_good = |frame: u32, report: &mut MalformedReport| -> io::Result<ViconPacket> {
        let good = sample_packet(frame);
        socket.send_to(&encode(&good), to)?;
        report.good_sent += 1;
        report.good_frames.push(frame);
        Ok(good)
    };
    for i in 0..count {
        let good = send_good(frame, &mut report)?;
        std::thread::sleep(period);
        if let Some(m) = kinds.get((i % kinds.len().max(1) as u64) as usize) {
            socket.send_to(&malformed(*m, &good, i as u32), to)?;
            if let Some(slot) = Malformation::ALL.iter().position(|k| k == m) {
                report.bad_sent[slot] += 1;
            }
            std::thread::sleep(period);
        }
        frame = frame.wrapping_add(1);
    }
    send_good(frame, &mut report)?;
    Ok(report)
}

/// What [`flood`] sent.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FloodReport {
    /// Datagrams sent.
    pub sent: u64,
    /// The first and last frame numbers.
    pub first_frame: u32,
    /// The last frame number sent.
    pub last_frame: u32,
    /// Wall time, seconds.
    pub elapsed_s: f64,
    /// `sent / elapsed_s`.
    pub achieved_hz: f64,
}

/// Sends good packets ([`sample_packet`], consecutive frame numbers from
/// `first_frame`) at `rate_hz` for `duration` or until `max_packets` are
/// sent, whichever comes first. A rate of 0 or infinity sends as fast as
/// the socket takes them.
///
/// # Errors
/// The socket's send error.
pub fn flood(
    socket: &UdpSocket,
    to: SocketAddr,
    rate_hz: f64,
    duration: Duration,
    max_packets: u64,
    first_frame: u32,
) -> io::Result<FloodReport> {
    let start = Instant::now();
    let paced = rate_hz.is_finite() && rate_hz > 0.0;
    let mut buf = encode(&sample_packet(first_frame));
    let mut r = FloodReport {
        first_frame,
        last_frame: first_frame,
        ..FloodReport::default()
    };
    while r.sent < max_packets {
        let now = start.elapsed();
        if now >= duration {
            break;
        }
        if paced {
            let due = Duration::from_secs_f64(r.sent as f64 / rate_hz);
            if due > now {
                std::thread::sleep(due - now);
            }
        }
        let frame = first_frame.wrapping_add(r.sent as u32);
        buf[..4].copy_from_slice(&frame.to_le_bytes());
        socket.send_to(&buf, to)?;
        r.sent += 1;
        r.last_frame = frame;
    }
    r.elapsed_s = start.elapsed().as_secs_f64();
    if r.elapsed_s > 0.0 {
        r.achieved_hz = r.sent as f64 / r.elapsed_s;
    }
    Ok(r)
}
