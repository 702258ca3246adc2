//! The grammar files of a decoder: the words of the generated JSGF, the
//! garbage search's phone loop, and the dictionary lines of just those words.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Prefix of the garbage pseudo-words.
pub(super) const GARBAGE_PREFIX: &str = "sge_";

/// The phones of the en-us acoustic model (CMUdict set, no stress).
pub(super) const PHONES: [&str; 39] = [
    "AA", "AE", "AH", "AO", "AW", "AY", "B", "CH", "D", "DH", "EH", "ER", "EY", "F", "G", "HH",
    "IH", "IY", "JH", "K", "L", "M", "N", "NG", "OW", "OY", "P", "R", "S", "SH", "T", "TH", "UH",
    "UW", "V", "W", "Y", "Z", "ZH",
];

/// Words of a JSGF grammar's rule bodies (no rule names, operators, weights
/// or tags).
pub fn jsgf_words(jsgf: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in jsgf.lines() {
        let line = line.trim();
        if line.starts_with("//") || line.starts_with('#') || line.starts_with("grammar") {
            continue;
        }
        let Some((_, body)) = line.split_once('=') else {
            continue;
        };
        for tok in body.split(|c: char| c.is_whitespace() || "|[]()*+;".contains(c)) {
            // Rule references `<x>`, weights `/w/`, tags `{t}`.
            if tok.is_empty() || tok.starts_with(['<', '/', '{']) {
                continue;
            }
            out.insert(tok.to_string());
        }
    }
    out
}

/// The garbage search's JSGF: a free loop over one-phone pseudo-words.
pub fn garbage_jsgf() -> String {
    let phones: Vec<String> = PHONES
        .iter()
        .map(|p| format!("{GARBAGE_PREFIX}{}", p.to_lowercase()))
        .collect();
    format!(
        "#JSGF V1.0;\n\ngrammar sge_garbage;\n\n\
         // Rejection (sge_hal::speech::sphinx): any speech as a string of phones.\n\
         public <sge_garbage> = <sge_phone>+;\n\
         <sge_phone> = {};\n",
        phones.join(" | ")
    )
}

/// Reads the pronunciations of `words` from a CMUdict-format dictionary
/// (`word PH ON ES`, variants `word(2) …`). Returns the dictionary lines for
/// the words and the words it lacks.
///
/// # Errors
/// The file's I/O error.
pub fn dictionary_entries(
    dict: &Path,
    words: &BTreeSet<String>,
) -> std::io::Result<(Vec<String>, Vec<String>)> {
    let text = std::fs::read_to_string(dict)?;
    let mut found: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for line in text.lines() {
        let Some((head, _)) = line.split_once(char::is_whitespace) else {
            continue;
        };
        let base = head.split_once('(').map_or(head, |(b, _)| b);
        if let Some(w) = words.get(base) {
            found.entry(w.as_str()).or_default().push(line);
        }
    }
    let missing = words
        .iter()
        .filter(|w| !found.contains_key(w.as_str()))
        .cloned()
        .collect();
    let lines = found.into_values().flatten().map(str::to_string).collect();
    Ok((lines, missing))
}
