//! The writer thread of [`Recorder`](super::Recorder): MCAP channels,
//! schemas, the raw messages and the Foxglove views.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::sync::atomic::Ordering;
use std::sync::mpsc::Receiver;

use sge_types::services::TopicInfo;

use super::super::mcap_schema::{self as schema, View};
use super::{Msg, RecordError, Shared, Written};

/// Per topic: its channels (the raw one first) and what each carries.
type Channels = Vec<Vec<(u16, View)>>;

fn add_channels(
    w: &mut mcap::Writer<BufWriter<File>>,
    topics: &[&'static TopicInfo],
    foxglove: bool,
) -> Result<Channels, mcap::McapError> {
    let none = BTreeMap::new();
    let mut c = Channels::new();
    for t in topics {
        let mut ids = Vec::new();
        for spec in schema::channels_of(t, foxglove) {
            // The writer keeps one schema record per distinct schema.
            let sid = w.add_schema(&spec.schema_name, spec.schema_encoding, &spec.schema)?;
            let id = w.add_channel(sid, &spec.topic, spec.message_encoding, &none)?;
            ids.push((id, spec.view));
        }
        c.push(ids);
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
    for m in rx {
        shared.in_flight.fetch_sub(m.data.len(), Ordering::SeqCst);
        let t = topics[m.topic];
        let at = (i128::from(m.published_ns) + offset).max(0) as u64;
        let hlen = t.user_header.size.min(m.data.len());
        let (h, p) = m.data.split_at(hlen);
        for &(id, view) in &ch[m.topic] {
            let header = mcap::records::MessageHeader {
                channel_id: id,
                sequence: m.sequence as u32,
                log_time: at,
                publish_time: at,
            };
            if view == View::Raw {
                w.write_to_known_channel(&header, &m.data).map_err(err)?;
                written[m.topic] += 1;
            } else if let Some(v) = schema::view_message(t, view, h, p, at) {
                w.write_to_known_channel(&header, v.to_string().as_bytes())
                    .map_err(err)?;
            } else {
                continue;
            }
            messages += 1;
        }
    }
    w.finish().map_err(err)?;
    Ok((written, messages))
}
