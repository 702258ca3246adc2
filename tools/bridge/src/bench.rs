//! `sge bridge-bench`: the bridge's latency, throughput and CPU on
//! loopback, next to the same-host iceoryx2 hop measured on the same
//! samples in the same run.
//!
//! Two prefixes (A, B) joined by two `sge bridge` processes (this binary):
//! A exports `sge/mocap/frame` and `sge/camera/frame`, listening on
//! `tcp/127.0.0.1:PORT` (`--address`); B imports them, connecting. With
//! `--netns NS_A NS_B` each bridge runs in its own network namespace
//! (`ip netns exec`), so zenoh's TCP crosses a veth pair between them; the
//! shared memory and the clock stay the host's. With `--tls DIR` the
//! bridges speak mutual TLS (`tls/` endpoint, the certificates of
//! `tools/bridge/scripts/make-certs.sh DIR a b`). The benchmark
//! publishes on A and subscribes on A (the iceoryx2 hop, event wake-up) and
//! on B (through both bridges and zenoh TCP), both waking on the topic's
//! event. The sample header crosses unchanged, so each receiver's latency
//! is `now − published_at_ns` on one `CLOCK_MONOTONIC`.
//!
//! Phases, one topic at a time: latency at a steady rate (mocap 100 Hz,
//! a 640×480 RGB frame 30 Hz) with the CPU of each bridge process over
//! the phase; then throughput (publish as fast as possible for the phase,
//! count what the far subscriber receives).
//!
//! # Examples
//!
//! ```no_run
//! // Runs two bridges and publishes for a few seconds: see docs/hosts.md.
//! let args = sge_bridge::bench::BridgeBenchArgs {
//!     seconds: 2.0,
//!     json: None,
//!     port: None,
//!     address: [127, 0, 0, 1].into(),
//!     netns: Vec::new(),
//!     tls: None,
//! };
//! let report = sge_bridge::bench::run(&args).unwrap();
//! assert_eq!(report.latency.len(), 2);
//! ```

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use sge_rig::error::{RigError, Step};

use serde::Serialize;
use sge_ipc::frame::{FrameInfo, FramePublisher};
use sge_ipc::topic;
use sge_ipc::Publisher;
use sge_types::{services, MocapFrame};

use sge_observe::{watch, Observer};
use sge_rig::bench::procs::{cpu_seconds, terminate};
use sge_rig::bench::stats::{ratio, Series, Summary};
use sge_rig::bench::{load_average, Machine};

type Result<T, E = RigError> = std::result::Result<T, E>;

/// The options of `sge bridge-bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BridgeBenchArgs {
    /// Seconds of each phase (latency and throughput, per topic).
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Write the report as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// The zenoh TCP port (default: a free one).
    #[arg(long)]
    pub port: Option<u16>,
    /// The address the exporting bridge listens on and the importing one
    /// connects to (an address of the exporter's network namespace with
    /// `--netns`).
    #[arg(long, default_value = "127.0.0.1")]
    pub address: std::net::IpAddr,
    /// Run the exporting and the importing bridge in these two network
    /// namespaces (`--netns EXPORT_NS IMPORT_NS`, through `ip netns exec`;
    /// root): zenoh TCP over a veth pair instead of loopback.
    #[arg(long, num_args = 2, value_names = ["EXPORT_NS", "IMPORT_NS"])]
    pub netns: Vec<String>,
    /// Mutual TLS between the bridges (tls/ endpoint), with the certificates in DIR: ca.pem, a.pem/a.key (exporter), b.pem/b.key (importer), as `make-certs.sh DIR a b` writes them.
    #[arg(long, value_name = "DIR")]
    pub tls: Option<PathBuf>,
}

/// Latency of one topic at a steady rate.
#[derive(Debug, Clone, Serialize)]
pub struct LatencyRow {
    /// The topic.
    pub topic: &'static str,
    /// Header + payload bytes per sample.
    pub bytes: usize,
    /// Publish rate.
    pub rate_hz: f64,
    /// Samples published in the phase.
    pub sent: u64,
    /// Through both bridges (A → zenoh TCP loopback → B).
    pub bridge: Summary,
    /// The same samples on A (one iceoryx2 hop, event wake-up).
    pub iceoryx2: Summary,
    /// bridge p50 / iceoryx2 p50.
    pub ratio_p50: f64,
    /// bridge p99 / iceoryx2 p99.
    pub ratio_p99: f64,
    /// CPU of the exporting bridge over the phase, % of one core.
    pub cpu_export_percent: f64,
    /// CPU of the importing bridge, % of one core.
    pub cpu_import_percent: f64,
}

/// Throughput of one topic, published as fast as possible.
#[derive(Debug, Clone, Serialize)]
pub struct ThroughputRow {
    /// The topic.
    pub topic: &'static str,
    /// Header + payload bytes per sample.
    pub bytes: usize,
    /// Samples published on A per second.
    pub published_per_s: f64,
    /// Samples received on B per second.
    pub received_per_s: f64,
    /// The same in MB/s.
    pub received_mb_per_s: f64,
    /// Samples received on A per second (the iceoryx2 hop's subscriber).
    pub iceoryx2_received_per_s: f64,
}

/// Everything `sge bridge-bench` measured.
#[derive(Debug, Clone, Serialize)]
pub struct BridgeBenchReport {
    /// The machine and its load.
    pub machine: Machine,
    /// Per topic at a steady rate.
    pub latency: Vec<LatencyRow>,
    /// Per topic at full speed.
    pub throughput: Vec<ThroughputRow>,
    /// The link between the bridges: `zenoh TCP 127.0.0.1 (loopback)` or
    /// `zenoh TCP 10.0.0.1 (netns a → b)`.
    pub link: String,
    /// The two bridges' own summaries (drops, losses, refusals).
    pub bridges: Vec<serde_json::Value>,
}

impl BridgeBenchReport {
    /// The tables for a terminal.
    pub fn text(&self) -> String {
        let m = &self.machine;
        let mut s = format!(
            "sge bridge-bench: {} ({} cores, kernel {}), load {:.2} → {:.2}\n\
             latency, µs: bridge = A → sge bridge → {} → sge bridge → B; iceoryx2 = the same samples on A\n\
             {:<18} {:>7} {:>5} {:>6} {:>9} {:>9} {:>9} {:>9} {:>7} {:>7} {:>8} {:>8}\n",
            m.cpu,
            m.cores,
            m.kernel,
            m.load_start[0],
            m.load_end[0],
            self.link,
            "topic",
            "bytes",
            "Hz",
            "n",
            "br p50",
            "br p99",
            "iox p50",
            "iox p99",
            "×p50",
            "×p99",
            "cpu exp%",
            "cpu imp%"
        );
        for r in &self.latency {
            s.push_str(&format!(
                "{:<18} {:>7} {:>5} {:>6} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>7.1} {:>7.1} {:>8.1} {:>8.1}\n",
                r.topic,
                r.bytes,
                r.rate_hz,
                r.bridge.n,
                r.bridge.p50_us,
                r.bridge.p99_us,
                r.iceoryx2.p50_us,
                r.iceoryx2.p99_us,
                r.ratio_p50,
                r.ratio_p99,
                r.cpu_export_percent,
                r.cpu_import_percent
            ));
        }
        s.push_str(&format!(
            "throughput (publish as fast as possible):\n{:<18} {:>7} {:>12} {:>12} {:>10} {:>12}\n",
            "topic", "bytes", "pub/s", "far recv/s", "far MB/s", "iox recv/s"
        ));
        for r in &self.throughput {
            s.push_str(&format!(
                "{:<18} {:>7} {:>12.0} {:>12.0} {:>10.1} {:>12.0}\n",
                r.topic,
                r.bytes,
                r.published_per_s,
                r.received_per_s,
                r.received_mb_per_s,
                r.iceoryx2_received_per_s
            ));
        }
        s
    }
}

/// A receiver thread: a tap on `topic` of `prefix`, recording latencies
/// while `measuring`, counting every sample.
struct Receiver {
    handle: std::thread::JoinHandle<Result<Series>>,
    count: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
}

fn receiver(prefix: &str, topic: &'static str, measuring: Arc<AtomicBool>) -> Receiver {
    let count = Arc::new(AtomicU64::new(0));
    let stop = Arc::new(AtomicBool::new(false));
    let (c, st, prefix) = (Arc::clone(&count), Arc::clone(&stop), prefix.to_string());
    let handle = std::thread::spawn(move || -> Result<Series> {
        let obs = Observer::new(
            &format!("sge-bridge-bench-rx-{}", std::process::id()),
            Some(&prefix),
        )
        .step("the receiver's node")?;
        let end = Instant::now() + Duration::from_secs(20);
        let tap = loop {
            match obs.tap(topic) {
                Ok(t) => break t,
                Err(e) if Instant::now() > end => return Err(RigError::Failed(format!("{e}"))),
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        };
        let taps = [tap];
        let mut series = Series::new();
        let mut failure = None;
        watch(&taps, None, Duration::from_millis(50), || {
            let r = taps[0].drain(&mut |s| {
                let now = sge_ipc::now_ns();
                c.fetch_add(1, Ordering::Relaxed);
                if measuring.load(Ordering::Relaxed) {
                    series.record(now.saturating_sub(s.header.published_at_ns));
                }
            });
            if let Err(e) = r {
                failure = Some(e);
            }
            !st.load(Ordering::Relaxed) && failure.is_none()
        })
        .step("waiting for samples")?;
        if let Some(e) = failure {
            return Err(e).step("receiving");
        }
        Ok(series)
    });
    Receiver {
        handle,
        count,
        stop,
    }
}

impl Receiver {
    fn finish(self) -> Result<Series> {
        self.stop.store(true, Ordering::Relaxed);
        match self.handle.join() {
            Ok(r) => r,
            Err(_) => Err(RigError::Failed("a receiver thread panicked".into())),
        }
    }
}

/// A bridge process, stopped (SIGTERM, then SIGKILL) when dropped.
struct BridgeProc {
    child: Child,
    json: PathBuf,
}

impl BridgeProc {
    /// `sge bridge ARGS`, in network namespace `netns` if given (`ip netns
    /// exec` execs the command: the child's pid is the bridge's).
    fn spawn(args: &[String], json: PathBuf, netns: Option<&str>) -> Result<Self> {
        let exe = std::env::current_exe().step("the sge binary")?;
        let mut cmd = match netns {
            Some(ns) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", ns]).arg(exe);
                c
            }
            None => Command::new(exe),
        };
        let child = cmd
            .arg("bridge")
            .args(args)
            .arg("--stats-every")
            .arg("0")
            .arg("--json")
            .arg(&json)
            .stdout(Stdio::null())
            .spawn()
            .step("start sge bridge")?;
        Ok(Self { child, json })
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    fn cpu(&self) -> f64 {
        cpu_seconds(self.pid()).unwrap_or(0.0)
    }

    /// SIGTERM, wait for its summary.
    fn finish(mut self) -> Result<serde_json::Value> {
        terminate(self.pid() as i32);
        let end = Instant::now() + Duration::from_secs(10);
        while matches!(self.child.try_wait(), Ok(None)) && Instant::now() < end {
            std::thread::sleep(Duration::from_millis(20));
        }
        let text = std::fs::read_to_string(&self.json)
            .step(format!("the bridge's summary {}", self.json.display()))?;
        Ok(serde_json::from_str(&text)?)
    }
}

impl Drop for BridgeProc {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

/// What the benchmark publishes.
enum Source {
    Mocap(Publisher<MocapFrame>),
    Frames(FramePublisher),
}

impl Source {
    fn send(&mut self, n: u64) -> Result<()> {
        match self {
            Source::Mocap(p) => {
                p.send_copy(MocapFrame::new(n as u32), sge_ipc::now_ns())?;
            }
            Source::Frames(p) => {
                let info = FrameInfo::rgb3(640, 480, n);
                let loan = p.loan(info.len()).step("iceoryx2")?;
                let sample = loan.write_from_fn(|i| (i as u64 ^ n) as u8);
                p.send(sample, info, sge_ipc::now_ns())?;
            }
        }
        Ok(())
    }
}

fn free_tcp_port() -> Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0")?;
    Ok(l.local_addr()?.port())
}

/// The zenoh endpoint of `address` and `port` (`tcp/IP:PORT`, `tls/…`
/// with `--tls`).
fn endpoint(args: &BridgeBenchArgs, port: u16) -> String {
    let proto = if args.tls.is_some() { "tls" } else { "tcp" };
    match args.address {
        std::net::IpAddr::V4(ip) => format!("{proto}/{ip}:{port}"),
        std::net::IpAddr::V6(ip) => format!("{proto}/[{ip}]:{port}"),
    }
}

/// The security options of bridge `side` (`a` exports, `b` imports):
/// mutual TLS with `--tls`; else, off loopback (the veth pair between the
/// benchmark's own network namespaces), `--insecure`, since the
/// measurement of plain TCP is the point; else none.
fn security_args(args: &BridgeBenchArgs, side: &str) -> Vec<String> {
    match &args.tls {
        Some(dir) => {
            let f = |name: &str| dir.join(name).display().to_string();
            vec![
                "--tls-cert".into(),
                f(&format!("{side}.pem")),
                "--tls-key".into(),
                f(&format!("{side}.key")),
                "--tls-ca".into(),
                f("ca.pem"),
                "--tls-client-auth".into(),
            ]
        }
        None if !args.address.is_loopback() => vec!["--insecure".into()],
        None => Vec::new(),
    }
}

/// `--netns`: none, or the exporting and the importing bridge's namespaces.
fn namespaces(netns: &[String]) -> Result<(Option<&str>, Option<&str>)> {
    match netns {
        [] => Ok((None, None)),
        [a, b] => Ok((Some(a.as_str()), Some(b.as_str()))),
        _ => Err(RigError::Usage(
            "--netns takes two namespaces: EXPORT_NS IMPORT_NS".into(),
        )),
    }
}

/// The link between the bridges, as the report names it.
fn link_name(args: &BridgeBenchArgs, ns_a: Option<&str>, ns_b: Option<&str>) -> String {
    let (address, proto) = (args.address, if args.tls.is_some() { "TLS" } else { "TCP" });
    match (ns_a, ns_b) {
        (Some(a), Some(b)) => format!("zenoh {proto} {address} (netns {a} → {b})"),
        _ => format!("zenoh {proto} {address} (loopback)"),
    }
}

/// The two sides of the benchmark: prefixes A and B, their bridges, and
/// the length of each phase.
struct Sides<'a> {
    pa: &'a str,
    pb: &'a str,
    a: &'a BridgeProc,
    b: &'a BridgeProc,
    phase: Duration,
}

/// What the steady-rate phase measured besides the latencies.
struct Steady {
    sent: u64,
    cpu_a: f64,
    cpu_b: f64,
}

/// What the full-speed phase counted.
struct Flood {
    published: u64,
    dt: f64,
    near_n: u64,
    far_n: u64,
}

/// Publishes at `period` until the far side has seen a few samples (at
/// most 30 s); returns the samples sent.
fn warm_up(source: &mut Source, far: &Receiver, name: &str, period: Duration) -> Result<u64> {
    let end = Instant::now() + Duration::from_secs(30);
    let mut n = 0u64;
    while far.count.load(Ordering::Relaxed) < 5 {
        if Instant::now() > end {
            return Err(RigError::Failed(format!(
                "{name}: nothing arrived through the bridges in 30 s"
            )));
        }
        source.send(n)?;
        n += 1;
        std::thread::sleep(period);
    }
    Ok(n)
}

/// Latency at a steady rate (`period`) for the phase, `measuring` set
/// while it runs, with the CPU of both bridges over it; `n` is the next
/// sample's number.
fn steady_rate(
    sides: &Sides<'_>,
    source: &mut Source,
    n: &mut u64,
    period: Duration,
    measuring: &AtomicBool,
) -> Result<Steady> {
    measuring.store(true, Ordering::Relaxed);
    let (ca, cb, t0) = (sides.a.cpu(), sides.b.cpu(), Instant::now());
    let mut sent = 0u64;
    let mut next = Instant::now();
    while t0.elapsed() < sides.phase {
        source.send(*n)?;
        *n += 1;
        sent += 1;
        next += period;
        if let Some(d) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    std::thread::sleep(Duration::from_millis(200));
    measuring.store(false, Ordering::Relaxed);
    let dt = t0.elapsed().as_secs_f64();
    let (cpu_a, cpu_b) = (
        (sides.a.cpu() - ca) / dt * 100.0,
        (sides.b.cpu() - cb) / dt * 100.0,
    );
    Ok(Steady { sent, cpu_a, cpu_b })
}

/// Throughput: publishes as fast as the publisher can for `phase`,
/// counting what both receivers get; `n` is the next sample's number.
fn full_speed(
    source: &mut Source,
    n: &mut u64,
    phase: Duration,
    near: &Receiver,
    far: &Receiver,
) -> Result<Flood> {
    let (near_before, far_before) = (
        near.count.load(Ordering::Relaxed),
        far.count.load(Ordering::Relaxed),
    );
    let t1 = Instant::now();
    let mut published = 0u64;
    while t1.elapsed() < phase {
        source.send(*n)?;
        *n += 1;
        published += 1;
        if published.is_multiple_of(64) {
            std::thread::yield_now();
        }
    }
    let dt = t1.elapsed().as_secs_f64();
    let far_n = far.count.load(Ordering::Relaxed) - far_before;
    let near_n = near.count.load(Ordering::Relaxed) - near_before;
    Ok(Flood {
        published,
        dt,
        near_n,
        far_n,
    })
}

/// One topic's phases (warm-up, steady rate, full speed) with a receiver
/// on each side; its latency and throughput rows.
fn measure_topic(
    sides: &Sides<'_>,
    source: &mut Source,
    name: &'static str,
    hz: f64,
    bytes: usize,
) -> Result<(LatencyRow, ThroughputRow)> {
    let measuring = Arc::new(AtomicBool::new(false));
    let near = receiver(sides.pa, name, Arc::clone(&measuring));
    let far = receiver(sides.pb, name, Arc::clone(&measuring));
    // Warm up: until the far side has seen a few samples.
    let period = Duration::from_secs_f64(1.0 / hz);
    let mut n = warm_up(source, &far, name, period)?;
    // Latency at a steady rate, CPU of both bridges over it.
    let steady = steady_rate(sides, source, &mut n, period, &measuring)?;
    // Throughput: as fast as the publisher can.
    let flood = full_speed(source, &mut n, sides.phase, &near, &far)?;
    let bridge = far.finish()?;
    let iox = near.finish()?;
    let latency = LatencyRow {
        topic: name,
        bytes,
        rate_hz: hz,
        sent: steady.sent,
        bridge: bridge.summary(),
        iceoryx2: iox.summary(),
        ratio_p50: ratio(bridge.quantile_us(0.5), iox.quantile_us(0.5)),
        ratio_p99: ratio(bridge.quantile_us(0.99), iox.quantile_us(0.99)),
        cpu_export_percent: steady.cpu_a,
        cpu_import_percent: steady.cpu_b,
    };
    let throughput = ThroughputRow {
        topic: name,
        bytes,
        published_per_s: flood.published as f64 / flood.dt,
        received_per_s: flood.far_n as f64 / flood.dt,
        received_mb_per_s: flood.far_n as f64 * bytes as f64 / flood.dt / 1e6,
        iceoryx2_received_per_s: flood.near_n as f64 / flood.dt,
    };
    Ok((latency, throughput))
}

/// Runs the benchmark.
///
/// # Errors
/// A bridge that does not start, a topic that never arrives on B.
pub fn run(args: &BridgeBenchArgs) -> Result<BridgeBenchReport> {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let mut machine = Machine::detect();
    let pid = std::process::id();
    let (pa, pb) = (format!("sge_bb_{pid}_a_"), format!("sge_bb_{pid}_b_"));
    let dir = std::env::temp_dir().join(format!("sge-bridge-bench-{pid}"));
    std::fs::create_dir_all(&dir)?;
    let port = match args.port {
        Some(p) => p,
        None => free_tcp_port()?,
    };
    let endpoint = endpoint(args, port);
    let (ns_a, ns_b) = namespaces(&args.netns)?;
    let link = link_name(args, ns_a, ns_b);
    let topics = format!("{},{}", services::MOCAP_FRAME, services::CAMERA_FRAME);
    let node = sge_ipc::node(
        &format!("sge-bridge-bench-{pid}"),
        &sge_ipc::Prefix::new(&pa)?.config(),
    )?;
    let mut mocap = Source::Mocap(Publisher::create(&node, &topic::MOCAP_FRAME, 7)?);
    let mut frames = Source::Frames(FramePublisher::create(
        &node,
        &topic::CAMERA_FRAME,
        640 * 480 * 3,
        8,
    )?);
    let s = |v: &[&str], side: &str| {
        let mut v: Vec<String> = v.iter().map(|x| x.to_string()).collect();
        v.extend(security_args(args, side));
        v
    };
    let a = BridgeProc::spawn(
        &s(
            &["--prefix", &pa, "--export", &topics, "--listen", &endpoint],
            "a",
        ),
        dir.join("a.json"),
        ns_a,
    )?;
    let b = BridgeProc::spawn(
        &s(
            &["--prefix", &pb, "--import", &topics, "--connect", &endpoint],
            "b",
        ),
        dir.join("b.json"),
        ns_b,
    )?;
    let sides = Sides {
        pa: &pa,
        pb: &pb,
        a: &a,
        b: &b,
        phase: Duration::from_secs_f64(args.seconds.max(0.5)),
    };
    let mut latency = Vec::new();
    let mut throughput = Vec::new();
    for (source, name, hz, bytes) in [
        (
            &mut mocap,
            services::MOCAP_FRAME,
            100.0,
            32 + size_of::<MocapFrame>(),
        ),
        (
            &mut frames,
            services::CAMERA_FRAME,
            30.0,
            48 + 640 * 480 * 3,
        ),
    ] {
        let (l, t) = measure_topic(&sides, source, name, hz, bytes)?;
        latency.push(l);
        throughput.push(t);
    }
    let bridges = vec![a.finish()?, b.finish()?];
    drop(node);
    for p in [&pa, &pb] {
        let _ = sge_ipc::remove_prefix_files(p);
    }
    let _ = std::fs::remove_dir_all(&dir);
    machine.load_end = load_average();
    let report = BridgeBenchReport {
        machine,
        latency,
        throughput,
        link,
        bridges,
    };
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)?)
            .step(format!("write {}", path.display()))?;
    }
    Ok(report)
}

/// Runs `sge bridge-bench` and prints the tables.
///
/// # Errors
/// See [`run`].
pub fn command(args: &BridgeBenchArgs) -> Result<()> {
    let r = run(args)?;
    print!("{}", r.text());
    Ok(())
}
