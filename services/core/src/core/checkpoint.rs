//! The task checkpoint: restored at start (an unreadable or damaged one is
//! logged, counted and moved aside, the core starts without tasks), saved
//! whenever the task set changed and at the end of the run.
//!
//! Saving is off the core thread: the core exports the task set and hands it
//! to a writer thread through a one-slot handoff ([`CheckpointWriter`]), so a
//! slow disk (fsync) never delays a step. A save that fails (missing folder,
//! full or read-only disk) is retried by the writer with backoff until it
//! succeeds or a newer task set replaces it; at exit the last set is retried a
//! few more times, and [`CheckpointStatus::final_on_disk`] says whether it
//! made it.
//!
//! Why the handoff is lock-free: the slot is a
//! `crossbeam_utils::atomic::AtomicCell<Option<Box<Job>>>`, one pointer wide,
//! so `swap` and `take` are single atomic instructions (a test asserts
//! `is_lock_free`). The core thread only ever swaps a new job in (dropping a
//! superseded one that the writer had not taken yet) and unparks the writer;
//! it never waits for the writer. The writer parks (`std::thread::park`) when
//! the slot is empty, and publishes what it did in atomics. Nothing blocks
//! either thread on the other (`services/core/clippy.toml` bans the
//! blocking types).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam_utils::atomic::AtomicCell;
use sge_learner::checkpoint::{CheckpointContext, CheckpointLoadError, TaskCheckpoint};
use sge_learner::Learner;

use super::Core;

/// How a checkpoint restore at start went.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) enum Restored {
    /// Tasks restored (0 for a missing file).
    Tasks(usize),
    /// The file was refused (corrupt, damaged, other version) and moved to
    /// the path given, if the move worked.
    Refused(Option<PathBuf>),
    /// The file is sound but was learned with another box or learner
    /// configuration: left where it is, and the core does not start. The
    /// error's message, which names what differs.
    OtherContext(String),
}

/// Imports the tasks of the checkpoint at `path` into `learner`. A missing
/// file is no tasks; an unreadable one is moved aside (see [`move_aside`])
/// and logged; one learned elsewhere (`context` differs) is refused.
pub(super) fn restore(learner: &mut Learner, path: &Path, context: &CheckpointContext) -> Restored {
    let actions: Vec<String> = learner.actions().iter().map(|a| a.name.clone()).collect();
    let loaded = TaskCheckpoint::load(path).and_then(|c| {
        c.check_context(&actions, context)?;
        Ok(c)
    });
    if let Err(e @ CheckpointLoadError::OtherContext { .. }) = loaded {
        tracing::error!(path = %path.display(), error = %e, "checkpoint of another box or configuration");
        return Restored::OtherContext(e.to_string());
    }
    match loaded.and_then(|c| learner.import_tasks(c)) {
        Ok(n) => {
            tracing::info!(path = %path.display(), tasks = n, "restored checkpoint");
            Restored::Tasks(n)
        }
        Err(CheckpointLoadError::Io { source, .. })
            if source.kind() == std::io::ErrorKind::NotFound =>
        {
            tracing::info!(path = %path.display(), "no checkpoint yet; starting without tasks");
            Restored::Tasks(0)
        }
        Err(e) => {
            let aside = move_aside(path);
            tracing::error!(
                path = %path.display(),
                moved_to = ?aside,
                error = %e,
                "checkpoint refused; starting without tasks"
            );
            Restored::Refused(aside)
        }
    }
}

/// Moves an unreadable checkpoint aside (so the next save does not destroy
/// it) and returns the new name: `<path>.corrupt-<ns>` (`sge run` lists
/// these).
fn move_aside(path: &Path) -> Option<PathBuf> {
    let mut name = path.as_os_str().to_owned();
    name.push(format!(".corrupt-{}", sge_ipc::now_ns()));
    let aside = PathBuf::from(name);
    std::fs::rename(path, &aside).ok().map(|_| aside)
}

/// One task set to write, numbered.
#[derive(Debug)]
struct Job {
    generation: u64,
    ckpt: TaskCheckpoint,
}

/// What the core thread and the writer share: the slot and the writer's
/// results, all atomics.
#[derive(Default)]
struct Shared {
    slot: AtomicCell<Option<Box<Job>>>,
    shutdown: AtomicBool,
    /// The newest generation on disk (0: none yet).
    saved_generation: AtomicU64,
    saves: AtomicU64,
    failures: AtomicU64,
}

impl std::fmt::Debug for Shared {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Shared")
            .field("saved_generation", &self.saved_generation)
            .field("saves", &self.saves)
            .field("failures", &self.failures)
            .finish_non_exhaustive()
    }
}

/// The writer's retry timing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RetryPolicy {
    /// The delay after the first failure (doubled after each further one).
    pub first: Duration,
    /// The longest delay between two attempts.
    pub max: Duration,
    /// Attempts for the last task set once the core is finishing.
    pub at_exit: u32,
}

impl Default for RetryPolicy {
    /// 100 ms doubling to 5 s; 5 attempts at exit (about 1.5 s).
    fn default() -> Self {
        Self {
            first: Duration::from_millis(100),
            max: Duration::from_secs(5),
            at_exit: 5,
        }
    }
}

/// Where the checkpoint stands (see [`Core::checkpoint_status`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CheckpointStatus {
    /// Task sets handed to the writer.
    pub handed: u64,
    /// Task sets written.
    pub saves: u64,
    /// Failed attempts (each retry counts).
    pub failures: u64,
    /// The newest task set handed to the writer is on disk (also true when
    /// none was handed).
    pub final_on_disk: bool,
}

/// The writer thread and the core's end of the one-slot handoff.
#[derive(Debug)]
pub(super) struct CheckpointWriter {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    handed: u64,
}

impl CheckpointWriter {
    /// Starts the writer thread for `path`.
    pub(super) fn spawn(path: PathBuf, retry: RetryPolicy) -> std::io::Result<Self> {
        let shared = Arc::new(Shared::default());
        let s = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("sge-core-ckpt".into())
            .spawn(move || writer_loop(&s, &path, retry))?;
        Ok(Self {
            shared,
            thread: Some(thread),
            handed: 0,
        })
    }

    /// Hands `ckpt` to the writer; a set it has not taken yet is replaced
    /// (the newest set is the one that matters). Never blocks.
    pub(super) fn submit(&mut self, ckpt: TaskCheckpoint) {
        self.handed += 1;
        let job = Box::new(Job {
            generation: self.handed,
            ckpt,
        });
        drop(self.shared.slot.swap(Some(job)));
        if let Some(t) = &self.thread {
            t.thread().unpark();
        }
    }

    pub(super) fn status(&self) -> CheckpointStatus {
        CheckpointStatus {
            handed: self.handed,
            saves: self.shared.saves.load(Ordering::Acquire),
            failures: self.shared.failures.load(Ordering::Acquire),
            final_on_disk: self.shared.saved_generation.load(Ordering::Acquire) >= self.handed,
        }
    }

    /// Asks the writer to finish (the last set gets its exit attempts) and
    /// waits for it.
    pub(super) fn finish(&mut self) -> CheckpointStatus {
        self.shared.shutdown.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            t.thread().unpark();
            if t.join().is_err() {
                tracing::error!("the checkpoint writer panicked");
            }
        }
        self.status()
    }
}

impl Drop for CheckpointWriter {
    fn drop(&mut self) {
        if self.thread.is_some() {
            self.finish();
        }
    }
}

/// The writer: takes the newest set, writes it, retries a failure with
/// backoff (unless a newer set arrived), parks when there is nothing to do.
fn writer_loop(shared: &Shared, path: &Path, retry: RetryPolicy) {
    let mut current: Option<Box<Job>> = None;
    let mut delay = retry.first;
    let mut exit_attempts = 0u32;
    loop {
        if let Some(newer) = shared.slot.take() {
            current = Some(newer);
            delay = retry.first;
        }
        let shutdown = shared.shutdown.load(Ordering::Acquire);
        let Some(job) = &current else {
            if shutdown {
                return;
            }
            std::thread::park();
            continue;
        };
        match job.ckpt.save_atomic(path) {
            Ok(()) => {
                shared
                    .saved_generation
                    .store(job.generation, Ordering::Release);
                let n = shared.saves.fetch_add(1, Ordering::AcqRel) + 1;
                tracing::debug!(path = %path.display(), tasks = job.ckpt.tasks.len(), saves = n, "checkpoint saved");
                current = None;
                delay = retry.first;
            }
            Err(e) => {
                let n = shared.failures.fetch_add(1, Ordering::AcqRel) + 1;
                if shutdown {
                    exit_attempts += 1;
                }
                let giving_up = shutdown && exit_attempts >= retry.at_exit.max(1);
                // Rate-limited by the backoff itself: one line per attempt.
                tracing::error!(
                    path = %path.display(),
                    error = %e,
                    failures = n,
                    retry_in_ms = if giving_up { 0 } else { delay.as_millis() as u64 },
                    "checkpoint not saved"
                );
                if giving_up {
                    tracing::error!(
                        path = %path.display(),
                        tasks = job.ckpt.tasks.len(),
                        "giving up: the final task set is NOT on disk"
                    );
                    return;
                }
                // An unpark (a newer set, the shutdown) ends the wait early;
                // the loop then looks at the slot again.
                std::thread::park_timeout(if shutdown {
                    delay.min(Duration::from_millis(300))
                } else {
                    delay
                });
                delay = (delay * 2).min(retry.max);
            }
        }
    }
}

impl Core {
    /// Hands the current task set to the writer (the writer retries a failed
    /// save itself, so the dirty flag is done with).
    pub(super) fn save_checkpoint(&mut self) {
        self.checkpoint_dirty = false;
        if let Some(w) = &mut self.checkpoint_writer {
            let mut ckpt = self.schedule.learner().export_tasks();
            ckpt.context = self.checkpoint_context.clone();
            w.submit(ckpt);
        }
    }

    /// The checkpoint writer's figures, and whether the newest task set is on
    /// disk (`None` without a checkpoint path).
    pub fn checkpoint_status(&self) -> Option<CheckpointStatus> {
        self.checkpoint_writer
            .as_ref()
            .map(CheckpointWriter::status)
    }

    /// The file a refused checkpoint was moved to at start, if one was.
    pub fn refused_checkpoint(&self) -> Option<&Path> {
        self.checkpoint_refused.as_deref()
    }

    /// Hands a last set if dirty, waits for the writer, and copies its
    /// figures into the counters.
    pub(super) fn finish_checkpoint(&mut self) -> Option<CheckpointStatus> {
        if self.checkpoint_dirty {
            self.save_checkpoint();
        }
        let st = self
            .checkpoint_writer
            .as_mut()
            .map(CheckpointWriter::finish)?;
        self.counters.checkpoints_saved = st.saves;
        self.counters.checkpoint_errors = st.failures;
        if !st.final_on_disk {
            tracing::error!(
                path = ?self.checkpoint,
                tasks = self.schedule.learner().tasks().len(),
                "the final task set is NOT on disk"
            );
        }
        Some(st)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sge_learner::{ActionSpec, LearnerConfig};
    use std::time::Instant;

    fn ckpt() -> TaskCheckpoint {
        Learner::new(
            LearnerConfig::default(),
            vec![ActionSpec::new("Toggle", Some("lamp"))],
            1,
        )
        .unwrap()
        .export_tasks()
    }

    fn wait_until(what: &str, mut cond: impl FnMut() -> bool) {
        let until = Instant::now() + Duration::from_secs(30);
        while !cond() {
            assert!(Instant::now() < until, "timed out waiting for {what}");
            std::thread::park_timeout(Duration::from_millis(5));
        }
    }

    #[test]
    fn the_slot_is_lock_free() {
        assert!(AtomicCell::<Option<Box<Job>>>::is_lock_free());
    }

    #[test]
    fn a_failed_save_is_retried_until_the_folder_exists() {
        let dir = std::env::temp_dir().join(format!("sge-core-ckpt-retry-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let path = dir.join("core.ckpt");
        let retry = RetryPolicy {
            first: Duration::from_millis(10),
            max: Duration::from_millis(50),
            at_exit: 2,
        };
        let mut w = CheckpointWriter::spawn(path.clone(), retry).unwrap();
        w.submit(ckpt());
        wait_until("two failed attempts", || w.status().failures >= 2);
        assert!(!w.status().final_on_disk);
        std::fs::create_dir_all(&dir).unwrap();
        wait_until("the retry to succeed", || w.status().final_on_disk);
        assert!(TaskCheckpoint::load(&path).is_ok());
        let st = w.finish();
        assert_eq!((st.handed, st.saves), (1, 1));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn at_exit_a_save_that_keeps_failing_is_reported_not_on_disk() {
        let path = std::env::temp_dir()
            .join(format!("sge-core-ckpt-never-{}", std::process::id()))
            .join("core.ckpt");
        let retry = RetryPolicy {
            first: Duration::from_millis(5),
            max: Duration::from_millis(10),
            at_exit: 3,
        };
        let mut w = CheckpointWriter::spawn(path, retry).unwrap();
        w.submit(ckpt());
        let st = w.finish();
        assert!(!st.final_on_disk);
        assert!(st.failures >= 3, "{st:?}");
    }

    #[test]
    fn a_newer_set_replaces_one_not_taken_yet() {
        let dir = std::env::temp_dir().join(format!("sge-core-ckpt-newer-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut w = CheckpointWriter::spawn(dir.join("c.ckpt"), RetryPolicy::default()).unwrap();
        for _ in 0..50 {
            w.submit(ckpt());
        }
        wait_until("the newest set on disk", || w.status().final_on_disk);
        let st = w.finish();
        assert_eq!(st.handed, 50);
        assert!(st.saves >= 1 && st.saves <= 50, "{st:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_damaged_checkpoint_is_moved_aside_and_reported() {
        let dir = std::env::temp_dir().join(format!("sge-core-ckpt-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.ckpt");
        let mut bytes = ckpt().to_bytes().unwrap();
        let last = bytes.len() - 1;
        bytes[last] ^= 0x01;
        std::fs::write(&path, &bytes).unwrap();
        let mut learner = Learner::new(
            LearnerConfig::default(),
            vec![ActionSpec::new("Toggle", Some("lamp"))],
            1,
        )
        .unwrap();
        let context = CheckpointContext::default();
        let Restored::Refused(Some(aside)) = restore(&mut learner, &path, &context) else {
            panic!("a damaged checkpoint must be refused and moved aside");
        };
        assert!(!path.exists() && aside.exists());
        assert!(aside.to_string_lossy().contains("c.ckpt.corrupt-"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A sound checkpoint of another box is refused, not imported and not
    /// moved aside (it belongs to that box's runs).
    #[test]
    fn a_checkpoint_of_another_box_is_refused_and_left_in_place() {
        use sge_hal::puzzle_box::BoxSpec;
        let dir = std::env::temp_dir().join(format!("sge-core-ckpt-box-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("paper.ckpt");
        let config = LearnerConfig::default();
        let paper = BoxSpec::paper();
        let lever = BoxSpec::from_toml_str(sge_hal::puzzle_box::LEVER_BOX_TOML).unwrap();
        let mut ckpt = ckpt();
        ckpt.context = sge_step::glue::checkpoint_context(&paper, &config);
        ckpt.save_atomic(&path).unwrap();
        let mut learner = Learner::new(
            config.clone(),
            vec![ActionSpec::new("Toggle", Some("lamp"))],
            1,
        )
        .unwrap();
        let other = sge_step::glue::checkpoint_context(&lever, &config);
        let Restored::OtherContext(e) = restore(&mut learner, &path, &other) else {
            panic!("a checkpoint of another box must be refused");
        };
        assert!(e.to_string().contains("another box"), "{e}");
        assert!(path.exists(), "left in place");
        assert!(learner.tasks().is_empty());
        let same = sge_step::glue::checkpoint_context(&paper, &config);
        assert!(matches!(
            restore(&mut learner, &path, &same),
            Restored::Tasks(_)
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
