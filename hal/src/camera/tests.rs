//! Tests of the synthetic camera, the renderer and the LED detector.

use proptest::prelude::*;
use rand::{Rng, SeedableRng};

use super::*;

fn detector(w: u32, h: u32) -> LedDetector {
    LedDetector::new(LedDetectorConfig::for_region(
        BoxScene::for_size(w, h).led_region(),
    ))
    .unwrap()
}

#[test]
fn every_colour_is_detected_on_rendered_frames() {
    for (w, h) in [(320, 240), (640, 480), (64, 48), (1920, 1080)] {
        let d = detector(w, h);
        let mut frame = vec![0u8; (w * h * 3) as usize];
        for c in LedColour::ALL {
            render_box_frame(w, h, Some(c), &mut frame).unwrap();
            let led = d.detect(&frame, w, h, w as usize * 3).unwrap().unwrap();
            assert_eq!(led.colour, c, "{w}×{h}");
            // The inscribed disc covers about π/4 of the square region.
            assert!(led.confidence > 0.6 && led.confidence < 0.85, "{led:?}");
            for (i, s) in led.scores.iter().enumerate() {
                if i != c.index() {
                    assert_eq!(*s, 0.0, "{c:?} also scored {:?}", LedColour::ALL[i]);
                }
            }
        }
        // LED off: nothing.
        render_box_frame(w, h, None, &mut frame).unwrap();
        assert_eq!(d.detect(&frame, w, h, w as usize * 3).unwrap(), None);
    }
}

#[test]
fn background_never_matches_a_colour() {
    // A region over the table and the box body only.
    let scene = BoxScene::for_size(320, 240);
    let mut frame = vec![0u8; scene.frame_len()];
    render_box_frame(320, 240, Some(LedColour::White), &mut frame).unwrap();
    let d = LedDetector::new(LedDetectorConfig::for_region(Region {
        x: 0,
        y: 150,
        w: 320,
        h: 90,
    }))
    .unwrap();
    assert_eq!(d.scores(&frame, 320, 240, 960).unwrap(), [0.0; 5]);
}

#[test]
fn noise_is_not_an_led() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let d = detector(320, 240);
    let mut frame = vec![0u8; 320 * 240 * 3];
    for _ in 0..20 {
        rng.fill(&mut frame[..]);
        let scores = d.scores(&frame, 320, 240, 960).unwrap();
        assert!(scores.iter().all(|s| *s < 0.25), "{scores:?}");
        assert_eq!(d.detect(&frame, 320, 240, 960).unwrap(), None);
    }
    // Noise added to a rendered LED (±40 per channel) keeps its colour.
    for c in LedColour::ALL {
        render_box_frame(320, 240, Some(c), &mut frame).unwrap();
        for b in frame.iter_mut() {
            *b = (i16::from(*b) + rng.gen_range(-40i16..=40)).clamp(0, 255) as u8;
        }
        let led = d.detect(&frame, 320, 240, 960).unwrap().unwrap();
        assert_eq!(led.colour, c);
    }
}

#[test]
fn hsv_of_primaries() {
    assert_eq!(rgb_to_hsv([255, 0, 0]), (0.0, 1.0, 1.0));
    assert_eq!(rgb_to_hsv([0, 255, 0]), (120.0, 1.0, 1.0));
    assert_eq!(rgb_to_hsv([0, 0, 255]), (240.0, 1.0, 1.0));
    assert_eq!(rgb_to_hsv([0, 0, 0]), (0.0, 0.0, 0.0));
    let (h, _, _) = rgb_to_hsv([255, 0, 10]);
    assert!(h > 350.0);
    assert!(HsvRange::hue(340.0, 20.0).matches(h, 1.0, 1.0));
}

#[test]
fn bad_frames_are_errors_not_panics() {
    let d = detector(320, 240);
    let frame = vec![0u8; 320 * 240 * 3];
    assert!(matches!(
        d.detect(&frame[..100], 320, 240, 960),
        Err(DetectError::FrameTooShort { .. })
    ));
    assert!(matches!(
        d.detect(&frame, 100, 100, 300),
        Err(DetectError::RegionOutsideFrame { .. })
    ));
    assert!(matches!(
        d.detect(&frame, 320, 240, 10),
        Err(DetectError::BadStride { .. })
    ));
    assert_eq!(
        LedDetector::new(LedDetectorConfig::for_region(Region::default())),
        Err(DetectError::EmptyRegion)
    );
    assert!(matches!(
        render_box_frame(320, 240, None, &mut [0u8; 10]),
        Err(RenderError::BufferTooSmall { .. })
    ));
}

#[test]
fn synthetic_camera_lifecycle() {
    let mut cam = SyntheticBoxCamera::new(32, 24);
    let mut buf = vec![0u8; 32 * 24 * 3 + 10];
    assert_eq!(cam.read(&mut buf), Err(FrameReadError::NotOpen));
    let f = cam.open().unwrap();
    assert_eq!((f.frame_len(), f.stride()), (32 * 24 * 3, 96));
    cam.set_light(Some(LedColour::Green));
    assert_eq!(cam.read(&mut buf).unwrap().frame_number, 0);
    assert_eq!(cam.read(&mut buf).unwrap().frame_number, 1);
    assert!(matches!(
        cam.read(&mut buf[..5]),
        Err(FrameReadError::BufferTooSmall { .. })
    ));
    let led = detector(32, 24).detect(&buf, 32, 24, 96).unwrap().unwrap();
    assert_eq!(led.colour, LedColour::Green);
    cam.close();
    assert_eq!(cam.read(&mut buf), Err(FrameReadError::NotOpen));
    assert!(SyntheticBoxCamera::new(0, 10).open().is_err());
}

#[test]
fn colour_names_round_trip() {
    for c in LedColour::ALL {
        assert_eq!(LedColour::from_name(c.name()), Some(c));
    }
    assert_eq!(LedColour::from_name("purple"), None);
}

proptest! {
    #[test]
    fn any_size_renders_and_detects_without_panic(w in 1u32..200, h in 1u32..200, c in 0usize..6) {
        let scene = BoxScene::for_size(w, h);
        prop_assert!(scene.led_region().fits(w, h));
        let mut frame = vec![0u8; scene.frame_len()];
        let light = LedColour::ALL.get(c).copied();
        render_scene(&scene, light, &mut frame).unwrap();
        let d = LedDetector::new(LedDetectorConfig::for_region(scene.led_region())).unwrap();
        let got = d.detect(&frame, w, h, w as usize * 3).unwrap();
        if w >= 24 && h >= 24 {
            prop_assert_eq!(got.map(|l| l.colour), light);
        }
    }
}

#[test]
fn default_layout_for_320_by_240_is_the_documented_one() {
    // docs/runtime.md, "World emissions".
    let r = BoxScene::for_size(320, 240).led_region();
    assert_eq!((r.x, r.y, r.w, r.h), (204, 88, 40, 40));
}
