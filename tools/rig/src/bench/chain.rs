//! The `chain` suite: the real service binaries (`sge-vicon`, `sge-core`,
//! `sge-speech`, found next to this `sge`), in event mode as in the graph,
//! driven and observed by this process.
//!
//! - `ingest: datagram → sge/mocap/frame`: a Vicon datagram sent to
//!   `sge-vicon`'s UDP port → the frame received here (polling).
//! - `ingest: datagram → belief updated`: the same datagram → the
//!   `sge/belief/state` sample `sge-core` publishes in the step that
//!   perceived it, at the time the core stamped (`published_at_ns`). The
//!   slider alternates left / right, so every frame changes the state.
//! - `reaction: sge/speech/text → sge/face/cue`: a spoken pre-label
//!   ("let's make it …", R9.3) → `sge-speech` → `sge/speech/utterance` →
//!   `sge-core`, which nods (`NodHappy`) in the step that heard it → the cue
//!   received here. A suggestion's `sge/motor/command` is not used: the
//!   learner weighs a suggestion at its next decision (R7.4), when the
//!   action in progress and the ready pause are over, so the time to the
//!   command measures the learner's schedule, not the path.
//!
//! Each row stands next to the sum of the raw iceoryx2 hops on its path
//! (from the hop suite of the same run, in the modes the path uses) plus, for
//! ingest, raw UDP loopback (a `sge bench-peer udp` process).

use std::collections::HashMap;
use std::net::UdpSocket;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::error::{OrFailed, RigError, Step};

use serde::Serialize;
use sge_hal::vicon::{encode, ViconObject, ViconPacket};
use sge_ipc::{topic, IpcNode, Poll, Publisher, Subscriber};
use sge_types::{BeliefState, FaceCue, FixedStr, MocapFrame, TextLine, TransparencyCue};

use super::hop::{self, HopRow, Plan};
use super::stats::{ratio, Series};
use super::Mode;

type Result<T, E = RigError> = std::result::Result<T, E>;

/// One path of the chain suite.
#[derive(Debug, Clone, Serialize)]
pub struct ChainRow {
    /// The path.
    pub name: String,
    /// Samples.
    pub n: u64,
    /// Median µs.
    pub p50_us: f64,
    /// 90th percentile µs.
    pub p90_us: f64,
    /// 99th percentile µs.
    pub p99_us: f64,
    /// 99.9th percentile µs.
    pub p999_us: f64,
    /// Largest µs.
    pub max_us: f64,
    /// The raw hops summed: which (topic/mode) and UDP.
    pub raw_path: String,
    /// Sum of the raw p50s on the path (+ UDP loopback p50), µs.
    pub raw_sum_p50_us: f64,
    /// Sum of the raw p99s on the path (+ UDP loopback p99), µs.
    pub raw_sum_p99_us: f64,
    /// `p99_us / raw_sum_p99_us`.
    pub ratio_p99: f64,
    /// Samples sent that produced no measurement.
    pub lost: u64,
}

/// A service binary next to this `sge`.
fn binary(name: &str) -> Result<PathBuf> {
    let exe = sge_launch::locate::sge_exe().step("locating the sge executable")?;
    let dir = exe.parent().or_failed("the sge executable has no folder")?;
    let p = dir.join(name);
    if !p.is_file() {
        let profile = if dir.ends_with("release") {
            " --release"
        } else {
            ""
        };
        return Err(RigError::Failed(format!(
            "{} is missing: build the services first (`cargo build{profile} -p sge-vicon -p sge-core -p sge-speech`)",
            p.display()
        )));
    }
    Ok(p)
}

/// A child process, killed and reaped when dropped.
struct Proc(Child);

impl Proc {
    fn start(name: &str, args: &[String]) -> Result<Self> {
        let child = Command::new(binary(name)?)
            .args(args)
            .env("RUST_LOG", "warn")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .step(format!("starting {name}"))?;
        Ok(Self(child))
    }

    fn check(&mut self, name: &str) -> Result<()> {
        if let Some(status) = self.0.try_wait()? {
            return Err(RigError::Failed(format!(
                "{name} ended ({status}) during the chain suite"
            )));
        }
        Ok(())
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn free_udp_port() -> Result<u16> {
    Ok(UdpSocket::bind("127.0.0.1:0")?.local_addr()?.port())
}

/// `sge bench-peer udp`: receives datagrams holding their send time (8
/// bytes, little endian, the shared monotonic clock), reports the one-way
/// times when stdin ends.
pub fn peer_udp(bind: &str) -> Result<()> {
    let sock = UdpSocket::bind(bind).step(format!("binding {bind}"))?;
    sock.set_read_timeout(Some(Duration::from_millis(20)))?;
    hop::ready_and_report(|done| {
        let mut raw = Vec::new();
        let mut bad = 0;
        let mut buf = [0u8; 64];
        while !done.load(std::sync::atomic::Ordering::Relaxed) {
            if let Ok(n) = sock.recv(&mut buf) {
                let now = sge_ipc::now_ns();
                match buf.get(..8).filter(|_| n >= 8) {
                    Some(b) => {
                        let mut t = [0u8; 8];
                        t.copy_from_slice(b);
                        raw.push(now.saturating_sub(u64::from_le_bytes(t)));
                    }
                    None => bad += 1,
                }
            }
        }
        Ok(hop::PeerReport {
            raw,
            sge: Vec::new(),
            bad,
        })
    })
}

fn udp_loopback(prefix: &str, n: usize) -> Result<Series> {
    let port = free_udp_port()?;
    let addr = format!("127.0.0.1:{port}");
    let peer = hop::Peer::start(prefix, &["udp", "--bind", &addr])?;
    let sock = UdpSocket::bind("127.0.0.1:0")?;
    for _ in 0..n + 20 {
        let t = sge_ipc::now_ns();
        sock.send_to(&t.to_le_bytes(), &addr)?;
        std::thread::sleep(Duration::from_micros(500));
    }
    std::thread::sleep(Duration::from_millis(30));
    let report = peer.finish()?;
    let mut s = Series::new();
    // The first 20 warm the path up.
    for v in report.raw.iter().skip(20) {
        s.record(*v);
    }
    Ok(s)
}

/// The paper box as the Vicon sees it, the slider left or right.
fn datagram(frame: u32, slider_left: bool) -> Result<Vec<u8>> {
    let mut p = ViconPacket::new(frame);
    let slider_x = if slider_left { -30.0 } else { 30.0 };
    for (name, t) in [
        ("button", [-200.0, 0.0, 30.0]),
        ("switch", [-70.0, 0.0, 30.0]),
        ("slider", [slider_x, 0.0, 30.0]),
        ("lid", [0.0, 150.0, 100.0]),
    ] {
        p.try_push(ViconObject::new(name, t, [0.0; 3]).step("drawing the chart")?)
            .step("drawing the chart")?;
    }
    Ok(encode(&p))
}

/// The raw p50 and p99 of a hop, from the hop rows of this run, else
/// measured now (briefly).
fn raw_hop(
    node: &IpcNode,
    prefix: &str,
    hops: &[HopRow],
    t: &str,
    mode: Mode,
) -> Result<(f64, f64)> {
    if let Some(r) = hops.iter().find(|r| r.topic == t && r.mode == mode) {
        return Ok((r.raw_p50_us, r.raw_p99_us));
    }
    let plan = Plan {
        per_block: 300,
        blocks: 2,
        pace: Duration::from_micros(200),
        warmup: 20,
    };
    let (r, _, _) = hop::run_hop(node, prefix, t, mode, plan)?;
    Ok((r.raw_p50_us, r.raw_p99_us))
}

fn row(name: &str, s: &Series, raw_path: String, sum: (f64, f64), lost: u64) -> ChainRow {
    let m = s.summary();
    ChainRow {
        name: name.to_string(),
        n: m.n,
        p50_us: m.p50_us,
        p90_us: m.p90_us,
        p99_us: m.p99_us,
        p999_us: m.p999_us,
        max_us: m.max_us,
        raw_path,
        raw_sum_p50_us: sum.0,
        raw_sum_p99_us: sum.1,
        ratio_p99: ratio(m.p99_us, sum.1),
        lost,
    }
}

/// The raw iceoryx2 and UDP figures the chain rows stand next to.
struct RawPaths {
    /// Raw UDP loopback (also a row of its own).
    udp: Series,
    udp50: f64,
    udp99: f64,
    mocap_poll: (f64, f64),
    mocap_event: (f64, f64),
    text_event: (f64, f64),
    utt_event: (f64, f64),
    cue_poll: (f64, f64),
}

impl RawPaths {
    /// UDP loopback measured now, and the raw hops of the chain's paths.
    fn measure(node: &IpcNode, prefix: &str, hops: &[HopRow], n: usize) -> Result<Self> {
        let udp = udp_loopback(prefix, n)?;
        let (udp50, udp99) = (udp.quantile_us(0.5), udp.quantile_us(0.99));
        let mocap_poll = raw_hop(node, prefix, hops, "sge/mocap/frame", Mode::Poll)?;
        let mocap_event = raw_hop(node, prefix, hops, "sge/mocap/frame", Mode::Event)?;
        let text_event = raw_hop(node, prefix, hops, "sge/speech/text", Mode::Event)?;
        let utt_event = raw_hop(node, prefix, hops, "sge/speech/utterance", Mode::Event)?;
        let cue_poll = raw_hop(node, prefix, hops, "sge/face/cue", Mode::Poll)?;
        Ok(Self {
            udp,
            udp50,
            udp99,
            mocap_poll,
            mocap_event,
            text_event,
            utt_event,
            cue_poll,
        })
    }
}

/// The service binaries under test (stopped in this order when dropped).
struct Services {
    vicon: Proc,
    core: Proc,
    speech: Proc,
}

impl Services {
    /// Starts `sge-vicon` on `port`, `sge-core` (its checkpoint in `dir`)
    /// and `sge-speech` on `prefix`.
    fn start(prefix: &str, port: u16, dir: &std::path::Path) -> Result<Self> {
        let p = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let vicon = Proc::start(
            "sge-vicon",
            &p(&["--prefix", prefix, "--bind", &format!("127.0.0.1:{port}")]),
        )?;
        let ckpt = dir.join("core.ckpt");
        let core = Proc::start(
            "sge-core",
            &p(&["--prefix", prefix, "--checkpoint", &ckpt.to_string_lossy()]),
        )?;
        let speech = Proc::start("sge-speech", &p(&["--prefix", prefix]))?;
        Ok(Self {
            vicon,
            core,
            speech,
        })
    }

    /// Fails if `sge-vicon` or `sge-core` has ended.
    fn check_ingest(&mut self) -> Result<()> {
        self.vicon.check("sge-vicon")?;
        self.core.check("sge-core")
    }
}

/// The ports of the ingest paths: the Vicon datagrams sent, the frames
/// and belief states received.
struct Ingest<'a> {
    sock: &'a UdpSocket,
    target: &'a str,
    frames: &'a Subscriber<MocapFrame, Poll>,
    beliefs: &'a Subscriber<BeliefState, Poll>,
}

impl Ingest<'_> {
    /// Sends datagrams until the core publishes a belief state for our
    /// frames (at most 30 s); returns the last frame number sent.
    fn warm_up(&self, services: &mut Services) -> Result<u32> {
        let deadline = Instant::now() + Duration::from_secs(30);
        let mut frame = 0u32;
        let mut warm = false;
        while !warm {
            if Instant::now() > deadline {
                return Err(RigError::Failed(
                    "no belief state from sge-core within 30 s of Vicon datagrams".into(),
                ));
            }
            services.check_ingest()?;
            frame += 1;
            self.sock
                .send_to(&datagram(frame, frame.is_multiple_of(2))?, self.target)?;
            std::thread::sleep(Duration::from_millis(10));
            let _ = self.frames.drain(|_, _| {});
            warm = self.beliefs.drain(|_, _| {}).unwrap_or(0) > 0;
        }
        Ok(frame)
    }

    /// Sends `n` datagrams from frame `first` at 100 Hz, polling the topics
    /// in between; returns the latencies to the frame and to the belief
    /// state.
    fn measure(&self, services: &mut Services, first: u32, n: usize) -> Result<(Series, Series)> {
        let mut sent: HashMap<u32, u64> = HashMap::new();
        let mut frame_by_born: HashMap<u64, u32> = HashMap::new();
        let mut frame_lat = Series::new();
        let mut belief_stamps: Vec<(u64, u64)> = Vec::new();
        let period = Duration::from_millis(10).as_nanos() as u64;
        let mut next = sge_ipc::now_ns();
        for i in 0..n as u32 {
            let f = first + i;
            let bytes = datagram(f, f.is_multiple_of(2))?;
            let t = sge_ipc::now_ns();
            self.sock.send_to(&bytes, self.target)?;
            sent.insert(f, t);
            next += period;
            while sge_ipc::now_ns() < next {
                let _ = self.frames.drain(|h, m| {
                    let now = sge_ipc::now_ns();
                    if let Some(t0) = sent.get(&m.frame_number) {
                        frame_lat.record(now.saturating_sub(*t0));
                        frame_by_born.insert(h.born_at_ns, m.frame_number);
                    }
                });
                let _ = self
                    .beliefs
                    .drain(|h, _| belief_stamps.push((h.born_at_ns, h.published_at_ns)));
                std::hint::spin_loop();
            }
            if i.is_multiple_of(100) {
                services.check_ingest()?;
            }
        }
        let mut belief_lat = Series::new();
        for (born, published) in &belief_stamps {
            if let Some(t0) = frame_by_born.get(born).and_then(|f| sent.get(f)) {
                belief_lat.record(published.saturating_sub(*t0));
            }
        }
        Ok((frame_lat, belief_lat))
    }
}

/// Spoken pre-labels at 20 Hz (10 unmeasured, then `m`), each answered by
/// the core's nod on `cues`; returns the reaction times and the answers.
fn reaction(
    text: &mut Publisher<TextLine>,
    cues: &Subscriber<FaceCue, Poll>,
    speech: &mut Proc,
    m: u64,
) -> Result<(Series, u64)> {
    let line = FixedStr::new("lets make it blue").step("drawing the chart")?;
    let mut react = Series::new();
    let mut answered = 0u64;
    for i in 0..m + 10 {
        speech.check("sge-speech")?;
        let t0 = sge_ipc::now_ns();
        text.send_copy(TextLine::new(line, t0), t0)?;
        let until = t0 + 50_000_000;
        let mut got = false;
        while sge_ipc::now_ns() < until {
            let _ = cues.drain(|_, c| {
                if !got && c.cue().ok() == Some(TransparencyCue::NodHappy) {
                    got = true;
                    if i >= 10 {
                        react.record(sge_ipc::now_ns().saturating_sub(t0));
                        answered += 1;
                    }
                }
            });
            std::hint::spin_loop();
        }
    }
    Ok((react, answered))
}

/// The chain rows: ingest to the frame and to the belief state, reaction,
/// raw UDP loopback; each next to its raw sum.
fn rows(
    raw: RawPaths,
    n: usize,
    m: u64,
    frame_lat: Series,
    belief_lat: Series,
    react: Series,
    answered: u64,
) -> Vec<(ChainRow, Series)> {
    let RawPaths {
        udp,
        udp50,
        udp99,
        mocap_poll,
        mocap_event,
        text_event,
        utt_event,
        cue_poll,
    } = raw;
    let lost_frames = (n as u64).saturating_sub(frame_lat.len());
    let lost_beliefs = (n as u64).saturating_sub(belief_lat.len());
    vec![
        (
            row(
                "ingest: Vicon datagram → sge/mocap/frame",
                &frame_lat,
                "UDP loopback + sge/mocap/frame (poll)".into(),
                (udp50 + mocap_poll.0, udp99 + mocap_poll.1),
                lost_frames,
            ),
            frame_lat,
        ),
        (
            row(
                "ingest: Vicon datagram → belief updated in sge-core",
                &belief_lat,
                "UDP loopback + sge/mocap/frame (event)".into(),
                (udp50 + mocap_event.0, udp99 + mocap_event.1),
                lost_beliefs,
            ),
            belief_lat,
        ),
        (
            row(
                "reaction: sge/speech/text → sge/face/cue (pre-label → nod)",
                &react,
                "sge/speech/text (event) + sge/speech/utterance (event) + sge/face/cue (poll)"
                    .into(),
                (
                    text_event.0 + utt_event.0 + cue_poll.0,
                    text_event.1 + utt_event.1 + cue_poll.1,
                ),
                m.saturating_sub(answered),
            ),
            react,
        ),
        (
            row(
                "raw UDP loopback",
                &udp,
                "—".into(),
                (udp50, udp99),
                (n as u64).saturating_sub(udp.len()),
            ),
            udp,
        ),
    ]
}

/// Runs the chain suite; `hops` are this run's hop rows (for the raw sums).
///
/// # Errors
/// A service binary is missing or ends, or nothing arrives in time.
pub fn run(
    node: &IpcNode,
    prefix: &str,
    quick: bool,
    hops: &[HopRow],
) -> Result<Vec<(ChainRow, Series)>> {
    let n = if quick { 200 } else { 3000 };
    let raw = RawPaths::measure(node, prefix, hops, n)?;

    let dir = std::env::temp_dir().join(format!("{prefix}bench_chain"));
    std::fs::create_dir_all(&dir)?;
    let port = free_udp_port()?;
    // Subscribers first: nothing the services publish is missed.
    let frames = Subscriber::create_polling(node, &topic::MOCAP_FRAME)?;
    let beliefs = Subscriber::create_polling(node, &topic::BELIEF_STATE)?;
    let cues = Subscriber::create_polling(node, &topic::FACE_CUE)?;
    let mut services = Services::start(prefix, port, &dir)?;
    let sock = UdpSocket::bind("127.0.0.1:0")?;
    let target = format!("127.0.0.1:{port}");
    let ingest = Ingest {
        sock: &sock,
        target: &target,
        frames: &frames,
        beliefs: &beliefs,
    };

    // Warm-up: until the core publishes a belief state for our frames.
    let frame = ingest.warm_up(&mut services)?;
    // Ingest: n datagrams at 100 Hz, polling the topics in between.
    let (frame_lat, belief_lat) = ingest.measure(&mut services, frame + 1, n)?;

    // Reaction: spoken pre-labels at 20 Hz; the core's nod is the answer.
    let mut text = Publisher::create(node, &topic::SPEECH_TEXT, 0)?;
    let m = if quick { 40 } else { 400 };
    let (react, answered) = reaction(&mut text, &cues, &mut services.speech, m)?;
    drop(services);
    let _ = std::fs::remove_dir_all(&dir);

    Ok(rows(raw, n, m, frame_lat, belief_lat, react, answered))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_datagram_is_a_valid_vicon_packet() {
        let p = sge_hal::vicon::parse(&datagram(7, true).unwrap()).unwrap();
        assert_eq!(p.frame_number, 7);
        assert_eq!(p.objects().len(), 4);
        let slider = p.objects().iter().find(|o| o.name() == "slider").unwrap();
        assert_eq!(slider.translation_mm[0], -30.0);
    }

    #[test]
    fn the_reaction_line_is_a_pre_label() {
        let g = sge_hal::speech::grammar::Grammar::paper();
        let u = g.parse("lets make it blue").unwrap();
        assert!(
            matches!(u, sge_hal::speech::grammar::Utterance::PreLabel { .. }),
            "{u:?}"
        );
    }
}
