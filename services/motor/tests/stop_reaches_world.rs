//! Defect 7: a stopped simulated arm tells the simulator, so the stopped
//! action is not applied later anyway; and an executing motor repeats its
//! `Executing` status so a restarted core learns it is busy.

use sge_hal::manipulator::{ActionRequest, Manipulator, SIM_STOP_ACTION};
use sge_ipc::{topic, Subscriber, TestPrefix};
use sge_motor::SimManipulator;
use sge_types::MotorCommand;

#[test]
fn stop_sends_a_stop_request_for_the_executing_action() -> Result<(), Box<dyn std::error::Error>> {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-motor-stop-test", t.config())?;
    let world_in = Subscriber::create(&node, &topic::SIM_ACTUATION)?;
    let mut arm = SimManipulator::new(&node, ["Button-Press"])?;
    let request = ActionRequest {
        command_seq: 17,
        action: "Button-Press",
        target_object: Some("button"),
        duration_ns: 1_000_000_000,
        deadline_ns: 2_000_000_000,
    };
    arm.execute(&request, 10)?;
    arm.stop()?;
    assert!(!arm.is_busy());
    let mut got: Vec<MotorCommand> = Vec::new();
    world_in.drain(|_, c| got.push(*c))?;
    let names: Vec<(u64, &str)> = got
        .iter()
        .map(|c| (c.command_seq, c.action.try_as_str().unwrap_or("?")))
        .collect();
    assert_eq!(names, [(17, "Button-Press"), (17, SIM_STOP_ACTION)]);
    assert_eq!(arm.stops_sent(), 1);
    // Stopping an idle arm sends nothing.
    arm.stop()?;
    let mut more = 0;
    world_in.drain(|_, _| more += 1)?;
    assert_eq!(more, 0);
    Ok(())
}

#[test]
fn an_executing_motor_repeats_its_status() -> Result<(), Box<dyn std::error::Error>> {
    use sge_hal::face::SimFace;
    use sge_hal::manipulator::TimedManipulator;
    use sge_ipc::Publisher;
    use sge_motor::{motor::EXECUTING_REPEAT_NS, Motor, MotorInputs};
    use sge_types::{FixedStr, Heartbeat, MotorState, MotorStatus};
    use std::time::Duration;

    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-motor-repeat-test", t.config())?;
    let inputs = MotorInputs::create(&node)?;
    let arm = TimedManipulator::new(["Button-Press"]);
    let mut motor = Motor::new(&node, arm, SimFace::new(2_500), Duration::from_secs(60), 0)?;
    let mut beat = Publisher::create(&node, &topic::CORE_HEARTBEAT, 0)?;
    let mut command = Publisher::create(&node, &topic::MOTOR_COMMAND, 0)?;
    let status = Subscriber::create(&node, &topic::MOTOR_STATUS)?;
    let now = sge_ipc::now_ns();
    beat.send_copy(Heartbeat::new(now, 0), now)?;
    command.send_copy(
        MotorCommand {
            command_seq: 3,
            issued_at_ns: now,
            deadline_ns: now + 20_000_000_000,
            duration_ns: 10_000_000_000,
            action: FixedStr::new("Button-Press")?,
            ..MotorCommand::EMPTY
        },
        now,
    )?;
    motor.step(&inputs, now);
    for k in 1..=3 {
        motor.step(&inputs, now + k * EXECUTING_REPEAT_NS);
    }
    let mut states = Vec::new();
    status.drain(|_, s: &MotorStatus| states.push((s.command_seq, s.state())))?;
    let executing = states
        .iter()
        .filter(|s| **s == (3, Ok(MotorState::Executing)))
        .count();
    assert_eq!(executing, 4, "{states:?}");
    assert_eq!(motor.counters().status_repeats, 3);
    Ok(())
}
