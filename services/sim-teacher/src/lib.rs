//! # sge-sim-teacher
//!
//! Simulated teachers (SGE-SPEC R9, R10.5; paper §4.2, §5.2, Tables 3–4).
//!
//! A simulated teacher sees what a person in the room sees — the box, the
//! robot's actions and its transparency cues — never the learner's internals.
//! It teaches its goals in order (T_Blue, then T_Open, optionally T_Song) by
//! planning on its own model of the box: it suggests the next useful action,
//! labels a goal state when it is reached, tests what it has labelled, and
//! gives feedback by whether the robot's action moved the box toward the goal.
//! Its sentences are text in the R9 grammar, parsed by the same parser as the
//! speech service's.
//!
//! **Rates** (Table 3): each kind of utterance has a rate per robot action;
//! a token bucket per kind fills by its rate at every robot action and an
//! utterance of that kind is made when the bucket holds a whole token and the
//! moment has something to say (a useful action to suggest, a state to label,
//! a labelled goal to test, progress to praise). **Timing** (Table 4): each
//! utterance is placed in one of the paper's contexts, drawn with the
//! table's proportions — after the robot's eye contact (the action finished),
//! after a facial expression, or during the action (the teacher then predicts
//! the action's result from its box model).
//!
//! The same teacher runs in process (`sge_sim::session`, `sge session`,
//! `sge experiment`) and as the `sge-teacher` process, which feeds it what
//! the graph's topics show; so it lives below both.
//!
//! # Examples
//! ```
//! use sge_hal::puzzle_box::{BoxSpec, PuzzleBox};
//! use sge_sim_teacher::{Seen, SessionTeacher, SimulatedTeacher, TeacherConfig, TeacherStyle};
//! let spec = BoxSpec::paper();
//! let state = PuzzleBox::new(spec.clone()).state();
//! let mut teacher = SimulatedTeacher::new(TeacherConfig::style(TeacherStyle::Paper), &spec, 3).unwrap();
//! let mut said = Vec::new();
//! for i in 0..40 {
//!     let now = f64::from(i) * 3.0;
//!     teacher.see(now, &spec, Seen::ActionStarted { action: 0 });
//!     teacher.see(now + 2.0, &spec, Seen::ActionEnded { action: 0, before: state.clone(), after: state.clone() });
//!     teacher.speak(now + 2.5, &spec, &state, &mut said);
//! }
//! // Every sentence is in the box's R9 grammar.
//! let grammar = sge_hal::speech::grammar::Grammar::paper();
//! assert!(!said.is_empty());
//! assert!(said.iter().all(|s| grammar.parse(s).is_ok()), "{said:?}");
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

use sge_hal::puzzle_box::{BoxSpec, BoxState};
use sge_learner::TransparencyCue;

mod teacher;

pub use teacher::{
    Contexts, Rates, SimulatedTeacher, TeacherConfig, TeacherNewError, TeacherStyle, UnknownStyle,
};

/// What a person in the room sees happen.
#[derive(Debug, Clone, PartialEq)]
pub enum Seen<'a> {
    /// The robot starts an action.
    ActionStarted {
        /// Action index in the box's actions.
        action: usize,
    },
    /// The robot's action is done and the box shows its result.
    ActionEnded {
        /// Action index.
        action: usize,
        /// The box before.
        before: BoxState,
        /// The box after.
        after: BoxState,
    },
    /// The robot's face or gaze shows a cue (R8).
    Cue(&'a TransparencyCue),
}

/// A teacher in the room: sees, and speaks sentences of the R9 grammar.
pub trait SessionTeacher {
    /// Something visible happened at `now`.
    fn see(&mut self, now: f64, spec: &BoxSpec, seen: Seen<'_>);
    /// Sentences to say at `now`, appended to `out`.
    fn speak(&mut self, now: f64, spec: &BoxSpec, state: &BoxState, out: &mut Vec<String>);
}
