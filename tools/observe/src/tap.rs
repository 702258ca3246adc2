//! [`Tap`]: an observer's subscriber on one topic of a running graph, which
//! hands out every sample as its exact bytes (user header + payload).
//!
//! A tap OPENS the topic's services and never creates them: an observer
//! started before (or without) the graph must not create a service with
//! limits of its own, or the graph's processes could not open it later. It
//! asks for the very limits of `sge_ipc::topic` (the one QoS table), so it
//! opens exactly what the graph created, and a service created by anyone
//! with smaller limits is refused with iceoryx2's reason. The event service
//! of the topic is opened too, when it exists, so a tool can sleep in a
//! WaitSet until a sample arrives; without it the tool polls.
//!
//! # Examples
//!
//! ```
//! use sge_ipc::{topic, Publisher, TestPrefix};
//! use sge_observe::tap::{open_tap, TapError};
//! use sge_types::Heartbeat;
//!
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-doc-tap", t.config()).unwrap();
//! let prefix = t.prefix().as_str();
//! // Nothing publishes yet: a clear error, and no service is created.
//! let err = open_tap(&node, "sge/core/heartbeat", prefix).err().unwrap();
//! assert!(matches!(err, TapError::NoSuchTopic { .. }), "{err}");
//! assert!(err.to_string().contains("is sge run running with --prefix"));
//!
//! let mut publisher = Publisher::create(&node, &topic::CORE_HEARTBEAT, 0).unwrap();
//! let tap = open_tap(&node, "sge/core/heartbeat", prefix).unwrap();
//! publisher.send_copy(Heartbeat::new(1, 2), 3).unwrap();
//! let mut got = Vec::new();
//! tap.drain(&mut |s| got.push((s.header.sequence, s.payload.len()))).unwrap();
//! assert_eq!(got, vec![(0, size_of::<Heartbeat>())]);
//! ```

use iceoryx2::port::listener::Listener;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use sge_ipc::topic::{self, FrameTopic, Qos, Topic, EVENT_ID_MAX_VALUE, NOTIFIER_DEAD_EVENT};
use sge_types::services::{self, TopicInfo};
use sge_types::{CameraFrameHeader, SampleHeader};

use crate::decode::Wire;

/// Why a topic cannot be tapped.
#[derive(Debug, thiserror::Error)]
pub enum TapError {
    /// Not a topic of the sge-types registry.
    #[error("unknown topic {0:?}; the topics are: {list}", list = topic_names().join(", "))]
    UnknownTopic(String),
    /// The service does not exist on the prefix.
    #[error(
        "no such topic {service} on prefix {prefix} (is sge run running with --prefix {prefix}?)"
    )]
    NoSuchTopic {
        /// The topic.
        service: String,
        /// The prefix.
        prefix: String,
    },
    /// The service exists but not as the registry says.
    #[error(
        "cannot open {service} on prefix {prefix}: {reason}; it was created with another type \
         or other limits than sge_ipc::topic (a tool that used open_or_create with defaults?)"
    )]
    Incompatible {
        /// The topic.
        service: String,
        /// The prefix.
        prefix: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// The subscriber port could not be created.
    #[error("cannot subscribe to {service}: {reason} (all subscriber slots in use?)")]
    Subscriber {
        /// The topic.
        service: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// Receiving failed.
    #[error("receiving from {service} failed: {reason}")]
    Receive {
        /// The topic.
        service: String,
        /// iceoryx2's reason.
        reason: String,
    },
}

/// Every topic name of the registry.
pub fn topic_names() -> Vec<&'static str> {
    services::TOPICS.iter().map(|t| t.service).collect()
}

/// One received sample, borrowed from shared memory.
#[derive(Debug, Clone, Copy)]
pub struct RawSample<'a> {
    /// The sample header (for a camera frame: the one in its
    /// `CameraFrameHeader`).
    pub header: SampleHeader,
    /// The user header's bytes.
    pub user_header: &'a [u8],
    /// The payload's bytes.
    pub payload: &'a [u8],
}

/// A subscriber on one topic that hands out raw samples.
pub trait Tap {
    /// The topic's registry entry.
    fn info(&self) -> &'static TopicInfo;
    /// Calls `f` for every buffered sample, oldest first; returns how many.
    ///
    /// # Errors
    /// [`TapError::Receive`].
    fn drain(&self, f: &mut dyn FnMut(RawSample<'_>)) -> Result<usize, TapError>;
    /// The listener of the topic's event service, if it exists.
    fn listener(&self) -> Option<&Listener<ipc::Service>>;
}

struct FixedTap<T: Wire + ZeroCopySend> {
    info: &'static TopicInfo,
    sub: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, SampleHeader>,
    listener: Option<Listener<ipc::Service>>,
    _service: publish_subscribe::PortFactory<ipc::Service, T, SampleHeader>,
    _event: Option<event::PortFactory<ipc::Service>>,
}

impl<T: Wire + ZeroCopySend> Tap for FixedTap<T> {
    fn info(&self) -> &'static TopicInfo {
        self.info
    }
    fn drain(&self, f: &mut dyn FnMut(RawSample<'_>)) -> Result<usize, TapError> {
        if let Some(l) = &self.listener {
            let _ = l.try_wait(|_| {});
        }
        let mut n = 0;
        loop {
            let sample = self.sub.receive().map_err(|e| TapError::Receive {
                service: self.info.service.to_string(),
                reason: format!("{e:?}"),
            })?;
            let Some(sample) = sample else { break };
            let header = *sample.user_header();
            f(RawSample {
                header,
                user_header: header.bytes(),
                payload: sample.payload().bytes(),
            });
            n += 1;
        }
        Ok(n)
    }
    fn listener(&self) -> Option<&Listener<ipc::Service>> {
        self.listener.as_ref()
    }
}

struct FrameTap {
    info: &'static TopicInfo,
    sub: iceoryx2::port::subscriber::Subscriber<ipc::Service, [u8], CameraFrameHeader>,
    listener: Option<Listener<ipc::Service>>,
    _service: publish_subscribe::PortFactory<ipc::Service, [u8], CameraFrameHeader>,
    _event: Option<event::PortFactory<ipc::Service>>,
}

impl Tap for FrameTap {
    fn info(&self) -> &'static TopicInfo {
        self.info
    }
    fn drain(&self, f: &mut dyn FnMut(RawSample<'_>)) -> Result<usize, TapError> {
        if let Some(l) = &self.listener {
            let _ = l.try_wait(|_| {});
        }
        let mut n = 0;
        loop {
            let sample = self.sub.receive().map_err(|e| TapError::Receive {
                service: self.info.service.to_string(),
                reason: format!("{e:?}"),
            })?;
            let Some(sample) = sample else { break };
            let h = *sample.user_header();
            f(RawSample {
                header: h.header,
                user_header: h.bytes(),
                payload: sample.payload(),
            });
            n += 1;
        }
        Ok(n)
    }
    fn listener(&self) -> Option<&Listener<ipc::Service>> {
        self.listener.as_ref()
    }
}

fn pubsub_error(e: PublishSubscribeOpenError, service: &str, prefix: &str) -> TapError {
    match e {
        PublishSubscribeOpenError::DoesNotExist => TapError::NoSuchTopic {
            service: service.to_string(),
            prefix: prefix.to_string(),
        },
        other => TapError::Incompatible {
            service: service.to_string(),
            prefix: prefix.to_string(),
            reason: format!("{other:?}"),
        },
    }
}

fn name_of(service: &'static str) -> Result<ServiceName, TapError> {
    ServiceName::new(service).map_err(|_| TapError::UnknownTopic(service.to_string()))
}

/// A topic's event service and a listener on it.
type EventPorts = (event::PortFactory<ipc::Service>, Listener<ipc::Service>);

/// Opens (never creates) the event service of a topic with its limits;
/// `None` if it does not exist (the tool then polls).
fn open_event(
    node: &Node<ipc::Service>,
    service: &'static str,
    q: &Qos,
    prefix: &str,
) -> Result<Option<EventPorts>, TapError> {
    let ev = node
        .service_builder(&name_of(service)?)
        .event()
        .max_notifiers(q.max_publishers)
        .max_listeners(q.max_subscribers)
        .max_nodes(q.max_nodes)
        .event_id_max_value(EVENT_ID_MAX_VALUE)
        .notifier_dead_event(NOTIFIER_DEAD_EVENT)
        .open();
    let ev = match ev {
        Ok(ev) => ev,
        Err(EventOpenError::DoesNotExist) => return Ok(None),
        Err(e) => {
            return Err(TapError::Incompatible {
                service: service.to_string(),
                prefix: prefix.to_string(),
                reason: format!("event service: {e:?}"),
            })
        }
    };
    // All listener slots taken: poll instead.
    Ok(ev.listener_builder().create().ok().map(|l| (ev, l)))
}

fn fixed<T: Wire + ZeroCopySend>(
    node: &Node<ipc::Service>,
    t: &Topic<T>,
    prefix: &str,
) -> Result<Box<dyn Tap>, TapError> {
    let info = services::topic(t.name).ok_or_else(|| TapError::UnknownTopic(t.name.into()))?;
    let q = t.qos;
    let service = q
        .apply(
            node.service_builder(&name_of(t.name)?)
                .publish_subscribe::<T>()
                .user_header::<SampleHeader>(),
        )
        .open()
        .map_err(|e| pubsub_error(e, t.name, prefix))?;
    let sub = service
        .subscriber_builder()
        .buffer_size(q.subscriber_max_buffer_size)
        .create()
        .map_err(|e| TapError::Subscriber {
            service: t.name.to_string(),
            reason: format!("{e:?}"),
        })?;
    // Connect to the publishers now rather than on the first receive.
    let _ = sub.update_connections();
    let (event, listener) = open_event(node, t.name, &q, prefix)?.unzip();
    Ok(Box::new(FixedTap {
        info,
        sub,
        listener,
        _service: service,
        _event: event,
    }))
}

fn frames(
    node: &Node<ipc::Service>,
    t: &FrameTopic,
    prefix: &str,
) -> Result<Box<dyn Tap>, TapError> {
    let info = services::topic(t.name).ok_or_else(|| TapError::UnknownTopic(t.name.into()))?;
    let q = t.qos;
    let service = q
        .apply(
            node.service_builder(&name_of(t.name)?)
                .publish_subscribe::<[u8]>()
                .user_header::<CameraFrameHeader>(),
        )
        .open()
        .map_err(|e| pubsub_error(e, t.name, prefix))?;
    let sub = service
        .subscriber_builder()
        .buffer_size(q.subscriber_max_buffer_size)
        .create()
        .map_err(|e| TapError::Subscriber {
            service: t.name.to_string(),
            reason: format!("{e:?}"),
        })?;
    // Connect to the publishers now rather than on the first receive.
    let _ = sub.update_connections();
    let (event, listener) = open_event(node, t.name, &q, prefix)?.unzip();
    Ok(Box::new(FrameTap {
        info,
        sub,
        listener,
        _service: service,
        _event: event,
    }))
}

/// Opens a tap on `service` (a registry topic) of the graph on `prefix`
/// (`prefix` only names it in errors; the node's config selects it).
///
/// # Errors
/// [`TapError`]: unknown topic, no such service, incompatible limits, no
/// free subscriber slot.
pub fn open_tap(
    node: &Node<ipc::Service>,
    service: &str,
    prefix: &str,
) -> Result<Box<dyn Tap>, TapError> {
    use topic as t;
    match service {
        s if s == t::MOCAP_FRAME.name => fixed(node, &t::MOCAP_FRAME, prefix),
        s if s == t::SPEECH_UTTERANCE.name => fixed(node, &t::SPEECH_UTTERANCE, prefix),
        s if s == t::CAMERA_DETECTIONS.name => fixed(node, &t::CAMERA_DETECTIONS, prefix),
        s if s == t::BELIEF_STATE.name => fixed(node, &t::BELIEF_STATE, prefix),
        s if s == t::MOTOR_COMMAND.name => fixed(node, &t::MOTOR_COMMAND, prefix),
        s if s == t::MOTOR_STATUS.name => fixed(node, &t::MOTOR_STATUS, prefix),
        s if s == t::FACE_CUE.name => fixed(node, &t::FACE_CUE, prefix),
        s if s == t::LEARNER_EVENT.name => fixed(node, &t::LEARNER_EVENT, prefix),
        s if s == t::CORE_HEARTBEAT.name => fixed(node, &t::CORE_HEARTBEAT, prefix),
        s if s == t::SIM_ACTUATION.name => fixed(node, &t::SIM_ACTUATION, prefix),
        s if s == t::SIM_ACTUATION_DONE.name => fixed(node, &t::SIM_ACTUATION_DONE, prefix),
        s if s == t::SIM_SOUND.name => fixed(node, &t::SIM_SOUND, prefix),
        s if s == t::SPEECH_TEXT.name => fixed(node, &t::SPEECH_TEXT, prefix),
        s if s == t::CORE_STEP.name => fixed(node, &t::CORE_STEP, prefix),
        s if s == t::CORE_TASK.name => fixed(node, &t::CORE_TASK, prefix),
        s if s == t::CAMERA_FRAME.name => frames(node, &t::CAMERA_FRAME, prefix),
        s if s == t::SIM_CAMERA_RAW.name => frames(node, &t::SIM_CAMERA_RAW, prefix),
        other => Err(TapError::UnknownTopic(other.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sge_ipc::TestPrefix;

    #[test]
    fn every_registry_topic_can_be_tapped_once_it_exists() {
        let t = TestPrefix::new();
        let node = sge_ipc::node("sge-tap-test", t.config()).unwrap();
        let p = t.prefix().as_str();
        for info in services::TOPICS {
            assert!(matches!(
                open_tap(&node, info.service, p),
                Err(TapError::NoSuchTopic { .. })
            ));
        }
        // The graph's own way of creating them (sge_ipc) is what a tap opens.
        let _m = sge_ipc::pubsub::open_pubsub(&node, &topic::MOCAP_FRAME).unwrap();
        let _f = sge_ipc::frame::open_frames(&node, &topic::CAMERA_FRAME).unwrap();
        assert!(open_tap(&node, services::MOCAP_FRAME, p).is_ok());
        assert!(open_tap(&node, services::CAMERA_FRAME, p).is_ok());
        assert!(matches!(
            open_tap(&node, "sge/nope", p),
            Err(TapError::UnknownTopic(_))
        ));
    }

    #[test]
    fn a_service_created_with_smaller_limits_is_refused() {
        let t = TestPrefix::new();
        let node = sge_ipc::node("sge-tap-test-limits", t.config()).unwrap();
        // A foreign tool created the topic with iceoryx2's defaults.
        let _svc = node
            .service_builder(&services::FACE_CUE.try_into().unwrap())
            .publish_subscribe::<sge_types::FaceCue>()
            .user_header::<SampleHeader>()
            .create()
            .unwrap();
        let err = open_tap(&node, services::FACE_CUE, t.prefix().as_str())
            .err()
            .unwrap();
        assert!(matches!(err, TapError::Incompatible { .. }), "{err}");
    }

    /// docs/topics.md's QoS table is `sge_ipc::topic::QOS_TABLE`: a client
    /// written from the docs asks for what the graph created.
    #[test]
    fn the_qos_table_of_docs_topics_md_is_the_code() {
        // Read when the test runs: the docs are above every crate.
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/topics.md");
        let md = std::fs::read_to_string(path).unwrap();
        let md = md.as_str();
        let section = md
            .split("\n## QoS and event services\n")
            .nth(1)
            .expect("docs/topics.md has a QoS section")
            .split("\n## ")
            .next()
            .unwrap_or_default();
        let rows: Vec<String> = section
            .lines()
            .filter(|l| l.starts_with("| `sge/"))
            .map(|l| l.trim().to_string())
            .collect();
        let expected: Vec<String> = topic::QOS_TABLE
            .iter()
            .map(|(name, q)| {
                format!(
                    "| `{name}` | {} | {} | {} | {} | {} | {} | {} |",
                    q.history_size,
                    q.subscriber_max_buffer_size,
                    q.subscriber_max_borrowed_samples,
                    q.publisher_max_loaned_samples,
                    q.max_publishers,
                    q.max_subscribers,
                    q.max_nodes
                )
            })
            .collect();
        assert_eq!(rows, expected, "expected rows:\n{}", expected.join("\n"));
        assert!(topic::QOS_TABLE.iter().all(|(_, q)| q.safe_overflow));
    }
}
