//! Defect 4: stdin reading goes on after a non-UTF-8 byte, and a huge line
//! is cut (and counted) before it is buffered whole.

use std::io::{BufReader, Cursor};

use sge_speech::{read_bounded_line, stdin_text, STDIN_LINE_MAX};

#[test]
fn bad_bytes_and_huge_lines_do_not_stop_the_reading() {
    let mut input = Vec::new();
    input.extend_from_slice(b"good job\n");
    input.extend_from_slice(b"\xff\xfe not text\n");
    input.extend(std::iter::repeat_n(b'a', 5_000_000));
    input.extend_from_slice(b"\r\n");
    input.extend_from_slice("caf\u{e9} ".repeat(200).as_bytes()); // cut mid-character
    input.extend_from_slice(b"\n");
    input.extend_from_slice(b"yes\r\nlast without newline");
    // A small buffer: lines span many reads.
    let mut r = BufReader::with_capacity(64, Cursor::new(input));
    let mut lines = Vec::new();
    while let Some(l) = read_bounded_line(&mut r, STDIN_LINE_MAX).unwrap() {
        assert!(l.bytes.len() <= STDIN_LINE_MAX);
        lines.push(l);
    }
    assert_eq!(lines.len(), 6);
    assert_eq!(stdin_text(&lines[0]), Ok("good job"));
    assert!(stdin_text(&lines[1]).is_err(), "not UTF-8: did-not-parse");
    assert!(lines[2].cut && lines[2].bytes.iter().all(|&b| b == b'a'));
    assert!(lines[3].cut);
    let t = stdin_text(&lines[3]).unwrap();
    assert!(t.starts_with("café") && t.len() <= STDIN_LINE_MAX);
    assert_eq!(stdin_text(&lines[4]), Ok("yes"));
    assert_eq!(stdin_text(&lines[5]), Ok("last without newline"));
}

#[test]
fn a_stdin_line_with_a_control_character_is_refused_as_the_console_refuses_it() {
    use clap::Parser;
    use sge_types::ScaffoldKind;
    let t = sge_ipc::TestPrefix::new();
    let node = sge_ipc::node("sge-speech-stdin-test", t.config()).unwrap();
    let args = sge_speech::SpeechArgs::parse_from(["sge-speech", "--stdin", "off"]);
    let mut service = sge_speech::SpeechService::new(&node, &args).unwrap();
    let line = |text: &str| sge_speech::StdinLine {
        bytes: text.as_bytes().to_vec(),
        cut: false,
    };
    for bad in [
        "Leo, try\0 to press the button",
        "good\tjob",
        "\u{1b}[2Jgood job",
    ] {
        assert_eq!(
            service.handle_stdin(&line(bad)),
            ScaffoldKind::DidNotParse,
            "{bad:?}"
        );
        // The same rule as the console's page (HTTP 422 there).
        assert!(
            sge_hal::speech::sentence::check_sentence(bad).is_err(),
            "{bad:?}"
        );
    }
    assert_eq!(
        service.handle_stdin(&line("Leo, try to press the button")),
        ScaffoldKind::ActionSuggestion
    );
    assert_eq!(service.counters().refused_text, 3);
}
