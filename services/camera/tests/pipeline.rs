//! The camera data path in one process: the simulated world renders frames
//! into `sge/sim/camera_raw`, the camera pipeline forwards them on
//! `sge/camera/frame` with LED detections, a second node subscribes.
//!
//! **Zero-copy argument.** A frame is written twice between the renderer
//! and the consumer: once by the renderer into a slice loaned from the raw
//! topic, once by the camera's capture copy into a slice loaned from
//! `sge/camera/frame` (a real camera's DMA into a driver buffer plays this
//! role). From there on nothing is copied: the subscriber's payload *is* the
//! loaned slice. The tests prove it three ways:
//!
//! 1. the pointer a subscriber reads lies in a mapping of a file in
//!    `/dev/shm` named with the test's iceoryx2 prefix — shared memory, not
//!    the heap or a stack;
//! 2. the loaned slice a publisher writes and the slice the subscriber reads
//!    are at the same offset of the same shared-memory file (the same
//!    physical page), and a marker written into the loan before `send` is
//!    what the subscriber reads;
//! 3. a counting global allocator sees no allocation of payload size on the
//!    path (render → loan → capture copy → detect → send → receive).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use clap::Parser;
use sge_camera::{open_raw_subscriber, CameraArgs, CameraPipeline};
use sge_hal::camera::{BoxScene, LedColour};
use sge_hal::puzzle_box::BoxSpec;
use sge_ipc::frame::FrameInfo;
use sge_ipc::{topic, FramePublisher, FrameSubscriber, Subscriber, TestPrefix};
use sge_types::{FixedStr, MotorCommand};
use sge_world::sim::World;

// ------------------------------------------------------ counting allocator

struct Counting;

thread_local! {
    static TRACK: Cell<bool> = const { Cell::new(false) };
}
static LARGEST: AtomicUsize = AtomicUsize::new(0);
static COUNT: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call forwards to `System` with the caller's arguments
// unchanged, so `System` upholds the `GlobalAlloc` contract.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if TRACK.with(|t| t.get()) {
            COUNT.fetch_add(1, Ordering::Relaxed);
            LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged from our caller, who upholds the contract.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged from our caller, who upholds the contract.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if TRACK.with(|t| t.get()) {
            COUNT.fetch_add(1, Ordering::Relaxed);
            LARGEST.fetch_max(new_size, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged from our caller, who upholds the contract.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Runs `f` with allocation tracking on this thread; returns (count, largest).
fn tracked<R>(f: impl FnOnce() -> R) -> (R, usize, usize) {
    COUNT.store(0, Ordering::Relaxed);
    LARGEST.store(0, Ordering::Relaxed);
    TRACK.with(|t| t.set(true));
    let r = f();
    TRACK.with(|t| t.set(false));
    (
        r,
        COUNT.load(Ordering::Relaxed),
        LARGEST.load(Ordering::Relaxed),
    )
}

// ----------------------------------------------------------- /proc/self/maps

/// The file and the offset in it that `ptr` maps to, if it is a file mapping.
fn mapped_file(ptr: *const u8) -> Option<(String, u64)> {
    let addr = ptr as u64;
    let maps = std::fs::read_to_string("/proc/self/maps").ok()?;
    for line in maps.lines() {
        let mut parts = line.split_whitespace();
        let range = parts.next()?;
        let _perms = parts.next()?;
        let offset = u64::from_str_radix(parts.next()?, 16).ok()?;
        let _dev = parts.next()?;
        let _inode = parts.next()?;
        let path = parts.collect::<Vec<_>>().join(" ");
        let (a, b) = range.split_once('-')?;
        let (a, b) = (
            u64::from_str_radix(a, 16).ok()?,
            u64::from_str_radix(b, 16).ok()?,
        );
        if addr >= a && addr < b {
            return Some((path, offset + (addr - a)));
        }
    }
    None
}

// ------------------------------------------------------------------ helpers

struct Rig {
    prefix: String,
    source: FramePublisher,
    raw: FrameSubscriber,
    pipeline: CameraPipeline,
    sink: FrameSubscriber,
    detections: Subscriber<sge_types::CameraDetections>,
    _nodes: Vec<sge_ipc::IpcNode>,
    // Last: its files are removed after the ports and nodes are dropped.
    _t: TestPrefix,
}

fn rig(extra: &[&str]) -> Rig {
    let t = TestPrefix::new();
    let prefix = t.prefix().as_str().to_string();
    let world_node = sge_ipc::node("sge-world", t.config()).unwrap();
    let camera_node = sge_ipc::node("sge-camera", t.config()).unwrap();
    let sink_node = sge_ipc::node("sge-camera-sink", t.config()).unwrap();
    let mut argv = vec!["sge-camera", "--prefix", &prefix];
    argv.extend_from_slice(extra);
    let args = CameraArgs::parse_from(argv);
    let source =
        FramePublisher::create(&world_node, &topic::SIM_CAMERA_RAW, 320 * 240 * 3, 5).unwrap();
    let raw = open_raw_subscriber(&camera_node).unwrap();
    let pipeline = CameraPipeline::new(&camera_node, &args).unwrap();
    let sink = FrameSubscriber::create(&sink_node, &topic::CAMERA_FRAME).unwrap();
    let detections = Subscriber::create(&sink_node, &topic::CAMERA_DETECTIONS).unwrap();
    Rig {
        prefix,
        source,
        raw,
        pipeline,
        sink,
        detections,
        _nodes: vec![world_node, camera_node, sink_node],
        _t: t,
    }
}

fn press(world: &mut World, seq: u64) {
    let cmd = MotorCommand {
        command_seq: seq,
        action: FixedStr::new("Button-Press").unwrap(),
        ..MotorCommand::EMPTY
    };
    world.on_command(&cmd, 0);
    world.poll(0).unwrap();
}

// -------------------------------------------------------------------- tests

#[test]
fn every_led_colour_arrives_as_frame_and_detection() {
    let mut r = rig(&[]);
    let scene = BoxScene::for_size(320, 240);
    let mut world = World::new(BoxSpec::paper(), 0.0, 0);
    // white, red, yellow, green, blue: the button cycles the LED.
    for (i, colour) in LedColour::ALL.into_iter().enumerate() {
        assert_eq!(world.light(), Some(colour));
        sge_world::publish_frame(&mut r.source, &scene, &world, i as u64, 1000 + i as u64).unwrap();
        assert_eq!(r.pipeline.process_pending(&r.raw), 1);
        let frame = r
            .sink
            .receive()
            .unwrap()
            .expect("a frame on sge/camera/frame");
        let h = *frame.user_header();
        assert_eq!((h.width, h.height, h.stride), (320, 240, 960));
        assert_eq!(h.frame_number, i as u64);
        assert_eq!(
            h.header.born_at_ns,
            1000 + i as u64,
            "born_at is the capture time"
        );
        let mut expected = vec![0u8; scene.frame_len()];
        sge_hal::camera::render_scene(&scene, Some(colour), &mut expected).unwrap();
        assert!(frame.payload() == expected.as_slice(), "pixels differ");
        drop(frame);
        let mut got = Vec::new();
        r.detections
            .drain(|h, d| {
                assert_eq!(h.born_at_ns, 1000 + i as u64);
                got.push(*d)
            })
            .unwrap();
        assert_eq!(got.len(), 1);
        let d = &got[0];
        assert_eq!(d.frame_number, i as u64);
        assert_eq!(d.detections().len(), 1);
        assert_eq!(d.detections()[0].label, "led");
        assert_eq!(d.detections()[0].class_value, colour.name());
        assert!(d.detections()[0].confidence > 0.7);
        assert!(!d.detections()[0].has_position());
        press(&mut world, i as u64);
    }
    let c = r.pipeline.counters();
    assert_eq!((c.received, c.forwarded, c.leds_found), (5, 5, 5));
    assert_eq!(c.malformed + c.oversized + c.ipc_errors, 0);
}

#[test]
fn bad_frames_are_counted_and_not_forwarded() {
    let mut r = rig(&["--max-frame-bytes", "100000"]);
    // Not RGB3.
    let info = FrameInfo {
        pixel_format: 0x5659_5559,
        ..FrameInfo::rgb3(32, 24, 1)
    };
    let s = r.source.loan(info.len()).unwrap().write_from_fn(|_| 0);
    r.source.send(s, info, 1).unwrap();
    assert_eq!(r.pipeline.process_pending(&r.raw), 0);
    // Header longer than the payload.
    let info = FrameInfo::rgb3(32, 24, 2);
    let s = r.source.loan(100).unwrap().write_from_fn(|_| 0);
    r.source.send(s, info, 1).unwrap();
    assert_eq!(r.pipeline.process_pending(&r.raw), 0);
    // Oversized: 320×240×3 > 100000.
    let info = FrameInfo::rgb3(320, 240, 3);
    let s = r.source.loan(info.len()).unwrap().write_from_fn(|_| 0);
    r.source.send(s, info, 1).unwrap();
    assert_eq!(r.pipeline.process_pending(&r.raw), 0);
    let c = r.pipeline.counters();
    assert_eq!(
        (c.received, c.malformed, c.oversized, c.forwarded),
        (3, 2, 1, 0)
    );
    assert!(r.sink.receive().unwrap().is_none());
    // A region outside the frame is a counted detection error, the frame
    // still goes through (without detections).
    let mut r = rig(&["--led-region", "1000,1000,10,10"]);
    let info = FrameInfo::rgb3(32, 24, 4);
    let s = r.source.loan(info.len()).unwrap().write_from_fn(|_| 0);
    r.source.send(s, info, 1).unwrap();
    assert_eq!(r.pipeline.process_pending(&r.raw), 1);
    assert_eq!(r.pipeline.counters().detect_errors, 1);
    let mut n = 0;
    r.detections
        .drain(|_, d| n += d.detections().len() + 1)
        .unwrap();
    assert_eq!(n, 1, "a detections sample with no detections");
}

#[cfg(not(feature = "v4l"))]
#[test]
fn v4l_source_is_a_clear_error() {
    let args = CameraArgs::parse_from(["sge-camera", "--source", "v4l"]);
    let stop = sge_ipc::Stop::new();
    stop.request();
    let e = sge_camera::run(&args, &stop).unwrap_err();
    assert!(
        e.to_string().contains("built without the v4l feature"),
        "{e}"
    );
}

#[test]
fn subscribers_read_the_publishers_shared_memory() {
    let mut r = rig(&[]);
    let scene = BoxScene::for_size(320, 240);
    let world = World::new(BoxSpec::paper(), 0.0, 0);
    sge_world::publish_frame(&mut r.source, &scene, &world, 0, 1).unwrap();
    r.pipeline.process_pending(&r.raw);
    let frame = r.sink.receive().unwrap().unwrap();
    // (1) The received pixels are in a /dev/shm file of this test's prefix.
    let (path, _) = mapped_file(frame.payload().as_ptr()).expect("payload is in a mapping");
    assert!(
        path.starts_with("/dev/shm/") && path.contains(&r.prefix),
        "payload mapped from {path:?}, not this prefix's shared memory"
    );
    drop(frame);

    // (2) Publisher's loan and subscriber's sample: same file, same offset;
    // the marker written into the loan is what the subscriber reads.
    let t = TestPrefix::new();
    let a = sge_ipc::node("sge-zc-pub", t.config()).unwrap();
    let b = sge_ipc::node("sge-zc-sub", t.config()).unwrap();
    let info = FrameInfo::rgb3(640, 480, 7);
    let mut publisher = FramePublisher::create(&a, &topic::CAMERA_FRAME, info.len(), 1).unwrap();
    let subscriber = FrameSubscriber::create(&b, &topic::CAMERA_FRAME).unwrap();
    let mut heap_copy = vec![0u8; info.len()];
    for round in 0..3u8 {
        let mut sample = publisher.loan(info.len()).unwrap().write_from_fn(|_| 0);
        let marker = [0xA5, round, 0x5A, 0xC3];
        sample.payload_mut()[..4].copy_from_slice(&marker);
        let last = info.len() - 1;
        sample.payload_mut()[last] = round;
        let loaned_at = mapped_file(sample.payload().as_ptr()).unwrap();
        publisher.send(sample, info, 1).unwrap();
        let got = subscriber.receive().unwrap().unwrap();
        let p = got.payload().as_ptr();
        let heap = heap_copy.as_ptr();
        assert!((p as usize) < (heap as usize) || (p as usize) >= heap as usize + heap_copy.len());
        assert_eq!(
            mapped_file(p).unwrap(),
            loaned_at,
            "not the same physical page"
        );
        assert!(loaned_at.0.contains(t.prefix().as_str()));
        assert_eq!(&got.payload()[..4], &marker);
        assert_eq!(got.payload()[last], round);
        heap_copy.copy_from_slice(got.payload()); // a heap copy is elsewhere
        assert_ne!(
            mapped_file(heap_copy.as_ptr()).map(|m| m.0),
            Some(loaned_at.0)
        );
    }
}

#[test]
fn no_payload_sized_allocation_on_the_camera_path() {
    let mut r = rig(&[]);
    let scene = BoxScene::for_size(320, 240);
    let mut world = World::new(BoxSpec::paper(), 0.0, 0);
    let frame_len = scene.frame_len();
    let step = |r: &mut Rig, i: u64| {
        sge_world::publish_frame(&mut r.source, &scene, &world, i, i).unwrap();
        let n = r.pipeline.process_pending(&r.raw);
        let f = r.sink.receive().unwrap().unwrap();
        let first = f.payload()[0];
        drop(f);
        let _ = r.detections.drain(|_, _| {});
        (n, first)
    };
    // The counter sees a payload-sized allocation when there is one.
    let (v, _, largest) = tracked(|| vec![1u8; frame_len]);
    assert!(largest >= frame_len && v[0] == 1);
    // Warm-up: connections, the detector, first loans.
    for i in 0..3 {
        step(&mut r, i);
    }
    let (results, count, largest) =
        tracked(|| (3..23).map(|i| step(&mut r, i)).collect::<Vec<_>>());
    assert!(results.iter().all(|(n, _)| *n == 1));
    assert!(
        largest < frame_len / 4,
        "an allocation of {largest} bytes ({count} allocations) on the path of a {frame_len}-byte frame"
    );
    press(&mut world, 1);
}
