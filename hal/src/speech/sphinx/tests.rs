//! The Sphinx module's unit tests (no model needed).

use std::collections::BTreeSet;
use std::path::Path;

use super::jsgf::PHONES;
use super::segments::{competitor_gap, evidence, Segment};
use super::*;
use crate::speech::grammar::Grammar;

#[test]
fn jsgf_words_are_the_grammars_words() {
    let g = Grammar::paper();
    let words = jsgf_words(&g.to_jsgf());
    for w in [
        "leo", "try", "to", "press", "button", "it's", "let's", "good", "job",
    ] {
        assert!(words.contains(w), "{w} in {words:?}");
    }
    assert!(!words.iter().any(|w| w.contains('<') || w.contains('|')));
    let garbage = jsgf_words(&garbage_jsgf());
    assert_eq!(garbage.len(), PHONES.len());
    assert!(garbage.contains("sge_aa") && garbage.contains("sge_zh"));
}

#[test]
fn missing_words_are_reported() {
    let p = std::env::temp_dir().join(format!("sge-dict-test-{}.dict", std::process::id()));
    std::fs::write(&p, "leo L IY OW\ntry T R AY\ntry(2) T R AY\n").unwrap();
    let words: BTreeSet<String> = ["leo", "try", "zork"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let (lines, missing) = dictionary_entries(&p, &words).unwrap();
    assert_eq!(lines.len(), 3);
    assert_eq!(missing, vec!["zork".to_string()]);
    std::fs::remove_file(&p).unwrap();
}

fn seg(word: &str, start: i32, end: i32) -> Segment {
    Segment {
        word: word.into(),
        start,
        end,
        ascr: 0,
        posterior: 1.0,
    }
}

#[test]
fn hidden_speech_is_phone_loop_speech_the_grammar_calls_silence() {
    // 100 frames; the phone loop hears speech in 10..=69 (60 frames);
    // the grammar explains 10..=39 as words and 40..=69 as silence.
    let garbage = [
        seg("<sil>", 0, 9),
        seg("sge_l", 10, 29),
        seg("sge_iy", 30, 69),
        seg("<sil>", 70, 99),
    ];
    let grammar = [
        seg("<s>", 0, 9),
        seg("leo", 10, 39),
        seg("(NULL)", 40, 40),
        seg("<sil>", 40, 69),
        seg("</s>", 70, 99),
    ];
    let e = evidence((-5000, &grammar), (-4000, &garbage), 100);
    assert_eq!((e.speech_frames, e.hidden_frames), (60, 30));
    assert_eq!(e.hidden_speech(), 0.5);
    assert_eq!(e.margin(), 10.0);
    let r = Rejection {
        margin: 12.0,
        hidden_speech: 0.6,
        word_margin: 1000.0,
        word_posterior: 0.0,
        competitor_gap: 0.0,
    };
    assert!(!e.rejects(&r));
    assert!(e.rejects(&Rejection { margin: 9.0, ..r }));
    assert!(e.rejects(&Rejection {
        hidden_speech: 0.4,
        ..r
    }));
    // The smaller of 1 − 10/24 and 1 − 0.5/1.2.
    let c = e.confidence(&r);
    assert!((c - (1.0 - 10.0 / 24.0) as f32).abs() < 1e-6, "{c}");
}

#[test]
fn segments_outside_the_utterance_are_clamped() {
    let garbage = [seg("sge_aa", -5, 3), seg("sge_b", 8, 500)];
    let e = evidence((0, &[]), (0, &garbage), 10);
    assert_eq!((e.frames, e.speech_frames, e.hidden_frames), (10, 6, 6));
    assert_eq!(e.hidden_speech(), 1.0);
    let silent = evidence((0, &[]), (0, &[]), 0);
    assert_eq!((silent.hidden_speech(), silent.margin()), (0.0, 0.0));
}

#[test]
fn a_missing_model_says_what_to_install() {
    let e = SphinxModel::locate(Some(Path::new("/nonexistent/model"))).unwrap_err();
    assert!(
        e.to_string().contains("apt-get install pocketsphinx-en-us"),
        "{e}"
    );
}

#[test]
fn the_worst_word_margin_is_the_phone_loops_advantage_on_one_word() {
    let s = |word: &str, start, end, ascr| Segment {
        word: word.into(),
        start,
        end,
        ascr,
        posterior: 1.0,
    };
    // "leo" (frames 10..=29) fits as well as the phones; "button"
    // (30..=59) is 40 per frame worse than the phones over its frames; the
    // 5-frame "the" is too short to be judged alone.
    let grammar = [
        s("<sil>", 0, 9, -100),
        s("leo", 10, 29, -2000),
        s("the", 30, 34, -5000),
        s("button", 35, 64, -4200),
    ];
    // Phones: 10..=29 in two phones (−1000 each); 30..=64 in one phone of
    // −3500, which "the" and "button" share by overlap (5 and 30 frames).
    let garbage = [
        s("<sil>", 0, 9, -100),
        s("sge_l", 10, 19, -1000),
        s("sge_iy", 20, 29, -1000),
        s("sge_b", 30, 64, -3500),
    ];
    let e = evidence((-9000, &grammar), (-8000, &garbage), 65);
    // button: phones −3500 × 30/35 = −3000; (−3000 − −4200) / 30 = 40.
    assert!((e.worst_word_margin - 40.0).abs() < 1e-9, "{e:?}");
    let r = Rejection::default();
    assert!(e.rejects(&Rejection {
        word_margin: 39.0,
        ..r
    }));
    assert!(!e.rejects(&Rejection {
        word_margin: 41.0,
        margin: 1e9,
        hidden_speech: 1.0,
        ..r
    }));
}

#[test]
fn the_competitor_gap_is_to_the_best_hypothesis_meaning_another_act() {
    // n-best: the best path (same act), another segmentation of it (same
    // act), then "it's blue" for "it's closed" 300 below the best over 100
    // frames, then a worse one.
    let alternatives = [(-5000, true), (-5100, true), (-5300, false), (-9000, false)];
    assert!((competitor_gap(-4990, &alternatives, 100) - 3.0).abs() < 1e-9);
    // When the n-best list does not start with the best path's act, the
    // best path's own score is the reference.
    assert!((competitor_gap(-4900, &alternatives[2..], 100) - 4.0).abs() < 1e-9);
    // No competitor: infinite (never rejects); a competitor scoring above
    // the reference counts as a gap of 0.
    assert_eq!(
        competitor_gap(-5000, &alternatives[..2], 100),
        f64::INFINITY
    );
    assert_eq!(competitor_gap(-5000, &[(-4000, false)], 100), 0.0);
    assert_eq!(competitor_gap(-5000, &[], 0), f64::INFINITY);
}

#[test]
fn word_posterior_and_competitor_gap_reject_and_lower_the_confidence() {
    let s = |word: &str, start, end, posterior| Segment {
        word: word.into(),
        start,
        end,
        ascr: -1000,
        posterior,
    };
    // "closed" has a posterior of 0.2; the 5-frame "it's" (0.01) is too
    // short to count, silence does not count.
    let grammar = [
        s("<sil>", 0, 9, 0.001),
        s("it's", 10, 14, 0.01),
        s("closed", 15, 44, 0.2),
    ];
    let garbage = [s("sge_k", 10, 44, 1.0)];
    let mut e = evidence((-3000, &grammar), (-3000, &garbage), 45);
    assert!((e.min_word_posterior - 0.2).abs() < 1e-9, "{e:?}");
    e.competitor_gap = 1.5;
    let off = Rejection {
        margin: 1e9,
        hidden_speech: 1.0,
        word_margin: 1e9,
        word_posterior: 0.0,
        competitor_gap: 0.0,
    };
    assert!(!e.rejects(&off));
    assert_eq!(e.confidence(&off), 1.0);
    assert!(e.rejects(&Rejection {
        word_posterior: 0.3,
        ..off
    }));
    assert!(!e.rejects(&Rejection {
        word_posterior: 0.1,
        ..off
    }));
    assert!(e.rejects(&Rejection {
        competitor_gap: 2.0,
        ..off
    }));
    let r = Rejection {
        competitor_gap: 1.0,
        ..off
    };
    assert!(!e.rejects(&r));
    // 1.5 / (2 × 1): 0.75.
    assert!(
        (e.confidence(&r) - 0.75).abs() < 1e-6,
        "{}",
        e.confidence(&r)
    );
    // Without a competitor the gap never rejects.
    e.competitor_gap = f64::INFINITY;
    assert!(!e.rejects(&Rejection {
        competitor_gap: 1e6,
        ..off
    }));
}
