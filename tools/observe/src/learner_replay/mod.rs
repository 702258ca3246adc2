//! `sge replay FILE.mcap --learner`: feeds the recorded sensor, speech and
//! motor-status samples to a fresh learner in simulated time and diffs the
//! resulting task set with the recorded one.
//!
//! The core publishes a record of every step (`sge/core/step`: its clock,
//! its start, its seed, and per input how many samples it consumed and the
//! header of the last) and the tasks each step changed (`sge/core/task`);
//! `sge run --record` keeps both with the inputs. The replay runs the core's
//! own schedule (`sge_step::schedule`) step by step at the recorded clocks,
//! feeding each step the samples it consumed (found by sequence number and
//! publish time), and compares the digest of its task set with the
//! recorded one after every step; at the end it diffs the two task sets
//! task by task ([`diff`]). A learner changed by `--config`/`--seed` shows
//! where it parts from the recording.
//!
//! A recording is replayable only if it holds the core's trace from its
//! first step, of one core (no restart), started without restored tasks;
//! otherwise the replay says why instead of guessing.
//!
//! # Examples
//!
//! ```
//! use sge_observe::learner_replay::{replay_learner, LearnerReplayError, LearnerOptions};
//!
//! let opts = LearnerOptions::default();
//! let r = replay_learner(std::path::Path::new("/nonexistent/run.mcap"), &opts);
//! assert!(matches!(r, Err(LearnerReplayError::Io { .. })));
//! ```

pub mod diff;

use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};

use serde::Serialize;
use sge_learner::LearnerConfig;
use sge_step::perception::Perception;
use sge_step::schedule::{CommandSink, Feed, Schedule, ScheduleOptions};
use sge_types::trace::input;
use sge_types::{
    services, CameraDetections, CoreStep, MocapFrame, MotorCommand, MotorStatus, SampleHeader,
    SoundLevel, TaskSummary, Utterance,
};

use crate::decode::Wire;

/// Why a learner replay could not run.
#[derive(Debug, thiserror::Error)]
pub enum LearnerReplayError {
    /// The file.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// Not MCAP, or damaged.
    #[error("{path} is not a readable MCAP file: {source}")]
    Mcap {
        /// The file.
        path: String,
        /// The error.
        source: mcap::McapError,
    },
    /// The recording cannot be replayed exactly, and why.
    #[error("{0}")]
    NotReplayable(String),
    /// A bad option.
    #[error("{0}")]
    Usage(String),
}

/// What the replayed learner is: by default the recorded core's (its seed
/// from the recording, the default configuration, the paper box, the
/// shipped perception).
#[derive(Debug, Clone, Default)]
pub struct LearnerOptions {
    /// Learner configuration TOML (default: the default configuration).
    pub config: Option<PathBuf>,
    /// Learner seed (default: the recorded one).
    pub seed: Option<u64>,
    /// Puzzle box file (default: the paper box).
    pub box_file: Option<PathBuf>,
    /// Perception TOML (default: the shipped one).
    pub perception: Option<PathBuf>,
    /// Settle time, ms (default: the core's 200).
    pub settle_ms: Option<u64>,
}

/// The options `sge replay` takes for `--learner`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct LearnerReplayArgs {
    /// Replay the recorded inputs through a fresh learner and diff its task
    /// set with the recorded one (exit 0 identical, 3 different).
    #[arg(long)]
    pub learner: bool,
    /// With --learner: the learner configuration TOML to replay with.
    #[arg(long, requires = "learner")]
    pub config: Option<PathBuf>,
    /// With --learner: the seed (default: the recorded one).
    #[arg(long, requires = "learner")]
    pub seed: Option<u64>,
    /// With --learner: the puzzle box file.
    #[arg(long = "box", requires = "learner")]
    pub box_file: Option<PathBuf>,
    /// With --learner: the perception TOML.
    #[arg(long, requires = "learner")]
    pub perception: Option<PathBuf>,
    /// With --learner: the settle time, ms.
    #[arg(long, requires = "learner")]
    pub settle_ms: Option<u64>,
    /// With --learner: print the result as JSON.
    #[arg(long, requires = "learner")]
    pub json: bool,
}

/// The result of a learner replay.
#[derive(Debug, Clone, Serialize)]
pub struct LearnerReplayReport {
    /// Steps replayed.
    pub steps: u64,
    /// Steps after which the task-set digest differed from the recorded one.
    pub diverging_steps: u64,
    /// The first of them.
    pub first_divergence: Option<u64>,
    /// Inputs a step consumed that the recording lacks (each makes the
    /// replay inexact from that step on).
    pub missing_inputs: u64,
    /// The replayed learner's configuration digest differs from the
    /// recorded core's (an intended change, or the wrong options).
    pub config_differs: bool,
    /// Tasks recorded / replayed.
    pub recorded_tasks: usize,
    /// Tasks of the replay.
    pub replayed_tasks: usize,
    /// The task-by-task difference (empty: identical).
    pub diff: Vec<diff::TaskDiff>,
}

impl LearnerReplayReport {
    /// Task sets and every step identical.
    pub fn identical(&self) -> bool {
        self.diff.is_empty() && self.diverging_steps == 0 && self.missing_inputs == 0
    }

    /// The report as text.
    pub fn text(&self) -> String {
        let mut s = format!(
            "{} steps replayed; {} recorded tasks, {} replayed; {}\n",
            self.steps,
            self.recorded_tasks,
            self.replayed_tasks,
            if self.identical() {
                "identical".to_string()
            } else {
                format!(
                    "DIFFERENT: {} steps diverge (first: {}), {} inputs missing{}",
                    self.diverging_steps,
                    self.first_divergence
                        .map_or("-".to_string(), |s| s.to_string()),
                    self.missing_inputs,
                    if self.config_differs {
                        ", learner configuration differs from the recorded one"
                    } else {
                        ""
                    }
                )
            }
        );
        s.push_str(&diff::text(&self.diff));
        s
    }
}

/// The recording, decoded: the inputs per topic in recorded order, the
/// core's steps and task summaries.
#[derive(Default)]
struct Recording {
    mocap: VecDeque<(SampleHeader, MocapFrame)>,
    detections: VecDeque<(SampleHeader, CameraDetections)>,
    sound: VecDeque<(SampleHeader, SoundLevel)>,
    utterances: VecDeque<(SampleHeader, Utterance)>,
    statuses: VecDeque<(SampleHeader, MotorStatus)>,
    steps: Vec<CoreStep>,
    tasks: Vec<TaskSummary>,
    bad: u64,
    /// The run of the recorded core (its steps' header `run_id`).
    run_id: Option<u32>,
}

fn split<T: Wire>(data: &[u8]) -> Option<(SampleHeader, T)> {
    let hs = size_of::<SampleHeader>();
    if data.len() != hs + size_of::<T>() {
        return None;
    }
    let (h, p) = data.split_at(hs);
    Some((SampleHeader::from_bytes(h).ok()?, T::from_bytes(p).ok()?))
}

fn read(path: &Path) -> Result<Recording, LearnerReplayError> {
    let name = path.display().to_string();
    let buf = std::fs::read(path).map_err(|source| LearnerReplayError::Io {
        path: name.clone(),
        source,
    })?;
    let mcap_err = |source| LearnerReplayError::Mcap {
        path: name.clone(),
        source,
    };
    let mut r = Recording::default();
    for m in mcap::MessageStream::new(&buf).map_err(mcap_err)? {
        let m = m.map_err(mcap_err)?;
        if m.channel.message_encoding != super::mcap_schema::RAW_ENCODING {
            continue;
        }
        let d = &m.data[..];
        let ok = match m.channel.topic.as_str() {
            services::MOCAP_FRAME => split(d).map(|x| r.mocap.push_back(x)),
            services::CAMERA_DETECTIONS => split(d).map(|x| r.detections.push_back(x)),
            services::SIM_SOUND => split(d).map(|x| r.sound.push_back(x)),
            services::SPEECH_UTTERANCE => split(d).map(|x| r.utterances.push_back(x)),
            services::MOTOR_STATUS => split(d).map(|x| r.statuses.push_back(x)),
            services::CORE_STEP => split::<CoreStep>(d).map(|(h, s)| {
                // The live core's run: it read only that run's statuses.
                r.run_id.get_or_insert(h.run_id);
                r.steps.push(s);
            }),
            services::CORE_TASK => split::<TaskSummary>(d).map(|(_, t)| r.tasks.push(t)),
            _ => Some(()),
        };
        if ok.is_none() {
            r.bad += 1;
        }
    }
    r.steps.sort_by_key(|s| s.step);
    Ok(r)
}

/// Checks that the steps are one core's, from its first, without gaps and
/// without restored tasks.
fn check_steps(r: &Recording) -> Result<(), LearnerReplayError> {
    let bad = |s: String| Err(LearnerReplayError::NotReplayable(s));
    let Some(first) = r.steps.first() else {
        return bad(
            "the recording has no sge/core/step: the core ran without its trace (--spin) or \
             the recorder missed it"
                .into(),
        );
    };
    if first.step != 1 {
        return bad(format!(
            "the recording starts at the core's step {} (the recorder started late)",
            first.step
        ));
    }
    if let Some(s) = r.steps.iter().find(|s| s.start_ns != first.start_ns) {
        return bad(format!(
            "the core restarted at step {} (a second core life): only one is replayable",
            s.step
        ));
    }
    let gaps = r
        .steps
        .windows(2)
        .filter(|w| w[1].step != w[0].step + 1)
        .count();
    if gaps > 0 {
        return bad(format!(
            "{gaps} gaps in the recorded steps (the recorder lost sge/core/step samples)"
        ));
    }
    if first.restored_tasks > 0 {
        return bad(format!(
            "the core started from a checkpoint with {} tasks; a fresh learner cannot reproduce it",
            first.restored_tasks
        ));
    }
    Ok(())
}

/// The recorded task set after the last step: the latest summary per task.
fn recorded_set(tasks: &[TaskSummary], last_step: u64) -> Vec<TaskSummary> {
    let mut set: BTreeMap<u32, TaskSummary> = BTreeMap::new();
    for t in tasks.iter().filter(|t| t.step <= last_step) {
        if t.removed != 0 {
            set.remove(&t.task_id);
        } else {
            set.insert(t.task_id, *t);
        }
    }
    set.into_values().collect()
}

/// Feeds one step the samples its record says it consumed.
struct StepFeed<'a> {
    r: &'a mut Recording,
    step: &'a CoreStep,
    missing: u64,
}

/// Takes from `q` the samples up to the one `c` names; hands the last
/// `c.count` of them to `f` (a full subscriber buffer drops its oldest:
/// the core consumed the newest). Returns false if that sample is not in
/// the recording.
fn take<T>(
    q: &mut VecDeque<(SampleHeader, T)>,
    c: &sge_types::ConsumedInput,
    f: &mut dyn FnMut(&SampleHeader, &T),
) -> bool {
    if c.count == 0 {
        return true;
    }
    let Some(pos) = q.iter().position(|(h, _)| {
        h.sequence == c.last_sequence && h.published_at_ns == c.last_published_at_ns
    }) else {
        return false;
    };
    let taken: Vec<(SampleHeader, T)> = q.drain(..=pos).collect();
    let skip = taken.len().saturating_sub(c.count as usize);
    for (h, v) in &taken[skip..] {
        f(h, v);
    }
    taken.len() >= c.count as usize
}

impl StepFeed<'_> {
    fn note(&mut self, ok: bool) {
        if !ok {
            self.missing += 1;
        }
    }
}

impl Feed for StepFeed<'_> {
    fn mocap(&mut self, f: &mut dyn FnMut(&SampleHeader, &MocapFrame)) {
        let ok = take(&mut self.r.mocap, &self.step.inputs[input::MOCAP], f);
        self.note(ok);
    }
    fn detections(&mut self, f: &mut dyn FnMut(&SampleHeader, &CameraDetections)) {
        let ok = take(
            &mut self.r.detections,
            &self.step.inputs[input::DETECTIONS],
            f,
        );
        self.note(ok);
    }
    fn sound(&mut self, f: &mut dyn FnMut(&SampleHeader, &SoundLevel)) {
        let ok = take(&mut self.r.sound, &self.step.inputs[input::SOUND], f);
        self.note(ok);
    }
    fn utterances(&mut self, f: &mut dyn FnMut(&SampleHeader, &Utterance)) {
        let ok = take(
            &mut self.r.utterances,
            &self.step.inputs[input::UTTERANCE],
            f,
        );
        self.note(ok);
    }
    fn statuses(&mut self, f: &mut dyn FnMut(&SampleHeader, &MotorStatus)) {
        let ok = take(&mut self.r.statuses, &self.step.inputs[input::STATUS], f);
        self.note(ok);
    }
}

/// A command "sent" as the live core's was: bit `i` of the record's
/// `send_failures` fails the step's `i`-th send.
struct RecordedSends {
    failures: u8,
    i: u32,
}

impl CommandSink for RecordedSends {
    fn send(&mut self, _: &MotorCommand, _: u64) -> bool {
        let failed = self.i < 8 && self.failures & (1 << self.i) != 0;
        self.i += 1;
        !failed
    }
}

fn schedule_options(o: &LearnerOptions, seed: u64) -> Result<ScheduleOptions, LearnerReplayError> {
    let usage = |e: String| LearnerReplayError::Usage(e);
    let perception = match &o.perception {
        Some(p) => Perception::load(p).map_err(|e| usage(e.to_string()))?,
        None => Perception::puzzle_box().map_err(|e| usage(e.to_string()))?,
    };
    let mut opts = ScheduleOptions::paper_box(perception);
    if let Some(b) = &o.box_file {
        opts.box_spec = sge_hal::puzzle_box::BoxSpec::load(b)
            .map_err(|e| usage(format!("loading box {}: {e}", b.display())))?;
    }
    if let Some(c) = &o.config {
        opts.learner_config =
            LearnerConfig::load(c).map_err(|e| usage(format!("loading {}: {e}", c.display())))?;
    }
    if let Some(ms) = o.settle_ms {
        opts.settle = std::time::Duration::from_millis(ms);
    }
    opts.seed = o.seed.unwrap_or(seed);
    Ok(opts)
}

/// Replays the learner of the recording at `path` (see the module docs).
///
/// # Errors
/// [`LearnerReplayError`]: unreadable file, or a recording that cannot be
/// replayed exactly (the reason named).
pub fn replay_learner(
    path: &Path,
    o: &LearnerOptions,
) -> Result<LearnerReplayReport, LearnerReplayError> {
    let mut r = read(path)?;
    check_steps(&r)?;
    let steps = std::mem::take(&mut r.steps);
    let first = steps[0];
    let mut opts = schedule_options(o, first.seed)?;
    opts.run_id = r.run_id.unwrap_or(0);
    let config_differs = opts.config_digest() != first.config_digest;
    let mut s = Schedule::new(opts, first.start_ns)
        .map_err(|e| LearnerReplayError::Usage(format!("cannot create the learner: {e}")))?;
    let mut report = LearnerReplayReport {
        steps: 0,
        diverging_steps: 0,
        first_divergence: None,
        missing_inputs: 0,
        config_differs,
        recorded_tasks: 0,
        replayed_tasks: 0,
        diff: Vec::new(),
    };
    for rec in &steps {
        let mut feed = StepFeed {
            r: &mut r,
            step: rec,
            missing: 0,
        };
        let mut sink = RecordedSends {
            failures: rec.send_failures,
            i: 0,
        };
        s.step(rec.now_ns, &mut feed, &mut sink);
        report.missing_inputs += feed.missing;
        report.steps += 1;
        let t = s.trace();
        if t.tasks_digest != rec.tasks_digest || t.task_count != rec.task_count {
            report.diverging_steps += 1;
            report.first_divergence.get_or_insert(rec.step);
        }
    }
    let last = steps.last().map_or(0, |s| s.step);
    let recorded = recorded_set(&r.tasks, last);
    let replayed = s.task_summaries();
    report.recorded_tasks = recorded.len();
    report.replayed_tasks = replayed.len();
    report.diff = diff::diff(&recorded, &replayed);
    Ok(report)
}

/// Runs `sge replay FILE --learner`: prints the report; `Ok(true)` when
/// identical.
///
/// # Errors
/// [`LearnerReplayError`].
pub fn command(file: &Path, args: &LearnerReplayArgs) -> Result<bool, LearnerReplayError> {
    let o = LearnerOptions {
        config: args.config.clone(),
        seed: args.seed,
        box_file: args.box_file.clone(),
        perception: args.perception.clone(),
        settle_ms: args.settle_ms,
    };
    let report = replay_learner(file, &o)?;
    if args.json {
        let mut v = serde_json::to_value(&report).unwrap_or_default();
        v["identical"] = serde_json::Value::Bool(report.identical());
        println!("{v}");
    } else {
        print!("{}", report.text());
    }
    Ok(report.identical())
}
