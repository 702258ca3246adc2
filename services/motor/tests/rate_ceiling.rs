//! The motor enforces the command rate ceiling itself
//! (`sge_types::motor::MAX_COMMANDS_PER_SECOND`): whoever storms
//! `sge/motor/command` with valid commands, no more than the ceiling begin
//! within any second; the others are refused `RateLimited`, and every status
//! echoes the run of the command it answers. The motor runs in-process on a
//! clock the test gives it.

use std::time::Duration;

use sge_hal::face::SimFace;
use sge_hal::manipulator::TimedManipulator;
use sge_ipc::{topic, Publisher, Subscriber, TestPrefix};
use sge_motor::{Motor, MotorInputs};
use sge_types::motor::MAX_COMMANDS_PER_SECOND;
use sge_types::{FixedStr, Heartbeat, MotorCommand, MotorState, MotorStatus, RejectReason};

const MS: u64 = 1_000_000;

#[test]
fn a_storm_of_valid_commands_is_held_to_the_ceiling() {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-motor-rate-test", t.config()).unwrap();
    let inputs = MotorInputs::create(&node).unwrap();
    let arm = TimedManipulator::new(["Button-Press"]);
    let mut motor = Motor::new(&node, arm, SimFace::new(0), Duration::from_secs(60), 1).unwrap();
    let mut beat = Publisher::create(&node, &topic::CORE_HEARTBEAT, 1).unwrap();
    let mut commands = Publisher::create(&node, &topic::MOTOR_COMMAND, 1).unwrap();
    let statuses = Subscriber::create(&node, &topic::MOTOR_STATUS).unwrap();
    let mut now = 1_000 * MS;
    beat.send_copy(Heartbeat::new(now, 0), now).unwrap();
    motor.step(&inputs, now);
    let mut finals: Vec<MotorStatus> = Vec::new();
    let mut send = |seq: u64, now: u64| {
        commands
            .send_copy(
                MotorCommand {
                    command_seq: seq,
                    issued_at_ns: now,
                    deadline_ns: now + 1_000 * MS,
                    duration_ns: MS,
                    action: FixedStr::new("Button-Press").unwrap(),
                    target_object: FixedStr::EMPTY,
                },
                now,
            )
            .unwrap();
    };
    // 20 commands 20 ms apart, each done 10 ms after it began: 0.4 s in all.
    for seq in 1..=20u64 {
        send(seq, now);
        motor.step(&inputs, now);
        now += 10 * MS;
        motor.step(&inputs, now);
        now += 10 * MS;
        let _ = beat.send_copy(Heartbeat::new(now, seq), now);
        let _ = statuses.drain(|h, s| {
            assert_eq!(h.run_id, 0, "the motor's run: none here");
            assert_eq!(s.command_run_id, 0, "the command's run is echoed");
            if matches!(s.state(), Ok(MotorState::Completed | MotorState::Rejected)) {
                finals.push(*s);
            }
        });
    }
    let completed = finals
        .iter()
        .filter(|s| s.state() == Ok(MotorState::Completed))
        .count();
    let limited = finals
        .iter()
        .filter(|s| s.reject_reason() == Ok(RejectReason::RateLimited))
        .count();
    assert_eq!(completed, MAX_COMMANDS_PER_SECOND as usize, "{finals:?}");
    assert_eq!(limited, 20 - completed, "{finals:?}");
    assert_eq!(
        motor.counters().rejected_for(RejectReason::RateLimited),
        limited as u64
    );
    // A second later the motor accepts again.
    now += 1_000 * MS;
    let _ = beat.send_copy(Heartbeat::new(now, 99), now);
    send(100, now);
    motor.step(&inputs, now);
    let mut accepted = false;
    let _ = statuses.drain(|_, s| {
        accepted |= s.command_seq == 100 && s.state() == Ok(MotorState::Accepted);
    });
    assert!(accepted);
}
