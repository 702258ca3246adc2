//! What an experiment writes: the JSON summary (schema in `docs/experiment.md`)
//! and the data of the Markdown report, with the comparisons beyond the
//! paper (T_Song here; teacher styles and ablations from
//! [`sge_sim::comparisons`]).
//!
//! # Examples
//! ```
//! use sge_sim::experiment::{run_experiment, ExperimentSpec};
//! use sge_lab::results::measure_rows;
//! let spec = ExperimentSpec { sessions: 2, minutes: 2.0, ..ExperimentSpec::default() };
//! let out = run_experiment(&spec, |_| {}).unwrap();
//! let rows = measure_rows(&out);
//! assert_eq!(rows[0].name, "actions_to_first_goal");
//! ```

use serde::Serialize;

use sge_sim::comparisons::{mean_sd, Table};
use sge_sim::experiment::{ExperimentOutcome, ExperimentSpec, MeasureValues, SessionResult};
use sge_sim::stats::{summarize, EffectSize, Summary};
use sge_sim::sweep::{GeneralizationUse, SweepSummary, PAPER_CONTEXTS, PAPER_RATES};

use crate::report::{Curve, MeasureRow, ReportData};

/// The measures as report rows (sessions without a value left out).
pub fn measure_rows(out: &ExperimentOutcome) -> Vec<MeasureRow> {
    out.measures().iter().map(measure_row).collect()
}

/// One measure as a report row (sessions without a value left out).
pub fn measure_row(m: &MeasureValues) -> MeasureRow {
    let (s, g) = m.present();
    MeasureRow {
        name: m.def.name.clone(),
        title: m.def.title.clone(),
        self_values: s,
        guide_values: g,
        paper_self: m.def.paper.map_or(f64::NAN, |p| p.self_mean),
        paper_guide: m.def.paper.map_or(f64::NAN, |p| p.guide_mean),
        expect_self_greater: m.def.expect_self_greater,
        paper_d: m.def.paper.map(|p| p.d()),
    }
}

/// One measure in the JSON summary.
#[derive(Debug, Clone, Serialize)]
pub struct MeasureJson {
    /// Machine name (after the chosen goals).
    pub name: String,
    /// One of Table 2's six (counts toward "all six").
    pub scored: bool,
    /// The paper's argument's direction: SELF's mean is the greater.
    pub expect_self_greater: bool,
    /// SELF sessions with a value.
    pub self_n: usize,
    /// SELF mean.
    pub self_mean: f64,
    /// SELF sample standard deviation.
    pub self_sd: f64,
    /// GUIDE sessions with a value.
    pub guide_n: usize,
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
    /// Cohen's d in the paper's direction.
    pub d: Option<f64>,
    /// Its 95 % interval.
    pub d_ci: Option<(f64, f64)>,
    /// The paper's SELF mean.
    pub paper_self: Option<f64>,
    /// The paper's GUIDE mean.
    pub paper_guide: Option<f64>,
    /// The paper's d from its t(19).
    pub paper_d: Option<f64>,
    /// The means differ in the paper's direction.
    pub direction_ok: bool,
}

/// The JSON form of one measure's values.
pub fn measure_json(m: &MeasureValues) -> MeasureJson {
    let r = measure_row(m);
    let st = r.stats();
    MeasureJson {
        name: r.name.clone(),
        scored: m.def.scored,
        expect_self_greater: m.def.expect_self_greater,
        self_n: st.self_.n,
        self_mean: st.self_.mean,
        self_sd: st.self_.sd,
        guide_n: st.guide.n,
        guide_mean: st.guide.mean,
        guide_sd: st.guide.sd,
        t: st.test.map(|t| t.t),
        df: st.test.map(|t| t.df),
        p: st.p_one_sided,
        p_two_sided: st.test.map(|t| t.p_two_sided),
        d: st.d.map(|e| e.d),
        d_ci: st.d.map(|e| (e.lo, e.hi)),
        paper_self: m.def.paper.map(|p| p.self_mean),
        paper_guide: m.def.paper.map(|p| p.guide_mean),
        paper_d: m.def.paper.map(|p| p.d()),
        direction_ok: st.direction_ok,
    }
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
    /// Table 2's six measures, then the first goal's reachability.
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
    let measures = out.measures().iter().map(measure_json).collect();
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
        subjects: crate::report::Subjects::Simulated,
    }
}

// ------------------------------------------------------------ seed sweeps

fn fmt_opt(x: Option<f64>) -> String {
    x.filter(|v| v.is_finite())
        .map_or_else(|| "n/a".into(), |v| format!("{v:.2}"))
}

fn fmt_ci(e: Option<EffectSize>) -> String {
    e.map_or_else(
        || "n/a".into(),
        |e| format!("{:.2} [{:.2}, {:.2}]", e.d, e.lo, e.hi),
    )
}

/// The sweep's tables: passes and pooled effect sizes per measure, the
/// seeds one by one, the teacher's realized behaviour against the paper's
/// passages, and how much generalization happened.
pub fn sweep_tables(s: &SweepSummary) -> Vec<Table> {
    let pooled = pooled_table(s);
    let per_seed = per_seed_table(s);
    let teacher = teacher_table(s);
    let generalization = generalization_table(s);
    vec![pooled, per_seed, teacher, generalization]
}

/// The sweep's first table: per measure, the seeds passing and the pooled
/// means and effect sizes against the paper's; then all six together.
fn pooled_table(s: &SweepSummary) -> Table {
    let n = s.seeds.len();
    let mut rows: Vec<Vec<String>> = s
        .pooled
        .iter()
        .map(|r| {
            let c = &r.check;
            let mean = |x: &Summary, missing: usize| {
                let mut t = format!("{:.2}", x.mean);
                if missing > 0 {
                    t.push_str(&format!(" ({missing} none)"));
                }
                t
            };
            vec![
                format!(
                    "{}{}",
                    r.def.name,
                    if r.def.scored { "" } else { " (not scored)" }
                ),
                if r.def.expect_self_greater {
                    "SELF > GUIDE"
                } else {
                    "GUIDE > SELF"
                }
                .into(),
                format!("{}/{n}", r.seeds_passing),
                mean(&c.self_, c.missing.0),
                mean(&c.guide, c.missing.1),
                r.def.paper.map_or("n/a".into(), |p| {
                    format!("{} / {}", p.self_mean, p.guide_mean)
                }),
                fmt_ci(c.d),
                fmt_ci(r.paper_d_ci),
                fmt_opt(r.d_ratio),
                r.mean_ratios
                    .map_or("n/a".into(), |(a, b)| format!("{a:.2} / {b:.2}")),
            ]
        })
        .collect();
    rows.push(vec![
        "**all six**".into(),
        String::new(),
        format!(
            "{}/{n} (worst 12 in a row: {})",
            s.all_pass, s.worst_window_12
        ),
    ]);
    Table {
        title: format!("Seed sweep: {n} seeds × {} sessions per condition", s.sessions),
        header: [
            "measure",
            "hypothesis",
            "seeds passing (one-sided p < .05)",
            "pooled SELF",
            "pooled GUIDE",
            "paper SELF / GUIDE",
            "pooled d [95% CI]",
            "paper d [95% CI]",
            "d / paper d",
            "mean / paper (SELF / GUIDE)",
        ]
        .map(String::from)
        .to_vec(),
        rows,
        note: Some("Pooled: all sessions of all seeds as one sample per condition. d is Cohen's d with the pooled sd, positive in the hypothesis's direction; the paper's d = |t(19)|·sqrt(1/10 + 1/9). \"none\": sessions without a value (a set reaching no suite state has no post-evaluation action count).".into()),
    }
}

/// The sweep's per-seed table: each measure's one-sided p.
fn per_seed_table(s: &SweepSummary) -> Table {
    let mut header = vec!["seed".to_string()];
    header.extend(s.pooled.iter().map(|r| r.def.name.clone()));
    header.push("all six".into());
    Table {
        title: "Per seed: one-sided p (`*` = passes)".into(),
        header,
        rows: s
            .seeds
            .iter()
            .map(|r| {
                let mut row = vec![r.seed.to_string()];
                row.extend(r.checks.iter().map(|c| match c.p {
                    Some(p) if c.pass => format!("{p:.3} *"),
                    Some(p) if !c.direction_ok => format!("{p:.3} (reversed)"),
                    Some(p) => format!("{p:.3}"),
                    None => "n/a".into(),
                }));
                row.push(if r.all_pass { "yes" } else { "no" }.into());
                row
            })
            .collect(),
        note: None,
    }
}

/// The sweep's teacher table: the simulated teacher's realized behaviour
/// against the paper's passages and Tables 3–4.
fn teacher_table(s: &SweepSummary) -> Table {
    let t = &s.teacher;
    let kinds = [
        "suggestions",
        "labels",
        "tests",
        "positive feedback",
        "negative feedback",
    ];
    let mut trows = vec![
        vec![
            format!(
                "GUIDE sessions entering {} before {}",
                s.goals[0], s.goals[1]
            ),
            format!("{}/{}", t.first_goal_first.0, t.first_goal_first.1),
            "\"Everyone taught the TBlue task first\" (9/9)".into(),
        ],
        vec![
            format!(
                "actions from first {} to first {} (GUIDE)",
                s.goals[0], s.goals[1]
            ),
            format!("{:.1} (n={})", t.gap[0].0, t.gap[0].1),
            "\"an average of 9 actions between first encountering the TBlue and TOpen goals\""
                .into(),
        ],
        vec![
            format!(
                "actions from first {} to first {} (SELF)",
                s.goals[0], s.goals[1]
            ),
            format!("{:.1} (n={})", t.gap[1].0, t.gap[1].1),
            "not reported".into(),
        ],
    ];
    for (k, (r, p)) in kinds.iter().zip(t.rates.iter().zip(PAPER_RATES)) {
        trows.push(vec![
            format!("{k} per action"),
            format!("{r:.2}"),
            format!("{p:.2} (Table 3)"),
        ]);
    }
    for (k, (c, p)) in kinds.iter().zip(t.contexts.iter().zip(PAPER_CONTEXTS)) {
        trows.push(vec![
            format!("{k}: eye contact / expression / during"),
            format!("{:.2} / {:.2} / {:.2}", c[0], c[1], c[2]),
            format!("{:.2} / {:.2} / {:.2} (Table 4)", p[0], p[1], p[2]),
        ]);
    }
    for (g, r) in &t.rounds {
        trows.push(vec![
            format!("times {g} was taken up per session (re-teaching)"),
            format!("{r:.1}"),
            "not reported (§5.2 describes no order beyond TBlue first)".into(),
        ]);
    }
    Table {
        title: "The simulated teacher against the paper (§5.1, §5.2, Tables 3–4)".into(),
        header: ["quantity", "simulated (all GUIDE sessions)", "paper"].map(String::from).to_vec(),
        rows: trows,
        note: Some("Contexts are shares of the utterances of each kind; Table 4's rows sum above 1 because an utterance could be coded in more than one context.".into()),
    }
}

/// The sweep's generalization table: generalizations and table nudges per
/// session, per condition.
fn generalization_table(s: &SweepSummary) -> Table {
    let gen = |name: &str, g: &GeneralizationUse| {
        vec![
            name.into(),
            format!("{:.2}", g.per_session),
            format!("{}/{}", g.sessions_with, g.sessions),
            format!("{:.2}", g.nudges_per_session),
        ]
    };
    Table {
        title: "Generalization (R6) in the sessions".into(),
        header: ["condition", "generalizations per session", "sessions with one", "table nudges per session"]
            .map(String::from)
            .to_vec(),
        rows: vec![gen("SELF", &s.generalization[0]), gen("GUIDE", &s.generalization[1])],
        note: Some("In this box two goals with the same expectation can differ only in the objects' location (every other criterion percept is constant), so a generalization needs the box to have moved between two task creations.".into()),
    }
}

/// The JSON summary of a seed sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepJson {
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Sessions per condition per seed.
    pub sessions: usize,
    /// Minutes per session.
    pub minutes: f64,
    /// Seconds per robot action (learner and teacher).
    pub action_seconds: f64,
    /// Where sessions start.
    pub initial: String,
    /// Chance per action of a table nudge.
    pub nudge_probability: f64,
    /// The GUIDE teacher's style.
    pub teacher: String,
    /// The box.
    pub box_name: String,
    /// Per seed, pooled, teacher, generalization.
    pub summary: SweepSummary,
    /// The calibration sweep, if run.
    pub calibration: Option<Table>,
    /// Wall-clock seconds.
    pub elapsed_s: f64,
}

/// Builds the sweep's JSON summary.
pub fn sweep_json(
    base: &ExperimentSpec,
    seeds: &[u64],
    summary: SweepSummary,
    calibration: Option<Table>,
    elapsed_s: f64,
) -> SweepJson {
    SweepJson {
        seeds: seeds.to_vec(),
        sessions: base.sessions,
        minutes: base.minutes,
        action_seconds: base.learner.action_seconds,
        initial: format!("{:?}", base.initial),
        nudge_probability: base.nudge.probability,
        teacher: base.teacher.name().into(),
        box_name: base.spec.name().into(),
        summary,
        calibration,
        elapsed_s,
    }
}

/// The report's data for a sweep: Table 2 over the pooled sessions, the
/// curves of all sessions, then `tables`.
pub fn sweep_report_data(
    base: &ExperimentSpec,
    runs: &[(u64, ExperimentOutcome)],
    tables: Vec<Table>,
    notes: Vec<String>,
) -> ReportData {
    let all = ExperimentOutcome::pooled(runs.iter().map(|(_, o)| o));
    let mut spec = base.clone();
    spec.sessions = all.self_results.len();
    let mut data = report_data(&spec, &all, tables, notes);
    data.title = format!(
        "Socially Guided Exploration: SELF vs GUIDE over seeds {}",
        runs.iter()
            .map(|(s, _)| s.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    data
}
