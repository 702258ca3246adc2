//! V4L2 capture (cargo feature `v4l`): a [`FrameSource`] over the `v4l`
//! crate's memory-mapped streaming I/O, converting YUYV or MJPEG into the
//! caller's RGB8 buffer (in the service: the slice loaned from
//! `sge/camera/frame`, so the conversion is the capture's one write into
//! shared memory).
//!
//! # Examples
//!
//! ```no_run
//! use sge_hal::camera::v4l::V4lCamera;
//! use sge_hal::camera::{FrameSource, PixelFormat};
//!
//! let mut cam = V4lCamera::new("/dev/video0", 640, 480, PixelFormat::Yuyv);
//! let format = cam.open()?; // the size the driver agreed to
//! let mut frame = vec![0u8; format.frame_len()];
//! cam.read(&mut frame)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::{Path, PathBuf};

use super::convert::{mjpeg_to_rgb, yuyv_to_rgb, MjpegScratch};
use super::{FrameFormat, FrameInfo, FrameOpenError, FrameReadError, FrameSource, PixelFormat};
use v4l::buffer::Type;
use v4l::io::traits::CaptureStream;
use v4l::prelude::{Device, MmapStream};
use v4l::video::Capture;
use v4l::FourCC;

/// Frames the driver is asked to queue.
pub const BUFFER_COUNT: u32 = 4;

impl PixelFormat {
    /// The V4L2 FourCC.
    pub fn fourcc(self) -> FourCC {
        match self {
            PixelFormat::Yuyv => FourCC::new(b"YUYV"),
            PixelFormat::Mjpeg => FourCC::new(b"MJPG"),
        }
    }
}

/// One format a device offers, with its discrete frame sizes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeviceFormat {
    /// FourCC text (`YUYV`, `MJPG`, …).
    pub fourcc: String,
    /// The driver's description.
    pub description: String,
    /// Discrete sizes (width, height); stepwise ranges are listed by their
    /// smallest and largest size.
    pub sizes: Vec<(u32, u32)>,
}

/// What a device says about itself.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeviceInfo {
    /// The device path.
    pub path: PathBuf,
    /// Card name.
    pub card: String,
    /// Driver name.
    pub driver: String,
    /// Capture formats.
    pub formats: Vec<DeviceFormat>,
}

/// Lists a device's capture formats and sizes.
///
/// # Errors
/// A message naming the device and what failed.
pub fn probe(path: &Path) -> Result<DeviceInfo, String> {
    let dev = Device::with_path(path).map_err(|e| {
        format!(
            "cannot open {}: {e} (is it a camera? permissions: group video)",
            path.display()
        )
    })?;
    let caps = dev
        .query_caps()
        .map_err(|e| format!("{}: VIDIOC_QUERYCAP failed: {e}", path.display()))?;
    let mut formats = Vec::new();
    for f in dev
        .enum_formats()
        .map_err(|e| format!("{}: cannot list formats: {e}", path.display()))?
    {
        let mut sizes = Vec::new();
        if let Ok(fs) = dev.enum_framesizes(f.fourcc) {
            for s in fs {
                for d in s.size.to_discrete() {
                    sizes.push((d.width, d.height));
                }
            }
        }
        formats.push(DeviceFormat {
            fourcc: f.fourcc.str().unwrap_or("????").to_string(),
            description: f.description.clone(),
            sizes,
        });
    }
    Ok(DeviceInfo {
        path: path.to_path_buf(),
        card: caps.card,
        driver: caps.driver,
        formats,
    })
}

/// A V4L2 camera delivering RGB8 frames.
pub struct V4lCamera {
    path: PathBuf,
    width: u32,
    height: u32,
    pixel_format: PixelFormat,
    device: Option<Device>,
    stream: Option<MmapStream<'static>>,
    src_stride: usize,
    next_frame: u64,
    scratch: MjpegScratch,
}

impl std::fmt::Debug for V4lCamera {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("V4lCamera")
            .field("path", &self.path)
            .field("width", &self.width)
            .field("height", &self.height)
            .field("pixel_format", &self.pixel_format)
            .field("open", &self.stream.is_some())
            .finish()
    }
}

impl V4lCamera {
    /// A camera on `path` asking for `width × height` in `pixel_format`
    /// (the driver may pick the nearest size; [`FrameSource::open`] returns
    /// what it agreed to).
    pub fn new(
        path: impl Into<PathBuf>,
        width: u32,
        height: u32,
        pixel_format: PixelFormat,
    ) -> Self {
        Self {
            path: path.into(),
            width,
            height,
            pixel_format,
            device: None,
            stream: None,
            src_stride: 0,
            next_frame: 0,
            scratch: MjpegScratch::default(),
        }
    }
}

impl FrameSource for V4lCamera {
    fn open(&mut self) -> Result<FrameFormat, FrameOpenError> {
        let p = self.path.display().to_string();
        let dev = Device::with_path(&self.path).map_err(|e| {
            FrameOpenError::Device(format!(
                "{p}: {e} (list cameras with `ls /dev/video*`; permissions: group video)"
            ))
        })?;
        let mut fmt = dev
            .format()
            .map_err(|e| FrameOpenError::Device(format!("{p}: cannot read the format: {e}")))?;
        fmt.width = self.width;
        fmt.height = self.height;
        fmt.fourcc = self.pixel_format.fourcc();
        let fmt = dev
            .set_format(&fmt)
            .map_err(|e| FrameOpenError::Device(format!("{p}: cannot set the format: {e}")))?;
        if fmt.fourcc != self.pixel_format.fourcc() {
            return Err(FrameOpenError::Device(format!(
                "{p}: the device does not offer {} (it chose {}); see `sge camera probe --device {p}`",
                self.pixel_format.fourcc(),
                fmt.fourcc
            )));
        }
        if fmt.width == 0 || fmt.height == 0 {
            return Err(FrameOpenError::BadSize {
                width: fmt.width,
                height: fmt.height,
            });
        }
        let mut stream = MmapStream::with_buffers(&dev, Type::VideoCapture, BUFFER_COUNT)
            .map_err(|e| FrameOpenError::Device(format!("{p}: cannot map buffers: {e}")))?;
        stream.set_timeout(std::time::Duration::from_secs(2));
        self.width = fmt.width;
        self.height = fmt.height;
        self.src_stride = fmt.stride as usize;
        self.device = Some(dev);
        self.stream = Some(stream);
        self.next_frame = 0;
        tracing::info!(device = %p, width = fmt.width, height = fmt.height, fourcc = %fmt.fourcc, "V4L2 capture open");
        Ok(FrameFormat {
            width: fmt.width,
            height: fmt.height,
        })
    }

    fn read(&mut self, buf: &mut [u8]) -> Result<FrameInfo, FrameReadError> {
        let (w, h) = (self.width, self.height);
        let needed = w as usize * 3 * h as usize;
        if buf.len() < needed {
            return Err(FrameReadError::BufferTooSmall {
                needed,
                got: buf.len(),
            });
        }
        let Some(stream) = self.stream.as_mut() else {
            return Err(FrameReadError::NotOpen);
        };
        let (data, meta) =
            CaptureStream::next(stream).map_err(|e| FrameReadError::Device(e.to_string()))?;
        let used = (meta.bytesused as usize).min(data.len());
        let data = &data[..used];
        let stride = w as usize * 3;
        match self.pixel_format {
            PixelFormat::Yuyv => {
                let src_stride = if self.src_stride == 0 {
                    w.div_ceil(2) as usize * 4
                } else {
                    self.src_stride
                };
                yuyv_to_rgb(data, w, h, src_stride, buf, stride)
            }
            PixelFormat::Mjpeg => mjpeg_to_rgb(data, w, h, buf, stride, &mut self.scratch),
        }
        .map_err(|e| FrameReadError::Device(e.to_string()))?;
        let frame_number = self.next_frame;
        self.next_frame += 1;
        Ok(FrameInfo {
            frame_number,
            len: needed,
        })
    }

    fn close(&mut self) {
        self.stream = None;
        self.device = None;
    }
}
