//! # Examples
//!
//! ```
//! use sge_hal::vicon::{encode, parse, ViconObject, ViconPacket, ViconParseError, ViconReceiver};
//!
//! // What Vicon Tracker (or the simulated world) sends: one packet per frame.
//! let mut packet = ViconPacket::new(1042);
//! packet.try_push(ViconObject::new("slider", [30.0, 0.0, 30.0], [0.0, 0.0, 0.0])?)?;
//! packet.try_push(ViconObject::new("lid", [0.0, 150.0, 100.0], [1.2, 0.0, 0.0])?)?;
//! let bytes = encode(&packet);
//! assert_eq!(bytes.len(), 5 + 2 * 75);
//!
//! // The pure parser: bytes in, packet or exactly one error kind out.
//! let parsed = parse(&bytes)?;
//! assert_eq!(parsed, packet);
//! assert_eq!(parsed.objects()[1].name(), "lid");
//! let q = parsed.objects()[1].rotation_quat(); // x, y, z, w
//! assert!((q[0] - (0.6f64).sin()).abs() < 1e-12 && (q[3] - (0.6f64).cos()).abs() < 1e-12);
//! assert_eq!(parse(&bytes[..40]), Err(ViconParseError::Truncated { needed: 155, got: 40 }));
//!
//! // The stateful receiver also rejects frames older than the last one and
//! // measures gaps and rate; time (ns) is passed in, it has no clock.
//! let mut rx = ViconReceiver::new();
//! rx.receive(&bytes, 0)?;
//! let older = encode(&ViconPacket::new(1041));
//! assert!(matches!(rx.receive(&older, 10_000_000), Err(ViconParseError::StaleFrame { .. })));
//! rx.receive(&encode(&ViconPacket::new(1046)), 30_000_000)?; // 1043..=1045 missed
//! assert_eq!(rx.stats().missed_frames, 3);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The Vicon Tracker **UDP Object Stream**: its packet format, a pure
//! parser and encoder ([`parse`], [`encode`]), a stateful receiver
//! ([`ViconReceiver`]: frame order, gaps, rate, error counts), a plain
//! `std` UDP socket wrapper ([`ViconUdpSource`]), the two behind the
//! [`MotionCapture`] device trait ([`ViconCapture`]), packet files for recording
//! and replaying datagrams ([`record`]) and deliberately malformed datagrams
//! for fault-injection tests ([`faults`]). `docs/ingest.md` describes the
//! format, the error kinds and the tools built on them.
//!
//! # The format
//!
//! Little-endian, packed (no padding anywhere). One datagram:
//!
//! | offset | type | field |
//! |---:|---|---|
//! | 0 | `u32` | frame number |
//! | 4 | `u8` | items in this block (n) |
//! | 5 + 75·i | `u8` | item id (0 = object; nothing else is defined) |
//! | 6 + 75·i | `u16` | item data size: 72 for an object |
//! | 8 + 75·i | `char[24]` | object name, NUL-terminated, NUL-padded |
//! | 32 + 75·i | `f64` × 3 | translation X, Y, Z, millimetres |
//! | 56 + 75·i | `f64` × 3 | rotation X, Y, Z, radians (Euler XYZ) |
//!
//! A datagram is exactly `5 + 75·n` bytes. A frame with more objects than
//! fit in one datagram is sent as several datagrams with the same frame
//! number, so equal frame numbers are not stale; only *older* ones are.
//!
//! # Decisions
//!
//! - **Rotation.** The three angles `(rx, ry, rz)` are turned into a rotation
//!   with nalgebra's `Rotation3::from_euler_angles(rx, ry, rz)`, i.e.
//!   `R = Rz(rz)·Ry(ry)·Rx(rx)` (rotate about the fixed X axis, then Y, then
//!   Z), and reported as a unit quaternion `[x, y, z, w]` with `w ≥ 0`.
//! - **Names** must be valid UTF-8, non-empty, and end with a NUL inside the
//!   24 bytes (so at most 23 bytes of text). Bytes after the first NUL are
//!   ignored (some senders do not zero them).
//! - **Trailing bytes** after the last item are an error
//!   ([`ViconParseError::TrailingBytes`]): a datagram longer than its items
//!   is a different, broken format, and guessing would hide that.
//! - **Capacity.** At most [`MAX_OBJECTS`] (32, the size of
//!   `sge::MocapFrame`) objects per datagram; more is
//!   [`ViconParseError::TooManyItems`], never a silent cut.
//! - Parsing never panics and never allocates: [`ViconPacket`] is a
//!   fixed-size value.

mod capture;
pub mod faults;
mod receiver;
pub mod record;
mod udp;

#[cfg(test)]
mod tests;

pub use capture::{MocapEvent, MocapRead, MotionCapture, ViconCapture};
pub use receiver::{
    ViconErrorCounts, ViconReceiver, ViconStats, DEFAULT_RESTART_WINDOW, SUSPECT_JUMP,
};
pub use udp::{ViconBindError, ViconUdpSource, DEFAULT_VICON_ADDR, MAX_DATAGRAM};

use nalgebra::{Rotation3, UnitQuaternion};
use thiserror::Error;

/// Bytes of the packet header (frame number and item count).
pub const HEADER_LEN: usize = 5;
/// Bytes of one item header (id and data size).
pub const ITEM_HEADER_LEN: usize = 3;
/// The item data size of an object item: name (24) + six `f64` (48).
pub const OBJECT_DATA_LEN: usize = 72;
/// Bytes of one object item, header included.
pub const OBJECT_ITEM_LEN: usize = ITEM_HEADER_LEN + OBJECT_DATA_LEN;
/// Bytes of the name field.
pub const NAME_LEN: usize = 24;
/// The item id of an object.
pub const ITEM_ID_OBJECT: u8 = 0;
/// Most objects one [`ViconPacket`] holds (the capacity of `sge::MocapFrame`).
pub const MAX_OBJECTS: usize = 32;

/// Why an object name is not valid on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NameDefect {
    /// The bytes before the first NUL are not UTF-8.
    NotUtf8,
    /// No NUL in the 24 bytes: the name is not terminated (23 bytes at most).
    NoNul,
    /// The name has more than 23 bytes (only when building a name).
    TooLong,
    /// The first byte is NUL.
    Empty,
}

impl std::fmt::Display for NameDefect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NameDefect::NotUtf8 => "not UTF-8",
            NameDefect::NoNul => "no NUL terminator within 24 bytes",
            NameDefect::TooLong => "longer than 23 bytes",
            NameDefect::Empty => "empty",
        })
    }
}

/// Why a datagram is not a valid Vicon object-stream packet. Exactly one
/// kind per defect, so a receiver can count each; the first defect found
/// (scanning from the start) is reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Error)]
pub enum ViconParseError {
    /// Shorter than the header or than the items it announces.
    #[error("truncated Vicon packet: {needed} bytes needed, {got} received (check the sender's max packet size)")]
    Truncated {
        /// Bytes the header (or the item in progress) requires.
        needed: usize,
        /// Bytes received.
        got: usize,
    },
    /// An object item whose data size is not 72.
    #[error("Vicon item {item}: data size {size}, expected 72 for an object item (not the UDP object stream format?)")]
    SizeMismatch {
        /// Index of the item in the packet.
        item: usize,
        /// The data size it declares.
        size: u16,
    },
    /// An item id other than 0 (object).
    #[error("Vicon item {item}: unknown item id {id} (only 0 = object is defined)")]
    UnknownItemId {
        /// Index of the item.
        item: usize,
        /// The id found.
        id: u8,
    },
    /// A translation or rotation is NaN or infinite.
    #[error("Vicon item {item}: non-finite pose value (NaN or infinity)")]
    NonFinite {
        /// Index of the item.
        item: usize,
    },
    /// The object name is not a valid name.
    #[error("Vicon item {item}: bad object name ({defect})")]
    BadName {
        /// Index of the item.
        item: usize,
        /// What is wrong with it.
        defect: NameDefect,
    },
    /// More items than [`MAX_OBJECTS`].
    #[error("Vicon packet announces {count} items; at most {max} are supported per packet")]
    TooManyItems {
        /// Items announced.
        count: u8,
        /// [`MAX_OBJECTS`].
        max: usize,
    },
    /// Bytes after the last announced item.
    #[error("Vicon packet has {extra} bytes after its {items} items (not the UDP object stream format?)")]
    TrailingBytes {
        /// Items announced.
        items: u8,
        /// Surplus bytes.
        extra: usize,
    },
    /// The frame number is older than the last accepted one
    /// ([`ViconReceiver`] only; [`parse`] has no memory).
    #[error("stale Vicon frame {frame}: frame {last} was already received (reordered or duplicated datagram)")]
    StaleFrame {
        /// The frame number of this packet.
        frame: u32,
        /// The last accepted frame number.
        last: u32,
    },
    /// The frame number jumps more than [`SUSPECT_JUMP`]
    /// frames ahead of the last one: held until the next frame confirms it
    /// ([`ViconReceiver`] only).
    #[error("Vicon frame {frame} jumps ahead of frame {last}: held until the next frame confirms it (a bad datagram costs one frame, not the stream)")]
    FrameJump {
        /// The frame number of this packet.
        frame: u32,
        /// The last accepted frame number.
        last: u32,
    },
}

impl ViconParseError {
    /// Every kind, for counters, in [`ViconParseError::kind_index`] order.
    pub const KIND_NAMES: [&'static str; 9] = [
        "truncated",
        "size_mismatch",
        "unknown_item_id",
        "non_finite",
        "bad_name",
        "too_many_items",
        "trailing_bytes",
        "stale_frame",
        "frame_jump",
    ];

    /// A stable index of the error kind in `0..9` (see
    /// [`KIND_NAMES`](Self::KIND_NAMES)).
    pub fn kind_index(&self) -> usize {
        match self {
            ViconParseError::Truncated { .. } => 0,
            ViconParseError::SizeMismatch { .. } => 1,
            ViconParseError::UnknownItemId { .. } => 2,
            ViconParseError::NonFinite { .. } => 3,
            ViconParseError::BadName { .. } => 4,
            ViconParseError::TooManyItems { .. } => 5,
            ViconParseError::TrailingBytes { .. } => 6,
            ViconParseError::StaleFrame { .. } => 7,
            ViconParseError::FrameJump { .. } => 8,
        }
    }

    /// The stable short name of the kind (for logs and counters).
    pub fn kind_name(&self) -> &'static str {
        Self::KIND_NAMES[self.kind_index()]
    }
}

/// Why a [`ViconObject`] or [`ViconPacket`] could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Error)]
pub enum ViconBuildError {
    /// The name is empty, too long or contains NUL.
    #[error("bad Vicon object name: {0}")]
    BadName(NameDefect),
    /// The packet already holds [`MAX_OBJECTS`] objects.
    #[error("a Vicon packet holds at most {MAX_OBJECTS} objects")]
    Full,
}

/// One tracked object of a packet: name, translation (mm) and Euler XYZ
/// rotation (rad), exactly as on the wire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViconObject {
    name: [u8; NAME_LEN],
    name_len: u8,
    /// Translation X, Y, Z in millimetres.
    pub translation_mm: [f64; 3],
    /// Rotation X, Y, Z in radians (Euler XYZ, see the module docs).
    pub euler_xyz_rad: [f64; 3],
}

impl ViconObject {
    /// An object named `name` (1 to 23 bytes, no NUL).
    ///
    /// # Errors
    /// [`ViconBuildError::BadName`] for an empty or too long name or one
    /// containing NUL.
    pub fn new(
        name: &str,
        translation_mm: [f64; 3],
        euler_xyz_rad: [f64; 3],
    ) -> Result<Self, ViconBuildError> {
        let b = name.as_bytes();
        if b.is_empty() {
            return Err(ViconBuildError::BadName(NameDefect::Empty));
        }
        if b.len() >= NAME_LEN {
            return Err(ViconBuildError::BadName(NameDefect::TooLong));
        }
        if b.contains(&0) {
            return Err(ViconBuildError::BadName(NameDefect::NoNul));
        }
        let mut bytes = [0u8; NAME_LEN];
        bytes[..b.len()].copy_from_slice(b);
        Ok(Self {
            name: bytes,
            // < 24, fits.
            name_len: b.len() as u8,
            translation_mm,
            euler_xyz_rad,
        })
    }

    /// The object name.
    pub fn name(&self) -> &str {
        // Validated at construction or parse time; never fails.
        std::str::from_utf8(&self.name[..usize::from(self.name_len)]).unwrap_or("")
    }

    /// The rotation as a unit quaternion `[x, y, z, w]` with `w ≥ 0`.
    pub fn rotation_quat(&self) -> [f64; 4] {
        let [rx, ry, rz] = self.euler_xyz_rad;
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_euler_angles(rx, ry, rz));
        let (x, y, z, w) = (q.i, q.j, q.k, q.w);
        if w < 0.0 {
            [-x, -y, -z, -w]
        } else {
            [x, y, z, w]
        }
    }
}

/// One decoded datagram: a frame number and up to [`MAX_OBJECTS`] objects.
/// A fixed-size value: parsing does not allocate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViconPacket {
    /// The frame number.
    pub frame_number: u32,
    count: u8,
    objects: [ViconObject; MAX_OBJECTS],
}

const EMPTY_OBJECT: ViconObject = ViconObject {
    name: [0; NAME_LEN],
    name_len: 0,
    translation_mm: [0.0; 3],
    euler_xyz_rad: [0.0; 3],
};

impl ViconPacket {
    /// A packet of frame `frame_number` with no objects.
    pub const fn new(frame_number: u32) -> Self {
        Self {
            frame_number,
            count: 0,
            objects: [EMPTY_OBJECT; MAX_OBJECTS],
        }
    }

    /// The objects, in wire order.
    pub fn objects(&self) -> &[ViconObject] {
        &self.objects[..usize::from(self.count)]
    }

    /// Appends an object.
    ///
    /// # Errors
    /// [`ViconBuildError::Full`] with [`MAX_OBJECTS`] objects already.
    pub fn try_push(&mut self, object: ViconObject) -> Result<(), ViconBuildError> {
        let n = usize::from(self.count);
        if n >= MAX_OBJECTS {
            return Err(ViconBuildError::Full);
        }
        self.objects[n] = object;
        self.count += 1;
        Ok(())
    }

    /// The encoded length: `5 + 75·n` bytes.
    pub fn encoded_len(&self) -> usize {
        HEADER_LEN + usize::from(self.count) * OBJECT_ITEM_LEN
    }
}

/// Encodes `packet` as one datagram (see the module docs for the format).
pub fn encode(packet: &ViconPacket) -> Vec<u8> {
    let mut out = vec![0u8; packet.encoded_len()];
    // The buffer has exactly the needed length.
    let _ = encode_into(packet, &mut out);
    out
}

/// Encodes `packet` into `out`, returning the number of bytes written; does
/// not allocate.
///
/// # Errors
/// The needed length if `out` is shorter than [`ViconPacket::encoded_len`].
pub fn encode_into(packet: &ViconPacket, out: &mut [u8]) -> Result<usize, usize> {
    let len = packet.encoded_len();
    let Some(out) = out.get_mut(..len) else {
        return Err(len);
    };
    out[..4].copy_from_slice(&packet.frame_number.to_le_bytes());
    out[4] = packet.count;
    for (o, item) in packet
        .objects()
        .iter()
        .zip(out[HEADER_LEN..].chunks_exact_mut(OBJECT_ITEM_LEN))
    {
        item[0] = ITEM_ID_OBJECT;
        item[1..3].copy_from_slice(&(OBJECT_DATA_LEN as u16).to_le_bytes());
        item[3..27].copy_from_slice(&o.name);
        for (i, v) in o.translation_mm.iter().chain(&o.euler_xyz_rad).enumerate() {
            let at = 27 + 8 * i;
            item[at..at + 8].copy_from_slice(&v.to_le_bytes());
        }
    }
    Ok(len)
}

fn f64_at(b: &[u8], at: usize) -> f64 {
    let mut a = [0u8; 8];
    // Callers pass ranges inside the checked item.
    if let Some(s) = b.get(at..at + 8) {
        a.copy_from_slice(s);
    }
    f64::from_le_bytes(a)
}

fn parse_name(raw: &[u8]) -> Result<([u8; NAME_LEN], u8), NameDefect> {
    let Some(end) = raw.iter().position(|&b| b == 0) else {
        return Err(NameDefect::NoNul);
    };
    if end == 0 {
        return Err(NameDefect::Empty);
    }
    if std::str::from_utf8(&raw[..end]).is_err() {
        return Err(NameDefect::NotUtf8);
    }
    let mut name = [0u8; NAME_LEN];
    name[..end].copy_from_slice(&raw[..end]);
    // end < 24.
    Ok((name, end as u8))
}

/// Parses one datagram. Pure: no state, no allocation, never panics.
///
/// # Errors
/// The first defect found, scanning from the start: [`Truncated`],
/// [`TooManyItems`], then per item [`UnknownItemId`], [`SizeMismatch`],
/// [`BadName`], [`NonFinite`], and finally [`TrailingBytes`]. Never
/// [`StaleFrame`] (that needs a [`ViconReceiver`]).
///
/// [`Truncated`]: ViconParseError::Truncated
/// [`TooManyItems`]: ViconParseError::TooManyItems
/// [`UnknownItemId`]: ViconParseError::UnknownItemId
/// [`SizeMismatch`]: ViconParseError::SizeMismatch
/// [`BadName`]: ViconParseError::BadName
/// [`NonFinite`]: ViconParseError::NonFinite
/// [`TrailingBytes`]: ViconParseError::TrailingBytes
/// [`StaleFrame`]: ViconParseError::StaleFrame
pub fn parse(bytes: &[u8]) -> Result<ViconPacket, ViconParseError> {
    let got = bytes.len();
    let Some(header) = bytes.get(..HEADER_LEN) else {
        return Err(ViconParseError::Truncated {
            needed: HEADER_LEN,
            got,
        });
    };
    let frame_number = u32::from_le_bytes([header[0], header[1], header[2], header[3]]);
    let count = header[4];
    if usize::from(count) > MAX_OBJECTS {
        return Err(ViconParseError::TooManyItems {
            count,
            max: MAX_OBJECTS,
        });
    }
    let needed = HEADER_LEN + usize::from(count) * OBJECT_ITEM_LEN;
    let mut packet = ViconPacket::new(frame_number);
    let mut at = HEADER_LEN;
    for item in 0..usize::from(count) {
        // Item header first: a wrong id or size is reported as such even in a
        // short datagram, because it says more about what went wrong.
        let Some(h) = bytes.get(at..at + ITEM_HEADER_LEN) else {
            return Err(ViconParseError::Truncated { needed, got });
        };
        if h[0] != ITEM_ID_OBJECT {
            return Err(ViconParseError::UnknownItemId { item, id: h[0] });
        }
        let size = u16::from_le_bytes([h[1], h[2]]);
        if usize::from(size) != OBJECT_DATA_LEN {
            return Err(ViconParseError::SizeMismatch { item, size });
        }
        let Some(data) = bytes.get(at + ITEM_HEADER_LEN..at + OBJECT_ITEM_LEN) else {
            return Err(ViconParseError::Truncated { needed, got });
        };
        let (name, name_len) = parse_name(&data[..NAME_LEN])
            .map_err(|defect| ViconParseError::BadName { item, defect })?;
        let mut v = [0.0f64; 6];
        for (i, x) in v.iter_mut().enumerate() {
            *x = f64_at(data, NAME_LEN + 8 * i);
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(ViconParseError::NonFinite { item });
        }
        packet.objects[item] = ViconObject {
            name,
            name_len,
            translation_mm: [v[0], v[1], v[2]],
            euler_xyz_rad: [v[3], v[4], v[5]],
        };
        packet.count += 1;
        at += OBJECT_ITEM_LEN;
    }
    if got > needed {
        return Err(ViconParseError::TrailingBytes {
            items: count,
            extra: got - needed,
        });
    }
    Ok(packet)
}
