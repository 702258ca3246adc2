//! Unit tests of the live view.

use super::*;
use sge_types::{LearnerBehavior, LearnerEventKind};

#[test]
fn bind_addresses_parse_and_bad_ones_are_refused() {
    let ok = |s: &str, port: u16| parse_bind(s, 8765).unwrap() == (s.to_string(), port);
    assert!(ok("127.0.0.1", 8765));
    assert!(ok("localhost", 8765));
    assert_eq!(
        parse_bind("0.0.0.0:0", 8765).unwrap(),
        ("0.0.0.0".into(), 0)
    );
    assert_eq!(parse_bind("::1", 9).unwrap(), ("[::1]".into(), 9));
    assert_eq!(parse_bind("[::1]:10", 9).unwrap(), ("[::1]".into(), 10));
    for bad in [
        "",
        ":8765",
        "host:port",
        "a b",
        "[::1",
        "[nope]:1",
        "1.2.3.4:70000",
    ] {
        assert!(
            matches!(parse_bind(bad, 1), Err(LiveError::Bind(_))),
            "{bad:?}"
        );
    }
}

#[test]
fn drives_are_the_events_numbers_and_bad_ones_are_refused() {
    let ev = LearnerEvent {
        novelty: 0.75,
        mastery: 0.25,
        confidence: 0.5,
        task_count: 3,
        behavior: LearnerBehavior::Mastery.as_u8(),
        kind: LearnerEventKind::ActionCompleted.as_u8(),
        ..LearnerEvent::EMPTY
    };
    let v = drives_message(ev.bytes(), 1_500_000_000).unwrap();
    assert_eq!(v["novelty"], 0.75);
    assert_eq!(v["mastery"], 0.25);
    assert_eq!(v["confidence"], 0.5);
    assert_eq!(v["task_count"], 3);
    assert_eq!(v["behavior"], "Mastery");
    assert_eq!(v["event"], "ActionCompleted");
    assert_eq!(v["timestamp"], json!({"sec": 1, "nsec": 500_000_000}));
    // The schema names every field the message has.
    let schema: Value = serde_json::from_slice(&drives_schema()).unwrap();
    for k in v.as_object().unwrap().keys() {
        assert!(schema["properties"].get(k).is_some(), "{k}");
    }
    assert!(drives_message(&ev.bytes()[1..], 0).is_none());
    let nan = LearnerEvent {
        novelty: f32::NAN,
        ..ev
    };
    assert!(drives_message(nan.bytes(), 0).is_none());
    let unknown = LearnerEvent {
        behavior: 200,
        ..ev
    };
    assert_eq!(
        drives_message(unknown.bytes(), 0).unwrap()["behavior"],
        "unknown"
    );
}

#[test]
fn the_live_view_serves_the_recorders_channels_and_the_drives() {
    let t = sge_ipc::TestPrefix::new();
    let live = LiveView::start(LiveOptions {
        port: 0,
        ..LiveOptions::new(t.prefix().as_str())
    })
    .unwrap();
    // Each topic's channels in the recorder's order; the drives follow
    // the learner's events.
    let mut expected = Vec::new();
    for t in services::TOPICS {
        expected.extend(channels_of(t, true).into_iter().map(|c| c.topic));
        if t.service == services::LEARNER_EVENT {
            expected.push(DRIVES_TOPIC.to_string());
        }
    }
    assert_eq!(live.channel_topics(), expected.as_slice());
    // A second one on the same port is refused with the address.
    let port = live.port();
    let err = LiveView::start(LiveOptions {
        port,
        ..LiveOptions::new(t.prefix().as_str())
    })
    .unwrap_err();
    assert!(
        err.to_string()
            .contains(&format!("cannot serve the live view on 127.0.0.1:{port}")),
        "{err}"
    );
    let s = live.finish().unwrap();
    assert_eq!((s.clients, s.subscriptions), (0, 0));
    assert!(s.topics.is_empty());
}
