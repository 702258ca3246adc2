//! `sge-teacher`: the simulated teacher as a process (see the library docs).

#![forbid(unsafe_code)]

use clap::Parser;
use sge_teacher::TeacherArgs;

fn main() -> std::process::ExitCode {
    sge_ipc::init_tracing("sge-teacher");
    sge_ipc::exit_code("sge-teacher", try_main())
}

fn try_main() -> anyhow::Result<()> {
    let args = TeacherArgs::parse();
    sge_teacher::run(&args, &sge_ipc::Stop::new())?;
    Ok(())
}
