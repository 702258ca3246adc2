//! Beyond the paper: the teacher styles and the ablations, each run with the
//! experiment's seeds, as tables of text cells (`sge experiment --report`).
//!
//! # Examples
//! ```
//! use sge_sim::comparisons::{condition_header, condition_row};
//! use sge_sim::experiment::{run_experiment, ExperimentSpec};
//! let spec = ExperimentSpec { sessions: 2, minutes: 2.0, ..ExperimentSpec::default() };
//! let out = run_experiment(&spec, |_| {}).unwrap();
//! let row = condition_row("SELF", &out.self_results, &spec.goals);
//! assert_eq!(row.len(), condition_header(&spec.goals).len());
//! assert_eq!(row[0], "SELF");
//! ```

use serde::{Deserialize, Serialize};
use sge_learner::LearnerConfig;

use crate::experiment::{run_condition, suites, ExperimentError, ExperimentSpec, SessionResult};
use crate::stats::summarize;
use sge_sim_teacher::TeacherStyle;

/// A comparison as a table of text cells (rendered as Markdown by the report).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table {
    /// Heading of the table.
    pub title: String,
    /// Column names.
    pub header: Vec<String>,
    /// Rows of cells; short rows are padded, long rows widen the header.
    pub rows: Vec<Vec<String>>,
    /// A paragraph printed under the table.
    pub note: Option<String>,
}

/// `mean (sd)` of the values, two decimals each; `no value` for none and
/// `2.00 (one value, no sd)` for one (no NaN, no made-up sd).
pub fn mean_sd(v: &[f64]) -> String {
    let s = summarize(v);
    match s.n {
        0 => "no value".into(),
        1 => format!("{:.2} (one value, no sd)", s.mean),
        _ => format!("{:.2} ({:.2})", s.mean, s.sd),
    }
}

/// A row of a comparison table for one condition's sessions: the measures
/// of [`crate::experiment::measure_defs`] in [`condition_header`]'s order.
/// A measure some sessions have no value for shows how many had one.
pub fn condition_row(name: &str, r: &[SessionResult], _goals: &[String]) -> Vec<String> {
    let col = |i: usize| {
        let v: Vec<f64> = r
            .iter()
            .filter_map(|s| s.measures.get(i).copied().flatten())
            .collect();
        if v.len() == r.len() || v.is_empty() {
            mean_sd(&v)
        } else {
            format!("{} n={}", mean_sd(&v), v.len())
        }
    };
    vec![
        name.into(),
        col(0),
        col(1),
        col(2),
        col(3),
        col(6),
        col(4),
        col(5),
    ]
}

/// The header matching [`condition_row`], named after the measured goals.
pub fn condition_header(goals: &[String]) -> Vec<String> {
    let a = goals.first().map_or("a", String::as_str);
    let b = goals.get(1).map_or("b", String::as_str);
    vec![
        "run".into(),
        "actions to first goal".into(),
        "task set".into(),
        format!("tasks {a}"),
        format!("tasks {b}"),
        format!("suite states reaching {a}"),
        format!("suite states reaching {b}"),
        format!("actions to {a} (post)"),
    ]
}

/// Mean over sessions of the actions to the first entry into goal `g`
/// (a session that never entered it counts its actions + 1).
fn mean_actions_to_first(r: &[SessionResult], g: &str) -> f64 {
    let v: Vec<f64> = r
        .iter()
        .map(|s| {
            s.log
                .goal_entries
                .iter()
                .find(|e| e.goal == g)
                .map_or(s.log.actions.len() as f64 + 1.0, |e| e.actions as f64)
        })
        .collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// One teacher style's verdict inputs: actions to the first of each of the
/// two measured goals, the task-set size, the suite states reached.
struct Verdict {
    style: &'static str,
    first_a: f64,
    first_b: f64,
    task_set: f64,
    reached: f64,
}

/// The sentence under the teacher-style table: the fastest style for each
/// goal, and the smallest accurate task set.
fn verdict(ex: &ExperimentSpec, verdicts: &[Verdict]) -> String {
    let fastest = |i: usize| {
        verdicts
            .iter()
            .min_by(|a, b| {
                if i == 0 {
                    a.first_a.total_cmp(&b.first_a)
                } else {
                    a.first_b.total_cmp(&b.first_b)
                }
            })
            .map_or("-", |v| v.style)
    };
    let best_reach = verdicts.iter().map(|v| v.reached).fold(0.0, f64::max);
    let accurate = verdicts
        .iter()
        .filter(|v| v.reached >= 0.9 * best_reach)
        .min_by(|a, b| a.task_set.total_cmp(&b.task_set))
        .map_or("-", |v| v.style);
    format!(
        "Fastest to teach {}: {}; fastest to teach {}: {}; smallest accurate task set (fewest tasks among the styles whose sets reach at least 90% of the best number of suite states for both goals): {}.",
        ex.goals[0],
        fastest(0),
        ex.goals[1],
        fastest(1),
        accurate
    )
}

/// The learner switches of the ablation table: a name and what it turns off.
type Ablation = (&'static str, fn(&mut LearnerConfig));

/// The ablations, the full system first.
const ABLATIONS: [Ablation; 4] = [
    ("full system", |_| {}),
    ("--no-generalization", |c| c.generalization_enabled = false),
    ("--no-novelty", |c| c.novelty_enabled = false),
    ("--no-social-boost", |c| c.social_boost = 0.0),
];

/// Beyond the paper: every teacher style (GUIDE), then every ablation in
/// both conditions, each run with the same seeds as the experiment `ex`.
///
/// Two tables: "Teacher styles" (with the actions to each measured goal's
/// first entry and a verdict) and "Ablations".
pub fn comparisons(ex: &ExperimentSpec) -> Result<Vec<Table>, ExperimentError> {
    let suites = suites(ex)?;
    let none = || {};
    let mut styles = Vec::new();
    let mut verdicts = Vec::new();
    for style in TeacherStyle::ALL {
        let r = run_condition(ex, &suites, true, style, &none)?;
        let mut row = condition_row(style.name(), &r, &ex.goals);
        let (fa, fb) = (
            mean_actions_to_first(&r, &ex.goals[0]),
            mean_actions_to_first(&r, &ex.goals[1]),
        );
        row.push(format!("{fa:.1}"));
        row.push(format!("{fb:.1}"));
        styles.push(row);
        let mean = |f: &dyn Fn(&SessionResult) -> f64| {
            r.iter().map(f).sum::<f64>() / r.len().max(1) as f64
        };
        let reached = |s: &SessionResult| {
            s.trials
                .iter()
                .take(2)
                .map(|(_, t)| t.iter().filter(|t| t.actions.is_some()).count() as f64)
                .sum::<f64>()
        };
        verdicts.push(Verdict {
            style: style.name(),
            first_a: fa,
            first_b: fb,
            task_set: mean(&|s| s.measures[1].unwrap_or(f64::NAN)),
            reached: mean(&reached),
        });
    }
    let mut header = condition_header(&ex.goals);
    header.push(format!("actions to first {}", ex.goals[0]));
    header.push(format!("actions to first {}", ex.goals[1]));
    let mut ablations = Vec::new();
    for (name, f) in ABLATIONS {
        let mut spec = ex.clone();
        f(&mut spec.learner);
        for guided in [false, true] {
            let r = run_condition(&spec, &suites, guided, ex.teacher, &none)?;
            ablations.push(condition_row(
                &format!("{name}, {}", if guided { "GUIDE" } else { "SELF" }),
                &r,
                &ex.goals,
            ));
        }
    }
    Ok(vec![
        Table {
            title: "Teacher styles (GUIDE), same learner seeds".into(),
            header,
            rows: styles,
            note: Some(verdict(ex, &verdicts)),
        },
        Table {
            title: "Ablations: what each mechanism contributes".into(),
            header: condition_header(&ex.goals),
            rows: ablations,
            note: Some("Each row runs the same seeds with one mechanism switched off.".into()),
        },
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> ExperimentSpec {
        ExperimentSpec {
            sessions: 2,
            minutes: 2.0,
            ..ExperimentSpec::default()
        }
    }

    #[test]
    fn the_comparisons_are_a_style_table_and_an_ablation_table() {
        let ex = small();
        let tables = comparisons(&ex).unwrap();
        assert_eq!(tables.len(), 2);
        let (styles, ablations) = (&tables[0], &tables[1]);
        assert_eq!(styles.rows.len(), TeacherStyle::ALL.len());
        assert_eq!(styles.header.len(), condition_header(&ex.goals).len() + 2);
        assert_eq!(styles.header.last().unwrap(), "actions to first open");
        for (row, style) in styles.rows.iter().zip(TeacherStyle::ALL) {
            assert_eq!(row[0], style.name());
            assert_eq!(row.len(), styles.header.len());
        }
        let note = styles.note.as_deref().unwrap();
        assert!(note.starts_with("Fastest to teach blue: "), "{note}");
        assert_eq!(ablations.rows.len(), 2 * ABLATIONS.len());
        assert_eq!(ablations.rows[0][0], "full system, SELF");
        assert_eq!(ablations.rows[7][0], "--no-social-boost, GUIDE");
        assert!(ablations
            .rows
            .iter()
            .all(|r| r.len() == condition_header(&ex.goals).len()));
    }

    #[test]
    fn the_comparisons_replay_from_the_seed_and_the_full_system_row_is_the_experiment() {
        let ex = small();
        assert_eq!(comparisons(&ex).unwrap(), comparisons(&ex).unwrap());
        let out = crate::experiment::run_experiment(&ex, |_| {}).unwrap();
        let tables = comparisons(&ex).unwrap();
        let mut want = condition_row("full system, SELF", &out.self_results, &ex.goals);
        assert_eq!(tables[1].rows[0], want);
        want = condition_row("paper", &out.guide_results, &ex.goals);
        assert_eq!(tables[0].rows[0][..want.len()], want[..]);
    }

    #[test]
    fn the_verdict_names_the_fastest_and_the_smallest_accurate_style() {
        let v = |style, first_a, first_b, task_set, reached| Verdict {
            style,
            first_a,
            first_b,
            task_set,
            reached,
        };
        let verdicts = [
            v("a", 3.0, 9.0, 5.0, 10.0),
            v("b", 4.0, 2.0, 4.0, 9.5),
            v("c", 5.0, 5.0, 1.0, 2.0),
        ];
        assert_eq!(
            verdict(&small(), &verdicts),
            "Fastest to teach blue: a; fastest to teach open: b; smallest accurate task set (fewest tasks among the styles whose sets reach at least 90% of the best number of suite states for both goals): b."
        );
        assert!(verdict(&small(), &[]).ends_with(": -; fastest to teach open: -; smallest accurate task set (fewest tasks among the styles whose sets reach at least 90% of the best number of suite states for both goals): -."));
    }

    #[test]
    fn too_few_goals_is_an_error() {
        let ex = ExperimentSpec {
            goals: vec!["blue".into()],
            ..small()
        };
        assert!(matches!(comparisons(&ex), Err(ExperimentError::Goals(_))));
    }

    #[test]
    fn mean_sd_has_two_decimals() {
        assert_eq!(mean_sd(&[1.0, 3.0]), "2.00 (1.41)");
        assert_eq!(mean_sd(&[]), "no value");
        assert_eq!(mean_sd(&[2.0]), "2.00 (one value, no sd)");
    }
}
