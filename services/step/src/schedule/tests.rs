use super::*;
use sge_types::{FixedStr, MotorState, RejectReason, RigidBody};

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

/// Runs `steps` steps of 10 ms against a motor that refuses every command
/// at once (a failing device); returns the times (ns) of the sends.
fn against_a_refusing_motor(opts: ScheduleOptions, steps: u64) -> (Vec<u64>, ScheduleCounters) {
    let start = 5_000_000_000;
    let mut s = Schedule::new(opts, start).unwrap();
    let mut w = World::default();
    let mut sent = Sent::default();
    let mut times = Vec::new();
    for k in 0..steps {
        let now = start + (k + 1) * 10_000_000;
        sent.1 = now;
        for (_, c) in sent.0.drain(..) {
            times.push(now);
            w.statuses.push(MotorStatus {
                command_seq: c.command_seq,
                state: MotorState::Rejected.into(),
                reject_reason: RejectReason::UnknownAction.into(),
                ..MotorStatus::EMPTY
            });
        }
        s.step(now, &mut w, &mut sent);
    }
    (times, *s.counters())
}

/// A device that refuses every command is not stormed: the core backs off
/// after each failure, never sends more than the ceiling in any second, and
/// over 60 s sends a handful of commands, not thousands.
#[test]
fn a_refusing_device_gets_backed_off_commands_not_a_storm() {
    let (times, c) = against_a_refusing_motor(opts(), 6_000);
    assert!(c.actions_failed >= 5, "{c:?}");
    let ceiling = sge_types::motor::MAX_COMMANDS_PER_SECOND as usize;
    for (i, t) in times.iter().enumerate() {
        let in_window = times[i..]
            .iter()
            .take_while(|&&u| u - t < 1_000_000_000)
            .count();
        assert!(
            in_window <= ceiling,
            "{in_window} commands within 1 s at {t}"
        );
    }
    // 0.2, 0.4, 0.8, 1.6, 3.2 s, then 5 s apart: about 15 in a minute.
    assert!(
        times.len() <= 20,
        "{} commands in 60 s: {times:?}",
        times.len()
    );
    let gaps: Vec<u64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(
        gaps.iter()
            .rev()
            .take(3)
            .all(|&g| g >= command::FAIL_BACKOFF_MAX_NS),
        "{gaps:?}"
    );
    assert_eq!(c.longest_failure_streak, c.actions_failed);
    assert!(c.commands_backed_off > 0, "{c:?}");
}

/// Statuses of another run (another graph's motor, a mock) are never the
/// answer to this core's command: counted apart, the command stays pending.
#[test]
fn statuses_of_another_run_are_not_our_answers() {
    let mut o = opts();
    o.run_id = 42;
    let start = 5_000_000_000;
    let mut s = Schedule::new(o, start).unwrap();
    let mut w = World::default();
    let mut sent = Sent::default();
    s.step(start + 10_000_000, &mut w, &mut sent);
    let (_, c) = sent.0[0];
    // The motor of run 0 (a mock) says it completed: not ours.
    w.statuses.push(MotorStatus {
        command_seq: c.command_seq,
        state: MotorState::Completed.into(),
        command_run_id: 42,
        ..MotorStatus::EMPTY
    });
    s.step(start + 20_000_000, &mut w, &mut sent);
    assert_eq!(s.counters().other_run_statuses, 1);
    assert_eq!(s.pending_command(), Some(c.command_seq));
}
