//! Conversions between the learner's types and the wire types: utterances to
//! scaffolding acts, learner events to `sge::LearnerEvent`, cues to
//! `sge::FaceCue`, beliefs to `sge::BeliefState`.
//!
//! Everything from the wire is validated (enum bytes, UTF-8, counts); a bad
//! field is a [`WireError`], never a panic.
//!
//! # Examples
//!
//! ```
//! use sge_step::wire::scaffold_of;
//! use sge_learner::Scaffold;
//! use sge_types::{FixedStr, ScaffoldAct, ScaffoldKind, Utterance};
//!
//! let mut act = ScaffoldAct::new(ScaffoldKind::TaskLabel);
//! act.try_push_label(FixedStr::new("blue").unwrap()).unwrap();
//! let utterance = Utterance { act, ..Utterance::EMPTY };
//! let (point, scaffold) = scaffold_of(&utterance).unwrap();
//! assert_eq!(point, None);
//! assert_eq!(scaffold, Scaffold::Label { labels: vec!["blue".into()] });
//! ```

use sge_learner::transparency::CueKind;
use sge_learner::{Behavior, Learner, Polarity, Scaffold};
use sge_types::belief::{MAX_BELIEFS, MAX_PERCEPTS};
use sge_types::learner::NO_TASK;
use sge_types::{
    BeliefSnapshot, BeliefState, FixedStr, LearnerBehavior, PerceptValue, ScaffoldKind,
    TransparencyCue, Utterance,
};

/// A wire sample with a field that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    /// An enum byte outside the documented values.
    #[error("unknown {field} value {value}")]
    UnknownEnum {
        /// The field.
        field: &'static str,
        /// The byte.
        value: u8,
    },
    /// A string field that is not valid UTF-8.
    #[error("{0} is not valid UTF-8")]
    BadUtf8(&'static str),
    /// A field the kind needs is empty.
    #[error("{0} is empty")]
    Missing(&'static str),
}

fn text<'a, const N: usize>(s: &'a FixedStr<N>, field: &'static str) -> Result<&'a str, WireError> {
    s.try_as_str().map_err(|_| WireError::BadUtf8(field))
}

fn first_label(u: &Utterance) -> Result<String, WireError> {
    let l = u.act.labels().first().ok_or(WireError::Missing("labels"))?;
    Ok(text(l, "label")?.to_owned())
}

/// The scaffolding act of an utterance, and the object pointed at if the act
/// carries a `point_target` besides another kind (the caller hears the
/// point first).
///
/// # Errors
/// [`WireError`] for an unknown kind, invalid UTF-8, or a missing label or
/// action.
pub fn scaffold_of(u: &Utterance) -> Result<(Option<String>, Scaffold), WireError> {
    let kind = u.act.kind().map_err(|e| WireError::UnknownEnum {
        field: "ScaffoldAct.kind",
        value: e.0,
    })?;
    let target = text(&u.act.point_target, "point_target")?;
    let scaffold = match kind {
        ScaffoldKind::DidNotParse => Scaffold::DidNotParse {
            text: text(&u.text, "text")?.to_owned(),
        },
        ScaffoldKind::ActionSuggestion => {
            let action = text(&u.act.action, "action")?;
            if action.is_empty() {
                return Err(WireError::Missing("action"));
            }
            Scaffold::SuggestAction {
                action: action.to_owned(),
            }
        }
        ScaffoldKind::TaskLabel => {
            let mut labels = Vec::with_capacity(u.act.labels().len());
            for l in u.act.labels() {
                labels.push(text(l, "label")?.to_owned());
            }
            if labels.is_empty() {
                return Err(WireError::Missing("labels"));
            }
            Scaffold::Label { labels }
        }
        ScaffoldKind::TaskTest => Scaffold::Test {
            label: first_label(u)?,
        },
        ScaffoldKind::PositiveFeedback => Scaffold::Feedback(Polarity::Positive),
        ScaffoldKind::NegativeFeedback => Scaffold::Feedback(Polarity::Negative),
        ScaffoldKind::PreLabel => Scaffold::PreLabel {
            label: first_label(u)?,
        },
        ScaffoldKind::Point => {
            if target.is_empty() {
                return Err(WireError::Missing("point_target"));
            }
            return Ok((
                None,
                Scaffold::Point {
                    object: target.to_owned(),
                },
            ));
        }
        ScaffoldKind::Query => Scaffold::Query {
            label: first_label(u)?,
        },
    };
    let point = (!target.is_empty()).then(|| target.to_owned());
    Ok((point, scaffold))
}

/// The wire behavior of a learner behavior.
pub fn behavior(b: Option<Behavior>) -> LearnerBehavior {
    match b {
        None => LearnerBehavior::None,
        Some(Behavior::Novelty) => LearnerBehavior::Novelty,
        Some(Behavior::Mastery) => LearnerBehavior::Mastery,
        Some(Behavior::Explore) => LearnerBehavior::Explore,
    }
}

/// The wire cue of a learner cue.
pub fn cue(kind: CueKind) -> TransparencyCue {
    match kind {
        CueKind::LookAtObject => TransparencyCue::LookAtObject,
        CueKind::GazeFollowHuman => TransparencyCue::GazeFollowHuman,
        CueKind::LookToHuman => TransparencyCue::LookToHuman,
        CueKind::GlanceToHuman => TransparencyCue::GlanceToHuman,
        CueKind::EyeContact => TransparencyCue::EyeContact,
        CueKind::Nod => TransparencyCue::Nod,
        CueKind::Shake => TransparencyCue::Shake,
        CueKind::NodHappy => TransparencyCue::NodHappy,
        CueKind::Confusion => TransparencyCue::Confusion,
        CueKind::Surprise => TransparencyCue::Surprise,
        CueKind::Concentration => TransparencyCue::Concentration,
        CueKind::Happy => TransparencyCue::Happy,
        CueKind::Sad => TransparencyCue::Sad,
        CueKind::Blink => TransparencyCue::Blink,
        CueKind::GazeShift => TransparencyCue::GazeShift,
        CueKind::BodyMotion => TransparencyCue::BodyMotion,
    }
}

/// A string for a wire field: cut at a character boundary to fit.
pub fn fit<const N: usize>(s: &str) -> FixedStr<N> {
    let mut end = s.len().min(N);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    // A NUL inside would be refused: keep the part before it.
    let cut = &s[..end];
    let cut = cut.split('\0').next().unwrap_or_default();
    FixedStr::new(cut).unwrap_or_default()
}

/// A task id on the wire.
pub fn task_id(t: Option<sge_learner::TaskId>) -> u32 {
    t.map_or(NO_TASK, |t| t.0)
}

/// FNV-1a, 64 bit: a stable hash (the same in every run and process).
#[derive(Debug, Clone, Copy)]
pub struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    /// Mixes `bytes` in.
    pub fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// The hash.
    pub fn finish(self) -> u64 {
        self.0
    }
}

/// Counters of a belief snapshot: what did not fit the wire.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SnapshotStats {
    /// Beliefs left out (more than 16).
    pub beliefs_dropped: u32,
    /// Percepts left out (more than 16 per belief, or a name or value longer
    /// than 16 bytes).
    pub percepts_dropped: u32,
}

/// Writes the learner's beliefs at learner time `now_s` into `out` (fresh
/// ones first, then stale ones, at most 16 × 16); `state_id` is a stable
/// hash of the fresh beliefs (ids and features by name). Allocates nothing.
pub fn snapshot(learner: &Learner, now_s: f64, out: &mut BeliefState) -> SnapshotStats {
    let mut stats = SnapshotStats::default();
    let store = learner.beliefs();
    let vocab = learner.vocab();
    let mut hash = Fnv::default();
    out.belief_count = 0;
    out._pad = 0;
    for stale_pass in [false, true] {
        for b in store.beliefs() {
            if store.is_stale(b, now_s) != stale_pass {
                continue;
            }
            if !stale_pass {
                hash.write(&b.id.0.to_le_bytes());
            }
            let mut snap = BeliefSnapshot::new(b.id.0);
            snap.stale = u8::from(stale_pass);
            for &(k, v) in b.features.iter() {
                let (name, value) = (vocab.name(k), vocab.name(v));
                if !stale_pass {
                    hash.write(name.as_bytes());
                    hash.write(&[0]);
                    hash.write(value.as_bytes());
                    hash.write(&[0]);
                }
                let fits = (snap.percept_count as usize) < MAX_PERCEPTS;
                match PerceptValue::new(name, value) {
                    Ok(p) if fits => {
                        // Cannot fail: capacity checked above.
                        let _ = snap.try_push(p);
                    }
                    _ => stats.percepts_dropped += 1,
                }
            }
            if (out.belief_count as usize) < MAX_BELIEFS {
                let _ = out.try_push(snap);
            } else {
                stats.beliefs_dropped += 1;
            }
        }
    }
    out.state_id = hash.finish();
    stats
}

#[cfg(test)]
mod tests {
    use super::*;
    use sge_learner::{ActionSpec, LearnerConfig, PerceptReading};
    use sge_types::ScaffoldAct;

    fn utterance(kind: ScaffoldKind) -> Utterance {
        Utterance {
            act: ScaffoldAct::new(kind),
            ..Utterance::EMPTY
        }
    }

    #[test]
    fn every_scaffold_kind_maps_and_garbage_is_an_error() {
        let mut u = utterance(ScaffoldKind::ActionSuggestion);
        assert_eq!(scaffold_of(&u), Err(WireError::Missing("action")));
        u.act.action = FixedStr::new("Button-Press").unwrap();
        u.act.point_target = FixedStr::new("button").unwrap();
        assert_eq!(
            scaffold_of(&u),
            Ok((
                Some("button".into()),
                Scaffold::SuggestAction {
                    action: "Button-Press".into()
                }
            ))
        );
        let mut t = utterance(ScaffoldKind::TaskTest);
        assert_eq!(scaffold_of(&t), Err(WireError::Missing("labels")));
        t.act
            .try_push_label(FixedStr::new("open").unwrap())
            .unwrap();
        assert_eq!(
            scaffold_of(&t).unwrap().1,
            Scaffold::Test {
                label: "open".into()
            }
        );
        assert_eq!(
            scaffold_of(&utterance(ScaffoldKind::NegativeFeedback))
                .unwrap()
                .1,
            Scaffold::Feedback(Polarity::Negative)
        );
        let mut p = utterance(ScaffoldKind::Point);
        assert!(scaffold_of(&p).is_err());
        p.act.point_target = FixedStr::new("lid").unwrap();
        assert_eq!(
            scaffold_of(&p),
            Ok((
                None,
                Scaffold::Point {
                    object: "lid".into()
                }
            ))
        );
        let mut bad = utterance(ScaffoldKind::DidNotParse);
        bad.act.kind = 200;
        assert_eq!(
            scaffold_of(&bad),
            Err(WireError::UnknownEnum {
                field: "ScaffoldAct.kind",
                value: 200
            })
        );
        let mut bad = utterance(ScaffoldKind::DidNotParse);
        bad.text.bytes[0] = 0xff;
        assert_eq!(scaffold_of(&bad), Err(WireError::BadUtf8("text")));
    }

    #[test]
    fn fit_cuts_at_char_boundaries() {
        assert_eq!(fit::<4>("abcdef"), "abcd");
        assert_eq!(fit::<3>("aéé"), "aé");
        assert_eq!(fit::<8>("a\0b"), "a");
        assert_eq!(cue(CueKind::BodyMotion).as_u8(), 15);
        assert_eq!(behavior(Some(Behavior::Explore)), LearnerBehavior::Explore);
    }

    #[test]
    fn snapshot_ids_are_stable_and_stale_beliefs_marked() {
        let mut a = Learner::new(
            LearnerConfig::default(),
            vec![ActionSpec::new("Press", Some("button"))],
            1,
        )
        .unwrap();
        let r = |v| PerceptReading {
            source: "button",
            location_mm: Some([0.0; 3]),
            percept: "state",
            value: v,
            match_value: 1.0,
        };
        a.perceive(0.0, &[r("off")]);
        let mut s1 = BeliefState::EMPTY;
        snapshot(&a, 0.0, &mut s1);
        assert_eq!(s1.beliefs().len(), 1);
        assert_eq!(s1.beliefs()[0].stale, 0);
        let mut again = BeliefState::EMPTY;
        snapshot(&a, 0.1, &mut again);
        assert_eq!(s1.state_id, again.state_id);
        a.perceive(0.2, &[r("on")]);
        let mut s2 = BeliefState::EMPTY;
        snapshot(&a, 0.2, &mut s2);
        assert_ne!(s1.state_id, s2.state_id);
        // R1.5: after the timeout the belief is stale, still published.
        let mut s3 = BeliefState::EMPTY;
        snapshot(&a, 5.0, &mut s3);
        assert_eq!(s3.beliefs()[0].stale, 1);
        assert_ne!(s3.state_id, s2.state_id);
        let p = s2.beliefs()[0].percepts();
        assert!(p.iter().any(|x| x.name == "state" && x.value == "on"));
    }
}

/// At most one warning per second per kind; the others are counted and
/// reported with the next warning.
#[derive(Debug, Clone, Copy, Default)]
pub struct RateLimit {
    next_ns: u64,
    suppressed: u64,
}

impl RateLimit {
    /// `Some(suppressed since the last warning)` if a warning may be
    /// logged at `now_ns`.
    pub fn allow(&mut self, now_ns: u64) -> Option<u64> {
        if now_ns >= self.next_ns {
            self.next_ns = now_ns.saturating_add(1_000_000_000);
            let s = self.suppressed;
            self.suppressed = 0;
            Some(s)
        } else {
            self.suppressed += 1;
            None
        }
    }
}
