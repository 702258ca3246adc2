//! The `hop` and `payload` suites: one publisher (this process) → one
//! subscriber (a `sge bench-peer` process), raw iceoryx2 ports and
//! `sge-ipc` ports on services with the same QoS, in blocks interleaved in
//! one run.
//!
//! Latency is one-way: the publisher stamps `published_at_ns` (the shared
//! `CLOCK_MONOTONIC`) just before `send`, the peer subtracts it from the
//! clock just after `receive`. The raw publisher writes the same
//! [`SampleHeader`] by hand, and in event mode notifies as a raw iceoryx2
//! user would (`notify()` after `send`); in poll mode it does not, and the
//! `sge-ipc` subscriber is a [`Poll`](sge_ipc::Poll) one (no listener). The
//! publisher also times its own publish call (`send_*_us`).

use std::fmt::Debug;
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use crate::error::{OrFailed, RigError, Step};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};
use sge_ipc::frame::ReceivedFrame;
use sge_ipc::topic::{self, FrameTopic, Topic, SAMPLE_EVENT};
use sge_ipc::{FrameInfo, FramePublisher, FrameSubscriber, IpcNode, Publisher, Subscriber};
use sge_types::{CameraFrameHeader, SampleHeader};

use super::anchor::{bench_frame_topic, raw_event, raw_frames, raw_name, raw_pubsub};
use super::stats::{ratio, Series, Summary};
use super::Mode;

type Result<T, E = RigError> = std::result::Result<T, E>;

/// Every fixed-size payload type of the graph, by the topic that carries it.
pub const HOP_TOPICS: &[&str] = &[
    "sge/mocap/frame",
    "sge/camera/detections",
    "sge/sim/sound",
    "sge/speech/utterance",
    "sge/speech/text",
    "sge/belief/state",
    "sge/motor/command",
    "sge/motor/status",
    "sge/face/cue",
    "sge/learner/event",
    "sge/core/heartbeat",
];

/// The frame sizes of the payload suite: 64 B, 4 KB, 640×480 RGB, 1080p RGB.
pub const PAYLOAD_BYTES: &[usize] = &[64, 4096, 921_600, 6_220_800];

/// Calls `$body` with `$t` bound to the [`Topic`] constant named `$name`.
macro_rules! with_topic {
    ($name:expr, |$t:ident| $body:expr) => {
        match $name {
            "sge/mocap/frame" => {
                let $t = topic::MOCAP_FRAME;
                $body
            }
            "sge/camera/detections" => {
                let $t = topic::CAMERA_DETECTIONS;
                $body
            }
            "sge/sim/sound" => {
                let $t = topic::SIM_SOUND;
                $body
            }
            "sge/speech/utterance" => {
                let $t = topic::SPEECH_UTTERANCE;
                $body
            }
            "sge/speech/text" => {
                let $t = topic::SPEECH_TEXT;
                $body
            }
            "sge/belief/state" => {
                let $t = topic::BELIEF_STATE;
                $body
            }
            "sge/motor/command" => {
                let $t = topic::MOTOR_COMMAND;
                $body
            }
            "sge/motor/status" => {
                let $t = topic::MOTOR_STATUS;
                $body
            }
            "sge/face/cue" => {
                let $t = topic::FACE_CUE;
                $body
            }
            "sge/learner/event" => {
                let $t = topic::LEARNER_EVENT;
                $body
            }
            "sge/core/heartbeat" => {
                let $t = topic::CORE_HEARTBEAT;
                $body
            }
            other => {
                return Err(RigError::Failed(format!(
                    "no hop benchmark for topic {other:?} (known: {HOP_TOPICS:?})"
                )))
            }
        }
    };
}

/// One row of the hop suite.
#[derive(Debug, Clone, Serialize)]
pub struct HopRow {
    /// The topic (its payload type's).
    pub topic: String,
    /// Payload bytes.
    pub bytes: usize,
    /// `poll` or `event`.
    pub mode: Mode,
    /// Raw iceoryx2 send→receive, p50 µs.
    pub raw_p50_us: f64,
    /// Raw iceoryx2 send→receive, p99 µs.
    pub raw_p99_us: f64,
    /// `sge-ipc` send→receive, p50 µs.
    pub sge_p50_us: f64,
    /// `sge-ipc` send→receive, p99 µs.
    pub sge_p99_us: f64,
    /// `sge_p50_us / raw_p50_us`.
    pub ratio_p50: f64,
    /// `sge_p99_us / raw_p99_us`.
    pub ratio_p99: f64,
    /// The raw publish call (loan, write, send, notify in event mode), p50 µs.
    pub raw_send_p50_us: f64,
    /// The `sge-ipc` publish call, p50 µs.
    pub sge_send_p50_us: f64,
    /// Every percentile of both series.
    pub raw: Summary,
    /// Every percentile of both series.
    pub sge: Summary,
    /// Samples sent per side and not received (overflow or late start).
    pub lost: u64,
}

/// One row of the payload suite.
#[derive(Debug, Clone, Serialize)]
pub struct PayloadRow {
    /// Frame bytes.
    pub bytes: usize,
    /// `poll` or `event`.
    pub mode: Mode,
    /// Raw send→receive p50 µs.
    pub raw_p50_us: f64,
    /// Raw send→receive p99 µs.
    pub raw_p99_us: f64,
    /// `sge-ipc` send→receive p50 µs.
    pub sge_p50_us: f64,
    /// `sge-ipc` send→receive p99 µs.
    pub sge_p99_us: f64,
    /// `sge_p50_us / raw_p50_us`.
    pub ratio_p50: f64,
    /// `sge_p99_us / raw_p99_us`.
    pub ratio_p99: f64,
    /// Loan + write in place (the publisher filling the frame), p50 µs, `sge-ipc`.
    pub fill_p50_us: f64,
    /// Every percentile.
    pub raw: Summary,
    /// Every percentile.
    pub sge: Summary,
    /// Frames not received.
    pub lost: u64,
}

/// The samples per block and blocks of a suite.
#[derive(Debug, Clone, Copy)]
pub struct Plan {
    /// Measured samples per block and side.
    pub per_block: usize,
    /// Blocks per side (interleaved: raw, sge, sge, raw, …).
    pub blocks: usize,
    /// Time between two sends.
    pub pace: Duration,
    /// Warm-up samples per side before the blocks (not measured:
    /// connections, page faults); the peer drops sequence numbers below it.
    pub warmup: u64,
}

/// What the peer reports at the end (one JSON line on stdout).
#[derive(Debug, Default, Serialize, Deserialize)]
pub(super) struct PeerReport {
    /// Raw side, ns.
    pub(super) raw: Vec<u64>,
    /// sge-ipc side, ns.
    pub(super) sge: Vec<u64>,
    /// Samples that failed a check.
    pub(super) bad: u64,
}

// ----- the peer (subscriber process) -----

/// Sets the flag when stdin reaches its end (the driver is done).
fn watch_stdin() -> Arc<AtomicBool> {
    let done = Arc::new(AtomicBool::new(false));
    let flag = done.clone();
    std::thread::spawn(move || {
        let mut sink = Vec::new();
        let _ = std::io::Read::read_to_end(&mut std::io::stdin(), &mut sink);
        flag.store(true, Ordering::Relaxed);
    });
    done
}

pub(super) fn ready_and_report(
    report: impl FnOnce(&AtomicBool) -> Result<PeerReport>,
) -> Result<()> {
    let done = watch_stdin();
    let mut out = std::io::stdout().lock();
    writeln!(out, "ready")?;
    out.flush()?;
    let r = report(&done)?;
    writeln!(out, "{}", serde_json::to_string(&r)?)?;
    out.flush()?;
    Ok(())
}

/// `sge bench-peer hop`: subscribes to `topic` (raw and sge-ipc), reports.
pub fn peer_hop(node: &IpcNode, topic_name: &str, mode: Mode, warmup: u64) -> Result<()> {
    with_topic!(topic_name, |t| peer_hop_typed(node, t, mode, warmup))
}

fn peer_hop_typed<T: Debug + ZeroCopySend + 'static>(
    node: &IpcNode,
    t: Topic<T>,
    mode: Mode,
    warmup: u64,
) -> Result<()> {
    let raw_name = raw_name(t.name);
    let raw = raw_pubsub::<T>(node, &raw_name, &t.qos)?;
    let raw_sub = raw
        .subscriber_builder()
        .buffer_size(t.qos.subscriber_max_buffer_size)
        .create()
        .step("iceoryx2")?;
    let mut report = PeerReport::default();
    let on_raw = |h: &SampleHeader, r: &mut PeerReport| {
        if h.sequence >= warmup {
            r.raw
                .push(sge_ipc::now_ns().saturating_sub(h.published_at_ns));
        }
    };
    let on_sge = |h: &SampleHeader, r: &mut PeerReport| {
        if h.sequence >= warmup {
            r.sge
                .push(sge_ipc::now_ns().saturating_sub(h.published_at_ns));
        }
    };
    match mode {
        Mode::Poll => {
            let sub = Subscriber::create_polling(node, &t)?;
            ready_and_report(|done| {
                let mut spins = 0u32;
                loop {
                    while let Ok(Some(s)) = raw_sub.receive() {
                        on_raw(s.user_header(), &mut report);
                    }
                    while let Ok(Some(s)) = sub.receive() {
                        on_sge(s.user_header(), &mut report);
                    }
                    spins = spins.wrapping_add(1);
                    if spins.is_multiple_of(1024) && done.load(Ordering::Relaxed) {
                        return Ok(report);
                    }
                    std::hint::spin_loop();
                }
            })
        }
        Mode::Event => {
            let raw_ev = raw_event(node, &raw_name, &t.qos)?;
            let raw_listener = raw_ev.listener_builder().create().step("iceoryx2")?;
            let sub = Subscriber::create(node, &t)?;
            let ws = WaitSetBuilder::new()
                .create::<ipc::Service>()
                .step("iceoryx2")?;
            let g_raw = ws.attach_notification(&raw_listener).step("iceoryx2")?;
            let g_sge = ws.attach_notification(sub.listener()).step("iceoryx2")?;
            ready_and_report(|done| {
                while !done.load(Ordering::Relaxed) {
                    // Only the side that woke us is served: neither pays
                    // for the other's syscalls.
                    let _ = ws.wait_and_process_once_with_timeout(
                        |id| {
                            if id.has_event_from(&g_raw) {
                                let _ = raw_listener.try_wait(|_| {});
                                while let Ok(Some(s)) = raw_sub.receive() {
                                    on_raw(s.user_header(), &mut report);
                                }
                            }
                            if id.has_event_from(&g_sge) {
                                let _ = sub.drain(|h, _| on_sge(h, &mut report));
                            }
                            CallbackProgression::Continue
                        },
                        Duration::from_millis(20),
                    );
                }
                Ok(report)
            })
        }
    }
}

/// The raw side's frame subscriber of the payload suite.
type RawFrameSubscriber =
    iceoryx2::port::subscriber::Subscriber<ipc::Service, [u8], CameraFrameHeader>;

/// The raw side's frame publisher of the payload suite.
type RawFramePublisher =
    iceoryx2::port::publisher::Publisher<ipc::Service, [u8], CameraFrameHeader>;

/// `sge bench-peer payload`: subscribes to the frame topics (raw, sge-ipc).
pub fn peer_frames(node: &IpcNode, mode: Mode, warmup: u64) -> Result<()> {
    let t = bench_frame_topic();
    let raw_name = raw_name(t.name);
    let raw = raw_frames(node, &raw_name, &t.qos)?;
    let raw_sub = raw
        .subscriber_builder()
        .buffer_size(t.qos.subscriber_max_buffer_size)
        .create()
        .step("iceoryx2")?;
    match mode {
        Mode::Poll => peer_frames_poll(node, &t, &raw_sub, warmup),
        Mode::Event => peer_frames_event(node, &t, &raw_name, &raw_sub, warmup),
    }
}

/// Takes every frame `receive` has waiting: each checked (length) and
/// touched (first and last byte; a receiver that reads nothing would
/// measure nothing), its latency into `out` from sequence `warmup` on; a
/// frame of the wrong length counts as `bad`.
fn take_frames<E>(
    mut receive: impl FnMut() -> std::result::Result<Option<ReceivedFrame>, E>,
    warmup: u64,
    out: &mut Vec<u64>,
    bad: &mut u64,
) {
    while let Ok(Some(s)) = receive() {
        let (h, payload) = (s.user_header(), s.payload());
        let now = sge_ipc::now_ns();
        if payload.len() as u64 != h.frame_len() || payload.is_empty() {
            *bad += 1;
            continue;
        }
        std::hint::black_box((payload[0], payload[payload.len() - 1]));
        if h.header.sequence >= warmup {
            out.push(now.saturating_sub(h.header.published_at_ns));
        }
    }
}

/// The payload peer in poll mode: spins over both subscribers until the
/// driver is done.
fn peer_frames_poll(
    node: &IpcNode,
    t: &FrameTopic,
    raw_sub: &RawFrameSubscriber,
    warmup: u64,
) -> Result<()> {
    let mut report = PeerReport::default();
    let sub = FrameSubscriber::create_polling(node, t)?;
    ready_and_report(|done| {
        let mut spins = 0u32;
        loop {
            take_frames(
                || raw_sub.receive(),
                warmup,
                &mut report.raw,
                &mut report.bad,
            );
            take_frames(|| sub.receive(), warmup, &mut report.sge, &mut report.bad);
            spins = spins.wrapping_add(1);
            if spins.is_multiple_of(1024) && done.load(Ordering::Relaxed) {
                return Ok(report);
            }
            std::hint::spin_loop();
        }
    })
}

/// The payload peer in event mode: a WaitSet on both sides' events, each
/// side served when it woke us, until the driver is done.
fn peer_frames_event(
    node: &IpcNode,
    t: &FrameTopic,
    raw_name: &str,
    raw_sub: &RawFrameSubscriber,
    warmup: u64,
) -> Result<()> {
    let mut report = PeerReport::default();
    let raw_ev = raw_event(node, raw_name, &t.qos)?;
    let raw_listener = raw_ev.listener_builder().create().step("iceoryx2")?;
    let sub = FrameSubscriber::create(node, t)?;
    let ws = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .step("iceoryx2")?;
    let g_raw = ws.attach_notification(&raw_listener).step("iceoryx2")?;
    let g_sge = ws.attach_notification(sub.listener()).step("iceoryx2")?;
    ready_and_report(|done| {
        while !done.load(Ordering::Relaxed) {
            let _ = ws.wait_and_process_once_with_timeout(
                |id| {
                    if id.has_event_from(&g_raw) {
                        let _ = raw_listener.try_wait(|_| {});
                        take_frames(
                            || raw_sub.receive(),
                            warmup,
                            &mut report.raw,
                            &mut report.bad,
                        );
                    }
                    if id.has_event_from(&g_sge) {
                        sub.clear_events();
                        take_frames(|| sub.receive(), warmup, &mut report.sge, &mut report.bad);
                    }
                    CallbackProgression::Continue
                },
                Duration::from_millis(20),
            );
        }
        Ok(report)
    })
}

// ----- the driver (publisher) -----

/// A running peer process; killed when dropped if still running.
pub(super) struct Peer {
    child: Child,
    stdin: Option<ChildStdin>,
    stdout: BufReader<ChildStdout>,
}

impl Peer {
    pub(super) fn start(prefix: &str, args: &[&str]) -> Result<Self> {
        let exe = sge_launch::locate::sge_exe().step("locating the sge executable")?;
        let mut child = Command::new(exe)
            .arg("bench-peer")
            .args(["--prefix", prefix])
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .step("starting `sge bench-peer`")?;
        let stdin = child.stdin.take();
        let stdout = child
            .stdout
            .take()
            .map(BufReader::new)
            .or_failed("the bench peer has no stdout")?;
        let mut peer = Self {
            child,
            stdin,
            stdout,
        };
        let mut line = String::new();
        peer.stdout.read_line(&mut line)?;
        if line.trim() != "ready" {
            return Err(RigError::Failed(format!(
                "the bench peer did not start: {line:?}"
            )));
        }
        Ok(peer)
    }

    pub(super) fn finish(mut self) -> Result<PeerReport> {
        drop(self.stdin.take());
        let mut line = String::new();
        self.stdout.read_line(&mut line)?;
        let status = self.child.wait()?;
        if !status.success() {
            return Err(RigError::Failed(format!("the bench peer failed: {status}")));
        }
        serde_json::from_str(&line).step("the bench peer's report")
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Sleeps until `next`, then returns the next slot.
fn pace(next: &mut u64, period: Duration) {
    let now = sge_ipc::now_ns();
    if *next > now {
        std::thread::sleep(Duration::from_nanos(*next - now));
    }
    *next = sge_ipc::now_ns() + period.as_nanos() as u64;
}

/// The hop suite for one topic and mode; also returns the series (raw,
/// sge) for the report's CDFs.
pub fn run_hop(
    node: &IpcNode,
    prefix: &str,
    topic_name: &str,
    mode: Mode,
    plan: Plan,
) -> Result<(HopRow, Series, Series)> {
    with_topic!(topic_name, |t| run_hop_typed(node, prefix, t, mode, plan))
}

fn run_hop_typed<T: Debug + ZeroCopySend + Default + Copy + 'static>(
    node: &IpcNode,
    prefix: &str,
    t: Topic<T>,
    mode: Mode,
    plan: Plan,
) -> Result<(HopRow, Series, Series)> {
    let peer = Peer::start(
        prefix,
        &[
            "hop",
            "--topic",
            t.name,
            "--mode",
            mode.as_str(),
            "--warmup",
            &plan.warmup.to_string(),
        ],
    )?;
    let raw_name = raw_name(t.name);
    let raw = raw_pubsub::<T>(node, &raw_name, &t.qos)?;
    let raw_pub = raw
        .publisher_builder()
        .max_loaned_samples(t.qos.publisher_max_loaned_samples)
        .create()
        .step("iceoryx2")?;
    let raw_ev = raw_event(node, &raw_name, &t.qos)?;
    let raw_notifier: Notifier<ipc::Service> = raw_ev
        .notifier_builder()
        .default_event_id(SAMPLE_EVENT)
        .create()
        .step("iceoryx2")?;
    let mut sge_pub = Publisher::create(node, &t, 0)?;
    let value = T::default();
    let mut raw_seq = 0u64;
    let mut raw_send = Series::new();
    let mut sge_send = Series::new();
    let mut next = 0u64;
    let mut send_raw = |timed: bool, raw_send: &mut Series| -> Result<()> {
        let t0 = sge_ipc::now_ns();
        let mut s = raw_pub.loan_uninit().step("iceoryx2")?;
        *s.user_header_mut() = SampleHeader::new(raw_seq, t0, sge_ipc::now_ns(), 0);
        s.write_payload(value).send().step("iceoryx2")?;
        if mode == Mode::Event {
            raw_notifier.notify().step("iceoryx2")?;
        }
        if timed {
            raw_send.record(sge_ipc::now_ns() - t0);
        }
        raw_seq += 1;
        Ok(())
    };
    let mut send_sge = |timed: bool, sge_send: &mut Series| -> Result<()> {
        let t0 = sge_ipc::now_ns();
        sge_pub.send_copy(value, t0)?;
        if timed {
            sge_send.record(sge_ipc::now_ns() - t0);
        }
        Ok(())
    };
    for _ in 0..plan.warmup {
        pace(&mut next, plan.pace);
        send_raw(false, &mut raw_send)?;
        pace(&mut next, plan.pace);
        send_sge(false, &mut sge_send)?;
    }
    for block in 0..plan.blocks * 2 {
        // raw, sge, sge, raw, raw, sge, …: neither side always goes first.
        let raw_turn = (block % 4 == 0) || (block % 4 == 3);
        for _ in 0..plan.per_block {
            pace(&mut next, plan.pace);
            if raw_turn {
                send_raw(true, &mut raw_send)?;
            } else {
                send_sge(true, &mut sge_send)?;
            }
        }
    }
    // Let the last sample arrive before the peer is told to stop.
    let (raw_s, sge_s, lost) = collect(peer, plan)?;
    let (r, s) = (raw_s.summary(), sge_s.summary());
    Ok::<_, RigError>(HopRow {
        topic: t.name.to_string(),
        bytes: std::mem::size_of::<T>(),
        mode,
        raw_p50_us: r.p50_us,
        raw_p99_us: r.p99_us,
        sge_p50_us: s.p50_us,
        sge_p99_us: s.p99_us,
        ratio_p50: ratio(s.p50_us, r.p50_us),
        ratio_p99: ratio(s.p99_us, r.p99_us),
        raw_send_p50_us: raw_send.quantile_us(0.5),
        sge_send_p50_us: sge_send.quantile_us(0.5),
        raw: r,
        sge: s,
        lost,
    })
    .map(|row| (row, raw_s, sge_s))
}

fn series(values: &[u64]) -> Series {
    let mut s = Series::new();
    for v in values {
        s.record(*v);
    }
    s
}

/// One raw frame of `bytes`: loaned, written in place, its header written
/// by hand, sent (and notified in event mode).
fn send_raw_frame(
    raw_pub: &RawFramePublisher,
    raw_notifier: &Notifier<ipc::Service>,
    info: &FrameInfo,
    bytes: usize,
    mode: Mode,
    seq: u64,
) -> Result<()> {
    let born = sge_ipc::now_ns();
    let s = raw_pub.loan_slice_uninit(bytes).step("iceoryx2")?;
    let k = seq as u8;
    let mut s = s.write_from_fn(|i| (i as u8) ^ k);
    *s.user_header_mut() = CameraFrameHeader {
        header: SampleHeader::new(seq, born, sge_ipc::now_ns(), 0),
        width: info.width,
        height: info.height,
        stride: info.stride,
        pixel_format: info.pixel_format,
        frame_number: seq,
    };
    s.send().step("iceoryx2")?;
    if mode == Mode::Event {
        raw_notifier.notify().step("iceoryx2")?;
    }
    Ok(())
}

/// One `sge-ipc` frame of `bytes`: loaned, written in place (the fill
/// timed into `fill`), sent.
fn send_sge_frame(
    sge_pub: &mut FramePublisher,
    info: FrameInfo,
    bytes: usize,
    seq: u64,
    fill: &mut Series,
) -> Result<()> {
    let born = sge_ipc::now_ns();
    let s = sge_pub.loan(bytes).step("iceoryx2")?;
    let k = seq as u8;
    let s = s.write_from_fn(|i| (i as u8) ^ k);
    fill.record(sge_ipc::now_ns() - born);
    sge_pub.send(
        s,
        FrameInfo {
            frame_number: seq,
            ..info
        },
        born,
    )?;
    Ok(())
}

/// The payload suite's sends, `plan.pace` apart: the warm-up (raw, sge in
/// turn), then the blocks interleaved raw, sge, sge, raw, …; returns the
/// fill times of the blocks' `sge-ipc` frames.
fn drive_frames(
    plan: Plan,
    mut send_raw: impl FnMut() -> Result<()>,
    mut send_sge: impl FnMut(&mut Series) -> Result<()>,
) -> Result<Series> {
    let mut next = 0u64;
    let mut fill = Series::new();
    for _ in 0..plan.warmup {
        pace(&mut next, plan.pace);
        send_raw()?;
        pace(&mut next, plan.pace);
        send_sge(&mut fill)?;
    }
    let mut fill = Series::new();
    for block in 0..plan.blocks * 2 {
        let raw_turn = (block % 4 == 0) || (block % 4 == 3);
        for _ in 0..plan.per_block {
            pace(&mut next, plan.pace);
            if raw_turn {
                send_raw()?;
            } else {
                send_sge(&mut fill)?;
            }
        }
    }
    Ok(fill)
}

/// Lets the last sample arrive, then stops the peer: its series (raw,
/// sge) and the samples lost (not received, or failing a check).
fn collect(peer: Peer, plan: Plan) -> Result<(Series, Series, u64)> {
    std::thread::sleep(plan.pace.max(Duration::from_millis(20)));
    let report = peer.finish()?;
    let expected = (plan.blocks * plan.per_block) as u64;
    let (raw_s, sge_s) = (series(&report.raw), series(&report.sge));
    let lost = expected.saturating_sub(raw_s.len()) + expected.saturating_sub(sge_s.len());
    Ok((raw_s, sge_s, lost + report.bad))
}

/// The payload suite for one frame size and mode; also returns the CDFs
/// (raw, sge) for the report.
pub fn run_payload(
    node: &IpcNode,
    prefix: &str,
    bytes: usize,
    mode: Mode,
    plan: Plan,
) -> Result<(PayloadRow, Series, Series)> {
    let t = bench_frame_topic();
    let peer = Peer::start(
        prefix,
        &[
            "payload",
            "--mode",
            mode.as_str(),
            "--warmup",
            &plan.warmup.to_string(),
        ],
    )?;
    let raw_name = raw_name(t.name);
    let raw = raw_frames(node, &raw_name, &t.qos)?;
    let raw_pub = raw
        .publisher_builder()
        .initial_max_slice_len(bytes)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .max_loaned_samples(t.qos.publisher_max_loaned_samples)
        .create()
        .step("iceoryx2")?;
    let raw_ev = raw_event(node, &raw_name, &t.qos)?;
    let raw_notifier: Notifier<ipc::Service> = raw_ev
        .notifier_builder()
        .default_event_id(SAMPLE_EVENT)
        .create()
        .step("iceoryx2")?;
    let mut sge_pub = FramePublisher::create(node, &t, bytes, 0)?;
    // Width × 1 row: any length is a valid RGB3-free byte frame.
    let info = FrameInfo {
        width: bytes as u32,
        height: 1,
        stride: bytes as u32,
        pixel_format: sge_types::camera::PIXEL_FORMAT_RGB3,
        frame_number: 0,
    };
    let (mut raw_seq, mut sge_seq) = (0u64, 0u64);
    let fill = drive_frames(
        plan,
        || {
            send_raw_frame(&raw_pub, &raw_notifier, &info, bytes, mode, raw_seq)?;
            raw_seq += 1;
            Ok(())
        },
        |fill| {
            send_sge_frame(&mut sge_pub, info, bytes, sge_seq, fill)?;
            sge_seq += 1;
            Ok(())
        },
    )?;
    let (raw_s, sge_s, lost) = collect(peer, plan)?;
    let (r, s) = (raw_s.summary(), sge_s.summary());
    let row = PayloadRow {
        bytes,
        mode,
        raw_p50_us: r.p50_us,
        raw_p99_us: r.p99_us,
        sge_p50_us: s.p50_us,
        sge_p99_us: s.p99_us,
        ratio_p50: ratio(s.p50_us, r.p50_us),
        ratio_p99: ratio(s.p99_us, r.p99_us),
        fill_p50_us: fill.quantile_us(0.5),
        raw: r,
        sge: s,
        lost,
    };
    Ok((row, raw_s, sge_s))
}
