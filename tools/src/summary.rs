//! What an experiment writes: the JSON summary (schema in `docs/experiment.md`)
//! and the data of the Markdown report, with the comparisons beyond the
//! paper (teacher styles, T_Song, ablations).
//!
//! # Examples
//! ```
//! use sge_tools::experiment::{run_experiment, ExperimentSpec};
//! use sge_tools::summary::measure_rows;
//! let spec = ExperimentSpec { sessions: 2, minutes: 2.0, ..ExperimentSpec::default() };
//! let out = run_experiment(&spec, |_| {}).unwrap();
//! let rows = measure_rows(&out);
//! assert_eq!(rows[0].name, "actions_to_first_goal");
//! ```

use serde::Serialize;

use crate::experiment::{ExperimentOutcome, ExperimentSpec, SessionResult};
use crate::report::{Curve, MeasureRow, ReportData, Table};
use crate::stats::summarize;

/// The six measures as report rows.
pub fn measure_rows(out: &ExperimentOutcome) -> Vec<MeasureRow> {
    out.measures()
        .into_iter()
        .map(|(name, title, s, g, ps, pg, dir)| MeasureRow {
            name: name.into(),
            title: title.into(),
            self_values: s,
            guide_values: g,
            paper_self: ps,
            paper_guide: pg,
            expect_self_greater: dir,
        })
        .collect()
}

/// One measure in the JSON summary.
#[derive(Debug, Clone, Serialize)]
pub struct MeasureJson {
    /// Machine name.
    pub name: String,
    /// SELF mean.
    pub self_mean: f64,
    /// SELF sample standard deviation.
    pub self_sd: f64,
    /// GUIDE mean.
    pub guide_mean: f64,
    /// GUIDE sample standard deviation.
    pub guide_sd: f64,
    /// Welch's t (SELF − GUIDE).
    pub t: Option<f64>,
    /// Welch–Satterthwaite degrees of freedom.
    pub df: Option<f64>,
    /// One-sided p in the paper's direction.
    pub p: Option<f64>,
    /// Two-sided p.
    pub p_two_sided: Option<f64>,
    /// The paper's SELF mean.
    pub paper_self: f64,
    /// The paper's GUIDE mean.
    pub paper_guide: f64,
    /// The means differ in the paper's direction.
    pub direction_ok: bool,
}

/// The JSON summary of an experiment.
#[derive(Debug, Clone, Serialize)]
pub struct ExperimentJson {
    /// Sessions per condition.
    pub sessions: usize,
    /// The seed.
    pub seed: u64,
    /// Minutes per session.
    pub minutes: f64,
    /// The GUIDE teacher's style.
    pub teacher: String,
    /// The box.
    pub box_name: String,
    /// The goals (first two: the measures' T_Blue and T_Open).
    pub goals: Vec<String>,
    /// The six measures of Table 2.
    pub measures: Vec<MeasureJson>,
    /// The GUIDE teacher's utterances per robot action: suggestion, label, test, positive, negative.
    pub teacher_rates: [f64; 5],
    /// Wall-clock seconds of the run.
    pub elapsed_s: f64,
    /// Every session's results.
    pub session_results: Vec<SessionResult>,
}

/// Builds the JSON summary.
pub fn to_json(spec: &ExperimentSpec, out: &ExperimentOutcome, elapsed_s: f64) -> ExperimentJson {
    let measures = measure_rows(out)
        .into_iter()
        .map(|r| {
            let st = r.stats();
            MeasureJson {
                name: r.name.clone(),
                self_mean: st.self_.mean,
                self_sd: st.self_.sd,
                guide_mean: st.guide.mean,
                guide_sd: st.guide.sd,
                t: st.test.map(|t| t.t),
                df: st.test.map(|t| t.df),
                p: st.p_one_sided,
                p_two_sided: st.test.map(|t| t.p_two_sided),
                paper_self: r.paper_self,
                paper_guide: r.paper_guide,
                direction_ok: st.direction_ok,
            }
        })
        .collect();
    ExperimentJson {
        sessions: spec.sessions,
        seed: spec.seed,
        minutes: spec.minutes,
        teacher: spec.teacher.name().into(),
        box_name: spec.spec.name().into(),
        goals: spec.goals.clone(),
        measures,
        teacher_rates: teacher_rates(&out.guide_results),
        elapsed_s,
        session_results: out
            .self_results
            .iter()
            .chain(&out.guide_results)
            .cloned()
            .collect(),
    }
}

/// Mean utterances per robot action over GUIDE sessions.
pub fn teacher_rates(guide: &[SessionResult]) -> [f64; 5] {
    let mut r = [0.0; 5];
    let n = guide
        .iter()
        .filter(|s| s.teacher_rates.is_some())
        .count()
        .max(1) as f64;
    for s in guide {
        if let Some(t) = s.teacher_rates {
            for (a, b) in r.iter_mut().zip(t) {
                *a += b / n;
            }
        }
    }
    r
}

fn curve(label: &str, results: &[SessionResult], f: impl Fn(&SessionResult) -> &Vec<f64>) -> Curve {
    let len = results.iter().map(|r| f(r).len()).min().unwrap_or(0);
    let mut c = Curve {
        label: label.into(),
        minutes: Vec::new(),
        mean: Vec::new(),
        sd: Vec::new(),
    };
    for m in 0..len {
        let v: Vec<f64> = results.iter().map(|r| f(r)[m]).collect();
        let s = summarize(&v);
        c.minutes.push((m + 1) as f64);
        c.mean.push(s.mean);
        c.sd.push(s.sd);
    }
    c
}

fn mean_sd(v: &[f64]) -> String {
    let s = summarize(v);
    format!("{:.2} ({:.2})", s.mean, s.sd)
}

/// A row of a comparison table for one condition's sessions.
pub fn condition_row(name: &str, r: &[SessionResult], goals: &[String]) -> Vec<String> {
    let col = |i: usize| mean_sd(&r.iter().map(|s| s.measures[i]).collect::<Vec<_>>());
    let reach = |g: &str| {
        mean_sd(
            &r.iter()
                .map(|s| {
                    s.trials.iter().find(|(n, _)| n == g).map_or(0.0, |(_, t)| {
                        t.iter().filter(|t| t.actions.is_some()).count() as f64
                    })
                })
                .collect::<Vec<_>>(),
        )
    };
    let ga = goals.first().map(String::as_str).unwrap_or("");
    vec![
        name.into(),
        col(0),
        col(1),
        col(2),
        col(3),
        reach(ga),
        col(4),
        col(5),
    ]
}

/// The header matching [`condition_row`].
pub fn condition_header() -> Vec<String> {
    [
        "run",
        "actions to first goal",
        "task set",
        "tasks T_Blue",
        "tasks T_Open",
        "suite states reaching T_Blue",
        "suite states reaching T_Open",
        "actions to T_Blue (post)",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// The report's data: the main table and charts, plus extra tables.
pub fn report_data(
    spec: &ExperimentSpec,
    out: &ExperimentOutcome,
    tables: Vec<Table>,
    notes: Vec<String>,
) -> ReportData {
    let rates = teacher_rates(&out.guide_results);
    let mut tables = tables;
    tables.insert(
        0,
        Table {
            title: "The simulated teacher's scaffolding per robot action (paper: Table 3)".into(),
            header: vec!["kind".into(), "this run".into(), "paper".into()],
            rows: ["suggestions", "labels", "tests", "positive feedback", "negative feedback"]
                .iter()
                .zip(rates)
                .zip([0.85, 0.36, 0.17, 0.31, 0.11])
                .map(|((k, r), p)| vec![k.to_string(), format!("{r:.2}"), format!("{p:.2}")])
                .collect(),
            note: Some("Rates follow from token buckets filled at the paper's rates; an utterance is made only when there is something to say.".into()),
        },
    );
    if let Some(song) = spec.goals.get(2) {
        let row = |name: &str, r: &[SessionResult]| {
            let related = mean_sd(
                &r.iter()
                    .map(|s| {
                        s.related
                            .iter()
                            .find(|(g, _)| g == song)
                            .map_or(0.0, |x| x.1 as f64)
                    })
                    .collect::<Vec<_>>(),
            );
            let reach = mean_sd(
                &r.iter()
                    .map(|s| {
                        s.trials
                            .iter()
                            .find(|(g, _)| g == song)
                            .map_or(0.0, |(_, t)| {
                                t.iter().filter(|t| t.actions.is_some()).count() as f64
                            })
                    })
                    .collect::<Vec<_>>(),
            );
            let encountered = r
                .iter()
                .filter(|s| s.log.goal_entries.iter().any(|g| &g.goal == song))
                .count();
            vec![
                name.into(),
                related,
                reach,
                format!("{encountered}/{}", r.len()),
            ]
        };
        tables.push(Table {
            title: format!("T_Song ({song})"),
            header: vec!["condition".into(), "related tasks".into(), "suite states reaching it".into(), "sessions that heard it".into()],
            rows: vec![row("SELF", &out.self_results), row("GUIDE", &out.guide_results)],
            note: Some("The paper's teachers never taught T_Song; neither does the simulated teacher here.".into()),
        });
    }
    ReportData {
        title: "Socially Guided Exploration: SELF vs GUIDE".into(),
        sessions: spec.sessions,
        seed: spec.seed,
        minutes: spec.minutes,
        teacher: spec.teacher.name().into(),
        box_name: spec.spec.name().into(),
        measures: measure_rows(out),
        task_curves: vec![
            curve("SELF", &out.self_results, |r| &r.tasks_per_minute),
            curve("GUIDE", &out.guide_results, |r| &r.tasks_per_minute),
        ],
        goal_curves: vec![
            curve("SELF", &out.self_results, |r| &r.goals_per_minute),
            curve("GUIDE", &out.guide_results, |r| &r.goals_per_minute),
        ],
        tables,
        notes,
    }
}
