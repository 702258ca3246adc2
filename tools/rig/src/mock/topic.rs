//! `sge mock topic TOPIC --behavior B`: a mock publisher (or, for
//! `slow-consumer`, subscriber) for every fixed-size topic of the
//! `sge-types` registry ([`sge_types::services::TOPICS`]), with one
//! misbehaviour each:
//!
//! | behaviour | what it does |
//! |---|---|
//! | `nominal` | plausible samples at the topic's nominal rate |
//! | `garbage` | samples with out-of-range enum bytes and counts, NaN/inf, non-UTF-8 text, stale or zero timestamps, sequences going backwards |
//! | `flood` | nominal samples at `--rate-x` (10, 100) times the nominal rate |
//! | `silent` | nominal for `--lead-s`, then nothing for `--silent-s`, then nominal again |
//! | `crash-after` | `--count` samples, then `abort()` (leaves stale resources, like `kill -9`) |
//! | `hang-after-init` | creates its ports, then never publishes |
//! | `ignore-sigterm` | nominal samples; SIGTERM is ignored (only SIGKILL ends it before `--seconds`) |
//! | `slow-consumer` | a subscriber that never reads: the real publisher must not block |
//!
//! `--node-name` gives the node a chosen name (e.g. the real publisher's, to
//! check a stale restart after `kill -9`). Stale nodes of the prefix are
//! removed first, so a mock takes the publisher slot of a stopped (dead)
//! publisher; when every slot is held by live nodes the error says so and
//! names them.
//!
//! A new topic of the registry needs its payload type in [`with_topic`]
//! and a [`Mockable`] impl; `every_registry_topic_has_a_mock` fails until
//! it has both.

use std::time::{Duration, Instant};

use crate::error::{RigError, Step};

use clap::ValueEnum;
use iceoryx2::prelude::{Config, ZeroCopySend};
use sge_ipc::topic::{self as t, Topic};
use sge_types::trace::{input, ConsumedInput, MAX_TASK_LABELS};
use sge_types::{
    BeliefState, CameraDetections, CoreStep, FaceCue, FixedStr, Heartbeat, LearnerEvent,
    MocapFrame, MotorCommand, MotorStatus, RigidBody, SoundLevel, TaskSummary, TextLine, Utterance,
};

type Result<T, E = RigError> = std::result::Result<T, E>;

/// What a topic mock does (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Behavior {
    /// Plausible samples at the nominal rate.
    Nominal,
    /// Invalid samples.
    Garbage,
    /// `--rate-x` times the nominal rate.
    Flood,
    /// Stops publishing for `--silent-s`, then resumes.
    Silent,
    /// Aborts after `--count` samples.
    CrashAfter,
    /// Never publishes after creating its ports.
    HangAfterInit,
    /// Ignores SIGTERM.
    IgnoreSigterm,
    /// A subscriber that never reads.
    SlowConsumer,
}

/// The options of one topic mock.
#[derive(Debug, Clone)]
pub struct TopicMock {
    /// The registry service name.
    pub topic: String,
    /// What it does.
    pub behavior: Behavior,
    /// Stop after this long (every behaviour is bounded).
    pub seconds: f64,
    /// Rate multiplier for `flood`.
    pub rate_x: f64,
    /// Samples before `crash-after` aborts.
    pub count: u64,
    /// `silent`: nominal for this long first.
    pub lead_s: f64,
    /// `silent`: then nothing for this long.
    pub silent_s: f64,
    /// The node's name (default `sge-mock-<behavior>`).
    pub node_name: Option<String>,
    /// iceoryx2 prefix (default: env `SGE_IOX2_PREFIX`, else `sge_`).
    pub prefix: Option<String>,
}

/// What a mock did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MockReport {
    /// Samples published.
    pub sent: u64,
    /// Samples that could not be published.
    pub failed: u64,
}

/// A payload type the mocks can make samples of.
pub trait Mockable: Copy + core::fmt::Debug + ZeroCopySend + 'static {
    /// The `i`-th plausible sample at `now_ns`.
    fn nominal(i: u64, now_ns: u64) -> Self;
    /// The `i`-th invalid sample (kinds cycle with `i`).
    fn garbage(i: u64, now_ns: u64) -> Self;
}

/// Bytes that are not UTF-8.
fn bad_text<const N: usize>() -> FixedStr<N> {
    FixedStr { bytes: [0xFF; N] }
}

fn text<const N: usize>(s: &str) -> FixedStr<N> {
    FixedStr::new(s).unwrap_or_default()
}

/// NaN, +inf, −inf, a huge value, in turn.
fn bad_f64(i: u64) -> f64 {
    [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300][(i % 4) as usize]
}

impl Mockable for MocapFrame {
    fn nominal(i: u64, _now: u64) -> Self {
        let mut f = MocapFrame::new(i as u32);
        let _ = f.try_push(RigidBody::new(
            text("button"),
            [-200.0, 0.0, 30.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0; 3],
        ));
        f
    }
    fn garbage(i: u64, now: u64) -> Self {
        let mut f = Self::nominal(u64::MAX - i, now); // numbers going backwards
        match i % 3 {
            0 => f.body_count = u32::MAX,
            1 => f.bodies[0].translation_mm = [bad_f64(i); 3],
            _ => {
                f.bodies[0].name = bad_text();
                f.bodies[0].valid = 0xAB;
            }
        }
        f
    }
}

impl Mockable for Utterance {
    fn nominal(_i: u64, now: u64) -> Self {
        Utterance {
            spoken_at_ns: now,
            confidence: 1.0,
            text: text("mock"),
            ..Utterance::EMPTY
        }
    }
    fn garbage(i: u64, now: u64) -> Self {
        let mut u = Self::nominal(i, 0); // spoken at 0: stale
        match i % 3 {
            0 => u.act.kind = 0xEE,
            1 => u.confidence = bad_f64(i) as f32,
            _ => {
                u.text = bad_text();
                u.act.label_count = u8::MAX;
            }
        }
        u.spoken_at_ns = if i.is_multiple_of(2) {
            0
        } else {
            now.saturating_add(1 << 50)
        };
        u
    }
}

impl Mockable for CameraDetections {
    fn nominal(i: u64, _now: u64) -> Self {
        CameraDetections::new(i)
    }
    fn garbage(i: u64, _now: u64) -> Self {
        let mut d = CameraDetections::new(u64::MAX - i);
        match i % 3 {
            0 => d.count = u32::MAX,
            1 => {
                d.count = 1;
                d.detections[0].confidence = bad_f64(i) as f32;
                d.detections[0].position_mm = [bad_f64(i) as f32; 3];
            }
            _ => {
                d.count = 1;
                d.detections[0].label = bad_text();
                d.detections[0].class_value = bad_text();
            }
        }
        d
    }
}

impl Mockable for BeliefState {
    fn nominal(i: u64, _now: u64) -> Self {
        BeliefState::new(i)
    }
    fn garbage(i: u64, _now: u64) -> Self {
        let mut b = BeliefState::new(u64::MAX - i);
        b.belief_count = u32::MAX;
        b.beliefs[0].percept_count = u32::MAX;
        b.beliefs[0].stale = 0xAB;
        b
    }
}

impl Mockable for MotorCommand {
    fn nominal(i: u64, now: u64) -> Self {
        MotorCommand {
            command_seq: i + 1,
            issued_at_ns: now,
            deadline_ns: now.saturating_add(2_000_000_000),
            duration_ns: 1_000_000_000,
            action: text("Button-Press"),
            target_object: text("button"),
        }
    }
    fn garbage(i: u64, now: u64) -> Self {
        let mut c = Self::nominal(i, now);
        match i % 4 {
            0 => c.command_seq = 0, // stale sequence
            1 => c.deadline_ns = 1, // deadline long past
            2 => c.action = bad_text(),
            _ => {
                c.action = text("Fly-To-The-Moon");
                c.duration_ns = u64::MAX;
            }
        }
        c
    }
}

impl Mockable for MotorStatus {
    fn nominal(i: u64, now: u64) -> Self {
        // About nobody's command: a consumer ignores (and counts) it.
        MotorStatus {
            command_seq: u64::MAX - i,
            finished_at_ns: now,
            state: sge_types::MotorState::Completed.into(),
            ..MotorStatus::EMPTY
        }
    }
    fn garbage(i: u64, now: u64) -> Self {
        let mut s = Self::nominal(i, now);
        s.state = 0xEE;
        s.reject_reason = 0xEE;
        s.action = bad_text();
        s
    }
}

impl Mockable for FaceCue {
    fn nominal(_i: u64, now: u64) -> Self {
        FaceCue {
            emitted_at_ns: now,
            duration_ms: 500,
            ..FaceCue::EMPTY
        }
    }
    fn garbage(i: u64, now: u64) -> Self {
        let mut c = Self::nominal(i, now);
        c.cue = 0xEE;
        c.duration_ms = u32::MAX;
        c.target_object = bad_text();
        c
    }
}

impl Mockable for LearnerEvent {
    fn nominal(_i: u64, now: u64) -> Self {
        LearnerEvent {
            at_ns: now,
            ..LearnerEvent::EMPTY
        }
    }
    fn garbage(i: u64, now: u64) -> Self {
        let mut e = Self::nominal(i, now);
        e.kind = 0xEE;
        e.behavior = 0xEE;
        e.task_id = u32::MAX - 1;
        e.novelty = bad_f64(i) as f32;
        e.label = bad_text();
        e
    }
}

impl Mockable for Heartbeat {
    fn nominal(i: u64, now: u64) -> Self {
        Heartbeat::new(now, i)
    }
    fn garbage(i: u64, now: u64) -> Self {
        // Sequences going backwards, timestamps at 0 or far ahead.
        Heartbeat::new(
            if i.is_multiple_of(2) {
                0
            } else {
                now.saturating_add(1 << 50)
            },
            u64::MAX - i,
        )
    }
}

impl Mockable for SoundLevel {
    fn nominal(_i: u64, now: u64) -> Self {
        SoundLevel::new(-90.0, false, now)
    }
    fn garbage(i: u64, _now: u64) -> Self {
        let mut s = SoundLevel::new(bad_f64(i) as f32, true, 0);
        s.playing = 0xAB;
        s
    }
}

impl Mockable for TextLine {
    fn nominal(_i: u64, now: u64) -> Self {
        TextLine::new(text("good job"), now)
    }
    fn garbage(i: u64, _now: u64) -> Self {
        TextLine::new(
            if i.is_multiple_of(2) {
                bad_text()
            } else {
                text("zzz qqq xyzzy")
            },
            0,
        )
    }
}

impl Mockable for CoreStep {
    fn nominal(i: u64, now: u64) -> Self {
        CoreStep {
            step: i,
            now_ns: now,
            start_ns: now.saturating_sub(i * 10_000_000),
            seed: 1,
            inputs: [ConsumedInput::new(1, i, now); input::COUNT],
            ..CoreStep::EMPTY
        }
    }
    fn garbage(i: u64, now: u64) -> Self {
        // Steps going backwards, a clock before the start, counts and
        // sequence numbers out of any range.
        CoreStep {
            step: u64::MAX - i,
            now_ns: if i.is_multiple_of(2) { 0 } else { now },
            start_ns: now.saturating_add(1 << 40),
            inputs: [ConsumedInput::new(u32::MAX, u64::MAX - i, 0); input::COUNT],
            task_count: u32::MAX,
            send_failures: 0xEE,
            _pad: [0xEE; 7],
            ..CoreStep::EMPTY
        }
    }
}

impl Mockable for TaskSummary {
    fn nominal(i: u64, _now: u64) -> Self {
        let mut labels = [FixedStr::EMPTY; MAX_TASK_LABELS];
        labels[0] = text("blue");
        TaskSummary {
            step: i,
            digest: i.wrapping_mul(0x9E37_79B9_7F4A_7C15),
            q_sum: 1.5,
            q_max: 0.9,
            created_at_s: i as f64 * 0.01,
            task_id: (i % 8) as u32 + 1,
            patterns: 1,
            q_entries: 3,
            label_count: 1,
            labels,
            goal: text("{crit: toy=box, type=light; expt: color=blue}"),
            ..TaskSummary::EMPTY
        }
    }
    fn garbage(i: u64, now: u64) -> Self {
        TaskSummary {
            q_sum: bad_f64(i),
            q_max: bad_f64(i + 1),
            created_at_s: bad_f64(i + 2),
            successes: u32::MAX,
            label_count: 0xEE,
            removed: 0xAB,
            goal_truncated: 0xCD,
            _pad: 0xEF,
            labels: [bad_text(); MAX_TASK_LABELS],
            goal: bad_text(),
            ..Self::nominal(i, now)
        }
    }
}

/// The nominal rate of a topic's real publisher, Hz.
pub fn nominal_rate_hz(topic: &str) -> f64 {
    match topic {
        sge_types::services::MOCAP_FRAME | sge_types::services::CORE_STEP => 100.0,
        _ => 10.0,
    }
}

/// Something to do with a topic of payload type `T`.
pub trait TopicFn {
    /// The result.
    type Out;
    /// Called with the typed topic.
    fn call<T: Mockable>(self, topic: Topic<T>) -> Self::Out;
}

/// Calls `f` with the typed topic of registry service `service`; `None` for
/// a slice topic (camera frames: `sge mock frames`) or an unknown name.
pub fn with_topic<F: TopicFn>(service: &str, f: F) -> Option<F::Out> {
    Some(match service {
        s if s == t::MOCAP_FRAME.name => f.call(t::MOCAP_FRAME),
        s if s == t::SPEECH_UTTERANCE.name => f.call(t::SPEECH_UTTERANCE),
        s if s == t::CAMERA_DETECTIONS.name => f.call(t::CAMERA_DETECTIONS),
        s if s == t::BELIEF_STATE.name => f.call(t::BELIEF_STATE),
        s if s == t::MOTOR_COMMAND.name => f.call(t::MOTOR_COMMAND),
        s if s == t::MOTOR_STATUS.name => f.call(t::MOTOR_STATUS),
        s if s == t::FACE_CUE.name => f.call(t::FACE_CUE),
        s if s == t::LEARNER_EVENT.name => f.call(t::LEARNER_EVENT),
        s if s == t::CORE_HEARTBEAT.name => f.call(t::CORE_HEARTBEAT),
        s if s == t::SIM_ACTUATION.name => f.call(t::SIM_ACTUATION),
        s if s == t::SIM_ACTUATION_DONE.name => f.call(t::SIM_ACTUATION_DONE),
        s if s == t::SIM_SOUND.name => f.call(t::SIM_SOUND),
        s if s == t::SPEECH_TEXT.name => f.call(t::SPEECH_TEXT),
        s if s == t::CORE_STEP.name => f.call(t::CORE_STEP),
        s if s == t::CORE_TASK.name => f.call(t::CORE_TASK),
        _ => return None,
    })
}

struct Run<'a>(&'a TopicMock);

impl TopicFn for Run<'_> {
    type Out = Result<MockReport>;
    fn call<T: Mockable>(self, topic: Topic<T>) -> Result<MockReport> {
        run_typed(self.0, topic)
    }
}

/// Runs the mock; returns what it sent.
///
/// # Errors
/// An unknown or slice topic, bad bounds, or an IPC failure (a full set of
/// publisher slots is named with the live nodes of the prefix).
pub fn run(m: &TopicMock) -> Result<MockReport> {
    if sge_types::services::topic(&m.topic).is_none() {
        let known: Vec<&str> = sge_types::services::TOPICS
            .iter()
            .map(|t| t.service)
            .collect();
        return Err(RigError::Usage(format!(
            "unknown topic {:?}; the registry has {}",
            m.topic,
            known.join(", ")
        )));
    }
    with_topic(&m.topic, Run(m)).unwrap_or_else(|| {
        Err(RigError::Usage(format!(
            "{} carries camera frames (a slice): use `sge mock frames`",
            m.topic
        )))
    })
}

fn run_typed<T: Mockable>(m: &TopicMock, topic: Topic<T>) -> Result<MockReport> {
    let seconds = super::check_seconds(m.seconds)?;
    check_rate_x(m.rate_x)?;
    let prefix = sge_ipc::Prefix::resolve(m.prefix.as_deref())?;
    let cfg = prefix.config();
    let node = mock_node(m, &cfg)?;
    let end = Instant::now() + seconds;
    if m.behavior == Behavior::SlowConsumer {
        let _sub = sge_ipc::Subscriber::create(&node, &topic)
            .step(format!("subscribing to {}", topic.name))?;
        println!("slow-consumer: subscribed to {}, never reading", topic.name);
        sleep_until(end);
        return Ok(MockReport::default());
    }
    let mut publisher = sge_ipc::Publisher::create(&node, &topic, 0xB0C)
        .map_err(|e| slots_taken(&topic, &cfg, &prefix, &e))?;
    if m.behavior == Behavior::IgnoreSigterm {
        ignore_sigterm();
    }
    if m.behavior == Behavior::HangAfterInit {
        println!(
            "hang-after-init: publisher on {} created; not publishing",
            topic.name
        );
        sleep_until(end);
        return Ok(MockReport::default());
    }
    Ok(publish(m, &topic, &mut publisher, end))
}

/// `--rate-x` must be in (0, 1000].
fn check_rate_x(rate_x: f64) -> Result<()> {
    if !(rate_x.is_finite() && rate_x > 0.0 && rate_x <= 1000.0) {
        return Err(RigError::Usage(format!(
            "--rate-x must be in (0, 1000], got {rate_x}"
        )));
    }
    Ok(())
}

/// The mock's node (`--node-name`, else `sge-mock-<behavior>`), after the
/// prefix's stale nodes are removed.
fn mock_node(m: &TopicMock, cfg: &Config) -> Result<sge_ipc::IpcNode> {
    // A dead publisher's slot is freed here, so a mock can take it.
    let _ = sge_ipc::remove_stale_nodes(cfg);
    let default_name = format!("sge-mock-{}", behavior_name(m.behavior));
    let name = m.node_name.as_deref().unwrap_or(&default_name);
    sge_ipc::node(name, cfg).step(format!("creating node {name}"))
}

/// Sleeps (in 50 ms steps) until `end`.
fn sleep_until(end: Instant) {
    while Instant::now() < end {
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The error of a publisher that could not be created: every slot is taken
/// by the live nodes of the prefix, named.
fn slots_taken<T: Mockable>(
    topic: &Topic<T>,
    cfg: &Config,
    prefix: &sge_ipc::Prefix,
    e: &sge_ipc::PublisherOpenError,
) -> RigError {
    let live: Vec<String> = sge_ipc::list_nodes(cfg)
        .unwrap_or_default()
        .into_iter()
        .filter(|n| n.alive)
        .map(|n| match n.pid {
            Some(pid) => format!("{} (pid {pid})", n.name),
            None => n.name,
        })
        .collect();
    RigError::Failed(format!(
        "cannot publish on {}: {e}. All {} publisher slots are taken by live nodes of prefix {} \
         ({}); stop the real publisher (its process must end) and run the mock again",
        topic.name,
        topic.qos.max_publishers,
        prefix,
        live.join(", ")
    ))
}

/// Publishes until `end` (or SIGTERM, unless ignored) at the behaviour's
/// rate: nominal or garbage samples, a silence, an abort after `--count`.
fn publish<T: Mockable>(
    m: &TopicMock,
    topic: &Topic<T>,
    publisher: &mut sge_ipc::Publisher<T>,
    end: Instant,
) -> MockReport {
    let mut report = MockReport::default();
    let rate = nominal_rate_hz(topic.name)
        * if m.behavior == Behavior::Flood {
            m.rate_x
        } else {
            1.0
        };
    let period = Duration::from_secs_f64(1.0 / rate);
    let started = Instant::now();
    let silent = (
        Duration::from_secs_f64(m.lead_s.max(0.0)),
        Duration::from_secs_f64((m.lead_s + m.silent_s).max(0.0)),
    );
    let stop = sge_ipc::Stop::new();
    let mut next = Instant::now();
    let mut i = 0u64;
    while Instant::now() < end {
        if m.behavior != Behavior::IgnoreSigterm && stop.should_stop() {
            break;
        }
        let since = started.elapsed();
        let quiet = m.behavior == Behavior::Silent && since >= silent.0 && since < silent.1;
        if !quiet {
            let now = sge_ipc::now_ns();
            let v = if m.behavior == Behavior::Garbage {
                T::garbage(i, now)
            } else {
                T::nominal(i, now)
            };
            match publisher.send_copy(v, now) {
                Ok(_) | Err(sge_ipc::PublishError::Notify { .. }) => report.sent += 1,
                Err(_) => report.failed += 1,
            }
            i += 1;
            if m.behavior == Behavior::CrashAfter && report.sent >= m.count {
                println!(
                    "crash-after: {} samples sent on {}; aborting",
                    report.sent, topic.name
                );
                std::process::abort();
            }
        }
        next += period;
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else if now - next > Duration::from_millis(100) {
            next = now; // fell behind: no catch-up burst
        }
    }
    report
}

fn behavior_name(b: Behavior) -> String {
    b.to_possible_value()
        .map_or_else(|| format!("{b:?}"), |v| v.get_name().to_owned())
}

#[allow(unsafe_code)] // signal(2)
fn ignore_sigterm() {
    // SAFETY: installs SIG_IGN for SIGTERM; no handler code runs.
    unsafe {
        libc::signal(libc::SIGTERM, libc::SIG_IGN);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Name;
    impl TopicFn for Name {
        type Out = &'static str;
        fn call<T: Mockable>(self, topic: Topic<T>) -> &'static str {
            // A nominal and a garbage sample can be made for the type.
            let _ = (T::nominal(1, 1), T::garbage(1, 1));
            topic.name
        }
    }

    #[test]
    fn every_registry_topic_has_a_mock() {
        for info in sge_types::services::TOPICS {
            let got = with_topic(info.service, Name);
            match info.payload_kind {
                sge_types::services::PayloadKind::Fixed => {
                    assert_eq!(got, Some(info.service), "no mock for {}", info.service)
                }
                sge_types::services::PayloadKind::Slice => assert_eq!(got, None),
            }
        }
    }

    #[test]
    fn garbage_is_invalid_where_the_types_validate() {
        for i in 0..4 {
            assert!(MotorStatus::garbage(i, 1).state().is_err());
            assert!(FaceCue::garbage(i, 1).cue().is_err());
            assert!(LearnerEvent::garbage(i, 1).kind().is_err());
            assert!(TextLine::garbage(0, 1).text.try_as_str().is_err());
        }
        assert!(Utterance::garbage(0, 1).act.kind().is_err());
        assert!(!SoundLevel::garbage(0, 1).level_db.is_finite());
    }
}
