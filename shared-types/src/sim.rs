//! Wire types of the simulator and tooling topics: [`SoundLevel`] (service
//! `sge/sim/sound`, world → core) and [`TextLine`] (service
//! `sge/speech/text`, teacher and tools → speech).
//!
//! The simulator also uses `sge/sim/actuation` ([`MotorCommand`](crate::MotorCommand),
//! motor → world), `sge/sim/actuation_done` ([`MotorStatus`](crate::MotorStatus),
//! world → motor) and `sge/sim/camera_raw` (`[u8]` +
//! [`CameraFrameHeader`](crate::CameraFrameHeader), world → camera), whose
//! types are the ones of the real topics. All user headers are
//! [`SampleHeader`](crate::SampleHeader)s except the camera's.
//!
//! # Examples
//!
//! ```
//! use sge_types::{services, FixedStr, SoundLevel, TextLine};
//!
//! // The box plays its song: loud.
//! let sound = SoundLevel::new(-20.0, true, 4_000_000_000);
//! assert!(sound.is_playing());
//! assert_eq!(sound._pad, [0; 3]);
//!
//! // A teacher speaks one line of text.
//! let line = TextLine::new(FixedStr::new("Look Leo, it's Blue").unwrap(), 5_000_000_000);
//! assert_eq!(line.text.as_str(), "Look Leo, it's Blue");
//! assert_eq!(services::SIM_SOUND, "sge/sim/sound");
//! assert_eq!(services::SPEECH_TEXT, "sge/speech/text");
//! ```

use crate::{FixedStr, ZeroCopySend};

/// The sound level at the robot's microphone, as the simulator computes it.
///
/// Layout (size 16, align 8): `level_db` @0, `playing` @4, `_pad` @5,
/// `at_ns` @8.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("sge::SoundLevel")]
#[repr(C)]
pub struct SoundLevel {
    /// Sound level in dB (full scale, ≤ 0): about −20 while the box plays a
    /// song, about −90 in silence.
    pub level_db: f32,
    /// 1 = the simulator is playing a sound, 0 = silent (a flag, not `bool`).
    pub playing: u8,
    /// Always 0; makes the padding explicit.
    pub _pad: [u8; 3],
    /// `CLOCK_MONOTONIC` ns when the level was measured.
    pub at_ns: u64,
}

impl SoundLevel {
    /// 0 dB, silent, time 0.
    pub const EMPTY: Self = Self::new(0.0, false, 0);

    /// A level with the padding zeroed.
    pub const fn new(level_db: f32, playing: bool, at_ns: u64) -> Self {
        Self {
            level_db,
            playing: playing as u8,
            _pad: [0; 3],
            at_ns,
        }
    }

    /// `true` if `playing` is 1 (any other value than 0 or 1 is treated as
    /// not playing: flags are exactly 1 or 0 on the wire).
    pub const fn is_playing(&self) -> bool {
        self.playing == 1
    }
}

/// One line of text "spoken" to the robot (a simulated or console teacher);
/// the speech service parses it like a recognizer result.
///
/// Layout (size 136, align 8): `text` @0, `spoken_at_ns` @128.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
#[type_name("sge::TextLine")]
#[repr(C)]
pub struct TextLine {
    /// The text, cut at 128 bytes on a character boundary by the writer.
    pub text: FixedStr<128>,
    /// `CLOCK_MONOTONIC` ns when the line was spoken (typed).
    pub spoken_at_ns: u64,
}

impl TextLine {
    /// Empty text, time 0.
    pub const EMPTY: Self = Self::new(FixedStr::EMPTY, 0);

    /// A line spoken at `spoken_at_ns`.
    pub const fn new(text: FixedStr<128>, spoken_at_ns: u64) -> Self {
        Self { text, spoken_at_ns }
    }
}

const _: () = assert!(size_of::<SoundLevel>() == 16 && align_of::<SoundLevel>() == 8);
const _: () = assert!(size_of::<TextLine>() == 136 && align_of::<TextLine>() == 8);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn playing_flag_is_exactly_one() {
        assert!(SoundLevel::new(-20.0, true, 1).is_playing());
        assert!(!SoundLevel::new(-90.0, false, 1).is_playing());
        let garbage = SoundLevel {
            playing: 7,
            ..SoundLevel::EMPTY
        };
        assert!(!garbage.is_playing());
    }
}
