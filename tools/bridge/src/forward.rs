//! The running bridge: a zenoh session, an export thread (taps on the
//! local topics) feeding a zenoh sender thread, zenoh subscribers feeding
//! an import thread (iceoryx2 publishers); every queue bounded, every drop
//! counted.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use zenoh::qos::CongestionControl;
use zenoh::Wait;

use sge_types::services::{PayloadKind, TopicInfo};

use crate::config::zenoh_config;
use crate::refusals::{self, Snapshot};
use crate::security::{Security, SecuritySummary};
use crate::summary::{arrow, BridgeSummary, TopicCounts};
use crate::{envelope, BridgeError, Direction, Route};
use sge_ipc::Stop;
use sge_observe::replay::{port, BadLength, Port};
use sge_observe::{watch, Observer, Tap, TapError};

/// What `Bridge::start` needs.
#[derive(Debug, Clone)]
pub struct BridgeOptions {
    /// The local graph's iceoryx2 prefix.
    pub prefix: String,
    /// The topics and their directions ([`super::plan`]).
    pub routes: Vec<Route>,
    /// zenoh endpoints to listen on.
    pub listen: Vec<String>,
    /// zenoh endpoints to connect to.
    pub connect: Vec<String>,
    /// A zenoh key prefix for every topic.
    pub key_prefix: Option<String>,
    /// zenoh multicast scouting on.
    pub scout: bool,
    /// The capacity of each bounded queue.
    pub queue: usize,
    /// TLS, user/password, and whether a non-loopback endpoint without
    /// them is allowed (`Security::default()`: loopback only, as before).
    pub security: Security,
}

#[derive(Debug, Default)]
struct Counters {
    forwarded: AtomicU64,
    bytes: AtomicU64,
    rate_limited: AtomicU64,
    dropped: AtomicU64,
    lost: AtomicU64,
    rejected: AtomicU64,
    errors: AtomicU64,
    waiting: AtomicBool,
    last_error: Mutex<Option<String>>,
}

impl Counters {
    fn error(&self, what: String, counter: &AtomicU64) {
        let n = counter.fetch_add(1, Ordering::Relaxed);
        // The first of a kind on stderr at once; the rest in the stats.
        if n == 0 {
            eprintln!("sge bridge: {what}");
        }
        if let Ok(mut l) = self.last_error.lock() {
            *l = Some(what);
        }
    }
}

#[derive(Debug)]
struct TopicState {
    route: Route,
    key: String,
    counters: Counters,
}

type Queued = (usize, Vec<u8>);
type Worker = (String, JoinHandle<Result<(), String>>);

/// A running bridge. [`Bridge::finish`] stops it and sums up.
pub struct Bridge {
    topics: Arc<Vec<TopicState>>,
    stop: Stop,
    session: zenoh::Session,
    subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    workers: Vec<Worker>,
    started: Instant,
    prefix: String,
    listen: Vec<String>,
    connect: Vec<String>,
    security: SecuritySummary,
    refusal_base: Snapshot,
    peers_max: AtomicUsize,
}

impl std::fmt::Debug for Bridge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bridge")
            .field("prefix", &self.prefix)
            .finish_non_exhaustive()
    }
}

/// The keys of one direction.
fn keys(topics: &[TopicState], d: Direction) -> Vec<String> {
    topics
        .iter()
        .filter(|t| t.route.direction == d)
        .map(|t| t.key.clone())
        .collect()
}

impl Bridge {
    /// Opens the zenoh session and the local ports, and starts forwarding.
    /// `stop` ends the threads (a signal, or [`Bridge::finish`]).
    ///
    /// # Errors
    /// [`BridgeError`]: nothing to bridge, no endpoint, zenoh refused, an
    /// import's publisher could not be created.
    pub fn start(opts: &BridgeOptions, stop: Stop) -> Result<Self, BridgeError> {
        if opts.routes.is_empty() {
            return Err(BridgeError::Usage(
                "nothing to bridge: give --export and/or --import topics".into(),
            ));
        }
        if opts.listen.is_empty() && opts.connect.is_empty() && !opts.scout {
            return Err(BridgeError::Usage(
                "no way to reach a peer: give --listen tcp/0.0.0.0:7447 or --connect tcp/HOST:7447 \
                 (or --scout)"
                    .into(),
            ));
        }
        if opts.queue == 0 {
            return Err(BridgeError::Usage("--queue must be at least 1".into()));
        }
        let _ = sge_ipc::Prefix::new(&opts.prefix)?;
        for w in opts
            .security
            .check(&opts.listen, &opts.connect, opts.scout)?
        {
            eprintln!("sge bridge: warning: {w}");
        }
        refusals::install();
        let refusal_base = refusals::snapshot();
        let topics: Arc<Vec<TopicState>> = Arc::new(
            opts.routes
                .iter()
                .map(|r| TopicState {
                    route: *r,
                    key: match &opts.key_prefix {
                        Some(ns) => format!("{}/{}", ns.trim_end_matches('/'), r.info.service),
                        None => r.info.service.to_string(),
                    },
                    counters: Counters::default(),
                })
                .collect(),
        );
        let config = zenoh_config(
            opts,
            &keys(&topics, Direction::Import),
            &keys(&topics, Direction::Export),
        )?;
        let session = zenoh::open(config)
            .wait()
            .map_err(|e| BridgeError::Zenoh(format!("cannot open the session: {e}")))?;
        let mut bridge = Self {
            topics: Arc::clone(&topics),
            stop: stop.clone(),
            session,
            subscribers: Vec::new(),
            workers: Vec::new(),
            started: Instant::now(),
            prefix: opts.prefix.clone(),
            listen: opts.listen.clone(),
            connect: opts.connect.clone(),
            security: opts.security.summary(),
            refusal_base,
            peers_max: AtomicUsize::new(0),
        };
        let has = |d: Direction| topics.iter().any(|t| t.route.direction == d);
        if has(Direction::Import) {
            bridge.start_import(opts.queue)?;
        }
        if has(Direction::Export) {
            bridge.start_export(opts.queue)?;
        }
        Ok(bridge)
    }

    fn start_import(&mut self, queue: usize) -> Result<(), BridgeError> {
        let (tx, rx) = sync_channel::<Queued>(queue);
        let (ready_tx, ready_rx) = sync_channel::<Result<(), String>>(1);
        let topics = Arc::clone(&self.topics);
        let stop = self.stop.clone();
        let prefix = self.prefix.clone();
        let handle = std::thread::Builder::new()
            .name("sge-bridge-import".into())
            .spawn(move || import_loop(&prefix, &topics, &rx, &stop, &ready_tx))
            .map_err(|e| BridgeError::Thread(e.to_string()))?;
        self.workers.push(("import".into(), handle));
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(BridgeError::Port(e)),
            Err(_) => return Err(self.join_failed("import")),
        }
        for (i, t) in self.topics.iter().enumerate() {
            if t.route.direction != Direction::Import {
                continue;
            }
            let topics = Arc::clone(&self.topics);
            let tx: SyncSender<Queued> = tx.clone();
            let sub = self
                .session
                .declare_subscriber(t.key.clone())
                .callback(move |sample: zenoh::sample::Sample| {
                    on_zenoh_sample(&topics[i], i, &sample, &tx);
                })
                .wait()
                .map_err(|e| BridgeError::Zenoh(format!("cannot subscribe to {}: {e}", t.key)))?;
            self.subscribers.push(sub);
        }
        Ok(())
    }

    fn start_export(&mut self, queue: usize) -> Result<(), BridgeError> {
        let (tx, rx) = sync_channel::<Queued>(queue);
        let mut publishers = Vec::new();
        for (i, t) in self.topics.iter().enumerate() {
            if t.route.direction != Direction::Export {
                continue;
            }
            let p = self
                .session
                .declare_publisher(t.key.clone())
                .congestion_control(CongestionControl::Block)
                .express(true)
                .wait()
                .map_err(|e| BridgeError::Zenoh(format!("cannot publish on {}: {e}", t.key)))?;
            publishers.push((i, p, envelope::attachment(t.route.info)));
        }
        let topics = Arc::clone(&self.topics);
        let stop = self.stop.clone();
        let sender = std::thread::Builder::new()
            .name("sge-bridge-send".into())
            .spawn(move || {
                send_loop(&topics, &publishers, &rx, &stop);
                Ok(())
            })
            .map_err(|e| BridgeError::Thread(e.to_string()))?;
        self.workers.push(("zenoh sender".into(), sender));
        let topics = Arc::clone(&self.topics);
        let stop = self.stop.clone();
        let prefix = self.prefix.clone();
        let (ready_tx, ready_rx) = sync_channel::<Result<(), String>>(1);
        let handle = std::thread::Builder::new()
            .name("sge-bridge-export".into())
            .spawn(move || export_loop(&prefix, &topics, &tx, &stop, &ready_tx))
            .map_err(|e| BridgeError::Thread(e.to_string()))?;
        self.workers.push(("export".into(), handle));
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(BridgeError::Port(e)),
            Err(_) => Err(self.join_failed("export")),
        }
    }

    fn join_failed(&mut self, name: &str) -> BridgeError {
        let Some(pos) = self.workers.iter().position(|(n, _)| n == name) else {
            return BridgeError::Thread(format!("{name}: gone"));
        };
        let (_, h) = self.workers.remove(pos);
        match h.join() {
            Ok(Ok(())) => BridgeError::Thread(format!("{name} ended early")),
            Ok(Err(e)) => BridgeError::Thread(format!("{name}: {e}")),
            Err(_) => BridgeError::Thread(format!("{name} panicked")),
        }
    }

    /// `Err` if a thread of the bridge ended (it only ends on stop).
    ///
    /// # Errors
    /// [`BridgeError::Thread`].
    pub fn check_threads(&mut self) -> Result<(), BridgeError> {
        let ended = self
            .workers
            .iter()
            .find(|(_, h)| h.is_finished())
            .map(|(n, _)| n.clone());
        // A thread ends on its own only on a failure, or after a stop (a
        // signal its WaitSet saw first): read the stop after the threads.
        match ended {
            Some(name) if self.stop.count() == 0 => Err(self.join_failed(&name)),
            _ => Ok(()),
        }
    }

    /// This bridge's zenoh id.
    pub fn zenoh_id(&self) -> String {
        self.session.zid().to_string()
    }

    /// zenoh peers connected now.
    pub fn peers(&self) -> usize {
        let n = self.session.info().peers_zid().wait().count();
        self.peers_max.fetch_max(n, Ordering::Relaxed);
        n
    }

    /// Sessions refused since this bridge started ([`crate::refusals`]:
    /// the process's counts).
    pub fn refusals(&self) -> Snapshot {
        refusals::snapshot().since(&self.refusal_base)
    }

    /// The line `sge bridge` prints at start.
    pub fn banner(&self) -> String {
        let sec = &self.security;
        let mut auth: Vec<&str> = Vec::new();
        for (on, what) in [
            (sec.tls, "TLS"),
            (sec.mutual_tls, "mutual TLS"),
            (sec.credentials, "peers log in"),
            (sec.login, "logs in"),
            (sec.insecure, "--insecure"),
        ] {
            if on {
                auth.push(what);
            }
        }
        if auth.is_empty() {
            auth.push("no authentication: loopback only");
        }
        let mut s = format!(
            "sge bridge on prefix {} (zenoh {}; listen {:?}, connect {:?}; {}):",
            self.prefix,
            self.zenoh_id(),
            self.listen,
            self.connect,
            auth.join(", ")
        );
        for t in self.topics.iter() {
            s.push_str(&format!(
                "\n  {} {} {}{}",
                t.route.info.service,
                arrow(t.route.direction),
                t.key,
                t.route
                    .max_hz
                    .map(|h| format!(" (at most {h} Hz)"))
                    .unwrap_or_default()
            ));
        }
        s
    }

    /// Every topic's counts now.
    pub fn counts(&self) -> Vec<TopicCounts> {
        self.topics
            .iter()
            .map(|t| {
                let c = &t.counters;
                let ld = |a: &AtomicU64| a.load(Ordering::Relaxed);
                TopicCounts {
                    topic: t.route.info.service.into(),
                    key: t.key.clone(),
                    direction: t.route.direction,
                    max_hz: t.route.max_hz,
                    forwarded: ld(&c.forwarded),
                    bytes: ld(&c.bytes),
                    rate_limited: ld(&c.rate_limited),
                    dropped: ld(&c.dropped),
                    lost: ld(&c.lost),
                    rejected: ld(&c.rejected),
                    errors: ld(&c.errors),
                    last_error: c.last_error.lock().ok().and_then(|l| l.clone()),
                    waiting: c.waiting.load(Ordering::Relaxed),
                }
            })
            .collect()
    }

    /// One line of counts (the periodic stats).
    pub fn stats_line(&self) -> String {
        let mut s = format!("[bridge {:>6.1}s]", self.started.elapsed().as_secs_f64());
        for t in self.counts() {
            s.push_str(&format!(
                " {} {} {}{}",
                t.topic,
                arrow(t.direction),
                t.forwarded,
                if t.waiting {
                    " (no such topic yet)"
                } else {
                    ""
                }
            ));
            for (n, what) in [
                (t.rate_limited, "rate-cut"),
                (t.dropped, "dropped"),
                (t.lost, "lost"),
                (t.rejected, "rejected"),
                (t.errors, "errors"),
            ] {
                if n > 0 {
                    s.push_str(&format!(" {n} {what}"));
                }
            }
            s.push(';');
        }
        let peers = self.peers();
        let r = self.refusals();
        s.push_str(&format!(" peers {peers}"));
        if peers == 0 {
            s.push_str(" (no peer)");
        }
        for (n, what) in [
            (r.refused_here(), "sessions refused here"),
            (r.by_peer, "refused by the peer"),
            (r.acl_denied, "access denied"),
        ] {
            if n > 0 {
                s.push_str(&format!("; {n} {what}"));
            }
        }
        if peers == 0 && r.unreachable > 0 {
            s.push_str(&format!("; {} unreachable", r.unreachable));
        }
        s
    }

    /// Stops the threads, closes the session, sums up.
    ///
    /// # Errors
    /// [`BridgeError::Thread`] if a thread failed.
    pub fn finish(mut self) -> Result<BridgeSummary, BridgeError> {
        self.stop.request();
        for s in std::mem::take(&mut self.subscribers) {
            let _ = s.undeclare().wait();
        }
        let mut failure = None;
        for (name, h) in std::mem::take(&mut self.workers) {
            match h.join() {
                Ok(Ok(())) => {}
                Ok(Err(e)) => failure = Some(BridgeError::Thread(format!("{name}: {e}"))),
                Err(_) => failure = Some(BridgeError::Thread(format!("{name} panicked"))),
            }
        }
        let peers = self.peers();
        let summary = BridgeSummary {
            prefix: self.prefix.clone(),
            zenoh_id: self.zenoh_id(),
            seconds: self.started.elapsed().as_secs_f64(),
            topics: self.counts(),
            peers,
            peers_max: self.peers_max.load(Ordering::Relaxed),
            refusals: self.refusals(),
            security: self.security.clone(),
        };
        let _ = self.session.close().wait();
        match failure {
            Some(e) => Err(e),
            None => Ok(summary),
        }
    }
}

/// A rate limit's clock: `true` if a sample may go now.
fn admit(route: &Route, last: &mut Option<Instant>) -> bool {
    let Some(min) = route.min_interval() else {
        return true;
    };
    let now = Instant::now();
    match last {
        Some(l) if now.duration_since(*l) < min => false,
        _ => {
            *last = Some(now);
            true
        }
    }
}

/// zenoh's callback thread: check, then queue for the import thread.
fn on_zenoh_sample(
    t: &TopicState,
    i: usize,
    sample: &zenoh::sample::Sample,
    tx: &SyncSender<Queued>,
) {
    let data = sample.payload().to_bytes();
    let att = sample.attachment().map(|a| a.to_bytes());
    if let Err(e) = envelope::check(t.route.info, att.as_deref(), &data) {
        t.counters.error(
            format!("refused a sample on {}: {e}", t.key),
            &t.counters.rejected,
        );
        return;
    }
    match tx.try_send((i, data.into_owned())) {
        Ok(()) => {}
        Err(TrySendError::Full(_)) => {
            t.counters.dropped.fetch_add(1, Ordering::Relaxed);
        }
        Err(TrySendError::Disconnected(_)) => {}
    }
}

fn import_loop(
    prefix: &str,
    topics: &[TopicState],
    rx: &Receiver<Queued>,
    stop: &Stop,
    ready: &SyncSender<Result<(), String>>,
) -> Result<(), String> {
    let setup = || -> Result<_, String> {
        let p = sge_ipc::Prefix::new(prefix).map_err(|e| e.to_string())?;
        let node = sge_ipc::node(
            &format!("sge-bridge-import-{}", std::process::id()),
            &p.config(),
        )
        .map_err(|e| format!("cannot create the import node on prefix {prefix}: {e}"))?;
        let mut ports: Vec<Option<Box<dyn Port>>> = Vec::new();
        for t in topics {
            if t.route.direction != Direction::Import {
                ports.push(None);
                continue;
            }
            let p = port(&node, t.route.info.service).map_err(|e| {
                format!(
                    "cannot publish {} on prefix {prefix}: {e} (a live publisher holds its only \
                     slot? import it on another prefix, or stop that publisher)",
                    t.route.info.service
                )
            })?;
            ports.push(Some(p));
        }
        Ok((node, ports))
    };
    let (_node, mut ports) = match setup() {
        Ok(x) => {
            let _ = ready.send(Ok(()));
            x
        }
        Err(e) => {
            let _ = ready.send(Err(e.clone()));
            return Err(e);
        }
    };
    let mut last: Vec<Option<Instant>> = vec![None; topics.len()];
    while stop.count() == 0 {
        let (i, data) = match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(x) => x,
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        let (Some(t), Some(Some(p))) = (topics.get(i), ports.get_mut(i)) else {
            continue;
        };
        let c = &t.counters;
        if !admit(&t.route, &mut last[i]) {
            c.rate_limited.fetch_add(1, Ordering::Relaxed);
            continue;
        }
        match p.send(&data, None) {
            Ok(Ok(())) => {
                c.forwarded.fetch_add(1, Ordering::Relaxed);
                c.bytes.fetch_add(data.len() as u64, Ordering::Relaxed);
            }
            Ok(Err(BadLength)) => c.error(
                format!("refused a sample on {}: its bytes do not decode", t.key),
                &c.rejected,
            ),
            Err(e) => c.error(
                format!("publishing {} failed: {e}", t.route.info.service),
                &c.errors,
            ),
        }
    }
    Ok(())
}

fn send_loop(
    topics: &[TopicState],
    publishers: &[(usize, zenoh::pubsub::Publisher<'static>, String)],
    rx: &Receiver<Queued>,
    stop: &Stop,
) {
    while stop.count() == 0 {
        let (i, data) = match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(x) => x,
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        let (Some(t), Some((_, p, att))) =
            (topics.get(i), publishers.iter().find(|(j, ..)| *j == i))
        else {
            continue;
        };
        let len = data.len() as u64;
        match p.put(data).attachment(att.as_str()).wait() {
            Ok(()) => {
                t.counters.forwarded.fetch_add(1, Ordering::Relaxed);
                t.counters.bytes.fetch_add(len, Ordering::Relaxed);
            }
            Err(e) => t.counters.error(
                format!("zenoh put on {} failed: {e}", t.key),
                &t.counters.errors,
            ),
        }
    }
}

/// Per exported topic: the tap once the topic exists, the sequence seen
/// last per source, the rate limit's clock.
struct ExportState {
    last_seq: Vec<(u32, u64)>,
    last_sent: Option<Instant>,
}

fn export_loop(
    prefix: &str,
    topics: &[TopicState],
    tx: &SyncSender<Queued>,
    stop: &Stop,
    ready: &SyncSender<Result<(), String>>,
) -> Result<(), String> {
    let obs = match Observer::new(
        &format!("sge-bridge-export-{}", std::process::id()),
        Some(prefix),
    ) {
        Ok(o) => {
            let _ = ready.send(Ok(()));
            o
        }
        Err(e) => {
            let e = format!("cannot create the export node: {e}");
            let _ = ready.send(Err(e.clone()));
            return Err(e);
        }
    };
    let mut missing: Vec<usize> = (0..topics.len())
        .filter(|&i| topics[i].route.direction == Direction::Export)
        .collect();
    let mut taps: Vec<Box<dyn Tap>> = Vec::new();
    let mut index: Vec<usize> = Vec::new();
    let mut state: Vec<ExportState> = (0..topics.len())
        .map(|_| ExportState {
            last_seq: Vec::new(),
            last_sent: None,
        })
        .collect();
    while stop.count() == 0 {
        missing.retain(|&i| {
            let t = &topics[i];
            match tap_or_create(&obs, t.route.info) {
                Ok(tap) => {
                    t.counters.waiting.store(false, Ordering::Relaxed);
                    taps.push(tap);
                    index.push(i);
                    false
                }
                Err(None) => {
                    t.counters.waiting.store(true, Ordering::Relaxed);
                    true
                }
                Err(Some(e)) => {
                    t.counters
                        .error(format!("cannot export {}: {e}", t.key), &t.counters.errors);
                    t.counters.waiting.store(true, Ordering::Relaxed);
                    true
                }
            }
        });
        // Retry missing topics every half second; else wake for the stop.
        let span = if missing.is_empty() { 1000 } else { 500 };
        let poll = if taps.iter().all(|t| t.listener().is_some()) {
            Duration::from_millis(100)
        } else {
            Duration::from_millis(2)
        };
        let deadline = Instant::now() + Duration::from_millis(span);
        let mut failure = None;
        let end = watch(&taps, Some(deadline), poll, || {
            for (tap, &i) in taps.iter().zip(&index) {
                let t = &topics[i];
                let st = &mut state[i];
                let r = tap.drain(&mut |s| forward(t, i, st, &s, tx));
                if let Err(e) = r {
                    failure = Some(e.to_string());
                }
            }
            stop.count() == 0 && failure.is_none()
        })
        .map_err(|e| e.to_string())?;
        if let Some(e) = failure {
            return Err(e);
        }
        if end == sge_observe::WatchEnd::Signal {
            stop.request();
        }
    }
    Ok(())
}

/// The tap on `info`'s topic. A fixed-size topic that does not exist yet is
/// created with its `sge_ipc::topic` QoS (through a publisher port, held
/// until the tap is open: the service lives while one of them does), so a
/// publisher that appears later and sends at once (a console's first
/// sentence, `sge speech say`) loses nothing. A frame topic is left to its
/// publisher (its slice length is the camera's to choose). `Err(None)`: not
/// there yet, retried; `Err(Some(_))`: another failure.
fn tap_or_create(obs: &Observer, info: &TopicInfo) -> Result<Box<dyn Tap>, Option<TapError>> {
    let retry_or_fail = |r: Result<Box<dyn Tap>, TapError>| match r {
        Err(TapError::NoSuchTopic { .. }) => Err(None),
        r => r.map_err(Some),
    };
    match obs.tap(info.service) {
        Err(TapError::NoSuchTopic { .. }) if info.payload_kind == PayloadKind::Fixed => {
            // Whether this creates it or loses a race to another creator,
            // the tap that follows says what is there (an incompatible
            // topic is an error, counted, not a silent wait).
            let _port = port(obs.node(), info.service).ok();
            retry_or_fail(obs.tap(info.service))
        }
        r => retry_or_fail(r),
    }
}

fn forward(
    t: &TopicState,
    i: usize,
    st: &mut ExportState,
    s: &sge_observe::RawSample<'_>,
    tx: &SyncSender<Queued>,
) {
    let c = &t.counters;
    let (src, seq) = (s.header.source_id, s.header.sequence);
    match st.last_seq.iter_mut().find(|(x, _)| *x == src) {
        Some((_, last)) => {
            if seq > *last + 1 {
                c.lost.fetch_add(seq - *last - 1, Ordering::Relaxed);
            }
            *last = seq;
        }
        None => st.last_seq.push((src, seq)),
    }
    if !admit(&t.route, &mut st.last_sent) {
        c.rate_limited.fetch_add(1, Ordering::Relaxed);
        return;
    }
    let mut data = Vec::with_capacity(s.user_header.len() + s.payload.len());
    data.extend_from_slice(s.user_header);
    data.extend_from_slice(s.payload);
    match tx.try_send((i, data)) {
        Ok(()) => {}
        Err(TrySendError::Full(_)) => {
            c.dropped.fetch_add(1, Ordering::Relaxed);
        }
        Err(TrySendError::Disconnected(_)) => {}
    }
}
