//! `Core::step`, the core's one hot function: with one sample of each
//! sensor waiting (a mocap frame, camera detections, a sound level: drained,
//! perceived, the learner advanced) and with nothing waiting (the tick),
//! polling subscribers, on real iceoryx2 topics in a private prefix. The
//! sensors' three publishes are outside the timed step.
//!
//! After the criterion groups, a side-by-side pass measures both in the same
//! run and prints the loaded step as a ratio to the empty one.

// criterion's macros generate undocumented public items.
#![allow(missing_docs)]

use std::time::Instant;

use criterion::{criterion_group, Criterion};
use sge_core::{Core, CoreOptions, Inputs};
use sge_ipc::{topic, Publisher, TestPrefix};
use sge_types::{CameraDetections, Detection, FixedStr, MocapFrame, RigidBody, SoundLevel};

struct Rig {
    inputs: Inputs,
    core: Core,
    mocap: Publisher<MocapFrame>,
    dets: Publisher<CameraDetections>,
    sound: Publisher<SoundLevel>,
    frame: MocapFrame,
    detections: CameraDetections,
    now: u64,
    // Last: the prefix's files are removed after the ports are gone.
    _prefix: TestPrefix,
}

impl Rig {
    fn new() -> Self {
        let prefix = TestPrefix::new();
        let node = sge_ipc::node("sge-core-bench", prefix.config()).expect("node");
        let inputs = Inputs::create_polling(&node).expect("inputs");
        let core = Core::new(&node, CoreOptions::paper_box().expect("box")).expect("core");
        let mut frame = MocapFrame::new(1);
        for (name, x, y) in [
            ("button", -200.0, 0.0),
            ("switch", -70.0, 0.0),
            ("slider", 30.0, 0.0),
            ("lid", 0.0, 150.0),
        ] {
            let name = FixedStr::new(name).expect("name");
            frame
                .try_push(RigidBody::new(
                    name,
                    [x, y, 30.0],
                    [0.0, 0.0, 0.0, 1.0],
                    [0.0; 3],
                ))
                .expect("capacity");
        }
        let mut detections = CameraDetections::new(1);
        detections
            .try_push(Detection {
                label: FixedStr::new("led").expect("label"),
                class_value: FixedStr::new("white").expect("colour"),
                confidence: 0.9,
                ..Detection::EMPTY
            })
            .expect("capacity");
        let mut rig = Self {
            mocap: Publisher::create(&node, &topic::MOCAP_FRAME, 1).expect("mocap"),
            dets: Publisher::create(&node, &topic::CAMERA_DETECTIONS, 2).expect("dets"),
            sound: Publisher::create(&node, &topic::SIM_SOUND, 3).expect("sound"),
            _prefix: prefix,
            inputs,
            core,
            frame,
            detections,
            now: sge_ipc::now_ns(),
        };
        // Warm-up: 5 simulated seconds at 100 Hz.
        for _ in 0..500 {
            rig.publish();
            rig.step();
        }
        rig
    }

    fn publish(&mut self) {
        self.now += 10_000_000;
        let now = self.now;
        let _ = self.mocap.send_copy(self.frame, now);
        let _ = self.dets.send_copy(self.detections, now);
        let _ = self
            .sound
            .send_copy(SoundLevel::new(-90.0, false, now), now);
    }

    fn step(&mut self) {
        self.core.step(&self.inputs, self.now);
    }

    fn tick(&mut self) {
        self.now += 1_000_000;
        self.core.step(&self.inputs, self.now);
    }
}

fn bench(c: &mut Criterion) {
    let mut rig = Rig::new();
    c.bench_function("core_step/one_sample_each", |b| {
        // Only the step is timed; the three publishes before it are not.
        b.iter_custom(|iters| {
            let mut total = std::time::Duration::ZERO;
            for _ in 0..iters {
                rig.publish();
                let t = Instant::now();
                rig.step();
                total += t.elapsed();
            }
            total
        })
    });
    c.bench_function("core_step/nothing_waiting", |b| b.iter(|| rig.tick()));
}

criterion_group!(benches, bench);

fn side_by_side() {
    let mut rig = Rig::new();
    let n = 20_000u32;
    let mut loaded = 0u128;
    for _ in 0..n {
        rig.publish();
        let t = Instant::now();
        rig.step();
        loaded += t.elapsed().as_nanos();
    }
    let t = Instant::now();
    for _ in 0..n {
        rig.tick();
    }
    let empty = t.elapsed().as_nanos() as f64 / f64::from(n);
    let loaded = loaded as f64 / f64::from(n);
    println!("\nCore::step, this run:");
    println!("{:>28} {empty:>9.1} ns  1.00×", "nothing waiting");
    println!(
        "{:>28} {loaded:>9.1} ns  {:.2}×",
        "one sample of each sensor",
        loaded / empty
    );
}

fn main() {
    benches();
    criterion::Criterion::default()
        .configure_from_args()
        .final_summary();
    side_by_side();
}
