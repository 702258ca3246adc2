//! The one rule for a typed sentence, wherever it comes from (the console's
//! page, `sge-speech`'s stdin or its `sge/speech/text` topic): not blank,
//! at most [`SENTENCE_MAX`] bytes, no control characters (a NUL, a line
//! break, a tab, an escape). What passes may still not parse: it reaches
//! the robot as "did not parse", as from a microphone (R9.1).
//!
//! # Examples
//!
//! ```
//! use sge_hal::speech::sentence::{check_sentence, SentenceError};
//!
//! assert_eq!(check_sentence("  Leo, try to press the button "), Ok("Leo, try to press the button"));
//! assert_eq!(
//!     check_sentence("Leo, try\0 to press the button"),
//!     Err(SentenceError::ControlCharacter { at: 8 })
//! );
//! assert_eq!(check_sentence("   "), Err(SentenceError::Empty));
//! assert!(matches!(check_sentence(&"a".repeat(129)), Err(SentenceError::TooLong { bytes: 129 })));
//! ```

/// The most bytes of one sentence (the wire's `TextLine` holds 128).
pub const SENTENCE_MAX: usize = 128;

/// Why a sentence is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum SentenceError {
    /// Empty, or only white space.
    #[error("say something: the sentence is empty")]
    Empty,
    /// Over [`SENTENCE_MAX`] bytes (after trimming).
    #[error("the sentence is {bytes} bytes; at most {SENTENCE_MAX}")]
    TooLong {
        /// Its length.
        bytes: usize,
    },
    /// A control character (NUL, line break, tab, escape, …) at byte `at`
    /// of the trimmed sentence.
    #[error("the sentence has a control character at byte {at} (a NUL, a line break, a tab?)")]
    ControlCharacter {
        /// Its byte offset in the trimmed sentence.
        at: usize,
    },
}

/// The sentence, trimmed, if it follows the rule (see the module docs).
///
/// # Errors
/// [`SentenceError`].
pub fn check_sentence(text: &str) -> Result<&str, SentenceError> {
    let t = text.trim();
    if t.is_empty() {
        return Err(SentenceError::Empty);
    }
    if t.len() > SENTENCE_MAX {
        return Err(SentenceError::TooLong { bytes: t.len() });
    }
    if let Some((at, _)) = t.char_indices().find(|(_, c)| c.is_control()) {
        return Err(SentenceError::ControlCharacter { at });
    }
    Ok(t)
}
