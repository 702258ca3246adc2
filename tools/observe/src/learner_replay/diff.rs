//! The task-by-task difference of two task sets (recorded, replayed), each
//! a list of `sge::TaskSummary`. Tasks are matched by goal (a learner holds
//! one task per goal); a matched pair differs if any of id, labels,
//! attempts, successes, patterns, Q entries, Q values or digest differ.

use serde::Serialize;
use sge_types::TaskSummary;

/// One task of a set, as the diff shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskView {
    /// The goal as text.
    pub goal: String,
    /// The task id.
    pub task_id: u32,
    /// The labels carried.
    pub labels: Vec<String>,
    /// Attempts.
    pub attempts: u32,
    /// Successes.
    pub successes: u32,
    /// Initiation patterns.
    pub patterns: u32,
    /// Q values.
    pub q_entries: u32,
    /// Sum of Q.
    pub q_sum: f64,
    /// Largest Q.
    pub q_max: f64,
    /// The task's digest (hex).
    pub digest: String,
}

impl From<&TaskSummary> for TaskView {
    fn from(t: &TaskSummary) -> Self {
        Self {
            goal: t.goal.as_str().to_string(),
            task_id: t.task_id,
            labels: t.labels().iter().map(|l| l.as_str().to_string()).collect(),
            attempts: t.attempts,
            successes: t.successes,
            patterns: t.patterns,
            q_entries: t.q_entries,
            q_sum: t.q_sum,
            q_max: t.q_max,
            digest: format!("{:016x}", t.digest),
        }
    }
}

/// One line of the diff.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TaskDiff {
    /// In the recording only.
    RecordedOnly {
        /// The task.
        task: TaskView,
    },
    /// In the replay only.
    ReplayedOnly {
        /// The task.
        task: TaskView,
    },
    /// In both, different.
    Differs {
        /// As recorded.
        recorded: TaskView,
        /// As replayed.
        replayed: TaskView,
        /// The fields that differ.
        fields: Vec<&'static str>,
    },
}

/// The fields in which `a` and `b` differ (empty: equal).
fn differing(a: &TaskView, b: &TaskView) -> Vec<&'static str> {
    let mut f = Vec::new();
    let checks: [(&'static str, bool); 9] = [
        ("task_id", a.task_id != b.task_id),
        ("labels", a.labels != b.labels),
        ("attempts", a.attempts != b.attempts),
        ("successes", a.successes != b.successes),
        ("patterns", a.patterns != b.patterns),
        ("q_entries", a.q_entries != b.q_entries),
        ("q_sum", a.q_sum.to_bits() != b.q_sum.to_bits()),
        ("q_max", a.q_max.to_bits() != b.q_max.to_bits()),
        ("digest", a.digest != b.digest),
    ];
    for (name, d) in checks {
        if d {
            f.push(name);
        }
    }
    f
}

/// The difference of two task sets; empty when they are identical.
pub fn diff(recorded: &[TaskSummary], replayed: &[TaskSummary]) -> Vec<TaskDiff> {
    let rec: Vec<TaskView> = recorded.iter().map(TaskView::from).collect();
    let rep: Vec<TaskView> = replayed.iter().map(TaskView::from).collect();
    let mut out = Vec::new();
    for r in &rec {
        match rep.iter().find(|p| p.goal == r.goal) {
            None => out.push(TaskDiff::RecordedOnly { task: r.clone() }),
            Some(p) => {
                let fields = differing(r, p);
                if !fields.is_empty() {
                    out.push(TaskDiff::Differs {
                        recorded: r.clone(),
                        replayed: p.clone(),
                        fields,
                    });
                }
            }
        }
    }
    for p in &rep {
        if !rec.iter().any(|r| r.goal == p.goal) {
            out.push(TaskDiff::ReplayedOnly { task: p.clone() });
        }
    }
    out
}

/// The diff as text, one task a line.
pub fn text(d: &[TaskDiff]) -> String {
    let mut s = String::new();
    for x in d {
        match x {
            TaskDiff::RecordedOnly { task } => s.push_str(&format!(
                "- recorded only: task {} {:?} {}\n",
                task.task_id, task.labels, task.goal
            )),
            TaskDiff::ReplayedOnly { task } => s.push_str(&format!(
                "+ replayed only: task {} {:?} {}\n",
                task.task_id, task.labels, task.goal
            )),
            TaskDiff::Differs {
                recorded,
                replayed,
                fields,
            } => s.push_str(&format!(
                "~ {}: {} (recorded: id {} Q {} sum {:.4} attempts {}; replayed: id {} Q {} \
                 sum {:.4} attempts {})\n",
                recorded.goal,
                fields.join(", "),
                recorded.task_id,
                recorded.q_entries,
                recorded.q_sum,
                recorded.attempts,
                replayed.task_id,
                replayed.q_entries,
                replayed.q_sum,
                replayed.attempts
            )),
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use sge_types::FixedStr;

    fn task(id: u32, goal: &str, q_sum: f64) -> TaskSummary {
        TaskSummary {
            task_id: id,
            goal: FixedStr::new(goal).unwrap(),
            q_sum,
            q_entries: 8,
            digest: u64::from(id) ^ q_sum.to_bits(),
            ..TaskSummary::EMPTY
        }
    }

    #[test]
    fn identical_sets_have_no_difference_in_any_order() {
        let a = [task(1, "lid open", 0.5), task(2, "button pressed", 0.1)];
        let b = [a[1], a[0]];
        assert!(diff(&a, &b).is_empty());
        assert!(text(&diff(&a, &b)).is_empty());
    }

    #[test]
    fn a_missing_an_extra_and_a_changed_task_are_each_reported() {
        let rec = [task(1, "lid open", 0.5), task(2, "button pressed", 0.1)];
        let rep = [task(1, "lid open", 0.25), task(3, "slider right", 0.0)];
        let d = diff(&rec, &rep);
        assert_eq!(d.len(), 3, "{d:?}");
        assert!(matches!(&d[0], TaskDiff::Differs { fields, .. }
            if fields.contains(&"q_sum") && fields.contains(&"digest") && !fields.contains(&"task_id")));
        assert!(matches!(&d[1], TaskDiff::RecordedOnly { task } if task.goal == "button pressed"));
        assert!(matches!(&d[2], TaskDiff::ReplayedOnly { task } if task.goal == "slider right"));
        let t = text(&d);
        assert_eq!(t.lines().count(), 3);
        assert!(t.contains("~ lid open: q_sum, q_max, digest") || t.contains("~ lid open: q_sum"));
        let json = serde_json::to_value(&d).unwrap();
        assert_eq!(json[1]["kind"], "recorded_only");
    }

    #[test]
    fn a_renumbered_task_differs_by_id_only() {
        let rec = [task(1, "lid open", 0.5)];
        let mut moved = task(7, "lid open", 0.5);
        moved.digest = rec[0].digest;
        let d = diff(&rec, &[moved]);
        assert!(matches!(&d[..], [TaskDiff::Differs { fields, .. }] if fields == &vec!["task_id"]));
    }
}
