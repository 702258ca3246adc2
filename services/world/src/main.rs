//! `sge-world`: the simulated puzzle box and robot (see the library docs).

use clap::Parser;
use sge_world::{WorldArgs, WorldService};

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let args = WorldArgs::parse();
    let service = WorldService::new(&args)?;
    service.run(&|| false)?;
    Ok(())
}
