//! Words and match keys: how text is cut into lowercase words, and the
//! prefix matching the parser uses.

use super::MAX_ERROR_TEXT_CHARS;

/// Lowercase words of `text`: letters and digits; apostrophes inside a word
/// are kept (JSGF form, `it's`); everything else separates words.
pub(crate) fn words(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut current = String::new();
    let mut flush = |current: &mut String| {
        let w = current.trim_end_matches('\'');
        if !w.is_empty() {
            out.push(w.to_string());
        }
        current.clear();
    };
    for c in text.chars() {
        if c.is_alphanumeric() {
            current.extend(c.to_lowercase());
        } else if is_apostrophe(c) {
            if !current.is_empty() {
                current.push('\'');
            }
        } else {
            flush(&mut current);
        }
    }
    flush(&mut current);
    out
}

pub(super) fn is_apostrophe(c: char) -> bool {
    matches!(c, '\'' | '\u{2019}' | '\u{2018}' | '\u{02bc}' | '`')
}

/// The match key of a word: without apostrophes (`it's` → `its`).
pub(super) fn key(word: &str) -> String {
    word.chars().filter(|&c| c != '\'').collect()
}

/// Match keys of `text`.
pub(super) fn tokens(text: &str) -> Vec<String> {
    words(text).iter().map(|w| key(w)).collect()
}

pub(super) fn eq<P: AsRef<str>>(t: &[&str], pattern: &[P]) -> bool {
    t.len() == pattern.len() && t.iter().zip(pattern).all(|(a, b)| *a == b.as_ref())
}

pub(super) fn strip<'a, 'b, P: AsRef<str>>(
    t: &'a [&'b str],
    prefix: &[P],
) -> Option<&'a [&'b str]> {
    if t.len() >= prefix.len() && eq(&t[..prefix.len()], prefix) {
        Some(&t[prefix.len()..])
    } else {
        None
    }
}

pub(super) fn strip_its<'a, 'b>(t: &'a [&'b str]) -> Option<&'a [&'b str]> {
    strip(t, &["its"]).or_else(|| strip(t, &["it", "is"]))
}

pub(super) fn excerpt(text: &str) -> String {
    let mut chars = text.chars();
    let head: String = chars.by_ref().take(MAX_ERROR_TEXT_CHARS).collect();
    if chars.next().is_some() {
        format!("{head}…")
    } else {
        head
    }
}
