use super::*;

fn vars() -> Vars {
    Vars {
        prefix: "p_".into(),
        vicon_port: 4242,
        checkpoint: "/x/cp.bin".into(),
        condition: Condition::Guide,
        run_dir: "/x".into(),
    }
}

#[test]
fn default_graph_parses_and_has_every_service() {
    let g = Graph::default_graph().unwrap();
    let names: Vec<&str> = g.processes.iter().map(|p| p.binary.as_str()).collect();
    for b in [
        "sge-world",
        "sge-vicon",
        "sge-camera",
        "sge-speech",
        "sge-core",
        "sge-motor",
        "sge-teacher",
    ] {
        assert!(names.contains(&b), "{b} missing from the default graph");
    }
    // The teacher only in GUIDE; every process gets the prefix.
    assert!(g
        .processes_for(Condition::SelfLearning)
        .all(|p| p.binary != "sge-teacher"));
    assert!(g
        .processes_for(Condition::Guide)
        .any(|p| p.binary == "sge-teacher"));
    for p in &g.processes {
        let args = p.expand_args(&vars()).unwrap();
        let i = args.iter().position(|a| a == "--prefix").unwrap();
        assert_eq!(args[i + 1], "p_", "{}", p.name);
    }
    // The core gets the checkpoint and is always restarted.
    let core = g.processes.iter().find(|p| p.binary == "sge-core").unwrap();
    assert!(core
        .expand_args(&vars())
        .unwrap()
        .contains(&"/x/cp.bin".to_string()));
    assert_eq!(core.restart, RestartPolicy::Always);
}

#[test]
fn substitution_replaces_every_variable_and_escapes() {
    let v = vars();
    let e = |t: &str| expand(t, |n| v.get(n));
    assert_eq!(e("127.0.0.1:{vicon_port}").unwrap(), "127.0.0.1:4242");
    assert_eq!(e("{prefix}{condition}").unwrap(), "p_guide");
    assert_eq!(e("{run_dir}/log").unwrap(), "/x/log");
    assert_eq!(
        e("{{literal}} {checkpoint}").unwrap(),
        "{literal} /x/cp.bin"
    );
    assert_eq!(e("no braces").unwrap(), "no braces");
    assert_eq!(
        e("{nope}"),
        Err(SubstituteError::UnknownVariable("nope".into()))
    );
    assert!(matches!(e("{prefix"), Err(SubstituteError::Unbalanced(_))));
    assert!(matches!(e("a}b"), Err(SubstituteError::Unbalanced(_))));
    assert!(matches!(e("{a{b}"), Err(SubstituteError::Unbalanced(_))));
}

#[test]
fn defaults_apply_and_processes_override() {
    let g = Graph::parse(
        r#"
        [defaults]
        restart = "never"
        max_restarts = 3
        backoff_base_ms = 50
        backoff_max_ms = 400
        [[process]]
        name = "a"
        binary = "/bin/true"
        [[process]]
        name = "b"
        binary = "sge-b"
        package = "sge-bee"
        restart = "always"
        max_restarts = 7
        backoff_max_ms = 800
        env = { RUST_LOG = "info", X = "{prefix}" }
    "#,
    )
    .unwrap();
    let (a, b) = (&g.processes[0], &g.processes[1]);
    assert_eq!(a.restart, RestartPolicy::Never);
    assert_eq!(a.max_restarts, 3);
    assert_eq!(a.package, "/bin/true");
    assert!(a.binary_is_path());
    assert_eq!(a.backoff.base, Duration::from_millis(50));
    assert_eq!(a.backoff.stable_after, Duration::from_millis(10_000));
    assert_eq!(b.restart, RestartPolicy::Always);
    assert_eq!(b.max_restarts, 7);
    assert_eq!(b.package, "sge-bee");
    assert!(!b.binary_is_path());
    assert_eq!(b.backoff.max, Duration::from_millis(800));
    assert_eq!(
        b.expand_env(&vars()).unwrap(),
        [
            ("RUST_LOG".into(), "info".into()),
            ("X".into(), "p_".into())
        ]
    );
}

#[test]
fn bad_graphs_are_rejected_with_the_reason() {
    let bad = |t: &str| Graph::parse(t).unwrap_err();
    assert!(matches!(bad(""), GraphLoadError::Empty));
    assert!(matches!(
        bad("[[process]]\nname = \"a\""),
        GraphLoadError::Toml(_)
    ));
    assert!(matches!(
        bad("[[process]]\nname=\"a\"\nbinary=\"x\"\nrestrat=\"always\""),
        GraphLoadError::Toml(_)
    ));
    assert!(matches!(
        bad("[[process]]\nname=\"a\"\nbinary=\"x\"\nrestart=\"sometimes\""),
        GraphLoadError::Toml(_)
    ));
    assert!(matches!(
        bad("[[process]]\nname=\"a\"\nbinary=\"x\"\n[[process]]\nname=\"a\"\nbinary=\"y\""),
        GraphLoadError::DuplicateName(_)
    ));
    assert!(matches!(
        bad("[[process]]\nname=\"a b\"\nbinary=\"x\""),
        GraphLoadError::BadName(_)
    ));
    assert!(matches!(
        bad("[[process]]\nname=\"a\"\nbinary=\"\""),
        GraphLoadError::BadName(_)
    ));
    assert!(matches!(
        bad("[[process]]\nname=\"a\"\nbinary=\"x\"\nbackoff_base_ms=0"),
        GraphLoadError::BadBackoff(_)
    ));
    assert!(matches!(
        bad("[[process]]\nname=\"a\"\nbinary=\"x\"\nbackoff_base_ms=500\nbackoff_max_ms=100"),
        GraphLoadError::BadBackoff(_)
    ));
    let e = bad("[[process]]\nname=\"a\"\nbinary=\"x\"\nargs=[\"{vicon}\"]");
    assert!(
        e.to_string().contains("unknown substitution {vicon}"),
        "{e}"
    );
    assert!(matches!(
        bad("[[process]]\nname=\"a\"\nbinary=\"x\"\nonly_in=\"both\""),
        GraphLoadError::Toml(_)
    ));
}

#[test]
fn backoff_doubles_up_to_max() {
    let b = Backoff {
        base: Duration::from_millis(200),
        max: Duration::from_millis(5_000),
        stable_after: Duration::from_secs(10),
    };
    let ms: Vec<u128> = (0..=8).map(|n| b.delay(n).as_millis()).collect();
    assert_eq!(ms, [200, 200, 400, 800, 1600, 3200, 5000, 5000, 5000]);
    // No overflow for absurd counts.
    assert_eq!(b.delay(u32::MAX), Duration::from_millis(5_000));
}

#[test]
fn restart_policy_decides_by_exit_outcome() {
    assert!(RestartPolicy::Always.restarts_after(true));
    assert!(RestartPolicy::Always.restarts_after(false));
    assert!(!RestartPolicy::OnFailure.restarts_after(true));
    assert!(RestartPolicy::OnFailure.restarts_after(false));
    assert!(!RestartPolicy::Never.restarts_after(false));
}
