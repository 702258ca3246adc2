//! `sge-core`: the command line of the core process (see the library docs).

#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use clap::Parser;
use sge_core::{run, CoreOptions, LoopOptions};
use sge_hal::puzzle_box::BoxSpec;
use sge_learner::LearnerConfig;
use sge_step::perception::Perception;

/// Belief maintenance + the SGE learner, one lock-free thread.
#[derive(Debug, Parser)]
#[command(name = "sge-core", version)]
struct Args {
    /// iceoryx2 prefix (default: env SGE_IOX2_PREFIX, else `sge_`).
    #[arg(long)]
    prefix: Option<String>,
    /// Puzzle box file (the robot's actions); default: the paper box.
    #[arg(long = "box")]
    box_file: Option<PathBuf>,
    /// Perception TOML; default: the shipped puzzle-box perception.
    #[arg(long)]
    perception: Option<PathBuf>,
    /// Learner configuration TOML; default: the paper's values.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Learner seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Task checkpoint, restored at start if present.
    #[arg(long, default_value = "./sge-core.ckpt")]
    checkpoint: PathBuf,
    /// Busy-poll instead of sleeping in a WaitSet.
    #[arg(long)]
    spin: bool,
    /// Learner tick, ms.
    #[arg(long, default_value_t = 33)]
    tick_ms: u64,
    /// Heartbeat period, ms.
    #[arg(long, default_value_t = 100)]
    heartbeat_ms: u64,
    /// Settle time after a completed action before it is learned, ms (the
    /// sensors' view of the result arrives on its own path).
    #[arg(long, default_value_t = 200)]
    settle_ms: u64,
    /// `source_id` of every published header.
    #[arg(long, default_value_t = 0)]
    source_id: u32,
}

fn main() -> std::process::ExitCode {
    sge_ipc::init_tracing("sge-core");
    sge_ipc::exit_code("sge-core", try_main())
}

fn try_main() -> anyhow::Result<()> {
    let args = Args::parse();
    let prefix = sge_ipc::Prefix::resolve(args.prefix.as_deref())?;
    let box_spec = match &args.box_file {
        Some(p) => BoxSpec::load(p).with_context(|| format!("loading box {}", p.display()))?,
        None => BoxSpec::paper(),
    };
    let perception = match &args.perception {
        Some(p) => Perception::load(p)?,
        None => Perception::puzzle_box()?,
    };
    let learner_config = match &args.config {
        Some(p) => LearnerConfig::load(p).with_context(|| format!("loading {}", p.display()))?,
        None => LearnerConfig::default(),
    };
    let cfg = prefix.config();
    match sge_ipc::remove_stale_nodes(&cfg) {
        Ok(c) if c.removed == 0 => {}
        Ok(c) => tracing::info!(removed = c.removed, "removed stale iceoryx2 nodes"),
        Err(e) => tracing::warn!(error = %e, "stale node cleanup failed"),
    }
    let node = sge_ipc::node("sge-core", &cfg)?;
    let opts = CoreOptions {
        box_spec,
        perception,
        learner_config,
        seed: args.seed,
        checkpoint: Some(args.checkpoint),
        checkpoint_retry: sge_core::core::RetryPolicy::default(),
        source_id: args.source_id,
        heartbeat_period: Duration::from_millis(args.heartbeat_ms.max(1)),
        settle: Duration::from_millis(args.settle_ms),
        // The trace (`sge replay --learner`) needs a record per step: not
        // when busy-polling.
        trace: !args.spin,
    };
    let loop_opts = LoopOptions {
        spin: args.spin,
        tick: Duration::from_millis(args.tick_ms.max(1)),
    };
    let stop = sge_ipc::Stop::new();
    let summary = run(&node, opts, loop_opts, &stop)?;
    if summary.checkpoint.is_some_and(|c| !c.final_on_disk) {
        // Exit code 3: the supervisor and the log say the last tasks are lost.
        anyhow::bail!("the final task set is not on disk (see the errors above)");
    }
    Ok(())
}
