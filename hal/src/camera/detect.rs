//! The LED colour detector: HSV thresholds over a configured region.
//!
//! For every pixel of the region the detector computes hue (degrees,
//! 0–360), saturation and value (0–1) and tests it against each colour's
//! [`HsvRange`]. A colour's score is the fraction of region pixels that
//! match it; the detection is the colour with the highest score, reported
//! with that score as its confidence, if it reaches
//! [`LedDetectorConfig::min_confidence`]. Nothing is allocated per frame.
//!
//! **Default thresholds** ([`LedDetectorConfig::for_region`]):
//!
//! | colour | hue (°) | saturation | value |
//! |---|---|---|---|
//! | white | any | ≤ 0.25 | ≥ 0.80 |
//! | red | 340 – 20 (wraps) | ≥ 0.45 | ≥ 0.35 |
//! | yellow | 40 – 70 | ≥ 0.45 | ≥ 0.35 |
//! | green | 90 – 160 | ≥ 0.45 | ≥ 0.35 |
//! | blue | 200 – 260 | ≥ 0.45 | ≥ 0.35 |
//!
//! The ranges are disjoint (white needs low saturation, the others high), so
//! one pixel matches at most one colour. Minimum confidence 0.3: a disc
//! inscribed in a square region covers π/4 ≈ 0.785 of it; uniform RGB noise
//! matches any one colour on at most about 0.15 of the pixels (green, the
//! widest hue range, `70/360 × P(saturated and bright) ≈ 0.15`).

use thiserror::Error;

use super::types::{LedColour, Region};
use super::BYTES_PER_PIXEL;

/// An HSV box: hue in degrees (`hue_min > hue_max` wraps through 0, e.g.
/// 340–20 for red; 0–360 is any hue), saturation and value in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HsvRange {
    /// Lowest hue, degrees.
    pub hue_min: f32,
    /// Highest hue, degrees.
    pub hue_max: f32,
    /// Lowest saturation.
    pub sat_min: f32,
    /// Highest saturation.
    pub sat_max: f32,
    /// Lowest value.
    pub val_min: f32,
    /// Highest value.
    pub val_max: f32,
}

impl HsvRange {
    /// A saturated colour between two hues.
    pub const fn hue(hue_min: f32, hue_max: f32) -> Self {
        Self {
            hue_min,
            hue_max,
            sat_min: 0.45,
            sat_max: 1.0,
            val_min: 0.35,
            val_max: 1.0,
        }
    }

    /// `true` if `(h, s, v)` lies inside.
    pub fn matches(&self, h: f32, s: f32, v: f32) -> bool {
        let hue_ok = if self.hue_min <= self.hue_max {
            h >= self.hue_min && h <= self.hue_max
        } else {
            h >= self.hue_min || h <= self.hue_max
        };
        hue_ok && s >= self.sat_min && s <= self.sat_max && v >= self.val_min && v <= self.val_max
    }
}

/// Hue (degrees, `[0, 360)`), saturation and value (`[0, 1]`) of an RGB8
/// pixel. Grey pixels have hue 0.
pub fn rgb_to_hsv(rgb: [u8; 3]) -> (f32, f32, f32) {
    let [r, g, b] = rgb.map(f32::from);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let delta = max - min;
    let v = max / 255.0;
    let s = if max > 0.0 { delta / max } else { 0.0 };
    let h = if delta == 0.0 {
        0.0
    } else if max == r {
        60.0 * ((g - b) / delta)
    } else if max == g {
        60.0 * ((b - r) / delta + 2.0)
    } else {
        60.0 * ((r - g) / delta + 4.0)
    };
    (if h < 0.0 { h + 360.0 } else { h }, s, v)
}

/// The detector's configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct LedDetectorConfig {
    /// Where the LED is in the frame.
    pub region: Region,
    /// The thresholds of each colour, indexed like [`LedColour::ALL`].
    pub ranges: [HsvRange; 5],
    /// The least score reported as a detection.
    pub min_confidence: f32,
}

impl LedDetectorConfig {
    /// The default thresholds (see the module docs) for the LED at `region`.
    pub fn for_region(region: Region) -> Self {
        Self {
            region,
            ranges: [
                HsvRange {
                    hue_min: 0.0,
                    hue_max: 360.0,
                    sat_min: 0.0,
                    sat_max: 0.25,
                    val_min: 0.80,
                    val_max: 1.0,
                },
                HsvRange::hue(340.0, 20.0),
                HsvRange::hue(40.0, 70.0),
                HsvRange::hue(90.0, 160.0),
                HsvRange::hue(200.0, 260.0),
            ],
            min_confidence: 0.3,
        }
    }
}

/// Why the detector cannot be built, or cannot run on a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum DetectError {
    /// An empty region.
    #[error("LED region is empty (width or height 0); configure a region of at least 1×1")]
    EmptyRegion,
    /// The region does not fit in the frame.
    #[error("LED region {region:?} lies outside the {width}×{height} frame; configure the region for this camera")]
    RegionOutsideFrame {
        /// The configured region.
        region: Region,
        /// Frame width.
        width: u32,
        /// Frame height.
        height: u32,
    },
    /// `stride < width × 3`.
    #[error("stride {stride} is less than width × 3 = {min}")]
    BadStride {
        /// Stride given.
        stride: usize,
        /// `width × 3`.
        min: usize,
    },
    /// The buffer is shorter than `stride × height`.
    #[error("frame of {got} bytes is shorter than stride × height = {needed}")]
    FrameTooShort {
        /// Bytes needed.
        needed: usize,
        /// Bytes given.
        got: usize,
    },
}

/// One LED detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LedDetection {
    /// The colour with the highest score.
    pub colour: LedColour,
    /// Its score: the fraction of region pixels of that colour, in `[0, 1]`.
    pub confidence: f32,
    /// The region searched, `[x, y, w, h]`.
    pub bbox: [u32; 4],
    /// Every colour's score, indexed like [`LedColour::ALL`].
    pub scores: [f32; 5],
}

/// The LED colour detector (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct LedDetector {
    cfg: LedDetectorConfig,
}

impl LedDetector {
    /// A detector with `cfg`.
    ///
    /// # Errors
    /// [`DetectError::EmptyRegion`].
    pub fn new(cfg: LedDetectorConfig) -> Result<Self, DetectError> {
        if cfg.region.area() == 0 {
            return Err(DetectError::EmptyRegion);
        }
        Ok(Self { cfg })
    }

    /// The configuration.
    pub fn config(&self) -> &LedDetectorConfig {
        &self.cfg
    }

    /// Every colour's score on `frame` (RGB8, `stride` bytes per row).
    ///
    /// # Errors
    /// [`DetectError`] if the region is outside the frame or the buffer is
    /// short.
    pub fn scores(
        &self,
        frame: &[u8],
        width: u32,
        height: u32,
        stride: usize,
    ) -> Result<[f32; 5], DetectError> {
        let r = self.cfg.region;
        if !r.fits(width, height) {
            return Err(DetectError::RegionOutsideFrame {
                region: r,
                width,
                height,
            });
        }
        let min = width as usize * BYTES_PER_PIXEL;
        if stride < min {
            return Err(DetectError::BadStride { stride, min });
        }
        let needed = stride.saturating_mul(height as usize);
        if frame.len() < needed {
            return Err(DetectError::FrameTooShort {
                needed,
                got: frame.len(),
            });
        }
        let mut counts = [0u64; 5];
        for y in r.y..r.y + r.h {
            let start = y as usize * stride + r.x as usize * BYTES_PER_PIXEL;
            let row = &frame[start..start + r.w as usize * BYTES_PER_PIXEL];
            for px in row.chunks_exact(BYTES_PER_PIXEL) {
                let (h, s, v) = rgb_to_hsv([px[0], px[1], px[2]]);
                if let Some(i) = self.cfg.ranges.iter().position(|c| c.matches(h, s, v)) {
                    counts[i] += 1;
                }
            }
        }
        let area = r.area() as f32;
        Ok(counts.map(|c| c as f32 / area))
    }

    /// The LED's colour in `frame`, if one colour covers at least
    /// `min_confidence` of the region.
    ///
    /// # Errors
    /// As [`LedDetector::scores`].
    pub fn detect(
        &self,
        frame: &[u8],
        width: u32,
        height: u32,
        stride: usize,
    ) -> Result<Option<LedDetection>, DetectError> {
        let scores = self.scores(frame, width, height, stride)?;
        let mut best = 0;
        for (i, s) in scores.iter().enumerate() {
            if *s > scores[best] {
                best = i;
            }
        }
        Ok(
            (scores[best] >= self.cfg.min_confidence).then(|| LedDetection {
                colour: LedColour::ALL[best],
                confidence: scores[best],
                bbox: self.cfg.region.as_bbox(),
                scores,
            }),
        )
    }
}
