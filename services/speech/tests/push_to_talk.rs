//! Push-to-talk (`sge console --audio-socket PATH`): the Sphinx backend on
//! `--audio unix:PATH` takes one client connection after another, and each
//! recording becomes an utterance. Skips (saying so) without the Sphinx
//! model or espeak-ng/sox; `SGE_REQUIRE_SPHINX=1` (CI) makes that a failure.
#![cfg(feature = "sphinx")]

mod common;

use std::io::Write;
use std::os::unix::net::UnixStream;
use std::time::Duration;

use clap::Parser;
use sge_hal::speech::grammar::Grammar;
use sge_hal::speech::synth::{self, Voice};
use sge_speech::{start_recognizer, SpeechArgs};

/// Sends one recording as the console does: 16 kHz mono s16le PCM, then
/// silence so the endpointer closes the utterance, then hangs up.
fn send(path: &std::path::Path, samples: &[i16]) {
    let mut c = UnixStream::connect(path).expect("connect to the speech service's socket");
    let mut bytes: Vec<u8> = samples.iter().flat_map(|s| s.to_le_bytes()).collect();
    bytes.extend(std::iter::repeat_n(0u8, 2 * 12_800));
    c.write_all(&bytes).expect("write the recording");
}

#[test]
fn recordings_sent_to_the_socket_one_after_another_become_utterances() {
    if !common::prerequisites("recordings_sent_to_the_socket_one_after_another_become_utterances") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("sge-ptt-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sock = dir.join("ptt.sock");
    let audio = format!("unix:{}", sock.display());
    let args = SpeechArgs::parse_from(["sge-speech", "--backend", "sphinx", "--audio", &audio]);
    let rx = start_recognizer(&args).expect("the recognizer on the socket");
    let grammar = Grammar::paper();
    let voice = Voice::default();
    // Two clients one after another, as two presses of the button.
    for (sentence, kind) in [
        ("Leo, try to press the button", "action_suggestion"),
        ("Good job", "feedback"),
    ] {
        send(&sock, &synth::say(sentence, &voice).unwrap());
        // The recognizer publishes once the endpointer closes the
        // utterance; 60 s is a deadline on a loaded machine, not a wait.
        let heard = rx
            .recv_timeout(Duration::from_secs(60))
            .expect("an utterance from the recording")
            .expect("no audio error");
        let parsed = grammar.parse(&heard.text);
        assert_eq!(
            parsed.as_ref().map(|u| u.kind()).ok(),
            Some(kind),
            "{sentence:?} heard as {:?}",
            heard.text
        );
    }
    drop(rx);
    let _ = std::fs::remove_dir_all(&dir);
}
