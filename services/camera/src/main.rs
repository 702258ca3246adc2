//! `sge-camera`: frames → `sge/camera/frame` + LED detections (see the library docs).

use clap::Parser;
use sge_camera::CameraArgs;

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let args = CameraArgs::parse();
    sge_camera::run(&args, &|| false)?;
    Ok(())
}
