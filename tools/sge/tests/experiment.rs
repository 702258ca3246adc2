//! The experiment's parts: the teacher's grammar, the test-suite generator, determinism (R9, R10.5–R10.8).

use sge_hal::puzzle_box::BoxSpec;
use sge_hal::speech::grammar::Grammar;
use sge_sim::evaluation::test_suite;
use sge_sim::experiment::{run_experiment, ExperimentSpec};
use sge_sim::session::{run_session, SessionSpec};
use sge_sim_teacher::{SimulatedTeacher, TeacherConfig, TeacherStyle};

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
    let (s, g) = a.measures()[0].present();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(mean(&g) < mean(&s), "GUIDE {g:?} vs SELF {s:?}");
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
fn over_a_sweep_of_seeds_the_robust_measures_hold_and_the_post_measure_is_measured_the_papers_way()
{
    // R10.8 over seeds, not one seed. Affordable in a debug build: 6 seeds ×
    // 5 sessions per condition of the paper's 25 minutes (measured: docs/experiment.md).
    // What the sweep reproduces (docs/experiment.md, 12 seeds × 30 sessions):
    // actions to the first goal, tasks related to the first goal and suite
    // states reaching the second goal differ in the paper's direction with a
    // pooled 95% interval of d above 0. Task-set size and tasks related to the
    // second goal are in the paper's direction pooled but small; the
    // post-evaluation actions show no effect: those are reported, not asserted.
    let base = ExperimentSpec {
        sessions: 5,
        ..ExperimentSpec::default()
    };
    let seeds: Vec<u64> = (101..=106).collect();
    let runs = sge_sim::sweep::run_sweep(&base, &seeds, &|| {}).unwrap();
    let s = sge_sim::sweep::summarize_sweep(&base, &runs);
    assert_eq!(s.seeds.len(), 6);
    for name in [
        "actions_to_first_goal",
        "tasks_for_blue",
        "init_states_reaching_open",
    ] {
        let r = s.pooled.iter().find(|r| r.def.name == name).unwrap();
        let d = r.check.d.unwrap();
        assert!(
            r.check.direction_ok && d.lo > 0.0,
            "{name}: pooled d {:.2} [{:.2}, {:.2}], SELF {:.2} GUIDE {:.2}",
            d.d,
            d.lo,
            d.hi,
            r.check.self_.mean,
            r.check.guide.mean
        );
    }
    // The sixth measure is the paper's: a mean over the reached suite
    // states only; a session reaching none has no value (never a cap).
    let post = s
        .pooled
        .iter()
        .find(|r| r.def.name == "actions_to_blue_post")
        .unwrap();
    let cap = base.max_eval_actions as f64;
    for (_, o) in &runs {
        for r in o.self_results.iter().chain(&o.guide_results) {
            let reached: Vec<f64> = r.trials[0]
                .1
                .iter()
                .filter_map(|t| t.actions.map(|a| a as f64))
                .collect();
            match r.measures[5] {
                None => assert!(reached.is_empty()),
                Some(v) => {
                    assert!(v < cap);
                    assert!((v - reached.iter().sum::<f64>() / reached.len() as f64).abs() < 1e-12);
                }
            }
            assert_eq!(r.measures[6], Some(reached.len() as f64));
        }
    }
    assert_eq!(
        post.check.self_.n + post.check.missing.0,
        seeds.len() * base.sessions
    );
}
