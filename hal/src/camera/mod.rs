//! # Examples
//!
//! ```
//! use sge_hal::camera::{
//!     BoxScene, FrameSource, LedColour, LedDetector, LedDetectorConfig, SyntheticBoxCamera,
//! };
//!
//! // A simulated camera looking at the puzzle box, 320 × 240 RGB8.
//! let mut camera = SyntheticBoxCamera::new(320, 240);
//! let format = camera.open()?;
//! let mut frame = vec![0u8; format.frame_len()]; // the caller owns the buffer
//! camera.set_light(Some(LedColour::Blue));
//! let info = camera.read(&mut frame)?;
//! assert_eq!(info.frame_number, 0);
//!
//! // The LED detector looks only at the configured region of the frame.
//! let scene = BoxScene::for_size(320, 240);
//! let detector = LedDetector::new(LedDetectorConfig::for_region(scene.led_region()))?;
//! let led = detector.detect(&frame, 320, 240, 320 * 3)?.expect("LED visible");
//! assert_eq!(led.colour, LedColour::Blue);
//! assert!(led.confidence > 0.7); // the disc covers ~π/4 of its square region
//! camera.close();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Cameras (ARCHITECTURE.md "hal/"): the [`FrameSource`] device trait, a
//! synthetic puzzle-box camera ([`SyntheticBoxCamera`], [`render_box_frame`])
//! and the LED colour detector ([`LedDetector`]). The V4L2 driver
//! (`v4l::V4lCamera`, cargo feature `v4l`) is the other [`FrameSource`]; it
//! converts YUYV or MJPEG to RGB8 with [`convert`] straight into the
//! caller's buffer. [`PixelFormat`] and [`parse_region`] are the capture
//! options the camera service and `sge camera probe` share.
//!
//! Frames are packed RGB8 (`V4L2_PIX_FMT_RGB24`, FourCC `RGB3`): 3 bytes per
//! pixel, R first, rows top to bottom, `stride` bytes from one row to the
//! next (`width × 3` for every source here). A source writes into a buffer
//! the caller provides — in the services that buffer is a slice loaned from
//! shared memory, so the frame is written where subscribers read it.

mod config;
pub mod convert;
mod detect;
mod render;
mod types;
#[cfg(feature = "v4l")]
pub mod v4l;

pub use config::{parse_region, PixelFormat};
pub use detect::{rgb_to_hsv, DetectError, HsvRange, LedDetection, LedDetector, LedDetectorConfig};
pub use render::{render_box_frame, render_scene, BoxScene, RenderError};
pub use types::{LedColour, Region};

use thiserror::Error;

/// Bytes per pixel of RGB8.
pub const BYTES_PER_PIXEL: usize = 3;

/// The pixel layout of a source's frames: packed RGB8, `stride = width × 3`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FrameFormat {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl FrameFormat {
    /// Bytes per row.
    pub fn stride(&self) -> usize {
        self.width as usize * BYTES_PER_PIXEL
    }

    /// Bytes per frame: `stride × height`.
    pub fn frame_len(&self) -> usize {
        self.stride() * self.height as usize
    }
}

/// What [`FrameSource::read`] produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FrameInfo {
    /// The source's frame counter (0 for the first frame after `open`).
    pub frame_number: u64,
    /// Bytes written to the buffer (`frame_len`).
    pub len: usize,
}

/// Why a source could not be opened.
#[derive(Debug, Error)]
pub enum FrameOpenError {
    /// A frame size of zero, or one whose byte length overflows.
    #[error("invalid frame size {width}×{height}: width and height must be at least 1")]
    BadSize {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
    /// The device could not be opened.
    #[error("cannot open camera device: {0}")]
    Device(String),
}

/// Why a frame could not be read.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum FrameReadError {
    /// `read` before `open`, or after `close`.
    #[error("camera is not open; call open() first")]
    NotOpen,
    /// The caller's buffer is smaller than a frame.
    #[error("frame buffer of {got} bytes is too small: a frame needs {needed}")]
    BufferTooSmall {
        /// `frame_len` of the format.
        needed: usize,
        /// Length of the buffer given.
        got: usize,
    },
    /// The device failed.
    #[error("camera read failed: {0}")]
    Device(String),
}

/// A camera: `open`, `read` frames into caller-provided buffers, `close`.
///
/// `read` writes exactly one frame of the opened [`FrameFormat`] into the
/// first `frame_len` bytes of `buf` (which may be longer). It must not
/// allocate a frame of its own: the buffer is where the pixels go.
pub trait FrameSource {
    /// Starts the device; returns the frame format.
    ///
    /// # Errors
    /// [`FrameOpenError`] if the device cannot start.
    fn open(&mut self) -> Result<FrameFormat, FrameOpenError>;

    /// Captures the next frame into `buf`.
    ///
    /// # Errors
    /// [`FrameReadError`]: not open, buffer too small, device failure.
    fn read(&mut self, buf: &mut [u8]) -> Result<FrameInfo, FrameReadError>;

    /// Stops the device. Reading after `close` fails with
    /// [`FrameReadError::NotOpen`]. The default does nothing.
    fn close(&mut self) {}
}

/// A simulated camera looking at the puzzle box: renders [`BoxScene`]
/// frames with the LED in the colour last set.
#[derive(Debug, Clone)]
pub struct SyntheticBoxCamera {
    scene: BoxScene,
    light: Option<LedColour>,
    open: bool,
    next_frame: u64,
}

impl SyntheticBoxCamera {
    /// A camera of `width × height` pixels with the default scene layout
    /// ([`BoxScene::for_size`]) and the LED off.
    pub fn new(width: u32, height: u32) -> Self {
        Self::with_scene(BoxScene::for_size(width, height))
    }

    /// A camera rendering `scene`.
    pub fn with_scene(scene: BoxScene) -> Self {
        Self {
            scene,
            light: None,
            open: false,
            next_frame: 0,
        }
    }

    /// The scene rendered.
    pub fn scene(&self) -> &BoxScene {
        &self.scene
    }

    /// Sets the LED colour of the next frames (`None` = off).
    pub fn set_light(&mut self, light: Option<LedColour>) {
        self.light = light;
    }
}

impl FrameSource for SyntheticBoxCamera {
    fn open(&mut self) -> Result<FrameFormat, FrameOpenError> {
        let (width, height) = (self.scene.width, self.scene.height);
        let format = FrameFormat { width, height };
        if width == 0
            || height == 0
            || (width as usize)
                .checked_mul(height as usize)
                .and_then(|p| p.checked_mul(BYTES_PER_PIXEL))
                .is_none()
        {
            return Err(FrameOpenError::BadSize { width, height });
        }
        self.open = true;
        self.next_frame = 0;
        Ok(format)
    }

    fn read(&mut self, buf: &mut [u8]) -> Result<FrameInfo, FrameReadError> {
        if !self.open {
            return Err(FrameReadError::NotOpen);
        }
        let needed = self.scene.frame_len();
        render_scene(&self.scene, self.light, buf).map_err(|_| FrameReadError::BufferTooSmall {
            needed,
            got: buf.len(),
        })?;
        let frame_number = self.next_frame;
        self.next_frame += 1;
        Ok(FrameInfo {
            frame_number,
            len: needed,
        })
    }

    fn close(&mut self) {
        self.open = false;
    }
}

#[cfg(test)]
mod tests;
