//! `sge-vicon`: Vicon UDP object stream → `sge/mocap/frame` (see the library docs).

#![forbid(unsafe_code)]

use clap::Parser;
use sge_vicon::{ViconArgs, ViconService};

fn main() -> anyhow::Result<()> {
    sge_ipc::init_tracing("sge-vicon");
    let args = ViconArgs::parse();
    let service = ViconService::new(&args)?;
    service.run(&sge_ipc::Stop::new())?;
    Ok(())
}
