//! Defect 8: a grandchild of a graph process (a process a service started)
//! is not orphaned when the supervisor is SIGKILLed: its process group is
//! stopped too. And a child inherits no descriptor of the supervisor's
//! iceoryx2 node. Wall time: about 3–5 s.

use std::time::Duration;

use sge_tests::graph::Graph;
use sge_tests::procs;

#[test]
fn a_sigkilled_supervisor_leaves_no_grandchild_running() {
    let mut g = Graph::new("orphans");
    let pidfile = g.path("grandchild.pid");
    let fds = g.path("fds.txt");
    // The child ignores SIGTERM's default (it waits), its grandchild sleeps.
    let graph = format!(
        r#"
            [[process]]
            name = "parent"
            binary = "/bin/sh"
            args = ["-c", "sleep 300 & echo $! > {}; wait"]
            [[process]]
            name = "fds"
            binary = "/bin/sh"
            args = ["-c", "ls -l /proc/self/fd/ > {}.tmp; mv {}.tmp {}; exec sleep 300"]
            "#,
        pidfile.display(),
        fds.display(),
        fds.display(),
        fds.display(),
    );
    g.start_run(&graph, &[]);
    let mut grandchild = 0u32;
    let started = procs::wait_until(Duration::from_secs(30), || {
        grandchild = std::fs::read_to_string(&pidfile)
            .ok()
            .and_then(|t| t.trim().parse().ok())
            .unwrap_or(0);
        grandchild > 0 && procs::is_live(grandchild)
    });
    assert!(started, "the grandchild never started\n{}", g.log("run"));
    assert!(
        procs::wait_until(Duration::from_secs(30), || fds.exists()),
        "the fds process never listed its descriptors\n{}",
        g.log("run")
    );
    // A child inherits none of the supervisor's iceoryx2 files or sockets.
    let listing = std::fs::read_to_string(&fds).unwrap();
    assert!(
        !listing.contains("iceoryx2") && !listing.contains("socket:"),
        "descriptors inherited from sge run:\n{listing}"
    );
    g.signal("run", libc::SIGKILL);
    g.wait("run", Duration::from_secs(10))
        .expect("sge run killed");
    let gone = procs::wait_until(Duration::from_secs(15), || !procs::is_live(grandchild));
    if !gone {
        procs::signal(grandchild, libc::SIGKILL);
    }
    assert!(
        gone,
        "grandchild {grandchild} outlived the SIGKILLed supervisor"
    );
}
