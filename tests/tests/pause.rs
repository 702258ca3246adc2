//! Defect 1: a pause (SIGSTOP then SIGCONT: a debugger, Ctrl-Z, a container
//! freeze) of every service of a running GUIDE graph kills none of them:
//! afterwards each has the pid it had, the robot acts again, nothing was
//! restarted and `sge run` ends with exit code 0. The supervisor saw the
//! sensor sources go silent past their deadlines and counted it.
//! Wall time: about 20–40 s (until actions flow, the pause, actions again).

use std::time::Duration;

use sge_ipc::{topic, Subscriber};
use sge_tests::graph::Graph;
use sge_tests::{build, procs, read_json, tail_logs};
use sge_types::MotorState;

/// The processes of the GUIDE graph.
const SERVICES: usize = 7;

#[test]
fn a_paused_and_continued_graph_keeps_every_process_and_works_on() {
    build::ensure_built();
    let mut g = Graph::new("pause");
    let (run, files) = sge_tests::spawn_guide_run(&mut g, 180);
    let logs = |g: &Graph| format!("{}\n{}", g.log("run"), tail_logs(&files.run_dir, 20));
    let node = g.node("sge-test-pause");
    let status = Subscriber::create(&node, &topic::MOTOR_STATUS).expect("status subscriber");
    let mut completed = 0u64;
    let count = |completed: &mut u64| {
        let _ = status.drain(|_, s| {
            if s.state() == Ok(MotorState::Completed) {
                *completed += 1;
            }
        });
    };

    // Every service up and the robot acting.
    let acting = procs::wait_until(Duration::from_secs(90), || {
        count(&mut completed);
        completed >= 1 && procs::children(run).len() >= SERVICES
    });
    assert!(acting, "no action in 90 s\n{}", logs(&g));
    let before: Vec<(u32, String)> = procs::children(run);
    assert_eq!(before.len(), SERVICES, "{before:?}");

    // The fault: every service frozen for 2 s, then continued.
    for (pid, _) in &before {
        assert!(procs::signal(*pid, libc::SIGSTOP));
    }
    std::thread::sleep(Duration::from_secs(2));
    for (pid, _) in &before {
        assert!(procs::signal(*pid, libc::SIGCONT));
    }

    // They work on: new actions complete.
    count(&mut completed);
    let at_cont = completed;
    let working = procs::wait_until(Duration::from_secs(60), || {
        count(&mut completed);
        completed >= at_cont + 2
    });
    assert!(
        working,
        "no action after the pause ({at_cont} before)\n{}",
        logs(&g)
    );
    // Every process is the one that was paused (none exited or restarted).
    for (pid, name) in &before {
        assert!(
            procs::is_live(*pid),
            "{name} (pid {pid}) ended after SIGCONT\n{}",
            logs(&g)
        );
    }
    let mut after = procs::children(run);
    after.sort();
    let mut expected = before.clone();
    expected.sort();
    assert_eq!(after, expected);

    g.signal("run", libc::SIGTERM);
    let st = g
        .wait("run", Duration::from_secs(30))
        .expect("sge run stopped");
    assert!(st.success(), "{st}\n{}", logs(&g));
    let s = read_json(&files.json);
    // Liveness: the 2 s freeze silenced the Vicon stream and the heartbeat
    // longer than their 1 s deadlines; each silence was seen and counted,
    // within the supervisor's poll of the deadline (generous bound).
    for topic in ["sge/mocap/frame", "sge/core/heartbeat"] {
        let l = s["liveness"]
            .as_array()
            .into_iter()
            .flatten()
            .find(|l| l["topic"] == topic)
            .unwrap_or_else(|| panic!("no liveness record of {topic}: {s:#}"));
        assert!(l["silences"].as_u64() >= Some(1), "{topic}: {l:#}");
        assert!(
            l["detection_delay_max_ms"].as_f64() < Some(1000.0),
            "{topic}: {l:#}"
        );
        assert_eq!(l["silent_at_end"], false, "{topic}: {l:#}");
    }
    for p in s["processes"].as_array().into_iter().flatten() {
        assert_eq!(p["restarts"], 0, "{} restarted\n{}", p["name"], logs(&g));
        assert_eq!(p["final_state"], "stopped", "{}", p["name"]);
    }
    drop(node);
}
