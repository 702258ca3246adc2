//! The [`Recognizer`] device trait: what the teacher said (audio, or a line
//! of text) in, a [`Hypothesis`] out — the words, whether they were
//! rejected as out of the grammar, the [`Evidence`] of that decision and a
//! confidence. The words then go through [`Grammar::parse`] like typed
//! text, whatever the backend.
//!
//! Two implementations: [`TextRecognizer`] (a typed or simulated line is
//! its own hypothesis, confidence 1) and, with the `sphinx` feature,
//! `sphinx::SphinxRecognizer` (16 kHz audio through CMU PocketSphinx).
//!
//! [`Grammar::parse`]: super::grammar::Grammar::parse
//!
//! # Examples
//!
//! ```
//! use sge_hal::speech::grammar::Grammar;
//! use sge_hal::speech::{Hypothesis, Recognizer, TextRecognizer};
//!
//! // Any recognizer: feed it input, parse what it heard.
//! fn acts<R: Recognizer + ?Sized>(r: &mut R, input: &R::Input) -> Result<Vec<String>, R::Error> {
//!     let grammar = Grammar::paper();
//!     let mut heard: Vec<Hypothesis> = Vec::new();
//!     r.feed(input, &mut |h| heard.push(h))?;
//!     r.finish(&mut |h| heard.push(h))?;
//!     Ok(heard
//!         .iter()
//!         .map(|h| grammar.parse(&h.text).map_or("did not parse", |u| u.kind()).to_string())
//!         .collect())
//! }
//!
//! let mut text = TextRecognizer;
//! assert_eq!(acts(&mut text, "Leo, try to press the button")?, ["action_suggestion"]);
//! let h = text.recognize("good job")?;
//! assert_eq!((h.text.as_str(), h.confidence, h.rejected), ("good job", 1.0, false));
//! # Ok::<(), std::convert::Infallible>(())
//! ```

use super::reject::Rejection;

/// The text of a rejected hypothesis (it parses to nothing: `DidNotParse`).
pub const REJECTED_TEXT: &str = "(speech not in the grammar)";

/// The text of a hypothesis over audio without speech (silence or steady
/// noise; it parses to nothing). Only [`Recognizer::recognize`] of a whole
/// recording returns it: a stream passes no utterance on for silence.
pub const NO_SPEECH_TEXT: &str = "(no speech)";

/// A speech recognizer: whole utterances ([`recognize`](Self::recognize))
/// or a stream cut into utterances ([`feed`](Self::feed), then
/// [`finish`](Self::finish) at its end).
pub trait Recognizer {
    /// What it listens to: `[i16]` (16 kHz mono samples) for audio, `str`
    /// for text.
    type Input: ?Sized;
    /// Why recognition failed (the device, not the speech: out-of-grammar
    /// speech is a [`Hypothesis::rejected`], not an error).
    type Error: std::error::Error + Send + Sync + 'static;

    /// Recognizes one whole utterance (e.g. a WAV file, a typed line).
    ///
    /// # Errors
    /// The device's error.
    fn recognize(&mut self, input: &Self::Input) -> Result<Hypothesis, Self::Error>;

    /// Feeds a chunk of a stream; each utterance that ends in it is passed to
    /// `on_utterance`. The default treats the chunk as one whole utterance
    /// (right for text lines; audio recognizers cut the stream themselves).
    ///
    /// # Errors
    /// The device's error.
    fn feed(
        &mut self,
        chunk: &Self::Input,
        on_utterance: &mut dyn FnMut(Hypothesis),
    ) -> Result<(), Self::Error> {
        on_utterance(self.recognize(chunk)?);
        Ok(())
    }

    /// Ends the stream: an utterance still open is recognized and passed on.
    /// The default has nothing open.
    ///
    /// # Errors
    /// The device's error.
    fn finish(&mut self, on_utterance: &mut dyn FnMut(Hypothesis)) -> Result<(), Self::Error> {
        let _ = on_utterance;
        Ok(())
    }
}

/// One recognized utterance.
#[derive(Debug, Clone, PartialEq)]
pub struct Hypothesis {
    /// The words heard, or [`REJECTED_TEXT`] when rejected.
    pub text: String,
    /// The words heard even when rejected (empty when the grammar search
    /// reached no final state): for diagnostics and tuning.
    pub words: String,
    /// Out-of-grammar speech: published as `DidNotParse`.
    pub rejected: bool,
    /// The grammar search's path score (scaled log, larger is better; 0
    /// when it reached no final state, and for text).
    pub score: i32,
    /// What the rejection measured (`None` without rejection, when the
    /// grammar search reached no final state, and for text).
    pub evidence: Option<Evidence>,
    /// How far the utterance is from rejection: the smallest of
    /// 1 − margin / (2 × [`Rejection::margin`]),
    /// 1 − hidden / (2 × [`Rejection::hidden_speech`]), the same for the word
    /// margin, and posterior / (2 × [`Rejection::word_posterior`]) and
    /// gap / (2 × [`Rejection::competitor_gap`]) when those are on, clamped
    /// to 0..=1, so 0.5 at a threshold; 1 without rejection (and for text), 0 without a
    /// grammar path.
    pub confidence: f32,
    /// Audio samples in the utterance (0 for text).
    pub samples: usize,
    /// The grammar search's n-best list, best first, one entry per distinct
    /// word string (empty without rejection, and for text).
    pub alternatives: Vec<Alternative>,
}

/// One hypothesis of the grammar search's n-best list.
#[derive(Debug, Clone, PartialEq)]
pub struct Alternative {
    /// Its words.
    pub words: String,
    /// Its path score (scaled log, larger is better).
    pub score: i32,
    /// Its worst word margin against the phone loop
    /// ([`Evidence::worst_word_margin`]).
    pub worst_word_margin: f64,
}

impl Hypothesis {
    /// A line of typed or simulated text as a hypothesis: its own words,
    /// confidence 1, not rejected.
    pub fn from_text(text: &str) -> Hypothesis {
        Hypothesis {
            text: text.to_string(),
            words: text.to_string(),
            rejected: false,
            score: 0,
            evidence: None,
            confidence: 1.0,
            samples: 0,
            alternatives: Vec::new(),
        }
    }
}

/// The two searches' results over one utterance, from which the rejection
/// measures are computed (the `sphinx` module's docs, "Rejection").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evidence {
    /// The grammar search's path score.
    pub grammar_score: i32,
    /// The phone loop's path score.
    pub garbage_score: i32,
    /// Frames (10 ms) in the utterance.
    pub frames: u32,
    /// Frames the phone loop labels as speech (a phone, not silence).
    pub speech_frames: u32,
    /// Of those, frames the grammar search labels as silence.
    pub hidden_frames: u32,
    /// The largest per-word margin: over one word's frames, how much better
    /// the phone loop's acoustic score is than the word's, per frame (words
    /// of at least 8 frames; 0 without any).
    pub worst_word_margin: f64,
    /// The smallest lattice posterior of a word of the grammar's best path
    /// (words of at least 8 frames; 1 without any): how sure the grammar
    /// search is of that word against the grammar's other words.
    pub min_word_posterior: f64,
    /// The n-best competitor's gap: (the best path's score − the score of
    /// the best n-best hypothesis that means another act) per frame
    /// (infinite when the n-best list has none). Small when the search
    /// hesitates between two sentences, e.g. "it's closed" / "it's blue".
    pub competitor_gap: f64,
}

impl Evidence {
    /// How much better the phone loop scored than the grammar, per frame.
    pub fn margin(&self) -> f64 {
        (f64::from(self.garbage_score) - f64::from(self.grammar_score))
            / f64::from(self.frames.max(1))
    }

    /// The fraction of the phone loop's speech that the grammar search
    /// explains as silence (0 when the phone loop heard no speech).
    pub fn hidden_speech(&self) -> f64 {
        f64::from(self.hidden_frames) / f64::from(self.speech_frames.max(1))
    }

    /// Whether `rejection` rejects this utterance.
    pub fn rejects(&self, rejection: &Rejection) -> bool {
        self.margin() > rejection.margin
            || self.hidden_speech() > rejection.hidden_speech
            || self.worst_word_margin > rejection.word_margin
            || self.min_word_posterior < rejection.word_posterior
            || self.competitor_gap < rejection.competitor_gap
    }

    /// The confidence (see [`Hypothesis::confidence`]).
    pub fn confidence(&self, rejection: &Rejection) -> f32 {
        let by_margin = 1.0 - self.margin() / (2.0 * rejection.margin);
        let by_hidden = 1.0 - self.hidden_speech() / (2.0 * rejection.hidden_speech);
        let by_word = 1.0 - self.worst_word_margin / (2.0 * rejection.word_margin);
        // 0.5 at the threshold, 1 at twice it (or with the test off).
        let by_ratio = |value: f64, threshold: f64| {
            if threshold > 0.0 {
                0.5 * value / threshold
            } else {
                1.0
            }
        };
        let by_posterior = by_ratio(self.min_word_posterior, rejection.word_posterior);
        let by_gap = by_ratio(self.competitor_gap, rejection.competitor_gap);
        by_margin
            .min(by_hidden)
            .min(by_word)
            .min(by_posterior)
            .min(by_gap)
            .clamp(0.0, 1.0) as f32
    }
}

/// The text backend as a [`Recognizer`]: a typed or simulated line is its
/// own hypothesis ([`Hypothesis::from_text`]); every line is one utterance.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TextRecognizer;

impl Recognizer for TextRecognizer {
    type Input = str;
    type Error = std::convert::Infallible;

    fn recognize(&mut self, line: &str) -> Result<Hypothesis, Self::Error> {
        Ok(Hypothesis::from_text(line))
    }
}
