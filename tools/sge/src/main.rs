//! `sge`: the command of the Socially Guided Exploration runtime.
//!
//! This crate is argument types and dispatch only: each command's options
//! and work live in its library crate (docs/architecture.md), and its exit
//! code comes from one table ([`Exit`], docs/runtime.md "Exit codes").

#![forbid(unsafe_code)]

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// The exit codes of `sge` (docs/runtime.md, "Exit codes"; checked by
/// `tools/sge/tests/exit_codes.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Exit {
    /// The command did its work and found nothing wrong.
    Ok = 0,
    /// The command could not do its work (the message on stderr says why
    /// and how to fix it), or what it checks failed: a graph check, the
    /// doctor, a run with a problem, chaos, a study.
    Failed = 1,
    /// The command line is wrong: clap's message and the usage.
    Usage = 2,
    /// `sge replay --learner`: the replayed task set differs from the
    /// recorded one.
    Differs = 3,
}

impl From<Exit> for ExitCode {
    fn from(e: Exit) -> Self {
        ExitCode::from(e as u8)
    }
}

#[derive(Parser)]
#[command(
    name = "sge",
    version,
    about = "Socially Guided Exploration: a robot learning runtime"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// `sge run`: the supervisor's options and the observers that attach to it.
#[derive(Debug, clap::Args)]
struct RunCommand {
    #[command(flatten)]
    run: sge_launch::cli::RunArgs,
    #[command(flatten)]
    attach: sge_observe::attach::AttachArgs,
}

#[derive(Subcommand)]
enum Command {
    /// The multi-process runtime: start the service graph, supervise it, show progress, sum up.
    Run(RunCommand),
    /// A process graph's topology: `--dot` for Graphviz, `--topics` for the registry, else the check.
    Graph(sge_launch::cli::GraphArgs),
    /// Mock sensor publishers with one misbehaviour each.
    Mock(sge_rig::mock::MockArgs),
    /// Fault injection into a running GUIDE graph, and the checks.
    Chaos(sge_rig::chaos::ChaosArgs),
    /// Vicon diagnostics: `sge vicon listen`.
    Vicon(sge_diag::vicon::ViconCli),
    /// Camera diagnostics: `sge camera probe`.
    Camera(sge_diag::camera::CameraCli),
    /// Speech diagnostics: recognize a WAV with CMU Sphinx, speak text with espeak-ng.
    Speech(sge_diag::speech::SpeechDiagArgs),
    /// The teacher's web page against a live graph.
    Console(sge_console::ConsoleArgs),
    /// Print a topic's samples, decoded.
    Echo(sge_observe::echo::EchoArgs),
    /// A topic's rate, jitter, gaps and sample age.
    Hz(sge_observe::hz::HzArgs),
    /// A live terminal view of a running graph.
    Top(sge_observe::top::TopArgs),
    /// A run's process logs: list them, print one (`NAME`), follow it (`--follow`).
    Logs(sge_launch::logs::LogsArgs),
    /// Record a running graph into an MCAP file.
    Record(sge_observe::record::RecordArgs),
    /// Publish an MCAP recording into a live graph, or re-run its learner.
    Replay(sge_observe::replay::ReplayArgs),
    /// The live topics of a graph: `sge topic list`, `sge topic info TOPIC`.
    Topic(sge_observe::topic::TopicCli),
    /// Publish samples on a topic, built from JSON.
    #[command(name = "pub")]
    Pub(sge_observe::pub_json::PubArgs),
    /// What an MCAP recording holds: channels, message counts, duration, schemas.
    Info(sge_observe::mcap_info::InfoArgs),
    /// Serve a running graph to Foxglove over WebSocket.
    Foxglove(sge_observe::live::FoxgloveArgs),
    /// Forward topics to and from another machine over zenoh.
    Bridge(sge_bridge::BridgeArgs),
    /// The bridge's latency, throughput and CPU on loopback next to the iceoryx2 hop.
    BridgeBench(sge_bridge::bench::BridgeBenchArgs),
    /// A study session with a participant, or `sge study report DIR…`.
    Study(sge_lab::study::StudyArgs),
    /// Check what a graph needs before a run: devices, limits, checkpoint folder.
    Doctor(sge_launch::deploy::doctor::DoctorArgs),
    /// Write a systemd unit for `sge run --graph robot`.
    InstallService(sge_launch::deploy::install::InstallArgs),
    /// Latency, memory and CPU benchmarks next to raw iceoryx2.
    Bench(sge_rig::bench::BenchArgs),
    /// The subscriber process of `sge bench` (internal).
    #[command(hide = true)]
    BenchPeer(sge_rig::bench::PeerArgs),
    /// The paper's experiment: N SELF and N GUIDE sessions, post-evaluation, Table 2.
    Experiment(sge_lab::experiment::ExperimentArgs),
    /// One in-process session on the simulated puzzle box at simulated-time speed.
    Session(sge_lab::session::SessionArgs),
}

/// `true` → [`Exit::Ok`], `false` → `otherwise`.
fn checked(ok: bool, otherwise: Exit) -> Exit {
    if ok {
        Exit::Ok
    } else {
        otherwise
    }
}

fn dispatch(command: Command) -> anyhow::Result<Exit> {
    use Exit::{Failed, Ok as Done};
    Ok(match command {
        Command::Run(c) => {
            let mut set = c.attach.attachments();
            checked(sge_launch::cli::command(&c.run, &mut set.all())?, Failed)
        }
        Command::Logs(a) => sge_launch::logs::command(&a).map(|()| Done)?,
        Command::Graph(a) => checked(sge_launch::cli::graph_command(&a)?, Failed),
        Command::Doctor(a) => checked(sge_launch::deploy::doctor::command(&a)?, Failed),
        Command::InstallService(a) => sge_launch::deploy::install::command(&a).map(|()| Done)?,
        Command::Mock(a) => sge_rig::mock::command(&a).map(|()| Done)?,
        Command::Chaos(a) => checked(sge_rig::chaos::command(&a)?, Failed),
        Command::Study(a) => checked(sge_lab::study::command(&a)?, Failed),
        Command::Bench(a) => sge_rig::bench::command(&a).map(|()| Done)?,
        Command::BenchPeer(a) => sge_rig::bench::peer(&a).map(|()| Done)?,
        Command::Console(a) => sge_console::command(&a).map(|()| Done)?,
        Command::Echo(a) => sge_observe::echo::command(&a).map(|_| Done)?,
        Command::Hz(a) => sge_observe::hz::command(&a).map(|_| Done)?,
        Command::Topic(a) => sge_observe::topic::command(&a).map(|()| Done)?,
        Command::Pub(a) => match sge_observe::pub_json::command(&a) {
            Ok(_) => Done,
            // A bad sample or option is the command line's fault.
            Err(e) if e.is_usage() => {
                eprintln!("sge: error: {e}");
                Exit::Usage
            }
            Err(e) => return Err(e.into()),
        },
        Command::Info(a) => sge_observe::mcap_info::command(&a).map(|_| Done)?,
        Command::Record(a) => sge_observe::record::command(&a).map(|_| Done)?,
        Command::Replay(a) if a.learner.learner => checked(
            sge_observe::learner_replay::command(&a.file, &a.learner)?,
            Exit::Differs,
        ),
        Command::Replay(a) => sge_observe::replay::command(&a).map(|_| Done)?,
        Command::Foxglove(a) => sge_observe::live::command(&a).map(|_| Done)?,
        Command::Bridge(a) => match sge_bridge::command(&a) {
            Ok(_) => Done,
            // An unauthenticated endpoint off loopback, or security options
            // that do not fit together: the command line is wrong.
            Err(e) if e.is_usage() => {
                eprintln!("sge: error: {e}");
                Exit::Usage
            }
            Err(e) => return Err(e.into()),
        },
        Command::BridgeBench(a) => sge_bridge::bench::command(&a).map(|()| Done)?,
        Command::Top(a) => sge_observe::top::command(&a).map(|_| Done)?,
        Command::Vicon(a) => sge_diag::vicon::command(&a).map(|()| Done)?,
        Command::Camera(a) => sge_diag::camera::command(&a).map(|()| Done)?,
        Command::Speech(a) => sge_diag::speech::command(&a).map(|()| Done)?,
        Command::Experiment(a) => sge_lab::experiment::command(&a).map(|()| Done)?,
        Command::Session(a) => sge_lab::session::command(&a).map(|()| Done)?,
    })
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version print and succeed; a wrong command
            // line prints clap's message and the usage.
            let _ = e.print();
            return if e.use_stderr() {
                Exit::Usage.into()
            } else {
                Exit::Ok.into()
            };
        }
    };
    match dispatch(cli.command) {
        Ok(exit) => exit.into(),
        // One line, each cause once; never a backtrace (Display, not Debug,
        // whatever RUST_BACKTRACE says).
        Err(e) => {
            eprintln!("sge: error: {}", sge_ipc::service::error_line(e.as_ref()));
            Exit::Failed.into()
        }
    }
}
