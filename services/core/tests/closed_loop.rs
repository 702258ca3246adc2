//! The core's loop in-process against a fake world and a fake motor over real
//! iceoryx2 topics (a private prefix per test, files removed afterwards).
//!
//! The fake world is the paper puzzle box simulator (`sge_hal::puzzle_box`)
//! emitting what docs/runtime.md "World emissions" specifies: mocap bodies,
//! the LED detection and the sound level. The fake motor answers every
//! command `Accepted`, `Executing`, then applies the action to the box and
//! answers `Completed` (or `Rejected`, when a test wants that).

// The test drives fake devices from polling loops; the core itself may not
// sleep (services/core/clippy.toml).
#![allow(clippy::disallowed_methods)]

use std::path::PathBuf;
use std::thread;
use std::time::{Duration, Instant};

use sge_core::{run, CoreOptions, LoopOptions};
use sge_hal::puzzle_box::{BoxSpec, PuzzleBox};
use sge_ipc::{topic, Publisher, Stop, Subscriber, TestPrefix};
use sge_types::{
    BeliefState, CameraDetections, FaceCue, Heartbeat, LearnerEvent, LearnerEventKind, MocapFrame,
    MotorCommand, MotorState, MotorStatus, RejectReason, ScaffoldAct, ScaffoldKind, SoundLevel,
    Utterance,
};

mod common;
use common::{detections, fast_config, mocap, sound, start_core, TestResult};

fn options(checkpoint: Option<PathBuf>) -> CoreOptions {
    let mut o = CoreOptions::paper_box().expect("shipped perception");
    o.learner_config = fast_config();
    o.checkpoint = checkpoint;
    o.settle = Duration::from_millis(40);
    o
}

fn status(c: &MotorCommand, state: MotorState, reason: RejectReason) -> MotorStatus {
    MotorStatus {
        command_seq: c.command_seq,
        started_at_ns: c.issued_at_ns,
        finished_at_ns: sge_ipc::now_ns(),
        state: state.into(),
        reject_reason: reason.into(),
        action: c.action,
        ..MotorStatus::EMPTY
    }
}

/// The fake world and motor, on the test's own node.
struct Rig {
    puzzle: PuzzleBox,
    mocap: Publisher<MocapFrame>,
    dets: Publisher<CameraDetections>,
    sound: Publisher<SoundLevel>,
    status: Publisher<MotorStatus>,
    utterance: Publisher<Utterance>,
    commands: Subscriber<MotorCommand>,
    events: Subscriber<LearnerEvent>,
    beliefs: Subscriber<BeliefState>,
    cues: Subscriber<FaceCue>,
    heartbeats: Subscriber<Heartbeat>,
    frame: u32,
    seen_commands: Vec<MotorCommand>,
    tasks_created: usize,
    events_seen: usize,
    belief_states: usize,
    cues_seen: usize,
    beats: Vec<Heartbeat>,
    last_belief: Option<BeliefState>,
}

impl Rig {
    fn new(node: &sge_ipc::IpcNode) -> Result<Self, Box<dyn std::error::Error>> {
        Ok(Self {
            puzzle: PuzzleBox::new(BoxSpec::paper()),
            mocap: Publisher::create(node, &topic::MOCAP_FRAME, 9)?,
            dets: Publisher::create(node, &topic::CAMERA_DETECTIONS, 9)?,
            sound: Publisher::create(node, &topic::SIM_SOUND, 9)?,
            status: Publisher::create(node, &topic::MOTOR_STATUS, 9)?,
            utterance: Publisher::create(node, &topic::SPEECH_UTTERANCE, 9)?,
            commands: Subscriber::create(node, &topic::MOTOR_COMMAND)?,
            events: Subscriber::create(node, &topic::LEARNER_EVENT)?,
            beliefs: Subscriber::create(node, &topic::BELIEF_STATE)?,
            cues: Subscriber::create(node, &topic::FACE_CUE)?,
            heartbeats: Subscriber::create(node, &topic::CORE_HEARTBEAT)?,
            frame: 0,
            seen_commands: Vec::new(),
            tasks_created: 0,
            events_seen: 0,
            belief_states: 0,
            cues_seen: 0,
            beats: Vec::new(),
            last_belief: None,
        })
    }

    /// Publishes the sensors' view of the box.
    fn emit(&mut self) -> TestResult {
        self.frame += 1;
        let now = sge_ipc::now_ns();
        self.mocap.send_copy(mocap(&self.puzzle, self.frame), now)?;
        self.dets
            .send_copy(detections(&self.puzzle, u64::from(self.frame)), now)?;
        self.sound.send_copy(sound(&self.puzzle), now)?;
        Ok(())
    }

    /// New commands since the last call.
    fn new_commands(&mut self) -> Result<Vec<MotorCommand>, Box<dyn std::error::Error>> {
        let mut out = Vec::new();
        self.commands.drain(|_, c| out.push(*c))?;
        self.seen_commands.extend(out.iter().copied());
        Ok(out)
    }

    /// Executes a command on the box and reports Accepted, Executing,
    /// Completed, publishing the new state before `Completed`.
    fn execute(&mut self, c: &MotorCommand) -> TestResult {
        self.status
            .send_copy(status(c, MotorState::Accepted, RejectReason::None), 1)?;
        self.status
            .send_copy(status(c, MotorState::Executing, RejectReason::None), 1)?;
        self.puzzle.apply(c.action.as_str())?;
        self.emit()?;
        self.status
            .send_copy(status(c, MotorState::Completed, RejectReason::None), 1)?;
        Ok(())
    }

    fn watch(&mut self) -> TestResult {
        let (mut created, mut n) = (0, 0);
        self.events.drain(|_, e| {
            n += 1;
            if e.kind() == Ok(LearnerEventKind::TaskCreated) {
                created += 1;
            }
        })?;
        self.tasks_created += created;
        self.events_seen += n;
        let mut last = None;
        let mut b = 0;
        self.beliefs.drain(|_, s| {
            b += 1;
            last = Some(*s);
        })?;
        self.belief_states += b;
        if last.is_some() {
            self.last_belief = last;
        }
        let mut c = 0;
        self.cues.drain(|_, cue| {
            assert!(cue.cue().is_ok());
            c += 1;
        })?;
        self.cues_seen += c;
        let beats = &mut self.beats;
        self.heartbeats.drain(|_, h| beats.push(*h))?;
        Ok(())
    }
}

#[test]
fn core_decides_acts_learns_tasks_and_restores_them() -> TestResult {
    let t = TestPrefix::new();
    let dir = std::env::temp_dir().join(format!("sge-core-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let ckpt = dir.join("core.ckpt");
    let node = sge_ipc::node("sge-core-test-rig", t.config())?;
    let mut rig = Rig::new(&node)?;

    let stop = Stop::new();
    let core = start_core(
        t.config(),
        "sge-core-under-test",
        options(Some(ckpt.clone())),
        stop.clone(),
    );
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(40) {
        rig.emit()?;
        for c in rig.new_commands()? {
            // The command names a box action, targets its object and has
            // the documented deadline.
            let spec = BoxSpec::paper();
            let i = spec
                .action_index(c.action.as_str())
                .ok_or("unknown action commanded")?;
            assert_eq!(c.target_object.as_str(), spec.actions()[i].object);
            assert_eq!(c.duration_ns, 300_000_000);
            assert_eq!(c.deadline_ns, c.issued_at_ns + 2 * c.duration_ns);
            rig.execute(&c)?;
        }
        rig.watch()?;
        if rig.tasks_created >= 2 && rig.seen_commands.len() >= 4 && ckpt.exists() {
            break;
        }
        thread::sleep(Duration::from_millis(10));
    }
    stop.request();
    let summary = core.join().map_err(|_| "core thread panicked")?;
    rig.watch()?;

    assert!(
        rig.seen_commands.len() >= 4,
        "{} commands",
        rig.seen_commands.len()
    );
    for w in rig.seen_commands.windows(2) {
        assert!(w[1].command_seq > w[0].command_seq, "sequence increases");
    }
    assert!(
        rig.tasks_created >= 2,
        "{} tasks created",
        rig.tasks_created
    );
    assert!(summary.tasks >= 1);
    assert!(
        summary.counters.schedule.actions_completed >= 3,
        "{summary:?}"
    );
    assert_eq!(summary.counters.schedule.bad_statuses, 0);
    assert!(summary.counters.checkpoints_saved >= 1);
    assert!(rig.belief_states >= 1 && rig.cues_seen >= 1 && rig.events_seen >= 1);
    // The belief state shows the six objects of the box with their percepts.
    let b = rig.last_belief.ok_or("no belief state")?;
    assert_eq!(b.beliefs().iter().filter(|x| x.stale == 0).count(), 6);
    assert!(b
        .beliefs()
        .iter()
        .any(|x| x.percepts().iter().any(|p| p.name == "color")));
    // Heartbeats count up at about 10 Hz.
    assert!(rig.beats.len() >= 5, "{} heartbeats", rig.beats.len());
    for w in rig.beats.windows(2) {
        assert_eq!(w[1].sequence, w[0].sequence + 1);
    }

    // A restarted core restores every task from the checkpoint.
    let stop = Stop::new();
    stop.request();
    let again = start_core(
        t.config(),
        "sge-core-under-test",
        options(Some(ckpt.clone())),
        stop,
    )
    .join()
    .map_err(|_| "core thread panicked")?;
    assert_eq!(again.restored_tasks, summary.tasks);

    drop(rig);
    drop(node);
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}

#[test]
fn rejected_commands_and_garbage_samples_are_survived() -> TestResult {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-core-test-bad", t.config())?;
    let mut rig = Rig::new(&node)?;
    let stop = Stop::new();
    let core = start_core(
        t.config(),
        "sge-core-under-test",
        options(None),
        stop.clone(),
    );

    let started = Instant::now();
    let mut rejected = 0;
    let mut garbage_sent = false;
    while started.elapsed() < Duration::from_secs(20) && rejected < 3 {
        rig.emit()?;
        for c in rig.new_commands()? {
            rig.status.send_copy(
                status(&c, MotorState::Rejected, RejectReason::DeadlinePassed),
                1,
            )?;
            rejected += 1;
        }
        // Once the core is surely connected (it sent a command):
        if !garbage_sent && rejected >= 1 {
            // An unknown state byte, a status about nobody's command, an
            // unknown scaffold kind, invalid UTF-8, a NaN sound level.
            rig.status.send_copy(
                MotorStatus {
                    state: 99,
                    ..MotorStatus::EMPTY
                },
                1,
            )?;
            rig.status.send_copy(
                MotorStatus {
                    command_seq: 12,
                    state: MotorState::Completed.into(),
                    ..MotorStatus::EMPTY
                },
                1,
            )?;
            let mut u = Utterance {
                act: ScaffoldAct::new(ScaffoldKind::TaskLabel),
                ..Utterance::EMPTY
            };
            u.act.kind = 77;
            rig.utterance.send_copy(u, 1)?;
            let mut u = Utterance::EMPTY;
            u.text.bytes[0] = 0xfe;
            rig.utterance.send_copy(u, 1)?;
            rig.sound.send_copy(SoundLevel::new(f32::NAN, true, 1), 1)?;
            garbage_sent = true;
        }
        thread::sleep(Duration::from_millis(10));
    }
    stop.request();
    let summary = core.join().map_err(|_| "core thread panicked")?;
    assert!(rejected >= 2, "{rejected} commands");
    assert!(summary.counters.schedule.actions_failed >= 2, "{summary:?}");
    assert_eq!(summary.counters.schedule.actions_completed, 0);
    assert_eq!(summary.counters.schedule.bad_statuses, 1);
    assert!(summary.counters.schedule.foreign_statuses >= 1);
    assert_eq!(summary.counters.schedule.bad_utterances, 2);
    assert!(summary.perception.invalid_sound >= 1);
    Ok(())
}

#[test]
fn spin_mode_runs_the_same_loop() -> TestResult {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-core-test-spin", t.config())?;
    let mut rig = Rig::new(&node)?;
    let stop = Stop::new();
    let cfg = t.config().clone();
    let stop2 = stop.clone();
    let core = thread::spawn(move || {
        let node = sge_ipc::node("sge-core-spin", &cfg).expect("node");
        let loop_opts = LoopOptions {
            spin: true,
            tick: Duration::from_millis(10),
        };
        run(&node, options(None), loop_opts, &stop2).expect("core runs")
    });
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(20) && rig.seen_commands.is_empty() {
        rig.emit()?;
        for c in rig.new_commands()? {
            rig.execute(&c)?;
        }
        thread::sleep(Duration::from_millis(10));
    }
    thread::sleep(Duration::from_millis(200));
    rig.watch()?;
    stop.request();
    let summary = core.join().map_err(|_| "core thread panicked")?;
    assert!(!rig.seen_commands.is_empty());
    assert!(
        summary.counters.schedule.actions_completed >= 1,
        "{summary:?}"
    );
    assert!(!rig.beats.is_empty());
    Ok(())
}

/// Issue 23: a subscriber of `sge/belief/state` that joins late (`sge echo`)
/// gets the current belief state at the core's next step, not when the
/// state next changes.
#[test]
fn a_late_belief_subscriber_gets_the_current_state_at_the_next_step() -> TestResult {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-core-test-late", t.config())?;
    let inputs = sge_core::Inputs::create(&node)?;
    let mut core = sge_core::Core::new(&node, options(None))?;
    let early = Subscriber::create(&node, &topic::BELIEF_STATE)?;
    core.step(&inputs, sge_ipc::now_ns());
    let published = core.counters().belief_states;
    assert_eq!(
        early.drain(|_, _| {})?,
        1,
        "the first step publishes the state"
    );
    let late = Subscriber::create(&node, &topic::BELIEF_STATE)?;
    core.step(&inputs, sge_ipc::now_ns());
    assert_eq!(
        core.counters().belief_states,
        published,
        "the state did not change: nothing new was sent"
    );
    let mut seqs = Vec::new();
    late.drain(|h, _| seqs.push(h.sequence))?;
    assert_eq!(seqs, vec![0], "the late subscriber got the current state");
    assert_eq!(
        early.drain(|_, _| {})?,
        0,
        "the early one got nothing twice"
    );
    assert_eq!(core.counters().publish_errors, 0);
    Ok(())
}
