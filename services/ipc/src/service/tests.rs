use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use iceoryx2_bb_posix::signal::Signal;
use iceoryx2_bb_posix::thread::ThreadBuilder;
use sge_types::Heartbeat;

use super::*;
use crate::{topic, Publisher, Subscriber, TestPrefix};

/// Requests `stop` after `after` from another thread (also the guard that
/// keeps a broken loop from hanging the test).
fn stop_after(stop: &Stop, after: Duration) -> thread::JoinHandle<()> {
    let stop = stop.clone();
    thread::spawn(move || {
        thread::sleep(after);
        stop.request();
    })
}

#[test]
fn the_stop_flag_ends_the_loop() {
    let t = TestPrefix::new();
    let node = crate::node("sge-ipc-loop-stop", t.config()).unwrap();
    let beats = Subscriber::create(&node, &topic::CORE_HEARTBEAT).unwrap();
    let stop = Stop::new();
    let stopper = stop_after(&stop, Duration::from_millis(100));
    let started = Instant::now();
    let mut steps = 0u64;
    let end = WaitLoop::new()
        .listener(beats.listener())
        .interval(Duration::from_millis(5))
        .step_first()
        .run(&stop, |wake| {
            assert_eq!(wake.count, steps);
            steps += 1;
        })
        .unwrap();
    stopper.join().unwrap();
    assert_eq!(end, LoopEnd::Stopped);
    assert!(steps >= 3, "the interval woke the step only {steps} times");
    assert!(started.elapsed() < Duration::from_secs(5));
}

#[test]
fn a_stop_requested_before_the_run_ends_it_without_a_step() {
    let t = TestPrefix::new();
    let node = crate::node("sge-ipc-loop-prestop", t.config()).unwrap();
    let beats = Subscriber::create(&node, &topic::CORE_HEARTBEAT).unwrap();
    let stop = Stop::new();
    stop.request();
    let mut steps = 0;
    let end = WaitLoop::new()
        .listener(beats.listener())
        .step_first()
        .run(&stop, |_| steps += 1)
        .unwrap();
    assert_eq!((end, steps), (LoopEnd::Stopped, 0));
}

#[test]
fn a_notification_wakes_the_step() {
    let t = TestPrefix::new();
    let node = crate::node("sge-ipc-loop-wake", t.config()).unwrap();
    let beats = Subscriber::create(&node, &topic::CORE_HEARTBEAT).unwrap();
    let stop = Stop::new();
    let guard = stop_after(&stop, Duration::from_secs(10));
    let (done, publisher_done) = std::sync::mpsc::channel::<()>();
    let cfg = t.config().clone();
    // Ports are not Send: the publisher lives on its own thread and node.
    let publisher = thread::spawn(move || {
        let node = crate::node("sge-ipc-loop-wake-pub", &cfg).unwrap();
        let mut p = Publisher::create(&node, &topic::CORE_HEARTBEAT, 3).unwrap();
        thread::sleep(Duration::from_millis(100));
        p.send_copy(Heartbeat::new(crate::now_ns(), 7), crate::now_ns())
            .unwrap();
        // Keep the publisher alive until the loop has seen its sample.
        let _ = publisher_done.recv();
    });
    let started = Instant::now();
    let mut got = Vec::new();
    // No interval, no timeout: only the notification can wake the step.
    let end = WaitLoop::new()
        .listener(beats.listener())
        .run(&stop, |_| {
            beats
                .drain(|header, beat| got.push((header.source_id, beat.sequence)))
                .unwrap();
            if !got.is_empty() {
                stop.request();
            }
        })
        .unwrap();
    done.send(()).unwrap();
    publisher.join().unwrap();
    assert_eq!(end, LoopEnd::Stopped);
    assert_eq!(got, vec![(3, 7)]);
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "woken by the guard, not the sample"
    );
    drop(guard);
}

#[test]
fn an_interrupted_wait_does_not_end_the_loop() {
    let t = TestPrefix::new();
    // iceoryx2's handler catches SIGUSR1 from now on (a handled signal
    // interrupts the WaitSet's wait with EINTR).
    let _ = Stop::new().should_stop();
    let cfg = t.config().clone();
    let stop = Stop::new();
    let (ready, ready_rx) = std::sync::mpsc::channel::<()>();
    let interrupts = Arc::new(AtomicU64::new(0));
    let ended = Arc::new(AtomicU64::new(0)); // 1 = Stopped, 2 = TerminationRequest
    let (loop_stop, loop_ready, loop_interrupts, loop_ended) = (
        stop.clone(),
        ready,
        Arc::clone(&interrupts),
        Arc::clone(&ended),
    );
    let mut looping = ThreadBuilder::new()
        .spawn(move || {
            let node = crate::node("sge-ipc-loop-eintr", &cfg).unwrap();
            let beats = Subscriber::create(&node, &topic::CORE_HEARTBEAT).unwrap();
            let end = WaitLoop::new()
                .listener(beats.listener())
                .timeout(Duration::from_secs(10))
                .step_first()
                .run(&loop_stop, |wake| {
                    let _ = loop_ready.send(());
                    loop_interrupts.store(wake.interrupts, Ordering::Relaxed);
                    if beats.drain(|_, _| {}).unwrap() > 0 {
                        loop_stop.request();
                    }
                })
                .unwrap();
            let code = match end {
                LoopEnd::Stopped => 1,
                LoopEnd::TerminationRequest => 2,
            };
            loop_ended.store(code, Ordering::Relaxed);
        })
        .unwrap();
    ready_rx
        .recv_timeout(Duration::from_secs(5))
        .expect("the loop took its first step");
    // The loop thread is now in (or about to enter) its 10 s wait.
    for _ in 0..3 {
        thread::sleep(Duration::from_millis(100));
        looping.send_signal(Signal::UserDefined1).unwrap();
    }
    thread::sleep(Duration::from_millis(100));
    assert_eq!(ended.load(Ordering::Relaxed), 0, "an EINTR ended the loop");
    // A sample wakes the step, which stops the loop.
    let node = crate::node("sge-ipc-loop-eintr-pub", t.config()).unwrap();
    let mut p = Publisher::create(&node, &topic::CORE_HEARTBEAT, 0).unwrap();
    p.send_copy(Heartbeat::new(crate::now_ns(), 0), crate::now_ns())
        .unwrap();
    drop(looping); // joins
    assert_eq!(ended.load(Ordering::Relaxed), 1);
    assert!(interrupts.load(Ordering::Relaxed) >= 1, "no EINTR seen");
    assert!(stop.is_requested());
}

#[test]
fn setup_errors_keep_the_typed_cause() {
    let e: SetupError = crate::Prefix::new("a/b").unwrap_err().into();
    assert!(matches!(e, SetupError::Prefix(_)));
    assert!(e.to_string().contains("invalid iceoryx2 prefix"));
    let t = TestPrefix::new();
    let (_, node) = open_node("sge-ipc-open-node", Some(t.prefix().as_str())).unwrap();
    assert_eq!(node.name().as_str(), "sge-ipc-open-node");
    assert!(matches!(
        open_node("x", Some("bad/prefix")),
        Err(SetupError::Prefix(_))
    ));
    // A WaitSet without attachments cannot wait.
    let stop = Stop::new();
    assert!(matches!(
        WaitLoop::new().run(&stop, |_| {}),
        Err(SetupError::Wait(WaitSetRunError::NoAttachments))
    ));
}
