//! Several graphs on one machine never talk: two default graphs started at
//! once, each on its own prefix, get their own Vicon port (a free one: the
//! simulated world's stream is private to its run), and each graph's Vicon
//! service sees only its own world's frames: no stale or jumping frame (the
//! mark of a second stream on its port), no bind error, no restart, exit 0.
//! Wall time: about 20 s.

use std::time::Duration;

use sge_tests::graph::Graph;
use sge_tests::{build, procs, read_json, tail_logs};

/// Starts a 12 s SELF run of the default graph in `g`.
fn start(g: &mut Graph) {
    let sge = build::bin("sge");
    let json = g.path("summary.json");
    let run_dir = g.path("run");
    let prefix = g.prefix().to_string();
    g.spawn(
        "run",
        &sge,
        &[
            "run",
            "--condition",
            "self",
            "--seconds",
            "12",
            "--prefix",
            &prefix,
            "--json",
            json.to_str().unwrap(),
            "--run-dir",
            run_dir.to_str().unwrap(),
            "--no-build",
            "--quiet",
            // The live view too: its port is a free one by default.
            "--foxglove",
        ],
    );
}

/// The live view's URL a run printed (`ws://127.0.0.1:PORT`).
fn live_url(console: &str) -> String {
    console
        .split_whitespace()
        .find(|w| w.starts_with("ws://"))
        .unwrap_or_else(|| panic!("no live view URL:\n{console}"))
        .to_string()
}

/// Starts `sge console` on the graph's prefix with its default address and
/// returns the page's address it printed (`http://127.0.0.1:PORT/`).
fn console_url(g: &mut Graph) -> String {
    let sge = build::bin("sge");
    let prefix = g.prefix().to_string();
    g.spawn(
        "console",
        &sge,
        &["console", "--prefix", &prefix, "--seconds", "8"],
    );
    let mut url = None;
    let printed = procs::wait_until(Duration::from_secs(60), || {
        url = g
            .log("console")
            .split_whitespace()
            .find(|w| w.starts_with("http://127.0.0.1:"))
            .map(|w| w.split("?token=").next().unwrap_or(w).to_string());
        url.is_some()
    });
    let log = g.log("console");
    assert!(printed, "no console URL:\n{log}");
    let url = url.unwrap_or_default();
    assert!(!url.ends_with(":0/"), "{log}");
    url
}

#[test]
fn two_default_graphs_at_once_each_see_only_their_own_world() {
    build::ensure_built();
    let mut a = Graph::new("iso_a");
    let mut b = Graph::new("iso_b");
    start(&mut a);
    start(&mut b);
    // Each graph's console, on its default address: a free port each.
    let consoles: Vec<String> = [&mut a, &mut b].into_iter().map(console_url).collect();
    assert_ne!(consoles[0], consoles[1], "both consoles on one port");
    let mut ports = Vec::new();
    let mut urls = Vec::new();
    for g in [&mut a, &mut b] {
        let status = g.wait("run", Duration::from_secs(120));
        let run_dir = g.path("run");
        let logs = format!("{}\n{}", g.log("run"), tail_logs(&run_dir, 40));
        let status = status.unwrap_or_else(|| panic!("sge run did not end:\n{logs}"));
        assert!(status.success(), "{logs}");
        let s = read_json(&g.path("summary.json"));
        ports.push(s["vicon_port"].as_u64().unwrap());
        urls.push(live_url(&g.log("run")));
        for p in s["processes"].as_array().unwrap() {
            assert_eq!(p["restarts"], 0, "{p}\n{logs}");
        }
        let frames = s["samples"]["sge/mocap/frame"].as_u64().unwrap_or(0);
        assert!(frames > 200, "{frames} mocap frames\n{logs}");
        let vicon = std::fs::read_to_string(run_dir.join("vicon.log")).unwrap_or_default();
        for mark in ["stale Vicon frame", "jumps ahead", "in use", "ERROR"] {
            assert!(
                !vicon.contains(mark),
                "{mark:?} in the Vicon log of {}:\n{vicon}",
                g.prefix()
            );
        }
    }
    assert_ne!(ports[0], ports[1], "both graphs on one Vicon port");
    assert_ne!(urls[0], urls[1], "both live views on one port");
    assert!(ports.iter().all(|&p| p != 51001 && p != 0), "{ports:?}");
}
