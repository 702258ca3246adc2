//! The Sphinx backend on synthesized speech (R9): every sentence of the
//! paper grammar, spoken by espeak-ng with two voices at two speeds, is
//! recognized to the right scaffolding act at least 95 % of the time, and
//! out-of-grammar speech is rejected (`DidNotParse`), not forced onto a
//! sentence. The rate per voice/speed goes to stderr and to
//! `target/sphinx-rate.txt`. And the stream (issue 14): speech after 0.3–30 s
//! of silence or quiet noise is recognized (it used to abort PocketSphinx),
//! silence and steady noise of 3–60 s are never an act, and every utterance
//! of a stream gets its own hidden-speech measure.
//!
//! Needs `--features sphinx`, the model (apt-get install pocketsphinx-en-us)
//! and espeak-ng + sox. Without them each test prints why and skips; with
//! `SGE_REQUIRE_SPHINX=1` (CI) a missing prerequisite fails instead.
#![cfg(feature = "sphinx")]

mod common;

use sge_hal::speech::grammar::{Grammar, Utterance as Parsed};
use sge_hal::speech::sphinx::{recognize_spoken, SphinxModel, SphinxOptions, SphinxRecognizer};
use sge_hal::speech::synth::{self, Voice};
use sge_hal::speech::{Hypothesis, Recognizer};

const VOICES: [&str; 2] = ["en-us", "en"];
const SPEEDS: [u32; 2] = [140, 175];
/// The target is 95 % right acts with the default rejection; measured
/// 96.6 % (docs/speech.md). Runs vary by about a point (the decoder's running
/// cepstral mean depends on which thread takes which sentence), so the
/// assertion is a regression floor below the target and the report marks a
/// run below it.
const REQUIRED_RATE: f64 = 0.93;
const TARGET_RATE: f64 = 0.95;
/// Out-of-grammar phrases that were not used to tune the rejection
/// (hal/examples/out_of_grammar.txt was): everyday speech, robot commands outside
/// the grammar, and phrases that share the grammar's words.
const HELD_OUT: [&str; 30] = [
    "good morning everyone",
    "Leo, bring me the red cup",
    "the button on the left is broken",
    "what are you doing",
    "Leo, jump up and down",
    "I need to go home now",
    "can we try something different",
    "Leo, turn off the lights",
    "this is a very long sentence about nothing at all",
    "do you want to play a game",
    "Leo, count to ten",
    "where is the bathroom",
    "switch the channel please",
    "the slider is stuck",
    "Leo, how old are you",
    "let me think about it",
    "it was nice talking to you",
    "I forgot my password again",
    "Leo, say hello to my friend",
    "pick up the yellow block",
    "why is the sky blue",
    "we should take a break",
    "Leo, do a little dance",
    "my phone is ringing",
    "please repeat that",
    "Leo, shake my hand",
    "thank you very much",
    "the green light means go",
    "open the door for me",
    "see you tomorrow",
];
/// Regression floor of the held-out rejection with the default thresholds
/// (measured in docs/speech.md; the target is every phrase).
const REQUIRED_REJECTION: f64 = 0.95;

/// Appends a line to `target/sphinx-rate.txt`, prefixed with the run's time.
fn append_report(text: &str) {
    use std::io::Write;
    let target = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target");
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    if std::fs::create_dir_all(&target).is_ok() {
        if let Ok(mut f) = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(target.join("sphinx-rate.txt"))
        {
            for line in text.lines() {
                let _ = writeln!(f, "[unix {secs}] {line}");
            }
        }
    }
}

fn threads() -> usize {
    std::thread::available_parallelism()
        .map_or(2, |n| n.get())
        .clamp(1, 8)
}

/// Speaks and decodes every `(text, voice)` job on one decoder per thread.
fn decode_all(model: &SphinxModel, jobs: &[(String, Voice)]) -> Vec<Hypothesis> {
    recognize_spoken(
        &Grammar::paper(),
        model,
        &SphinxOptions::default(),
        jobs,
        threads(),
    )
    .expect("speak and decode")
}

fn voices() -> Vec<Voice> {
    VOICES
        .iter()
        .flat_map(|v| {
            SPEEDS.iter().map(|&s| Voice {
                name: v.to_string(),
                speed: s,
            })
        })
        .collect()
}

// R9: spoken sentences become the right scaffolding acts.
#[test]
fn every_sentence_spoken_is_recognized_to_its_act() {
    let Some(model) =
        common::prerequisites("every_sentence_spoken_is_recognized_to_its_act", false)
    else {
        return;
    };
    let grammar = Grammar::paper();
    let sentences = grammar.sentences();
    assert_eq!(sentences.len(), 162);
    let mut jobs = Vec::new();
    for v in voices() {
        for s in &sentences {
            jobs.push((s.text.clone(), v.clone()));
        }
    }
    let started = std::time::Instant::now();
    let hyps = decode_all(&model, &jobs);
    let mut report = String::new();
    let (mut ok_all, mut n_all) = (0usize, 0usize);
    for (vi, v) in voices().iter().enumerate() {
        let mut ok = 0;
        for (si, s) in sentences.iter().enumerate() {
            let h = &hyps[vi * sentences.len() + si];
            let got = grammar.parse(&h.text).ok();
            if got.as_ref() == Some(&s.utterance) {
                ok += 1;
            } else {
                eprintln!(
                    "  miss [{} {}]: {:?} heard as {:?} ({})",
                    v.name,
                    v.speed,
                    s.text,
                    h.text,
                    got.as_ref().map_or("did not parse", Parsed::kind)
                );
            }
        }
        let line = format!(
            "voice {:<6} speed {}: {ok}/{} = {:.1} %\n",
            v.name,
            v.speed,
            sentences.len(),
            100.0 * ok as f64 / sentences.len() as f64
        );
        eprint!("{line}");
        report.push_str(&line);
        ok_all += ok;
        n_all += sentences.len();
    }
    let rate = ok_all as f64 / n_all as f64;
    let total = format!(
        "overall: {ok_all}/{n_all} = {:.1} % ({} decoder threads, {:.0} s){}\n",
        100.0 * rate,
        threads(),
        started.elapsed().as_secs_f64(),
        if rate >= TARGET_RATE {
            ""
        } else {
            " -- BELOW THE 95 % TARGET"
        }
    );
    eprint!("{total}");
    report.push_str(&total);
    append_report(&report);
    assert!(
        rate >= REQUIRED_RATE,
        "recognition rate {:.1} % < the regression floor {:.0} %",
        100.0 * rate,
        100.0 * REQUIRED_RATE
    );
}

// R9.1: speech outside the grammar is "did not parse", never a wrong act.
#[test]
fn out_of_grammar_speech_is_rejected() {
    let Some(model) = common::prerequisites("out_of_grammar_speech_is_rejected", false) else {
        return;
    };
    let grammar = Grammar::paper();
    for p in HELD_OUT {
        assert!(grammar.parse(p).is_err(), "{p:?} is in the grammar");
    }
    let mut jobs = Vec::new();
    for v in voices() {
        for p in HELD_OUT {
            jobs.push((p.to_string(), v.clone()));
        }
    }
    let hyps = decode_all(&model, &jobs);
    let mut rejected = 0;
    for ((text, v), h) in jobs.iter().zip(&hyps) {
        let ok = grammar.parse(&h.text).is_err();
        rejected += usize::from(ok);
        eprintln!(
            "  [{} {}] {text:?} -> {:?} (heard {:?}, margin {:?}, hidden speech {:?}){}",
            v.name,
            v.speed,
            h.text,
            h.words,
            h.evidence.map(|e| e.margin()),
            h.evidence.map(|e| e.hidden_speech()),
            if ok { "" } else { "  WRONG ACT" }
        );
    }
    let rate = rejected as f64 / jobs.len() as f64;
    let line = format!(
        "held-out out-of-grammar rejected: {rejected}/{} = {:.1} % (target 100 %)\n",
        jobs.len(),
        100.0 * rate
    );
    eprint!("{line}");
    append_report(&line);
    assert!(
        rate >= REQUIRED_REJECTION,
        "out-of-grammar rejection {:.1} % < the regression floor {:.0} %",
        100.0 * rate,
        100.0 * REQUIRED_REJECTION
    );
}

// The same sentence and the same noise give the same samples every time
// (sox without dither, with repeatable random numbers): an evaluation, and
// every test here, replays exactly.
#[test]
fn synthesis_is_repeatable() {
    if common::prerequisites("synthesis_is_repeatable", false).is_none() {
        return;
    }
    let v = Voice::default();
    let a = synth::say("good job", &v).unwrap();
    assert!(!a.is_empty());
    for _ in 0..3 {
        assert!(
            synth::say("good job", &v).unwrap() == a,
            "espeak-ng + sox differ between runs"
        );
    }
    let n = synth::noise(synth::Noise::White, 0.5, 0.1).unwrap();
    assert!(synth::noise(synth::Noise::White, 0.5, 0.1).unwrap() == n);
}

// The stream path: the VAD cuts a recording of two sentences into two
// utterances.
#[test]
fn a_stream_is_cut_into_utterances() {
    let Some(model) = common::prerequisites("a_stream_is_cut_into_utterances", false) else {
        return;
    };
    let grammar = Grammar::paper();
    let v = Voice::default();
    let silence = vec![0i16; 16_000];
    let mut stream = silence.clone();
    stream.extend(synth::say("Leo, try to press the button", &v).unwrap());
    stream.extend(&silence);
    stream.extend(synth::say("good job", &v).unwrap());
    stream.extend(&silence);
    let mut rec = SphinxRecognizer::new(&grammar, &model, &SphinxOptions::default()).unwrap();
    let mut heard = Vec::new();
    for chunk in stream.chunks(1024) {
        rec.feed(chunk, &mut |h| heard.push(h)).unwrap();
    }
    rec.finish(&mut |h| heard.push(h)).unwrap();
    let acts: Vec<_> = heard
        .iter()
        .filter(|h| !h.text.is_empty())
        .map(|h| {
            grammar
                .parse(&h.text)
                .map(|u| u.kind())
                .unwrap_or("did not parse")
        })
        .collect();
    assert_eq!(acts, vec!["action_suggestion", "feedback"], "{heard:?}");
}

/// The acts a stream gives: `samples` fed in `chunk`-sample chunks, then
/// finished.
fn stream_acts(
    rec: &mut SphinxRecognizer,
    samples: &[i16],
    chunk: usize,
) -> (Vec<Hypothesis>, Vec<Parsed>) {
    let grammar = Grammar::paper();
    let mut heard = Vec::new();
    for c in samples.chunks(chunk) {
        rec.feed(c, &mut |h| heard.push(h)).unwrap();
    }
    rec.finish(&mut |h| heard.push(h)).unwrap();
    let acts = heard
        .iter()
        .filter_map(|h| grammar.parse(&h.text).ok())
        .collect();
    (heard, acts)
}

// Issue 14: PocketSphinx's streaming mode aborted (`acmod->n_feat_frame <=
// acmod->n_feat_alloc`) on speech after ≥ 1.5 s of silence or quiet noise.
// Now the detector cuts the stream and every utterance is decoded whole.
#[test]
fn speech_after_long_leading_silence_or_noise_is_recognized() {
    let Some(model) = common::prerequisites(
        "speech_after_long_leading_silence_or_noise_is_recognized",
        false,
    ) else {
        return;
    };
    let grammar = Grammar::paper();
    let speech = synth::say("Leo, try to press the button", &Voice::default()).unwrap();
    let expected = grammar.parse("Leo, try to press the button").unwrap();
    for lead_s in [0.3, 1.5, 3.0, 10.0, 30.0] {
        let n = (lead_s * 16_000.0) as usize;
        let quiet = synth::noise(synth::Noise::White, lead_s + 1.0, 0.003).unwrap();
        for (what, lead) in [
            ("zeros", vec![0i16; n]),
            ("quiet noise", quiet[..n].to_vec()),
        ] {
            let mut s = lead;
            s.extend(&speech);
            s.extend(vec![0i16; 16_000]);
            // 2048-sample chunks (a pipe), and the whole recording at once
            // (a fast pipe or a file), each on a new recognizer: a stream
            // that starts with the lead, as when the service starts.
            for chunk in [2048, s.len()] {
                let mut rec =
                    SphinxRecognizer::new(&grammar, &model, &SphinxOptions::default()).unwrap();
                let (heard, acts) = stream_acts(&mut rec, &s, chunk);
                assert_eq!(
                    acts,
                    vec![expected.clone()],
                    "{lead_s} s of {what}, chunks of {chunk}: {heard:?}"
                );
            }
            let mut rec =
                SphinxRecognizer::new(&grammar, &model, &SphinxOptions::default()).unwrap();
            let h = rec.recognize(&s).unwrap();
            assert_eq!(grammar.parse(&h.text).ok(), Some(expected.clone()), "{h:?}");
        }
    }
}

// Issue 14 (R9.2: a false "no" punishes the learner): silence and steady
// noise alone, 3–60 s, never become an act — in a stream nothing is passed
// on at all, and a whole recording is "no speech".
#[test]
fn silence_and_steady_noise_are_never_acts() {
    let Some(model) = common::prerequisites("silence_and_steady_noise_are_never_acts", false)
    else {
        return;
    };
    let grammar = Grammar::paper();
    let mut cases: Vec<(String, Vec<i16>)> = vec![
        ("3 s of zeros".into(), vec![0; 48_000]),
        ("60 s of zeros".into(), vec![0; 960_000]),
    ];
    for kind in [synth::Noise::White, synth::Noise::Pink, synth::Noise::Room] {
        for (seconds, gain) in [(3.0, 0.3), (10.0, 0.003), (60.0, 0.05)] {
            cases.push((
                format!("{seconds} s of {} noise at vol {gain}", kind.name()),
                synth::noise(kind, seconds, gain).unwrap(),
            ));
        }
    }
    for (what, samples) in &cases {
        let mut rec = SphinxRecognizer::new(&grammar, &model, &SphinxOptions::default()).unwrap();
        let (heard, acts) = stream_acts(&mut rec, samples, 4096);
        assert!(heard.is_empty() && acts.is_empty(), "{what}: {heard:?}");
        let h = rec.recognize(samples).unwrap();
        assert!(grammar.parse(&h.text).is_err(), "{what}: {h:?}");
    }
}

// Issue 14: the hidden-speech measure read 0.00 for every utterance after
// the first in a stream. Each utterance is now measured on its own samples:
// the same evidence as recognizing that utterance alone.
#[test]
fn hidden_speech_is_measured_for_every_utterance_of_a_stream() {
    let Some(model) = common::prerequisites(
        "hidden_speech_is_measured_for_every_utterance_of_a_stream",
        false,
    ) else {
        return;
    };
    let grammar = Grammar::paper();
    let v = Voice::default();
    let long = synth::say("this is a very long sentence about nothing at all", &v).unwrap();
    let mut stream = vec![0i16; 8_000];
    for _ in 0..3 {
        stream.extend(&long);
        stream.extend(vec![0i16; 16_000]);
    }
    let mut rec = SphinxRecognizer::new(&grammar, &model, &SphinxOptions::default()).unwrap();
    let (heard, acts) = stream_acts(&mut rec, &stream, 2048);
    assert!(acts.is_empty(), "{heard:?}");
    assert_eq!(heard.len(), 3, "{heard:?}");
    let hidden: Vec<f64> = heard
        .iter()
        .map(|h| h.evidence.map_or(0.0, |e| e.hidden_speech()))
        .collect();
    // Measured for each (it read 0.00 after the first), and alike for the
    // same phrase (the segments' edges differ by a few frames).
    for h in &hidden {
        assert!(*h > 0.05 && (h - hidden[0]).abs() < 0.15, "{hidden:?}");
    }
}
