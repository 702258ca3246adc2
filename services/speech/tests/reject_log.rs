//! Defect 4 (rest): a rejected line is logged rate-limited (at most one log
//! line per second, with the number suppressed since the last one) and
//! truncated, so a flood of garbage on stdin cannot flood the log.

use std::io::Write;
use std::sync::{Arc, Mutex};

use clap::Parser;
use sge_ipc::TestPrefix;
use sge_speech::{LineSource, SpeechArgs, SpeechService, StdinLine};
use sge_types::ScaffoldKind;

#[derive(Clone, Default)]
struct Buf(Arc<Mutex<Vec<u8>>>);

impl Write for Buf {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn rejected_lines_are_logged_rate_limited_and_truncated() {
    let buf = Buf::default();
    let w = buf.clone();
    let subscriber = tracing_subscriber::fmt()
        .with_writer(move || w.clone())
        .with_ansi(false)
        .with_max_level(tracing::Level::INFO)
        .finish();
    let t = TestPrefix::new();
    let prefix = t.prefix().as_str().to_string();
    let node = sge_ipc::node("sge-speech-reject-log", t.config()).unwrap();
    let args = SpeechArgs::parse_from(["sge-speech", "--prefix", &prefix, "--stdin", "off"]);
    let mut service = SpeechService::new(&node, &args).unwrap();
    let long_garbage = format!("zork {}", "x".repeat(400));
    let n = 300;
    tracing::subscriber::with_default(subscriber, || {
        for i in 0..n {
            let text = format!("{long_garbage} {i}");
            assert_eq!(
                service.handle_line(&text, 0, LineSource::Topic),
                ScaffoldKind::DidNotParse
            );
            let bad = StdinLine {
                bytes: b"\xff\xfe not text".to_vec(),
                cut: false,
            };
            assert_eq!(service.handle_stdin(&bad), ScaffoldKind::DidNotParse);
        }
    });
    assert_eq!(service.counters().bad_utf8, n);
    let log = String::from_utf8(buf.0.lock().unwrap().clone()).unwrap();
    let lines: Vec<&str> = log.lines().filter(|l| !l.trim().is_empty()).collect();
    // 2 × 300 rejected lines within well under a second or two: a handful
    // of log lines (one per second per kind), not 600.
    assert!(
        !lines.is_empty() && lines.len() <= 8,
        "{} log lines:\n{}",
        lines.len(),
        lines.iter().take(5).copied().collect::<Vec<_>>().join("\n")
    );
    for l in &lines {
        assert!(
            l.len() < 400,
            "a log line is not truncated ({} bytes): {l}",
            l.len()
        );
        assert!(
            !l.contains(&"x".repeat(121)),
            "more than 120 chars of the text: {l}"
        );
    }
    assert!(
        lines.iter().any(|l| l.contains("suppressed")),
        "the log names the suppressed count:\n{log}"
    );
}
