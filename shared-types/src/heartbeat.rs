//! [`Heartbeat`] (service `sge/core/heartbeat`): the core's liveness signal.
//!
//! The core publishes a heartbeat periodically; motor stops the robot when the
//! heartbeat stops arriving (the period and timeout are service configuration).
//!
//! # Examples
//!
//! ```
//! use sge_types::{services, Heartbeat};
//!
//! let beat = Heartbeat::new(5_000_000_000, 150);
//! assert_eq!(beat.sequence, 150);
//! assert_eq!(services::CORE_HEARTBEAT, "sge/core/heartbeat");
//! ```

use crate::ZeroCopySend;

/// One heartbeat of the core process.
///
/// Layout (size 16, align 8): `at_ns` @0, `sequence` @8.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
#[type_name("sge::Heartbeat")]
#[repr(C)]
pub struct Heartbeat {
    /// `CLOCK_MONOTONIC` ns when the heartbeat was emitted.
    pub at_ns: u64,
    /// Heartbeat counter since the core started, +1 per beat.
    pub sequence: u64,
}

impl Heartbeat {
    /// All fields zero.
    pub const EMPTY: Self = Self {
        at_ns: 0,
        sequence: 0,
    };

    /// A heartbeat emitted at `at_ns`.
    pub const fn new(at_ns: u64, sequence: u64) -> Self {
        Self { at_ns, sequence }
    }
}

const _: () = assert!(size_of::<Heartbeat>() == 16 && align_of::<Heartbeat>() == 8);
