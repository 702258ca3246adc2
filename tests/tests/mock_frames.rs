//! `sge mock frames` against the camera service's pipeline, in-process:
//! mock frames larger than the default `--max-frame-bytes` are dropped
//! (counted as oversized), normal ones forwarded with the LED detected.
//! Here because it needs both `sge-tools` (the mock) and `sge-camera` (the
//! pipeline), and neither may depend on the other.

use std::time::Duration;

use clap::Parser;
use sge_camera::{open_raw_subscriber, CameraArgs, CameraPipeline};
use sge_hal::camera::LedColour;
use sge_rig::mock::publish_frames;

#[test]
fn oversized_mock_frames_are_dropped_and_normal_ones_forwarded() {
    let t = sge_ipc::TestPrefix::new();
    let node = sge_ipc::node("sge-mock-frames-test", t.config()).unwrap();
    let p = t.prefix().as_str();
    let args = CameraArgs::parse_from(["sge-camera", "--prefix", p]);
    let raw = open_raw_subscriber(&node).unwrap();
    let mut pipeline = CameraPipeline::new(&node, &args).unwrap();
    let run = |pipeline: &mut CameraPipeline, w: u32, h: u32, light| {
        let prefix = p.to_string();
        let mock = std::thread::spawn(move || {
            let linger = Duration::from_millis(500);
            publish_frames(Some(&prefix), w, h, 1, Duration::ZERO, light, linger).unwrap()
        });
        let before = pipeline.counters().received;
        let deadline = std::time::Instant::now() + Duration::from_secs(10);
        while pipeline.counters().received == before && std::time::Instant::now() < deadline {
            pipeline.process_pending(&raw);
            std::thread::sleep(Duration::from_millis(2));
        }
        assert_eq!(mock.join().unwrap(), 1);
    };
    // 2000×1200×3 = 7.2 MB > the default --max-frame-bytes (1920×1080×3).
    run(&mut pipeline, 2000, 1200, None);
    assert_eq!(pipeline.counters().oversized, 1);
    assert_eq!(pipeline.counters().forwarded, 0);
    run(&mut pipeline, 320, 240, Some(LedColour::Blue));
    let c = pipeline.counters();
    assert_eq!((c.received, c.forwarded, c.leds_found), (2, 1, 1));
}
