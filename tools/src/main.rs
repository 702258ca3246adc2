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
#[command(name = "sge", version, about = "Socially Guided Exploration: a robot learning runtime")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Condition {
    /// The robot alone (SELF).
    #[value(name = "self")]
    SelfLearning,
}

#[derive(Subcommand)]
enum Command {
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
    },
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Session { condition, seed, minutes, box_file, config, json, quiet, idle_cues } => {
            if !(minutes > 0.0 && minutes.is_finite()) {
                bail!("--minutes must be a positive number, got {minutes}");
            }
            let spec = match &box_file {
                Some(p) => BoxSpec::load(p).with_context(|| format!("loading the box file {}", p.display()))?,
                None => BoxSpec::paper(),
            };
            let learner = match &config {
                Some(p) => LearnerConfig::load(p).with_context(|| format!("loading the learner config {}", p.display()))?,
                None => LearnerConfig::default(),
            };
            let goals = default_goals(&spec);
            let session = SessionSpec {
                seed,
                minutes,
                learner,
                goals,
                condition: match condition {
                    Condition::SelfLearning => "self".into(),
                },
                spec,
                ..SessionSpec::default()
            };
            let mut trace = Trace::new(&session.spec, idle_cues);
            let stdout = std::io::stdout();
            let mut out = stdout.lock();
            let mut lines = Vec::new();
            let outcome = run_session(&session, None, |item| {
                if !quiet {
                    trace.line(item, &mut lines);
                    for l in lines.drain(..) {
                        let _ = writeln!(out, "{l}");
                    }
                }
            })?;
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

/// The goals logged for a box: the paper's three if the box has those labels, else all its labels.
fn default_goals(spec: &BoxSpec) -> Vec<String> {
    let names: Vec<String> = spec.labels().iter().map(|l| l.name.clone()).collect();
    let paper: Vec<String> = ["blue", "open", "song"].iter().map(|s| s.to_string()).collect();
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
    println!("tasks: {created} created, {generalized} generalizations, {} in the final set", log.final_tasks.len());
    match log.actions_to_first_goal() {
        Some(n) => println!("first goal state ({}) after {n} actions", log.goal_entries[0].goal),
        None => println!("no goal state of {:?} reached", session.goals),
    }
    let cues: Vec<String> = log.cue_counts.iter().map(|(k, v)| format!("{k} {v}")).collect();
    println!("cues: {}", cues.join(", "));
    let (n, m) = o.learner.drives();
    println!("final drives: novelty {n:.3}, mastery {m:.3}");
    println!("final task set:");
    for t in &log.final_tasks {
        let related = if t.related.is_empty() { String::new() } else { format!("  [related: {}]", t.related.join(", ")) };
        let labels = if t.labels.is_empty() { String::new() } else { format!("  labels {:?}", t.labels) };
        println!(
            "  #{:<3} C={:.2} ({}/{})  {} initiation patterns  {}{}{}",
            t.id,
            if t.attempts == 0 { 0.0 } else { f64::from(t.successes) / f64::from(t.attempts) },
            t.successes,
            t.attempts,
            t.initiation,
            t.goal,
            labels,
            related
        );
    }
}
