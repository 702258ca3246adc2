//! `sge record OUT.mcap` and `sge run --record OUT.mcap`: every topic of a
//! running graph into an MCAP file, with bounded memory.
//!
//! Two threads: the subscriber loop copies each sample (user header +
//! payload, the exact bytes) into a message and hands it to the writer over
//! a bounded queue; the writer thread writes MCAP (zstd chunks). When the
//! queue is full (a slow disk), the sample is dropped and counted, and the
//! summary says so: a publisher is never blocked, the recorder's memory
//! never grows past `--queue-mb`. Samples lost before the recorder saw them
//! (its subscriber buffer overflowed) show as gaps in their sequence
//! numbers and are counted as `lost_before_queue`.
//!
//! Channels (see [`mcap_schema`](super::mcap_schema)): one raw channel per
//! topic, named like the topic, schema = its registry entry; and, unless
//! `--no-foxglove`, a JSON mirror of every fixed-size topic
//! (`TOPIC/json`), `foxglove.FrameTransforms` of the mocap bodies
//! (`sge/mocap/frame/tf`) and `foxglove.RawImage` of the camera frames
//! (`TOPIC/image`). Log and publish times are the sample's
//! `published_at_ns` on the wall clock (the `CLOCK_MONOTONIC` offset is
//! in the `sge` metadata record).
//!
//! # Examples
//!
//! ```
//! use std::time::Duration;
//! use sge_ipc::{topic, Publisher, TestPrefix};
//! use sge_observe::record::{Recorder, RecordOptions};
//! use sge_types::Heartbeat;
//!
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-doc-record", t.config()).unwrap();
//! let mut beat = Publisher::create(&node, &topic::CORE_HEARTBEAT, 0).unwrap();
//! let out = std::env::temp_dir().join(format!("sge-doc-record-{}.mcap", std::process::id()));
//! let opts = RecordOptions::new(t.prefix().as_str(), &out);
//! let rec = Recorder::start(opts).unwrap();
//! rec.wait_connected(sge_types::services::CORE_HEARTBEAT, Duration::from_secs(5)).unwrap();
//! for i in 0..3 {
//!     beat.send_copy(Heartbeat::new(i, i), i).unwrap();
//! }
//! rec.wait_received(sge_types::services::CORE_HEARTBEAT, 3, Duration::from_secs(5)).unwrap();
//! let summary = rec.finish().unwrap();
//! assert_eq!(summary.topic(sge_types::services::CORE_HEARTBEAT).unwrap().written, 3);
//! assert_eq!(summary.dropped, 0);
//! std::fs::remove_file(out).unwrap();
//! ```

use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use serde::Serialize;
use sge_types::services::{self, TopicInfo};

use super::{watch, Observer, ObserverError, Tap};

#[cfg(test)]
mod tests;
mod writer;

use writer::write_loop;

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The observer.
    #[error(transparent)]
    Observer(#[from] ObserverError),
    /// A topic given to `--topics` is not in the registry.
    #[error("unknown topic {0:?} in --topics; `sge graph --topics` lists them")]
    UnknownTopic(String),
    /// The output file.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// MCAP.
    #[error("MCAP error writing {path}: {source}")]
    Mcap {
        /// The file.
        path: String,
        /// The error.
        source: mcap::McapError,
    },
    /// A thread of the recorder died.
    #[error("the recorder's {0} thread panicked")]
    Panicked(&'static str),
    /// A bad option.
    #[error("{0}")]
    Usage(String),
    /// A wait for a condition timed out.
    #[error("{0}")]
    Timeout(String),
}

/// What and how to record.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// The graph's prefix.
    pub prefix: String,
    /// The MCAP file.
    pub out: PathBuf,
    /// The topics (default: all of the registry).
    pub topics: Vec<&'static TopicInfo>,
    /// The queue's bound, bytes.
    pub queue_bytes: usize,
    /// Also the Foxglove views.
    pub foxglove: bool,
}

impl RecordOptions {
    /// Every topic, a 64 MiB queue, Foxglove views on.
    pub fn new(prefix: &str, out: &Path) -> Self {
        Self {
            prefix: prefix.to_string(),
            out: out.to_path_buf(),
            topics: services::TOPICS.iter().collect(),
            queue_bytes: 64 << 20,
            foxglove: true,
        }
    }
}

/// Per topic: what the recorder saw and wrote.
#[derive(Debug, Clone, Default, Serialize, PartialEq, Eq)]
pub struct TopicCounts {
    /// The topic.
    pub topic: String,
    /// `true` once its services existed and the recorder subscribed.
    pub connected: bool,
    /// Samples received.
    pub received: u64,
    /// Samples written to the raw channel.
    pub written: u64,
    /// Samples dropped because the queue was full.
    pub dropped: u64,
    /// Samples lost before the recorder got them (sequence gaps).
    pub lost_before_queue: u64,
}

/// What a recording holds.
#[derive(Debug, Clone, Serialize)]
pub struct RecordSummary {
    /// The file.
    pub out: String,
    /// Seconds recorded.
    pub seconds: f64,
    /// Per topic.
    pub topics: Vec<TopicCounts>,
    /// Messages written, all channels.
    pub messages: u64,
    /// Samples dropped (queue full), all topics.
    pub dropped: u64,
    /// The file's size, bytes.
    pub bytes: u64,
    /// Most bytes ever waiting in the queue.
    pub queue_peak_bytes: u64,
    /// CPU of the recording process while it recorded, % of one core
    /// (`sge record` only; `None` inside `sge run`).
    pub cpu_percent: Option<f64>,
}

impl RecordSummary {
    /// The counts of one topic.
    pub fn topic(&self, service: &str) -> Option<&TopicCounts> {
        self.topics.iter().find(|t| t.topic == service)
    }

    /// A short text for a terminal.
    pub fn text(&self) -> String {
        let mut s = format!(
            "recorded {:.1} s into {}: {} messages, {:.1} MB, {} dropped (queue full), queue peak {:.1} MB{}\n",
            self.seconds,
            self.out,
            self.messages,
            self.bytes as f64 / 1e6,
            self.dropped,
            self.queue_peak_bytes as f64 / 1e6,
            self.cpu_percent
                .map_or(String::new(), |c| format!(", CPU {c:.1} % of a core"))
        );
        for t in &self.topics {
            s.push_str(&format!(
                "  {:<24} {:>7} written {:>5} dropped {:>5} lost{}\n",
                t.topic,
                t.written,
                t.dropped,
                t.lost_before_queue,
                if t.connected {
                    ""
                } else {
                    "  (never published)"
                }
            ));
        }
        s
    }
}

/// Messages written per topic (raw channel), and in all.
type Written = (Vec<u64>, u64);

struct Msg {
    topic: usize,
    sequence: u64,
    published_ns: u64,
    data: Vec<u8>,
}

#[derive(Default)]
struct Shared {
    received: Vec<AtomicU64>,
    dropped: Vec<AtomicU64>,
    connected: Vec<AtomicBool>,
    lost: Vec<AtomicU64>,
    in_flight: AtomicUsize,
    peak: AtomicUsize,
}

/// A running recorder: its two threads.
pub struct Recorder {
    stop: Arc<AtomicBool>,
    shared: Arc<Shared>,
    topics: Vec<&'static TopicInfo>,
    sub: Option<JoinHandle<Result<(), RecordError>>>,
    writer: Option<JoinHandle<Result<Written, RecordError>>>,
    out: PathBuf,
    t0: Instant,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("out", &self.out)
            .finish_non_exhaustive()
    }
}

fn wall_minus_mono() -> i128 {
    let wall = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i128);
    wall - sge_ipc::now_ns() as i128
}

impl Recorder {
    /// Creates the file and starts both threads. Topics that do not exist
    /// yet are subscribed as soon as they do (retried every 100 ms).
    ///
    /// # Errors
    /// [`RecordError`] if the file cannot be created.
    pub fn start(opts: RecordOptions) -> Result<Self, RecordError> {
        let path = opts.out.display().to_string();
        let file = File::create(&opts.out).map_err(|source| RecordError::Io {
            path: path.clone(),
            source,
        })?;
        let n = opts.topics.len();
        let shared = Arc::new(Shared {
            received: (0..n).map(|_| AtomicU64::new(0)).collect(),
            dropped: (0..n).map(|_| AtomicU64::new(0)).collect(),
            connected: (0..n).map(|_| AtomicBool::new(false)).collect(),
            lost: (0..n).map(|_| AtomicU64::new(0)).collect(),
            ..Shared::default()
        });
        let offset = wall_minus_mono();
        // A message count bound as well as the byte bound: small samples.
        let (tx, rx) = sync_channel::<Msg>(1 << 16);
        let stop = Arc::new(AtomicBool::new(false));
        let writer = {
            let shared = shared.clone();
            let topics = opts.topics.clone();
            let foxglove = opts.foxglove;
            let prefix = opts.prefix.clone();
            std::thread::Builder::new()
                .name("sge-record-writer".into())
                .spawn(move || {
                    write_loop(file, &path, rx, &topics, foxglove, &prefix, offset, &shared)
                })
                .map_err(|source| RecordError::Io {
                    path: opts.out.display().to_string(),
                    source,
                })?
        };
        // The observer is created here so a bad prefix fails `start`.
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let sub = {
            let shared = shared.clone();
            let stop = stop.clone();
            let sub_opts = opts.clone();
            std::thread::Builder::new()
                .name("sge-record-sub".into())
                .spawn(move || subscribe_loop(&sub_opts, tx, &shared, &stop, ready_tx))
                .map_err(|source| RecordError::Io {
                    path: opts.out.display().to_string(),
                    source,
                })?
        };
        let mut rec = Self {
            stop,
            shared,
            topics: opts.topics,
            sub: Some(sub),
            writer: Some(writer),
            out: opts.out,
            t0: Instant::now(),
        };
        if ready_rx.recv().is_err() {
            // The subscriber thread ended before it was ready: its error.
            rec.stop.store(true, Ordering::SeqCst);
            let r = rec.sub.take().map(JoinHandle::join);
            if let Some(Ok(Err(e))) = r {
                return Err(e);
            }
            return Err(RecordError::Panicked("subscriber"));
        }
        Ok(rec)
    }

    fn index(&self, service: &str) -> Result<usize, RecordError> {
        self.topics
            .iter()
            .position(|t| t.service == service)
            .ok_or_else(|| RecordError::UnknownTopic(service.into()))
    }

    /// Samples received on `service` so far.
    pub fn received(&self, service: &str) -> u64 {
        self.index(service)
            .map_or(0, |i| self.shared.received[i].load(Ordering::Relaxed))
    }

    /// Waits until the recorder is subscribed to `service`.
    ///
    /// # Errors
    /// [`RecordError::Timeout`].
    pub fn wait_connected(&self, service: &str, timeout: Duration) -> Result<(), RecordError> {
        let i = self.index(service)?;
        let end = Instant::now() + timeout;
        while !self.shared.connected[i].load(Ordering::SeqCst) {
            if Instant::now() > end {
                return Err(RecordError::Timeout(format!(
                    "not subscribed to {service} after {timeout:?}"
                )));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        Ok(())
    }

    /// Waits until `n` samples of `service` were received.
    ///
    /// # Errors
    /// [`RecordError::Timeout`].
    pub fn wait_received(
        &self,
        service: &str,
        n: u64,
        timeout: Duration,
    ) -> Result<(), RecordError> {
        let i = self.index(service)?;
        let end = Instant::now() + timeout;
        while self.shared.received[i].load(Ordering::SeqCst) < n {
            if Instant::now() > end {
                return Err(RecordError::Timeout(format!(
                    "fewer than {n} samples of {service} after {timeout:?}"
                )));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        Ok(())
    }

    /// Stops subscribing, writes what is queued, closes the file.
    ///
    /// # Errors
    /// [`RecordError`] from either thread.
    pub fn finish(mut self) -> Result<RecordSummary, RecordError> {
        self.stop.store(true, Ordering::SeqCst);
        let sub = self.sub.take().map(JoinHandle::join);
        let writer = self.writer.take().map(JoinHandle::join);
        match sub {
            Some(Ok(r)) => r?,
            _ => return Err(RecordError::Panicked("subscriber")),
        }
        let (written, messages) = match writer {
            Some(Ok(r)) => r?,
            _ => return Err(RecordError::Panicked("writer")),
        };
        let bytes = std::fs::metadata(&self.out).map_or(0, |m| m.len());
        let topics: Vec<TopicCounts> = self
            .topics
            .iter()
            .enumerate()
            .map(|(i, t)| TopicCounts {
                topic: t.service.to_string(),
                connected: self.shared.connected[i].load(Ordering::SeqCst),
                received: self.shared.received[i].load(Ordering::SeqCst),
                written: written[i],
                dropped: self.shared.dropped[i].load(Ordering::SeqCst),
                lost_before_queue: self.shared.lost[i].load(Ordering::SeqCst),
            })
            .collect();
        Ok(RecordSummary {
            out: self.out.display().to_string(),
            seconds: self.t0.elapsed().as_secs_f64(),
            dropped: topics.iter().map(|t| t.dropped).sum(),
            topics,
            messages,
            bytes,
            queue_peak_bytes: self.shared.peak.load(Ordering::SeqCst) as u64,
            cpu_percent: None,
        })
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
    }
}

fn subscribe_loop(
    opts: &RecordOptions,
    tx: SyncSender<Msg>,
    shared: &Shared,
    stop: &AtomicBool,
    ready: std::sync::mpsc::Sender<()>,
) -> Result<(), RecordError> {
    let obs = Observer::new(
        &format!("sge-record-{}", std::process::id()),
        Some(&opts.prefix),
    )?;
    let mut ready = Some(ready);
    let mut taps: Vec<Option<Box<dyn Tap>>> = opts.topics.iter().map(|_| None).collect();
    // The last sequence number per topic and source: gaps are samples lost
    // before the recorder got them.
    let mut last_seq: Vec<HashMap<u32, u64>> = opts.topics.iter().map(|_| HashMap::new()).collect();
    let mut errors: Vec<String> = Vec::new();
    loop {
        // Open what exists now; the WaitSet is rebuilt when a tap is added.
        for (i, t) in opts.topics.iter().enumerate() {
            if taps[i].is_none() {
                if let Ok(tap) = obs.tap(t.service) {
                    taps[i] = Some(tap);
                    shared.connected[i].store(true, Ordering::SeqCst);
                }
            }
        }
        // `start` returns once the existing topics are subscribed.
        if let Some(r) = ready.take() {
            let _ = r.send(());
        }
        let open: Vec<(usize, Box<dyn Tap>)> = taps
            .iter_mut()
            .enumerate()
            .filter_map(|(i, t)| t.take().map(|t| (i, t)))
            .collect();
        let all_open = open.len() == opts.topics.len();
        let (idx, boxes): (Vec<usize>, Vec<Box<dyn Tap>>) = open.into_iter().unzip();
        let rebuild_at = Instant::now() + Duration::from_millis(100);
        let mut drain_all = || {
            for (k, tap) in boxes.iter().enumerate() {
                let i = idx[k];
                let r = tap.drain(&mut |s| {
                    shared.received[i].fetch_add(1, Ordering::Relaxed);
                    let seq = s.header.sequence;
                    if let Some(prev) = last_seq[i].insert(s.header.source_id, seq) {
                        if seq > prev.saturating_add(1) {
                            shared.lost[i].fetch_add(seq - prev - 1, Ordering::Relaxed);
                        }
                    }
                    let len = s.user_header.len() + s.payload.len();
                    let in_flight = shared.in_flight.load(Ordering::SeqCst);
                    if in_flight + len > opts.queue_bytes {
                        shared.dropped[i].fetch_add(1, Ordering::Relaxed);
                        return;
                    }
                    let mut data = Vec::with_capacity(len);
                    data.extend_from_slice(s.user_header);
                    data.extend_from_slice(s.payload);
                    let msg = Msg {
                        topic: i,
                        sequence: s.header.sequence,
                        published_ns: s.header.published_at_ns,
                        data,
                    };
                    let now = shared.in_flight.fetch_add(len, Ordering::SeqCst) + len;
                    shared.peak.fetch_max(now, Ordering::SeqCst);
                    if let Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) =
                        tx.try_send(msg)
                    {
                        shared.in_flight.fetch_sub(len, Ordering::SeqCst);
                        shared.dropped[i].fetch_add(1, Ordering::Relaxed);
                    }
                });
                if let Err(e) = r {
                    errors.push(e.to_string());
                }
            }
        };
        let deadline = if all_open { None } else { Some(rebuild_at) };
        let end = watch(&boxes, deadline, Duration::from_millis(5), || {
            drain_all();
            !stop.load(Ordering::SeqCst)
        })?;
        for (k, b) in idx.iter().zip(boxes) {
            taps[*k] = Some(b);
        }
        if end != super::WatchEnd::Time {
            if !errors.is_empty() {
                eprintln!("sge record: {}", errors.join("; "));
            }
            return Ok(());
        }
    }
}

/// The options of `sge record`.
#[derive(Debug, Clone, clap::Args)]
pub struct RecordArgs {
    /// The MCAP file to write.
    pub out: PathBuf,
    /// The iceoryx2 prefix of the graph (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Only these topics (comma-separated service names; default: all).
    #[arg(long, value_delimiter = ',')]
    pub topics: Option<Vec<String>>,
    /// Stop after this many seconds (default: until Ctrl-C).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Bound of the queue between the subscribers and the writer, MiB.
    #[arg(long, default_value_t = 64)]
    pub queue_mb: usize,
    /// Only the raw channels (no JSON mirrors, transforms or images).
    #[arg(long)]
    pub no_foxglove: bool,
    /// Write the summary as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// The topics of `--topics` (all if `None`).
///
/// # Errors
/// [`RecordError::UnknownTopic`].
pub fn select_topics(names: Option<&[String]>) -> Result<Vec<&'static TopicInfo>, RecordError> {
    match names {
        None => Ok(services::TOPICS.iter().collect()),
        Some(names) => names
            .iter()
            .map(|n| services::topic(n.trim()).ok_or_else(|| RecordError::UnknownTopic(n.clone())))
            .collect(),
    }
}

/// Runs `sge record` until `--seconds` pass or SIGINT/SIGTERM.
///
/// # Errors
/// [`RecordError`].
pub fn command(args: &RecordArgs) -> Result<RecordSummary, RecordError> {
    if let Some(s) = args.seconds {
        if !(s > 0.0 && s.is_finite()) {
            return Err(RecordError::Usage(format!(
                "--seconds must be a positive number, got {s}"
            )));
        }
    }
    if args.queue_mb == 0 {
        return Err(RecordError::Usage("--queue-mb must be at least 1".into()));
    }
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let prefix = sge_ipc::Prefix::resolve(args.prefix.as_deref()).map_err(ObserverError::from)?;
    let opts = RecordOptions {
        topics: select_topics(args.topics.as_deref())?,
        queue_bytes: args.queue_mb << 20,
        foxglove: !args.no_foxglove,
        ..RecordOptions::new(prefix.as_str(), &args.out)
    };
    let stop = sge_ipc::Stop::install_handlers().map_err(|source| RecordError::Io {
        path: "signal handlers".into(),
        source,
    })?;
    let cpu0 = super::top::proc_sample(std::process::id()).map(|(t, _)| t);
    let rec = Recorder::start(opts)?;
    eprintln!(
        "sge record: prefix {}, into {}{}",
        prefix.as_str(),
        args.out.display(),
        match args.seconds {
            Some(s) => format!(" for {s} s"),
            None => " until Ctrl-C".into(),
        }
    );
    let end = args
        .seconds
        .map(|s| Instant::now() + Duration::from_secs_f64(s));
    while stop.count() == 0 && end.is_none_or(|e| Instant::now() < e) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut summary = rec.finish()?;
    if let (Some(t0), Some((t1, _))) = (cpu0, super::top::proc_sample(std::process::id())) {
        let cpu_s = t1.saturating_sub(t0) as f64 / super::top::ticks_per_s();
        summary.cpu_percent = Some(cpu_s / summary.seconds.max(1e-9) * 100.0);
    }
    print!("{}", summary.text());
    if let Some(p) = &args.json {
        let text = serde_json::to_string_pretty(&summary).unwrap_or_default();
        std::fs::write(p, text).map_err(|source| RecordError::Io {
            path: p.display().to_string(),
            source,
        })?;
    }
    Ok(summary)
}
