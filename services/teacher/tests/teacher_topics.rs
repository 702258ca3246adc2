//! The teacher process end to end over iceoryx2: beliefs, motor statuses and
//! face cues in, sentences of the grammar out on `sge/speech/text`.

use std::time::{Duration, Instant};

use clap::Parser;
use sge_hal::puzzle_box::BoxSpec;
use sge_hal::speech::grammar::Grammar;
use sge_ipc::{topic, Publisher, Subscriber, TestPrefix};
use sge_teacher::TeacherArgs;
use sge_types::{
    BeliefSnapshot, BeliefState, FaceCue, FixedStr, MotorState, MotorStatus, PerceptValue,
    TransparencyCue,
};

fn light_belief(colour: &str) -> BeliefState {
    let mut b = BeliefSnapshot::new(1);
    for (n, v) in [("type", "light"), ("toy", "box"), ("color", colour)] {
        b.try_push(PerceptValue::new(n, v).unwrap()).unwrap();
    }
    let mut s = BeliefState::new(1);
    s.try_push(b).unwrap();
    s
}

fn status(seq: u64, state: MotorState) -> MotorStatus {
    MotorStatus {
        command_seq: seq,
        state: state.into(),
        action: FixedStr::new("Button-Press").unwrap(),
        ..MotorStatus::EMPTY
    }
}

/// (publishers, subscribers) of `topic` now.
fn ports<T: std::fmt::Debug + sge_ipc::iceoryx2::prelude::ZeroCopySend + 'static>(
    node: &sge_ipc::IpcNode,
    topic: &sge_ipc::topic::Topic<T>,
) -> (usize, usize) {
    use sge_ipc::iceoryx2::prelude::CallbackProgression;
    use sge_ipc::iceoryx2::service::port_factory::PortFactory as _;
    let svc = sge_ipc::pubsub::open_pubsub(node, topic).unwrap();
    let (mut p, mut s) = (0, 0);
    svc.dynamic_config().list_publishers(|_| {
        p += 1;
        CallbackProgression::Continue
    });
    svc.dynamic_config().list_subscribers(|_| {
        s += 1;
        CallbackProgression::Continue
    });
    (p, s)
}

#[test]
fn the_teacher_process_speaks_sentences_of_the_grammar() {
    let t = TestPrefix::new();
    let prefix = t.prefix().as_str().to_string();
    let node = sge_ipc::node("sge-teacher-test", t.config()).unwrap();
    let text = Subscriber::create(&node, &topic::SPEECH_TEXT).unwrap();
    let mut beliefs = Publisher::create(&node, &topic::BELIEF_STATE, 0).unwrap();
    let mut statuses = Publisher::create(&node, &topic::MOTOR_STATUS, 0).unwrap();
    let mut cues = Publisher::create(&node, &topic::FACE_CUE, 0).unwrap();
    let stop = sge_ipc::Stop::new();
    let s = stop.clone();
    let teacher = std::thread::spawn(move || {
        let args = TeacherArgs::parse_from(["sge-teacher", "--prefix", &prefix, "--seed", "3"]);
        sge_teacher::run(&args, &s).unwrap()
    });
    // Wait until the teacher's ports are connected: a subscriber on each
    // topic it reads (this test holds only publishers there) and a
    // publisher on the one it writes.
    let start = Instant::now();
    while !(ports(&node, &topic::BELIEF_STATE).1 >= 1
        && ports(&node, &topic::MOTOR_STATUS).1 >= 1
        && ports(&node, &topic::FACE_CUE).1 >= 1
        && ports(&node, &topic::SPEECH_TEXT).0 >= 1)
    {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the teacher's ports did not connect in 60 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }

    let spec = BoxSpec::paper();
    let mut state = spec.initial_state();
    beliefs.send_copy(light_belief("white"), 1).unwrap();
    let mut said: Vec<String> = Vec::new();
    let collect = |said: &mut Vec<String>| {
        let _ = text.drain(|h, l| {
            assert!(h.born_at_ns > 0 && l.spoken_at_ns > 0);
            said.push(l.text.as_str().to_string())
        });
    };
    for seq in 1..=12u64 {
        statuses
            .send_copy(status(seq, MotorState::Executing), 1)
            .unwrap();
        std::thread::sleep(Duration::from_millis(150));
        statuses
            .send_copy(status(seq, MotorState::Completed), 1)
            .unwrap();
        state = spec.step(&state, 0).unwrap().0;
        let colour = spec.value_of(&state, "light").unwrap().to_string();
        beliefs.send_copy(light_belief(&colour), 1).unwrap();
        std::thread::sleep(Duration::from_millis(50));
        let cue = FaceCue::new(TransparencyCue::EyeContact, FixedStr::EMPTY, 0, 1);
        cues.send_copy(cue, 1).unwrap();
        std::thread::sleep(Duration::from_millis(100));
        collect(&mut said);
    }
    // At least one sentence (the condition), then stop; what the teacher
    // said until it stopped is still in this subscriber's buffer.
    let start = Instant::now();
    while said.is_empty() && start.elapsed() < Duration::from_secs(60) {
        collect(&mut said);
        // Woken by the teacher's next sentence (bounded, then look again).
        text.wait(Duration::from_millis(100)).unwrap();
    }
    stop.request();
    let n = teacher.join().unwrap();
    collect(&mut said);
    assert!(!said.is_empty(), "no sentence in 12 actions");
    assert_eq!(n as usize, said.len());
    let grammar = Grammar::paper();
    for s in &said {
        assert!(grammar.parse(s).is_ok(), "{s:?} is not in the grammar");
    }
}
