//! `sge echo`, `sge hz`, `sge top`, `sge run --record` and `sge replay`
//! against a real graph (docs/introspection.md).
//!
//! One 20 s SELF `sge run --record` of the shipped graph, shared by the
//! tests of this file (a `OnceLock`); while it runs, `sge hz`, `sge echo`
//! and `sge top --snapshot` look at it from outside; afterwards the MCAP
//! file is read with the `mcap` crate and replayed into a second prefix,
//! where `sge hz` measures the replayed mocap rate. Wall time: about 30 s.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::Duration;

use sge_tests::graph::Graph;
use sge_tests::{build, procs, read_json};

const SECONDS: u64 = 20;

struct Observed {
    summary: serde_json::Value,
    hz: serde_json::Value,
    /// The mocap rate over the same seconds, from the test's own subscriber.
    hz_side_by_side: f64,
    echo_json: String,
    top: String,
    mcap: PathBuf,
    exit_ok: bool,
    log: String,
    missing_topic: Output,
    replay_hz: serde_json::Value,
    replay_out: String,
    // Keeps the folder (and the MCAP file) until the end of the test binary.
    _g: Graph,
}

fn sge(args: &[&str]) -> Output {
    Command::new(build::bin("sge-tools", "sge"))
        .args(args)
        .output()
        .expect("run sge")
}

fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Waits until `sge echo TOPIC --count 1` on `prefix` succeeds (the topic
/// exists and publishes).
fn wait_for_topic(prefix: &str, topic: &str) -> bool {
    procs::wait_until(Duration::from_secs(30), || {
        sge(&[
            "echo",
            topic,
            "--prefix",
            prefix,
            "--count",
            "1",
            "--seconds",
            "2",
        ])
        .status
        .success()
    })
}

fn hz_json(prefix: &str, topic: &str, seconds: &str) -> serde_json::Value {
    let o = sge(&[
        "hz",
        topic,
        "--prefix",
        prefix,
        "--seconds",
        seconds,
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&o)))
}

/// `sge hz sge/mocap/frame --seconds 4 --json`, and the rate the test's own
/// subscriber measures while it runs: (n − 1) / (last − first publish time).
fn hz_side_by_side(g: &Graph, prefix: &str) -> (serde_json::Value, f64) {
    let node = g.node("sge-test-hz-observer");
    let sub = sge_ipc::Subscriber::create(&node, &sge_ipc::topic::MOCAP_FRAME).unwrap();
    let mut child = Command::new(build::bin("sge-tools", "sge"))
        .args([
            "hz",
            "sge/mocap/frame",
            "--prefix",
            prefix,
            "--seconds",
            "4",
            "--json",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn sge hz");
    let mut stamps = Vec::new();
    while child.try_wait().expect("wait for sge hz").is_none() {
        sub.drain(|h, _| stamps.push(h.published_at_ns)).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    let o = child.wait_with_output().expect("sge hz output");
    assert!(o.status.success(), "{}", text(&o));
    let hz: serde_json::Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&o)));
    assert!(
        stamps.len() > 10,
        "the test's subscriber got {} samples",
        stamps.len()
    );
    let span = (stamps[stamps.len() - 1] - stamps[0]) as f64 / 1e9;
    (hz, (stamps.len() - 1) as f64 / span)
}

fn observed() -> &'static Observed {
    static RUN: OnceLock<Observed> = OnceLock::new();
    RUN.get_or_init(|| {
        build::ensure_built(build::GRAPH_PACKAGES);
        let mut g = Graph::new("introspect");
        let prefix = g.prefix().to_string();
        let json = g.path("summary.json");
        let mcap = g.path("run.mcap");
        let run_dir = g.path("run");
        let bin_dir = build::profile_dir();
        let p = |p: &Path| p.to_str().expect("UTF-8 path").to_owned();
        let seconds = SECONDS.to_string();
        let args = [
            "run",
            "--condition",
            "self",
            "--seconds",
            &seconds,
            "--prefix",
            &prefix,
            "--vicon-port",
            "0",
            "--json",
            &p(&json),
            "--record",
            &p(&mcap),
            "--run-dir",
            &p(&run_dir),
            "--bin-dir",
            &p(&bin_dir),
            "--no-build",
            "--quiet",
        ];
        let sge_bin = build::bin("sge-tools", "sge");
        g.spawn("run", &sge_bin, &args);
        let missing_topic = sge(&["hz", "sge/mocap/frame", "--prefix", "sge_st_nobody_here_"]);
        assert!(
            wait_for_topic(&prefix, "sge/mocap/frame"),
            "{}",
            g.log("run")
        );
        let (hz, hz_side_by_side) = hz_side_by_side(&g, &prefix);
        assert!(
            wait_for_topic(&prefix, "sge/learner/event"),
            "{}",
            g.log("run")
        );
        let echo = sge(&[
            "echo",
            "sge/learner/event",
            "--prefix",
            &prefix,
            "--count",
            "3",
            "--json",
        ]);
        assert!(echo.status.success(), "{}", text(&echo));
        let top = sge(&["top", "--prefix", &prefix, "--snapshot", "3"]);
        assert!(top.status.success(), "{}", text(&top));
        let status = g.wait("run", Duration::from_secs(SECONDS + 40));
        let exit_ok = status.is_some_and(|s| s.success());
        let log = g.log("run") + &sge_tests::tail_logs(&run_dir, 20);
        let summary = read_json(&json);

        // Replay the mocap and learner topics into a second prefix at 2x.
        let replay_prefix = format!("{prefix}replay_");
        sge_ipc::remove_prefix_files(&replay_prefix);
        let rp = replay_prefix.clone();
        let file = p(&mcap);
        let replay = std::thread::spawn(move || {
            sge(&[
                "replay",
                &file,
                "--prefix",
                &rp,
                "--speed",
                "2",
                "--topics",
                "sge/mocap/frame,sge/learner/event",
            ])
        });
        assert!(wait_for_topic(&replay_prefix, "sge/mocap/frame"));
        let replay_hz = hz_json(&replay_prefix, "sge/mocap/frame", "2");
        let out = replay.join().expect("replay thread");
        assert!(out.status.success(), "{}", text(&out));
        sge_ipc::remove_prefix_files(&replay_prefix);
        Observed {
            summary,
            hz,
            hz_side_by_side,
            echo_json: String::from_utf8_lossy(&echo.stdout).into_owned(),
            top: String::from_utf8_lossy(&top.stdout).into_owned(),
            mcap,
            exit_ok,
            log,
            missing_topic,
            replay_hz,
            replay_out: String::from_utf8_lossy(&out.stdout).into_owned(),
            _g: g,
        }
    })
}

#[test]
fn hz_reports_the_mocap_rate_of_about_100_hz() {
    let o = observed();
    let rate = o.hz["rate_hz"].as_f64().unwrap();
    // The same stream measured side by side by the test's own subscriber:
    // hz must agree with it whatever the machine's load does to the stream.
    let ours = o.hz_side_by_side;
    assert!(
        (rate - ours).abs() <= 0.05 * ours,
        "sge hz {rate:.2} Hz, the test's subscriber {ours:.2} Hz: {}",
        o.hz
    );
    // 100 Hz from the world's Vicon stream; a generous band, as a loaded
    // 2-core machine slows the simulator (docs/introspection.md has the
    // figure measured in release: 100.01 Hz).
    assert!((60.0..=115.0).contains(&rate), "{}", o.hz);
    assert!(o.hz["samples"].as_u64().unwrap() >= 200, "{}", o.hz);
    assert_eq!(o.hz["restarts"], 0, "{}", o.hz);
    assert!(o.hz["age_ms"].as_f64().unwrap() < 1000.0, "{}", o.hz);
    assert!(o.hz["attach_ms"].as_f64().is_some(), "{}", o.hz);
}

#[test]
fn a_missing_topic_is_a_clear_error() {
    let o = observed();
    assert!(!o.missing_topic.status.success());
    let err = String::from_utf8_lossy(&o.missing_topic.stderr);
    assert!(
        err.contains("no such topic sge/mocap/frame on prefix sge_st_nobody_here_ (is sge run running with --prefix sge_st_nobody_here_?)"),
        "{err}"
    );
}

#[test]
fn echo_decodes_learner_events_as_json() {
    let o = observed();
    let lines: Vec<serde_json::Value> = o
        .echo_json
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    assert_eq!(lines.len(), 3, "{}", o.echo_json);
    for v in &lines {
        assert_eq!(v["topic"], "sge/learner/event");
        let kind = v["payload"]["kind"].as_str().unwrap();
        assert!(!kind.starts_with("unknown"), "{v}");
        assert!(v["header"]["sequence"].is_u64());
        assert!(v.get("problems").is_none(), "{v}");
    }
}

#[test]
fn top_shows_the_processes_topics_and_learner() {
    let o = observed();
    for name in ["sge-core", "sge-vicon", "sge-world", "sge-run"] {
        assert!(o.top.contains(name), "{name} in\n{}", o.top);
    }
    let mocap = o
        .top
        .lines()
        .find(|l| l.contains("sge/mocap/frame"))
        .unwrap_or_else(|| panic!("no mocap row in\n{}", o.top));
    let rate: f64 = mocap
        .trim_start_matches('│')
        .split_whitespace()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no rate in {mocap}"));
    assert!((50.0..=130.0).contains(&rate), "{mocap}");
    assert!(
        o.top.contains("novelty") && o.top.contains("behavior"),
        "{}",
        o.top
    );
}

#[test]
fn the_recording_has_every_topic_with_a_schema_and_the_runs_counts() {
    let o = observed();
    assert!(o.exit_ok, "{}", o.log);
    let buf = std::fs::read(&o.mcap).unwrap();
    let summary = mcap::Summary::read(&buf)
        .unwrap()
        .expect("a summary section");
    let stats = summary.stats.as_ref().expect("statistics");
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    for (id, ch) in &summary.channels {
        let schema = ch
            .schema
            .as_ref()
            .unwrap_or_else(|| panic!("{} has no schema", ch.topic));
        assert!(!schema.data.is_empty(), "{}", ch.topic);
        if ch.message_encoding == "sge-repr-c" {
            // A channel without messages has no count.
            let n = stats.channel_message_counts.get(id).copied().unwrap_or(0);
            counts.insert(ch.topic.clone(), n);
        }
    }
    for t in sge_types::services::TOPICS {
        assert!(counts.contains_key(t.service), "no channel {}", t.service);
    }
    for kind in ["foxglove.FrameTransforms", "foxglove.RawImage"] {
        assert!(
            summary.schemas.values().any(|s| s.name == kind),
            "no {kind} schema"
        );
    }
    let samples = o.summary["samples"].as_object().expect("samples");
    assert!(!samples.is_empty());
    for (topic, n) in samples {
        let run = n.as_u64().unwrap();
        let rec = counts[topic];
        let tolerance = (run as f64 * 0.01).ceil() as u64;
        assert!(
            rec.abs_diff(run) <= tolerance.max(1),
            "{topic}: recorded {rec}, the run counted {run}"
        );
    }
    assert!(counts["sge/mocap/frame"] > 1000, "{counts:?}");
    // A raw message is the user header, then the payload, at full size.
    let mocap_id = summary
        .channels
        .values()
        .find(|c| c.topic == "sge/mocap/frame")
        .unwrap()
        .id;
    let first = mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap())
        .find(|m| m.channel.id == mocap_id)
        .unwrap();
    assert_eq!(
        first.data.len(),
        size_of::<sge_types::SampleHeader>() + size_of::<sge_types::MocapFrame>()
    );
}

#[test]
fn a_replay_at_twice_the_speed_publishes_mocap_at_about_200_hz() {
    let o = observed();
    let rate = o.replay_hz["rate_hz"].as_f64().unwrap();
    assert!((150.0..=250.0).contains(&rate), "{}", o.replay_hz);
    assert!(o.replay_out.contains("sge/mocap/frame"), "{}", o.replay_out);
    // The replay publishes every recorded sample; the observing `sge hz`
    // has a 4-sample buffer (the topic's QoS, safe overflow), so on a loaded
    // machine it may drop one while descheduled at 200 Hz. Bound, not zero.
    let lost = o.replay_hz["lost"].as_u64().unwrap();
    let samples = o.replay_hz["samples"].as_u64().unwrap();
    assert!(samples > 100, "{}", o.replay_hz);
    assert!(lost * 100 <= samples, "lost more than 1 %: {}", o.replay_hz);
}
