//! `sge-camera`: frames → `sge/camera/frame` + LED detections (see the library docs).

#![forbid(unsafe_code)]

use clap::Parser;
use sge_camera::CameraArgs;

fn main() -> std::process::ExitCode {
    sge_ipc::init_tracing("sge-camera");
    sge_ipc::exit_code("sge-camera", try_main())
}

fn try_main() -> anyhow::Result<()> {
    let args = CameraArgs::parse();
    sge_camera::run(&args, &sge_ipc::Stop::new())?;
    Ok(())
}
