//! The validated rules: per object, its constant percepts, the body
//! classifiers, the detection and the sound rule, and how each turns an
//! observation into a value and a match value.

use sge_types::{FixedStr, RigidBody};

/// A body coordinate a classifier reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// Translation x, mm.
    Tx,
    /// Translation y, mm.
    Ty,
    /// Translation z, mm.
    Tz,
    /// Euler XYZ rotation about x, rad.
    Rx,
    /// Euler XYZ rotation about y, rad.
    Ry,
    /// Euler XYZ rotation about z, rad.
    Rz,
}

impl Axis {
    pub(super) fn of(self, b: &RigidBody) -> f64 {
        match self {
            Axis::Tx => b.translation_mm[0],
            Axis::Ty => b.translation_mm[1],
            Axis::Tz => b.translation_mm[2],
            Axis::Rx => b.euler_xyz_rad[0],
            Axis::Ry => b.euler_xyz_rad[1],
            Axis::Rz => b.euler_xyz_rad[2],
        }
    }
}

/// A discrete percept from one coordinate: bins with edges, a margin.
#[derive(Debug, Clone, PartialEq)]
pub struct Classifier {
    pub(super) percept: String,
    pub(super) axis: Axis,
    pub(super) margin: f64,
    /// `(upper edge, value)`; the last edge is +∞.
    pub(super) bins: Vec<(f64, String)>,
}

impl Classifier {
    /// The value of `x` and its match value in [0.5, 1]: 1 at least
    /// `margin` away from the nearest edge of its bin, 0.5 at the edge.
    pub fn classify(&self, x: f64) -> (&str, f32) {
        let mut lower = f64::NEG_INFINITY;
        for (upper, value) in &self.bins {
            if x < *upper || upper.is_infinite() {
                let d = (x - lower).min(upper - x);
                return (value, ramp(d, self.margin));
            }
            lower = *upper;
        }
        // Unreachable for a validated classifier (the last edge is +∞).
        ("", 0.0)
    }
}

/// 0.5 at distance 0 from an edge, rising linearly to 1.0 at `margin`.
pub(super) fn ramp(distance: f64, margin: f64) -> f32 {
    (0.5 + 0.5 * (distance / margin).clamp(0.0, 1.0)) as f32
}

#[derive(Debug, Clone, PartialEq)]
pub(super) struct DetectionRule {
    pub(super) label: FixedStr<16>,
    pub(super) percept: String,
}

#[derive(Debug, Clone, PartialEq)]
pub(super) struct SoundRule {
    pub(super) percept: String,
    pub(super) threshold_db: f32,
    pub(super) margin_db: f32,
    pub(super) above: String,
    pub(super) below: String,
}

impl SoundRule {
    pub(super) fn classify(&self, level_db: f32) -> (&str, f32) {
        let value = if level_db >= self.threshold_db {
            &self.above
        } else {
            &self.below
        };
        let d = f64::from((level_db - self.threshold_db).abs());
        (value, ramp(d, f64::from(self.margin_db)))
    }
}

#[derive(Debug, Clone, PartialEq)]
pub(super) struct ObjectRule {
    pub(super) name: String,
    pub(super) body: Option<FixedStr<24>>,
    pub(super) location_mm: Option<[f64; 3]>,
    pub(super) constants: Vec<(String, String)>,
    pub(super) classifiers: Vec<Classifier>,
    pub(super) detection: Option<DetectionRule>,
    pub(super) sound: Option<SoundRule>,
}
