//! `sge-teacher`: the simulated teacher as a process (see the library docs).

#![forbid(unsafe_code)]

use clap::Parser;
use sge_teacher::TeacherArgs;

fn main() -> anyhow::Result<()> {
    sge_ipc::init_tracing("sge-teacher");
    let args = TeacherArgs::parse();
    sge_teacher::run(&args, &sge_ipc::Stop::new())?;
    Ok(())
}
