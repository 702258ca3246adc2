//! `sge-core`: belief maintenance and the Socially Guided Exploration
//! learner in one process, on one thread, without locks.
//!
//! The core subscribes to `sge/mocap/frame`, `sge/camera/detections`,
//! `sge/sim/sound`, `sge/speech/utterance` and `sge/motor/status`; turns
//! observations into percept readings as a perception TOML file says
//! ([`perception`]); drives the learner ([`sge_learner::Learner`]) with
//! learner time = monotonic seconds since start; and publishes
//! `sge/motor/command`, `sge/belief/state`, `sge/face/cue`,
//! `sge/learner/event` and `sge/core/heartbeat` ([`core`]). The task set is
//! checkpointed whenever it changes and restored at start. [`run()`] is the
//! loop (WaitSet or busy-poll); `main.rs` is only the command line.
//!
//! All state lives in [`Core`], owned by the thread that calls
//! [`Core::step`]; the subscribers live in [`Inputs`] so a WaitSet can hold
//! their listeners meanwhile.
//!
//! # Examples
//!
//! Feed the core a mocap frame of the paper box and let it decide:
//!
//! ```
//! use sge_core::{Core, CoreOptions, Inputs};
//! use sge_ipc::{topic, Publisher, Subscriber, TestPrefix};
//! use sge_types::{FixedStr, MocapFrame, MotorCommand, RigidBody};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-core-lib-doc", t.config())?;
//! let inputs = Inputs::create(&node)?;
//! let commands = Subscriber::create(&node, &topic::MOTOR_COMMAND)?;
//! let mut mocap = Publisher::create(&node, &topic::MOCAP_FRAME, 0)?;
//! let mut core = Core::new(&node, CoreOptions::paper_box()?)?;
//!
//! let mut frame = MocapFrame::new(1);
//! for (name, x) in [("button", -200.0), ("switch", -70.0), ("slider", 30.0), ("lid", 0.0)] {
//!     let y = if name == "lid" { 150.0 } else { 0.0 };
//!     frame.try_push(RigidBody::new(FixedStr::new(name)?, [x, y, 30.0], [0.0, 0.0, 0.0, 1.0], [0.0; 3]))?;
//! }
//! let mut decided = None;
//! for _ in 0..50 {
//!     mocap.send_copy(frame, sge_ipc::now_ns())?;
//!     core.step(&inputs, sge_ipc::now_ns());
//!     if let Some(s) = commands.receive()? {
//!         decided = Some(*s.payload());
//!         break;
//!     }
//!     std::thread::sleep(std::time::Duration::from_millis(20));
//! }
//! let command: MotorCommand = decided.expect("the core acts on what it sees");
//! assert!(sge_hal::puzzle_box::BoxSpec::paper().action_index(command.action.as_str()).is_some());
//! assert_eq!(command.deadline_ns - command.issued_at_ns, 2 * command.duration_ns);
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]
// Lock-free by construction: every blocking type and call is banned for this
// crate in services/core/clippy.toml, and these two lints make a use of one
// fail `cargo clippy`.
#![deny(clippy::disallowed_types, clippy::disallowed_methods)]

pub mod core;
pub mod run;

pub use crate::core::{Core, CoreCounters, CoreOptions, CoreSetupError, CoreSummary, Inputs};
pub use run::{run, CoreRunError, LoopOptions};
