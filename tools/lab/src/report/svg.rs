//! The report's two SVG charts, drawn with plotters: the measures (bars with
//! error bars, the paper's values as diamonds) and the learning curves
//! (mean lines with ±1 sd bands). Both build their panels with [`panel`],
//! one place for the caption, margins, axes and grid of a chart panel.

use std::ops::Range;

use plotters::coord::ranged1d::{
    AsRangedCoord, KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter,
};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{fmt_df, fmt_num, fmt_p, one_line, Curve, MeasureRow, ReportData};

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
/// Colour of the "no data" notes.
const NOTE_COLOR: RGBColor = RGBColor(110, 110, 110);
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

/// Draws a chart of `size` on a white SVG canvas and returns the SVG text.
fn render_svg(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), String>,
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(msg)?;
        draw(&root)?;
        root.present().map_err(msg)?;
    }
    Ok(svg)
}

/// The grey text style of the "no data" notes, anchored at `h`, `v`.
fn note_style(size: u32, h: HPos, v: VPos) -> TextStyle<'static> {
    (FONT, size)
        .into_font()
        .color(&NOTE_COLOR)
        .pos(Pos::new(h, v))
}

/// How a chart panel looks: its caption, margins, axis areas and grid.
struct Panel<'a> {
    /// The caption above the plot.
    caption: String,
    /// The caption's font size.
    caption_size: u32,
    /// Margins around the panel: top, bottom, left, right.
    margins: [u32; 4],
    /// Height of the x axis' label area.
    x_label_area: u32,
    /// Width of the y axis' label area.
    y_label_area: u32,
    /// The x axis' description.
    x_desc: String,
    /// The y axis' description, if any.
    y_desc: Option<&'a str>,
    /// The x axis' tick labels by [`fmt_tick`] (else the coordinate's own
    /// formatter), with vertical grid lines; without: no vertical grid.
    x_numeric: bool,
    /// The number of y tick labels, if not plotters' default.
    y_labels: Option<usize>,
    /// Font size of the axis descriptions.
    axis_desc_size: u32,
    /// Colour of the light grid lines.
    light_line: RGBColor,
}

/// Builds a panel's chart on `area` with x coordinates `x` and y range `y`,
/// and draws its axes and grid (y ticks by [`fmt_tick`]).
fn panel<'a, DB, X>(
    area: &'a DrawingArea<DB, Shift>,
    p: &Panel<'_>,
    x: X,
    y: Range<f64>,
) -> Result<ChartContext<'a, DB, Cartesian2d<X::CoordDescType, RangedCoordf64>>, String>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let [top, bottom, left, right] = p.margins;
    let (w, _) = area.dim_in_pixel();
    let (lines, size) = fit_title(&p.caption, w, p.caption_size);
    let line_h = (size * 5).div_ceil(4);
    let strip = top + line_h * lines.len() as u32 + 4;
    let style = (FONT, size)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Top));
    for (i, line) in lines.into_iter().enumerate() {
        let y = (top + line_h * i as u32) as i32;
        area.draw(&Text::new(line, ((w / 2) as i32, y), style.clone()))
            .map_err(msg)?;
    }
    let mut chart = ChartBuilder::on(area)
        .margin_top(strip)
        .margin_bottom(bottom)
        .margin_left(left)
        .margin_right(right)
        .x_label_area_size(p.x_label_area)
        .y_label_area_size(p.y_label_area)
        .build_cartesian_2d(x, y)
        .map_err(msg)?;
    let tick = |v: &f64| fmt_tick(*v);
    let mut mesh = chart.configure_mesh();
    if p.x_numeric {
        mesh.x_label_formatter(&tick);
    } else {
        mesh.disable_x_mesh();
    }
    if let Some(desc) = p.y_desc {
        mesh.y_desc(desc);
    }
    if let Some(n) = p.y_labels {
        mesh.y_labels(n);
    }
    mesh.x_desc(p.x_desc.as_str())
        .y_label_formatter(&tick)
        .max_light_lines(1)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, p.axis_desc_size))
        .light_line_style(p.light_line)
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(msg)?;
    Ok(chart)
}

/// An axis range covering the finite `values` and `floor`, padded so that it
/// is never empty (all-equal or no values) and has headroom at the top.
pub(super) fn padded_range(values: impl IntoIterator<Item = f64>, floor: f64) -> (f64, f64) {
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

/// The average advance of a sans-serif character, in font sizes: a
/// generous estimate (DejaVu Sans, the usual fallback, averages about 0.55
/// over English text), so a line of [`max_title_chars`] characters fits.
const CHAR_WIDTH: f64 = 0.6;

/// How many characters of a title in `font_size` fit in `width` pixels,
/// with 8 pixels to spare on each side.
pub(super) fn max_title_chars(width: u32, font_size: u32) -> usize {
    let usable = f64::from(width.saturating_sub(16));
    ((usable / (CHAR_WIDTH * f64::from(font_size))).floor() as usize).max(8)
}

/// The smallest font size a one-line caption is shrunk to.
const MIN_ONE_LINE: u32 = 13;

/// A caption's lines and font size in `width` pixels: one line at the
/// largest size from `size` down to [`MIN_ONE_LINE`] at which it fits,
/// else lines of [`wrap_title`] at `min(size, 14)`. Never cut.
pub(super) fn fit_title(s: &str, width: u32, size: u32) -> (Vec<String>, u32) {
    let s = one_line(s);
    let len = s.chars().count();
    for sz in (MIN_ONE_LINE.min(size)..=size).rev() {
        if len <= max_title_chars(width, sz) {
            return (vec![s], sz);
        }
    }
    let sz = size.min(14);
    (wrap_title(&s, max_title_chars(width, sz)), sz)
}

/// Breaks a title into lines of at most `max` characters at spaces (a word
/// longer than `max` is split), so that the whole title is shown.
pub(super) fn wrap_title(s: &str, max: usize) -> Vec<String> {
    let max = max.max(1);
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in one_line(s).split_whitespace() {
        let mut word: Vec<char> = word.chars().collect();
        while word.len() > max {
            if !line.is_empty() {
                lines.push(std::mem::take(&mut line));
            }
            lines.push(word.drain(..max).collect());
        }
        let word: String = word.into_iter().collect();
        let needed = line.chars().count() + usize::from(!line.is_empty()) + word.chars().count();
        if needed > max && !line.is_empty() {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(&word);
    }
    if !line.is_empty() || lines.is_empty() {
        lines.push(line);
    }
    lines
}

/// Shortens a title to at most `max` characters with an ellipsis.
pub(super) fn clip_title(s: &str, max: usize) -> String {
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
pub(super) fn fmt_tick(y: f64) -> String {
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

// ------------------------------------------------------------ the measures

/// Renders the measures chart: one panel per measure.
pub(super) fn render_measures_svg(data: &ReportData) -> Result<String, String> {
    render_svg(MEASURES_SIZE, |root| {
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
        Ok(())
    })
}

/// The chart's title and its legend, in the strip above the panels.
fn draw_measures_header<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    data: &ReportData,
) -> Result<(), String> {
    let title = format!("SELF vs GUIDE ({})", super::run_phrase(data, "min"));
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
    let style = note_style(18, HPos::Center, VPos::Center);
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
    let style = Panel {
        caption: m.display_title().to_owned(),
        caption_size: 17,
        margins: [6, 4, 8, 16],
        x_label_area: 48,
        y_label_area: 64,
        x_desc: desc,
        y_desc: Some(m.unit()),
        x_numeric: false,
        y_labels: Some(6),
        axis_desc_size: 13,
        light_line: RGBColor(235, 235, 235),
    };
    let mut chart = panel(area, &style, BarSlots, y_lo..y_hi)?;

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
                // The measures are counts: a whisker of a non-negative
                // mean stops at 0, never below.
                let floor = if sum.mean >= 0.0 { 0.0 } else { y_lo };
                let bottom = (sum.mean - sum.sd).max(floor).max(y_lo);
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
            let style = note_style(14, HPos::Center, VPos::Bottom);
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

// ------------------------------------------------------- the learning curves

/// Renders the learning curves: tasks and goal encounters over time.
pub(super) fn render_curves_svg(data: &ReportData) -> Result<String, String> {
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
    render_svg(CURVES_SIZE, |root| {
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
        )
    })
}

/// One sample of a curve: (minute, mean, sd).
pub(super) type CurvePoint = (f64, f64, f64);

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

/// The ±1 sd band of a curve as a polygon (upper edge forward, lower edge
/// back). The curves are counts (tasks, encounters), so the lower edge is
/// clamped at 0: a count is never negative.
pub(super) fn sd_band(pts: &[CurvePoint]) -> Vec<(f64, f64)> {
    pts.iter()
        .map(|(t, m, s)| (*t, m + s))
        .chain(pts.iter().rev().map(|(t, m, s)| (*t, (m - s).max(0.0))))
        .collect()
}

/// The y range of a panel of count curves: from 0 (bands clamped there)
/// to the top of the highest band, padded.
fn curve_y_range(points: &[(&Curve, Vec<CurvePoint>)]) -> (f64, f64) {
    let (lo, hi) = padded_range(
        points
            .iter()
            .flat_map(|(_, p)| sd_band(p).into_iter().map(|(_, y)| y)),
        0.0,
    );
    (lo.max(0.0), hi)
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
    let (y_lo, y_hi) = curve_y_range(&points);

    let style = Panel {
        caption: title.to_owned(),
        caption_size: 20,
        margins: [14; 4],
        x_label_area: 44,
        y_label_area: 58,
        x_desc: "session time (minutes)".to_owned(),
        y_desc: Some(y_desc),
        x_numeric: true,
        y_labels: None,
        axis_desc_size: 15,
        light_line: RGBColor(238, 238, 238),
    };
    let mut chart = panel(area, &style, x_min..x_max, y_lo..y_hi)?;

    let mut labelled = false;
    for (curve, pts) in &points {
        if pts.is_empty() {
            continue;
        }
        let color = color_of(&curve.label);
        if pts.iter().any(|(_, _, s)| *s > 0.0) {
            let band: Vec<(f64, f64)> = sd_band(pts)
                .into_iter()
                .map(|(t, y)| (t, y.clamp(y_lo, y_hi)))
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
        let style = note_style(18, HPos::Center, VPos::Center);
        let middle = ((x_min + x_max) / 2.0, (y_lo + y_hi) / 2.0);
        chart
            .draw_series(std::iter::once(Text::new("No data", middle, style)))
            .map_err(msg)?;
    }
    Ok(())
}
