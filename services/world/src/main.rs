//! `sge-world`: the simulated puzzle box and robot (see the library docs).

#![forbid(unsafe_code)]

use clap::Parser;
use sge_world::{WorldArgs, WorldService};

fn main() -> std::process::ExitCode {
    sge_ipc::init_tracing("sge-world");
    sge_ipc::exit_code("sge-world", try_main())
}

fn try_main() -> anyhow::Result<()> {
    let args = WorldArgs::parse();
    let service = WorldService::new(&args)?;
    service.run(&sge_ipc::Stop::new())?;
    Ok(())
}
