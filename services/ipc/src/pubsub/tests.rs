//! Tests of the typed publisher and subscriber.

use super::*;
use crate::{topic, TestPrefix};
use sge_types::{BeliefState, Heartbeat};

#[test]
fn headers_are_stamped_and_sequences_count_up() {
    let t = TestPrefix::new();
    let node = crate::node("sge-ipc-pubsub-test", t.config()).unwrap();
    let mut p = Publisher::create(&node, &topic::CORE_HEARTBEAT, 3).unwrap();
    let s = Subscriber::create(&node, &topic::CORE_HEARTBEAT).unwrap();
    let before = crate::now_ns();
    for i in 0..3u64 {
        assert_eq!(p.send_copy(Heartbeat::new(i, i), 42).unwrap(), i);
    }
    assert_eq!(p.next_sequence(), 3);
    let mut seen = Vec::new();
    let n = s
        .drain(|h, b| {
            assert_eq!(h.born_at_ns, 42);
            assert!(h.published_at_ns >= before);
            assert_eq!(h.source_id, 3);
            seen.push((h.sequence, b.sequence));
        })
        .unwrap();
    assert_eq!(n, 3);
    assert_eq!(seen, vec![(0, 0), (1, 1), (2, 2)]);
}

#[test]
fn send_with_writes_in_place() {
    let t = TestPrefix::new();
    let node = crate::node("sge-ipc-inplace-test", t.config()).unwrap();
    let mut p = Publisher::create(&node, &topic::BELIEF_STATE, 0).unwrap();
    let s = Subscriber::create(&node, &topic::BELIEF_STATE).unwrap();
    p.send_with(5, |b: &mut BeliefState| b.state_id = 99)
        .unwrap();
    let sample = s.receive().unwrap().unwrap();
    assert_eq!(sample.state_id, 99);
    assert_eq!(sample.user_header().born_at_ns, 5);
}

#[test]
fn publisher_notifies_the_listener() {
    let t = TestPrefix::new();
    let node = crate::node("sge-ipc-notify-test", t.config()).unwrap();
    let mut p = Publisher::create(&node, &topic::FACE_CUE, 0).unwrap();
    let s = Subscriber::create(&node, &topic::FACE_CUE).unwrap();
    assert_eq!(s.clear_events(), 0);
    p.send_copy(sge_types::FaceCue::EMPTY, 1).unwrap();
    assert!(s.clear_events() >= 1);
}

#[test]
fn polling_subscribers_have_no_listener_and_are_not_notified() {
    let t = TestPrefix::new();
    let node = crate::node("sge-ipc-poll-test", t.config()).unwrap();
    let mut p = Publisher::create(&node, &topic::FACE_CUE, 0).unwrap();
    let polled = Subscriber::create_polling(&node, &topic::FACE_CUE).unwrap();
    let chosen = Subscriber::create_with(&node, &topic::FACE_CUE, false).unwrap();
    assert!(!polled.has_listener() && !chosen.has_listener());
    assert!(chosen.listener().is_none());
    // No listener on the event service: notify reaches nobody.
    assert_eq!(p.notifier.notify().unwrap(), 0);
    p.send_copy(sge_types::FaceCue::EMPTY, 1).unwrap();
    assert_eq!(polled.clear_events(), 0);
    assert_eq!(polled.drain(|_, _| {}).unwrap(), 1);
    assert_eq!(chosen.drain(|_, _| {}).unwrap(), 1);
    // A subscriber that waits makes the publisher notify again.
    let waiting = Subscriber::create_with(&node, &topic::FACE_CUE, true).unwrap();
    assert!(waiting.has_listener() && waiting.listener().is_some());
    assert_eq!(p.notifier.notify().unwrap(), 1);
    assert_eq!(waiting.clear_events(), 1);
}

#[test]
fn history_reaches_a_late_subscriber_only_on_state_topics() {
    let t = TestPrefix::new();
    let node = crate::node("sge-ipc-history-test", t.config()).unwrap();
    let mut state = Publisher::create(&node, &topic::SIM_SOUND, 0).unwrap();
    let mut command = Publisher::create(&node, &topic::MOTOR_COMMAND, 0).unwrap();
    state
        .send_copy(sge_types::SoundLevel::new(-20.0, true, 1), 1)
        .unwrap();
    command
        .send_copy(sge_types::MotorCommand::EMPTY, 1)
        .unwrap();
    let s_state = Subscriber::create(&node, &topic::SIM_SOUND).unwrap();
    let s_cmd = Subscriber::create(&node, &topic::MOTOR_COMMAND).unwrap();
    // Connections are established on the next publisher operation.
    state
        .send_copy(sge_types::SoundLevel::new(-90.0, false, 2), 2)
        .unwrap();
    command
        .send_copy(sge_types::MotorCommand::EMPTY, 2)
        .unwrap();
    let mut levels = Vec::new();
    s_state.drain(|_, l| levels.push(l.is_playing())).unwrap();
    assert_eq!(levels, vec![true, false]);
    let n = s_cmd.drain(|_, _| {}).unwrap();
    assert_eq!(n, 1);
}

#[test]
fn a_topic_created_by_a_foreign_client_with_default_limits_is_named_with_the_limit() {
    // Defect 6: a client with iceoryx2's default limits created the
    // topic first; the error must name the topic, the limit that differs
    // (ours and theirs) and that another client created it.
    let t = TestPrefix::new();
    let node = crate::node("sge-ipc-foreign-test", t.config()).unwrap();
    let foreign = node
        .service_builder(&service_name(topic::MOCAP_FRAME.name).unwrap())
        .publish_subscribe::<sge_types::MocapFrame>()
        .user_header::<SampleHeader>()
        .open_or_create()
        .unwrap();
    let e = open_pubsub(&node, &topic::MOCAP_FRAME).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("sge/mocap/frame"), "{msg}");
    assert!(msg.contains("another client created"), "{msg}");
    let theirs = foreign.static_config().subscriber_max_buffer_size();
    let ours = topic::MOCAP_FRAME.qos.subscriber_max_buffer_size;
    assert_ne!(theirs, ours, "the test needs a limit that differs");
    assert!(
        msg.contains(&format!(
            "subscriber_max_buffer_size {theirs} (sge needs {ours})"
        )),
        "{msg}"
    );
    drop(foreign);
    assert!(open_pubsub(&node, &topic::MOCAP_FRAME).is_ok());
}

/// Issue 23: a late subscriber of a state topic gets the current value
/// when the publisher's loop serves it, not at the publisher's next send.
#[test]
fn a_late_subscriber_gets_the_history_without_a_new_send_and_is_woken() {
    let t = TestPrefix::new();
    let node = crate::node("sge-ipc-late-test", t.config()).unwrap();
    let mut p = Publisher::create(&node, &topic::SIM_SOUND, 0).unwrap();
    p.send_copy(sge_types::SoundLevel::new(-20.0, true, 1), 1)
        .unwrap();
    // Nobody came: nothing to do.
    assert!(!p.serve_late_subscribers().unwrap());
    let late = Subscriber::create(&node, &topic::SIM_SOUND).unwrap();
    assert_eq!(late.drain(|_, _| {}).unwrap(), 0, "nothing before serving");
    assert!(p.serve_late_subscribers().unwrap());
    assert!(
        late.wait(core::time::Duration::from_secs(1)).unwrap(),
        "woken"
    );
    let mut got = Vec::new();
    late.drain(|h, l| got.push((h.sequence, l.is_playing())))
        .unwrap();
    assert_eq!(got, vec![(0, true)], "the history, once");
    // Served once: the next call finds nobody new.
    assert!(!p.serve_late_subscribers().unwrap());
    // A command topic has no history: nothing is replayed.
    let mut command = Publisher::create(&node, &topic::MOTOR_COMMAND, 0).unwrap();
    command
        .send_copy(sge_types::MotorCommand::EMPTY, 1)
        .unwrap();
    let s_cmd = Subscriber::create(&node, &topic::MOTOR_COMMAND).unwrap();
    assert!(!command.serve_late_subscribers().unwrap());
    assert_eq!(s_cmd.drain(|_, _| {}).unwrap(), 0);
}
