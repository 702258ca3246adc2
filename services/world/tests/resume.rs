//! Defect 7: a restarted world resumes the box from its state file, not
//! from the initial state.

use clap::Parser;
use sge_ipc::TestPrefix;
use sge_world::{WorldArgs, WorldService};

#[test]
fn a_world_started_with_a_state_file_resumes_that_state() -> Result<(), Box<dyn std::error::Error>>
{
    let t = TestPrefix::new();
    let dir = std::env::temp_dir().join(format!("sge-world-resume-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let state = dir.join("world.state");
    std::fs::write(&state, "light=red\nswitch=left\n")?;
    let args = WorldArgs::parse_from([
        "sge-world",
        "--prefix",
        t.prefix().as_str(),
        "--camera-period-ms",
        "0",
        "--vicon-period-ms",
        "0",
        "--state",
        state.to_str().ok_or("path")?,
    ]);
    let w = WorldService::new(&args)?;
    assert_eq!(w.world().puzzle().value("light"), Some("red"));
    assert_eq!(w.world().puzzle().value("switch"), Some("left"));
    drop(w);
    // A damaged file: the initial state, not a crash.
    std::fs::write(&state, "light=ultraviolet\n")?;
    let w = WorldService::new(&args)?;
    assert_eq!(w.world().puzzle().value("light"), Some("white"));
    drop(w);
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
