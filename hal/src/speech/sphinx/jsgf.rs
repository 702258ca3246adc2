//! The grammar files of a decoder: the words of the generated JSGF and the
//! garbage search's phone loop (the dictionary lines of just those words:
//! [`crate::speech::model::dictionary_entries`]).

use std::collections::BTreeSet;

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
