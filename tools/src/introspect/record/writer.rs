//! The writer thread of [`Recorder`](super::Recorder): MCAP channels,
//! schemas, the raw messages and the Foxglove views.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::sync::atomic::Ordering;
use std::sync::mpsc::Receiver;

use sge_types::services::{self, PayloadKind, TopicInfo};
use sge_types::{CameraFrameHeader, MocapFrame};

use super::super::mcap_schema as schema;
use super::super::wire::{self, Wire};
use super::{Msg, RecordError, Shared, Written};

struct Channels {
    raw: Vec<u16>,
    json: Vec<Option<u16>>,
    extra: Vec<Option<u16>>,
}

fn add_channels(
    w: &mut mcap::Writer<BufWriter<File>>,
    topics: &[&'static TopicInfo],
    foxglove: bool,
) -> Result<Channels, mcap::McapError> {
    let none = BTreeMap::new();
    let mut c = Channels {
        raw: Vec::new(),
        json: Vec::new(),
        extra: Vec::new(),
    };
    let (tf, img) = if foxglove {
        (
            Some(w.add_schema(
                "foxglove.FrameTransforms",
                "jsonschema",
                &schema::frame_transforms_schema(),
            )?),
            Some(w.add_schema(
                "foxglove.RawImage",
                "jsonschema",
                &schema::raw_image_schema(),
            )?),
        )
    } else {
        (None, None)
    };
    for t in topics {
        let (name, data) = schema::raw_schema(t);
        let sid = w.add_schema(&name, schema::RAW_ENCODING, &data)?;
        c.raw
            .push(w.add_channel(sid, t.service, schema::RAW_ENCODING, &none)?);
        let mut json = None;
        let mut extra = None;
        if foxglove {
            if t.payload_kind == PayloadKind::Fixed {
                let sid = w.add_schema(
                    &format!("{}.json", t.payload.type_name),
                    "jsonschema",
                    &schema::json_mirror_schema(t),
                )?;
                let topic = format!("{}{}", t.service, schema::JSON_SUFFIX);
                json = Some(w.add_channel(sid, &topic, "json", &none)?);
            }
            if t.service == services::MOCAP_FRAME {
                let topic = format!("{}{}", t.service, schema::TF_SUFFIX);
                extra = tf
                    .map(|sid| w.add_channel(sid, &topic, "json", &none))
                    .transpose()?;
            } else if t.payload_kind == PayloadKind::Slice {
                let topic = format!("{}{}", t.service, schema::IMAGE_SUFFIX);
                extra = img
                    .map(|sid| w.add_channel(sid, &topic, "json", &none))
                    .transpose()?;
            }
        }
        c.json.push(json);
        c.extra.push(extra);
    }
    Ok(c)
}

#[allow(clippy::too_many_arguments)]
pub(super) fn write_loop(
    file: File,
    path: &str,
    rx: Receiver<Msg>,
    topics: &[&'static TopicInfo],
    foxglove: bool,
    prefix: &str,
    offset: i128,
    shared: &Shared,
) -> Result<Written, RecordError> {
    let err = |source| RecordError::Mcap {
        path: path.to_string(),
        source,
    };
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .profile("")
        .library(format!("sge-tools {}", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(file))
        .map_err(err)?;
    let ch = add_channels(&mut w, topics, foxglove).map_err(err)?;
    let mut meta = BTreeMap::new();
    meta.insert("prefix".to_string(), prefix.to_string());
    meta.insert("wall_minus_monotonic_ns".to_string(), offset.to_string());
    meta.insert("format".to_string(), "docs/introspection.md".to_string());
    w.write_metadata(&mcap::records::Metadata {
        name: "sge".into(),
        metadata: meta,
    })
    .map_err(err)?;
    let mut written = vec![0u64; topics.len()];
    let mut messages = 0u64;
    let mut seq_json = vec![0u32; topics.len()];
    for m in rx {
        shared.in_flight.fetch_sub(m.data.len(), Ordering::SeqCst);
        let t = topics[m.topic];
        let at = (i128::from(m.published_ns) + offset).max(0) as u64;
        let header = mcap::records::MessageHeader {
            channel_id: ch.raw[m.topic],
            sequence: m.sequence as u32,
            log_time: at,
            publish_time: at,
        };
        w.write_to_known_channel(&header, &m.data).map_err(err)?;
        written[m.topic] += 1;
        messages += 1;
        let hlen = t.user_header.size.min(m.data.len());
        let (h, p) = m.data.split_at(hlen);
        seq_json[m.topic] = seq_json[m.topic].wrapping_add(1);
        let mut side = |id: Option<u16>, v: Option<serde_json::Value>| -> Result<(), RecordError> {
            if let (Some(id), Some(v)) = (id, v) {
                let header = mcap::records::MessageHeader {
                    channel_id: id,
                    ..header
                };
                w.write_to_known_channel(&header, v.to_string().as_bytes())
                    .map_err(err)?;
                messages += 1;
            }
            Ok(())
        };
        if t.payload_kind == PayloadKind::Fixed {
            let v = match (
                wire::json_of(t.user_header.type_name, h),
                wire::json_of(t.payload.type_name, p),
            ) {
                (Ok(h), Ok(p)) => Some(serde_json::json!({"header": h, "payload": p})),
                _ => None,
            };
            side(ch.json[m.topic], v)?;
            if t.service == services::MOCAP_FRAME {
                let v = MocapFrame::from_bytes(p)
                    .ok()
                    .map(|f| schema::frame_transforms(&f, at));
                side(ch.extra[m.topic], v)?;
            }
        } else {
            let v = CameraFrameHeader::from_bytes(h)
                .ok()
                .and_then(|fh| schema::raw_image(&fh, p, t.service, at));
            side(ch.extra[m.topic], v)?;
        }
    }
    w.finish().map_err(err)?;
    Ok((written, messages))
}
