//! What the core's in-process tests share: the fake world's view of the
//! paper puzzle box (mocap bodies, the LED detection, the sound level, as
//! docs/runtime.md "World emissions" specifies), fast learner timing, and
//! the core loop on its own thread.

#![allow(dead_code)] // each test file uses its own part

use std::thread;
use std::time::Duration;

use sge_core::{run, CoreOptions, CoreSummary, LoopOptions};
use sge_hal::puzzle_box::PuzzleBox;
use sge_ipc::Stop;
use sge_learner::LearnerConfig;
use sge_types::{CameraDetections, Detection, FixedStr, MocapFrame, RigidBody, SoundLevel};

/// A test's result: any error fails it with its message.
pub type TestResult = Result<(), Box<dyn std::error::Error>>;

/// Fast learner timing so a test sees several actions in a few seconds.
pub fn fast_config() -> LearnerConfig {
    LearnerConfig {
        action_seconds: 0.3,
        ready_pause_s: 0.05,
        ..LearnerConfig::default()
    }
}

/// Starts the core loop (WaitSet, 10 ms tick) on its own thread and node.
pub fn start_core(
    cfg: &iceoryx2::config::Config,
    node_name: &'static str,
    opts: CoreOptions,
    stop: Stop,
) -> thread::JoinHandle<CoreSummary> {
    let cfg = cfg.clone();
    thread::spawn(move || {
        let node = sge_ipc::node(node_name, &cfg).expect("node");
        let loop_opts = LoopOptions {
            spin: false,
            tick: Duration::from_millis(10),
        };
        run(&node, opts, loop_opts, &stop).expect("core runs")
    })
}

/// One rigid body at `t` mm, rotated `rx` rad about x.
pub fn body(name: &str, t: [f64; 3], rx: f64) -> RigidBody {
    RigidBody::new(
        FixedStr::new(name).expect("name"),
        t,
        [0.0, 0.0, 0.0, 1.0],
        [rx, 0.0, 0.0],
    )
}

/// The box's parts as the Vicon sees them.
pub fn mocap(b: &PuzzleBox, n: u32) -> MocapFrame {
    let knob = |var: &str, home: f64| match b.value(var) {
        Some("left") => home - 30.0,
        _ => home + 30.0,
    };
    let lid = if b.value("lid") == Some("open") {
        1.2
    } else {
        0.0
    };
    let mut f = MocapFrame::new(n);
    for rb in [
        body("button", [-200.0, 0.0, 30.0], 0.0),
        body("switch", [knob("switch", -100.0), 0.0, 30.0], 0.0),
        body("slider", [knob("slider", 0.0), 0.0, 30.0], 0.0),
        body("lid", [0.0, 150.0, 100.0], lid),
    ] {
        f.try_push(rb).expect("capacity");
    }
    f
}

/// The LED's colour as the camera's detector reports it.
pub fn detections(b: &PuzzleBox, n: u64) -> CameraDetections {
    let mut d = CameraDetections::new(n);
    d.try_push(Detection {
        label: FixedStr::new("led").expect("label"),
        class_value: FixedStr::new(b.value("light").unwrap_or("white")).expect("colour"),
        confidence: 0.9,
        ..Detection::EMPTY
    })
    .expect("capacity");
    d
}

/// The box's sound as the simulator's microphone level.
pub fn sound(b: &PuzzleBox) -> SoundLevel {
    let playing = b.value("sound") == Some("playing");
    SoundLevel::new(
        if playing { -20.0 } else { -90.0 },
        playing,
        sge_ipc::now_ns(),
    )
}
