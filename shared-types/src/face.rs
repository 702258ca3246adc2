//! [`FaceCue`] (service `sge/face/cue`): a transparency cue the learner emits
//! for the face/head to render (SGE-SPEC R8, paper Table 1).
//!
//! The user header is a [`SampleHeader`](crate::SampleHeader).
//!
//! # Examples
//!
//! ```
//! use sge_types::{FaceCue, FixedStr, TransparencyCue};
//!
//! // R8: executing an action → look at the object acted on.
//! let cue = FaceCue::new(
//!     TransparencyCue::LookAtObject,
//!     FixedStr::new("slider").unwrap(),
//!     3_000,
//!     7_500_000_000,
//! );
//! assert_eq!(cue.cue(), Ok(TransparencyCue::LookAtObject));
//! assert!(TransparencyCue::try_from(16).is_err());
//! ```

use crate::wire_enum::wire_enum;
use crate::{FixedStr, ZeroCopySend};

wire_enum! {
    /// The kinds of transparency cue (the `cue` byte of [`FaceCue`]).
    pub enum TransparencyCue, error UnknownTransparencyCue {
        /// Look at `target_object` (human points at it, or acting on it).
        LookAtObject = 0,
        /// Gaze follows the human present in the workspace.
        GazeFollowHuman = 1,
        /// Look to the human after a suggested action.
        LookToHuman = 2,
        /// Glance to the human (more often during unconfident execution).
        GlanceToHuman = 3,
        /// Eye contact with the human: ready for input (action finished).
        EyeContact = 4,
        /// Nod (task done and "Good!"; "yes" to a question).
        Nod = 5,
        /// Shake ("no" to a question).
        Shake = 6,
        /// Subtle head nod with a happy expression (a label was heard).
        NodHappy = 7,
        /// Confusion gesture (did not parse, unknown object or label, label
        /// without point).
        Confusion = 8,
        /// Surprise: brows/ears up, mouth open (novel event, task created).
        Surprise = 9,
        /// Concentration: brows/ears down (Mastery starts a task).
        Concentration = 10,
        /// Happy: mouth open, ears up (attempt succeeded, positive feedback).
        Happy = 11,
        /// Sad: mouth closed, ears down (attempt failed, negative feedback).
        Sad = 12,
        /// Blink (intermittent).
        Blink = 13,
        /// Gaze shift (intermittent).
        GazeShift = 14,
        /// Body motion (intermittent).
        BodyMotion = 15,
    }
}

/// One transparency cue to render.
///
/// Layout (size 40, align 8): `emitted_at_ns` @0, `duration_ms` @8, `cue` @12,
/// `_pad` @13, `target_object` @16.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
#[type_name("sge::FaceCue")]
#[repr(C)]
pub struct FaceCue {
    /// `CLOCK_MONOTONIC` ns when the learner emitted the cue.
    pub emitted_at_ns: u64,
    /// How long to hold the cue, ms (facial expressions 2000–3000, then back
    /// to neutral); 0 = renderer default.
    pub duration_ms: u32,
    /// A [`TransparencyCue`] wire value; read it with [`FaceCue::cue`].
    pub cue: u8,
    /// Always 0; makes the padding explicit.
    pub _pad: [u8; 3],
    /// Object to look at, for gaze cues; empty otherwise.
    pub target_object: FixedStr<24>,
}

impl FaceCue {
    /// `LookAtObject`, no target, zero duration and time.
    pub const EMPTY: Self = Self::new(TransparencyCue::LookAtObject, FixedStr::EMPTY, 0, 0);

    /// A cue with the padding zeroed.
    pub const fn new(
        cue: TransparencyCue,
        target_object: FixedStr<24>,
        duration_ms: u32,
        emitted_at_ns: u64,
    ) -> Self {
        Self {
            emitted_at_ns,
            duration_ms,
            cue: cue.as_u8(),
            _pad: [0; 3],
            target_object,
        }
    }

    /// The cue kind, validated.
    ///
    /// # Errors
    /// [`UnknownTransparencyCue`] if `cue` is not a known value.
    pub fn cue(&self) -> Result<TransparencyCue, UnknownTransparencyCue> {
        TransparencyCue::try_from(self.cue)
    }
}

const _: () = assert!(size_of::<FaceCue>() == 40 && align_of::<FaceCue>() == 8);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cue_round_trips_and_rejects_unknown() {
        assert_eq!(TransparencyCue::ALL.len(), 16);
        for &c in TransparencyCue::ALL {
            assert_eq!(TransparencyCue::try_from(c.as_u8()), Ok(c));
        }
        for b in 16..=255u8 {
            assert_eq!(TransparencyCue::try_from(b), Err(UnknownTransparencyCue(b)));
        }
    }
}
