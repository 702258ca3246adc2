//! The [`MotionCapture`] device trait (open / read / close) and its Vicon
//! implementation, [`ViconCapture`]: the UDP socket ([`ViconUdpSource`])
//! and the stateful receiver ([`ViconReceiver`]) behind one `read`.
//!
//! # Examples
//!
//! ```
//! use std::net::UdpSocket;
//! use std::time::Duration;
//! use sge_hal::vicon::{encode, MocapEvent, MotionCapture, ViconCapture, ViconPacket};
//!
//! // An ephemeral port; the clock stamps arrivals (the services pass the
//! // runtime's CLOCK_MONOTONIC clock).
//! fn clock() -> u64 { 42 }
//! let addr = "127.0.0.1:0".parse()?;
//! let mut mocap = ViconCapture::bind(addr, Duration::from_millis(500), clock)?;
//! mocap.open()?;
//! let to = mocap.local_addr()?;
//! let sender = UdpSocket::bind("127.0.0.1:0")?;
//! sender.send_to(&encode(&ViconPacket::new(7)), to)?;
//! sender.send_to(b"junk", to)?;
//!
//! let read = mocap.read()?;
//! assert_eq!(read.at_ns, 42);
//! assert!(matches!(read.event, MocapEvent::Frame(p) if p.frame_number == 7));
//! assert!(matches!(mocap.read()?.event, MocapEvent::Rejected { .. }));
//! assert_eq!((mocap.stats().accepted, mocap.stats().errors.total()), (1, 1));
//! mocap.close();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::io;
use std::net::SocketAddr;
use std::time::Duration;

use super::{
    ViconBindError, ViconPacket, ViconParseError, ViconReceiver, ViconStats, ViconUdpSource,
    MAX_DATAGRAM,
};

/// What one [`MotionCapture::read`] saw, and when.
#[derive(Debug, Clone, PartialEq)]
pub struct MocapRead {
    /// The clock's time right after the wait (the arrival time of a
    /// datagram).
    pub at_ns: u64,
    /// What arrived.
    pub event: MocapEvent,
}

/// The outcome of one read.
// The packet is held inline (a fixed-size value): no allocation per datagram.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum MocapEvent {
    /// Nothing arrived within the device's timeout.
    Idle,
    /// A frame (one datagram of it) was accepted.
    Frame(ViconPacket),
    /// A datagram was dropped; it is counted by kind in
    /// [`MotionCapture::stats`].
    Rejected {
        /// Why.
        error: ViconParseError,
        /// Who sent it.
        from: SocketAddr,
    },
}

/// A motion-capture device delivering object frames: `open`, `read` (a
/// bounded wait for the next update, so a caller's loop can check for
/// shutdown), `close`.
pub trait MotionCapture {
    /// Why the device failed (not a bad datagram: that is a
    /// [`MocapEvent::Rejected`]).
    type Error: std::error::Error + Send + Sync + 'static;

    /// Starts the stream. The default does nothing (a device ready once
    /// built).
    ///
    /// # Errors
    /// The device's error.
    fn open(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }

    /// Waits (bounded by the device's timeout) for the next update.
    ///
    /// # Errors
    /// The device's error.
    fn read(&mut self) -> Result<MocapRead, Self::Error>;

    /// What the device has seen: datagrams, frames, gaps, rate, errors.
    fn stats(&self) -> &ViconStats;

    /// Stops the stream. The default does nothing.
    fn close(&mut self) {}
}

/// Vicon Tracker's UDP object stream as a [`MotionCapture`]: each read
/// waits for one datagram and runs it through the [`ViconReceiver`].
#[derive(Debug)]
pub struct ViconCapture {
    source: ViconUdpSource,
    receiver: ViconReceiver,
    clock: fn() -> u64,
    buf: Vec<u8>,
}

impl ViconCapture {
    /// Binds `addr` with a receive timeout of `timeout`
    /// ([`ViconUdpSource::bind`]); arrivals are stamped with `clock` (ns).
    ///
    /// # Errors
    /// [`ViconBindError`]; a busy port says what to do.
    pub fn bind(
        addr: SocketAddr,
        timeout: Duration,
        clock: fn() -> u64,
    ) -> Result<Self, ViconBindError> {
        Ok(Self {
            source: ViconUdpSource::bind(addr, timeout)?,
            receiver: ViconReceiver::new(),
            clock,
            buf: vec![0; MAX_DATAGRAM],
        })
    }

    /// The bound address (the real port when `:0` was asked for).
    ///
    /// # Errors
    /// The OS error.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.source.local_addr()
    }

    /// The receiver (frame order, statistics).
    pub fn receiver(&self) -> &ViconReceiver {
        &self.receiver
    }
}

impl MotionCapture for ViconCapture {
    type Error = io::Error;

    fn read(&mut self) -> io::Result<MocapRead> {
        let received = self.source.recv(&mut self.buf)?;
        let at_ns = (self.clock)();
        let event = match received {
            None => MocapEvent::Idle,
            Some((n, from)) => match self.receiver.receive(&self.buf[..n], at_ns) {
                Ok(packet) => MocapEvent::Frame(packet),
                Err(error) => MocapEvent::Rejected { error, from },
            },
        };
        Ok(MocapRead { at_ns, event })
    }

    fn stats(&self) -> &ViconStats {
        self.receiver.stats()
    }
}
