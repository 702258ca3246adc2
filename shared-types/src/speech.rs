//! [`Utterance`] (service `sge/speech/utterance`): one recognized teacher
//! utterance and the scaffolding act it was parsed into (SGE-SPEC R9).
//!
//! The user header is a [`SampleHeader`](crate::SampleHeader) whose
//! `born_at_ns` is when the recognizer produced the result; `spoken_at_ns` is
//! when the teacher started speaking (R7.5: utterances carry their own time).
//!
//! # Examples
//!
//! ```
//! use sge_types::{FixedStr, ScaffoldAct, ScaffoldKind, Utterance};
//!
//! // "Look Leo, it's Blue" while pointing at the box.
//! let mut act = ScaffoldAct::new(ScaffoldKind::TaskLabel);
//! act.try_push_label(FixedStr::new("blue").unwrap()).unwrap();
//! act.point_target = FixedStr::new("puzzle_box").unwrap();
//!
//! let utterance = Utterance {
//!     spoken_at_ns: 12_000_000_000,
//!     confidence: 0.93,
//!     act,
//!     text: FixedStr::new("Look Leo, it's Blue").unwrap(),
//! };
//! assert_eq!(utterance.act.kind(), Ok(ScaffoldKind::TaskLabel));
//! assert_eq!(utterance.act.labels().len(), 1);
//! assert_eq!(utterance.act.labels()[0], "blue");
//!
//! // A kind byte from another process is checked, never trusted.
//! assert!(ScaffoldKind::try_from(200).is_err());
//! ```

use crate::wire_enum::wire_enum;
use crate::{CapacityExceeded, FixedStr, ZeroCopySend};

/// Capacity of [`ScaffoldAct::labels`].
pub const MAX_LABELS: usize = 4;

wire_enum! {
    /// What the teacher did (the `kind` byte of [`ScaffoldAct`]).
    pub enum ScaffoldKind, error UnknownScaffoldKind {
        /// The utterance matched no rule of the grammar (R9.1): the learner
        /// shows confusion. Only `Utterance::text` is meaningful.
        DidNotParse = 0,
        /// "Leo, try to press the button": `action` names the action,
        /// `point_target` the object if known.
        ActionSuggestion = 1,
        /// "Look Leo, it's Blue": `labels` (one or more, R9.3).
        TaskLabel = 2,
        /// "Leo, try to make it Blue": `labels[0]` names the task to test.
        TaskTest = 3,
        /// "Good Leo", "Good job", "Well done".
        PositiveFeedback = 4,
        /// "No", "Not quite".
        NegativeFeedback = 5,
        /// "Leo, let's make it Blue" (R9.3): `labels` name the goal of the
        /// next achieved change.
        PreLabel = 6,
        /// The teacher points at `point_target` (attention).
        Point = 7,
        /// A yes/no question, "Leo, is it Blue?": `labels[0]` is the label
        /// asked about; the robot answers with a nod or a shake.
        Query = 8,
    }
}

/// A parsed scaffolding act.
///
/// Layout (size 124, align 1): `kind` @0, `label_count` @1, `_pad` @2,
/// `action` @4, `labels` @36 (4 × 16 bytes), `point_target` @100.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
#[type_name("sge::ScaffoldAct")]
#[repr(C)]
pub struct ScaffoldAct {
    /// A [`ScaffoldKind`] wire value; read it with [`ScaffoldAct::kind`].
    pub kind: u8,
    /// Number of leading entries of `labels` in use (≤ 4; larger values are
    /// clamped by [`ScaffoldAct::labels`]).
    pub label_count: u8,
    /// Always 0; makes the padding explicit.
    pub _pad: [u8; 2],
    /// Action name (e.g. "Button-Press"), empty if the act names none.
    pub action: FixedStr<32>,
    /// Canonical lower-case labels (e.g. "blue", "open", "song").
    pub labels: [FixedStr<16>; MAX_LABELS],
    /// Name of the object pointed at or referred to, empty if none. May
    /// accompany any kind (e.g. a label given while pointing).
    pub point_target: FixedStr<24>,
}

impl ScaffoldAct {
    /// A `DidNotParse` act with every field empty.
    pub const EMPTY: Self = Self::new(ScaffoldKind::DidNotParse);

    /// An act of `kind` with no action, labels or target.
    pub const fn new(kind: ScaffoldKind) -> Self {
        Self {
            kind: kind.as_u8(),
            label_count: 0,
            _pad: [0; 2],
            action: FixedStr::EMPTY,
            labels: [FixedStr::EMPTY; MAX_LABELS],
            point_target: FixedStr::EMPTY,
        }
    }

    /// The kind, validated.
    ///
    /// # Errors
    /// [`UnknownScaffoldKind`] if `kind` is not a known value.
    pub fn kind(&self) -> Result<ScaffoldKind, UnknownScaffoldKind> {
        ScaffoldKind::try_from(self.kind)
    }

    /// The labels in use: the first `min(label_count, 4)` entries.
    pub fn labels(&self) -> &[FixedStr<16>] {
        let n = usize::from(self.label_count).min(MAX_LABELS);
        &self.labels[..n]
    }

    /// Appends a label.
    ///
    /// # Errors
    /// [`CapacityExceeded`] if the act already holds 4 labels.
    pub fn try_push_label(&mut self, label: FixedStr<16>) -> Result<(), CapacityExceeded> {
        let n = usize::from(self.label_count);
        if n >= MAX_LABELS {
            return Err(CapacityExceeded {
                capacity: MAX_LABELS,
            });
        }
        self.labels[n] = label;
        self.label_count += 1;
        Ok(())
    }
}

/// One recognized utterance.
///
/// Layout (size 264, align 8): `spoken_at_ns` @0, `confidence` @8, `act` @12,
/// `text` @136.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("sge::Utterance")]
#[repr(C)]
pub struct Utterance {
    /// `CLOCK_MONOTONIC` ns when the teacher started speaking (or typed the
    /// line, for the console teacher).
    pub spoken_at_ns: u64,
    /// Recognizer confidence in [0, 1]; 1.0 for typed or simulated text.
    pub confidence: f32,
    /// The scaffolding act parsed from `text`.
    pub act: ScaffoldAct,
    /// The recognized text as heard, at most 128 bytes (longer text is cut by
    /// the speech service at a character boundary).
    pub text: FixedStr<128>,
}

impl Utterance {
    /// An empty `DidNotParse` utterance at time 0.
    pub const EMPTY: Self = Self {
        spoken_at_ns: 0,
        confidence: 0.0,
        act: ScaffoldAct::EMPTY,
        text: FixedStr::EMPTY,
    };
}

const _: () = assert!(size_of::<ScaffoldAct>() == 124 && align_of::<ScaffoldAct>() == 1);
const _: () = assert!(size_of::<Utterance>() == 264 && align_of::<Utterance>() == 8);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaffold_kind_round_trips_and_rejects_unknown() {
        for &k in ScaffoldKind::ALL {
            assert_eq!(ScaffoldKind::try_from(u8::from(k)), Ok(k));
        }
        assert_eq!(ScaffoldKind::ALL.len(), 9);
        for b in 9..=255u8 {
            assert_eq!(ScaffoldKind::try_from(b), Err(UnknownScaffoldKind(b)));
        }
    }

    #[test]
    fn labels_are_bounded() {
        let mut act = ScaffoldAct::new(ScaffoldKind::TaskLabel);
        for l in ["open", "green", "blue", "song"] {
            act.try_push_label(FixedStr::new(l).unwrap()).unwrap();
        }
        assert_eq!(
            act.try_push_label(FixedStr::EMPTY),
            Err(CapacityExceeded { capacity: 4 })
        );
        act.label_count = 255;
        assert_eq!(act.labels().len(), 4);
        act.kind = 99;
        assert_eq!(act.kind(), Err(UnknownScaffoldKind(99)));
    }
}
