//! The HTTP handlers over a real socket with a plain HTTP/1.1 client: every
//! refusal's status and counter, and what the accepted requests publish.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::os::unix::net::UnixListener;
use std::time::Duration;

use sge_ipc::{topic, Subscriber, TestPrefix};
use sge_types::ScaffoldKind;

use super::*;
use crate::serve::Limits;
use crate::{access, info, live, say};

/// The token of the test servers.
pub(crate) const TOKEN: &str = "0123456789abcdef0123456789abcdef-test";

/// An answer: status, head (lower-cased), body.
pub(crate) struct Reply {
    pub status: u16,
    pub head: String,
    pub body: String,
}

/// The console's app served by [`crate::serve::serve`] on a free loopback
/// port, on its own thread.
pub(crate) struct Server {
    pub addr: SocketAddr,
    pub counters: Arc<Counters>,
    pub shared: Arc<live::Shared>,
    app: Option<App>,
    pub thread: Option<std::thread::JoinHandle<()>>,
    say_thread: Option<std::thread::JoinHandle<()>>,
}

impl Server {
    pub(crate) fn start(prefix: &str, audio: Option<std::path::PathBuf>) -> Server {
        Server::start_with(prefix, audio, Limits::default(), None)
    }

    /// With `limits`, and TLS with `tls`.
    pub(crate) fn start_with(
        prefix: &str,
        audio: Option<std::path::PathBuf>,
        limits: Limits,
        tls: Option<tokio_rustls::TlsAcceptor>,
    ) -> Server {
        let info = info::BoxInfo::load(None, "Leo")
            .unwrap()
            .with_audio(audio.is_some());
        let shared = live::Shared::new();
        let (sayer, say_thread) = say::spawn(prefix, audio, Arc::clone(&shared)).unwrap();
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        // tokio's listener: a backlog of 1024 (std's is 128).
        let listener = rt
            .block_on(tokio::net::TcpListener::bind("127.0.0.1:0"))
            .unwrap();
        let addr = listener.local_addr().unwrap();
        let token = access::Token::parse(TOKEN).unwrap();
        let access = Access::new(addr, &[], Some(token), tls.is_some()).unwrap();
        let app = App::new(info, Arc::clone(&shared), sayer, access).with_limits(limits);
        let served = app.clone();
        let thread = std::thread::spawn(move || {
            rt.block_on(crate::serve::serve(listener, served, tls));
        });
        Server {
            addr,
            counters: Arc::clone(&app.counters),
            shared,
            app: Some(app),
            thread: Some(thread),
            say_thread: Some(say_thread),
        }
    }

    /// The served app.
    pub(crate) fn app(&self) -> &App {
        self.app
            .as_ref()
            .expect("the app lives until the server is dropped")
    }

    /// The `Host` of requests to this server.
    pub(crate) fn host(&self) -> String {
        self.addr.to_string()
    }

    /// One request with the head lines `headers` (no Host or token added);
    /// the answer.
    pub(crate) fn raw(&self, method: &str, path: &str, headers: &[String], body: &[u8]) -> Reply {
        let mut s = TcpStream::connect(self.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let mut head = format!("{method} {path} HTTP/1.1\r\nConnection: close\r\n");
        for h in headers {
            head.push_str(h);
            head.push_str("\r\n");
        }
        head.push_str(&format!("Content-Length: {}\r\n\r\n", body.len()));
        s.write_all(head.as_bytes()).unwrap();
        // A refused body may be answered before it is all read.
        let _ = s.write_all(body);
        let mut out = Vec::new();
        let _ = s.read_to_end(&mut out);
        parse_reply(&out)
    }

    /// One request with this server's Host and token; the status and the body.
    fn request(&self, method: &str, path: &str, ct: &str, body: &[u8]) -> (u16, String) {
        let headers = [
            format!("Host: {}", self.host()),
            format!("Authorization: Bearer {TOKEN}"),
            format!("Content-Type: {ct}"),
        ];
        let r = self.raw(method, path, &headers, body);
        (r.status, r.body)
    }

    fn post_json(&self, path: &str, body: &str) -> (u16, String) {
        self.request("POST", path, "application/json", body.as_bytes())
    }
}

/// An HTTP/1.1 answer's status, head and body.
pub(crate) fn parse_reply(out: &[u8]) -> Reply {
    let text = String::from_utf8_lossy(out).into_owned();
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let (head, body) = text.split_once("\r\n\r\n").unwrap_or((&text, ""));
    Reply {
        status,
        head: head.to_ascii_lowercase(),
        body: body.to_string(),
    }
}

/// Subscribers that stand for the graph: the speech service reading the
/// text, the core reading the utterances.
pub(crate) struct FakeGraph {
    pub text: Subscriber<sge_types::TextLine>,
    pub utterances: Subscriber<sge_types::Utterance>,
    _speech: sge_ipc::IpcNode,
    _core: sge_ipc::IpcNode,
}

impl FakeGraph {
    pub(crate) fn start(t: &TestPrefix) -> FakeGraph {
        let speech = sge_ipc::node("sge-speech", t.config()).unwrap();
        let core = sge_ipc::node("sge-core", t.config()).unwrap();
        FakeGraph {
            text: Subscriber::create(&speech, &topic::SPEECH_TEXT).unwrap(),
            utterances: Subscriber::create(&core, &topic::SPEECH_UTTERANCE).unwrap(),
            _speech: speech,
            _core: core,
        }
    }
}

/// Waits up to 10 s for `cond`.
pub(crate) fn wait_until(mut cond: impl FnMut() -> bool) -> bool {
    let end = std::time::Instant::now() + Duration::from_secs(10);
    while std::time::Instant::now() < end {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    cond()
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(app) = self.app.take() {
            app.shutdown();
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        // The app was the last handle of the publisher thread: it ends and
        // removes its node before the test's prefix is cleaned.
        if let Some(t) = self.say_thread.take() {
            let _ = t.join();
        }
    }
}

/// A refused request: path, content type, body, the status and the refusal counted.
type RefusalCase = (&'static str, &'static str, &'static [u8], u16, Refusal);

/// The bad requests, each with its status and refusal (too long a text is checked apart).
fn refusal_cases() -> Vec<RefusalCase> {
    vec![
        (
            "/api/say",
            "text/plain",
            b"{\"text\":\"good job\"}",
            415,
            Refusal::ContentType,
        ),
        (
            "/api/say",
            "application/json",
            &[b'{'; JSON_BODY_MAX + 1],
            413,
            Refusal::TooLarge,
        ),
        (
            "/api/say",
            "application/json",
            b"{\"text\":\"\xff\xfe\"}",
            400,
            Refusal::NotUtf8,
        ),
        (
            "/api/say",
            "application/json",
            b"good job",
            400,
            Refusal::BadJson,
        ),
        (
            "/api/say",
            "application/json",
            b"{\"words\":\"good job\"}",
            400,
            Refusal::BadJson,
        ),
        (
            "/api/say",
            "application/json",
            b"{\"text\":7}",
            400,
            Refusal::BadJson,
        ),
        (
            "/api/say",
            "application/json",
            b"{\"text\":\"   \"}",
            422,
            Refusal::EmptyText,
        ),
        (
            "/api/say",
            "application/json",
            b"{\"text\":\"good\\njob\"}",
            422,
            Refusal::ControlCharacter,
        ),
        (
            "/api/point",
            "application/json",
            b"{\"object\":\"teapot\"}",
            422,
            Refusal::UnknownObject,
        ),
        (
            "/api/point",
            "application/json",
            b"{\"object\":\"LID\"}",
            422,
            Refusal::UnknownObject,
        ),
        (
            "/api/feedback",
            "application/json",
            b"{\"kind\":\"maybe\"}",
            422,
            Refusal::UnknownFeedback,
        ),
        (
            "/api/audio",
            "application/octet-stream",
            b"\0\0",
            503,
            Refusal::AudioUnavailable,
        ),
    ]
}

#[test]
fn every_bad_input_is_refused_with_its_status_and_counted() {
    let t = TestPrefix::new();
    let server = Server::start(t.prefix().as_str(), None);
    let c = &server.counters;
    let cases = refusal_cases();
    for (path, ct, body, status, refusal) in &cases {
        let before = c.refused(*refusal);
        let (got, text) = server.request("POST", path, ct, body);
        assert_eq!(got, *status, "{path} {ct} {body:?}: {text}");
        let v: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{text}: {e}"));
        assert_eq!(v["reason"], refusal.name(), "{text}");
        assert!(!v["error"].as_str().unwrap().is_empty());
        assert_eq!(c.refused(*refusal), before + 1, "{path} {body:?}");
    }
    let long = format!("{{\"text\":\"{}\"}}", "a".repeat(TEXT_MAX + 1));
    let (got, text) = server.post_json("/api/say", &long);
    assert_eq!(got, 422, "{text}");
    assert!(text.contains("at most 128"), "{text}");
    assert_eq!(c.refused(Refusal::TextTooLong), 1);
    // Nothing was published, and the counters say so over HTTP too.
    let (got, text) = server.request("GET", "/api/counters", "text/plain", b"");
    assert_eq!(got, 200);
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["said"], 0);
    assert_eq!(v["pointed"], 0);
    assert_eq!(v["refused"]["bad_json"], 3);
    assert_eq!(v["refused"]["unknown_object"], 2);
}

#[test]
fn accepted_requests_publish_sentences_points_and_feedback() {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-console-http-test", t.config()).unwrap();
    let text = Subscriber::create(&node, &topic::SPEECH_TEXT).unwrap();
    let utterances = Subscriber::create(&node, &topic::SPEECH_UTTERANCE).unwrap();
    let server = Server::start(t.prefix().as_str(), None);

    let (got, body) = server.post_json("/api/say", r#"{"text":"  Leo, try to press the button "}"#);
    assert_eq!(got, 200, "{body}");
    let (got, body) = server.post_json("/api/feedback", r#"{"kind":"positive"}"#);
    assert_eq!(got, 200, "{body}");
    // Any words may be said: what does not parse reaches the robot as such.
    let (got, body) = server.post_json("/api/say", r#"{"text":"Leo, dance! ☺"}"#);
    assert_eq!(got, 200, "{body}");
    let mut lines = Vec::new();
    let mut sources = Vec::new();
    // Woken by the topic's event, not polled.
    let end = std::time::Instant::now() + Duration::from_secs(5);
    loop {
        let _ = text.drain(|h, l| {
            lines.push(l.text.as_str().to_string());
            sources.push(h.source_id);
        });
        let now = std::time::Instant::now();
        if lines.len() >= 3 || now >= end {
            break;
        }
        let _ = text.wait(end - now);
    }
    assert_eq!(
        lines,
        ["Leo, try to press the button", "Good job", "Leo, dance! ☺"]
    );
    assert!(sources.iter().all(|&s| s == say::CONSOLE_SOURCE_ID));
    // The publisher notified the event service (a WaitSet sleeper wakes).
    let (got, body) = server.post_json("/api/point", r#"{"object":"lid"}"#);
    assert_eq!(got, 200, "{body}");
    assert!(utterances.wait(Duration::from_secs(5)).unwrap());
    let mut points = Vec::new();
    utterances
        .drain(|_, u| points.push((u.act.kind(), u.act.point_target.as_str().to_string())))
        .unwrap();
    assert_eq!(points, [(Ok(ScaffoldKind::Point), "lid".to_string())]);
    assert_eq!(server.counters.said.load(Ordering::Relaxed), 3);
    assert_eq!(server.counters.pointed.load(Ordering::Relaxed), 1);
}

#[test]
fn push_to_talk_audio_reaches_the_socket_with_trailing_silence() {
    let t = TestPrefix::new();
    let dir = std::env::temp_dir().join(format!("sge-console-audio-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("speech.sock");
    let _ = std::fs::remove_file(&path);
    let listener = UnixListener::bind(&path).unwrap();
    let server = Server::start(t.prefix().as_str(), Some(path.clone()));
    let reader = std::thread::spawn(move || {
        let (mut s, _) = listener.accept().unwrap();
        let mut got = Vec::new();
        s.read_to_end(&mut got).unwrap();
        got
    });
    let pcm: Vec<u8> = (0..3200i16).flat_map(|i| (i * 7).to_le_bytes()).collect();
    let (got, body) = server.request("POST", "/api/audio", "application/octet-stream", &pcm);
    assert_eq!(got, 200, "{body}");
    assert!(body.contains("\"samples\":3200"), "{body}");
    let received = reader.join().unwrap();
    let silence = (16_000 * say::TRAILING_SILENCE_MS / 1000 * 2) as usize;
    assert_eq!(received.len(), pcm.len() + silence);
    assert_eq!(&received[..pcm.len()], &pcm[..]);
    assert!(received[pcm.len()..].iter().all(|&b| b == 0));
    // Odd and empty bodies are refused; a body over 15 s too.
    let (got, _) = server.request("POST", "/api/audio", "application/octet-stream", &[1, 2, 3]);
    assert_eq!(got, 422);
    let (got, _) = server.request("POST", "/api/audio", "application/octet-stream", b"");
    assert_eq!(got, 422);
    let big = vec![0u8; AUDIO_BODY_MAX + 2];
    let (got, _) = server.request("POST", "/api/audio", "application/octet-stream", &big);
    assert_eq!(got, 413);
    assert_eq!(server.counters.refused(Refusal::BadAudio), 2);
    // The recognizer went away: a clear 503.
    std::fs::remove_file(&path).unwrap();
    let (got, body) = server.request("POST", "/api/audio", "application/octet-stream", &pcm);
    assert_eq!(got, 503, "{body}");
    assert!(body.contains("--audio unix:"), "{body}");
    assert_eq!(server.counters.recordings.load(Ordering::Relaxed), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_page_and_the_box_are_served() {
    let t = TestPrefix::new();
    let server = Server::start(t.prefix().as_str(), None);
    let (got, html) = server.request("GET", "/", "text/plain", b"");
    assert_eq!(got, 200);
    assert!(html.contains("/console.js") && html.contains("id=\"good-job\""));
    let (got, js) = server.request("GET", "/console.js", "text/plain", b"");
    assert_eq!(got, 200);
    assert!(js.contains("EventSource(\"/api/events\")"));
    let (got, body) = server.request("GET", "/api/box", "text/plain", b"");
    assert_eq!(got, 200);
    let v: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(v["positive"], "Good job");
    assert!(v["objects"]
        .as_array()
        .unwrap()
        .iter()
        .any(|o| o["name"] == "lid"));
    assert!(v["sentences"]
        .as_array()
        .unwrap()
        .iter()
        .any(|s| s["kind"] == "action_suggestion" && s["action"] == "Button-Press"));
    let (got, body) = server.request("GET", "/api/state", "text/plain", b"");
    assert_eq!(got, 200);
    assert!(body.contains("\"type\":\"snapshot\""), "{body}");
}

/// Reads `s` until `text` holds `want` (10 s at most); whether it came.
pub(crate) fn read_until(s: &mut TcpStream, text: &mut String, want: &str) -> bool {
    let end = std::time::Instant::now() + Duration::from_secs(10);
    let mut buf = [0u8; 4096];
    while !text.contains(want) && std::time::Instant::now() < end {
        match s.read(&mut buf) {
            Ok(0) => return false,
            Ok(n) => text.push_str(&String::from_utf8_lossy(&buf[..n])),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(_) => return false,
        }
    }
    text.contains(want)
}

#[test]
fn the_event_stream_starts_with_a_snapshot_then_sends_each_change() {
    let t = TestPrefix::new();
    let server = Server::start(t.prefix().as_str(), None);
    server.shared.apply(
        "sge/face/cue",
        1,
        json!({"cue": "Surprise", "target_object": "", "duration_ms": 2500}),
        &[],
    );
    let mut s = TcpStream::connect(server.addr).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let get = format!(
        "GET /api/events HTTP/1.1\r\nHost: {}\r\nAuthorization: Bearer {TOKEN}\r\n\r\n",
        server.host()
    );
    s.write_all(get.as_bytes()).unwrap();
    let mut text = String::new();
    assert!(
        read_until(&mut s, &mut text, "\"type\":\"snapshot\""),
        "no snapshot: {text}"
    );
    assert!(text.contains("text/event-stream"), "{text}");
    // The snapshot holds the state from before the page connected.
    assert!(text.contains("\"cue\":\"Surprise\""), "{text}");
    // Subscribed before the snapshot was taken: every later change comes.
    server.shared.apply(
        "sge/speech/utterance",
        4,
        json!({"text": "Leo, dance", "confidence": 1.0, "spoken_at_ns": 1,
               "act": {"kind": "DidNotParse", "action": "", "labels": [], "point_target": ""}}),
        &[],
    );
    assert!(
        read_until(&mut s, &mut text, "\"type\":\"transcript\""),
        "no transcript event: {text}"
    );
    assert!(text.contains("\"who\":\"robot\""), "{text}");
    assert!(text.contains("DidNotParse"), "{text}");
    // A sample that does not decode is a problem event, not drawn.
    server
        .shared
        .apply("sge/face/cue", 5, Value::Null, &["unknown cue 99".into()]);
    assert!(
        read_until(&mut s, &mut text, "\"type\":\"problem\""),
        "no problem event: {text}"
    );
    drop(s);
    let (_, state) = server.request("GET", "/api/state", "text/plain", b"");
    let v: Value = serde_json::from_str(&state).unwrap();
    assert_eq!(v["cue"]["cue"], "Surprise", "a bad sample replaced the cue");
    assert_eq!(v["topics"]["sge/face/cue"]["bad"], 1, "{v}");
    assert_eq!(v["transcript"][0]["payload"]["act"]["kind"], "DidNotParse");
}

#[test]
fn without_a_graph_nothing_is_lost_silently_the_page_and_stderr_say_not_connected() {
    let t = TestPrefix::new();
    let server = Server::start(t.prefix().as_str(), None);
    let mut events = server.shared.subscribe();
    // The first probe comes at start: not connected, once.
    assert!(wait_until(|| server.shared.graph().connected == Some(false)));
    for (path, body) in [
        ("/api/say", r#"{"text":"Leo, try to press the button"}"#),
        ("/api/feedback", r#"{"kind":"positive"}"#),
        ("/api/point", r#"{"object":"lid"}"#),
    ] {
        let (got, text) = server.post_json(path, body);
        assert_eq!(got, 503, "{path}: {text}");
        let v: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["reason"], "not_connected", "{text}");
        assert!(
            v["error"].as_str().unwrap().contains("sge run --prefix"),
            "{text}"
        );
    }
    assert_eq!(server.counters.refused(Refusal::NotConnected), 3);
    assert_eq!(server.counters.said.load(Ordering::Relaxed), 0);
    assert_eq!(server.counters.publish_errors.load(Ordering::Relaxed), 0);
    // One change (said once on stderr), not one per request.
    assert_eq!(server.shared.graph().changes, 1);
    let (_, state) = server.request("GET", "/api/state", "text/plain", b"");
    let v: Value = serde_json::from_str(&state).unwrap();
    assert_eq!(v["graph"]["connected"], false, "{v}");
    // The graph comes: the page hears so, and the teacher is heard.
    let graph = FakeGraph::start(&t);
    assert!(wait_until(|| server.shared.graph().connected == Some(true)));
    // The pages hear of it as an event (sent just after the state changed).
    assert!(
        wait_until(|| std::iter::from_fn(|| events.try_recv().ok())
            .any(|e| e.contains("\"type\":\"graph\"") && e.contains("\"connected\":true"))),
        "no graph event for the page"
    );
    let (got, body) = server.post_json("/api/say", r#"{"text":"Leo, try to press the button"}"#);
    assert_eq!(got, 200, "{body}");
    assert!(graph.text.wait(Duration::from_secs(5)).unwrap());
    let (got, body) = server.post_json("/api/point", r#"{"object":"lid"}"#);
    assert_eq!(got, 200, "{body}");
    assert!(graph.utterances.wait(Duration::from_secs(5)).unwrap());
    assert_eq!(server.shared.graph().changes, 2);
    // It goes away again: refused again, one more change.
    drop(graph);
    assert!(wait_until(|| server.shared.graph().connected == Some(false)));
    let (got, _) = server.post_json("/api/say", r#"{"text":"Good job"}"#);
    assert_eq!(got, 503);
    assert_eq!(server.shared.graph().changes, 3);
    assert_eq!(server.counters.said.load(Ordering::Relaxed), 1);
    assert_eq!(server.counters.pointed.load(Ordering::Relaxed), 1);
}
