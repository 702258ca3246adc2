//! The console as an attacker on the same machine meets it: a rebound DNS
//! name, another web page, no token, a wrong token; and the teacher's way
//! in: the URL with the token, its cookie, a script's bearer token, TLS.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::Arc;
use std::time::Duration;

use sge_ipc::TestPrefix;

use super::*;
use crate::http::tests::{parse_reply, FakeGraph, Server, TOKEN};
use crate::serve::Limits;

const SAY: &str = r#"{"text":"Leo, try to press the button"}"#;

fn json_headers(host: &str, extra: &[String]) -> Vec<String> {
    let mut h = vec![
        format!("Host: {host}"),
        "Content-Type: application/json".to_string(),
    ];
    h.extend_from_slice(extra);
    h
}

fn reason(body: &str) -> String {
    serde_json::from_str::<serde_json::Value>(body)
        .map(|v| v["reason"].as_str().unwrap_or_default().to_string())
        .unwrap_or_default()
}

#[test]
fn a_rebound_dns_name_and_another_page_cannot_teach_even_with_the_token() {
    let t = TestPrefix::new();
    // The graph listens: whatever gets past the checks is heard.
    let graph = FakeGraph::start(&t);
    let server = Server::start(t.prefix().as_str(), None);
    let bearer = format!("Authorization: Bearer {TOKEN}");
    // The reproduction: Host and Origin of a page at evil.example.
    let evil = json_headers(
        "evil.example:8080",
        &["Origin: http://evil.example:8080".into(), bearer.clone()],
    );
    let r = server.raw("POST", "/api/say", &evil, SAY.as_bytes());
    assert_eq!(r.status, 421, "{}", r.body);
    assert_eq!(reason(&r.body), "host");
    assert!(r.body.contains("--allow-host"), "{}", r.body);
    // Our Host, another page's Origin.
    let host = server.host();
    let other_page = json_headers(
        &host,
        &["Origin: http://evil.example:8080".into(), bearer.clone()],
    );
    let r = server.raw("POST", "/api/say", &other_page, SAY.as_bytes());
    assert_eq!(r.status, 403, "{}", r.body);
    assert_eq!(reason(&r.body), "origin");
    for origin in ["null", "https://127.0.0.1", "http://127.0.0.1.evil.example"] {
        let h = json_headers(&host, &[format!("Origin: {origin}"), bearer.clone()]);
        assert_eq!(
            server.raw("POST", "/api/say", &h, SAY.as_bytes()).status,
            403,
            "{origin}"
        );
    }
    // No Host at all (HTTP/1.0 style).
    let r = server.raw("GET", "/api/box", std::slice::from_ref(&bearer), b"");
    assert_eq!(r.status, 421);
    assert_eq!(server.counters.refused(Refusal::Host), 2);
    assert_eq!(server.counters.refused(Refusal::Origin), 4);
    // Nothing reached the graph.
    assert_eq!(graph.text.drain(|_, _| {}).unwrap(), 0);
    // The console's own page (same Host and Origin) is heard.
    let own = json_headers(&host, &[format!("Origin: http://{host}"), bearer]);
    let r = server.raw("POST", "/api/say", &own, SAY.as_bytes());
    assert_eq!(r.status, 200, "{}", r.body);
    assert!(graph.text.wait(Duration::from_secs(5)).unwrap());
    // Every answer keeps the page out of frames and the token out of Referer.
    assert!(r
        .head
        .contains("content-security-policy: frame-ancestors 'none'"));
    assert!(r.head.contains("referrer-policy: no-referrer"));
}

#[test]
fn every_route_needs_the_token() {
    let t = TestPrefix::new();
    let server = Server::start(t.prefix().as_str(), None);
    let host = format!("Host: {}", server.host());
    let routes = [
        ("GET", "/"),
        ("GET", "/console.js"),
        ("GET", "/console.css"),
        ("GET", "/api/box"),
        ("GET", "/api/state"),
        ("GET", "/api/events"),
        ("GET", "/api/counters"),
        ("POST", "/api/say"),
        ("POST", "/api/feedback"),
        ("POST", "/api/point"),
        ("POST", "/api/audio"),
    ];
    let wrong = [
        vec![host.clone()],
        vec![
            host.clone(),
            "Authorization: Bearer 0123456789abcdef0123456789abcdef-tesT".into(),
        ],
        vec![host.clone(), format!("Authorization: Basic {TOKEN}")],
        vec![host.clone(), format!("Cookie: sge_console_1={TOKEN}")],
        vec![
            host.clone(),
            format!("Cookie: {}=x{TOKEN}", server.app().access().cookie_name()),
        ],
    ];
    for (method, path) in routes {
        for headers in &wrong {
            let r = server.raw(method, path, headers, SAY.as_bytes());
            assert_eq!(r.status, 401, "{method} {path} {headers:?}: {}", r.body);
            assert_eq!(reason(&r.body), "unauthorized");
            assert!(r.head.contains("www-authenticate: bearer"), "{}", r.head);
        }
    }
    let n = (routes.len() * wrong.len()) as u64;
    assert_eq!(server.counters.refused(Refusal::Unauthorized), n);
    // A wrong token in the URL is its own refusal.
    let r = server.raw(
        "GET",
        "/?token=0123456789abcdef0123456789abcdef-xxxx",
        &[host],
        b"",
    );
    assert_eq!(r.status, 401);
    assert_eq!(reason(&r.body), "bad_token");
    assert_eq!(server.counters.refused(Refusal::BadToken), 1);
}

#[test]
fn the_url_with_the_token_sets_a_strict_cookie_and_redirects_to_the_clean_url() {
    let t = TestPrefix::new();
    let server = Server::start(t.prefix().as_str(), None);
    let host = format!("Host: {}", server.host());
    let r = server.raw(
        "GET",
        &format!("/?token={TOKEN}"),
        std::slice::from_ref(&host),
        b"",
    );
    assert_eq!(r.status, 303, "{}", r.head);
    assert!(r.head.contains("\r\nlocation: /\r\n"), "{}", r.head);
    let cookie_line = r
        .head
        .lines()
        .find_map(|l| l.strip_prefix("set-cookie: "))
        .expect("a cookie")
        .to_string();
    let name = server.app().access().cookie_name().to_string();
    assert!(cookie_line.starts_with(&format!("{name}={}", TOKEN.to_ascii_lowercase())));
    for attr in ["httponly", "samesite=strict", "path=/"] {
        assert!(cookie_line.contains(attr), "{cookie_line}");
    }
    assert!(!cookie_line.contains("secure"), "no TLS: {cookie_line}");
    // Other query parameters stay.
    let r = server.raw(
        "GET",
        &format!("/api/state?a=1&token={TOKEN}&b=2"),
        std::slice::from_ref(&host),
        b"",
    );
    assert!(
        r.head.contains("\r\nlocation: /api/state?a=1&b=2\r\n"),
        "{}",
        r.head
    );
    // With the cookie, the page and its event stream answer.
    let cookie = format!("Cookie: other=1; {name}={TOKEN}");
    let r = server.raw("GET", "/api/box", &[host.clone(), cookie.clone()], b"");
    assert_eq!(r.status, 200, "{}", r.body);
    let mut s = TcpStream::connect(server.addr).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    write!(s, "GET /api/events HTTP/1.1\r\n{host}\r\n{cookie}\r\n\r\n").unwrap();
    let mut text = String::new();
    assert!(
        crate::http::tests::read_until(&mut s, &mut text, "\"type\":\"snapshot\""),
        "{text}"
    );
    assert_eq!(server.counters.refused(Refusal::Unauthorized), 0);
}

#[test]
fn the_access_rules() {
    let token = || Some(Token::parse(TOKEN).unwrap());
    let lan: SocketAddr = "192.168.1.20:8080".parse().unwrap();
    // Off loopback: the listen address and the names given; no localhost.
    let a = Access::new(lan, &["Robot-PC.lab.".into(), "::1".into()], token(), false).unwrap();
    assert!(a.host_allowed("192.168.1.20:8080"));
    assert!(a.host_allowed("robot-pc.lab:8080"));
    assert!(a.host_allowed("[::1]"));
    assert!(!a.host_allowed("localhost:8080"));
    assert!(a.origin_allowed("http://robot-pc.lab:8080"));
    // Without a token only on loopback.
    assert!(matches!(
        Access::new(lan, &[], None, false),
        Err(AccessError::NoTokenNotLoopback(_))
    ));
    let a = Access::new("127.0.0.1:0".parse().unwrap(), &[], None, false).unwrap();
    assert!(a.authorized(&HeaderMap::new()));
    // Every address: loopback names.
    let any = Access::new("0.0.0.0:8080".parse().unwrap(), &[], token(), true).unwrap();
    assert!(any.host_allowed("127.0.0.1:8080") && !any.host_allowed("0.0.0.0:8080"));
    // TLS: the scheme of the Origin, and a Secure cookie.
    assert!(any.origin_allowed("https://localhost:8080"));
    assert!(!any.origin_allowed("http://localhost:8080"));
    assert!(any.set_cookie().unwrap().ends_with("; Secure"));
    for bad in ["http://robot-pc", "robot-pc:8080", "robot pc", "", "a/b"] {
        assert!(
            matches!(
                Access::new(lan, &[bad.into()], token(), false),
                Err(AccessError::AllowHost(_))
            ),
            "{bad:?}"
        );
    }
    assert_eq!(host_of("[0:0:0:0:0:0:0:1]:80").as_deref(), Some("[::1]"));
    assert_eq!(host_of("LOCALHOST.:80").as_deref(), Some("localhost"));
    for bad in ["", "::1", "a b", "x:y", "[::1", "[::1]x", "evil.example/x"] {
        assert_eq!(host_of(bad), None, "{bad:?}");
    }
}

#[test]
fn tokens_are_random_well_formed_and_kept_private() {
    let a = Token::generate().unwrap();
    let b = Token::generate().unwrap();
    assert_ne!(a, b);
    assert_eq!(a.as_str().len(), 2 * TOKEN_BYTES);
    assert!(a.as_str().bytes().all(|c| c.is_ascii_hexdigit()));
    assert_eq!(format!("{a:?}"), "Token(…)");
    assert!(!a.matches(b.as_str().as_bytes()));
    assert!(!a.matches(&a.as_str().as_bytes()[1..]));
    for bad in [
        "short",
        &"é".repeat(40),
        &format!("{TOKEN} x"),
        &"a".repeat(300),
    ] {
        assert!(
            matches!(Token::parse(bad), Err(TokenError::Format(_))),
            "{bad:?}"
        );
    }
    use std::os::unix::fs::PermissionsExt;
    let dir = std::env::temp_dir().join(format!("sge-console-token-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("token");
    std::fs::write(&path, format!("{TOKEN}\n")).unwrap();
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).unwrap();
    let e = Token::from_file(&path).unwrap_err();
    assert!(
        matches!(e, TokenError::Permissions { mode: 0o644, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("chmod 600"), "{e}");
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
    assert_eq!(Token::from_file(&path).unwrap().as_str(), TOKEN);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A certificate for localhost and 127.0.0.1, as PEM files in `dir`.
fn test_certificate(dir: &std::path::Path) -> (std::path::PathBuf, std::path::PathBuf, Vec<u8>) {
    let names = vec!["localhost".to_string(), "127.0.0.1".to_string()];
    let rcgen::CertifiedKey { cert, signing_key } =
        rcgen::generate_simple_self_signed(names).unwrap();
    let cert_path = dir.join("cert.pem");
    let key_path = dir.join("key.pem");
    std::fs::write(&cert_path, cert.pem()).unwrap();
    std::fs::write(&key_path, signing_key.serialize_pem()).unwrap();
    (cert_path, key_path, cert.der().to_vec())
}

/// One HTTPS request to `server` trusting only `cert_der`; the answer.
fn https(server: &Server, cert_der: &[u8], request: &str) -> crate::http::tests::Reply {
    let mut roots = rustls::RootCertStore::empty();
    roots
        .add(rustls::pki_types::CertificateDer::from(cert_der.to_vec()))
        .unwrap();
    #[allow(deprecated)] // as in crate::tls
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let config = rustls::ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .unwrap()
        .with_root_certificates(roots)
        .with_no_client_auth();
    let name = rustls::pki_types::ServerName::try_from("localhost").unwrap();
    let conn = rustls::ClientConnection::new(Arc::new(config), name).unwrap();
    let tcp = TcpStream::connect(server.addr).unwrap();
    tcp.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let mut tls = rustls::StreamOwned::new(conn, tcp);
    tls.write_all(request.as_bytes()).unwrap();
    let mut out = Vec::new();
    // The server closes without close_notify after `Connection: close`.
    let _ = tls.read_to_end(&mut out);
    parse_reply(&out)
}

#[test]
fn over_tls_the_cookie_is_secure_and_plain_http_is_refused() {
    let t = TestPrefix::new();
    let dir = std::env::temp_dir().join(format!("sge-console-tls-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (cert, key, der) = test_certificate(&dir);
    let acceptor = crate::tls::acceptor(&cert, &key).unwrap();
    let server = Server::start_with(t.prefix().as_str(), None, Limits::default(), Some(acceptor));
    let host = server.host();
    let r = https(
        &server,
        &der,
        &format!("GET /?token={TOKEN} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"),
    );
    assert_eq!(r.status, 303, "{}", r.head);
    let cookie = r
        .head
        .lines()
        .find(|l| l.starts_with("set-cookie:"))
        .unwrap();
    assert!(cookie.contains("; secure"), "{cookie}");
    let r = https(
        &server,
        &der,
        &format!(
            "GET /api/box HTTP/1.1\r\nHost: {host}\r\nOrigin: https://{host}\r\n\
             Authorization: Bearer {TOKEN}\r\nConnection: close\r\n\r\n"
        ),
    );
    assert_eq!(r.status, 200, "{}", r.body);
    assert!(r.body.contains("\"positive\":\"Good job\""));
    // Plain HTTP on the TLS port: no answer, a counted handshake failure.
    let plain = server.raw("GET", "/api/box", &[format!("Host: {host}")], b"");
    assert_eq!(plain.status, 0);
    assert!(crate::http::tests::wait_until(|| server
        .counters
        .connections
        .tls_failures
        .load(std::sync::atomic::Ordering::Relaxed)
        == 1));
    // A missing or empty file is a clear error.
    let empty = dir.join("empty.pem");
    std::fs::write(&empty, "").unwrap();
    assert!(matches!(
        crate::tls::acceptor(&empty, &key),
        Err(crate::tls::TlsError::NoCert(_))
    ));
    assert!(matches!(
        crate::tls::acceptor(&cert, &empty),
        Err(crate::tls::TlsError::Key { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}
