//! # Examples
//!
//! ```
//! use sge_hal::puzzle_box::{BoxSpec, PuzzleBox};
//!
//! // The paper's box (hal/boxes/paper.toml, embedded); any other box file
//! // loads with `BoxSpec::load(path)` or `BoxSpec::from_toml_str(text)`.
//! let spec = BoxSpec::paper();
//! let mut puzzle = PuzzleBox::new(spec.clone());
//! assert_eq!(puzzle.value("lid"), Some("closed"));
//!
//! // Slider and switch both left while the light is white: the lid opens (R10.2).
//! puzzle.apply("Slider-Left")?;
//! let outcome = puzzle.apply("Switch-Left")?;
//! assert_eq!(spec.changed_names(outcome.changed), ["switch", "lid"]);
//! assert_eq!(puzzle.value("lid"), Some("open"));
//!
//! // An action that changes nothing is still an action.
//! let again = puzzle.apply("Switch-Left")?;
//! assert!(!again.changed_anything());
//!
//! // What the robot perceives: one observation per part, sorted by name.
//! let lid = puzzle.observe().into_iter().find(|o| o.object == "lid").unwrap();
//! assert_eq!(lid.percept("state"), Some("open"));
//! assert_eq!(lid.percept("type"), Some("lid"));
//!
//! // Planning over the model without touching the simulator:
//! let blue = spec.matcher([("light", "blue")])?;
//! let path = spec
//!     .shortest_path(&spec.initial_state(), |_, s| blue.matches(s), 10)?
//!     .unwrap();
//! assert_eq!(path.len(), 4); // four button presses
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The puzzle box as data plus a simulator (SGE-SPEC R10.1–R10.3).
//!
//! A box is a rules table loaded from a TOML file ([`BoxSpec`]; format in
//! `hal/boxes/README.md`): state variables with value lists, the robot's
//! actions and their effects, rules run to a fixed point after every action,
//! the perceivable objects with their percepts, and the teacher's label
//! words. Nothing here is specific to one box: the paper's box
//! ([`BoxSpec::paper`]) and the lever cabinet ([`BoxSpec::lever`]) run through
//! the same code.
//!
//! - [`BoxSpec::step`] is the pure transition function planners use;
//!   [`PuzzleBox`] owns a current [`BoxState`] and applies actions through it.
//! - [`BoxState`] is a `Copy` array of value indices, hashed by value.
//! - [`BoxSpec::shortest_path`] and [`BoxSpec::reachable`] search the model
//!   breadth-first (simulated teachers, post-evaluation suites, R10.7).

mod plan;
mod sim;
mod spec;
mod state;

pub use sim::{ActionError, ActionOutcome, ObjectObservation, PuzzleBox};
pub use spec::{
    ActionSpec, Binding, BoxLoadError, BoxSpec, Effect, LabelSpec, ObjectSpec, PerceptSource,
    PerceptSpec, RuleSpec, StateMatcher, VariableSpec, BOX_FORMAT_VERSION,
    DEFAULT_MAX_RULE_FIRINGS, LEVER_BOX_TOML, PAPER_BOX_TOML,
};
pub use state::{BoxState, ChangedVars, StateError, MAX_VALUES, MAX_VARIABLES};

#[cfg(test)]
mod tests;
