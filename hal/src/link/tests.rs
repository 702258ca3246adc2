use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::sync::{Arc, Mutex};

use sge_types::TransparencyCue;

use super::*;

type Script = dyn Fn(&str) -> Vec<String> + Send + Sync;

/// A controller on a free port: answers each line with `script(line)` and
/// records every line it received.
struct Controller {
    addr: SocketAddr,
    seen: Arc<Mutex<Vec<String>>>,
}

impl Controller {
    fn start(script: impl Fn(&str) -> Vec<String> + Send + Sync + 'static) -> Self {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let seen = Arc::new(Mutex::new(Vec::new()));
        let script: Arc<Script> = Arc::new(script);
        let seen2 = seen.clone();
        std::thread::spawn(move || {
            for s in listener.incoming() {
                let Ok(s) = s else { return };
                let (seen, script) = (seen2.clone(), script.clone());
                std::thread::spawn(move || {
                    let mut out = s.try_clone().unwrap();
                    for line in BufReader::new(s).lines() {
                        let Ok(line) = line else { return };
                        seen.lock().unwrap().push(line.clone());
                        for reply in script(&line) {
                            if out.write_all(format!("{reply}\n").as_bytes()).is_err() {
                                return;
                            }
                        }
                    }
                });
            }
        });
        Self { addr, seen }
    }

    fn seen(&self) -> Vec<String> {
        self.seen.lock().unwrap().clone()
    }

    /// Waits (bounded) until the controller has received a line starting with `prefix`.
    fn wait_for(&self, prefix: &str) -> bool {
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(5) {
            if self.seen().iter().any(|l| l.starts_with(prefix)) {
                return true;
            }
            std::thread::yield_now();
        }
        false
    }
}

fn hello(line: &str) -> Option<Vec<String>> {
    match line.split(' ').next() {
        Some("HELLO") => Some(vec!["OK HELLO test-arm".into()]),
        Some("PING") => Some(vec!["PONG".into()]),
        Some("STOP") => Some(vec!["OK STOP".into()]),
        Some("FACE") => Some(vec!["OK FACE".into()]),
        _ => None,
    }
}

const MS: u64 = 1_000_000;

fn req(seq: u64, deadline_ms: u64) -> ActionRequest<'static> {
    ActionRequest {
        command_seq: seq,
        action: "Button-Press",
        target_object: Some("button"),
        duration_ns: 300 * MS,
        deadline_ns: deadline_ms * MS,
    }
}

fn poll_until_done(arm: &mut LinkManipulator, now_ns: u64) -> Progress {
    let t = Instant::now();
    loop {
        let p = arm.poll(now_ns);
        if !matches!(p, Progress::Running { .. }) || t.elapsed() > Duration::from_secs(5) {
            return p;
        }
        std::thread::yield_now();
    }
}

fn cfg(addr: SocketAddr) -> LinkConfig {
    let mut c = LinkConfig::new(addr, ["Button-Press", "Slider-Left"]);
    c.ack_timeout = Duration::from_millis(500);
    c
}

#[test]
fn an_acknowledged_action_completes_on_done_and_the_wire_format_is_as_documented() {
    let ctl = Controller::start(|l| {
        hello(l).unwrap_or_else(|| {
            let seq = l.split(' ').nth(1).unwrap_or("0").to_string();
            vec![format!("ACK {seq}"), format!("DONE {seq}")]
        })
    });
    let mut arm = LinkManipulator::connect(cfg(ctl.addr)).unwrap();
    assert_eq!(arm.controller_name(), "test-arm");
    assert!(arm.knows("Slider-Left") && !arm.knows("Fly"));
    assert!(arm.ping().unwrap() < Duration::from_secs(1));
    arm.execute(&req(5, 2_000), 500 * MS).unwrap();
    assert!(arm.is_busy());
    assert_eq!(
        poll_until_done(&mut arm, 600 * MS),
        Progress::Completed {
            command_seq: 5,
            finished_at_ns: 600 * MS
        }
    );
    assert!(!arm.is_busy());
    assert_eq!(arm.poll(700 * MS), Progress::Idle);
    // duration 300 ms, deadline 2000 - 500 = 1500 ms left.
    assert!(ctl
        .seen()
        .contains(&"EXEC 5 Button-Press button 300 1500".to_string()));
    assert_eq!(ctl.seen()[0], "HELLO sge-link 1");
    assert_eq!(arm.stats().malformed, 0);
}

#[test]
fn a_refusal_is_an_error_naming_the_reason_and_leaves_the_arm_idle() {
    let ctl = Controller::start(|l| {
        hello(l).unwrap_or_else(|| vec!["ERR 1 joint 3 over temperature".into()])
    });
    let mut arm = LinkManipulator::connect(cfg(ctl.addr)).unwrap();
    let e = arm.execute(&req(1, 5_000), 0).unwrap_err();
    assert!(e.to_string().contains("joint 3 over temperature"), "{e}");
    assert!(!arm.is_busy());
    assert!(matches!(
        arm.execute(
            &ActionRequest {
                action: "Fly",
                ..req(2, 5_000)
            },
            0
        ),
        Err(ExecuteError::UnknownAction(_))
    ));
}

#[test]
fn no_acknowledgement_in_time_is_a_timeout_and_the_next_request_reconnects() {
    let ctl = Controller::start(|l| hello(l).unwrap_or_default());
    let mut c = cfg(ctl.addr);
    c.ack_timeout = Duration::from_millis(100);
    let mut arm = LinkManipulator::connect(c).unwrap();
    let e = arm.execute(&req(1, 5_000), 0).unwrap_err();
    assert!(e.to_string().contains("did not answer \"EXEC\""), "{e}");
    assert!(!arm.is_busy());
    // The dropped connection is made again for the next request.
    arm.ping().unwrap();
    assert_eq!(arm.stats().connects, 2);
}

#[test]
fn a_missed_deadline_fails_the_action_and_stops_the_arm() {
    let ctl = Controller::start(|l| {
        hello(l).unwrap_or_else(|| vec![format!("ACK {}", l.split(' ').nth(1).unwrap_or("0"))])
    });
    let mut arm = LinkManipulator::connect(cfg(ctl.addr)).unwrap();
    arm.execute(&req(9, 1_000), 0).unwrap();
    assert_eq!(arm.poll(999 * MS), Progress::Running { command_seq: 9 });
    assert_eq!(
        arm.poll(1_000 * MS),
        Progress::Failed {
            command_seq: 9,
            finished_at_ns: 1_000 * MS
        }
    );
    assert!(ctl.wait_for("STOP"));
    assert_eq!(arm.stats().deadline_misses, 1);
    assert!(!arm.is_busy());
}

#[test]
fn malformed_and_unexpected_lines_are_counted_and_not_trusted() {
    let ctl = Controller::start(|l| {
        hello(l).unwrap_or_else(|| {
            let seq = l.split(' ').nth(1).unwrap_or("0").to_string();
            vec![
                format!("ACK {seq}"),
                "DONE banana".into(),
                "WHAT 1".into(),
                "x".repeat(400),
                "DONE 999".into(),
                format!("FAIL {seq} gripper slipped"),
            ]
        })
    });
    let mut arm = LinkManipulator::connect(cfg(ctl.addr)).unwrap();
    arm.execute(&req(3, 5_000), 0).unwrap();
    assert_eq!(
        poll_until_done(&mut arm, 10),
        Progress::Failed {
            command_seq: 3,
            finished_at_ns: 10
        }
    );
    let s = arm.stats();
    assert_eq!(s.malformed, 3, "{s:?}");
    assert_eq!(s.unexpected, 1, "{s:?}");
}

#[test]
fn an_unreachable_controller_is_a_connect_error_naming_the_address() {
    // A port nobody listens on: bind, note it, close.
    let addr = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap();
    let e = LinkManipulator::connect(cfg(addr)).unwrap_err();
    assert!(matches!(e, LinkError::Connect { .. }), "{e}");
    assert!(e.to_string().contains(&addr.to_string()), "{e}");
    assert!(matches!(resolve("no port"), Err(LinkError::Address(_))));
    assert_eq!(resolve("127.0.0.1:9").unwrap().port(), 9);
}

#[test]
fn the_face_sends_cues_and_reports_refusals() {
    let ctl = Controller::start(|l| {
        if l.starts_with("FACE Sad") {
            vec!["ERR 0 no such expression".into()]
        } else {
            hello(l).unwrap_or_default()
        }
    });
    let mut face = LinkFace::connect(cfg(ctl.addr)).unwrap();
    let cue = |cue, target| CueRequest {
        cue,
        target_object: target,
        hold_ms: 1_500,
    };
    face.show(&cue(TransparencyCue::LookAtObject, Some("slider")), 0)
        .unwrap();
    assert!(ctl
        .seen()
        .contains(&"FACE LookAtObject slider 1500".to_string()));
    let e = face.show(&cue(TransparencyCue::Sad, None), 0).unwrap_err();
    assert!(e.0.contains("no such expression"), "{e}");
}

#[test]
fn lines_parse_strictly() {
    assert_eq!(parse_line(b"ACK 12"), Some(Line::Ack(12)));
    assert_eq!(parse_line(b"DONE 3\r"), Some(Line::Done(3)));
    assert_eq!(
        parse_line(b"FAIL 4 it broke"),
        Some(Line::Fail(4, "it broke".into()))
    );
    assert_eq!(parse_line(b"OK STOP"), Some(Line::Ok("STOP".into())));
    assert_eq!(parse_line(b"PONG"), Some(Line::Pong));
    for bad in [
        &b"ACK"[..],
        b"ACK -1",
        b"OK",
        b"PONG x",
        b"ack 1",
        b"DONE 1 2",
        b"\xff",
    ] {
        assert_eq!(parse_line(bad), None, "{:?}", String::from_utf8_lossy(bad));
    }
    assert_eq!(field("a b\tc"), "a_b_c");
}
