//! One study session: the graph, the console, the capture, the measures.
//!
//! The steps of [`run_session`]:
//! 1. check the options; refuse a participant folder that already holds a
//!    session (a session is never overwritten);
//! 2. the graph of `sge run` for the condition, with the core's `--seed`,
//!    and without the simulated teacher when a person teaches
//!    (`--teacher none`);
//! 3. start the capture thread ([`super::capture`]) and, for a person, the
//!    console (`sge console --prefix P --listen ADDR` from this executable,
//!    with a new access token in its environment, `SGE_CONSOLE_TOKEN`; the
//!    URL to open, token included, goes to stderr; refused with a clear
//!    error if this build has no console);
//! 4. run the graph for `--minutes` ([`sge_launch::run`], with
//!    `--record DIR/ID/session.mcap`) until the time is up or SIGINT/SIGTERM
//!    arrives; stop the console and the capture;
//! 5. rebuild the learner from the core's checkpoint, compute the measures
//!    ([`evaluate`]) and write the files ([`super::files`]), marked
//!    incomplete if the session did not run its length.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{SystemTime, UNIX_EPOCH};

use sge_console::access::Token;
use sge_hal::puzzle_box::BoxSpec;
use sge_learner::checkpoint::{TaskCheckpoint, CHECKPOINT_VERSION};
use sge_learner::{Learner, LearnerConfig};
use sge_sim::experiment::{
    evaluate_session, experiment_goals, measure_defs, said_by_kind, suites, teacher_rates,
    ExperimentSpec, SessionResult, TEACHER_KINDS,
};
use sge_sim::session::{final_tasks, SessionLog};

use super::capture::{Capture, Captured};
use super::files::{self, names, NamedValue, ParticipantMeasures, SessionMeta};
use super::log::SessionRecorder;
use super::{check_participant, teacher_name, SessionArgs, StudyError, StudyTeacher};
use sge_ipc::Stop;
use sge_launch::cli::RunCommandError;
use sge_launch::graph::{Condition, Graph};
use sge_launch::{check::check, run_attached, RunOptions};
use sge_observe::attach::RecordAttachment;

/// What a session wrote.
#[derive(Debug, Clone)]
pub struct SessionOutcome {
    /// `DIR/ID`.
    pub dir: PathBuf,
    /// The session ran its planned length.
    pub complete: bool,
    /// The measures file's content.
    pub measures: ParticipantMeasures,
}

/// The graph of a study session: `graph` with the core's `--seed seed`,
/// and, when a person teaches, without the `only_in = "guide"` processes
/// (the simulated teacher), as `sge run --teacher none` leaves them out.
pub fn study_graph(mut graph: Graph, teacher: StudyTeacher, seed: u64) -> Graph {
    if teacher == StudyTeacher::None {
        graph
            .processes
            .retain(|p| p.only_in != Some(Condition::Guide));
    }
    for p in &mut graph.processes {
        if p.name == "core" && !p.args.iter().any(|a| a == "--seed") {
            p.args.extend(["--seed".to_string(), seed.to_string()]);
        }
    }
    graph
}

/// The measures of a finished session: `log` (actions, utterances, goal
/// entries) and the learner rebuilt from the core's checkpoint (`None`: no
/// checkpoint, i.e. no task was ever created), through the simulated
/// experiment's [`evaluate_session`]. Fills `log.final_tasks`.
///
/// # Errors
/// [`StudyError::Measures`] if the box has no post-evaluation suites for
/// its goals or the learner cannot be built or import the checkpoint.
pub fn evaluate(
    spec: &BoxSpec,
    minutes: f64,
    log: &mut SessionLog,
    checkpoint: Option<TaskCheckpoint>,
    guided: bool,
) -> Result<SessionResult, StudyError> {
    let m = |e: &dyn std::fmt::Display| StudyError::Measures(e.to_string());
    let ex = ExperimentSpec {
        sessions: 1,
        minutes,
        spec: spec.clone(),
        goals: experiment_goals(spec),
        ..ExperimentSpec::default()
    };
    let suites = suites(&ex).map_err(|e| m(&e))?;
    // The core's learner: the default configuration and the box's actions.
    let mut leo = Learner::new(
        LearnerConfig::default(),
        sge_step::glue::actions(spec),
        log.seed,
    )
    .map_err(|e| m(&e))?;
    if let Some(c) = checkpoint {
        leo.import_tasks(c).map_err(|e| m(&e))?;
    }
    log.final_tasks = final_tasks(spec, &ex.goals, &leo);
    let ev = evaluate_session(&ex, &suites, log, &leo).map_err(|e| m(&e))?;
    let actions = u32::try_from(log.actions.len()).unwrap_or(u32::MAX);
    Ok(SessionResult {
        condition: log.condition.clone(),
        index: 0,
        seed: log.seed,
        measures: ev.measures,
        trials: ev.trials,
        related: ev.related,
        tasks_per_minute: ev.tasks_per_minute,
        goals_per_minute: ev.goals_per_minute,
        teacher_rates: guided.then(|| teacher_rates(said_by_kind(log), actions)),
        teacher_contexts: None,
        teacher_rounds: None,
        log: log.clone(),
    })
}

/// `measures.json` of a result.
pub fn participant_measures(
    participant: &str,
    complete: bool,
    goals: &[String],
    result: &SessionResult,
) -> ParticipantMeasures {
    let measures = measure_defs(goals)
        .into_iter()
        .zip(&result.measures)
        .map(|(d, v)| NamedValue {
            name: d.name,
            title: d.title,
            value: *v,
        })
        .collect();
    let teacher_rates = result.teacher_rates.map(|r| {
        TEACHER_KINDS
            .iter()
            .zip(r)
            .map(|(k, v)| NamedValue {
                name: k.replace(' ', "_"),
                title: format!("{k} per robot action"),
                value: Some(v),
            })
            .collect()
    });
    ParticipantMeasures {
        format: files::META_VERSION,
        participant: participant.to_owned(),
        condition: result.condition.clone(),
        teacher: String::new(),
        complete,
        measures,
        teacher_rates,
        actions: result.log.actions.len(),
        utterances: result.log.utterances.len(),
        result: result.clone(),
    }
}

/// Starts `sge console --prefix P --listen ADDR [--audio-socket PATH]` from
/// this executable, its output into `log`, with a new access token given
/// through the environment (not an argument: `ps` shows those to every
/// user; not printed into `log`). Returns the console and the URL to open.
fn start_console(
    prefix: &str,
    listen: &str,
    audio_socket: Option<&Path>,
    log: &Path,
) -> Result<(Child, String), StudyError> {
    let exe = std::env::current_exe()
        .map_err(|e| StudyError::Console(format!("cannot find this executable: {e}")))?;
    let has_console = Command::new(&exe)
        .args(["console", "--help"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !has_console {
        return Err(StudyError::Console(format!(
            "{} has no `console` subcommand: a person cannot teach with this build; \
             use --teacher sim to try the set-up",
            exe.display()
        )));
    }
    let out = std::fs::File::create(log)
        .map_err(|e| StudyError::Console(format!("{}: {e}", log.display())))?;
    let err = out
        .try_clone()
        .map_err(|e| StudyError::Console(format!("{}: {e}", log.display())))?;
    let token = Token::generate().map_err(|e| StudyError::Console(e.to_string()))?;
    let mut cmd = Command::new(&exe);
    cmd.args(["console", "--prefix", prefix, "--listen", listen]);
    if let Some(p) = audio_socket {
        cmd.arg("--audio-socket").arg(p);
    }
    cmd.env(sge_console::access::TOKEN_ENV, token.as_str());
    let url = match listen.parse() {
        Ok(addr) => sge_console::page_url(addr, false),
        Err(_) => format!("http://{listen}/"),
    };
    let child =
        cmd.stdout(out).stderr(err).spawn().map_err(|e| {
            StudyError::Console(format!("cannot start {} console: {e}", exe.display()))
        })?;
    Ok((child, format!("{url}?token={}", token.as_str())))
}

/// Runs one session and writes `DIR/ID/`; see the module docs.
///
/// # Errors
/// [`StudyError`]: bad options, a folder that already has a session, a
/// graph that cannot start, a console that cannot start, a file that
/// cannot be written.
pub fn run_session(args: &SessionArgs) -> Result<SessionOutcome, StudyError> {
    // 1. Options.
    let participant = args.participant.clone().unwrap_or_default();
    check_participant(&participant)?;
    let seconds = args.seconds()?;
    let dir = participant_dir(args, &participant)?;
    let guided = args.condition == Condition::Guide;
    let teacher = if guided {
        args.teacher
    } else {
        StudyTeacher::None
    };
    // 2. The graph.
    let graph = session_graph(args, teacher)?;
    let prefix = args
        .prefix
        .clone()
        .unwrap_or_else(sge_ipc::Prefix::default_text);
    let checkpoint = dir.join(names::CHECKPOINT);
    let opts = run_options(args, graph, seconds, &prefix, &checkpoint, &dir);
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let stop = Stop::install_handlers().map_err(RunCommandError::Signals)?;
    let spec = BoxSpec::paper();
    let goals = experiment_goals(&spec);
    let started_unix_s = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64());
    // 3. Capture and console.
    let capture = Capture::start(
        &prefix,
        SessionRecorder::new(spec.clone(), goals.clone(), sge_ipc::now_ns()),
    );
    let listen = console_address(args, teacher, guided);
    let (mut console, url) = match start_console_at(args, &prefix, listen.as_deref(), &dir) {
        Ok(Some((c, url))) => (Some(c), Some(url)),
        Ok(None) => (None, None),
        Err(e) => {
            let _ = capture.finish();
            return Err(e);
        }
    };
    if !args.quiet {
        announce(args, &participant, teacher, &prefix);
    }
    if let Some(url) = &url {
        // Even with --quiet: the teacher's browser needs it.
        eprintln!("sge study: the console: {url}");
    }
    // 4. The graph.
    let mut recording = RecordAttachment::new(dir.join(names::RECORDING));
    let ran = run_attached(&opts, &stop, &mut [&mut recording]);
    let captured = stop_console_and_capture(console.as_mut(), capture, &prefix)?;
    let summary = ran.map_err(RunCommandError::from)?;
    // 5. Measures and files.
    let mut problems: Vec<String> = summary.problems();
    let (recorder, invalid) = take_recorder(captured, &mut problems);
    let complete = summary.stopped_by == "time" && recorder.is_some();
    let condition = args.condition.name();
    let mut log = session_log(recorder, args, &spec, summary.elapsed_s);
    let ckpt = load_checkpoint(&checkpoint, &log, &mut problems);
    let result = evaluate(&spec, args.minutes, &mut log, ckpt, guided)?;
    files::write_atomic(&dir.join(names::LOG_BIN), &files::log_to_bytes(&log)?)?;
    files::write_json(&dir.join(names::LOG_JSON), &log)?;
    let mut measures = participant_measures(&participant, complete, &goals, &result);
    measures.teacher = teacher_name(teacher).to_string();
    files::write_json(&dir.join(names::MEASURES), &measures)?;
    let meta = SessionMeta {
        format: files::META_VERSION,
        participant: participant.clone(),
        condition: condition.to_owned(),
        teacher: teacher_name(teacher).to_owned(),
        seed: args.seed,
        started_unix_s,
        minutes_planned: args.minutes,
        duration_s: summary.elapsed_s,
        complete,
        stopped_by: summary.stopped_by.to_owned(),
        prefix: prefix.clone(),
        console: listen,
        box_name: spec.name().to_owned(),
        goals: goals.clone(),
        sge_version: env!("CARGO_PKG_VERSION").to_owned(),
        log_version: files::LOG_VERSION,
        checkpoint_version: CHECKPOINT_VERSION,
        invalid_samples: invalid,
        problems: problems.clone(),
    };
    // Written last: its presence marks a finished (if incomplete) session.
    files::write_json(&dir.join(names::META), &meta)?;
    print_session(
        &participant,
        condition,
        &log,
        complete,
        &measures,
        &problems,
        &dir,
    );
    Ok(SessionOutcome {
        dir,
        complete,
        measures,
    })
}

/// Step 1: the participant's folder `OUT/ID`, made; refused when it
/// already holds a session.
fn participant_dir(args: &SessionArgs, participant: &str) -> Result<PathBuf, StudyError> {
    let out_root = args
        .out
        .clone()
        .ok_or_else(|| StudyError::Usage("--out DIR is required".into()))?;
    let dir = out_root.join(participant);
    if dir.join(names::META).exists() {
        return Err(StudyError::Usage(format!(
            "{} already holds a session of participant {participant}; \
             pick another --participant or move the folder away",
            dir.display()
        )));
    }
    std::fs::create_dir_all(&dir).map_err(|source| files::StudyFileError::Io {
        path: dir.clone(),
        source,
    })?;
    Ok(dir)
}

/// Step 2: the session's graph ([`study_graph`] of `--graph` or the
/// default one), refused when its topology does not check.
fn session_graph(args: &SessionArgs, teacher: StudyTeacher) -> Result<Graph, StudyError> {
    let graph = match &args.graph {
        Some(p) => sge_launch::deploy::load_graph(p).map_err(RunCommandError::from)?,
        None => Graph::default_graph().map_err(RunCommandError::from)?,
    };
    let graph = study_graph(graph, teacher, args.seed);
    let report = check(&graph);
    if !report.is_ok() {
        return Err(RunCommandError::Topology(report).into());
    }
    Ok(graph)
}

/// Where the console listens: `--listen`, else the default address when a
/// person teaches a guided session; `None`: no console.
fn console_address(args: &SessionArgs, teacher: StudyTeacher, guided: bool) -> Option<String> {
    match (teacher, &args.listen) {
        (_, Some(a)) => Some(a.clone()),
        (StudyTeacher::None, None) if guided => Some(free_loopback_address()),
        _ => None,
    }
}

/// A free port on loopback (the kernel's pick, released at once): two
/// studies on one machine never share a console port. The printed URL
/// names it.
fn free_loopback_address() -> String {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map_or_else(|_| "127.0.0.1:0".to_string(), |a| a.to_string())
}

/// Step 2's run options: the graph for `seconds`, on `prefix`, its
/// checkpoint and run folder in the participant's folder.
fn run_options(
    args: &SessionArgs,
    graph: Graph,
    seconds: f64,
    prefix: &str,
    checkpoint: &Path,
    dir: &Path,
) -> RunOptions {
    RunOptions {
        seconds: Some(seconds),
        prefix: prefix.to_owned(),
        vicon_port: 0,
        checkpoint: Some(checkpoint.to_path_buf()),
        run_dir: Some(dir.join(names::RUN_DIR)),
        bin_dir: args.bin_dir.clone(),
        progress: !args.quiet,
        ..RunOptions::new(graph, args.condition)
    }
}

/// Step 3's console: started at `listen` (none without an address), its
/// output into the participant's folder; with the URL to open.
fn start_console_at(
    args: &SessionArgs,
    prefix: &str,
    listen: Option<&str>,
    dir: &Path,
) -> Result<Option<(Child, String)>, StudyError> {
    match listen {
        Some(addr) => start_console(
            prefix,
            addr,
            args.audio_socket.as_deref(),
            &dir.join(names::CONSOLE_LOG),
        )
        .map(Some),
        None => Ok(None),
    }
}

/// Says on stderr what session starts.
fn announce(args: &SessionArgs, participant: &str, teacher: StudyTeacher, prefix: &str) {
    eprintln!(
        "sge study: participant {participant}, condition {}, teacher {}, {} min, prefix {prefix}",
        args.condition.name(),
        teacher_name(teacher),
        args.minutes,
    );
}

/// Step 4's end: stops the console and the capture, then removes the
/// prefix's stale nodes and, if nobody is left, its files; returns what
/// the capture took.
fn stop_console_and_capture(
    console: Option<&mut Child>,
    capture: Capture,
    prefix: &str,
) -> Result<Result<Captured, String>, StudyError> {
    if let Some(c) = console {
        let _ = c.kill();
        let _ = c.wait();
    }
    let captured = capture.finish();
    let cfg = sge_ipc::config_for(prefix).map_err(RunCommandError::from)?;
    let _ = sge_ipc::remove_stale_nodes(&cfg);
    if sge_ipc::list_nodes(&cfg).is_ok_and(|v| v.iter().all(|n| !n.alive)) {
        let _ = sge_ipc::remove_prefix_files(prefix);
    }
    Ok(captured)
}

/// The capture's recorder and its invalid samples; its problems (or its
/// failure) go to `problems`.
fn take_recorder(
    captured: Result<Captured, String>,
    problems: &mut Vec<String>,
) -> (Option<SessionRecorder>, u64) {
    match captured {
        Ok(c) => {
            problems.extend(c.problems);
            let invalid = c.recorder.invalid_samples;
            (Some(c.recorder), invalid)
        }
        Err(e) => {
            problems.push(e);
            (None, 0)
        }
    }
}

/// The session's log: the recorder's over the `elapsed_s` the graph ran,
/// or an empty one without a recorder.
fn session_log(
    recorder: Option<SessionRecorder>,
    args: &SessionArgs,
    spec: &BoxSpec,
    elapsed_s: f64,
) -> SessionLog {
    let condition = args.condition.name();
    recorder.map_or_else(
        || SessionLog {
            condition: condition.to_owned(),
            seed: args.seed,
            box_name: spec.name().to_owned(),
            minutes: args.minutes,
            ..SessionLog::default()
        },
        |r| r.log(condition, args.seed, elapsed_s / 60.0),
    )
}

/// The core's checkpoint, if it can be read; a problem is noted when it
/// cannot, or was not written although tasks were created.
fn load_checkpoint(
    checkpoint: &Path,
    log: &SessionLog,
    problems: &mut Vec<String>,
) -> Option<TaskCheckpoint> {
    match TaskCheckpoint::load(checkpoint) {
        Ok(c) => Some(c),
        Err(e) => {
            if checkpoint.exists() {
                problems.push(format!("checkpoint {}: {e}", checkpoint.display()));
            } else if !log.tasks.is_empty() {
                problems.push(format!(
                    "{} not written although tasks were created",
                    checkpoint.display()
                ));
            }
            None
        }
    }
}

/// Prints the session's counts and measures (the problems on stderr), and
/// where it was written.
fn print_session(
    participant: &str,
    condition: &str,
    log: &SessionLog,
    complete: bool,
    measures: &ParticipantMeasures,
    problems: &[String],
    dir: &Path,
) {
    println!(
        "participant {participant} ({condition}): {} actions, {} utterances, {} tasks{}",
        log.actions.len(),
        log.utterances.len(),
        log.final_tasks.len(),
        if complete { "" } else { ", INCOMPLETE" }
    );
    for m in &measures.measures {
        println!(
            "  {:<32} {}",
            m.name,
            m.value.map_or("n/a".into(), |v| format!("{v:.2}"))
        );
    }
    for p in problems {
        eprintln!("sge study: {p}");
    }
    println!("written to {}", dir.display());
}
