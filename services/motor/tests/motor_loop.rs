//! The motor's loop in-process with the simulated manipulator, against a
//! fake core (heartbeats, commands, cues) and a fake world (answers on
//! `sge/sim/actuation_done`), each test on its own prefix.

use std::thread;
use std::time::{Duration, Instant};

use sge_hal::face::SimFace;
use sge_ipc::{topic, Publisher, Stop, Subscriber, TestPrefix};
use sge_motor::{run, Motor, MotorCounters, MotorInputs, SimManipulator};
use sge_types::{
    FaceCue, FixedStr, Heartbeat, MotorCommand, MotorState, MotorStatus, RejectReason,
    TransparencyCue,
};

type TestResult = Result<(), Box<dyn std::error::Error>>;

const MS: u64 = 1_000_000;

fn start_motor(
    cfg: &iceoryx2::config::Config,
    heartbeat_timeout: Duration,
    stop: Stop,
) -> thread::JoinHandle<MotorCounters> {
    let cfg = cfg.clone();
    thread::spawn(move || {
        let node = sge_ipc::node("sge-motor-under-test", &cfg).expect("node");
        let inputs = MotorInputs::create(&node).expect("inputs");
        let arm = SimManipulator::new(&node, ["Button-Press", "Slider-Left"]).expect("arm");
        let done = arm.done_subscriber();
        let motor =
            Motor::new(&node, arm, SimFace::new(2_500), heartbeat_timeout, 4).expect("motor");
        run(
            motor,
            &inputs,
            &[done.listener()],
            Duration::from_millis(5),
            &stop,
        )
        .expect("motor runs")
    })
}

struct FakeCore {
    beat: Publisher<Heartbeat>,
    command: Publisher<MotorCommand>,
    cue: Publisher<FaceCue>,
    status: Subscriber<MotorStatus>,
    actuation: Subscriber<MotorCommand>,
    done: Publisher<MotorStatus>,
    beats: u64,
    statuses: Vec<MotorStatus>,
}

impl FakeCore {
    fn new(node: &sge_ipc::IpcNode) -> Result<Self, Box<dyn std::error::Error>> {
        Ok(Self {
            beat: Publisher::create(node, &topic::CORE_HEARTBEAT, 1)?,
            command: Publisher::create(node, &topic::MOTOR_COMMAND, 1)?,
            cue: Publisher::create(node, &topic::FACE_CUE, 1)?,
            status: Subscriber::create(node, &topic::MOTOR_STATUS)?,
            actuation: Subscriber::create(node, &topic::SIM_ACTUATION)?,
            done: Publisher::create(node, &topic::SIM_ACTUATION_DONE, 2)?,
            beats: 0,
            statuses: Vec::new(),
        })
    }

    fn beat(&mut self) -> TestResult {
        let now = sge_ipc::now_ns();
        self.beat.send_copy(Heartbeat::new(now, self.beats), now)?;
        self.beats += 1;
        Ok(())
    }

    /// Heartbeats until the motor has seen one and reads commands: probes
    /// with an unknown action (sequence numbers from `seqs`) until one is
    /// answered `UnknownAction` (not `HeartbeatLost`). Returns the
    /// `(UnknownAction, HeartbeatLost)` answers to the probes.
    fn warm_up(
        &mut self,
        seqs: std::ops::Range<u64>,
    ) -> Result<(u64, u64), Box<dyn std::error::Error>> {
        let mut lost = 0;
        for seq in seqs {
            self.send(seq, "Probe", 60_000)?;
            let sent = Instant::now();
            while sent.elapsed() < Duration::from_secs(1) {
                self.beat()?;
                let st = &mut self.statuses;
                self.status.drain(|_, s| st.push(*s))?;
                self.status.wait(Duration::from_millis(5))?; // the next status, at most 5 ms
                if final_state(&self.statuses, seq) {
                    break;
                }
            }
            match self.states_of(seq).last() {
                Some((MotorState::Rejected, RejectReason::UnknownAction)) => {
                    return Ok((1, lost));
                }
                Some((MotorState::Rejected, RejectReason::HeartbeatLost)) => lost += 1,
                _ => {}
            }
        }
        Err(format!(
            "the motor never read a command; statuses {:?}",
            self.statuses
        )
        .into())
    }

    fn send(&mut self, seq: u64, action: &str, deadline_in_ms: i64) -> TestResult {
        let now = sge_ipc::now_ns();
        let deadline = if deadline_in_ms >= 0 {
            now + deadline_in_ms as u64 * MS
        } else {
            now - deadline_in_ms.unsigned_abs() * MS
        };
        self.command.send_copy(
            MotorCommand {
                command_seq: seq,
                issued_at_ns: now,
                deadline_ns: deadline,
                duration_ns: 100 * MS,
                action: FixedStr::new(action)?,
                target_object: FixedStr::new("button")?,
            },
            now,
        )?;
        Ok(())
    }

    /// Collects statuses (and keeps beating) until `until` holds or 5 s pass.
    fn wait_for(&mut self, mut until: impl FnMut(&[MotorStatus]) -> bool) -> TestResult {
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(5) {
            let st = &mut self.statuses;
            self.status.drain(|_, s| st.push(*s))?;
            if until(&self.statuses) {
                return Ok(());
            }
            self.beat()?;
            self.status.wait(Duration::from_millis(5))?; // the next status, at most 5 ms
        }
        Err(format!("timed out; statuses {:?}", self.statuses).into())
    }

    fn states_of(&self, seq: u64) -> Vec<(MotorState, RejectReason)> {
        self.statuses
            .iter()
            .filter(|s| s.command_seq == seq)
            .map(|s| {
                (
                    s.state().unwrap_or(MotorState::Rejected),
                    s.reject_reason().unwrap_or(RejectReason::None),
                )
            })
            .collect()
    }
}

fn final_state(s: &[MotorStatus], seq: u64) -> bool {
    s.iter().any(|x| {
        x.command_seq == seq
            && matches!(
                x.state(),
                Ok(MotorState::Completed | MotorState::Rejected | MotorState::Stopped)
            )
    })
}

/// Sends a good command and checks that it is forwarded to the simulator.
fn check_good_command_forwarded(core: &mut FakeCore) -> TestResult {
    // A good command: forwarded to the simulator, completed on its answer.
    core.send(10, "Button-Press", 2_000)?;
    let start = Instant::now();
    let actuation = loop {
        if let Some(s) = core.actuation.receive()? {
            break *s.payload();
        }
        if start.elapsed() > Duration::from_secs(5) {
            return Err("no actuation forwarded".into());
        }
        thread::sleep(Duration::from_millis(2));
    };
    assert_eq!(actuation.command_seq, 10);
    assert_eq!(actuation.action.as_str(), "Button-Press");
    assert_eq!(actuation.target_object.as_str(), "button");
    Ok(())
}

/// Checks that a command is refused while one executes, and that the executing one completes.
fn check_busy_then_completed(core: &mut FakeCore) -> TestResult {
    // Busy while it executes.
    core.send(11, "Slider-Left", 2_000)?;
    core.wait_for(|s| final_state(s, 11))?;
    assert_eq!(
        core.states_of(11),
        vec![(MotorState::Rejected, RejectReason::Busy)]
    );

    core.done.send_copy(
        MotorStatus {
            command_seq: 10,
            state: MotorState::Completed.into(),
            ..MotorStatus::EMPTY
        },
        1,
    )?;
    core.wait_for(|s| final_state(s, 10))?;
    assert_eq!(
        core.states_of(10),
        vec![
            (MotorState::Accepted, RejectReason::None),
            (MotorState::Executing, RejectReason::None),
            (MotorState::Completed, RejectReason::None),
        ]
    );
    let done = core
        .statuses
        .iter()
        .find(|s| s.command_seq == 10 && s.state() == Ok(MotorState::Completed))
        .ok_or("no completed")?;
    assert!(done.started_at_ns > 0 && done.finished_at_ns >= done.started_at_ns);
    Ok(())
}

/// Checks the refusals of a stale sequence, an unknown action and a passed deadline.
fn check_stale_unknown_and_late_rejected(core: &mut FakeCore) -> TestResult {
    // Stale sequence, unknown action, deadline passed.
    core.send(10, "Button-Press", 2_000)?;
    core.send(20, "Juggle", 2_000)?;
    core.send(21, "Button-Press", -5)?;
    core.wait_for(|s| final_state(s, 10) && final_state(s, 20) && final_state(s, 21))?;
    assert_eq!(
        core.states_of(10).last(),
        Some(&(MotorState::Rejected, RejectReason::StaleSequence))
    );
    assert_eq!(
        core.states_of(20),
        vec![(MotorState::Rejected, RejectReason::UnknownAction)]
    );
    assert_eq!(
        core.states_of(21),
        vec![(MotorState::Rejected, RejectReason::DeadlinePassed)]
    );
    Ok(())
}

/// Checks that the deadline stops a command the simulator never answers.
fn check_watchdog_stops(core: &mut FakeCore) -> TestResult {
    // Watchdog: the simulator never answers; the deadline stops it.
    core.send(30, "Slider-Left", 150)?;
    core.wait_for(|s| final_state(s, 30))?;
    assert_eq!(
        core.states_of(30).last(),
        Some(&(MotorState::Stopped, RejectReason::DeadlinePassed))
    );
    Ok(())
}

/// Sends a good and a garbage face cue, and waits until a later command shows both were read.
fn send_face_cues(core: &mut FakeCore) -> TestResult {
    // Face cues are rendered (and a garbage cue byte counted).
    core.cue.send_copy(
        FaceCue::new(TransparencyCue::Happy, FixedStr::EMPTY, 2_000, 1),
        1,
    )?;
    core.cue.send_copy(
        FaceCue {
            cue: 200,
            ..FaceCue::EMPTY
        },
        1,
    )?;
    // A step reads the cues before the commands: once a later command is
    // answered, both cues were handled.
    core.send(40, "Juggle", 2_000)?;
    core.wait_for(|s| final_state(s, 40))?;
    Ok(())
}

/// Checks the motor's counters against what the test sent (`probes` from the warm-up).
fn check_counters(core: &mut FakeCore, c: &MotorCounters, probes: u64) -> TestResult {
    assert_eq!(c.accepted, 2);
    assert_eq!(c.completed, 1);
    assert_eq!(c.stopped_deadline, 1);
    assert_eq!(c.rejected_for(RejectReason::Busy), 1);
    assert_eq!(c.rejected_for(RejectReason::StaleSequence), 1);
    // The warm-up's probes (seq < 10) answered `UnknownAction`, late ones too.
    let st = &mut core.statuses;
    core.status.drain(|_, s| st.push(*s))?;
    let probes_seen = core
        .statuses
        .iter()
        .filter(|x| x.command_seq < 10 && x.reject_reason() == Ok(RejectReason::UnknownAction))
        .count() as u64;
    assert!(probes_seen >= probes);
    assert_eq!(c.rejected_for(RejectReason::UnknownAction), 2 + probes_seen);
    assert_eq!(c.rejected_for(RejectReason::DeadlinePassed), 1);
    assert_eq!(c.cues, 1);
    assert_eq!(c.bad_cues, 1);
    assert!(c.heartbeats >= 10);
    Ok(())
}

#[test]
fn executes_through_the_simulator_and_rejects_each_bad_command() -> TestResult {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-motor-test-core", t.config())?;
    let mut core = FakeCore::new(&node)?;
    let stop = Stop::new();
    let motor = start_motor(t.config(), Duration::from_secs(1), stop.clone());
    let (probes, _) = core.warm_up(1..10)?;

    check_good_command_forwarded(&mut core)?;
    check_busy_then_completed(&mut core)?;
    check_stale_unknown_and_late_rejected(&mut core)?;
    check_watchdog_stops(&mut core)?;
    send_face_cues(&mut core)?;

    stop.request();
    let c = motor.join().map_err(|_| "motor thread panicked")?;
    check_counters(&mut core, &c, probes)
}

#[test]
fn heartbeat_loss_stops_the_robot_and_blocks_new_commands() -> TestResult {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-motor-test-hb", t.config())?;
    let mut core = FakeCore::new(&node)?;
    let stop = Stop::new();
    let motor = start_motor(t.config(), Duration::from_millis(150), stop.clone());

    // No heartbeat yet: nothing starts. (Commands have no history: one sent
    // before the motor subscribed is lost, so send until one is answered.)
    let mut seq = 0;
    let start = Instant::now();
    while !core
        .statuses
        .iter()
        .any(|x| x.command_seq <= seq && x.command_seq > 0)
        && start.elapsed() < Duration::from_secs(60)
    {
        seq += 1;
        core.send(seq, "Button-Press", 5_000)?;
        let sent = Instant::now();
        while !final_state(&core.statuses, seq) && sent.elapsed() < Duration::from_secs(2) {
            let st = &mut core.statuses;
            core.status.drain(|_, s| st.push(*s))?;
            core.status.wait(Duration::from_millis(5))?; // the next status, at most 5 ms
        }
    }
    let answered: Vec<u64> = core.statuses.iter().map(|x| x.command_seq).collect();
    assert!(!answered.is_empty(), "the motor never answered");
    for s in &answered {
        assert_eq!(
            core.states_of(*s),
            vec![(MotorState::Rejected, RejectReason::HeartbeatLost)]
        );
    }
    let refused = answered.len() as u64;

    // Alive: a command executes; then the heartbeat stops.
    let (_, lost_probes) = core.warm_up(seq + 1..100)?;
    core.send(100, "Button-Press", 5_000)?;
    core.wait_for(|s| {
        s.iter()
            .any(|x| x.command_seq == 100 && x.state() == Ok(MotorState::Executing))
    })?;
    let lost = Instant::now();
    let mut stopped = false;
    while lost.elapsed() < Duration::from_secs(3) {
        let st = &mut core.statuses;
        core.status.drain(|_, s| st.push(*s))?;
        if final_state(&core.statuses, 100) {
            stopped = true;
            break;
        }
        core.status.wait(Duration::from_millis(5))?; // the next status, at most 5 ms
    }
    assert!(stopped, "not stopped: {:?}", core.states_of(100));
    assert!(
        lost.elapsed() >= Duration::from_millis(100),
        "stopped too early"
    );
    assert_eq!(
        core.states_of(100).last(),
        Some(&(MotorState::Stopped, RejectReason::HeartbeatLost))
    );

    stop.request();
    let c = motor.join().map_err(|_| "motor thread panicked")?;
    // Every refusal for a lost heartbeat reached the test (late ones too).
    let st = &mut core.statuses;
    core.status.drain(|_, s| st.push(*s))?;
    let seen = core
        .statuses
        .iter()
        .filter(|x| {
            x.state() == Ok(MotorState::Rejected)
                && x.reject_reason() == Ok(RejectReason::HeartbeatLost)
        })
        .count() as u64;
    assert!(seen >= refused + lost_probes);
    assert_eq!(c.rejected_for(RejectReason::HeartbeatLost), seen);
    assert_eq!(c.stopped_heartbeat, 1);
    assert!(c.heartbeat_losses >= 1);
    Ok(())
}
