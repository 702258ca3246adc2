"""The wire types of sge as ctypes structures: generated from
examples/c/sge_types.h (itself generated from the crate sge-types) by
tests/tests/clients.rs. Do not edit; regenerate with

    SGE_BLESS=1 cargo test -p sge-tests --test clients

Importing it checks every size, alignment and field offset against
docs/topics.md. char[N] fields (`ctypes.c_char * N`) read as the bytes before
the first NUL; an array of them (e.g. ScaffoldAct.labels) yields array
objects whose bytes are `.value`. Enum variants named `None` are `None_`.
Layouts and rules: docs/topics.md.
"""

import ctypes
import enum
from typing import NamedTuple, Optional, Type

COUNT = 5
DETECTIONS = 1
MAX_BELIEFS = 16
MAX_BODIES = 32
MAX_COMMANDS_PER_SECOND = 5
MAX_DETECTIONS = 16
MAX_LABELS = 4
MAX_PERCEPTS = 16
MAX_TASK_LABELS = 4
MOCAP = 0
NO_TASK = 0xFFFFFFFF
PIXEL_FORMAT_RGB3 = 0x33424752
SOUND = 2
STATUS = 4
UTTERANCE = 3


class SampleHeader(ctypes.Structure):
    """`sge::SampleHeader`."""

    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("born_at_ns", ctypes.c_uint64),
        ("published_at_ns", ctypes.c_uint64),
        ("source_id", ctypes.c_uint32),
        ("run_id", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::SampleHeader"


class RigidBody(ctypes.Structure):
    """`sge::RigidBody`."""

    _fields_ = [
        ("name", ctypes.c_char * 24),
        ("translation_mm", ctypes.c_double * 3),
        ("rotation_quat", ctypes.c_double * 4),
        ("euler_xyz_rad", ctypes.c_double * 3),
        ("valid", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 7),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::RigidBody"


class MocapFrame(ctypes.Structure):
    """`sge::MocapFrame`."""

    _fields_ = [
        ("frame_number", ctypes.c_uint32),
        ("body_count", ctypes.c_uint32),
        ("bodies", RigidBody * 32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::MocapFrame"


class ScaffoldAct(ctypes.Structure):
    """`sge::ScaffoldAct`."""

    _fields_ = [
        ("kind", ctypes.c_uint8),
        ("label_count", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 2),
        ("action", ctypes.c_char * 32),
        ("labels", (ctypes.c_char * 16) * 4),
        ("point_target", ctypes.c_char * 24),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::ScaffoldAct"


class Utterance(ctypes.Structure):
    """`sge::Utterance`."""

    _fields_ = [
        ("spoken_at_ns", ctypes.c_uint64),
        ("confidence", ctypes.c_float),
        ("act", ScaffoldAct),
        ("text", ctypes.c_char * 128),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::Utterance"


class CameraFrameHeader(ctypes.Structure):
    """`sge::CameraFrameHeader`."""

    _fields_ = [
        ("header", SampleHeader),
        ("width", ctypes.c_uint32),
        ("height", ctypes.c_uint32),
        ("stride", ctypes.c_uint32),
        ("pixel_format", ctypes.c_uint32),
        ("frame_number", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::CameraFrameHeader"


class Detection(ctypes.Structure):
    """`sge::Detection`."""

    _fields_ = [
        ("label", ctypes.c_char * 16),
        ("class_value", ctypes.c_char * 16),
        ("confidence", ctypes.c_float),
        ("bbox", ctypes.c_uint32 * 4),
        ("position_mm", ctypes.c_float * 3),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::Detection"


class CameraDetections(ctypes.Structure):
    """`sge::CameraDetections`."""

    _fields_ = [
        ("frame_number", ctypes.c_uint64),
        ("count", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("detections", Detection * 16),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::CameraDetections"


class PerceptValue(ctypes.Structure):
    """`sge::PerceptValue`."""

    _fields_ = [
        ("name", ctypes.c_char * 16),
        ("value", ctypes.c_char * 16),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::PerceptValue"


class BeliefSnapshot(ctypes.Structure):
    """`sge::BeliefSnapshot`."""

    _fields_ = [
        ("belief_id", ctypes.c_uint32),
        ("percept_count", ctypes.c_uint32),
        ("stale", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 7),
        ("percepts", PerceptValue * 16),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::BeliefSnapshot"


class BeliefState(ctypes.Structure):
    """`sge::BeliefState`."""

    _fields_ = [
        ("state_id", ctypes.c_uint64),
        ("belief_count", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("beliefs", BeliefSnapshot * 16),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::BeliefState"


class MotorCommand(ctypes.Structure):
    """`sge::MotorCommand`."""

    _fields_ = [
        ("command_seq", ctypes.c_uint64),
        ("issued_at_ns", ctypes.c_uint64),
        ("deadline_ns", ctypes.c_uint64),
        ("duration_ns", ctypes.c_uint64),
        ("action", ctypes.c_char * 32),
        ("target_object", ctypes.c_char * 24),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::MotorCommand"


class MotorStatus(ctypes.Structure):
    """`sge::MotorStatus`."""

    _fields_ = [
        ("command_seq", ctypes.c_uint64),
        ("started_at_ns", ctypes.c_uint64),
        ("finished_at_ns", ctypes.c_uint64),
        ("state", ctypes.c_uint8),
        ("reject_reason", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 2),
        ("command_run_id", ctypes.c_uint32),
        ("action", ctypes.c_char * 32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::MotorStatus"


class FaceCue(ctypes.Structure):
    """`sge::FaceCue`."""

    _fields_ = [
        ("emitted_at_ns", ctypes.c_uint64),
        ("duration_ms", ctypes.c_uint32),
        ("cue", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 3),
        ("target_object", ctypes.c_char * 24),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::FaceCue"


class LearnerEvent(ctypes.Structure):
    """`sge::LearnerEvent`."""

    _fields_ = [
        ("at_ns", ctypes.c_uint64),
        ("task_id", ctypes.c_uint32),
        ("merged_from", ctypes.c_uint32 * 2),
        ("novelty", ctypes.c_float),
        ("mastery", ctypes.c_float),
        ("confidence", ctypes.c_float),
        ("task_count", ctypes.c_uint32),
        ("kind", ctypes.c_uint8),
        ("behavior", ctypes.c_uint8),
        ("success", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8),
        ("label", ctypes.c_char * 16),
        ("action", ctypes.c_char * 32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::LearnerEvent"


class Heartbeat(ctypes.Structure):
    """`sge::Heartbeat`."""

    _fields_ = [
        ("at_ns", ctypes.c_uint64),
        ("sequence", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::Heartbeat"


class SoundLevel(ctypes.Structure):
    """`sge::SoundLevel`."""

    _fields_ = [
        ("level_db", ctypes.c_float),
        ("playing", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 3),
        ("at_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::SoundLevel"


class TextLine(ctypes.Structure):
    """`sge::TextLine`."""

    _fields_ = [
        ("text", ctypes.c_char * 128),
        ("spoken_at_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::TextLine"


class ConsumedInput(ctypes.Structure):
    """`sge::ConsumedInput`."""

    _fields_ = [
        ("last_sequence", ctypes.c_uint64),
        ("last_published_at_ns", ctypes.c_uint64),
        ("count", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::ConsumedInput"


class CoreStep(ctypes.Structure):
    """`sge::CoreStep`."""

    _fields_ = [
        ("step", ctypes.c_uint64),
        ("now_ns", ctypes.c_uint64),
        ("start_ns", ctypes.c_uint64),
        ("seed", ctypes.c_uint64),
        ("config_digest", ctypes.c_uint64),
        ("tasks_digest", ctypes.c_uint64),
        ("inputs", ConsumedInput * 5),
        ("task_count", ctypes.c_uint32),
        ("restored_tasks", ctypes.c_uint32),
        ("send_failures", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 7),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::CoreStep"


class TaskSummary(ctypes.Structure):
    """`sge::TaskSummary`."""

    _fields_ = [
        ("step", ctypes.c_uint64),
        ("digest", ctypes.c_uint64),
        ("q_sum", ctypes.c_double),
        ("q_max", ctypes.c_double),
        ("created_at_s", ctypes.c_double),
        ("task_id", ctypes.c_uint32),
        ("attempts", ctypes.c_uint32),
        ("successes", ctypes.c_uint32),
        ("patterns", ctypes.c_uint32),
        ("q_entries", ctypes.c_uint32),
        ("label_count", ctypes.c_uint8),
        ("removed", ctypes.c_uint8),
        ("goal_truncated", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8),
        ("labels", (ctypes.c_char * 16) * 4),
        ("goal", ctypes.c_char * 128),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "sge::TaskSummary"


# Wire enums: the uint8_t fields hold these values; any other value is an
# error to count, never to trust (use `Enum.parse`).

class ScaffoldKind(enum.IntEnum):
    """`ScaffoldKind` values."""

    DidNotParse = 0
    ActionSuggestion = 1
    TaskLabel = 2
    TaskTest = 3
    PositiveFeedback = 4
    NegativeFeedback = 5
    PreLabel = 6
    Point = 7
    Query = 8

    @classmethod
    def parse(cls, value: int) -> Optional["ScaffoldKind"]:
        """The member for `value`, or None if unknown."""
        try:
            return cls(value)
        except ValueError:
            return None


class MotorState(enum.IntEnum):
    """`MotorState` values."""

    Accepted = 0
    Executing = 1
    Completed = 2
    Rejected = 3
    Stopped = 4

    @classmethod
    def parse(cls, value: int) -> Optional["MotorState"]:
        """The member for `value`, or None if unknown."""
        try:
            return cls(value)
        except ValueError:
            return None


class RejectReason(enum.IntEnum):
    """`RejectReason` values."""

    None_ = 0
    UnknownAction = 1
    StaleSequence = 2
    DeadlinePassed = 3
    Busy = 4
    EmergencyStop = 5
    HeartbeatLost = 6
    RateLimited = 7

    @classmethod
    def parse(cls, value: int) -> Optional["RejectReason"]:
        """The member for `value`, or None if unknown."""
        try:
            return cls(value)
        except ValueError:
            return None


class TransparencyCue(enum.IntEnum):
    """`TransparencyCue` values."""

    LookAtObject = 0
    GazeFollowHuman = 1
    LookToHuman = 2
    GlanceToHuman = 3
    EyeContact = 4
    Nod = 5
    Shake = 6
    NodHappy = 7
    Confusion = 8
    Surprise = 9
    Concentration = 10
    Happy = 11
    Sad = 12
    Blink = 13
    GazeShift = 14
    BodyMotion = 15

    @classmethod
    def parse(cls, value: int) -> Optional["TransparencyCue"]:
        """The member for `value`, or None if unknown."""
        try:
            return cls(value)
        except ValueError:
            return None


class LearnerEventKind(enum.IntEnum):
    """`LearnerEventKind` values."""

    TaskCreated = 0
    TaskGeneralized = 1
    AttemptResult = 2
    DriveValues = 3
    BehaviorSelected = 4
    TaskLabelled = 5
    ActionCompleted = 6

    @classmethod
    def parse(cls, value: int) -> Optional["LearnerEventKind"]:
        """The member for `value`, or None if unknown."""
        try:
            return cls(value)
        except ValueError:
            return None


class LearnerBehavior(enum.IntEnum):
    """`LearnerBehavior` values."""

    None_ = 0
    Novelty = 1
    Mastery = 2
    Explore = 3

    @classmethod
    def parse(cls, value: int) -> Optional["LearnerBehavior"]:
        """The member for `value`, or None if unknown."""
        try:
            return cls(value)
        except ValueError:
            return None


class Topic(NamedTuple):
    """A topic: its service name, payload and user header types."""

    service: str
    payload: Type
    user_header: Type
    is_slice: bool


TOPICS = {
    "sge/mocap/frame": Topic("sge/mocap/frame", MocapFrame, SampleHeader, False),
    "sge/speech/utterance": Topic("sge/speech/utterance", Utterance, SampleHeader, False),
    "sge/camera/frame": Topic("sge/camera/frame", ctypes.c_uint8, CameraFrameHeader, True),
    "sge/camera/detections": Topic("sge/camera/detections", CameraDetections, SampleHeader, False),
    "sge/belief/state": Topic("sge/belief/state", BeliefState, SampleHeader, False),
    "sge/motor/command": Topic("sge/motor/command", MotorCommand, SampleHeader, False),
    "sge/motor/status": Topic("sge/motor/status", MotorStatus, SampleHeader, False),
    "sge/face/cue": Topic("sge/face/cue", FaceCue, SampleHeader, False),
    "sge/learner/event": Topic("sge/learner/event", LearnerEvent, SampleHeader, False),
    "sge/core/heartbeat": Topic("sge/core/heartbeat", Heartbeat, SampleHeader, False),
    "sge/sim/actuation": Topic("sge/sim/actuation", MotorCommand, SampleHeader, False),
    "sge/sim/actuation_done": Topic("sge/sim/actuation_done", MotorStatus, SampleHeader, False),
    "sge/sim/camera_raw": Topic("sge/sim/camera_raw", ctypes.c_uint8, CameraFrameHeader, True),
    "sge/sim/sound": Topic("sge/sim/sound", SoundLevel, SampleHeader, False),
    "sge/speech/text": Topic("sge/speech/text", TextLine, SampleHeader, False),
    "sge/core/step": Topic("sge/core/step", CoreStep, SampleHeader, False),
    "sge/core/task": Topic("sge/core/task", TaskSummary, SampleHeader, False),
}

# (size, alignment, {field: offset}) of each type, from docs/topics.md.
_LAYOUT = {
    "SampleHeader": (32, 8, {"sequence": 0, "born_at_ns": 8, "published_at_ns": 16, "source_id": 24, "run_id": 28}),
    "MocapFrame": (3592, 8, {"frame_number": 0, "body_count": 4, "bodies": 8}),
    "RigidBody": (112, 8, {"name": 0, "translation_mm": 24, "rotation_quat": 48, "euler_xyz_rad": 80, "valid": 104, "_pad": 105}),
    "Utterance": (264, 8, {"spoken_at_ns": 0, "confidence": 8, "act": 12, "text": 136}),
    "ScaffoldAct": (124, 1, {"kind": 0, "label_count": 1, "_pad": 2, "action": 4, "labels": 36, "point_target": 100}),
    "CameraFrameHeader": (56, 8, {"header": 0, "width": 32, "height": 36, "stride": 40, "pixel_format": 44, "frame_number": 48}),
    "CameraDetections": (1040, 8, {"frame_number": 0, "count": 8, "_pad": 12, "detections": 16}),
    "Detection": (64, 4, {"label": 0, "class_value": 16, "confidence": 32, "bbox": 36, "position_mm": 52}),
    "BeliefState": (8464, 8, {"state_id": 0, "belief_count": 8, "_pad": 12, "beliefs": 16}),
    "BeliefSnapshot": (528, 4, {"belief_id": 0, "percept_count": 4, "stale": 8, "_pad": 9, "percepts": 16}),
    "PerceptValue": (32, 1, {"name": 0, "value": 16}),
    "MotorCommand": (88, 8, {"command_seq": 0, "issued_at_ns": 8, "deadline_ns": 16, "duration_ns": 24, "action": 32, "target_object": 64}),
    "MotorStatus": (64, 8, {"command_seq": 0, "started_at_ns": 8, "finished_at_ns": 16, "state": 24, "reject_reason": 25, "_pad": 26, "command_run_id": 28, "action": 32}),
    "FaceCue": (40, 8, {"emitted_at_ns": 0, "duration_ms": 8, "cue": 12, "_pad": 13, "target_object": 16}),
    "LearnerEvent": (88, 8, {"at_ns": 0, "task_id": 8, "merged_from": 12, "novelty": 20, "mastery": 24, "confidence": 28, "task_count": 32, "kind": 36, "behavior": 37, "success": 38, "_pad": 39, "label": 40, "action": 56}),
    "Heartbeat": (16, 8, {"at_ns": 0, "sequence": 8}),
    "ConsumedInput": (24, 8, {"last_sequence": 0, "last_published_at_ns": 8, "count": 16, "_pad": 20}),
    "CoreStep": (184, 8, {"step": 0, "now_ns": 8, "start_ns": 16, "seed": 24, "config_digest": 32, "tasks_digest": 40, "inputs": 48, "task_count": 168, "restored_tasks": 172, "send_failures": 176, "_pad": 177}),
    "TaskSummary": (256, 8, {"step": 0, "digest": 8, "q_sum": 16, "q_max": 24, "created_at_s": 32, "task_id": 40, "attempts": 44, "successes": 48, "patterns": 52, "q_entries": 56, "label_count": 60, "removed": 61, "goal_truncated": 62, "_pad": 63, "labels": 64, "goal": 128}),
    "SoundLevel": (16, 8, {"level_db": 0, "playing": 4, "_pad": 5, "at_ns": 8}),
    "TextLine": (136, 8, {"text": 0, "spoken_at_ns": 128}),
}


def check_layout() -> None:
    """Raises AssertionError if a structure differs from docs/topics.md."""
    for name, (size, align, offsets) in _LAYOUT.items():
        cls = globals()[name]
        assert ctypes.sizeof(cls) == size, f"sizeof {name}"
        assert ctypes.alignment(cls) == align, f"alignment {name}"
        for field, offset in offsets.items():
            assert getattr(cls, field).offset == offset, f"offset {name}.{field}"


check_layout()
