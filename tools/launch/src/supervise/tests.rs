//! Tests of the supervisor with stand-in processes.
#![allow(unsafe_code)] // kill(2) to look for processes

use super::*;

fn sh(name: &str, script: &str, restart: RestartPolicy, max_restarts: u32) -> Launch {
    Launch {
        name: name.into(),
        program: "/bin/sh".into(),
        args: vec!["-c".into(), script.into()],
        env: vec![],
        restart,
        max_restarts,
        backoff: Backoff {
            base: Duration::from_millis(50),
            max: Duration::from_millis(200),
            stable_after: Duration::from_secs(60),
        },
        output: Output::Null,
    }
}

fn alive(pid: u32) -> bool {
    // SAFETY: signal 0 only checks for existence.
    unsafe { libc::kill(pid as i32, 0) == 0 }
}

/// Polls until `until` holds or `timeout` passes; returns every event.
fn poll_until(
    sup: &mut Supervisor,
    timeout: Duration,
    mut until: impl FnMut(&Supervisor, &[Event]) -> bool,
) -> Vec<Event> {
    let end = Instant::now() + timeout;
    let mut all = Vec::new();
    while Instant::now() < end {
        all.extend(sup.poll(Instant::now()));
        if until(sup, &all) {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    all
}

#[test]
fn crashing_process_is_restarted_with_growing_backoff_then_given_up() {
    let mut sup = Supervisor::start(
        vec![sh("crash", "exit 1", RestartPolicy::OnFailure, 3)],
        &[],
    )
    .unwrap();
    let t0 = Instant::now();
    let events = poll_until(&mut sup, Duration::from_secs(10), |s, _| s.all_down());
    let delays: Vec<Duration> = events
        .iter()
        .filter_map(|e| match e {
            Event::Exited { restart_in, .. } => Some(*restart_in),
            _ => None,
        })
        .flatten()
        .collect();
    // 3 restarts: 50, 100, 200 ms; the 4th exit gives up.
    assert_eq!(
        delays,
        [50, 100, 200].map(Duration::from_millis).to_vec(),
        "{events:?}"
    );
    assert!(events.contains(&Event::GaveUp {
        name: "crash".into()
    }));
    assert!(t0.elapsed() >= Duration::from_millis(350));
    let rec = &sup.records()[0];
    assert_eq!(rec.restarts, 3);
    assert_eq!(rec.exits.len(), 4);
    assert!(rec.exits.iter().all(|e| e.code == Some(1)));
    assert_eq!(rec.final_state, "gave-up");
    assert_eq!(rec.pids.len(), 4);
    assert!(rec.pids.iter().all(|&p| !alive(p)), "every pid reaped");
}

#[test]
fn policy_decides_which_exits_restart() {
    let mut sup = Supervisor::start(
        vec![
            sh("clean-never", "exit 0", RestartPolicy::Never, 5),
            sh("fail-never", "exit 3", RestartPolicy::Never, 5),
            sh("clean-onfail", "exit 0", RestartPolicy::OnFailure, 5),
            sh("clean-always", "exit 0", RestartPolicy::Always, 2),
        ],
        &[],
    )
    .unwrap();
    poll_until(&mut sup, Duration::from_secs(10), |s, _| s.all_down());
    let r: Vec<(String, u32, &str)> = sup
        .records()
        .into_iter()
        .map(|r| (r.name, r.restarts, r.final_state))
        .collect();
    assert_eq!(
        r,
        [
            ("clean-never".into(), 0, "exited"),
            ("fail-never".into(), 0, "exited"),
            ("clean-onfail".into(), 0, "exited"),
            ("clean-always".into(), 2, "gave-up"),
        ]
    );
}

#[test]
fn sigkilled_process_is_restarted_and_env_is_passed() {
    let dir = tempdir();
    let out = dir.join("env.txt");
    let script = format!(
        "echo \"$SGE_IOX2_PREFIX $EXTRA\" >> '{}'; exec sleep 30",
        out.display()
    );
    let mut launch = sh("victim", &script, RestartPolicy::OnFailure, 5);
    launch.env = vec![("EXTRA".into(), "x".into())];
    let mut sup =
        Supervisor::start(vec![launch], &[("SGE_IOX2_PREFIX".into(), "pfx_".into())]).unwrap();
    let first = sup.pids()[0].1.unwrap();
    std::thread::sleep(Duration::from_millis(100));
    // SAFETY: plain kill of our own child.
    unsafe { libc::kill(first as i32, libc::SIGKILL) };
    let events = poll_until(&mut sup, Duration::from_secs(5), |_, ev| {
        ev.iter().any(|e| matches!(e, Event::Restarted { .. }))
    });
    let exit = events
        .iter()
        .find_map(|e| match e {
            Event::Exited { exit, .. } => Some(*exit),
            _ => None,
        })
        .unwrap();
    assert_eq!(exit.signal, Some(libc::SIGKILL), "{events:?}");
    assert_eq!(exit.to_string(), "killed by SIGKILL");
    let second = sup.pids()[0].1.unwrap();
    assert_ne!(first, second);
    assert!(alive(second));
    std::thread::sleep(Duration::from_millis(100));
    let report = sup.shutdown(Duration::from_secs(3));
    assert_eq!(report.terminated, ["victim"]);
    assert!(!alive(second));
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text, "pfx_ x\npfx_ x\n");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn shutdown_kills_sigterm_ignorers_and_their_children() {
    // The shell ignores SIGTERM and starts a grandchild that does too.
    let stubborn = sh(
        "stubborn",
        "trap '' TERM; sh -c \"trap '' TERM; sleep 30; true\" & sleep 30; true",
        RestartPolicy::Always,
        5,
    );
    let polite = sh("polite", "exec sleep 30", RestartPolicy::Always, 5);
    let mut sup = Supervisor::start(vec![stubborn, polite], &[]).unwrap();
    std::thread::sleep(Duration::from_millis(200));
    let pids: Vec<u32> = sup.pids().iter().map(|p| p.1.unwrap()).collect();
    let t0 = Instant::now();
    let report = sup.shutdown(Duration::from_millis(500));
    let took = t0.elapsed();
    assert_eq!(report.killed, ["stubborn"]);
    assert_eq!(report.terminated, ["polite"]);
    assert!(took >= Duration::from_millis(500) && took < Duration::from_secs(3));
    for pid in pids {
        assert!(!alive(pid), "{pid} still exists");
        assert!(!group_alive(pid), "group {pid} still has live members");
    }
    // No restart after shutdown.
    assert!(sup
        .poll(Instant::now() + Duration::from_secs(60))
        .is_empty());
    assert!(sup.all_down());
}

#[test]
fn drop_without_shutdown_leaves_no_process() {
    let sup = Supervisor::start(
        vec![sh("a", "exec sleep 30", RestartPolicy::Always, 1)],
        &[],
    )
    .unwrap();
    let pid = sup.pids()[0].1.unwrap();
    drop(sup);
    assert!(!alive(pid));
}

#[test]
fn failed_start_stops_the_processes_already_started() {
    let dir = tempdir();
    let pidfile = dir.join("pid");
    let ok = sh(
        "ok",
        &format!("echo $$ > '{}'; exec sleep 30", pidfile.display()),
        RestartPolicy::Always,
        1,
    );
    let mut missing = sh("missing", "", RestartPolicy::Always, 1);
    missing.program = "/nonexistent/sge-nothing".into();
    let err = Supervisor::start(vec![ok, missing], &[]).unwrap_err();
    assert!(err.to_string().contains("cannot start missing"), "{err}");
    // The first one may not have written its pid before it was killed;
    // if it did, that pid is gone.
    if let Ok(text) = std::fs::read_to_string(&pidfile) {
        if let Ok(pid) = text.trim().parse::<u32>() {
            assert!(!alive(pid));
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn stable_run_resets_the_backoff() {
    let mut l = sh("s", "sleep 0.3; exit 1", RestartPolicy::OnFailure, 5);
    l.backoff.stable_after = Duration::from_millis(200);
    let mut sup = Supervisor::start(vec![l], &[]).unwrap();
    let events = poll_until(&mut sup, Duration::from_secs(5), |_, ev| {
        ev.iter()
            .filter(|e| matches!(e, Event::Exited { .. }))
            .count()
            >= 3
    });
    let delays: Vec<Option<Duration>> = events
        .iter()
        .filter_map(|e| match e {
            Event::Exited { restart_in, .. } => Some(*restart_in),
            _ => None,
        })
        .collect();
    // Each run lasts 300 ms > 200 ms: always the base delay.
    assert!(
        delays.iter().all(|d| *d == Some(Duration::from_millis(50))),
        "{delays:?}"
    );
}

fn tempdir() -> PathBuf {
    static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("sge-sup-test-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}
