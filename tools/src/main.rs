//! `sge`: run sessions of the Socially Guided Exploration learner.

#![forbid(unsafe_code)]

use std::io::Write;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use sge_hal::puzzle_box::BoxSpec;
use sge_learner::LearnerConfig;
use sge_sim::experiment::{default_goals, experiment_goals, ExperimentSpec};
use sge_sim::session::{run_session, SessionSpec, SessionTeacher};
use sge_sim::teacher::{SimulatedTeacher, TeacherConfig, TeacherStyle};
use sge_sim::trace::{summary, Trace};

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

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Condition {
    /// The robot alone (SELF).
    #[value(name = "self")]
    SelfLearning,
    /// With a simulated teacher (GUIDE).
    #[value(name = "guide")]
    Guide,
}

#[derive(Subcommand)]
enum Command {
    /// The multi-process runtime: start the service graph, supervise it, show progress, sum up.
    // Owned by tools/src/run.rs (`sge run`); keep this variant and its match arm.
    Run(sge_tools::run::cli::RunArgs),
    /// A process graph's topology: `--dot` for Graphviz, `--topics` for the registry, else the check.
    Graph(sge_tools::run::cli::GraphArgs),
    /// Mock sensor publishers with one misbehaviour each (docs/ingest.md; tools/src/mock.rs).
    Mock(sge_tools::mock::MockArgs),
    /// Fault injection into a running GUIDE graph, and the checks (docs/faults.md; tools/src/chaos.rs).
    Chaos(sge_tools::chaos::ChaosArgs),
    /// Vicon diagnostics: `sge vicon listen` (tools/src/diag_vicon.rs).
    Vicon(sge_tools::diag_vicon::ViconCli),
    /// Camera diagnostics: `sge camera probe` (tools/src/diag_camera.rs).
    Camera(sge_tools::diag_camera::CameraCli),
    /// Speech diagnostics: recognize a WAV with CMU Sphinx, speak text with espeak-ng (docs/speech.md).
    Speech(sge_tools::diag_speech::SpeechDiagArgs),
    /// The teacher's web page against a live graph (docs/console.md; tools/src/console/).
    Console(sge_tools::console::ConsoleArgs),
    /// Print a topic's samples, decoded (tools/src/introspect/echo.rs).
    Echo(sge_tools::introspect::echo::EchoArgs),
    /// A topic's rate, jitter, gaps and sample age (tools/src/introspect/hz.rs).
    Hz(sge_tools::introspect::hz::HzArgs),
    /// A live terminal view of a running graph (tools/src/introspect/top.rs).
    Top(sge_tools::introspect::top::TopArgs),
    /// Record a running graph into an MCAP file (tools/src/introspect/record.rs).
    Record(sge_tools::introspect::record::RecordArgs),
    /// Publish an MCAP recording into a live graph (tools/src/introspect/replay.rs).
    Replay(sge_tools::introspect::replay::ReplayArgs),
    /// Serve a running graph to Foxglove over WebSocket (tools/src/introspect/live.rs).
    Foxglove(sge_tools::introspect::live::FoxgloveArgs),
    /// Forward topics to and from another machine over zenoh (docs/hosts.md; tools/src/bridge/).
    Bridge(sge_tools::bridge::BridgeArgs),
    /// The bridge's latency, throughput and CPU on loopback next to the iceoryx2 hop (docs/hosts.md).
    BridgeBench(sge_tools::bridge::bench::BridgeBenchArgs),
    /// A study session with a participant, or `sge study report DIR…` (docs/console.md; tools/src/study/).
    Study(sge_tools::study::StudyArgs),
    /// Check what a graph needs before a run: devices, limits, checkpoint folder (docs/deploy.md).
    Doctor(sge_tools::deploy::doctor::DoctorArgs),
    /// Write a systemd unit for `sge run --graph robot` (docs/deploy.md).
    InstallService(sge_tools::deploy::install::InstallArgs),
    /// Latency, memory and CPU benchmarks next to raw iceoryx2 (tools/src/bench/).
    Bench(sge_tools::bench::BenchArgs),
    /// The subscriber process of `sge bench` (internal).
    #[command(hide = true)]
    BenchPeer(sge_tools::bench::PeerArgs),
    /// The paper's experiment: N SELF and N GUIDE sessions, post-evaluation, Table 2.
    Experiment {
        /// Sessions per condition.
        #[arg(long, default_value_t = 10)]
        sessions: usize,
        /// The experiment's seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// A seed sweep: the experiment once per seed A..B (inclusive), e.g. `1..12`.
        #[arg(long, conflicts_with = "seed")]
        seeds: Option<String>,
        /// With --report: leave out the calibration sweep (seconds per action, start state, nudges).
        #[arg(long)]
        no_calibration: bool,
        /// Minutes of simulated time per session.
        #[arg(long, default_value_t = 25.0)]
        minutes: f64,
        /// The GUIDE condition's teacher.
        #[arg(long, default_value = "paper", value_parser = teacher_style())]
        teacher: TeacherStyle,
        /// A puzzle box file (default: the paper's box).
        #[arg(long = "box")]
        box_file: Option<PathBuf>,
        /// A learner configuration file.
        #[arg(long)]
        config: Option<PathBuf>,
        /// The goals taught and measured (box labels; the first two are the measures' T_Blue and T_Open).
        #[arg(long, value_delimiter = ',')]
        goals: Option<Vec<String>>,
        /// Write the results as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Write a Markdown report with SVG charts into this folder.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Ablation: no task generalization (R6).
        #[arg(long)]
        no_generalization: bool,
        /// Ablation: the Novelty behavior never runs on its own (R7.1).
        #[arg(long)]
        no_novelty: bool,
        /// Ablation: social triggers add no weight (R7.4).
        #[arg(long)]
        no_social_boost: bool,
    },
    /// One in-process session on the simulated puzzle box at simulated-time speed.
    Session {
        /// Who is in the room.
        #[arg(long, value_enum, default_value = "self")]
        condition: Condition,
        /// The learner's seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Minutes of simulated time.
        #[arg(long, default_value_t = 25.0)]
        minutes: f64,
        /// A puzzle box file (TOML; see hal/boxes/README.md). Default: the paper's box.
        #[arg(long = "box")]
        box_file: Option<PathBuf>,
        /// A learner configuration file (TOML; every field of LearnerConfig).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Write the session log as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Print only the summary, not the trace.
        #[arg(long)]
        quiet: bool,
        /// Also show the intermittent cues (blinks, gaze shifts, body motion).
        #[arg(long)]
        idle_cues: bool,
        /// The teacher's style (GUIDE).
        #[arg(long, default_value = "paper", value_parser = teacher_style())]
        teacher: TeacherStyle,
    },
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Graph(args) => {
            if !sge_tools::run::cli::graph_command(&args)? {
                std::process::exit(1);
            }
        }
        Command::Run(args) => {
            if !sge_tools::run::cli::command(&args)? {
                std::process::exit(1);
            }
        }
        Command::Doctor(args) => {
            if !sge_tools::deploy::doctor::command(&args)? {
                std::process::exit(1);
            }
        }
        Command::InstallService(args) => sge_tools::deploy::install::command(&args)?,
        Command::Mock(args) => sge_tools::mock::command(&args)?,
        Command::Chaos(args) => {
            if !sge_tools::chaos::command(&args)? {
                std::process::exit(1);
            }
        }
        Command::Study(args) => {
            if !sge_tools::study::command(&args)? {
                std::process::exit(1);
            }
        }
        Command::Bench(args) => sge_tools::bench::command(&args)?,
        Command::BenchPeer(args) => sge_tools::bench::peer(&args)?,
        Command::Console(args) => sge_tools::console::command(&args)?,
        Command::Echo(args) => {
            sge_tools::introspect::echo::command(&args)?;
        }
        Command::Hz(args) => {
            sge_tools::introspect::hz::command(&args)?;
        }
        Command::Record(args) => {
            sge_tools::introspect::record::command(&args)?;
        }
        Command::Replay(args) if args.learner.learner => {
            // Exit 3: the replayed task set differs from the recorded one.
            if !sge_tools::introspect::learner_replay::command(&args.file, &args.learner)? {
                std::process::exit(3);
            }
        }
        Command::Replay(args) => {
            sge_tools::introspect::replay::command(&args)?;
        }
        Command::Foxglove(args) => {
            sge_tools::introspect::live::command(&args)?;
        }
        Command::Bridge(args) => {
            sge_tools::bridge::command(&args)?;
        }
        Command::BridgeBench(args) => sge_tools::bridge::bench::command(&args)?,
        Command::Top(args) => {
            sge_tools::introspect::top::command(&args)?;
        }
        Command::Vicon(args) => sge_tools::diag_vicon::command(&args)?,
        Command::Camera(args) => sge_tools::diag_camera::command(&args)?,
        Command::Speech(args) => sge_tools::diag_speech::command(&args)?,
        Command::Experiment {
            sessions,
            seed,
            seeds,
            no_calibration,
            minutes,
            teacher,
            box_file,
            config,
            goals,
            json,
            report,
            no_generalization,
            no_novelty,
            no_social_boost,
        } => {
            let spec = load_box(box_file.as_deref())?;
            // The experiment's defaults (the paper's timing), overlaid by the file.
            let mut learner = ExperimentSpec::learner_defaults();
            if let Some(p) = config.as_deref() {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("reading the learner config {}", p.display()))?;
                learner = learner
                    .overlay_toml_str(&text)
                    .with_context(|| format!("loading the learner config {}", p.display()))?;
            }
            learner.generalization_enabled &= !no_generalization;
            learner.novelty_enabled &= !no_novelty;
            if no_social_boost {
                learner.social_boost = 0.0;
            }
            let goals = goals.unwrap_or_else(|| experiment_goals(&spec));
            let ex = ExperimentSpec {
                sessions,
                seed,
                minutes,
                teacher,
                spec,
                learner,
                goals,
                ..Default::default()
            };
            let seeds = match seeds.as_deref() {
                Some(text) => sge_tools::experiment_cmd::parse_seeds(text)
                    .map_err(|e| anyhow::anyhow!("--seeds: {e}"))?,
                None => vec![seed],
            };
            sge_tools::experiment_cmd::run(
                &ex,
                &seeds,
                json.as_deref(),
                report.as_deref(),
                !no_calibration,
            )?;
        }
        Command::Session {
            condition,
            seed,
            minutes,
            box_file,
            config,
            json,
            quiet,
            idle_cues,
            teacher,
        } => {
            if !(minutes > 0.0 && minutes.is_finite()) {
                bail!("--minutes must be a positive number, got {minutes}");
            }
            let spec = load_box(box_file.as_deref())?;
            let learner = load_config(config.as_deref())?;
            let goals = default_goals(&spec);
            let session = SessionSpec {
                seed,
                minutes,
                learner,
                goals,
                condition: match condition {
                    Condition::SelfLearning => "self".into(),
                    Condition::Guide => "guide".into(),
                },
                spec,
                ..SessionSpec::default()
            };
            let mut trace = Trace::new(&session.spec, idle_cues);
            let stdout = std::io::stdout();
            let mut out = stdout.lock();
            let mut lines = Vec::new();
            let mut sim_teacher = match condition {
                Condition::SelfLearning => None,
                Condition::Guide => Some(SimulatedTeacher::new(
                    TeacherConfig::teaching(teacher, &session.goals),
                    &session.spec,
                    seed ^ 0x7EAC,
                )?),
            };
            let outcome = run_session(
                &session,
                sim_teacher.as_mut().map(|t| t as &mut dyn SessionTeacher),
                |item| {
                    if !quiet {
                        trace.line(item, &mut lines);
                        for l in lines.drain(..) {
                            let _ = writeln!(out, "{l}");
                        }
                    }
                },
            )?;
            drop(out);
            for line in summary(&session.goals, &outcome) {
                println!("{line}");
            }
            if let Some(p) = json {
                let text = serde_json::to_string_pretty(&outcome.log)?;
                std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))?;
                println!("session log written to {}", p.display());
            }
        }
    }
    Ok(())
}

fn load_box(path: Option<&std::path::Path>) -> Result<BoxSpec> {
    match path {
        Some(p) => {
            BoxSpec::load(p).with_context(|| format!("loading the box file {}", p.display()))
        }
        None => Ok(BoxSpec::paper()),
    }
}

fn load_config(path: Option<&std::path::Path>) -> Result<LearnerConfig> {
    match path {
        Some(p) => LearnerConfig::load(p)
            .with_context(|| format!("loading the learner config {}", p.display())),
        None => Ok(LearnerConfig::default()),
    }
}

/// `--teacher`: one of [`TeacherStyle::names`].
fn teacher_style() -> impl clap::builder::TypedValueParser<Value = TeacherStyle> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(TeacherStyle::names())
        .try_map(|name| name.parse::<TeacherStyle>())
}
