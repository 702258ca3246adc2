//! `sge experiment`: one seed or a seed sweep (`--seeds A..B`), the JSON
//! summary and the report, with a progress bar per phase.
//!
//! # Examples
//! ```
//! use sge_tools::experiment_cmd::parse_seeds;
//! assert_eq!(parse_seeds("3..5").unwrap(), [3, 4, 5]);
//! assert!(parse_seeds("5..3").is_err());
//! ```

use std::path::Path;

use anyhow::{bail, Context, Result};
use sge_sim::calibration::calibration_table;
use sge_sim::comparisons::{comparisons, Table};
use sge_sim::experiment::{run_condition, suites, ExperimentSpec};
use sge_sim::sweep::{run_sweep, summarize_sweep};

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

fn bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} sessions ({what})"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// Sessions whose post-evaluation is the same with and without
/// generalization, over `ex`'s sessions in both conditions.
fn generalization_effect(ex: &ExperimentSpec) -> Result<Table> {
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
/// passes, writes the JSON and the report.
pub fn run(
    ex: &ExperimentSpec,
    seeds: &[u64],
    json: Option<&Path>,
    report: Option<&Path>,
    calibration: bool,
) -> Result<()> {
    if ex.sessions == 0 {
        bail!("--sessions must be at least 1");
    }
    if seeds.is_empty() {
        bail!("no seeds to run");
    }
    let t0 = std::time::Instant::now();
    let b = bar((seeds.len() * 2 * ex.sessions) as u64, "experiment");
    let runs = run_sweep(ex, seeds, &|| b.inc(1))?;
    b.finish_and_clear();
    let elapsed = t0.elapsed().as_secs_f64();
    let summary = summarize_sweep(ex, &runs);
    println!(
        "{} seed(s) × {} SELF and {} GUIDE sessions of {} min in {elapsed:.1} s",
        seeds.len(),
        ex.sessions,
        ex.sessions,
        ex.minutes
    );
    for r in &summary.pooled {
        let c = &r.check;
        println!(
            "{:<30} SELF {:>6.2}  GUIDE {:>6.2}  d {:>5}  paper d {:>5}  seeds passing {}/{}{}",
            r.def.name,
            c.self_.mean,
            c.guide.mean,
            c.d.map_or("n/a".into(), |e| format!("{:.2}", e.d)),
            r.paper_d.map_or("n/a".into(), |d| format!("{d:.2}")),
            r.seeds_passing,
            seeds.len(),
            if r.def.scored { "" } else { "  (not scored)" }
        );
    }
    println!("all six pass on {}/{} seeds", summary.all_pass, seeds.len());
    let mut calib = None;
    if report.is_some() && calibration {
        let n = sge_sim::calibration::variants(ex).len();
        let b = bar(
            (n * seeds.len() * 2 * ex.sessions) as u64,
            "calibration sweep",
        );
        calib = Some(calibration_table(ex, seeds, &|| b.inc(1))?);
        b.finish_and_clear();
    }
    if let Some(p) = json {
        let text = if seeds.len() == 1 {
            let j = crate::summary::to_json(ex, &runs[0].1, elapsed);
            serde_json::to_string_pretty(&j)?
        } else {
            let j = crate::summary::sweep_json(ex, seeds, summary.clone(), calib.clone(), elapsed);
            serde_json::to_string_pretty(&j)?
        };
        std::fs::write(p, text).with_context(|| format!("writing {}", p.display()))?;
        println!("results written to {}", p.display());
    }
    if let Some(dir) = report {
        let first = ExperimentSpec {
            seed: seeds[0],
            ..ex.clone()
        };
        let mut tables = crate::summary::sweep_tables(&summary);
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
            crate::summary::report_data(&first, &runs[0].1, tables, notes)
        } else {
            crate::summary::sweep_report_data(ex, &runs, tables, notes)
        };
        for f in crate::report::write_report(dir, &data)? {
            println!("report: {}", f.display());
        }
    }
    Ok(())
}
