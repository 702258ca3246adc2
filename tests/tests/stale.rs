//! Stale iceoryx2 resources of a SIGKILLed node are removed: by
//! `sge_ipc::remove_stale_nodes` (what every service and the supervisor
//! call), and by `sge run` before it starts a graph on a prefix.
//! Uses the real `sge-vicon` (a node with a publisher). Wall time: about 3 s.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::time::Duration;

use sge_tests::graph::{free_udp_port, Graph};
use sge_tests::{build, procs, read_json};

/// Starts sge-vicon, waits until its node is alive, SIGKILLs it; returns its
/// pid and the files of the prefix while it was alive.
fn kill_a_vicon_node(g: &mut Graph) -> (u32, BTreeSet<PathBuf>) {
    let vicon = build::bin("sge-vicon");
    let bind = format!("127.0.0.1:{}", free_udp_port());
    let prefix = g.prefix().to_string();
    let pid = g.spawn("vicon", &vicon, &["--prefix", &prefix, "--bind", &bind]);

    let up = procs::wait_until(Duration::from_secs(10), || {
        g.nodes()
            .alive
            .iter()
            .any(|(name, p)| name == "sge-vicon" && *p == pid)
    });
    assert!(up, "sge-vicon's node never appeared\n{}", g.log("vicon"));
    // Its services exist once it logs "vicon ready" (after its ports).
    let ready = procs::wait_until(Duration::from_secs(30), || {
        g.log("vicon").contains("vicon ready")
    });
    assert!(ready, "sge-vicon never got ready\n{}", g.log("vicon"));
    let files: BTreeSet<PathBuf> = sge_ipc::prefix_files(&prefix).into_iter().collect();
    assert!(
        files.iter().any(|f| f.starts_with("/dev/shm")),
        "no shared memory of the prefix: {files:?}"
    );
    g.signal("vicon", libc::SIGKILL);
    let status = g.wait("vicon", Duration::from_secs(5)).expect("vicon died");
    assert_eq!(
        std::os::unix::process::ExitStatusExt::signal(&status),
        Some(9)
    );
    (pid, files)
}

#[test]
fn a_sigkilled_nodes_resources_are_removed_by_remove_stale_nodes() {
    let mut g = Graph::new("stale_ipc");

    let (pid, files_alive) = kill_a_vicon_node(&mut g);

    // Dead, and its files are still there.
    let before = g.nodes();
    assert!(before.alive.is_empty(), "{before:?}");
    assert_eq!(before.dead, [("sge-vicon".to_string(), pid)]);
    let left: BTreeSet<PathBuf> = sge_ipc::prefix_files(g.prefix()).into_iter().collect();
    assert!(!left.is_empty());

    assert_eq!(sge_ipc::remove_stale_nodes(&g.config()).unwrap().removed, 1);

    let after = g.nodes();
    assert!(after.alive.is_empty() && after.dead.is_empty(), "{after:?}");
    // Every file the dead node had is gone, except the one global
    // management segment a prefix keeps after any node (docs/IPC-NOTES).
    let remaining: Vec<PathBuf> = sge_ipc::prefix_files(g.prefix())
        .into_iter()
        .filter(|f| files_alive.contains(f))
        .filter(|f| !f.to_string_lossy().ends_with(".global_mgmt"))
        .collect();
    assert!(remaining.is_empty(), "stale files left: {remaining:?}");
}

#[test]
fn sge_run_removes_the_prefixs_stale_nodes_and_files_before_it_starts() {
    let mut g = Graph::new("stale_run");

    kill_a_vicon_node(&mut g);
    assert_eq!(g.nodes().dead.len(), 1);

    let json = g.path("summary.json");
    g.start_run(
        "[[process]]\nname = \"a\"\nbinary = \"/bin/sh\"\nargs = [\"-c\", \"exec sleep 60\"]\n",
        &["--seconds", "1"],
    );
    let status = g
        .wait("run", Duration::from_secs(15))
        .expect("sge run ended");
    assert!(status.success(), "{}", g.log("run"));
    let s = read_json(&json);
    assert_eq!(s["stale_nodes_removed"], 1, "{s:#}");
    let after = g.nodes();
    assert!(after.alive.is_empty() && after.dead.is_empty(), "{after:?}");
    // sge run also removes the prefix's files at the end.
    assert!(sge_ipc::prefix_files(g.prefix()).is_empty());
}
