//! [`MocapFrame`] (service `sge/mocap/frame`): one motion-capture frame of up
//! to [`MAX_BODIES`] rigid bodies, as ingested from the Vicon Tracker UDP
//! object stream.
//!
//! The user header is a [`SampleHeader`](crate::SampleHeader) whose
//! `born_at_ns` is the arrival time of the UDP packet.
//!
//! # Examples
//!
//! ```
//! use sge_types::{FixedStr, MocapFrame, RigidBody};
//!
//! let mut frame = MocapFrame::new(1042);
//! let button = RigidBody::new(
//!     FixedStr::new("button").unwrap(),
//!     [120.0, -35.5, 80.0],      // mm
//!     [0.0, 0.0, 0.0, 1.0],      // x, y, z, w
//!     [0.0, 0.0, 0.0],           // rad
//! );
//! frame.try_push(button).unwrap();
//!
//! assert_eq!(frame.body_count, 1);
//! assert_eq!(frame.bodies().len(), 1);
//! assert_eq!(frame.bodies()[0].name, "button");
//! assert!(frame.bodies()[0].is_valid());
//!
//! // A count from another process is never trusted beyond the array.
//! frame.body_count = u32::MAX;
//! assert_eq!(frame.bodies().len(), sge_types::mocap::MAX_BODIES);
//! ```

use crate::{CapacityExceeded, FixedStr, ZeroCopySend};

/// Capacity of [`MocapFrame::bodies`].
pub const MAX_BODIES: usize = 32;

/// The pose of one tracked object.
///
/// Layout (size 112, align 8): `name` @0, `translation_mm` @24,
/// `rotation_quat` @48, `euler_xyz_rad` @80, `valid` @104, `_pad` @105.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sge::RigidBody")]
#[repr(C)]
pub struct RigidBody {
    /// Object name as configured in Vicon Tracker (at most 24 bytes).
    pub name: FixedStr<24>,
    /// Position in the world frame, millimetres, x, y, z.
    pub translation_mm: [f64; 3],
    /// Orientation as a unit quaternion, in the order x, y, z, w.
    pub rotation_quat: [f64; 4],
    /// The same orientation as Euler angles, XYZ order, radians (Vicon's
    /// native representation).
    pub euler_xyz_rad: [f64; 3],
    /// 1 if the object was tracked in this frame, 0 if occluded (the pose
    /// fields are then meaningless). Any other value: treat as 0.
    pub valid: u8,
    /// Always 0; makes the padding explicit.
    pub _pad: [u8; 7],
}

impl RigidBody {
    /// No name, zero translation, identity rotation, not valid.
    pub const EMPTY: Self = Self {
        name: FixedStr::EMPTY,
        translation_mm: [0.0; 3],
        rotation_quat: [0.0, 0.0, 0.0, 1.0],
        euler_xyz_rad: [0.0; 3],
        valid: 0,
        _pad: [0; 7],
    };

    /// A tracked (valid) body.
    pub const fn new(
        name: FixedStr<24>,
        translation_mm: [f64; 3],
        rotation_quat: [f64; 4],
        euler_xyz_rad: [f64; 3],
    ) -> Self {
        Self {
            name,
            translation_mm,
            rotation_quat,
            euler_xyz_rad,
            valid: 1,
            _pad: [0; 7],
        }
    }

    /// `true` if `valid == 1`.
    pub const fn is_valid(&self) -> bool {
        self.valid == 1
    }
}

impl Default for RigidBody {
    fn default() -> Self {
        Self::EMPTY
    }
}

/// One motion-capture frame.
///
/// Layout (size 3592, align 8): `frame_number` @0, `body_count` @4,
/// `bodies` @8 (32 × 112 bytes).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sge::MocapFrame")]
#[repr(C)]
pub struct MocapFrame {
    /// The frame number from the Vicon packet.
    pub frame_number: u32,
    /// Number of leading entries of `bodies` in use (≤ 32; larger values are
    /// clamped by [`MocapFrame::bodies`]).
    pub body_count: u32,
    /// The bodies; entries at and after `body_count` are unused.
    pub bodies: [RigidBody; MAX_BODIES],
}

impl MocapFrame {
    /// Frame 0 with no bodies.
    pub const EMPTY: Self = Self::new(0);

    /// A frame with no bodies.
    pub const fn new(frame_number: u32) -> Self {
        Self {
            frame_number,
            body_count: 0,
            bodies: [RigidBody::EMPTY; MAX_BODIES],
        }
    }

    /// The bodies in use: the first `min(body_count, 32)` entries.
    pub fn bodies(&self) -> &[RigidBody] {
        let n = (self.body_count as usize).min(MAX_BODIES);
        &self.bodies[..n]
    }

    /// Appends a body.
    ///
    /// # Errors
    /// [`CapacityExceeded`] if the frame already holds 32 bodies.
    pub fn try_push(&mut self, body: RigidBody) -> Result<(), CapacityExceeded> {
        let n = self.body_count as usize;
        if n >= MAX_BODIES {
            return Err(CapacityExceeded {
                capacity: MAX_BODIES,
            });
        }
        self.bodies[n] = body;
        self.body_count += 1;
        Ok(())
    }
}

impl Default for MocapFrame {
    fn default() -> Self {
        Self::EMPTY
    }
}

const _: () = assert!(size_of::<RigidBody>() == 112 && align_of::<RigidBody>() == 8);
const _: () = assert!(size_of::<MocapFrame>() == 3592 && align_of::<MocapFrame>() == 8);
