//! Service names of every topic, and [`TOPICS`]: the table of what each topic
//! carries (type names, sizes, alignments), as iceoryx2 matches them.
//!
//! A subscriber in any language connects only if the payload's and the user
//! header's type name, size and alignment equal the publisher's.
//!
//! # Examples
//!
//! ```
//! use sge_types::services::{self, PayloadKind, TOPICS};
//!
//! let mocap = services::topic(services::MOCAP_FRAME).unwrap();
//! assert_eq!(mocap.payload.type_name, "sge::MocapFrame");
//! assert_eq!(mocap.payload.size, size_of::<sge_types::MocapFrame>());
//! assert_eq!(mocap.user_header.type_name, "sge::SampleHeader");
//!
//! // The camera frame is a `[u8]` slice with its own user header.
//! let frame = services::topic(services::CAMERA_FRAME).unwrap();
//! assert_eq!(frame.payload_kind, PayloadKind::Slice);
//! assert_eq!(frame.user_header.type_name, "sge::CameraFrameHeader");
//!
//! assert!(TOPICS.iter().all(|t| t.service.starts_with("sge/")));
//! ```

use crate::{
    BeliefState, CameraDetections, CameraFrameHeader, CoreStep, FaceCue, Heartbeat, LearnerEvent,
    MocapFrame, MotorCommand, MotorStatus, SampleHeader, SoundLevel, TaskSummary, TextLine,
    Utterance,
};

/// Motion-capture frames: payload [`MocapFrame`].
pub const MOCAP_FRAME: &str = "sge/mocap/frame";
/// Recognized utterances: payload [`Utterance`].
pub const SPEECH_UTTERANCE: &str = "sge/speech/utterance";
/// Camera pixels: payload `[u8]`, user header [`CameraFrameHeader`].
pub const CAMERA_FRAME: &str = "sge/camera/frame";
/// Camera detections: payload [`CameraDetections`].
pub const CAMERA_DETECTIONS: &str = "sge/camera/detections";
/// Belief-set snapshots: payload [`BeliefState`].
pub const BELIEF_STATE: &str = "sge/belief/state";
/// Commands to the manipulator: payload [`MotorCommand`].
pub const MOTOR_COMMAND: &str = "sge/motor/command";
/// Command status from motor: payload [`MotorStatus`].
pub const MOTOR_STATUS: &str = "sge/motor/status";
/// Transparency cues: payload [`FaceCue`].
pub const FACE_CUE: &str = "sge/face/cue";
/// Learner events: payload [`LearnerEvent`].
pub const LEARNER_EVENT: &str = "sge/learner/event";
/// The core's liveness signal: payload [`Heartbeat`].
pub const CORE_HEARTBEAT: &str = "sge/core/heartbeat";
/// The core's steps, for an exact replay of its learner: payload [`CoreStep`].
pub const CORE_STEP: &str = "sge/core/step";
/// The learner's tasks after a step that changed them: payload
/// [`TaskSummary`].
pub const CORE_TASK: &str = "sge/core/task";

/// Simulator: actuation requests, motor → world: payload [`MotorCommand`].
pub const SIM_ACTUATION: &str = "sge/sim/actuation";
/// Simulator: actuation results, world → motor: payload [`MotorStatus`].
pub const SIM_ACTUATION_DONE: &str = "sge/sim/actuation_done";
/// Simulator: raw camera pixels, world → camera: payload `[u8]`, user header
/// [`CameraFrameHeader`].
pub const SIM_CAMERA_RAW: &str = "sge/sim/camera_raw";
/// Simulator: the sound level, world → core: payload [`SoundLevel`].
pub const SIM_SOUND: &str = "sge/sim/sound";
/// Text lines to be parsed as speech, teacher and tools → speech: payload
/// [`TextLine`].
pub const SPEECH_TEXT: &str = "sge/speech/text";

/// Name, size and alignment of a type, as iceoryx2 compares them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TypeInfo {
    /// The `ZeroCopySend::type_name()` of the type.
    pub type_name: &'static str,
    /// `size_of` the type (for a slice: of one element).
    pub size: usize,
    /// `align_of` the type (for a slice: of one element).
    pub align: usize,
}

impl TypeInfo {
    /// The size and alignment of `T`, with the given type name.
    pub const fn of<T>(type_name: &'static str) -> Self {
        Self {
            type_name,
            size: size_of::<T>(),
            align: align_of::<T>(),
        }
    }
}

/// Whether the payload is one value or a dynamic slice of elements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PayloadKind {
    /// `publish_subscribe::<T>()`: one fixed-size value.
    Fixed,
    /// `publish_subscribe::<[T]>()`: a runtime-length slice of `T`.
    Slice,
}

/// What one topic carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TopicInfo {
    /// The iceoryx2 service name.
    pub service: &'static str,
    /// Fixed value or slice.
    pub payload_kind: PayloadKind,
    /// The payload type (for a slice: its element type).
    pub payload: TypeInfo,
    /// The user header type.
    pub user_header: TypeInfo,
}

const fn fixed<T>(service: &'static str, type_name: &'static str) -> TopicInfo {
    TopicInfo {
        service,
        payload_kind: PayloadKind::Fixed,
        payload: TypeInfo::of::<T>(type_name),
        user_header: TypeInfo::of::<SampleHeader>("sge::SampleHeader"),
    }
}

/// Every topic of the graph, the simulator's included.
pub const TOPICS: &[TopicInfo] = &[
    fixed::<MocapFrame>(MOCAP_FRAME, "sge::MocapFrame"),
    fixed::<Utterance>(SPEECH_UTTERANCE, "sge::Utterance"),
    TopicInfo {
        service: CAMERA_FRAME,
        payload_kind: PayloadKind::Slice,
        // iceoryx2 names a `[u8]` payload by its element type, `u8`.
        payload: TypeInfo::of::<u8>("u8"),
        user_header: TypeInfo::of::<CameraFrameHeader>("sge::CameraFrameHeader"),
    },
    fixed::<CameraDetections>(CAMERA_DETECTIONS, "sge::CameraDetections"),
    fixed::<BeliefState>(BELIEF_STATE, "sge::BeliefState"),
    fixed::<MotorCommand>(MOTOR_COMMAND, "sge::MotorCommand"),
    fixed::<MotorStatus>(MOTOR_STATUS, "sge::MotorStatus"),
    fixed::<FaceCue>(FACE_CUE, "sge::FaceCue"),
    fixed::<LearnerEvent>(LEARNER_EVENT, "sge::LearnerEvent"),
    fixed::<Heartbeat>(CORE_HEARTBEAT, "sge::Heartbeat"),
    fixed::<MotorCommand>(SIM_ACTUATION, "sge::MotorCommand"),
    fixed::<MotorStatus>(SIM_ACTUATION_DONE, "sge::MotorStatus"),
    TopicInfo {
        service: SIM_CAMERA_RAW,
        payload_kind: PayloadKind::Slice,
        payload: TypeInfo::of::<u8>("u8"),
        user_header: TypeInfo::of::<CameraFrameHeader>("sge::CameraFrameHeader"),
    },
    fixed::<SoundLevel>(SIM_SOUND, "sge::SoundLevel"),
    fixed::<TextLine>(SPEECH_TEXT, "sge::TextLine"),
    fixed::<CoreStep>(CORE_STEP, "sge::CoreStep"),
    fixed::<TaskSummary>(CORE_TASK, "sge::TaskSummary"),
];

/// The entry of [`TOPICS`] for `service`, if it is one of ours.
pub fn topic(service: &str) -> Option<&'static TopicInfo> {
    TOPICS.iter().find(|t| t.service == service)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ZeroCopySend;

    fn name_of<T: ZeroCopySend>() -> &'static str {
        // SAFETY: reading the name has no preconditions; the unsafe contract
        // is on implementors (layout equality), checked by the layout tests.
        unsafe { <T as ZeroCopySend>::type_name() }
    }

    #[test]
    fn table_names_are_the_real_type_names() {
        let expected = [
            (MOCAP_FRAME, name_of::<MocapFrame>()),
            (SPEECH_UTTERANCE, name_of::<Utterance>()),
            (CAMERA_FRAME, name_of::<u8>()),
            (CAMERA_DETECTIONS, name_of::<CameraDetections>()),
            (BELIEF_STATE, name_of::<BeliefState>()),
            (MOTOR_COMMAND, name_of::<MotorCommand>()),
            (MOTOR_STATUS, name_of::<MotorStatus>()),
            (FACE_CUE, name_of::<FaceCue>()),
            (LEARNER_EVENT, name_of::<LearnerEvent>()),
            (CORE_HEARTBEAT, name_of::<Heartbeat>()),
            (SIM_ACTUATION, name_of::<MotorCommand>()),
            (SIM_ACTUATION_DONE, name_of::<MotorStatus>()),
            (SIM_CAMERA_RAW, name_of::<u8>()),
            (SIM_SOUND, name_of::<SoundLevel>()),
            (SPEECH_TEXT, name_of::<TextLine>()),
            (CORE_STEP, name_of::<CoreStep>()),
            (CORE_TASK, name_of::<TaskSummary>()),
        ];
        assert_eq!(TOPICS.len(), expected.len());
        for (t, (service, payload_name)) in TOPICS.iter().zip(expected) {
            assert_eq!(t.service, service);
            assert_eq!(t.payload.type_name, payload_name, "{service}");
            let header = if service == CAMERA_FRAME || service == SIM_CAMERA_RAW {
                name_of::<CameraFrameHeader>()
            } else {
                name_of::<SampleHeader>()
            };
            assert_eq!(t.user_header.type_name, header, "{service}");
        }
    }

    #[test]
    fn service_names_are_unique_and_prefixed() {
        for (i, a) in TOPICS.iter().enumerate() {
            assert!(a.service.starts_with("sge/"), "{}", a.service);
            for b in &TOPICS[i + 1..] {
                assert_ne!(a.service, b.service);
            }
        }
        assert_eq!(topic("sge/nope"), None);
    }
}
