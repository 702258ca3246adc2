//! The core under faults, in-process over real iceoryx2 topics (a private
//! prefix per test): a motor busy with a dead core's command, a motor that
//! refuses `Busy`, a checkpoint folder that is missing for a while.
//!
//! Every wait is on a condition (a heartbeat count, a command seen, a file
//! written) with a generous timeout.

// The test drives fake devices from polling loops; the core itself may not
// sleep (services/core/clippy.toml).
#![allow(clippy::disallowed_methods)]

use std::path::PathBuf;
use std::time::{Duration, Instant};

use sge_core::CoreOptions;
use sge_hal::puzzle_box::{BoxSpec, PuzzleBox};
use sge_ipc::{topic, Publisher, Stop, Subscriber, TestPrefix};
use sge_learner::checkpoint::TaskCheckpoint;
use sge_types::{
    CameraDetections, Heartbeat, LearnerEvent, LearnerEventKind, MocapFrame, MotorCommand,
    MotorState, MotorStatus, RejectReason, SoundLevel,
};

mod common;
use common::{detections, fast_config, mocap, sound, start_core, TestResult};

const PATIENCE: Duration = Duration::from_secs(60);

fn options(checkpoint: Option<PathBuf>) -> CoreOptions {
    let mut o = CoreOptions::paper_box().expect("shipped perception");
    o.learner_config = fast_config();
    o.checkpoint = checkpoint;
    o.checkpoint_retry = sge_core::core::RetryPolicy {
        first: Duration::from_millis(20),
        max: Duration::from_millis(100),
        at_exit: 5,
    };
    o.settle = Duration::from_millis(40);
    o
}

/// The fake world's frame period: the rig waits this long at most for a
/// command before it emits again.
const TICK: Duration = Duration::from_millis(5);

struct Rig {
    puzzle: PuzzleBox,
    mocap: Publisher<MocapFrame>,
    dets: Publisher<CameraDetections>,
    sound: Publisher<SoundLevel>,
    status: Publisher<MotorStatus>,
    commands: Subscriber<MotorCommand>,
    events: Subscriber<LearnerEvent>,
    beats: Subscriber<Heartbeat>,
    frame: u32,
    heartbeats: usize,
    tasks_created: usize,
}

impl Rig {
    fn new(node: &sge_ipc::IpcNode) -> Result<Self, Box<dyn std::error::Error>> {
        Ok(Self {
            puzzle: PuzzleBox::new(BoxSpec::paper()),
            mocap: Publisher::create(node, &topic::MOCAP_FRAME, 9)?,
            dets: Publisher::create(node, &topic::CAMERA_DETECTIONS, 9)?,
            sound: Publisher::create(node, &topic::SIM_SOUND, 9)?,
            status: Publisher::create(node, &topic::MOTOR_STATUS, 9)?,
            commands: Subscriber::create(node, &topic::MOTOR_COMMAND)?,
            events: Subscriber::create(node, &topic::LEARNER_EVENT)?,
            beats: Subscriber::create(node, &topic::CORE_HEARTBEAT)?,
            frame: 0,
            heartbeats: 0,
            tasks_created: 0,
        })
    }

    fn emit(&mut self) -> TestResult {
        self.frame += 1;
        let now = sge_ipc::now_ns();
        self.mocap.send_copy(mocap(&self.puzzle, self.frame), now)?;
        self.dets
            .send_copy(detections(&self.puzzle, u64::from(self.frame)), now)?;
        self.sound.send_copy(sound(&self.puzzle), now)?;
        Ok(())
    }

    fn answer(&mut self, seq: u64, state: MotorState, reason: RejectReason) -> TestResult {
        self.status.send_copy(
            MotorStatus {
                command_seq: seq,
                finished_at_ns: sge_ipc::now_ns(),
                state: state.into(),
                reject_reason: reason.into(),
                ..MotorStatus::EMPTY
            },
            1,
        )?;
        Ok(())
    }

    fn execute(&mut self, c: &MotorCommand) -> TestResult {
        self.answer(c.command_seq, MotorState::Accepted, RejectReason::None)?;
        self.answer(c.command_seq, MotorState::Executing, RejectReason::None)?;
        self.puzzle.apply(c.action.as_str())?;
        self.emit()?;
        self.answer(c.command_seq, MotorState::Completed, RejectReason::None)
    }

    fn commands(&mut self) -> Result<Vec<MotorCommand>, Box<dyn std::error::Error>> {
        let mut out = Vec::new();
        self.commands.drain(|_, c| out.push(*c))?;
        let mut created = 0;
        self.events.drain(|_, e| {
            if e.kind() == Ok(LearnerEventKind::TaskCreated) {
                created += 1;
            }
        })?;
        self.tasks_created += created;
        self.heartbeats += self.beats.drain(|_, _| {})?;
        Ok(out)
    }
}

/// Defect 2: a motor that answers `Busy` (still executing a dead core's
/// command) for 1.5 s gets a few commands with backoff, not a storm, and
/// the learner is not told its action failed.
#[test]
fn busy_refusals_back_off_and_are_not_failed_actions() -> TestResult {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-core-faults-busy", t.config())?;
    let mut rig = Rig::new(&node)?;
    let stop = Stop::new();
    let core = start_core(
        t.config(),
        "sge-core-under-faults",
        options(None),
        stop.clone(),
    );
    let started = Instant::now();
    let mut busy_since: Option<Instant> = None;
    let (mut refused, mut executed) = (0, 0);
    while started.elapsed() < PATIENCE && executed < 2 {
        rig.emit()?;
        for c in rig.commands()? {
            let since = *busy_since.get_or_insert_with(Instant::now);
            if since.elapsed() < Duration::from_millis(1500) {
                rig.answer(c.command_seq, MotorState::Rejected, RejectReason::Busy)?;
                refused += 1;
            } else {
                rig.execute(&c)?;
                executed += 1;
            }
        }
        rig.commands.wait(TICK)?; // the core's next command, or the fake world's next frame
    }
    stop.request();
    let summary = core.join().map_err(|_| "core thread panicked")?;
    assert!(
        executed >= 2,
        "{executed} executed, {refused} refused: {summary:?}"
    );
    // 100, 200, 400, 800 ms: at most a handful of sends in 1.5 s (a storm
    // was thousands).
    assert!((2..=8).contains(&refused), "{refused} refused in 1.5 s");
    assert_eq!(summary.counters.schedule.busy_refusals, refused);
    assert_eq!(summary.counters.schedule.actions_failed, 0, "{summary:?}");
    assert!(
        summary.counters.schedule.actions_completed >= 1,
        "{summary:?}"
    );
    Ok(())
}

/// Defect 2: a core started while the motor executes another core's command
/// (the motor repeats `Executing` while it executes) holds its decision until
/// that command ends.
#[test]
fn a_restarted_core_waits_for_the_motors_current_command() -> TestResult {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-core-faults-foreign", t.config())?;
    let mut rig = Rig::new(&node)?;
    // The dead core's command 42 is executing.
    let stop = Stop::new();
    let mut opts = options(None);
    // Long enough that the wait is the status, not the fallback bound.
    opts.learner_config.action_seconds = 10.0;
    let core = start_core(t.config(), "sge-core-under-faults", opts, stop.clone());
    // A second of the core's life (10 heartbeats) with sensors flowing:
    // it would have decided by now, but the motor is busy.
    let started = Instant::now();
    let mut early = Vec::new();
    while rig.heartbeats < 10 && started.elapsed() < PATIENCE {
        // As the motor does while it executes: `Executing` again and again.
        rig.answer(42, MotorState::Executing, RejectReason::None)?;
        rig.emit()?;
        early.extend(rig.commands()?);
        rig.commands.wait(TICK)?; // the core's next command, or the fake world's next frame
    }
    assert!(rig.heartbeats >= 10, "the core never beat");
    assert!(early.is_empty(), "sent while the motor was busy: {early:?}");
    rig.answer(42, MotorState::Completed, RejectReason::None)?;
    let mut after = Vec::new();
    while after.is_empty() && started.elapsed() < PATIENCE {
        rig.emit()?;
        after.extend(rig.commands()?);
        rig.commands.wait(TICK)?; // the core's next command, or the fake world's next frame
    }
    stop.request();
    let summary = core.join().map_err(|_| "core thread panicked")?;
    assert!(
        !after.is_empty(),
        "no command after the motor was free: {summary:?}"
    );
    assert!(summary.counters.schedule.commands_held >= 1, "{summary:?}");
    assert_eq!(summary.counters.schedule.actions_failed, 0, "{summary:?}");
    Ok(())
}

/// Defect 3: a save into a missing folder is retried (not only at the next
/// task change) and lands once the folder exists; the summary says the
/// final task set is on disk, and every task the learner has is in the file.
#[test]
fn a_failed_checkpoint_save_is_retried_until_it_lands() -> TestResult {
    let t = TestPrefix::new();
    let dir = std::env::temp_dir().join(format!("sge-core-faults-ckpt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let ckpt = dir.join("missing").join("core.ckpt");
    let node = sge_ipc::node("sge-core-faults-ckpt", t.config())?;
    let mut rig = Rig::new(&node)?;
    let stop = Stop::new();
    let core = start_core(
        t.config(),
        "sge-core-under-faults",
        options(Some(ckpt.clone())),
        stop.clone(),
    );
    let started = Instant::now();
    while rig.tasks_created < 1 && started.elapsed() < PATIENCE {
        rig.emit()?;
        for c in rig.commands()? {
            rig.execute(&c)?;
        }
        rig.commands.wait(TICK)?; // the core's next command, or the fake world's next frame
    }
    assert!(rig.tasks_created >= 1, "no task learned");
    assert!(!ckpt.exists());
    // The folder appears; from now on the motor refuses everything (no new
    // task, so only a retry can write the file).
    std::fs::create_dir_all(ckpt.parent().ok_or("parent")?)?;
    while !ckpt.exists() && started.elapsed() < PATIENCE {
        rig.emit()?;
        for c in rig.commands()? {
            rig.answer(
                c.command_seq,
                MotorState::Rejected,
                RejectReason::EmergencyStop,
            )?;
        }
        rig.commands.wait(TICK)?; // the core's next command, or the fake world's next frame
    }
    assert!(ckpt.exists(), "the failed save was never retried");
    stop.request();
    let summary = core.join().map_err(|_| "core thread panicked")?;
    let st = summary.checkpoint.ok_or("no checkpoint status")?;
    assert!(st.final_on_disk, "{st:?}");
    assert!(st.failures >= 1 && summary.counters.checkpoint_errors == st.failures);
    let on_disk = TaskCheckpoint::load(&ckpt)?;
    assert_eq!(on_disk.tasks.len(), summary.tasks, "tasks lost");
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}

/// Defect 3: a folder that never appears: the summary says the final task
/// set is not on disk.
#[test]
fn a_checkpoint_that_cannot_be_written_is_reported_at_exit() -> TestResult {
    let t = TestPrefix::new();
    let ckpt = std::env::temp_dir()
        .join(format!("sge-core-faults-never-{}", std::process::id()))
        .join("core.ckpt");
    let node = sge_ipc::node("sge-core-faults-never", t.config())?;
    let mut rig = Rig::new(&node)?;
    let stop = Stop::new();
    let core = start_core(
        t.config(),
        "sge-core-under-faults",
        options(Some(ckpt)),
        stop.clone(),
    );
    let started = Instant::now();
    while rig.tasks_created < 1 && started.elapsed() < PATIENCE {
        rig.emit()?;
        for c in rig.commands()? {
            rig.execute(&c)?;
        }
        rig.commands.wait(TICK)?; // the core's next command, or the fake world's next frame
    }
    stop.request();
    let summary = core.join().map_err(|_| "core thread panicked")?;
    assert!(summary.tasks >= 1, "{summary:?}");
    let st = summary.checkpoint.ok_or("no checkpoint status")?;
    assert!(
        !st.final_on_disk && st.saves == 0 && st.failures >= 5,
        "{st:?}"
    );
    Ok(())
}
