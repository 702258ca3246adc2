//! Every sentence of the paper grammar, published as a `TextLine` on
//! `sge/speech/text`, comes out of the running speech service as the right
//! act on `sge/speech/utterance`; garbage comes out as `DidNotParse` with its
//! text, never dropped (R9.1).

use std::time::{Duration, Instant};

use clap::Parser;
use sge_hal::speech::grammar::{Feedback, Grammar, Utterance as Parsed};
use sge_ipc::{topic, Publisher, Subscriber, TestPrefix};
use sge_speech::{text_line, SpeechArgs};
use sge_types::{FixedStr, ScaffoldKind, TextLine, Utterance};

fn next_utterance(sub: &Subscriber<Utterance>) -> Utterance {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(10) {
        if let Ok(Some(s)) = sub.receive() {
            return *s;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("no utterance within 10 s");
}

fn check(u: &Utterance, expected: &Parsed) {
    let a = &u.act;
    let labels: Vec<&str> = a.labels().iter().map(|l| l.as_str()).collect();
    match expected {
        Parsed::ActionSuggestion { action } => {
            assert_eq!(a.kind(), Ok(ScaffoldKind::ActionSuggestion));
            assert_eq!(a.action, action.as_str());
            let object = &sge_hal::puzzle_box::BoxSpec::paper()
                .actions()
                .iter()
                .find(|x| &x.name == action)
                .unwrap()
                .object
                .clone();
            assert_eq!(a.point_target, object.as_str());
        }
        Parsed::TaskLabel { labels: l } => {
            assert_eq!(a.kind(), Ok(ScaffoldKind::TaskLabel));
            assert_eq!(labels, l.iter().map(String::as_str).collect::<Vec<_>>());
        }
        Parsed::TaskTest { label } => {
            assert_eq!(a.kind(), Ok(ScaffoldKind::TaskTest));
            assert_eq!(labels, [label.as_str()]);
        }
        Parsed::PreLabel { label } => {
            assert_eq!(a.kind(), Ok(ScaffoldKind::PreLabel));
            assert_eq!(labels, [label.as_str()]);
        }
        Parsed::Query { label } => {
            assert_eq!(a.kind(), Ok(ScaffoldKind::Query));
            assert_eq!(labels, [label.as_str()]);
        }
        Parsed::Feedback(Feedback::Positive) => {
            assert_eq!(a.kind(), Ok(ScaffoldKind::PositiveFeedback))
        }
        Parsed::Feedback(Feedback::Negative) => {
            assert_eq!(a.kind(), Ok(ScaffoldKind::NegativeFeedback))
        }
        Parsed::Point { object } => {
            assert_eq!(a.kind(), Ok(ScaffoldKind::Point));
            assert_eq!(a.point_target, object.as_str());
        }
    }
    if !matches!(
        expected,
        Parsed::TaskLabel { .. }
            | Parsed::TaskTest { .. }
            | Parsed::PreLabel { .. }
            | Parsed::Query { .. }
    ) {
        assert!(labels.is_empty());
    }
    assert_eq!(u.confidence, 1.0);
}

#[test]
fn every_sentence_becomes_its_act_and_garbage_does_not_parse() {
    let t = TestPrefix::new();
    let prefix = t.prefix().as_str().to_string();
    let node = sge_ipc::node("sge-speech-test", t.config()).unwrap();
    // Subscribe before the service starts publishing (no history on acts).
    let utterances = Subscriber::create(&node, &topic::SPEECH_UTTERANCE).unwrap();
    let mut text = Publisher::create(&node, &topic::SPEECH_TEXT, 4).unwrap();
    let stop = sge_ipc::Stop::new();
    let s = stop.clone();
    let service = std::thread::spawn(move || {
        let args = SpeechArgs::parse_from(["sge-speech", "--prefix", &prefix, "--stdin", "off"]);
        sge_speech::run(&args, &s).unwrap()
    });
    // The service's subscriber connects on its start; resend the first line
    // until the service is up.
    let start = Instant::now();
    loop {
        text.send_copy(text_line("good job", 1), 1).unwrap();
        std::thread::sleep(Duration::from_millis(20));
        if let Ok(Some(u)) = utterances.receive() {
            assert_eq!(u.act.kind(), Ok(ScaffoldKind::PositiveFeedback));
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "speech service not up"
        );
    }
    std::thread::sleep(Duration::from_millis(50));
    while let Ok(Some(_)) = utterances.receive() {} // duplicates of the probe

    let sentences = Grammar::paper().sentences();
    assert!(sentences.len() > 20);
    for (i, s) in sentences.iter().enumerate() {
        let at = 1_000 + i as u64;
        text.send_copy(text_line(&s.text, at), at).unwrap();
        let u = next_utterance(&utterances);
        assert_eq!(u.text, s.text.as_str());
        assert_eq!(u.spoken_at_ns, at, "spoken_at is carried through");
        check(&u, &s.utterance);
    }

    // Garbage: each comes out, as DidNotParse with its text.
    let long = "x".repeat(300);
    for g in [
        "Leo, dance",
        "",
        "Look Leo, it's purple",
        "!!!",
        long.as_str(),
    ] {
        text.send_copy(text_line(g, 5), 5).unwrap();
        let u = next_utterance(&utterances);
        assert_eq!(u.act.kind(), Ok(ScaffoldKind::DidNotParse), "{g:?}");
        assert_eq!(u.act.labels().len(), 0);
        let expected = &g[..g.len().min(128)];
        assert_eq!(u.text, expected);
    }
    // A NUL inside a sentence: refused by the console's rule, never acted
    // on as the sentence around it.
    // A raw peer writes the bytes as they are (`FixedStr::new` refuses a
    // NUL, so the line is built byte by byte).
    let mut with_nul = FixedStr::<128>::EMPTY;
    let raw = b"Leo, try\0 to press the button";
    with_nul.bytes[..raw.len()].copy_from_slice(raw);
    text.send_copy(TextLine::new(with_nul, 7), 7).unwrap();
    let u = next_utterance(&utterances);
    assert_eq!(u.act.kind(), Ok(ScaffoldKind::DidNotParse));
    // Invalid UTF-8 from a broken peer: still an utterance.
    let mut bad = FixedStr::<128>::new("good job").unwrap();
    bad.bytes[2] = 0xff;
    text.send_copy(TextLine::new(bad, 6), 6).unwrap();
    let u = next_utterance(&utterances);
    assert_eq!(u.act.kind(), Ok(ScaffoldKind::DidNotParse));
    assert_eq!(u.text, "go");

    stop.request();
    let c = service.join().unwrap();
    assert_eq!(c.bad_utf8, 1);
    assert_eq!(c.truncated, 0); // a TextLine holds 128 bytes at most: cut by the sender
    assert_eq!(c.by_kind[0], 7);
    // The empty line and the one with a NUL.
    assert_eq!(c.refused_text, 2);
    assert_eq!(c.published(), c.topic_lines);
    assert_eq!(c.stdin_lines, 0);
}
