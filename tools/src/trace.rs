//! A readable session trace: one line per action, task change, attempt,
//! utterance and cue, with the drive values at each decision.
//!
//! # Examples
//! ```
//! use sge_tools::session::{run_session, SessionSpec};
//! use sge_tools::trace::Trace;
//! let spec = SessionSpec { minutes: 0.5, ..SessionSpec::default() };
//! let mut lines = Vec::new();
//! let mut trace = Trace::new(&spec.spec, false);
//! run_session(&spec, None, |item| trace.line(item, &mut lines)).unwrap();
//! assert!(lines.iter().any(|l| l.contains("explore")));
//! ```

use sge_hal::puzzle_box::BoxSpec;
use sge_learner::{CueKind, EventKind};

use crate::session::TraceItem;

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
