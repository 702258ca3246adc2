//! [`recognize_spoken`]: text spoken by espeak-ng, recognized on several
//! decoders in parallel — how the recognition and rejection rates are
//! measured.

use std::sync::{Mutex, PoisonError};

use super::{DecodeError, RecognizerInitError, SphinxModel, SphinxOptions, SphinxRecognizer};
use crate::speech::grammar::Grammar;
use crate::speech::recognizer::{Hypothesis, Recognizer};

/// Why [`recognize_spoken`] stopped.
#[derive(Debug, thiserror::Error)]
pub enum SpokenError {
    /// A recognizer could not be built.
    #[error(transparent)]
    Init(#[from] RecognizerInitError),
    /// espeak-ng or sox failed.
    #[error(transparent)]
    Synth(#[from] crate::speech::synth::SynthError),
    /// Decoding failed.
    #[error(transparent)]
    Decode(#[from] DecodeError),
}

/// Speaks every `(text, voice)` job with espeak-ng ([`crate::speech::synth::say`])
/// and recognizes it, on `threads` recognizers in parallel (one per thread,
/// at least one); the hypotheses come back in job order. For measuring
/// recognition and rejection rates (hal/tests/sphinx_rate.rs,
/// hal/examples/reject_tune.rs).
///
/// # Errors
/// The first [`SpokenError`] any thread met (the others then stop).
pub fn recognize_spoken(
    grammar: &Grammar,
    model: &SphinxModel,
    options: &SphinxOptions,
    jobs: &[(String, crate::speech::synth::Voice)],
    threads: usize,
) -> Result<Vec<Hypothesis>, SpokenError> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<Option<Hypothesis>>> = Mutex::new(vec![None; jobs.len()]);
    let failed: Mutex<Option<SpokenError>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| {
                let run = || -> Result<(), SpokenError> {
                    let mut rec = SphinxRecognizer::new(grammar, model, options)?;
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some((text, voice)) = jobs.get(i) else {
                            return Ok(());
                        };
                        let samples = crate::speech::synth::say(text, voice)?;
                        let h = rec.recognize(&samples)?;
                        out.lock().unwrap_or_else(PoisonError::into_inner)[i] = Some(h);
                    }
                };
                if let Err(e) = run() {
                    // The other threads take no further job.
                    next.store(jobs.len(), Ordering::Relaxed);
                    failed
                        .lock()
                        .unwrap_or_else(PoisonError::into_inner)
                        .get_or_insert(e);
                }
            });
        }
    });
    if let Some(e) = failed.into_inner().unwrap_or_else(PoisonError::into_inner) {
        return Err(e);
    }
    // No thread failed, so every job was decoded.
    out.into_inner()
        .unwrap_or_else(PoisonError::into_inner)
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or(SpokenError::Decode(DecodeError("a job was not decoded")))
}
