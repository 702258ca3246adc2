//! The QoS table: every topic of the graph, its payload type, and every
//! iceoryx2 limit of its publish-subscribe and event services, in one place.
//!
//! A [`Topic<T>`] binds a service name to its payload type `T` and its
//! [`Qos`], so a publisher and a subscriber of the same topic can only ever
//! open the service with the same type and the same limits (iceoryx2 refuses
//! an opener that asks for more than the creator set). The camera topics carry
//! `[u8]` slices and are [`FrameTopic`]s.
//!
//! | topic | payload | history | subscriber buffer | max publishers | max subscribers | max nodes | safe overflow |
//! |---|---|---:|---:|---:|---:|---:|---|
//! | `sge/mocap/frame` | `MocapFrame` | 1 | 4 | 2 | 8 | 16 | yes |
//! | `sge/speech/utterance` | `Utterance` | 0 | 16 | 4 | 8 | 16 | yes |
//! | `sge/camera/detections` | `CameraDetections` | 1 | 4 | 2 | 8 | 16 | yes |
//! | `sge/belief/state` | `BeliefState` | 1 | 4 | 2 | 8 | 16 | yes |
//! | `sge/motor/command` | `MotorCommand` | 0 | 8 | 2 | 8 | 16 | yes |
//! | `sge/motor/status` | `MotorStatus` | 0 | 16 | 2 | 8 | 16 | yes |
//! | `sge/face/cue` | `FaceCue` | 0 | 16 | 2 | 8 | 16 | yes |
//! | `sge/learner/event` | `LearnerEvent` | 0 | 64 | 2 | 8 | 16 | yes |
//! | `sge/core/heartbeat` | `Heartbeat` | 0 | 4 | 2 | 8 | 16 | yes |
//! | `sge/sim/actuation` | `MotorCommand` | 0 | 8 | 2 | 8 | 16 | yes |
//! | `sge/sim/actuation_done` | `MotorStatus` | 0 | 8 | 2 | 8 | 16 | yes |
//! | `sge/sim/sound` | `SoundLevel` | 1 | 4 | 2 | 8 | 16 | yes |
//! | `sge/speech/text` | `TextLine` | 0 | 16 | 4 | 8 | 16 | yes |
//! | `sge/core/step` | `CoreStep` | 0 | 256 | 2 | 8 | 16 | yes |
//! | `sge/core/task` | `TaskSummary` | 0 | 256 | 2 | 8 | 16 | yes |
//! | `sge/camera/frame` | `[u8]` | 0 | 1 | 1 | 2 | 8 | yes |
//! | `sge/sim/camera_raw` | `[u8]` | 0 | 1 | 1 | 2 | 8 | yes |
//!
//! Why: state-like topics (poses, detections, beliefs, sound) keep a history
//! of 1 so a late or restarted subscriber sees the current value at once;
//! command-like topics keep none, so a restarted motor never replays an old
//! command. Two publishers per topic leave room for a restarted process whose
//! dead predecessor is not cleaned up yet (or a test's mock publisher).
//! Camera frames are big: one publisher, two subscribers, one buffered frame
//! each, one loan, so the shared memory stays a few frames large.
//!
//! Every event service (same name as its pub-sub service) has
//! `max_notifiers = max_publishers`, `max_listeners = max_subscribers`, the
//! same `max_nodes`, [`SAMPLE_EVENT`] for "sample sent" and
//! [`NOTIFIER_DEAD_EVENT`] when a dead publisher's notifier is cleaned up.
//!
//! # Examples
//!
//! ```
//! use sge_ipc::topic::{self, Qos};
//!
//! let t = topic::MOCAP_FRAME;
//! assert_eq!(t.name, "sge/mocap/frame");
//! assert_eq!(t.qos.history_size, 1);
//! // Every topic of `sge_types::services::TOPICS` has a row.
//! for info in sge_types::services::TOPICS {
//!     assert!(topic::qos(info.service).is_some(), "{}", info.service);
//! }
//! let q: Qos = topic::qos("sge/motor/command").unwrap();
//! assert_eq!(q.history_size, 0); // never replay an old command
//! ```

use core::marker::PhantomData;

use iceoryx2::prelude::EventId;
use sge_types::{
    services, BeliefState, CameraDetections, CoreStep, FaceCue, Heartbeat, LearnerEvent,
    MocapFrame, MotorCommand, MotorStatus, SoundLevel, TaskSummary, TextLine, Utterance,
};

/// The event id a publisher notifies after each `send`.
pub const SAMPLE_EVENT: EventId = EventId::new(0);
/// The event id iceoryx2 emits when it removes a dead process's notifier
/// (a publisher died): a subscriber may mark that source stale.
pub const NOTIFIER_DEAD_EVENT: EventId = EventId::new(1);
/// The largest event id of our event services.
pub const EVENT_ID_MAX_VALUE: usize = 1;

/// Every iceoryx2 limit of one topic (pub-sub service, its ports, and the
/// matching event service).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Qos {
    /// Samples a late-joining subscriber receives on connect.
    pub history_size: usize,
    /// Samples buffered per subscriber (also each subscriber's buffer size).
    pub subscriber_max_buffer_size: usize,
    /// Samples a subscriber may hold at once.
    pub subscriber_max_borrowed_samples: usize,
    /// Samples a publisher may loan at once.
    pub publisher_max_loaned_samples: usize,
    /// Publishers (and notifiers) of the service.
    pub max_publishers: usize,
    /// Subscribers (and listeners) of the service.
    pub max_subscribers: usize,
    /// Nodes that may open the service.
    pub max_nodes: usize,
    /// A full subscriber buffer drops its oldest sample (instead of blocking
    /// or failing the publisher).
    pub safe_overflow: bool,
}

impl Qos {
    /// Sets every publish-subscribe limit of this QoS on an iceoryx2
    /// service builder: history, subscriber buffer and borrows, publishers,
    /// subscribers, nodes, safe overflow. The one place these limits meet
    /// iceoryx2, for our ports, observers (`sge echo`) and raw-iceoryx2
    /// benchmarks alike, so they can never open a topic with other limits.
    pub fn apply<P, H>(
        &self,
        builder: iceoryx2::service::builder::publish_subscribe::Builder<
            P,
            H,
            iceoryx2::prelude::ipc::Service,
        >,
    ) -> iceoryx2::service::builder::publish_subscribe::Builder<P, H, iceoryx2::prelude::ipc::Service>
    where
        P: core::fmt::Debug + iceoryx2::prelude::IceoryxSend + ?Sized,
        H: core::fmt::Debug + iceoryx2::prelude::ZeroCopySend,
    {
        builder
            .history_size(self.history_size)
            .subscriber_max_buffer_size(self.subscriber_max_buffer_size)
            .subscriber_max_borrowed_samples(self.subscriber_max_borrowed_samples)
            .max_publishers(self.max_publishers)
            .max_subscribers(self.max_subscribers)
            .max_nodes(self.max_nodes)
            .enable_safe_overflow(self.safe_overflow)
    }

    /// The QoS of most fixed-size topics: no history, `buffer` samples per
    /// subscriber, 2 publishers, 8 subscribers, 16 nodes, safe overflow.
    pub const fn stream(buffer: usize) -> Self {
        Self {
            history_size: 0,
            subscriber_max_buffer_size: buffer,
            subscriber_max_borrowed_samples: 2,
            publisher_max_loaned_samples: 2,
            max_publishers: 2,
            max_subscribers: 8,
            max_nodes: 16,
            safe_overflow: true,
        }
    }

    /// A state-like topic: like [`Qos::stream`] but a history of 1, so a late
    /// subscriber gets the current value.
    pub const fn state(buffer: usize) -> Self {
        let mut q = Self::stream(buffer);
        q.history_size = 1;
        q
    }

    /// A camera frame topic: one publisher with one loan, two subscribers
    /// with one buffered and one borrowed frame each, no history, 8 nodes.
    pub const fn frames() -> Self {
        Self {
            history_size: 0,
            subscriber_max_buffer_size: 1,
            subscriber_max_borrowed_samples: 1,
            publisher_max_loaned_samples: 1,
            max_publishers: 1,
            max_subscribers: 2,
            max_nodes: 8,
            safe_overflow: true,
        }
    }

    /// This QoS with `n` publishers.
    pub const fn with_max_publishers(mut self, n: usize) -> Self {
        self.max_publishers = n;
        self
    }
}

/// A fixed-size topic: its service name, payload type `T` and [`Qos`].
#[derive(Debug)]
pub struct Topic<T> {
    /// The iceoryx2 service name (also the event service's name).
    pub name: &'static str,
    /// Every limit of the topic.
    pub qos: Qos,
    _payload: PhantomData<fn(&T)>,
}

impl<T> Clone for Topic<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for Topic<T> {}

impl<T> Topic<T> {
    /// A topic of payload `T`. Outside this module only for tests and tools
    /// that need a private topic; the graph's topics are the constants here.
    pub const fn new(name: &'static str, qos: Qos) -> Self {
        Self {
            name,
            qos,
            _payload: PhantomData,
        }
    }
}

/// A camera frame topic: `[u8]` payload, `CameraFrameHeader` user header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameTopic {
    /// The iceoryx2 service name (also the event service's name).
    pub name: &'static str,
    /// Every limit of the topic.
    pub qos: Qos,
}

/// `sge/mocap/frame`.
pub const MOCAP_FRAME: Topic<MocapFrame> = Topic::new(services::MOCAP_FRAME, Qos::state(4));
/// `sge/speech/utterance`: no history (an utterance is an act, not a state),
/// a deep buffer so none is lost; four publishers: the speech service, its
/// restarted successor, and pointing from `sge console` or a tool.
pub const SPEECH_UTTERANCE: Topic<Utterance> = Topic::new(
    services::SPEECH_UTTERANCE,
    Qos::stream(16).with_max_publishers(4),
);
/// `sge/camera/detections`.
pub const CAMERA_DETECTIONS: Topic<CameraDetections> =
    Topic::new(services::CAMERA_DETECTIONS, Qos::state(4));
/// `sge/belief/state`.
pub const BELIEF_STATE: Topic<BeliefState> = Topic::new(services::BELIEF_STATE, Qos::state(4));
/// `sge/motor/command`: no history, never replay a command.
pub const MOTOR_COMMAND: Topic<MotorCommand> = Topic::new(services::MOTOR_COMMAND, Qos::stream(8));
/// `sge/motor/status`.
pub const MOTOR_STATUS: Topic<MotorStatus> = Topic::new(services::MOTOR_STATUS, Qos::stream(16));
/// `sge/face/cue`.
pub const FACE_CUE: Topic<FaceCue> = Topic::new(services::FACE_CUE, Qos::stream(16));
/// `sge/learner/event`: bursty (several events per decision), deep buffer.
pub const LEARNER_EVENT: Topic<LearnerEvent> = Topic::new(services::LEARNER_EVENT, Qos::stream(64));
/// `sge/core/heartbeat`: no history, a stale beat must not look alive.
pub const CORE_HEARTBEAT: Topic<Heartbeat> = Topic::new(services::CORE_HEARTBEAT, Qos::stream(4));
/// `sge/sim/actuation`.
pub const SIM_ACTUATION: Topic<MotorCommand> = Topic::new(services::SIM_ACTUATION, Qos::stream(8));
/// `sge/sim/actuation_done`.
pub const SIM_ACTUATION_DONE: Topic<MotorStatus> =
    Topic::new(services::SIM_ACTUATION_DONE, Qos::stream(8));
/// `sge/sim/sound`.
pub const SIM_SOUND: Topic<SoundLevel> = Topic::new(services::SIM_SOUND, Qos::state(4));
/// `sge/speech/text`: the simulated teacher, a console and tools may all type.
pub const SPEECH_TEXT: Topic<TextLine> = Topic::new(
    services::SPEECH_TEXT,
    Qos::stream(16).with_max_publishers(4),
);
/// `sge/core/step`: one per core step; deep, so a recorder loses none.
pub const CORE_STEP: Topic<CoreStep> = Topic::new(services::CORE_STEP, Qos::stream(256));
/// `sge/core/task`: a burst of every changed task after a step.
pub const CORE_TASK: Topic<TaskSummary> = Topic::new(services::CORE_TASK, Qos::stream(256));
/// `sge/camera/frame`.
pub const CAMERA_FRAME: FrameTopic = FrameTopic {
    name: services::CAMERA_FRAME,
    qos: Qos::frames(),
};
/// `sge/sim/camera_raw`.
pub const SIM_CAMERA_RAW: FrameTopic = FrameTopic {
    name: services::SIM_CAMERA_RAW,
    qos: Qos::frames(),
};

/// `(service name, QoS)` of every topic, in the order of
/// `sge_types::services::TOPICS`.
pub const QOS_TABLE: &[(&str, Qos)] = &[
    (MOCAP_FRAME.name, MOCAP_FRAME.qos),
    (SPEECH_UTTERANCE.name, SPEECH_UTTERANCE.qos),
    (CAMERA_FRAME.name, CAMERA_FRAME.qos),
    (CAMERA_DETECTIONS.name, CAMERA_DETECTIONS.qos),
    (BELIEF_STATE.name, BELIEF_STATE.qos),
    (MOTOR_COMMAND.name, MOTOR_COMMAND.qos),
    (MOTOR_STATUS.name, MOTOR_STATUS.qos),
    (FACE_CUE.name, FACE_CUE.qos),
    (LEARNER_EVENT.name, LEARNER_EVENT.qos),
    (CORE_HEARTBEAT.name, CORE_HEARTBEAT.qos),
    (SIM_ACTUATION.name, SIM_ACTUATION.qos),
    (SIM_ACTUATION_DONE.name, SIM_ACTUATION_DONE.qos),
    (SIM_CAMERA_RAW.name, SIM_CAMERA_RAW.qos),
    (SIM_SOUND.name, SIM_SOUND.qos),
    (SPEECH_TEXT.name, SPEECH_TEXT.qos),
    (CORE_STEP.name, CORE_STEP.qos),
    (CORE_TASK.name, CORE_TASK.qos),
];

/// The sensor topics whose silence is a fault, with their deadline: the
/// longest gap between two samples of a live source (about 10 periods, so a
/// loaded machine does not look silent). A subscriber that sees no sample
/// for longer counts the source silent (`sge run` reports and counts it);
/// iceoryx2's [`NOTIFIER_DEAD_EVENT`] tells that a publisher died.
pub const SENSOR_DEADLINES: &[(&str, core::time::Duration)] = &[
    // 100 Hz
    (MOCAP_FRAME.name, core::time::Duration::from_millis(1000)),
    // 10 Hz
    (
        CAMERA_DETECTIONS.name,
        core::time::Duration::from_millis(2000),
    ),
    // 10 Hz
    (SIM_SOUND.name, core::time::Duration::from_millis(2000)),
    // 10 Hz; the motor's own watchdog stops the robot after its timeout
    (CORE_HEARTBEAT.name, core::time::Duration::from_millis(1000)),
];

/// The deadline of sensor topic `service` ([`SENSOR_DEADLINES`]), if it has
/// one.
pub fn deadline(service: &str) -> Option<core::time::Duration> {
    SENSOR_DEADLINES
        .iter()
        .find(|(name, _)| *name == service)
        .map(|(_, d)| *d)
}

/// The QoS of the topic named `service`, if it is one of ours.
pub fn qos(service: &str) -> Option<Qos> {
    QOS_TABLE
        .iter()
        .find(|(name, _)| *name == service)
        .map(|(_, q)| *q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_covers_every_topic_in_order() {
        let names: Vec<&str> = QOS_TABLE.iter().map(|(n, _)| *n).collect();
        let expected: Vec<&str> = services::TOPICS.iter().map(|t| t.service).collect();
        assert_eq!(names, expected);
    }

    #[test]
    fn limits_are_consistent() {
        for (name, q) in QOS_TABLE {
            assert!(q.history_size <= q.subscriber_max_buffer_size, "{name}");
            assert!(q.subscriber_max_buffer_size >= 1, "{name}");
            assert!(q.max_publishers >= 1 && q.max_subscribers >= 1, "{name}");
            assert!(
                q.max_nodes >= q.max_publishers.max(q.max_subscribers),
                "{name}"
            );
            assert!(q.safe_overflow, "{name}");
        }
        // Commands and heartbeats are never replayed to a late subscriber.
        assert_eq!(MOTOR_COMMAND.qos.history_size, 0);
        assert_eq!(SIM_ACTUATION.qos.history_size, 0);
        assert_eq!(CORE_HEARTBEAT.qos.history_size, 0);
    }
}
