//! The core does not storm a failing device, and the run counts only its
//! own graph's statuses (docs/faults.md, "a device that refuses or fails
//! every command", "a foreign publisher on the graph's topics"). Each test
//! runs the fast default graph (1 s actions) with a `sge mock topic` that
//! starts once the graph is up. Wall time: about 20 s each.

use std::time::Duration;

use sge_tests::graph::Graph;
use sge_tests::{build, procs, read_json, spawn_guide_run, tail_logs};

/// Waits until the run's console says its processes started.
fn wait_started(g: &Graph) {
    let started = procs::wait_until(Duration::from_secs(60), || {
        g.log("run").contains("processes started")
    });
    assert!(started, "the graph did not start:\n{}", g.log("run"));
}

/// Starts `sge mock topic TOPIC --behavior BEHAVIOR` on the graph's prefix.
fn mock(g: &mut Graph, topic: &str, behavior: &str, seconds: &str) {
    let sge = build::bin("sge");
    let prefix = g.prefix().to_string();
    g.spawn(
        "mock",
        &sge,
        &[
            "mock",
            "topic",
            topic,
            "--prefix",
            &prefix,
            "--behavior",
            behavior,
            "--seconds",
            seconds,
        ],
    );
}

/// Waits for the run's end and returns its summary and its logs.
fn finish(g: &mut Graph) -> (serde_json::Value, String) {
    let status = g.wait("run", Duration::from_secs(120));
    let logs = format!("{}\n{}", g.log("run"), tail_logs(&g.path("run"), 30));
    assert!(status.is_some(), "sge run did not end:\n{logs}");
    (read_json(&g.path("summary.json")), logs)
}

#[test]
fn a_device_that_refuses_every_command_gets_a_trickle_not_a_storm() {
    build::ensure_built();
    let mut g = Graph::new("storm_refuse");
    spawn_guide_run(&mut g, 16);
    wait_started(&g);
    // A second publisher on the world's actuation topic: the world refuses
    // every actuation while it is there, so every action fails at once.
    mock(&mut g, "sge/sim/actuation", "nominal", "30");
    let (s, logs) = finish(&mut g);
    let commands = s["samples"]["sge/motor/command"].as_u64().unwrap_or(0);
    let refused = s["actions_refused"].as_u64().unwrap_or(0);
    // Back-off 200 ms doubling to 5 s after each failure, at most 5 a second:
    // over 16 s, a few tens at the very most (the old core sent thousands).
    assert!(commands <= 30, "{commands} commands in 16 s\n{logs}");
    assert!(
        refused + s["actions_executed"].as_u64().unwrap_or(0) <= commands,
        "more answers than commands\n{logs}"
    );
    assert_eq!(s["rate_limited"], 0, "the core's own ceiling held\n{logs}");
}

#[test]
fn a_flood_of_foreign_statuses_is_counted_apart() {
    build::ensure_built();
    let mut g = Graph::new("storm_foreign");
    spawn_guide_run(&mut g, 14);
    wait_started(&g);
    mock(&mut g, "sge/motor/status", "flood", "4");
    let (s, logs) = finish(&mut g);
    let commands = s["samples"]["sge/motor/command"].as_u64().unwrap_or(0);
    let executed = s["actions_executed"].as_u64().unwrap_or(0);
    let foreign = s["foreign_statuses"].as_u64().unwrap_or(0);
    assert!(foreign > 100, "{foreign} foreign statuses\n{logs}");
    assert!(
        executed <= commands,
        "{executed} actions counted from {commands} commands\n{logs}"
    );
    assert!(executed > 0, "the graph's own actions still count\n{logs}");
}
