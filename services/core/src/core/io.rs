//! The core's ports: [`Inputs`] (its subscribers) and its publishers.

use sge_ipc::iceoryx2::port::listener::Listener;
use sge_ipc::iceoryx2::prelude::ipc;
use sge_ipc::{
    topic, AnyWake, IpcNode, Publisher, PublisherOpenError, Subscriber, SubscriberOpenError,
};
use sge_types::{
    BeliefState, CameraDetections, CoreStep, FaceCue, Heartbeat, LearnerEvent as WireEvent,
    MocapFrame, MotorCommand, MotorStatus, SoundLevel, TaskSummary, Utterance,
};

/// The core's subscribers. Separate from [`Core`](super::Core) so that a
/// WaitSet can hold their listeners while the core is borrowed mutably.
///
/// Created to wait ([`Inputs::create`]) each has a listener; created to
/// busy-poll ([`Inputs::create_polling`]) none has, so a spin makes no
/// syscall and the publishers of these topics notify nobody on the core's
/// account.
#[derive(Debug)]
pub struct Inputs {
    /// `sge/mocap/frame`.
    pub mocap: Subscriber<MocapFrame, AnyWake>,
    /// `sge/camera/detections`.
    pub detections: Subscriber<CameraDetections, AnyWake>,
    /// `sge/sim/sound`.
    pub sound: Subscriber<SoundLevel, AnyWake>,
    /// `sge/speech/utterance`.
    pub utterance: Subscriber<Utterance, AnyWake>,
    /// `sge/motor/status`.
    pub status: Subscriber<MotorStatus, AnyWake>,
}

impl Inputs {
    /// Subscribes to every input topic, each with a listener (for a
    /// WaitSet).
    ///
    /// # Errors
    /// [`SubscriberOpenError`].
    pub fn create(node: &IpcNode) -> Result<Self, SubscriberOpenError> {
        Self::create_with(node, true)
    }

    /// Subscribes to every input topic without listeners (for busy-polling).
    ///
    /// # Errors
    /// [`SubscriberOpenError`].
    pub fn create_polling(node: &IpcNode) -> Result<Self, SubscriberOpenError> {
        Self::create_with(node, false)
    }

    fn create_with(node: &IpcNode, wait: bool) -> Result<Self, SubscriberOpenError> {
        Ok(Self {
            mocap: Subscriber::create_with(node, &topic::MOCAP_FRAME, wait)?,
            detections: Subscriber::create_with(node, &topic::CAMERA_DETECTIONS, wait)?,
            sound: Subscriber::create_with(node, &topic::SIM_SOUND, wait)?,
            utterance: Subscriber::create_with(node, &topic::SPEECH_UTTERANCE, wait)?,
            status: Subscriber::create_with(node, &topic::MOTOR_STATUS, wait)?,
        })
    }

    /// The listeners (none when created for polling).
    pub fn listeners(&self) -> impl Iterator<Item = &Listener<ipc::Service>> {
        [
            self.mocap.listener(),
            self.detections.listener(),
            self.sound.listener(),
            self.utterance.listener(),
            self.status.listener(),
        ]
        .into_iter()
        .flatten()
    }
}

/// The core's publishers.
pub(super) struct Outputs {
    pub(super) command: Publisher<MotorCommand>,
    pub(super) belief: Publisher<BeliefState>,
    pub(super) cue: Publisher<FaceCue>,
    pub(super) event: Publisher<WireEvent>,
    pub(super) heartbeat: Publisher<Heartbeat>,
    pub(super) step: Publisher<CoreStep>,
    pub(super) task: Publisher<TaskSummary>,
}

impl Outputs {
    /// Opens every output topic, headers stamped with `source_id`.
    pub(super) fn create(node: &IpcNode, source_id: u32) -> Result<Self, PublisherOpenError> {
        let sid = source_id;
        Ok(Self {
            command: Publisher::create(node, &topic::MOTOR_COMMAND, sid)?,
            belief: Publisher::create(node, &topic::BELIEF_STATE, sid)?,
            cue: Publisher::create(node, &topic::FACE_CUE, sid)?,
            event: Publisher::create(node, &topic::LEARNER_EVENT, sid)?,
            heartbeat: Publisher::create(node, &topic::CORE_HEARTBEAT, sid)?,
            step: Publisher::create(node, &topic::CORE_STEP, sid)?,
            task: Publisher::create(node, &topic::CORE_TASK, sid)?,
        })
    }
}
