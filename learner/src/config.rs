//! Every tunable number of the learner, in one documented struct.
//!
//! Each field names the rule of `SGE-SPEC.md` it belongs to and says whether
//! the paper gives it (**paper**) or the project decides it (**decision**).
//! The defaults are the spec's defaults. A TOML file may set any subset.
//!
//! # Examples
//! ```
//! use sge_learner::LearnerConfig;
//! let cfg = LearnerConfig::from_toml_str("alpha = 0.25\nsocial_boost = 0.0").unwrap();
//! assert_eq!(cfg.alpha, 0.25);
//! assert_eq!(cfg.gamma, 0.9); // untouched fields keep the spec default
//! assert!(LearnerConfig::from_toml_str("alpah = 1").is_err()); // typos are errors
//! ```

use serde::{Deserialize, Serialize};

/// The learner's configuration (SGE-SPEC R1–R9).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearnerConfig {
    /// R1.1 decision: a percept fires when its match value is at least this.
    pub percept_threshold: f32,
    /// R1.2 decision: percepts of different sources whose locations are within
    /// this distance (mm) and agree on the identity percepts merge into one belief.
    pub merge_radius_mm: f64,
    /// R1.2 decision: percepts that identify an object. Two sources merge by
    /// proximity only when both report at least one of these and agree on
    /// every one both report; a source reporting none of them never merges
    /// into another's belief (a box whose parts have no `type` keeps them apart).
    pub identity_percepts: Vec<String>,
    /// R1.3 decision: locations are quantised to a grid of this size (mm).
    pub location_grid_mm: f64,
    /// R1.3 decision: add the quantised location as a percept named `location_percept`.
    pub location_feature: bool,
    /// R1.3: the name of the location percept.
    pub location_percept: String,
    /// R1.5 decision: a belief not refreshed for this long (s) is stale and leaves the state.
    pub belief_timeout_s: f64,
    /// R3.2 paper: initial Q value of every action in a new initiation state.
    pub initial_q: f64,
    /// R3.3 decision: a task execution stops with failure after this many actions.
    pub max_steps: u32,
    /// R3.3 decision: per-step probability that a task execution terminates early.
    pub p_terminate: f64,
    /// R4.3 decision: learning rate α.
    pub alpha: f64,
    /// R4.3 decision: discount γ.
    pub gamma: f64,
    /// R5 decision: the motivation system's time step (s of the learner's clock).
    pub tick_s: f64,
    /// R5.1 paper: initial drive value.
    pub drive_initial: f64,
    /// R5.1 paper: drift magnitude, the largest change of a drive in one time step.
    pub drive_drift: f64,
    /// R5.2 paper: t_max, the longest Novelty activation after an event (s).
    pub novelty_t_max_s: f64,
    /// R7.1 decision: the Novelty behavior is available when the drive is at least this and
    /// rising: inside an event's active period (R5.2), climbing or held at 1.0.
    pub novelty_available_threshold: f64,
    /// R7.3 decision: the Explore behavior is available when Novelty is below this.
    pub novelty_low_threshold: f64,
    /// R7.2 decision: the Mastery behavior is available when Mastery is below this.
    pub mastery_low_threshold: f64,
    /// R7.3 decision: the Explore behavior is available when Mastery is at least this.
    pub mastery_high_threshold: f64,
    /// R7.4 decision: the selection weight of an available behavior.
    pub behavior_weight: f64,
    /// R7.4 decision: weight a social trigger adds to its behavior (0 disables the boost).
    pub social_boost: f64,
    /// R7.4 decision: a pending social trigger not taken within this time (s) expires.
    pub social_trigger_timeout_s: f64,
    /// R7.1: when false the Novelty behavior never runs on its own (ablation); labels still create tasks.
    pub novelty_enabled: bool,
    /// R6: when false no generalization is attempted (ablation).
    pub generalization_enabled: bool,
    /// R6.1 paper: similar goals differ in at most this many criteria percepts.
    pub generalization_max_diff: usize,
    /// R7.5 decision: duration of one primitive action on the learner's clock (s).
    pub action_seconds: f64,
    /// R7.5/R8 decision: after an action the robot makes eye contact and waits
    /// this long for the human's input before deciding again (s).
    pub ready_pause_s: f64,
    /// R8 paper: how long a facial expression is held before returning to neutral (s, 2–3).
    pub expression_seconds: f64,
    /// R8 decision: a task execution with confidence below this glances to the human after each step.
    pub unconfident_threshold: f64,
    /// R8 decision: mean interval of the intermittent blinks / gaze shifts / body motion (s).
    pub idle_cue_interval_s: f64,
    /// R9.2 decision: shaping term ±w that feedback adds to the reward (0 disables).
    pub shaping_weight: f64,
    /// R9.2 decision: feedback up to this long after an action or attempt refers to it (s).
    pub feedback_window_s: f64,
    /// R9.3 decision: a pre-label not bound to an achieved change within this time (s) expires.
    pub pre_label_timeout_s: f64,
}

impl Default for LearnerConfig {
    fn default() -> Self {
        Self {
            percept_threshold: 0.5,
            merge_radius_mm: 100.0,
            identity_percepts: vec!["type".to_owned()],
            location_grid_mm: 50.0,
            location_feature: true,
            location_percept: "location".to_owned(),
            belief_timeout_s: 1.0,
            initial_q: 0.1,
            max_steps: 10,
            p_terminate: 0.05,
            alpha: 0.5,
            gamma: 0.9,
            tick_s: 1.0 / 30.0,
            drive_initial: 0.5,
            drive_drift: 0.001,
            novelty_t_max_s: 30.0,
            novelty_available_threshold: 0.6,
            novelty_low_threshold: 0.4,
            mastery_low_threshold: 0.5,
            mastery_high_threshold: 0.8,
            behavior_weight: 1.0,
            social_boost: 4.0,
            social_trigger_timeout_s: 15.0,
            novelty_enabled: true,
            generalization_enabled: true,
            generalization_max_diff: 4,
            action_seconds: 3.0,
            ready_pause_s: 1.5,
            expression_seconds: 2.5,
            unconfident_threshold: 0.5,
            idle_cue_interval_s: 4.0,
            shaping_weight: 0.5,
            feedback_window_s: 5.0,
            pre_label_timeout_s: 60.0,
        }
    }
}

/// Why a configuration could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ConfigLoadError {
    /// The file could not be read.
    #[error("cannot read learner config {path}: {source}")]
    Io {
        /// The path that was read.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML is malformed or names an unknown field.
    #[error("invalid learner config: {0}")]
    Toml(#[from] toml::de::Error),
    /// A value is out of its range.
    #[error("invalid learner config: {0}")]
    Invalid(String),
}

impl LearnerConfig {
    /// A digest of every field (FNV-1a 64 of the bincode encoding, as 16 hex
    /// digits): two configurations with the same digest learn alike. A
    /// checkpoint records the digest of the learner that wrote it
    /// ([`crate::checkpoint::CheckpointContext`]).
    ///
    /// ```
    /// use sge_learner::LearnerConfig;
    /// let a = LearnerConfig::default();
    /// let mut b = a.clone();
    /// assert_eq!(a.digest(), b.digest());
    /// b.initial_q += 0.5;
    /// assert_ne!(a.digest(), b.digest());
    /// ```
    pub fn digest(&self) -> String {
        let bytes =
            bincode::serde::encode_to_vec(self, bincode::config::standard()).unwrap_or_default();
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        format!("{h:016x}")
    }

    /// Parses a TOML document; missing fields keep their defaults.
    pub fn from_toml_str(s: &str) -> Result<Self, ConfigLoadError> {
        let cfg: Self = toml::from_str(s)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Parses a TOML document over `self`: the fields it names replace those
    /// of `self`, the others keep `self`'s values (not the spec defaults).
    pub fn overlay_toml_str(&self, s: &str) -> Result<Self, ConfigLoadError> {
        let patch: toml::Table = toml::from_str(s)?;
        let mut base =
            toml::Table::try_from(self).map_err(|e| ConfigLoadError::Invalid(e.to_string()))?;
        for (k, v) in patch {
            base.insert(k, v);
        }
        let cfg: Self = base.try_into()?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Loads a TOML file.
    pub fn load(path: &std::path::Path) -> Result<Self, ConfigLoadError> {
        let s = std::fs::read_to_string(path).map_err(|source| ConfigLoadError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&s)
    }

    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), ConfigLoadError> {
        let bad = |what: &str| Err(ConfigLoadError::Invalid(what.to_owned()));
        let unit = |x: f64| (0.0..=1.0).contains(&x);
        if !(0.0..=1.0).contains(&self.percept_threshold) {
            return bad("percept_threshold must be in [0, 1]");
        }
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return bad("alpha must be in (0, 1]");
        }
        if !unit(self.gamma) || !unit(self.p_terminate) || !unit(self.drive_initial) {
            return bad("gamma, p_terminate and drive_initial must be in [0, 1]");
        }
        if !(self.tick_s > 0.0 && self.tick_s.is_finite()) {
            return bad("tick_s must be a positive number of seconds");
        }
        if !(self.action_seconds > 0.0 && self.action_seconds.is_finite()) {
            return bad("action_seconds must be positive");
        }
        if self.location_grid_mm.is_nan() || self.location_grid_mm <= 0.0 {
            return bad("location_grid_mm must be positive");
        }
        for (name, v) in [
            ("drive_drift", self.drive_drift),
            ("novelty_t_max_s", self.novelty_t_max_s),
            ("behavior_weight", self.behavior_weight),
            ("social_boost", self.social_boost),
            ("belief_timeout_s", self.belief_timeout_s),
            ("shaping_weight", self.shaping_weight),
            ("feedback_window_s", self.feedback_window_s),
            ("idle_cue_interval_s", self.idle_cue_interval_s),
            ("merge_radius_mm", self.merge_radius_mm),
            ("social_trigger_timeout_s", self.social_trigger_timeout_s),
            ("pre_label_timeout_s", self.pre_label_timeout_s),
            ("expression_seconds", self.expression_seconds),
            ("ready_pause_s", self.ready_pause_s),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(ConfigLoadError::Invalid(format!(
                    "{name} must be a finite number >= 0"
                )));
            }
        }
        if self.max_steps == 0 {
            return bad("max_steps must be at least 1");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_spec_defaults() {
        let c = LearnerConfig::default();
        assert_eq!(c.percept_threshold, 0.5); // R1.1
        assert_eq!(c.location_grid_mm, 50.0); // R1.3
        assert_eq!(c.belief_timeout_s, 1.0); // R1.5
        assert_eq!(c.initial_q, 0.1); // R3.2
        assert_eq!((c.max_steps, c.p_terminate), (10, 0.05)); // R3.3
        assert_eq!((c.alpha, c.gamma), (0.5, 0.9)); // R4.3
        assert_eq!((c.drive_initial, c.drive_drift), (0.5, 0.001)); // R5.1
        assert_eq!(c.novelty_t_max_s, 30.0); // R5.2
        assert_eq!(c.generalization_max_diff, 4); // R6.1
        assert_eq!((c.behavior_weight, c.social_boost), (1.0, 4.0)); // R7.4
        assert_eq!(c.action_seconds, 3.0); // R7.5
        assert_eq!(c.shaping_weight, 0.5); // R9.2
        c.validate().unwrap();
    }

    #[test]
    fn an_overlay_keeps_the_base_values_it_does_not_name() {
        let base = LearnerConfig {
            action_seconds: 20.0,
            ..LearnerConfig::default()
        };
        let c = base.overlay_toml_str("alpha = 0.25").unwrap();
        assert_eq!((c.alpha, c.action_seconds), (0.25, 20.0));
        assert!(base.overlay_toml_str("alpah = 1").is_err());
    }

    #[test]
    fn out_of_range_values_are_rejected() {
        assert!(LearnerConfig::from_toml_str("alpha = 0.0").is_err());
        assert!(LearnerConfig::from_toml_str("gamma = 1.5").is_err());
        assert!(LearnerConfig::from_toml_str("tick_s = -1.0").is_err());
        assert!(LearnerConfig::from_toml_str("max_steps = 0").is_err());
    }
}
