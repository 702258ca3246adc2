//! The supervisor's own node ([`Monitor`], `sge-run`): one subscriber on
//! each fixed-size topic of the graph, whose samples feed the progress line
//! and the summary's counts.
//!
//! The monitor's subscribers are `sge_ipc::Subscriber`s: the services are
//! opened (or created) with the QoS of `sge_ipc::topic`, the one table of
//! limits, so the monitor connects before the first sample and never asks
//! for other limits than the services. It is one more node and one more
//! subscriber (and listener) on each of its topics: the limits there leave
//! room for it (docs/runtime.md).

use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
#[cfg(test)]
use sge_types::services;
use sge_types::{FaceCue, LearnerEvent, MotorStatus, SampleHeader, Utterance};

use crate::progress::Progress;

/// The node name of the supervisor (`sge run`).
pub const SUPERVISOR_NODE: &str = "sge-run";

struct Topic<T: std::fmt::Debug + ZeroCopySend + 'static> {
    topic: sge_ipc::topic::Topic<T>,
    sub: Option<sge_ipc::Subscriber<T>>,
    received: u64,
    /// Why the subscriber could not be created, not yet reported.
    open_error: Option<String>,
    /// The last reason reported (each new reason is reported once).
    reported: Option<String>,
    /// Notifier-dead events seen (a publisher died), not yet taken.
    publisher_deaths: u64,
}

impl<T: std::fmt::Debug + ZeroCopySend + 'static> Topic<T> {
    fn new(topic: sge_ipc::topic::Topic<T>) -> Self {
        Self {
            topic,
            sub: None,
            received: 0,
            open_error: None,
            reported: None,
            publisher_deaths: 0,
        }
    }

    fn service(&self) -> &'static str {
        self.topic.name
    }

    fn try_open(&mut self, node: &Node<ipc::Service>) {
        if self.sub.is_none() {
            match sge_ipc::Subscriber::create(node, &self.topic) {
                Ok(s) => self.sub = Some(s),
                Err(e) => {
                    let reason = e.to_string();
                    if self.reported.as_deref() != Some(reason.as_str()) {
                        self.open_error = Some(reason);
                    }
                }
            }
        }
    }

    /// A reason the subscriber could not be created, once per new reason.
    fn take_open_error(&mut self) -> Option<String> {
        let e = self.open_error.take()?;
        self.reported = Some(e.clone());
        Some(e)
    }

    fn drain(&mut self, mut f: impl FnMut(&SampleHeader, &T)) -> Result<(), MonitorError> {
        let Some(sub) = &self.sub else {
            return Ok(());
        };
        // Before the drain (which clears the events): a publisher's death.
        let mut deaths = 0;
        let _ = sub.listener().try_wait(|event| {
            if event.id == sge_ipc::topic::NOTIFIER_DEAD_EVENT {
                deaths += event.count;
            }
        });
        self.publisher_deaths += deaths;
        let n = sub
            .drain(|h, v| f(h, v))
            .map_err(|e| MonitorError::Receive {
                service: self.topic.name,
                reason: format!("{e:?}"),
            })?;
        self.received += n as u64;
        Ok(())
    }
}

/// A topic the monitor only counts.
trait Counted {
    fn try_open(&mut self, node: &Node<ipc::Service>);
    fn take_open_error(&mut self) -> Option<String>;
    fn take_publisher_deaths(&mut self) -> u64;
    fn count(&mut self) -> Result<(), MonitorError>;
    fn service(&self) -> &'static str;
    fn received(&self) -> u64;
    fn connected(&self) -> bool;
}

impl<T: std::fmt::Debug + ZeroCopySend + 'static> Counted for Topic<T> {
    fn try_open(&mut self, node: &Node<ipc::Service>) {
        Topic::try_open(self, node);
    }
    fn take_open_error(&mut self) -> Option<String> {
        Topic::take_open_error(self)
    }
    fn take_publisher_deaths(&mut self) -> u64 {
        std::mem::take(&mut self.publisher_deaths)
    }
    fn count(&mut self) -> Result<(), MonitorError> {
        self.drain(|_, _| {})
    }
    fn service(&self) -> &'static str {
        Topic::service(self)
    }
    fn received(&self) -> u64 {
        self.received
    }
    fn connected(&self) -> bool {
        self.sub.is_some()
    }
}

/// The fixed-size topics the monitor counts without reading them.
fn counted_topics() -> Vec<Box<dyn Counted>> {
    use sge_ipc::topic as t;
    vec![
        Box::new(Topic::new(t::MOCAP_FRAME)),
        Box::new(Topic::new(t::CAMERA_DETECTIONS)),
        Box::new(Topic::new(t::BELIEF_STATE)),
        Box::new(Topic::new(t::MOTOR_COMMAND)),
        Box::new(Topic::new(t::CORE_HEARTBEAT)),
        Box::new(Topic::new(t::SIM_ACTUATION)),
        Box::new(Topic::new(t::SIM_ACTUATION_DONE)),
        Box::new(Topic::new(t::SIM_SOUND)),
        Box::new(Topic::new(t::SPEECH_TEXT)),
        // Created before the recorder starts, so `--record` has the core's
        // trace from its first step (`sge replay --learner`).
        Box::new(Topic::new(t::CORE_STEP)),
        Box::new(Topic::new(t::CORE_TASK)),
    ]
}

/// Why the monitor failed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum MonitorError {
    /// The supervisor's node could not be created.
    #[error("cannot create the supervisor's iceoryx2 node: {0}")]
    Node(String),
    /// Receiving failed.
    #[error("receiving from {service} failed: {reason}")]
    Receive {
        /// The topic.
        service: &'static str,
        /// iceoryx2's reason.
        reason: String,
    },
}

/// The supervisor's node (`sge-run`) with one subscriber on each of
/// `sge/learner/event`, `sge/motor/status`, `sge/speech/utterance` and
/// `sge/face/cue` (read for the progress line), and one on every other
/// fixed-size topic (counted only), opened as soon as the services exist.
/// The camera frame topic is not subscribed (its subscriber slots are kept
/// for the frame's real consumers); `sge/camera/detections` counts one
/// sample per processed frame.
pub struct Monitor {
    node: Node<ipc::Service>,
    events: Topic<LearnerEvent>,
    status: Topic<MotorStatus>,
    utterances: Topic<Utterance>,
    cues: Topic<FaceCue>,
    counted: Vec<Box<dyn Counted>>,
    last_open: Option<Instant>,
    /// The run's identity: only its statuses and learner events count.
    run_id: u32,
}

impl std::fmt::Debug for Monitor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Monitor").finish_non_exhaustive()
    }
}

impl Monitor {
    /// Creates the node and the subscribers of run `run_id` (its statuses
    /// and learner events count; the others are foreign). Its signal
    /// handling is off: `sge run` handles SIGINT and SIGTERM itself.
    ///
    /// # Errors
    /// [`MonitorError::Node`].
    pub fn new(cfg: &Config, run_id: u32) -> Result<Self, MonitorError> {
        let name =
            NodeName::new(SUPERVISOR_NODE).map_err(|e| MonitorError::Node(format!("{e:?}")))?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(cfg)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| MonitorError::Node(format!("{e:?}")))?;
        let mut m = Self {
            node,
            events: Topic::new(sge_ipc::topic::LEARNER_EVENT),
            status: Topic::new(sge_ipc::topic::MOTOR_STATUS),
            utterances: Topic::new(sge_ipc::topic::SPEECH_UTTERANCE),
            cues: Topic::new(sge_ipc::topic::FACE_CUE),
            counted: counted_topics(),
            last_open: None,
            run_id,
        };
        m.open_missing();
        Ok(m)
    }

    fn open_missing(&mut self) {
        self.last_open = Some(Instant::now());
        self.events.try_open(&self.node);
        self.status.try_open(&self.node);
        self.utterances.try_open(&self.node);
        self.cues.try_open(&self.node);
        for c in &mut self.counted {
            c.try_open(&self.node);
        }
    }

    /// Retries the subscribers that could not be created (at most every
    /// 200 ms) and feeds every waiting sample into `progress`.
    ///
    /// # Errors
    /// [`MonitorError::Receive`] if a subscriber fails (not for one that
    /// could not be created: that one is retried).
    pub fn drain(&mut self, progress: &mut Progress) -> Result<(), MonitorError> {
        let retry = self
            .last_open
            .is_none_or(|t| t.elapsed() >= Duration::from_millis(200));
        if retry && !self.unconnected().is_empty() {
            self.open_missing();
        }
        let run = self.run_id;
        self.events
            .drain(|h, e| progress.learner_event_of(run, h, e))?;
        self.status
            .drain(|h, s| progress.motor_status_of(run, h, s))?;
        self.utterances.drain(|_, u| progress.utterance(u))?;
        self.cues.drain(|_, c| progress.face_cue(c))?;
        for c in &mut self.counted {
            c.count()?;
        }
        Ok(())
    }

    /// Topics whose subscriber could not be created, with the reason (a
    /// foreign client created the service with other limits, …); each new
    /// reason of a topic once.
    pub fn take_open_errors(&mut self) -> Vec<String> {
        let mut out = Vec::new();
        for e in [
            self.events.take_open_error(),
            self.status.take_open_error(),
            self.utterances.take_open_error(),
            self.cues.take_open_error(),
        ]
        .into_iter()
        .flatten()
        {
            out.push(e);
        }
        out.extend(self.counted.iter_mut().filter_map(|c| c.take_open_error()));
        out
    }

    /// Publishers that died per counted topic since the last call
    /// (iceoryx2's notifier-dead event), topics with none left out.
    pub fn take_publisher_deaths(&mut self) -> Vec<(&'static str, u64)> {
        self.counted
            .iter_mut()
            .map(|c| (c.service(), c.take_publisher_deaths()))
            .filter(|(_, n)| *n > 0)
            .collect()
    }

    /// Samples received per topic.
    pub fn samples(&self) -> Vec<(&'static str, u64)> {
        let mut v = vec![
            (self.events.service(), self.events.received),
            (self.status.service(), self.status.received),
            (self.utterances.service(), self.utterances.received),
            (self.cues.service(), self.cues.received),
        ];
        v.extend(self.counted.iter().map(|c| (c.service(), c.received())));
        v
    }

    /// The topics not (yet) connected.
    pub fn unconnected(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.events.sub.is_none() {
            v.push(self.events.service());
        }
        if self.status.sub.is_none() {
            v.push(self.status.service());
        }
        if self.utterances.sub.is_none() {
            v.push(self.utterances.service());
        }
        if self.cues.sub.is_none() {
            v.push(self.cues.service());
        }
        v.extend(
            self.counted
                .iter()
                .filter(|c| !c.connected())
                .map(|c| c.service()),
        );
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monitor_counts_what_it_receives() {
        let prefix = format!("sge_ut_mon_{}_", std::process::id());
        let cfg = sge_ipc::config_for(&prefix).unwrap();
        let mut mon = Monitor::new(&cfg, sge_ipc::run_id()).unwrap();
        let mut progress = Progress::default();
        assert!(mon.unconnected().is_empty());

        // A service's publisher, with the QoS of the topic table.
        let node = NodeBuilder::new()
            .config(&cfg)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .unwrap();
        let mut publisher =
            sge_ipc::Publisher::create(&node, &sge_ipc::topic::MOTOR_STATUS, 7).unwrap();
        for _ in 0..3 {
            let s = MotorStatus {
                state: sge_types::MotorState::Completed.into(),
                ..MotorStatus::EMPTY
            };
            publisher.send_copy(s, 0).unwrap();
        }
        mon.drain(&mut progress).unwrap();
        assert_eq!(progress.actions_executed, 3);
        assert!(mon.samples().contains(&(services::MOTOR_STATUS, 3)));
        drop(publisher);
        drop(node);
        drop(mon);
        let _ = sge_ipc::remove_prefix_files(&prefix);
        assert!(
            sge_ipc::prefix_files(&prefix).is_empty(),
            "{:?}",
            sge_ipc::prefix_files(&prefix)
        );
    }
}
