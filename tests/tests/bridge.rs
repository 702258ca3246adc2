//! `sge bridge` (docs/hosts.md): two graphs on one machine, each in its own
//! iceoryx2 prefix, joined by two bridge processes over zenoh TCP on
//! loopback (one listens, one connects; multicast scouting off).
//!
//! - a belief state published on A arrives on B with every byte as sent
//!   (header included), and the real `sge echo --prefix B` decodes it;
//! - a rate limit forwards no more than it allows and counts the rest;
//! - a topic exported before anything publishes it locally loses not even
//!   the first sample of a publisher that comes later and sends at once
//!   (a console's first sentence);
//! - a topic both exported and imported is refused (it would loop).
//!
//! The foreign-sample refusals (wrong type, size, length, wire version) are
//! tested in-process in `tools/bridge/src/tests.rs`, where the test can
//! speak zenoh itself.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use sge_ipc::{topic, Publisher, Subscriber};
use sge_observe::decode::Wire;
use sge_tests::graph::{free_tcp_port, Graph};
use sge_tests::{build, read_json};
use sge_types::belief::BeliefSnapshot;
use sge_types::{BeliefState, SampleHeader, TextLine};

/// The two sides and their bridges (A exports `sge/belief/**` and listens,
/// B imports it and connects); each bridge writes its summary JSON on exit
/// (`a.json`, `b.json`) and is bounded by `--seconds`.
struct Pair {
    a: Graph,
    b: Graph,
}

impl Pair {
    /// `topics`: what A exports and B imports.
    fn start(name: &str, topics: &str, export_extra: &[&str]) -> Self {
        let sge = build::bin("sge");
        let mut a = Graph::new(&format!("{name}_a"));
        let mut b = Graph::new(&format!("{name}_b"));
        let endpoint = format!("tcp/127.0.0.1:{}", free_tcp_port());
        let (pa, pb) = (a.prefix().to_string(), b.prefix().to_string());
        let (ja, jb) = (a.path("a.json"), b.path("b.json"));
        let mut args_a = vec![
            "bridge",
            "--prefix",
            &pa,
            "--export",
            topics,
            "--listen",
            &endpoint,
            "--seconds",
            "90",
            "--stats-every",
            "1",
            "--json",
            ja.to_str().expect("UTF-8 path"),
        ];
        args_a.extend_from_slice(export_extra);
        b.spawn(
            "bridge",
            &sge,
            &[
                "bridge",
                "--prefix",
                &pb,
                "--import",
                topics,
                "--connect",
                &endpoint,
                "--seconds",
                "90",
                "--stats-every",
                "1",
                "--json",
                jb.to_str().expect("UTF-8 path"),
            ],
        );
        // The listener after the connector: the connector retries until
        // its peer is up.
        a.spawn("bridge", &sge, &args_a);
        Self { a, b }
    }

    /// SIGINT to both bridges; their summaries.
    fn stop(&mut self) -> (serde_json::Value, serde_json::Value) {
        let mut out = Vec::new();
        for (g, file) in [(&mut self.a, "a.json"), (&mut self.b, "b.json")] {
            g.signal("bridge", libc::SIGINT);
            let status = g.wait("bridge", Duration::from_secs(20));
            assert!(
                status.is_some_and(|s| s.success()),
                "the bridge did not exit cleanly ({status:?}):\n{}",
                g.log("bridge")
            );
            out.push(read_json(&g.path(file)));
        }
        let b = out.pop().unwrap_or_default();
        let a = out.pop().unwrap_or_default();
        (a, b)
    }
}

fn belief(state_id: u64) -> BeliefState {
    let mut s = BeliefState::new(state_id);
    for id in [7, 9] {
        s.try_push(BeliefSnapshot::new(id))
            .expect("room for two beliefs");
    }
    s
}

fn topic_counts<'a>(summary: &'a serde_json::Value, topic: &str) -> &'a serde_json::Value {
    summary["topics"]
        .as_array()
        .and_then(|t| t.iter().find(|x| x["topic"] == topic))
        .unwrap_or_else(|| panic!("no {topic} in {summary}"))
}

#[test]
fn a_belief_state_crosses_two_bridges_byte_for_byte_and_sge_echo_decodes_it() {
    let mut pair = Pair::start("bridge_belief", "sge/belief/**", &[]);
    let pub_node = pair.a.node("test-belief-pub");
    let mut publisher = Publisher::create(&pub_node, &topic::BELIEF_STATE, 42).unwrap();
    // The same samples on A, as the graph there sees them.
    let near = Subscriber::create(&pub_node, &topic::BELIEF_STATE).unwrap();
    let sub_node = pair.b.node("test-belief-sub");
    let sub = Subscriber::create(&sub_node, &topic::BELIEF_STATE).unwrap();

    // Publish until the first one is through (the bridges connect).
    let mut sent: HashMap<u64, (SampleHeader, Vec<u8>)> = HashMap::new();
    let mut got: Vec<(SampleHeader, Vec<u8>)> = Vec::new();
    let end = Instant::now() + Duration::from_secs(30);
    let mut id = 1000;
    while got.is_empty() {
        assert!(
            Instant::now() < end,
            "nothing crossed in 30 s:\n{}\n{}",
            pair.a.log("bridge"),
            pair.b.log("bridge")
        );
        publisher
            .send_copy(belief(id), sge_ipc::now_ns() - 1_000)
            .unwrap();
        id += 1;
        sub.wait(Duration::from_millis(50)).unwrap();
        near.drain(|h, b| {
            sent.insert(h.sequence, (*h, b.bytes().to_vec()));
        })
        .unwrap();
        sub.drain(|h, b| got.push((*h, b.bytes().to_vec())))
            .unwrap();
    }
    near.drain(|h, b| {
        sent.insert(h.sequence, (*h, b.bytes().to_vec()));
    })
    .unwrap();
    // Every received sample is one that was sent, payload bytes equal, and
    // its header is the publisher's (sequence, source, times unchanged).
    for (h, payload) in &got {
        let (want_h, want) = sent.get(&h.sequence).expect("a sequence that was sent");
        assert_eq!(h.bytes(), want_h.bytes(), "header of seq {}", h.sequence);
        assert_eq!(payload, want, "payload of seq {}", h.sequence);
        assert_eq!(h.source_id, 42);
        assert!(h.born_at_ns < h.published_at_ns, "{h:?}");
    }
    assert_eq!(got[0].1.len(), size_of::<BeliefState>());

    // The real `sge echo` on the far prefix decodes the belief state; the
    // publisher keeps going meanwhile (echo prints the first it gets).
    let sge = build::bin("sge");
    let pb = pair.b.prefix().to_string();
    pair.b.spawn(
        "echo",
        &sge,
        &[
            "echo",
            "sge/belief/state",
            "--prefix",
            &pb,
            "--count",
            "1",
            "--json",
            "--seconds",
            "30",
        ],
    );
    let end = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(s) = pair.b.wait("echo", Duration::from_millis(50)) {
            break s;
        }
        assert!(Instant::now() < end, "sge echo printed nothing");
        publisher.send_copy(belief(id), sge_ipc::now_ns()).unwrap();
        id += 1;
    };
    let out = pair.b.log("echo");
    assert!(status.success(), "sge echo failed:\n{out}");
    let line = out
        .lines()
        .find(|l| l.starts_with('{'))
        .unwrap_or_else(|| panic!("no JSON line from sge echo:\n{out}"));
    let v: serde_json::Value = serde_json::from_str(line).unwrap();
    assert_eq!(v["topic"], "sge/belief/state");
    assert_eq!(v["header"]["source_id"], 42);
    let state_id = v["payload"]["state_id"].as_u64().expect("a state id");
    assert!((1000..id).contains(&state_id), "{v}");
    assert_eq!(v["payload"]["belief_count"], 2);
    assert_eq!(v["payload"]["beliefs"][1]["belief_id"], 9);
    assert!(v.get("problems").is_none(), "{v}");

    let (a, b) = pair.stop();
    let (ea, ib) = (
        topic_counts(&a, "sge/belief/state"),
        topic_counts(&b, "sge/belief/state"),
    );
    assert_eq!(ea["direction"], "export");
    assert_eq!(ib["direction"], "import");
    assert!(ea["forwarded"].as_u64() >= Some(1), "{a}");
    assert!(ib["forwarded"].as_u64() >= Some(1), "{b}");
    assert!(
        ib["forwarded"].as_u64() <= ea["forwarded"].as_u64(),
        "{a}\n{b}"
    );
    assert_eq!(ib["rejected"], 0, "{b}");
}

#[test]
fn a_rate_limit_is_honoured_and_what_it_cuts_is_counted() {
    let mut pair = Pair::start(
        "bridge_rate",
        "sge/belief/**",
        &["--rate", "sge/belief/state=5"],
    );
    let pub_node = pair.a.node("test-rate-pub");
    let mut publisher = Publisher::create(&pub_node, &topic::BELIEF_STATE, 5).unwrap();
    let sub_node = pair.b.node("test-rate-sub");
    let sub = Subscriber::create(&sub_node, &topic::BELIEF_STATE).unwrap();
    let mut received = 0u64;
    let end = Instant::now() + Duration::from_secs(30);
    while received == 0 {
        assert!(
            Instant::now() < end,
            "nothing crossed:\n{}",
            pair.a.log("bridge")
        );
        publisher.send_copy(belief(1), sge_ipc::now_ns()).unwrap();
        sub.wait(Duration::from_millis(10)).unwrap();
        received += sub.drain(|_, _| {}).unwrap() as u64;
    }
    // 2 s at about 100 Hz: the bridge may forward about 10 of those.
    let t0 = Instant::now();
    let mut published = 0u64;
    while t0.elapsed() < Duration::from_secs(2) {
        publisher.send_copy(belief(2), sge_ipc::now_ns()).unwrap();
        published += 1;
        sub.wait(Duration::from_millis(10)).unwrap();
        received += sub.drain(|_, _| {}).unwrap() as u64;
    }
    let (a, b) = pair.stop();
    let ea = topic_counts(&a, "sge/belief/state");
    let seconds = a["seconds"].as_f64().expect("seconds");
    let forwarded = ea["forwarded"].as_u64().expect("forwarded");
    let cut = ea["rate_limited"].as_u64().expect("rate_limited");
    assert_eq!(ea["max_hz"], 5.0);
    assert!(published > 100, "the test published only {published}");
    // At most one per 200 ms over the bridge's life (plus the first).
    assert!(
        (forwarded as f64) <= 5.0 * seconds + 1.0,
        "{forwarded} forwarded in {seconds} s at 5 Hz"
    );
    assert!(
        cut >= published - 5 * 3,
        "only {cut} of {published} cut: {a}"
    );
    let ib = topic_counts(&b, "sge/belief/state");
    assert!(ib["forwarded"].as_u64() <= Some(forwarded), "{b}");
    assert!(
        received <= forwarded && received >= 1,
        "received {received}"
    );
}

/// Publishes belief states on A until one is through: both bridges are up
/// and connected.
fn until_connected(pair: &Pair, name: &str) {
    let node = pair.a.node(&format!("{name}-pub"));
    let mut publisher = Publisher::create(&node, &topic::BELIEF_STATE, 3).unwrap();
    let sub_node = pair.b.node(&format!("{name}-sub"));
    let sub = Subscriber::create(&sub_node, &topic::BELIEF_STATE).unwrap();
    let end = Instant::now() + Duration::from_secs(30);
    while sub.drain(|_, _| {}).unwrap() == 0 {
        assert!(
            Instant::now() < end,
            "nothing crossed in 30 s:\n{}\n{}",
            pair.a.log("bridge"),
            pair.b.log("bridge")
        );
        publisher.send_copy(belief(1), sge_ipc::now_ns()).unwrap();
        sub.wait(Duration::from_millis(50)).unwrap();
    }
}

#[test]
fn a_late_publishers_first_sample_crosses() {
    let mut pair = Pair::start("bridge_late", "sge/belief/**,sge/speech/text", &[]);
    until_connected(&pair, "test-late");
    let sub_node = pair.b.node("test-late-text-sub");
    let sub = Subscriber::create(&sub_node, &topic::SPEECH_TEXT).unwrap();
    // Nothing published sge/speech/text on A before: one publisher, one
    // line, sent the moment the port exists (as `sge console` does).
    let pub_node = pair.a.node("test-late-text-pub");
    let mut publisher = Publisher::create(&pub_node, &topic::SPEECH_TEXT, 0xC0).unwrap();
    let line = TextLine::new(
        sge_types::FixedStr::new("Leo, try to press the button").unwrap(),
        sge_ipc::now_ns(),
    );
    publisher.send_copy(line, sge_ipc::now_ns()).unwrap();
    let mut got = Vec::new();
    let end = Instant::now() + Duration::from_secs(10);
    while got.is_empty() && Instant::now() < end {
        sub.wait(Duration::from_millis(50)).unwrap();
        sub.drain(|h, t| got.push((h.source_id, t.text.to_string())))
            .unwrap();
    }
    let (a, _) = pair.stop();
    assert_eq!(
        got,
        vec![(0xC0, "Leo, try to press the button".to_string())],
        "the first line did not cross: {a}"
    );
}

#[test]
fn a_topic_both_exported_and_imported_is_refused() {
    let sge = build::bin("sge");
    let g = Graph::new("bridge_loop");
    let out = std::process::Command::new(&sge)
        .args([
            "bridge",
            "--prefix",
            g.prefix(),
            "--export",
            "sge/belief/state",
            "--import",
            "sge/belief/**",
            "--listen",
            "tcp/127.0.0.1:0",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("sge/belief/state is in --export and --import"),
        "{err}"
    );
}
