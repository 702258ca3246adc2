//! Readings: the fresh observations turned into the learner's percept
//! readings (R1.1), with counters of what was skipped, and the buffer
//! recycling that keeps the hot path free of allocation.

use sge_learner::PerceptReading;
use sge_types::{CameraDetections, RigidBody};

use super::observations::fresh;
use super::rules::DetectionRule;
use super::{Observations, Perception};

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
    /// Objects whose mocap body was in none of the first
    /// [`BODY_MISSING_FRAMES`] readings with a fresh mocap frame (each
    /// counted, and warned, once: a misnamed or untracked body).
    pub bodies_never_seen: u64,
    /// Readings made with a fresh mocap frame (up to
    /// [`BODY_MISSING_FRAMES`]).
    mocap_readings: u64,
    /// Bit `i`: object `i`'s body was seen (objects are at most
    /// `MAX_BELIEFS` = 16).
    bodies_seen: u64,
}

impl PerceptionStats {
    /// Everything skipped or refused: the sum of the counters (not the
    /// tracking state).
    pub fn skipped(&self) -> u64 {
        self.invalid_bodies
            + self.bad_body_names
            + self.invalid_detections
            + self.invalid_sound
            + self.bodies_never_seen
    }
}

/// Readings with a fresh mocap frame after which an object whose body was in
/// none of them is counted in [`PerceptionStats::bodies_never_seen`] and
/// warned about once.
pub const BODY_MISSING_FRAMES: u64 = 100;

impl Perception {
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
        let counting = mocap.is_some() && stats.mocap_readings < BODY_MISSING_FRAMES;
        if let Some(frame) = mocap {
            stats.bad_body_names += frame
                .bodies()
                .iter()
                .filter(|b| b.name.try_as_str().is_err())
                .count() as u64;
        }
        for (i, o) in self.objects.iter().enumerate() {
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
            if let (true, Some(name)) = (counting, o.body.as_ref()) {
                note_body(stats, i, &o.name, name.as_str(), body.is_some());
            }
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
        if counting {
            stats.mocap_readings += 1;
        }
    }
}

/// Tracks whether object `i`'s body has been seen; on the last of the first
/// [`BODY_MISSING_FRAMES`] readings with a fresh frame, an object whose body
/// was in none of them is counted and warned about, once.
fn note_body(stats: &mut PerceptionStats, i: usize, object: &str, body: &str, seen: bool) {
    let bit = 1u64 << (i % 64);
    if seen {
        stats.bodies_seen |= bit;
    }
    if stats.mocap_readings + 1 == BODY_MISSING_FRAMES && stats.bodies_seen & bit == 0 {
        stats.bodies_never_seen += 1;
        tracing::warn!(
            object,
            body,
            frames = BODY_MISSING_FRAMES,
            "the object's mocap body is in none of the first frames (misnamed or not tracked?)"
        );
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
