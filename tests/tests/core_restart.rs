//! Fault injection: `sge-core` is SIGKILLed in the middle of a GUIDE run of
//! the real graph; `sge run` restarts it, and the restarted core restores
//! every task learned before the kill from its checkpoint.
//! Wall time: about 20–40 s (until the first task is checkpointed, then
//! about 5 s).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use serde_json::Value;
use sge_learner::checkpoint::TaskCheckpoint;
use sge_learner::vocab::Vocabulary;
use sge_tests::graph::Graph;
use sge_tests::{build, procs, read_json, tail_logs};

/// Task id → goal text (vocabulary-independent: a restored task's symbols
/// are renumbered, its goal's text is not).
fn goals(c: &TaskCheckpoint) -> BTreeMap<u32, String> {
    let mut v = Vocabulary::default();
    for w in &c.vocabulary {
        v.intern(w);
    }
    c.tasks
        .iter()
        .map(|t| (t.id.0, t.goal.display(&v)))
        .collect()
}

fn core_child(run_pid: u32) -> Option<u32> {
    procs::children(run_pid)
        .into_iter()
        .find(|(_, comm)| comm == "sge-core")
        .map(|(p, _)| p)
}

/// The run's log and the tail of each process's log, for a failure message.
fn logs(g: &Graph, run_dir: &Path) -> String {
    format!("{}\n{}", g.log("run"), tail_logs(run_dir, 20))
}

/// Waits for learned tasks in the checkpoint on disk; the first checkpoint holding some.
fn wait_for_learned_tasks(g: &Graph, ckpt: &Path, run_dir: &Path) -> Option<TaskCheckpoint> {
    // Wait for learned tasks on disk.
    let mut before: Option<TaskCheckpoint> = None;
    let learned = procs::wait_until(Duration::from_secs(60), || {
        before = TaskCheckpoint::load(ckpt)
            .ok()
            .filter(|c| !c.tasks.is_empty());
        before.is_some()
    });
    assert!(
        learned,
        "no task checkpointed in 60 s\n{}",
        logs(g, run_dir)
    );
    before
}

/// Waits for `sge run` to start a new core after `first_core`; its pid.
fn wait_for_restarted_core(g: &Graph, run: u32, first_core: u32, run_dir: &Path) -> u32 {
    // sge run restarts it (backoff 200 ms) ...
    let mut second_core = None;
    let restarted = procs::wait_until(Duration::from_secs(10), || {
        second_core = core_child(run).filter(|&p| p != first_core);
        second_core.is_some()
    });
    assert!(
        restarted,
        "sge-core was not restarted\n{}",
        logs(g, run_dir)
    );
    second_core.unwrap()
}

/// Checks that the new core logs a restored checkpoint of at least the tasks of `before`.
fn check_checkpoint_restored(g: &Graph, before: &TaskCheckpoint, run_dir: &Path) {
    // ... and the new core restores the checkpoint.
    let core_log = || std::fs::read_to_string(run_dir.join("core.log")).unwrap_or_default();
    let restored = procs::wait_until(Duration::from_secs(10), || {
        core_log().matches("restored checkpoint").count() >= 1
    });
    assert!(
        restored,
        "the restarted core did not restore\n{}",
        logs(g, run_dir)
    );
    let log = core_log();
    let line = log
        .lines()
        .rfind(|l| l.contains("restored checkpoint"))
        .unwrap_or_default();
    let n: usize = line
        .split("tasks=")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|t| t.parse().ok())
        .unwrap_or(0);
    eprintln!(
        "core restart: {} tasks checkpointed before the kill, {n} restored",
        before.tasks.len()
    );
    assert!(
        n >= before.tasks.len(),
        "restored {n} tasks, {} were checkpointed before the kill: {line}",
        before.tasks.len()
    );
}

/// Checks the run summary: the core restarted once after SIGKILL, no other process; its processes.
fn check_summary(g: &Graph, json: &Path, second_core: u32, run_dir: &Path) -> Vec<Value> {
    let s = read_json(json);
    let procs_json = s["processes"].as_array().cloned().unwrap_or_default();
    let core = procs_json.iter().find(|p| p["name"] == "core").unwrap();
    assert_eq!(core["restarts"], 1, "{s:#}");
    assert_eq!(core["exits"][0]["signal"], 9);
    assert_eq!(core["pids"][1], second_core);
    for p in &procs_json {
        if p["name"] != "core" {
            assert_eq!(
                p["restarts"],
                0,
                "{} restarted too\n{}",
                p["name"],
                logs(g, run_dir)
            );
        }
    }
    procs_json
}

/// Checks that every task of `before_goals` is in the final checkpoint, or generalized into one.
fn check_every_task_survives(before_goals: &BTreeMap<u32, String>, ckpt: &Path) {
    // Every task of before the kill is in the final checkpoint with the same
    // goal, or was generalized into one that is (R6.4).
    let after = TaskCheckpoint::load(ckpt).expect("final checkpoint");
    let after_goals = goals(&after);
    let mut replaced_by: BTreeMap<u32, u32> = BTreeMap::new();
    for t in &after.tasks {
        for f in &t.generalized_from {
            replaced_by.insert(f.0, t.id.0);
        }
    }
    for (id, goal) in before_goals {
        let mut cur = *id;
        let mut hops = 0;
        while !after_goals.contains_key(&cur) && hops < 64 {
            match replaced_by.get(&cur) {
                Some(&next) => cur = next,
                None => break,
            }
            hops += 1;
        }
        assert!(
            after_goals.contains_key(&cur),
            "task #{id} ({goal}) was lost: final tasks {after_goals:#?}"
        );
        if cur == *id {
            assert_eq!(&after_goals[id], goal, "task #{id} changed its goal");
        }
    }
}

#[test]
fn a_sigkilled_core_is_restarted_and_restores_every_task() {
    build::ensure_built();
    let mut g = Graph::new("core_kill");
    let (run, files) = sge_tests::spawn_guide_run(&mut g, 120);
    let (json, ckpt, run_dir) = (files.json, files.checkpoint, files.run_dir);

    let before = wait_for_learned_tasks(&g, &ckpt, &run_dir);
    let first_core = core_child(run).expect("sge-core runs under sge run");
    // The core writes its checkpoint on every task-set change: take the
    // snapshot right before the kill (what is on disk is what survives).
    let before = TaskCheckpoint::load(&ckpt).unwrap_or_else(|_| before.unwrap());
    let before_goals = goals(&before);
    assert!(procs::signal(first_core, libc::SIGKILL));
    let killed_at = Instant::now();

    let second_core = wait_for_restarted_core(&g, run, first_core, &run_dir);
    check_checkpoint_restored(&g, &before, &run_dir);

    // Let the restarted core work (100 steps of its own: the first core is
    // dead, so every step seen from now is the new one's), then stop the run.
    let node = g.node("sge-test-core-restart");
    let steps = sge_ipc::Subscriber::create_polling(&node, &sge_ipc::topic::CORE_STEP)
        .expect("subscribe to the core's steps");
    let mut seen = 0usize;
    let worked = procs::wait_until(Duration::from_secs(20), || {
        seen += steps.drain(|_, _| {}).unwrap_or(0);
        seen >= 100
    });
    assert!(
        worked,
        "the restarted core made {seen} steps\n{}",
        logs(&g, &run_dir)
    );
    drop(steps);
    drop(node);
    g.signal("run", libc::SIGTERM);
    let status = g
        .wait("run", Duration::from_secs(15))
        .expect("sge run stopped");
    assert!(status.success(), "{status}\n{}", logs(&g, &run_dir));
    assert!(killed_at.elapsed() < Duration::from_secs(40));

    let procs_json = check_summary(&g, &json, second_core, &run_dir);
    check_every_task_survives(&before_goals, &ckpt);

    // No process left, no file of the prefix left.
    for p in &procs_json {
        for pid in p["pids"].as_array().into_iter().flatten() {
            assert!(!procs::is_live(pid.as_u64().unwrap_or(0) as u32));
        }
    }
    assert!(sge_ipc::prefix_files(g.prefix()).is_empty());
}
