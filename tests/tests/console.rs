//! `sge console` in a real browser (docs/console.md): a GUIDE graph without
//! the simulated teacher (`sge run --condition guide --teacher none`) on its
//! own prefix, `sge console` on a free port, and Debian's headless Chromium
//! driven over the DevTools protocol (raw CDP over a tungstenite WebSocket).
//!
//! The console starts before the graph: the page, opened with the URL the
//! console printed (its access token), first shows "not connected", then
//! "live" once the graph is up. The test waits for a transparency cue to
//! show in the page's DOM, clicks
//! the action suggestion "Leo, try to press the button" with real mouse
//! events and checks that the robot hears it as a suggestion and then acts
//! on it (a `Button-Press` motor command), then clicks "Good job" and checks
//! that it reaches `sge/speech/utterance` as positive feedback and shows in
//! the page's transcript. Every wait is on a condition, bounded.
//!
//! Without `/usr/bin/chromium` (env `SGE_CHROMIUM` names another) the test
//! is skipped with a printed reason; with `SGE_REQUIRE_CHROMIUM=1` (CI) it
//! fails instead. Wall time: about 20 s after the build.
//!
//! Without a browser: the console stops on time (`--seconds 2`) and on
//! SIGTERM with an event stream open, and refuses a rebound DNS name.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use sge_ipc::{topic, Subscriber};
use sge_tests::graph::{free_tcp_port, Graph};
use sge_tests::{build, procs, spawn_guide_run_with, tail_logs, RunFiles};
use sge_types::{MotorCommand, ScaffoldKind, Utterance};
use tungstenite::{Message, WebSocket};

/// The suggestion clicked, and the action it names.
const SUGGESTION: &str = "Leo, try to press the button";
const ACTION: &str = "Button-Press";

fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("SGE_CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    if path.is_file() {
        return Some(path);
    }
    let why = format!(
        "{} not found (apt-get install chromium, or set SGE_CHROMIUM)",
        path.display()
    );
    if std::env::var_os("SGE_REQUIRE_CHROMIUM").is_some_and(|v| v == "1") {
        panic!("console test: SGE_REQUIRE_CHROMIUM=1 but {why}");
    }
    eprintln!("console test SKIPPED: {why}");
    None
}

/// A plain HTTP/1.1 GET (with the console's token as a bearer token, if
/// given); the body of a 2xx answer.
fn http_get(port: u16, path: &str, token: Option<&str>) -> Option<String> {
    let mut s = TcpStream::connect(("127.0.0.1", port)).ok()?;
    s.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
    let auth = token.map_or(String::new(), |t| format!("Authorization: Bearer {t}\r\n"));
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n{auth}Connection: close\r\n\r\n"
    )
    .ok()?;
    // Chromium's DevTools server keeps the connection open whatever the
    // request says: read the head, then exactly Content-Length bytes (or to
    // the end when the server gives no length).
    let mut buf = Vec::new();
    let mut chunk = [0u8; 4096];
    loop {
        if let Some(end) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&buf[..end]).to_ascii_lowercase();
            if !head.split(' ').nth(1).is_some_and(|c| c.starts_with('2')) {
                return None;
            }
            let len = head
                .lines()
                .find_map(|l| l.strip_prefix("content-length:"))
                .and_then(|v| v.trim().parse::<usize>().ok());
            let body_start = end + 4;
            match len {
                Some(n) => {
                    while buf.len() < body_start + n {
                        let got = s.read(&mut chunk).ok()?;
                        if got == 0 {
                            return None;
                        }
                        buf.extend_from_slice(&chunk[..got]);
                    }
                    return String::from_utf8(buf[body_start..body_start + n].to_vec()).ok();
                }
                None => {
                    s.read_to_end(&mut buf).ok()?;
                    return String::from_utf8(buf[body_start..].to_vec()).ok();
                }
            }
        }
        let got = s.read(&mut chunk).ok()?;
        if got == 0 {
            return None;
        }
        buf.extend_from_slice(&chunk[..got]);
    }
}

/// A DevTools protocol session on one page.
struct Cdp {
    ws: WebSocket<TcpStream>,
    next_id: u64,
}

impl Cdp {
    fn connect(url: &str) -> Cdp {
        let hostport = url
            .trim_start_matches("ws://")
            .split('/')
            .next()
            .expect("a ws:// URL");
        let tcp = TcpStream::connect(hostport).expect("connect to the DevTools port");
        tcp.set_read_timeout(Some(Duration::from_secs(20)))
            .expect("read timeout");
        let (ws, _) = tungstenite::client(url, tcp).expect("the DevTools WebSocket handshake");
        Cdp { ws, next_id: 1 }
    }

    /// Calls `method`; returns its `result` (events in between are skipped).
    fn call(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        let msg = json!({"id": id, "method": method, "params": params}).to_string();
        self.ws
            .send(Message::text(msg))
            .unwrap_or_else(|e| panic!("CDP {method}: {e}"));
        loop {
            let m = self
                .ws
                .read()
                .unwrap_or_else(|e| panic!("CDP {method}: {e}"));
            let Message::Text(t) = m else { continue };
            let v: Value = serde_json::from_str(t.as_str()).expect("CDP JSON");
            if v["id"] == id {
                assert!(v.get("error").is_none(), "CDP {method}: {v}");
                return v["result"].clone();
            }
        }
    }

    /// Evaluates `js` in the page; its value.
    fn eval(&mut self, js: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({"expression": js, "returnByValue": true, "awaitPromise": true}),
        );
        assert!(r.get("exceptionDetails").is_none(), "{js}: {r}");
        r["result"]["value"].clone()
    }

    /// Clicks the centre of the element `selector` with real mouse events.
    fn click(&mut self, selector: &str) {
        let sel = serde_json::to_string(selector).unwrap();
        let rect = self.eval(&format!(
            "(() => {{ const e = document.querySelector({sel}); if (!e) return null; \
             e.scrollIntoView({{block: 'center'}}); const r = e.getBoundingClientRect(); \
             return {{x: r.x + r.width / 2, y: r.y + r.height / 2}}; }})()"
        ));
        assert!(rect.is_object(), "no element {selector} in the page");
        for kind in ["mousePressed", "mouseReleased"] {
            self.call(
                "Input.dispatchMouseEvent",
                json!({"type": kind, "x": rect["x"], "y": rect["y"], "button": "left", "clickCount": 1}),
            );
        }
    }
}

/// The console's and the run's logs, for a failure message.
fn logs(g: &Graph, files: &RunFiles) -> String {
    format!(
        "console log:\n{}\nrun log:\n{}\n{}",
        g.log("console"),
        g.log("run"),
        tail_logs(&files.run_dir, 20)
    )
}

/// A console started by a test: its port, `host:port`, the URL it printed
/// (with the token) and the token.
struct Console {
    port: u16,
    listen: String,
    url: String,
    token: String,
}

/// Starts `sge console` (process `name`) on a free port with `extra`
/// arguments, and waits for the URL it prints.
fn spawn_console(g: &mut Graph, name: &str, extra: &[&str]) -> Console {
    let prefix = g.prefix().to_string();
    let port = free_tcp_port();
    let listen = format!("127.0.0.1:{port}");
    let sge = build::bin("sge");
    let mut args = vec!["console", "--prefix", &prefix, "--listen", &listen];
    args.extend_from_slice(extra);
    g.spawn(name, &sge, &args);
    let mut url = String::new();
    assert!(
        procs::wait_until(Duration::from_secs(30), || {
            url = g
                .log(name)
                .lines()
                .find_map(|l| l.strip_prefix("sge console: "))
                .and_then(|l| l.split(' ').next())
                .filter(|u| u.contains("?token="))
                .unwrap_or_default()
                .to_string();
            !url.is_empty()
        }),
        "the console printed no URL with a token:\n{}",
        g.log(name)
    );
    let token = url.split("?token=").nth(1).unwrap_or_default().to_string();
    assert_eq!(token.len(), 64, "{url}");
    Console {
        port,
        listen,
        url,
        token,
    }
}

/// Checks that the console answers (with its token only) and that the
/// graph runs speech but no simulated teacher.
fn check_console_up_without_teacher(g: &Graph, files: &RunFiles, c: &Console) {
    assert!(
        procs::wait_until(Duration::from_secs(30), || http_get(
            c.port,
            "/api/box",
            Some(&c.token)
        )
        .is_some()),
        "the console does not answer on {}\n{}",
        c.listen,
        logs(g, files)
    );
    assert!(
        http_get(c.port, "/api/box", None).is_none(),
        "no token, no box"
    );
    // No simulated teacher in this graph: the speech service runs, no teacher.
    assert!(
        procs::wait_until(Duration::from_secs(30), || files
            .run_dir
            .join("speech.log")
            .exists()),
        "{}",
        logs(g, files)
    );
    assert!(
        !files.run_dir.join("teacher.log").exists(),
        "{}",
        logs(g, files)
    );
}

/// Starts headless Chromium (process `chromium`) on `url`; its profile folder.
fn spawn_chromium(g: &mut Graph, chromium: &Path, url: &str) -> PathBuf {
    let profile = g.path("chromium-profile");
    std::fs::create_dir_all(&profile).expect("the Chromium profile folder");
    let profile_arg = format!("--user-data-dir={}", profile.display());
    g.spawn(
        "chromium",
        chromium,
        &[
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--remote-debugging-port=0",
            &profile_arg,
            url,
        ],
    );
    profile
}

/// Waits for the DevTools port Chromium writes into its profile folder.
fn devtools_port(g: &Graph, profile: &Path) -> u16 {
    let active = profile.join("DevToolsActivePort");
    let mut devtools_port = 0u16;
    assert!(
        procs::wait_until(Duration::from_secs(30), || {
            devtools_port = std::fs::read_to_string(&active)
                .ok()
                .and_then(|t| t.lines().next().and_then(|l| l.trim().parse().ok()))
                .unwrap_or(0);
            devtools_port != 0
        }),
        "Chromium did not start its DevTools server:\n{}",
        g.log("chromium")
    );
    devtools_port
}

/// Waits for the page target of `url` in the DevTools list; its WebSocket URL.
fn page_websocket(g: &Graph, devtools_port: u16, url: &str) -> String {
    let mut page_ws = String::new();
    let mut list = Value::Null;
    assert!(
        procs::wait_until(Duration::from_secs(20), || {
            list = http_get(devtools_port, "/json/list", None)
                .and_then(|b| serde_json::from_str(&b).ok())
                .unwrap_or(Value::Null);
            page_ws = list
                .as_array()
                .into_iter()
                .flatten()
                .find(|t| {
                    t["type"] == "page" && t["url"].as_str().is_some_and(|u| u.starts_with(url))
                })
                .and_then(|t| t["webSocketDebuggerUrl"].as_str())
                .unwrap_or_default()
                .to_string();
            !page_ws.is_empty()
        }),
        "no page target for {url} in the DevTools list: {list}\n{}",
        g.log("chromium")
    );
    page_ws
}

/// Waits for a cue in the page and checks the suggestion button; the button's selector.
fn check_cue_and_suggestion(cdp: &mut Cdp, g: &Graph, files: &RunFiles) -> String {
    // A cue of the robot shows in the page (drawn from sge/face/cue).
    let mut cue = Value::Null;
    assert!(
        procs::wait_until(Duration::from_secs(60), || {
            cue = cdp.eval("document.getElementById('cue')?.dataset.cue ?? ''");
            cue.as_str().is_some_and(|c| !c.is_empty())
        }),
        "no cue in the page\n{}",
        logs(g, files)
    );
    eprintln!("console test: the page shows the cue {cue}");
    // The suggestion buttons come from the box's grammar.
    let selector = format!("button.suggestion[data-text=\"{SUGGESTION}\"]");
    let found = cdp.eval(&format!(
        "document.querySelector({}) !== null",
        serde_json::to_string(&selector).unwrap()
    ));
    assert_eq!(found, json!(true), "no suggestion button {SUGGESTION:?}");
    selector
}

/// Clicks the suggestion until the robot acts on it, checking each click is heard; the clicks.
fn suggest_until_acted(
    cdp: &mut Cdp,
    selector: &str,
    heard: &Subscriber<Utterance>,
    commands: &Subscriber<MotorCommand>,
    g: &Graph,
    files: &RunFiles,
) -> u64 {
    // Click the suggestion; the robot hears it, and acts on it. A suggestion
    // raises Explore's weight but is not an order (SGE-SPEC R7.4): if the
    // robot does something else first, click again, within the deadline.
    let deadline = Instant::now() + Duration::from_secs(90);
    let mut suggestions_heard = 0;
    let mut clicks = 0;
    let mut acted = false;
    let mut other_commands = Vec::new();
    while !acted && Instant::now() < deadline {
        cdp.click(selector);
        clicks += 1;
        let heard_now = procs::wait_until(Duration::from_secs(10), || {
            let _ = heard.drain(|_, u| {
                if u.act.kind() == Ok(ScaffoldKind::ActionSuggestion) && u.act.action == ACTION {
                    suggestions_heard += 1;
                }
            });
            suggestions_heard >= clicks
        });
        assert!(
            heard_now,
            "the click did not reach sge/speech/utterance\n{}",
            logs(g, files)
        );
        let before = other_commands.len();
        procs::wait_until(Duration::from_secs(20), || {
            let _ = commands.drain(|_, c| {
                if c.action == ACTION {
                    acted = true;
                } else {
                    other_commands.push(c.action.as_str().to_string());
                }
            });
            acted || other_commands.len() > before + 1
        });
    }
    assert!(
        acted,
        "the robot never pressed the button after {clicks} suggestions; it did {other_commands:?}\n{}",
        logs(g, files)
    );
    eprintln!(
        "console test: {ACTION} after {clicks} click(s); other actions first: {other_commands:?}"
    );
    clicks
}

/// Clicks "Good job"; checks the robot hears positive feedback and the transcript shows it.
fn check_good_job(cdp: &mut Cdp, heard: &Subscriber<Utterance>, g: &Graph, files: &RunFiles) {
    // "Good job" reaches the robot as positive feedback …
    cdp.click("#good-job");
    let mut positive = false;
    assert!(
        procs::wait_until(Duration::from_secs(10), || {
            let _ = heard.drain(|_, u| {
                if u.act.kind() == Ok(ScaffoldKind::PositiveFeedback) && u.text == "Good job" {
                    positive = true;
                }
            });
            positive
        }),
        "\"Good job\" did not reach sge/speech/utterance as positive feedback\n{}",
        logs(g, files)
    );
    // … and the page's transcript shows what the robot heard.
    assert!(
        procs::wait_until(Duration::from_secs(10), || {
            cdp.eval(
                "document.querySelector('#transcript li[data-kind=\"PositiveFeedback\"]') !== null",
            ) == json!(true)
        }),
        "the transcript does not show the feedback"
    );
}

/// The page's connection status (`#link`): its state and text.
fn link_state(cdp: &mut Cdp) -> String {
    cdp.eval("(() => { const l = document.getElementById('link'); return l ? l.dataset.state + ': ' + l.textContent : ''; })()")
        .as_str()
        .unwrap_or_default()
        .to_string()
}

/// Waits until the page's status reads `want` (`live`, `disconnected`).
fn wait_for_link(cdp: &mut Cdp, want: &str, g: &Graph, files: &RunFiles) {
    let mut state = String::new();
    assert!(
        procs::wait_until(Duration::from_secs(60), || {
            state = link_state(cdp);
            state.starts_with(&format!("{want}:"))
        }),
        "the page's status is {state:?}, not {want}\n{}",
        logs(g, files)
    );
}

#[test]
fn a_teacher_in_the_browser_teaches_a_guide_graph_without_the_simulated_teacher() {
    let Some(chromium) = chromium() else { return };
    build::ensure_built();
    let mut g = Graph::new("console");
    let files = RunFiles {
        json: g.path("summary.json"),
        checkpoint: g.path("core.ckpt"),
        run_dir: g.path("run"),
    };
    // The console first, with no graph: the page says "not connected".
    let console = spawn_console(&mut g, "console", &["--seconds", "150"]);
    let clean = format!("http://{}/", console.listen);
    let profile = spawn_chromium(&mut g, &chromium, &console.url);
    let devtools_port = devtools_port(&g, &profile);
    let page_ws = page_websocket(&g, devtools_port, &clean);
    let mut cdp = Cdp::connect(&page_ws);
    wait_for_link(&mut cdp, "disconnected", &g, &files);
    // The token went into the cookie, and out of the address bar.
    assert_eq!(cdp.eval("location.href"), json!(clean));
    // Then the graph: "live".
    let (_run, run_files) = spawn_guide_run_with(&mut g, 150, &["--teacher", "none"]);
    assert_eq!(run_files.run_dir, files.run_dir);
    check_console_up_without_teacher(&g, &files, &console);
    wait_for_link(&mut cdp, "live", &g, &files);
    let selector = check_cue_and_suggestion(&mut cdp, &g, &files);

    let node = g.node("sge-console-test");
    let heard = Subscriber::create(&node, &topic::SPEECH_UTTERANCE).expect("utterances");
    let commands = Subscriber::create(&node, &topic::MOTOR_COMMAND).expect("motor commands");
    let clicks = suggest_until_acted(&mut cdp, &selector, &heard, &commands, &g, &files);
    check_good_job(&mut cdp, &heard, &g, &files);

    let counters: Value = serde_json::from_str(
        &http_get(console.port, "/api/counters", Some(&console.token)).unwrap(),
    )
    .unwrap();
    assert_eq!(counters["said"], json!(clicks + 1), "{counters}");
    assert_eq!(counters["publish_errors"], 0, "{counters}");
    // The check without the token was refused and counted.
    assert!(
        counters["refused"]["unauthorized"].as_u64() >= Some(1),
        "{counters}"
    );
    let _ = cdp.call("Browser.close", json!({}));
}

/// Opens `/api/events` with the token; the stream once its snapshot came.
fn open_event_stream(c: &Console) -> TcpStream {
    let mut s = TcpStream::connect(("127.0.0.1", c.port)).expect("connect to the console");
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "GET /api/events HTTP/1.1\r\nHost: {}\r\nAuthorization: Bearer {}\r\n\r\n",
        c.listen, c.token
    )
    .unwrap();
    let mut text = String::new();
    let mut buf = [0u8; 4096];
    while !text.contains("\"type\":\"snapshot\"") {
        let n = s.read(&mut buf).expect("the event stream");
        assert!(n > 0, "the event stream closed: {text}");
        text.push_str(&String::from_utf8_lossy(&buf[..n]));
    }
    s
}

/// Reads `s` until the console closes it; whether it did within 10 s.
fn closes(s: &mut TcpStream) -> bool {
    let mut buf = [0u8; 4096];
    loop {
        match s.read(&mut buf) {
            Ok(0) => return true,
            Ok(_) => {}
            Err(e) => return e.kind() == std::io::ErrorKind::ConnectionReset,
        }
    }
}

#[test]
fn the_console_stops_on_time_and_on_sigterm_with_an_event_stream_open() {
    build::ensure_built();
    let mut g = Graph::new("console_stop");
    // --seconds 2: it ends on time, the stream with it.
    let started = Instant::now();
    let c = spawn_console(&mut g, "timed", &["--seconds", "2"]);
    let mut stream = open_event_stream(&c);
    // A rebound DNS name is refused, token or not.
    let mut evil = TcpStream::connect(("127.0.0.1", c.port)).unwrap();
    write!(
        evil,
        "GET /api/box HTTP/1.1\r\nHost: evil.example:{}\r\nAuthorization: Bearer {}\r\n\
         Connection: close\r\n\r\n",
        c.port, c.token
    )
    .unwrap();
    let mut answer = String::new();
    let _ = evil.read_to_string(&mut answer);
    assert!(answer.starts_with("HTTP/1.1 421"), "{answer}");
    let status = g.wait("timed", Duration::from_secs(10));
    let timed = started.elapsed();
    assert!(
        status.is_some_and(|s| s.success()),
        "{status:?}\n{}",
        g.log("timed")
    );
    assert!(closes(&mut stream), "the event stream stayed open");
    // Start-up (a debug build) and the 2 s, plus a small margin.
    assert!(
        timed < Duration::from_millis(3500),
        "--seconds 2 took {timed:?}\n{}",
        g.log("timed")
    );
    let log = g.log("timed");
    assert!(log.contains("refused: host 1"), "{log}");
    assert!(log.contains("connections: accepted"), "{log}");
    // SIGTERM: promptly.
    let c = spawn_console(&mut g, "signalled", &[]);
    let mut stream = open_event_stream(&c);
    let sent = Instant::now();
    g.signal("signalled", libc::SIGTERM);
    let status = g.wait("signalled", Duration::from_secs(10));
    let took = sent.elapsed();
    assert!(
        status.is_some_and(|s| s.success()),
        "{status:?}\n{}",
        g.log("signalled")
    );
    assert!(took < Duration::from_millis(1500), "SIGTERM took {took:?}");
    assert!(closes(&mut stream));
    eprintln!("console stop test: --seconds 2 ended {timed:?} after the spawn; SIGTERM {took:?}");
}
