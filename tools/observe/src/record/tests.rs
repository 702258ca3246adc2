use std::time::{Duration, Instant};

use sge_ipc::{topic, Publisher, TestPrefix};
use sge_types::{services, Heartbeat, MocapFrame};

use super::*;
use crate::decode::Wire;

fn out(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("sge-record-{name}-{}.mcap", std::process::id()))
}

/// Sends on `p` until the recorder has seen one sample (the connection of a
/// new subscriber is made on a send), then returns the next sequence.
fn connect(rec: &Recorder, p: &mut Publisher<Heartbeat>, service: &str) -> u64 {
    let end = Instant::now() + Duration::from_secs(10);
    let mut i = 0;
    while rec.received(service) == 0 {
        assert!(Instant::now() < end, "the recorder never got a sample");
        p.send_copy(Heartbeat::new(i, i), i).unwrap();
        i += 1;
        std::thread::sleep(Duration::from_millis(1));
    }
    i
}

#[test]
fn a_full_queue_drops_and_counts_and_never_blocks_the_publisher() {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-record-test-full", t.config()).unwrap();
    let mut beats = Publisher::create(&node, &topic::CORE_HEARTBEAT, 0).unwrap();
    let path = out("full");
    // A queue of one byte: no sample fits, every one is dropped.
    let opts = RecordOptions {
        topics: vec![services::topic(services::CORE_HEARTBEAT).unwrap()],
        queue_bytes: 1,
        ..RecordOptions::new(t.prefix().as_str(), &path)
    };
    let rec = Recorder::start(opts).unwrap();
    rec.wait_connected(services::CORE_HEARTBEAT, Duration::from_secs(10))
        .unwrap();
    let first = connect(&rec, &mut beats, services::CORE_HEARTBEAT);
    let before = rec.received(services::CORE_HEARTBEAT);
    for k in 1..=20u64 {
        let i = first + k;
        beats.send_copy(Heartbeat::new(i, i), i).unwrap();
        rec.wait_received(
            services::CORE_HEARTBEAT,
            before + k,
            Duration::from_secs(10),
        )
        .unwrap();
    }
    let s = rec.finish().unwrap();
    let c = s.topic(services::CORE_HEARTBEAT).unwrap();
    assert_eq!(c.written, 0);
    assert_eq!(c.dropped, c.received);
    assert_eq!(s.dropped, c.received);
    assert!(c.received >= 21);
    assert_eq!(s.queue_peak_bytes, 0);
    assert!(s.text().contains(&format!("{} dropped", c.dropped)));
    // The file is still a whole MCAP file, with the channel and no message.
    let buf = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&buf).unwrap().unwrap();
    assert!(summary
        .channels
        .values()
        .any(|ch| ch.topic == services::CORE_HEARTBEAT));
    std::fs::remove_file(path).unwrap();
}

#[test]
fn raw_json_and_foxglove_channels_carry_the_sample() {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-record-test-views", t.config()).unwrap();
    let mut mocap = Publisher::create(&node, &topic::MOCAP_FRAME, 3).unwrap();
    let path = out("views");
    let opts = RecordOptions {
        topics: vec![services::topic(services::MOCAP_FRAME).unwrap()],
        ..RecordOptions::new(t.prefix().as_str(), &path)
    };
    let rec = Recorder::start(opts).unwrap();
    rec.wait_connected(services::MOCAP_FRAME, Duration::from_secs(10))
        .unwrap();
    let body = sge_types::RigidBody::new(
        sge_types::FixedStr::new("lid").unwrap(),
        [250.0, 0.0, 730.0],
        [0.0, 0.0, 0.0, 1.0],
        [0.0; 3],
    );
    // A state topic: the first sample also arrives as history.
    mocap
        .send_with(7, |f: &mut MocapFrame| {
            f.frame_number = 41;
            f.try_push(body).unwrap();
        })
        .unwrap();
    rec.wait_received(services::MOCAP_FRAME, 1, Duration::from_secs(10))
        .unwrap();
    let s = rec.finish().unwrap();
    let n = s.topic(services::MOCAP_FRAME).unwrap().written;
    assert!(n >= 1);
    let buf = std::fs::read(&path).unwrap();
    let mut raw = None;
    let mut json = None;
    let mut tf = None;
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        match m.channel.topic.as_str() {
            "sge/mocap/frame" => raw = Some(m.data.to_vec()),
            "sge/mocap/frame/json" => json = Some(m.data.to_vec()),
            "sge/mocap/frame/tf" => tf = Some(m.data.to_vec()),
            other => panic!("unexpected channel {other}"),
        }
    }
    let raw = raw.unwrap();
    let (h, p) = raw.split_at(size_of::<sge_types::SampleHeader>());
    let h = sge_types::SampleHeader::from_bytes(h).unwrap();
    assert_eq!((h.sequence, h.born_at_ns, h.source_id), (0, 7, 3));
    let f = MocapFrame::from_bytes(p).unwrap();
    assert_eq!(f.frame_number, 41);
    assert_eq!(f.bodies()[0].name.as_str(), "lid");
    let json: serde_json::Value = serde_json::from_slice(&json.unwrap()).unwrap();
    assert_eq!(json["payload"]["bodies"][0]["name"], "lid");
    assert_eq!(json["header"]["source_id"], 3);
    let tf: serde_json::Value = serde_json::from_slice(&tf.unwrap()).unwrap();
    assert_eq!(tf["transforms"][0]["translation"]["z"], 0.73);
    std::fs::remove_file(path).unwrap();
}

#[test]
fn bad_options_are_refused() {
    assert!(matches!(
        select_topics(Some(&["sge/nope".to_string()])),
        Err(RecordError::UnknownTopic(_))
    ));
    assert_eq!(select_topics(None).unwrap().len(), services::TOPICS.len());
    let e = Recorder::start(RecordOptions::new(
        "sge_record_bad_dir_",
        Path::new("/nonexistent-dir/x.mcap"),
    ))
    .unwrap_err();
    assert!(matches!(e, RecordError::Io { .. }), "{e}");
}
