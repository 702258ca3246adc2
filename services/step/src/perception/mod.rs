//! Perception: observations (mocap bodies, camera detections, the sound
//! level) turned into the learner's percept readings (SGE-SPEC R1.1), as a
//! TOML file describes.
//!
//! The learner knows nothing of boxes (R10.3); this file is where the core
//! says which observation is which object and percept. Per object:
//!
//! - `name`: the learner's source name (the box object's name).
//! - `percepts`: constant percepts (`toy = "box"`, `type = "slider"`), match 1.
//! - `body`: the mocap body (by name) that shows the object. Invalid bodies
//!   (`valid` ≠ 1, NaN or infinite pose) are skipped and counted.
//! - `classifiers`: a discrete percept from one body coordinate (`axis` =
//!   `tx`, `ty`, `tz` in mm, `rx`, `ry`, `rz` Euler XYZ in rad): `bins`
//!   `[{ below = t, value = "left" }, { value = "right" }]` are tried in
//!   order, the first whose `below` the coordinate is under wins, the last has
//!   no `below`. The match value is 1.0 away from a bin edge and falls
//!   linearly to 0.5 at the edge over `margin` (in the axis's unit, mm or
//!   rad): an uncertain reading, just at the learner's 0.5 threshold.
//! - `detection = { label, percept }`: the camera detection with this label
//!   gives `percept = class_value`, match = its confidence.
//! - `sound = { percept, threshold_db, margin_db, above, below }`: the sound
//!   level gives `above` at or over the threshold, else `below`; match as for
//!   classifiers, over `margin_db`.
//! - `location_mm = [x, y, z]`: a fixed location; else the body's
//!   translation; else none.
//!
//! An object is *seen* when one of its sources (body, detection, sound) has a
//! valid observation younger than `hold_ms`, or always if it has none; a seen
//! object yields its constant percepts and what its fresh sources say.
//!
//! One concern a file: `file` (the serde types of the file as written),
//! `load` (file → validated rules), `rules` (per-object rules and
//! [`Classifier`]), `observations` ([`Observations`], freshness) and
//! `readings` ([`Perception::readings`], [`PerceptionStats`], [`recycle`]).
//!
//! # Examples
//!
//! ```
//! use sge_step::perception::{Observations, Perception, PerceptionStats};
//! use sge_types::{FixedStr, MocapFrame, RigidBody};
//!
//! let p = Perception::from_toml_str(r#"
//!     format = 1
//!     hold_ms = 500
//!     [[objects]]
//!     name = "slider"
//!     body = "slider"
//!     percepts = { type = "slider" }
//!     [[objects.classifiers]]
//!     percept = "position"
//!     axis = "tx"
//!     margin = 10.0
//!     bins = [{ below = 0.0, value = "left" }, { value = "right" }]
//! "#).unwrap();
//!
//! let mut frame = MocapFrame::new(1);
//! frame.try_push(RigidBody::new(FixedStr::new("slider").unwrap(),
//!     [-30.0, 0.0, 30.0], [0.0, 0.0, 0.0, 1.0], [0.0; 3])).unwrap();
//! let mut obs = Observations::default();
//! obs.set_mocap(&frame, 1_000, 900);
//!
//! let mut readings = Vec::new();
//! let mut stats = PerceptionStats::default();
//! p.readings(&obs, 1_000, &mut readings, &mut stats);
//! let position = readings.iter().find(|r| r.percept == "position").unwrap();
//! assert_eq!((position.value, position.match_value), ("left", 1.0));
//! assert_eq!(position.location_mm, Some([-30.0, 0.0, 30.0]));
//! ```

use std::path::Path;

mod file;
mod load;
mod observations;
mod readings;
mod rules;

pub use observations::Observations;
pub use readings::{recycle, PerceptionStats, BODY_MISSING_FRAMES};
use rules::ObjectRule;
pub use rules::{Axis, Classifier};

/// The shipped perception of the paper puzzle box.
pub const PUZZLE_BOX_TOML: &str = include_str!("../../perception/puzzle_box.toml");

/// The perception file format this build reads.
pub const PERCEPTION_FORMAT: u32 = 1;

/// Loading a perception file failed.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionLoadError {
    /// The file could not be read.
    #[error("cannot read perception file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not valid TOML of the expected shape.
    #[error("perception file is not valid: {0}")]
    Toml(#[from] toml::de::Error),
    /// The file is TOML but its content is inconsistent.
    #[error("perception file: {0}")]
    Invalid(String),
}

/// A validated perception description.
#[derive(Debug, Clone, PartialEq)]
pub struct Perception {
    hold_ns: u64,
    objects: Vec<ObjectRule>,
}

impl Perception {
    /// The shipped paper puzzle box perception ([`PUZZLE_BOX_TOML`]).
    ///
    /// # Errors
    /// Never for the shipped file (a test checks it); the `Result` keeps
    /// callers free of panics.
    pub fn puzzle_box() -> Result<Self, PerceptionLoadError> {
        Self::from_toml_str(PUZZLE_BOX_TOML)
    }

    /// Reads a perception file.
    ///
    /// # Errors
    /// [`PerceptionLoadError`].
    pub fn load(path: &Path) -> Result<Self, PerceptionLoadError> {
        let text = std::fs::read_to_string(path).map_err(|source| PerceptionLoadError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&text)
    }

    /// How long a source's last sample is used, ns.
    pub fn hold_ns(&self) -> u64 {
        self.hold_ns
    }

    /// The object names, in file order.
    pub fn object_names(&self) -> impl Iterator<Item = &str> {
        self.objects.iter().map(|o| o.name.as_str())
    }
}

#[cfg(test)]
mod tests;
