//! The experiment report: a Markdown file comparing the SELF and GUIDE
//! conditions with the paper's Table 2, and two SVG charts drawn with
//! plotters (the measures as bars with error bars and the paper's values as
//! markers; the learning curves over session time).
//!
//! The writer never panics on its data: empty vectors, NaN values and
//! all-equal values give empty panels, "n/a" cells and padded axis ranges.
//!
//! # Examples
//! ```
//! use sge_tools::report::{write_report, Curve, MeasureRow, ReportData};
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

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde::{Deserialize, Serialize};

use crate::stats::{summarize, welch_t, Summary, WelchT};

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
        MeasureStats {
            self_,
            guide,
            test,
            p_one_sided,
            direction_ok,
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

/// An extra comparison rendered as a Markdown table.
#[derive(Debug, Clone, Serialize, Deserialize)]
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
    let measures_svg = render_measures_svg(data).map_err(|message| ReportWriteError::Chart {
        chart: MEASURES_FILE,
        message,
    })?;
    let curves_svg = render_curves_svg(data).map_err(|message| ReportWriteError::Chart {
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

// ---------------------------------------------------------------- Markdown

/// Renders the Markdown report.
pub fn render_markdown(data: &ReportData) -> String {
    let mut md = String::new();
    // `write!` into a String cannot fail.
    let _ = writeln!(md, "# {}\n", one_line(&data.title));
    let _ = writeln!(
        md,
        "**Run:** {} sessions per condition, seed {}, {} minutes per session, \
         teacher `{}`, box `{}`.\n",
        data.sessions,
        data.seed,
        fmt_paper(data.minutes),
        one_line(&data.teacher).replace('`', "'"),
        one_line(&data.box_name).replace('`', "'"),
    );

    let _ = writeln!(md, "## Table 2: SELF vs GUIDE\n");
    if data.measures.is_empty() {
        let _ = writeln!(md, "_No measures._\n");
    } else {
        let header = [
            "measure",
            "SELF mean (sd)",
            "GUIDE mean (sd)",
            "t",
            "df",
            "p (one-sided, paper's direction)",
            "paper SELF",
            "paper GUIDE",
            "direction",
        ];
        let rows: Vec<Vec<String>> = data
            .measures
            .iter()
            .map(|m| measure_cells(m, data.sessions))
            .collect();
        push_table(&mut md, &header.map(String::from), &rows);
        let _ = writeln!(
            md,
            "\nWelch's t-test of SELF against GUIDE (t > 0: SELF greater); p is \
             one-sided in the direction the paper found, `*` marks p < .05. \
             \"as paper\" means the means differ in the paper's direction.\n"
        );
    }

    let _ = writeln!(md, "## Charts\n");
    let _ = writeln!(
        md,
        "![Measures: SELF and GUIDE means with ±1 sd, paper values as diamonds]({MEASURES_FILE})\n"
    );
    let _ = writeln!(
        md,
        "![Learning curves: tasks and goal encounters over session time]({CURVES_FILE})\n"
    );

    for table in &data.tables {
        let _ = writeln!(md, "### {}\n", one_line(&table.title));
        if table.header.is_empty() && table.rows.is_empty() {
            let _ = writeln!(md, "_Empty table._\n");
        } else {
            push_table(&mut md, &table.header, &table.rows);
            md.push('\n');
        }
        if let Some(note) = &table.note {
            let _ = writeln!(md, "{}\n", note.trim_end());
        }
    }

    if !data.notes.is_empty() {
        let _ = writeln!(md, "## Notes\n");
        for note in &data.notes {
            let _ = writeln!(md, "{}\n", note.trim_end());
        }
    }
    md
}

/// The cells of one measure's row in the main table.
fn measure_cells(m: &MeasureRow, sessions: usize) -> Vec<String> {
    let s = m.stats();
    let cell = |sum: &Summary| {
        let mut c = format!("{} ({})", fmt_num(sum.mean), fmt_num(sum.sd));
        if sum.n != sessions {
            let _ = write!(c, " n={}", sum.n);
        }
        c
    };
    let (t, df) = match &s.test {
        Some(w) => (fmt_num(w.t), fmt_df(w.df)),
        None => ("n/a".to_string(), "n/a".to_string()),
    };
    let p = s.p_one_sided.map_or_else(|| "n/a".to_string(), fmt_p);
    let direction = if s.direction_ok {
        "as paper"
    } else if s.self_.mean.is_nan() || s.guide.mean.is_nan() {
        "n/a"
    } else if s.self_.mean == s.guide.mean {
        "no difference"
    } else {
        "reversed"
    };
    vec![
        m.display_title().to_string(),
        cell(&s.self_),
        cell(&s.guide),
        t,
        df,
        p,
        fmt_paper(m.paper_self),
        fmt_paper(m.paper_guide),
        direction.to_string(),
    ]
}

/// Appends a Markdown table; rows are padded to the widest of header and rows.
fn push_table(md: &mut String, header: &[String], rows: &[Vec<String>]) {
    let width = rows
        .iter()
        .map(Vec::len)
        .chain(std::iter::once(header.len()))
        .max()
        .unwrap_or(0)
        .max(1);
    let line = |md: &mut String, cells: &[String]| {
        md.push('|');
        for i in 0..width {
            let cell = cells.get(i).map(String::as_str).unwrap_or("");
            let _ = write!(md, " {} |", escape_cell(cell));
        }
        md.push('\n');
    };
    line(md, header);
    md.push('|');
    for _ in 0..width {
        md.push_str("---|");
    }
    md.push('\n');
    for row in rows {
        line(md, row);
    }
}

/// Escapes a Markdown table cell: `|` becomes `\|`, line breaks spaces.
fn escape_cell(s: &str) -> String {
    one_line(s).replace('|', "\\|")
}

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

// ------------------------------------------------------------------ charts

/// Colour of the SELF condition (and of the first curve).
const SELF_COLOR: RGBColor = RGBColor(31, 119, 180);
/// Colour of the GUIDE condition (and of the second curve).
const GUIDE_COLOR: RGBColor = RGBColor(255, 127, 14);
/// Colours of further curves.
const MORE_COLORS: [RGBColor; 4] = [
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];
/// Colour of the paper's markers.
const PAPER_COLOR: RGBColor = RGBColor(20, 20, 20);
/// Font family of all text.
const FONT: &str = "sans-serif";
/// Size of the measures chart.
const MEASURES_SIZE: (u32, u32) = (1200, 800);
/// Size of the learning-curves chart.
const CURVES_SIZE: (u32, u32) = (1200, 520);

/// Converts any plotters error into its message.
fn msg<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// An axis range covering the finite `values` and `floor`, padded so that it
/// is never empty (all-equal or no values) and has headroom at the top.
fn padded_range(values: impl IntoIterator<Item = f64>, floor: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (floor, floor);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if hi - lo <= f64::EPSILON * hi.abs().max(1.0) {
        hi = lo + 1.0;
    }
    let span = hi - lo;
    let lo = if lo < floor { lo - 0.05 * span } else { lo };
    (lo, hi + 0.12 * span)
}

/// Renders the measures chart: one panel per measure.
fn render_measures_svg(data: &ReportData) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, MEASURES_SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(msg)?;
        let (top, body) = root.split_vertically(64);
        draw_measures_header(&top, data)?;
        let n = data.measures.len();
        if n == 0 {
            draw_centered(&body, "No measures")?;
        } else {
            let cols = n.min(3);
            let rows = n.div_ceil(cols);
            let panels = body.split_evenly((rows, cols));
            for (m, panel) in data.measures.iter().zip(panels.iter()) {
                draw_measure_panel(panel, m)?;
            }
        }
        root.present().map_err(msg)?;
    }
    Ok(svg)
}

/// The chart's title and its legend, in the strip above the panels.
fn draw_measures_header<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    data: &ReportData,
) -> Result<(), String> {
    let title = format!(
        "SELF vs GUIDE ({} sessions per condition, {} min)",
        data.sessions,
        fmt_paper(data.minutes)
    );
    let (w, _) = area.dim_in_pixel();
    let center = (w / 2) as i32;
    let title_style = (FONT, 22)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Top));
    area.draw(&Text::new(title, (center, 8), title_style))
        .map_err(msg)?;

    let text = (FONT, 15)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let y = 48;
    // Legend items laid out from a fixed start; widths are generous for
    // the labels' lengths.
    let mut x = center - 330;
    for (color, label) in [(SELF_COLOR, "SELF"), (GUIDE_COLOR, "GUIDE")] {
        area.draw(&Rectangle::new(
            [(x, y - 7), (x + 22, y + 7)],
            color.filled(),
        ))
        .map_err(msg)?;
        area.draw(&Text::new(label, (x + 30, y), text.clone()))
            .map_err(msg)?;
        x += 110;
    }
    area.draw(&(EmptyElement::at((x + 11, y)) + error_bar_glyph(7)))
        .map_err(msg)?;
    area.draw(&Text::new("±1 sd", (x + 30, y), text.clone()))
        .map_err(msg)?;
    x += 110;
    area.draw(&(EmptyElement::at((x + 11, y)) + diamond(7)))
        .map_err(msg)?;
    area.draw(&Text::new("paper (Table 2)", (x + 30, y), text))
        .map_err(msg)?;
    Ok(())
}

/// A diamond marker centred on its anchor.
fn diamond(r: i32) -> Polygon<(i32, i32)> {
    Polygon::new(vec![(0, -r), (r, 0), (0, r), (-r, 0)], PAPER_COLOR.filled())
}

/// A small error-bar glyph (whisker with caps) centred on its anchor.
fn error_bar_glyph(r: i32) -> PathElement<(i32, i32)> {
    PathElement::new(
        vec![(-4, -r), (4, -r), (0, -r), (0, r), (-4, r), (4, r)],
        BLACK.stroke_width(2),
    )
}

/// Draws `text` in the middle of `area`.
fn draw_centered<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
) -> Result<(), String> {
    let (w, h) = area.dim_in_pixel();
    let style = (FONT, 18)
        .into_font()
        .color(&RGBColor(110, 110, 110))
        .pos(Pos::new(HPos::Center, VPos::Center));
    area.draw(&Text::new(
        text.to_string(),
        ((w / 2) as i32, (h / 2) as i32),
        style,
    ))
    .map_err(msg)?;
    Ok(())
}

/// One measure: bars for the two means with ±1 sd, the paper's means as
/// diamonds, the test result under the axis.
fn draw_measure_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    m: &MeasureRow,
) -> Result<(), String> {
    let s = m.stats();
    let bars = [
        (0.0, &s.self_, m.paper_self, SELF_COLOR),
        (1.0, &s.guide, m.paper_guide, GUIDE_COLOR),
    ];
    let (y_lo, y_hi) = padded_range(
        bars.iter().flat_map(|(_, sum, paper, _)| {
            let sd = if sum.sd.is_finite() { sum.sd } else { 0.0 };
            [sum.mean, sum.mean + sd, *paper]
        }),
        0.0,
    );
    let desc = match s.test {
        Some(w) => {
            let p = s.p_one_sided.map_or_else(|| "= n/a".to_string(), fmt_p);
            let p = p
                .strip_prefix('<')
                .map_or_else(|| format!("= {p}"), |q| format!("< {q}"));
            format!("t({}) = {}, one-sided p {p}", fmt_df(w.df), fmt_num(w.t))
        }
        None => "t-test n/a (fewer than 2 sessions)".to_string(),
    };

    let mut chart = ChartBuilder::on(area)
        .caption(clip_title(m.display_title(), 44), (FONT, 17))
        .margin_top(6)
        .margin_bottom(4)
        .margin_left(8)
        .margin_right(16)
        .x_label_area_size(48)
        .y_label_area_size(52)
        .build_cartesian_2d(BarSlots, y_lo..y_hi)
        .map_err(msg)?;
    let y_fmt = |y: &f64| fmt_tick(*y);
    chart
        .configure_mesh()
        .disable_x_mesh()
        .y_label_formatter(&y_fmt)
        .y_labels(6)
        .max_light_lines(1)
        .x_desc(desc)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 13))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(msg)?;

    let half = 0.32;
    for (x, sum, paper, color) in bars {
        if sum.mean.is_finite() {
            let base = 0.0f64.clamp(y_lo, y_hi);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x - half, base), (x + half, sum.mean)],
                    color.mix(0.85).filled(),
                )))
                .map_err(msg)?;
            // The outline keeps a zero-height bar visible as a line.
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x - half, base), (x + half, sum.mean)],
                    color.stroke_width(2),
                )))
                .map_err(msg)?;
            if sum.sd.is_finite() && sum.sd > 0.0 {
                let top = sum.mean + sum.sd;
                let bottom = (sum.mean - sum.sd).max(y_lo);
                let whisker = BLACK.stroke_width(2);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(x, bottom), (x, top)],
                        whisker,
                    )))
                    .map_err(msg)?;
                let mut caps = vec![top];
                if bottom > y_lo {
                    caps.push(bottom);
                }
                chart
                    .draw_series(caps.into_iter().map(|y| {
                        EmptyElement::at((x, y)) + PathElement::new(vec![(-9, 0), (9, 0)], whisker)
                    }))
                    .map_err(msg)?;
            }
        } else {
            let style = (FONT, 14)
                .into_font()
                .color(&RGBColor(110, 110, 110))
                .pos(Pos::new(HPos::Center, VPos::Bottom));
            let y = y_lo + 0.04 * (y_hi - y_lo);
            chart
                .draw_series(std::iter::once(Text::new("no data", (x, y), style)))
                .map_err(msg)?;
        }
        if paper.is_finite() {
            // Beside the bar's centre so it does not hide the whisker.
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((x + half * 0.55, paper)) + diamond(7),
                ))
                .map_err(msg)?;
        }
    }
    Ok(())
}

/// The x axis of a measure panel: SELF's bar at 0, GUIDE's at 1, labelled
/// by condition.
struct BarSlots;

/// The x range of a measure panel.
const BAR_SLOTS: std::ops::Range<f64> = -0.6..1.6;

impl Ranged for BarSlots {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let frac = (value - BAR_SLOTS.start) / (BAR_SLOTS.end - BAR_SLOTS.start);
        limit.0 + (frac * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, _hint: H) -> Vec<f64> {
        vec![0.0, 1.0]
    }

    fn range(&self) -> std::ops::Range<f64> {
        BAR_SLOTS
    }
}

impl ValueFormatter<f64> for BarSlots {
    fn format(value: &f64) -> String {
        if *value < 0.5 { "SELF" } else { "GUIDE" }.to_string()
    }
}

/// Shortens a title to at most `max` characters with an ellipsis.
fn clip_title(s: &str, max: usize) -> String {
    let s = one_line(s);
    if s.chars().count() <= max {
        s
    } else {
        let mut out: String = s.chars().take(max.saturating_sub(1)).collect();
        out.push('…');
        out
    }
}

/// An axis tick label: integers plainly, else up to three significant
/// decimals.
fn fmt_tick(y: f64) -> String {
    if !y.is_finite() {
        return String::new();
    }
    if (y - y.round()).abs() < 1e-9 {
        return format!("{}", y.round());
    }
    let s = if y.abs() >= 10.0 {
        format!("{y:.1}")
    } else if y.abs() >= 1.0 {
        format!("{y:.2}")
    } else {
        format!("{y:.3}")
    };
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// Renders the learning curves: tasks and goal encounters over time.
fn render_curves_svg(data: &ReportData) -> Result<String, String> {
    // One colour per label, shared by both panels.
    let mut labels: Vec<&str> = Vec::new();
    for c in data.task_curves.iter().chain(&data.goal_curves) {
        if !labels.contains(&c.label.as_str()) {
            labels.push(&c.label);
        }
    }
    let color_of = |label: &str| {
        let i = labels.iter().position(|l| *l == label).unwrap_or(0);
        match i {
            0 => SELF_COLOR,
            1 => GUIDE_COLOR,
            i => MORE_COLORS[(i - 2) % MORE_COLORS.len()],
        }
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, CURVES_SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(msg)?;
        let (left, right) = root.split_horizontally(CURVES_SIZE.0 / 2);
        draw_curve_panel(
            &left,
            "Tasks in the task set",
            "tasks (mean, ±1 sd shaded)",
            &data.task_curves,
            data.minutes,
            &color_of,
        )?;
        draw_curve_panel(
            &right,
            "Cumulative goal-state encounters",
            "encounters (mean, ±1 sd shaded)",
            &data.goal_curves,
            data.minutes,
            &color_of,
        )?;
        root.present().map_err(msg)?;
    }
    Ok(svg)
}

/// One sample of a curve: (minute, mean, sd).
type CurvePoint = (f64, f64, f64);

/// The finite points of a curve; a missing or non-finite sd counts as 0.
fn curve_points(c: &Curve) -> Vec<CurvePoint> {
    c.minutes
        .iter()
        .zip(&c.mean)
        .enumerate()
        .filter(|(_, (t, m))| t.is_finite() && m.is_finite())
        .map(|(i, (t, m))| {
            let sd =
                c.sd.get(i)
                    .copied()
                    .filter(|s| s.is_finite())
                    .unwrap_or(0.0);
            (*t, *m, sd.abs())
        })
        .collect()
}

/// One panel of curves with ±1 sd bands.
fn draw_curve_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_desc: &str,
    curves: &[Curve],
    minutes: f64,
    color_of: &dyn Fn(&str) -> RGBColor,
) -> Result<(), String> {
    let points: Vec<(&Curve, Vec<CurvePoint>)> =
        curves.iter().map(|c| (c, curve_points(c))).collect();
    let x_max = points
        .iter()
        .flat_map(|(_, p)| p.iter().map(|(t, _, _)| *t))
        .chain(std::iter::once(minutes))
        .filter(|t| t.is_finite())
        .fold(0.0f64, f64::max);
    let x_min = points
        .iter()
        .flat_map(|(_, p)| p.iter().map(|(t, _, _)| *t))
        .fold(0.0f64, f64::min);
    let x_max = if x_max - x_min > 0.0 {
        x_max
    } else {
        x_min + 1.0
    };
    let (y_lo, y_hi) = padded_range(
        points
            .iter()
            .flat_map(|(_, p)| p.iter().flat_map(|(_, m, s)| [m - s, m + s])),
        0.0,
    );

    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 20))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(58)
        .build_cartesian_2d(x_min..x_max, y_lo..y_hi)
        .map_err(msg)?;
    let tick = |v: &f64| fmt_tick(*v);
    chart
        .configure_mesh()
        .x_desc("session time (minutes)")
        .y_desc(y_desc)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .max_light_lines(1)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(msg)?;

    let mut labelled = false;
    for (curve, pts) in &points {
        if pts.is_empty() {
            continue;
        }
        let color = color_of(&curve.label);
        if pts.iter().any(|(_, _, s)| *s > 0.0) {
            let band: Vec<(f64, f64)> = pts
                .iter()
                .map(|(t, m, s)| (*t, (m + s).min(y_hi)))
                .chain(pts.iter().rev().map(|(t, m, s)| (*t, (m - s).max(y_lo))))
                .collect();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    band,
                    color.mix(0.18).filled(),
                )))
                .map_err(msg)?;
        }
        let line: Vec<(f64, f64)> = pts.iter().map(|(t, m, _)| (*t, *m)).collect();
        let legend_color = color;
        chart
            .draw_series(LineSeries::new(line, color.stroke_width(2)))
            .map_err(msg)?
            .label(clip_title(&curve.label, 30))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 22, y)], legend_color.stroke_width(3))
            });
        labelled = true;
    }
    if labelled {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font((FONT, 15))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .draw()
            .map_err(msg)?;
    } else {
        let style = (FONT, 18)
            .into_font()
            .color(&RGBColor(110, 110, 110))
            .pos(Pos::new(HPos::Center, VPos::Center));
        let middle = ((x_min + x_max) / 2.0, (y_lo + y_hi) / 2.0);
        chart
            .draw_series(std::iter::once(Text::new("No data", middle, style)))
            .map_err(msg)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh directory under the system temp dir, removed on drop.
    struct TempDir(PathBuf);

    impl TempDir {
        fn new(name: &str) -> TempDir {
            let dir =
                std::env::temp_dir().join(format!("sge-report-test-{}-{name}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            TempDir(dir)
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// The six measures of Table 2 with the paper's means and made-up
    /// per-session values.
    fn table2() -> Vec<MeasureRow> {
        let row = |name: &str, title: &str, s: Vec<f64>, g: Vec<f64>, ps, pg, greater| MeasureRow {
            name: name.into(),
            title: title.into(),
            self_values: s,
            guide_values: g,
            paper_self: ps,
            paper_guide: pg,
            expect_self_greater: greater,
        };
        vec![
            row(
                "actions_to_first_goal",
                "Actions to reach the first goal",
                vec![12.0, 9.0, 15.0, 7.0, 11.0, 14.0, 10.0, 13.0, 8.0, 16.0],
                vec![3.0, 5.0, 2.0, 4.0, 6.0, 3.0, 2.0, 4.0, 3.0],
                11.2,
                3.56,
                true,
            ),
            row(
                "task_set_size",
                "Size of the resulting task set",
                vec![10.0, 11.0, 10.0, 9.0, 12.0],
                vec![7.0, 8.0, 7.0, 8.0],
                10.4,
                7.55,
                true,
            ),
            row(
                "tasks_related_blue",
                "Tasks related to T_Blue",
                vec![1.0, 1.0, 0.0, 1.0],
                vec![1.0, 2.0, 1.0, 2.0],
                0.833,
                1.333,
                false,
            ),
            row(
                "tasks_related_open",
                "Tasks related to T_Open",
                vec![1.0, 1.0, 1.0],
                vec![2.0, 1.0, 2.0],
                1.0,
                1.77,
                false,
            ),
            row(
                "open_reached_states",
                "Initial states from which T_Open is reached",
                vec![0.0, 1.0, 0.0, 2.0],
                vec![1.0, 2.0, 2.0, 1.0],
                0.58,
                1.56,
                false,
            ),
            row(
                "post_eval_blue_actions",
                "Actions to reach T_Blue in post-evaluation",
                vec![2.0, 3.0, 3.0, 2.5],
                vec![1.5, 2.0, 1.5, 1.8],
                2.66,
                1.69,
                true,
            ),
        ]
    }

    fn curve(label: &str, slope: f64) -> Curve {
        let minutes: Vec<f64> = (0..=25).map(f64::from).collect();
        Curve {
            label: label.into(),
            mean: minutes.iter().map(|t| slope * t).collect(),
            sd: minutes.iter().map(|t| 0.1 * t).collect(),
            minutes,
        }
    }

    fn data() -> ReportData {
        ReportData {
            title: "SGE: SELF vs GUIDE".into(),
            sessions: 10,
            seed: 42,
            minutes: 25.0,
            teacher: "table3".into(),
            box_name: "puzzle-box".into(),
            measures: table2(),
            task_curves: vec![curve("SELF", 0.4), curve("GUIDE", 0.3)],
            goal_curves: vec![curve("SELF", 0.5), curve("GUIDE", 1.2)],
            tables: vec![Table {
                title: "Teacher styles".into(),
                header: vec!["style".into(), "goal | encounters".into()],
                rows: vec![
                    vec!["table3".into(), "12.5".into()],
                    vec!["silent".into()],
                    vec!["eager".into(), "20".into(), "extra".into()],
                ],
                note: Some("Styles differ in rates only.".into()),
            }],
            notes: vec!["Simulated time, not wall time.".into()],
        }
    }

    fn svg_ok(path: &Path, texts: &[&str]) {
        let svg = std::fs::read_to_string(path).unwrap();
        assert!(svg.trim_start().starts_with("<svg"), "{}", path.display());
        assert!(svg.trim_end().ends_with("</svg>"), "{}", path.display());
        for t in texts {
            assert!(svg.contains(t), "{} lacks {t:?}", path.display());
        }
    }

    #[test]
    fn writes_three_files_with_titles_and_paper_values() {
        let tmp = TempDir::new("full");
        let nested = tmp.0.join("a").join("b");
        let data = data();
        let files = write_report(&nested, &data).unwrap();
        let names: Vec<_> = files
            .iter()
            .map(|p| p.file_name().unwrap().to_str().unwrap())
            .collect();
        assert_eq!(names, [REPORT_FILE, MEASURES_FILE, CURVES_FILE]);
        for f in &files {
            assert!(f.is_file(), "{}", f.display());
        }

        let md = std::fs::read_to_string(&files[0]).unwrap();
        assert!(md.starts_with("# SGE: SELF vs GUIDE\n"));
        assert!(md.contains("10 sessions per condition, seed 42, 25 minutes"));
        assert!(md.contains("teacher `table3`, box `puzzle-box`"));
        for m in &data.measures {
            assert!(md.contains(&m.title), "missing {}", m.title);
        }
        for paper in [
            "11.2", "3.56", "10.4", "7.55", "0.833", "1.333", "1.77", "0.58", "1.56",
        ] {
            assert!(md.contains(&format!("| {paper} |")), "missing {paper}");
        }
        assert!(md.contains("![") && md.contains("](measures.svg)"));
        assert!(md.contains("](learning_curves.svg)"));
        assert!(md.contains("### Teacher styles"));
        assert!(md.contains("goal \\| encounters"));
        assert!(md.contains("| silent |  |  |"));
        assert!(md.contains("Styles differ in rates only."));
        assert!(md.contains("## Notes") && md.contains("Simulated time, not wall time."));
        // Measure sizes differ from `sessions` here, so n is shown.
        assert!(md.contains("n=5"));

        let titles: Vec<&str> = data.measures.iter().map(|m| m.title.as_str()).collect();
        svg_ok(&files[1], &titles);
        svg_ok(&files[1], &["SELF", "GUIDE", "paper (Table 2)", "±1 sd"]);
        svg_ok(
            &files[2],
            &[
                "Tasks in the task set",
                "Cumulative goal-state encounters",
                "session time (minutes)",
                "SELF",
                "GUIDE",
            ],
        );
    }

    #[test]
    fn main_table_row_has_stats_in_paper_direction() {
        let md = render_markdown(&data());
        let line = md
            .lines()
            .find(|l| l.starts_with("| Actions to reach the first goal"))
            .unwrap();
        // SELF mean 11.5 (sd 3.03), GUIDE 3.56 (1.33); Welch t = 7.53, df 12.6.
        assert!(line.contains("| 11.50 (3.03) |"), "{line}");
        assert!(line.contains("| 3.56 (1.33) n=9 |"), "{line}");
        assert!(line.contains("| 7.53 | 12.6 | <0.001 * |"), "{line}");
        assert!(line.ends_with("| as paper |"), "{line}");
        let cells = line.matches('|').count();
        assert_eq!(cells, 10);
    }

    #[test]
    fn stats_direction_and_p() {
        let rows = table2();
        let s = rows[0].stats();
        assert!(s.direction_ok);
        assert_eq!(s.self_.n, 10);
        let p = s.p_one_sided.unwrap();
        assert!(p < 1e-4 && p > 0.0);
        let mut reversed = rows[0].clone();
        reversed.expect_self_greater = false;
        let r = reversed.stats();
        assert!(!r.direction_ok);
        assert!(r.p_one_sided.unwrap() > 0.99);
        let mut tiny = rows[0].clone();
        tiny.guide_values = vec![1.0];
        assert!(tiny.stats().test.is_none());
        assert!(tiny.stats().p_one_sided.is_none());
        assert!(tiny.stats().direction_ok);
    }

    #[test]
    fn empty_report_does_not_panic() {
        let tmp = TempDir::new("empty");
        let data = ReportData {
            title: String::new(),
            sessions: 0,
            seed: 0,
            minutes: 0.0,
            teacher: String::new(),
            box_name: String::new(),
            measures: vec![],
            task_curves: vec![],
            goal_curves: vec![],
            tables: vec![Table {
                title: "Nothing".into(),
                header: vec![],
                rows: vec![],
                note: None,
            }],
            notes: vec![],
        };
        let files = write_report(&tmp.0, &data).unwrap();
        let md = std::fs::read_to_string(&files[0]).unwrap();
        assert!(md.contains("_No measures._"));
        assert!(md.contains("### Nothing"));
        svg_ok(&files[1], &["No measures"]);
        svg_ok(&files[2], &["No data", "Tasks in the task set"]);
    }

    #[test]
    fn degenerate_values_do_not_panic() {
        let tmp = TempDir::new("degenerate");
        let mut data = data();
        let m = &mut data.measures;
        // All zeros, equal: t = 0, p = 0.5, axis padded.
        m[0].self_values = vec![0.0; 4];
        m[0].guide_values = vec![0.0; 4];
        m[0].paper_self = 0.0;
        m[0].paper_guide = 0.0;
        // Empty and NaN.
        m[1].self_values = vec![];
        m[1].guide_values = vec![f64::NAN, 1.0];
        m[1].paper_self = f64::NAN;
        // Constant but different: t = ±inf.
        m[2].self_values = vec![2.0, 2.0];
        m[2].guide_values = vec![5.0, 5.0];
        // Negative and huge.
        m[3].self_values = vec![-3.0, -1.0, f64::INFINITY];
        m[3].guide_values = vec![1e12, 2e12];
        // A single value each.
        m[4].self_values = vec![1.0];
        m[4].guide_values = vec![1.0];
        m[5].title = "pipe | in title\nand newline".into();
        data.task_curves = vec![
            Curve {
                label: "SELF".into(),
                minutes: vec![0.0, 1.0, 2.0],
                mean: vec![0.0, 0.0, 0.0],
                sd: vec![],
            },
            Curve {
                label: "GUIDE".into(),
                minutes: vec![0.0, f64::NAN, 2.0, 3.0],
                mean: vec![f64::NAN, 1.0, 2.0],
                sd: vec![f64::INFINITY, 0.5],
            },
            Curve {
                label: "empty".into(),
                minutes: vec![],
                mean: vec![],
                sd: vec![],
            },
        ];
        data.goal_curves = vec![Curve {
            label: "one point".into(),
            minutes: vec![5.0],
            mean: vec![3.0],
            sd: vec![1.0],
        }];
        data.minutes = f64::NAN;
        let files = write_report(&tmp.0, &data).unwrap();
        let md = std::fs::read_to_string(&files[0]).unwrap();
        assert!(md.contains("pipe \\| in title and newline"));
        assert!(md.contains("| 0.00 | 6.0 | 0.500 |"), "{md}");
        assert!(md.contains("| ∞ |") || md.contains("| −∞ |"), "{md}");
        assert!(md.contains("no difference"));
        assert!(md.contains("n/a"));
        svg_ok(&files[1], &["Actions to reach the first goal"]);
        svg_ok(&files[2], &["SELF", "GUIDE"]);
    }

    #[test]
    fn report_dir_is_a_file_gives_error() {
        let tmp = TempDir::new("notadir");
        std::fs::create_dir_all(&tmp.0).unwrap();
        let file = tmp.0.join("file");
        std::fs::write(&file, "x").unwrap();
        let err = write_report(&file, &data()).unwrap_err();
        assert!(matches!(err, ReportWriteError::CreateDir { .. }), "{err}");
    }

    #[test]
    fn padded_range_is_never_empty() {
        assert_eq!(padded_range([], 0.0), (0.0, 1.12));
        assert_eq!(padded_range([0.0, 0.0], 0.0), (0.0, 1.12));
        let (lo, hi) = padded_range([f64::NAN, f64::INFINITY, 5.0], 0.0);
        assert!(lo == 0.0 && hi > 5.0 && hi.is_finite());
        let (lo, hi) = padded_range([-2.0, 2.0], 0.0);
        assert!(lo < -2.0 && hi > 2.0);
        let (lo, hi) = padded_range([1e12, 1e12], 1e12);
        assert!(hi > lo);
    }

    #[test]
    fn tick_and_cell_formatting() {
        assert_eq!(fmt_tick(2.0), "2");
        assert_eq!(fmt_tick(0.25), "0.25");
        assert_eq!(fmt_tick(12.345), "12.3");
        assert_eq!(fmt_tick(-0.0001), "0");
        assert_eq!(fmt_tick(f64::NAN), "");
        assert_eq!(escape_cell("a|b\nc"), "a\\|b c");
        assert_eq!(fmt_p(0.0241), "0.024 *");
        assert_eq!(fmt_p(0.2), "0.200");
        assert_eq!(fmt_paper(0.833), "0.833");
        assert_eq!(fmt_paper(1.0), "1");
        assert_eq!(clip_title("abcdef", 4), "abc…");
    }
}
