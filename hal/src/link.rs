//! `sge-link`: a robot controller driven over a line-based TCP protocol, so
//! that a lab can connect its arm and face without writing Rust.
//!
//! [`LinkManipulator`] implements [`Manipulator`] and [`LinkFace`] implements
//! [`Face`]; each holds its own TCP connection to the controller (a
//! controller accepts both). The motor service chooses them with
//! `--driver tcp:HOST:PORT` (docs/deploy.md, "The robot controller
//! protocol").
//!
//! # The protocol (version 1)
//!
//! ASCII lines ending in `\n` (a `\r` before it is ignored), at most
//! [`MAX_LINE`] bytes, fields separated by one space; `-` stands for "none".
//! The driver sends a request and waits for its answer up to the
//! acknowledgement timeout (default 250 ms); no answer in time is an error
//! and the connection is dropped (the next request reconnects).
//!
//! | driver sends                                   | controller answers         |
//! |------------------------------------------------|----------------------------|
//! | `HELLO sge-link 1`                             | `OK HELLO <controller-name>` |
//! | `PING`                                         | `PONG`                     |
//! | `EXEC <seq> <action> <target\|-> <duration_ms> <deadline_ms>` | `ACK <seq>` or `ERR <seq> <reason…>` |
//! | `STOP`                                         | `OK STOP`                  |
//! | `FACE <cue> <target\|-> <hold_ms>`             | `OK FACE` or `ERR 0 <reason…>` |
//!
//! After `ACK <seq>` the controller reports the end of the action, once,
//! with `DONE <seq>` (finished) or `FAIL <seq> <reason…>` (gave up).
//! `deadline_ms` is the time left, from the moment the request is sent, by
//! which the action must be over: the driver reports the action failed
//! and sends `STOP` when no `DONE` arrived by then. `<action>` is a box
//! action name (`Button-Press`), `<cue>` a transparency cue's name as in
//! `sge_types::TransparencyCue` (`Happy`, `LookAtObject`), `<seq>` a
//! decimal u64.
//!
//! Every line received is validated: a malformed line, an answer to another
//! request, or a `DONE`/`FAIL` for an action not in progress is counted in
//! [`LinkStats`] and logged, never trusted.
//!
//! # Examples
//!
//! ```
//! use std::io::{BufRead, BufReader, Write};
//! use std::net::TcpListener;
//! use std::time::Duration;
//! use sge_hal::link::{LinkConfig, LinkManipulator};
//! use sge_hal::manipulator::{ActionRequest, Manipulator, Progress};
//!
//! // A controller that acknowledges and finishes every action at once.
//! let listener = TcpListener::bind("127.0.0.1:0").unwrap();
//! let addr = listener.local_addr().unwrap();
//! std::thread::spawn(move || {
//!     let (s, _) = listener.accept().unwrap();
//!     let mut out = s.try_clone().unwrap();
//!     for line in BufReader::new(s).lines() {
//!         let line = line.unwrap();
//!         let f: Vec<&str> = line.split(' ').collect();
//!         match f[0] {
//!             "HELLO" => writeln!(out, "OK HELLO demo-arm").unwrap(),
//!             "EXEC" => writeln!(out, "ACK {0}\nDONE {0}", f[1]).unwrap(),
//!             _ => {}
//!         }
//!     }
//! });
//!
//! let cfg = LinkConfig::new(addr, ["Button-Press"]);
//! let mut arm = LinkManipulator::connect(cfg).unwrap();
//! assert_eq!(arm.controller_name(), "demo-arm");
//! let ms = 1_000_000;
//! let req = ActionRequest {
//!     command_seq: 7,
//!     action: "Button-Press",
//!     target_object: None,
//!     duration_ns: 100 * ms,
//!     deadline_ns: 2_000 * ms,
//! };
//! arm.execute(&req, 0).unwrap();
//! // Wait for the controller's DONE (a condition, not a sleep).
//! let mut p = arm.poll(1);
//! while p == (Progress::Running { command_seq: 7 }) {
//!     std::thread::yield_now();
//!     p = arm.poll(1);
//! }
//! assert!(matches!(p, Progress::Completed { command_seq: 7, .. }));
//! ```

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

use crate::face::{CueRequest, Face, FaceError};
use crate::manipulator::{ActionRequest, ExecuteError, Manipulator, Progress, StopError};

/// The longest line either side may send, bytes (with the `\n`).
pub const MAX_LINE: usize = 256;

/// The protocol version the driver speaks (`HELLO sge-link 1`).
pub const PROTOCOL_VERSION: u32 = 1;

/// Where the controller is and how long to wait for it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkConfig {
    /// The controller's address.
    pub addr: SocketAddr,
    /// The box's action names the arm may be asked to perform.
    pub actions: Vec<String>,
    /// How long a TCP connect may take.
    pub connect_timeout: Duration,
    /// How long the controller may take to answer a request.
    pub ack_timeout: Duration,
}

impl LinkConfig {
    /// The defaults (connect 1 s, answers 250 ms) for a controller at
    /// `addr` that performs `actions`.
    pub fn new<I, S>(addr: SocketAddr, actions: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        Self {
            addr,
            actions: actions.into_iter().map(Into::into).collect(),
            connect_timeout: Duration::from_secs(1),
            ack_timeout: Duration::from_millis(250),
        }
    }
}

/// Parses a `--driver` value's address part: `HOST:PORT` (`tcp:` already
/// stripped), resolved to its first address.
///
/// # Errors
/// [`LinkError::Address`] if it does not resolve.
pub fn resolve(host_port: &str) -> Result<SocketAddr, LinkError> {
    host_port
        .to_socket_addrs()
        .ok()
        .and_then(|mut a| a.next())
        .ok_or_else(|| LinkError::Address(host_port.to_string()))
}

/// What went wrong talking to the controller.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The address does not resolve.
    #[error("robot controller address {0:?} does not resolve (expected HOST:PORT)")]
    Address(String),
    /// The TCP connection could not be made in time.
    #[error("cannot connect to the robot controller at {addr}: {source} (is the controller running and listening on that port? is the network cable in?)")]
    Connect {
        /// The controller's address.
        addr: SocketAddr,
        /// The socket error.
        source: std::io::Error,
    },
    /// The connection was made but the controller did not greet back.
    #[error("the robot controller at {addr} did not answer HELLO: {reason} (is an sge-link controller listening there? docs/deploy.md)")]
    Handshake {
        /// The controller's address.
        addr: SocketAddr,
        /// What happened instead.
        reason: String,
    },
    /// Reading or writing failed.
    #[error("robot controller connection: {0}")]
    Io(#[from] std::io::Error),
    /// No answer within the acknowledgement timeout.
    #[error("the robot controller did not answer {request:?} within {timeout_ms} ms")]
    Timeout {
        /// The request's verb.
        request: String,
        /// The timeout.
        timeout_ms: u128,
    },
    /// The controller refused the request.
    #[error("the robot controller refused: {0}")]
    Refused(String),
    /// The controller answered something the protocol does not allow here.
    #[error("unexpected answer from the robot controller: {0:?}")]
    Protocol(String),
}

/// Counters of what the driver received and rejected.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Lines received.
    pub lines: u64,
    /// Lines that are not valid protocol (too long, not ASCII, unknown verb,
    /// bad fields).
    pub malformed: u64,
    /// Valid lines that answer nothing asked (another seq, no action in
    /// progress).
    pub unexpected: u64,
    /// Actions failed because no `DONE` came by their deadline.
    pub deadline_misses: u64,
    /// Times the connection was (re)made.
    pub connects: u64,
}

/// One line from the controller, validated.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Line {
    Ok(String),
    Pong,
    Ack(u64),
    Err(u64, String),
    Done(u64),
    Fail(u64, String),
}

fn parse_line(bytes: &[u8]) -> Option<Line> {
    let text = std::str::from_utf8(bytes).ok()?;
    if !text.is_ascii() {
        return None;
    }
    let text = text.strip_suffix('\r').unwrap_or(text);
    let (verb, rest) = text.split_once(' ').unwrap_or((text, ""));
    let seq_and_reason = |rest: &str| -> Option<(u64, String)> {
        let (seq, reason) = rest.split_once(' ').unwrap_or((rest, ""));
        Some((seq.parse().ok()?, reason.to_string()))
    };
    match verb {
        "OK" if !rest.is_empty() => Some(Line::Ok(rest.to_string())),
        "PONG" if rest.is_empty() => Some(Line::Pong),
        "ACK" => Some(Line::Ack(rest.parse().ok()?)),
        "DONE" => Some(Line::Done(rest.parse().ok()?)),
        "ERR" => seq_and_reason(rest).map(|(s, r)| Line::Err(s, r)),
        "FAIL" => seq_and_reason(rest).map(|(s, r)| Line::Fail(s, r)),
        _ => None,
    }
}

/// A field sent to the controller: no spaces or control characters.
fn field(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_graphic() { c } else { '_' })
        .collect()
}

/// One TCP connection speaking the protocol.
#[derive(Debug)]
struct Conn {
    cfg: LinkConfig,
    stream: Option<TcpStream>,
    buf: Vec<u8>,
    controller: String,
    stats: LinkStats,
    /// An end report (`DONE`/`FAIL`) read while waiting for another answer.
    pending: Vec<Line>,
    /// The rest of an overlong line (already counted) is being dropped.
    skipping: bool,
}

impl Conn {
    fn connect(cfg: LinkConfig) -> Result<Self, LinkError> {
        let mut c = Self {
            cfg,
            stream: None,
            buf: Vec::new(),
            controller: String::new(),
            stats: LinkStats::default(),
            pending: Vec::new(),
            skipping: false,
        };
        c.reconnect()?;
        Ok(c)
    }

    fn reconnect(&mut self) -> Result<(), LinkError> {
        self.stream = None;
        self.buf.clear();
        self.skipping = false;
        let addr = self.cfg.addr;
        let stream = TcpStream::connect_timeout(&addr, self.cfg.connect_timeout)
            .map_err(|source| LinkError::Connect { addr, source })?;
        stream.set_nodelay(true)?;
        self.stream = Some(stream);
        self.stats.connects += 1;
        let hello = format!("HELLO sge-link {PROTOCOL_VERSION}");
        let handshake = |reason: String| LinkError::Handshake { addr, reason };
        match self.request(&hello, "HELLO") {
            Ok(Line::Ok(rest)) => match rest.strip_prefix("HELLO") {
                Some(name) => self.controller = name.trim().to_string(),
                None => return Err(self.drop_with(handshake(format!("answered OK {rest}")))),
            },
            Ok(other) => return Err(self.drop_with(handshake(format!("answered {other:?}")))),
            Err(LinkError::Io(e)) if e.kind() == ErrorKind::UnexpectedEof => {
                return Err(handshake("it closed the connection".into()))
            }
            Err(e) => return Err(self.drop_with(handshake(e.to_string()))),
        }
        Ok(())
    }

    fn drop_with(&mut self, e: LinkError) -> LinkError {
        self.stream = None;
        e
    }

    fn ensure(&mut self) -> Result<(), LinkError> {
        if self.stream.is_none() {
            self.reconnect()?;
        }
        Ok(())
    }

    fn send(&mut self, line: &str) -> Result<(), LinkError> {
        let Some(s) = self.stream.as_mut() else {
            return Err(LinkError::Io(ErrorKind::NotConnected.into()));
        };
        let mut out = line.as_bytes().to_vec();
        out.truncate(MAX_LINE - 1);
        out.push(b'\n');
        if let Err(e) = s.write_all(&out) {
            self.stream = None;
            return Err(e.into());
        }
        Ok(())
    }

    /// Reads what is available (waiting at most `wait`; zero = do not
    /// block) and returns the complete lines, validated.
    fn read_lines(&mut self, wait: Duration) -> Result<Vec<Line>, LinkError> {
        let Some(s) = self.stream.as_mut() else {
            return Err(LinkError::Io(ErrorKind::NotConnected.into()));
        };
        let res = if wait.is_zero() {
            s.set_nonblocking(true)
        } else {
            s.set_nonblocking(false)
                .and_then(|()| s.set_read_timeout(Some(wait)))
        };
        if let Err(e) = res {
            self.stream = None;
            return Err(e.into());
        }
        let mut chunk = [0u8; 512];
        match s.read(&mut chunk) {
            Ok(0) => {
                self.stream = None;
                return Err(LinkError::Io(ErrorKind::UnexpectedEof.into()));
            }
            Ok(n) => self.buf.extend_from_slice(&chunk[..n]),
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => {
                self.stream = None;
                return Err(e.into());
            }
        }
        let mut lines = Vec::new();
        while let Some(i) = self.buf.iter().position(|&b| b == b'\n') {
            let raw: Vec<u8> = self.buf.drain(..=i).collect();
            if std::mem::take(&mut self.skipping) {
                continue;
            }
            self.stats.lines += 1;
            match (raw.len() <= MAX_LINE)
                .then(|| parse_line(&raw[..raw.len() - 1]))
                .flatten()
            {
                Some(l) => lines.push(l),
                None => {
                    self.stats.malformed += 1;
                    tracing::warn!(line = %String::from_utf8_lossy(&raw).trim_end(), "robot controller: malformed line ignored");
                }
            }
        }
        if self.buf.len() > MAX_LINE {
            if !self.skipping {
                self.stats.lines += 1;
                self.stats.malformed += 1;
                tracing::warn!(
                    bytes = self.buf.len(),
                    "robot controller: line too long, dropped"
                );
            }
            self.skipping = true;
            self.buf.clear();
        }
        Ok(lines)
    }

    /// Sends `line` and waits for its answer: the first line that is not
    /// a `DONE`/`FAIL` (those are kept for [`Conn::take_pending`]).
    fn request(&mut self, line: &str, verb: &str) -> Result<Line, LinkError> {
        self.send(line)?;
        let deadline = Instant::now() + self.cfg.ack_timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                self.stream = None;
                return Err(LinkError::Timeout {
                    request: verb.to_string(),
                    timeout_ms: self.cfg.ack_timeout.as_millis(),
                });
            }
            let mut lines = self.read_lines(left)?.into_iter();
            while let Some(l) = lines.next() {
                match l {
                    Line::Done(_) | Line::Fail(..) => self.pending.push(l),
                    answer => {
                        // Anything after the answer is end reports or noise.
                        for rest in lines {
                            match rest {
                                Line::Done(_) | Line::Fail(..) => self.pending.push(rest),
                                _ => self.stats.unexpected += 1,
                            }
                        }
                        return Ok(answer);
                    }
                }
            }
        }
    }

    fn take_pending(&mut self) -> Vec<Line> {
        let mut out = std::mem::take(&mut self.pending);
        if self.stream.is_some() {
            match self.read_lines(Duration::ZERO) {
                Ok(lines) => out.extend(lines),
                Err(e) => tracing::warn!(error = %e, "robot controller connection lost"),
            }
        }
        out
    }
}

/// The arm behind a robot controller (see the module docs for the wire
/// protocol).
#[derive(Debug)]
pub struct LinkManipulator {
    conn: Conn,
    /// (command_seq, deadline_ns) of the action in progress.
    current: Option<(u64, u64)>,
}

impl LinkManipulator {
    /// Connects and greets the controller (`HELLO`).
    ///
    /// # Errors
    /// [`LinkError`]: unreachable, no or wrong answer in time.
    pub fn connect(cfg: LinkConfig) -> Result<Self, LinkError> {
        Ok(Self {
            conn: Conn::connect(cfg)?,
            current: None,
        })
    }

    /// The name the controller gave in its `OK HELLO`.
    pub fn controller_name(&self) -> &str {
        &self.conn.controller
    }

    /// What was received and rejected so far.
    pub fn stats(&self) -> LinkStats {
        self.conn.stats
    }

    /// Sends `PING` and waits for `PONG`: the round trip.
    ///
    /// # Errors
    /// [`LinkError`].
    pub fn ping(&mut self) -> Result<Duration, LinkError> {
        self.conn.ensure()?;
        let t = Instant::now();
        match self.conn.request("PING", "PING")? {
            Line::Pong => Ok(t.elapsed()),
            other => Err(LinkError::Protocol(format!("{other:?}"))),
        }
    }

    fn fail_current(&mut self, now_ns: u64) -> Progress {
        match self.current.take() {
            Some((seq, _)) => Progress::Failed {
                command_seq: seq,
                finished_at_ns: now_ns,
            },
            None => Progress::Idle,
        }
    }
}

impl Manipulator for LinkManipulator {
    fn knows(&self, action: &str) -> bool {
        self.conn.cfg.actions.iter().any(|a| a == action)
    }

    fn execute(&mut self, request: &ActionRequest<'_>, now_ns: u64) -> Result<(), ExecuteError> {
        if !self.knows(request.action) {
            return Err(ExecuteError::UnknownAction(request.action.to_owned()));
        }
        if let Some((seq, _)) = self.current {
            return Err(ExecuteError::Busy(seq));
        }
        let dev = |e: LinkError| ExecuteError::Device(e.to_string());
        self.conn.ensure().map_err(dev)?;
        let line = format!(
            "EXEC {} {} {} {} {}",
            request.command_seq,
            field(request.action),
            request.target_object.map_or("-".into(), field),
            request.duration_ns / 1_000_000,
            request.deadline_ns.saturating_sub(now_ns) / 1_000_000,
        );
        match self.conn.request(&line, "EXEC").map_err(dev)? {
            Line::Ack(seq) if seq == request.command_seq => {
                self.current = Some((seq, request.deadline_ns));
                Ok(())
            }
            Line::Err(_, reason) => Err(dev(LinkError::Refused(reason))),
            other => {
                self.conn.stats.unexpected += 1;
                Err(dev(LinkError::Protocol(format!("{other:?}"))))
            }
        }
    }

    fn poll(&mut self, now_ns: u64) -> Progress {
        let lines = self.conn.take_pending();
        for l in lines {
            let (seq, ok) = match &l {
                Line::Done(s) => (*s, true),
                Line::Fail(s, reason) => {
                    tracing::warn!(seq = s, reason = %reason, "robot controller: action failed");
                    (*s, false)
                }
                _ => {
                    self.conn.stats.unexpected += 1;
                    continue;
                }
            };
            if self.current.map(|c| c.0) != Some(seq) {
                self.conn.stats.unexpected += 1;
                tracing::warn!(
                    seq,
                    "robot controller: end report for no action in progress"
                );
                continue;
            }
            self.current = None;
            return if ok {
                Progress::Completed {
                    command_seq: seq,
                    finished_at_ns: now_ns,
                }
            } else {
                Progress::Failed {
                    command_seq: seq,
                    finished_at_ns: now_ns,
                }
            };
        }
        match self.current {
            None => Progress::Idle,
            Some((seq, deadline)) if now_ns >= deadline => {
                self.conn.stats.deadline_misses += 1;
                tracing::warn!(
                    seq,
                    "robot controller: no DONE by the deadline; stopping the arm"
                );
                if let Err(e) = self.stop() {
                    tracing::error!(error = %e, "robot controller: stop after a missed deadline failed");
                }
                Progress::Failed {
                    command_seq: seq,
                    finished_at_ns: now_ns,
                }
            }
            Some(_) if self.conn.stream.is_none() => self.fail_current(now_ns),
            Some((seq, _)) => Progress::Running { command_seq: seq },
        }
    }

    fn stop(&mut self) -> Result<(), StopError> {
        self.current = None;
        let err = |e: LinkError| StopError(e.to_string());
        self.conn.ensure().map_err(err)?;
        match self.conn.request("STOP", "STOP").map_err(err)? {
            Line::Ok(s) if s == "STOP" => Ok(()),
            other => Err(StopError(format!("answer {other:?} to STOP"))),
        }
    }

    fn is_busy(&self) -> bool {
        self.current.is_some()
    }
}

/// The face behind a robot controller (`FACE` requests; see the module docs).
#[derive(Debug)]
pub struct LinkFace {
    conn: Conn,
}

impl LinkFace {
    /// Connects and greets the controller (`HELLO`).
    ///
    /// # Errors
    /// [`LinkError`].
    pub fn connect(cfg: LinkConfig) -> Result<Self, LinkError> {
        Ok(Self {
            conn: Conn::connect(cfg)?,
        })
    }

    /// What was received and rejected so far.
    pub fn stats(&self) -> LinkStats {
        self.conn.stats
    }
}

impl Face for LinkFace {
    fn show(&mut self, cue: &CueRequest<'_>, _now_ns: u64) -> Result<(), FaceError> {
        let err = |e: LinkError| FaceError(e.to_string());
        self.conn.ensure().map_err(err)?;
        let line = format!(
            "FACE {:?} {} {}",
            cue.cue,
            cue.target_object.map_or("-".into(), field),
            cue.hold_ms
        );
        match self.conn.request(&line, "FACE").map_err(err)? {
            Line::Ok(s) if s == "FACE" => Ok(()),
            Line::Err(_, reason) => Err(FaceError(format!("the controller refused: {reason}"))),
            other => {
                self.conn.stats.unexpected += 1;
                Err(FaceError(format!("answer {other:?} to FACE")))
            }
        }
    }
}

#[cfg(test)]
mod tests;
