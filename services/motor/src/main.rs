//! `sge-motor`: the command line of the motor process (see the library docs).

#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use clap::Parser;
use sge_hal::face::SimFace;
use sge_hal::puzzle_box::BoxSpec;
use sge_motor::{run, Motor, MotorInputs, SimManipulator};

/// Validates and executes motor commands on the simulated robot.
#[derive(Debug, Parser)]
#[command(name = "sge-motor", version)]
struct Args {
    /// iceoryx2 prefix (default: env SGE_IOX2_PREFIX, else `sge_`).
    #[arg(long)]
    prefix: Option<String>,
    /// Puzzle box file (the known actions); default: the paper box.
    #[arg(long = "box")]
    box_file: Option<PathBuf>,
    /// Stop the robot when no core heartbeat arrived for this long, ms.
    #[arg(long, default_value_t = 1000)]
    heartbeat_timeout_ms: u64,
    /// Longest time between two steps (watchdog resolution), ms.
    #[arg(long, default_value_t = 10)]
    poll_ms: u64,
    /// How long the face holds an expression whose cue gives no duration, ms.
    #[arg(long, default_value_t = 2500)]
    expression_ms: u32,
    /// `source_id` of every published header.
    #[arg(long, default_value_t = 0)]
    source_id: u32,
    /// The arm and face: `sim` (the world simulator over IPC) or
    /// `tcp:HOST:PORT`, a robot controller speaking the sge-link protocol
    /// (sge_hal::link, docs/deploy.md).
    #[arg(long, default_value = "sim")]
    driver: String,
}

fn main() -> std::process::ExitCode {
    sge_ipc::init_tracing("sge-motor");
    sge_ipc::exit_code("sge-motor", try_main())
}

fn try_main() -> anyhow::Result<()> {
    let args = Args::parse();
    let prefix = sge_ipc::Prefix::resolve(args.prefix.as_deref())?;
    let spec = match &args.box_file {
        Some(p) => BoxSpec::load(p).with_context(|| format!("loading box {}", p.display()))?,
        None => BoxSpec::paper(),
    };
    let cfg = prefix.config();
    match sge_ipc::remove_stale_nodes(&cfg) {
        Ok(c) if c.removed == 0 => {}
        Ok(c) => tracing::info!(removed = c.removed, "removed stale iceoryx2 nodes"),
        Err(e) => tracing::warn!(error = %e, "stale node cleanup failed"),
    }
    let node = sge_ipc::node("sge-motor", &cfg)?;
    let inputs = MotorInputs::create(&node)?;
    let stop = sge_ipc::Stop::new();
    let (heartbeat, poll) = (
        Duration::from_millis(args.heartbeat_timeout_ms),
        Duration::from_millis(args.poll_ms.max(1)),
    );
    if let Some(addr) = args.driver.strip_prefix("tcp:") {
        use sge_hal::link::{resolve, LinkConfig, LinkFace, LinkManipulator};
        let cfg = LinkConfig::new(
            resolve(addr)?,
            spec.actions().iter().map(|a| a.name.clone()),
        );
        let (arm, face) = (
            LinkManipulator::connect(cfg.clone())?,
            LinkFace::connect(cfg)?,
        );
        tracing::info!(controller = arm.controller_name(), %addr, "sge-motor running (sge-link)");
        let motor = Motor::new(&node, arm, face, heartbeat, args.source_id)?;
        run(motor, &inputs, &[], poll, &stop)?;
        return Ok(());
    }
    anyhow::ensure!(
        args.driver == "sim",
        "--driver {:?}: use sim or tcp:HOST:PORT",
        args.driver
    );
    let arm = SimManipulator::new(&node, spec.actions().iter().map(|a| a.name.clone()))?;
    let done = arm.done_subscriber();
    let motor = Motor::new(
        &node,
        arm,
        SimFace::new(args.expression_ms),
        Duration::from_millis(args.heartbeat_timeout_ms),
        args.source_id,
    )?;
    tracing::info!(actions = spec.actions().len(), "sge-motor running");
    run(
        motor,
        &inputs,
        &[done.listener()],
        Duration::from_millis(args.poll_ms.max(1)),
        &stop,
    )?;
    Ok(())
}
