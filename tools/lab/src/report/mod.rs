//! The experiment report: a Markdown file comparing the SELF and GUIDE
//! conditions with the paper's Table 2, and two SVG charts drawn with
//! plotters (the measures as bars with error bars and the paper's values as
//! markers; the learning curves over session time).
//!
//! The writer never panics on its data: empty vectors, NaN values and
//! all-equal values give empty panels, "n/a" cells and padded axis ranges.
//!
//! This module holds the report's data and [`write_report`]; the Markdown
//! is rendered in `markdown.rs`, the charts in `svg.rs`. The extra tables
//! are [`sge_sim::comparisons::Table`]s.
//!
//! # Examples
//! ```
//! use sge_lab::report::{write_report, Curve, MeasureRow, ReportData};
//!
//! let data = ReportData {
//!     title: "SGE replication".into(),
//!     sessions: 3,
//!     seed: 7,
//!     minutes: 25.0,
//!     teacher: "table3".into(),
//!     box_name: "puzzle-box".into(),
//!     measures: vec![MeasureRow {
//!         name: "task_set_size".into(),
//!         title: "Size of the resulting task set".into(),
//!         self_values: vec![10.0, 11.0, 10.5],
//!         guide_values: vec![7.0, 8.0, 7.5],
//!         paper_self: 10.4,
//!         paper_guide: 7.55,
//!         expect_self_greater: true,
//!         paper_d: Some(3.3),
//!     }],
//!     task_curves: vec![Curve {
//!         label: "SELF".into(),
//!         minutes: vec![0.0, 12.5, 25.0],
//!         mean: vec![0.0, 6.0, 10.5],
//!         sd: vec![0.0, 1.0, 0.5],
//!     }],
//!     goal_curves: vec![],
//!     tables: vec![],
//!     notes: vec![],
//!     subjects: Default::default(),
//! };
//! let stats = data.measures[0].stats();
//! assert!(stats.direction_ok);
//!
//! let dir = std::env::temp_dir().join(format!("sge-report-doc-{}", std::process::id()));
//! let files = write_report(&dir, &data).unwrap();
//! assert_eq!(files.len(), 3);
//! let md = std::fs::read_to_string(&files[0]).unwrap();
//! assert!(md.contains("Size of the resulting task set"));
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sge_sim::comparisons::Table;
use sge_sim::stats::{cohen_d, summarize, welch_t, EffectSize, Summary, WelchT};

mod markdown;
mod svg;
#[cfg(test)]
mod tests;

pub use markdown::{render_markdown, render_markdown_text};

/// One measure of Table 2: its per-session values in both conditions and
/// the paper's means.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MeasureRow {
    /// Machine name, e.g. `actions_to_first_goal`.
    pub name: String,
    /// Human title, e.g. "Actions to reach the first goal".
    pub title: String,
    /// Per-session values in the SELF condition.
    pub self_values: Vec<f64>,
    /// Per-session values in the GUIDE condition.
    pub guide_values: Vec<f64>,
    /// The paper's SELF mean.
    pub paper_self: f64,
    /// The paper's GUIDE mean.
    pub paper_guide: f64,
    /// The paper's direction: SELF's mean is the greater.
    pub expect_self_greater: bool,
    /// The paper's Cohen's d (from its t(19)), positive in its direction.
    #[serde(default)]
    pub paper_d: Option<f64>,
}

/// The statistics of one [`MeasureRow`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeasureStats {
    /// Summary of the SELF values.
    pub self_: Summary,
    /// Summary of the GUIDE values.
    pub guide: Summary,
    /// Welch's t-test of SELF against GUIDE; `None` when a condition has
    /// fewer than 2 values.
    pub test: Option<WelchT>,
    /// One-sided p-value in the paper's direction.
    pub p_one_sided: Option<f64>,
    /// The means differ in the paper's direction (false when equal or NaN).
    pub direction_ok: bool,
    /// Cohen's d, positive in the paper's direction, with its 95 % interval.
    pub d: Option<EffectSize>,
}

impl MeasureRow {
    /// Summaries, Welch's t-test (SELF − GUIDE) and the one-sided p-value in
    /// the paper's direction.
    pub fn stats(&self) -> MeasureStats {
        let self_ = summarize(&self.self_values);
        let guide = summarize(&self.guide_values);
        let test = welch_t(&self.self_values, &self.guide_values);
        let p_one_sided = test.map(|t| t.p_one_sided(self.expect_self_greater));
        let direction_ok = if self.expect_self_greater {
            self_.mean > guide.mean
        } else {
            self_.mean < guide.mean
        };
        let d = cohen_d(&self.self_values, &self.guide_values).map(|e| {
            if self.expect_self_greater {
                e
            } else {
                e.flipped()
            }
        });
        MeasureStats {
            self_,
            guide,
            test,
            p_one_sided,
            direction_ok,
            d,
        }
    }

    /// What the measure counts, for the y axis of its chart panel: the
    /// measures of Table 2 count actions, tasks or suite states (from the
    /// machine name; `value` for a name of none of those shapes).
    pub fn unit(&self) -> &'static str {
        let n = self.name.as_str();
        if n.starts_with("actions_") {
            "actions"
        } else if n.starts_with("task") {
            "tasks"
        } else if n.contains("states") {
            "suite states"
        } else {
            "value"
        }
    }

    /// The title, or the machine name when the title is empty.
    fn display_title(&self) -> &str {
        if self.title.trim().is_empty() {
            &self.name
        } else {
            &self.title
        }
    }
}

/// A mean curve with its standard deviation over session time.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Curve {
    /// Legend label, e.g. "SELF".
    pub label: String,
    /// Sample times in minutes of session time.
    pub minutes: Vec<f64>,
    /// Mean over sessions at each time.
    pub mean: Vec<f64>,
    /// Standard deviation over sessions at each time (missing entries
    /// count as 0).
    pub sd: Vec<f64>,
}

/// Whose sessions a report shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Subjects {
    /// Simulated sessions of `sge experiment`: `sessions` per condition.
    #[default]
    Simulated,
    /// Human participants of `sge study`, one session each.
    People {
        /// Participants in the SELF condition.
        self_n: usize,
        /// Participants in the GUIDE condition.
        guide_n: usize,
    },
}

/// Everything the report shows.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReportData {
    /// The report's heading.
    pub title: String,
    /// Sessions per condition.
    pub sessions: usize,
    /// The experiment's seed.
    pub seed: u64,
    /// Minutes of simulated time per session.
    pub minutes: f64,
    /// The teacher's name or style.
    pub teacher: String,
    /// The puzzle box's name.
    pub box_name: String,
    /// The measures of Table 2.
    pub measures: Vec<MeasureRow>,
    /// Tasks in the task set over session time, one curve per condition.
    pub task_curves: Vec<Curve>,
    /// Cumulative goal-state encounters over session time, per condition.
    pub goal_curves: Vec<Curve>,
    /// Extra comparisons (teacher styles, ablations, T_Song), in order.
    pub tables: Vec<Table>,
    /// Free paragraphs appended at the end.
    pub notes: Vec<String>,
    /// Whose sessions these are (default: simulated).
    #[serde(default)]
    pub subjects: Subjects,
}

impl ReportData {
    /// The number of sessions expected per condition: `sessions` for a
    /// simulated experiment, the participants of each condition for a study.
    fn expected_n(&self) -> (usize, usize) {
        match self.subjects {
            Subjects::Simulated => (self.sessions, self.sessions),
            Subjects::People { self_n, guide_n } => (self_n, guide_n),
        }
    }
}

/// `n` and the noun, singular for 1: `1 session`, `30 sessions`.
pub fn plural(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// Minutes as published, singular for exactly 1: `1 minute`, `25 minutes`.
fn minutes_phrase(m: f64) -> String {
    if m == 1.0 {
        "1 minute".into()
    } else {
        format!("{} minutes", fmt_paper(m))
    }
}

/// Who and how long, for the chart's title and the report's first line:
/// `10 sessions per condition, 25 min` or `1 participant (1 SELF, 0
/// GUIDE), up to 1 min`; `unit` is `min` (chart) or empty for words.
fn run_phrase(data: &ReportData, unit: &str) -> String {
    let minutes = if unit.is_empty() {
        minutes_phrase(data.minutes)
    } else {
        format!("{} {unit}", fmt_paper(data.minutes))
    };
    match data.subjects {
        Subjects::Simulated => format!(
            "{} per condition, {minutes}",
            plural(data.sessions, "session")
        ),
        Subjects::People { self_n, guide_n } => format!(
            "{} ({self_n} SELF, {guide_n} GUIDE), up to {minutes}",
            plural(self_n + guide_n, "participant")
        ),
    }
}

/// A condition's `mean (sd)` cell: no NaN and no made-up sd. No value:
/// `no value`; one value: `2.00 (one value, no sd)`; else `2.00 (0.50)`;
/// ` n=k` added when k values are not the `expected` count.
fn mean_sd_cell(sum: &Summary, expected: usize) -> String {
    let mut c = match sum.n {
        0 => return "no value".to_string(),
        1 => format!("{} (one value, no sd)", fmt_num(sum.mean)),
        _ => format!("{} ({})", fmt_num(sum.mean), fmt_num(sum.sd)),
    };
    if sum.n != expected {
        c.push_str(&format!(" n={}", sum.n));
    }
    c
}

/// Writing the report failed.
#[derive(Debug, thiserror::Error)]
pub enum ReportWriteError {
    /// The output directory could not be created.
    #[error("cannot create report directory {path}: {source}")]
    CreateDir {
        /// The directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// plotters failed while drawing a chart.
    #[error("cannot draw chart {chart}: {message}")]
    Chart {
        /// The chart's file name.
        chart: &'static str,
        /// plotters' error message.
        message: String,
    },
}

/// File name of the Markdown report.
pub const REPORT_FILE: &str = "report.md";
/// File name of the measures chart.
pub const MEASURES_FILE: &str = "measures.svg";
/// File name of the learning-curves chart.
pub const CURVES_FILE: &str = "learning_curves.svg";

/// Writes `report.md`, `measures.svg` and `learning_curves.svg` into `dir`
/// (created if missing) and returns their paths in that order.
pub fn write_report(dir: &Path, data: &ReportData) -> Result<Vec<PathBuf>, ReportWriteError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportWriteError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let measures_svg =
        svg::render_measures_svg(data).map_err(|message| ReportWriteError::Chart {
            chart: MEASURES_FILE,
            message,
        })?;
    let curves_svg = svg::render_curves_svg(data).map_err(|message| ReportWriteError::Chart {
        chart: CURVES_FILE,
        message,
    })?;
    let files = [
        (REPORT_FILE, render_markdown(data)),
        (MEASURES_FILE, measures_svg),
        (CURVES_FILE, curves_svg),
    ];
    let mut paths = Vec::with_capacity(files.len());
    for (name, text) in files {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| ReportWriteError::Write {
            path: path.clone(),
            source,
        })?;
        paths.push(path);
    }
    Ok(paths)
}

// ------------------------------------------------- number formatting (both)

/// Replaces line breaks with spaces.
fn one_line(s: &str) -> String {
    s.replace(['\r', '\n'], " ")
}

/// A measured number with two decimals; NaN and infinities spelled out.
fn fmt_num(x: f64) -> String {
    if x.is_nan() {
        "n/a".to_string()
    } else if x.is_infinite() {
        if x > 0.0 { "∞" } else { "−∞" }.to_string()
    } else {
        format!("{x:.2}")
    }
}

/// Degrees of freedom: one decimal.
fn fmt_df(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.1}")
    } else {
        fmt_num(x)
    }
}

/// A p-value with three decimals, `<0.001` below that, `*` when < .05.
fn fmt_p(p: f64) -> String {
    if p.is_nan() {
        "n/a".to_string()
    } else if p < 0.001 {
        "<0.001 *".to_string()
    } else if p < 0.05 {
        format!("{p:.3} *")
    } else {
        format!("{p:.3}")
    }
}

/// A paper value as published (shortest round-trip form, e.g. `0.833`).
fn fmt_paper(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        fmt_num(x)
    }
}
