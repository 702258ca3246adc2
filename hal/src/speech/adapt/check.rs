//! Recordings checked against their prompts (feature `sphinx`): the base
//! model's grammar search, without rejection, must hear most of each
//! prompt's words. `bw`'s forced alignment cannot tell: with enrolment's
//! wide beams it aligns "No" to "Look Leo, it's red" as readily as the
//! right sentence, and a transform learned from the wrong words harms the
//! model.

use super::{EnrollError, Prompt};
use crate::speech::grammar::words::words;
use crate::speech::grammar::Grammar;
use crate::speech::sphinx::{SphinxModel, SphinxOptions, SphinxRecognizer};
use crate::speech::Recognizer;

/// The smallest share of a prompt's words the base model must hear in
/// order (longest common subsequence), for its recording to be accepted.
pub const MIN_WORDS_HEARD: f64 = 0.5;

/// The share of `prompt`'s words found, in order, in `heard`.
pub fn words_heard(prompt: &str, heard: &str) -> f64 {
    let (a, b) = (words(prompt), words(heard));
    if a.is_empty() {
        return 1.0;
    }
    let mut row = vec![0usize; b.len() + 1];
    for x in &a {
        let mut diag = 0;
        for (j, y) in b.iter().enumerate() {
            let up = row[j + 1];
            row[j + 1] = if x == y { diag + 1 } else { up.max(row[j]) };
            diag = up;
        }
    }
    row[b.len()] as f64 / a.len() as f64
}

/// Recognizes every recording with the base model (grammar search, no
/// rejection) and refuses the recordings whose words are mostly not the
/// prompt's ([`MIN_WORDS_HEARD`]), naming each with what was heard.
///
/// # Errors
/// [`EnrollError::Recordings`] for those; [`EnrollError::Check`] when the
/// recognizer cannot start.
pub fn check_recordings(
    grammar: &Grammar,
    model: &SphinxModel,
    dir: &std::path::Path,
    prompts: &[Prompt],
    audio: &[Vec<i16>],
) -> Result<(), EnrollError> {
    let options = SphinxOptions {
        rejection: None,
        ..SphinxOptions::default()
    };
    let mut rec = SphinxRecognizer::new(grammar, model, &options)
        .map_err(|e| EnrollError::Check(e.to_string()))?;
    let mut problems = Vec::new();
    for (p, samples) in prompts.iter().zip(audio) {
        let h = rec
            .recognize(samples)
            .map_err(|e| EnrollError::Check(e.to_string()))?;
        let share = words_heard(&p.text, &h.words);
        if share < MIN_WORDS_HEARD {
            problems.push(format!(
                "{}: heard {:?}, only {:.0} % of the prompt {:?}: was another sentence read?",
                dir.join(format!("{}.wav", p.id)).display(),
                h.words,
                100.0 * share,
                p.text
            ));
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(EnrollError::Recordings {
            dir: dir.to_path_buf(),
            problems,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_heard_is_the_in_order_share_of_the_prompt() {
        assert_eq!(words_heard("Look Leo, it's red", "look leo it's red"), 1.0);
        assert_eq!(words_heard("Look Leo, it's red", "no"), 0.0);
        assert_eq!(
            words_heard("Look Leo, it's red", "look leo it's green"),
            0.75
        );
        // Order counts: the same words shuffled match less.
        assert_eq!(words_heard("a b c d", "d c b a"), 0.25);
        assert_eq!(words_heard("", "anything"), 1.0);
    }
}
