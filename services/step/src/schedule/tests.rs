use super::*;
use sge_types::{FixedStr, MotorState, RigidBody};

/// A scripted world: a mocap frame every step, the lid toggling with every
/// completed action.
#[derive(Default)]
struct World {
    frame_seq: u64,
    lid_open: bool,
    statuses: Vec<MotorStatus>,
}

impl Feed for World {
    fn mocap(&mut self, f: &mut dyn FnMut(&SampleHeader, &MocapFrame)) {
        let mut frame = MocapFrame::new(self.frame_seq as u32);
        for (name, x) in [
            ("button", -200.0),
            ("switch", -70.0),
            ("slider", 30.0),
            ("lid", 0.0),
        ] {
            let z = if name == "lid" && self.lid_open {
                90.0
            } else {
                30.0
            };
            let y = if name == "lid" { 150.0 } else { 0.0 };
            let body = RigidBody::new(
                FixedStr::new(name).unwrap(),
                [x, y, z],
                [0.0, 0.0, 0.0, 1.0],
                [0.0; 3],
            );
            frame.try_push(body).unwrap();
        }
        let h = SampleHeader::new(self.frame_seq, 10 + self.frame_seq, 20 + self.frame_seq, 0);
        self.frame_seq += 1;
        f(&h, &frame);
    }
    fn detections(&mut self, _: &mut dyn FnMut(&SampleHeader, &CameraDetections)) {}
    fn sound(&mut self, _: &mut dyn FnMut(&SampleHeader, &SoundLevel)) {}
    fn utterances(&mut self, _: &mut dyn FnMut(&SampleHeader, &Utterance)) {}
    fn statuses(&mut self, f: &mut dyn FnMut(&SampleHeader, &MotorStatus)) {
        for (i, s) in std::mem::take(&mut self.statuses).iter().enumerate() {
            f(&SampleHeader::new(i as u64, 1, 2, 0), s);
        }
    }
}

/// The commands sent, with the step that sent them.
#[derive(Default)]
struct Sent(Vec<(u64, MotorCommand)>, u64);

impl CommandSink for Sent {
    fn send(&mut self, c: &MotorCommand, _: u64) -> bool {
        self.0.push((self.1, *c));
        true
    }
}

/// Runs `steps` steps of 33 ms, the motor completing each command 3 steps
/// after it was sent; returns every step record and the tasks.
fn run(opts: ScheduleOptions, steps: u64) -> (Vec<CoreStep>, Vec<TaskSummary>) {
    let mut s = Schedule::new(opts, 5_000_000_000).unwrap();
    let mut w = World::default();
    let mut sent = Sent::default();
    let mut trace = Vec::new();
    for k in 0..steps {
        sent.1 = k;
        if let Some((at, c)) = sent.0.first().copied() {
            if k >= at + 3 {
                sent.0.remove(0);
                w.lid_open = !w.lid_open;
                let mut st = MotorStatus::EMPTY;
                st.command_seq = c.command_seq;
                st.state = MotorState::Completed.into();
                w.statuses.push(st);
            }
        }
        s.step(5_000_000_000 + (k + 1) * 33_000_000, &mut w, &mut sent);
        trace.push(*s.trace());
    }
    (trace, s.task_summaries())
}

fn opts() -> ScheduleOptions {
    ScheduleOptions::paper_box(Perception::puzzle_box().unwrap())
}

#[test]
fn the_same_inputs_make_the_same_steps_and_tasks() {
    let (a, ta) = run(opts(), 300);
    let (b, tb) = run(opts(), 300);
    assert_eq!(a, b);
    assert_eq!(ta.len(), tb.len());
    assert!(ta.iter().zip(&tb).all(|(x, y)| x.digest == y.digest));
    // Every step consumed the one mocap frame it was given, counted.
    assert!(a.iter().all(|s| s.inputs[input::MOCAP].count == 1));
    assert!(a.iter().any(|s| s.inputs[input::STATUS].count == 1));
}

#[test]
fn another_learning_rate_changes_the_digest() {
    let (a, _) = run(opts(), 300);
    let mut o = opts();
    o.learner_config.alpha *= 0.5;
    let (b, _) = run(o, 300);
    assert_ne!(a[0].config_digest, b[0].config_digest);
    assert!(
        a.last().unwrap().task_count > 0,
        "the scripted world teaches tasks"
    );
    assert_ne!(
        a.last().unwrap().tasks_digest,
        b.last().unwrap().tasks_digest
    );
}
