//! The registry-driven topic mocks (`sge mock topic`): a mock takes the
//! publisher slot of a dead publisher and names the live ones when all are
//! taken; crash-after, hang-after-init, ignore-sigterm, a stale restart
//! under the same node name, garbage and flood seen by a consumer, and a
//! slow consumer that never blocks the publisher. Wall time: about 10 s.
//! (A sample can only be read while its publisher lives: each test drains
//! while the mock runs.)

use std::process::ExitStatus;
use std::time::{Duration, Instant};

use iceoryx2::prelude::ZeroCopySend;
use sge_ipc::{topic, Publisher, Subscriber};
use sge_tests::graph::Graph;
use sge_tests::{build, procs};
use sge_types::{SoundLevel, TextLine};

fn mock(g: &mut Graph, name: &str, args: &[&str]) -> u32 {
    let sge = build::bin("sge");
    let prefix = g.prefix().to_string();
    let mut all = vec!["mock", "topic"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--prefix", &prefix]);
    g.spawn(name, &sge, &all)
}

/// Drains `sub` with `f` until process `name` ends; its exit status.
fn drain_until_exit<T: std::fmt::Debug + ZeroCopySend + 'static>(
    g: &mut Graph,
    name: &str,
    sub: &Subscriber<T>,
    mut f: impl FnMut(&T),
) -> ExitStatus {
    let end = Instant::now() + Duration::from_secs(60);
    loop {
        let _ = sub.drain(|_, v| f(v));
        if let Some(st) = g.wait(name, Duration::from_millis(5)) {
            return st;
        }
        assert!(Instant::now() < end, "{name} did not end");
    }
}

#[test]
fn a_mock_takes_a_dead_publishers_slot_and_names_the_live_ones() {
    let mut g = Graph::new("mock_slots");
    let node = g.node("sge-test-mock-slots");
    let sub = Subscriber::create(&node, &topic::SIM_SOUND).unwrap();
    let _first = Publisher::create(&node, &topic::SIM_SOUND, 1).unwrap();
    // One slot left: a mock that aborts after 5 samples leaves it stale.
    let args = ["sge/sim/sound", "--behavior", "crash-after", "--count", "5"];
    mock(&mut g, "crash", &args);
    let mut got = 0;
    let st = drain_until_exit(&mut g, "crash", &sub, |_| got += 1);
    assert_eq!(
        std::os::unix::process::ExitStatusExt::signal(&st),
        Some(libc::SIGABRT)
    );
    assert!(got <= 5, "{got}");
    // The dead mock's slot is taken over by the next one.
    let args = [
        "sge/sim/sound",
        "--seconds",
        "1",
        "--node-name",
        "sge-world",
    ];
    mock(&mut g, "again", &args);
    let mut again = 0;
    let st = drain_until_exit(&mut g, "again", &sub, |_| again += 1);
    assert!(st.success() && again >= 1, "{}", g.log("again"));
    // Both slots held by live publishers: a clear error.
    let _second = Publisher::create(&node, &topic::SIM_SOUND, 2).unwrap();
    mock(&mut g, "full", &["sge/sim/sound", "--seconds", "1"]);
    let st = g.wait("full", Duration::from_secs(30)).expect("mock ended");
    assert!(!st.success());
    let log = g.log("full");
    assert!(
        log.contains("publisher slots are taken by live nodes")
            && log.contains("sge-test-mock-slots"),
        "{log}"
    );
}

#[test]
fn garbage_and_flood_reach_the_consumer_and_a_slow_consumer_blocks_nobody() {
    let mut g = Graph::new("mock_garbage");
    let node = g.node("sge-test-mock-garbage");
    let text = Subscriber::create(&node, &topic::SPEECH_TEXT).unwrap();
    let args = ["sge/speech/text", "--behavior", "garbage", "--seconds", "1"];
    mock(&mut g, "garbage", &args);
    let (mut bad, mut n) = (0, 0);
    let st = drain_until_exit(&mut g, "garbage", &text, |t: &TextLine| {
        n += 1;
        if t.text.try_as_str().is_err() || t.spoken_at_ns == 0 {
            bad += 1;
        }
    });
    assert!(st.success());
    assert!(n >= 5 && bad == n, "{bad} of {n} invalid");
    // Flood: 100× the nominal 10 Hz for 1 s; the consumer's buffer
    // overflows safely (it gets what it reads in time).
    let sound = Subscriber::create(&node, &topic::SIM_SOUND).unwrap();
    let args = [
        "sge/sim/sound",
        "--behavior",
        "flood",
        "--rate-x",
        "100",
        "--seconds",
        "1",
    ];
    mock(&mut g, "flood", &args);
    let mut received = 0u64;
    let st = drain_until_exit(&mut g, "flood", &sound, |_: &SoundLevel| received += 1);
    assert!(st.success());
    let log = g.log("flood");
    let sent: u64 = log
        .split(": ")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    assert!(
        sent >= 200 && received >= 1 && received <= sent,
        "{received} of {log}"
    );
    // A subscriber that never reads does not slow a publisher down.
    let args = [
        "sge/sim/sound",
        "--behavior",
        "slow-consumer",
        "--seconds",
        "60",
    ];
    let slow = mock(&mut g, "slow", &args);
    assert!(procs::wait_until(Duration::from_secs(30), || g
        .log("slow")
        .contains("never reading")));
    let mut p = Publisher::create(&node, &topic::SIM_SOUND, 3).unwrap();
    let t0 = Instant::now();
    for i in 0..10_000u64 {
        p.send_copy(SoundLevel::new(-90.0, false, i), i).unwrap();
    }
    assert!(t0.elapsed() < Duration::from_secs(10), "{:?}", t0.elapsed());
    procs::signal(slow, libc::SIGKILL);
}

#[test]
fn hung_and_sigterm_deaf_mocks_and_a_stale_restart() {
    let mut g = Graph::new("mock_hang");
    let node = g.node("sge-test-mock-hang");
    let sound = Subscriber::create(&node, &topic::SIM_SOUND).unwrap();
    // Hang after init: alive, no sample.
    let args = [
        "sge/sim/sound",
        "--behavior",
        "hang-after-init",
        "--seconds",
        "60",
    ];
    let hung = mock(&mut g, "hang", &args);
    assert!(procs::wait_until(Duration::from_secs(30), || g
        .log("hang")
        .contains("not publishing")));
    assert!(procs::is_live(hung));
    assert_eq!(sound.drain(|_, _| {}).unwrap(), 0);
    procs::signal(hung, libc::SIGKILL);
    g.wait("hang", Duration::from_secs(10)).expect("killed");
    // Ignores SIGTERM: still publishing after it, ended only by SIGKILL.
    let args = [
        "sge/sim/sound",
        "--behavior",
        "ignore-sigterm",
        "--seconds",
        "60",
        "--node-name",
        "sge-world",
    ];
    let deaf = mock(&mut g, "deaf", &args);
    let mut n = 0;
    assert!(procs::wait_until(Duration::from_secs(30), || {
        n += sound.drain(|_, _| {}).unwrap_or(0);
        n >= 3
    }));
    procs::signal(deaf, libc::SIGTERM);
    let before = n;
    assert!(procs::wait_until(Duration::from_secs(30), || {
        n += sound.drain(|_, _| {}).unwrap_or(0);
        n >= before + 10
    }));
    assert!(procs::is_live(deaf), "SIGTERM ended an ignore-sigterm mock");
    procs::signal(deaf, libc::SIGKILL);
    g.wait("deaf", Duration::from_secs(10)).expect("killed");
    // Stale restart: the same node name after kill -9 starts and publishes.
    let args = [
        "sge/sim/sound",
        "--seconds",
        "1",
        "--node-name",
        "sge-world",
    ];
    mock(&mut g, "restart", &args);
    let mut after = 0;
    let st = drain_until_exit(&mut g, "restart", &sound, |_| after += 1);
    assert!(st.success() && after >= 1, "{}", g.log("restart"));
}
