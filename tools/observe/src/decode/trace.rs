//! [`Wire`] for the core's trace: `sge::CoreStep` (`sge/core/step`) and
//! `sge::TaskSummary` (`sge/core/task`).

use serde_json::{json, Value};
use sge_types::trace::input;
use sge_types::{CoreStep, TaskSummary};

use super::{s, sealed, Wire, WireName};

wire_type!(CoreStep, "sge::CoreStep");
wire_type!(TaskSummary, "sge::TaskSummary");

impl Wire for CoreStep {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        let inputs: serde_json::Map<String, Value> = input::NAMES
            .iter()
            .zip(&self.inputs)
            .map(|(name, c)| {
                let v = json!({"count": c.count, "last_sequence": c.last_sequence,
                               "last_published_at_ns": c.last_published_at_ns});
                ((*name).to_string(), v)
            })
            .collect();
        json!({"step": self.step, "now_ns": self.now_ns, "start_ns": self.start_ns,
               "seed": self.seed, "config_digest": format!("{:016x}", self.config_digest),
               "tasks_digest": format!("{:016x}", self.tasks_digest), "inputs": inputs,
               "task_count": self.task_count, "restored_tasks": self.restored_tasks,
               "send_failures": self.send_failures})
    }
    fn line(&self) -> String {
        let counts: Vec<String> = self.inputs.iter().map(|c| c.count.to_string()).collect();
        format!(
            "step {} at {} ns, consumed [{}], {} tasks {:016x}",
            self.step,
            self.now_ns,
            counts.join(" "),
            self.task_count,
            self.tasks_digest
        )
    }
    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if self.now_ns < self.start_ns {
            p.push(format!(
                "now_ns {} before start_ns {}",
                self.now_ns, self.start_ns
            ));
        }
        p
    }
}

impl Wire for TaskSummary {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        let labels: Vec<Value> = self.labels().iter().map(s).collect();
        json!({"step": self.step, "task_id": self.task_id, "removed": self.removed != 0,
               "goal": s(&self.goal), "labels": labels, "attempts": self.attempts,
               "successes": self.successes, "patterns": self.patterns,
               "q_entries": self.q_entries, "q_sum": self.q_sum, "q_max": self.q_max,
               "created_at_s": self.created_at_s, "digest": format!("{:016x}", self.digest)})
    }
    fn line(&self) -> String {
        if self.removed != 0 {
            return format!("task {} removed at step {}", self.task_id, self.step);
        }
        format!(
            "task {} {:?} {} Q {} sum {:.3}",
            self.task_id,
            self.labels().iter().map(|l| l.as_str()).collect::<Vec<_>>(),
            self.goal.as_str(),
            self.q_entries,
            self.q_sum
        )
    }
    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        super::count_problem(
            "label_count",
            usize::from(self.label_count),
            sge_types::trace::MAX_TASK_LABELS,
            &mut p,
        );
        super::str_problem("goal", &self.goal, &mut p);
        if self.removed > 1 {
            p.push(format!("removed = {} (not 0 or 1)", self.removed));
        }
        p
    }
}
