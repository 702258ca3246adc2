//! `sge-teacher`: the simulated teacher as a process (see the library docs).

use clap::Parser;
use sge_teacher::TeacherArgs;

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let args = TeacherArgs::parse();
    sge_teacher::run(&args, &|| false)?;
    Ok(())
}
