//! The experiment's parts: the teacher's grammar, the test-suite generator, determinism (R9, R10.5–R10.8).

use sge_hal::puzzle_box::BoxSpec;
use sge_hal::speech::grammar::Grammar;
use sge_sim::evaluation::test_suite;
use sge_sim::experiment::{run_experiment, ExperimentSpec};
use sge_sim::session::{run_session, SessionSpec};
use sge_sim::teacher::{SimulatedTeacher, TeacherConfig, TeacherStyle};

#[test]
fn every_teacher_style_speaks_only_the_r9_grammar() {
    // R9: the teacher's sentences go through the speech parser; none may fail to parse.
    let grammar = Grammar::paper();
    for style in TeacherStyle::ALL {
        let spec = SessionSpec {
            minutes: 8.0,
            condition: "guide".into(),
            ..SessionSpec::default()
        };
        let mut t = SimulatedTeacher::new(TeacherConfig::style(style), &spec.spec, 5).unwrap();
        let out = run_session(&spec, Some(&mut t), |_| {}).unwrap();
        assert!(!out.log.utterances.is_empty(), "{style:?} said nothing");
        for u in &out.log.utterances {
            assert!(
                grammar.parse(&u.text).is_ok(),
                "{style:?}: {:?} did not parse",
                u.text
            );
            assert_ne!(u.act, "did-not-parse");
        }
        let kinds: Vec<&str> = out.log.utterances.iter().map(|u| u.act.as_str()).collect();
        assert!(
            kinds.contains(&"suggestion") && kinds.contains(&"label"),
            "{style:?}: {kinds:?}"
        );
        match style {
            TeacherStyle::PositiveOnly => assert!(!kinds.contains(&"feedback-")),
            TeacherStyle::PreLabeler => assert!(kinds.contains(&"pre-label")),
            TeacherStyle::MultiLabeler => assert!(out.log.utterances.iter().any(|u| u
                .text
                .matches("it's")
                .count()
                > 1)),
            _ => {}
        }
    }
}

#[test]
fn test_suites_are_three_near_and_two_far_by_the_box_model() {
    // R10.7: computed from the box model, for any box.
    for spec in [BoxSpec::paper(), BoxSpec::lever()] {
        for l in spec.labels() {
            let Ok(suite) = test_suite(&spec, &l.name) else {
                continue;
            };
            assert_eq!(suite.len(), 5);
            for (i, s) in suite.iter().enumerate() {
                let st = s.state.unwrap();
                let path = spec
                    .shortest_path(&st, |sp, x| sp.label_holds(&l.name, x).unwrap_or(false), 16)
                    .unwrap()
                    .unwrap();
                assert_eq!(path.len(), s.distance, "{}", s.description);
                if i < 3 {
                    assert!((1..=2).contains(&s.distance));
                } else {
                    assert!(s.distance > 2);
                }
            }
        }
    }
    assert!(test_suite(&BoxSpec::paper(), "open").is_ok());
    assert!(test_suite(&BoxSpec::paper(), "purple").is_err());
}

#[test]
fn an_experiment_replays_from_its_seed_and_guidance_speeds_up_the_first_goal() {
    // R10.5, R10.8: one seed determines the experiment; GUIDE reaches a goal sooner.
    let spec = ExperimentSpec {
        sessions: 6,
        minutes: 10.0,
        ..ExperimentSpec::default()
    };
    let a = run_experiment(&spec, |_| {}).unwrap();
    let b = run_experiment(&spec, |_| {}).unwrap();
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
    let m = a.measures();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(
        mean(&m[0].3) < mean(&m[0].2),
        "GUIDE {:?} vs SELF {:?}",
        m[0].3,
        m[0].2
    );
}

#[test]
fn an_experiment_runs_on_another_box() {
    // R10.3 with --box: the lever box's labels as goals.
    let b = BoxSpec::lever();
    let goals: Vec<String> = b
        .labels()
        .iter()
        .map(|l| l.name.clone())
        .filter(|g| test_suite(&b, g).is_ok())
        .take(2)
        .collect();
    assert_eq!(goals.len(), 2, "the lever box has two evaluable labels");
    let spec = ExperimentSpec {
        sessions: 2,
        minutes: 5.0,
        spec: b,
        goals,
        ..ExperimentSpec::default()
    };
    let out = run_experiment(&spec, |_| {}).unwrap();
    assert_eq!(out.guide_results.len(), 2);
}

#[test]
fn the_paper_experiment_reproduces_table_2() {
    // R10.8, the fidelity bar: with 30 sessions per condition and seed 1, all
    // six measures differ in the paper's direction with one-sided p < .05, and
    // SELF's actions to the first goal and task-set size are within ±35% of
    // the paper's 11.2 and 10.4.
    let spec = ExperimentSpec {
        sessions: 30,
        seed: 1,
        ..ExperimentSpec::default()
    };
    let out = run_experiment(&spec, |_| {}).unwrap();
    for row in sge_tools::summary::measure_rows(&out) {
        let st = row.stats();
        let p = st.p_one_sided.unwrap_or(1.0);
        assert!(
            st.direction_ok && p < 0.05,
            "{}: SELF {:.2} GUIDE {:.2} p {p:.3}",
            row.name,
            st.self_.mean,
            st.guide.mean
        );
    }
    let m = out.measures();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (first, size) = (mean(&m[0].2), mean(&m[1].2));
    assert!(
        (11.2 * 0.65..=11.2 * 1.35).contains(&first),
        "SELF actions to first goal {first:.2}"
    );
    assert!(
        (10.4 * 0.65..=10.4 * 1.35).contains(&size),
        "SELF task-set size {size:.2}"
    );
}
