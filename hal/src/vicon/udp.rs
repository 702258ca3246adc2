//! [`ViconUdpSource`]: the object stream's UDP socket (plain `std`, no IPC).

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use thiserror::Error;

/// Where Vicon Tracker sends the object stream by default in this project
/// (and where the simulated world sends it): UDP port 51001.
pub const DEFAULT_VICON_ADDR: &str = "0.0.0.0:51001";

/// The largest datagram read: the header plus 32 objects is 2405 bytes;
/// anything larger is read whole (up to this) and reported by the parser.
pub const MAX_DATAGRAM: usize = 4096;

/// Why the UDP socket could not be bound.
#[derive(Debug, Error)]
pub enum ViconBindError {
    /// The port is taken.
    #[error(
        "UDP address {addr} is already in use: another sge-vicon (or a Vicon client) is running. \
         Stop it (`ss -ulpn | grep {port}` shows who holds the port) or choose another address \
         with --bind and the sender's --vicon-addr"
    )]
    AddrInUse {
        /// The address asked for.
        addr: SocketAddr,
        /// Its port.
        port: u16,
    },
    /// Binding failed otherwise (permission, no such interface).
    #[error("cannot bind UDP address {addr}: {source} (check the address and --bind)")]
    Other {
        /// The address asked for.
        addr: SocketAddr,
        /// The OS error.
        source: io::Error,
    },
    /// The socket could not be configured.
    #[error("cannot configure the UDP socket on {addr}: {source}")]
    Configure {
        /// The address.
        addr: SocketAddr,
        /// The OS error.
        source: io::Error,
    },
}

/// A bound UDP socket receiving object-stream datagrams, with a receive
/// timeout so a caller's loop can check for shutdown.
#[derive(Debug)]
pub struct ViconUdpSource {
    socket: UdpSocket,
}

impl ViconUdpSource {
    /// Binds `addr` (e.g. [`DEFAULT_VICON_ADDR`], or `127.0.0.1:0` for an
    /// ephemeral port in tests) with a receive timeout of `timeout`.
    ///
    /// # Errors
    /// [`ViconBindError::AddrInUse`] with advice when the port is busy, else
    /// [`ViconBindError::Other`] / [`ViconBindError::Configure`].
    pub fn bind(addr: SocketAddr, timeout: Duration) -> Result<Self, ViconBindError> {
        let socket = UdpSocket::bind(addr).map_err(|source| match source.kind() {
            io::ErrorKind::AddrInUse => ViconBindError::AddrInUse {
                addr,
                port: addr.port(),
            },
            _ => ViconBindError::Other { addr, source },
        })?;
        let timeout = if timeout.is_zero() {
            Duration::from_millis(1)
        } else {
            timeout
        };
        socket
            .set_read_timeout(Some(timeout))
            .map_err(|source| ViconBindError::Configure { addr, source })?;
        Ok(Self { socket })
    }

    /// The address actually bound (the port, when 0 was asked for).
    ///
    /// # Errors
    /// The OS error.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Waits up to the timeout for one datagram and copies it into `buf`.
    /// `Ok(None)` on timeout. A datagram longer than `buf` is cut to
    /// `buf.len()` (use [`MAX_DATAGRAM`]; the parser then reports it).
    ///
    /// # Errors
    /// OS errors other than timeout / would-block / interrupted.
    pub fn recv(&self, buf: &mut [u8]) -> io::Result<Option<(usize, SocketAddr)>> {
        match self.socket.recv_from(buf) {
            Ok(r) => Ok(Some(r)),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock
                        | io::ErrorKind::TimedOut
                        | io::ErrorKind::Interrupted
                ) =>
            {
                Ok(None)
            }
            Err(e) => Err(e),
        }
    }
}
