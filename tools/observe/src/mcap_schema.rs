//! What `sge record` writes into MCAP, besides the bytes: the schema of
//! every raw channel (the registry entry of its topic, so a reader can check
//! it decodes what it thinks), and the Foxglove views (`foxglove.RawImage`,
//! `foxglove.FrameTransforms`, and a JSON mirror of every fixed-size topic)
//! as JSON with JSON-Schema schemas, which Foxglove reads without a plugin
//! or a code generator.
//!
//! A raw channel is named like its topic (`sge/mocap/frame`); its message
//! encoding is [`RAW_ENCODING`] and each message is the sample's user
//! header bytes followed by its payload bytes, exactly as they lay in
//! shared memory. Its schema (encoding [`RAW_ENCODING`]) is the JSON
//! [`raw_schema`].
//!
//! # Examples
//!
//! ```
//! use sge_observe::mcap_schema::{raw_schema, check_raw_schema, base64};
//! use sge_types::services;
//!
//! let info = services::topic(services::MOCAP_FRAME).unwrap();
//! let (name, data) = raw_schema(info);
//! assert_eq!(name, "sge::SampleHeader+sge::MocapFrame");
//! assert_eq!(check_raw_schema(&data).unwrap().service, "sge/mocap/frame");
//! assert!(check_raw_schema(br#"{"service":"sge/mocap/frame"}"#).is_err());
//! assert_eq!(base64(b"hello"), "aGVsbG8=");
//! ```

use serde_json::{json, Value};
use sge_types::services::{self, PayloadKind, TopicInfo};
use sge_types::{CameraFrameHeader, MocapFrame};

/// Message and schema encoding of the raw channels: `#[repr(C)]` bytes of
/// the user header, then of the payload (layouts in docs/topics.md).
pub const RAW_ENCODING: &str = "sge-repr-c";

/// Suffix of the JSON mirror channel of a topic (`sge/belief/state/json`).
pub const JSON_SUFFIX: &str = "/json";
/// Suffix of the `foxglove.FrameTransforms` channel of the mocap topic.
pub const TF_SUFFIX: &str = "/tf";
/// Suffix of the `foxglove.RawImage` channel of a camera topic.
pub const IMAGE_SUFFIX: &str = "/image";

/// Why a recorded schema does not fit the registry.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SchemaError {
    /// Not JSON, or a field missing.
    #[error("schema is not an sge raw schema: {0}")]
    Malformed(String),
    /// The topic is not in this build's registry.
    #[error("topic {0:?} of the recording is not in this build's sge-types registry")]
    UnknownTopic(String),
    /// Another type, size or alignment.
    #[error("topic {service}: recorded as {recorded}, this build has {ours} (recorded by another revision?)")]
    Mismatch {
        /// The topic.
        service: String,
        /// What the file says.
        recorded: String,
        /// What the registry says.
        ours: String,
    },
}

fn type_json(t: &services::TypeInfo) -> Value {
    json!({"type_name": t.type_name, "size": t.size, "align": t.align})
}

fn registry_json(info: &TopicInfo) -> Value {
    json!({
        "service": info.service,
        "payload_kind": match info.payload_kind { PayloadKind::Fixed => "fixed", PayloadKind::Slice => "slice" },
        "payload": type_json(&info.payload),
        "user_header": type_json(&info.user_header),
    })
}

/// The schema of a topic's raw channel: its name and its data.
pub fn raw_schema(info: &TopicInfo) -> (String, Vec<u8>) {
    let mut v = registry_json(info);
    v["message"] = json!("user header bytes, then payload bytes (docs/topics.md)");
    (
        format!("{}+{}", info.user_header.type_name, info.payload.type_name),
        v.to_string().into_bytes(),
    )
}

/// Checks a raw schema against this build's registry; returns the topic.
///
/// # Errors
/// [`SchemaError`].
pub fn check_raw_schema(data: &[u8]) -> Result<&'static TopicInfo, SchemaError> {
    let v: Value =
        serde_json::from_slice(data).map_err(|e| SchemaError::Malformed(e.to_string()))?;
    let service = v["service"]
        .as_str()
        .ok_or_else(|| SchemaError::Malformed("no service".into()))?;
    let info = services::topic(service).ok_or_else(|| SchemaError::UnknownTopic(service.into()))?;
    let ours = registry_json(info);
    for k in ["payload_kind", "payload", "user_header"] {
        if v[k] != ours[k] {
            return Err(SchemaError::Mismatch {
                service: service.into(),
                recorded: v[k].to_string(),
                ours: ours[k].to_string(),
            });
        }
    }
    Ok(info)
}

/// A permissive JSON Schema for the JSON mirror of a registry type.
pub fn json_mirror_schema(info: &TopicInfo) -> Vec<u8> {
    json!({
        "title": info.payload.type_name,
        "description": format!("{} decoded by sge record (see docs/topics.md)", info.service),
        "type": "object",
        "properties": {"header": {"type": "object"}, "payload": {"type": "object"}}
    })
    .to_string()
    .into_bytes()
}

fn time_schema() -> Value {
    json!({"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0},
           "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}})
}

fn vec3_schema() -> Value {
    json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}})
}

/// JSON Schema of `foxglove.RawImage` (the fields Foxglove's image panel reads).
pub fn raw_image_schema() -> Vec<u8> {
    json!({
        "title": "foxglove.RawImage",
        "description": "A raw image",
        "type": "object",
        "properties": {
            "timestamp": time_schema(),
            "frame_id": {"type": "string"},
            "width": {"type": "integer", "minimum": 0},
            "height": {"type": "integer", "minimum": 0},
            "encoding": {"type": "string"},
            "step": {"type": "integer", "minimum": 0},
            "data": {"type": "string", "contentEncoding": "base64"}
        }
    })
    .to_string()
    .into_bytes()
}

/// JSON Schema of `foxglove.FrameTransforms`.
pub fn frame_transforms_schema() -> Vec<u8> {
    let quat = json!({"type": "object", "properties": {"x": {"type": "number"},
        "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}});
    json!({
        "title": "foxglove.FrameTransforms",
        "description": "An array of FrameTransform messages",
        "type": "object",
        "properties": {"transforms": {"type": "array", "items": {
            "title": "foxglove.FrameTransform",
            "type": "object",
            "properties": {
                "timestamp": time_schema(),
                "parent_frame_id": {"type": "string"},
                "child_frame_id": {"type": "string"},
                "translation": vec3_schema(),
                "rotation": quat
            }
        }}}
    })
    .to_string()
    .into_bytes()
}

fn stamp(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// A mocap frame as `foxglove.FrameTransforms`: every valid body a child of
/// `world`, millimetres as metres, stamped `at_ns` (wall clock).
pub fn frame_transforms(frame: &MocapFrame, at_ns: u64) -> Value {
    let t: Vec<Value> = frame
        .bodies()
        .iter()
        .filter(|b| b.is_valid())
        .map(|b| {
            let [x, y, z] = b.translation_mm;
            let [qx, qy, qz, qw] = b.rotation_quat;
            json!({"timestamp": stamp(at_ns), "parent_frame_id": "world",
                   "child_frame_id": b.name.as_str(),
                   "translation": {"x": x / 1000.0, "y": y / 1000.0, "z": z / 1000.0},
                   "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}})
        })
        .collect();
    json!({ "transforms": t })
}

/// A camera frame as `foxglove.RawImage` (`rgb8`), or `None` if the pixel
/// format is not packed RGB or the payload is shorter than the header says.
pub fn raw_image(
    h: &CameraFrameHeader,
    pixels: &[u8],
    frame_id: &str,
    at_ns: u64,
) -> Option<Value> {
    if h.pixel_format != sge_types::camera::PIXEL_FORMAT_RGB3 {
        return None;
    }
    let len = usize::try_from(h.frame_len()).ok()?;
    if pixels.len() < len || (h.stride as u64) < h.width as u64 * 3 {
        return None;
    }
    Some(
        json!({"timestamp": stamp(at_ns), "frame_id": frame_id, "width": h.width,
                "height": h.height, "encoding": "rgb8", "step": h.stride,
                "data": base64(&pixels[..len])}),
    )
}

/// Which view of a topic a channel carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// The exact sample bytes ([`RAW_ENCODING`]), channel `TOPIC`.
    Raw,
    /// The JSON mirror of a fixed-size topic, channel `TOPIC/json`.
    Json,
    /// `foxglove.FrameTransforms` of the mocap bodies, channel `TOPIC/tf`.
    Transforms,
    /// `foxglove.RawImage` of a camera frame, channel `TOPIC/image`.
    Image,
}

/// One channel of a recording (`sge record`) or of the live view
/// (`sge run --foxglove`): both take theirs from [`channels_of`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelSpec {
    /// What it carries.
    pub view: View,
    /// The channel's topic.
    pub topic: String,
    /// Encoding of its messages ([`RAW_ENCODING`] or `json`).
    pub message_encoding: &'static str,
    /// The schema's name.
    pub schema_name: String,
    /// The schema's encoding ([`RAW_ENCODING`] or `jsonschema`).
    pub schema_encoding: &'static str,
    /// The schema.
    pub schema: Vec<u8>,
}

/// The channels of a registry topic: its raw channel first, then, with
/// `foxglove`, its JSON mirror (fixed-size topics), its transforms (the
/// mocap topic) or its image (camera frame topics).
pub fn channels_of(t: &TopicInfo, foxglove: bool) -> Vec<ChannelSpec> {
    let (name, data) = raw_schema(t);
    let mut v = vec![ChannelSpec {
        view: View::Raw,
        topic: t.service.to_string(),
        message_encoding: RAW_ENCODING,
        schema_name: name,
        schema_encoding: RAW_ENCODING,
        schema: data,
    }];
    if !foxglove {
        return v;
    }
    let json = |view, suffix: &str, schema_name: String, schema: Vec<u8>| ChannelSpec {
        view,
        topic: format!("{}{suffix}", t.service),
        message_encoding: "json",
        schema_name,
        schema_encoding: "jsonschema",
        schema,
    };
    if t.payload_kind == PayloadKind::Fixed {
        v.push(json(
            View::Json,
            JSON_SUFFIX,
            format!("{}.json", t.payload.type_name),
            json_mirror_schema(t),
        ));
    }
    if t.service == services::MOCAP_FRAME {
        v.push(json(
            View::Transforms,
            TF_SUFFIX,
            "foxglove.FrameTransforms".into(),
            frame_transforms_schema(),
        ));
    } else if t.payload_kind == PayloadKind::Slice {
        v.push(json(
            View::Image,
            IMAGE_SUFFIX,
            "foxglove.RawImage".into(),
            raw_image_schema(),
        ));
    }
    v
}

/// A sample of `t` (its user header bytes `h`, payload bytes `p`) as the
/// JSON message of `view`, stamped `at_ns` (wall clock); `None` for
/// [`View::Raw`] (its message is the bytes themselves), for a view the
/// topic does not have, or when the sample does not decode.
pub fn view_message(t: &TopicInfo, view: View, h: &[u8], p: &[u8], at_ns: u64) -> Option<Value> {
    use crate::decode::{self, Wire};
    match view {
        View::Raw => None,
        View::Json if t.payload_kind == PayloadKind::Fixed => {
            match (
                decode::json_of(t.user_header.type_name, h),
                decode::json_of(t.payload.type_name, p),
            ) {
                (Ok(h), Ok(p)) => Some(json!({"header": h, "payload": p})),
                _ => None,
            }
        }
        View::Transforms if t.service == services::MOCAP_FRAME => MocapFrame::from_bytes(p)
            .ok()
            .map(|f| frame_transforms(&f, at_ns)),
        View::Image if t.payload_kind == PayloadKind::Slice => CameraFrameHeader::from_bytes(h)
            .ok()
            .and_then(|fh| raw_image(&fh, p, t.service, at_ns)),
        _ => None,
    }
}

/// Standard base64 with padding (RFC 4648), as JSON `bytes` fields use.
pub fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= c.len() {
                out.push(A[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decode::Wire;
    use sge_types::{FixedStr, RigidBody};

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn every_topic_schema_checks_and_a_changed_one_is_refused() {
        for t in services::TOPICS {
            let (_, data) = raw_schema(t);
            assert_eq!(check_raw_schema(&data).unwrap().service, t.service);
        }
        let info = services::topic(services::BELIEF_STATE).unwrap();
        let (_, data) = raw_schema(info);
        let mut v: Value = serde_json::from_slice(&data).unwrap();
        v["payload"]["size"] = json!(8);
        let err = check_raw_schema(v.to_string().as_bytes()).unwrap_err();
        assert!(matches!(err, SchemaError::Mismatch { .. }), "{err}");
        v["service"] = json!("sge/gone");
        assert!(matches!(
            check_raw_schema(v.to_string().as_bytes()),
            Err(SchemaError::UnknownTopic(_))
        ));
    }

    #[test]
    fn foxglove_views_carry_metres_and_pixels() {
        let mut f = MocapFrame::new(3);
        f.try_push(RigidBody::new(
            FixedStr::new("box").unwrap(),
            [1000.0, 0.0, 500.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0; 3],
        ))
        .unwrap();
        let tf = frame_transforms(&f, 1_500_000_000);
        assert_eq!(tf["transforms"][0]["child_frame_id"], "box");
        assert_eq!(tf["transforms"][0]["translation"]["x"], 1.0);
        assert_eq!(tf["transforms"][0]["timestamp"]["nsec"], 500_000_000);
        let h = CameraFrameHeader {
            width: 2,
            height: 1,
            stride: 6,
            pixel_format: sge_types::camera::PIXEL_FORMAT_RGB3,
            ..CameraFrameHeader::EMPTY
        };
        let img = raw_image(&h, &[1, 2, 3, 4, 5, 6], "camera", 0).unwrap();
        assert_eq!(img["data"], "AQIDBAUG");
        assert_eq!(img["encoding"], "rgb8");
        // A header that claims more pixels than came is not an image.
        assert!(raw_image(&h, &[1, 2, 3], "camera", 0).is_none());
    }

    #[test]
    fn every_topic_has_its_raw_channel_first_and_the_views_it_converts() {
        for t in services::TOPICS {
            let raw_only = channels_of(t, false);
            assert_eq!(raw_only.len(), 1);
            let all = channels_of(t, true);
            assert_eq!(all[0], raw_only[0]);
            assert_eq!(all[0].topic, t.service);
            assert_eq!(
                (all[0].view, all[0].message_encoding),
                (View::Raw, RAW_ENCODING)
            );
            assert_eq!(all[0].schema, raw_schema(t).1);
            let views: Vec<View> = all[1..].iter().map(|c| c.view).collect();
            let expected = match (t.payload_kind, t.service) {
                (PayloadKind::Fixed, services::MOCAP_FRAME) => vec![View::Json, View::Transforms],
                (PayloadKind::Fixed, _) => vec![View::Json],
                (PayloadKind::Slice, _) => vec![View::Image],
            };
            assert_eq!(views, expected, "{}", t.service);
            for c in &all[1..] {
                assert_eq!(
                    (c.message_encoding, c.schema_encoding),
                    ("json", "jsonschema")
                );
                let schema: Value = serde_json::from_slice(&c.schema).unwrap();
                assert_eq!(schema["type"], "object", "{}", c.topic);
            }
            // Zero bytes of the right sizes convert to the JSON mirror; a
            // short payload does not; a view the topic lacks is None.
            let h = vec![0u8; t.user_header.size];
            if t.payload_kind == PayloadKind::Fixed {
                let p = vec![0u8; t.payload.size];
                let v = view_message(t, View::Json, &h, &p, 0).unwrap();
                assert!(v["header"].is_object() && v["payload"].is_object());
                assert!(view_message(t, View::Json, &h, &p[1..], 0).is_none());
                assert!(view_message(t, View::Image, &h, &p, 0).is_none());
            }
            assert!(view_message(t, View::Raw, &h, &[], 0).is_none());
        }
        let mocap = services::topic(services::MOCAP_FRAME).unwrap();
        let mut f = MocapFrame::new(1);
        f.try_push(RigidBody::new(
            FixedStr::new("cube").unwrap(),
            [0.0, 2000.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0; 3],
        ))
        .unwrap();
        let h = vec![0u8; mocap.user_header.size];
        let tf = view_message(mocap, View::Transforms, &h, f.bytes(), 7).unwrap();
        assert_eq!(tf, frame_transforms(&f, 7));
        assert_eq!(tf["transforms"][0]["translation"]["y"], 2.0);
    }
}
