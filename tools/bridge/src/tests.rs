//! In-process tests of the bridge: planning, and an importer facing
//! foreign samples on its zenoh key.

use std::time::{Duration, Instant};

use sge_ipc::{topic, Subscriber, TestPrefix};
use sge_types::{services, BeliefState, Heartbeat, SampleHeader};
use zenoh::Wait;

use super::*;
use sge_ipc::Stop;
use sge_observe::decode::Wire;

#[test]
fn patterns_select_registry_topics_and_bad_ones_are_refused() {
    let r = plan(&["sge/*/frame".into()], &[], &[]).unwrap();
    let names: Vec<_> = r.iter().map(|r| r.info.service).collect();
    assert_eq!(names, vec![services::MOCAP_FRAME, services::CAMERA_FRAME]);
    assert!(matches!(
        plan(&["sge/nothing/**".into()], &[], &[]),
        Err(BridgeError::NoTopic(_))
    ));
    assert!(matches!(
        plan(&["sge//x".into()], &[], &[]),
        Err(BridgeError::Pattern { .. })
    ));
    // The same topic twice in one list is fine; both ways is a loop.
    assert_eq!(
        plan(&[services::FACE_CUE.into(), "sge/face/*".into()], &[], &[])
            .unwrap()
            .len(),
        1
    );
    assert!(matches!(
        plan(&[], &["sge/**".into()], &[]).map(|r| r.len()),
        Ok(n) if n == services::TOPICS.len()
    ));
    let err = plan(&["sge/face/cue".into()], &["sge/**".into()], &[]).unwrap_err();
    assert!(err.to_string().contains("would loop"), "{err}");
}

#[test]
fn rates_parse_and_must_name_a_bridged_topic() {
    assert_eq!(
        parse_rate("sge/camera/frame=5").unwrap(),
        ("sge/camera/frame".to_string(), 5.0)
    );
    for bad in [
        "sge/camera/frame",
        "sge/camera/frame=0",
        "x=-1",
        "x=fast",
        "x=inf",
    ] {
        assert!(
            matches!(parse_rate(bad), Err(BridgeError::Rate(_))),
            "{bad}"
        );
    }
    let r = plan(
        &["sge/belief/state".into()],
        &[],
        &[("sge/belief/**".into(), 4.0)],
    )
    .unwrap();
    assert_eq!(r[0].max_hz, Some(4.0));
    assert_eq!(r[0].min_interval(), Some(Duration::from_millis(250)));
    let err = plan(
        &["sge/belief/state".into()],
        &[],
        &[("sge/face/cue".into(), 1.0)],
    )
    .unwrap_err();
    assert!(matches!(err, BridgeError::Rate(_)), "{err}");
}

#[test]
fn a_bridge_needs_topics_and_a_peer() {
    let t = TestPrefix::new();
    let routes = plan(&["sge/face/cue".into()], &[], &[]).unwrap();
    let opts = BridgeOptions {
        prefix: t.prefix().as_str().into(),
        routes,
        listen: vec![],
        connect: vec![],
        key_prefix: None,
        scout: false,
        queue: 4,
        security: Default::default(),
    };
    let err = Bridge::start(&opts, Stop::new()).unwrap_err();
    assert!(err.to_string().contains("--listen"), "{err}");
    let err = Bridge::start(
        &BridgeOptions {
            routes: vec![],
            ..opts
        },
        Stop::new(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("nothing to bridge"), "{err}");
}

fn free_tcp_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

fn belief_bytes(seq: u64, state_id: u64) -> Vec<u8> {
    let mut v = SampleHeader::new(seq, 10, 20, 3).bytes().to_vec();
    v.extend_from_slice(BeliefState::new(state_id).bytes());
    v
}

/// The samples received on `sge/belief/state`: header and payload.
type Received = Vec<(SampleHeader, BeliefState)>;

/// A bridge on `t` importing `sge/belief/state`, listening on `endpoint`.
fn start_importer(t: &TestPrefix, endpoint: &str) -> Bridge {
    let routes = plan(&[], &[services::BELIEF_STATE.into()], &[]).unwrap();
    Bridge::start(
        &BridgeOptions {
            prefix: t.prefix().as_str().into(),
            routes,
            listen: vec![endpoint.to_string()],
            connect: vec![],
            key_prefix: None,
            scout: false,
            queue: 8,
            security: Default::default(),
        },
        Stop::new(),
    )
    .unwrap()
}

/// A zenoh peer connecting to `endpoint` (no multicast scouting).
fn zenoh_peer(endpoint: &str) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]"))
        .unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    zenoh::open(c).wait().unwrap()
}

/// Puts well-formed samples (sequence 0, 1, …) until one is published on
/// `sub` (at most 20 s); returns what arrived and the next sequence.
fn until_the_route_is_up(
    publisher: &zenoh::pubsub::Publisher<'_>,
    good: &str,
    sub: &Subscriber<BeliefState>,
    bridge: &Bridge,
) -> (Received, u64) {
    let mut got = Vec::new();
    let end = Instant::now() + Duration::from_secs(20);
    let mut seq = 0;
    while got.is_empty() {
        assert!(
            Instant::now() < end,
            "nothing crossed: {:?}",
            bridge.counts()
        );
        publisher
            .put(belief_bytes(seq, 5))
            .attachment(good)
            .wait()
            .unwrap();
        seq += 1;
        sub.wait(Duration::from_millis(50)).unwrap();
        sub.drain(|h, b| got.push((*h, *b))).unwrap();
    }
    (got, seq)
}

/// The foreign samples and their attachments: another type, too short, a
/// wrong size, none, another wire version, not an envelope.
fn foreign_samples(good: &str) -> Vec<(Vec<u8>, Option<String>)> {
    let hb = services::topic(services::CORE_HEARTBEAT).unwrap();
    let mut heartbeat = SampleHeader::new(0, 1, 2, 3).bytes().to_vec();
    heartbeat.extend_from_slice(Heartbeat::new(1, 2).bytes());
    let wrong_size = good.replace(
        &format!(" {} ", size_of::<BeliefState>()),
        &format!(" {} ", size_of::<BeliefState>() + 8),
    );
    assert_ne!(wrong_size, good);
    vec![
        (heartbeat, Some(envelope::attachment(hb))),
        (belief_bytes(900, 1)[..100].to_vec(), Some(good.to_string())),
        (belief_bytes(901, 1), Some(wrong_size)),
        (belief_bytes(902, 1), None),
        (
            belief_bytes(903, 1),
            Some(good.replace("sge-bridge/1", "sge-bridge/2")),
        ),
        (belief_bytes(904, 1), Some("hello".into())),
    ]
}

/// Puts every sample, with its attachment if it has one.
fn put_all(publisher: &zenoh::pubsub::Publisher<'_>, samples: &[(Vec<u8>, Option<String>)]) {
    for (data, att) in samples {
        let put = publisher.put(data.clone());
        match att {
            Some(a) => put.attachment(a.as_str()).wait().unwrap(),
            None => put.wait().unwrap(),
        }
    }
}

/// Receives on `sub` until the sample of sequence `last` is there (at
/// most 20 s); returns everything received.
fn receive_until(sub: &Subscriber<BeliefState>, last: u64) -> Received {
    let mut after = Vec::new();
    let end = Instant::now() + Duration::from_secs(20);
    while !after
        .iter()
        .any(|(h, _): &(SampleHeader, BeliefState)| h.sequence == last)
    {
        assert!(Instant::now() < end, "the last good sample never came");
        sub.wait(Duration::from_millis(50)).unwrap();
        sub.drain(|h, b| after.push((*h, *b))).unwrap();
    }
    after
}

/// A foreign publisher on the importer's key: every sample of another
/// type, size, length or wire version is refused and counted, none is
/// published; a well-formed one is published byte for byte.
#[test]
fn foreign_samples_on_the_key_are_refused_counted_and_not_published() {
    let t = TestPrefix::new();
    let port = free_tcp_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let bridge = start_importer(&t, &endpoint);
    let node = sge_ipc::node("sge-bridge-test-sub", t.config()).unwrap();
    let sub = Subscriber::create(&node, &topic::BELIEF_STATE).unwrap();

    let z = zenoh_peer(&endpoint);
    let publisher = z.declare_publisher(services::BELIEF_STATE).wait().unwrap();
    let good = envelope::attachment(services::topic(services::BELIEF_STATE).unwrap());

    // Until the route is up: well-formed samples, sequence 0, 1, ….
    let (got, seq) = until_the_route_is_up(&publisher, &good, &sub, &bridge);
    assert_eq!(got[0].0, SampleHeader::new(got[0].0.sequence, 10, 20, 3));
    assert_eq!(got[0].1.bytes(), BeliefState::new(5).bytes());
    let before = bridge.counts()[0].clone();
    assert_eq!(before.rejected, 0);

    // The foreign ones.
    let foreign = foreign_samples(&good);
    put_all(&publisher, &foreign);
    // Then a good one: zenoh keeps one publisher's order, so once it is
    // here every foreign one was seen.
    publisher
        .put(belief_bytes(999, 77))
        .attachment(good.as_str())
        .wait()
        .unwrap();
    let after = receive_until(&sub, 999);
    let published: Vec<u64> = after.iter().map(|(h, _)| h.sequence).collect();
    assert!(
        published.iter().all(|&s| s < seq || s == 999),
        "a foreign sample was published: {published:?}"
    );
    // The import thread counts a sample after publishing it: the last one
    // may be here before its count. The summary's counts are final (the
    // threads are joined).
    let summary = bridge.finish().unwrap();
    let c = &summary.topics[0];
    assert_eq!(c.rejected, foreign.len() as u64, "{c:?}");
    assert!(
        c.forwarded > before.forwarded && c.forwarded <= seq + 1,
        "{c:?}"
    );
    let last = c.last_error.clone().unwrap_or_default();
    assert!(
        last.contains("refused a sample on sge/belief/state"),
        "{last}"
    );
    let _ = z.close().wait();
}

/// zenoh's access control on an importer: a peer's put on a wildcard over
/// the imported key (which zenoh would deliver to its subscriber) is
/// refused at the transport and counted; the imported key itself crosses.
#[test]
fn a_peer_cannot_publish_past_the_imported_keys() {
    let t = TestPrefix::new();
    let endpoint = format!("tcp/127.0.0.1:{}", free_tcp_port());
    let bridge = start_importer(&t, &endpoint);
    let node = sge_ipc::node("sge-bridge-test-acl", t.config()).unwrap();
    let sub = Subscriber::create(&node, &topic::BELIEF_STATE).unwrap();
    let z = zenoh_peer(&endpoint);
    let publisher = z.declare_publisher(services::BELIEF_STATE).wait().unwrap();
    let good = envelope::attachment(services::topic(services::BELIEF_STATE).unwrap());
    let (_, seq) = until_the_route_is_up(&publisher, &good, &sub, &bridge);
    let before = bridge.refusals();
    assert!(before.counted, "{before:?}");
    // Well-formed belief samples, on keys that include the imported one.
    let wild = ["sge/belief/*", "sge/**", "**"];
    for (i, key) in wild.iter().enumerate() {
        z.put(*key, belief_bytes(500 + i as u64, 1))
            .attachment(good.as_str())
            .wait()
            .unwrap();
    }
    // Then a good one on the key: one session's messages keep their order.
    publisher
        .put(belief_bytes(999, 77))
        .attachment(good.as_str())
        .wait()
        .unwrap();
    let after = receive_until(&sub, 999);
    let published: Vec<u64> = after.iter().map(|(h, _)| h.sequence).collect();
    assert!(
        published.iter().all(|&s| s < seq || s == 999),
        "a sample put on a wildcard was published: {published:?}"
    );
    let denied = bridge.refusals().acl_denied - before.acl_denied;
    assert!(
        denied >= wild.len() as u64,
        "{denied} denied: {:?}",
        bridge.refusals()
    );
    let summary = bridge.finish().unwrap();
    assert_eq!(summary.topics[0].rejected, 0, "{:?}", summary.topics[0]);
    assert!(
        summary.refusals.acl_denied >= wild.len() as u64,
        "{:?}",
        summary.refusals
    );
    let _ = z.close().wait();
}
