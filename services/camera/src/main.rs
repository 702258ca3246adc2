//! `sge-camera`: frames → `sge/camera/frame` + LED detections (see the library docs).

#![forbid(unsafe_code)]

use clap::Parser;
use sge_camera::CameraArgs;

fn main() -> anyhow::Result<()> {
    sge_ipc::init_tracing("sge-camera");
    let args = CameraArgs::parse();
    sge_camera::run(&args, &sge_ipc::Stop::new())?;
    Ok(())
}
