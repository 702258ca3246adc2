//! The study's own subscribers: a thread with an observer node on the
//! graph's prefix that taps the topics of the session log and feeds them
//! to a [`SessionRecorder`] until told to stop.
//!
//! Taps only open topics (they never create them, [`sge_observe::tap`]),
//! so the thread retries each topic until the graph has created it. The
//! topics are drained in the order motor status, beliefs, learner events,
//! utterances, cues: an action's start and the box it changed are known
//! before its `ActionCompleted` is logged.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use sge_types::services;
use sge_types::{BeliefState, FaceCue, LearnerEvent, MotorStatus, Utterance};

use super::log::SessionRecorder;
use sge_observe::decode::Wire;
use sge_observe::tap::TapError;
use sge_observe::{Observer, Tap};

/// The topics a study session logs, in drain order.
pub const TOPICS: [&str; 5] = [
    services::MOTOR_STATUS,
    services::BELIEF_STATE,
    services::LEARNER_EVENT,
    services::SPEECH_UTTERANCE,
    services::FACE_CUE,
];

/// What the capture thread hands back.
#[derive(Debug)]
pub struct Captured {
    /// The recorder with everything it took.
    pub recorder: SessionRecorder,
    /// Samples received per topic, in [`TOPICS`] order.
    pub samples: [u64; 5],
    /// Problems (a topic that could not be opened or read), each once.
    pub problems: Vec<String>,
}

/// The running capture thread.
pub struct Capture {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<Result<Captured, String>>,
}

impl Capture {
    /// Starts the thread on `prefix`.
    pub fn start(prefix: &str, recorder: SessionRecorder) -> Capture {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let prefix = prefix.to_owned();
        let handle = std::thread::Builder::new()
            .name("sge-study-capture".into())
            .spawn(move || capture(&prefix, recorder, &flag))
            .map_err(|e| e.to_string());
        let handle = match handle {
            Ok(h) => h,
            // No thread: report it when joined.
            Err(e) => {
                std::thread::spawn(move || Err(format!("cannot start the capture thread: {e}")))
            }
        };
        Capture { stop, handle }
    }

    /// Drains what is left, stops the thread and returns what it captured.
    ///
    /// # Errors
    /// The thread's failure (the observer node could not be created) as text.
    pub fn finish(self) -> Result<Captured, String> {
        self.stop.store(true, Ordering::SeqCst);
        self.handle
            .join()
            .map_err(|_| "the capture thread panicked".to_string())?
    }
}

fn feed(rec: &mut SessionRecorder, topic: usize, payload: &[u8], born_ns: u64) -> bool {
    match topic {
        0 => MotorStatus::from_bytes(payload).map(|s| rec.motor_status(&s)),
        1 => BeliefState::from_bytes(payload).map(|b| rec.beliefs(&b, born_ns)),
        2 => LearnerEvent::from_bytes(payload).map(|e| rec.learner_event(&e)),
        3 => Utterance::from_bytes(payload).map(|u| rec.utterance(&u, born_ns)),
        _ => FaceCue::from_bytes(payload).map(|c| rec.face_cue(&c)),
    }
    .is_ok()
}

fn capture(
    prefix: &str,
    mut recorder: SessionRecorder,
    stop: &AtomicBool,
) -> Result<Captured, String> {
    let obs = Observer::new("sge-study", Some(prefix)).map_err(|e| e.to_string())?;
    let mut taps: Vec<Option<Box<dyn Tap>>> = TOPICS.iter().map(|_| None).collect();
    let mut samples = [0u64; 5];
    let mut problems: Vec<String> = Vec::new();
    loop {
        // Read the flag before draining: what arrived before it was set is taken.
        let last = stop.load(Ordering::SeqCst);
        for (i, slot) in taps.iter_mut().enumerate() {
            if slot.is_none() {
                match obs.tap(TOPICS[i]) {
                    Ok(t) => *slot = Some(t),
                    Err(TapError::NoSuchTopic { .. }) => {}
                    Err(e) => {
                        let e = e.to_string();
                        if !problems.contains(&e) {
                            problems.push(e);
                        }
                    }
                }
            }
            let Some(tap) = slot else { continue };
            let mut bad = 0u64;
            let drained = tap.drain(&mut |s| {
                samples[i] += 1;
                if !feed(&mut recorder, i, s.payload, s.header.born_at_ns) {
                    bad += 1;
                }
            });
            recorder.invalid_samples += bad;
            if let Err(e) = drained {
                let e = e.to_string();
                if !problems.contains(&e) {
                    problems.push(e);
                }
            }
        }
        if last {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    for (i, t) in taps.iter().enumerate() {
        if t.is_none() {
            problems.push(format!(
                "topic {} never appeared on prefix {prefix}",
                TOPICS[i]
            ));
        }
    }
    drop(taps);
    drop(obs);
    Ok(Captured {
        recorder,
        samples,
        problems,
    })
}
