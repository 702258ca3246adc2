//! `sge-vicon`: Vicon UDP object stream → `sge/mocap/frame` (see the library docs).

#![forbid(unsafe_code)]

use clap::Parser;
use sge_vicon::{ViconArgs, ViconService};

fn main() -> std::process::ExitCode {
    sge_ipc::init_tracing("sge-vicon");
    sge_ipc::exit_code("sge-vicon", try_main())
}

fn try_main() -> anyhow::Result<()> {
    let args = ViconArgs::parse();
    let service = ViconService::new(&args)?;
    service.run(&sge_ipc::Stop::new())?;
    Ok(())
}
