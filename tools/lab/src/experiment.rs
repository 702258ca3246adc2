//! `sge experiment`: one seed or a seed sweep (`--seeds A..B`), the JSON
//! results and the report, with a progress bar per phase.
//!
//! # Examples
//! ```
//! use sge_lab::experiment::parse_seeds;
//! assert_eq!(parse_seeds("3..5").unwrap(), [3, 4, 5]);
//! assert!(parse_seeds("5..3").is_err());
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use sge_sim::calibration::calibration_table;
use sge_sim::comparisons::{comparisons, Table};
use sge_sim::experiment::{
    experiment_goals, run_condition, suites, ExperimentError, ExperimentOutcome, ExperimentSpec,
};
use sge_sim::sweep::{run_sweep, summarize_sweep, SweepSummary};
use sge_sim_teacher::TeacherStyle;

use crate::inputs::{load_box, teacher_style, InputError};
use crate::ticker::{Progress, SharedLines};

/// The options of `sge experiment`.
#[derive(Debug, Clone, clap::Args)]
pub struct ExperimentArgs {
    /// Sessions per condition.
    #[arg(long, default_value_t = 10)]
    pub sessions: usize,
    /// The experiment's seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A seed sweep: the experiment once per seed A..B (inclusive), e.g. `1..12`.
    #[arg(long, conflicts_with = "seed")]
    pub seeds: Option<String>,
    /// With --report: leave out the calibration sweep (seconds per action, start state, nudges).
    #[arg(long)]
    pub no_calibration: bool,
    /// Minutes of simulated time per session.
    #[arg(long, default_value_t = 25.0)]
    pub minutes: f64,
    /// The GUIDE condition's teacher.
    #[arg(long, default_value = "paper", value_parser = teacher_style())]
    pub teacher: TeacherStyle,
    /// A puzzle box file (default: the paper's box).
    #[arg(long = "box")]
    pub box_file: Option<PathBuf>,
    /// A learner configuration file.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The goals taught and measured (box labels; the first two are the measures' T_Blue and T_Open).
    #[arg(long, value_delimiter = ',')]
    pub goals: Option<Vec<String>>,
    /// Write the results as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write a Markdown report with SVG charts into this folder.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Ablation: no task generalization (R6).
    #[arg(long)]
    pub no_generalization: bool,
    /// Ablation: the Novelty behavior never runs on its own (R7.1).
    #[arg(long)]
    pub no_novelty: bool,
    /// Ablation: social triggers add no weight (R7.4).
    #[arg(long)]
    pub no_social_boost: bool,
}

/// Why `sge experiment` failed.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentCommandError {
    /// A box or learner configuration file is unusable.
    #[error(transparent)]
    Input(#[from] InputError),
    /// `--seeds` does not name a seed range.
    #[error("--seeds: {0}")]
    Seeds(String),
    /// `--sessions 0`.
    #[error("--sessions must be at least 1")]
    NoSessions,
    /// The experiment could not run (box, grammar, learner).
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// The JSON could not be made.
    #[error("cannot encode the results as JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// `--json` could not be written.
    #[error("cannot write {path}: {source}; check that its folder exists and is writable")]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// `--report` could not be written.
    #[error(transparent)]
    Report(#[from] crate::report::ReportWriteError),
    /// The results could not be printed (stdout closed).
    #[error("cannot print the results: {0}")]
    Print(#[from] std::io::Error),
}

/// Where `sge experiment` writes: the results (stdout) and the progress.
pub struct Console<'a> {
    /// The results: the table of passes, the files written, the wall time.
    pub out: &'a mut dyn Write,
    /// The progress of each phase: `None` for stderr (a bar on a terminal,
    /// else a line per finished session), or lines into this writer.
    pub progress: Option<SharedLines>,
}

impl Console<'_> {
    fn progress(&self, total: usize, what: &str) -> Progress {
        match &self.progress {
            None => Progress::stderr(total as u64, what),
            Some(lines) => Progress::lines(total as u64, what, Box::new(lines.clone())),
        }
    }
}

impl ExperimentArgs {
    /// The experiment these options ask for: the box, the learner
    /// configuration (the experiment's defaults overlaid by `--config`,
    /// then the ablations), the goals.
    ///
    /// # Errors
    /// [`ExperimentCommandError::Input`].
    pub fn spec(&self) -> Result<ExperimentSpec, ExperimentCommandError> {
        let spec = load_box(self.box_file.as_deref())?;
        // The experiment's defaults (the paper's timing), overlaid by the file.
        let mut learner = ExperimentSpec::learner_defaults();
        if let Some(p) = self.config.as_deref() {
            learner = crate::inputs::overlay_config(learner, p)?;
        }
        learner.generalization_enabled &= !self.no_generalization;
        learner.novelty_enabled &= !self.no_novelty;
        if self.no_social_boost {
            learner.social_boost = 0.0;
        }
        let goals = self
            .goals
            .clone()
            .unwrap_or_else(|| experiment_goals(&spec));
        Ok(ExperimentSpec {
            sessions: self.sessions,
            seed: self.seed,
            minutes: self.minutes,
            teacher: self.teacher,
            spec,
            learner,
            goals,
            ..Default::default()
        })
    }
}

/// Runs `sge experiment`.
///
/// # Errors
/// [`ExperimentCommandError`].
pub fn command(args: &ExperimentArgs) -> Result<(), ExperimentCommandError> {
    let ex = args.spec()?;
    let seeds = match args.seeds.as_deref() {
        Some(text) => parse_seeds(text).map_err(ExperimentCommandError::Seeds)?,
        None => vec![args.seed],
    };
    run(
        &ex,
        &seeds,
        args.json.as_deref(),
        args.report.as_deref(),
        !args.no_calibration,
    )
}

/// Parses `A..B` (inclusive, A ≤ B, at most 10 000 seeds) or a single seed.
pub fn parse_seeds(text: &str) -> Result<Vec<u64>, String> {
    let num = |s: &str| {
        s.trim()
            .parse::<u64>()
            .map_err(|e| format!("{s:?} is not a seed: {e}"))
    };
    let (a, b) = match text.split_once("..") {
        Some((a, b)) => (num(a)?, num(b.trim_start_matches('='))?),
        None => {
            let a = num(text)?;
            (a, a)
        }
    };
    if b < a {
        return Err(format!("empty seed range {text:?}: {b} < {a}"));
    }
    if b - a >= 10_000 {
        return Err(format!("seed range {text:?} has more than 10000 seeds"));
    }
    Ok((a..=b).collect())
}

/// Sessions whose post-evaluation is the same with and without
/// generalization, over `ex`'s sessions in both conditions.
fn generalization_effect(ex: &ExperimentSpec) -> Result<Table, ExperimentError> {
    let suites = suites(ex)?;
    let mut off = ex.clone();
    off.learner.generalization_enabled = false;
    let mut rows = Vec::new();
    for guided in [false, true] {
        let a = run_condition(ex, &suites, guided, ex.teacher, &|| {})?;
        let b = run_condition(&off, &suites, guided, ex.teacher, &|| {})?;
        let same = a
            .iter()
            .zip(&b)
            .filter(|(x, y)| x.trials == y.trials)
            .count();
        let gens: usize = a
            .iter()
            .map(|s| {
                s.log
                    .tasks
                    .iter()
                    .filter(|t| t.kind == "generalized")
                    .count()
            })
            .sum();
        rows.push(vec![
            if guided { "GUIDE" } else { "SELF" }.to_string(),
            format!("{same}/{}", a.len()),
            gens.to_string(),
        ]);
    }
    Ok(Table {
        title: format!(
            "Does generalization change the post-evaluation? (seed {})",
            ex.seed
        ),
        header: [
            "condition",
            "sessions with the same post-evaluation with --no-generalization",
            "generalizations in the full system",
        ]
        .map(String::from)
        .to_vec(),
        rows,
        note: None,
    })
}

/// Runs the experiment for every seed of `seeds`, prints the table of
/// passes, writes the JSON and the report (on stdout, progress on stderr).
pub fn run(
    ex: &ExperimentSpec,
    seeds: &[u64],
    json: Option<&Path>,
    report: Option<&Path>,
    calibration: bool,
) -> Result<(), ExperimentCommandError> {
    let mut stdout = std::io::stdout().lock();
    let mut console = Console {
        out: &mut stdout,
        progress: None,
    };
    run_with(ex, seeds, json, report, calibration, &mut console)
}

/// [`run`] writing to `console`. The last line is the wall time of the
/// whole command: the sessions, and with `--report` the calibration sweep,
/// the generalization check and the comparisons, which take most of it.
pub fn run_with(
    ex: &ExperimentSpec,
    seeds: &[u64],
    json: Option<&Path>,
    report: Option<&Path>,
    calibration: bool,
    console: &mut Console<'_>,
) -> Result<(), ExperimentCommandError> {
    if ex.sessions == 0 {
        return Err(ExperimentCommandError::NoSessions);
    }
    if seeds.is_empty() {
        return Err(ExperimentCommandError::Seeds("no seeds to run".into()));
    }
    let t0 = Instant::now();
    let p = console.progress(seeds.len() * 2 * ex.sessions, "experiment");
    let runs = run_sweep(ex, seeds, &|| p.tick())?;
    p.finish();
    let sessions_s = t0.elapsed().as_secs_f64();
    let summary = summarize_sweep(ex, &runs);
    print_passes(console.out, ex, seeds, &summary, sessions_s)?;
    let mut calib = None;
    if report.is_some() && calibration {
        calib = Some(calibration_sweep(console, ex, seeds)?);
    }
    if let Some(p) = json {
        let elapsed = t0.elapsed().as_secs_f64();
        write_json(
            console.out,
            p,
            ex,
            seeds,
            &runs,
            &summary,
            calib.as_ref(),
            elapsed,
        )?;
    }
    if let Some(dir) = report {
        write_sweep_report(console.out, dir, ex, seeds, &runs, &summary, calib, t0)?;
    }
    let wall = t0.elapsed().as_secs_f64();
    if report.is_some() {
        writeln!(
            console.out,
            "done in {wall:.1} s wall time ({sessions_s:.1} s the sessions, {:.1} s the report)",
            wall - sessions_s
        )?;
    } else {
        writeln!(console.out, "done in {wall:.1} s wall time")?;
    }
    Ok(())
}

/// Prints the sweep's size and, per measure, the pooled means, the effect
/// sizes and the seeds passing.
fn print_passes(
    out: &mut dyn Write,
    ex: &ExperimentSpec,
    seeds: &[u64],
    summary: &SweepSummary,
    elapsed: f64,
) -> std::io::Result<()> {
    writeln!(
        out,
        "{} seed(s) × {} SELF and {} GUIDE sessions of {} min, run in {elapsed:.1} s",
        seeds.len(),
        ex.sessions,
        ex.sessions,
        ex.minutes
    )?;
    for r in &summary.pooled {
        let c = &r.check;
        writeln!(
            out,
            "{:<30} SELF {:>6.2}  GUIDE {:>6.2}  d {:>5}  paper d {:>5}  seeds passing {}/{}{}",
            r.def.name,
            c.self_.mean,
            c.guide.mean,
            c.d.map_or("n/a".into(), |e| format!("{:.2}", e.d)),
            r.paper_d.map_or("n/a".into(), |d| format!("{d:.2}")),
            r.seeds_passing,
            seeds.len(),
            if r.def.scored { "" } else { "  (not scored)" }
        )?;
    }
    writeln!(
        out,
        "all six pass on {}/{} seeds",
        summary.all_pass,
        seeds.len()
    )
}

/// The calibration sweep's table, with its progress bar.
fn calibration_sweep(
    console: &Console<'_>,
    ex: &ExperimentSpec,
    seeds: &[u64],
) -> Result<Table, ExperimentError> {
    let n = sge_sim::calibration::variants(ex).len();
    let p = console.progress(n * seeds.len() * 2 * ex.sessions, "calibration sweep");
    let table = calibration_table(ex, seeds, &|| p.tick())?;
    p.finish();
    Ok(table)
}

/// Writes the results as JSON to `p`: one seed's results, or the sweep's
/// summary.
#[allow(clippy::too_many_arguments)] // the pieces of one result, each used once
fn write_json(
    out: &mut dyn Write,
    p: &Path,
    ex: &ExperimentSpec,
    seeds: &[u64],
    runs: &[(u64, ExperimentOutcome)],
    summary: &SweepSummary,
    calib: Option<&Table>,
    elapsed: f64,
) -> Result<(), ExperimentCommandError> {
    let text = if seeds.len() == 1 {
        let j = crate::results::to_json(ex, &runs[0].1, elapsed);
        serde_json::to_string_pretty(&j)?
    } else {
        let j = crate::results::sweep_json(ex, seeds, summary.clone(), calib.cloned(), elapsed);
        serde_json::to_string_pretty(&j)?
    };
    std::fs::write(p, text).map_err(|source| ExperimentCommandError::Write {
        path: p.to_path_buf(),
        source,
    })?;
    writeln!(out, "results written to {}", p.display())?;
    Ok(())
}

/// Writes the report into `dir`: the sweep's tables, the generalization
/// effect, the calibration sweep and the comparisons of the first seed.
#[allow(clippy::too_many_arguments)] // the pieces of one result, each used once
fn write_sweep_report(
    out: &mut dyn Write,
    dir: &Path,
    ex: &ExperimentSpec,
    seeds: &[u64],
    runs: &[(u64, ExperimentOutcome)],
    summary: &SweepSummary,
    calib: Option<Table>,
    t0: Instant,
) -> Result<(), ExperimentCommandError> {
    let first = ExperimentSpec {
        seed: seeds[0],
        ..ex.clone()
    };
    let mut tables = crate::results::sweep_tables(summary);
    if seeds.len() == 1 {
        tables.remove(0);
        tables.remove(0);
    }
    tables.push(generalization_effect(&first)?);
    tables.extend(calib);
    let mut more = comparisons(&first)?;
    for t in &mut more {
        t.title = format!("{} (seed {})", t.title, seeds[0]);
    }
    tables.extend(more);
    let range = if seeds.len() == 1 {
        format!("--seed {}", seeds[0])
    } else {
        format!("--seeds {}..{}", seeds[0], seeds[seeds.len() - 1])
    };
    let notes = vec![format!(
        "Generated by `sge experiment --sessions {} {range} --minutes {} --teacher {} --report DIR` in {:.1} s \
         (calibration sweep and comparisons included). Seconds per action {}, start {:?}, nudge probability {}. \
         p is one-sided in the paper's direction (Welch's t-test).",
        ex.sessions,
        ex.minutes,
        ex.teacher.name(),
        t0.elapsed().as_secs_f64(),
        ex.learner.action_seconds,
        ex.initial,
        ex.nudge.probability,
    )];
    let data = if seeds.len() == 1 {
        crate::results::report_data(&first, &runs[0].1, tables, notes)
    } else {
        crate::results::sweep_report_data(ex, runs, tables, notes)
    };
    for f in crate::report::write_report(dir, &data)? {
        writeln!(out, "report: {}", f.display())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wall_time_is_the_whole_commands_and_progress_goes_line_by_line() {
        let ex = ExperimentSpec {
            sessions: 1,
            minutes: 1.0,
            ..ExperimentSpec::default()
        };
        let dir = std::env::temp_dir().join(format!("sge-exp-wall-{}", std::process::id()));
        let lines = SharedLines::default();
        let mut out = Vec::new();
        let t0 = Instant::now();
        {
            let mut console = Console {
                out: &mut out,
                progress: Some(lines.clone()),
            };
            run_with(&ex, &[1], None, Some(&dir), true, &mut console).unwrap();
        }
        let measured = t0.elapsed().as_secs_f64();
        let _ = std::fs::remove_dir_all(&dir);
        let text = String::from_utf8(out).unwrap();
        let last = text.lines().last().unwrap();
        let wall: f64 = last
            .strip_prefix("done in ")
            .and_then(|r| r.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no wall time in {last:?}\n{text}"));
        // One decimal printed: within 0.1 s of what the test measured.
        assert!(
            wall <= measured + 0.05 && wall >= measured - 0.15,
            "printed {wall} s, measured {measured:.2} s\n{text}"
        );
        let progress = lines.text();
        assert!(
            progress.contains("experiment: session 1/2 done"),
            "{progress}"
        );
        assert!(
            progress.contains("experiment: session 2/2 done"),
            "{progress}"
        );
        assert!(
            progress.contains("calibration sweep: session 1/"),
            "{progress}"
        );
    }
}
