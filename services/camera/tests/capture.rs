//! The capture path (`CameraPipeline::capture`): a `FrameSource` writes
//! straight into the slice loaned from `sge/camera/frame`, the LED detector
//! runs on it; and the V4L2 device test, which skips (with the reason
//! printed) when the build has no `v4l` feature or the machine no camera.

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

#[test]
fn v4l_device_captures_a_frame_or_skips() {
    let devices: Vec<_> = std::fs::read_dir("/dev")
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.to_string_lossy().starts_with("/dev/video"))
                .collect()
        })
        .unwrap_or_default();
    if devices.is_empty() {
        eprintln!("SKIPPED v4l_device_captures_a_frame_or_skips: no /dev/video* on this machine");
        return;
    }
    #[cfg(not(feature = "v4l"))]
    {
        eprintln!(
            "SKIPPED v4l_device_captures_a_frame_or_skips: {} present but built without \
             the v4l feature (cargo test -p sge-camera --features v4l)",
            devices[0].display()
        );
    }
    #[cfg(feature = "v4l")]
    {
        use sge_camera::v4l_source::{probe, V4lCamera};
        use sge_camera::PixelFormat;
        let dev = &devices[0];
        let info = match probe(dev) {
            Ok(i) => i,
            Err(e) => {
                eprintln!("SKIPPED v4l_device_captures_a_frame_or_skips: {e}");
                return;
            }
        };
        eprintln!("{info:?}");
        let fmt = if info.formats.iter().any(|f| f.fourcc == "YUYV") {
            PixelFormat::Yuyv
        } else {
            PixelFormat::Mjpeg
        };
        let mut cam = V4lCamera::new(dev, 640, 480, fmt);
        let format = cam.open().unwrap();
        let mut buf = vec![0u8; format.frame_len()];
        let info = cam.read(&mut buf).unwrap();
        assert_eq!(info.len, format.frame_len());
    }
}
