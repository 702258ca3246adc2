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
//! # Examples
//!
//! ```
//! use sge_core::perception::{Observations, Perception, PerceptionStats};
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

use std::collections::BTreeMap;
use std::path::Path;

use sge_learner::PerceptReading;
use sge_types::{CameraDetections, FixedStr, MocapFrame, RigidBody, SoundLevel};

/// The shipped perception of the paper puzzle box.
pub const PUZZLE_BOX_TOML: &str = include_str!("../perception/puzzle_box.toml");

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

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    format: u32,
    #[serde(default = "default_hold_ms")]
    hold_ms: u64,
    #[serde(default)]
    objects: Vec<ObjectFile>,
}

fn default_hold_ms() -> u64 {
    500
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectFile {
    name: String,
    #[serde(default)]
    body: Option<String>,
    #[serde(default)]
    location_mm: Option<[f64; 3]>,
    #[serde(default)]
    percepts: BTreeMap<String, String>,
    #[serde(default)]
    classifiers: Vec<ClassifierFile>,
    #[serde(default)]
    detection: Option<DetectionFile>,
    #[serde(default)]
    sound: Option<SoundFile>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ClassifierFile {
    percept: String,
    axis: Axis,
    margin: f64,
    bins: Vec<BinFile>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct BinFile {
    #[serde(default)]
    below: Option<f64>,
    value: String,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct DetectionFile {
    label: String,
    percept: String,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SoundFile {
    percept: String,
    threshold_db: f32,
    margin_db: f32,
    above: String,
    below: String,
}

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
    fn of(self, b: &RigidBody) -> f64 {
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
    percept: String,
    axis: Axis,
    margin: f64,
    /// `(upper edge, value)`; the last edge is +∞.
    bins: Vec<(f64, String)>,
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
fn ramp(distance: f64, margin: f64) -> f32 {
    (0.5 + 0.5 * (distance / margin).clamp(0.0, 1.0)) as f32
}

#[derive(Debug, Clone, PartialEq)]
struct DetectionRule {
    label: FixedStr<16>,
    percept: String,
}

#[derive(Debug, Clone, PartialEq)]
struct SoundRule {
    percept: String,
    threshold_db: f32,
    margin_db: f32,
    above: String,
    below: String,
}

impl SoundRule {
    fn classify(&self, level_db: f32) -> (&str, f32) {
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
struct ObjectRule {
    name: String,
    body: Option<FixedStr<24>>,
    location_mm: Option<[f64; 3]>,
    constants: Vec<(String, String)>,
    classifiers: Vec<Classifier>,
    detection: Option<DetectionRule>,
    sound: Option<SoundRule>,
}

/// Counters of what perception skipped.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PerceptionStats {
    /// Bodies of our objects marked invalid or with a NaN/infinite pose.
    pub invalid_bodies: u64,
    /// Body names that are not valid UTF-8.
    pub bad_body_names: u64,
    /// Detections of our labels with an invalid class value (not UTF-8,
    /// empty) or confidence (NaN, outside [0, 1]).
    pub invalid_detections: u64,
    /// Sound levels that are NaN or infinite.
    pub invalid_sound: u64,
}

/// The latest observation of each source, copied out of shared memory (no
/// heap allocation), with arrival and birth times.
#[derive(Debug, Clone, Default)]
pub struct Observations {
    mocap: Option<Stamped<MocapFrame>>,
    detections: Option<Stamped<CameraDetections>>,
    sound: Option<Stamped<SoundLevel>>,
}

#[derive(Debug, Clone)]
struct Stamped<T> {
    value: T,
    arrived_ns: u64,
    born_ns: u64,
}

fn store<T: Copy>(slot: &mut Option<Stamped<T>>, value: &T, arrived_ns: u64, born_ns: u64) {
    match slot {
        Some(s) => {
            s.value = *value;
            s.arrived_ns = arrived_ns;
            s.born_ns = born_ns;
        }
        None => {
            *slot = Some(Stamped {
                value: *value,
                arrived_ns,
                born_ns,
            })
        }
    }
}

impl Observations {
    /// Keeps `frame` as the latest mocap frame.
    pub fn set_mocap(&mut self, frame: &MocapFrame, arrived_ns: u64, born_ns: u64) {
        store(&mut self.mocap, frame, arrived_ns, born_ns);
    }

    /// Keeps `detections` as the latest camera detections.
    pub fn set_detections(&mut self, d: &CameraDetections, arrived_ns: u64, born_ns: u64) {
        store(&mut self.detections, d, arrived_ns, born_ns);
    }

    /// Keeps `sound` as the latest sound level.
    pub fn set_sound(&mut self, sound: &SoundLevel, arrived_ns: u64, born_ns: u64) {
        store(&mut self.sound, sound, arrived_ns, born_ns);
    }

    /// The newest `born_at_ns` of the observations held.
    pub fn newest_born_ns(&self) -> u64 {
        let m = self.mocap.as_ref().map_or(0, |s| s.born_ns);
        let d = self.detections.as_ref().map_or(0, |s| s.born_ns);
        let s = self.sound.as_ref().map_or(0, |s| s.born_ns);
        m.max(d).max(s)
    }
}

fn fresh<T>(s: &Option<Stamped<T>>, now_ns: u64, hold_ns: u64) -> Option<&T> {
    s.as_ref()
        .filter(|s| now_ns.saturating_sub(s.arrived_ns) <= hold_ns)
        .map(|s| &s.value)
}

/// A validated perception description.
#[derive(Debug, Clone, PartialEq)]
pub struct Perception {
    hold_ns: u64,
    objects: Vec<ObjectRule>,
}

fn check_name(what: &str, s: &str, max: usize) -> Result<(), PerceptionLoadError> {
    if s.is_empty() || s.contains('\0') || s.len() > max {
        return Err(PerceptionLoadError::Invalid(format!(
            "{what} {s:?} must be 1 to {max} bytes without NUL"
        )));
    }
    Ok(())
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

    /// Parses and validates a perception description.
    ///
    /// # Errors
    /// [`PerceptionLoadError::Toml`] for bad TOML or unknown keys,
    /// [`PerceptionLoadError::Invalid`] for a wrong format number, duplicate
    /// or over-long names (values must fit the 16-byte wire strings of
    /// `sge/belief/state`), bins out of order, a non-positive margin.
    pub fn from_toml_str(text: &str) -> Result<Self, PerceptionLoadError> {
        let file: FileSpec = toml::from_str(text)?;
        if file.format != PERCEPTION_FORMAT {
            return Err(PerceptionLoadError::Invalid(format!(
                "format {} is not supported (this build reads format {PERCEPTION_FORMAT})",
                file.format
            )));
        }
        let mut objects = Vec::with_capacity(file.objects.len());
        for o in file.objects {
            check_name("object name", &o.name, 24)?;
            if objects.iter().any(|x: &ObjectRule| x.name == o.name) {
                return Err(PerceptionLoadError::Invalid(format!(
                    "object {:?} defined twice",
                    o.name
                )));
            }
            let body = match &o.body {
                Some(b) => {
                    check_name("body name", b, 24)?;
                    FixedStr::new(b).ok()
                }
                None => None,
            };
            if let Some(l) = o.location_mm {
                if !l.iter().all(|x| x.is_finite()) {
                    return Err(PerceptionLoadError::Invalid(format!(
                        "object {:?}: location_mm must be finite",
                        o.name
                    )));
                }
            }
            for (k, v) in &o.percepts {
                check_name("percept name", k, 16)?;
                check_name("percept value", v, 16)?;
            }
            let mut classifiers = Vec::new();
            for c in o.classifiers {
                classifiers.push(classifier(&o.name, c)?);
            }
            let detection = match o.detection {
                Some(d) => {
                    check_name("detection label", &d.label, 16)?;
                    check_name("percept name", &d.percept, 16)?;
                    Some(DetectionRule {
                        label: FixedStr::new(&d.label).map_err(|e| {
                            PerceptionLoadError::Invalid(format!("detection label: {e}"))
                        })?,
                        percept: d.percept,
                    })
                }
                None => None,
            };
            let sound = match o.sound {
                Some(s) => {
                    check_name("percept name", &s.percept, 16)?;
                    check_name("percept value", &s.above, 16)?;
                    check_name("percept value", &s.below, 16)?;
                    if !s.threshold_db.is_finite() || !s.margin_db.is_finite() || s.margin_db <= 0.0
                    {
                        return Err(PerceptionLoadError::Invalid(format!(
                            "object {:?}: sound threshold must be finite and margin_db > 0",
                            o.name
                        )));
                    }
                    Some(SoundRule {
                        percept: s.percept,
                        threshold_db: s.threshold_db,
                        margin_db: s.margin_db,
                        above: s.above,
                        below: s.below,
                    })
                }
                None => None,
            };
            if body.is_none() && !classifiers.is_empty() {
                return Err(PerceptionLoadError::Invalid(format!(
                    "object {:?}: classifiers need a body",
                    o.name
                )));
            }
            objects.push(ObjectRule {
                name: o.name,
                body,
                location_mm: o.location_mm,
                constants: o.percepts.into_iter().collect(),
                classifiers,
                detection,
                sound,
            });
        }
        if objects.len() > sge_types::belief::MAX_BELIEFS {
            return Err(PerceptionLoadError::Invalid(format!(
                "{} objects; sge/belief/state carries at most {}",
                objects.len(),
                sge_types::belief::MAX_BELIEFS
            )));
        }
        Ok(Self {
            hold_ns: file.hold_ms.saturating_mul(1_000_000),
            objects,
        })
    }

    /// How long a source's last sample is used, ns.
    pub fn hold_ns(&self) -> u64 {
        self.hold_ns
    }

    /// The object names, in file order.
    pub fn object_names(&self) -> impl Iterator<Item = &str> {
        self.objects.iter().map(|o| o.name.as_str())
    }

    /// Appends to `out` the readings of every seen object at `now_ns`
    /// (`out` is not cleared; reuse one buffer to avoid allocation).
    pub fn readings<'a>(
        &'a self,
        obs: &'a Observations,
        now_ns: u64,
        out: &mut Vec<PerceptReading<'a>>,
        stats: &mut PerceptionStats,
    ) {
        let mocap = fresh(&obs.mocap, now_ns, self.hold_ns);
        let detections = fresh(&obs.detections, now_ns, self.hold_ns);
        let sound = fresh(&obs.sound, now_ns, self.hold_ns);
        if let Some(frame) = mocap {
            stats.bad_body_names += frame
                .bodies()
                .iter()
                .filter(|b| b.name.try_as_str().is_err())
                .count() as u64;
        }
        for o in &self.objects {
            let body = match (o.body.as_ref(), mocap) {
                (Some(name), Some(frame)) => frame
                    .bodies()
                    .iter()
                    .find(|b| b.name.as_bytes() == name.as_bytes()),
                _ => None,
            };
            let body = match body {
                Some(b) if body_ok(b) => Some(b),
                Some(_) => {
                    stats.invalid_bodies += 1;
                    None
                }
                None => None,
            };
            let detection = match (o.detection.as_ref(), detections) {
                (Some(rule), Some(d)) => best_detection(rule, d, stats),
                _ => None,
            };
            let level = match (o.sound.as_ref(), sound) {
                (Some(_), Some(s)) if s.level_db.is_finite() => Some(s.level_db),
                (Some(_), Some(_)) => {
                    stats.invalid_sound += 1;
                    None
                }
                _ => None,
            };
            let has_source = o.body.is_some() || o.detection.is_some() || o.sound.is_some();
            let seen = !has_source || body.is_some() || detection.is_some() || level.is_some();
            if !seen {
                continue;
            }
            let location_mm = o.location_mm.or(body.map(|b| b.translation_mm));
            let reading = |percept: &'a str, value: &'a str, match_value: f32| PerceptReading {
                source: &o.name,
                location_mm,
                percept,
                value,
                match_value,
            };
            for (k, v) in &o.constants {
                out.push(reading(k, v, 1.0));
            }
            if let Some(b) = body {
                for c in &o.classifiers {
                    let (value, m) = c.classify(c.axis.of(b));
                    out.push(reading(&c.percept, value, m));
                }
            }
            if let (Some(rule), Some((value, confidence))) = (o.detection.as_ref(), detection) {
                out.push(reading(&rule.percept, value, confidence));
            }
            if let (Some(rule), Some(level)) = (o.sound.as_ref(), level) {
                let (value, m) = rule.classify(level);
                out.push(reading(&rule.percept, value, m));
            }
        }
    }
}

fn body_ok(b: &RigidBody) -> bool {
    b.is_valid()
        && b.translation_mm.iter().all(|x| x.is_finite())
        && b.euler_xyz_rad.iter().all(|x| x.is_finite())
}

/// The valid detection of `rule.label` with the highest confidence.
fn best_detection<'a>(
    rule: &DetectionRule,
    d: &'a CameraDetections,
    stats: &mut PerceptionStats,
) -> Option<(&'a str, f32)> {
    let mut best: Option<(&'a str, f32)> = None;
    for det in d.detections() {
        if det.label.as_bytes() != rule.label.as_bytes() {
            continue;
        }
        let value = match det.class_value.try_as_str() {
            Ok(v) if !v.is_empty() => v,
            _ => {
                stats.invalid_detections += 1;
                continue;
            }
        };
        let c = det.confidence;
        if !c.is_finite() || !(0.0..=1.0).contains(&c) {
            stats.invalid_detections += 1;
            continue;
        }
        if best.is_none_or(|(_, bc)| c > bc) {
            best = Some((value, c));
        }
    }
    best
}

fn classifier(object: &str, c: ClassifierFile) -> Result<Classifier, PerceptionLoadError> {
    check_name("percept name", &c.percept, 16)?;
    let bad = |why: &str| {
        PerceptionLoadError::Invalid(format!(
            "object {object:?}, classifier {:?}: {why}",
            c.percept
        ))
    };
    if !c.margin.is_finite() || c.margin <= 0.0 {
        return Err(bad("margin must be > 0"));
    }
    if c.bins.is_empty() {
        return Err(bad("needs at least one bin"));
    }
    let mut bins = Vec::with_capacity(c.bins.len());
    let last = c.bins.len() - 1;
    let mut prev = f64::NEG_INFINITY;
    for (i, b) in c.bins.iter().enumerate() {
        check_name("percept value", &b.value, 16)?;
        let upper = match (b.below, i == last) {
            (None, true) => f64::INFINITY,
            (Some(_), true) => return Err(bad("the last bin must have no `below`")),
            (None, false) => return Err(bad("every bin but the last needs `below`")),
            (Some(x), false) if x.is_finite() && x > prev => x,
            (Some(_), false) => return Err(bad("`below` edges must be finite and increasing")),
        };
        prev = upper;
        bins.push((upper, b.value.clone()));
    }
    Ok(Classifier {
        percept: c.percept,
        axis: c.axis,
        margin: c.margin,
        bins,
    })
}

/// Reuses the allocation of a reading buffer for readings of another
/// lifetime: the buffer is emptied, its capacity kept (in-place collect of an
/// empty iterator), so the perception hot path allocates nothing once warm.
pub fn recycle<'b>(mut v: Vec<PerceptReading<'_>>) -> Vec<PerceptReading<'b>> {
    v.clear();
    v.into_iter()
        .map(|r| PerceptReading {
            source: "",
            location_mm: r.location_mm,
            percept: "",
            value: "",
            match_value: r.match_value,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use sge_types::Detection;

    fn body(name: &str, t: [f64; 3], r: [f64; 3]) -> RigidBody {
        RigidBody::new(FixedStr::new(name).unwrap(), t, [0.0, 0.0, 0.0, 1.0], r)
    }

    fn paper() -> Perception {
        Perception::puzzle_box().unwrap()
    }

    fn value_of<'a>(
        r: &[PerceptReading<'a>],
        source: &str,
        percept: &str,
    ) -> Option<(&'a str, f32)> {
        r.iter()
            .find(|x| x.source == source && x.percept == percept)
            .map(|x| (x.value, x.match_value))
    }

    fn frame(bodies: &[RigidBody]) -> MocapFrame {
        let mut f = MocapFrame::new(1);
        for b in bodies {
            f.try_push(*b).unwrap();
        }
        f
    }

    #[test]
    fn shipped_file_is_valid_and_names_the_paper_box_objects() {
        let p = paper();
        let spec = sge_hal::puzzle_box::BoxSpec::paper();
        let mut names: Vec<&str> = p.object_names().collect();
        let mut box_names: Vec<&str> = spec.objects().iter().map(|o| o.name.as_str()).collect();
        names.sort_unstable();
        box_names.sort_unstable();
        assert_eq!(names, box_names);
        assert_eq!(p.hold_ns(), 500_000_000);
    }

    #[test]
    fn classifier_thresholds_and_match_values() {
        // R1.1: the match value falls from 1.0 to 0.5 at the threshold.
        let p = paper();
        let slider = &p.objects[2].classifiers[0];
        assert_eq!(slider.classify(-30.0), ("left", 1.0));
        assert_eq!(slider.classify(30.0), ("right", 1.0));
        assert_eq!(slider.classify(-10.0), ("left", 1.0));
        assert_eq!(slider.classify(-5.0), ("left", 0.75));
        assert_eq!(slider.classify(0.0), ("right", 0.5));
        assert_eq!(slider.classify(-0.0001).0, "left");
        let lid = &p.objects[4].classifiers[0];
        assert_eq!(lid.classify(1.2), ("open", 1.0));
        assert_eq!(lid.classify(0.0), ("closed", 1.0));
        assert_eq!(lid.classify(0.45), ("closed", 0.75));
    }

    #[test]
    fn three_bins_use_the_nearer_edge() {
        let p = Perception::from_toml_str(
            r#"format = 1
            [[objects]]
            name = "dial"
            body = "dial"
            [[objects.classifiers]]
            percept = "level"
            axis = "rz"
            margin = 1.0
            bins = [{ below = 0.0, value = "low" }, { below = 2.0, value = "mid" }, { value = "high" }]
            "#,
        )
        .unwrap();
        let c = &p.objects[0].classifiers[0];
        assert_eq!(c.classify(1.0), ("mid", 1.0));
        assert_eq!(c.classify(0.25), ("mid", 0.625));
        assert_eq!(c.classify(1.75), ("mid", 0.625));
        assert_eq!(c.classify(5.0), ("high", 1.0));
        assert_eq!(c.classify(-0.5), ("low", 0.75));
    }

    #[test]
    fn paper_box_observations_become_the_box_percepts() {
        let p = paper();
        let mut obs = Observations::default();
        obs.set_mocap(
            &frame(&[
                body("button", [-200.0, 0.0, 20.0], [0.0; 3]),
                body("switch", [-130.0, 0.0, 30.0], [0.0; 3]),
                body("slider", [30.0, 0.0, 30.0], [0.0; 3]),
                body("lid", [0.0, 150.0, 100.0], [1.2, 0.0, 0.0]),
            ]),
            100,
            90,
        );
        let mut dets = CameraDetections::new(1);
        dets.try_push(Detection {
            label: FixedStr::new("led").unwrap(),
            class_value: FixedStr::new("blue").unwrap(),
            confidence: 0.8,
            ..Detection::EMPTY
        })
        .unwrap();
        obs.set_detections(&dets, 100, 95);
        obs.set_sound(&SoundLevel::new(-20.0, true, 1), 100, 99);
        let mut r = Vec::new();
        let mut stats = PerceptionStats::default();
        p.readings(&obs, 200, &mut r, &mut stats);
        assert_eq!(stats, PerceptionStats::default());
        assert_eq!(value_of(&r, "switch", "position"), Some(("left", 1.0)));
        assert_eq!(value_of(&r, "slider", "position"), Some(("right", 1.0)));
        assert_eq!(value_of(&r, "lid", "state"), Some(("open", 1.0)));
        assert_eq!(value_of(&r, "light", "color"), Some(("blue", 0.8)));
        assert_eq!(value_of(&r, "speaker", "sound"), Some(("playing", 1.0)));
        assert_eq!(value_of(&r, "button", "type"), Some(("button", 1.0)));
        // Fixed locations stay put; the lid is located by its body.
        let loc = |s: &str| r.iter().find(|x| x.source == s).unwrap().location_mm;
        assert_eq!(loc("button"), Some([-200.0, 0.0, 30.0]));
        assert_eq!(loc("switch"), Some([-100.0, 0.0, 30.0]));
        assert_eq!(loc("lid"), Some([0.0, 150.0, 100.0]));
        assert_eq!(obs.newest_born_ns(), 99);

        drop(r);

        // Silence.
        obs.set_sound(&SoundLevel::new(-90.0, false, 2), 300, 300);
        let mut r = Vec::new();
        p.readings(&obs, 300, &mut r, &mut stats);
        assert_eq!(value_of(&r, "speaker", "sound"), Some(("silent", 1.0)));
    }

    #[test]
    fn invalid_input_is_skipped_and_counted() {
        let p = paper();
        let mut obs = Observations::default();
        let mut occluded = body("switch", [-130.0, 0.0, 30.0], [0.0; 3]);
        occluded.valid = 0;
        let mut bad_name = body("x", [0.0; 3], [0.0; 3]);
        bad_name.name.bytes[0] = 0xff;
        obs.set_mocap(
            &frame(&[
                occluded,
                body("slider", [f64::NAN, 0.0, 30.0], [0.0; 3]),
                body("lid", [0.0, 150.0, 100.0], [f64::INFINITY, 0.0, 0.0]),
                bad_name,
            ]),
            100,
            100,
        );
        let mut dets = CameraDetections::new(1);
        let mut garbage = Detection {
            label: FixedStr::new("led").unwrap(),
            class_value: FixedStr::new("blue").unwrap(),
            confidence: f32::NAN,
            ..Detection::EMPTY
        };
        dets.try_push(garbage).unwrap();
        garbage.confidence = 0.9;
        garbage.class_value.bytes[0] = 0xc3; // truncated UTF-8
        garbage.class_value.bytes[1] = 0;
        dets.try_push(garbage).unwrap();
        obs.set_detections(&dets, 100, 100);
        obs.set_sound(&SoundLevel::new(f32::NAN, true, 1), 100, 100);
        let mut r = Vec::new();
        let mut stats = PerceptionStats::default();
        p.readings(&obs, 100, &mut r, &mut stats);
        assert_eq!(stats.invalid_bodies, 3);
        assert_eq!(stats.bad_body_names, 1);
        assert_eq!(stats.invalid_detections, 2);
        assert_eq!(stats.invalid_sound, 1);
        // Nothing of those objects is seen: their beliefs will go stale.
        for o in ["switch", "slider", "lid", "light", "speaker", "button"] {
            assert!(r.iter().all(|x| x.source != o), "{o}");
        }
    }

    #[test]
    fn old_samples_are_not_used_after_hold() {
        let p = paper();
        let mut obs = Observations::default();
        obs.set_mocap(
            &frame(&[body("lid", [0.0, 150.0, 100.0], [0.0; 3])]),
            1_000,
            1_000,
        );
        let mut r = Vec::new();
        let mut stats = PerceptionStats::default();
        p.readings(&obs, 1_000 + p.hold_ns(), &mut r, &mut stats);
        assert!(value_of(&r, "lid", "state").is_some());
        r.clear();
        p.readings(&obs, 1_001 + p.hold_ns(), &mut r, &mut stats);
        assert!(r.is_empty());
    }

    #[test]
    fn bad_files_are_refused() {
        let cases = [
            ("format = 2", "format"),
            ("format = 1\nbogus = 1", "unknown"),
            (
                "format = 1\n[[objects]]\nname = \"a\"\nclassifiers = [{ percept = \"p\", axis = \"tx\", margin = 1.0, bins = [{ value = \"v\" }] }]",
                "need a body",
            ),
            (
                "format = 1\n[[objects]]\nname = \"a\"\nbody = \"a\"\nclassifiers = [{ percept = \"p\", axis = \"tx\", margin = 0.0, bins = [{ value = \"v\" }] }]",
                "margin",
            ),
            (
                "format = 1\n[[objects]]\nname = \"a\"\nbody = \"a\"\nclassifiers = [{ percept = \"p\", axis = \"tx\", margin = 1.0, bins = [{ below = 1.0, value = \"v\" }] }]",
                "last bin",
            ),
            (
                "format = 1\n[[objects]]\nname = \"a\"\nbody = \"a\"\nclassifiers = [{ percept = \"p\", axis = \"tx\", margin = 1.0, bins = [{ below = 1.0, value = \"v\" }, { below = 0.5, value = \"w\" }, { value = \"x\" }] }]",
                "increasing",
            ),
            (
                "format = 1\n[[objects]]\nname = \"a\"\n[[objects]]\nname = \"a\"",
                "twice",
            ),
            (
                "format = 1\n[[objects]]\nname = \"a\"\npercepts = { type = \"a-very-long-value-indeed\" }",
                "bytes",
            ),
        ];
        for (text, what) in cases {
            let e = Perception::from_toml_str(text).unwrap_err().to_string();
            assert!(e.contains(what), "{text:?}: {e}");
        }
    }

    #[test]
    fn recycled_buffers_keep_their_capacity() {
        let p = paper();
        let obs = Observations::default();
        let mut buf: Vec<PerceptReading<'static>> = Vec::with_capacity(64);
        let cap = buf.capacity();
        let mut stats = PerceptionStats::default();
        for _ in 0..3 {
            let mut b = recycle(std::mem::take(&mut buf));
            p.readings(&obs, 0, &mut b, &mut stats);
            buf = recycle(b);
            assert_eq!(buf.capacity(), cap);
        }
    }
}
