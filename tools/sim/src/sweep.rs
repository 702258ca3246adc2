//! A seed sweep: the experiment once per seed, every session of every seed
//! in one parallel pool, with per-seed passes and pooled effect sizes next to
//! the paper's (issue: "Table 2 for every seed").
//!
//! A measure **passes** for a seed when its means differ in the paper's
//! direction with a one-sided Welch p < .05. **Pooled** statistics treat the
//! sessions of all seeds as one sample per condition (the seeds are
//! independent draws). The paper's d is recovered from its t(19):
//! `d = |t| · sqrt(1/10 + 1/9)` ([`PaperValue::d`]).
//!
//! # Examples
//! ```
//! use sge_sim::experiment::ExperimentSpec;
//! use sge_sim::sweep::{run_sweep, summarize_sweep};
//! let base = ExperimentSpec { sessions: 2, minutes: 2.0, ..ExperimentSpec::default() };
//! let runs = run_sweep(&base, &[1, 2], &|| {}).unwrap();
//! let s = summarize_sweep(&base, &runs);
//! assert_eq!(s.seeds.len(), 2);
//! assert_eq!(s.pooled[0].check.self_.n, 4);
//! ```

#[cfg(feature = "parallel")]
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::experiment::{
    measure_defs, run_one, suites, ExperimentError, ExperimentOutcome, ExperimentSpec, MeasureDef,
    MeasureValues, SessionResult,
};
use crate::stats::{cohen_d, summarize, welch_t, EffectSize, Summary};

/// One measure's comparison of SELF and GUIDE.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MeasureCheck {
    /// The measure's name.
    pub name: String,
    /// SELF values present.
    pub self_: Summary,
    /// GUIDE values present.
    pub guide: Summary,
    /// Sessions without a value (SELF, GUIDE).
    pub missing: (usize, usize),
    /// One-sided Welch p in the paper's direction.
    pub p: Option<f64>,
    /// The means differ in the paper's direction.
    pub direction_ok: bool,
    /// `direction_ok` and `p < .05`.
    pub pass: bool,
    /// Cohen's d, positive in the paper's direction, with its 95 % interval.
    pub d: Option<EffectSize>,
}

/// Compares one measure's values.
pub fn check(m: &MeasureValues) -> MeasureCheck {
    let (s, g) = m.present();
    let (self_, guide) = (summarize(&s), summarize(&g));
    let up = m.def.expect_self_greater;
    let p = welch_t(&s, &g).map(|t| t.p_one_sided(up));
    let direction_ok = if up {
        self_.mean > guide.mean
    } else {
        self_.mean < guide.mean
    };
    let d = cohen_d(&s, &g).map(|e| if up { e } else { e.flipped() });
    MeasureCheck {
        name: m.def.name.clone(),
        self_,
        guide,
        missing: m.missing(),
        p,
        direction_ok,
        pass: direction_ok && p.is_some_and(|p| p < 0.05),
        d,
    }
}

/// One seed's checks.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SeedRow {
    /// The seed.
    pub seed: u64,
    /// Every measure, in [`measure_defs`] order.
    pub checks: Vec<MeasureCheck>,
    /// Every scored measure passes.
    pub all_pass: bool,
}

/// A measure pooled over the sweep.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PooledRow {
    /// The measure.
    pub def: MeasureDef,
    /// The comparison over all sessions of all seeds.
    pub check: MeasureCheck,
    /// Seeds on which it passes.
    pub seeds_passing: usize,
    /// The paper's d (from its t(19)), if published.
    pub paper_d: Option<f64>,
    /// The paper's d's 95 % interval with n = 10 + 9.
    pub paper_d_ci: Option<EffectSize>,
    /// Pooled d over the paper's d.
    pub d_ratio: Option<f64>,
    /// Pooled SELF mean over the paper's, GUIDE likewise.
    pub mean_ratios: Option<(f64, f64)>,
}

/// How the simulated teacher behaved, against the paper's passages (§5.1, §5.2).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TeacherBehaviour {
    /// GUIDE sessions whose first entry into a measured goal was the first
    /// goal ("Everyone taught the TBlue task first"), of those that entered either.
    pub first_goal_first: (usize, usize),
    /// Mean actions between the first entry into the first goal and the first
    /// entry into the second (paper: "an average of 9 actions"), GUIDE then
    /// SELF, over the sessions that entered both (count beside).
    pub gap: [(f64, usize); 2],
    /// Utterances per robot action: suggestion, label, test, positive, negative (Table 3).
    pub rates: [f64; 5],
    /// Share of each kind said after eye contact, after an expression,
    /// during the action (Table 4).
    pub contexts: [[f64; 3]; 5],
    /// Mean times per session each curriculum goal was taken up.
    pub rounds: Vec<(String, f64)>,
}

/// The paper's Table 3 averages, in [`TeacherBehaviour::rates`] order.
pub const PAPER_RATES: [f64; 5] = [0.85, 0.36, 0.17, 0.31, 0.11];
/// The paper's Table 4 averages, in [`TeacherBehaviour::contexts`] order.
pub const PAPER_CONTEXTS: [[f64; 3]; 5] = [
    [0.892, 0.084, 0.075],
    [0.879, 0.051, 0.136],
    [0.971, 0.049, 0.000],
    [0.469, 0.050, 0.582],
    [0.538, 0.000, 0.631],
];

/// Generalization over a set of sessions.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct GeneralizationUse {
    /// Mean generalization events per session.
    pub per_session: f64,
    /// Sessions with at least one.
    pub sessions_with: usize,
    /// Mean table nudges per session.
    pub nudges_per_session: f64,
    /// Sessions.
    pub sessions: usize,
}

/// Counts generalizations and nudges in `r`.
pub fn generalization_use(r: &[SessionResult]) -> GeneralizationUse {
    let n = r.len().max(1) as f64;
    let gens = |s: &SessionResult| {
        s.log
            .tasks
            .iter()
            .filter(|t| t.kind == "generalized")
            .count()
    };
    GeneralizationUse {
        per_session: r.iter().map(gens).sum::<usize>() as f64 / n,
        sessions_with: r.iter().filter(|s| gens(s) > 0).count(),
        nudges_per_session: r.iter().map(|s| f64::from(s.log.nudges)).sum::<f64>() / n,
        sessions: r.len(),
    }
}

/// A sweep's summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepSummary {
    /// Sessions per condition per seed.
    pub sessions: usize,
    /// The measured goals.
    pub goals: Vec<String>,
    /// Per seed.
    pub seeds: Vec<SeedRow>,
    /// Pooled over seeds.
    pub pooled: Vec<PooledRow>,
    /// Seeds on which every scored measure passes.
    pub all_pass: usize,
    /// The fewest all-pass seeds in any window of 12 consecutive seeds of
    /// the sweep (the whole sweep when shorter).
    pub worst_window_12: usize,
    /// The teacher's realized behaviour (GUIDE sessions of every seed).
    pub teacher: TeacherBehaviour,
    /// Generalization in SELF and GUIDE.
    pub generalization: [GeneralizationUse; 2],
}

/// Runs the experiment `base` once per seed; every session of every seed
/// goes into one parallel pool; `tick` is called after each session.
pub fn run_sweep(
    base: &ExperimentSpec,
    seeds: &[u64],
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<(u64, ExperimentOutcome)>, ExperimentError> {
    let suites = suites(base)?;
    let jobs: Vec<(usize, bool, usize)> = (0..seeds.len())
        .flat_map(|k| {
            [false, true]
                .into_iter()
                .flat_map(move |g| (0..base.sessions).map(move |i| (k, g, i)))
        })
        .collect();
    let specs: Vec<ExperimentSpec> = seeds
        .iter()
        .map(|&seed| ExperimentSpec {
            seed,
            ..base.clone()
        })
        .collect();
    #[cfg(feature = "parallel")]
    let it = jobs.par_iter();
    #[cfg(not(feature = "parallel"))]
    let it = jobs.iter();
    let results: Vec<SessionResult> = it
        .map(|&(k, guided, i)| {
            let r = run_one(&specs[k], &suites, guided, base.teacher, i);
            tick();
            r
        })
        .collect::<Result<_, _>>()?;
    let mut out: Vec<(u64, ExperimentOutcome)> = seeds
        .iter()
        .map(|&s| {
            (
                s,
                ExperimentOutcome {
                    self_results: Vec::new(),
                    guide_results: Vec::new(),
                    suites: suites.clone(),
                },
            )
        })
        .collect();
    for ((k, guided, _), r) in jobs.into_iter().zip(results) {
        let o = &mut out[k].1;
        if guided {
            o.guide_results.push(r);
        } else {
            o.self_results.push(r);
        }
    }
    Ok(out)
}

fn teacher_behaviour(
    goals: &[String],
    self_: &[&SessionResult],
    guide: &[&SessionResult],
) -> TeacherBehaviour {
    let (a, b) = (&goals[0], &goals[1]);
    let first = |s: &SessionResult, g: &str| {
        s.log
            .goal_entries
            .iter()
            .find(|e| e.goal == g)
            .map(|e| e.actions)
    };
    let mut ff = (0, 0);
    for s in guide {
        match (first(s, a), first(s, b)) {
            (Some(x), Some(y)) => {
                ff.1 += 1;
                ff.0 += usize::from(x < y);
            }
            (Some(_), None) => ff = (ff.0 + 1, ff.1 + 1),
            (None, Some(_)) => ff.1 += 1,
            (None, None) => {}
        }
    }
    let gap = |r: &[&SessionResult]| {
        let v: Vec<f64> = r
            .iter()
            .filter_map(|s| Some(first(s, b)? as f64 - first(s, a)? as f64))
            .collect();
        (summarize(&v).mean, v.len())
    };
    let n = guide
        .iter()
        .filter(|s| s.teacher_rates.is_some())
        .count()
        .max(1) as f64;
    let mut rates = [0.0; 5];
    let mut counts = [[0u64; 3]; 5];
    let mut rounds: Vec<(String, f64)> = Vec::new();
    for s in guide {
        if let Some(t) = s.teacher_rates {
            for (x, y) in rates.iter_mut().zip(t) {
                *x += y / n;
            }
        }
        if let Some(c) = s.teacher_contexts {
            for (k, row) in c.iter().enumerate() {
                for (j, v) in row.iter().enumerate() {
                    counts[k][j] += u64::from(*v);
                }
            }
        }
        for (g, r) in s.teacher_rounds.iter().flatten() {
            match rounds.iter_mut().find(|(x, _)| x == g) {
                Some(e) => e.1 += f64::from(*r) / n,
                None => rounds.push((g.clone(), f64::from(*r) / n)),
            }
        }
    }
    let contexts = counts.map(|row| {
        let t = row.iter().sum::<u64>().max(1) as f64;
        row.map(|v| v as f64 / t)
    });
    TeacherBehaviour {
        first_goal_first: ff,
        gap: [gap(guide), gap(self_)],
        rates,
        contexts,
        rounds,
    }
}

/// The fewest of `flags` set in any window of `w` consecutive entries (all
/// of them when there are fewer than `w`).
pub fn worst_window(flags: &[bool], w: usize) -> usize {
    if flags.len() <= w {
        return flags.iter().filter(|f| **f).count();
    }
    flags
        .windows(w)
        .map(|x| x.iter().filter(|f| **f).count())
        .min()
        .unwrap_or(0)
}

/// Per-seed passes, pooled effect sizes and the teacher's realized behaviour.
pub fn summarize_sweep(base: &ExperimentSpec, runs: &[(u64, ExperimentOutcome)]) -> SweepSummary {
    let defs = measure_defs(&base.goals);
    let seeds: Vec<SeedRow> = runs
        .iter()
        .map(|(seed, o)| {
            let checks: Vec<MeasureCheck> = o.measures_for(&base.goals).iter().map(check).collect();
            let all_pass = defs.iter().zip(&checks).all(|(d, c)| !d.scored || c.pass);
            SeedRow {
                seed: *seed,
                checks,
                all_pass,
            }
        })
        .collect();
    let all = ExperimentOutcome::pooled(runs.iter().map(|(_, o)| o));
    let pooled = all
        .measures_for(&base.goals)
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let c = check(m);
            let paper_d = m.def.paper.map(|p| p.d());
            PooledRow {
                seeds_passing: seeds.iter().filter(|s| s.checks[i].pass).count(),
                paper_d,
                paper_d_ci: paper_d.map(|d| {
                    EffectSize::with_interval(
                        d,
                        crate::experiment::PAPER_N.0,
                        crate::experiment::PAPER_N.1,
                    )
                }),
                d_ratio: c.d.zip(paper_d).map(|(e, p)| e.d / p),
                mean_ratios: m
                    .def
                    .paper
                    .map(|p| (c.self_.mean / p.self_mean, c.guide.mean / p.guide_mean)),
                def: m.def.clone(),
                check: c,
            }
        })
        .collect();
    let flags: Vec<bool> = seeds.iter().map(|s| s.all_pass).collect();
    let sr: Vec<&SessionResult> = all.self_results.iter().collect();
    let gr: Vec<&SessionResult> = all.guide_results.iter().collect();
    SweepSummary {
        sessions: base.sessions,
        goals: base.goals.clone(),
        all_pass: flags.iter().filter(|f| **f).count(),
        worst_window_12: worst_window(&flags, 12),
        seeds,
        pooled,
        teacher: teacher_behaviour(&base.goals, &sr, &gr),
        generalization: [
            generalization_use(&all.self_results),
            generalization_use(&all.guide_results),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_worst_window_is_the_minimum_over_windows() {
        let f = [true, true, false, true, false, false, true];
        assert_eq!(worst_window(&f, 3), 1);
        assert_eq!(worst_window(&f, 10), 4);
        assert_eq!(worst_window(&[], 12), 0);
    }

    #[test]
    fn the_papers_d_comes_from_its_t() {
        let d: Vec<f64> = measure_defs(&["blue".into(), "open".into()])
            .iter()
            .filter_map(|m| m.paper.map(|p| (p.d() * 100.0).round() / 100.0))
            .collect();
        assert_eq!(d, [0.97, 3.3, 1.19, 0.84, 1.32, 1.01]);
    }

    #[test]
    fn a_sweep_is_the_experiments_of_its_seeds() {
        let base = ExperimentSpec {
            sessions: 2,
            minutes: 2.0,
            ..ExperimentSpec::default()
        };
        let runs = run_sweep(&base, &[3, 4], &|| {}).unwrap();
        for (seed, o) in &runs {
            let one = crate::experiment::run_experiment(
                &ExperimentSpec {
                    seed: *seed,
                    ..base.clone()
                },
                |_| {},
            )
            .unwrap();
            assert_eq!(
                serde_json::to_string(o).unwrap(),
                serde_json::to_string(&one).unwrap()
            );
        }
        let s = summarize_sweep(&base, &runs);
        assert_eq!(s.pooled[1].check.guide.n, 4);
        assert_eq!(s.pooled.len(), crate::experiment::N_MEASURES);
        assert_eq!(s.pooled[2].def.name, "tasks_for_blue");
    }
}
