//! Task-set checkpoints: what a learner has learned, saved to disk and
//! restored after a restart, so no learned task is lost.
//!
//! A [`TaskCheckpoint`] holds the vocabulary's strings, the action names (the
//! columns of every Q row), the tasks (goals, initiation patterns, Q rows,
//! labels, attempt statistics) and the next task id. Symbols in the tasks
//! refer to the checkpoint's vocabulary; [`Learner::import_tasks`] re-interns
//! every one into the importing learner's vocabulary, maps Q columns by action
//! name, and inserts the tasks with their caches rebuilt for the states the
//! learner already knows.
//!
//! The file is `b"SGECKPT\0"`, a little-endian `u32` format version
//! ([`CHECKPOINT_VERSION`]), the body's length (`u64` LE) and its CRC-32C
//! (`u32` LE), then the body: the checkpoint in bincode 2 (serde,
//! `bincode::config::standard()`). A body whose checksum does not match is
//! refused ([`CheckpointLoadError::Checksum`]): a flipped bit never loads as a
//! different task. Version 1 files (no length, no checksum) are still read. [`TaskCheckpoint::save_atomic`] writes a
//! temporary file in the same directory, fsyncs it, renames it over the
//! target and fsyncs the directory: a crash leaves the old or the new file,
//! never a torn one.
//!
//! # Examples
//! ```
//! use sge_learner::checkpoint::TaskCheckpoint;
//! use sge_learner::{ActionSpec, Learner, LearnerConfig, PerceptReading};
//!
//! let actions = || vec![ActionSpec::new("Toggle", Some("lamp"))];
//! let mut leo = Learner::new(LearnerConfig::default(), actions(), 7).unwrap();
//! let (mut on, mut now) = (false, 0.0);
//! let reading = |on: bool| {
//!     [PerceptReading { source: "lamp", location_mm: None, percept: "state",
//!                       value: if on { "on" } else { "off" }, match_value: 1.0 }]
//! };
//! for _ in 0..40 {
//!     leo.perceive(now, &reading(on));
//!     if leo.advance(now).is_some() {
//!         on = !on;
//!         now += 3.0;
//!         leo.perceive(now, &reading(on));
//!         leo.action_completed(now);
//!     }
//!     now += 1.0;
//! }
//! assert!(!leo.tasks().is_empty());
//!
//! let dir = std::env::temp_dir().join(format!("sge-ckpt-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("leo.ckpt");
//! leo.export_tasks().save_atomic(&path).unwrap();
//!
//! // After a restart: a fresh learner gets the tasks back.
//! let mut again = Learner::new(LearnerConfig::default(), actions(), 7).unwrap();
//! let restored = again.import_tasks(TaskCheckpoint::load(&path).unwrap()).unwrap();
//! assert_eq!(restored, leo.tasks().len());
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::feature::FeatureMap;
use crate::goal::{Goal, GoalBelief};
use crate::learner::Learner;
use crate::state::StatePattern;
use crate::task::{Task, TaskId};
use crate::vocab::{Symbol, Vocabulary};

/// The first eight bytes of a checkpoint file.
pub const CHECKPOINT_MAGIC: [u8; 8] = *b"SGECKPT\0";
/// The format version this build writes and reads (versions 1 and 2, which
/// record no [`CheckpointContext`], are still read).
pub const CHECKPOINT_VERSION: u32 = 3;
/// Checkpoints larger than this are refused (a corrupt length field must not
/// make the decoder allocate without bound).
pub const MAX_CHECKPOINT_BYTES: usize = 256 << 20;

const HEADER_LEN: usize = CHECKPOINT_MAGIC.len() + 4;
/// Version 2's header: magic, version, body length, body CRC-32C.
const HEADER_V2_LEN: usize = HEADER_LEN + 8 + 4;

mod crc32c;

/// A learner's task set, independent of its vocabulary's numbering.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TaskCheckpoint {
    /// The strings of the exporting vocabulary: `Symbol(i)` is `vocabulary[i]`.
    pub vocabulary: Vec<String>,
    /// Action names, in the column order of every Q row.
    pub actions: Vec<String>,
    /// The tasks.
    pub tasks: Vec<Task>,
    /// The id the exporting learner would give its next task.
    pub next_task_id: u32,
    /// Where the tasks were learned (empty in a version 1 or 2 file).
    pub context: CheckpointContext,
}

/// Where a task set was learned: what a learner must share to import it.
/// The learner fills `config_digest` ([`Learner::export_tasks`]); the
/// program that knows the domain (the core knows its box) sets `domain` and
/// `percepts` before it saves, and checks them with
/// [`TaskCheckpoint::check_context`] before it imports.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CheckpointContext {
    /// The domain's name (the puzzle box's), empty if not recorded.
    pub domain: String,
    /// The percept names the domain shows, sorted and unique.
    pub percepts: Vec<String>,
    /// [`LearnerConfig::digest`](crate::LearnerConfig::digest) of the
    /// learner that wrote the file, empty if not recorded.
    pub config_digest: String,
}

/// The body of a version 1 or 2 file (no context).
#[derive(serde::Deserialize)]
struct TaskCheckpointV2 {
    vocabulary: Vec<String>,
    actions: Vec<String>,
    tasks: Vec<Task>,
    next_task_id: u32,
}

/// Reading or importing a checkpoint failed.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointLoadError {
    /// The file could not be read.
    #[error("cannot read checkpoint {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file does not start with `SGECKPT\0`: not a checkpoint.
    #[error("not an SGE checkpoint (bad magic); move the file away or pass another path")]
    BadMagic,
    /// The file is a checkpoint of another format version.
    #[error(
        "checkpoint format version {found} is not supported (this build reads version \
         {CHECKPOINT_VERSION}); use the matching build or start without the checkpoint"
    )]
    UnsupportedVersion {
        /// The version in the file.
        found: u32,
    },
    /// The payload is truncated or corrupt.
    #[error("corrupt or truncated checkpoint: {0}")]
    Decode(#[from] bincode::error::DecodeError),
    /// The body's CRC-32C is not the one stored in the header: the file was
    /// damaged on disk or in a copy (a flipped bit, a torn write).
    #[error(
        "checkpoint checksum mismatch (stored crc32c {stored:#010x}, computed {computed:#010x}): \
         the file is damaged; it is not loaded"
    )]
    Checksum {
        /// The CRC-32C in the header.
        stored: u32,
        /// The CRC-32C of the body as read.
        computed: u32,
    },
    /// The payload decodes but is inconsistent (a symbol outside the
    /// vocabulary, a Q table of the wrong size, trailing bytes).
    #[error("inconsistent checkpoint: {0}")]
    Invalid(String),
    /// The tasks were learned elsewhere: another box (actions, percepts) or
    /// another learner configuration. They are not imported.
    #[error(
        "the checkpoint was learned with another {what}: it records {recorded}, this learner \
         has {expected}; pass the checkpoint of this box and configuration, or start without \
         one (a new --checkpoint path)"
    )]
    OtherContext {
        /// `box`, `actions`, `percepts` or `learner configuration`.
        what: &'static str,
        /// What the file records.
        recorded: String,
        /// What the importing learner has.
        expected: String,
    },
}

/// Writing a checkpoint failed (the previous file, if any, is intact).
#[derive(Debug, thiserror::Error)]
pub enum CheckpointSaveError {
    /// Encoding failed.
    #[error("cannot encode checkpoint: {0}")]
    Encode(#[from] bincode::error::EncodeError),
    /// A file system operation failed.
    #[error(
        "cannot write checkpoint {path}: {source}; check that the directory exists and is writable"
    )]
    Io {
        /// The file or directory concerned.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

fn bincode_config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_CHECKPOINT_BYTES>()
}

impl TaskCheckpoint {
    /// The file contents: magic, version, body length, body CRC-32C, body.
    ///
    /// # Errors
    /// [`CheckpointSaveError::Encode`] if bincode fails.
    pub fn to_bytes(&self) -> Result<Vec<u8>, CheckpointSaveError> {
        let payload = bincode::serde::encode_to_vec(self, bincode_config())?;
        let mut out = Vec::with_capacity(HEADER_V2_LEN + payload.len());
        out.extend_from_slice(&CHECKPOINT_MAGIC);
        out.extend_from_slice(&CHECKPOINT_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&crc32c::crc32c(&payload).to_le_bytes());
        out.extend_from_slice(&payload);
        Ok(out)
    }

    /// Parses file contents written by [`TaskCheckpoint::to_bytes`].
    ///
    /// # Errors
    /// [`CheckpointLoadError::BadMagic`], [`CheckpointLoadError::UnsupportedVersion`],
    /// [`CheckpointLoadError::Decode`] (also for a header or body cut short),
    /// [`CheckpointLoadError::Checksum`] for a damaged body,
    /// [`CheckpointLoadError::Invalid`] for trailing bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, CheckpointLoadError> {
        let magic_len = CHECKPOINT_MAGIC.len();
        if bytes.len() < magic_len || bytes[..magic_len] != CHECKPOINT_MAGIC {
            return Err(CheckpointLoadError::BadMagic);
        }
        let Some(version) = bytes.get(magic_len..HEADER_LEN) else {
            return Err(CheckpointLoadError::Decode(
                bincode::error::DecodeError::UnexpectedEnd {
                    additional: HEADER_LEN - bytes.len(),
                },
            ));
        };
        let mut v = [0u8; 4];
        v.copy_from_slice(version);
        let found = u32::from_le_bytes(v);
        let (payload, with_context) = match found {
            1 => (&bytes[HEADER_LEN..], false),
            2 => (Self::checked_body(bytes)?, false),
            CHECKPOINT_VERSION => (Self::checked_body(bytes)?, true),
            _ => return Err(CheckpointLoadError::UnsupportedVersion { found }),
        };
        let (ckpt, read) = if with_context {
            bincode::serde::decode_from_slice::<TaskCheckpoint, _>(payload, bincode_config())?
        } else {
            let (old, read) = bincode::serde::decode_from_slice::<TaskCheckpointV2, _>(
                payload,
                bincode_config(),
            )?;
            let ckpt = TaskCheckpoint {
                vocabulary: old.vocabulary,
                actions: old.actions,
                tasks: old.tasks,
                next_task_id: old.next_task_id,
                context: CheckpointContext::default(),
            };
            (ckpt, read)
        };
        if read != payload.len() {
            return Err(CheckpointLoadError::Invalid(format!(
                "{} trailing bytes after the checkpoint",
                payload.len() - read
            )));
        }
        Ok(ckpt)
    }

    /// The body of a version 2 file, its length and checksum verified.
    fn checked_body(bytes: &[u8]) -> Result<&[u8], CheckpointLoadError> {
        let cut_short = |have: usize, need: usize| {
            CheckpointLoadError::Decode(bincode::error::DecodeError::UnexpectedEnd {
                additional: need - have,
            })
        };
        let Some(header) = bytes.get(HEADER_LEN..HEADER_V2_LEN) else {
            return Err(cut_short(bytes.len(), HEADER_V2_LEN));
        };
        let mut len = [0u8; 8];
        len.copy_from_slice(&header[..8]);
        let mut crc = [0u8; 4];
        crc.copy_from_slice(&header[8..]);
        let body = &bytes[HEADER_V2_LEN..];
        let len = usize::try_from(u64::from_le_bytes(len))
            .ok()
            .filter(|&l| l <= MAX_CHECKPOINT_BYTES)
            .ok_or_else(|| {
                CheckpointLoadError::Invalid("body length field out of range".to_owned())
            })?;
        if body.len() < len {
            return Err(cut_short(body.len(), len));
        }
        if body.len() > len {
            return Err(CheckpointLoadError::Invalid(format!(
                "{} trailing bytes after the checkpoint",
                body.len() - len
            )));
        }
        let stored = u32::from_le_bytes(crc);
        let computed = crc32c::crc32c(body);
        if stored != computed {
            return Err(CheckpointLoadError::Checksum { stored, computed });
        }
        Ok(body)
    }

    /// Whether these tasks may be imported by a learner with `actions` in
    /// `expected`: the same box (its name, when both record one), the same
    /// action names, the same percepts and the same configuration digest
    /// (each when the file records it: version 1 and 2 files record only
    /// the actions).
    ///
    /// # Errors
    /// [`CheckpointLoadError::OtherContext`] naming the first difference.
    pub fn check_context(
        &self,
        actions: &[String],
        expected: &CheckpointContext,
    ) -> Result<(), CheckpointLoadError> {
        let other = |what, recorded: String, expected: String| {
            Err(CheckpointLoadError::OtherContext {
                what,
                recorded,
                expected,
            })
        };
        let recorded = &self.context;
        if !recorded.domain.is_empty() && recorded.domain != expected.domain {
            return other(
                "box",
                format!("{:?}", recorded.domain),
                format!("{:?}", expected.domain),
            );
        }
        let (mut a, mut b) = (self.actions.clone(), actions.to_vec());
        a.sort();
        b.sort();
        if a != b {
            return other("box's actions", a.join(", "), b.join(", "));
        }
        if !recorded.domain.is_empty() && recorded.percepts != expected.percepts {
            return other(
                "box's percepts",
                recorded.percepts.join(", "),
                expected.percepts.join(", "),
            );
        }
        if !recorded.config_digest.is_empty() && recorded.config_digest != expected.config_digest {
            return other(
                "learner configuration",
                format!("digest {}", recorded.config_digest),
                format!("digest {}", expected.config_digest),
            );
        }
        Ok(())
    }

    /// Reads a checkpoint file.
    ///
    /// # Errors
    /// [`CheckpointLoadError::Io`] if the file cannot be read (a missing file
    /// is `Io` with `ErrorKind::NotFound`), else as [`TaskCheckpoint::from_bytes`].
    pub fn load(path: &Path) -> Result<Self, CheckpointLoadError> {
        let bytes = fs::read(path).map_err(|source| CheckpointLoadError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_bytes(&bytes)
    }

    /// Writes the checkpoint to `path` atomically: a temporary file in the
    /// same directory is written and fsynced, renamed over `path`, and the
    /// directory is fsynced.
    ///
    /// # Errors
    /// [`CheckpointSaveError`]; the temporary file is removed on failure.
    pub fn save_atomic(&self, path: &Path) -> Result<(), CheckpointSaveError> {
        let bytes = self.to_bytes()?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
            _ => PathBuf::from("."),
        };
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "checkpoint".to_owned());
        let tmp = dir.join(format!(".{name}.tmp.{}", std::process::id()));
        let io = |path: &Path| {
            let path = path.to_owned();
            move |source| CheckpointSaveError::Io { path, source }
        };
        let written = (|| {
            let mut f = File::create(&tmp).map_err(io(&tmp))?;
            f.write_all(&bytes).map_err(io(&tmp))?;
            f.sync_all().map_err(io(&tmp))?;
            fs::rename(&tmp, path).map_err(io(path))
        })();
        if written.is_err() {
            let _ = fs::remove_file(&tmp);
            return written;
        }
        // The rename is durable once the directory entry is.
        File::open(&dir)
            .and_then(|d| d.sync_all())
            .map_err(io(&dir))
    }
}

/// Re-interns the symbols of one checkpoint into a learner's vocabulary.
struct Remap<'a> {
    from: &'a [String],
    to: &'a mut Vocabulary,
}

impl Remap<'_> {
    fn symbol(&mut self, s: Symbol) -> Result<Symbol, CheckpointLoadError> {
        let name = self.from.get(s.0 as usize).ok_or_else(|| {
            CheckpointLoadError::Invalid(format!(
                "symbol {} outside the vocabulary of {} strings",
                s.0,
                self.from.len()
            ))
        })?;
        Ok(self.to.intern(name))
    }

    fn features(&mut self, m: &FeatureMap) -> Result<FeatureMap, CheckpointLoadError> {
        let mut pairs = Vec::with_capacity(m.len());
        for &(k, v) in m.iter() {
            pairs.push((self.symbol(k)?, self.symbol(v)?));
        }
        Ok(FeatureMap::from_pairs(pairs))
    }

    fn goal(&mut self, g: &Goal) -> Result<Goal, CheckpointLoadError> {
        let mut beliefs = Vec::with_capacity(g.beliefs().len());
        for b in g.beliefs() {
            beliefs.push(GoalBelief {
                criteria: self.features(&b.criteria)?,
                expectation: self.features(&b.expectation)?,
            });
        }
        Ok(Goal::new(beliefs))
    }

    fn pattern(&mut self, p: &StatePattern) -> Result<StatePattern, CheckpointLoadError> {
        let mut beliefs = Vec::with_capacity(p.beliefs().len());
        for b in p.beliefs() {
            beliefs.push(self.features(b)?);
        }
        Ok(StatePattern::new(beliefs))
    }
}

impl Learner {
    /// The learned tasks, with the vocabulary's strings and the action names,
    /// for [`TaskCheckpoint::save_atomic`].
    pub fn export_tasks(&self) -> TaskCheckpoint {
        let vocab = self.vocab();
        TaskCheckpoint {
            vocabulary: (0..vocab.len())
                .map(|i| vocab.name(Symbol(i as u32)).to_owned())
                .collect(),
            actions: self.actions().iter().map(|a| a.name.clone()).collect(),
            tasks: self.tasks().to_vec(),
            next_task_id: self.task_set().next_id().0,
            context: CheckpointContext {
                config_digest: self.config().digest(),
                ..CheckpointContext::default()
            },
        }
    }

    /// Adds the tasks of a checkpoint to this learner; returns how many were
    /// added. Every symbol is re-interned into this learner's vocabulary; Q
    /// columns are matched by action name (a column of an action this learner
    /// lacks is dropped, an action the checkpoint lacks starts at
    /// `initial_q`); caches are rebuilt for every state already known. A task
    /// whose goal this learner already has is skipped; a task whose id is
    /// taken gets a fresh id. Nothing is added if the checkpoint is
    /// inconsistent.
    ///
    /// # Errors
    /// [`CheckpointLoadError::Invalid`] if a symbol is outside the
    /// checkpoint's vocabulary or a Q table does not have one row of
    /// `actions.len()` values per initiation pattern.
    pub fn import_tasks(&mut self, ckpt: TaskCheckpoint) -> Result<usize, CheckpointLoadError> {
        validate(&ckpt)?;
        let n_from = ckpt.actions.len();
        let initial_q = self.config().initial_q;
        let columns: Vec<Option<usize>> = self
            .actions()
            .iter()
            .map(|a| ckpt.actions.iter().position(|b| *b == a.name))
            .collect();
        let (vocab, tasks, states) = self.checkpoint_parts();
        let mut remap = Remap {
            from: &ckpt.vocabulary,
            to: vocab,
        };
        let mut added = 0;
        let mut renumber = Vec::new();
        for t in &ckpt.tasks {
            let goal = remap.goal(&t.goal)?;
            if tasks.find_goal(&goal).is_some() {
                continue;
            }
            let initiation = t
                .initiation
                .iter()
                .map(|p| remap.pattern(p))
                .collect::<Result<Vec<_>, _>>()?;
            let mut q = Vec::with_capacity(t.initiation.len() * columns.len());
            for row in 0..t.initiation.len() {
                for c in &columns {
                    q.push(c.map_or(initial_q, |c| t.q[row * n_from + c]));
                }
            }
            let task = Task {
                goal,
                initiation,
                q,
                ..t.clone()
            };
            if tasks.get(task.id).is_some() {
                renumber.push(task);
            } else {
                tasks.insert(task, states);
                added += 1;
            }
        }
        tasks.reserve_ids_below(TaskId(ckpt.next_task_id));
        for mut task in renumber {
            task.id = tasks.fresh_id();
            tasks.insert(task, states);
            added += 1;
        }
        Ok(added)
    }
}

/// Checks every symbol and Q table of a checkpoint before anything is
/// imported.
fn validate(ckpt: &TaskCheckpoint) -> Result<(), CheckpointLoadError> {
    let n_vocab = ckpt.vocabulary.len();
    let n_actions = ckpt.actions.len();
    let in_range = |m: &FeatureMap| {
        m.iter()
            .all(|&(k, v)| (k.0 as usize) < n_vocab && (v.0 as usize) < n_vocab)
    };
    for t in &ckpt.tasks {
        if t.q.len() != t.initiation.len() * n_actions {
            return Err(CheckpointLoadError::Invalid(format!(
                "task {}: {} Q values for {} patterns × {} actions",
                t.id.0,
                t.q.len(),
                t.initiation.len(),
                n_actions
            )));
        }
        let goal_ok = t
            .goal
            .beliefs()
            .iter()
            .all(|b| in_range(&b.criteria) && in_range(&b.expectation));
        let patterns_ok = t
            .initiation
            .iter()
            .all(|p| p.beliefs().iter().all(in_range));
        if !goal_ok || !patterns_ok {
            return Err(CheckpointLoadError::Invalid(format!(
                "task {}: a symbol outside the vocabulary of {n_vocab} strings",
                t.id.0
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
