//! The Sphinx model folder, as far as it needs no PocketSphinx: where it
//! is, and its pronunciation dictionary. Shared by the recognizer (feature
//! `sphinx`) and speaker adaptation ([`crate::speech::adapt`], which runs
//! without the feature).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Where Debian's `pocketsphinx-en-us` puts the model.
pub const DEBIAN_MODEL_DIR: &str = "/usr/share/pocketsphinx/model/en-us";

/// The model folder: `dir`, else env `SGE_SPHINX_MODEL`, else
/// [`DEBIAN_MODEL_DIR`] (`--model DIR` of every recognizing command).
pub fn model_dir(dir: Option<&Path>) -> PathBuf {
    match dir {
        Some(d) => d.to_path_buf(),
        None => std::env::var_os("SGE_SPHINX_MODEL")
            .map_or_else(|| PathBuf::from(DEBIAN_MODEL_DIR), PathBuf::from),
    }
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
