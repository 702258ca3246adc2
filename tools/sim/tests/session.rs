//! In-process sessions on the simulated boxes (R10.2, R10.3, R10.6).

use sge_hal::puzzle_box::BoxSpec;
use sge_sim::session::{run_session, Nudge, SessionSpec};

#[test]
fn a_self_session_creates_practises_and_generalizes_tasks() {
    // R3.2, R6, R7: a 25-minute SELF session on the paper's box.
    let spec = SessionSpec {
        seed: 1,
        ..SessionSpec::default()
    };
    let out = run_session(&spec, None, |_| {}).unwrap();
    let log = &out.log;
    // 25 min at 3 s per action plus the 1.5 s pause for input after each.
    assert!(
        (330..=334).contains(&log.actions.len()),
        "{}",
        log.actions.len()
    );
    assert!(log.tasks.iter().any(|t| t.kind == "created"));
    assert!(
        log.tasks.iter().any(|t| t.kind == "generalized"),
        "{:?}",
        log.tasks
    );
    assert!(
        log.attempts.0 > 0 && log.attempts.1 > 0,
        "practised: {:?}",
        log.attempts
    );
    assert!(!log.final_tasks.is_empty());
    assert!(log.actions_to_first_goal().is_some());
    // Every action of the paper's box was tried (R7.3).
    for a in BoxSpec::paper().actions() {
        assert!(log.actions.iter().any(|r| r.action == a.name), "{}", a.name);
    }
}

#[test]
fn a_different_box_from_a_file_runs_unchanged() {
    // R10.3: the learner knows nothing of the box; another box file just works.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../hal/boxes/lever.toml");
    let b = BoxSpec::load(path).unwrap();
    let goals = b.labels().iter().map(|l| l.name.clone()).collect();
    let spec = SessionSpec {
        spec: b.clone(),
        goals,
        minutes: 10.0,
        ..SessionSpec::default()
    };
    let out = run_session(&spec, None, |_| {}).unwrap();
    assert_eq!(out.log.box_name, b.name());
    assert!(!out.log.final_tasks.is_empty());
    let names: Vec<&str> = b.actions().iter().map(|a| a.name.as_str()).collect();
    assert!(out
        .log
        .actions
        .iter()
        .all(|a| names.contains(&a.action.as_str())));
    assert!(
        !out.log.goal_entries.is_empty(),
        "reached some labelled state of the lever box"
    );
}

#[test]
fn a_session_replays_bit_for_bit() {
    // Determinism: the seed and the spec determine the whole log.
    let spec = SessionSpec {
        seed: 9,
        minutes: 5.0,
        ..SessionSpec::default()
    };
    let a = serde_json::to_string(&run_session(&spec, None, |_| {}).unwrap().log).unwrap();
    let b = serde_json::to_string(&run_session(&spec, None, |_| {}).unwrap().log).unwrap();
    assert_eq!(a, b);
    let other = SessionSpec { seed: 10, ..spec };
    let c = serde_json::to_string(&run_session(&other, None, |_| {}).unwrap().log).unwrap();
    assert_ne!(a, c);
}

#[test]
fn a_box_that_never_moves_gives_no_location_generalization() {
    // The generalizations of the default session come from the box's moves
    // (R1.3 locations, paper §3.5); without moves the criteria never differ.
    let spec = SessionSpec {
        seed: 1,
        nudge: Nudge {
            probability: 0.0,
            ..Nudge::default()
        },
        ..SessionSpec::default()
    };
    let out = run_session(&spec, None, |_| {}).unwrap();
    assert!(out.log.tasks.iter().all(|t| t.kind == "created"));
}

#[test]
fn parts_without_a_type_percept_inside_the_merge_radius_stay_apart() {
    // R1.2: the lever box's parts have no `type` percept. Packed 20 mm apart
    // (all inside the learner's 100 mm merge radius), each still gets its
    // own belief: identity does not hang on one percept name.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../hal/boxes/lever.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let mut k = 0;
    let packed: String = text
        .lines()
        .map(|l| {
            if l.starts_with("location_mm") {
                k += 1;
                format!("location_mm = [{}.0, 0.0, 50.0]", 20 * k)
            } else {
                l.to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let b = BoxSpec::from_toml_str(&packed).unwrap();
    assert_eq!(k, b.objects().len());
    assert!(b
        .objects()
        .iter()
        .all(|o| o.percepts.iter().all(|p| p.name != "type")));
    let spec = SessionSpec {
        spec: b.clone(),
        goals: vec!["open".into()],
        minutes: 1.0,
        ..SessionSpec::default()
    };
    let out = run_session(&spec, None, |_| {}).unwrap();
    assert_eq!(
        out.learner.beliefs().beliefs().len(),
        b.objects().len(),
        "one belief per part"
    );
}
