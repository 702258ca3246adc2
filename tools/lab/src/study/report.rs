//! `sge study report DIR…`: the participants of a study aggregated as
//! `sge experiment` aggregates its sessions — the same measures, the same
//! Welch t-tests between SELF and GUIDE, the same Markdown tables (printed,
//! and with `--report DIR` written with the SVG charts) — and, with
//! `--compare-sim N`, the simulated experiment's rows beside the human ones.
//!
//! Each `DIR` is a study folder (its participant folders are read) or one
//! participant's folder; a participant is a folder with `measures.json`.

use std::path::PathBuf;

use sge_hal::puzzle_box::BoxSpec;
use sge_sim::comparisons::{condition_header, condition_row, Table};
use sge_sim::experiment::{
    experiment_goals, run_experiment, suites, ExperimentOutcome, ExperimentSpec, MeasureValues,
};
use sge_sim::stats::welch_t;

use super::files::{self, names, ParticipantMeasures};
use super::StudyError;
use crate::report::{plural, ReportData, Subjects};
use crate::results::{measure_json, report_data, teacher_rates};

/// The options of `sge study report`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReportArgs {
    /// Study folders (their participant folders are read) or participant folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Also run the simulated experiment, N sessions per condition, and compare.
    #[arg(long, value_name = "N")]
    pub compare_sim: Option<usize>,
    /// The simulated experiment's seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Leave out sessions marked incomplete (stopped early).
    #[arg(long)]
    pub complete_only: bool,
    /// Also write the Markdown report with SVG charts into this folder.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// Every participant under `dirs`, sorted by id.
///
/// # Errors
/// [`StudyError`]: an unreadable folder or measures file, a participant id
/// found twice, or no participant at all.
pub fn load_participants(dirs: &[PathBuf]) -> Result<Vec<ParticipantMeasures>, StudyError> {
    let mut found: Vec<PathBuf> = Vec::new();
    for d in dirs {
        if d.join(names::MEASURES).is_file() {
            found.push(d.join(names::MEASURES));
            continue;
        }
        let entries = std::fs::read_dir(d).map_err(|source| files::StudyFileError::Io {
            path: d.clone(),
            source,
        })?;
        let mut sub: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path().join(names::MEASURES)))
            .filter(|p| p.is_file())
            .collect();
        sub.sort();
        found.extend(sub);
    }
    let mut out = Vec::new();
    for p in &found {
        out.push(files::read_measures(p)?);
    }
    out.sort_by(|a, b| a.participant.cmp(&b.participant));
    if let Some(w) = out
        .windows(2)
        .find(|w| w[0].participant == w[1].participant)
    {
        return Err(StudyError::Usage(format!(
            "participant {} appears twice under {}",
            w[0].participant,
            show(dirs)
        )));
    }
    if out.is_empty() {
        return Err(StudyError::Usage(format!(
            "no participant (a folder with {}) under {}",
            names::MEASURES,
            show(dirs)
        )));
    }
    Ok(out)
}

fn show(dirs: &[PathBuf]) -> String {
    dirs.iter()
        .map(|d| d.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The participants as an experiment's outcome: SELF and GUIDE results,
/// and the post-evaluation suites of the paper's box.
///
/// # Errors
/// [`StudyError::Measures`] if the suites cannot be built.
pub fn outcome(
    participants: &[ParticipantMeasures],
) -> Result<(ExperimentSpec, ExperimentOutcome), StudyError> {
    let pick = |c: &str| {
        participants
            .iter()
            .filter(|p| p.condition == c)
            .enumerate()
            .map(|(i, p)| {
                let mut r = p.result.clone();
                r.index = i;
                r
            })
            .collect::<Vec<_>>()
    };
    let (self_results, guide_results) = (pick("self"), pick("guide"));
    let spec = BoxSpec::paper();
    let minutes = participants
        .iter()
        .map(|p| p.result.log.minutes)
        .fold(0.0, f64::max);
    let minutes = (minutes * 100.0).round() / 100.0;
    let ex = ExperimentSpec {
        sessions: self_results.len().max(guide_results.len()),
        minutes,
        goals: experiment_goals(&spec),
        spec,
        ..ExperimentSpec::default()
    };
    let suites = suites(&ex).map_err(|e| StudyError::Measures(e.to_string()))?;
    Ok((
        ex,
        ExperimentOutcome {
            self_results,
            guide_results,
            suites,
        },
    ))
}

fn fmt(x: Option<f64>) -> String {
    x.filter(|v| v.is_finite())
        .map_or_else(|| "n/a".into(), |v| format!("{v:.2}"))
}

/// The t-test cells of one measure: t (df), one-sided p in the paper's direction.
fn test_cells(m: &MeasureValues) -> [String; 2] {
    let j = measure_json(m);
    [
        match (j.t, j.df) {
            (Some(t), Some(df)) => format!("{t:.2} ({df:.1})"),
            _ => "n/a".into(),
        },
        fmt(j.p),
    ]
}

/// The tables beyond Table 2: the participants, and (with a simulated
/// outcome) the human and simulated rows side by side.
pub fn tables(
    ex: &ExperimentSpec,
    human: &ExperimentOutcome,
    participants: &[ParticipantMeasures],
    sim: Option<(&ExperimentSpec, &ExperimentOutcome)>,
) -> Vec<Table> {
    let mut out = vec![Table {
        title: "Participants".into(),
        header: [
            "participant",
            "condition",
            "complete",
            "minutes",
            "actions",
            "utterances",
            "tasks",
        ]
        .map(String::from)
        .to_vec(),
        rows: participants
            .iter()
            .map(|p| {
                vec![
                    p.participant.clone(),
                    p.condition.clone(),
                    if p.complete { "yes" } else { "NO" }.into(),
                    format!("{:.1}", p.result.log.minutes),
                    p.actions.to_string(),
                    p.utterances.to_string(),
                    p.result.log.final_tasks.len().to_string(),
                ]
            })
            .collect(),
        note: None,
    }];
    let Some((sex, sim)) = sim else { return out };
    let mut rows = vec![
        condition_row("human SELF", &human.self_results, &ex.goals),
        condition_row("human GUIDE", &human.guide_results, &ex.goals),
        condition_row("simulated SELF", &sim.self_results, &sex.goals),
        condition_row("simulated GUIDE", &sim.guide_results, &sex.goals),
    ];
    rows.retain(|r| !r.iter().skip(1).all(|c| c == "no value"));
    out.push(Table {
        title: format!(
            "Human and simulated sessions (simulated: {} per condition, seed {}, {} min)",
            sex.sessions, sex.seed, sex.minutes
        ),
        header: condition_header(&ex.goals),
        rows,
        note: Some(
            "mean (sd) per condition; n= counts the sessions with a value when some had none."
                .into(),
        ),
    });
    let hm = human.measures_for(&ex.goals);
    let sm = sim.measures_for(&sex.goals);
    let rows = hm
        .iter()
        .zip(&sm)
        .map(|(h, s)| {
            let (_, hg) = h.present();
            let (_, sg) = s.present();
            let [ht, hp] = test_cells(h);
            let [st, sp] = test_cells(s);
            let vs = welch_t(&hg, &sg);
            vec![
                h.def.name.clone(),
                ht,
                hp,
                st,
                sp,
                vs.map_or("n/a".into(), |t| format!("{:.2} ({:.1})", t.t, t.df)),
                fmt(vs.map(|t| t.p_two_sided)),
            ]
        })
        .collect();
    out.push(Table {
        title: "SELF vs GUIDE t-tests, human and simulated; human GUIDE vs simulated GUIDE".into(),
        header: [
            "measure",
            "human t (df)",
            "human p",
            "simulated t (df)",
            "simulated p",
            "human GUIDE − simulated GUIDE: t (df)",
            "p (two-sided)",
        ]
        .map(String::from)
        .to_vec(),
        rows,
        note: Some(
            "Welch's t-tests; the SELF vs GUIDE p is one-sided in the paper's direction.".into(),
        ),
    });
    out
}

/// The report's data for human participants: their counts per condition,
/// words for people (a participant, the participants, no simulated
/// teacher unless some GUIDE sessions had one).
pub fn study_report_data(
    ex: &ExperimentSpec,
    human: &ExperimentOutcome,
    participants: &[ParticipantMeasures],
    tables: Vec<Table>,
    sim: Option<&(ExperimentSpec, ExperimentOutcome)>,
) -> ReportData {
    let incomplete = participants.iter().filter(|p| !p.complete).count();
    let (self_n, guide_n) = (human.self_results.len(), human.guide_results.len());
    let notes = vec![format!(
        "Generated by `sge study report` over {} ({self_n} SELF, {guide_n} GUIDE{}). \
         Measures as in `sge experiment`; p is one-sided in the paper's direction (Welch's t-test).",
        plural(participants.len(), "participant"),
        if incomplete > 0 {
            format!(", {incomplete} incomplete")
        } else {
            String::new()
        }
    )];
    let mut data = report_data(ex, human, tables, notes);
    data.title = "Study: SELF vs GUIDE with people".into();
    data.subjects = Subjects::People { self_n, guide_n };
    let stand_ins = participants
        .iter()
        .filter(|p| p.condition == "guide" && p.teacher == "sim")
        .count();
    data.teacher = if stand_ins == 0 {
        "people (sge study)".into()
    } else {
        format!(
            "people (sge study); {stand_ins} GUIDE session(s) taught by the simulated teacher (--teacher sim)"
        )
    };
    for t in &mut data.tables {
        if t.title.starts_with("T_Song") {
            t.note = Some(
                "The paper's teachers never taught T_Song; whether a participant did shows in \
                 their transcript (sessions that heard it)."
                    .into(),
            );
        }
    }
    if let Some(t3) = data.tables.first_mut() {
        t3.title =
            "The teachers' scaffolding per robot action, human GUIDE (paper: Table 3)".into();
        t3.header[1] = "human GUIDE".into();
        if let Some((_, s)) = sim {
            t3.header.push("simulated GUIDE".into());
            for (row, r) in t3.rows.iter_mut().zip(teacher_rates(&s.guide_results)) {
                row.push(format!("{r:.2}"));
            }
        }
        t3.note = Some(
            "Utterances of each kind per robot action completed (a pre-label counts as a label)."
                .into(),
        );
    }
    data
}

/// Runs `sge study report`: prints the Markdown tables and writes `--report`.
///
/// # Errors
/// [`StudyError`].
pub fn command(args: &ReportArgs) -> Result<(), StudyError> {
    let mut participants = load_participants(&args.dirs)?;
    if args.complete_only {
        participants.retain(|p| p.complete);
    }
    let (ex, human) = outcome(&participants)?;
    let sim = match args.compare_sim {
        Some(0) => return Err(StudyError::Usage("--compare-sim must be at least 1".into())),
        Some(n) => {
            let sex = ExperimentSpec {
                sessions: n,
                seed: args.seed,
                ..ExperimentSpec::default()
            };
            let out =
                run_experiment(&sex, |_| {}).map_err(|e| StudyError::Measures(e.to_string()))?;
            Some((sex, out))
        }
        None => None,
    };
    let tables = tables(
        &ex,
        &human,
        &participants,
        sim.as_ref().map(|(s, o)| (s, o)),
    );
    let data = study_report_data(&ex, &human, &participants, tables, sim.as_ref());
    print!("{}", crate::report::render_markdown_text(&data));
    if let Some(dir) = &args.report {
        for f in crate::report::write_report(dir, &data)
            .map_err(|e| StudyError::Measures(e.to_string()))?
        {
            println!("report: {}", f.display());
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use sge_sim::experiment::run_experiment;

    /// `self_n` SELF and `guide_n` GUIDE participants, each a simulated
    /// session of one minute standing in for a person's.
    fn participants(self_n: usize, guide_n: usize) -> Vec<ParticipantMeasures> {
        let ex = ExperimentSpec {
            sessions: self_n.max(guide_n).max(1),
            minutes: 1.0,
            ..ExperimentSpec::default()
        };
        let out = run_experiment(&ex, |_| {}).unwrap();
        let one = |i: usize, condition: &str, r: &sge_sim::experiment::SessionResult| {
            ParticipantMeasures {
                format: 1,
                participant: format!("p{i:02}"),
                condition: condition.into(),
                teacher: "person".into(),
                complete: true,
                measures: vec![],
                teacher_rates: None,
                actions: r.log.actions.len(),
                utterances: r.log.utterances.len(),
                result: r.clone(),
            }
        };
        let mut v: Vec<ParticipantMeasures> = out.self_results[..self_n]
            .iter()
            .enumerate()
            .map(|(i, r)| one(i, "self", r))
            .collect();
        v.extend(
            out.guide_results[..guide_n]
                .iter()
                .enumerate()
                .map(|(i, r)| one(100 + i, "guide", r)),
        );
        v
    }

    fn printed(p: &[ParticipantMeasures]) -> (String, String) {
        let (ex, human) = outcome(p).unwrap();
        let t = tables(&ex, &human, p, None);
        let data = study_report_data(&ex, &human, p, t, None);
        (
            crate::report::render_markdown_text(&data),
            crate::report::render_markdown(&data),
        )
    }

    fn no_nonsense(md: &str) {
        for bad in [
            "NaN",
            "n/a (0.00)",
            "n=0",
            "1 sessions",
            "1 minutes",
            "1 participants",
            "simulated teacher here",
        ] {
            assert!(!md.contains(bad), "{bad:?} in\n{md}");
        }
    }

    #[test]
    fn one_participant_reads_right() {
        let p = participants(1, 0);
        let (text, file) = printed(&p);
        no_nonsense(&text);
        no_nonsense(&file);
        assert!(
            text.contains("1 participant (1 SELF, 0 GUIDE), up to 1 minute per session"),
            "{text}"
        );
        assert!(
            text.contains("over 1 participant (1 SELF, 0 GUIDE)"),
            "{text}"
        );
        assert!(text.contains("no value"), "{text}");
        assert!(text.contains("(one value, no sd)"), "{text}");
        // Printed: no link to a chart that is not written.
        assert!(!text.contains("](measures.svg)"), "{text}");
        assert!(text.contains("written with `--report DIR`"), "{text}");
        // The file beside the charts links them.
        assert!(file.contains("](measures.svg)"));
    }

    #[test]
    fn thirty_participants_read_right() {
        let p = participants(15, 15);
        let (text, _) = printed(&p);
        no_nonsense(&text);
        assert!(
            text.contains("30 participants (15 SELF, 15 GUIDE)"),
            "{text}"
        );
        assert!(!text.contains("one value"), "{text}");
        // Every participant has a task set: a mean and an sd, no n=.
        let row = text
            .lines()
            .find(|l| l.starts_with("| Size of the resulting task set"))
            .unwrap();
        assert!(!row.contains("n=") && !row.contains("no value"), "{row}");
        assert!(
            text.contains("participant may have") || text.contains("whether a participant did"),
            "{text}"
        );
    }
}
