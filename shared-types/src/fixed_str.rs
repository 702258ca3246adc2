//! Fixed-capacity, NUL-padded UTF-8 strings for names and labels on the wire.
//!
//! A [`FixedStr<N>`] is exactly `N` bytes (`char[N]` in C, alignment 1): the
//! UTF-8 text followed by NUL bytes up to the capacity. There is no length
//! field and no terminator is required: a string of exactly `N` bytes fills
//! the whole array. The text ends at the first NUL byte.
//!
//! Construction validates (length ≤ `N`, no NUL byte); reading validates again,
//! because the bytes of a sample may come from another process, another
//! language, or a crashed writer: [`FixedStr::try_as_str`] reports invalid
//! UTF-8, [`FixedStr::as_str`] returns the longest valid prefix and never
//! panics.
//!
//! # Examples
//!
//! ```
//! use sge_types::{FixedStr, FixedStrError};
//!
//! let name = FixedStr::<24>::new("puzzle_box").unwrap();
//! assert_eq!(name.as_str(), "puzzle_box");
//! assert_eq!(name.try_as_str(), Ok("puzzle_box"));
//! assert_eq!(name.len(), 10);
//!
//! // Exactly the capacity fits; one byte more does not.
//! assert!(FixedStr::<4>::new("blue").is_ok());
//! assert_eq!(
//!     FixedStr::<4>::new("green"),
//!     Err(FixedStrError::TooLong { len: 5, max: 4 })
//! );
//! assert_eq!(FixedStr::<8>::new("a\0b"), Err(FixedStrError::InteriorNul));
//!
//! // Usable in constants.
//! const BLUE: FixedStr<16> = match FixedStr::new("blue") {
//!     Ok(s) => s,
//!     Err(_) => panic!("label too long"),
//! };
//! assert_eq!(BLUE, "blue");
//! ```

use crate::ZeroCopySend;

/// A UTF-8 string of at most `N` bytes stored inline as `[u8; N]`, NUL-padded.
///
/// Layout: `bytes` at offset 0, size `N`, alignment 1 (`char[N]` in C). Every
/// `FixedStr<N>` has the type name `"sge::FixedStr"`; it is only ever a field
/// of a sample, and iceoryx2 compares size as well as name, so different `N`
/// never match by accident.
///
/// `Debug` is implemented by hand (it prints the text, not `N` bytes).
#[derive(Clone, Copy, PartialEq, Eq, Hash, ZeroCopySend)]
#[type_name("sge::FixedStr")]
#[repr(C)]
pub struct FixedStr<const N: usize> {
    /// UTF-8 text, then NUL bytes up to `N`. The text ends at the first NUL.
    pub bytes: [u8; N],
}

/// Why a `&str` cannot become a [`FixedStr<N>`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FixedStrError {
    /// The string has more than `max` bytes.
    TooLong {
        /// Length of the rejected string in bytes.
        len: usize,
        /// The capacity `N` of the target `FixedStr<N>`.
        max: usize,
    },
    /// The string contains a NUL byte, which would end it early on the wire.
    InteriorNul,
}

impl core::fmt::Display for FixedStrError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FixedStrError::TooLong { len, max } => write!(
                f,
                "string of {len} bytes does not fit in a fixed string of at most {max} bytes; \
                 shorten it"
            ),
            FixedStrError::InteriorNul => write!(
                f,
                "string contains a NUL byte, which terminates a fixed string on the wire; \
                 remove it"
            ),
        }
    }
}

impl core::error::Error for FixedStrError {}

impl<const N: usize> FixedStr<N> {
    /// The capacity in bytes.
    pub const CAPACITY: usize = N;

    /// The empty string (all bytes NUL).
    pub const EMPTY: Self = Self { bytes: [0; N] };

    /// Copies `s` into a new fixed string.
    ///
    /// # Errors
    /// [`FixedStrError::TooLong`] if `s` has more than `N` bytes,
    /// [`FixedStrError::InteriorNul`] if `s` contains a NUL byte.
    pub const fn new(s: &str) -> Result<Self, FixedStrError> {
        let src = s.as_bytes();
        if src.len() > N {
            return Err(FixedStrError::TooLong {
                len: src.len(),
                max: N,
            });
        }
        let mut bytes = [0u8; N];
        let mut i = 0;
        while i < src.len() {
            if src[i] == 0 {
                return Err(FixedStrError::InteriorNul);
            }
            bytes[i] = src[i];
            i += 1;
        }
        Ok(Self { bytes })
    }

    /// The content bytes: everything before the first NUL (all `N` if none).
    /// Not validated as UTF-8.
    pub fn as_bytes(&self) -> &[u8] {
        let end = self.bytes.iter().position(|&b| b == 0).unwrap_or(N);
        &self.bytes[..end]
    }

    /// Length of the content in bytes (see [`FixedStr::as_bytes`]).
    pub fn len(&self) -> usize {
        self.as_bytes().len()
    }

    /// `true` if the first byte is NUL.
    pub fn is_empty(&self) -> bool {
        self.as_bytes().is_empty()
    }

    /// The content as `&str`, validated.
    ///
    /// # Errors
    /// The UTF-8 error if the content is not valid UTF-8 (e.g. garbage written
    /// by another process).
    pub fn try_as_str(&self) -> Result<&str, core::str::Utf8Error> {
        core::str::from_utf8(self.as_bytes())
    }

    /// The content as `&str`, or its longest valid UTF-8 prefix if the content
    /// is not valid UTF-8. Never panics; use [`FixedStr::try_as_str`] to detect
    /// (and count) bad input.
    pub fn as_str(&self) -> &str {
        let content = self.as_bytes();
        match core::str::from_utf8(content) {
            Ok(s) => s,
            Err(e) => core::str::from_utf8(&content[..e.valid_up_to()]).unwrap_or_default(),
        }
    }
}

impl<const N: usize> Default for FixedStr<N> {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl<const N: usize> TryFrom<&str> for FixedStr<N> {
    type Error = FixedStrError;

    fn try_from(s: &str) -> Result<Self, FixedStrError> {
        Self::new(s)
    }
}

impl<const N: usize> PartialEq<str> for FixedStr<N> {
    fn eq(&self, other: &str) -> bool {
        self.as_bytes() == other.as_bytes()
    }
}

impl<const N: usize> PartialEq<&str> for FixedStr<N> {
    fn eq(&self, other: &&str) -> bool {
        self.as_bytes() == other.as_bytes()
    }
}

impl<const N: usize> core::fmt::Debug for FixedStr<N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self.try_as_str() {
            Ok(s) => core::fmt::Debug::fmt(s, f),
            Err(_) => f
                .debug_struct("FixedStr")
                .field("invalid_utf8", &self.as_bytes())
                .finish(),
        }
    }
}

impl<const N: usize> core::fmt::Display for FixedStr<N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

const _: () = assert!(size_of::<FixedStr<24>>() == 24 && align_of::<FixedStr<24>>() == 1);
const _: () = assert!(size_of::<FixedStr<16>>() == 16 && align_of::<FixedStr<16>>() == 1);
const _: () = assert!(size_of::<FixedStr<32>>() == 32 && align_of::<FixedStr<32>>() == 1);
const _: () = assert!(size_of::<FixedStr<128>>() == 128 && align_of::<FixedStr<128>>() == 1);

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::ToString;

    #[test]
    fn accepts_max_length_and_round_trips() {
        let s = FixedStr::<24>::new("abcdefghijklmnopqrstuvwx").unwrap();
        assert_eq!(s.len(), 24);
        assert_eq!(s.as_str(), "abcdefghijklmnopqrstuvwx");
        assert_eq!(s.try_as_str(), Ok("abcdefghijklmnopqrstuvwx"));
        let t = FixedStr::<24>::new("Button-Press").unwrap();
        assert_eq!(t.as_str(), "Button-Press");
        assert_eq!(&t.bytes[12..], &[0u8; 12]);
        assert_eq!(t, "Button-Press");
        assert_eq!(t.to_string(), "Button-Press");
    }

    #[test]
    fn rejects_too_long() {
        assert_eq!(
            FixedStr::<24>::new("abcdefghijklmnopqrstuvwxy"),
            Err(FixedStrError::TooLong { len: 25, max: 24 })
        );
        // Length is in bytes, not chars: "é" is 2 bytes.
        assert_eq!(
            FixedStr::<3>::new("éé"),
            Err(FixedStrError::TooLong { len: 4, max: 3 })
        );
        assert_eq!(FixedStr::<4>::new("éé").unwrap().as_str(), "éé");
    }

    #[test]
    fn rejects_nul() {
        assert_eq!(FixedStr::<8>::new("\0"), Err(FixedStrError::InteriorNul));
        assert_eq!(FixedStr::<8>::new("ab\0"), Err(FixedStrError::InteriorNul));
    }

    #[test]
    fn empty() {
        let e = FixedStr::<16>::new("").unwrap();
        assert!(e.is_empty());
        assert_eq!(e, FixedStr::<16>::EMPTY);
        assert_eq!(e, FixedStr::default());
        assert_eq!(e.as_str(), "");
        assert_eq!(FixedStr::<0>::new("").unwrap().as_str(), "");
    }

    #[test]
    fn garbage_from_another_process_never_panics() {
        // Invalid UTF-8 after a valid prefix.
        let mut g = FixedStr::<8>::new("ab").unwrap();
        g.bytes[2] = 0xff;
        g.bytes[3] = b'c';
        assert!(g.try_as_str().is_err());
        assert_eq!(g.as_str(), "ab");
        // Truncated multi-byte sequence filling the whole array.
        let t = FixedStr::<3> {
            bytes: [b'a', 0xc3, 0xa9],
        };
        assert_eq!(t.try_as_str(), Ok("aé"));
        let t = FixedStr::<2> {
            bytes: [b'a', 0xc3],
        };
        assert!(t.try_as_str().is_err());
        assert_eq!(t.as_str(), "a");
        // Every byte value in every position: no panic.
        for b in 0..=255u8 {
            let s = FixedStr::<2> { bytes: [b, b] };
            let _ = s.as_str();
            let _ = s.try_as_str();
            let _ = std::format!("{s:?} {s}");
        }
        // Bytes after the first NUL are ignored.
        let s = FixedStr::<4> {
            bytes: [b'o', 0, b'x', 0xff],
        };
        assert_eq!(s.try_as_str(), Ok("o"));
    }

    #[test]
    fn debug_prints_text() {
        let s = FixedStr::<16>::new("blue").unwrap();
        assert_eq!(std::format!("{s:?}"), "\"blue\"");
    }

    #[test]
    fn type_name() {
        assert_eq!(
            // SAFETY: reading the name has no preconditions.
            unsafe { <FixedStr<24> as ZeroCopySend>::type_name() },
            "sge::FixedStr"
        );
    }
}
