//! `sge info FILE.mcap [--json]` (like `ros2 bag info`): what a recording
//! holds, from its summary section: the file's size, its duration and
//! start and end times (the wall clock `sge record` writes), the message
//! count, each channel with its topic, encoding, schema and message count,
//! and the metadata (`prefix`, …). A file that is not MCAP, or has no
//! summary (a recording cut short), is a clear error.
//!
//! # Examples
//!
//! ```
//! use sge_observe::mcap_info::{utc, BagInfoError};
//!
//! assert_eq!(utc(0), "1970-01-01T00:00:00.000Z");
//! assert_eq!(utc(1_700_000_000_123_000_000), "2023-11-14T22:13:20.123Z");
//! let err = sge_observe::mcap_info::read(std::path::Path::new("/nonexistent.mcap")).unwrap_err();
//! assert!(matches!(err, BagInfoError::Io { .. }), "{err}");
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

/// One channel of a recording.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ChannelInfo {
    /// The channel id.
    pub id: u16,
    /// The topic.
    pub topic: String,
    /// The message encoding (`sge-repr-c`: raw bytes; `json`: a view).
    pub message_encoding: String,
    /// The schema's name ("" without one).
    pub schema: String,
    /// The schema's encoding ("" without one).
    pub schema_encoding: String,
    /// Messages on the channel.
    pub messages: u64,
}

/// What `sge info` says of a recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BagInfo {
    /// The file.
    pub file: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
    /// Messages in all channels.
    pub messages: u64,
    /// The first message's log time, ns since the epoch.
    pub start_ns: u64,
    /// The last message's log time, ns since the epoch.
    pub end_ns: u64,
    /// `end − start`, s.
    pub duration_s: f64,
    /// Chunks.
    pub chunks: u32,
    /// The channels, by id.
    pub channels: Vec<ChannelInfo>,
    /// The schemas' names, sorted.
    pub schemas: Vec<String>,
    /// The metadata records: name → key → value.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

/// Why a recording cannot be described.
#[derive(Debug, thiserror::Error)]
pub enum BagInfoError {
    /// The file cannot be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The reason.
        source: std::io::Error,
    },
    /// Not an MCAP file, or a damaged one.
    #[error("{path} is not a readable MCAP file: {source}")]
    Mcap {
        /// The file.
        path: String,
        /// The reason.
        source: mcap::McapError,
    },
    /// No summary section or no statistics.
    #[error(
        "{path} has no summary section with statistics (a recording cut short?); \
         `mcap recover` can rebuild one"
    )]
    NoSummary {
        /// The file.
        path: String,
    },
}

/// A UTC time of `ns` since the epoch, ISO 8601 with milliseconds.
pub fn utc(ns: u64) -> String {
    let secs = ns / 1_000_000_000;
    let ms = (ns % 1_000_000_000) / 1_000_000;
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Civil from days (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{ms:03}Z",
        rem / 3_600,
        rem % 3_600 / 60,
        rem % 60
    )
}

/// Reads the summary of the recording at `path`.
///
/// # Errors
/// [`BagInfoError`].
pub fn read(path: &Path) -> Result<BagInfo, BagInfoError> {
    let name = path.display().to_string();
    let buf = std::fs::read(path).map_err(|source| BagInfoError::Io {
        path: name.clone(),
        source,
    })?;
    let summary = mcap::Summary::read(&buf)
        .map_err(|source| BagInfoError::Mcap {
            path: name.clone(),
            source,
        })?
        .ok_or_else(|| BagInfoError::NoSummary { path: name.clone() })?;
    let stats = summary
        .stats
        .as_ref()
        .ok_or_else(|| BagInfoError::NoSummary { path: name.clone() })?;
    let channels = summary
        .channels
        .iter()
        .map(|(id, ch)| ChannelInfo {
            id: *id,
            topic: ch.topic.clone(),
            message_encoding: ch.message_encoding.clone(),
            schema: ch
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default(),
            schema_encoding: ch
                .schema
                .as_ref()
                .map(|s| s.encoding.clone())
                .unwrap_or_default(),
            messages: stats.channel_message_counts.get(id).copied().unwrap_or(0),
        })
        .collect();
    let mut schemas: Vec<String> = summary.schemas.values().map(|s| s.name.clone()).collect();
    schemas.sort();
    schemas.dedup();
    let metadata = metadata_of(&buf);
    let (start, end) = if stats.message_count == 0 {
        (0, 0)
    } else {
        (stats.message_start_time, stats.message_end_time)
    };
    Ok(BagInfo {
        file: path.to_path_buf(),
        bytes: buf.len() as u64,
        messages: stats.message_count,
        start_ns: start,
        end_ns: end,
        duration_s: end.saturating_sub(start) as f64 / 1e9,
        chunks: stats.chunk_count,
        channels,
        schemas,
        metadata,
    })
}

/// The metadata records of the file (none if it cannot be read).
fn metadata_of(buf: &[u8]) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut out = BTreeMap::new();
    let Ok(stream) = mcap::read::LinearReader::new(buf) else {
        return out;
    };
    for record in stream.flatten() {
        if let mcap::records::Record::Metadata(m) = record {
            out.insert(m.name, m.metadata);
        }
    }
    out
}

impl BagInfo {
    /// The text `sge info` prints.
    pub fn text(&self) -> String {
        let mut out = format!(
            "file:      {}\nsize:      {} bytes ({:.1} MiB)\nduration:  {:.3} s\n\
             start:     {} ({} ns)\nend:       {} ({} ns)\nmessages:  {}\nchunks:    {}\n",
            self.file.display(),
            self.bytes,
            self.bytes as f64 / (1024.0 * 1024.0),
            self.duration_s,
            utc(self.start_ns),
            self.start_ns,
            utc(self.end_ns),
            self.end_ns,
            self.messages,
            self.chunks
        );
        out.push_str(&format!("schemas:   {}\n", self.schemas.len()));
        for s in &self.schemas {
            out.push_str(&format!("  {s}\n"));
        }
        out.push_str(&format!("channels:  {}\n", self.channels.len()));
        for c in &self.channels {
            out.push_str(&format!(
                "  {:>3} {:<32} {:>9} msgs  {:<11} {}\n",
                c.id, c.topic, c.messages, c.message_encoding, c.schema
            ));
        }
        for (name, kv) in &self.metadata {
            out.push_str(&format!("metadata {name}:\n"));
            for (k, v) in kv {
                out.push_str(&format!("  {k} = {v}\n"));
            }
        }
        out
    }
}

/// The options of `sge info`.
#[derive(Debug, Clone, clap::Args)]
pub struct InfoArgs {
    /// The MCAP recording (from `sge record` or `sge run --record`).
    pub file: PathBuf,
    /// One JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `sge info`, printing to stdout.
///
/// # Errors
/// [`BagInfoError`].
pub fn command(args: &InfoArgs) -> Result<BagInfo, BagInfoError> {
    let info = read(&args.file)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&info).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
        );
    } else {
        print!("{}", info.text());
    }
    Ok(info)
}
