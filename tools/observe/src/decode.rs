//! [`Wire`]: what the introspection tools know of every payload type of the
//! `sge-types` registry: its exact bytes (recording), its value from bytes
//! (replay, reading a recording), a JSON view, a one-line text view, and the
//! problems a sample from another process may carry (an unknown enum byte,
//! a count over its array's capacity, a string that is not UTF-8).
//!
//! # Examples
//!
//! ```
//! use sge_observe::decode::{self, Wire};
//! use sge_types::{Heartbeat, SoundLevel};
//!
//! let beat = Heartbeat::new(5_000, 7);
//! let bytes = beat.bytes().to_vec();
//! assert_eq!(bytes.len(), size_of::<Heartbeat>());
//! let back = Heartbeat::from_bytes(&bytes).unwrap();
//! assert_eq!(back, beat);
//! assert_eq!(back.to_json()["sequence"], 7);
//! assert!(Heartbeat::from_bytes(&bytes[1..]).is_err());
//!
//! // A sample with an unknown enum byte is shown, and its problem named.
//! let mut level = SoundLevel::new(-20.0, true, 1);
//! level.playing = 9;
//! assert_eq!(level.problems(), vec!["playing = 9 (not 0 or 1)".to_string()]);
//! // JSON of any registry type from its bytes, by type name:
//! let json = decode::json_of("sge::Heartbeat", &bytes).unwrap();
//! assert_eq!(json["at_ns"], 5_000);
//! ```

use serde_json::{json, Value};
use sge_types::{
    BeliefState, CameraDetections, CameraFrameHeader, FaceCue, FixedStr, Heartbeat, LearnerEvent,
    MocapFrame, MotorCommand, MotorStatus, SampleHeader, SoundLevel, TextLine, Utterance,
};

/// The bytes of a sample do not make a value of the type.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Wrong length.
    #[error("{type_name} is {expected} bytes, got {got}")]
    Length {
        /// The type.
        type_name: &'static str,
        /// `size_of` the type.
        expected: usize,
        /// The bytes given.
        got: usize,
    },
    /// Not a type of the registry.
    #[error("unknown type {0:?}: not in the sge-types registry")]
    UnknownType(String),
}

mod sealed {
    pub trait Sealed {}
}

/// A payload (or user header) type of the registry: plain old data.
///
/// Every implementor is `#[repr(C)]` with only integer and float fields,
/// arrays of them and nested such structs, and explicit `_pad` fields, so
/// every byte is initialized and every bit pattern is a valid value (the
/// layout tests of `sge-types` assert the sizes and offsets). That is what
/// makes [`Wire::bytes`] and [`Wire::from_bytes`] sound; the trait is
/// sealed so no other type can claim it.
pub trait Wire: sealed::Sealed + Copy + std::fmt::Debug + Sized + 'static {
    /// The iceoryx2 type name (`sge::…`).
    const TYPE_NAME: &'static str;

    /// The value's bytes as they lie in shared memory.
    fn bytes(&self) -> &[u8] {
        // SAFETY: `Self` is one of the sealed POD types above: no implicit
        // padding, so all `size_of::<Self>()` bytes are initialized.
        #[allow(unsafe_code)]
        unsafe {
            std::slice::from_raw_parts((self as *const Self).cast::<u8>(), size_of::<Self>())
        }
    }

    /// The value whose bytes these are.
    ///
    /// # Errors
    /// [`DecodeError::Length`] unless `bytes` is exactly `size_of::<Self>()`.
    fn from_bytes(bytes: &[u8]) -> Result<Self, DecodeError> {
        if bytes.len() != size_of::<Self>() {
            return Err(DecodeError::Length {
                type_name: Self::TYPE_NAME,
                expected: size_of::<Self>(),
                got: bytes.len(),
            });
        }
        // SAFETY: the length is checked, `read_unaligned` needs no alignment,
        // and every bit pattern is a valid `Self` (see the trait docs).
        #[allow(unsafe_code)]
        Ok(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<Self>()) })
    }

    /// Every field, enums by name, strings as text, arrays cut to their count.
    fn to_json(&self) -> Value;

    /// One line for a terminal.
    fn line(&self) -> String;

    /// What is wrong with the value, if anything (empty: nothing).
    fn problems(&self) -> Vec<String>;
}

fn s<const N: usize>(f: &FixedStr<N>) -> Value {
    match f.try_as_str() {
        Ok(t) => Value::String(t.to_string()),
        Err(_) => Value::String(format!("{}\u{fffd}", f.as_str())),
    }
}

fn str_problem<const N: usize>(field: &str, f: &FixedStr<N>, out: &mut Vec<String>) {
    if f.try_as_str().is_err() {
        out.push(format!("{field} is not UTF-8"));
    }
}

fn count_problem(field: &str, count: usize, cap: usize, out: &mut Vec<String>) {
    if count > cap {
        out.push(format!("{field} = {count} exceeds the capacity {cap}"));
    }
}

fn enum_name<E: Copy, X>(r: Result<E, X>, name: impl Fn(E) -> &'static str, raw: u8) -> Value {
    match r {
        Ok(e) => Value::String(name(e).to_string()),
        Err(_) => Value::String(format!("unknown({raw})")),
    }
}

fn enum_problem<E, X>(field: &str, r: Result<E, X>, raw: u8, out: &mut Vec<String>) {
    if r.is_err() {
        out.push(format!("{field} = {raw} is not a known value"));
    }
}

macro_rules! wire_type {
    ($t:ty, $name:literal) => {
        impl sealed::Sealed for $t {}
        const _: () = assert!(size_of::<$t>() > 0);
        impl WireName for $t {
            const NAME: &'static str = $name;
        }
    };
}

/// The type name of a registry type (helper of the `Wire` impls).
trait WireName {
    const NAME: &'static str;
}

wire_type!(SampleHeader, "sge::SampleHeader");
wire_type!(CameraFrameHeader, "sge::CameraFrameHeader");
wire_type!(MocapFrame, "sge::MocapFrame");
wire_type!(Utterance, "sge::Utterance");
wire_type!(CameraDetections, "sge::CameraDetections");
wire_type!(BeliefState, "sge::BeliefState");
wire_type!(MotorCommand, "sge::MotorCommand");
wire_type!(MotorStatus, "sge::MotorStatus");
wire_type!(FaceCue, "sge::FaceCue");
wire_type!(LearnerEvent, "sge::LearnerEvent");
wire_type!(Heartbeat, "sge::Heartbeat");
wire_type!(SoundLevel, "sge::SoundLevel");
wire_type!(TextLine, "sge::TextLine");

mod trace;

impl Wire for SampleHeader {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        json!({"sequence": self.sequence, "born_at_ns": self.born_at_ns,
               "published_at_ns": self.published_at_ns, "source_id": self.source_id})
    }
    fn line(&self) -> String {
        format!("seq {} src {}", self.sequence, self.source_id)
    }
    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if self.published_at_ns < self.born_at_ns {
            p.push("published_at_ns is before born_at_ns".into());
        }
        p
    }
}

impl Wire for CameraFrameHeader {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        let f = self.pixel_format.to_le_bytes();
        json!({"header": self.header.to_json(), "width": self.width, "height": self.height,
               "stride": self.stride, "pixel_format": String::from_utf8_lossy(&f),
               "frame_number": self.frame_number})
    }
    fn line(&self) -> String {
        let f = self.pixel_format.to_le_bytes();
        format!(
            "frame #{} {}x{} stride {} {}",
            self.frame_number,
            self.width,
            self.height,
            self.stride,
            String::from_utf8_lossy(&f)
        )
    }
    fn problems(&self) -> Vec<String> {
        let mut p = self.header.problems();
        if (self.stride as u64) < self.width as u64 {
            p.push(format!("stride {} < width {}", self.stride, self.width));
        }
        p
    }
}

impl Wire for MocapFrame {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        let bodies: Vec<Value> = self
            .bodies()
            .iter()
            .map(|b| {
                json!({"name": s(&b.name), "translation_mm": b.translation_mm,
                       "rotation_quat": b.rotation_quat, "euler_xyz_rad": b.euler_xyz_rad,
                       "valid": b.valid != 0})
            })
            .collect();
        json!({"frame_number": self.frame_number, "body_count": self.body_count, "bodies": bodies})
    }
    fn line(&self) -> String {
        let bodies: Vec<String> = self
            .bodies()
            .iter()
            .map(|b| {
                let t = b.translation_mm;
                format!(
                    "{}{} ({:.0}, {:.0}, {:.0})",
                    b.name.as_str(),
                    if b.valid != 0 { "" } else { " [occluded]" },
                    t[0],
                    t[1],
                    t[2]
                )
            })
            .collect();
        format!("frame {}: {}", self.frame_number, bodies.join(", "))
    }
    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        count_problem(
            "body_count",
            self.body_count as usize,
            sge_types::mocap::MAX_BODIES,
            &mut p,
        );
        for (i, b) in self.bodies().iter().enumerate() {
            str_problem(&format!("bodies[{i}].name"), &b.name, &mut p);
            if b.valid > 1 {
                p.push(format!("bodies[{i}].valid = {} (not 0 or 1)", b.valid));
            }
        }
        p
    }
}

fn act_json(u: &Utterance) -> Value {
    let a = &u.act;
    let labels: Vec<Value> = a.labels().iter().map(s).collect();
    json!({"kind": enum_name(a.kind(), |k| k.name(), a.kind), "action": s(&a.action),
           "labels": labels, "point_target": s(&a.point_target)})
}

impl Wire for Utterance {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        json!({"spoken_at_ns": self.spoken_at_ns, "confidence": self.confidence,
               "act": act_json(self), "text": s(&self.text)})
    }
    fn line(&self) -> String {
        let kind = enum_name(self.act.kind(), |k| k.name(), self.act.kind);
        let labels: Vec<&str> = self.act.labels().iter().map(|l| l.as_str()).collect();
        format!(
            "{:?} -> {} action {:?} labels {:?} point {:?} (conf {:.2})",
            self.text.as_str(),
            kind.as_str().unwrap_or_default(),
            self.act.action.as_str(),
            labels,
            self.act.point_target.as_str(),
            self.confidence
        )
    }
    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        enum_problem("act.kind", self.act.kind(), self.act.kind, &mut p);
        count_problem(
            "act.label_count",
            usize::from(self.act.label_count),
            sge_types::speech::MAX_LABELS,
            &mut p,
        );
        str_problem("text", &self.text, &mut p);
        str_problem("act.action", &self.act.action, &mut p);
        p
    }
}

impl Wire for CameraDetections {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        let d: Vec<Value> = self
            .detections()
            .iter()
            .map(|d| {
                json!({"label": s(&d.label), "class_value": s(&d.class_value),
                       "confidence": d.confidence, "bbox": d.bbox,
                       "position_mm": d.position_mm})
            })
            .collect();
        json!({"frame_number": self.frame_number, "count": self.count, "detections": d})
    }
    fn line(&self) -> String {
        let d: Vec<String> = self
            .detections()
            .iter()
            .map(|d| {
                format!(
                    "{}={} ({:.2})",
                    d.label.as_str(),
                    d.class_value.as_str(),
                    d.confidence
                )
            })
            .collect();
        format!("frame {}: [{}]", self.frame_number, d.join(", "))
    }
    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        count_problem(
            "count",
            self.count as usize,
            sge_types::camera::MAX_DETECTIONS,
            &mut p,
        );
        for (i, d) in self.detections().iter().enumerate() {
            str_problem(&format!("detections[{i}].label"), &d.label, &mut p);
        }
        p
    }
}

impl Wire for BeliefState {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        let b: Vec<Value> = self
            .beliefs()
            .iter()
            .map(|b| {
                let percepts: serde_json::Map<String, Value> = b
                    .percepts()
                    .iter()
                    .map(|p| (p.name.as_str().to_string(), s(&p.value)))
                    .collect();
                json!({"belief_id": b.belief_id, "stale": b.stale != 0, "percepts": percepts})
            })
            .collect();
        json!({"state_id": self.state_id, "belief_count": self.belief_count, "beliefs": b})
    }
    fn line(&self) -> String {
        let b: Vec<String> = self
            .beliefs()
            .iter()
            .map(|b| {
                let p: Vec<String> = b
                    .percepts()
                    .iter()
                    .map(|p| format!("{}={}", p.name.as_str(), p.value.as_str()))
                    .collect();
                format!("#{}{{{}}}", b.belief_id, p.join(" "))
            })
            .collect();
        format!("state {}: {}", self.state_id, b.join(" "))
    }
    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        count_problem(
            "belief_count",
            self.belief_count as usize,
            sge_types::belief::MAX_BELIEFS,
            &mut p,
        );
        for (i, b) in self.beliefs().iter().enumerate() {
            count_problem(
                &format!("beliefs[{i}].percept_count"),
                b.percept_count as usize,
                sge_types::belief::MAX_PERCEPTS,
                &mut p,
            );
        }
        p
    }
}

impl Wire for MotorCommand {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        json!({"command_seq": self.command_seq, "issued_at_ns": self.issued_at_ns,
               "deadline_ns": self.deadline_ns, "duration_ns": self.duration_ns,
               "action": s(&self.action), "target_object": s(&self.target_object)})
    }
    fn line(&self) -> String {
        format!(
            "command {} {} target {:?} ({} ms)",
            self.command_seq,
            self.action.as_str(),
            self.target_object.as_str(),
            self.duration_ns / 1_000_000
        )
    }
    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        str_problem("action", &self.action, &mut p);
        str_problem("target_object", &self.target_object, &mut p);
        p
    }
}

impl Wire for MotorStatus {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        json!({"command_seq": self.command_seq, "started_at_ns": self.started_at_ns,
               "finished_at_ns": self.finished_at_ns,
               "state": enum_name(self.state(), |k| k.name(), self.state),
               "reject_reason": enum_name(self.reject_reason(), |k| k.name(), self.reject_reason),
               "action": s(&self.action)})
    }
    fn line(&self) -> String {
        let st = enum_name(self.state(), |k| k.name(), self.state);
        let why = enum_name(self.reject_reason(), |k| k.name(), self.reject_reason);
        format!(
            "command {} {} {}{}",
            self.command_seq,
            self.action.as_str(),
            st.as_str().unwrap_or_default(),
            match why.as_str() {
                Some("None") | None => String::new(),
                Some(w) => format!(" ({w})"),
            }
        )
    }
    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        enum_problem("state", self.state(), self.state, &mut p);
        enum_problem(
            "reject_reason",
            self.reject_reason(),
            self.reject_reason,
            &mut p,
        );
        p
    }
}

impl Wire for FaceCue {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        json!({"emitted_at_ns": self.emitted_at_ns, "duration_ms": self.duration_ms,
               "cue": enum_name(self.cue(), |k| k.name(), self.cue),
               "target_object": s(&self.target_object)})
    }
    fn line(&self) -> String {
        let c = enum_name(self.cue(), |k| k.name(), self.cue);
        format!(
            "{} {:?} for {} ms",
            c.as_str().unwrap_or_default(),
            self.target_object.as_str(),
            self.duration_ms
        )
    }
    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        enum_problem("cue", self.cue(), self.cue, &mut p);
        p
    }
}

impl Wire for LearnerEvent {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        json!({"at_ns": self.at_ns, "task_id": self.task_id, "merged_from": self.merged_from,
               "novelty": self.novelty, "mastery": self.mastery, "confidence": self.confidence,
               "task_count": self.task_count,
               "kind": enum_name(self.kind(), |k| k.name(), self.kind),
               "behavior": enum_name(self.behavior(), |k| k.name(), self.behavior),
               "success": self.success != 0, "label": s(&self.label), "action": s(&self.action)})
    }
    fn line(&self) -> String {
        let k = enum_name(self.kind(), |k| k.name(), self.kind);
        let b = enum_name(self.behavior(), |k| k.name(), self.behavior);
        format!(
            "{} task {} behavior {} novelty {:.3} mastery {:.3} tasks {} action {:?} label {:?}",
            k.as_str().unwrap_or_default(),
            if self.task_id == sge_types::learner::NO_TASK {
                "-".to_string()
            } else {
                self.task_id.to_string()
            },
            b.as_str().unwrap_or_default(),
            self.novelty,
            self.mastery,
            self.task_count,
            self.action.as_str(),
            self.label.as_str()
        )
    }
    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        enum_problem("kind", self.kind(), self.kind, &mut p);
        enum_problem("behavior", self.behavior(), self.behavior, &mut p);
        p
    }
}

impl Wire for Heartbeat {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        json!({"at_ns": self.at_ns, "sequence": self.sequence})
    }
    fn line(&self) -> String {
        format!("beat {} at {} ns", self.sequence, self.at_ns)
    }
    fn problems(&self) -> Vec<String> {
        Vec::new()
    }
}

impl Wire for SoundLevel {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        json!({"level_db": self.level_db, "playing": self.playing != 0, "at_ns": self.at_ns})
    }
    fn line(&self) -> String {
        format!(
            "{:.1} dB{}",
            self.level_db,
            if self.playing != 0 { " playing" } else { "" }
        )
    }
    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if self.playing > 1 {
            p.push(format!("playing = {} (not 0 or 1)", self.playing));
        }
        p
    }
}

impl Wire for TextLine {
    const TYPE_NAME: &'static str = <Self as WireName>::NAME;
    fn to_json(&self) -> Value {
        json!({"text": s(&self.text), "spoken_at_ns": self.spoken_at_ns})
    }
    fn line(&self) -> String {
        format!("{:?}", self.text.as_str())
    }
    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        str_problem("text", &self.text, &mut p);
        p
    }
}

/// A sample's payload (or header) as the tools show it.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    /// Every field ([`Wire::to_json`]).
    pub json: Value,
    /// One line ([`Wire::line`]).
    pub line: String,
    /// What is wrong with it ([`Wire::problems`]).
    pub problems: Vec<String>,
}

/// Decodes the bytes of a value of the registry type `type_name`.
///
/// # Errors
/// [`DecodeError`] for an unknown type or a wrong length.
pub fn decode(type_name: &str, bytes: &[u8]) -> Result<Decoded, DecodeError> {
    fn d<T: Wire>(b: &[u8]) -> Result<Decoded, DecodeError> {
        T::from_bytes(b).map(|v| Decoded {
            json: v.to_json(),
            line: v.line(),
            problems: v.problems(),
        })
    }
    match type_name {
        "sge::SampleHeader" => d::<SampleHeader>(bytes),
        "sge::CameraFrameHeader" => d::<CameraFrameHeader>(bytes),
        "sge::MocapFrame" => d::<MocapFrame>(bytes),
        "sge::Utterance" => d::<Utterance>(bytes),
        "sge::CameraDetections" => d::<CameraDetections>(bytes),
        "sge::BeliefState" => d::<BeliefState>(bytes),
        "sge::MotorCommand" => d::<MotorCommand>(bytes),
        "sge::MotorStatus" => d::<MotorStatus>(bytes),
        "sge::FaceCue" => d::<FaceCue>(bytes),
        "sge::LearnerEvent" => d::<LearnerEvent>(bytes),
        "sge::Heartbeat" => d::<Heartbeat>(bytes),
        "sge::SoundLevel" => d::<SoundLevel>(bytes),
        "sge::TextLine" => d::<TextLine>(bytes),
        "sge::CoreStep" => d::<sge_types::CoreStep>(bytes),
        "sge::TaskSummary" => d::<sge_types::TaskSummary>(bytes),
        other => Err(DecodeError::UnknownType(other.to_string())),
    }
}

/// The JSON of a value of the registry type `type_name` from its bytes.
///
/// # Errors
/// [`DecodeError`] for an unknown type or a wrong length.
pub fn json_of(type_name: &str, bytes: &[u8]) -> Result<Value, DecodeError> {
    decode(type_name, bytes).map(|d| d.json)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sge_types::services::{PayloadKind, TOPICS};
    use sge_types::{RigidBody, ScaffoldKind};

    #[test]
    fn every_registry_type_has_a_json_view_of_its_size() {
        for t in TOPICS {
            if t.payload_kind == PayloadKind::Fixed {
                let zeros = vec![0u8; t.payload.size];
                assert!(
                    json_of(t.payload.type_name, &zeros).is_ok(),
                    "{}",
                    t.service
                );
                assert!(json_of(t.payload.type_name, &zeros[1..]).is_err());
            }
            let zeros = vec![0u8; t.user_header.size];
            assert!(json_of(t.user_header.type_name, &zeros).is_ok());
        }
        assert!(matches!(
            json_of("sge::Nope", &[]),
            Err(DecodeError::UnknownType(_))
        ));
    }

    #[test]
    fn bytes_round_trip_and_json_shows_the_fields() {
        let mut f = MocapFrame::new(42);
        f.try_push(RigidBody::new(
            FixedStr::new("box").unwrap(),
            [1.0, 2.0, 3.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0; 3],
        ))
        .unwrap();
        let b = f.bytes().to_vec();
        let back = MocapFrame::from_bytes(&b).unwrap();
        assert_eq!(back.bytes(), &b[..]);
        let j = back.to_json();
        assert_eq!(j["frame_number"], 42);
        assert_eq!(j["bodies"][0]["name"], "box");
        assert_eq!(j["bodies"][0]["translation_mm"][2], 3.0);
        assert!(back.line().contains("box (1, 2, 3)"), "{}", back.line());
        assert!(back.problems().is_empty());
    }

    #[test]
    fn bad_samples_are_shown_with_their_problems() {
        let mut f = MocapFrame::new(1);
        f.body_count = 99; // a foreign process wrote garbage
        assert_eq!(f.bodies().len(), 32);
        assert_eq!(
            f.problems()[0],
            "body_count = 99 exceeds the capacity 32".to_string()
        );
        let mut u = Utterance::EMPTY;
        u.act.kind = 200;
        u.text.bytes[0] = 0xff;
        let p = u.problems();
        assert!(p.iter().any(|x| x == "act.kind = 200 is not a known value"));
        assert!(p.iter().any(|x| x == "text is not UTF-8"));
        assert_eq!(u.to_json()["act"]["kind"], "unknown(200)");
        let mut ok = Utterance::EMPTY;
        ok.act = sge_types::ScaffoldAct::new(ScaffoldKind::TaskLabel);
        assert_eq!(ok.to_json()["act"]["kind"], "TaskLabel");
    }
}
