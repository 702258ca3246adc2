//! Loading: a perception file parsed (`file`) and validated into the rules
//! (`rules`), every name checked against the wire strings it must fit.

use sge_types::FixedStr;

use super::file::{ClassifierFile, DetectionFile, FileSpec, ObjectFile, SoundFile};
use super::rules::{Classifier, DetectionRule, ObjectRule, SoundRule};
use super::{Perception, PerceptionLoadError, PERCEPTION_FORMAT};

impl Perception {
    /// Parses and validates a perception description.
    ///
    /// # Errors
    /// [`PerceptionLoadError::Toml`] for bad TOML or unknown keys,
    /// [`PerceptionLoadError::Invalid`] for a wrong format number, duplicate
    /// or over-long names (values must fit the 16-byte wire strings of
    /// `sge/belief/state`), bins out of order, a non-positive margin.
    pub fn from_toml_str(text: &str) -> Result<Self, PerceptionLoadError> {
        let file: FileSpec = toml::from_str(text)?;
        check_header(&file)?;
        let mut objects = Vec::with_capacity(file.objects.len());
        for o in file.objects {
            let rule = object_rule(o, &objects)?;
            objects.push(rule);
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
}

/// Checks the file's format number and its `hold_ms`.
fn check_header(file: &FileSpec) -> Result<(), PerceptionLoadError> {
    if file.format != PERCEPTION_FORMAT {
        return Err(PerceptionLoadError::Invalid(format!(
            "format {} is not supported (this build reads format {PERCEPTION_FORMAT})",
            file.format
        )));
    }
    if file.hold_ms == 0 {
        return Err(PerceptionLoadError::Invalid(
            "hold_ms = 0: every observation would be stale at once and no belief \
             ever fresh; use at least 1 (the shipped file uses 500)"
                .to_string(),
        ));
    }
    Ok(())
}

/// Validates one object of the file into its rule; `earlier` are the
/// objects before it (its name must be new).
fn object_rule(o: ObjectFile, earlier: &[ObjectRule]) -> Result<ObjectRule, PerceptionLoadError> {
    check_name("object name", &o.name, 24)?;
    if earlier.iter().any(|x: &ObjectRule| x.name == o.name) {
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
    let detection = o.detection.map(detection_rule).transpose()?;
    let sound = match o.sound {
        Some(s) => Some(sound_rule(&o.name, s)?),
        None => None,
    };
    if body.is_none() && !classifiers.is_empty() {
        return Err(PerceptionLoadError::Invalid(format!(
            "object {:?}: classifiers need a body",
            o.name
        )));
    }
    Ok(ObjectRule {
        name: o.name,
        body,
        location_mm: o.location_mm,
        constants: o.percepts.into_iter().collect(),
        classifiers,
        detection,
        sound,
    })
}

/// Validates an object's detection rule (its label and percept names).
fn detection_rule(d: DetectionFile) -> Result<DetectionRule, PerceptionLoadError> {
    check_name("detection label", &d.label, 16)?;
    check_name("percept name", &d.percept, 16)?;
    Ok(DetectionRule {
        label: FixedStr::new(&d.label)
            .map_err(|e| PerceptionLoadError::Invalid(format!("detection label: {e}")))?,
        percept: d.percept,
    })
}

/// Validates the sound rule of object `object` (its names, a finite
/// threshold and a positive margin).
fn sound_rule(object: &str, s: SoundFile) -> Result<SoundRule, PerceptionLoadError> {
    check_name("percept name", &s.percept, 16)?;
    check_name("percept value", &s.above, 16)?;
    check_name("percept value", &s.below, 16)?;
    if !s.threshold_db.is_finite() || !s.margin_db.is_finite() || s.margin_db <= 0.0 {
        return Err(PerceptionLoadError::Invalid(format!(
            "object {object:?}: sound threshold must be finite and margin_db > 0"
        )));
    }
    Ok(SoundRule {
        percept: s.percept,
        threshold_db: s.threshold_db,
        margin_db: s.margin_db,
        above: s.above,
        below: s.below,
    })
}

fn check_name(what: &str, s: &str, max: usize) -> Result<(), PerceptionLoadError> {
    if s.is_empty() || s.contains('\0') || s.len() > max {
        return Err(PerceptionLoadError::Invalid(format!(
            "{what} {s:?} must be 1 to {max} bytes without NUL"
        )));
    }
    Ok(())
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
