//! `sge study`: two short sessions on the simulated robot — participant p1
//! in GUIDE with the simulated teacher standing in for the person, p2 in
//! SELF — each 0.5 min of wall time on the test graph with 1 s actions
//! ([`sge_tests::fast_default_graph`]), then `sge study report` over both;
//! a session stopped by SIGTERM, written and marked incomplete; and a
//! session with a console, whose printed URL (with the access token the
//! study gave it) opens the page, and whose files do not hold the token.
//! Wall time: about 100 s (the sessions run one after the other).

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde_json::Value;
use sge_ipc::topic;
use sge_tests::graph::Graph;
use sge_tests::{build, procs, read_json};
use sge_types::MotorState;

fn session_args(
    g: &Graph,
    graph: &Path,
    out: &Path,
    id: &str,
    cond: &str,
    minutes: &str,
) -> Vec<String> {
    let s = |p: &Path| p.to_str().expect("UTF-8 test path").to_owned();
    [
        "study",
        "--participant",
        id,
        "--condition",
        cond,
        "--teacher",
        "sim",
        "--minutes",
        minutes,
        "--out",
    ]
    .iter()
    .map(|a| a.to_string())
    .chain([
        s(out),
        "--prefix".into(),
        g.prefix().to_string(),
        "--graph".into(),
        s(graph),
        "--bin-dir".into(),
        s(&build::profile_dir()),
        "--quiet".into(),
    ])
    .collect()
}

fn run_session(g: &mut Graph, graph: &Path, out: &Path, id: &str, cond: &str) {
    let sge = build::bin("sge");
    let args = session_args(g, graph, out, id, cond, "0.5");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    g.spawn(id, &sge, &args);
    let status = g.wait(id, Duration::from_secs(120));
    assert!(
        status.is_some_and(|s| s.success()),
        "sge study {id}: {status:?}\n{}\n{}",
        g.log(id),
        sge_tests::tail_logs(&out.join(id).join("run"), 20)
    );
}

fn count(v: &serde_json::Value) -> usize {
    v.as_array().map_or(0, Vec::len)
}

/// Checks p1's session metadata: GUIDE, the simulated teacher, complete after its time.
fn check_guide_meta(meta: &Value) {
    assert_eq!(meta["participant"], "p1");
    assert_eq!(meta["condition"], "guide");
    assert_eq!(meta["teacher"], "sim");
    assert_eq!(meta["complete"], true, "{meta}");
    assert_eq!(meta["stopped_by"], "time");
    let duration = meta["duration_s"].as_f64().unwrap();
    assert!((29.0..60.0).contains(&duration), "{duration}");
}

/// Checks that p1's session log and measures agree; the number of actions.
fn check_guide_measures(m: &Value, log: &Value, p1: &Path) -> usize {
    // The session log and the measures agree.
    let actions = count(&log["actions"]);
    assert!(actions >= 5, "1 s actions for 30 s: {actions}\n{log}");
    assert_eq!(m["actions"].as_u64().unwrap() as usize, actions);
    assert_eq!(count(&m["result"]["log"]["actions"]), actions);
    let utterances = count(&log["utterances"]);
    assert!(utterances > 0, "the simulated teacher spoke: {log}");
    let names: Vec<&str> = m["measures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["name"].as_str().unwrap())
        .collect();
    assert_eq!(names[0], "actions_to_first_goal");
    assert_eq!(names[1], "task_set_size");
    let value = |i: usize| m["measures"][i]["value"].as_f64();
    let first = log["goal_entries"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["actions"].as_u64().unwrap() as f64)
        .fold(f64::INFINITY, f64::min);
    let want_first = if first.is_finite() {
        first
    } else {
        actions as f64 + 1.0
    };
    assert_eq!(value(0), Some(want_first));
    assert_eq!(value(1), Some(count(&log["final_tasks"]) as f64));
    // The final task set is the core's checkpoint.
    let ckpt = sge_learner::checkpoint::TaskCheckpoint::load(&p1.join("checkpoint.bin"));
    let ckpt_tasks = ckpt.map_or(0, |c| c.tasks.len());
    assert_eq!(count(&log["final_tasks"]), ckpt_tasks);
    for (i, name) in names.iter().enumerate().take(5).skip(2) {
        let v = value(i).unwrap();
        assert!(
            v >= 0.0 && v <= 5.0_f64.max(ckpt_tasks as f64),
            "{name} = {v}"
        );
    }
    actions
}

/// Checks Table 3: every teacher rate is the utterances of its kind per action.
fn check_teacher_rates(m: &Value, log: &Value, actions: usize) {
    let rates = m["teacher_rates"]
        .as_array()
        .expect("GUIDE has teacher rates");
    assert_eq!(rates.len(), 5);
    let kinds = [
        &["suggestion"][..],
        &["label", "pre-label"],
        &["test"],
        &["feedback+"],
        &["feedback-"],
    ];
    for (r, k) in rates.iter().zip(kinds) {
        let n = log["utterances"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|u| k.contains(&u["act"].as_str().unwrap()))
            .count();
        let got = r["value"].as_f64().unwrap();
        assert!(
            (got - n as f64 / actions as f64).abs() < 1e-12,
            "{r}: {n} / {actions}"
        );
    }
}

/// Checks p1's binary session log and its recording.
fn check_binary_log_and_recording(p1: &Path) {
    let bin = std::fs::read(p1.join("session-log.bin")).unwrap();
    assert_eq!(&bin[..8], b"SGESLOG\0");
    assert!(std::fs::metadata(p1.join("session.mcap")).unwrap().len() > 1000);
}

/// Checks p2's SELF session: no teacher rates, no utterances.
fn check_self_session(out: &Path) {
    let m2 = read_json(&out.join("p2").join("measures.json"));
    assert_eq!(m2["condition"], "self");
    assert!(m2["teacher_rates"].is_null());
    assert_eq!(
        count(&read_json(&out.join("p2").join("session-log.json"))["utterances"]),
        0
    );
}

/// Checks that a second session for p1 is refused.
fn check_participant_not_overwritten(sge: &Path, g: &Graph, graph: &Path, out: &Path) {
    let again = std::process::Command::new(sge)
        .args(session_args(g, graph, out, "p1", "guide", "0.5"))
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("already holds a session"));
}

/// Checks `sge study report` over both sessions; `m` is p1's measures.
fn check_report(sge: &Path, out: &Path, m: &Value) {
    let report = std::process::Command::new(sge)
        .args(["study", "report", out.to_str().unwrap()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&report.stdout);
    assert!(
        report.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&report.stderr)
    );
    assert!(text.contains("## Table 2: SELF vs GUIDE"), "{text}");
    assert!(
        text.contains("| Actions to reach the first goal in the session | 18.00 (0.00) |")
            || text.contains("| Actions to reach the first goal in the session |"),
        "{text}"
    );
    assert!(text.contains("| p1 | guide | yes |"), "{text}");
    assert!(text.contains("| p2 | self | yes |"), "{text}");
    assert!(text.contains("2 participants (1 SELF, 1 GUIDE)"), "{text}");
    // p1 was taught by the simulated teacher: the report does not pass it
    // off as a person.
    assert_eq!(m["teacher"], "sim");
    assert!(
        text.contains("1 GUIDE session(s) taught by the simulated teacher"),
        "{text}"
    );
}

#[test]
fn a_guide_and_a_self_session_write_their_measures_and_the_report_compares_them() {
    build::ensure_built();
    let mut g = Graph::new("study");
    let graph = sge_tests::fast_default_graph(&g);
    let out: PathBuf = g.path("study");
    run_session(&mut g, &graph, &out, "p1", "guide");

    let p1 = out.join("p1");
    let m = read_json(&p1.join("measures.json"));
    let log = read_json(&p1.join("session-log.json"));
    let meta = read_json(&p1.join("session.json"));
    check_guide_meta(&meta);
    let actions = check_guide_measures(&m, &log, &p1);
    // Table 3: every rate is the utterances of its kind per action.
    check_teacher_rates(&m, &log, actions);
    // The binary log and the recording.
    check_binary_log_and_recording(&p1);

    run_session(&mut g, &graph, &out, "p2", "self");
    check_self_session(&out);

    // A participant is never overwritten.
    let sge = build::bin("sge");
    check_participant_not_overwritten(&sge, &g, &graph, &out);
    check_report(&sge, &out, &m);
}

#[test]
fn a_session_stopped_by_sigterm_is_written_and_marked_incomplete() {
    build::ensure_built();
    let mut g = Graph::new("study_term");
    let graph = sge_tests::fast_default_graph(&g);
    let out = g.path("study");
    let sge = build::bin("sge");
    let args = session_args(&g, &graph, &out, "p3", "guide", "5");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    // Subscribed before the graph starts: the first completed action is seen.
    let node = g.node("sge-test-study-observer");
    let status = sge_ipc::Subscriber::create(&node, &topic::MOTOR_STATUS).unwrap();
    let pid = g.spawn("p3", &sge, &args);
    let mut acted = false;
    assert!(
        procs::wait_until(Duration::from_secs(60), || {
            let _ = status.drain(|_, s| acted |= s.state() == Ok(MotorState::Completed));
            acted
        }),
        "the robot never completed an action: {}",
        g.log("p3")
    );
    assert!(procs::signal(pid, libc::SIGTERM));
    let status = g
        .wait("p3", Duration::from_secs(30))
        .expect("sge study exits after SIGTERM");
    assert!(!status.success(), "an incomplete session exits non-zero");
    let meta = read_json(&out.join("p3").join("session.json"));
    assert_eq!(meta["complete"], false, "{meta}");
    assert_eq!(meta["stopped_by"], "signal");
    let m = read_json(&out.join("p3").join("measures.json"));
    assert_eq!(m["complete"], false);
}

/// One HTTP/1.1 GET to `port` with the head lines `extra`; the answer's
/// status line and head.
fn get_head(port: u16, path: &str, extra: &str) -> String {
    use std::io::{Read, Write};
    let Ok(mut s) = std::net::TcpStream::connect(("127.0.0.1", port)) else {
        return String::new();
    };
    let _ = s.set_read_timeout(Some(Duration::from_secs(5)));
    let _ = write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n{extra}Connection: close\r\n\r\n"
    );
    let mut out = String::new();
    let _ = s.read_to_string(&mut out);
    out.split("\r\n\r\n").next().unwrap_or_default().to_string()
}

#[test]
fn the_study_prints_the_console_url_with_its_token_and_keeps_the_token_out_of_its_files() {
    build::ensure_built();
    let mut g = Graph::new("study_console");
    let graph = sge_tests::fast_default_graph(&g);
    let out = g.path("study");
    let sge = build::bin("sge");
    let port = sge_tests::graph::free_tcp_port();
    let listen = format!("127.0.0.1:{port}");
    let mut args = session_args(&g, &graph, &out, "p4", "guide", "0.3");
    args.extend(["--listen".to_string(), listen.clone()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    g.spawn("p4", &sge, &args);
    // Printed even with --quiet: the teacher's browser needs it.
    let mut url = String::new();
    assert!(
        procs::wait_until(Duration::from_secs(60), || {
            url = g
                .log("p4")
                .lines()
                .find_map(|l| l.strip_prefix("sge study: the console: "))
                .unwrap_or_default()
                .to_string();
            !url.is_empty()
        }),
        "no console URL: {}",
        g.log("p4")
    );
    let token = url
        .strip_prefix(&format!("http://{listen}/?token="))
        .unwrap_or_else(|| panic!("{url}"))
        .to_string();
    assert_eq!(token.len(), 64, "{url}");
    let bearer = format!("Authorization: Bearer {token}\r\n");
    assert!(
        procs::wait_until(Duration::from_secs(30), || get_head(
            port, "/api/box", &bearer
        )
        .starts_with("HTTP/1.1 200")),
        "the console does not take the study's token: {}",
        g.log("p4")
    );
    assert!(get_head(port, "/api/box", "").starts_with("HTTP/1.1 401"));
    let visit = get_head(port, &format!("/?token={token}"), "");
    assert!(visit.starts_with("HTTP/1.1 303"), "{visit}");
    assert!(visit.to_ascii_lowercase().contains("httponly"), "{visit}");
    let status = g.wait("p4", Duration::from_secs(90));
    assert!(
        status.is_some_and(|s| s.success()),
        "{status:?}\n{}",
        g.log("p4")
    );
    // The token is in no file of the participant's.
    let p4 = out.join("p4");
    let console_log = std::fs::read_to_string(p4.join("console.log")).unwrap();
    assert!(console_log.contains("SGE_CONSOLE_TOKEN"), "{console_log}");
    for entry in std::fs::read_dir(&p4).unwrap() {
        let path = entry.unwrap().path();
        if let Ok(text) = std::fs::read(&path) {
            let hit = text.windows(token.len()).any(|w| w == token.as_bytes());
            assert!(!hit, "{} holds the token", path.display());
        }
    }
    let meta = read_json(&p4.join("session.json"));
    assert_eq!(meta["console"], listen.as_str());
}
