use sge_learner::PerceptReading;
use sge_types::{CameraDetections, Detection, FixedStr, MocapFrame, RigidBody, SoundLevel};

use super::*;

fn body(name: &str, t: [f64; 3], r: [f64; 3]) -> RigidBody {
    RigidBody::new(FixedStr::new(name).unwrap(), t, [0.0, 0.0, 0.0, 1.0], r)
}

fn paper() -> Perception {
    Perception::puzzle_box().unwrap()
}

fn value_of<'a>(r: &[PerceptReading<'a>], source: &str, percept: &str) -> Option<(&'a str, f32)> {
    r.iter()
        .find(|x| x.source == source && x.percept == percept)
        .map(|x| (x.value, x.match_value))
}

fn frame(bodies: &[RigidBody]) -> MocapFrame {
    let mut f = MocapFrame::new(1);
    for b in bodies {
        f.try_push(*b).unwrap();
    }
    f
}

#[test]
fn shipped_file_is_valid_and_names_the_paper_box_objects() {
    let p = paper();
    let spec = sge_hal::puzzle_box::BoxSpec::paper();
    let mut names: Vec<&str> = p.object_names().collect();
    let mut box_names: Vec<&str> = spec.objects().iter().map(|o| o.name.as_str()).collect();
    names.sort_unstable();
    box_names.sort_unstable();
    assert_eq!(names, box_names);
    assert_eq!(p.hold_ns(), 500_000_000);
}

#[test]
fn classifier_thresholds_and_match_values() {
    // R1.1: the match value falls from 1.0 to 0.5 at the threshold.
    let p = paper();
    let slider = &p.objects[2].classifiers[0];
    assert_eq!(slider.classify(-30.0), ("left", 1.0));
    assert_eq!(slider.classify(30.0), ("right", 1.0));
    assert_eq!(slider.classify(-10.0), ("left", 1.0));
    assert_eq!(slider.classify(-5.0), ("left", 0.75));
    assert_eq!(slider.classify(0.0), ("right", 0.5));
    assert_eq!(slider.classify(-0.0001).0, "left");
    let lid = &p.objects[4].classifiers[0];
    assert_eq!(lid.classify(1.2), ("open", 1.0));
    assert_eq!(lid.classify(0.0), ("closed", 1.0));
    assert_eq!(lid.classify(0.45), ("closed", 0.75));
}

#[test]
fn three_bins_use_the_nearer_edge() {
    let p = Perception::from_toml_str(
        r#"format = 1
        [[objects]]
        name = "dial"
        body = "dial"
        [[objects.classifiers]]
        percept = "level"
        axis = "rz"
        margin = 1.0
        bins = [{ below = 0.0, value = "low" }, { below = 2.0, value = "mid" }, { value = "high" }]
        "#,
    )
    .unwrap();
    let c = &p.objects[0].classifiers[0];
    assert_eq!(c.classify(1.0), ("mid", 1.0));
    assert_eq!(c.classify(0.25), ("mid", 0.625));
    assert_eq!(c.classify(1.75), ("mid", 0.625));
    assert_eq!(c.classify(5.0), ("high", 1.0));
    assert_eq!(c.classify(-0.5), ("low", 0.75));
}

#[test]
fn paper_box_observations_become_the_box_percepts() {
    let p = paper();
    let mut obs = Observations::default();
    obs.set_mocap(
        &frame(&[
            body("button", [-200.0, 0.0, 20.0], [0.0; 3]),
            body("switch", [-130.0, 0.0, 30.0], [0.0; 3]),
            body("slider", [30.0, 0.0, 30.0], [0.0; 3]),
            body("lid", [0.0, 150.0, 100.0], [1.2, 0.0, 0.0]),
        ]),
        100,
        90,
    );
    let mut dets = CameraDetections::new(1);
    dets.try_push(Detection {
        label: FixedStr::new("led").unwrap(),
        class_value: FixedStr::new("blue").unwrap(),
        confidence: 0.8,
        ..Detection::EMPTY
    })
    .unwrap();
    obs.set_detections(&dets, 100, 95);
    obs.set_sound(&SoundLevel::new(-20.0, true, 1), 100, 99);
    let mut r = Vec::new();
    let mut stats = PerceptionStats::default();
    p.readings(&obs, 200, &mut r, &mut stats);
    assert_eq!(stats.skipped(), 0, "{stats:?}");
    assert_eq!(value_of(&r, "switch", "position"), Some(("left", 1.0)));
    assert_eq!(value_of(&r, "slider", "position"), Some(("right", 1.0)));
    assert_eq!(value_of(&r, "lid", "state"), Some(("open", 1.0)));
    assert_eq!(value_of(&r, "light", "color"), Some(("blue", 0.8)));
    assert_eq!(value_of(&r, "speaker", "sound"), Some(("playing", 1.0)));
    assert_eq!(value_of(&r, "button", "type"), Some(("button", 1.0)));
    // Fixed locations stay put; the lid is located by its body.
    let loc = |s: &str| r.iter().find(|x| x.source == s).unwrap().location_mm;
    assert_eq!(loc("button"), Some([-200.0, 0.0, 30.0]));
    assert_eq!(loc("switch"), Some([-100.0, 0.0, 30.0]));
    assert_eq!(loc("lid"), Some([0.0, 150.0, 100.0]));
    assert_eq!(obs.newest_born_ns(), 99);

    drop(r);

    // Silence.
    obs.set_sound(&SoundLevel::new(-90.0, false, 2), 300, 300);
    let mut r = Vec::new();
    p.readings(&obs, 300, &mut r, &mut stats);
    assert_eq!(value_of(&r, "speaker", "sound"), Some(("silent", 1.0)));
}

#[test]
fn invalid_input_is_skipped_and_counted() {
    let p = paper();
    let mut obs = Observations::default();
    let mut occluded = body("switch", [-130.0, 0.0, 30.0], [0.0; 3]);
    occluded.valid = 0;
    let mut bad_name = body("x", [0.0; 3], [0.0; 3]);
    bad_name.name.bytes[0] = 0xff;
    obs.set_mocap(
        &frame(&[
            occluded,
            body("slider", [f64::NAN, 0.0, 30.0], [0.0; 3]),
            body("lid", [0.0, 150.0, 100.0], [f64::INFINITY, 0.0, 0.0]),
            bad_name,
        ]),
        100,
        100,
    );
    let mut dets = CameraDetections::new(1);
    let mut garbage = Detection {
        label: FixedStr::new("led").unwrap(),
        class_value: FixedStr::new("blue").unwrap(),
        confidence: f32::NAN,
        ..Detection::EMPTY
    };
    dets.try_push(garbage).unwrap();
    garbage.confidence = 0.9;
    garbage.class_value.bytes[0] = 0xc3; // truncated UTF-8
    garbage.class_value.bytes[1] = 0;
    dets.try_push(garbage).unwrap();
    obs.set_detections(&dets, 100, 100);
    obs.set_sound(&SoundLevel::new(f32::NAN, true, 1), 100, 100);
    let mut r = Vec::new();
    let mut stats = PerceptionStats::default();
    p.readings(&obs, 100, &mut r, &mut stats);
    assert_eq!(stats.invalid_bodies, 3);
    assert_eq!(stats.bad_body_names, 1);
    assert_eq!(stats.invalid_detections, 2);
    assert_eq!(stats.invalid_sound, 1);
    // Nothing of those objects is seen: their beliefs will go stale.
    for o in ["switch", "slider", "lid", "light", "speaker", "button"] {
        assert!(r.iter().all(|x| x.source != o), "{o}");
    }
}

#[test]
fn old_samples_are_not_used_after_hold() {
    let p = paper();
    let mut obs = Observations::default();
    obs.set_mocap(
        &frame(&[body("lid", [0.0, 150.0, 100.0], [0.0; 3])]),
        1_000,
        1_000,
    );
    let mut r = Vec::new();
    let mut stats = PerceptionStats::default();
    p.readings(&obs, 1_000 + p.hold_ns(), &mut r, &mut stats);
    assert!(value_of(&r, "lid", "state").is_some());
    r.clear();
    p.readings(&obs, 1_001 + p.hold_ns(), &mut r, &mut stats);
    assert!(r.is_empty());
}

#[test]
fn bad_files_are_refused() {
    let cases = [
        ("format = 2", "format"),
        ("format = 1\nbogus = 1", "unknown"),
        (
            "format = 1\n[[objects]]\nname = \"a\"\nclassifiers = [{ percept = \"p\", axis = \"tx\", margin = 1.0, bins = [{ value = \"v\" }] }]",
            "need a body",
        ),
        (
            "format = 1\n[[objects]]\nname = \"a\"\nbody = \"a\"\nclassifiers = [{ percept = \"p\", axis = \"tx\", margin = 0.0, bins = [{ value = \"v\" }] }]",
            "margin",
        ),
        (
            "format = 1\n[[objects]]\nname = \"a\"\nbody = \"a\"\nclassifiers = [{ percept = \"p\", axis = \"tx\", margin = 1.0, bins = [{ below = 1.0, value = \"v\" }] }]",
            "last bin",
        ),
        (
            "format = 1\n[[objects]]\nname = \"a\"\nbody = \"a\"\nclassifiers = [{ percept = \"p\", axis = \"tx\", margin = 1.0, bins = [{ below = 1.0, value = \"v\" }, { below = 0.5, value = \"w\" }, { value = \"x\" }] }]",
            "increasing",
        ),
        (
            "format = 1\n[[objects]]\nname = \"a\"\n[[objects]]\nname = \"a\"",
            "twice",
        ),
        (
            "format = 1\n[[objects]]\nname = \"a\"\npercepts = { type = \"a-very-long-value-indeed\" }",
            "bytes",
        ),
    ];
    for (text, what) in cases {
        let e = Perception::from_toml_str(text).unwrap_err().to_string();
        assert!(e.contains(what), "{text:?}: {e}");
    }
}

#[test]
fn recycled_buffers_keep_their_capacity() {
    let p = paper();
    let obs = Observations::default();
    let mut buf: Vec<PerceptReading<'static>> = Vec::with_capacity(64);
    let cap = buf.capacity();
    let mut stats = PerceptionStats::default();
    for _ in 0..3 {
        let mut b = recycle(std::mem::take(&mut buf));
        p.readings(&obs, 0, &mut b, &mut stats);
        buf = recycle(b);
        assert_eq!(buf.capacity(), cap);
    }
}

#[test]
fn hold_ms_zero_is_refused_at_load() {
    // Defect 8: `hold_ms = 0` made every observation stale at once (no
    // belief ever fresh) and was accepted silently.
    let e = Perception::from_toml_str("format = 1\nhold_ms = 0\n").unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, PerceptionLoadError::Invalid(_)), "{msg}");
    assert!(msg.contains("hold_ms"), "{msg}");
    assert!(Perception::from_toml_str("format = 1\nhold_ms = 1\n").is_ok());
}

#[test]
fn an_object_whose_body_never_arrives_is_counted_once() {
    // Defect 8: a configured object whose mocap body is never seen was
    // silent; after BODY_MISSING_FRAMES readings with a fresh frame
    // without it, it is counted (and warned) once.
    let p = Perception::from_toml_str(
        r#"format = 1
        [[objects]]
        name = "button"
        body = "button"
        [[objects]]
        name = "ghost"
        body = "ghost"
        "#,
    )
    .unwrap();
    let mut obs = Observations::default();
    obs.set_mocap(&frame(&[body("button", [0.0; 3], [0.0; 3])]), 1, 1);
    let mut stats = PerceptionStats::default();
    let mut r = Vec::new();
    for _ in 0..BODY_MISSING_FRAMES - 1 {
        r.clear();
        p.readings(&obs, 2, &mut r, &mut stats);
    }
    assert_eq!(stats.bodies_never_seen, 0, "not yet: only the first frames");
    for _ in 0..3 * BODY_MISSING_FRAMES {
        r.clear();
        p.readings(&obs, 2, &mut r, &mut stats);
    }
    assert_eq!(
        stats.bodies_never_seen, 1,
        "the ghost, once; not the button"
    );
    // No mocap at all is the supervisor's liveness, not a missing body.
    let mut stats = PerceptionStats::default();
    for _ in 0..3 * BODY_MISSING_FRAMES {
        p.readings(&Observations::default(), 2, &mut Vec::new(), &mut stats);
    }
    assert_eq!(stats.bodies_never_seen, 0);
}
