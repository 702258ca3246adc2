//! The whole graph in GUIDE, through `sge run`, for 30 s of wall time:
//! every real process (world, vicon, camera, speech, core, motor, teacher)
//! of the shipped graph, the core with 1 s actions
//! ([`sge_tests::fast_default_graph`]; at the default 3 s, 30 s hold only
//! about 6 actions, too few to reach the blue light).
//!
//! One run, shared by the tests of this file (a `OnceLock`), observed by a
//! test-side node subscribed before the graph starts (so it misses no
//! sample) to `sge/sim/actuation_done` (the world's answers) and
//! `sge/motor/status` (motor's). Wall time: about 35 s (plus the build of
//! the binaries on a fresh target folder).

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use sge_ipc::topic;
use sge_learner::checkpoint::TaskCheckpoint;
use sge_tests::graph::Graph;
use sge_tests::ports::{port_owners, PortOwners};
use sge_tests::{build, procs, read_json};

use sge_types::{MotorState, MotorStatus};

const SECONDS: u64 = 30;

struct GuideRun {
    summary: serde_json::Value,
    /// `(command_seq, received at)` of every Completed on
    /// `sge/sim/actuation_done`.
    world_completed: Vec<(u64, Instant)>,
    /// The same for `sge/motor/status`.
    motor_completed: Vec<(u64, Instant)>,
    checkpoint: Result<TaskCheckpoint, String>,
    /// Who held which port, read once the first action had gone through
    /// the whole graph (so every process had opened its ports).
    ports: BTreeMap<String, PortOwners>,
    exit_ok: bool,
    log: String,
    dir: PathBuf,
}

fn completed(s: &MotorStatus) -> bool {
    s.state() == Ok(MotorState::Completed)
}

fn guide_run() -> &'static GuideRun {
    static RUN: OnceLock<GuideRun> = OnceLock::new();
    RUN.get_or_init(|| {
        build::ensure_built();
        let mut g = Graph::new("guide30");
        let node = g.node("sge-test-observer");
        let done = sge_ipc::Subscriber::create(&node, &topic::SIM_ACTUATION_DONE).unwrap();
        let status = sge_ipc::Subscriber::create(&node, &topic::MOTOR_STATUS).unwrap();
        let (_run, files) = sge_tests::spawn_guide_run(&mut g, SECONDS);
        let (json, ckpt, run_dir) = (files.json, files.checkpoint, files.run_dir);
        let mut world_completed = Vec::new();
        let mut motor_completed = Vec::new();
        let mut ports = BTreeMap::new();
        let end = Instant::now() + Duration::from_secs(SECONDS + 30);
        let status_code = loop {
            let now = Instant::now();
            let _ = done.drain(|_, s| {
                if completed(s) {
                    world_completed.push((s.command_seq, now));
                }
            });
            let _ = status.drain(|_, s| {
                if completed(s) {
                    motor_completed.push((s.command_seq, now));
                }
            });
            if ports.is_empty() && !motor_completed.is_empty() {
                ports = port_owners(&g.config(), "sge-test-ports");
            }
            if let Some(s) = g.wait("run", Duration::ZERO) {
                break Some(s);
            }
            if now >= end {
                break None;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        let log = format!("{}\n{}", g.log("run"), sge_tests::tail_logs(&run_dir, 15));
        let exit_ok = status_code.is_some_and(|s| s.success());
        if !exit_ok {
            g.keep_dir();
        }
        let summary = if json.exists() {
            read_json(&json)
        } else {
            serde_json::Value::Null
        };
        let checkpoint = TaskCheckpoint::load(&ckpt).map_err(|e| e.to_string());
        GuideRun {
            summary,
            world_completed,
            motor_completed,
            checkpoint,
            ports,
            exit_ok,
            log,
            dir: g.dir().to_path_buf(),
        }
    })
}

fn context(r: &GuideRun) -> String {
    format!(
        "sge run and service logs:\n{}\n(test folder {})",
        r.log,
        r.dir.display()
    )
}

#[test]
fn a_guide_run_through_the_real_processes_learns_a_blue_task() {
    let r = guide_run();
    assert!(r.exit_ok, "sge run failed\n{}", context(r));
    assert_eq!(r.summary["stopped_by"], "time", "{}", context(r));
    // From the learner events (labels) and the checkpoint (goals).
    let tasks = r.summary["tasks"].as_array().cloned().unwrap_or_default();
    let related = |t: &serde_json::Value| {
        let labelled = t["labels"]
            .as_array()
            .is_some_and(|l| l.iter().any(|x| x == "blue"));
        let goal = t["goal"].as_str().unwrap_or_default().contains("blue");
        labelled || goal
    };
    assert!(
        tasks.iter().any(related),
        "no task related to T_Blue in {tasks:#?}\n{}",
        context(r)
    );
    // The checkpoint the core wrote says the same.
    let ckpt = r.checkpoint.as_ref().expect("the core wrote a checkpoint");
    assert!(!ckpt.tasks.is_empty());
    assert!(
        ckpt.tasks
            .iter()
            .any(|t| t.labels.iter().any(|l| l == "blue"))
            || tasks
                .iter()
                .any(|t| t["goal"].as_str().unwrap_or_default().contains("blue")),
        "{}",
        context(r)
    );
    // The teacher spoke and the robot acted.
    assert!(
        r.summary["utterances"].as_u64().unwrap_or(0) > 0,
        "{}",
        context(r)
    );
    assert!(
        r.summary["actions_executed"].as_u64().unwrap_or(0) >= 3,
        "{}",
        context(r)
    );
}

#[test]
fn every_motor_command_executed_is_an_action_the_world_performed() {
    let r = guide_run();
    assert!(r.exit_ok, "sge run failed\n{}", context(r));
    let (world, motor) = (&r.world_completed, &r.motor_completed);
    assert!(
        !world.is_empty(),
        "the world executed nothing\n{}",
        context(r)
    );
    // Equal counts; the only allowed difference is an action the world
    // finished while the graph was being stopped, after motor's last status.
    let in_flight_at_stop = world.len() == motor.len() + 1
        && motor
            .last()
            .is_none_or(|m| world.last().is_some_and(|w| w.1 >= m.1));
    assert!(
        world.len() == motor.len() || in_flight_at_stop,
        "world completed {} actions, motor reported {} executed\n{}",
        world.len(),
        motor.len(),
        context(r)
    );
    // The supervisor's own count (its subscriber) agrees with motor's.
    let supervisor = r.summary["actions_executed"].as_u64().unwrap_or(0) as usize;
    assert_eq!(supervisor, motor.len(), "{}", context(r));
}

#[test]
fn the_run_restarts_nothing_and_leaves_no_process() {
    let r = guide_run();
    assert!(r.exit_ok, "sge run failed\n{}", context(r));
    let procs_json = r.summary["processes"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    let names: Vec<&str> = procs_json
        .iter()
        .filter_map(|p| p["name"].as_str())
        .collect();
    for n in [
        "world", "vicon", "camera", "speech", "core", "motor", "teacher",
    ] {
        assert!(names.contains(&n), "{n} not in the run: {names:?}");
    }
    for p in &procs_json {
        assert_eq!(p["restarts"], 0, "{} restarted\n{}", p["name"], context(r));
        for pid in p["pids"].as_array().into_iter().flatten() {
            let pid = pid.as_u64().unwrap_or(0) as u32;
            assert!(!procs::is_live(pid), "{} (pid {pid}) survived", p["name"]);
        }
    }
    // Every service stopped on SIGTERM within the grace period.
    assert_eq!(
        r.summary["shutdown"]["killed"],
        serde_json::json!([]),
        "{}",
        context(r)
    );
}

/// The `publishes`/`subscribes` of one process in the shipped graph file.
fn declared(graph: &toml::Table, key: &str) -> BTreeMap<String, BTreeSet<String>> {
    let mut out = BTreeMap::new();
    for p in graph["process"].as_array().expect("[[process]]") {
        let binary = p["binary"].as_str().unwrap().to_string();
        let topics = p
            .get(key)
            .and_then(|v| v.as_array())
            .map(|a| {
                a.iter()
                    .map(|e| e["topic"].as_str().unwrap().to_string())
                    .collect()
            })
            .unwrap_or_default();
        out.insert(binary, topics);
    }
    out
}

#[test]
fn the_graph_file_declares_exactly_the_ports_the_processes_open() {
    let r = guide_run();
    assert!(
        !r.ports.is_empty(),
        "no action went through the graph\n{}",
        context(r)
    );
    let text =
        std::fs::read_to_string(build::workspace_root().join("tools/launch/graph/default.toml"))
            .expect("the shipped graph");
    let graph: toml::Table = toml::from_str(&text).expect("TOML");
    for (key, side) in [("publishes", true), ("subscribes", false)] {
        for (binary, want) in declared(&graph, key) {
            // The node of a process is named like its binary.
            let seen: BTreeSet<String> = r
                .ports
                .iter()
                .filter(|(_, o)| {
                    if side {
                        o.publishers.contains(&binary)
                    } else {
                        o.subscribers.contains(&binary)
                    }
                })
                .map(|(t, _)| t.clone())
                .collect();
            assert_eq!(
                seen, want,
                "{binary} {key}: the processes (left) against the graph file (right)\nports: {:#?}",
                r.ports
            );
        }
    }
}
