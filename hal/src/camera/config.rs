//! Capture options shared by the camera service and `sge camera probe`:
//! the [`PixelFormat`] asked of a V4L2 device and [`parse_region`] for
//! `--led-region x,y,w,h`. With this crate's `clap` feature `PixelFormat`
//! is a `clap::ValueEnum` (`yuyv`, `mjpeg`).
//!
//! # Examples
//!
//! ```
//! use sge_hal::camera::{parse_region, PixelFormat, Region};
//!
//! assert_eq!(parse_region("10, 20, 30, 40")?, Region { x: 10, y: 20, w: 30, h: 40 });
//! assert!(parse_region("10,20,0,40").is_err()); // an empty region
//! assert_eq!(PixelFormat::default(), PixelFormat::Yuyv);
//! # Ok::<(), String>(())
//! ```

use super::Region;

/// The pixel format asked of a V4L2 device; both are converted to RGB8
/// ([`convert`](super::convert)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum PixelFormat {
    /// YUV 4:2:2 (`YUYV`), what every UVC webcam offers.
    #[default]
    Yuyv,
    /// Motion JPEG (`MJPG`), for large sizes at full rate.
    Mjpeg,
}

/// Parses `x,y,w,h` (pixels; `w`, `h` > 0).
///
/// # Errors
/// A message naming the expected form.
pub fn parse_region(s: &str) -> Result<Region, String> {
    let v: Vec<u32> = s
        .split(',')
        .map(|p| p.trim().parse::<u32>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("LED region {s:?}: {e}; expected x,y,w,h in pixels"))?;
    match v.as_slice() {
        [x, y, w, h] if *w > 0 && *h > 0 => Ok(Region {
            x: *x,
            y: *y,
            w: *w,
            h: *h,
        }),
        _ => Err(format!(
            "LED region {s:?}: expected four numbers x,y,w,h with w, h > 0"
        )),
    }
}
