//! Raw iceoryx2 services with exactly the QoS of `sge-ipc`'s (the same
//! builder calls as `sge_ipc::pubsub::open_pubsub`, `open_event` and
//! `frame::open_frames`), under their own names, for the raw side of the
//! hop and payload suites.

use std::fmt::Debug;

use crate::error::{RigError, Step};

use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use sge_ipc::topic::{self, FrameTopic, Qos};
use sge_ipc::IpcNode;
use sge_types::{CameraFrameHeader, SampleHeader};

type Result<T, E = RigError> = std::result::Result<T, E>;

pub(super) type RawService<T> = publish_subscribe::PortFactory<ipc::Service, T, SampleHeader>;
pub(super) type RawFrames = publish_subscribe::PortFactory<ipc::Service, [u8], CameraFrameHeader>;

pub(super) fn raw_pubsub<T: Debug + ZeroCopySend + 'static>(
    node: &IpcNode,
    name: &str,
    q: &Qos,
) -> Result<RawService<T>> {
    q.apply(
        node.service_builder(&ServiceName::new(name).step("iceoryx2")?)
            .publish_subscribe::<T>()
            .user_header::<SampleHeader>(),
    )
    .open_or_create()
    .step(format!("raw service {name}"))
}

pub(super) fn raw_frames(node: &IpcNode, name: &str, q: &Qos) -> Result<RawFrames> {
    q.apply(
        node.service_builder(&ServiceName::new(name).step("iceoryx2")?)
            .publish_subscribe::<[u8]>()
            .user_header::<CameraFrameHeader>(),
    )
    .open_or_create()
    .step(format!("raw frame service {name}"))
}

pub(super) fn raw_event(
    node: &IpcNode,
    name: &str,
    q: &Qos,
) -> Result<event::PortFactory<ipc::Service>> {
    node.service_builder(&ServiceName::new(name).step("iceoryx2")?)
        .event()
        .max_notifiers(q.max_publishers)
        .max_listeners(q.max_subscribers)
        .max_nodes(q.max_nodes)
        .event_id_max_value(topic::EVENT_ID_MAX_VALUE)
        .notifier_dead_event(topic::NOTIFIER_DEAD_EVENT)
        .open_or_create()
        .step(format!("raw event service {name}"))
}

pub(super) fn raw_name(topic: &str) -> String {
    format!("sge/bench/raw/{topic}")
}

/// The frame topic of the payload suite: the camera's QoS, its own name.
pub(super) fn bench_frame_topic() -> FrameTopic {
    FrameTopic {
        name: "sge/bench/frame",
        qos: topic::CAMERA_FRAME.qos,
    }
}
