//! `sge replay FILE.mcap [--speed X] [--prefix P] [--topics …]`: publish a
//! recording of `sge record` into a live graph.
//!
//! Every raw channel (message encoding `sge-repr-c`) is checked against
//! this build's registry first (its schema: type names, sizes, alignments;
//! a recording of another revision is refused before anything is sent).
//! Then each message is published at its recorded time, scaled by
//! `--speed`, with its recorded bytes: the payload as it was, the header's
//! sequence number and source id as they were, `published_at_ns` set to the
//! replay's clock and `born_at_ns` moved with it (the recorded publish −
//! born latency is kept). Each send notifies the topic's event service, as
//! the graph's own publishers do, so sleeping subscribers wake at once.
//! The publishers open (or create) the services with `sge_ipc::topic`'s
//! QoS, so they fit a live graph; a topic whose publisher slots are all
//! taken (e.g. `sge/camera/frame` while a camera runs: one publisher) is
//! refused by name before the replay starts — leave it out with `--topics`.
//! A message whose length does not fit its topic is skipped and counted.
//!
//! # Examples
//!
//! ```
//! use sge_observe::replay::{ReplayError, ReplayOptions, Replayer};
//!
//! let opts = ReplayOptions {
//!     file: "/nonexistent/run.mcap".into(),
//!     prefix: "sge_doc_replay_".into(),
//!     topics: None, // every recorded topic
//!     speed: 1.0,
//! };
//! // `Replayer::open` checks the file and creates the publishers;
//! // `run` publishes (see the tests: a recording replayed byte for byte).
//! assert!(matches!(Replayer::open(&opts), Err(ReplayError::Io { .. })));
//! ```

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use serde::Serialize;
use sge_ipc::pubsub::{open_event, open_pubsub, EventService, PubSubService};
use sge_ipc::topic::{self, FrameTopic, Topic, SAMPLE_EVENT};
use sge_types::services::TopicInfo;
use sge_types::{CameraFrameHeader, SampleHeader};

use super::mcap_schema::{check_raw_schema, SchemaError, RAW_ENCODING};
use super::record::select_topics;
use crate::decode::Wire;

/// Why a replay failed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The file.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// Not MCAP, or damaged.
    #[error("{path} is not a readable MCAP file: {source}")]
    Mcap {
        /// The file.
        path: String,
        /// The error.
        source: mcap::McapError,
    },
    /// No summary section (a recording cut short).
    #[error("{0} has no summary section (was the recording cut short?)")]
    NoSummary(String),
    /// A channel's schema does not fit this build.
    #[error("channel {topic}: {source}")]
    Schema {
        /// The channel.
        topic: String,
        /// Why.
        source: SchemaError,
    },
    /// Nothing to replay.
    #[error("{0} has no sge raw channel (recorded by sge record?)")]
    NothingToReplay(String),
    /// A publisher could not be created.
    #[error(
        "cannot publish on {topic} on prefix {prefix}: {reason} (a live publisher holds its only \
         slot? leave it out with --topics)"
    )]
    Publisher {
        /// The topic.
        topic: String,
        /// The prefix.
        prefix: String,
        /// Why.
        reason: String,
    },
    /// A sample could not be sent.
    #[error("sending on {topic} failed: {reason}")]
    Send {
        /// The topic.
        topic: String,
        /// Why.
        reason: String,
    },
    /// A bad option or prefix.
    #[error("{0}")]
    Usage(String),
    /// `--topics`.
    #[error(transparent)]
    Record(#[from] super::record::RecordError),
}

/// A message that does not fit its topic.
#[derive(Debug)]
pub struct BadLength;

/// A publisher of raw sample bytes (user header, then payload) on one
/// topic, with the topic's event notifier (also `sge bridge`'s importer).
pub trait Port {
    /// Publishes the bytes and notifies; `now`: the header's
    /// `published_at_ns` becomes it (born moved along), `None` keeps the
    /// header as it came.
    fn send(&mut self, data: &[u8], now: Option<u64>) -> Result<Result<(), BadLength>, String>;
}

fn retime(h: &mut SampleHeader, now: u64) {
    let latency = h.published_at_ns.saturating_sub(h.born_at_ns);
    h.born_at_ns = now.saturating_sub(latency);
    h.published_at_ns = now;
}

struct FixedPort<T: Wire + ZeroCopySend> {
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, T, SampleHeader>,
    notifier: Notifier<ipc::Service>,
    _service: PubSubService<T>,
    _event: EventService,
}

impl<T: Wire + ZeroCopySend> Port for FixedPort<T> {
    fn send(&mut self, data: &[u8], now: Option<u64>) -> Result<Result<(), BadLength>, String> {
        let hs = size_of::<SampleHeader>();
        if data.len() != hs + size_of::<T>() {
            return Ok(Err(BadLength));
        }
        let (h, p) = data.split_at(hs);
        let (Ok(mut header), Ok(value)) = (SampleHeader::from_bytes(h), T::from_bytes(p)) else {
            return Ok(Err(BadLength));
        };
        if let Some(now) = now {
            retime(&mut header, now);
        }
        let mut s = self.publisher.loan_uninit().map_err(|e| format!("{e:?}"))?;
        *s.user_header_mut() = header;
        s.write_payload(value)
            .send()
            .map_err(|e| format!("{e:?}"))?;
        self.notifier.notify().map_err(|e| format!("{e:?}"))?;
        Ok(Ok(()))
    }
}

struct FramePort {
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, [u8], CameraFrameHeader>,
    notifier: Notifier<ipc::Service>,
    _service: sge_ipc::frame::FrameService,
    _event: EventService,
}

impl Port for FramePort {
    fn send(&mut self, data: &[u8], now: Option<u64>) -> Result<Result<(), BadLength>, String> {
        let hs = size_of::<CameraFrameHeader>();
        if data.len() < hs {
            return Ok(Err(BadLength));
        }
        let (h, p) = data.split_at(hs);
        let Ok(mut header) = CameraFrameHeader::from_bytes(h) else {
            return Ok(Err(BadLength));
        };
        if let Some(now) = now {
            retime(&mut header.header, now);
        }
        let s = self
            .publisher
            .loan_slice_uninit(p.len())
            .map_err(|e| format!("{e:?}"))?;
        let mut s = s.write_from_slice(p);
        *s.user_header_mut() = header;
        s.send().map_err(|e| format!("{e:?}"))?;
        self.notifier.notify().map_err(|e| format!("{e:?}"))?;
        Ok(Ok(()))
    }
}

fn notifier(
    node: &sge_ipc::IpcNode,
    name: &'static str,
    q: &topic::Qos,
) -> Result<(EventService, Notifier<ipc::Service>), String> {
    let ev = open_event(node, name, q).map_err(|e| e.to_string())?;
    let n = ev
        .notifier_builder()
        .default_event_id(SAMPLE_EVENT)
        .create()
        .map_err(|e| format!("{e:?}"))?;
    Ok((ev, n))
}

fn fixed<T: Wire + ZeroCopySend>(
    node: &sge_ipc::IpcNode,
    t: &Topic<T>,
) -> Result<Box<dyn Port>, String> {
    let service = open_pubsub(node, t).map_err(|e| e.to_string())?;
    let publisher = service
        .publisher_builder()
        .max_loaned_samples(t.qos.publisher_max_loaned_samples)
        .create()
        .map_err(|e| format!("{e:?}"))?;
    // Connect to the live subscribers before the first sample.
    let _ = publisher.update_connections();
    let (event, notifier) = notifier(node, t.name, &t.qos)?;
    Ok(Box::new(FixedPort {
        publisher,
        notifier,
        _service: service,
        _event: event,
    }))
}

fn frames(node: &sge_ipc::IpcNode, t: &FrameTopic) -> Result<Box<dyn Port>, String> {
    let service = sge_ipc::frame::open_frames(node, t).map_err(|e| e.to_string())?;
    let publisher = service
        .publisher_builder()
        .initial_max_slice_len(640 * 480 * 3)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .max_loaned_samples(t.qos.publisher_max_loaned_samples)
        .create()
        .map_err(|e| format!("{e:?}"))?;
    // Connect to the live subscribers before the first sample.
    let _ = publisher.update_connections();
    let (event, notifier) = notifier(node, t.name, &t.qos)?;
    Ok(Box::new(FramePort {
        publisher,
        notifier,
        _service: service,
        _event: event,
    }))
}

/// A [`Port`] on registry topic `service`: opens or creates its services
/// with `sge_ipc::topic`'s QoS.
pub fn port(node: &sge_ipc::IpcNode, service: &str) -> Result<Box<dyn Port>, String> {
    use topic as t;
    match service {
        s if s == t::MOCAP_FRAME.name => fixed(node, &t::MOCAP_FRAME),
        s if s == t::SPEECH_UTTERANCE.name => fixed(node, &t::SPEECH_UTTERANCE),
        s if s == t::CAMERA_DETECTIONS.name => fixed(node, &t::CAMERA_DETECTIONS),
        s if s == t::BELIEF_STATE.name => fixed(node, &t::BELIEF_STATE),
        s if s == t::MOTOR_COMMAND.name => fixed(node, &t::MOTOR_COMMAND),
        s if s == t::MOTOR_STATUS.name => fixed(node, &t::MOTOR_STATUS),
        s if s == t::FACE_CUE.name => fixed(node, &t::FACE_CUE),
        s if s == t::LEARNER_EVENT.name => fixed(node, &t::LEARNER_EVENT),
        s if s == t::CORE_HEARTBEAT.name => fixed(node, &t::CORE_HEARTBEAT),
        s if s == t::SIM_ACTUATION.name => fixed(node, &t::SIM_ACTUATION),
        s if s == t::SIM_ACTUATION_DONE.name => fixed(node, &t::SIM_ACTUATION_DONE),
        s if s == t::SIM_SOUND.name => fixed(node, &t::SIM_SOUND),
        s if s == t::SPEECH_TEXT.name => fixed(node, &t::SPEECH_TEXT),
        s if s == t::CORE_STEP.name => fixed(node, &t::CORE_STEP),
        s if s == t::CORE_TASK.name => fixed(node, &t::CORE_TASK),
        s if s == t::CAMERA_FRAME.name => frames(node, &t::CAMERA_FRAME),
        s if s == t::SIM_CAMERA_RAW.name => frames(node, &t::SIM_CAMERA_RAW),
        other => Err(format!("{other} is not a registry topic")),
    }
}

/// What and how to replay.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// The recording.
    pub file: PathBuf,
    /// The live graph's prefix.
    pub prefix: String,
    /// Only these topics (`None`: every recorded one).
    pub topics: Option<Vec<&'static TopicInfo>>,
    /// Time scale: 2 = twice as fast.
    pub speed: f64,
}

/// Per topic: what the replay sent.
#[derive(Debug, Clone, Default, Serialize, PartialEq, Eq)]
pub struct ReplayCounts {
    /// The topic.
    pub topic: String,
    /// Samples published.
    pub sent: u64,
    /// Messages skipped: their length does not fit the topic.
    pub invalid: u64,
}

/// What a replay did.
#[derive(Debug, Clone, Serialize)]
pub struct ReplaySummary {
    /// Per topic, in the registry's order.
    pub topics: Vec<ReplayCounts>,
    /// Wall seconds.
    pub seconds: f64,
    /// Recorded seconds (first to last message).
    pub recorded_seconds: f64,
    /// Samples sent later than their scaled time by more than 10 ms.
    pub late: u64,
    /// `true` if a signal stopped it.
    pub interrupted: bool,
}

impl ReplaySummary {
    /// A short text for a terminal.
    pub fn text(&self) -> String {
        let mut s = format!(
            "replayed {:.1} recorded s in {:.1} s ({} samples late by > 10 ms){}\n",
            self.recorded_seconds,
            self.seconds,
            self.late,
            if self.interrupted {
                ", interrupted"
            } else {
                ""
            }
        );
        for t in &self.topics {
            s.push_str(&format!(
                "  {:<24} {:>7} sent {:>5} invalid\n",
                t.topic, t.sent, t.invalid
            ));
        }
        s
    }
}

/// A recording checked against the registry, with a publisher for every
/// topic to replay. Samples stay readable while it lives: drop it only
/// after the subscribers had their chance (a dropped publisher's unread
/// samples are gone).
pub struct Replayer {
    buf: Vec<u8>,
    path: String,
    speed: f64,
    chosen: HashMap<u16, &'static TopicInfo>,
    ports: HashMap<&'static str, Box<dyn Port>>,
    counts: HashMap<&'static str, ReplayCounts>,
    _node: sge_ipc::IpcNode,
}

impl std::fmt::Debug for Replayer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Replayer")
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

impl Replayer {
    /// Reads and checks the recording and creates the publishers.
    ///
    /// # Errors
    /// [`ReplayError`].
    pub fn open(opts: &ReplayOptions) -> Result<Self, ReplayError> {
        if !(opts.speed > 0.0 && opts.speed.is_finite()) {
            return Err(ReplayError::Usage(format!(
                "--speed must be a positive number, got {}",
                opts.speed
            )));
        }
        let path = opts.file.display().to_string();
        let buf = std::fs::read(&opts.file).map_err(|source| ReplayError::Io {
            path: path.clone(),
            source,
        })?;
        let summary = mcap::Summary::read(&buf)
            .map_err(|source| ReplayError::Mcap {
                path: path.clone(),
                source,
            })?
            .ok_or_else(|| ReplayError::NoSummary(path.clone()))?;
        // 1. Every raw channel fits the registry; pick the ones to replay.
        let mut chosen: HashMap<u16, &'static TopicInfo> = HashMap::new();
        for (id, ch) in &summary.channels {
            if ch.message_encoding != RAW_ENCODING {
                continue;
            }
            let schema = ch.schema.as_ref().ok_or_else(|| ReplayError::Schema {
                topic: ch.topic.clone(),
                source: SchemaError::Malformed("the channel has no schema".into()),
            })?;
            let info = check_raw_schema(&schema.data).map_err(|source| ReplayError::Schema {
                topic: ch.topic.clone(),
                source,
            })?;
            if opts
                .topics
                .as_ref()
                .is_none_or(|t| t.iter().any(|x| x.service == info.service))
            {
                chosen.insert(*id, info);
            }
        }
        if chosen.is_empty() {
            return Err(ReplayError::NothingToReplay(path.clone()));
        }
        // 2. Every publisher before the first sample.
        let prefix =
            sge_ipc::Prefix::new(&opts.prefix).map_err(|e| ReplayError::Usage(e.to_string()))?;
        let node = sge_ipc::node(
            &format!("sge-replay-{}", std::process::id()),
            &prefix.config(),
        )
        .map_err(|e| ReplayError::Usage(e.to_string()))?;
        let mut ports: HashMap<&'static str, Box<dyn Port>> = HashMap::new();
        let mut counts: HashMap<&'static str, ReplayCounts> = HashMap::new();
        for info in chosen.values() {
            if ports.contains_key(info.service) {
                continue;
            }
            let p = port(&node, info.service).map_err(|reason| ReplayError::Publisher {
                topic: info.service.into(),
                prefix: opts.prefix.clone(),
                reason,
            })?;
            ports.insert(info.service, p);
            counts.insert(
                info.service,
                ReplayCounts {
                    topic: info.service.into(),
                    ..ReplayCounts::default()
                },
            );
        }
        Ok(Self {
            buf,
            path,
            speed: opts.speed,
            chosen,
            ports,
            counts,
            _node: node,
        })
    }

    /// Publishes every message at its scaled time until the end or until
    /// `stop` returns `true`.
    ///
    /// # Errors
    /// [`ReplayError`].
    pub fn run(&mut self, stop: impl Fn() -> bool) -> Result<ReplaySummary, ReplayError> {
        let mcap_err = |source| ReplayError::Mcap {
            path: self.path.clone(),
            source,
        };
        let (buf, chosen, ports, counts) =
            (&self.buf, &self.chosen, &mut self.ports, &mut self.counts);
        let opts_speed = self.speed;
        // 3. The messages, at their scaled times.
        let t0 = Instant::now();
        let mut first_log: Option<u64> = None;
        let mut last_log = 0u64;
        let mut late = 0u64;
        let mut interrupted = false;
        for m in mcap::MessageStream::new(buf).map_err(mcap_err)? {
            let m = m.map_err(mcap_err)?;
            let Some(info) = chosen.get(&m.channel.id) else {
                continue;
            };
            let first = *first_log.get_or_insert(m.log_time);
            last_log = last_log.max(m.log_time);
            let due = t0
                + Duration::from_secs_f64(
                    m.log_time.saturating_sub(first) as f64 / 1e9 / opts_speed,
                );
            loop {
                if stop() {
                    interrupted = true;
                    break;
                }
                let now = Instant::now();
                if now >= due {
                    if now - due > Duration::from_millis(10) {
                        late += 1;
                    }
                    break;
                }
                std::thread::sleep((due - now).min(Duration::from_millis(20)));
            }
            if interrupted {
                break;
            }
            let (Some(port), Some(c)) = (ports.get_mut(info.service), counts.get_mut(info.service))
            else {
                continue;
            };
            match port.send(&m.data, Some(sge_ipc::now_ns())) {
                Ok(Ok(())) => c.sent += 1,
                Ok(Err(BadLength)) => c.invalid += 1,
                Err(reason) => {
                    return Err(ReplayError::Send {
                        topic: info.service.into(),
                        reason,
                    })
                }
            }
        }
        let mut topics: Vec<ReplayCounts> = counts.values().cloned().collect();
        let order = |s: &str| {
            sge_types::services::TOPICS
                .iter()
                .position(|t| t.service == s)
                .unwrap_or(usize::MAX)
        };
        topics.sort_by_key(|t| order(&t.topic));
        Ok(ReplaySummary {
            topics,
            seconds: t0.elapsed().as_secs_f64(),
            recorded_seconds: first_log.map_or(0.0, |f| (last_log - f) as f64 / 1e9),
            late,
            interrupted,
        })
    }
}

/// Replays `opts.file` until its end or until `stop` returns `true`, then
/// keeps the publishers `linger` longer so subscribers read the last ones.
///
/// # Errors
/// [`ReplayError`].
pub fn replay(
    opts: &ReplayOptions,
    linger: Duration,
    stop: impl Fn() -> bool,
) -> Result<ReplaySummary, ReplayError> {
    let mut r = Replayer::open(opts)?;
    let s = r.run(stop)?;
    std::thread::sleep(linger);
    Ok(s)
}

/// The options of `sge replay`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReplayArgs {
    /// The recording (`sge record` / `sge run --record`).
    pub file: PathBuf,
    /// Time scale: 2 plays twice as fast, 0.5 half as fast.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// The iceoryx2 prefix of the live graph (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Only these topics (comma-separated service names; default: all recorded).
    #[arg(long, value_delimiter = ',')]
    pub topics: Option<Vec<String>>,
    /// `--learner` and its options (`introspect::learner_replay`).
    #[command(flatten)]
    pub learner: super::learner_replay::LearnerReplayArgs,
}

/// Runs `sge replay`.
///
/// # Errors
/// [`ReplayError`].
pub fn command(args: &ReplayArgs) -> Result<ReplaySummary, ReplayError> {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let prefix = sge_ipc::Prefix::resolve(args.prefix.as_deref())
        .map_err(|e| ReplayError::Usage(e.to_string()))?;
    let topics = args
        .topics
        .as_deref()
        .map(|t| select_topics(Some(t)))
        .transpose()?;
    let stop = sge_ipc::Stop::install_handlers().map_err(|source| ReplayError::Io {
        path: "signal handlers".into(),
        source,
    })?;
    let opts = ReplayOptions {
        file: args.file.clone(),
        prefix: prefix.as_str().to_string(),
        topics,
        speed: args.speed,
    };
    let s = replay(&opts, Duration::from_millis(200), || stop.count() > 0)?;
    print!("{}", s.text());
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{RecordOptions, Recorder};
    use sge_ipc::{Publisher, Subscriber, TestPrefix};
    use sge_types::{services, Heartbeat, TextLine};

    #[test]
    fn a_recording_replays_byte_for_byte_with_its_sequence_numbers() {
        let src = TestPrefix::new();
        let node = sge_ipc::node("sge-replay-test-src", src.config()).unwrap();
        let mut beats = Publisher::create(&node, &topic::CORE_HEARTBEAT, 5).unwrap();
        let mut text = Publisher::create(&node, &topic::SPEECH_TEXT, 6).unwrap();
        let out = std::env::temp_dir().join(format!("sge-replay-test-{}.mcap", std::process::id()));
        let opts = RecordOptions {
            topics: vec![
                services::topic(services::CORE_HEARTBEAT).unwrap(),
                services::topic(services::SPEECH_TEXT).unwrap(),
            ],
            ..RecordOptions::new(src.prefix().as_str(), &out)
        };
        let rec = Recorder::start(opts).unwrap();
        let t = Duration::from_secs(10);
        rec.wait_connected(services::CORE_HEARTBEAT, t).unwrap();
        rec.wait_connected(services::SPEECH_TEXT, t).unwrap();
        let line = TextLine::new(sge_types::FixedStr::new("look Leo, it's blue").unwrap(), 9);
        // A publisher connects to a new subscriber on a send: until the
        // recorder got one sample, what is sent may not reach it.
        let end = Instant::now() + t;
        let mut i = 0u64;
        while rec.received(services::CORE_HEARTBEAT) == 0 && Instant::now() < end {
            beats.send_copy(Heartbeat::new(i * 10, i), 100 + i).unwrap();
            i += 1;
            std::thread::sleep(Duration::from_millis(1));
        }
        let first = rec.received(services::CORE_HEARTBEAT);
        assert!(first >= 1);
        // One at a time: the recorder's buffer on this topic holds 4.
        for k in 1..=5u64 {
            let seq = i + k - 1;
            beats
                .send_copy(Heartbeat::new(seq * 10, seq), 100 + seq)
                .unwrap();
            rec.wait_received(services::CORE_HEARTBEAT, first + k, t)
                .unwrap();
        }
        i += 5;
        while rec.received(services::SPEECH_TEXT) == 0 && Instant::now() < end {
            text.send_copy(line, 1).unwrap();
            std::thread::sleep(Duration::from_millis(1));
        }
        rec.wait_received(services::CORE_HEARTBEAT, first + 5, t)
            .unwrap();
        let texts = rec.received(services::SPEECH_TEXT);
        let beats_recorded = rec.received(services::CORE_HEARTBEAT);
        let summary = rec.finish().unwrap();
        assert_eq!(summary.dropped, 0);

        let dst = TestPrefix::new();
        let dnode = sge_ipc::node("sge-replay-test-dst", dst.config()).unwrap();
        let sub = Subscriber::create(&dnode, &topic::CORE_HEARTBEAT).unwrap();
        let tsub = Subscriber::create(&dnode, &topic::SPEECH_TEXT).unwrap();
        let mut replayer = Replayer::open(&ReplayOptions {
            file: out.clone(),
            prefix: dst.prefix().as_str().into(),
            topics: None,
            speed: 100.0,
        })
        .unwrap();
        let r = replayer.run(|| false).unwrap();
        let sent: Vec<(String, u64)> = r.topics.iter().map(|c| (c.topic.clone(), c.sent)).collect();
        assert_eq!(
            sent,
            vec![
                (services::CORE_HEARTBEAT.to_string(), beats_recorded),
                (services::SPEECH_TEXT.to_string(), texts)
            ]
        );
        // The heartbeat subscriber buffers 4: the last 4 recorded, as sent.
        let mut got = Vec::new();
        sub.drain(|h, b| got.push((h.sequence, h.source_id, *b)))
            .unwrap();
        let want: Vec<_> = (i - 4..i)
            .map(|i| (i, 5, Heartbeat::new(i * 10, i)))
            .collect();
        assert_eq!(got, want);
        let mut lines = Vec::new();
        tsub.drain(|h, l| lines.push((h.source_id, l.bytes().to_vec())))
            .unwrap();
        assert_eq!(lines.len() as u64, texts.min(16));
        assert!(lines.iter().all(|l| *l == (6, line.bytes().to_vec())));
        drop(replayer);
        std::fs::remove_file(out).unwrap();
    }

    #[test]
    fn a_file_that_is_not_mcap_is_refused() {
        let p = std::env::temp_dir().join(format!("sge-replay-bad-{}.mcap", std::process::id()));
        std::fs::write(&p, b"not an mcap file").unwrap();
        let err = Replayer::open(&ReplayOptions {
            file: p.clone(),
            prefix: "sge_replay_bad_".into(),
            topics: None,
            speed: 1.0,
        })
        .unwrap_err();
        assert!(matches!(err, ReplayError::Mcap { .. }), "{err}");
        std::fs::remove_file(p).unwrap();
    }
}
