//! Issue 23 from outside: a late `sge echo` on a slow state topic, against
//! a test publisher on its own prefix.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use sge_ipc::{topic, Publisher};
use sge_tests::build;
use sge_tests::graph::Graph;
use sge_types::BeliefState;

use super::{sge, text};

/// A late `sge echo --count 1` on a state topic whose publisher published
/// once and stays silent (a belief state that does not change) answers at
/// once, with the old sample and its age; before, it waited for the next
/// sample.
#[test]
fn a_late_echo_on_a_silent_state_topic_answers_at_once_with_the_sample_age() {
    build::ensure_built();
    let g = Graph::new("late_echo");
    let prefix = g.prefix().to_string();
    let stop = Arc::new(AtomicBool::new(false));
    let (cfg, stop2) = (g.config(), stop.clone());
    let (tx, rx) = std::sync::mpsc::channel();
    // The publisher's loop, as the core's: one sample, then serving late
    // subscribers every 10 ms, never publishing again.
    let publisher = std::thread::spawn(move || {
        let node = sge_ipc::node("sge-test-belief", &cfg).expect("node");
        let mut p = Publisher::create(&node, &topic::BELIEF_STATE, 5).expect("publisher");
        p.send_with(1, |b: &mut BeliefState| b.state_id = 42)
            .expect("send");
        tx.send(sge_ipc::now_ns()).expect("published");
        while !stop2.load(Ordering::Relaxed) {
            p.serve_late_subscribers().expect("serve");
            std::thread::sleep(Duration::from_millis(10));
        }
    });
    let published_ns = rx.recv().expect("the publisher published");
    let started_ns = sge_ipc::now_ns();
    let t0 = Instant::now();
    let o = sge(&[
        "echo",
        "sge/belief/state",
        "--prefix",
        &prefix,
        "--count",
        "1",
        "--json",
        "--seconds",
        "10",
    ]);
    let took = t0.elapsed();
    stop.store(true, Ordering::Relaxed);
    publisher.join().expect("publisher thread");
    assert!(o.status.success(), "{}", text(&o));
    let line = String::from_utf8_lossy(&o.stdout);
    let v: serde_json::Value =
        serde_json::from_str(line.trim()).unwrap_or_else(|e| panic!("{e}: {}", text(&o)));
    assert_eq!(v["payload"]["state_id"], 42, "{v}");
    // Promptly: the topic's period here is forever.
    assert!(took < Duration::from_secs(3), "took {took:?}: {}", text(&o));
    // The old sample, marked by its age: published before the echo began.
    let age_ms = v["age_ms"].as_f64().expect("age_ms");
    let before_ms = (started_ns - published_ns) as f64 / 1e6;
    assert!(age_ms >= before_ms, "age {age_ms} ms < {before_ms} ms");
}
