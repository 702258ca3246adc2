//! world → Vicon UDP (a real socket on an ephemeral loopback port) → vicon →
//! `sge/mocap/frame`, plus actuation, sound and the raw camera topic, all in
//! one process with a private iceoryx2 prefix.

use std::net::SocketAddr;
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use clap::Parser;
use sge_hal::vicon::ViconStats;
use sge_ipc::{topic, FrameSubscriber, Publisher, Stop, Subscriber, TestPrefix};
use sge_types::{
    FixedStr, MocapFrame, MotorCommand, MotorState, MotorStatus, RejectReason, SoundLevel,
};
use sge_vicon::{ViconArgs, ViconService};
use sge_world::{WorldArgs, WorldReport, WorldService};

fn wait_until(timeout: Duration, mut f: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    false
}

fn body<'a>(frame: &'a MocapFrame, name: &str) -> &'a sge_types::RigidBody {
    frame
        .bodies()
        .iter()
        .find(|b| b.name == name)
        .unwrap_or_else(|| panic!("no body {name} in {frame:?}"))
}

fn command(seq: u64, action: &str) -> MotorCommand {
    MotorCommand {
        command_seq: seq,
        duration_ns: 30_000_000,
        action: FixedStr::new(action).unwrap(),
        ..MotorCommand::EMPTY
    }
}

/// Starts vicon on an ephemeral loopback port in a thread; the thread and the port's address.
fn spawn_vicon(stop: &Stop, prefix: &str) -> (JoinHandle<ViconStats>, SocketAddr) {
    // vicon on an ephemeral port; its thread reports the port back.
    let (addr_tx, addr_rx) = mpsc::channel::<SocketAddr>();
    let (s, p) = (stop.clone(), prefix.to_string());
    let vicon = std::thread::spawn(move || {
        let args = ViconArgs::parse_from(["sge-vicon", "--prefix", &p, "--bind", "127.0.0.1:0"]);
        let service = ViconService::new(&args).unwrap();
        addr_tx.send(service.local_addr().unwrap()).unwrap();
        service.run(&s).unwrap()
    });
    let addr = addr_rx.recv_timeout(Duration::from_secs(10)).unwrap();
    (vicon, addr)
}

/// Starts the world in a thread, sending Vicon UDP to `addr`, with a small camera and fast sound.
fn spawn_world(stop: &Stop, prefix: &str, addr: SocketAddr) -> JoinHandle<WorldReport> {
    let (s, p) = (stop.clone(), prefix.to_string());
    std::thread::spawn(move || {
        let args = WorldArgs::parse_from([
            "sge-world",
            "--prefix",
            &p,
            "--vicon-addr",
            &addr.to_string(),
            "--camera-period-ms",
            "20",
            "--width",
            "64",
            "--height",
            "48",
            "--sound-period-ms",
            "20",
        ]);
        WorldService::new(&args).unwrap().run(&s).unwrap()
    })
}

/// Drains `mocap` into `f` (checking each header's times); whether a frame was ever seen.
fn latest(mocap: &Subscriber<MocapFrame>, f: &mut Option<MocapFrame>) -> bool {
    let _ = mocap.drain(|h, m| {
        assert!(h.born_at_ns > 0 && h.published_at_ns >= h.born_at_ns);
        *f = Some(*m);
    });
    f.is_some()
}

/// Checks the first mocap frame: the box's bodies in their initial state.
fn check_initial_frame(mocap: &Subscriber<MocapFrame>) {
    let mut frame = None;
    assert!(
        wait_until(Duration::from_secs(10), || latest(mocap, &mut frame)),
        "no mocap frame"
    );
    let f = frame.unwrap();
    let names: Vec<&str> = f.bodies().iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["button", "lid", "slider", "switch"]);
    // Initial state: switch and slider right (+30 mm), lid closed.
    assert_eq!(body(&f, "button").translation_mm, [-200.0, 0.0, 30.0]);
    assert_eq!(body(&f, "switch").translation_mm, [-70.0, 0.0, 30.0]);
    assert_eq!(body(&f, "slider").translation_mm, [30.0, 0.0, 30.0]);
    assert_eq!(body(&f, "lid").euler_xyz_rad, [0.0; 3]);
    assert_eq!(body(&f, "lid").rotation_quat, [0.0, 0.0, 0.0, 1.0]);
}

/// Sends Slider-Left then Switch-Left and checks the lid opens; the statuses seen.
fn check_lid_opens(
    actuation: &mut Publisher<MotorCommand>,
    done: &Subscriber<MotorStatus>,
    mocap: &Subscriber<MocapFrame>,
) -> Vec<MotorStatus> {
    // Slider-Left then Switch-Left on white: the lid opens (R10.2).
    let mut statuses: Vec<MotorStatus> = Vec::new();
    for (seq, action) in [(1, "Slider-Left"), (2, "Switch-Left")] {
        actuation.send_copy(command(seq, action), 1).unwrap();
        assert!(
            wait_until(Duration::from_secs(10), || {
                let _ = done.drain(|_, s| statuses.push(*s));
                statuses.iter().any(|s| s.command_seq == seq)
            }),
            "no status for {action}"
        );
    }
    for s in &statuses {
        assert_eq!(s.state(), Ok(MotorState::Completed));
        assert!(s.finished_at_ns >= s.started_at_ns + 30_000_000);
    }
    let mut frame = None;
    assert!(wait_until(Duration::from_secs(10), || {
        frame = None;
        latest(mocap, &mut frame) && frame.is_some_and(|f| body(&f, "lid").euler_xyz_rad[0] == 1.2)
    }));
    let f = frame.unwrap();
    assert_eq!(body(&f, "slider").translation_mm, [-30.0, 0.0, 30.0]);
    assert_eq!(body(&f, "switch").translation_mm, [-130.0, 0.0, 30.0]);
    let q = body(&f, "lid").rotation_quat;
    assert!((q[0] - 0.6f64.sin()).abs() < 1e-12 && (q[3] - 0.6f64.cos()).abs() < 1e-12);
    statuses
}

/// Sends an unknown action and checks it is rejected at once.
fn check_unknown_action_rejected(
    actuation: &mut Publisher<MotorCommand>,
    done: &Subscriber<MotorStatus>,
    statuses: &mut Vec<MotorStatus>,
) {
    // Unknown action: rejected at once.
    actuation.send_copy(command(3, "Dance"), 1).unwrap();
    assert!(wait_until(Duration::from_secs(10), || {
        let _ = done.drain(|_, s| statuses.push(*s));
        statuses.iter().any(|s| s.command_seq == 3)
    }));
    let rejected = statuses.iter().find(|s| s.command_seq == 3).unwrap();
    assert_eq!(rejected.state(), Ok(MotorState::Rejected));
    assert_eq!(rejected.reject_reason(), Ok(RejectReason::UnknownAction));
}

/// Checks that the sound is silent and that raw camera frames arrive with their header.
fn check_sound_and_raw_camera(sound: &Subscriber<SoundLevel>, raw: &FrameSubscriber) {
    // Sound is silent; raw camera frames arrive with their header.
    let mut levels = Vec::new();
    assert!(wait_until(Duration::from_secs(10), || {
        let _ = sound.drain(|_, l| levels.push(*l));
        !levels.is_empty()
    }));
    assert!(levels
        .iter()
        .all(|l| !l.is_playing() && l.level_db == -90.0));
    let mut got_frame = false;
    assert!(wait_until(Duration::from_secs(10), || {
        if let Ok(Some(f)) = raw.receive() {
            assert_eq!((f.user_header().width, f.user_header().height), (64, 48));
            assert_eq!(f.payload().len(), 64 * 48 * 3);
            got_frame = true;
        }
        got_frame
    }));
}

#[test]
fn world_drives_vicon_over_udp_and_answers_actuation() {
    let t = TestPrefix::new();
    let prefix = t.prefix().as_str().to_string();
    let stop = Stop::new();
    let (vicon, addr) = spawn_vicon(&stop, &prefix);
    let world = spawn_world(&stop, &prefix, addr);

    let node = sge_ipc::node("sge-world-test", t.config()).unwrap();
    let mocap = Subscriber::create(&node, &topic::MOCAP_FRAME).unwrap();
    let done = Subscriber::create(&node, &topic::SIM_ACTUATION_DONE).unwrap();
    let sound = Subscriber::create(&node, &topic::SIM_SOUND).unwrap();
    let raw = FrameSubscriber::create(&node, &topic::SIM_CAMERA_RAW).unwrap();
    let mut actuation = Publisher::create(&node, &topic::SIM_ACTUATION, 9).unwrap();

    check_initial_frame(&mocap);
    let mut statuses = check_lid_opens(&mut actuation, &done, &mocap);
    check_unknown_action_rejected(&mut actuation, &done, &mut statuses);
    check_sound_and_raw_camera(&sound, &raw);

    // Garbage datagrams are counted by kind, not fatal.
    let tx = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    tx.send_to(&[1, 2, 3], addr).unwrap();
    tx.send_to(&[0, 0, 0, 0, 1, 9, 72, 0], addr).unwrap();
    std::thread::sleep(Duration::from_millis(200));

    stop.request();
    let stats = vicon.join().unwrap();
    let report = world.join().unwrap();
    assert_eq!(report.counters.actions, 2);
    assert_eq!(report.counters.rejected, 1);
    assert!(report.vicon_packets > 10 && report.frames > 0 && report.sound_samples > 0);
    assert_eq!(stats.errors.get("truncated"), Some(1));
    assert_eq!(stats.errors.get("unknown_item_id"), Some(1));
    assert!(stats.accepted > 10, "{stats:?}");
}
