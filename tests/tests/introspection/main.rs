//! `sge echo`, `sge hz`, `sge top`, `sge run --record --foxglove`,
//! `sge replay` and `sge replay --learner` against a real graph
//! (docs/introspection.md).
//!
//! One 20 s SELF `sge run --record --foxglove` of the shipped graph, shared
//! by the tests of this file (a `OnceLock`); while it runs, `sge hz`, `sge
//! echo` and `sge top --snapshot` look at it from outside and a WebSocket
//! client speaks the Foxglove protocol to its live view; afterwards the
//! MCAP file is read with the `mcap` crate, replayed into a second prefix
//! (where `sge hz` measures the replayed mocap rate), and replayed through a
//! fresh learner (`--learner`), as recorded, with a changed learner, and cut
//! so that it cannot be replayed. Wall time: about 35 s.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::Duration;

use sge_tests::graph::Graph;
use sge_tests::{build, procs, read_json};

mod foxglove_client;
mod verbs;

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
    /// What a Foxglove WebSocket client saw of `sge run --foxglove`.
    foxglove: foxglove_client::Seen,
    // Keeps the folder (and the MCAP file) until the end of the test binary.
    _g: Graph,
}

fn sge(args: &[&str]) -> Output {
    Command::new(build::bin("sge"))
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
    let mut child = Command::new(build::bin("sge"))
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

/// The live view channels the Foxglove client subscribes to: the learner's
/// drives and the mocap frames' JSON mirror.
const FOXGLOVE_SUBSCRIBED: [&str; 2] = ["sge/learner/drives", "sge/mocap/frame/json"];

/// The port in `sge run --foxglove`'s line "live view for Foxglove on
/// ws://127.0.0.1:PORT".
fn live_view_port(log: &str) -> Option<u16> {
    let rest = log
        .split("live view for Foxglove on ws://127.0.0.1:")
        .nth(1)?;
    rest.split(|c: char| !c.is_ascii_digit())
        .next()?
        .parse()
        .ok()
}

fn observed() -> &'static Observed {
    static RUN: OnceLock<Observed> = OnceLock::new();
    RUN.get_or_init(observe_a_recorded_run)
}

/// A path as an owned UTF-8 argument.
fn arg(p: &Path) -> String {
    p.to_str().expect("UTF-8 path").to_owned()
}

/// Starts the SELF `sge run --record --foxglove` of the shipped graph (process `run` in `g`).
fn spawn_recorded_run(g: &mut Graph, json: &Path, mcap: &Path, run_dir: &Path) {
    let prefix = g.prefix().to_string();
    let bin_dir = build::profile_dir();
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
        &arg(json),
        "--record",
        &arg(mcap),
        "--foxglove",
        "--foxglove-port",
        "0",
        "--run-dir",
        &arg(run_dir),
        "--bin-dir",
        &arg(&bin_dir),
        "--no-build",
        "--quiet",
    ];
    let sge_bin = build::bin("sge");
    g.spawn("run", &sge_bin, &args);
}

/// Waits for the live view's port in the run's log (0 asked: the one it bound is printed).
fn wait_for_live_view_port(g: &Graph) -> u16 {
    let mut port = None;
    procs::wait_until(Duration::from_secs(10), || {
        port = live_view_port(&g.log("run"));
        port.is_some()
    });
    port.unwrap_or_else(|| panic!("no live view port in\n{}", g.log("run")))
}

/// `sge echo` of three learner events as JSON, once the topic publishes.
fn echo_learner_events(g: &Graph, prefix: &str) -> Output {
    assert!(
        wait_for_topic(prefix, "sge/learner/event"),
        "{}",
        g.log("run")
    );
    let echo = sge(&[
        "echo",
        "sge/learner/event",
        "--prefix",
        prefix,
        "--count",
        "3",
        "--json",
    ]);
    assert!(echo.status.success(), "{}", text(&echo));
    echo
}

/// Replays mocap and learner topics at 2x into a second prefix; its `sge hz`, the replay's output.
fn replay_into_a_second_prefix(prefix: &str, mcap: &Path) -> (serde_json::Value, Output) {
    // Replay the mocap and learner topics into a second prefix at 2x.
    let replay_prefix = format!("{prefix}replay_");
    let _ = sge_ipc::remove_prefix_files(&replay_prefix);
    let rp = replay_prefix.clone();
    let file = arg(mcap);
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
    let _ = sge_ipc::remove_prefix_files(&replay_prefix);
    (replay_hz, out)
}

/// Runs the recorded graph, looks at it from outside while it runs, then replays its recording.
fn observe_a_recorded_run() -> Observed {
    build::ensure_built();
    let mut g = Graph::new("introspect");
    let prefix = g.prefix().to_string();
    let json = g.path("summary.json");
    let mcap = g.path("run.mcap");
    let run_dir = g.path("run");
    spawn_recorded_run(&mut g, &json, &mcap, &run_dir);
    let missing_topic = sge(&["hz", "sge/mocap/frame", "--prefix", "sge_st_nobody_here_"]);
    assert!(
        wait_for_topic(&prefix, "sge/mocap/frame"),
        "{}",
        g.log("run")
    );
    let port = wait_for_live_view_port(&g);
    let (hz, hz_side_by_side) = hz_side_by_side(&g, &prefix);
    let echo = echo_learner_events(&g, &prefix);
    let top = sge(&["top", "--prefix", &prefix, "--snapshot", "3"]);
    assert!(top.status.success(), "{}", text(&top));
    // After the rate measurements: a subscribed live view converts
    // mocap frames to JSON in `sge run`, CPU the simulator would miss.
    let foxglove = foxglove_client::observe(port, &FOXGLOVE_SUBSCRIBED, Duration::from_secs(15));
    let status = g.wait("run", Duration::from_secs(SECONDS + 40));
    let exit_ok = status.is_some_and(|s| s.success());
    let log = g.log("run") + &sge_tests::tail_logs(&run_dir, 20);
    let summary = read_json(&json);

    let (replay_hz, out) = replay_into_a_second_prefix(&prefix, &mcap);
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
        foxglove,
        _g: g,
    }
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

/// `sge info FILE.mcap --json` says what the `mcap` crate reads of the
/// recording: channels and their counts, duration, schemas, size; a file
/// that is not MCAP is a clear error.
#[test]
fn info_describes_the_recording() {
    let o = observed();
    let buf = std::fs::read(&o.mcap).unwrap();
    let summary = mcap::Summary::read(&buf).unwrap().expect("a summary");
    let stats = summary.stats.as_ref().expect("statistics");
    let out = sge(&["info", &arg(&o.mcap), "--json"]);
    assert!(out.status.success(), "{}", text(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["bytes"], buf.len() as u64, "{v}");
    assert_eq!(v["messages"], stats.message_count, "{v}");
    assert_eq!(v["start_ns"], stats.message_start_time, "{v}");
    let channels = v["channels"].as_array().expect("channels");
    assert_eq!(channels.len(), summary.channels.len());
    for c in channels {
        let id = c["id"].as_u64().unwrap() as u16;
        let n = stats.channel_message_counts.get(&id).copied().unwrap_or(0);
        assert_eq!(c["messages"], n, "{c}");
        assert_eq!(c["topic"], summary.channels[&id].topic.as_str(), "{c}");
    }
    let duration = v["duration_s"].as_f64().unwrap();
    assert!(
        (SECONDS as f64 * 0.5..=SECONDS as f64 + 5.0).contains(&duration),
        "{v}"
    );
    assert!(
        v["schemas"]
            .as_array()
            .unwrap()
            .iter()
            .any(|s| s == "foxglove.RawImage"),
        "{v}"
    );
    assert_eq!(
        v["metadata"]["sge"]["format"], "docs/introspection.md",
        "{v}"
    );
    let text_out = sge(&["info", &arg(&o.mcap)]);
    let t = String::from_utf8_lossy(&text_out.stdout);
    assert!(
        t.contains("sge/mocap/frame") && t.contains("duration:"),
        "{t}"
    );
    // Not MCAP.
    let bad = o.mcap.with_extension("txt");
    std::fs::write(&bad, "not a recording").unwrap();
    let e = sge(&["info", &arg(&bad)]);
    assert_eq!(e.status.code(), Some(1), "{}", text(&e));
    assert!(
        String::from_utf8_lossy(&e.stderr).contains("is not a readable MCAP file"),
        "{}",
        text(&e)
    );
}

#[test]
fn a_replay_at_twice_the_speed_publishes_mocap_at_about_200_hz() {
    let o = observed();
    let rate = o.replay_hz["rate_hz"].as_f64().unwrap();
    // Twice the recorded rate (about 2 × 100 Hz; the recording's own rate,
    // so that a world slowed by a loaded machine does not count against
    // the replay's pacing).
    let recorded = recorded_rate_hz(&o.mcap, "sge/mocap/frame");
    let ratio = rate / recorded;
    assert!(
        (1.5..=2.5).contains(&ratio),
        "replayed at {rate:.1} Hz, recorded at {recorded:.1} Hz: {}",
        o.replay_hz
    );
    assert!((100.0..=250.0).contains(&rate), "{}", o.replay_hz);
    assert!(o.replay_out.contains("sge/mocap/frame"), "{}", o.replay_out);
    // The replay publishes every recorded sample; the observing `sge hz`
    // has a 4-sample buffer (the topic's QoS, safe overflow), so on a loaded
    // machine it may drop one while descheduled at 200 Hz. Bound, not zero.
    let lost = o.replay_hz["lost"].as_u64().unwrap();
    let samples = o.replay_hz["samples"].as_u64().unwrap();
    assert!(samples > 100, "{}", o.replay_hz);
    assert!(lost * 100 <= samples, "lost more than 1 %: {}", o.replay_hz);
}

/// The rate of `topic` in the recording: messages over their log-time span.
fn recorded_rate_hz(mcap: &Path, topic: &str) -> f64 {
    let buf = std::fs::read(mcap).unwrap();
    let times: Vec<u64> = mcap::MessageStream::new(&buf)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == topic)
        .map(|m| m.log_time)
        .collect();
    let (first, last) = (times.iter().min().unwrap(), times.iter().max().unwrap());
    (times.len() - 1) as f64 / ((last - first) as f64 / 1e9)
}

#[test]
fn the_foxglove_live_view_advertises_every_channel_and_sends_decodable_messages() {
    let o = observed();
    let f = &o.foxglove;
    assert!(f.error.is_none(), "{:?}: {f:?}", f.error);
    assert_eq!(
        f.subprotocol.as_deref(),
        Some(foxglove_client::SUBPROTOCOL),
        "{f:?}"
    );
    assert!(f.server_name.is_some(), "no serverInfo: {f:?}");
    // The protocol's older name is refused (docs/introspection.md).
    assert!(
        f.legacy_handshake
            .as_deref()
            .is_some_and(|e| e.contains("400")),
        "{:?}",
        f.legacy_handshake
    );
    let topics: Vec<&str> = f.channels.iter().map(|c| c.topic.as_str()).collect();
    // Every topic's channels, as the recorder writes them, and the drives.
    for t in sge_types::services::TOPICS {
        for spec in sge_observe::mcap_schema::channels_of(t, true) {
            let c = f
                .channels
                .iter()
                .find(|c| c.topic == spec.topic)
                .unwrap_or_else(|| panic!("{} not advertised in {topics:?}", spec.topic));
            assert_eq!(c.encoding, spec.message_encoding, "{c:?}");
            assert_eq!(c.schema_name, spec.schema_name, "{c:?}");
            assert_eq!(c.schema_encoding, spec.schema_encoding, "{c:?}");
            assert!(c.has_schema, "{c:?}");
        }
    }
    for (topic, schema) in [
        ("sge/mocap/frame/tf", "foxglove.FrameTransforms"),
        ("sge/camera/frame/image", "foxglove.RawImage"),
        ("sge/learner/drives", "sge.Drives"),
    ] {
        let c = f.channels.iter().find(|c| c.topic == topic);
        assert_eq!(
            c.map(|c| c.schema_name.as_str()),
            Some(schema),
            "{topics:?}"
        );
    }
    assert_eq!(f.bad_frames, 0, "{f:?}");
    // The drives: numbers a Plot panel draws, in range.
    let drives = &f.messages["sge/learner/drives"];
    let v: serde_json::Value = serde_json::from_slice(&drives.payload)
        .unwrap_or_else(|e| panic!("{e}: {:?}", String::from_utf8_lossy(&drives.payload)));
    for k in ["novelty", "mastery", "confidence"] {
        let x = v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"));
        assert!((0.0..=1.0).contains(&x), "{k} in {v}");
    }
    assert!(v["task_count"].is_u64(), "{v}");
    assert!(!v["behavior"].as_str().unwrap().is_empty(), "{v}");
    // A mocap frame's JSON mirror, stamped on the wall clock of the run.
    let mocap = &f.messages["sge/mocap/frame/json"];
    let v: serde_json::Value = serde_json::from_slice(&mocap.payload)
        .unwrap_or_else(|e| panic!("{e}: {:?}", String::from_utf8_lossy(&mocap.payload)));
    assert!(v["header"]["sequence"].is_u64(), "{v}");
    assert!(v["payload"].is_object(), "{v}");
    let now_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    let age_s = now_ns.abs_diff(mocap.log_time_ns) as f64 / 1e9;
    assert!(
        age_s < 120.0,
        "log time {} is {age_s} s off",
        mocap.log_time_ns
    );
}

/// `sge replay FILE --learner ARGS… --json`: its exit code and report.
fn learner_replay(file: &Path, args: &[&str]) -> (Option<i32>, serde_json::Value, Output) {
    let f = file.to_str().unwrap();
    let mut all = vec!["replay", f, "--learner"];
    all.extend_from_slice(args);
    all.push("--json");
    let o = sge(&all);
    let v = serde_json::from_slice(&o.stdout).unwrap_or(serde_json::Value::Null);
    (o.status.code(), v, o)
}

/// The number of messages of raw channel `topic` in the MCAP file.
fn raw_count(file: &Path, topic: &str) -> u64 {
    let buf = std::fs::read(file).unwrap();
    let summary = mcap::Summary::read(&buf).unwrap().expect("a summary");
    let stats = summary.stats.expect("statistics");
    summary
        .channels
        .values()
        .find(|c| c.topic == topic && c.message_encoding == "sge-repr-c")
        .and_then(|c| stats.channel_message_counts.get(&c.id).copied())
        .unwrap_or(0)
}

#[test]
fn the_learner_replay_of_the_recording_is_identical() {
    let o = observed();
    assert!(o.exit_ok, "{}", o.log);
    let (code, v, out) = learner_replay(&o.mcap, &[]);
    assert_eq!(code, Some(0), "{}", text(&out));
    assert_eq!(v["identical"], true, "{v}");
    // Every step the core published was replayed, and the run learned
    // something to compare (SELF: the tasks of the events it caused).
    let steps = raw_count(&o.mcap, "sge/core/step");
    assert!(steps > 500, "{steps} steps recorded");
    assert_eq!(v["steps"].as_u64(), Some(steps), "{v}");
    assert_eq!(v["diverging_steps"], 0, "{v}");
    assert_eq!(v["missing_inputs"], 0, "{v}");
    assert_eq!(v["config_differs"], false, "{v}");
    assert_eq!(v["diff"].as_array().map(Vec::len), Some(0), "{v}");
    let tasks = v["recorded_tasks"].as_u64().unwrap();
    assert!(tasks > 0, "the run created no task: {v}\n{}", o.log);
    assert_eq!(v["replayed_tasks"].as_u64(), Some(tasks), "{v}");
    // The run's own summary names the same number of tasks in its final set.
    let final_set = o.summary["tasks"].as_array().map(|a| a.len() as u64);
    assert_eq!(final_set, Some(tasks), "{}", o.summary);
}

#[test]
fn a_changed_learner_shows_its_difference_task_by_task() {
    let o = observed();
    let dir = o.mcap.parent().unwrap();
    let config = dir.join("initial_q.toml");
    // A learning parameter: the initial Q value of a new initiation state.
    std::fs::write(&config, "initial_q = 0.3\n").unwrap();
    let (code, v, out) = learner_replay(&o.mcap, &["--config", config.to_str().unwrap()]);
    assert_eq!(code, Some(3), "{}", text(&out));
    assert_eq!(v["identical"], false, "{v}");
    assert_eq!(v["config_differs"], true, "{v}");
    assert!(v["diverging_steps"].as_u64().unwrap() > 0, "{v}");
    let diff = v["diff"].as_array().expect("a diff");
    assert!(!diff.is_empty(), "{v}");
    for d in diff {
        // Same goals, other Q values: each task differs, named by its goal.
        assert_eq!(d["kind"], "differs", "{d}");
        assert_eq!(d["recorded"]["goal"], d["replayed"]["goal"], "{d}");
        let fields: Vec<&str> = d["fields"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|f| f.as_str())
            .collect();
        assert!(fields.contains(&"q_sum"), "{d}");
    }
    // A changed seed: a different exploration, reported the same way.
    let (code, v, out) = learner_replay(&o.mcap, &["--seed", "7"]);
    assert_eq!(code, Some(3), "{}", text(&out));
    assert_eq!(v["config_differs"], false, "{v}");
    assert!(v["first_divergence"].as_u64().is_some(), "{v}");
    // The text report lists the tasks that differ, one line each.
    let o2 = sge(&[
        "replay",
        o.mcap.to_str().unwrap(),
        "--learner",
        "--config",
        config.to_str().unwrap(),
    ]);
    assert_eq!(o2.status.code(), Some(3), "{}", text(&o2));
    let t = String::from_utf8_lossy(&o2.stdout);
    assert!(t.contains("DIFFERENT"), "{t}");
    assert!(
        t.contains("learner configuration differs from the recorded one"),
        "{t}"
    );
    assert_eq!(
        t.lines().filter(|l| l.starts_with("~ ")).count(),
        diff.len(),
        "{t}"
    );
}

/// Copies the MCAP file `from` into `to` without the messages `drop`
/// refuses (given the topic and the message's index on that topic).
fn copy_mcap(from: &Path, to: &Path, drop: impl Fn(&str, usize) -> bool) {
    let buf = std::fs::read(from).unwrap();
    let out = std::io::BufWriter::new(std::fs::File::create(to).unwrap());
    let mut w = mcap::Writer::new(out).unwrap();
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        let i = seen.entry(m.channel.topic.clone()).or_default();
        let skip = drop(&m.channel.topic, *i);
        *i += 1;
        if !skip {
            w.write(&m).unwrap();
        }
    }
    w.finish().unwrap();
}

#[test]
fn a_recording_without_the_cores_trace_is_refused_with_a_reason() {
    let o = observed();
    let dir = o.mcap.parent().unwrap();
    // As `sge record --topics` without sge/core/step would write it.
    let no_trace = dir.join("no_trace.mcap");
    copy_mcap(&o.mcap, &no_trace, |t, _| t == "sge/core/step");
    let (code, _, out) = learner_replay(&no_trace, &[]);
    assert_eq!(code, Some(1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("the recording has no sge/core/step"), "{err}");
    // A recorder started after the core: its first steps are missing.
    let late = dir.join("late.mcap");
    copy_mcap(&o.mcap, &late, |t, i| t == "sge/core/step" && i < 100);
    let (code, _, out) = learner_replay(&late, &[]);
    assert_eq!(code, Some(1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("starts at the core's step 101 (the recorder started late)"),
        "{err}"
    );
    // A file that is not MCAP.
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file").unwrap();
    let (code, _, out) = learner_replay(&junk, &[]);
    assert_eq!(code, Some(1), "{}", text(&out));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("is not a readable MCAP file"),
        "{}",
        text(&out)
    );
}
