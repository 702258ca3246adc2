//! `sge`: run sessions of the Socially Guided Exploration learner.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use sge_hal::puzzle_box::BoxSpec;
use sge_learner::LearnerConfig;
use sge_tools::session::{run_session, SessionSpec};
use sge_tools::trace::Trace;

#[derive(Parser)]
#[command(
    name = "sge",
    version,
    about = "Socially Guided Exploration: a robot learning runtime"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Condition {
    /// The robot alone (SELF).
    #[value(name = "self")]
    SelfLearning,
    /// With a simulated teacher (GUIDE).
    #[value(name = "guide")]
    Guide,
}

#[derive(Subcommand)]
enum Command {
    /// The multi-process runtime: start the service graph, supervise it, show progress, sum up.
    // Owned by tools/src/run.rs (`sge run`); keep this variant and its match arm.
    Run(sge_tools::run::cli::RunArgs),
    /// Mock sensor publishers with one misbehaviour each (docs/ingest.md; tools/src/mock.rs).
    Mock(sge_tools::mock::MockArgs),
    /// Vicon diagnostics: `sge vicon listen` (tools/src/diag_vicon.rs).
    Vicon(sge_tools::diag_vicon::ViconCli),
    /// Camera diagnostics: `sge camera probe` (tools/src/diag_camera.rs).
    Camera(sge_tools::diag_camera::CameraCli),
    /// Speech diagnostics: recognize a WAV with CMU Sphinx, speak text with espeak-ng (docs/speech.md).
    Speech(sge_tools::diag_speech::SpeechDiagArgs),
    /// The paper's experiment: N SELF and N GUIDE sessions, post-evaluation, Table 2.
    Experiment {
        /// Sessions per condition.
        #[arg(long, default_value_t = 10)]
        sessions: usize,
        /// The experiment's seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Minutes of simulated time per session.
        #[arg(long, default_value_t = 25.0)]
        minutes: f64,
        /// The GUIDE condition's teacher.
        #[arg(long, value_enum, default_value = "paper")]
        teacher: sge_tools::teacher::TeacherStyle,
        /// A puzzle box file (default: the paper's box).
        #[arg(long = "box")]
        box_file: Option<PathBuf>,
        /// A learner configuration file.
        #[arg(long)]
        config: Option<PathBuf>,
        /// The goals taught and measured (box labels; the first two are the measures' T_Blue and T_Open).
        #[arg(long, value_delimiter = ',')]
        goals: Option<Vec<String>>,
        /// Write the results as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Write a Markdown report with SVG charts into this folder.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Ablation: no task generalization (R6).
        #[arg(long)]
        no_generalization: bool,
        /// Ablation: the Novelty behavior never runs on its own (R7.1).
        #[arg(long)]
        no_novelty: bool,
        /// Ablation: social triggers add no weight (R7.4).
        #[arg(long)]
        no_social_boost: bool,
    },
    /// One in-process session on the simulated puzzle box at simulated-time speed.
    Session {
        /// Who is in the room.
        #[arg(long, value_enum, default_value = "self")]
        condition: Condition,
        /// The learner's seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Minutes of simulated time.
        #[arg(long, default_value_t = 25.0)]
        minutes: f64,
        /// A puzzle box file (TOML; see hal/boxes/README.md). Default: the paper's box.
        #[arg(long = "box")]
        box_file: Option<PathBuf>,
        /// A learner configuration file (TOML; every field of LearnerConfig).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Write the session log as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Print only the summary, not the trace.
        #[arg(long)]
        quiet: bool,
        /// Also show the intermittent cues (blinks, gaze shifts, body motion).
        #[arg(long)]
        idle_cues: bool,
        /// The teacher's style (GUIDE).
        #[arg(long, value_enum, default_value = "paper")]
        teacher: sge_tools::teacher::TeacherStyle,
    },
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Run(args) => {
            if !sge_tools::run::cli::command(&args)? {
                std::process::exit(1);
            }
        }
        Command::Mock(args) => sge_tools::mock::command(&args)?,
        Command::Vicon(args) => sge_tools::diag_vicon::command(&args)?,
        Command::Camera(args) => sge_tools::diag_camera::command(&args)?,
        Command::Speech(args) => sge_tools::diag_speech::command(&args)?,
        Command::Experiment {
            sessions,
            seed,
            minutes,
            teacher,
            box_file,
            config,
            goals,
            json,
            report,
            no_generalization,
            no_novelty,
            no_social_boost,
        } => {
            let spec = load_box(box_file.as_deref())?;
            // The experiment's defaults (the paper's timing), overlaid by the file.
            let mut learner = sge_tools::experiment::ExperimentSpec::learner_defaults();
            if let Some(p) = config.as_deref() {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("reading the learner config {}", p.display()))?;
                learner = learner
                    .overlay_toml_str(&text)
                    .with_context(|| format!("loading the learner config {}", p.display()))?;
            }
            learner.generalization_enabled &= !no_generalization;
            learner.novelty_enabled &= !no_novelty;
            if no_social_boost {
                learner.social_boost = 0.0;
            }
            let goals = goals.unwrap_or_else(|| {
                default_goals(&spec)
                    .into_iter()
                    .filter(|g| sge_tools::evaluation::test_suite(&spec, g).is_ok())
                    .take(3)
                    .collect()
            });
            let ex = sge_tools::experiment::ExperimentSpec {
                sessions,
                seed,
                minutes,
                teacher,
                spec,
                learner,
                goals,
                ..Default::default()
            };
            cmd_experiment(&ex, json.as_deref(), report.as_deref())?;
        }
        Command::Session {
            condition,
            seed,
            minutes,
            box_file,
            config,
            json,
            quiet,
            idle_cues,
            teacher,
        } => {
            if !(minutes > 0.0 && minutes.is_finite()) {
                bail!("--minutes must be a positive number, got {minutes}");
            }
            let spec = load_box(box_file.as_deref())?;
            let learner = load_config(config.as_deref())?;
            let goals = default_goals(&spec);
            let session = SessionSpec {
                seed,
                minutes,
                learner,
                goals,
                condition: match condition {
                    Condition::SelfLearning => "self".into(),
                    Condition::Guide => "guide".into(),
                },
                spec,
                ..SessionSpec::default()
            };
            let mut trace = Trace::new(&session.spec, idle_cues);
            let stdout = std::io::stdout();
            let mut out = stdout.lock();
            let mut lines = Vec::new();
            let mut sim_teacher = match condition {
                Condition::SelfLearning => None,
                Condition::Guide => {
                    let mut cfg = sge_tools::teacher::TeacherConfig::style(teacher);
                    cfg.curriculum = session.goals.iter().take(2).cloned().collect();
                    Some(sge_tools::teacher::SimulatedTeacher::new(
                        cfg,
                        &session.spec,
                        seed ^ 0x7EAC,
                    )?)
                }
            };
            let outcome = run_session(
                &session,
                sim_teacher
                    .as_mut()
                    .map(|t| t as &mut dyn sge_tools::session::SessionTeacher),
                |item| {
                    if !quiet {
                        trace.line(item, &mut lines);
                        for l in lines.drain(..) {
                            let _ = writeln!(out, "{l}");
                        }
                    }
                },
            )?;
            drop(out);
            print_summary(&session, &outcome);
            if let Some(p) = json {
                let text = serde_json::to_string_pretty(&outcome.log)?;
                std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))?;
                println!("session log written to {}", p.display());
            }
        }
    }
    Ok(())
}

fn load_box(path: Option<&std::path::Path>) -> Result<BoxSpec> {
    match path {
        Some(p) => {
            BoxSpec::load(p).with_context(|| format!("loading the box file {}", p.display()))
        }
        None => Ok(BoxSpec::paper()),
    }
}

fn load_config(path: Option<&std::path::Path>) -> Result<LearnerConfig> {
    match path {
        Some(p) => LearnerConfig::load(p)
            .with_context(|| format!("loading the learner config {}", p.display())),
        None => Ok(LearnerConfig::default()),
    }
}

fn cmd_experiment(
    ex: &sge_tools::experiment::ExperimentSpec,
    json: Option<&std::path::Path>,
    report: Option<&std::path::Path>,
) -> Result<()> {
    if ex.sessions == 0 {
        bail!("--sessions must be at least 1");
    }
    let bar = indicatif::ProgressBar::new(2 * ex.sessions as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} sessions",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let out = sge_tools::experiment::run_experiment(ex, |_| bar.inc(1))?;
    bar.finish_and_clear();
    let elapsed = t0.elapsed();
    println!(
        "{} SELF and {} GUIDE sessions of {} min in {:.1} s",
        ex.sessions,
        ex.sessions,
        ex.minutes,
        elapsed.as_secs_f64()
    );
    for (name, _title, s, g, ps, pg, _) in out.measures() {
        let m = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        println!(
            "{name:<28} SELF {:>7.2}  GUIDE {:>7.2}   paper {ps:>6.2} {pg:>6.2}",
            m(&s),
            m(&g)
        );
    }
    if let Some(p) = json {
        let j = sge_tools::summary::to_json(ex, &out, elapsed.as_secs_f64());
        std::fs::write(p, serde_json::to_string_pretty(&j)?)
            .with_context(|| format!("writing {}", p.display()))?;
        println!("results written to {}", p.display());
    }
    if let Some(dir) = report {
        let tables = comparisons(ex)?;
        let notes = vec![format!(
            "Generated by `sge experiment --sessions {} --seed {} --minutes {} --teacher {}` in {:.1} s (all comparisons included). \
             p is one-sided in the paper's direction (Welch's t-test).",
            ex.sessions,
            ex.seed,
            ex.minutes,
            ex.teacher.name(),
            t0.elapsed().as_secs_f64()
        )];
        let data = sge_tools::summary::report_data(ex, &out, tables, notes);
        let files = sge_tools::report::write_report(dir, &data)?;
        for f in files {
            println!("report: {}", f.display());
        }
    }
    Ok(())
}

/// Beyond the paper: teacher styles and ablations, each run with the same seeds.
fn comparisons(
    ex: &sge_tools::experiment::ExperimentSpec,
) -> Result<Vec<sge_tools::report::Table>> {
    use sge_tools::experiment::{run_condition, suites};
    use sge_tools::summary::{condition_header, condition_row};
    use sge_tools::teacher::TeacherStyle;
    let suites = suites(ex)?;
    let none = || {};
    let mut styles = Vec::new();
    let mut verdicts: Vec<(&str, f64, f64, f64, f64)> = Vec::new();
    for style in TeacherStyle::ALL {
        let r = run_condition(ex, &suites, true, style, &none)?;
        let first = |g: &str| {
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
        };
        let mut row = condition_row(style.name(), &r, &ex.goals);
        let (fa, fb) = (first(&ex.goals[0]), first(&ex.goals[1]));
        row.push(format!("{fa:.1}"));
        row.push(format!("{fb:.1}"));
        styles.push(row);
        let mean = |f: &dyn Fn(&sge_tools::experiment::SessionResult) -> f64| {
            r.iter().map(f).sum::<f64>() / r.len().max(1) as f64
        };
        let reached = |s: &sge_tools::experiment::SessionResult| {
            s.trials
                .iter()
                .take(2)
                .map(|(_, t)| t.iter().filter(|t| t.actions.is_some()).count() as f64)
                .sum::<f64>()
        };
        verdicts.push((
            style.name(),
            fa,
            fb,
            mean(&|s| s.measures[1]),
            mean(&reached),
        ));
    }
    let fastest = |i: usize| {
        verdicts
            .iter()
            .min_by(|a, b| {
                if i == 0 {
                    a.1.total_cmp(&b.1)
                } else {
                    a.2.total_cmp(&b.2)
                }
            })
            .map_or("-", |v| v.0)
    };
    let best_reach = verdicts.iter().map(|v| v.4).fold(0.0, f64::max);
    let accurate = verdicts
        .iter()
        .filter(|v| v.4 >= 0.9 * best_reach)
        .min_by(|a, b| a.3.total_cmp(&b.3))
        .map_or("-", |v| v.0);
    let verdict = format!(
        "Fastest to teach {}: {}; fastest to teach {}: {}; smallest accurate task set (fewest tasks among the styles whose sets reach at least 90% of the best number of suite states for both goals): {}.",
        ex.goals[0],
        fastest(0),
        ex.goals[1],
        fastest(1),
        accurate
    );
    let mut header = condition_header();
    header.push(format!("actions to first {}", ex.goals[0]));
    header.push(format!("actions to first {}", ex.goals[1]));
    let mut ablations = Vec::new();
    type Ablation = (&'static str, fn(&mut LearnerConfig));
    let variants: [Ablation; 4] = [
        ("full system", |_| {}),
        ("--no-generalization", |c| c.generalization_enabled = false),
        ("--no-novelty", |c| c.novelty_enabled = false),
        ("--no-social-boost", |c| c.social_boost = 0.0),
    ];
    for (name, f) in variants {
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
        sge_tools::report::Table {
            title: "Teacher styles (GUIDE), same learner seeds".into(),
            header,
            rows: styles,
            note: Some(verdict),
        },
        sge_tools::report::Table {
            title: "Ablations: what each mechanism contributes".into(),
            header: condition_header(),
            rows: ablations,
            note: Some("Each row runs the same seeds with one mechanism switched off.".into()),
        },
    ])
}

/// The goals logged for a box: the paper's three if the box has those labels, else all its labels.
fn default_goals(spec: &BoxSpec) -> Vec<String> {
    let names: Vec<String> = spec.labels().iter().map(|l| l.name.clone()).collect();
    let paper: Vec<String> = ["blue", "open", "song"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    if paper.iter().all(|g| names.contains(g)) {
        paper
    } else {
        names
    }
}

fn print_summary(session: &SessionSpec, o: &sge_tools::session::SessionOutcome) {
    let log = &o.log;
    println!();
    println!(
        "session: condition {}, seed {}, box {}, {} simulated minutes",
        log.condition, log.seed, log.box_name, log.minutes
    );
    println!(
        "actions: {}   behaviors chosen: novelty {}, mastery {}, explore {}   attempts: {} ({} succeeded)",
        log.actions.len(),
        log.behavior_counts[0],
        log.behavior_counts[1],
        log.behavior_counts[2],
        log.attempts.0,
        log.attempts.1
    );
    let created = log.tasks.iter().filter(|t| t.kind == "created").count();
    let generalized = log.tasks.len() - created;
    println!(
        "tasks: {created} created, {generalized} generalizations, {} in the final set",
        log.final_tasks.len()
    );
    match log.actions_to_first_goal() {
        Some(n) => println!(
            "first goal state ({}) after {n} actions",
            log.goal_entries[0].goal
        ),
        None => println!("no goal state of {:?} reached", session.goals),
    }
    let cues: Vec<String> = log
        .cue_counts
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    println!("cues: {}", cues.join(", "));
    let (n, m) = o.learner.drives();
    println!("final drives: novelty {n:.3}, mastery {m:.3}");
    println!("final task set:");
    for t in &log.final_tasks {
        let related = if t.related.is_empty() {
            String::new()
        } else {
            format!("  [related: {}]", t.related.join(", "))
        };
        let labels = if t.labels.is_empty() {
            String::new()
        } else {
            format!("  labels {:?}", t.labels)
        };
        println!(
            "  #{:<3} C={:.2} ({}/{})  {} initiation patterns  {}{}{}",
            t.id,
            if t.attempts == 0 {
                0.0
            } else {
                f64::from(t.successes) / f64::from(t.attempts)
            },
            t.successes,
            t.attempts,
            t.initiation,
            t.goal,
            labels,
            related
        );
    }
}
