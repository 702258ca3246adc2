//! A search's best path as frame segments, and the rejection measures
//! ([`Evidence`]) computed from the grammar search's and the phone loop's
//! paths.

use super::jsgf::GARBAGE_PREFIX;
use crate::speech::recognizer::Evidence;

/// One word of a search's best path: the word and its first and last frame
/// (inclusive).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Segment {
    /// The word (`<sil>`, `<s>`, `</s>` for silence, `(NULL)` for a
    /// grammar's empty transition).
    pub(super) word: String,
    /// First frame.
    pub(super) start: i32,
    /// Last frame.
    pub(super) end: i32,
    /// Its acoustic score (`ps_seg_prob`; scaled log, larger is better).
    pub(super) ascr: i32,
    /// Its posterior probability in the search's lattice (0..=1; 1 where
    /// PocketSphinx computes none, e.g. on an n-best path).
    pub(super) posterior: f64,
}

/// Marks `frames` frames: `true` where a segment whose word passes `keep`
/// lies.
fn frame_mask(segments: &[Segment], frames: u32, keep: impl Fn(&str) -> bool) -> Vec<bool> {
    let mut mask = vec![false; frames as usize];
    for s in segments.iter().filter(|s| keep(&s.word)) {
        let start = usize::try_from(s.start.max(0)).unwrap_or(0);
        let end = usize::try_from(s.end.saturating_add(1).max(0)).unwrap_or(0);
        for m in mask.iter_mut().take(end).skip(start) {
            *m = true;
        }
    }
    mask
}

/// Whether a segment's word is speech (not silence, not an empty
/// transition).
fn is_speech_word(word: &str) -> bool {
    !matches!(word, "<sil>" | "<s>" | "</s>" | "(NULL)" | "")
}

/// The rejection measures from the two searches' scores and best paths.
pub(super) fn evidence(
    grammar: (i32, &[Segment]),
    garbage: (i32, &[Segment]),
    frames: u32,
) -> Evidence {
    let heard = frame_mask(garbage.1, frames, |w| w.starts_with(GARBAGE_PREFIX));
    let explained = frame_mask(grammar.1, frames, is_speech_word);
    let speech_frames = heard.iter().filter(|&&h| h).count();
    let hidden_frames = heard
        .iter()
        .zip(&explained)
        .filter(|&(&h, &e)| h && !e)
        .count();
    Evidence {
        grammar_score: grammar.0,
        garbage_score: garbage.0,
        frames,
        speech_frames: u32::try_from(speech_frames).unwrap_or(u32::MAX),
        hidden_frames: u32::try_from(hidden_frames).unwrap_or(u32::MAX),
        worst_word_margin: worst_word_margin(grammar.1, garbage.1),
        min_word_posterior: grammar
            .1
            .iter()
            .filter(|s| is_speech_word(&s.word) && s.end - s.start + 1 >= MIN_WORD_FRAMES)
            .map(|s| s.posterior)
            .fold(1.0, f64::min),
        // Set from the n-best list by the decoder (`competitor_gap`).
        competitor_gap: f64::INFINITY,
    }
}

/// The n-best competitor's gap per frame ([`Evidence::competitor_gap`]):
/// `alternatives` are the n-best hypotheses (best first) as (score, means
/// the same act as the best path); the best path's score is the first
/// one's when it means that act, else `best`. Infinite without a
/// competitor.
pub(super) fn competitor_gap(best: i32, alternatives: &[(i32, bool)], frames: u32) -> f64 {
    let reference = match alternatives.first() {
        Some(&(score, true)) => score,
        _ => best,
    };
    alternatives
        .iter()
        .find(|(_, same)| !same)
        .map_or(f64::INFINITY, |&(score, _)| {
            (f64::from(reference) - f64::from(score)).max(0.0) / f64::from(frames.max(1))
        })
}

/// Words shorter than this (frames) are not judged alone (their per-frame
/// margin is noise).
const MIN_WORD_FRAMES: i32 = 8;

/// The largest per-word margin: for each word of the grammar's path, the
/// phone loop's acoustic score over the word's frames (each phone's score
/// shared out by overlap) minus the word's, per frame. A sentence that
/// differs from what was said by one word ("press the lever" forced onto
/// "press the button") has a small margin over the whole utterance but a
/// large one on that word.
pub(super) fn worst_word_margin(grammar: &[Segment], garbage: &[Segment]) -> f64 {
    let mut worst = 0.0f64;
    for w in grammar.iter().filter(|s| is_speech_word(&s.word)) {
        let n = w.end - w.start + 1;
        if n < MIN_WORD_FRAMES {
            continue;
        }
        let mut phones = 0.0;
        for p in garbage {
            let overlap = (p.end.min(w.end) - p.start.max(w.start) + 1).max(0);
            let len = (p.end - p.start + 1).max(1);
            phones += f64::from(p.ascr) * f64::from(overlap) / f64::from(len);
        }
        worst = worst.max((phones - f64::from(w.ascr)) / f64::from(n));
    }
    worst
}
