//! Packet files: recorded Vicon datagrams with their arrival times, for
//! replaying a real session (`sge mock vicon-replay`) or a bug report.
//!
//! # Examples
//!
//! ```
//! use sge_hal::vicon::record::{PacketReader, PacketWriter, PACKET_FILE_MAGIC};
//! use sge_hal::vicon::{encode, ViconPacket};
//!
//! let mut file = Vec::new(); // any `Write`: a `File`, a `BufWriter`
//! let mut w = PacketWriter::new(&mut file)?;
//! w.write_packet(0, &encode(&ViconPacket::new(1)))?;
//! w.write_packet(10_000_000, &encode(&ViconPacket::new(2)))?; // 10 ms later
//! w.finish()?;
//! assert_eq!(&file[..8], PACKET_FILE_MAGIC);
//!
//! let packets: Vec<_> = PacketReader::new(&file[..])?.collect::<Result<_, _>>()?;
//! assert_eq!(packets.len(), 2);
//! assert_eq!(packets[1].offset_ns, 10_000_000);
//! assert_eq!(packets[1].bytes, encode(&ViconPacket::new(2)));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # The format (version 1)
//!
//! Little-endian. A 12-byte header, then one record per datagram until the
//! end of the file:
//!
//! | offset | type | field |
//! |---:|---|---|
//! | 0 | `[u8; 8]` | magic `SGEVPKT\0` ([`PACKET_FILE_MAGIC`]) |
//! | 8 | `u32` | version, 1 ([`PACKET_FILE_VERSION`]) |
//! | record + 0 | `u64` | arrival time offset, ns since the first packet (never decreasing) |
//! | record + 8 | `u32` | datagram length `n` (at most [`MAX_RECORDED_LEN`]) |
//! | record + 12 | `[u8; n]` | the datagram, exactly as received (valid or not) |
//!
//! A file that ends inside a record is an error
//! ([`PacketFileError::TruncatedRecord`]) naming the record and its byte
//! offset: a recording cut short (disk full, killed writer) is reported, not
//! silently shortened. The datagrams are stored unparsed, so a recording of
//! malformed traffic replays the same malformations.

use std::io::{self, Read, Write};
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use thiserror::Error;

use super::{ViconUdpSource, MAX_DATAGRAM};

/// The first 8 bytes of a packet file.
pub const PACKET_FILE_MAGIC: &[u8; 8] = b"SGEVPKT\0";
/// The format version written and read.
pub const PACKET_FILE_VERSION: u32 = 1;
/// Bytes of the file header.
pub const PACKET_FILE_HEADER_LEN: usize = 12;
/// Bytes of a record header (offset and length).
pub const RECORD_HEADER_LEN: usize = 12;
/// The longest datagram a record may hold: the largest UDP payload.
pub const MAX_RECORDED_LEN: u32 = 65_507;

/// Why a packet file could not be read.
#[derive(Debug, Error)]
pub enum PacketFileError {
    /// The reader failed.
    #[error("cannot read the packet file: {0}")]
    Io(#[from] io::Error),
    /// Shorter than the 12-byte header.
    #[error("not a Vicon packet file: {got} bytes, shorter than the 12-byte header")]
    TruncatedHeader {
        /// Bytes present.
        got: usize,
    },
    /// The first 8 bytes are not [`PACKET_FILE_MAGIC`].
    #[error("not a Vicon packet file: magic {found:?} is not \"SGEVPKT\\0\" (record one with `sge mock vicon-record`)")]
    BadMagic {
        /// The first 8 bytes.
        found: [u8; 8],
    },
    /// A version this build does not read.
    #[error(
        "Vicon packet file version {found} is not supported (this build reads version {supported})"
    )]
    UnsupportedVersion {
        /// The file's version.
        found: u32,
        /// [`PACKET_FILE_VERSION`].
        supported: u32,
    },
    /// The file ends inside a record.
    #[error("Vicon packet file ends inside record {index} (at byte {at}): {missing} more bytes expected; the recording was cut short")]
    TruncatedRecord {
        /// Index of the record (0-based).
        index: u64,
        /// Byte offset of the record's start.
        at: u64,
        /// Bytes missing.
        missing: usize,
    },
    /// A record longer than [`MAX_RECORDED_LEN`]: a corrupt length field.
    #[error("Vicon packet file record {index} (at byte {at}) claims {len} bytes, more than a UDP datagram holds ({MAX_RECORDED_LEN}): corrupt file")]
    TooLong {
        /// Index of the record.
        index: u64,
        /// Byte offset of the record's start.
        at: u64,
        /// The length field.
        len: u32,
    },
    /// A record earlier than the one before it.
    #[error("Vicon packet file record {index} (at byte {at}): time offset {offset_ns} ns is before the previous record's {previous_ns} ns: corrupt file")]
    OffsetBackwards {
        /// Index of the record.
        index: u64,
        /// Byte offset of the record's start.
        at: u64,
        /// Its offset.
        offset_ns: u64,
        /// The previous record's offset.
        previous_ns: u64,
    },
}

/// Why a packet could not be written.
#[derive(Debug, Error)]
pub enum PacketWriteError {
    /// The writer failed.
    #[error("cannot write the packet file: {0}")]
    Io(#[from] io::Error),
    /// More than [`MAX_RECORDED_LEN`] bytes.
    #[error("a datagram of {len} bytes cannot be recorded (at most {MAX_RECORDED_LEN})")]
    TooLong {
        /// Its length.
        len: usize,
    },
    /// An offset before the previous packet's.
    #[error("packet offset {offset_ns} ns is before the previous packet's {previous_ns} ns")]
    OffsetBackwards {
        /// The offset given.
        offset_ns: u64,
        /// The previous one.
        previous_ns: u64,
    },
}

/// One recorded datagram.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordedPacket {
    /// Arrival time, ns since the first packet of the file.
    pub offset_ns: u64,
    /// The datagram as received.
    pub bytes: Vec<u8>,
}

/// Writes a packet file: the header at once, then one record per
/// [`write_packet`](Self::write_packet).
#[derive(Debug)]
pub struct PacketWriter<W: Write> {
    out: W,
    packets: u64,
    last_offset_ns: u64,
}

impl<W: Write> PacketWriter<W> {
    /// Writes the header to `out`.
    ///
    /// # Errors
    /// The writer's error.
    pub fn new(mut out: W) -> io::Result<Self> {
        out.write_all(PACKET_FILE_MAGIC)?;
        out.write_all(&PACKET_FILE_VERSION.to_le_bytes())?;
        Ok(Self {
            out,
            packets: 0,
            last_offset_ns: 0,
        })
    }

    /// Appends one datagram that arrived `offset_ns` after the first.
    ///
    /// # Errors
    /// [`PacketWriteError`]: too long, offset going back, I/O.
    pub fn write_packet(&mut self, offset_ns: u64, bytes: &[u8]) -> Result<(), PacketWriteError> {
        let len = u32::try_from(bytes.len())
            .ok()
            .filter(|l| *l <= MAX_RECORDED_LEN)
            .ok_or(PacketWriteError::TooLong { len: bytes.len() })?;
        if offset_ns < self.last_offset_ns {
            return Err(PacketWriteError::OffsetBackwards {
                offset_ns,
                previous_ns: self.last_offset_ns,
            });
        }
        self.out.write_all(&offset_ns.to_le_bytes())?;
        self.out.write_all(&len.to_le_bytes())?;
        self.out.write_all(bytes)?;
        self.last_offset_ns = offset_ns;
        self.packets += 1;
        Ok(())
    }

    /// Packets written so far.
    pub fn packets(&self) -> u64 {
        self.packets
    }

    /// Flushes and returns the writer.
    ///
    /// # Errors
    /// The flush error.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Reads a packet file record by record (an [`Iterator`] of
/// `Result<RecordedPacket, PacketFileError>`; it stops after the first
/// error).
#[derive(Debug)]
pub struct PacketReader<R: Read> {
    input: R,
    index: u64,
    at: u64,
    last_offset_ns: u64,
    failed: bool,
}

/// Reads until `buf` is full or the input ends; the bytes read.
fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

impl<R: Read> PacketReader<R> {
    /// Reads and checks the header.
    ///
    /// # Errors
    /// [`PacketFileError::TruncatedHeader`], [`BadMagic`](PacketFileError::BadMagic),
    /// [`UnsupportedVersion`](PacketFileError::UnsupportedVersion), I/O.
    pub fn new(mut input: R) -> Result<Self, PacketFileError> {
        let mut h = [0u8; PACKET_FILE_HEADER_LEN];
        let got = read_full(&mut input, &mut h)?;
        if got < h.len() {
            return Err(PacketFileError::TruncatedHeader { got });
        }
        let mut magic = [0u8; 8];
        magic.copy_from_slice(&h[..8]);
        if &magic != PACKET_FILE_MAGIC {
            return Err(PacketFileError::BadMagic { found: magic });
        }
        let version = u32::from_le_bytes([h[8], h[9], h[10], h[11]]);
        if version != PACKET_FILE_VERSION {
            return Err(PacketFileError::UnsupportedVersion {
                found: version,
                supported: PACKET_FILE_VERSION,
            });
        }
        Ok(Self {
            input,
            index: 0,
            at: PACKET_FILE_HEADER_LEN as u64,
            last_offset_ns: 0,
            failed: false,
        })
    }

    /// Reads the next record into `buf` (cleared first); its offset, or
    /// `None` at the end of the file.
    ///
    /// # Errors
    /// [`PacketFileError`] naming the record.
    pub fn next_into(&mut self, buf: &mut Vec<u8>) -> Result<Option<u64>, PacketFileError> {
        let (index, at) = (self.index, self.at);
        let mut h = [0u8; RECORD_HEADER_LEN];
        let got = read_full(&mut self.input, &mut h)?;
        if got == 0 {
            return Ok(None);
        }
        if got < h.len() {
            return Err(PacketFileError::TruncatedRecord {
                index,
                at,
                missing: h.len() - got,
            });
        }
        let mut o = [0u8; 8];
        o.copy_from_slice(&h[..8]);
        let offset_ns = u64::from_le_bytes(o);
        let len = u32::from_le_bytes([h[8], h[9], h[10], h[11]]);
        if len > MAX_RECORDED_LEN {
            return Err(PacketFileError::TooLong { index, at, len });
        }
        if offset_ns < self.last_offset_ns {
            return Err(PacketFileError::OffsetBackwards {
                index,
                at,
                offset_ns,
                previous_ns: self.last_offset_ns,
            });
        }
        buf.clear();
        // ≤ 65507: fits in usize.
        buf.resize(len as usize, 0);
        let got = read_full(&mut self.input, buf)?;
        if got < buf.len() {
            return Err(PacketFileError::TruncatedRecord {
                index,
                at,
                missing: buf.len() - got,
            });
        }
        self.index += 1;
        self.at += (RECORD_HEADER_LEN + buf.len()) as u64;
        self.last_offset_ns = offset_ns;
        Ok(Some(offset_ns))
    }

    /// Records read so far.
    pub fn records(&self) -> u64 {
        self.index
    }
}

impl<R: Read> Iterator for PacketReader<R> {
    type Item = Result<RecordedPacket, PacketFileError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        let mut bytes = Vec::new();
        match self.next_into(&mut bytes) {
            Ok(Some(offset_ns)) => Some(Ok(RecordedPacket { offset_ns, bytes })),
            Ok(None) => None,
            Err(e) => {
                self.failed = true;
                Some(Err(e))
            }
        }
    }
}

/// What [`record`] captured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RecordStats {
    /// Datagrams written.
    pub packets: u64,
    /// Bytes of datagrams written (record headers not counted).
    pub bytes: u64,
}

/// Records every datagram arriving on `source` for `duration` (or until
/// `stop()`, checked at least every receive timeout) into `writer`, with
/// arrival offsets from the first datagram. Does not finish the writer.
///
/// # Errors
/// Socket and write errors.
pub fn record<W: Write>(
    source: &ViconUdpSource,
    writer: &mut PacketWriter<W>,
    duration: Duration,
    stop: &dyn Fn() -> bool,
) -> Result<RecordStats, PacketWriteError> {
    let start = Instant::now();
    let mut first: Option<Instant> = None;
    let mut buf = [0u8; MAX_DATAGRAM];
    let mut stats = RecordStats::default();
    while start.elapsed() < duration && !stop() {
        let Some((n, _)) = source.recv(&mut buf)? else {
            continue;
        };
        let now = Instant::now();
        let t0 = *first.get_or_insert(now);
        let offset = u64::try_from(now.duration_since(t0).as_nanos()).unwrap_or(u64::MAX);
        writer.write_packet(offset, &buf[..n])?;
        stats.packets += 1;
        stats.bytes += n as u64;
    }
    Ok(stats)
}

/// What [`replay`] sent.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReplayStats {
    /// Datagrams sent.
    pub packets: u64,
    /// Bytes sent.
    pub bytes: u64,
    /// Wall time of the replay, seconds.
    pub elapsed_s: f64,
    /// The latest a datagram left compared with its schedule, ms.
    pub max_late_ms: f64,
}

/// Sends `packets` from `socket` to `to`, keeping their recorded spacing
/// divided by `speed` (1 = the original rate, 2 = twice as fast; `0` or
/// infinity = as fast as possible), until the packets end or `stop()`.
///
/// # Errors
/// A file error from the iterator, or the socket's send error (as
/// [`PacketFileError::Io`]).
pub fn replay<I>(
    packets: I,
    socket: &UdpSocket,
    to: SocketAddr,
    speed: f64,
    stop: &dyn Fn() -> bool,
) -> Result<ReplayStats, PacketFileError>
where
    I: IntoIterator<Item = Result<RecordedPacket, PacketFileError>>,
{
    let start = Instant::now();
    let mut stats = ReplayStats::default();
    let paced = speed.is_finite() && speed > 0.0;
    for p in packets {
        if stop() {
            break;
        }
        let p = p?;
        if paced {
            let due = Duration::from_secs_f64(p.offset_ns as f64 / 1e9 / speed);
            let now = start.elapsed();
            if due > now {
                std::thread::sleep(due - now);
            } else {
                stats.max_late_ms = stats.max_late_ms.max((now - due).as_secs_f64() * 1e3);
            }
        }
        socket.send_to(&p.bytes, to)?;
        stats.packets += 1;
        stats.bytes += p.bytes.len() as u64;
    }
    stats.elapsed_s = start.elapsed().as_secs_f64();
    Ok(stats)
}
