//! `sge run` as a supervisor, on stand-in processes (`/bin/sh` scripts):
//! signals, restarts with backoff, no orphans, clear errors.
//! Only the `sge` binary is needed. Wall time: about 10 s in all.

use std::time::Duration;

use sge_tests::graph::Graph;
use sge_tests::{build, procs, read_json};

fn sge() -> std::path::PathBuf {
    build::bin("sge")
}

fn live_children(pid: u32, n: usize) -> Vec<u32> {
    let mut kids = Vec::new();
    let ok = procs::wait_until(Duration::from_secs(10), || {
        kids = procs::children(pid).into_iter().map(|(p, _)| p).collect();
        kids.len() == n
    });
    assert!(ok, "expected {n} children of sge run, found {kids:?}");
    kids
}

#[test]
fn ctrl_c_stops_every_process_within_the_grace_period_and_cleans_the_prefix() {
    let mut g = Graph::new("sup_sigint");
    let pid = g.start_run(
        r#"
        [[process]]
        name = "a"
        binary = "/bin/sh"
        args = ["-c", "exec sleep 60"]
        [[process]]
        name = "b"
        binary = "/bin/sh"
        args = ["-c", "exec sleep 60"]
        [[process]]
        name = "stubborn"
        binary = "/bin/sh"
        args = ["-c", "trap '' TERM INT; touch {run_dir}/trapped; while true; do sleep 0.1; done"]
        "#,
        &["--grace-ms", "700"],
    );
    let kids = live_children(pid, 3);
    // The stubborn one ignores SIGTERM from now on.
    let trapped = g.path("run").join("trapped");
    assert!(
        procs::wait_until(Duration::from_secs(30), || trapped.exists()),
        "the stubborn process never installed its trap\n{}",
        g.log("run")
    );
    g.signal("run", libc::SIGINT);
    let status = g
        .wait("run", Duration::from_secs(10))
        .expect("sge run ended");
    assert!(status.success(), "{status}\n{}", g.log("run"));
    for k in kids {
        assert!(!procs::is_live(k), "child {k} survived");
        assert!(
            procs::group_members(k).is_empty(),
            "group {k} has members left"
        );
    }
    let s = read_json(&g.path("summary.json"));
    assert_eq!(s["stopped_by"], "signal");
    assert_eq!(s["shutdown"]["killed"], serde_json::json!(["stubborn"]));
    assert_eq!(s["shutdown"]["terminated"], serde_json::json!(["a", "b"]));
    // Nothing of the prefix is left in /dev/shm or /tmp/iceoryx2.
    assert!(sge_ipc::prefix_files(g.prefix()).is_empty());
    assert!(g.log("run").contains("stopping (signal)"));
}

#[test]
fn crashed_processes_are_restarted_with_backoff_and_counted() {
    let mut g = Graph::new("sup_restart");
    let pid = g.start_run(
        r#"
        [defaults]
        backoff_base_ms = 100
        backoff_max_ms = 400
        [[process]]
        name = "crasher"
        binary = "/bin/sh"
        args = ["-c", "sleep 0.05; exit 3"]
        max_restarts = 3
        [[process]]
        name = "victim"
        binary = "/bin/sh"
        args = ["-c", "exec sleep 60"]
        "#,
        &["--seconds", "3"],
    );
    // SIGKILL the victim once: the supervisor restarts it (on-failure).
    let victim = procs::wait_until(Duration::from_secs(5), || {
        procs::children(pid).iter().any(|(_, c)| c == "sleep")
    });
    assert!(victim);
    let first = procs::children(pid)
        .into_iter()
        .find(|(_, c)| c == "sleep")
        .unwrap()
        .0;
    procs::signal(first, libc::SIGKILL);
    let status = g
        .wait("run", Duration::from_secs(15))
        .expect("sge run ended");
    // A process used up its restarts: exit code 1.
    assert_eq!(status.code(), Some(1), "{}", g.log("run"));
    let s = read_json(&g.path("summary.json"));
    assert_eq!(s["stopped_by"], "time");
    let crasher = &s["processes"][0];
    assert_eq!(crasher["restarts"], 3);
    assert_eq!(crasher["final_state"], "gave-up");
    let exits = crasher["exits"].as_array().unwrap();
    assert_eq!(exits.len(), 4);
    assert!(exits.iter().all(|e| e["code"] == 3));
    let victim = &s["processes"][1];
    assert_eq!(victim["restarts"], 1);
    assert_eq!(victim["exits"][0]["signal"], 9);
    let pids = victim["pids"].as_array().unwrap();
    assert_eq!(pids.len(), 2);
    assert_eq!(pids[0], first);
    assert!(pids
        .iter()
        .all(|p| !procs::is_live(p.as_u64().unwrap() as u32)));
    // The log tells the backoff: 100, 200, 400 ms.
    let log = g.log("run");
    for ms in [
        "restarting in 100 ms",
        "restarting in 200 ms",
        "restarting in 400 ms",
    ] {
        assert!(log.contains(ms), "{ms} missing in\n{log}");
    }
}

#[test]
fn a_sigkilled_supervisor_leaves_no_process_running() {
    let mut g = Graph::new("sup_kill9");
    let pid = g.start_run(
        r#"
        [[process]]
        name = "a"
        binary = "/bin/sh"
        args = ["-c", "exec sleep 60"]
        [[process]]
        name = "b"
        binary = "/bin/sh"
        args = ["-c", "exec sleep 60"]
        "#,
        &[],
    );
    let kids = live_children(pid, 2);
    g.signal("run", libc::SIGKILL);
    g.wait("run", Duration::from_secs(5))
        .expect("sge run killed");
    // PR_SET_PDEATHSIG: each child got SIGTERM when the supervisor died.
    let gone = procs::wait_until(Duration::from_secs(5), || {
        kids.iter().all(|&k| !procs::is_live(k))
    });
    assert!(gone, "children {kids:?} outlived the supervisor");
}

#[test]
fn a_missing_binary_says_how_to_build_it() {
    let mut g = Graph::new("sup_missing");
    g.start_run(
        "[[process]]\nname = \"x\"\nbinary = \"sge-no-such-service\"\n",
        &["--bin-dir", "/nonexistent-sge-bin-dir"],
    );
    let status = g
        .wait("run", Duration::from_secs(10))
        .expect("sge run ended");
    assert!(!status.success());
    let log = g.log("run");
    assert!(log.contains("sge-no-such-service"), "{log}");
    assert!(log.contains("cargo build --release --workspace"), "{log}");
}

#[test]
fn a_second_graph_on_the_same_prefix_is_refused() {
    let mut g = Graph::new("sup_busy");
    let graph =
        "[[process]]\nname = \"a\"\nbinary = \"/bin/sh\"\nargs = [\"-c\", \"exec sleep 60\"]\n";
    let first = g.start_run(graph, &[]);
    live_children(first, 1);
    // An observer node in the prefix (a recorder, iox2, a test) is fine ...
    let _observer = g.node("a-recorder");
    // ... a second supervisor is not.
    let sge = sge();
    let prefix = g.prefix().to_string();
    let path = g.path("graph.toml");
    g.spawn(
        "second",
        &sge,
        &[
            "run",
            "--graph",
            path.to_str().unwrap(),
            "--prefix",
            &prefix,
        ],
    );
    let status = g
        .wait("second", Duration::from_secs(10))
        .expect("second sge run ended");
    assert!(!status.success());
    let log = g.log("second");
    assert!(
        log.contains("in use by live nodes") && log.contains(&format!("sge-run (pid {first})")),
        "{log}"
    );
    // The first graph is untouched.
    assert!(procs::is_live(first));
    assert_eq!(procs::children(first).len(), 1);
}

/// Runs the `sge` binary to its end; returns (success, stdout + stderr).
fn sge_output(args: &[&str]) -> (bool, String) {
    let out = std::process::Command::new(sge())
        .args(args)
        .output()
        .expect("sge runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}

#[test]
fn run_check_passes_the_shipped_graph_and_names_a_dangling_subscription() {
    let (ok, text) = sge_output(&["run", "--check"]);
    assert!(ok, "{text}");
    assert!(text.contains("graph ok: 7 processes"), "{text}");
    // The shipped graph without its Vicon ingest: the core's mocap
    // subscription dangles in both conditions.
    let g = Graph::new("sup_check");
    let shipped = sge_output(&["run", "--print-graph"]).1;
    let start = shipped
        .find("[[process]]\nname = \"vicon\"")
        .expect("vicon entry");
    let end = start
        + shipped[start..]
            .find("\n\n")
            .expect("end of the vicon entry");
    let broken = format!("{}{}", &shipped[..start], &shipped[end..]);
    let path = g.path("broken.toml");
    std::fs::write(&path, broken).unwrap();
    let (ok, text) = sge_output(&["run", "--check", "--graph", path.to_str().unwrap()]);
    assert!(!ok, "{text}");
    assert!(
        text.contains(
            "process \"core\" subscribes to sge/mocap/frame, but nobody publishes sge/mocap/frame in self and guide"
        ),
        "{text}"
    );
    // `sge run` itself refuses it before it starts anything.
    let (ok, text) = sge_output(&[
        "run",
        "--graph",
        path.to_str().unwrap(),
        "--prefix",
        g.prefix(),
        "--no-build",
        "--seconds",
        "1",
    ]);
    assert!(
        !ok && text.contains("nobody publishes sge/mocap/frame"),
        "{text}"
    );
    // The drawing has every process.
    let (ok, dot) = sge_output(&["graph", "--dot"]);
    assert!(ok, "{dot}");
    for p in [
        "vicon", "camera", "speech", "core", "motor", "world", "teacher",
    ] {
        assert!(dot.contains(&format!("\"p:{p}\" [shape=box")), "{p}: {dot}");
    }
}

/// `sge run --check` names a graph's binaries that cannot run: missing, a
/// directory, not executable; a sound one passes.
#[test]
fn check_names_unusable_binaries() {
    let g = Graph::new("sup_binaries");
    let dir = g.path("bins");
    std::fs::create_dir_all(dir.join("a-directory")).unwrap();
    let plain = dir.join("not-executable");
    std::fs::write(&plain, "#!/bin/sh\nexit 0\n").unwrap();
    let graph = format!(
        "[[process]]\nname = \"gone\"\nbinary = \"{d}/missing\"\n\
         [[process]]\nname = \"folder\"\nbinary = \"{d}/a-directory\"\n\
         [[process]]\nname = \"plain\"\nbinary = \"{d}/not-executable\"\n\
         [[process]]\nname = \"fine\"\nbinary = \"/bin/sh\"\n",
        d = dir.display()
    );
    let path = g.path("graph.toml");
    std::fs::write(&path, graph).unwrap();
    let (ok, text) = sge_output(&["run", "--check", "--graph", path.to_str().unwrap()]);
    assert!(!ok, "{text}");
    assert!(
        text.contains("process gone") && text.contains("does not exist"),
        "{text}"
    );
    assert!(
        text.contains("process folder") && text.contains("is a directory"),
        "{text}"
    );
    assert!(
        text.contains("process plain") && text.contains("not executable"),
        "{text}"
    );
    assert!(!text.contains("process fine"), "{text}");
}

/// A start that fails half-way (the second process cannot be spawned: an
/// executable file the kernel cannot run) leaves no process, node or file
/// of the prefix behind.
#[test]
fn a_failed_start_leaves_nothing_behind() {
    use std::os::unix::fs::PermissionsExt;
    let mut g = Graph::new("sup_failstart");
    // Executable, so `sge run`'s checks pass, but its interpreter does not
    // exist: the exec fails (ENOENT) when the process is spawned, after the
    // first process started.
    let plain = g.path("no-interpreter");
    std::fs::write(&plain, "#!/nonexistent/sge-no-interpreter\n").unwrap();
    std::fs::set_permissions(&plain, std::fs::Permissions::from_mode(0o755)).unwrap();
    let graph = format!(
        "[[process]]\nname = \"first\"\nbinary = \"/bin/sh\"\nargs = [\"-c\", \"exec sleep 60\"]\n\
         [[process]]\nname = \"second\"\nbinary = \"{}\"\n",
        plain.display()
    );
    g.start_run(&graph, &[]);
    let status = g
        .wait("run", Duration::from_secs(15))
        .expect("sge run ended");
    assert!(!status.success());
    let log = g.log("run");
    assert!(log.contains("second"), "{log}");
    let nodes = g.nodes();
    assert!(nodes.alive.is_empty() && nodes.dead.is_empty(), "{nodes:?}");
    assert!(
        sge_ipc::prefix_files(g.prefix()).is_empty(),
        "{:?}",
        sge_ipc::prefix_files(g.prefix())
    );
}
