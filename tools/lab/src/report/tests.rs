//! Tests of the report: files, tables, statistics, degenerate data, formatting.

use super::markdown::escape_cell;
use super::svg::{clip_title, fmt_tick, padded_range};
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
        paper_d: None,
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
        subjects: Default::default(),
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
    // Cohen's d with the pooled sd and its interval; no paper d in this data.
    assert!(
        line.contains("| 3.33 [1.94, 4.72] | n/a | as paper |"),
        "{line}"
    );
    let cells = line.matches('|').count();
    assert_eq!(cells, 12);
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
        subjects: Default::default(),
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

/// Every text element of an SVG, unescaped enough for plain titles.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = t.split_once('>')?.1;
            Some(body.split_once("</text>")?.0.trim().to_string())
        })
        .collect()
}

#[test]
fn measure_titles_are_shown_whole_and_fit_their_panels() {
    use super::svg::{fit_title, max_title_chars};
    let goals = ["blue".to_string(), "open".to_string()];
    let mut data = data();
    data.measures = sge_sim::experiment::measure_defs(&goals)
        .into_iter()
        .map(|d| MeasureRow {
            name: d.name,
            title: d.title,
            self_values: vec![2.0, 3.0, 4.0],
            guide_values: vec![1.0, 2.0],
            paper_self: 3.0,
            paper_guide: 1.5,
            expect_self_greater: true,
            paper_d: None,
        })
        .collect();
    let tmp = TempDir::new("titles");
    let files = write_report(&tmp.0, &data).unwrap();
    let svg = std::fs::read_to_string(&files[1]).unwrap();
    let texts = svg_texts(&svg);
    assert!(!svg.contains('…'), "a title was cut");
    // Three panels across 1200 px, titles at 17 px or smaller.
    for m in &data.measures {
        let (lines, size) = fit_title(&m.title, 400, 17);
        assert!((13..=17).contains(&size), "{size}");
        assert_eq!(lines.join(" "), m.title);
        let max = max_title_chars(400, size);
        for l in &lines {
            assert!(l.chars().count() <= max, "{l:?} longer than {max}");
            assert!(texts.iter().any(|t| t == l), "{l:?} not drawn: {texts:?}");
        }
    }
    // The y axes say what is counted.
    for unit in ["actions", "tasks", "suite states"] {
        assert!(texts.iter().any(|t| t == unit), "no y label {unit:?}");
    }
}

#[test]
fn wrapping_keeps_every_word() {
    use super::svg::wrap_title;
    assert_eq!(wrap_title("a bb ccc", 4), ["a bb", "ccc"]);
    assert_eq!(wrap_title("abcdefgh", 3), ["abc", "def", "gh"]);
    assert_eq!(wrap_title("", 5), [""]);
}

#[test]
fn sd_bands_of_counts_stop_at_zero() {
    use super::svg::sd_band;
    let pts = [(0.0, 0.5, 2.0), (1.0, 1.0, 3.0)];
    let band = sd_band(&pts);
    assert!(band.iter().all(|(_, y)| *y >= 0.0), "{band:?}");
    assert_eq!(band[0], (0.0, 2.5));
    let mut data = data();
    data.task_curves = vec![Curve {
        label: "SELF".into(),
        minutes: vec![1.0, 2.0, 3.0],
        mean: vec![0.2, 0.5, 1.0],
        sd: vec![1.0, 2.0, 2.5],
    }];
    let tmp = TempDir::new("clamp");
    let files = write_report(&tmp.0, &data).unwrap();
    let svg = std::fs::read_to_string(&files[2]).unwrap();
    // No negative tick on any axis: the range starts at 0.
    let negative: Vec<String> = svg_texts(&svg)
        .into_iter()
        .filter(|t| t.starts_with('-') && t.len() > 1)
        .collect();
    assert!(negative.is_empty(), "{negative:?}");
}
