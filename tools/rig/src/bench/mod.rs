//! `sge bench`: latency, memory and CPU benchmarks of the runtime, each
//! next to raw iceoryx2 (the same crate version, linked into this binary)
//! measured in the same run, blocks interleaved.
//!
//! Suites ([`Suite`]):
//! - `hop` ([`hop`]): one publisher process → one subscriber process for
//!   every payload type of the graph, poll and event mode, raw vs `sge-ipc`.
//! - `payload` ([`hop`]): `[u8]` frames of 64 B, 4 KB, 640×480 and 1080p RGB,
//!   loaned, written in place, sent; raw vs `sge-ipc`, and 6 MB / 64 B.
//! - `chain` ([`chain`]): the real service binaries: a Vicon datagram to
//!   `sge/mocap/frame` (ingest) and on to `sge/belief/state` (the core's
//!   update), and `sge/speech/text` to `sge/motor/command` (reaction), next
//!   to the sum of the raw hops on the path plus raw UDP loopback.
//! - `memory` ([`procs`]): RSS, PSS and mapped shared memory of every
//!   process of the graph at three camera sizes.
//! - `idle` ([`procs`]): CPU per process of the graph over 10 s.
//!
//! Output: a table on stdout, `--json PATH` ([`BenchReport`]), `--report DIR`
//! (Markdown and SVG CDFs, [`report`]). The machine is named in each
//! ([`Machine`]). `--quick` runs every suite briefly (for a test of the
//! output; its figures are not for quoting).
//!
//! The peer processes are this binary again (`sge bench-peer`, hidden).
//!
//! # Examples
//!
//! ```
//! use sge_rig::bench::{Machine, Suite};
//! let m = Machine::detect();
//! assert!(m.cores >= 1);
//! assert_eq!(Suite::ALL.len(), 5);
//! ```

mod anchor;
pub mod chain;
pub mod hop;
pub mod procs;
pub mod report;
pub mod stats;

use std::path::PathBuf;
use std::time::Duration;

use crate::error::{RigError, Step};

use clap::{Args, Subcommand, ValueEnum};
use serde::Serialize;

use self::chain::ChainRow;
use self::hop::{HopRow, PayloadRow, Plan};
use self::procs::{IdleSuite, MemorySuite};
use self::stats::Series;

type Result<T, E = RigError> = std::result::Result<T, E>;

/// `sge bench` options.
#[derive(Debug, Clone, Args)]
pub struct BenchArgs {
    /// The suites to run (default: all).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub suites: Vec<Suite>,
    /// Short runs (seconds, not minutes): checks that every suite works;
    /// its figures are not for quoting.
    #[arg(long)]
    pub quick: bool,
    /// Write the results as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write a Markdown report with SVG latency CDFs into this folder.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// The iceoryx2 prefix of the benchmark's services (default: a fresh
    /// `sge_bench_<pid>_`).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Only these topics in the hop suite (default: every payload type).
    #[arg(long, value_delimiter = ',')]
    pub topics: Vec<String>,
}

/// A suite of `sge bench`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Suite {
    /// One hop per payload type, poll and event.
    Hop,
    /// Frame sizes 64 B … 6 MB.
    Payload,
    /// The real services: ingest and reaction paths.
    Chain,
    /// RSS and shared memory of the graph.
    Memory,
    /// CPU of a running graph.
    Idle,
}

impl Suite {
    /// Every suite, in the order they run.
    pub const ALL: [Suite; 5] = [
        Suite::Hop,
        Suite::Payload,
        Suite::Chain,
        Suite::Memory,
        Suite::Idle,
    ];
}

/// How the subscriber waits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Busy-polling (no listener).
    Poll,
    /// Sleeping in a WaitSet on the event service.
    Event,
}

impl Mode {
    /// The command-line spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Poll => "poll",
            Mode::Event => "event",
        }
    }
}

/// `sge bench-peer` (hidden): the subscriber side of a suite.
#[derive(Debug, Clone, Args)]
pub struct PeerArgs {
    /// The iceoryx2 prefix (the driver's).
    #[arg(long)]
    pub prefix: String,
    /// What to subscribe to.
    #[command(subcommand)]
    pub what: PeerWhat,
}

/// The peer's suites.
#[derive(Debug, Clone, Subcommand)]
pub enum PeerWhat {
    /// A typed topic, raw and sge-ipc.
    Hop {
        /// The topic.
        #[arg(long)]
        topic: String,
        /// How to wait.
        #[arg(long, value_enum)]
        mode: Mode,
        /// Samples with a lower sequence number are warm-up (dropped).
        #[arg(long)]
        warmup: u64,
    },
    /// The frame topic, raw and sge-ipc.
    Payload {
        /// How to wait.
        #[arg(long, value_enum)]
        mode: Mode,
        /// Samples with a lower sequence number are warm-up (dropped).
        #[arg(long)]
        warmup: u64,
    },
    /// A UDP socket: echo each datagram's receive time (raw UDP loopback).
    Udp {
        /// The address to bind.
        #[arg(long)]
        bind: String,
    },
}

/// The machine a run was on, and its load.
#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    /// CPU model (`/proc/cpuinfo`).
    pub cpu: String,
    /// Online CPUs.
    pub cores: usize,
    /// `uname -r` (`/proc/sys/kernel/osrelease`).
    pub kernel: String,
    /// 1, 5, 15-minute load averages at the start (`/proc/loadavg`).
    pub load_start: [f64; 3],
    /// The same at the end.
    pub load_end: [f64; 3],
    /// iceoryx2's version (the raw side and sge-ipc alike).
    pub iceoryx2: &'static str,
}

impl Machine {
    /// Reads the machine's description (fields it cannot read stay empty).
    pub fn detect() -> Self {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split(':').nth(1))
                    .map(|m| m.trim().to_string())
            })
            .unwrap_or_default();
        let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
            .map(|s| s.trim().to_string())
            .unwrap_or_default();
        let load = load_average();
        Self {
            cpu,
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            kernel,
            load_start: load,
            load_end: load,
            iceoryx2: "0.10",
        }
    }
}

/// The load averages (zeros if unreadable).
pub fn load_average() -> [f64; 3] {
    let text = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let mut it = text.split_whitespace().map(|v| v.parse().unwrap_or(0.0));
    [
        it.next().unwrap_or(0.0),
        it.next().unwrap_or(0.0),
        it.next().unwrap_or(0.0),
    ]
}

/// Every suite's results.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Suites {
    /// One row per topic and mode.
    pub hop: Vec<HopRow>,
    /// One row per size and mode.
    pub payload: Vec<PayloadRow>,
    /// `sge_p50_us` of 6,220,800 B over that of 64 B, per mode.
    pub payload_ratio_6mb_64b: Vec<(Mode, f64)>,
    /// The ingest and reaction paths.
    pub chain: Vec<ChainRow>,
    /// Memory at three camera sizes.
    pub memory: Option<MemorySuite>,
    /// CPU per process.
    pub idle: Option<IdleSuite>,
}

/// What `sge bench --json` writes.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Format version of this file.
    pub format: u32,
    /// The machine and its load.
    pub machine: Machine,
    /// `--quick` (figures not for quoting).
    pub quick: bool,
    /// The command line.
    pub command: String,
    /// Every suite's results.
    pub suites: Suites,
}

/// The latency series kept for the report's CDFs.
#[derive(Debug, Default)]
pub struct Cdfs {
    /// (label, raw, sge) per hop row.
    pub hop: Vec<(String, Series, Series)>,
    /// (label, raw, sge) per payload row.
    pub payload: Vec<(String, Series, Series)>,
    /// (label, measured) per chain row.
    pub chain: Vec<(String, Series)>,
}

/// `sge bench`.
///
/// # Errors
/// A suite that cannot run (a missing binary, an iceoryx2 failure, a peer
/// that does not start), or an output that cannot be written.
pub fn command(args: &BenchArgs) -> Result<()> {
    let suites: Vec<Suite> = if args.suites.is_empty() {
        Suite::ALL.to_vec()
    } else {
        Suite::ALL
            .into_iter()
            .filter(|s| args.suites.contains(s))
            .collect()
    };
    let prefix = args
        .prefix
        .clone()
        .unwrap_or_else(|| format!("sge_bench_{}_", std::process::id()));
    let result = run(args, &suites, &prefix);
    // The benchmark's own shared memory, also after a failure.
    if let Ok(p) = sge_ipc::Prefix::new(&prefix) {
        let _ = sge_ipc::remove_stale_nodes(&p.config());
        let _ = sge_ipc::remove_prefix_files(&prefix);
    }
    let (report, cdfs) = result?;
    print!("{}", report::table(&report));
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, text).step(format!("writing {}", path.display()))?;
    }
    if let Some(dir) = &args.report {
        report::write(dir, &report, &cdfs)?;
    }
    Ok(())
}

fn run(args: &BenchArgs, suites: &[Suite], prefix: &str) -> Result<(BenchReport, Cdfs)> {
    let mut machine = Machine::detect();
    let p = sge_ipc::Prefix::new(prefix).step("the --prefix")?;
    let node = sge_ipc::node("sge-bench", &p.config())?;
    let mut out = Suites::default();
    let mut cdfs = Cdfs::default();
    let quick = args.quick;
    for suite in suites {
        eprintln!("sge bench: {suite:?} …");
        match suite {
            Suite::Hop => {
                let plan = Plan {
                    per_block: if quick { 100 } else { 1000 },
                    blocks: if quick { 2 } else { 5 },
                    pace: Duration::from_micros(200),
                    warmup: 20,
                };
                let topics: Vec<&str> = if args.topics.is_empty() {
                    hop::HOP_TOPICS.to_vec()
                } else {
                    args.topics.iter().map(String::as_str).collect()
                };
                for mode in [Mode::Poll, Mode::Event] {
                    for t in &topics {
                        let (row, raw, sge) = hop::run_hop(&node, prefix, t, mode, plan)?;
                        cdfs.hop
                            .push((format!("{t} ({})", mode.as_str()), raw, sge));
                        out.hop.push(row);
                    }
                }
            }
            Suite::Payload => {
                for mode in [Mode::Poll, Mode::Event] {
                    for &bytes in hop::PAYLOAD_BYTES {
                        let big = bytes > 100_000;
                        let plan = Plan {
                            per_block: match (quick, big) {
                                (true, true) => 5,
                                (true, false) => 30,
                                (false, true) => 200,
                                (false, false) => 1000,
                            },
                            warmup: if big { 5 } else { 20 },
                            blocks: if quick { 2 } else { 5 },
                            pace: if big {
                                Duration::from_millis(4)
                            } else {
                                Duration::from_micros(200)
                            },
                        };
                        let (row, raw, sge) = hop::run_payload(&node, prefix, bytes, mode, plan)?;
                        cdfs.payload
                            .push((format!("{bytes} B ({})", mode.as_str()), raw, sge));
                        out.payload.push(row);
                    }
                    let p50 = |b: usize| {
                        out.payload
                            .iter()
                            .find(|r| r.bytes == b && r.mode == mode)
                            .map_or(0.0, |r| r.sge_p50_us)
                    };
                    out.payload_ratio_6mb_64b
                        .push((mode, stats::ratio(p50(6_220_800), p50(64))));
                }
            }
            Suite::Chain => {
                let rows = chain::run(&node, prefix, quick, &out.hop)?;
                for (row, series) in rows {
                    cdfs.chain.push((row.name.clone(), series));
                    out.chain.push(row);
                }
            }
            Suite::Memory => out.memory = Some(procs::memory(prefix, quick)?),
            Suite::Idle => out.idle = Some(procs::idle(prefix, quick)?),
        }
    }
    machine.load_end = load_average();
    let report = BenchReport {
        format: 1,
        machine,
        quick,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        suites: out,
    };
    Ok((report, cdfs))
}

/// `sge bench-peer`.
///
/// # Errors
/// The peer's services or ports cannot be created.
pub fn peer(args: &PeerArgs) -> Result<()> {
    let p = sge_ipc::Prefix::new(&args.prefix).step("the --prefix")?;
    let node = sge_ipc::node("sge-bench-peer", &p.config())?;
    match &args.what {
        PeerWhat::Hop {
            topic,
            mode,
            warmup,
        } => hop::peer_hop(&node, topic, *mode, *warmup),
        PeerWhat::Payload { mode, warmup } => hop::peer_frames(&node, *mode, *warmup),
        PeerWhat::Udp { bind } => chain::peer_udp(bind),
    }
}
