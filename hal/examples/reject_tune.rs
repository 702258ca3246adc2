//! Tunes the Sphinx rejection thresholds (docs/speech.md, "Rejection").
//!
//! Speaks every sentence of the paper grammar and every line of a file of
//! out-of-grammar phrases with espeak-ng (voices en-us and en, 140 and 175
//! words per minute), decodes each once, and prints
//!
//! - to stdout, one tab-separated line per utterance: `in`/`out` (of the
//!   grammar), voice, speed, whether the grammar search's words give the
//!   right act (`in`) or any act (`out`), the margin, the hidden speech, the
//!   words heard, the text spoken, and the raw [`Evidence`] (grammar score,
//!   garbage score, frames, speech frames, hidden frames);
//! - to stderr, for a grid of thresholds, the share of in-grammar sentences
//!   recognized to the right act and of out-of-grammar phrases rejected.
//!
//! ```text
//! cargo run --release -p sge-hal --features sphinx --example reject_tune -- PHRASES.txt
//! ```
//!
//! Needs the model (apt-get install pocketsphinx-en-us), espeak-ng and sox.

use sge_hal::speech::grammar::Grammar;
use sge_hal::speech::sphinx::{recognize_spoken, SphinxModel, SphinxOptions};
use sge_hal::speech::synth::Voice;
use sge_hal::speech::{Evidence, Rejection};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let Some(path) = std::env::args().nth(1) else {
        return Err("usage: reject_tune OUT_OF_GRAMMAR_PHRASES.txt (one per line)".into());
    };
    let phrases: Vec<String> = std::fs::read_to_string(&path)?
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(str::to_string)
        .collect();
    let model = SphinxModel::locate(None)?;
    let grammar = Grammar::paper();
    if let Some(p) = phrases.iter().find(|p| grammar.parse(p).is_ok()) {
        return Err(format!("{p:?} is in the grammar").into());
    }
    let sentences = grammar.sentences();
    // (text, voice), and the act each should give (None: out of grammar).
    let mut jobs: Vec<(String, Voice)> = Vec::new();
    let mut expected = Vec::new();
    for name in ["en-us", "en"] {
        for speed in [140, 175] {
            let voice = Voice {
                name: name.into(),
                speed,
            };
            for s in &sentences {
                jobs.push((s.text.clone(), voice.clone()));
                expected.push(Some(s.utterance.clone()));
            }
            for p in &phrases {
                jobs.push((p.clone(), voice.clone()));
                expected.push(None);
            }
        }
    }
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let hyps = recognize_spoken(&grammar, &model, &SphinxOptions::default(), &jobs, threads)?;
    // (in grammar, right act or any act, the measures; None: no grammar path)
    let mut rows: Vec<(bool, bool, Option<Evidence>)> = Vec::new();
    for (((text, voice), want), h) in jobs.iter().zip(&expected).zip(&hyps) {
        let got = grammar.parse(&h.words).ok();
        let hit = match want {
            Some(u) => got.as_ref() == Some(u),
            None => got.is_some(),
        };
        let (m, hid) = h
            .evidence
            .map_or((f64::INFINITY, 1.0), |e| (e.margin(), e.hidden_speech()));
        let raw = h.evidence.map_or_else(String::new, |e| {
            format!(
                "{}\t{}\t{}\t{}\t{}",
                e.grammar_score, e.garbage_score, e.frames, e.speech_frames, e.hidden_frames
            )
        });
        println!(
            "{}\t{}\t{}\t{hit}\t{m:.2}\t{hid:.3}\t{}\t{text}\t{raw}",
            if want.is_some() { "in" } else { "out" },
            voice.name,
            voice.speed,
            h.words,
        );
        rows.push((want.is_some(), hit, h.evidence));
    }
    let n_in = rows.iter().filter(|r| r.0).count();
    let n_out = rows.len() - n_in;
    eprintln!(
        "{n_in} in-grammar, {n_out} out-of-grammar utterances; \
         cell: right acts % / out-of-grammar rejected %"
    );
    let hiddens = [0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 1.0];
    eprint!("margin\\hidden");
    for h in hiddens {
        eprint!("\t{h:>11}");
    }
    eprintln!();
    for margin in [5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 12.0, 15.0, f64::INFINITY] {
        eprint!("{margin:>13}");
        for hidden_speech in hiddens {
            let r = Rejection {
                margin,
                hidden_speech,
                ..Rejection::default()
            };
            let rejects = |e: &Option<Evidence>| e.is_none_or(|e| e.rejects(&r));
            let right = rows
                .iter()
                .filter(|(i, hit, e)| *i && *hit && !rejects(e))
                .count();
            let rejected = rows.iter().filter(|(i, _, e)| !*i && rejects(e)).count();
            eprint!(
                "\t{:>5.1}/{:>5.1}",
                100.0 * right as f64 / n_in.max(1) as f64,
                100.0 * rejected as f64 / n_out.max(1) as f64
            );
        }
        eprintln!();
    }
    Ok(())
}
