//! The wire types work unchanged with `iceoryx2::prelude` publishers and
//! subscribers, and the services carry the documented type names, sizes and
//! alignments (what C, C++ and Python clients match against).
//!
//! Each test uses its own isolated iceoryx2 prefix, so tests never collide,
//! and removes its prefix's files from `/dev/shm` when done.

use iceoryx2::prelude::*;
use iceoryx2::service::static_config::message_type_details::TypeDetail;
use iceoryx2::testing::generate_isolated_config;
use sge_types::camera::PIXEL_FORMAT_RGB3;
use sge_types::services::{self, PayloadKind, TypeInfo};
use sge_types::{CameraFrameHeader, FixedStr, MocapFrame, RigidBody, SampleHeader};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// An isolated iceoryx2 config whose leftover files (iceoryx2 keeps one tiny
/// `..._node.<version>.global_mgmt` per prefix in `/dev/shm`) are removed on
/// drop. Create it before the node so that it is dropped after it.
struct Isolated {
    config: Config,
}

impl Isolated {
    fn new() -> Self {
        Self {
            config: generate_isolated_config(),
        }
    }
}

impl Drop for Isolated {
    fn drop(&mut self) {
        let prefix = self.config.global.prefix.to_string();
        let Ok(entries) = std::fs::read_dir("/dev/shm") else {
            return;
        };
        for entry in entries.flatten() {
            if entry.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}

fn assert_detail(detail: &TypeDetail, info: &TypeInfo) {
    assert_eq!(detail.type_name().to_string(), info.type_name);
    assert_eq!(detail.size(), info.size, "{}", info.type_name);
    assert_eq!(detail.alignment(), info.align, "{}", info.type_name);
}

#[test]
fn mocap_frame_round_trips_through_shared_memory() -> TestResult {
    let isolated = Isolated::new();
    let node = NodeBuilder::new()
        .name(&"sge-types-compat".try_into()?)
        .config(&isolated.config)
        .create::<ipc::Service>()?;
    let service = node
        .service_builder(&services::MOCAP_FRAME.try_into()?)
        .publish_subscribe::<MocapFrame>()
        .user_header::<SampleHeader>()
        .max_publishers(1)
        .max_subscribers(1)
        .history_size(0)
        .subscriber_max_buffer_size(1)
        .open_or_create()?;

    let topic = services::topic(services::MOCAP_FRAME).ok_or("no topic")?;
    assert_eq!(topic.payload_kind, PayloadKind::Fixed);
    let details = service.static_config().message_type_details();
    assert_detail(&details.payload, &topic.payload);
    assert_detail(&details.user_header, &topic.user_header);

    let publisher = service.publisher_builder().create()?;
    let subscriber = service.subscriber_builder().create()?;

    let mut frame = MocapFrame::new(99);
    frame.try_push(RigidBody::new(
        FixedStr::new("slider")?,
        [1.0, 2.0, 3.0],
        [0.0, 0.0, 0.0, 1.0],
        [0.0, 0.0, 0.0],
    ))?;
    let mut sample = publisher.loan_uninit()?;
    *sample.user_header_mut() = SampleHeader::new(5, 100, 200, 1);
    sample.write_payload(frame).send()?;

    let received = subscriber.receive()?.ok_or("no sample")?;
    assert_eq!(*received.user_header(), SampleHeader::new(5, 100, 200, 1));
    assert_eq!(*received.payload(), frame);
    assert_eq!(received.bodies()[0].name, "slider");
    Ok(())
}

#[test]
fn camera_frame_is_a_byte_slice_with_its_own_header() -> TestResult {
    let isolated = Isolated::new();
    let node = NodeBuilder::new()
        .name(&"sge-types-compat-camera".try_into()?)
        .config(&isolated.config)
        .create::<ipc::Service>()?;
    let service = node
        .service_builder(&services::CAMERA_FRAME.try_into()?)
        .publish_subscribe::<[u8]>()
        .user_header::<CameraFrameHeader>()
        .max_publishers(1)
        .max_subscribers(1)
        .history_size(0)
        .subscriber_max_buffer_size(1)
        .open_or_create()?;

    let topic = services::topic(services::CAMERA_FRAME).ok_or("no topic")?;
    assert_eq!(topic.payload_kind, PayloadKind::Slice);
    let details = service.static_config().message_type_details();
    assert_detail(&details.payload, &topic.payload);
    assert_detail(&details.user_header, &topic.user_header);

    let (width, height) = (4u32, 2u32);
    let len = (width * 3 * height) as usize;
    let publisher = service
        .publisher_builder()
        .initial_max_slice_len(len)
        .create()?;
    let subscriber = service.subscriber_builder().create()?;

    let mut sample = publisher.loan_slice_uninit(len)?;
    *sample.user_header_mut() = CameraFrameHeader {
        header: SampleHeader::new(0, 10, 20, 0),
        width,
        height,
        stride: width * 3,
        pixel_format: PIXEL_FORMAT_RGB3,
        frame_number: 1,
    };
    sample.write_from_fn(|i| i as u8).send()?;

    let received = subscriber.receive()?.ok_or("no sample")?;
    let header = *received.user_header();
    assert_eq!(header.frame_len(), len as u64);
    assert_eq!(received.payload().len(), len);
    assert_eq!(received.payload()[len - 1], (len - 1) as u8);
    Ok(())
}
