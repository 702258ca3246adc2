//! The robot's face and head behind one small trait, [`Face`]: show a
//! transparency cue (SGE-SPEC R8), and let time pass so that a held
//! expression returns to neutral.
//!
//! Expressions (surprise, concentration, happy, sad, the happy nod,
//! confusion) are held for their duration, then the face returns to neutral;
//! gestures and gaze changes (nod, shake, blink, look at …) are momentary.
//! [`SimFace`] is the simulated face: it counts every cue, logs it with
//! `tracing`, and tracks the held expression on the caller's clock.
//!
//! # Examples
//!
//! ```
//! use sge_hal::face::{CueRequest, Face, SimFace};
//! use sge_types::TransparencyCue;
//!
//! let ms = 1_000_000;
//! let mut face = SimFace::new(2_500);
//! face.show(&CueRequest { cue: TransparencyCue::Happy, target_object: None, hold_ms: 2_000 }, 0)
//!     .unwrap();
//! assert_eq!(face.expression(), Some(TransparencyCue::Happy));
//! face.poll(1_000 * ms);
//! assert_eq!(face.expression(), Some(TransparencyCue::Happy));
//! face.poll(2_000 * ms); // held for 2 s, then neutral
//! assert_eq!(face.expression(), None);
//!
//! // A gaze cue is momentary and does not replace the expression.
//! face.show(&CueRequest { cue: TransparencyCue::LookAtObject, target_object: Some("slider"), hold_ms: 0 }, 3_000 * ms)
//!     .unwrap();
//! assert_eq!(face.count(TransparencyCue::LookAtObject), 1);
//! assert_eq!(face.total(), 2);
//! ```

use sge_types::TransparencyCue;

/// One cue to render. Borrowed: the face copies what it keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CueRequest<'a> {
    /// Which cue.
    pub cue: TransparencyCue,
    /// The object to look at, for gaze cues.
    pub target_object: Option<&'a str>,
    /// How long to hold an expression, ms; 0 = the face's default.
    pub hold_ms: u32,
}

/// The face could not render a cue.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("face device error: {0}")]
pub struct FaceError(pub String);

/// `true` for the cues that are facial expressions, held then released.
pub fn is_expression(cue: TransparencyCue) -> bool {
    matches!(
        cue,
        TransparencyCue::NodHappy
            | TransparencyCue::Confusion
            | TransparencyCue::Surprise
            | TransparencyCue::Concentration
            | TransparencyCue::Happy
            | TransparencyCue::Sad
    )
}

/// A robot face (or a simulation of one) driven from a non-blocking loop.
pub trait Face {
    /// Renders `cue` at `now_ns`. An expression replaces the one held.
    ///
    /// # Errors
    /// [`FaceError`] if the device refuses.
    fn show(&mut self, cue: &CueRequest<'_>, now_ns: u64) -> Result<(), FaceError>;

    /// Lets time pass: a held expression whose time is up returns to
    /// neutral. Default: nothing to do.
    fn poll(&mut self, now_ns: u64) {
        let _ = now_ns;
    }

    /// Returns to the neutral face now (e.g. on shutdown). Default: nothing.
    ///
    /// # Errors
    /// [`FaceError`] if the device refuses.
    fn neutral(&mut self) -> Result<(), FaceError> {
        Ok(())
    }
}

/// The simulated face: counts and logs cues, holds expressions.
#[derive(Debug, Clone)]
pub struct SimFace {
    default_hold_ms: u32,
    counts: [u64; 16],
    held: Option<(TransparencyCue, u64)>,
}

impl SimFace {
    /// A face that holds expressions for `default_hold_ms` when a cue asks
    /// for the default (hold 0).
    pub fn new(default_hold_ms: u32) -> Self {
        Self {
            default_hold_ms,
            counts: [0; 16],
            held: None,
        }
    }

    /// The expression held now, if any.
    pub fn expression(&self) -> Option<TransparencyCue> {
        self.held.map(|(c, _)| c)
    }

    /// How many times `cue` was shown.
    pub fn count(&self, cue: TransparencyCue) -> u64 {
        self.counts
            .get(usize::from(cue.as_u8()))
            .copied()
            .unwrap_or(0)
    }

    /// How many cues were shown in all.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// `(cue, count)` of every cue shown at least once.
    pub fn counts(&self) -> impl Iterator<Item = (TransparencyCue, u64)> + '_ {
        TransparencyCue::ALL
            .iter()
            .map(|&c| (c, self.count(c)))
            .filter(|(_, n)| *n > 0)
    }
}

impl Face for SimFace {
    fn show(&mut self, cue: &CueRequest<'_>, now_ns: u64) -> Result<(), FaceError> {
        if let Some(n) = self.counts.get_mut(usize::from(cue.cue.as_u8())) {
            *n += 1;
        }
        if is_expression(cue.cue) {
            let hold = if cue.hold_ms == 0 {
                self.default_hold_ms
            } else {
                cue.hold_ms
            };
            self.held = Some((cue.cue, now_ns.saturating_add(u64::from(hold) * 1_000_000)));
            tracing::info!(cue = cue.cue.name(), hold_ms = hold, "face: expression");
        } else {
            tracing::info!(
                cue = cue.cue.name(),
                target = cue.target_object.unwrap_or(""),
                "face: gesture"
            );
        }
        Ok(())
    }

    fn poll(&mut self, now_ns: u64) {
        if let Some((cue, until)) = self.held {
            if now_ns >= until {
                self.held = None;
                tracing::debug!(cue = cue.name(), "face: back to neutral");
            }
        }
    }

    fn neutral(&mut self) -> Result<(), FaceError> {
        self.held = None;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_hold_applies_when_the_cue_asks_for_none() {
        let mut f = SimFace::new(3_000);
        let c = CueRequest {
            cue: TransparencyCue::Sad,
            target_object: None,
            hold_ms: 0,
        };
        f.show(&c, 0).unwrap();
        f.poll(2_999_999_999);
        assert_eq!(f.expression(), Some(TransparencyCue::Sad));
        f.poll(3_000_000_000);
        assert_eq!(f.expression(), None);
        assert!(!is_expression(TransparencyCue::Blink));
        assert_eq!(
            f.counts().collect::<Vec<_>>(),
            vec![(TransparencyCue::Sad, 1)]
        );
    }
}
