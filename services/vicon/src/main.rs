//! `sge-vicon`: Vicon UDP object stream → `sge/mocap/frame` (see the library docs).

use clap::Parser;
use sge_vicon::{ViconArgs, ViconService};

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let args = ViconArgs::parse();
    let service = ViconService::new(&args)?;
    service.run(&|| false)?;
    Ok(())
}
