//! `sge-world`: the simulated hardware — the puzzle box and the robot's arm.
//!
//! It owns a [`PuzzleBox`](sge_hal::puzzle_box::PuzzleBox) and
//!
//! - executes actuation: each `sge::MotorCommand` on `sge/sim/actuation` is
//!   applied to the box `duration_ns` after it arrives (the loop never
//!   blocks on it), then `sge::MotorStatus` `Completed` goes out on
//!   `sge/sim/actuation_done`; unknown actions and commands arriving while
//!   another executes are answered `Rejected` at once;
//! - sends one Vicon Tracker UDP object-stream datagram every
//!   `--vicon-period-ms` to `--vicon-addr`, one rigid body per moving part
//!   ([`poses`]);
//! - renders camera frames ([`sge_hal::camera::render_scene`]) directly into
//!   slices loaned from `sge/sim/camera_raw` every `--camera-period-ms`;
//! - publishes `sge::SoundLevel` on `sge/sim/sound` every
//!   `--sound-period-ms` (−20 dB while the song plays, −90 dB silent).
//!
//! The loop sleeps in a WaitSet on the actuation listener with a timeout to
//! the next emission, so commands are picked up at once.
//!
//! # Examples
//!
//! ```no_run
//! use clap::Parser;
//! use sge_ipc::Stop;
//! use sge_world::{WorldArgs, WorldService};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let args = WorldArgs::parse_from(["sge-world", "--prefix", "sge_doc_", "--camera-period-ms", "0"]);
//! let service = WorldService::new(&args)?;
//! let stop = Stop::new();
//! let report = service.run(&stop)?; // until SIGINT/SIGTERM or stop.request()
//! println!("{} actions", report.counters.actions);
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod poses;
pub mod sim;

use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::time::Duration;

use sge_hal::camera::BoxScene;
use sge_hal::puzzle_box::{BoxLoadError, BoxSpec};
use sge_hal::vicon::{encode_into, MAX_DATAGRAM};
use sge_ipc::frame::FrameInfo;
use sge_ipc::{iceoryx2, topic, FramePublisher, Publisher, SetupError, Stop, Subscriber, WaitLoop};
use sge_types::{MotorStatus, SoundLevel};

use crate::sim::{CommandOutcome, World, WorldCounters};

/// Command-line arguments of `sge-world`.
#[derive(Debug, Clone, clap::Parser)]
#[command(name = "sge-world", about = "The simulated puzzle box and robot")]
pub struct WorldArgs {
    /// iceoryx2 prefix (default: env SGE_IOX2_PREFIX, else `sge_`).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Box file (TOML, hal/boxes/README.md); default: the paper's box.
    #[arg(long = "box", value_name = "FILE")]
    pub box_file: Option<PathBuf>,
    /// Where the Vicon UDP object stream is sent.
    #[arg(long, default_value = "127.0.0.1:51001")]
    pub vicon_addr: SocketAddr,
    /// Vicon period, ms (10 = 100 Hz); 0 = no Vicon stream.
    #[arg(long, default_value_t = 10)]
    pub vicon_period_ms: u64,
    /// Uniform jitter of the Vicon positions, ± mm per axis.
    #[arg(long, default_value_t = 0.0)]
    pub noise_mm: f64,
    /// Seed of the jitter.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Camera frame period, ms; 0 = no camera frames.
    #[arg(long, default_value_t = 100)]
    pub camera_period_ms: u64,
    /// Camera frame width, pixels.
    #[arg(long, default_value_t = 320)]
    pub width: u32,
    /// Camera frame height, pixels.
    #[arg(long, default_value_t = 240)]
    pub height: u32,
    /// Sound level period, ms; 0 = no sound samples.
    #[arg(long, default_value_t = 100)]
    pub sound_period_ms: u64,
    /// `source_id` stamped into every sample header.
    #[arg(long, default_value_t = 0)]
    pub source_id: u32,
    /// The box state file: restored at start if present (a restarted world
    /// resumes the box as it was), rewritten after every applied action.
    #[arg(long, value_name = "FILE")]
    pub state: Option<PathBuf>,
}

/// Why the world could not start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// The box file.
    #[error(transparent)]
    Box(#[from] BoxLoadError),
    /// The prefix, the node, a port or the WaitSet.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The UDP socket for the Vicon stream.
    #[error("cannot open a UDP socket to send the Vicon stream: {0}")]
    Udp(std::io::Error),
    /// A bad frame size.
    #[error("camera frame size {width}×{height} is invalid: both must be at least 8")]
    FrameSize {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
}
sge_ipc::setup_error_conversions!(WorldError);

/// What the world did, returned when it stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WorldReport {
    /// Actions, rejections, failures.
    pub counters: WorldCounters,
    /// Vicon datagrams sent.
    pub vicon_packets: u64,
    /// Vicon datagrams that could not be sent.
    pub vicon_send_errors: u64,
    /// Camera frames published.
    pub frames: u64,
    /// Sound samples published.
    pub sound_samples: u64,
    /// Publish failures (any topic).
    pub publish_errors: u64,
    /// Box state saves that failed (`--state`).
    pub state_save_errors: u64,
}

/// The world process: node, ports, socket and simulation, ready to run.
pub struct WorldService {
    node: sge_ipc::IpcNode,
    world: World,
    actuation: Subscriber<sge_types::MotorCommand>,
    done: Publisher<MotorStatus>,
    sound: Publisher<SoundLevel>,
    camera: Option<(FramePublisher, BoxScene)>,
    udp: Option<(UdpSocket, SocketAddr)>,
    args: WorldArgs,
}

impl WorldService {
    /// Loads the box, creates the node `sge-world` and every port.
    ///
    /// # Errors
    /// [`WorldError`] naming what failed.
    pub fn new(args: &WorldArgs) -> Result<Self, WorldError> {
        let spec = match &args.box_file {
            Some(path) => BoxSpec::load(path)?,
            None => BoxSpec::paper(),
        };
        let (prefix, node) = sge_ipc::open_node("sge-world", args.prefix.as_deref())?;
        let mut world = World::new(spec, args.noise_mm, args.seed);
        if let Some(path) = &args.state {
            restore_state(&mut world, path);
        }
        if world.bodies().len() > sge_hal::vicon::MAX_OBJECTS {
            tracing::warn!(
                bodies = world.bodies().len(),
                max = sge_hal::vicon::MAX_OBJECTS,
                "more moving parts than a Vicon packet holds; the rest are not tracked"
            );
        }
        let actuation = Subscriber::create(&node, &topic::SIM_ACTUATION)?;
        let done = Publisher::create(&node, &topic::SIM_ACTUATION_DONE, args.source_id)?;
        let sound = Publisher::create(&node, &topic::SIM_SOUND, args.source_id)?;
        let camera = if args.camera_period_ms > 0 {
            if args.width < 8 || args.height < 8 {
                return Err(WorldError::FrameSize {
                    width: args.width,
                    height: args.height,
                });
            }
            let scene = BoxScene::for_size(args.width, args.height);
            let p = FramePublisher::create(
                &node,
                &topic::SIM_CAMERA_RAW,
                scene.frame_len(),
                args.source_id,
            )?;
            Some((p, scene))
        } else {
            None
        };
        let udp = if args.vicon_period_ms > 0 {
            let bind: SocketAddr = if args.vicon_addr.is_ipv4() {
                SocketAddr::from(([0, 0, 0, 0], 0))
            } else {
                SocketAddr::from(([0u16; 8], 0))
            };
            let s = UdpSocket::bind(bind).map_err(WorldError::Udp)?;
            Some((s, args.vicon_addr))
        } else {
            None
        };
        tracing::info!(
            box_name = world.puzzle().spec().name(),
            bodies = ?world.bodies().iter().map(|b| b.name.as_str()).collect::<Vec<_>>(),
            vicon_addr = %args.vicon_addr,
            prefix = %prefix,
            "world ready"
        );
        Ok(Self {
            node,
            world,
            actuation,
            done,
            sound,
            camera,
            udp,
            args: args.clone(),
        })
    }

    /// The simulation (for inspection before running).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Runs until SIGINT/SIGTERM (iceoryx2's termination request) or
    /// `stop` is requested; returns what was done.
    ///
    /// # Errors
    /// [`WorldError::Setup`] if the WaitSet fails.
    pub fn run(self, stop: &Stop) -> Result<WorldReport, WorldError> {
        let WorldService {
            node: _node,
            mut world,
            actuation,
            mut done,
            mut sound,
            mut camera,
            udp,
            args,
        } = self;
        let ms = 1_000_000u64;
        let vicon_period = args.vicon_period_ms * ms;
        let camera_period = args.camera_period_ms * ms;
        let sound_period = args.sound_period_ms * ms;
        let start = sge_ipc::now_ns();
        let (mut next_vicon, mut next_camera, mut next_sound) = (start, start, start);
        let mut report = WorldReport::default();
        let mut frame_number: u32 = 1;
        let mut camera_frame: u64 = 0;
        let mut datagram = [0u8; MAX_DATAGRAM];
        let mut last_send_error_log = 0u64;
        // Woken by a command or at the next emission; never asleep so long
        // that `stop` goes unchecked.
        WaitLoop::new()
            .listener(actuation.listener())
            .timeout(Duration::from_nanos(100 * ms))
            .step_first()
            .run(stop, |wake| {
                drain_commands(&actuation, &mut world, &mut done, &mut report);
                let now = sge_ipc::now_ns();
                if let Some(s) = world.poll(now) {
                    publish_status(&mut done, s, now, &mut report);
                    if let Some(path) = &args.state {
                        save_state(&world, path, &mut report);
                    }
                }
                if let Some((socket, addr)) = &udp {
                    if now >= next_vicon {
                        let packet = world.vicon_packet(frame_number);
                        frame_number = frame_number.wrapping_add(1);
                        let n = encode_into(&packet, &mut datagram).unwrap_or(0);
                        match socket.send_to(&datagram[..n], addr) {
                            Ok(_) => report.vicon_packets += 1,
                            Err(e) => {
                                report.vicon_send_errors += 1;
                                if now.saturating_sub(last_send_error_log) >= 1_000_000_000 {
                                    last_send_error_log = now;
                                    tracing::warn!(error = %e, %addr, errors = report.vicon_send_errors, "cannot send Vicon datagram");
                                }
                            }
                        }
                        next_vicon = next_after(next_vicon, vicon_period, now);
                    }
                }
                if let Some((publisher, scene)) = &mut camera {
                    if now >= next_camera {
                        match publish_frame(publisher, scene, &world, camera_frame, now) {
                            Ok(()) => {
                                report.frames += 1;
                                camera_frame += 1;
                            }
                            Err(e) => {
                                report.publish_errors += 1;
                                tracing::warn!(error = %e, "cannot publish a camera frame");
                            }
                        }
                        next_camera = next_after(next_camera, camera_period, now);
                    }
                }
                if sound_period > 0 && now >= next_sound {
                    let level = SoundLevel::new(world.sound_db(), world.playing(), now);
                    match sound.send_copy(level, now) {
                        Ok(_) => report.sound_samples += 1,
                        Err(e) => {
                            report.publish_errors += 1;
                            tracing::warn!(error = %e, "cannot publish the sound level");
                        }
                    }
                    next_sound = next_after(next_sound, sound_period, now);
                }
                // Sleep until the next emission or a command.
                let mut next = u64::MAX;
                if udp.is_some() {
                    next = next.min(next_vicon);
                }
                if camera.is_some() {
                    next = next.min(next_camera);
                }
                if sound_period > 0 {
                    next = next.min(next_sound);
                }
                if let Some(due) = world.due_ns() {
                    next = next.min(due);
                }
                wake.sleep_at_most(Duration::from_nanos(
                    next.saturating_sub(sge_ipc::now_ns()),
                ));
            })?;
        report.counters = world.counters();
        tracing::info!(?report, "world stopped");
        Ok(report)
    }
}

fn drain_commands(
    actuation: &Subscriber<sge_types::MotorCommand>,
    world: &mut World,
    done: &mut Publisher<MotorStatus>,
    report: &mut WorldReport,
) {
    let mut outcomes = Vec::new();
    let drained = actuation.drain(|_, cmd| {
        outcomes.push(world.on_command(cmd, sge_ipc::now_ns()));
    });
    if let Err(e) = drained {
        tracing::warn!(error = ?e, "cannot receive actuation commands");
    }
    for o in outcomes {
        if let CommandOutcome::Rejected(s) = o {
            publish_status(done, s, sge_ipc::now_ns(), report);
        }
    }
}

/// Puts the box in the state saved at `path` by an earlier run of this
/// world; a missing file is the initial state, a bad one is logged (and the
/// box starts from its initial state).
fn restore_state(world: &mut World, path: &std::path::Path) {
    match std::fs::read_to_string(path) {
        Ok(text) => match world.restore_state_text(&text) {
            Ok(()) => {
                tracing::info!(path = %path.display(), state = %text.trim().replace('\n', " "), "resumed the box state")
            }
            Err(e) => {
                tracing::error!(path = %path.display(), error = %e, "box state file refused; starting from the initial state")
            }
        },
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => {
            tracing::error!(path = %path.display(), error = %e, "cannot read the box state file; starting from the initial state")
        }
    }
}

/// Writes the box state to `path` (a temporary file renamed over it).
fn save_state(world: &World, path: &std::path::Path, report: &mut WorldReport) {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let written =
        std::fs::write(&tmp, world.state_text()).and_then(|()| std::fs::rename(&tmp, path));
    if let Err(e) = written {
        report.state_save_errors += 1;
        if report.state_save_errors == 1 || report.state_save_errors.is_power_of_two() {
            tracing::warn!(path = %path.display(), error = %e, errors = report.state_save_errors, "cannot save the box state");
        }
    }
}

fn publish_status(
    done: &mut Publisher<MotorStatus>,
    s: MotorStatus,
    born: u64,
    report: &mut WorldReport,
) {
    if let Err(e) = done.send_copy(s, born) {
        report.publish_errors += 1;
        tracing::warn!(error = %e, "cannot publish actuation status");
    }
}
/// The next deadline after `prev` by `period`; if the loop fell behind by
/// more than a period, restart from `now` (no burst of catch-up emissions).
fn next_after(prev: u64, period: u64, now: u64) -> u64 {
    let next = prev.saturating_add(period.max(1));
    if next + period < now {
        now + period
    } else {
        next
    }
}

/// Why a frame could not be published.
#[derive(Debug, thiserror::Error)]
pub enum FramePublishError {
    /// No loan (the one loan is out, or memory is exhausted).
    #[error("cannot loan a frame: {0:?}")]
    Loan(iceoryx2::port::LoanError),
    /// Rendering failed.
    #[error(transparent)]
    Render(#[from] sge_hal::camera::RenderError),
    /// Sending failed.
    #[error(transparent)]
    Publish(#[from] sge_ipc::PublishError),
}

/// Renders one frame of `scene` with the world's LED directly into a slice
/// loaned from `publisher` and sends it: the pixels are written once, in
/// shared memory (the loan is zero-filled first because the hal renderer
/// writes into an initialised `&mut [u8]`; no copy of the frame is made).
///
/// # Errors
/// [`FramePublishError`].
pub fn publish_frame(
    publisher: &mut FramePublisher,
    scene: &BoxScene,
    world: &World,
    frame_number: u64,
    born_at_ns: u64,
) -> Result<(), FramePublishError> {
    let info = FrameInfo::rgb3(scene.width, scene.height, frame_number);
    let loan = publisher
        .loan(info.len())
        .map_err(FramePublishError::Loan)?;
    let mut sample = loan.write_from_fn(|_| 0u8);
    sge_hal::camera::render_scene(scene, world.light(), sample.payload_mut())?;
    publisher.send(sample, info, born_at_ns)?;
    Ok(())
}
