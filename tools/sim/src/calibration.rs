//! The calibration choices the paper does not state, each swept: seconds
//! per robot action, where sessions start, table nudges. Every variant runs
//! the same seeds as the experiment and reports how many pass
//! (`sge experiment --report`).
//!
//! # Examples
//! ```
//! use sge_sim::calibration::{calibration_table, variants};
//! use sge_sim::experiment::ExperimentSpec;
//! let base = ExperimentSpec { sessions: 2, minutes: 2.0, ..ExperimentSpec::default() };
//! assert!(variants(&base).len() >= 6);
//! let t = calibration_table(&base, &[1], &|| {}).unwrap();
//! assert_eq!(t.rows.len(), variants(&base).len());
//! ```

use crate::comparisons::Table;
use crate::experiment::{ExperimentError, ExperimentSpec};
use crate::session::{InitialState, Nudge};
use crate::sweep::{run_sweep, summarize_sweep};

/// One calibration variant: a name and the experiment it runs.
pub struct Variant {
    /// What changes.
    pub name: String,
    /// The experiment.
    pub spec: ExperimentSpec,
}

/// The variants: the experiment as configured first, then seconds per
/// action 3, 10, 20 and 30 (learner and teacher share the clock), sessions
/// starting in the box's initial state or a random non-goal state, and
/// table nudges on or off. Variants equal to the experiment are left out.
pub fn variants(base: &ExperimentSpec) -> Vec<Variant> {
    let mut out = vec![Variant {
        name: "as configured".into(),
        spec: base.clone(),
    }];
    for s in [3.0, 10.0, 20.0, 30.0] {
        let mut v = base.clone();
        v.learner.action_seconds = s;
        out.push(Variant {
            name: format!("{s} s per action"),
            spec: v,
        });
    }
    for init in [InitialState::BoxDefault, InitialState::RandomNonGoal] {
        out.push(Variant {
            name: format!("start: {init:?}"),
            spec: ExperimentSpec {
                initial: init,
                ..base.clone()
            },
        });
    }
    for (name, nudge) in [
        (
            "nudges off",
            Nudge {
                probability: 0.0,
                ..Nudge::default()
            },
        ),
        ("nudges 0.006 per action", Nudge::default()),
    ] {
        out.push(Variant {
            name: name.into(),
            spec: ExperimentSpec {
                nudge,
                ..base.clone()
            },
        });
    }
    let mut kept: Vec<Variant> = Vec::new();
    for v in out {
        let same = base.learner == v.spec.learner
            && base.initial == v.spec.initial
            && base.nudge == v.spec.nudge;
        if kept.is_empty() || !same {
            kept.push(v);
        }
    }
    kept
}

/// Runs every [`variants`] over `seeds` and tabulates the seeds passing all
/// six and each measure.
pub fn calibration_table(
    base: &ExperimentSpec,
    seeds: &[u64],
    tick: &(dyn Fn() + Sync),
) -> Result<Table, ExperimentError> {
    let mut rows = Vec::new();
    let mut header = vec!["variant".to_string(), "all six".to_string()];
    for v in variants(base) {
        let runs = run_sweep(&v.spec, seeds, tick)?;
        let s = summarize_sweep(&v.spec, &runs);
        if header.len() == 2 {
            header.extend(
                s.pooled
                    .iter()
                    .filter(|r| r.def.scored)
                    .map(|r| r.def.name.clone()),
            );
        }
        let mut row = vec![v.name, format!("{}/{}", s.all_pass, seeds.len())];
        row.extend(s.pooled.iter().filter(|r| r.def.scored).map(|r| {
            format!(
                "{}/{} (d {})",
                r.seeds_passing,
                seeds.len(),
                r.check.d.map_or("n/a".into(), |e| format!("{:.2}", e.d))
            )
        }));
        rows.push(row);
    }
    Ok(Table {
        title: format!(
            "Calibration sweep: seeds passing per variant ({} seeds × {} sessions per condition)",
            seeds.len(),
            base.sessions
        ),
        header,
        rows,
        note: Some("Each variant changes one choice of the experiment as configured; d is the pooled Cohen's d in the paper's direction.".into()),
    })
}
