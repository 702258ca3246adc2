//! The belief system: fired percepts merged into object beliefs with stable ids (R1.1–R1.5).
//!
//! Every update brings [`PerceptReading`]s: one percept's classification of one
//! observation, with its match value `m`. A reading fires when `m` reaches the
//! threshold (R1.1). Fired readings are grouped by their source (a rigid body
//! name, a camera track, …) and merged into beliefs: a source keeps the belief it
//! had; a new source joins the nearest belief within the merge radius that
//! reports at least one identity percept it reports too and agrees on every
//! such percept (R1.2), or starts a new belief with a fresh id. A missing
//! identity percept is no evidence: sources that share none stay apart.
//! Locations become a quantised `location` percept (R1.3). A belief not
//! refreshed for longer than its timeout is stale and leaves the state (R1.5).
//!
//! # Examples
//! ```
//! use sge_learner::belief::{BeliefStore, PerceptReading};
//! use sge_learner::{LearnerConfig, vocab::Vocabulary};
//! let cfg = LearnerConfig::default();
//! let mut vocab = Vocabulary::default();
//! let mut store = BeliefStore::new(&cfg);
//! let r = |percept, value, m| PerceptReading {
//!     source: "button", location_mm: Some([10.0, 0.0, 0.0]), percept, value, match_value: m,
//! };
//! let report = store.update(&mut vocab, 0.0, &[r("type", "button", 0.9), r("color", "red", 0.2)]);
//! assert_eq!((report.fired, report.below_threshold), (1, 1));
//! assert_eq!(store.snapshot(0.5).beliefs().len(), 1);
//! assert_eq!(store.snapshot(2.0).beliefs().len(), 0); // stale after 1 s (R1.5)
//! ```

use crate::config::LearnerConfig;
use crate::feature::FeatureMap;
use crate::state::{State, StateBelief};
use crate::vocab::{Symbol, Vocabulary};

pub use crate::belief_id::BeliefId;

/// One percept's evaluation of one observation (R1.1).
#[derive(Debug, Clone, Copy)]
pub struct PerceptReading<'a> {
    /// The observation's source: a tracked object name, a camera track id, …
    pub source: &'a str,
    /// Where the observation is, if known (mm).
    pub location_mm: Option<[f64; 3]>,
    /// The percept's name (`type`, `color`, `state`, …).
    pub percept: &'a str,
    /// The discrete value the percept reports.
    pub value: &'a str,
    /// The match value `m ∈ [0, 1]`.
    pub match_value: f32,
}

/// What one [`BeliefStore::update`] did with its readings.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PerceptionReport {
    /// Readings that fired and were merged.
    pub fired: u32,
    /// Readings whose match value was below the threshold.
    pub below_threshold: u32,
    /// Readings rejected as invalid (NaN/inf match or location, match outside `[0, 1]`, empty names).
    pub rejected: u32,
    /// Beliefs created by this update.
    pub new_beliefs: u32,
    /// The belief set changed: a percept value, a new belief, or a stale
    /// belief refreshed (an update that only confirms what is known is not a change).
    pub changed: bool,
}

/// An object belief: a collection of percept histories (R1.2).
#[derive(Debug, Clone)]
pub struct Belief {
    /// Stable id.
    pub id: BeliefId,
    /// Current discrete features (R1.3).
    pub features: FeatureMap,
    /// Sources merged into this belief.
    pub sources: Vec<Symbol>,
    /// Last known location (mm).
    pub location_mm: Option<[f64; 3]>,
    /// Learner-clock time of the last refresh (s).
    pub refreshed_at: f64,
    /// The grid cell of `location_mm` whose `location` value the features hold (R1.3).
    pub cell: Option<[i64; 3]>,
}

/// The belief set `B`.
#[derive(Debug, Clone)]
pub struct BeliefStore {
    beliefs: Vec<Belief>,
    next_id: u32,
    threshold: f32,
    merge_radius_mm: f64,
    grid_mm: f64,
    timeout_s: f64,
    location_feature: bool,
    location_percept: String,
    identity_percepts: Vec<String>,
    totals: PerceptionReport,
    /// Reused by every [`update`](Self::update): no allocation per call
    /// once they have grown to the largest update seen.
    scratch: Scratch,
}

/// The working buffers of [`BeliefStore::update`].
#[derive(Debug, Clone, Default)]
struct Scratch {
    /// Readings already grouped.
    done: Vec<bool>,
    /// The fired readings of the source at hand (indices into the readings).
    fired: Vec<usize>,
}

impl BeliefStore {
    /// An empty store configured by `cfg` (R1.1–R1.5 values).
    pub fn new(cfg: &LearnerConfig) -> Self {
        Self {
            beliefs: Vec::new(),
            next_id: 1,
            threshold: cfg.percept_threshold,
            merge_radius_mm: cfg.merge_radius_mm,
            grid_mm: cfg.location_grid_mm,
            timeout_s: cfg.belief_timeout_s,
            location_feature: cfg.location_feature,
            location_percept: cfg.location_percept.clone(),
            identity_percepts: cfg.identity_percepts.clone(),
            totals: PerceptionReport::default(),
            scratch: Scratch::default(),
        }
    }

    /// All beliefs, stale ones included.
    pub fn beliefs(&self) -> &[Belief] {
        &self.beliefs
    }

    /// Counters summed over every update.
    pub fn totals(&self) -> PerceptionReport {
        self.totals
    }

    /// The belief a source currently feeds.
    pub fn belief_of_source(&self, vocab: &Vocabulary, source: &str) -> Option<BeliefId> {
        let s = vocab.get(source)?;
        self.beliefs
            .iter()
            .find(|b| b.sources.contains(&s))
            .map(|b| b.id)
    }

    /// The first source name of a belief (for cues that name the object).
    pub fn source_name<'v>(&self, vocab: &'v Vocabulary, id: BeliefId) -> Option<&'v str> {
        let b = self.beliefs.iter().find(|b| b.id == id)?;
        b.sources.first().map(|s| vocab.name(*s))
    }

    /// Quantises a location to the grid (R1.3) and renders it as a value.
    fn cell(&self, loc: [f64; 3]) -> [i64; 3] {
        loc.map(|x| (x / self.grid_mm).round() as i64)
    }

    /// Merges one update's readings at learner time `now` (R1.1–R1.3).
    pub fn update(
        &mut self,
        vocab: &mut Vocabulary,
        now: f64,
        readings: &[PerceptReading<'_>],
    ) -> PerceptionReport {
        let mut report = PerceptionReport::default();
        // Group by source in the order sources first appear: deterministic.
        let Scratch {
            mut done,
            mut fired,
        } = std::mem::take(&mut self.scratch);
        done.clear();
        done.resize(readings.len(), false);
        for i in 0..readings.len() {
            if done[i] {
                continue;
            }
            let source = readings[i].source;
            fired.clear();
            let mut location = None;
            for (j, r) in readings.iter().enumerate().skip(i) {
                if done[j] || r.source != source {
                    continue;
                }
                done[j] = true;
                let loc_ok = r
                    .location_mm
                    .is_none_or(|l| l.iter().all(|x| x.is_finite()));
                if !r.match_value.is_finite()
                    || !(0.0..=1.0).contains(&r.match_value)
                    || !loc_ok
                    || r.percept.is_empty()
                    || r.source.is_empty()
                {
                    report.rejected += 1;
                    continue;
                }
                if r.match_value < self.threshold {
                    report.below_threshold += 1;
                    continue;
                }
                report.fired += 1;
                if r.location_mm.is_some() {
                    location = r.location_mm;
                }
                // Keep only the best-matching reading per percept.
                if let Some(k) = fired.iter().position(|&f| readings[f].percept == r.percept) {
                    if r.match_value > readings[fired[k]].match_value {
                        fired[k] = j;
                    }
                } else {
                    fired.push(j);
                }
            }
            if fired.is_empty() {
                continue;
            }
            let src = vocab.intern(source);
            let idx = self.find_or_create(vocab, src, location, readings, &fired, &mut report);
            let cell = location.map(|l| self.cell(l));
            let was_stale = now - self.beliefs[idx].refreshed_at > self.timeout_s;
            let b = &mut self.beliefs[idx];
            let mut changed = was_stale;
            for r in fired.iter().map(|&f| &readings[f]) {
                let k = vocab.intern(r.percept);
                let v = vocab.intern(r.value);
                changed |= b.features.set(k, v);
            }
            if let (Some(l), Some(c)) = (location, cell) {
                b.location_mm = Some(l);
                // The value is rendered and interned only when the cell
                // changes: not once per sample.
                if self.location_feature && b.cell != Some(c) {
                    let k = vocab.intern(&self.location_percept);
                    let v = vocab.intern(&format!("({},{},{})", c[0], c[1], c[2]));
                    changed |= b.features.set(k, v);
                    b.cell = Some(c);
                }
            }
            b.refreshed_at = now;
            report.changed |= changed;
        }
        self.scratch = Scratch { done, fired };
        self.totals.fired += report.fired;
        self.totals.below_threshold += report.below_threshold;
        self.totals.rejected += report.rejected;
        self.totals.new_beliefs += report.new_beliefs;
        report
    }

    fn find_or_create(
        &mut self,
        vocab: &mut Vocabulary,
        src: Symbol,
        location: Option<[f64; 3]>,
        readings: &[PerceptReading<'_>],
        fired: &[usize],
        report: &mut PerceptionReport,
    ) -> usize {
        if let Some(i) = self.beliefs.iter().position(|b| b.sources.contains(&src)) {
            return i;
        }
        // R1.2: spatial proximity + similarity on the identity percepts.
        if let Some(loc) = location {
            let mut best: Option<(usize, f64)> = None;
            for (i, b) in self.beliefs.iter().enumerate() {
                let Some(bl) = b.location_mm else { continue };
                let d = ((bl[0] - loc[0]).powi(2)
                    + (bl[1] - loc[1]).powi(2)
                    + (bl[2] - loc[2]).powi(2))
                .sqrt();
                if d > self.merge_radius_mm {
                    continue;
                }
                // Proximity alone never merges: both must report at least
                // one identity percept, and agree on every one both report.
                // A percept missing on either side is no evidence either
                // way, so sources sharing no identity percept (a box whose
                // parts have no `type`) stay apart, whatever the names.
                let mut shared = 0usize;
                let agrees = self.identity_percepts.iter().all(|p| {
                    let Some(k) = vocab.get(p) else { return true };
                    let mine = b.features.get(k);
                    let theirs = fired
                        .iter()
                        .map(|&f| &readings[f])
                        .find(|r| r.percept == p)
                        .map(|r| vocab.get(r.value));
                    match (mine, theirs) {
                        (Some(m), Some(t)) => {
                            shared += 1;
                            Some(m) == t
                        }
                        _ => true,
                    }
                });
                if agrees && shared > 0 && best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((i, d));
                }
            }
            if let Some((i, _)) = best {
                self.beliefs[i].sources.push(src);
                return i;
            }
        }
        let id = BeliefId(self.next_id);
        self.next_id += 1;
        report.new_beliefs += 1;
        self.beliefs.push(Belief {
            id,
            features: FeatureMap::new(),
            sources: vec![src],
            location_mm: location,
            refreshed_at: f64::NEG_INFINITY,
            cell: None,
        });
        self.beliefs.len() - 1
    }

    /// True when belief `b` is stale at time `now` (R1.5).
    pub fn is_stale(&self, b: &Belief, now: f64) -> bool {
        now - b.refreshed_at > self.timeout_s
    }

    /// The state: a snapshot of the fresh beliefs (R1.4, R1.5).
    pub fn snapshot(&self, now: f64) -> State {
        State::new(
            self.beliefs
                .iter()
                .filter(|b| !self.is_stale(b, now))
                .map(|b| StateBelief {
                    id: b.id,
                    features: b.features.clone(),
                })
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading<'a>(
        source: &'a str,
        loc: [f64; 3],
        percept: &'a str,
        value: &'a str,
    ) -> PerceptReading<'a> {
        PerceptReading {
            source,
            location_mm: Some(loc),
            percept,
            value,
            match_value: 1.0,
        }
    }

    #[test]
    fn ids_are_stable_and_sources_merge_by_proximity() {
        // R1.2: two sources near each other with the same type are one belief (Fig. 2).
        let cfg = LearnerConfig::default();
        let mut v = Vocabulary::default();
        let mut s = BeliefStore::new(&cfg);
        s.update(
            &mut v,
            0.0,
            &[reading("vicon:led", [0.0, 0.0, 0.0], "type", "light")],
        );
        s.update(
            &mut v,
            0.1,
            &[
                reading("camera:led", [20.0, 0.0, 0.0], "type", "light"),
                reading("camera:led", [20.0, 0.0, 0.0], "color", "red"),
                reading("vicon:slider", [500.0, 0.0, 0.0], "type", "slider"),
            ],
        );
        assert_eq!(s.beliefs().len(), 2);
        let led = s.belief_of_source(&v, "camera:led").unwrap();
        assert_eq!(Some(led), s.belief_of_source(&v, "vicon:led"));
        let st = s.snapshot(0.2);
        let b = st.belief(led).unwrap();
        assert_eq!(b.features.get(v.get("color").unwrap()), v.get("red"));
        // A different type at the same place is not merged.
        s.update(
            &mut v,
            0.2,
            &[reading("camera:hand", [10.0, 0.0, 0.0], "type", "hand")],
        );
        assert_eq!(s.beliefs().len(), 3);
    }

    #[test]
    fn parts_without_an_identity_percept_stay_apart() {
        // R1.2: five parts 40 mm apart (inside the 100 mm merge radius), none
        // with a `type` percept: five beliefs, not one.
        let cfg = LearnerConfig::default();
        let mut v = Vocabulary::default();
        let mut s = BeliefStore::new(&cfg);
        let names = ["knob", "dial", "lamp", "door", "bell"];
        let readings: Vec<PerceptReading<'_>> = names
            .iter()
            .enumerate()
            .map(|(i, n)| reading(n, [40.0 * i as f64, 0.0, 0.0], "state", "off"))
            .collect();
        s.update(&mut v, 0.0, &readings);
        assert_eq!(s.beliefs().len(), 5);
        let ids: std::collections::BTreeSet<_> = names
            .iter()
            .map(|n| s.belief_of_source(&v, n).unwrap())
            .collect();
        assert_eq!(ids.len(), 5);
        // Another identity percept works the same way: agreeing on `shape`
        // merges when `shape` is what the configuration names; a source
        // without it stays apart.
        let cfg = LearnerConfig {
            identity_percepts: vec!["shape".into()],
            ..LearnerConfig::default()
        };
        let mut s = BeliefStore::new(&cfg);
        s.update(
            &mut v,
            0.0,
            &[reading("vicon:a", [0.0; 3], "shape", "round")],
        );
        s.update(
            &mut v,
            0.1,
            &[
                reading("camera:a", [10.0, 0.0, 0.0], "shape", "round"),
                reading("camera:b", [20.0, 0.0, 0.0], "color", "red"),
            ],
        );
        assert_eq!(
            s.belief_of_source(&v, "vicon:a"),
            s.belief_of_source(&v, "camera:a")
        );
        assert_ne!(
            s.belief_of_source(&v, "vicon:a"),
            s.belief_of_source(&v, "camera:b")
        );
    }

    #[test]
    fn only_news_counts_as_a_change() {
        // A reading that confirms the known value is not a change of the
        // belief set; a new value, a new belief and a stale belief's return are.
        let cfg = LearnerConfig::default();
        let mut v = Vocabulary::default();
        let mut s = BeliefStore::new(&cfg);
        let r = |value| reading("a", [0.0; 3], "state", value);
        assert!(s.update(&mut v, 0.0, &[r("on")]).changed, "new belief");
        assert!(!s.update(&mut v, 0.5, &[r("on")]).changed, "confirmation");
        assert!(s.update(&mut v, 0.6, &[r("off")]).changed, "new value");
        assert!(
            s.update(&mut v, 5.0, &[r("off")]).changed,
            "stale belief refreshed"
        );
    }

    #[test]
    fn locations_are_quantised() {
        // R1.3: the same place (within the grid) gives the same value.
        let cfg = LearnerConfig::default();
        let mut v = Vocabulary::default();
        let mut s = BeliefStore::new(&cfg);
        s.update(&mut v, 0.0, &[reading("a", [101.0, 0.0, 0.0], "type", "x")]);
        let f1 = s.snapshot(0.0).beliefs()[0].features.clone();
        s.update(
            &mut v,
            0.1,
            &[reading("a", [109.0, 4.0, -3.0], "type", "x")],
        );
        assert_eq!(s.snapshot(0.1).beliefs()[0].features, f1);
        assert_eq!(
            v.name(f1.get(v.get("location").unwrap()).unwrap()),
            "(2,0,0)"
        );
    }

    #[test]
    fn invalid_readings_are_counted_not_merged() {
        let cfg = LearnerConfig::default();
        let mut v = Vocabulary::default();
        let mut s = BeliefStore::new(&cfg);
        let mut bad = reading("a", [f64::NAN, 0.0, 0.0], "type", "x");
        let rep = s.update(&mut v, 0.0, &[bad]);
        assert_eq!(rep.rejected, 1);
        bad.location_mm = None;
        bad.match_value = f32::INFINITY;
        assert_eq!(s.update(&mut v, 0.0, &[bad]).rejected, 1);
        bad.match_value = 1.5;
        assert_eq!(s.update(&mut v, 0.0, &[bad]).rejected, 1);
        assert_eq!(s.beliefs().len(), 0);
        assert_eq!(s.totals().rejected, 3);
    }

    #[test]
    fn stale_beliefs_leave_the_state() {
        // R1.5: a dead sensor shows up as a belief leaving the state.
        let cfg = LearnerConfig::default();
        let mut v = Vocabulary::default();
        let mut s = BeliefStore::new(&cfg);
        s.update(
            &mut v,
            0.0,
            &[
                reading("a", [0.0; 3], "type", "x"),
                reading("b", [900.0, 0.0, 0.0], "type", "y"),
            ],
        );
        s.update(&mut v, 0.9, &[reading("b", [900.0, 0.0, 0.0], "type", "y")]);
        assert_eq!(s.snapshot(0.95).beliefs().len(), 2);
        let st = s.snapshot(1.5);
        assert_eq!(st.beliefs().len(), 1);
        assert_eq!(st.beliefs()[0].id, s.belief_of_source(&v, "b").unwrap());
    }
}
