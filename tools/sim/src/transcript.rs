//! A readable session trace: one line per action, task change, attempt,
//! utterance and cue, with the drive values at each decision.
//!
//! # Examples
//! ```
//! use sge_sim::session::{run_session, SessionSpec};
//! use sge_sim::transcript::Trace;
//! let spec = SessionSpec { minutes: 0.5, ..SessionSpec::default() };
//! let mut lines = Vec::new();
//! let mut trace = Trace::new(&spec.spec, false);
//! run_session(&spec, None, |item| trace.line(item, &mut lines)).unwrap();
//! assert!(lines.iter().any(|l| l.contains("explore")));
//! ```

use sge_hal::puzzle_box::BoxSpec;
use sge_learner::{CueKind, EventKind};

use crate::session::{SessionOutcome, TraceItem};

/// Formats [`TraceItem`]s.
pub struct Trace {
    spec: BoxSpec,
    drives: (f64, f64),
    idle_cues: bool,
}

impl Trace {
    /// A trace of a session on `spec`; `idle_cues` also shows blinks and gaze shifts.
    pub fn new(spec: &BoxSpec, idle_cues: bool) -> Self {
        Self {
            spec: spec.clone(),
            drives: (0.5, 0.5),
            idle_cues,
        }
    }

    /// Appends the lines for one item to `out`.
    pub fn line(&mut self, item: TraceItem<'_>, out: &mut Vec<String>) {
        match item {
            TraceItem::Learner(e) => {
                let t = e.at;
                match &e.kind {
                    EventKind::Drives { novelty, mastery } => self.drives = (*novelty, *mastery),
                    EventKind::ActionStarted { name, behavior, task, suggested, .. } => {
                        let why = match (task, suggested) {
                            (Some(t), _) => format!("executing task #{}", t.0),
                            (None, true) => "suggested".to_owned(),
                            (None, false) => "least executed".to_owned(),
                        };
                        out.push(format!(
                            "[{t:7.1}s] {:<8} {:<13} {:<20} novelty {:.3}  mastery {:.3}",
                            behavior.name(),
                            name,
                            format!("({why})"),
                            self.drives.0,
                            self.drives.1
                        ));
                    }
                    EventKind::TaskCreated { task, goal, .. } => out.push(format!("[{t:7.1}s]   + task #{} created: {goal}", task.0)),
                    EventKind::TaskGeneralized { from, into, case, goal } => out.push(format!(
                        "[{t:7.1}s]   * tasks #{} and #{} generalized into #{} ({case:?} policies): {goal}",
                        from[0].0, from[1].0, into.0
                    )),
                    EventKind::TaskLabelled { task, label } => out.push(format!("[{t:7.1}s]   task #{} labelled {label:?}", task.0)),
                    EventKind::AttemptStarted { task, test } => {
                        out.push(format!("[{t:7.1}s]   attempt task #{}{}", task.0, if *test { " (task test)" } else { "" }))
                    }
                    EventKind::AttemptResult { task, success, steps, confidence } => out.push(format!(
                        "[{t:7.1}s]   attempt task #{}: {} after {steps} action(s), confidence {confidence:.2}",
                        task.0,
                        if *success { "success" } else { "failure" }
                    )),
                    EventKind::Cue(c) => {
                        let idle = matches!(c.kind, CueKind::Blink | CueKind::GazeShift | CueKind::BodyMotion);
                        if !idle || self.idle_cues {
                            let target = c.target.as_deref().map(|o| format!(" {o}")).unwrap_or_default();
                            out.push(format!("[{t:7.1}s]   cue {}{target}", c.kind.name()));
                        }
                    }
                    EventKind::ScaffoldRejected { act, problem } => {
                        out.push(format!("[{t:7.1}s]   ! {} not used: {problem:?}", act.kind_name()))
                    }
                    EventKind::Shaped { task, term } => out.push(format!("[{t:7.1}s]   feedback shaped task #{} by {term:+}", task.0)),
                    EventKind::AttemptVerdict { task, success } => {
                        out.push(format!("[{t:7.1}s]   teacher's verdict on task #{}: {}", task.0, if *success { "success" } else { "failure" }))
                    }
                    _ => {}
                }
            }
            TraceItem::Box {
                at, before, after, ..
            } => {
                let changes: Vec<String> = self
                    .spec
                    .variables()
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| before.get(*i) != after.get(*i))
                    .map(|(i, v)| {
                        let val = |s: &sge_hal::puzzle_box::BoxState| {
                            s.get(i)
                                .and_then(|x| v.values.get(x as usize))
                                .cloned()
                                .unwrap_or_default()
                        };
                        format!("{}: {} -> {}", v.name, val(before), val(after))
                    })
                    .collect();
                let text = if changes.is_empty() {
                    "nothing changed".to_owned()
                } else {
                    changes.join(", ")
                };
                out.push(format!("[{at:7.1}s]   box: {text}"));
            }
            TraceItem::Said(u) => out.push(format!(
                "[{:7.1}s]   teacher: \"{}\" ({})",
                u.at, u.text, u.act
            )),
            TraceItem::Goal(g) => out.push(format!(
                "[{:7.1}s]   ** goal state {} reached after {} actions",
                g.at,
                g.goal.to_uppercase(),
                g.actions
            )),
        }
    }
}

/// The summary printed after a session (`sge session`), line by line: the
/// counts of actions, behaviors, attempts, tasks and cues, the first goal
/// state reached (of `goals`), the final drives and the final task set. The
/// first line is empty.
pub fn summary(goals: &[String], o: &SessionOutcome) -> Vec<String> {
    let log = &o.log;
    let mut out = vec![String::new()];
    out.push(format!(
        "session: condition {}, seed {}, box {}, {} simulated minutes",
        log.condition, log.seed, log.box_name, log.minutes
    ));
    out.push(format!(
        "actions: {}   behaviors chosen: novelty {}, mastery {}, explore {}   attempts: {} ({} succeeded)",
        log.actions.len(),
        log.behavior_counts[0],
        log.behavior_counts[1],
        log.behavior_counts[2],
        log.attempts.0,
        log.attempts.1
    ));
    let created = log.tasks.iter().filter(|t| t.kind == "created").count();
    let generalized = log.tasks.len() - created;
    out.push(format!(
        "tasks: {created} created, {generalized} generalizations, {} in the final set",
        log.final_tasks.len()
    ));
    out.push(match log.actions_to_first_goal() {
        Some(n) => format!(
            "first goal state ({}) after {n} actions",
            log.goal_entries[0].goal
        ),
        None => format!("no goal state of {goals:?} reached"),
    });
    let cues: Vec<String> = log
        .cue_counts
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    out.push(format!("cues: {}", cues.join(", ")));
    let (n, m) = o.learner.drives();
    out.push(format!("final drives: novelty {n:.3}, mastery {m:.3}"));
    out.push("final task set:".to_owned());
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
        out.push(format!(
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
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::{run_session, SessionSpec};

    #[test]
    fn the_summary_counts_the_session() {
        let spec = SessionSpec {
            minutes: 2.0,
            ..SessionSpec::default()
        };
        let out = run_session(&spec, None, |_| {}).unwrap();
        let lines = summary(&spec.goals, &out);
        assert_eq!(lines[0], "");
        assert!(
            lines[1].starts_with("session: condition self, seed "),
            "{}",
            lines[1]
        );
        assert!(lines[2].starts_with(&format!("actions: {} ", out.log.actions.len())));
        assert!(lines.iter().any(|l| l == "final task set:"));
        assert_eq!(
            lines.len(),
            lines.iter().position(|l| l == "final task set:").unwrap()
                + 1
                + out.log.final_tasks.len()
        );
    }
}
