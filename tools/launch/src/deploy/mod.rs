//! On the robot's onboard PC (docs/deploy.md): the hardware graph
//! ([`ROBOT_GRAPH`], `sge run --graph robot`), the pre-run checklist
//! ([`doctor`], `sge doctor`), the systemd unit ([`install`],
//! `sge install-service`) and the real-time settings of a process
//! ([`rt`]).
//!
//! ```
//! use std::path::Path;
//! use sge_launch::deploy::load_graph;
//! // The shipped graphs by name; anything else is a file.
//! let robot = load_graph(Path::new("robot")).unwrap();
//! assert!(robot.processes.iter().all(|p| p.binary != "sge-world"));
//! assert!(load_graph(Path::new("no/such/graph.toml")).is_err());
//! ```

pub mod checks;
pub mod doctor;
pub mod install;
pub mod rt;

use std::path::Path;

use crate::graph::{Graph, GraphLoadError};
use crate::RunOptions;

/// The hardware graph shipped with `sge` (tools/graph/robot.toml): the real
/// Vicon, camera, microphone and robot controller; no simulator.
pub const ROBOT_GRAPH: &str = include_str!("../../graph/robot.toml");

/// Loads a graph: `robot` and `default` name the shipped graphs (unless a
/// file of that name exists in the current folder), anything else is a file.
///
/// # Errors
/// [`GraphLoadError`].
pub fn load_graph(path: &Path) -> Result<Graph, GraphLoadError> {
    if !path.exists() {
        match path.to_str() {
            Some("robot") => return Graph::parse(ROBOT_GRAPH),
            Some("default") => return Graph::default_graph(),
            _ => {}
        }
    }
    Graph::load(path)
}

/// Why `sge run` refuses to start a graph with real devices or real-time
/// settings.
#[derive(Debug, thiserror::Error)]
pub enum PreflightError {
    /// The checks could not be planned.
    #[error(transparent)]
    Plan(#[from] doctor::PlanError),
    /// Required checks failed: each with its detail and fix, one per line.
    #[error("{0}")]
    Failed(String),
}

/// What `sge run` checks before it starts: for a graph with real devices or
/// real-time settings, the doctor's required checks. `Err` names every
/// failed check with its fix.
///
/// # Errors
/// [`PreflightError`].
pub fn preflight_for_run(opts: &RunOptions) -> Result<(), PreflightError> {
    let wants_rt = opts
        .graph
        .processes_for(opts.condition)
        .any(|p| p.realtime.is_set());
    let checkpoint = opts
        .checkpoint
        .clone()
        .or_else(|| opts.run_dir.as_ref().map(|d| d.join("checkpoint.bin")));
    let dopts = doctor::DoctorOptions::for_run(opts.condition, opts.prefix.clone(), checkpoint);
    if !wants_rt && !doctor::declares_devices(&opts.graph, &dopts)? {
        return Ok(());
    }
    let report = doctor::examine(&opts.graph, &dopts)?;
    if report.ok() {
        return Ok(());
    }
    let mut out = String::from("the graph's required checks failed (`sge doctor` shows all):\n");
    for c in report.blocking() {
        out += &format!("  {}: {}\n", c.name, c.detail);
        if let Some(f) = &c.fix {
            out += &format!("    fix: {f}\n");
        }
    }
    Err(PreflightError::Failed(out.trim_end().to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::{Condition, Vars};

    const RT_GRAPH: &str = r#"
        [[process]]
        name = "core"
        binary = "sge-core"
        env = { RUST_LOG = "debug" }
        cpu_affinity = [0, 1]
        sched_fifo_priority = 40
        mlockall = true
        [[process]]
        name = "plain"
        binary = "sge-x"
    "#;

    #[test]
    fn the_graph_carries_realtime_settings_into_the_environment() {
        let g = Graph::parse(RT_GRAPH).unwrap();
        let core = &g.processes[0];
        assert_eq!(core.realtime.cpu_affinity, Some(vec![0, 1]));
        assert_eq!(core.realtime.sched_fifo_priority, Some(40));
        assert!(core.realtime.mlockall);
        assert!(!g.processes[1].realtime.is_set());
        let vars = Vars {
            prefix: "p_".into(),
            vicon_port: 1,
            checkpoint: "/c".into(),
            condition: Condition::Guide,
            run_dir: "/r".into(),
        };
        let env = core.expand_env(&vars).unwrap();
        for kv in [
            ("RUST_LOG", "debug"),
            (rt::ENV_CPU_AFFINITY, "0,1"),
            (rt::ENV_SCHED_FIFO, "40"),
            (rt::ENV_MLOCKALL, "1"),
        ] {
            assert!(
                env.contains(&(kv.0.into(), kv.1.into())),
                "{kv:?} in {env:?}"
            );
        }
        assert!(g.processes[1].expand_env(&vars).unwrap().is_empty());
    }

    #[test]
    fn out_of_range_realtime_settings_are_rejected_when_the_graph_loads() {
        for bad in [
            "sched_fifo_priority = 0",
            "sched_fifo_priority = 100",
            "cpu_affinity = []",
            "cpu_affinity = [4096]",
        ] {
            let text = format!("[[process]]\nname = \"a\"\nbinary = \"x\"\n{bad}\n");
            let e = Graph::parse(&text).unwrap_err();
            assert!(
                matches!(e, GraphLoadError::BadRealtime { .. }),
                "{bad}: {e}"
            );
            assert!(e.to_string().contains("\"a\""), "{e}");
        }
        assert!(Graph::parse("[[process]]\nname=\"a\"\nbinary=\"x\"\nmlockall=\"yes\"").is_err());
    }

    #[test]
    fn the_robot_graph_has_no_simulator_and_passes_the_topology_check() {
        let g = Graph::parse(ROBOT_GRAPH).unwrap();
        for c in [Condition::SelfLearning, Condition::Guide] {
            let report = crate::check::check(&g);
            assert!(report.is_ok(), "{report}");
            assert!(g
                .processes_for(c)
                .all(|p| p.binary != "sge-world" && p.binary != "sge-teacher"));
        }
        let core = g.processes.iter().find(|p| p.name == "core").unwrap();
        assert!(core.realtime.is_set());
    }
}
