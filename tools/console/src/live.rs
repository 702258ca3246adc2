//! The console's observer: one thread with an [`Observer`] node that taps
//! the topics the page shows (opened, never created: docs/introspection.md;
//! a topic that does not exist yet is retried every second), decodes every
//! sample with the registry ([`wire::decode`]), keeps the latest state in a
//! [`Snapshot`] for a page that connects later, and sends each change to the
//! pages as one JSON event.
//!
//! Sensor topics (`sge/mocap/frame` at 100 Hz, `sge/sim/sound`) reach the
//! pages at most [`SENSOR_EVENTS_HZ`] times a second; everything else as it
//! arrives. A sample with problems (an unknown enum byte, bad text) is
//! counted and shown as a problem, never drawn.
//!
//! # Examples
//!
//! ```
//! use sge_console::live::Shared;
//! use serde_json::json;
//!
//! let shared = Shared::new();
//! let mut events = shared.subscribe();
//! shared.apply("sge/face/cue", 3, json!({"cue": "EyeContact", "target_object": ""}), &[]);
//! let e: serde_json::Value = serde_json::from_str(&events.try_recv().unwrap()).unwrap();
//! assert_eq!(e["type"], "cue");
//! assert_eq!(shared.snapshot()["cue"]["cue"], "EyeContact");
//! ```

use std::collections::{BTreeMap, VecDeque};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use sge_types::services;
use tokio::sync::broadcast;

use sge_observe::decode;
use sge_observe::{watch, Observer, ObserverError, Tap, TapError, WatchEnd};

/// The topics the console shows.
pub const TOPICS: &[&str] = &[
    services::BELIEF_STATE,
    services::FACE_CUE,
    services::LEARNER_EVENT,
    services::SPEECH_UTTERANCE,
    services::SPEECH_TEXT,
    services::MOTOR_COMMAND,
    services::MOCAP_FRAME,
    services::SIM_SOUND,
];

/// Most events per second per sensor topic (`sge/mocap/frame`, `sge/sim/sound`).
pub const SENSOR_EVENTS_HZ: f64 = 5.0;
/// Transcript entries kept for a page that connects later.
pub const TRANSCRIPT_MAX: usize = 200;
/// Page events buffered per page; a page that falls further behind gets a
/// fresh snapshot instead.
pub const EVENT_QUEUE: usize = 512;

#[derive(Debug, Default, Clone, serde::Serialize)]
struct TaskView {
    id: u32,
    labels: Vec<String>,
    attempts: u32,
    successes: u32,
    confidence: f32,
}

#[derive(Debug, Default, serde::Serialize)]
struct TopicView {
    open: bool,
    error: String,
    samples: u64,
    bad: u64,
}

/// Whether the graph hears the page (from the publisher thread's probe).
#[derive(Debug, Default, Clone, serde::Serialize)]
pub struct GraphView {
    /// `None` until the first probe.
    pub connected: Option<bool>,
    /// Why not connected (empty when connected).
    pub why: String,
    /// How many times `connected` changed (the first probe included).
    pub changes: u64,
}

/// The latest state of everything the page shows.
#[derive(Debug, Default)]
struct Snapshot {
    graph: GraphView,
    belief: Value,
    world: Value,
    sound: Value,
    cue: Value,
    drives: Value,
    command: Value,
    tasks: BTreeMap<u32, TaskView>,
    transcript: VecDeque<Value>,
    topics: BTreeMap<&'static str, TopicView>,
}

/// The state shared by the observer thread and the HTTP handlers.
#[derive(Debug)]
pub struct Shared {
    snapshot: Mutex<Snapshot>,
    events: broadcast::Sender<Arc<str>>,
    last_sensor_event: Mutex<BTreeMap<String, Instant>>,
}

impl Shared {
    /// An empty state.
    pub fn new() -> Arc<Shared> {
        let (events, _) = broadcast::channel(EVENT_QUEUE);
        let mut snap = Snapshot::default();
        for t in TOPICS {
            snap.topics.insert(t, TopicView::default());
        }
        Arc::new(Shared {
            snapshot: Mutex::new(snap),
            events,
            last_sensor_event: Mutex::new(BTreeMap::new()),
        })
    }

    fn lock(&self) -> MutexGuard<'_, Snapshot> {
        // A panic elsewhere leaves a consistent snapshot (every update is one
        // assignment): keep serving it.
        self.snapshot.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A receiver of page events (JSON text, one object each).
    pub fn subscribe(&self) -> broadcast::Receiver<Arc<str>> {
        self.events.subscribe()
    }

    fn send(&self, event: Value) {
        // No page connected is not an error.
        let _ = self.events.send(Arc::from(event.to_string()));
    }

    /// Everything the page shows, as one JSON object (`type = snapshot`).
    pub fn snapshot(&self) -> Value {
        let s = self.lock();
        json!({
            "type": "snapshot",
            "belief": s.belief, "world": s.world, "sound": s.sound, "cue": s.cue,
            "drives": s.drives, "command": s.command,
            "tasks": s.tasks.values().collect::<Vec<_>>(),
            "transcript": s.transcript,
            "topics": s.topics,
            "graph": s.graph,
        })
    }

    /// Whether the graph hears the page, as last probed.
    pub fn graph(&self) -> GraphView {
        self.lock().graph.clone()
    }

    /// Records whether the graph hears the page (`why` not), and tells the
    /// pages (`type = graph`) when that changed; `true` if it did.
    pub fn set_graph(&self, connected: bool, why: &str) -> bool {
        let event = {
            let mut s = self.lock();
            let g = &mut s.graph;
            if g.connected == Some(connected) {
                g.why = why.to_string();
                return false;
            }
            g.connected = Some(connected);
            g.why = why.to_string();
            g.changes += 1;
            json!({"type": "graph", "connected": connected, "why": why})
        };
        self.send(event);
        true
    }

    /// Records whether `topic` is open (`error` empty) or why not.
    pub fn topic_status(&self, topic: &'static str, error: &str) {
        let changed = {
            let mut s = self.lock();
            let v = s.topics.entry(topic).or_default();
            let open = error.is_empty();
            let changed = v.open != open || v.error != error;
            v.open = open;
            v.error = error.to_string();
            changed
        };
        if changed {
            self.send(
                json!({"type": "topic", "topic": topic, "open": error.is_empty(), "error": error}),
            );
        }
    }

    /// Applies one decoded sample of `topic` (its payload's JSON and its
    /// problems) to the state and sends it to the pages.
    pub fn apply(&self, topic: &str, seq: u64, payload: Value, problems: &[String]) {
        let name = TOPICS.iter().copied().find(|t| *t == topic);
        {
            let mut s = self.lock();
            if let Some(v) = name.and_then(|n| s.topics.get_mut(n)) {
                v.samples += 1;
                if !problems.is_empty() {
                    v.bad += 1;
                }
            }
        }
        if !problems.is_empty() {
            self.send(json!({"type": "problem", "topic": topic, "seq": seq, "problems": problems}));
            return;
        }
        let sensor = topic == services::MOCAP_FRAME || topic == services::SIM_SOUND;
        let kind = {
            let mut s = self.lock();
            match topic {
                t if t == services::BELIEF_STATE => {
                    s.belief = payload.clone();
                    "belief"
                }
                t if t == services::MOCAP_FRAME => {
                    s.world = payload.clone();
                    "world"
                }
                t if t == services::SIM_SOUND => {
                    s.sound = payload.clone();
                    "sound"
                }
                t if t == services::FACE_CUE => {
                    s.cue = payload.clone();
                    "cue"
                }
                t if t == services::MOTOR_COMMAND => {
                    s.command = payload.clone();
                    "command"
                }
                t if t == services::LEARNER_EVENT => {
                    s.drives = payload.clone();
                    update_tasks(&mut s.tasks, &payload);
                    "learner"
                }
                t if t == services::SPEECH_TEXT || t == services::SPEECH_UTTERANCE => {
                    let entry = json!({
                        "who": if t == services::SPEECH_TEXT { "teacher" } else { "robot" },
                        "seq": seq, "payload": payload,
                    });
                    s.transcript.push_back(entry);
                    while s.transcript.len() > TRANSCRIPT_MAX {
                        s.transcript.pop_front();
                    }
                    "transcript"
                }
                _ => return,
            }
        };
        if sensor {
            let now = Instant::now();
            let mut last = self
                .last_sensor_event
                .lock()
                .unwrap_or_else(|e| e.into_inner());
            let due = last
                .get(topic)
                .is_none_or(|t| now.duration_since(*t).as_secs_f64() >= 1.0 / SENSOR_EVENTS_HZ);
            if !due {
                return;
            }
            last.insert(topic.to_string(), now);
        }
        let mut event = json!({"type": kind, "topic": topic, "seq": seq, "payload": payload});
        if kind == "learner" {
            event["tasks"] = json!(self.lock().tasks.values().cloned().collect::<Vec<_>>());
        }
        if kind == "transcript" {
            event["who"] = json!(if topic == services::SPEECH_TEXT {
                "teacher"
            } else {
                "robot"
            });
        }
        self.send(event);
    }
}

/// Keeps the task list: created, labelled, attempted, generalized.
fn update_tasks(tasks: &mut BTreeMap<u32, TaskView>, e: &Value) {
    let id = e["task_id"].as_u64().and_then(|i| u32::try_from(i).ok());
    let Some(id) = id.filter(|&i| i != sge_types::learner::NO_TASK) else {
        return;
    };
    let label = e["label"].as_str().unwrap_or_default().to_string();
    let add_label = |t: &mut TaskView| {
        if !label.is_empty() && !t.labels.contains(&label) {
            t.labels.push(label.clone());
        }
    };
    match e["kind"].as_str() {
        Some("TaskCreated") | Some("TaskLabelled") => {
            let t = tasks.entry(id).or_insert_with(|| TaskView {
                id,
                ..TaskView::default()
            });
            add_label(t);
        }
        Some("TaskGeneralized") => {
            let mut merged = TaskView {
                id,
                ..TaskView::default()
            };
            for from in e["merged_from"].as_array().into_iter().flatten() {
                if let Some(old) = from
                    .as_u64()
                    .and_then(|i| u32::try_from(i).ok())
                    .and_then(|i| tasks.remove(&i))
                {
                    for l in old.labels {
                        if !merged.labels.contains(&l) {
                            merged.labels.push(l);
                        }
                    }
                }
            }
            tasks.insert(id, merged);
        }
        Some("AttemptResult") => {
            let t = tasks.entry(id).or_insert_with(|| TaskView {
                id,
                ..TaskView::default()
            });
            t.attempts += 1;
            if e["success"].as_bool() == Some(true) {
                t.successes += 1;
            }
            t.confidence = e["confidence"].as_f64().unwrap_or_default() as f32;
        }
        _ => {}
    }
}

/// What the observer saw, for the line at exit.
#[derive(Debug, Default)]
pub struct Observed {
    /// Samples per topic.
    pub samples: BTreeMap<&'static str, u64>,
    /// Samples with problems or of a wrong size, per topic.
    pub bad: BTreeMap<&'static str, u64>,
}

impl std::fmt::Display for Observed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let parts: Vec<String> = self
            .samples
            .iter()
            .map(|(t, n)| format!("{t} {n} ({} bad)", self.bad.get(t).copied().unwrap_or(0)))
            .collect();
        write!(f, "observed: {}", parts.join(", "))
    }
}

/// Starts the observer thread on `prefix`; it runs until `stop`.
///
/// # Errors
/// The prefix or the node (reported before the thread starts).
pub fn spawn(
    prefix: &str,
    shared: Arc<Shared>,
    stop: Arc<AtomicBool>,
) -> Result<JoinHandle<Result<Observed, ObserveError>>, ObserveError> {
    let prefix = prefix.to_string();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<(), ObserverError>>();
    let handle = std::thread::Builder::new()
        .name("sge-console-observer".into())
        .spawn(move || -> Result<Observed, ObserveError> {
            // iceoryx2 ports are not Send: the node lives on this thread.
            match Observer::new("sge-console", Some(&prefix)) {
                Ok(obs) => {
                    let _ = ready_tx.send(Ok(()));
                    observe(&obs, &shared, &stop)
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    Err(ObserveError::Stopped)
                }
            }
        })
        .map_err(ObserveError::Thread)?;
    match ready_rx.recv() {
        Ok(Ok(())) => Ok(handle),
        Ok(Err(e)) => Err(ObserveError::Observer(e)),
        Err(_) => Err(ObserveError::Stopped),
    }
}

/// Why the page's observer failed.
#[derive(Debug, thiserror::Error)]
pub enum ObserveError {
    /// The observer's node could not be made.
    #[error(transparent)]
    Observer(#[from] ObserverError),
    /// Its thread could not be started.
    #[error("cannot start the observer thread: {0}")]
    Thread(#[source] std::io::Error),
    /// Its thread ended before it was ready.
    #[error("the observer thread stopped")]
    Stopped,
    /// Waiting on the topics failed.
    #[error(transparent)]
    Watch(ObserverError),
}

fn observe(obs: &Observer, shared: &Shared, stop: &AtomicBool) -> Result<Observed, ObserveError> {
    let mut taps: Vec<Box<dyn Tap>> = Vec::new();
    let mut missing: Vec<&'static str> = TOPICS.to_vec();
    let mut observed = Observed::default();
    while !stop.load(Ordering::Relaxed) {
        missing.retain(|&topic| match obs.tap(topic) {
            Ok(t) => {
                shared.topic_status(topic, "");
                taps.push(t);
                false
            }
            Err(e @ TapError::NoSuchTopic { .. }) => {
                shared.topic_status(topic, &e.to_string());
                true
            }
            Err(e) => {
                shared.topic_status(topic, &e.to_string());
                true
            }
        });
        let deadline = Instant::now() + Duration::from_secs(1);
        let end = watch(&taps, Some(deadline), Duration::from_millis(50), || {
            for tap in &taps {
                let info = tap.info();
                let r = tap.drain(&mut |s| {
                    *observed.samples.entry(info.service).or_default() += 1;
                    match decode::decode(info.payload.type_name, s.payload) {
                        Ok(d) => shared.apply(info.service, s.header.sequence, d.json, &d.problems),
                        Err(e) => {
                            *observed.bad.entry(info.service).or_default() += 1;
                            shared.apply(
                                info.service,
                                s.header.sequence,
                                Value::Null,
                                &[e.to_string()],
                            );
                        }
                    }
                });
                if let Err(e) = r {
                    shared.topic_status(info.service, &e.to_string());
                }
            }
            !stop.load(Ordering::Relaxed)
        })
        .map_err(ObserveError::Watch)?;
        if end == WatchEnd::Signal {
            stop.store(true, Ordering::Relaxed);
        }
    }
    Ok(observed)
}
