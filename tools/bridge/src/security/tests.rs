//! The security checks: which endpoints need authentication, which options
//! fit together, what zenoh is given.

use super::*;

fn with_tls(client_auth: bool) -> Security {
    Security {
        tls: Some(Tls {
            cert: Some("a.pem".into()),
            key: Some("a.key".into()),
            ca: Some("ca.pem".into()),
            client_auth,
        }),
        ..Security::default()
    }
}

/// A file in a folder of this test process, with `text`.
fn file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sge-bridge-security-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn loopback_needs_no_authentication() {
    let open = Security::default();
    for e in [
        "tcp/127.0.0.1:7447",
        "tcp/127.8.9.1:7447",
        "tcp/[::1]:7447",
        "tcp/localhost:7447",
        "tcp/LOCALHOST:7447?rel=1#iface=lo",
    ] {
        for role in [Role::Listen, Role::Connect] {
            assert_eq!(
                open.check_endpoint(role, e).unwrap(),
                Vec::<String>::new(),
                "{e}"
            );
        }
    }
    assert!(open
        .check(&["tcp/127.0.0.1:1".into()], &["tcp/[::1]:2".into()], false)
        .is_ok());
}

#[test]
fn the_network_without_authentication_is_refused_as_a_usage_error() {
    let open = Security::default();
    for e in [
        "tcp/0.0.0.0:7447",
        "tcp/[::]:7447",
        "tcp/192.168.1.20:7447",
        "tcp/[fe80::1]:7447",
        "tcp/[::ffff:127.0.0.1]:7447",
        "tcp/robot-pc:7447",
    ] {
        for (role, verb) in [(Role::Listen, "listen on"), (Role::Connect, "connect to")] {
            let err = open.check_endpoint(role, e).unwrap_err();
            assert!(err.is_usage(), "{e}: {err}");
            let m = err.to_string();
            assert!(m.contains(&format!("refusing to {verb} {e}")), "{m}");
            assert!(m.contains("--insecure"), "{m}");
        }
    }
    // The first refused endpoint stops the check.
    let err = open
        .check(
            &["tcp/127.0.0.1:1".into()],
            &["tcp/10.0.0.2:7447".into()],
            false,
        )
        .unwrap_err();
    assert!(
        err.to_string().contains("connect to tcp/10.0.0.2:7447"),
        "{err}"
    );
}

#[test]
fn insecure_allows_it_with_a_warning() {
    let s = Security {
        insecure: true,
        ..Security::default()
    };
    let w = s.check(&["tcp/0.0.0.0:7447".into()], &[], false).unwrap();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].starts_with("--insecure: tcp/0.0.0.0:7447"), "{w:?}");
    assert!(s.check(&[], &[], true).unwrap()[0].contains("--scout"));
}

#[test]
fn each_role_has_its_own_authentication() {
    let listener = Security {
        credentials_file: Some("users".into()),
        ..Security::default()
    };
    let connector = Security {
        login: Some(("robot".into(), "pw".into())),
        ..Security::default()
    };
    let e = "tcp/0.0.0.0:7447";
    // A dictionary makes the peers log in; it does not log us in.
    assert!(listener.check_endpoint(Role::Connect, e).is_err());
    assert!(connector.check_endpoint(Role::Listen, e).is_err());
    // Over plain TCP, allowed with a warning that it is in clear.
    let w = listener.check_endpoint(Role::Listen, e).unwrap();
    assert!(w[0].contains("in clear"), "{w:?}");
    assert!(connector
        .check_endpoint(Role::Connect, "tcp/robot-pc:7447")
        .is_ok());
    // Mutual TLS authenticates both roles on tls/ …
    let mtls = with_tls(true);
    for role in [Role::Listen, Role::Connect] {
        assert_eq!(
            mtls.check_endpoint(role, "tls/0.0.0.0:7447").unwrap(),
            Vec::<String>::new()
        );
    }
    // … server-only TLS authenticates nobody who connects.
    let err = with_tls(false)
        .check_endpoint(Role::Listen, "tls/0.0.0.0:7447")
        .unwrap_err();
    assert!(err.to_string().contains("refusing to listen on"), "{err}");
    // TLS files and a plain TCP endpoint on the network: refused.
    let err = mtls.check_endpoint(Role::Listen, e).unwrap_err();
    assert!(err.to_string().contains("use tls/0.0.0.0:7447"), "{err}");
    // Scouting needs some authentication.
    assert!(Security::default()
        .check(&[], &[], true)
        .unwrap_err()
        .is_usage());
    assert!(connector.check(&[], &[], true).is_ok());
}

#[test]
fn tls_endpoints_need_their_files_and_other_protocols_are_refused() {
    let open = Security::default();
    let err = open
        .check_endpoint(Role::Listen, "tls/127.0.0.1:7447")
        .unwrap_err();
    assert!(
        err.to_string().contains("needs --tls-cert and --tls-key"),
        "{err}"
    );
    let err = open
        .check_endpoint(Role::Connect, "tls/localhost:7447")
        .unwrap_err();
    assert!(err.to_string().contains("needs --tls-ca"), "{err}");
    for bad in [
        "udp/127.0.0.1:7447",
        "127.0.0.1:7447",
        "tcp/:7447",
        "tcp/127.0.0.1",
    ] {
        let err = open.check_endpoint(Role::Listen, bad).unwrap_err();
        assert!(err.is_usage(), "{bad}: {err}");
    }
    assert_eq!(
        split_endpoint("tls/[::1]:7447?x=1").unwrap(),
        ("tls", "::1")
    );
}

#[test]
fn the_options_must_fit_together() {
    let pw = file("pw", "s3cret pass\nignored\n");
    let (s, _) = Security::from_args(&SecurityArgs {
        user: Some("robot".into()),
        password_file: Some(pw.clone()),
        ..SecurityArgs::default()
    })
    .unwrap();
    let (user, secret) = s.login.clone().unwrap();
    assert_eq!((user.as_str(), secret.expose()), ("robot", "s3cret pass"));
    assert!(!format!("{s:?}").contains("s3cret"), "{s:?}");
    let refused = |a: SecurityArgs, want: &str| {
        let err = Security::from_args(&a).unwrap_err();
        assert!(err.is_usage() && err.to_string().contains(want), "{err}");
    };
    refused(
        SecurityArgs {
            user: Some("robot".into()),
            ..SecurityArgs::default()
        },
        "--user needs --password-file",
    );
    refused(
        SecurityArgs {
            password_file: Some(pw.clone()),
            ..SecurityArgs::default()
        },
        "--password-file needs --user",
    );
    refused(
        SecurityArgs {
            user: Some("a:b".into()),
            password_file: Some(pw),
            ..SecurityArgs::default()
        },
        "has no ':'",
    );
    refused(
        SecurityArgs {
            user: Some("robot".into()),
            password_file: Some(file("empty", "\n")),
            ..SecurityArgs::default()
        },
        "first line is empty",
    );
    refused(
        SecurityArgs {
            credentials_file: Some(file("users", "robot:pw1\n\nconsole-no-colon\n")),
            ..SecurityArgs::default()
        },
        "line 3: expected user:password",
    );
    refused(
        SecurityArgs {
            tls_cert: Some(file("a.pem", "x")),
            ..SecurityArgs::default()
        },
        "--tls-cert and --tls-key go together",
    );
    refused(
        SecurityArgs {
            tls_client_auth: true,
            ..SecurityArgs::default()
        },
        "--tls-client-auth needs --tls-ca",
    );
    // A file that is not there: an I/O error (exit 1), naming it.
    let err = Security::from_args(&SecurityArgs {
        credentials_file: Some("/nonexistent/users".into()),
        ..SecurityArgs::default()
    })
    .unwrap_err();
    assert!(
        !err.is_usage() && err.to_string().contains("/nonexistent/users"),
        "{err}"
    );
}

#[test]
fn a_malformed_dictionary_line_is_named_not_shown() {
    let err = Security::from_args(&SecurityArgs {
        credentials_file: Some(file("leaky", "robot:pw1\nsecret-without-colon\n")),
        ..SecurityArgs::default()
    })
    .unwrap_err();
    assert!(err.to_string().contains("line 2"), "{err}");
    assert!(!err.to_string().contains("secret-without-colon"), "{err}");
}

#[test]
fn files_others_can_read_are_warned_about() {
    use std::os::unix::fs::PermissionsExt;
    let pw = file("loose", "pw\n");
    std::fs::set_permissions(&pw, std::fs::Permissions::from_mode(0o644)).unwrap();
    let args = SecurityArgs {
        user: Some("robot".into()),
        password_file: Some(pw.clone()),
        ..SecurityArgs::default()
    };
    let (_, w) = Security::from_args(&args).unwrap();
    assert!(w.iter().any(|w| w.contains("chmod 600")), "{w:?}");
    std::fs::set_permissions(&pw, std::fs::Permissions::from_mode(0o600)).unwrap();
    assert!(Security::from_args(&args).unwrap().1.is_empty());
}

#[test]
fn zenoh_takes_the_access_control_and_the_settings() {
    let acl = access_control(&["sge/speech/text".into()], &["sge/belief/state".into()]);
    let mut c = zenoh::Config::default();
    c.insert_json5("access_control", &acl.to_string()).unwrap();
    let rules = acl["rules"].as_array().unwrap();
    assert_eq!(rules.len(), 5);
    assert_eq!(acl["default_permission"], "deny");
    // One direction only: its two rules.
    let only = access_control(&["sge/speech/text".into()], &[]);
    assert_eq!(only["rules"].as_array().unwrap().len(), 3);
    c.insert_json5("access_control", &only.to_string()).unwrap();
    let s = Security {
        login: Some(("robot".into(), "pw".into())),
        credentials_file: Some("users".into()),
        ..with_tls(true)
    };
    s.apply(&mut c).unwrap();
    let text = format!("{c:?}");
    assert!(text.contains("ca.pem") && text.contains("users"), "{text}");
}
