//! The Markdown report: the run, Table 2 with the statistics, the charts'
//! links, the extra tables and the notes.

use std::fmt::Write as _;

use super::{
    fmt_df, fmt_num, fmt_p, fmt_paper, mean_sd_cell, minutes_phrase, one_line, run_phrase,
    MeasureRow, ReportData, Subjects, CURVES_FILE, MEASURES_FILE,
};

/// Renders the Markdown report of `report.md`, which links the charts
/// written beside it.
pub fn render_markdown(data: &ReportData) -> String {
    render(data, true)
}

/// Renders the Markdown report for the terminal: no chart is written
/// there, so it links none and says how to get them.
pub fn render_markdown_text(data: &ReportData) -> String {
    render(data, false)
}

fn render(data: &ReportData, charts: bool) -> String {
    let mut md = String::new();
    // `write!` into a String cannot fail.
    let _ = writeln!(md, "# {}\n", one_line(&data.title));
    let teacher = one_line(&data.teacher).replace('`', "'");
    let box_name = one_line(&data.box_name).replace('`', "'");
    match data.subjects {
        Subjects::Simulated => {
            let _ = writeln!(
                md,
                "**Run:** {} per condition, seed {}, {} per session, teacher `{teacher}`, box `{box_name}`.\n",
                super::plural(data.sessions, "session"),
                data.seed,
                minutes_phrase(data.minutes),
            );
        }
        Subjects::People { .. } => {
            let _ = writeln!(
                md,
                "**Study:** {} per session, teacher `{teacher}`, box `{box_name}`.\n",
                run_phrase(data, ""),
            );
        }
    }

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
            "d [95% CI]",
            "paper d",
            "direction",
        ];
        let rows: Vec<Vec<String>> = data
            .measures
            .iter()
            .map(|m| measure_cells(m, data.expected_n()))
            .collect();
        push_table(&mut md, &header.map(String::from), &rows);
        let _ = writeln!(
            md,
            "\nWelch's t-test of SELF against GUIDE (t > 0: SELF greater); p is \
             one-sided in the direction the paper argues for, `*` marks p < .05. \
             \"as paper\" means the means differ in that direction. d is Cohen's d \
             (pooled sd), positive in that direction, with a normal-approximation \
             95% interval; the paper's d is |t(19)|·sqrt(1/10 + 1/9) from its t-tests \
             of 10 SELF and 9 GUIDE sessions. A cell's n= counts the sessions with a \
             value when some had none.\n"
        );
    }

    let _ = writeln!(md, "## Charts\n");
    if charts {
        let _ = writeln!(
            md,
            "![Measures: SELF and GUIDE means with ±1 sd, paper values as diamonds]({MEASURES_FILE})\n"
        );
        let _ = writeln!(
            md,
            "![Learning curves: tasks and goal encounters over session time]({CURVES_FILE})\n"
        );
    } else {
        let _ = writeln!(
            md,
            "_The charts ({MEASURES_FILE}, {CURVES_FILE}) are written with `--report DIR`._\n"
        );
    }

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
fn measure_cells(m: &MeasureRow, (self_n, guide_n): (usize, usize)) -> Vec<String> {
    let s = m.stats();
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
        mean_sd_cell(&s.self_, self_n),
        mean_sd_cell(&s.guide, guide_n),
        t,
        df,
        p,
        fmt_paper(m.paper_self),
        fmt_paper(m.paper_guide),
        s.d.map_or_else(
            || "n/a".to_string(),
            |e| format!("{} [{}, {}]", fmt_num(e.d), fmt_num(e.lo), fmt_num(e.hi)),
        ),
        m.paper_d.map_or_else(|| "n/a".to_string(), fmt_num),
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
pub(super) fn escape_cell(s: &str) -> String {
    one_line(s).replace('|', "\\|")
}
