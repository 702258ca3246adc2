//! `wire_enum!`: a `#[repr(u8)]` enum for a `u8` field of a sample.
//!
//! Samples never store these enums directly: a byte from another process may
//! hold any value, and an out-of-range enum is undefined behaviour. Fields are
//! `u8`; the enum is the typed view, reached with `TryFrom<u8>` (an unknown
//! value is an `Err` carrying the byte, never a panic) and left with
//! `u8::from` / `as_u8()`.

/// Defines a `#[repr(u8)]` enum plus its `TryFrom<u8>` error type.
macro_rules! wire_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident, error $err:ident {
            $(
                $(#[$vmeta:meta])*
                $variant:ident = $value:literal,
            )+
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u8)]
        pub enum $name {
            $(
                $(#[$vmeta])*
                $variant = $value,
            )+
        }

        impl $name {
            /// Every variant, in ascending order of wire value.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The wire value.
            pub const fn as_u8(self) -> u8 {
                self as u8
            }

            /// The variant's name, as written in `docs/topics.md`.
            pub const fn name(self) -> &'static str {
                match self {
                    $($name::$variant => stringify!($variant),)+
                }
            }
        }

        impl From<$name> for u8 {
            fn from(value: $name) -> u8 {
                value as u8
            }
        }

        impl TryFrom<u8> for $name {
            type Error = $err;

            fn try_from(value: u8) -> Result<Self, $err> {
                match value {
                    $($value => Ok($name::$variant),)+
                    _ => Err($err(value)),
                }
            }
        }

        #[doc = concat!(
            "A `u8` that is not a valid [`", stringify!($name),
            "`]: the rejected byte (e.g. garbage or a newer peer's value)."
        )]
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub struct $err(pub u8);

        impl core::fmt::Display for $err {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                write!(
                    f,
                    concat!("unknown ", stringify!($name), " value {} (see docs/topics.md)"),
                    self.0
                )
            }
        }

        impl core::error::Error for $err {}
    };
}

pub(crate) use wire_enum;
