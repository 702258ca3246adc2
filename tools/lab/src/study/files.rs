//! What a study session writes into `DIR/ID/` and how it is read back.
//!
//! - `session-log.bin`: the [`SessionLog`] (SGE-SPEC R10.6) as
//!   [`LOG_MAGIC`], a little-endian `u32` [`LOG_VERSION`], then the log in
//!   bincode 2 (serde, `bincode::config::standard()`);
//! - `session-log.json`: the same log as JSON (the schema of
//!   `sge session --json`);
//! - `session.json`: [`SessionMeta`];
//! - `measures.json`: [`ParticipantMeasures`].
//!
//! Every file is written atomically ([`write_atomic`]: a temporary file in
//! the same folder, fsync, rename, fsync of the folder).
//!
//! # Examples
//! ```
//! use sge_sim::session::SessionLog;
//! use sge_lab::study::files::{log_from_bytes, log_to_bytes};
//! let log = SessionLog { condition: "guide".into(), ..SessionLog::default() };
//! let bytes = log_to_bytes(&log).unwrap();
//! assert_eq!(&bytes[..8], b"SGESLOG\0");
//! assert_eq!(log_from_bytes(&bytes).unwrap(), log);
//! assert!(log_from_bytes(b"garbage!").is_err());
//! ```

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sge_sim::experiment::SessionResult;
use sge_sim::session::SessionLog;

/// The first eight bytes of `session-log.bin`.
pub const LOG_MAGIC: [u8; 8] = *b"SGESLOG\0";
/// The format version of `session-log.bin` this build writes and reads.
pub const LOG_VERSION: u32 = 1;
/// The version of `session.json` and `measures.json`.
pub const META_VERSION: u32 = 1;

/// The file names inside `DIR/ID/`.
pub mod names {
    /// The session log, bincode.
    pub const LOG_BIN: &str = "session-log.bin";
    /// The session log, JSON.
    pub const LOG_JSON: &str = "session-log.json";
    /// The metadata.
    pub const META: &str = "session.json";
    /// The measures.
    pub const MEASURES: &str = "measures.json";
    /// The MCAP recording of every topic.
    pub const RECORDING: &str = "session.mcap";
    /// The core's task checkpoint at the end.
    pub const CHECKPOINT: &str = "checkpoint.bin";
    /// The process logs of the graph.
    pub const RUN_DIR: &str = "run";
    /// The console's log.
    pub const CONSOLE_LOG: &str = "console.log";
}

/// Why a study file could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum StudyFileError {
    /// An I/O error on a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// Not a session log (bad magic).
    #[error("not an sge session log (bad magic)")]
    BadMagic,
    /// A session log of another version.
    #[error("session log format version {0} is not supported (this build reads {LOG_VERSION})")]
    Version(u32),
    /// bincode failed.
    #[error("session log body: {0}")]
    Bincode(String),
    /// JSON failed.
    #[error("{path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The error.
        source: serde_json::Error,
    },
    /// A JSON file of another version.
    #[error("{path}: format version {found} is not supported (this build reads {META_VERSION})")]
    MetaVersion {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: u32,
    },
}

/// The session log's bytes: magic, version, bincode body.
///
/// # Errors
/// [`StudyFileError::Bincode`].
pub fn log_to_bytes(log: &SessionLog) -> Result<Vec<u8>, StudyFileError> {
    let mut out = LOG_MAGIC.to_vec();
    out.extend_from_slice(&LOG_VERSION.to_le_bytes());
    let body = bincode::serde::encode_to_vec(log, bincode::config::standard())
        .map_err(|e| StudyFileError::Bincode(e.to_string()))?;
    out.extend_from_slice(&body);
    Ok(out)
}

/// Reads [`log_to_bytes`]'s bytes.
///
/// # Errors
/// [`StudyFileError::BadMagic`], [`StudyFileError::Version`],
/// [`StudyFileError::Bincode`] (also for trailing bytes).
pub fn log_from_bytes(bytes: &[u8]) -> Result<SessionLog, StudyFileError> {
    if bytes.len() < 12 || bytes[..8] != LOG_MAGIC {
        return Err(StudyFileError::BadMagic);
    }
    let mut v = [0u8; 4];
    v.copy_from_slice(&bytes[8..12]);
    let version = u32::from_le_bytes(v);
    if version != LOG_VERSION {
        return Err(StudyFileError::Version(version));
    }
    let (log, used): (SessionLog, usize) =
        bincode::serde::decode_from_slice(&bytes[12..], bincode::config::standard())
            .map_err(|e| StudyFileError::Bincode(e.to_string()))?;
    if used != bytes.len() - 12 {
        return Err(StudyFileError::Bincode(format!(
            "{} trailing bytes",
            bytes.len() - 12 - used
        )));
    }
    Ok(log)
}

/// Writes `bytes` to `path` atomically (temporary file in the same folder,
/// fsync, rename, fsync of the folder).
///
/// # Errors
/// [`StudyFileError::Io`]; the temporary file is removed on failure.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StudyFileError> {
    let io = |p: &Path| {
        let path = p.to_owned();
        move |source| StudyFileError::Io { path, source }
    };
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map_or("study".into(), |n| n.to_string_lossy());
    let tmp = dir.join(format!(".{name}.tmp.{}", std::process::id()));
    let written = File::create(&tmp).map_err(io(&tmp)).and_then(|mut f| {
        f.write_all(bytes).map_err(io(&tmp))?;
        f.sync_all().map_err(io(&tmp))?;
        fs::rename(&tmp, path).map_err(io(path))
    });
    if written.is_err() {
        let _ = fs::remove_file(&tmp);
        return written;
    }
    File::open(dir).and_then(|d| d.sync_all()).map_err(io(dir))
}

/// Writes `value` as pretty JSON, atomically.
///
/// # Errors
/// [`StudyFileError`].
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), StudyFileError> {
    let text = serde_json::to_vec_pretty(value).map_err(|source| StudyFileError::Json {
        path: path.to_owned(),
        source,
    })?;
    write_atomic(path, &text)
}

/// Reads a JSON file.
///
/// # Errors
/// [`StudyFileError`].
pub fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, StudyFileError> {
    let text = fs::read(path).map_err(|source| StudyFileError::Io {
        path: path.to_owned(),
        source,
    })?;
    serde_json::from_slice(&text).map_err(|source| StudyFileError::Json {
        path: path.to_owned(),
        source,
    })
}

/// `session.json`: what ran, when, for how long, with which build.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionMeta {
    /// [`META_VERSION`].
    pub format: u32,
    /// The participant's id.
    pub participant: String,
    /// "guide" or "self".
    pub condition: String,
    /// Who taught: "sim" (the simulated teacher) or "none" (a person at the
    /// console, or nobody in SELF).
    pub teacher: String,
    /// The learner's seed (the core's `--seed`).
    pub seed: u64,
    /// Start, seconds since the Unix epoch (UTC).
    pub started_unix_s: f64,
    /// The planned length (minutes).
    pub minutes_planned: f64,
    /// How long the graph ran (s).
    pub duration_s: f64,
    /// The session ran its planned length (not stopped by a signal, no
    /// process down for good).
    pub complete: bool,
    /// What ended the run: "time", "signal" or "all-exited".
    pub stopped_by: String,
    /// The iceoryx2 prefix.
    pub prefix: String,
    /// The console's address, if one was started.
    pub console: Option<String>,
    /// The box.
    pub box_name: String,
    /// The goals (the first two are the measured ones).
    pub goals: Vec<String>,
    /// The `sge` version.
    pub sge_version: String,
    /// [`LOG_VERSION`] of `session-log.bin`.
    pub log_version: u32,
    /// The core's checkpoint format version.
    pub checkpoint_version: u32,
    /// Samples with an invalid field the study's own subscribers ignored.
    pub invalid_samples: u64,
    /// What went wrong or is missing (empty on a clean session).
    pub problems: Vec<String>,
}

/// One measure with its value, for readers of `measures.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NamedValue {
    /// Machine name (`sge experiment`'s).
    pub name: String,
    /// Readable title.
    pub title: String,
    /// The value (`None`: the session has none, e.g. no suite state reached).
    pub value: Option<f64>,
}

/// `measures.json`: the participant's Table 2 and Table 3 measures.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ParticipantMeasures {
    /// [`META_VERSION`].
    pub format: u32,
    /// The participant's id.
    pub participant: String,
    /// "guide" or "self".
    pub condition: String,
    /// Who taught: `none` (a person at the console) or `sim` (the simulated
    /// teacher standing in); empty in files written before it was recorded.
    #[serde(default)]
    pub teacher: String,
    /// See [`SessionMeta::complete`].
    pub complete: bool,
    /// Table 2's measures (and the first goal's reachability), named.
    pub measures: Vec<NamedValue>,
    /// Table 3: utterances per robot action, named by kind (GUIDE only).
    pub teacher_rates: Option<Vec<NamedValue>>,
    /// Robot actions completed (the learner's `ActionCompleted` events).
    pub actions: usize,
    /// Utterances heard (every `sge/speech/utterance`, parsed or not).
    pub utterances: usize,
    /// The same result as one session of `sge experiment` (what
    /// `sge study report` aggregates).
    pub result: SessionResult,
}

/// Reads `measures.json` and checks its version.
///
/// # Errors
/// [`StudyFileError`].
pub fn read_measures(path: &Path) -> Result<ParticipantMeasures, StudyFileError> {
    let m: ParticipantMeasures = read_json(path)?;
    if m.format != META_VERSION {
        return Err(StudyFileError::MetaVersion {
            path: path.to_owned(),
            found: m.format,
        });
    }
    Ok(m)
}
