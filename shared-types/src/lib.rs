//! Wire types of the SGE runtime: the fixed-size `#[repr(C)]` samples every
//! process exchanges over iceoryx2 shared memory, their service names, and
//! compile-time layout asserts. No logic beyond small constructors and
//! accessors, no I/O, no allocation (`no_std`).
//!
//! Every type has an explicit `#[type_name("sge::…")]`, fixed-size fields
//! only, explicit `_pad` fields (no implicit padding anywhere, so C, C++ and
//! Python clients can mirror each struct field by field), and bounded arrays
//! with a count field. Enumerations travel as `u8` fields and are read back
//! with `TryFrom<u8>`, which returns an error for unknown values: a sample from
//! another process may carry anything. The layouts are documented, with
//! offsets, in `docs/topics.md`; tests keep that document and the code equal.
//!
//! The derive and trait re-exported here are the very items
//! `iceoryx2::prelude` re-exports, so these types work directly with
//! `iceoryx2` publishers and subscribers.
//!
//! | service | payload | user header |
//! |---|---|---|
//! | `sge/mocap/frame` | [`MocapFrame`] | [`SampleHeader`] |
//! | `sge/speech/utterance` | [`Utterance`] | [`SampleHeader`] |
//! | `sge/camera/frame` | `[u8]` (pixels) | [`CameraFrameHeader`] |
//! | `sge/camera/detections` | [`CameraDetections`] | [`SampleHeader`] |
//! | `sge/belief/state` | [`BeliefState`] | [`SampleHeader`] |
//! | `sge/motor/command` | [`MotorCommand`] | [`SampleHeader`] |
//! | `sge/motor/status` | [`MotorStatus`] | [`SampleHeader`] |
//! | `sge/face/cue` | [`FaceCue`] | [`SampleHeader`] |
//! | `sge/learner/event` | [`LearnerEvent`] | [`SampleHeader`] |
//! | `sge/core/heartbeat` | [`Heartbeat`] | [`SampleHeader`] |
//! | `sge/sim/actuation` | [`MotorCommand`] | [`SampleHeader`] |
//! | `sge/sim/actuation_done` | [`MotorStatus`] | [`SampleHeader`] |
//! | `sge/sim/camera_raw` | `[u8]` (pixels) | [`CameraFrameHeader`] |
//! | `sge/sim/sound` | [`SoundLevel`] | [`SampleHeader`] |
//! | `sge/speech/text` | [`TextLine`] | [`SampleHeader`] |
//! | `sge/core/step` | [`CoreStep`] | [`SampleHeader`] |
//! | `sge/core/task` | [`TaskSummary`] | [`SampleHeader`] |
//!
//! # Examples
//!
//! ```
//! use sge_types::{services, FixedStr, MocapFrame, RigidBody, SampleHeader, ZeroCopySend};
//!
//! // A motion-capture frame with one tracked body.
//! let mut frame = MocapFrame::new(17);
//! frame
//!     .try_push(RigidBody::new(
//!         FixedStr::new("puzzle_box").unwrap(),
//!         [250.0, 0.0, 730.0],
//!         [0.0, 0.0, 0.0, 1.0],
//!         [0.0, 0.0, 0.0],
//!     ))
//!     .unwrap();
//! let header = SampleHeader::new(17, 1_000_000, 1_020_000, 1);
//!
//! assert_eq!(frame.bodies().len(), 1);
//! assert_eq!(frame.bodies()[0].name.as_str(), "puzzle_box");
//! assert_eq!(header.sequence, 17);
//! assert_eq!(unsafe { <MocapFrame as ZeroCopySend>::type_name() }, "sge::MocapFrame");
//! assert_eq!(services::MOCAP_FRAME, "sge/mocap/frame");
//! ```
//!
//! With iceoryx2 (in a crate that depends on `iceoryx2`), the types are
//! payloads and user headers as they are:
//!
//! ```
//! use iceoryx2::prelude::*;
//! use sge_types::{services, MocapFrame, SampleHeader};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let config = iceoryx2::testing::generate_isolated_config();
//! let node = NodeBuilder::new()
//!     .name(&"sge-vicon".try_into()?)
//!     .config(&config)
//!     .create::<ipc::Service>()?;
//! let service = node
//!     .service_builder(&services::MOCAP_FRAME.try_into()?)
//!     .publish_subscribe::<MocapFrame>()
//!     .user_header::<SampleHeader>()
//!     .open_or_create()?;
//! let details = service.static_config().message_type_details();
//! assert_eq!(details.payload.type_name().to_string(), "sge::MocapFrame");
//! assert_eq!(details.user_header.type_name().to_string(), "sge::SampleHeader");
//! # drop(service);
//! # drop(node);
//! # let prefix = config.global.prefix.to_string();
//! # for e in std::fs::read_dir("/dev/shm").into_iter().flatten().flatten() {
//! #     if e.file_name().to_string_lossy().starts_with(&prefix) {
//! #         let _ = std::fs::remove_file(e.path());
//! #     }
//! # }
//! # Ok(())
//! # }
//! ```
#![no_std]
#![deny(missing_docs)]
// No unsafe code in the library; its tests call `ZeroCopySend::type_name`.
#![cfg_attr(not(test), forbid(unsafe_code))]

#[cfg(test)]
extern crate std;

mod wire_enum;

pub mod belief;
pub mod camera;
pub mod face;
pub mod fixed_str;
pub mod header;
pub mod heartbeat;
pub mod learner;
pub mod mocap;
pub mod motor;
pub mod services;
pub mod sim;
pub mod speech;
pub mod trace;

#[cfg(test)]
mod tests;

/// Derive macro for [`ZeroCopySend`] (the one `iceoryx2::prelude` exports);
/// requires `#[repr(C)]`, takes `#[type_name("sge::X")]`.
pub use iceoryx2_bb_derive_macros::ZeroCopySend;
/// Marker trait for types that can cross process boundaries in shared memory
/// (the one `iceoryx2::prelude` exports).
pub use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

pub use belief::{BeliefSnapshot, BeliefState, PerceptValue};
pub use camera::{CameraDetections, CameraFrameHeader, Detection};
pub use face::{FaceCue, TransparencyCue, UnknownTransparencyCue};
pub use fixed_str::{FixedStr, FixedStrError};
pub use header::SampleHeader;
pub use heartbeat::Heartbeat;
pub use learner::{
    LearnerBehavior, LearnerEvent, LearnerEventKind, UnknownLearnerBehavior,
    UnknownLearnerEventKind,
};
pub use mocap::{MocapFrame, RigidBody};
pub use motor::{
    MotorCommand, MotorState, MotorStatus, RejectReason, UnknownMotorState, UnknownRejectReason,
};
pub use sim::{SoundLevel, TextLine};
pub use speech::{ScaffoldAct, ScaffoldKind, UnknownScaffoldKind, Utterance};
pub use trace::{ConsumedInput, CoreStep, TaskSummary};

/// A bounded array of a sample is full: the `try_push` that returned this
/// changed nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CapacityExceeded {
    /// The array's capacity.
    pub capacity: usize,
}

impl core::fmt::Display for CapacityExceeded {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "bounded array is full ({} entries); drop entries or send another sample",
            self.capacity
        )
    }
}

impl core::error::Error for CapacityExceeded {}
