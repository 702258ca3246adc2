//! [`SimManipulator`]: the manipulator of the simulated robot. `execute`
//! forwards the command to the simulator on `sge/sim/actuation`; the action
//! completes when the simulator answers on `sge/sim/actuation_done`
//! (`Completed` → [`Progress::Completed`], `Stopped` / `Rejected` →
//! [`Progress::Failed`]). `stop` sends a stop request
//! ([`SIM_STOP_ACTION`]) for the executing action, so the simulator cancels
//! it without applying it, and forgets the action (the simulator's `Stopped`
//! answer is ignored).
//!
//! # Examples
//!
//! ```
//! use sge_hal::manipulator::{ActionRequest, Manipulator, Progress};
//! use sge_ipc::{topic, Publisher, Subscriber, TestPrefix};
//! use sge_motor::sim::SimManipulator;
//! use sge_types::{MotorState, MotorStatus};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-motor-sim-doc", t.config())?;
//! let world_in = Subscriber::create(&node, &topic::SIM_ACTUATION)?;
//! let mut world_out = Publisher::create(&node, &topic::SIM_ACTUATION_DONE, 0)?;
//! let mut arm = SimManipulator::new(&node, ["Button-Press"])?;
//!
//! let request = ActionRequest { command_seq: 3, action: "Button-Press", target_object: Some("button"),
//!                               duration_ns: 1_000, deadline_ns: 2_000 };
//! arm.execute(&request, 10)?;
//! assert_eq!(arm.poll(20), Progress::Running { command_seq: 3 });
//!
//! // The simulator sees the actuation and reports it done.
//! let actuation = world_in.receive()?.expect("forwarded");
//! assert_eq!(actuation.action.as_str(), "Button-Press");
//! world_out.send_copy(MotorStatus { command_seq: 3, finished_at_ns: 30,
//!     state: MotorState::Completed.into(), ..MotorStatus::EMPTY }, 10)?;
//! assert_eq!(arm.poll(40), Progress::Completed { command_seq: 3, finished_at_ns: 40 });
//! # Ok(())
//! # }
//! ```

use std::rc::Rc;

use sge_hal::manipulator::{
    ActionRequest, ExecuteError, Manipulator, Progress, StopError, SIM_STOP_ACTION,
};
use sge_ipc::{topic, IpcNode, PublishError, Publisher, SetupError, Subscriber};
use sge_types::{FixedStr, MotorCommand, MotorState, MotorStatus};

/// The simulated robot's manipulator (see the module docs).
#[derive(Debug)]
pub struct SimManipulator {
    actions: Vec<String>,
    actuation: Publisher<MotorCommand>,
    done: Rc<Subscriber<MotorStatus>>,
    current: Option<u64>,
    ignored: u64,
    stops_sent: u64,
}

impl SimManipulator {
    /// A manipulator that knows `actions`, on `node`'s simulator topics.
    ///
    /// # Errors
    /// [`SetupError`] if the actuation publisher or the actuation-done
    /// subscriber cannot be created.
    pub fn new<I, S>(node: &IpcNode, actions: I) -> Result<Self, SetupError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        Ok(Self {
            actions: actions.into_iter().map(Into::into).collect(),
            actuation: Publisher::create(node, &topic::SIM_ACTUATION, 0)?,
            done: Rc::new(Subscriber::create(node, &topic::SIM_ACTUATION_DONE)?),
            current: None,
            ignored: 0,
            stops_sent: 0,
        })
    }

    /// The `sge/sim/actuation_done` subscriber, shared so the loop can attach
    /// its listener to a WaitSet while the manipulator is borrowed mutably.
    pub fn done_subscriber(&self) -> Rc<Subscriber<MotorStatus>> {
        Rc::clone(&self.done)
    }

    /// Stop requests sent to the simulator.
    pub fn stops_sent(&self) -> u64 {
        self.stops_sent
    }

    /// Answers from the simulator that were about no current action.
    pub fn ignored_answers(&self) -> u64 {
        self.ignored
    }
}

impl Manipulator for SimManipulator {
    fn knows(&self, action: &str) -> bool {
        self.actions.iter().any(|a| a == action)
    }

    fn execute(&mut self, request: &ActionRequest<'_>, now_ns: u64) -> Result<(), ExecuteError> {
        if !self.knows(request.action) {
            return Err(ExecuteError::UnknownAction(request.action.to_owned()));
        }
        if let Some(seq) = self.current {
            return Err(ExecuteError::Busy(seq));
        }
        let command = MotorCommand {
            command_seq: request.command_seq,
            issued_at_ns: now_ns,
            deadline_ns: request.deadline_ns,
            duration_ns: request.duration_ns,
            action: FixedStr::new(request.action)
                .map_err(|e| ExecuteError::Device(e.to_string()))?,
            target_object: request
                .target_object
                .and_then(|t| FixedStr::new(t).ok())
                .unwrap_or_default(),
        };
        match self.actuation.send_copy(command, now_ns) {
            Ok(_) | Err(PublishError::Notify { .. }) => {
                self.current = Some(request.command_seq);
                Ok(())
            }
            Err(e) => Err(ExecuteError::Device(e.to_string())),
        }
    }

    fn poll(&mut self, now_ns: u64) -> Progress {
        let mut result = None;
        let current = self.current;
        let mut ignored = 0;
        let _ = self.done.drain(|_, s| match (current, s.state()) {
            (Some(seq), Ok(state)) if seq == s.command_seq && result.is_none() => {
                result = match state {
                    MotorState::Completed => Some(Progress::Completed {
                        command_seq: seq,
                        finished_at_ns: now_ns,
                    }),
                    MotorState::Stopped | MotorState::Rejected => Some(Progress::Failed {
                        command_seq: seq,
                        finished_at_ns: now_ns,
                    }),
                    MotorState::Accepted | MotorState::Executing => None,
                };
            }
            _ => ignored += 1,
        });
        self.ignored += ignored;
        match (result, self.current) {
            (Some(p), _) => {
                self.current = None;
                p
            }
            (None, Some(command_seq)) => Progress::Running { command_seq },
            (None, None) => Progress::Idle,
        }
    }

    fn stop(&mut self) -> Result<(), StopError> {
        let Some(seq) = self.current.take() else {
            return Ok(());
        };
        // Tell the simulator, so the action is not applied later anyway; its
        // `Stopped` answer is about no current action and is ignored.
        let stop = MotorCommand {
            command_seq: seq,
            action: FixedStr::new(SIM_STOP_ACTION).map_err(|e| StopError(e.to_string()))?,
            ..MotorCommand::EMPTY
        };
        match self.actuation.send_copy(stop, sge_ipc::now_ns()) {
            Ok(_) | Err(PublishError::Notify { .. }) => {
                self.stops_sent += 1;
                Ok(())
            }
            Err(e) => Err(StopError(e.to_string())),
        }
    }

    fn is_busy(&self) -> bool {
        self.current.is_some()
    }
}
