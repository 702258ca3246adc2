//! Tests of [`super::run`] with stand-in processes.
#![allow(unsafe_code)] // kill(2) to look for processes

use super::*;

fn stand_in_graph(crash_script: &str) -> Graph {
    Graph::parse(&format!(
        r#"
        [defaults]
        backoff_base_ms = 50
        backoff_max_ms = 100
        [[process]]
        name = "steady"
        binary = "/bin/sh"
        args = ["-c", "echo \"$SGE_IOX2_PREFIX {{prefix}} {{vicon_port}} {{condition}}\" > {{run_dir}}/steady.args; exec sleep 30"]
        [[process]]
        name = "crashy"
        binary = "/bin/sh"
        args = ["-c", "{crash_script}"]
        max_restarts = 2
        [[process]]
        name = "guide-only"
        binary = "/bin/sh"
        args = ["-c", "exec sleep 30"]
        only_in = "guide"
    "#
    ))
    .unwrap()
}

fn opts(graph: Graph, name: &str, cond: Condition) -> (RunOptions, PathBuf) {
    let dir = std::env::temp_dir().join(format!("sge-run-ut-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = RunOptions {
        seconds: Some(1.5),
        prefix: format!("sge_ut_{name}_{}_", std::process::id()),
        vicon_port: 0,
        run_dir: Some(dir.clone()),
        progress: false,
        grace: Duration::from_millis(500),
        ..RunOptions::new(graph, cond)
    };
    (o, dir)
}

fn alive(pid: u32) -> bool {
    // SAFETY: signal 0 only checks for existence.
    unsafe { libc::kill(pid as i32, 0) == 0 }
}

#[test]
fn run_supervises_substitutes_and_stops_cleanly() {
    let (o, dir) = opts(stand_in_graph("exit 1"), "full", Condition::SelfLearning);
    let s = run(&o, &Stop::new()).unwrap();
    assert_eq!(s.stopped_by, "time");
    assert!(s.elapsed_s >= 1.5 && s.elapsed_s < 4.0, "{}", s.elapsed_s);
    // SELF: the guide-only process is not started.
    let names: Vec<&str> = s.processes.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["steady", "crashy"]);
    assert_eq!(s.processes[0].restarts, 0);
    assert_eq!(s.processes[1].restarts, 2);
    assert_eq!(s.processes[1].final_state, "gave-up");
    assert_eq!(s.failed_processes(), ["crashy"]);
    assert_eq!(s.shutdown.terminated, ["steady"]);
    // Substitutions and the prefix environment variable.
    let args = std::fs::read_to_string(dir.join("steady.args")).unwrap();
    assert_eq!(
        args.trim(),
        format!("{p} {p} {} self", s.vicon_port, p = o.prefix)
    );
    assert!(dir.join("steady.log").exists() && dir.join("crashy.log").exists());
    // No process left behind.
    for p in &s.processes {
        for &pid in &p.pids {
            assert!(!alive(pid), "{} pid {pid} survived", p.name);
        }
    }
    // Nothing of the prefix left in /dev/shm or /tmp/iceoryx2.
    assert!(sge_ipc::prefix_files(&o.prefix).is_empty());
    let json = serde_json::to_value(&s).unwrap();
    assert_eq!(json["processes"][1]["restarts"], 2);
    assert!(json["samples"]
        .as_object()
        .unwrap()
        .contains_key("sge/learner/event"));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn guide_adds_its_processes_and_a_signal_stops_the_run() {
    let (mut o, dir) = opts(stand_in_graph("exec sleep 30"), "sig", Condition::Guide);
    o.seconds = None;
    let stop = Stop::new();
    let trigger = stop.clone();
    let t = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(700));
        trigger.request();
    });
    let s = run(&o, &stop).unwrap();
    t.join().unwrap();
    assert_eq!(s.stopped_by, "signal");
    assert_eq!(s.processes.len(), 3);
    assert_eq!(s.restarts(), 0);
    assert_eq!(s.shutdown.terminated.len(), 3);
    assert!(s.text().contains("stopped by signal"));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_second_signal_skips_the_grace_period() {
    let g = Graph::parse(
        "[[process]]\nname=\"stubborn\"\nbinary=\"/bin/sh\"\nargs=[\"-c\",\"trap '' TERM; while true; do sleep 0.1; done\"]",
    )
    .unwrap();
    let (mut o, dir) = opts(g, "twice", Condition::SelfLearning);
    o.seconds = None;
    o.grace = Duration::from_secs(30);
    let stop = Stop::new();
    let trigger = stop.clone();
    let t = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(400));
        trigger.request(); // the run stops, SIGTERM is ignored ...
        std::thread::sleep(Duration::from_millis(500));
        trigger.request(); // ... the second "Ctrl-C" kills at once
    });
    let t0 = Instant::now();
    let s = run(&o, &stop).unwrap();
    t.join().unwrap();
    assert!(
        t0.elapsed() < Duration::from_secs(10),
        "waited for the grace period"
    );
    assert_eq!(s.shutdown.killed, ["stubborn"]);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn run_ends_when_every_process_is_down_for_good() {
    let g = Graph::parse(
        "[[process]]\nname=\"once\"\nbinary=\"/bin/sh\"\nargs=[\"-c\",\"exit 0\"]\nrestart=\"never\"",
    )
    .unwrap();
    let (mut o, dir) = opts(g, "once", Condition::SelfLearning);
    o.seconds = Some(20.0);
    let s = run(&o, &Stop::new()).unwrap();
    assert_eq!(s.stopped_by, "all-exited");
    assert!(s.elapsed_s < 5.0);
    assert_eq!(s.shutdown.already_down, ["once"]);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_options_are_rejected_before_anything_starts() {
    let (mut o, _) = opts(stand_in_graph("exit 1"), "bad", Condition::SelfLearning);
    o.seconds = Some(-1.0);
    assert!(matches!(run(&o, &Stop::new()), Err(RunError::Seconds(_))));
    o.seconds = Some(1.0);
    o.prefix = "bad/prefix".into();
    assert!(matches!(run(&o, &Stop::new()), Err(RunError::Prefix(_))));
}

#[test]
fn a_prefix_with_another_graph_is_refused_but_observers_are_fine() {
    use iceoryx2::prelude::*;
    let prefix = format!("sge_ut_busy_{}_", std::process::id());
    let cfg = sge_ipc::config_for(&prefix).unwrap();
    let node = |name: &str| {
        NodeBuilder::new()
            .name(&NodeName::new(name).unwrap())
            .config(&cfg)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .unwrap()
    };
    let observer = node("a-recorder");
    let (mut o, dir) = opts(
        stand_in_graph("exec sleep 30"),
        "busy",
        Condition::SelfLearning,
    );
    o.prefix = prefix.clone();
    o.seconds = Some(0.3);
    let s = run(&o, &Stop::new()).unwrap();
    assert_eq!(s.stopped_by, "time");
    // A node named like a process of the graph: another graph runs.
    let rival = node("sh");
    let err = run(&o, &Stop::new()).unwrap_err();
    assert!(matches!(err, RunError::PrefixInUse { .. }), "{err}");
    assert!(err.to_string().contains("sh (pid"), "{err}");
    drop(rival);
    let supervisor = node(crate::monitor::SUPERVISOR_NODE);
    assert!(matches!(
        run(&o, &Stop::new()),
        Err(RunError::PrefixInUse { .. })
    ));
    drop((supervisor, observer));
    let _ = sge_ipc::remove_prefix_files(&prefix);
    let _ = std::fs::remove_dir_all(dir);
}

/// Defect 6: a process that stays down (after its restarts, or exiting 0
/// under `on-failure`) is a problem of the run, named with the cause from its
/// log; and tasks the learner had that are not on disk are one too.
#[test]
fn a_process_that_stays_down_is_named_with_its_cause() {
    let graph = Graph::parse(
        r#"
        [defaults]
        backoff_base_ms = 50
        backoff_max_ms = 100
        [[process]]
        name = "vicon"
        binary = "/bin/sh"
        args = ["-c", "echo 'Error: cannot bind 127.0.0.1:51001: Address already in use' >&2; exit 1"]
        max_restarts = 1
        [[process]]
        name = "paused"
        binary = "/bin/sh"
        args = ["-c", "exit 0"]
        [[process]]
        name = "steady"
        binary = "/bin/sh"
        args = ["-c", "exec sleep 30"]
    "#,
    )
    .unwrap();
    let (o, dir) = opts(graph, "down", Condition::SelfLearning);
    let s = run(&o, &Stop::new()).unwrap();
    assert_eq!(s.failed_processes(), ["vicon", "paused"]);
    let problems = s.problems();
    assert!(
        problems[0].contains("vicon stayed down (gave-up)")
            && problems[0].contains("Address already in use"),
        "{problems:?}"
    );
    assert!(
        problems[1].contains("paused stayed down (exited)"),
        "{problems:?}"
    );
    assert!(s.text().contains("PROBLEM: vicon stayed down"));
    let json = serde_json::to_value(&s).unwrap();
    assert_eq!(json["processes"][0]["restart"], "on-failure");
    assert!(json["tasks_not_on_disk"].as_array().unwrap().is_empty());
    std::fs::remove_dir_all(dir).unwrap();
}

/// A process that crash-loops through the whole run, restarts to spare
/// (another graph holds its port), is a problem of the run; one that
/// crashed and then stayed up is not.
#[test]
fn a_process_that_crash_loops_to_the_end_is_a_problem() {
    let graph = Graph::parse(
        r#"
        [defaults]
        backoff_base_ms = 20
        backoff_max_ms = 40
        max_restarts = 1000
        [[process]]
        name = "vicon"
        binary = "/bin/sh"
        args = ["-c", "echo 'Error: UDP address 127.0.0.1:51001 is already in use' >&2; exit 1"]
        [[process]]
        name = "steady"
        binary = "/bin/sh"
        args = ["-c", "exec sleep 30"]
    "#,
    )
    .unwrap();
    let (o, dir) = opts(graph, "loop", Condition::SelfLearning);
    let s = run(&o, &Stop::new()).unwrap();
    assert!(s.processes[0].crash_looping, "{:?}", s.processes[0]);
    assert!(!s.processes[1].crash_looping);
    assert!(s.failed_processes().is_empty());
    let problems = s.problems();
    assert!(
        problems.len() == 1
            && problems[0].contains("vicon crash-looped")
            && problems[0].contains("already in use"),
        "{problems:?}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// Defect 5: two runs started at the same instant on one prefix: exactly
/// one starts, the other is refused naming the holder.
#[test]
fn two_runs_at_once_on_one_prefix_one_is_refused() {
    let graph = Graph::parse(
        r#"
        [[process]]
        name = "steady"
        binary = "/bin/sh"
        args = ["-c", "exec sleep 30"]
    "#,
    )
    .unwrap();
    let (o, dir) = opts(graph, "at_once", Condition::SelfLearning);
    let barrier = std::sync::Arc::new(std::sync::Barrier::new(2));
    let runs: Vec<_> = (0..2)
        .map(|i| {
            let mut o = o.clone();
            o.run_dir = Some(dir.join(format!("r{i}")));
            let b = std::sync::Arc::clone(&barrier);
            std::thread::spawn(move || {
                b.wait();
                run(&o, &Stop::new())
            })
        })
        .collect();
    let results: Vec<_> = runs.into_iter().map(|h| h.join().unwrap()).collect();
    let ok = results.iter().filter(|r| r.is_ok()).count();
    assert_eq!(ok, 1, "{results:?}");
    let refused = results.iter().find_map(|r| r.as_ref().err()).unwrap();
    assert!(
        matches!(refused, RunError::PrefixInUse { nodes, .. } if nodes.contains("holds")),
        "{refused}"
    );
    let _ = std::fs::remove_dir_all(dir);
}
