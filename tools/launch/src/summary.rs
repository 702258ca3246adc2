//! What a run did: [`RunSummary`] (the end-of-run text and `sge run --json`),
//! with the task set merged from the learner events and the core's
//! checkpoint.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use crate::progress;
use crate::supervise::{ProcessRecord, ShutdownReport};

/// A task in the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskSummary {
    /// The task's id.
    pub id: u32,
    /// Its labels (from the learner events).
    pub labels: Vec<String>,
    /// Its goal, from the core's checkpoint (`None` if the checkpoint could
    /// not be read).
    pub goal: Option<String>,
    /// The two tasks it generalizes, if it is a generalization.
    pub generalized_from: Option<[u32; 2]>,
    /// Attempts seen.
    pub attempts: u32,
    /// Successful attempts seen.
    pub successes: u32,
    /// Where the task is known from: `events`, `checkpoint`, or both
    /// (`events+checkpoint`).
    pub source: &'static str,
}

/// The goal of every task of a checkpoint, rendered as
/// `{crit: …; expt: …}`, by task id.
pub fn checkpoint_goals(ckpt: &sge_learner::checkpoint::TaskCheckpoint) -> BTreeMap<u32, String> {
    // The checkpoint's Symbol(i) is vocabulary[i]: interning the strings in
    // order rebuilds that numbering.
    let mut vocab = sge_learner::vocab::Vocabulary::default();
    for w in &ckpt.vocabulary {
        vocab.intern(w);
    }
    ckpt.tasks
        .iter()
        .map(|t| (t.id.0, t.goal.display(&vocab)))
        .collect()
}

/// Merges the task set seen in learner events with the core's checkpoint
/// (which has the goals, and the tasks restored from an earlier run).
pub(crate) fn merge_tasks(
    seen: &BTreeMap<u32, progress::TaskSeen>,
    ckpt: Option<&sge_learner::checkpoint::TaskCheckpoint>,
) -> Vec<TaskSummary> {
    let mut out: BTreeMap<u32, TaskSummary> = seen
        .values()
        .map(|t| {
            (
                t.id,
                TaskSummary {
                    id: t.id,
                    labels: t.labels.clone(),
                    goal: None,
                    generalized_from: t.generalized_from,
                    attempts: t.attempts,
                    successes: t.successes,
                    source: "events",
                },
            )
        })
        .collect();
    if let Some(ckpt) = ckpt {
        let goals = checkpoint_goals(ckpt);
        for t in &ckpt.tasks {
            let e = out.entry(t.id.0).or_insert_with(|| TaskSummary {
                id: t.id.0,
                labels: Vec::new(),
                goal: None,
                generalized_from: match t.generalized_from.as_slice() {
                    [a, b] => Some([a.0, b.0]),
                    _ => None,
                },
                attempts: t.attempts,
                successes: t.successes,
                source: "checkpoint",
            });
            if e.source == "events" {
                e.source = "events+checkpoint";
            }
            e.goal = goals.get(&t.id.0).cloned();
            for l in &t.labels {
                if !e.labels.contains(l) {
                    e.labels.push(l.clone());
                }
            }
        }
    }
    out.into_values().collect()
}

/// The tasks the learner events showed in the final set that the checkpoint
/// on disk does not have (all of them if it could not be read): tasks lost
/// if the run ended now.
pub fn tasks_not_on_disk(
    seen: &BTreeMap<u32, progress::TaskSeen>,
    ckpt: Option<&sge_learner::checkpoint::TaskCheckpoint>,
) -> Vec<u32> {
    seen.keys()
        .copied()
        .filter(|id| ckpt.is_none_or(|c| !c.tasks.iter().any(|t| t.id.0 == *id)))
        .collect()
}

/// The files a refused checkpoint was moved to (`<checkpoint>.corrupt-<ns>`,
/// written by the core), sorted.
pub fn refused_checkpoints(checkpoint: &Path) -> Vec<String> {
    let (Some(dir), Some(name)) = (checkpoint.parent(), checkpoint.file_name()) else {
        return Vec::new();
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let stem = format!("{}.corrupt-", name.to_string_lossy());
    let mut out: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&stem))
        .map(|e| e.path().display().to_string())
        .collect();
    out.sort();
    out
}

/// What a run did; `sge run --json` writes it.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// The iceoryx2 prefix.
    pub prefix: String,
    /// `self` or `guide`.
    pub condition: &'static str,
    /// Wall-clock seconds from the first start to the end of the shutdown.
    pub elapsed_s: f64,
    /// `time` (`--seconds` passed), `signal`, or `all-exited`.
    pub stopped_by: &'static str,
    /// Actions the robot executed (`Completed` motor statuses seen).
    pub actions_executed: u64,
    /// Commands motor rejected or stopped.
    pub actions_refused: u64,
    /// The run's identity (`SGE_RUN_ID` of its processes, in every
    /// sample's header): only its own statuses and learner events count.
    pub run_id: u32,
    /// Motor statuses that were not this run's answers to this run's
    /// commands (another graph's motor, a mock, a foreign client).
    pub foreign_statuses: u64,
    /// Learner events of another run or of none.
    pub foreign_learner_events: u64,
    /// Commands the motor refused over its rate ceiling
    /// (`sge_types::motor::MAX_COMMANDS_PER_SECOND`).
    pub rate_limited: u64,
    /// The longest run of refused or stopped actions in a row.
    pub longest_failure_streak: u64,
    /// `ActionCompleted` learner events seen.
    pub learner_actions: u64,
    /// Utterances seen.
    pub utterances: u64,
    /// Of these, the ones that did not parse.
    pub utterances_not_parsed: u64,
    /// The task set at the end, from the learner events (goals from the
    /// checkpoint where readable).
    pub tasks: Vec<TaskSummary>,
    /// Tasks created and generalizations seen.
    pub tasks_created: u64,
    /// Generalizations seen.
    pub generalizations: u64,
    /// Final Novelty and Mastery drive values.
    pub drives: Option<(f32, f32)>,
    /// The last transparency cue.
    pub last_cue: Option<String>,
    /// Cues by name.
    pub cues: BTreeMap<String, u64>,
    /// Every process: restarts, exits, pids.
    pub processes: Vec<ProcessRecord>,
    /// Samples per topic, as the supervisor's own subscribers received
    /// them (see `samples_note`).
    pub samples: BTreeMap<String, u64>,
    /// What `samples` counts.
    pub samples_note: &'static str,
    /// Samples with invalid enum bytes.
    pub invalid_samples: u64,
    /// Stale nodes removed (before start, after crashes, after the stop).
    pub stale_nodes_removed: u32,
    /// Leftover files of the prefix removed at the end.
    pub files_removed: usize,
    /// How the processes ended.
    pub shutdown: ShutdownReport,
    /// The checkpoint file passed to the core.
    pub checkpoint: String,
    /// Tasks in the checkpoint at the end, `None` if it could not be read.
    pub checkpoint_tasks: Option<usize>,
    /// Why the checkpoint could not be read (missing, corrupt), if so.
    pub checkpoint_error: Option<String>,
    /// Tasks of the final set (from the learner events) that are not in the
    /// checkpoint on disk: non-empty means learned tasks would be lost, and
    /// `sge run` exits non-zero.
    pub tasks_not_on_disk: Vec<u32>,
    /// Liveness of every sensor topic: silences longer than its deadline,
    /// dead publishers ([`crate::liveness`]).
    pub liveness: Vec<crate::liveness::LivenessRecord>,
    /// Topics the supervisor could not open (e.g. created first by a
    /// foreign client with other limits), with iceoryx2's reason.
    pub topic_errors: Vec<String>,
    /// Checkpoints the core refused during this run (damaged, other version)
    /// and moved aside: the files.
    pub checkpoints_refused: Vec<String>,
    /// The run folder (logs).
    pub run_dir: String,
    /// The Vicon port used.
    pub vicon_port: u16,
}

impl RunSummary {
    /// Total restarts of all processes.
    pub fn restarts(&self) -> u32 {
        self.processes.iter().map(|p| p.restarts).sum()
    }

    /// Processes that stayed down: used up their restarts, could not be
    /// restarted, or ended (even with exit code 0) although their policy is
    /// to run (`always`, `on-failure`).
    pub fn failed_processes(&self) -> Vec<&str> {
        self.processes
            .iter()
            .filter(|p| {
                matches!(p.final_state, "gave-up" | "spawn-failed")
                    || (p.final_state == "exited"
                        && p.restart != crate::graph::RestartPolicy::Never)
            })
            .map(|p| p.name.as_str())
            .collect()
    }

    /// Why the run failed, one line each: processes that stayed down, tasks
    /// not on disk, refused checkpoints. Empty: the run is good.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        for name in self.failed_processes() {
            let p = self.processes.iter().find(|p| p.name == name);
            let cause = p
                .and_then(|p| p.cause.as_deref())
                .unwrap_or("no error line in its log");
            out.push(format!(
                "{name} stayed down ({}): {cause}; log {}/{name}.log",
                p.map_or("?", |p| p.final_state),
                self.run_dir
            ));
        }
        for p in self.processes.iter().filter(|p| p.crash_looping) {
            out.push(format!(
                "{} crash-looped until the end ({} restarts, each start ended at once): {}; log {}/{}.log",
                p.name,
                p.restarts,
                p.cause.as_deref().unwrap_or("no error line in its log"),
                self.run_dir,
                p.name
            ));
        }
        for e in &self.topic_errors {
            out.push(format!("cannot open a topic: {e}"));
        }
        if !self.tasks_not_on_disk.is_empty() {
            out.push(format!(
                "the final task set is not on disk: tasks {:?} are missing from {} ({})",
                self.tasks_not_on_disk,
                self.checkpoint,
                self.checkpoint_error
                    .as_deref()
                    .unwrap_or("the core's last saves failed; see core.log")
            ));
        }
        for f in &self.checkpoints_refused {
            out.push(format!("a checkpoint was refused and moved to {f}"));
        }
        if self.rate_limited > 0 {
            out.push(format!(
                "the motor refused {} commands over its ceiling of {} a second: something \
                 storms sge/motor/command (a foreign publisher, or a core without its back-off)",
                self.rate_limited,
                sge_types::motor::MAX_COMMANDS_PER_SECOND
            ));
        }
        if self.longest_failure_streak >= FAILURE_STREAK_PROBLEM {
            out.push(format!(
                "{} actions failed in a row (refused or stopped): the device refuses the robot's \
                 commands; see motor.log and the world's or the robot controller's log",
                self.longest_failure_streak
            ));
        }
        out
    }

    /// Writes the summary as pretty JSON.
    ///
    /// # Errors
    /// [`SummaryWriteError`].
    pub fn write_json(&self, path: &Path) -> Result<(), SummaryWriteError> {
        let text = serde_json::to_string_pretty(self).map_err(SummaryWriteError::Json)?;
        std::fs::write(path, text).map_err(|source| SummaryWriteError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// The human-readable end-of-run summary.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let mut line = |t: String| {
            s.push_str(&t);
            s.push('\n');
        };
        line(format!(
            "run: condition {}, prefix {}, {:.1} s, stopped by {}",
            self.condition, self.prefix, self.elapsed_s, self.stopped_by
        ));
        line(format!(
            "actions executed: {} (refused {}; learner experiences {})   utterances: {} ({} did not parse)",
            self.actions_executed,
            self.actions_refused,
            self.learner_actions,
            self.utterances,
            self.utterances_not_parsed
        ));
        if let Some((n, m)) = self.drives {
            line(format!("final drives: novelty {n:.3}, mastery {m:.3}"));
        }
        line(format!(
            "tasks: {} created, {} generalizations, {} in the final set",
            self.tasks_created,
            self.generalizations,
            self.tasks.len()
        ));
        for t in &self.tasks {
            let labels = if t.labels.is_empty() {
                String::new()
            } else {
                format!("  labels {:?}", t.labels)
            };
            line(format!(
                "  #{:<3} {}/{} attempts  {}{}",
                t.id,
                t.successes,
                t.attempts,
                t.goal
                    .as_deref()
                    .unwrap_or("(goal not in a readable checkpoint)"),
                labels
            ));
        }
        let procs: Vec<String> = self
            .processes
            .iter()
            .map(|p| format!("{} {} ({})", p.name, p.restarts, p.final_state))
            .collect();
        line(format!("restarts: {}", procs.join(", ")));
        let samples: Vec<String> = self
            .samples
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        line(format!("samples seen: {}", samples.join(", ")));
        line(format!(
            "shutdown: {} stopped on SIGTERM, {} killed; {} stale nodes and {} leftover files removed",
            self.shutdown.terminated.len(),
            self.shutdown.killed.len(),
            self.stale_nodes_removed,
            self.files_removed
        ));
        match (&self.checkpoint_tasks, &self.checkpoint_error) {
            (Some(n), _) => line(format!("checkpoint: {} ({n} tasks)", self.checkpoint)),
            (None, Some(e)) => line(format!("checkpoint: {e}")),
            (None, None) => {}
        }
        let silences: Vec<String> = self
            .liveness
            .iter()
            .filter(|l| l.silences > 0 || l.publisher_deaths > 0)
            .map(|l| {
                format!(
                    "{} {} silences (longest {:.0} ms), {} publisher deaths",
                    l.topic, l.silences, l.longest_silence_ms, l.publisher_deaths
                )
            })
            .collect();
        if !silences.is_empty() {
            line(format!("sensor liveness: {}", silences.join("; ")));
        }
        for p in self.problems() {
            line(format!("PROBLEM: {p}"));
        }
        line(format!("logs: {}", self.run_dir));
        s
    }
}

/// Refused or stopped actions in a row from which a run has a problem: the
/// core backs off after each (to 5 s between commands), so a run of this
/// many means the device refuses everything, not a passing fault.
pub const FAILURE_STREAK_PROBLEM: u64 = 8;

/// Why the summary could not be written.
#[derive(Debug, thiserror::Error)]
pub enum SummaryWriteError {
    /// Serialization failed.
    #[error("cannot serialize the summary: {0}")]
    Json(serde_json::Error),
    /// The file could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_tasks_merge_events_with_the_checkpoint_goals() {
        use sge_learner::{ActionSpec, Learner, LearnerConfig, PerceptReading};
        // A learner that toggles a lamp learns tasks (as in the checkpoint docs).
        let mut leo = Learner::new(
            LearnerConfig::default(),
            vec![ActionSpec::new("Toggle", Some("lamp"))],
            7,
        )
        .unwrap();
        let (mut on, mut now) = (false, 0.0);
        let reading = |on: bool| {
            [PerceptReading {
                source: "lamp",
                location_mm: None,
                percept: "state",
                value: if on { "on" } else { "off" },
                match_value: 1.0,
            }]
        };
        for _ in 0..40 {
            leo.perceive(now, &reading(on));
            if leo.advance(now).is_some() {
                on = !on;
                now += 3.0;
                leo.perceive(now, &reading(on));
                leo.action_completed(now);
            }
            now += 1.0;
        }
        let ckpt = leo.export_tasks();
        assert!(!ckpt.tasks.is_empty());
        let goals = checkpoint_goals(&ckpt);
        let first = ckpt.tasks[0].id.0;
        assert!(goals[&first].contains("state"), "{}", goals[&first]);
        // Events saw the first task with a label, and one task the checkpoint
        // does not have.
        let mut seen = BTreeMap::new();
        for (id, label) in [(first, "lamp-on"), (999, "")] {
            seen.insert(
                id,
                progress::TaskSeen {
                    id,
                    labels: if label.is_empty() {
                        vec![]
                    } else {
                        vec![label.into()]
                    },
                    ..progress::TaskSeen::default()
                },
            );
        }
        let merged = merge_tasks(&seen, Some(&ckpt));
        assert_eq!(merged.len(), ckpt.tasks.len() + 1);
        let t = merged.iter().find(|t| t.id == first).unwrap();
        assert_eq!(t.source, "events+checkpoint");
        assert_eq!(t.goal.as_deref(), Some(goals[&first].as_str()));
        assert_eq!(t.labels, ["lamp-on"]);
        let e = merged.iter().find(|t| t.id == 999).unwrap();
        assert_eq!((e.source, e.goal.as_deref()), ("events", None));
        assert!(merge_tasks(&seen, None).iter().all(|t| t.goal.is_none()));
        // Task 999 was seen but is not on disk: it would be lost.
        assert_eq!(tasks_not_on_disk(&seen, Some(&ckpt)), [999]);
        assert_eq!(tasks_not_on_disk(&seen, None), [first, 999]);
        seen.remove(&999);
        assert!(tasks_not_on_disk(&seen, Some(&ckpt)).is_empty());
    }
}
