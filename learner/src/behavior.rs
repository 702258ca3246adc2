//! The three learning behaviors and their arbitration (R7, paper §3.3, §3.7, Fig. 4).
//!
//! When the robot is idle the arbiter looks at which behaviors are available
//! (motivationally or socially), gives each available behavior its weight, adds
//! the social boost for a social trigger, and samples one by weight with the
//! learner's seeded RNG (R7.4). Social input is a suggestion, not an
//! interrupt. When nothing is available, Explore runs.
//!
//! # Examples
//! ```
//! use sge_learner::behavior::{Availability, Behavior};
//! use sge_learner::LearnerConfig;
//! let cfg = LearnerConfig::default();
//! let av = Availability { explore: true, social_mastery: true, ..Default::default() };
//! assert_eq!(av.weights(&cfg), [0.0, 5.0, 1.0]); // [Novelty, Mastery, Explore]: 1 + 4 for the social trigger
//! assert_eq!(Availability::default().choose(&cfg, 0.3), Behavior::Explore);
//! ```

use crate::config::LearnerConfig;

/// One of the three learning behaviors.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum Behavior {
    /// R7.1: make a task from the latest change.
    Novelty,
    /// R7.2: practise a relevant task.
    Mastery,
    /// R7.3: try an action.
    Explore,
}

impl Behavior {
    /// The behaviors in weight-vector order.
    pub const ALL: [Behavior; 3] = [Behavior::Novelty, Behavior::Mastery, Behavior::Explore];

    /// Lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            Behavior::Novelty => "novelty",
            Behavior::Mastery => "mastery",
            Behavior::Explore => "explore",
        }
    }
}

/// Which behaviors are available, and which have a social trigger.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Availability {
    /// R7.1: Novelty drive ≥ threshold and rising since the last transition.
    pub novelty: bool,
    /// R7.2: Mastery drive low and some task relevant.
    pub mastery: bool,
    /// R7.3: Novelty low or Mastery high.
    pub explore: bool,
    /// A label is pending ("Look Leo, it's X").
    pub social_novelty: bool,
    /// A task test is pending ("Leo, try to make it X").
    pub social_mastery: bool,
    /// An action suggestion is pending ("Leo, try to …").
    pub social_explore: bool,
}

impl Availability {
    /// R7.4: weight `behavior_weight` per motivationally available behavior,
    /// plus `social_boost` per social trigger, in [Novelty, Mastery, Explore] order.
    pub fn weights(&self, cfg: &LearnerConfig) -> [f64; 3] {
        let w = |motive: bool, social: bool| {
            let mut x = if motive { cfg.behavior_weight } else { 0.0 };
            if social {
                // A social trigger makes its behavior available at least with the base weight.
                x = x.max(cfg.behavior_weight) + cfg.social_boost;
            }
            x
        };
        [
            w(self.novelty, self.social_novelty),
            w(self.mastery, self.social_mastery),
            w(self.explore, self.social_explore),
        ]
    }

    /// Samples a behavior by weight; `u` is a uniform number in [0, 1).
    /// Explore when nothing is available (R7.4).
    pub fn choose(&self, cfg: &LearnerConfig, u: f64) -> Behavior {
        let w = self.weights(cfg);
        let total: f64 = w.iter().sum();
        if total <= 0.0 {
            return Behavior::Explore;
        }
        let mut x = u * total;
        for (b, wi) in Behavior::ALL.iter().zip(w) {
            if x < wi {
                return *b;
            }
            x -= wi;
        }
        // Rounding: the last behavior with weight.
        Behavior::ALL
            .iter()
            .zip(w)
            .rev()
            .find(|(_, wi)| *wi > 0.0)
            .map_or(Behavior::Explore, |(b, _)| *b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_available_means_explore() {
        // R7.4
        let cfg = LearnerConfig::default();
        for u in [0.0, 0.5, 0.999] {
            assert_eq!(Availability::default().choose(&cfg, u), Behavior::Explore);
        }
    }

    #[test]
    fn social_trigger_adds_the_boost() {
        // R7.4: weight 1 each, a social trigger adds 4.
        let cfg = LearnerConfig::default();
        let av = Availability {
            novelty: true,
            mastery: true,
            explore: true,
            social_explore: true,
            ..Default::default()
        };
        assert_eq!(av.weights(&cfg), [1.0, 1.0, 5.0]);
        // Sampling by weight: u in [0, 1/7) → Novelty, [1/7, 2/7) → Mastery, rest → Explore.
        assert_eq!(av.choose(&cfg, 0.1), Behavior::Novelty);
        assert_eq!(av.choose(&cfg, 0.2), Behavior::Mastery);
        assert_eq!(av.choose(&cfg, 0.3), Behavior::Explore);
        let no_boost = LearnerConfig {
            social_boost: 0.0,
            ..cfg
        };
        assert_eq!(av.weights(&no_boost), [1.0, 1.0, 1.0]);
    }
}
