//! The camera topics.
//!
//! - `sge/camera/frame`: payload is a dynamic `[u8]` slice (pixels, loaned from
//!   shared memory and written in place); its user header is
//!   [`CameraFrameHeader`] (instead of a bare `SampleHeader`, which it embeds),
//!   describing the pixels. The payload holds `stride × height` bytes.
//! - `sge/camera/detections`: payload [`CameraDetections`], user header
//!   [`SampleHeader`] with `born_at_ns` copied from the frame the detections
//!   were computed from.
//!
//! # Examples
//!
//! ```
//! use sge_types::{CameraDetections, CameraFrameHeader, Detection, FixedStr, SampleHeader};
//! use sge_types::camera::PIXEL_FORMAT_RGB3;
//!
//! let header = CameraFrameHeader {
//!     header: SampleHeader::new(3, 1_000, 1_500, 0),
//!     width: 640,
//!     height: 480,
//!     stride: 640 * 3,
//!     pixel_format: PIXEL_FORMAT_RGB3,
//!     frame_number: 3,
//! };
//! assert_eq!(header.frame_len(), 640 * 480 * 3);
//!
//! let mut detections = CameraDetections::new(header.frame_number);
//! detections
//!     .try_push(Detection {
//!         label: FixedStr::new("led").unwrap(),
//!         class_value: FixedStr::new("blue").unwrap(),
//!         confidence: 0.8,
//!         bbox: [300, 200, 24, 24],
//!         position_mm: [f32::NAN; 3], // position not known
//!     })
//!     .unwrap();
//! assert_eq!(detections.detections().len(), 1);
//! assert!(!detections.detections()[0].has_position());
//! ```

use crate::{CapacityExceeded, FixedStr, SampleHeader, ZeroCopySend};

/// Capacity of [`CameraDetections::detections`].
pub const MAX_DETECTIONS: usize = 16;

/// A V4L2-style FourCC: `a | b << 8 | c << 16 | d << 24`.
pub const fn fourcc(code: [u8; 4]) -> u32 {
    u32::from_le_bytes(code)
}

/// Packed 24-bit RGB, 8 bits per channel, R first (`V4L2_PIX_FMT_RGB24`,
/// FourCC "RGB3", value 0x33424752).
pub const PIXEL_FORMAT_RGB3: u32 = fourcc(*b"RGB3");

/// The user header of `sge/camera/frame`: timing plus the pixel layout of the
/// `[u8]` payload.
///
/// Layout (size 56, align 8): `header` @0, `width` @32, `height` @36,
/// `stride` @40, `pixel_format` @44, `frame_number` @48.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
#[type_name("sge::CameraFrameHeader")]
#[repr(C)]
pub struct CameraFrameHeader {
    /// Sequence and timing; `born_at_ns` is the capture time of the frame.
    pub header: SampleHeader,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels (rows).
    pub height: u32,
    /// Bytes from the start of one row to the next (≥ `width × 3` for RGB3).
    pub stride: u32,
    /// Pixel format as a FourCC; [`PIXEL_FORMAT_RGB3`] is the only one
    /// defined so far.
    pub pixel_format: u32,
    /// Camera frame counter.
    pub frame_number: u64,
}

impl CameraFrameHeader {
    /// All fields zero.
    pub const EMPTY: Self = Self {
        header: SampleHeader::EMPTY,
        width: 0,
        height: 0,
        stride: 0,
        pixel_format: 0,
        frame_number: 0,
    };

    /// The payload length the header describes, `stride × height` bytes
    /// (computed in `u64`: no overflow for any header values).
    pub const fn frame_len(&self) -> u64 {
        self.stride as u64 * self.height as u64
    }
}

/// One object detected in a camera frame.
///
/// Layout (size 64, align 4): `label` @0, `class_value` @16, `confidence` @32,
/// `bbox` @36, `position_mm` @52.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sge::Detection")]
#[repr(C)]
pub struct Detection {
    /// What was detected (e.g. "led", "hand").
    pub label: FixedStr<16>,
    /// The detected class value (e.g. "blue" for an LED's colour).
    pub class_value: FixedStr<16>,
    /// Detector confidence in [0, 1].
    pub confidence: f32,
    /// Bounding box in pixels: x, y (top-left), width, height.
    pub bbox: [u32; 4],
    /// Position in the world frame, millimetres, x, y, z, if known; all three
    /// NaN otherwise.
    pub position_mm: [f32; 3],
}

impl Detection {
    /// No label, zero confidence and box, unknown (NaN) position.
    pub const EMPTY: Self = Self {
        label: FixedStr::EMPTY,
        class_value: FixedStr::EMPTY,
        confidence: 0.0,
        bbox: [0; 4],
        position_mm: [f32::NAN; 3],
    };

    /// `true` if all three coordinates of `position_mm` are finite.
    pub fn has_position(&self) -> bool {
        self.position_mm.iter().all(|c| c.is_finite())
    }
}

impl Default for Detection {
    fn default() -> Self {
        Self::EMPTY
    }
}

/// The detections of one camera frame.
///
/// Layout (size 1040, align 8): `frame_number` @0, `count` @8, `_pad` @12,
/// `detections` @16 (16 × 64 bytes).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sge::CameraDetections")]
#[repr(C)]
pub struct CameraDetections {
    /// `frame_number` of the [`CameraFrameHeader`] of the source frame.
    pub frame_number: u64,
    /// Number of leading entries of `detections` in use (≤ 16; larger values
    /// are clamped by [`CameraDetections::detections`]).
    pub count: u32,
    /// Always 0; makes the padding explicit.
    pub _pad: u32,
    /// The detections; entries at and after `count` are unused.
    pub detections: [Detection; MAX_DETECTIONS],
}

impl CameraDetections {
    /// Frame 0, no detections.
    pub const EMPTY: Self = Self::new(0);

    /// No detections for frame `frame_number`.
    pub const fn new(frame_number: u64) -> Self {
        Self {
            frame_number,
            count: 0,
            _pad: 0,
            detections: [Detection::EMPTY; MAX_DETECTIONS],
        }
    }

    /// The detections in use: the first `min(count, 16)` entries.
    pub fn detections(&self) -> &[Detection] {
        let n = (self.count as usize).min(MAX_DETECTIONS);
        &self.detections[..n]
    }

    /// Appends a detection.
    ///
    /// # Errors
    /// [`CapacityExceeded`] if 16 detections are already held.
    pub fn try_push(&mut self, detection: Detection) -> Result<(), CapacityExceeded> {
        let n = self.count as usize;
        if n >= MAX_DETECTIONS {
            return Err(CapacityExceeded {
                capacity: MAX_DETECTIONS,
            });
        }
        self.detections[n] = detection;
        self.count += 1;
        Ok(())
    }
}

impl Default for CameraDetections {
    fn default() -> Self {
        Self::EMPTY
    }
}

const _: () = assert!(size_of::<CameraFrameHeader>() == 56 && align_of::<CameraFrameHeader>() == 8);
const _: () = assert!(size_of::<Detection>() == 64 && align_of::<Detection>() == 4);
const _: () = assert!(size_of::<CameraDetections>() == 1040 && align_of::<CameraDetections>() == 8);
const _: () = assert!(PIXEL_FORMAT_RGB3 == 0x3342_4752);
