//! `sge run --foxglove` and `sge foxglove`: the live view of a running graph
//! in Foxglove, served over the Foxglove WebSocket protocol by the Foxglove
//! SDK (`foxglove::WebSocketServer`).
//!
//! The channels are those of an `sge record` file ([`channels_of`]): one
//! raw channel per registry topic (the exact sample bytes), the JSON mirror
//! of every fixed-size topic, `foxglove.FrameTransforms` of the mocap bodies
//! and `foxglove.RawImage` of the camera frames, converted by the same code
//! as the recorder's ([`view_message`]); and one more, [`DRIVES_TOPIC`]:
//! the learner's drives of every `sge/learner/event` as numbers a Plot panel
//! draws.
//!
//! Nothing is done for a channel no client subscribed to: a topic is only
//! tapped (an iceoryx2 subscriber, a camera frame slot) while a client
//! subscribes to one of its channels, and a view is only converted for a
//! channel with a subscriber. Logging never blocks: the SDK queues each
//! message per client and, when a slow client's queue of
//! [`LiveOptions::backlog`] messages is full, drops the oldest (the SDK
//! does not count those drops in its API; it logs them through `tracing`).
//! Samples the live view missed itself (its subscriber buffer overflowed)
//! show as gaps in their sequence numbers and are counted as `lost`.
//!
//! # Examples
//!
//! ```
//! use sge_observe::live::{parse_bind, LiveOptions, LiveView, DRIVES_TOPIC};
//!
//! assert_eq!(parse_bind("127.0.0.1", 8765).unwrap(), ("127.0.0.1".to_string(), 8765));
//! assert_eq!(parse_bind("0.0.0.0:9000", 8765).unwrap(), ("0.0.0.0".to_string(), 9000));
//! assert!(parse_bind("nope:port", 8765).is_err());
//!
//! let prefix = format!("sge_doc_live_{}_", std::process::id());
//! let opts = LiveOptions { port: 0, ..LiveOptions::new(&prefix) };
//! let live = LiveView::start(opts).unwrap();
//! assert!(live.port() > 0);
//! assert!(live.channel_topics().iter().any(|t| t == DRIVES_TOPIC));
//! let summary = live.finish().unwrap();
//! assert_eq!(summary.clients, 0);
//! sge_ipc::remove_prefix_files(&prefix).unwrap();
//! ```

use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use serde::Serialize;
use serde_json::{json, Value};
use sge_types::services::{self, TopicInfo};
use sge_types::LearnerEvent;

use super::mcap_schema::{channels_of, view_message, View};
use super::{watch, Observer, ObserverError, Tap, WatchEnd};
use crate::decode::Wire;

/// The port the live view listens on unless told: 0, a free one (printed
/// as the URL to open), so two graphs on one machine never share a port.
/// Foxglove's "Open connection" dialog proposes 8765: pass `--port 8765`
/// (`--foxglove-port 8765`) to use it.
pub const DEFAULT_PORT: u16 = 0;
/// The address the live view binds to by default: this machine only.
pub const DEFAULT_BIND: &str = "127.0.0.1";
/// Messages queued per client before the SDK drops the oldest.
pub const DEFAULT_BACKLOG: usize = 64;
/// The channel of the learner's drives (JSON, one message per learner event).
pub const DRIVES_TOPIC: &str = "sge/learner/drives";
/// The schema name of [`DRIVES_TOPIC`].
pub const DRIVES_SCHEMA: &str = "sge.Drives";

/// How often the taps are opened or closed to follow the subscriptions.
const FOLLOW: Duration = Duration::from_millis(100);

/// Why the live view failed.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The observer.
    #[error(transparent)]
    Observer(#[from] ObserverError),
    /// A bad `--foxglove-bind` / `--port`.
    #[error(
        "bad address {0:?} for the live view: give a host (127.0.0.1, 0.0.0.0, ::1) or host:port"
    )]
    Bind(String),
    /// The SDK refused a channel.
    #[error("cannot create the Foxglove channel {topic}: {reason}")]
    Channel {
        /// The channel's topic.
        topic: String,
        /// The SDK's reason.
        reason: String,
    },
    /// The WebSocket server could not start (port in use?).
    #[error("cannot serve the live view on {addr}: {reason} (port in use? try --foxglove-port 0)")]
    Server {
        /// host:port.
        addr: String,
        /// The SDK's reason.
        reason: String,
    },
    /// A thread could not be started or panicked.
    #[error("the live view's subscriber thread {0}")]
    Thread(String),
    /// A bad option.
    #[error("{0}")]
    Usage(String),
}

/// What to serve, and where.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// The graph's prefix.
    pub prefix: String,
    /// The host to bind to.
    pub host: String,
    /// The port (0: a free one; [`LiveView::port`] says which).
    pub port: u16,
    /// The topics (default: all of the registry).
    pub topics: Vec<&'static TopicInfo>,
    /// Messages queued per client before the oldest is dropped.
    pub backlog: usize,
}

impl LiveOptions {
    /// Every topic, on 127.0.0.1 at a free port, a backlog of [`DEFAULT_BACKLOG`].
    pub fn new(prefix: &str) -> Self {
        Self {
            prefix: prefix.to_string(),
            host: DEFAULT_BIND.to_string(),
            port: DEFAULT_PORT,
            topics: services::TOPICS.iter().collect(),
            backlog: DEFAULT_BACKLOG,
        }
    }
}

/// Splits `bind` (a host, or host:port) into the host and port to bind;
/// a host alone takes `port`. An IPv6 host is bracketed (`[::1]`).
///
/// # Errors
/// [`LiveError::Bind`] for an empty host, a bad port, or characters no
/// host name or address has.
pub fn parse_bind(bind: &str, port: u16) -> Result<(String, u16), LiveError> {
    let bad = || LiveError::Bind(bind.to_string());
    let bind = bind.trim();
    let (host, port) = if let Some(rest) = bind.strip_prefix('[') {
        let (h, tail) = rest.split_once(']').ok_or_else(bad)?;
        let port = match tail.strip_prefix(':') {
            Some(p) => p.parse().map_err(|_| bad())?,
            None if tail.is_empty() => port,
            None => return Err(bad()),
        };
        h.parse::<std::net::Ipv6Addr>().map_err(|_| bad())?;
        (format!("[{h}]"), port)
    } else if bind.parse::<std::net::Ipv6Addr>().is_ok() {
        (format!("[{bind}]"), port)
    } else if let Some((h, p)) = bind.rsplit_once(':') {
        (h.to_string(), p.parse().map_err(|_| bad())?)
    } else {
        (bind.to_string(), port)
    };
    let name_ok = |h: &str| {
        !h.is_empty()
            && h.len() <= 253
            && h.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '.' || c == '-')
    };
    if !(host.starts_with('[') || host.parse::<IpAddr>().is_ok() || name_ok(&host)) {
        return Err(bad());
    }
    Ok((host, port))
}

/// The JSON Schema of [`DRIVES_TOPIC`].
pub fn drives_schema() -> Vec<u8> {
    let num = json!({"type": "number"});
    json!({
        "title": DRIVES_SCHEMA,
        "description": "The learner's drives at each sge/learner/event (see docs/introspection.md)",
        "type": "object",
        "properties": {
            "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
            "novelty": num, "mastery": num, "confidence": num,
            "task_count": {"type": "integer", "minimum": 0},
            "behavior": {"type": "string"},
            "behavior_code": {"type": "integer"},
            "event": {"type": "string"}
        }
    })
    .to_string()
    .into_bytes()
}

/// A learner event's drives as the message of [`DRIVES_TOPIC`], stamped
/// `at_ns` (wall clock); `None` if the payload is not a `LearnerEvent` or a
/// drive is not finite.
pub fn drives_message(payload: &[u8], at_ns: u64) -> Option<Value> {
    let ev = LearnerEvent::from_bytes(payload).ok()?;
    if !(ev.novelty.is_finite() && ev.mastery.is_finite() && ev.confidence.is_finite()) {
        return None;
    }
    let behavior = ev.behavior().map_or("unknown", |b| b.name());
    let event = ev.kind().map_or("unknown", |k| k.name());
    Some(json!({
        "timestamp": {"sec": at_ns / 1_000_000_000, "nsec": at_ns % 1_000_000_000},
        "novelty": ev.novelty, "mastery": ev.mastery, "confidence": ev.confidence,
        "task_count": ev.task_count, "behavior": behavior, "behavior_code": ev.behavior,
        "event": event,
    }))
}

/// What a channel sends: a view of its topic, or the drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    View(View),
    Drives,
}

/// Per topic: what the live view saw and sent.
#[derive(Debug, Clone, Default, Serialize, PartialEq, Eq)]
pub struct LiveTopicCounts {
    /// The topic.
    pub topic: String,
    /// Samples received while a client subscribed to one of its channels.
    pub received: u64,
    /// Messages handed to the WebSocket server, all its channels.
    pub sent: u64,
    /// Samples that did not convert for a subscribed view (a frame that is
    /// not RGB, a payload that does not decode).
    pub unconverted: u64,
    /// Samples missed before the live view got them (sequence gaps).
    pub lost: u64,
}

/// What a live view served.
#[derive(Debug, Clone, Serialize)]
pub struct LiveSummary {
    /// `ws://host:port`.
    pub url: String,
    /// Seconds served.
    pub seconds: f64,
    /// Clients that connected.
    pub clients: u64,
    /// Channel subscriptions by clients.
    pub subscriptions: u64,
    /// Per topic with samples.
    pub topics: Vec<LiveTopicCounts>,
}

impl LiveSummary {
    /// A short text for a terminal.
    pub fn text(&self) -> String {
        let mut s = format!(
            "live view {} for {:.1} s: {} client(s), {} subscription(s)\n",
            self.url, self.seconds, self.clients, self.subscriptions
        );
        for t in &self.topics {
            s.push_str(&format!(
                "  {:<24} {:>7} received {:>7} sent {:>5} unconverted {:>5} lost\n",
                t.topic, t.received, t.sent, t.unconverted, t.lost
            ));
        }
        s
    }
}

#[derive(Default)]
struct Counters {
    received: Vec<AtomicU64>,
    sent: Vec<AtomicU64>,
    unconverted: Vec<AtomicU64>,
    lost: Vec<AtomicU64>,
    clients: AtomicU64,
    subscriptions: AtomicU64,
}

/// Counts clients and subscriptions (the SDK calls it from its runtime).
struct Listener(Arc<Counters>);

impl ServerListener for Listener {
    fn on_subscribe(&self, _client: Client, _channel: ChannelView) {
        self.0.subscriptions.fetch_add(1, Ordering::Relaxed);
    }
    fn on_client_connect(&self) {
        self.0.clients.fetch_add(1, Ordering::Relaxed);
    }
}

/// One topic's Foxglove channels.
struct TopicChannels {
    info: &'static TopicInfo,
    channels: Vec<(Arc<RawChannel>, Kind)>,
}

impl TopicChannels {
    fn watched(&self) -> bool {
        self.channels.iter().any(|(c, _)| c.has_sinks())
    }
}

/// A running live view: the WebSocket server and the subscriber thread.
pub struct LiveView {
    stop: Arc<AtomicBool>,
    counters: Arc<Counters>,
    topics: Vec<&'static TopicInfo>,
    channel_topics: Vec<String>,
    server: Option<foxglove::WebSocketServerHandle>,
    thread: Option<JoinHandle<Result<(), LiveError>>>,
    url: String,
    port: u16,
    t0: Instant,
    // The channels' context: the server and the channels hold it weakly, so
    // without this the server advertises nothing and every log goes nowhere.
    _ctx: Arc<Context>,
}

impl std::fmt::Debug for LiveView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveView")
            .field("url", &self.url)
            .finish_non_exhaustive()
    }
}

fn build_channels(
    ctx: &Arc<Context>,
    topics: &[&'static TopicInfo],
) -> Result<Vec<TopicChannels>, LiveError> {
    let mut out = Vec::new();
    for &info in topics {
        let mut channels = Vec::new();
        let mut add = |topic: &str, enc: &str, schema: Schema, kind| {
            let ch = ChannelBuilder::new(topic)
                .message_encoding(enc)
                .schema(schema)
                .context(ctx)
                .build_raw()
                .map_err(|e| LiveError::Channel {
                    topic: topic.to_string(),
                    reason: e.to_string(),
                })?;
            channels.push((ch, kind));
            Ok::<(), LiveError>(())
        };
        for spec in channels_of(info, true) {
            let schema = Schema::new(spec.schema_name, spec.schema_encoding, spec.schema);
            add(
                &spec.topic,
                spec.message_encoding,
                schema,
                Kind::View(spec.view),
            )?;
        }
        if info.service == services::LEARNER_EVENT {
            let schema = Schema::new(DRIVES_SCHEMA, "jsonschema", drives_schema());
            add(DRIVES_TOPIC, "json", schema, Kind::Drives)?;
        }
        out.push(TopicChannels { info, channels });
    }
    Ok(out)
}

fn wall_minus_mono() -> i128 {
    let wall = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i128);
    wall - sge_ipc::now_ns() as i128
}

impl LiveView {
    /// Creates the channels, starts the WebSocket server and the
    /// subscriber thread.
    ///
    /// # Errors
    /// [`LiveError`]: a bad prefix, the port in use, a backlog of 0.
    pub fn start(opts: LiveOptions) -> Result<Self, LiveError> {
        if opts.backlog == 0 {
            return Err(LiveError::Usage("the backlog must be at least 1".into()));
        }
        // A bad prefix fails here, not in the thread.
        sge_ipc::Prefix::resolve(Some(&opts.prefix)).map_err(ObserverError::from)?;
        let ctx = Context::new();
        let topic_channels = build_channels(&ctx, &opts.topics)?;
        let channel_topics = topic_channels
            .iter()
            .flat_map(|t| t.channels.iter().map(|(c, _)| c.topic().to_string()))
            .collect();
        let n = opts.topics.len();
        let zeros = || (0..n).map(|_| AtomicU64::new(0)).collect();
        let counters = Arc::new(Counters {
            received: zeros(),
            sent: zeros(),
            unconverted: zeros(),
            lost: zeros(),
            ..Counters::default()
        });
        let server = WebSocketServer::new()
            .name(format!("sge {}", opts.prefix))
            .bind(&opts.host, opts.port)
            .context(&ctx)
            .message_backlog_size(opts.backlog)
            .listener(Arc::new(Listener(counters.clone())))
            .start_blocking()
            .map_err(|e| LiveError::Server {
                addr: format!("{}:{}", opts.host, opts.port),
                reason: e.to_string(),
            })?;
        let port = server.port();
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let thread = {
            let stop = stop.clone();
            let counters = counters.clone();
            let prefix = opts.prefix.clone();
            std::thread::Builder::new()
                .name("sge-foxglove-sub".into())
                .spawn(move || {
                    let obs = Observer::new(
                        &format!("sge-foxglove-{}", std::process::id()),
                        Some(&prefix),
                    )?;
                    let _ = ready_tx.send(());
                    subscribe_loop(&obs, &topic_channels, &counters, &stop)
                })
                .map_err(|e| LiveError::Thread(format!("could not start: {e}")))?
        };
        if ready_rx.recv().is_err() {
            // The thread ended before its node existed: its error.
            server.stop().detach_all();
            return Err(match thread.join() {
                Ok(Err(e)) => e,
                _ => LiveError::Thread("panicked".into()),
            });
        }
        Ok(Self {
            stop,
            counters,
            topics: opts.topics,
            channel_topics,
            server: Some(server),
            thread: Some(thread),
            url: format!("ws://{}:{port}", opts.host),
            port,
            t0: Instant::now(),
            _ctx: ctx,
        })
    }

    /// The port it listens on.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// `ws://host:port`, what Foxglove's "Open connection" takes.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// The topics of every channel it serves.
    pub fn channel_topics(&self) -> &[String] {
        &self.channel_topics
    }

    /// Clients connected now.
    pub fn client_count(&self) -> usize {
        self.server.as_ref().map_or(0, |s| s.client_count())
    }

    /// Stops the server and the subscriber thread.
    ///
    /// # Errors
    /// [`LiveError`] from the subscriber thread.
    pub fn finish(mut self) -> Result<LiveSummary, LiveError> {
        self.stop.store(true, Ordering::SeqCst);
        let r = self.thread.take().map(JoinHandle::join);
        if let Some(s) = self.server.take() {
            // Clients are told the server is going; its tasks end with them.
            s.stop().detach_all();
        }
        match r {
            Some(Ok(r)) => r?,
            _ => return Err(LiveError::Thread("panicked".into())),
        }
        let c = &self.counters;
        let topics = self
            .topics
            .iter()
            .enumerate()
            .map(|(i, t)| LiveTopicCounts {
                topic: t.service.to_string(),
                received: c.received[i].load(Ordering::SeqCst),
                sent: c.sent[i].load(Ordering::SeqCst),
                unconverted: c.unconverted[i].load(Ordering::SeqCst),
                lost: c.lost[i].load(Ordering::SeqCst),
            })
            .filter(|t| t.received > 0)
            .collect();
        Ok(LiveSummary {
            url: self.url.clone(),
            seconds: self.t0.elapsed().as_secs_f64(),
            clients: c.clients.load(Ordering::SeqCst),
            subscriptions: c.subscriptions.load(Ordering::SeqCst),
            topics,
        })
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
    }
}

/// Sends one sample to every subscribed channel of its topic.
fn send(
    tc: &TopicChannels,
    i: usize,
    h: &[u8],
    p: &[u8],
    at: u64,
    buf: &mut Vec<u8>,
    c: &Counters,
) {
    let meta = || PartialMetadata::with_log_time(at);
    for (ch, kind) in &tc.channels {
        if !ch.has_sinks() {
            continue;
        }
        let v = match kind {
            Kind::View(View::Raw) => {
                buf.clear();
                buf.extend_from_slice(h);
                buf.extend_from_slice(p);
                ch.log_with_meta(buf, meta());
                c.sent[i].fetch_add(1, Ordering::Relaxed);
                continue;
            }
            Kind::View(view) => view_message(tc.info, *view, h, p, at),
            Kind::Drives => drives_message(p, at),
        };
        match v {
            Some(v) => {
                ch.log_with_meta(v.to_string().as_bytes(), meta());
                c.sent[i].fetch_add(1, Ordering::Relaxed);
            }
            None => {
                c.unconverted[i].fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

fn subscribe_loop(
    obs: &Observer,
    topics: &[TopicChannels],
    c: &Counters,
    stop: &AtomicBool,
) -> Result<(), LiveError> {
    let offset = wall_minus_mono();
    let mut taps: Vec<Option<Box<dyn Tap>>> = topics.iter().map(|_| None).collect();
    let mut last_seq: Vec<HashMap<u32, u64>> = topics.iter().map(|_| HashMap::new()).collect();
    // Each refused topic is said once (e.g. no free camera frame slot).
    let mut told: Vec<Option<String>> = topics.iter().map(|_| None).collect();
    let mut buf = Vec::new();
    loop {
        // Follow the subscriptions: tap what is watched, release the rest.
        for (i, tc) in topics.iter().enumerate() {
            if !tc.watched() {
                taps[i] = None;
                last_seq[i].clear();
            } else if taps[i].is_none() {
                match obs.tap(tc.info.service) {
                    Ok(t) => taps[i] = Some(t),
                    Err(e) => {
                        let msg = e.to_string();
                        if told[i].as_deref() != Some(&msg) {
                            eprintln!("sge foxglove: {msg}");
                            told[i] = Some(msg);
                        }
                    }
                }
            }
        }
        let (idx, boxes): (Vec<usize>, Vec<Box<dyn Tap>>) = taps
            .iter_mut()
            .enumerate()
            .filter_map(|(i, t)| t.take().map(|t| (i, t)))
            .unzip();
        let mut errors = Vec::new();
        let end = watch(
            &boxes,
            Some(Instant::now() + FOLLOW),
            Duration::from_millis(5),
            || {
                for (k, tap) in boxes.iter().enumerate() {
                    let i = idx[k];
                    let r = tap.drain(&mut |s| {
                        c.received[i].fetch_add(1, Ordering::Relaxed);
                        let seq = s.header.sequence;
                        if let Some(prev) = last_seq[i].insert(s.header.source_id, seq) {
                            if seq > prev.saturating_add(1) {
                                c.lost[i].fetch_add(seq - prev - 1, Ordering::Relaxed);
                            }
                        }
                        let at = (i128::from(s.header.published_at_ns) + offset).max(0) as u64;
                        send(&topics[i], i, s.user_header, s.payload, at, &mut buf, c);
                    });
                    if let Err(e) = r {
                        errors.push(e.to_string());
                    }
                }
                !stop.load(Ordering::SeqCst)
            },
        )?;
        for (k, b) in idx.iter().zip(boxes) {
            taps[*k] = Some(b);
        }
        if !errors.is_empty() {
            errors.dedup();
            eprintln!("sge foxglove: {}", errors.join("; "));
        }
        if end != WatchEnd::Time {
            return Ok(());
        }
    }
}

/// The options of `sge foxglove`.
#[derive(Debug, Clone, clap::Args)]
pub struct FoxgloveArgs {
    /// The iceoryx2 prefix of the graph (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// The port (default 0: a free one, printed; Foxglove proposes 8765).
    #[arg(long, default_value_t = DEFAULT_PORT)]
    pub port: u16,
    /// The address to bind: a host (127.0.0.1: this machine only; 0.0.0.0:
    /// every interface) or host:port.
    #[arg(long, default_value = DEFAULT_BIND)]
    pub bind: String,
    /// Stop after this many seconds (default: until Ctrl-C).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Messages queued per client before the oldest is dropped.
    #[arg(long, default_value_t = DEFAULT_BACKLOG)]
    pub backlog: usize,
}

/// Runs `sge foxglove` until `--seconds` pass or SIGINT/SIGTERM.
///
/// # Errors
/// [`LiveError`].
pub fn command(args: &FoxgloveArgs) -> Result<LiveSummary, LiveError> {
    if let Some(s) = args.seconds {
        if !(s > 0.0 && s.is_finite()) {
            return Err(LiveError::Usage(format!(
                "--seconds must be a positive number, got {s}"
            )));
        }
    }
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let prefix = sge_ipc::Prefix::resolve(args.prefix.as_deref()).map_err(ObserverError::from)?;
    let (host, port) = parse_bind(&args.bind, args.port)?;
    let stop = sge_ipc::Stop::install_handlers()
        .map_err(|e| LiveError::Usage(format!("cannot install the signal handlers: {e}")))?;
    let live = LiveView::start(LiveOptions {
        host,
        port,
        backlog: args.backlog,
        ..LiveOptions::new(prefix.as_str())
    })?;
    eprintln!(
        "sge foxglove: prefix {}, live view on {} (Foxglove: Open connection → Foxglove WebSocket → {})",
        prefix.as_str(),
        live.url(),
        live.url()
    );
    let end = args
        .seconds
        .map(|s| Instant::now() + Duration::from_secs_f64(s));
    while stop.count() == 0 && end.is_none_or(|e| Instant::now() < e) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let summary = live.finish()?;
    print!("{}", summary.text());
    Ok(summary)
}

#[cfg(test)]
mod tests;
