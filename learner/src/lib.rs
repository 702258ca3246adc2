//! # sge-learner
//!
//! The Socially Guided Exploration learner of Thomaz & Breazeal (2008) as a
//! pure library: object beliefs from percepts (R1), goals inferred from state
//! changes (R2), Task Option Policies over state patterns (R3) improved by
//! intra-option Q-learning on every experience (R4), the Novelty and Mastery
//! drives (R5), task generalization (R6), the Novelty / Mastery / Explore
//! behaviors and their socially boosted arbitration (R7), transparency cues
//! (R8) and the human's scaffolding (R9). Rule ids refer to `SGE-SPEC.md`.
//!
//! No IPC, no threads, no clock of its own: time is passed in, randomness comes
//! from a seed, so a session replays bit for bit from its inputs. The learner
//! knows nothing of boxes, colours or lids — only percepts and actions by name.
//!
//! # Examples
//! ```
//! use sge_learner::{ActionSpec, Learner, LearnerConfig, PerceptReading, Scaffold};
//! let actions = vec![ActionSpec::new("Press", Some("button"))];
//! let mut leo = Learner::new(LearnerConfig::default(), actions, 1).unwrap();
//! let r = [PerceptReading { source: "button", location_mm: Some([0.0; 3]), percept: "type", value: "button", match_value: 1.0 }];
//! leo.perceive(0.0, &r);
//! leo.hear(0.0, Scaffold::SuggestAction { action: "Press".into() });
//! let d = leo.advance(0.0).expect("idle: it acts");
//! assert!(d.suggested); // the suggestion was the only available trigger
//! ```

#![forbid(unsafe_code)]

pub mod behavior;
pub mod belief;
mod belief_id;
pub mod checkpoint;
pub mod config;
pub mod drives;
pub mod event;
pub mod feature;
pub mod generalize;
pub mod goal;
pub mod learner;
pub mod scaffold;
pub mod state;
pub mod task;
pub mod testing;
pub mod transparency;
pub mod vocab;

pub use behavior::Behavior;
pub use belief::{BeliefId, PerceptReading};
pub use config::LearnerConfig;
pub use event::{EventKind, LearnerEvent};
pub use goal::{Goal, GoalBelief};
pub use learner::{ActionSpec, Decision, Learner};
pub use scaffold::{Polarity, Scaffold};
pub use task::{Task, TaskId};
pub use transparency::{CueKind, TransparencyCue};
