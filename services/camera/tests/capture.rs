//! The capture path (`CameraPipeline::capture`): a `FrameSource` writes
//! straight into the slice loaned from `sge/camera/frame`, the LED detector
//! runs on it. (The V4L2 device test is the driver's: hal/tests/v4l_device.rs.)

use clap::Parser;
use sge_camera::{CameraArgs, CameraPipeline};
use sge_hal::camera::{FrameSource, LedColour, SyntheticBoxCamera};
use sge_ipc::{topic, FrameSubscriber, Subscriber, TestPrefix};

#[test]
fn a_frame_source_captures_into_the_loan_and_the_led_is_detected() {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-camera-capture-test", t.config()).unwrap();
    let args = CameraArgs::parse_from(["sge-camera", "--prefix", t.prefix().as_str()]);
    let mut pipeline = CameraPipeline::new(&node, &args).unwrap();
    let frames = FrameSubscriber::create(&node, &topic::CAMERA_FRAME).unwrap();
    let detections = Subscriber::create(&node, &topic::CAMERA_DETECTIONS).unwrap();

    let mut cam = SyntheticBoxCamera::new(320, 240);
    let format = cam.open().unwrap();
    cam.set_light(Some(LedColour::Green));
    assert!(pipeline.capture(&mut cam, format).unwrap());
    let f = frames.receive().unwrap().expect("a frame");
    assert_eq!(f.user_header().width, 320);
    assert_eq!(f.payload().len(), 320 * 240 * 3);
    let mut found = Vec::new();
    detections
        .drain(|_, d| {
            for x in d.detections() {
                found.push((x.class_value.as_str().to_string(), x.confidence));
            }
        })
        .unwrap();
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0].0, "green");
    assert!(found[0].1 > 0.7);
    let c = pipeline.counters();
    assert_eq!((c.forwarded, c.leds_found, c.detection_samples), (1, 1, 1));
    drop(f);
    // A closed source is an error, not a sent frame.
    cam.close();
    assert!(pipeline.capture(&mut cam, format).is_err());
    assert_eq!(pipeline.counters().forwarded, 1);
}
