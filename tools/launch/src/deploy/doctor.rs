//! `sge doctor [--graph FILE] [--json]`: checks what a graph needs before
//! a run and prints a checklist with the fix for each failure.
//!
//! The checks come from the graph itself ([`plan`]): each process's
//! device options are read from its arguments, where the service reads
//! them (`--bind` of `sge-vicon`, `--source v4l --device … --width …` of
//! `sge-camera`, `--backend sphinx --model …` of `sge-speech`,
//! `--driver tcp:HOST:PORT` of `sge-motor`), and its real-time settings
//! from its graph entry. A simulated device (the world simulator in the
//! graph feeds it) needs only its socket; a real one is opened, bound or
//! connected. The machine's side is checked every time: the iceoryx2
//! prefix, `/dev/shm`, `ulimit -n`, the checkpoint folder.
//!
//! Every check runs on its own thread with a deadline
//! ([`DoctorOptions::timeout`] past its own listening time); one that does
//! not finish in time fails, naming the timeout. The exit code is non-zero
//! when a required check fails; `sge run` runs the same required checks
//! before it starts a graph that declares devices
//! ([`super::preflight_for_run`]).

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use serde::Serialize;

use super::checks::{self, CameraPlan, Check, Status};
use crate::graph::{Condition, Graph, ProcessSpec, Vars};

/// The options of `sge doctor`.
#[derive(Debug, Clone, clap::Args)]
pub struct DoctorArgs {
    /// The process graph: a file, or `robot` / `default` for the shipped ones
    /// (default: the simulated robot).
    #[arg(long)]
    pub graph: Option<PathBuf>,
    /// The condition whose processes are checked.
    #[arg(long, value_enum, default_value = "guide")]
    pub condition: Condition,
    /// The iceoryx2 prefix the run will use (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// The checkpoint file the run will use (default: the run folder's, in the temp folder).
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// UDP port of the simulated Vicon stream, as `sge run --vicon-port`.
    #[arg(long, default_value_t = crate::DEFAULT_VICON_PORT)]
    pub vicon_port: u16,
    /// How long to listen for Vicon datagrams, seconds.
    #[arg(long, default_value_t = 2.0)]
    pub listen_s: f64,
    /// The extra time each check may take before it counts as hung, ms.
    #[arg(long, default_value_t = 5000)]
    pub timeout_ms: u64,
    /// Print the checklist as JSON.
    #[arg(long)]
    pub json: bool,
}

/// What the doctor needs besides the graph.
#[derive(Debug, Clone)]
pub struct DoctorOptions {
    /// The condition whose processes are checked.
    pub condition: Condition,
    /// The iceoryx2 prefix.
    pub prefix: String,
    /// The checkpoint file.
    pub checkpoint: PathBuf,
    /// `{vicon_port}`.
    pub vicon_port: u16,
    /// Vicon listening time.
    pub listen: Duration,
    /// Extra time per check.
    pub timeout: Duration,
}

impl DoctorOptions {
    /// The defaults of `sge run`: its prefix, its default checkpoint
    /// folder (the temp folder), its Vicon port.
    pub fn for_run(condition: Condition, prefix: String, checkpoint: Option<PathBuf>) -> Self {
        Self {
            condition,
            checkpoint: checkpoint.unwrap_or_else(|| {
                std::env::temp_dir()
                    .join(format!("sge-run-{prefix}{}", std::process::id()))
                    .join("checkpoint.bin")
            }),
            prefix,
            vicon_port: crate::DEFAULT_VICON_PORT,
            listen: Duration::from_secs(2),
            timeout: Duration::from_secs(5),
        }
    }
}

/// One planned check: its name and how long it may listen before its
/// deadline starts.
struct Planned {
    name: String,
    listens: Duration,
    /// A real device (not the simulator's stand-in).
    device: bool,
    run: Box<dyn FnOnce() -> Check + Send>,
}

/// The checklist of a graph.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The checks, in the order planned.
    pub checks: Vec<Check>,
}

impl Report {
    /// No required check failed.
    pub fn ok(&self) -> bool {
        !self.checks.iter().any(Check::is_blocking)
    }

    /// The failed required checks.
    pub fn blocking(&self) -> impl Iterator<Item = &Check> {
        self.checks.iter().filter(|c| c.is_blocking())
    }

    /// The checklist as text: one line per check, the fix under each failure.
    pub fn text(&self) -> String {
        let mut out = String::new();
        for c in &self.checks {
            let mark = match (c.status, c.required) {
                (Status::Pass, _) => "ok  ",
                (Status::Warn, _) => "warn",
                (Status::Fail, true) => "FAIL",
                (Status::Fail, false) => "fail",
            };
            out += &format!("[{mark}] {}: {}\n", c.name, c.detail);
            if c.status != Status::Pass {
                if let Some(f) = &c.fix {
                    out += &format!("       fix: {f}\n");
                }
            }
        }
        let failed = self.blocking().count();
        out += &if failed == 0 {
            format!("{} checks, all required ones pass\n", self.checks.len())
        } else {
            format!(
                "{} checks, {failed} required failed: {}\n",
                self.checks.len(),
                self.blocking()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        out
    }
}

/// The value of `--flag VALUE` or `--flag=VALUE` in `args` (the last one).
pub fn arg_value<'a>(args: &'a [String], flag: &str) -> Option<&'a str> {
    let mut found = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == flag {
            found = it.next().map(String::as_str);
        } else if let Some(v) = a.strip_prefix(flag).and_then(|r| r.strip_prefix('=')) {
            found = Some(v);
        }
    }
    found
}

/// The Vicon bodies a perception file names (`body = "…"` of each
/// `[[objects]]`); the shipped one when `path` is `None`.
fn perception_bodies(path: Option<&str>) -> Result<Vec<String>, PlanError> {
    // The core's default perception (sge-step's perception/puzzle_box.toml).
    let text = match path {
        Some(p) => std::fs::read_to_string(p).map_err(|source| PlanError::PerceptionRead {
            path: p.to_string(),
            source,
        })?,
        None => sge_step::perception::PUZZLE_BOX_TOML.to_string(),
    };
    let v: toml::Value = toml::from_str(&text).map_err(|source| PlanError::PerceptionParse {
        path: path.unwrap_or("(shipped)").to_string(),
        source,
    })?;
    Ok(v.get("objects")
        .and_then(|o| o.as_array())
        .map(|objs| {
            objs.iter()
                .filter_map(|o| o.get("body").and_then(|b| b.as_str()).map(String::from))
                .collect()
        })
        .unwrap_or_default())
}

/// Whether the graph has a process of this binary.
fn has_binary(procs: &[&ProcessSpec], binary: &str) -> bool {
    procs.iter().any(|p| p.binary == binary)
}

/// The checks `graph` calls for, in the order they are reported.
fn plan(graph: &Graph, opts: &DoctorOptions) -> Result<Vec<Planned>, PlanError> {
    let procs: Vec<&ProcessSpec> = graph.processes_for(opts.condition).collect();
    let vars = run_vars(opts);
    let simulated = has_binary(&procs, "sge-world");
    let mut list = Checklist::default();
    let core_args = core_args(&procs, &vars)?;
    for p in &procs {
        plan_process(&mut list, p, &vars, &core_args, simulated, opts)?;
    }
    plan_machine(&mut list, opts);
    Ok(list.out)
}

/// The checks planned so far, in the order they are reported.
#[derive(Default)]
struct Checklist {
    out: Vec<Planned>,
}

impl Checklist {
    /// Appends a check named `name`.
    fn add(
        &mut self,
        name: &str,
        listens: Duration,
        device: bool,
        run: Box<dyn FnOnce() -> Check + Send>,
    ) {
        self.out.push(Planned {
            name: name.to_string(),
            listens,
            device,
            run,
        });
    }
}

/// The graph's substitution variables for the run `opts` describes.
fn run_vars(opts: &DoctorOptions) -> Vars {
    Vars {
        prefix: opts.prefix.clone(),
        vicon_port: opts.vicon_port,
        checkpoint: opts.checkpoint.display().to_string(),
        condition: opts.condition,
        run_dir: opts
            .checkpoint
            .parent()
            .map_or_else(|| ".".into(), |p| p.display().to_string()),
    }
}

/// The expanded arguments of the graph's core process (none without one).
fn core_args(procs: &[&ProcessSpec], vars: &Vars) -> Result<Vec<String>, PlanError> {
    Ok(procs
        .iter()
        .find(|p| p.binary == "sge-core")
        .map(|p| p.expand_args(vars))
        .transpose()
        .map_err(|source| PlanError::Substitute {
            process: "core".into(),
            source,
        })?
        .unwrap_or_default())
}

/// Plans the device check of one process (by its binary), then its
/// real-time check.
fn plan_process(
    list: &mut Checklist,
    p: &ProcessSpec,
    vars: &Vars,
    core_args: &[String],
    simulated: bool,
    opts: &DoctorOptions,
) -> Result<(), PlanError> {
    let args = p
        .expand_args(vars)
        .map_err(|source| PlanError::Substitute {
            process: p.name.clone(),
            source,
        })?;
    match p.binary.as_str() {
        "sge-vicon" => plan_vicon(list, &args, core_args, simulated, opts)?,
        "sge-camera" => plan_camera(list, p, &args, simulated)?,
        "sge-speech" => plan_speech(list, &args),
        "sge-motor" => plan_motor(list, &args, simulated, opts),
        _ => {}
    }
    if p.realtime.is_set() {
        let (name, rt) = (p.name.clone(), p.realtime.clone());
        list.add(
            &format!("real-time ({name})"),
            Duration::ZERO,
            false,
            Box::new(move || checks::realtime(&name, &rt)),
        );
    }
    Ok(())
}

/// Plans the Vicon check: its socket when simulated, else its stream of
/// the bodies the core's perception file names.
fn plan_vicon(
    list: &mut Checklist,
    args: &[String],
    core_args: &[String],
    simulated: bool,
    opts: &DoctorOptions,
) -> Result<(), PlanError> {
    let bind = arg_value(args, "--bind")
        .map(String::from)
        .unwrap_or_else(|| sge_hal::vicon::DEFAULT_VICON_ADDR.into());
    if simulated {
        list.add(
            "vicon",
            Duration::ZERO,
            false,
            Box::new(move || checks::vicon_bindable(&bind)),
        );
    } else {
        let bodies = perception_bodies(arg_value(core_args, "--perception"))?;
        let listen = opts.listen;
        list.add(
            "vicon",
            listen,
            true,
            Box::new(move || checks::vicon_stream(&bind, listen, &bodies)),
        );
    }
    Ok(())
}

/// Plans the camera check: the V4L device its arguments name, or the
/// world's simulated frames (which fail without a world simulator).
fn plan_camera(
    list: &mut Checklist,
    p: &ProcessSpec,
    args: &[String],
    simulated: bool,
) -> Result<(), PlanError> {
    let get = |flag: &str| arg_value(args, flag).map(String::from);
    match get("--source").as_deref().unwrap_or("sim") {
        "v4l" => {
            let plan = camera_plan(p, args)?;
            list.add(
                "camera",
                Duration::ZERO,
                true,
                Box::new(move || checks::camera(&plan)),
            );
        }
        _ if simulated => list.add(
            "camera",
            Duration::ZERO,
            false,
            Box::new(|| Check::pass("camera", "simulated frames from the world")),
        ),
        _ => list.add(
            "camera",
            Duration::ZERO,
            true,
            Box::new(|| {
                Check::fail(
                    "camera",
                    "--source sim, but the graph has no world simulator",
                    "set the camera process's args to --source v4l --device /dev/videoN",
                )
            }),
        ),
    }
    Ok(())
}

/// The V4L camera a camera process's arguments describe.
fn camera_plan(p: &ProcessSpec, args: &[String]) -> Result<CameraPlan, PlanError> {
    let get = |flag: &str| arg_value(args, flag).map(String::from);
    let num = |flag: &str, default: u32| -> Result<u32, PlanError> {
        get(flag).map_or(Ok(default), |v| {
            v.parse().map_err(|_| PlanError::NotANumber {
                process: p.name.clone(),
                flag: flag.to_string(),
                value: v,
            })
        })
    };
    Ok(CameraPlan {
        device: get("--device")
            .unwrap_or_else(|| "/dev/video0".into())
            .into(),
        width: num("--width", 320)?,
        height: num("--height", 240)?,
        pixel_format: get("--pixel-format").unwrap_or_else(|| "yuyv".into()),
        led_region: get("--led-region"),
    })
}

/// Plans the speech checks: the Sphinx model and its audio source, or
/// nothing to check for text input.
fn plan_speech(list: &mut Checklist, args: &[String]) {
    let get = |flag: &str| arg_value(args, flag).map(String::from);
    if get("--backend").as_deref() == Some("sphinx") {
        let model = get("--model").map(PathBuf::from);
        list.add(
            "speech model",
            Duration::ZERO,
            true,
            Box::new(move || checks::sphinx_model(model.as_deref())),
        );
        plan_speech_audio(list, get("--audio").as_deref().unwrap_or("mic"));
    } else {
        list.add(
            "speech",
            Duration::ZERO,
            false,
            Box::new(|| Check::pass("speech", "text input (topic and stdin); no microphone")),
        );
    }
}

/// Plans the check of the Sphinx backend's `--audio` source: the
/// microphone, a push-to-talk socket or a WAV file (stdin needs none).
fn plan_speech_audio(list: &mut Checklist, audio: &str) {
    match audio {
        "mic" => list.add(
            "microphone",
            Duration::from_secs(6),
            true,
            Box::new(|| checks::microphone(1.0)),
        ),
        "-" | "stdin" => {}
        // Push-to-talk (`sge console --audio-socket`): the
        // speech service creates and listens on the socket;
        // its folder must exist and the path must not be a
        // file of another kind.
        socket if socket.starts_with("unix:") => {
            let path = PathBuf::from(&socket["unix:".len()..]);
            list.add(
                "speech audio",
                Duration::ZERO,
                true,
                Box::new(move || checks::audio_socket(&path)),
            );
        }
        file => {
            let file = file.to_string();
            list.add(
                "speech audio",
                Duration::ZERO,
                true,
                Box::new(move || {
                    match sge_hal::speech::audio::read_wav(std::path::Path::new(&file)) {
                        Ok(s) => Check::pass(
                            "speech audio",
                            format!("{file}: {:.1} s", s.len() as f64 / 16_000.0),
                        ),
                        Err(e) => Check::fail(
                            "speech audio",
                            e.to_string(),
                            "set --audio to a readable WAV, or mic",
                        ),
                    }
                }),
            );
        }
    }
}

/// Plans the motor driver check: the world's simulated manipulator (which
/// fails without a world simulator), or the robot controller's TCP port.
fn plan_motor(list: &mut Checklist, args: &[String], simulated: bool, opts: &DoctorOptions) {
    match arg_value(args, "--driver").unwrap_or("sim") {
        "sim" if simulated => list.add(
            "motor driver",
            Duration::ZERO,
            false,
            Box::new(|| Check::pass("motor driver", "the simulated manipulator (world)")),
        ),
        "sim" => list.add(
            "motor driver",
            Duration::ZERO,
            true,
            Box::new(|| {
                Check::fail(
                    "motor driver",
                    "--driver sim, but the graph has no world simulator",
                    "set the motor process's --driver to tcp:HOST:PORT of the robot controller",
                )
            }),
        ),
        d => {
            let d = d.to_string();
            let timeout = opts.timeout.min(Duration::from_secs(2));
            list.add(
                "motor driver",
                Duration::ZERO,
                true,
                Box::new(move || match d.strip_prefix("tcp:") {
                    Some(hp) => checks::motor_driver(hp, timeout),
                    None => Check::fail(
                        "motor driver",
                        format!("--driver {d:?}"),
                        "use sim or tcp:HOST:PORT",
                    ),
                }),
            );
        }
    }
}

/// Plans the machine's checks, made for every graph: the iceoryx2 prefix,
/// `/dev/shm`, `ulimit -n`, the checkpoint folder.
fn plan_machine(list: &mut Checklist, opts: &DoctorOptions) {
    let prefix = opts.prefix.clone();
    list.add(
        "iceoryx2 prefix",
        Duration::ZERO,
        false,
        Box::new(move || checks::prefix_free(&prefix)),
    );
    list.add(
        "shared memory",
        Duration::ZERO,
        false,
        Box::new(|| checks::shm(std::path::Path::new("/dev/shm"), 64 << 20)),
    );
    list.add(
        "open files",
        Duration::ZERO,
        false,
        Box::new(|| checks::open_files(1024, 4096)),
    );
    let cp = opts.checkpoint.clone();
    list.add(
        "checkpoint folder",
        Duration::ZERO,
        false,
        Box::new(move || checks::checkpoint_dir(&cp, 100 << 20)),
    );
}

/// Whether the graph uses a real device (not only the simulator).
///
/// # Errors
/// [`PlanError`].
pub fn declares_devices(graph: &Graph, opts: &DoctorOptions) -> Result<bool, PlanError> {
    Ok(plan(graph, opts)?.iter().any(|p| p.device))
}

/// Runs every check of `graph`, each on its own thread with its deadline.
///
/// # Errors
/// [`PlanError`]: a graph whose arguments cannot be expanded, or a
/// perception file that cannot be read.
pub fn examine(graph: &Graph, opts: &DoctorOptions) -> Result<Report, PlanError> {
    Ok(Report {
        checks: run_planned(plan(graph, opts)?, opts.timeout),
    })
}

/// Runs each check on its own thread; one not done `listens + timeout`
/// after the start fails.
fn run_planned(planned: Vec<Planned>, timeout: Duration) -> Vec<Check> {
    let mut waiting = Vec::with_capacity(planned.len());
    for p in planned {
        let (tx, rx) = mpsc::channel();
        let deadline = p.listens + timeout;
        let run = p.run;
        let spawned = std::thread::Builder::new()
            .name(format!("doctor-{}", p.name))
            .spawn(move || {
                let _ = tx.send(run());
            });
        waiting.push((p.name, deadline, spawned.map(|_| rx)));
    }
    let start = std::time::Instant::now();
    waiting
        .into_iter()
        .map(|(name, deadline, rx)| match rx {
            Err(e) => Check::fail(name, format!("cannot start the check: {e}"), "retry"),
            Ok(rx) => {
                let left = deadline.saturating_sub(start.elapsed());
                rx.recv_timeout(left).unwrap_or_else(|_| {
                    Check::fail(
                        name,
                        format!("no answer within {} ms", deadline.as_millis()),
                        "the device or service hangs: unplug and replug it, or check its driver (dmesg)",
                    )
                })
            }
        })
        .collect()
}

/// The checks of a graph could not be planned.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// A process's arguments could not be expanded.
    #[error("process {process}: {source}")]
    Substitute {
        /// The process.
        process: String,
        /// Why.
        source: crate::graph::SubstituteError,
    },
    /// The core's perception file could not be read.
    #[error("perception file {path}: {source}")]
    PerceptionRead {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The core's perception file is not TOML.
    #[error("perception file {path}: {source}")]
    PerceptionParse {
        /// The file.
        path: String,
        /// The parse error.
        source: toml::de::Error,
    },
    /// A numeric argument is not a number.
    #[error("process {process}: {flag} {value:?} is not a number")]
    NotANumber {
        /// The process.
        process: String,
        /// The flag.
        flag: String,
        /// Its value.
        value: String,
    },
}

/// Why `sge doctor` could not examine the graph.
#[derive(Debug, thiserror::Error)]
pub enum DoctorError {
    /// The graph file is unusable.
    #[error(transparent)]
    Graph(#[from] crate::graph::GraphLoadError),
    /// `--listen-s` is not a positive number.
    #[error("--listen-s must be a positive number of seconds, got {0}")]
    ListenSeconds(f64),
    /// The checks could not be planned.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// `--json` output could not be made.
    #[error("cannot encode the report as JSON: {0}")]
    Json(#[from] serde_json::Error),
}

/// Runs `sge doctor`; `Ok(false)` when a required check failed.
///
/// # Errors
/// [`DoctorError`]: the graph cannot be loaded or planned.
pub fn command(args: &DoctorArgs) -> Result<bool, DoctorError> {
    let graph = match &args.graph {
        Some(p) => super::load_graph(p)?,
        None => Graph::default_graph()?,
    };
    let prefix = args
        .prefix
        .clone()
        .unwrap_or_else(sge_ipc::Prefix::default_text);
    let mut opts = DoctorOptions::for_run(args.condition, prefix, args.checkpoint.clone());
    opts.vicon_port = args.vicon_port;
    if !(args.listen_s > 0.0 && args.listen_s.is_finite()) {
        return Err(DoctorError::ListenSeconds(args.listen_s));
    }
    opts.listen = Duration::from_secs_f64(args.listen_s);
    opts.timeout = Duration::from_millis(args.timeout_ms.max(1));
    // iceoryx2's own "no config file" notice is not a finding.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let report = examine(&graph, &opts)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "ok": report.ok(),
                "checks": report.checks,
            }))?
        );
    } else {
        print!("{}", report.text());
    }
    Ok(report.ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts() -> DoctorOptions {
        let mut o = DoctorOptions::for_run(
            Condition::Guide,
            format!("ddoc{}_", std::process::id()),
            Some(std::env::temp_dir().join("sge-doctor-test/cp.bin")),
        );
        o.vicon_port = 0;
        o.listen = Duration::from_millis(100);
        o
    }

    #[test]
    fn flags_are_read_in_both_spellings_the_last_winning() {
        let a: Vec<String> = ["--bind", "1.2.3.4:5", "--width=640", "--bind", "x:1"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        assert_eq!(arg_value(&a, "--bind"), Some("x:1"));
        assert_eq!(arg_value(&a, "--width"), Some("640"));
        assert_eq!(arg_value(&a, "--height"), None);
        assert_eq!(arg_value(&a, "--wid"), None);
    }

    #[test]
    fn the_simulated_graph_declares_no_device_and_the_robot_graph_all() {
        let sim = Graph::default_graph().unwrap();
        assert!(!declares_devices(&sim, &opts()).unwrap());
        let robot = Graph::parse(super::super::ROBOT_GRAPH).unwrap();
        assert!(declares_devices(&robot, &opts()).unwrap());
        let names: Vec<String> = plan(&robot, &opts())
            .unwrap()
            .into_iter()
            .map(|p| p.name)
            .collect();
        for n in [
            "vicon",
            "camera",
            "speech model",
            "microphone",
            "motor driver",
            "real-time (core)",
            "iceoryx2 prefix",
            "shared memory",
            "open files",
            "checkpoint folder",
        ] {
            assert!(names.iter().any(|x| x == n), "{n} not planned: {names:?}");
        }
    }

    #[test]
    fn simulated_devices_without_the_simulator_fail_loud() {
        // The default graph without the world: camera and motor have no
        // source and say so; the Vicon must then be real.
        let g = Graph::parse(
            &crate::graph::DEFAULT_GRAPH
                .replace("name = \"world\"", "name = \"world\"\nonly_in = \"self\""),
        )
        .unwrap();
        let r = examine(&g, &opts()).unwrap();
        let failed: Vec<&str> = r.blocking().map(|c| c.name.as_str()).collect();
        assert_eq!(failed, ["vicon", "camera", "motor driver"], "{}", r.text());
        assert!(!r.ok());
        assert!(r
            .text()
            .contains("3 required failed: vicon, camera, motor driver"));
    }

    #[test]
    fn a_hung_check_fails_at_its_deadline_and_the_others_still_report() {
        // A check blocked until the test releases it (after the verdict).
        let (release, blocked) = mpsc::channel::<()>();
        let planned = vec![
            Planned {
                name: "hangs".into(),
                listens: Duration::from_millis(20),
                device: true,
                run: Box::new(move || {
                    let _ = blocked.recv();
                    Check::pass("hangs", "released")
                }),
            },
            Planned {
                name: "quick".into(),
                listens: Duration::ZERO,
                device: false,
                run: Box::new(|| Check::pass("quick", "fine")),
            },
        ];
        let t = std::time::Instant::now();
        let checks = run_planned(planned, Duration::from_millis(30));
        assert!(t.elapsed() >= Duration::from_millis(50));
        assert_eq!(checks[0].status, Status::Fail);
        assert!(
            checks[0].detail.contains("no answer within 50 ms"),
            "{:?}",
            checks[0]
        );
        assert_eq!(checks[1].status, Status::Pass);
        drop(release);
    }
}
