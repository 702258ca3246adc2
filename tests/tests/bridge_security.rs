//! `sge bridge` as an attacker on the same machine meets it
//! (docs/hosts.md, "Security" and "Threat model"): two graphs in their own
//! iceoryx2 prefixes, two bridge processes over zenoh on loopback, the
//! certificates made by `tools/bridge/scripts/make-certs.sh` (openssl).
//!
//! - with mutual TLS and the right user/password, samples cross;
//! - with a wrong password, nothing crosses: the listener counts the
//!   refused sessions, the connecting bridge counts its refusals and has
//!   no peer;
//! - with mutual TLS, a bridge without a certificate and a plain TCP
//!   client are refused at the handshake and counted;
//! - a non-loopback endpoint (or `--scout`) without authentication is
//!   refused with exit code 2; `--insecure` allows it, with a warning.
//!
//! The access control (a peer's put on a key not imported) is tested
//! in-process in `tools/bridge/src/tests.rs`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use sge_ipc::{topic, Publisher, Subscriber};
use sge_tests::graph::{free_tcp_port, Graph};
use sge_tests::{build, read_json};
use sge_types::BeliefState;

/// The repository's root (this crate is `tests/`).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// A certificate authority and certificates `a` and `b` in `dir/certs`.
fn make_certs(dir: &Path) -> PathBuf {
    let certs = dir.join("certs");
    let out = std::process::Command::new("bash")
        .arg(root().join("tools/bridge/scripts/make-certs.sh"))
        .arg(&certs)
        .args(["a", "b"])
        .output()
        .expect("run make-certs.sh (needs bash and openssl: apt-get install openssl)");
    assert!(
        out.status.success(),
        "make-certs.sh failed (is openssl installed?):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    certs
}

/// A file of `text`, mode 600.
fn secret_file(path: PathBuf, text: &str) -> String {
    use std::os::unix::fs::OpenOptionsExt;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(0o600)
        .open(&path)
        .expect("create a secret file");
    f.write_all(text.as_bytes()).expect("write a secret file");
    path.to_str().expect("UTF-8 path").to_string()
}

/// The two sides: A exports `sge/belief/**` and listens, B imports it and
/// connects; each bridge writes its summary on exit (`a.json`, `b.json`).
struct Pair {
    a: Graph,
    b: Graph,
}

impl Pair {
    fn new(name: &str) -> Self {
        Self {
            a: Graph::new(&format!("{name}_a")),
            b: Graph::new(&format!("{name}_b")),
        }
    }

    /// Starts B (connecting) with `b_args`, then A (listening) with
    /// `a_args`, each with its prefix, topics, a bound and its JSON.
    fn start(&mut self, a_args: &[String], b_args: &[String]) {
        let sge = build::bin("sge");
        for (g, dir, file, extra) in [
            (&mut self.b, "--import", "b.json", b_args),
            (&mut self.a, "--export", "a.json", a_args),
        ] {
            let json = g.path(file).to_str().expect("UTF-8 path").to_string();
            let mut args: Vec<String> = [
                "bridge",
                "--prefix",
                g.prefix(),
                dir,
                "sge/belief/**",
                "--seconds",
                "60",
                "--stats-every",
                "1",
                "--json",
                &json,
            ]
            .iter()
            .map(|s| s.to_string())
            .collect();
            args.extend_from_slice(extra);
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            g.spawn("bridge", &sge, &args);
        }
    }

    fn logs(&self) -> String {
        format!("A:\n{}\nB:\n{}", self.a.log("bridge"), self.b.log("bridge"))
    }

    /// SIGINT to both bridges; their summaries.
    fn stop(&mut self) -> (serde_json::Value, serde_json::Value) {
        let mut out = Vec::new();
        for (g, file) in [(&mut self.a, "a.json"), (&mut self.b, "b.json")] {
            g.signal("bridge", libc::SIGINT);
            let status = g.wait("bridge", Duration::from_secs(20));
            assert!(
                status.is_some_and(|s| s.success()),
                "the bridge did not exit cleanly ({status:?}):\n{}",
                g.log("bridge")
            );
            out.push(read_json(&g.path(file)));
        }
        let b = out.pop().unwrap_or_default();
        let a = out.pop().unwrap_or_default();
        (a, b)
    }
}

/// Publishes belief states on A until `done` (checked every 50 ms, at most
/// 30 s); returns how many arrived on B.
fn publish_until(pair: &Pair, name: &str, mut done: impl FnMut(u64) -> bool) -> u64 {
    let node = pair.a.node(&format!("{name}-pub"));
    let mut publisher = Publisher::create(&node, &topic::BELIEF_STATE, 3).unwrap();
    let sub_node = pair.b.node(&format!("{name}-sub"));
    let sub = Subscriber::create(&sub_node, &topic::BELIEF_STATE).unwrap();
    let end = Instant::now() + Duration::from_secs(30);
    let mut received = 0;
    while !done(received) {
        assert!(
            Instant::now() < end,
            "the condition did not come in 30 s ({received} received):\n{}",
            pair.logs()
        );
        publisher
            .send_copy(BeliefState::new(1), sge_ipc::now_ns())
            .unwrap();
        sub.wait(Duration::from_millis(50)).unwrap();
        received += sub.drain(|_, _| {}).unwrap() as u64;
    }
    received
}

/// The largest N of "N {what}" in a bridge's stats lines.
fn most(log: &str, what: &str) -> u64 {
    log.match_indices(what)
        .filter_map(|(i, _)| {
            let before = log[..i].trim_end();
            let digits = before.rsplit(|c: char| !c.is_ascii_digit()).next()?;
            digits.parse().ok()
        })
        .max()
        .unwrap_or(0)
}

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

fn belief(summary: &serde_json::Value) -> &serde_json::Value {
    summary["topics"]
        .as_array()
        .and_then(|t| t.iter().find(|x| x["topic"] == "sge/belief/state"))
        .unwrap_or_else(|| panic!("no sge/belief/state in {summary}"))
}

#[test]
fn with_mutual_tls_and_the_right_login_samples_cross() {
    let mut pair = Pair::new("bsec_ok");
    let certs = make_certs(pair.a.dir());
    let c = |f: &str| certs.join(f).to_str().expect("UTF-8").to_string();
    let users = secret_file(pair.a.path("users"), "robot:right horse\nconsole:other\n");
    let pw = secret_file(pair.b.path("pw"), "right horse\n");
    let port = free_tcp_port();
    let tls = |me: &str| {
        s(&[
            "--tls-cert",
            &c(&format!("{me}.pem")),
            "--tls-key",
            &c(&format!("{me}.key")),
            "--tls-ca",
            &c("ca.pem"),
            "--tls-client-auth",
        ])
    };
    let mut a = s(&[
        "--listen",
        &format!("tls/127.0.0.1:{port}"),
        "--credentials-file",
        &users,
    ]);
    a.extend(tls("a"));
    let mut b = s(&[
        "--connect",
        &format!("tls/localhost:{port}"),
        "--user",
        "robot",
        "--password-file",
        &pw,
    ]);
    b.extend(tls("b"));
    pair.start(&a, &b);
    publish_until(&pair, "test-ok", |n| n >= 3);
    let (sa, sb) = pair.stop();
    assert!(belief(&sb)["forwarded"].as_u64() >= Some(3), "{sb}");
    for (side, sum) in [("A", &sa), ("B", &sb)] {
        assert_eq!(sum["security"]["tls"], true, "{side}: {sum}");
        assert_eq!(sum["security"]["mutual_tls"], true, "{side}: {sum}");
        assert!(sum["peers_max"].as_u64() >= Some(1), "{side}: {sum}");
        let r = &sum["refusals"];
        assert_eq!(r["counted"], true, "{side}: {sum}");
        for k in ["auth", "tls", "by_peer", "acl_denied"] {
            assert_eq!(r[k], 0, "{side} {k}: {sum}");
        }
    }
    assert_eq!(sa["security"]["credentials"], true, "{sa}");
    assert_eq!(sb["security"]["login"], true, "{sb}");
}

#[test]
fn a_wrong_password_is_refused_counted_and_nothing_crosses() {
    let mut pair = Pair::new("bsec_pw");
    let certs = make_certs(pair.a.dir());
    let c = |f: &str| certs.join(f).to_str().expect("UTF-8").to_string();
    let users = secret_file(pair.a.path("users"), "robot:right horse\n");
    let pw = secret_file(pair.b.path("pw"), "wrong horse\n");
    let port = free_tcp_port();
    // TLS without client certificates: the login is the only proof.
    pair.start(
        &s(&[
            "--listen",
            &format!("tls/127.0.0.1:{port}"),
            "--tls-cert",
            &c("a.pem"),
            "--tls-key",
            &c("a.key"),
            "--credentials-file",
            &users,
        ]),
        &s(&[
            "--connect",
            &format!("tls/127.0.0.1:{port}"),
            "--tls-ca",
            &c("ca.pem"),
            "--user",
            "robot",
            "--password-file",
            &pw,
        ]),
    );
    // Each side prints its first refusal at once; B retries every second,
    // so three refusals take about three seconds of publishing.
    let received = publish_until(&pair, "test-pw", |_| {
        let (a, b) = (pair.a.log("bridge"), pair.b.log("bridge"));
        most(&a, "sessions refused here") >= 3
            && b.contains("the peer refused this bridge's session")
    });
    assert_eq!(received, 0, "{}", pair.logs());
    let (sa, sb) = pair.stop();
    assert!(sa["refusals"]["auth"].as_u64() >= Some(3), "{sa}");
    assert_eq!(sa["refusals"]["tls"], 0, "{sa}");
    let last = sa["refusals"]["last"].as_str().unwrap_or_default();
    assert!(last.contains("Invalid password"), "{sa}");
    assert!(sb["refusals"]["by_peer"].as_u64() >= Some(2), "{sb}");
    // A's puts had no peer to go to; B imported nothing.
    assert_eq!(belief(&sb)["forwarded"], 0, "{sb}");
    for (side, sum) in [("A", &sa), ("B", &sb)] {
        assert_eq!(sum["peers_max"], 0, "{side}: {sum}");
    }
    // The exit table says it too.
    let n = sa["refusals"]["auth"].as_u64().unwrap_or_default();
    let line = format!("sessions refused here {n} (user/password {n}, TLS 0)");
    assert!(
        pair.a.log("bridge").contains(&line),
        "{line}:\n{}",
        pair.logs()
    );
}

#[test]
fn mutual_tls_refuses_a_peer_without_a_certificate_and_a_plain_tcp_client() {
    let mut pair = Pair::new("bsec_mtls");
    let certs = make_certs(pair.a.dir());
    let c = |f: &str| certs.join(f).to_str().expect("UTF-8").to_string();
    let port = free_tcp_port();
    pair.start(
        &s(&[
            "--listen",
            &format!("tls/127.0.0.1:{port}"),
            "--tls-cert",
            &c("a.pem"),
            "--tls-key",
            &c("a.key"),
            "--tls-ca",
            &c("ca.pem"),
            "--tls-client-auth",
        ]),
        // It trusts A's authority but has no certificate of its own.
        &s(&[
            "--connect",
            &format!("tls/127.0.0.1:{port}"),
            "--tls-ca",
            &c("ca.pem"),
        ]),
    );
    // An attacker speaking plain TCP (zenoh's bytes would do as well) to
    // the TLS port, once A listens.
    let mut attacked = false;
    let received = publish_until(&pair, "test-mtls", |_| {
        if !attacked {
            if let Ok(mut s) = std::net::TcpStream::connect(("127.0.0.1", port)) {
                let _ = s.write_all(b"not TLS at all\r\n\r\n");
                attacked = true;
            }
        }
        let a = pair.a.log("bridge");
        attacked
            && a.contains("refused a peer's TLS handshake")
            && most(&a, "sessions refused here") >= 3
    });
    assert_eq!(received, 0, "{}", pair.logs());
    let (sa, sb) = pair.stop();
    assert!(sa["refusals"]["tls"].as_u64() >= Some(3), "{sa}");
    assert_eq!(sa["refusals"]["auth"], 0, "{sa}");
    assert!(sb["refusals"]["by_peer"].as_u64() >= Some(1), "{sb}");
    assert_eq!(sa["peers_max"], 0, "{sa}");
}

/// `sge bridge ARGS` on `g`'s prefix, to its end (at most 20 s).
fn run(g: &Graph, args: &[&str]) -> std::process::Output {
    let mut cmd = std::process::Command::new(build::bin("sge"));
    cmd.args([
        "bridge",
        "--prefix",
        g.prefix(),
        "--export",
        "sge/belief/**",
    ])
    .args(args)
    .args(["--seconds", "20"]);
    let out = cmd.output().expect("run sge bridge");
    assert!(out.status.code().is_some(), "killed by a signal: {out:?}");
    out
}

#[test]
fn the_network_without_authentication_is_refused_and_insecure_allows_it() {
    let g = Graph::new("bsec_refuse");
    let port = free_tcp_port();
    let any = format!("tcp/0.0.0.0:{port}");
    for (args, want) in [
        (
            vec!["--listen", any.as_str()],
            format!("refusing to listen on {any} without authentication"),
        ),
        // Refused before zenoh starts: no packet leaves for this address.
        (
            vec!["--connect", "tcp/192.0.2.1:7447"],
            "refusing to connect to tcp/192.0.2.1:7447".into(),
        ),
        (
            vec!["--listen", "tcp/127.0.0.1:1", "--scout"],
            "refusing --scout without authentication".into(),
        ),
        (
            vec!["--user", "robot", "--connect", "tcp/127.0.0.1:1"],
            "--user needs --password-file".into(),
        ),
    ] {
        let out = run(&g, &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&want), "{args:?}: {err}");
        assert!(err.starts_with("sge: error: "), "{args:?}: {err}");
    }

    // --insecure: A on every interface (the test sends only to loopback).
    let mut pair = Pair::new("bsec_insecure");
    pair.start(
        &s(&["--listen", &any, "--insecure"]),
        &s(&["--connect", &format!("tcp/127.0.0.1:{port}")]),
    );
    publish_until(&pair, "test-insecure", |n| n >= 1);
    let (sa, _) = pair.stop();
    let log = pair.a.log("bridge");
    assert!(
        log.contains(&format!(
            "sge bridge: warning: --insecure: {any} is not loopback"
        )),
        "{log}"
    );
    assert_eq!(sa["security"]["insecure"], true, "{sa}");
}
