//! `Core::step` makes no heap allocation of its own in steady state
//! (docs/runtime.md, "The core's step"): with one sample of each sensor (a
//! mocap frame, camera detections, a sound level) per step, after a warm-up,
//! a counting global allocator sees 0 allocations on the stepping thread in
//! every step that publishes nothing, and exactly one per sample in a step
//! that publishes (the heartbeat every 100 ms, a command, an event): that
//! one is iceoryx2 0.10's, whose `Publisher::loan_uninit` boxes the loan's
//! shared state in an `Rc` (`ChunkMutSharedState::new`); there is no other
//! way to send a sample.
//!
//! The counter is thread-local: other threads of the test binary (the test
//! harness, other tests) cannot add to it, and only the calls between
//! `start()` and `stop()` on this thread count. The time is the step's
//! argument, so the test runs simulated seconds in a few milliseconds.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use sge_core::{Core, CoreOptions, Inputs};
use sge_ipc::{topic, Publisher, TestPrefix};
use sge_types::{CameraDetections, Detection, FixedStr, MocapFrame, RigidBody, SoundLevel};

/// Counts allocations (alloc, alloc_zeroed, realloc) of the thread that
/// armed it; frees are not counted.
struct CountingAlloc;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    // `try_with`: the slots may be gone while the thread exits.
    let armed = ARMED.try_with(Cell::get).unwrap_or(false);
    if armed {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
    }
}

// SAFETY: every call is forwarded to `System` unchanged; counting touches
// only const-initialised thread-locals (no allocation, no reentrancy).
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: the caller's contract is `System.alloc`'s.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: the caller's contract is `System.alloc_zeroed`'s.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: the caller's contract is `System.realloc`'s.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract is `System.dealloc`'s.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// Allocations made by this thread while `f` runs.
fn allocations_in(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    f();
    ARMED.with(|a| a.set(false));
    COUNT.with(Cell::get)
}

fn body(name: &str, t: [f64; 3], rx: f64) -> RigidBody {
    RigidBody::new(
        FixedStr::new(name).expect("name"),
        t,
        [0.0, 0.0, 0.0, 1.0],
        [rx, 0.0, 0.0],
    )
}

/// The paper box at rest as the Vicon sees it.
fn mocap(n: u32) -> MocapFrame {
    let mut f = MocapFrame::new(n);
    for rb in [
        body("button", [-200.0, 0.0, 30.0], 0.0),
        body("switch", [-70.0, 0.0, 30.0], 0.0),
        body("slider", [30.0, 0.0, 30.0], 0.0),
        body("lid", [0.0, 150.0, 100.0], 0.0),
    ] {
        f.try_push(rb).expect("capacity");
    }
    f
}

fn detections(n: u64) -> CameraDetections {
    let mut d = CameraDetections::new(n);
    d.try_push(Detection {
        label: FixedStr::new("led").expect("label"),
        class_value: FixedStr::new("white").expect("colour"),
        confidence: 0.9,
        ..Detection::EMPTY
    })
    .expect("capacity");
    d
}

struct Sensors {
    mocap: Publisher<MocapFrame>,
    dets: Publisher<CameraDetections>,
    sound: Publisher<SoundLevel>,
    n: u32,
}

impl Sensors {
    /// One sample of each sensor, born at `now`.
    fn publish(&mut self, now: u64) {
        self.n += 1;
        let n = self.n;
        self.mocap
            .send_with(now, |f| *f = mocap(n))
            .expect("mocap sent");
        self.dets
            .send_copy(detections(u64::from(n)), now)
            .expect("detections sent");
        self.sound
            .send_copy(SoundLevel::new(-90.0, false, now), now)
            .expect("sound sent");
    }
}

/// Samples the core published so far (each is one loan).
fn published(c: &sge_core::CoreCounters) -> u64 {
    c.heartbeats
        + c.belief_states
        + c.events
        + c.cues
        + c.schedule.commands_sent
        + c.trace_steps
        + c.trace_tasks
}

/// What the steady-state steps did.
#[derive(Debug, Default)]
struct Window {
    /// Allocations in steps that published nothing.
    quiet_allocs: u64,
    /// Steps that published nothing.
    quiet_steps: u64,
    /// Allocations minus samples published, over the publishing steps.
    excess_allocs: i64,
    /// Samples published.
    samples: u64,
    perceptions: u64,
    frames: u64,
}

fn steady_state(polling: bool, trace: bool) -> Window {
    let t = TestPrefix::new();
    let node = sge_ipc::node("sge-core-alloc-test", t.config()).expect("node");
    let inputs = if polling {
        Inputs::create_polling(&node)
    } else {
        Inputs::create(&node)
    }
    .expect("inputs");
    let mut sensors = Sensors {
        mocap: Publisher::create(&node, &topic::MOCAP_FRAME, 1).expect("mocap"),
        dets: Publisher::create(&node, &topic::CAMERA_DETECTIONS, 2).expect("dets"),
        sound: Publisher::create(&node, &topic::SIM_SOUND, 3).expect("sound"),
        n: 0,
    };
    // No checkpoint: saving one is file I/O, not the step's hot path. The
    // trace (a record per step, for `sge replay --learner`) is iceoryx2's
    // one allocation per sample on every step: checked apart, below.
    let mut opts = CoreOptions::paper_box().expect("box");
    opts.trace = trace;
    let mut core = Core::new(&node, opts).expect("core");
    let period = 10_000_000; // 100 Hz of simulated time
    let mut now = sge_ipc::now_ns();
    // Warm-up: 5 simulated seconds (beliefs created, states interned, the
    // buffers at their working size, several belief timeouts passed).
    for _ in 0..500 {
        now += period;
        sensors.publish(now);
        core.step(&inputs, now);
    }
    let before = *core.counters();
    let mut w = Window::default();
    // Steady state: 3 more simulated seconds (3 belief timeouts).
    for _ in 0..300 {
        now += period;
        sensors.publish(now);
        let sent_before = published(core.counters());
        let allocs = allocations_in(|| core.step(&inputs, now));
        let sent = published(core.counters()) - sent_before;
        if sent == 0 {
            w.quiet_steps += 1;
            w.quiet_allocs += allocs;
        } else {
            w.excess_allocs += allocs as i64 - sent as i64;
        }
        w.samples += sent;
    }
    let after = *core.counters();
    w.perceptions = after.schedule.perceptions - before.schedule.perceptions;
    w.frames = after.schedule.mocap_frames - before.schedule.mocap_frames;
    w
}

fn check(w: &Window) {
    assert_eq!(w.frames, 300, "every step saw its mocap frame: {w:?}");
    assert_eq!(w.perceptions, 300, "every step perceived: {w:?}");
    // The heartbeat alone is 30 samples in 3 s: both kinds of step occur.
    assert!(w.samples >= 30 && w.quiet_steps >= 200, "{w:?}");
    assert_eq!(
        w.quiet_allocs, 0,
        "allocations in steps that publish nothing: {w:?}"
    );
    assert_eq!(
        w.excess_allocs, 0,
        "allocations beyond iceoryx2's one per sample: {w:?}"
    );
}

#[test]
fn the_counter_sees_an_allocation() {
    // The allocator counts on this thread: a test that cannot fail is no test.
    let n = allocations_in(|| drop(std::hint::black_box(vec![1u8; 64])));
    assert_eq!(n, 1);
    let other = std::thread::spawn(|| allocations_in(|| {}))
        .join()
        .expect("thread");
    assert_eq!(other, 0);
}

#[test]
fn a_step_with_one_sample_of_each_sensor_allocates_nothing_when_waiting() {
    check(&steady_state(false, false));
}

#[test]
fn a_step_with_one_sample_of_each_sensor_allocates_nothing_when_polling() {
    check(&steady_state(true, false));
}

#[test]
fn with_the_trace_every_step_publishes_and_allocates_only_iceoryx2s_one_per_sample() {
    let w = steady_state(false, true);
    assert_eq!(
        w.quiet_steps, 0,
        "the trace publishes a record every step: {w:?}"
    );
    assert!(w.samples >= 300, "{w:?}");
    assert_eq!(
        w.excess_allocs, 0,
        "allocations beyond iceoryx2's one per sample: {w:?}"
    );
}
