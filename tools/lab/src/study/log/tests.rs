use sge_hal::puzzle_box::BoxSpec;
use sge_sim::experiment::{evaluate_session, experiment_goals, suites, ExperimentSpec};
use sge_sim::session::{run_session, SessionSpec};
use sge_types::{
    BeliefSnapshot, BeliefState, FixedStr, LearnerEvent, LearnerEventKind, MotorState, MotorStatus,
    PerceptValue, ScaffoldAct, ScaffoldKind, Utterance,
};

use super::*;
use crate::study::session::evaluate;

const S: u64 = 1_000_000_000;

fn light(color: &str) -> BeliefState {
    let mut b = BeliefSnapshot::new(4);
    for (n, v) in [("toy", "box"), ("type", "light"), ("color", color)] {
        b.try_push(PerceptValue::new(n, v).unwrap()).unwrap();
    }
    let mut s = BeliefState::new(1);
    s.try_push(b).unwrap();
    s
}

fn status(seq: u64, state: MotorState) -> MotorStatus {
    MotorStatus {
        command_seq: seq,
        state: state.into(),
        ..MotorStatus::EMPTY
    }
}

fn completed(at_ns: u64, action: &str) -> LearnerEvent {
    LearnerEvent {
        at_ns,
        kind: LearnerEventKind::ActionCompleted.into(),
        action: FixedStr::new(action).unwrap(),
        ..LearnerEvent::EMPTY
    }
}

fn said(kind: ScaffoldKind, text: &str) -> Utterance {
    Utterance {
        act: ScaffoldAct::new(kind),
        text: FixedStr::new(text).unwrap(),
        ..Utterance::EMPTY
    }
}

fn goals() -> Vec<String> {
    experiment_goals(&BoxSpec::paper())
}

/// Two actions; the second turns the light blue (R10.6 goal entry).
fn two_actions() -> SessionRecorder {
    let mut r = SessionRecorder::new(BoxSpec::paper(), goals(), 10 * S);
    r.beliefs(&light("white"), 10 * S);
    r.motor_status(&status(1, MotorState::Accepted));
    r.motor_status(&status(1, MotorState::Executing));
    r.motor_status(&status(1, MotorState::Completed));
    r.learner_event(&completed(13 * S, "Button-Press"));
    r.utterance(&said(ScaffoldKind::PositiveFeedback, "Good job"), 14 * S);
    r.motor_status(&status(2, MotorState::Executing));
    let mut suggestion = said(ScaffoldKind::ActionSuggestion, "Leo, try the switch");
    suggestion.act.action = FixedStr::new("Switch-Left").unwrap();
    r.utterance(&suggestion, 15 * S);
    // A suggestion of no action is refused by the wire check, and counted.
    r.utterance(&said(ScaffoldKind::ActionSuggestion, "Leo, try"), 15 * S);
    r.beliefs(&light("blue"), 16 * S);
    r.motor_status(&status(2, MotorState::Completed));
    r.learner_event(&completed(17 * S, "Switch-Left"));
    r
}

#[test]
fn actions_goal_entries_and_utterances_come_from_the_samples() {
    let log = two_actions().log("guide", 3, 1.0);
    assert_eq!(log.actions.len(), 2);
    assert_eq!(log.actions[0].action, "Button-Press");
    assert_eq!(log.actions[0].at, 3.0);
    assert!(log.actions[0].changed.is_empty());
    assert_eq!(log.actions[1].changed, ["light"]);
    assert_eq!(log.goal_entries.len(), 1);
    assert_eq!(log.goal_entries[0].goal, "blue");
    assert_eq!(
        log.goal_entries[0].actions, 2,
        "the action under way counts"
    );
    assert_eq!(log.goal_entries[0].at, 6.0);
    assert_eq!(log.actions_to_first_goal(), Some(2));
    let acts: Vec<&str> = log.utterances.iter().map(|u| u.act.as_str()).collect();
    assert_eq!(acts, ["feedback+", "suggestion"]);
    assert_eq!((log.condition.as_str(), log.seed), ("guide", 3));
    assert_eq!(two_actions().invalid_samples, 1);
}

#[test]
fn bad_samples_are_counted_and_ignored() {
    let mut r = SessionRecorder::new(BoxSpec::paper(), goals(), 0);
    r.learner_event(&LearnerEvent {
        kind: 200,
        ..LearnerEvent::EMPTY
    });
    r.motor_status(&MotorStatus {
        state: 99,
        ..MotorStatus::EMPTY
    });
    let mut u = said(ScaffoldKind::TaskLabel, "Look Leo, it's Blue");
    u.act.kind = 77;
    r.utterance(&u, 0);
    assert_eq!(r.invalid_samples, 3);
    let log = r.log("guide", 1, 1.0);
    assert!(log.actions.is_empty() && log.utterances.is_empty());
    assert_eq!(r.actions_started(), 0);
}

#[test]
fn measures_of_a_log_are_the_experiments_measures() {
    let mut log = two_actions().log("guide", 3, 1.0);
    let r = evaluate(&BoxSpec::paper(), 1.0, &mut log, None, true).unwrap();
    assert_eq!(r.measures[0], Some(2.0), "actions to the first goal");
    assert_eq!(r.measures[1], Some(0.0), "no checkpoint: no task");
    // Table 3: one suggestion and one positive feedback over two actions.
    assert_eq!(r.teacher_rates, Some([0.5, 0.0, 0.0, 0.5, 0.0]));
    assert_eq!(r.goals_per_minute, [1.0]);
    // SELF has no teacher rates.
    let mut log = two_actions().log("self", 3, 1.0);
    assert_eq!(
        evaluate(&BoxSpec::paper(), 1.0, &mut log, None, false)
            .unwrap()
            .teacher_rates,
        None
    );
}

#[test]
fn the_post_evaluation_from_a_checkpoint_is_the_learners_own() {
    // A learner of the simulated session, saved as the core saves it, and
    // evaluated after loading: the same task set and post-evaluation.
    let spec = SessionSpec {
        minutes: 6.0,
        goals: goals(),
        ..SessionSpec::default()
    };
    let out = run_session(&spec, None, |_| {}).unwrap();
    assert!(!out.learner.tasks().is_empty());
    let ex = ExperimentSpec {
        minutes: 6.0,
        goals: goals(),
        ..ExperimentSpec::default()
    };
    let want = evaluate_session(&ex, &suites(&ex).unwrap(), &out.log, &out.learner).unwrap();
    let bytes = out.learner.export_tasks().to_bytes().unwrap();
    let ckpt = sge_learner::checkpoint::TaskCheckpoint::from_bytes(&bytes).unwrap();
    let mut log = out.log.clone();
    log.final_tasks.clear();
    let got = evaluate(&BoxSpec::paper(), 6.0, &mut log, Some(ckpt), false).unwrap();
    assert_eq!(log.final_tasks.len(), out.learner.tasks().len());
    assert_eq!(got.measures, want.measures);
    assert_eq!(got.trials, want.trials);
    assert_eq!(got.related, want.related);
}
