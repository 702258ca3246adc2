//! The clients in other languages (examples/, docs/topics.md):
//!
//! - the C header `examples/c/sge_types.h` and the Python module
//!   `examples/python/sge_types.py` are what the generator makes from
//!   `sge-types` now (`SGE_BLESS=1` rewrites them);
//! - the header compiles with gcc (its static asserts hold) and the C example
//!   decodes samples built in Rust to the values Rust put in;
//! - the Python module's layout checks pass;
//! - the Python examples, run against `sge run`, read belief state, a mocap
//!   frame and a camera frame (PNG), and a line they say reaches
//!   `sge/speech/utterance` (seen by this test's own subscriber);
//! - the same run's `--record` file, read by the Python `mcap` package
//!   (examples/python/check_recording.py): every topic a channel with a
//!   schema, the message counts within 1 % of the run summary's.
//!
//! gcc, python3 and the `iceoryx2` and `mcap` Python packages
//! (examples/python/requirements.txt) are external: without them a test
//! prints why it skips, unless `SGE_REQUIRE_CLIENTS` is set (CI sets it),
//! where it fails. Wall time: about 30 s (the `sge run` test).

mod codegen;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use sge_ipc::{IpcNode, Subscriber};
use sge_observe::decode::Wire;
use sge_tests::graph::Graph;
use sge_tests::RunFiles;
use sge_types::{
    BeliefSnapshot, BeliefState, FixedStr, Heartbeat, LearnerEvent, MocapFrame, PerceptValue,
    RigidBody, SampleHeader, Utterance,
};

fn required() -> bool {
    std::env::var_os("SGE_REQUIRE_CLIENTS").is_some()
}

/// `Ok` if `program --version` runs; otherwise skips (returns `false`) with
/// a reason, or panics under `SGE_REQUIRE_CLIENTS`.
fn have(program: &str, why: &str) -> bool {
    let ok = Command::new(program)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        let msg = format!("{program} is not installed; it is needed {why}");
        assert!(!required(), "{msg} (SGE_REQUIRE_CLIENTS is set)");
        eprintln!("skipped: {msg}");
    }
    ok
}

fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn the_committed_c_header_is_generated_from_sge_types() {
    let fresh = codegen::c_header();
    // Every topic type is in it, with its prefix.
    for t in sge_types::services::TOPICS {
        if let Some(n) = t.payload.type_name.strip_prefix("sge::") {
            assert!(fresh.contains(&format!("}} sge_{n};")), "{n} missing");
        }
    }
    assert!(!fresh.contains("_EMPTY"), "Rust initialisers left in");
    if let Err(e) = codegen::check_committed("examples/c/sge_types.h", &fresh) {
        panic!("{e}");
    }
}

#[test]
fn the_committed_python_module_is_generated_from_the_header() {
    let fresh = codegen::python_module(&codegen::c_header());
    assert!(fresh.contains("class MocapFrame(ctypes.Structure):"));
    assert!(
        fresh.contains("(\"labels\", (ctypes.c_char * 16) * 4),"),
        "{fresh}"
    );
    if let Err(e) = codegen::check_committed("examples/python/sge_types.py", &fresh) {
        panic!("{e}");
    }
}

#[test]
fn the_python_module_passes_its_layout_checks() {
    if !have("python3", "to import examples/python/sge_types.py") {
        return;
    }
    let dir = codegen::root().join("examples/python");
    let o = Command::new("python3")
        .current_dir(&dir)
        .args([
            "-c",
            "import ctypes, sge_types as t; print(ctypes.sizeof(t.BeliefState), \
             t.Utterance.text.offset, t.TOPICS['sge/camera/frame'].is_slice, \
             t.ScaffoldKind.parse(2).name, t.ScaffoldKind.parse(200))",
        ])
        .output()
        .expect("run python3");
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).trim(),
        "8464 136 True TaskLabel None"
    );
    // The check itself can fail: a module with one offset changed raises.
    let broken = std::env::temp_dir().join(format!("sge-clients-{}", std::process::id()));
    std::fs::create_dir_all(&broken).unwrap();
    let src = std::fs::read_to_string(dir.join("sge_types.py")).unwrap();
    let bad = src.replacen("\"text\": 136", "\"text\": 137", 1);
    assert_ne!(bad, src, "the Utterance.text offset is not in _LAYOUT");
    std::fs::write(broken.join("sge_types.py"), bad).unwrap();
    let o = Command::new("python3")
        .current_dir(&broken)
        .args(["-c", "import sge_types"])
        .output()
        .expect("run python3");
    let _ = std::fs::remove_dir_all(&broken);
    assert!(!o.status.success(), "a wrong offset passed: {}", text(&o));
    assert!(text(&o).contains("offset Utterance.text"), "{}", text(&o));
}

/// Builds examples/c/sge_decode.c into `dir`; `None` if gcc is missing.
fn build_c_example(dir: &Path) -> Option<PathBuf> {
    if !have("gcc", "to compile examples/c") {
        return None;
    }
    let c = codegen::root().join("examples/c");
    let exe = dir.join("sge_decode");
    let o = Command::new("gcc")
        .args([
            "-std=c11",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-O1",
            "-I",
        ])
        .arg(&c)
        .arg(c.join("sge_decode.c"))
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("run gcc");
    assert!(o.status.success(), "gcc failed: {}", text(&o));
    Some(exe)
}

fn run_decoder(exe: &Path, service: &str, input: &[u8]) -> Output {
    use std::io::Write;
    let mut child = Command::new(exe)
        .arg(service)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start sge_decode");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(input)
        .expect("write the records");
    child.wait_with_output().expect("sge_decode output")
}

fn record<T: Wire>(h: &SampleHeader, p: &T) -> Vec<u8> {
    [h.bytes(), p.bytes()].concat()
}

#[test]
fn the_c_example_decodes_samples_built_in_rust() {
    let dir = std::env::temp_dir().join(format!("sge-clients-c-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let Some(exe) = build_c_example(&dir) else {
        return;
    };
    // Mocap: two bodies, one occluded; then a frame with a count over the
    // capacity, which the decoder must flag, not trust.
    let mut frame = MocapFrame::new(1042);
    let name = |s| FixedStr::new(s).unwrap();
    frame
        .try_push(RigidBody::new(
            name("puzzle_box"),
            [250.0, -1.5, 730.25],
            [0.0, 0.0, 0.0, 1.0],
            [0.0; 3],
        ))
        .unwrap();
    let mut hand = RigidBody::new(
        name("hand"),
        [1.0, 2.0, 3.0],
        [0.0, 0.0, 0.0, 1.0],
        [0.0; 3],
    );
    hand.valid = 0;
    frame.try_push(hand).unwrap();
    let mut bad = frame;
    bad.body_count = 99;
    let mut input = record(&SampleHeader::new(7, 1, 2, 3), &frame);
    input.extend(record(&SampleHeader::new(8, 1, 2, 3), &bad));
    let o = run_decoder(&exe, "sge/mocap/frame", &input);
    let out = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 2, "{}", text(&o));
    assert_eq!(
        lines[0],
        "seq 7 frame 1042 bodies 2 puzzle_box(250.0,-1.5,730.2) hand!(1.0,2.0,3.0)"
    );
    assert!(lines[1].starts_with("seq 8 frame 1042 bodies 99 ") && lines[1].ends_with(" BAD"));
    assert_eq!(
        o.status.code(),
        Some(1),
        "a bad sample must fail: {}",
        text(&o)
    );
    assert!(text(&o).contains("2 samples, 1 bad"));

    // Belief state with one belief of two percepts, a learner event and a
    // heartbeat: the values Rust wrote.
    let mut state = BeliefState::new(0xDEAD_BEEF);
    let mut b = BeliefSnapshot::new(5);
    b.try_push(PerceptValue::new("color", "blue").unwrap())
        .unwrap();
    b.try_push(PerceptValue::new("state", "on").unwrap())
        .unwrap();
    state.try_push(b).unwrap();
    let o = run_decoder(
        &exe,
        "sge/belief/state",
        &record(&SampleHeader::new(1, 0, 0, 0), &state),
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).trim(),
        "seq 1 state 00000000deadbeef beliefs 1 [5 color=blue state=on]"
    );
    let mut ev = LearnerEvent::EMPTY;
    ev.kind = sge_types::LearnerEventKind::TaskCreated.as_u8();
    ev.behavior = sge_types::LearnerBehavior::Novelty.as_u8();
    ev.task_id = 3;
    ev.task_count = 4;
    ev.novelty = 0.5;
    ev.mastery = 0.25;
    ev.label = FixedStr::new("blue").unwrap();
    let mut unknown = ev;
    unknown.kind = 200;
    let mut input = record(&SampleHeader::new(2, 0, 0, 0), &ev);
    input.extend(record(&SampleHeader::new(3, 0, 0, 0), &unknown));
    let o = run_decoder(&exe, "sge/learner/event", &input);
    let out = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(
        lines.first().copied(),
        Some("seq 2 TaskCreated behavior Novelty task 3 tasks 4 novelty 0.500 mastery 0.250 label 'blue'"),
        "{}",
        text(&o)
    );
    assert!(
        lines[1].starts_with("seq 3 ? ") && lines[1].ends_with(" BAD"),
        "{}",
        text(&o)
    );
    let o = run_decoder(
        &exe,
        "sge/core/heartbeat",
        &record(&SampleHeader::new(9, 0, 0, 0), &Heartbeat::new(123, 77)),
    );
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).trim(),
        "seq 9 beat 77 at 123"
    );
    // A record cut short is an error, not silence.
    let o = run_decoder(&exe, "sge/core/heartbeat", &[0u8; 40]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("cut short"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Python with the iceoryx2 package of requirements.txt, or `None` (skip).
fn python_with_iceoryx2() -> Option<&'static str> {
    if !have("python3", "to run examples/python") {
        return None;
    }
    python_package("iceoryx2").then_some("python3")
}

/// Whether the Python package `name` is installed at the version
/// requirements.txt pins; `false` (skip, with the reason) if not, a panic
/// under `SGE_REQUIRE_CLIENTS`.
fn python_package(name: &str) -> bool {
    let want = std::fs::read_to_string(codegen::root().join("examples/python/requirements.txt"))
        .expect("read requirements.txt");
    let pin = format!("{name}==");
    let want = want
        .lines()
        .find_map(|l| l.trim().strip_prefix(pin.as_str()))
        .unwrap_or_else(|| panic!("requirements.txt pins {name}"))
        .to_string();
    let o = Command::new("python3")
        .args([
            "-c",
            &format!("import importlib.metadata as m; print(m.version('{name}'))"),
        ])
        .output()
        .expect("run python3");
    let got = String::from_utf8_lossy(&o.stdout).trim().to_string();
    if !o.status.success() || got != want {
        let msg = format!(
            "the Python package {name}=={want} is not installed (found {got:?}); \
             pip install -r examples/python/requirements.txt"
        );
        assert!(!required(), "{msg} (SGE_REQUIRE_CLIENTS is set)");
        eprintln!("skipped: {msg}");
        return false;
    }
    true
}

fn py(script: &str, args: &[&str]) -> Output {
    Command::new("python3")
        .current_dir(codegen::root().join("examples/python"))
        .arg(script)
        .args(args)
        .output()
        .expect("run python3")
}

fn json_lines(o: &Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON ({e}): {l}")))
        .collect()
}

/// Checks a PNG file: signature, every chunk's CRC, IHDR of `w`×`h` RGB8,
/// IDAT present, IEND last.
fn check_png(path: &Path, w: u64, h: u64) {
    let data = std::fs::read(path).expect("read the PNG");
    assert_eq!(&data[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    let crc = |bytes: &[u8]| {
        let mut c = 0xFFFF_FFFFu32;
        for &b in bytes {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 == 1 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    };
    let mut at = 8;
    let mut kinds = Vec::new();
    while at + 12 <= data.len() {
        let len = u32::from_be_bytes(data[at..at + 4].try_into().unwrap()) as usize;
        let body = &data[at + 4..at + 8 + len];
        let want = u32::from_be_bytes(data[at + 8 + len..at + 12 + len].try_into().unwrap());
        assert_eq!(crc(body), want, "CRC of chunk {}", kinds.len());
        let kind = String::from_utf8_lossy(&body[..4]).to_string();
        if kind == "IHDR" {
            let be =
                |i: usize| u64::from(u32::from_be_bytes(body[4 + i..8 + i].try_into().unwrap()));
            assert_eq!((be(0), be(4)), (w, h), "IHDR size");
            assert_eq!(&body[12..14], &[8, 2], "8-bit RGB");
        }
        kinds.push(kind);
        at += 12 + len;
    }
    assert_eq!(at, data.len(), "trailing bytes");
    assert_eq!(kinds.first().map(String::as_str), Some("IHDR"));
    assert!(kinds.iter().any(|k| k == "IDAT"));
    assert_eq!(kinds.last().map(String::as_str), Some("IEND"));
}

/// Checks that a script run before the runtime reports the graph is not up.
fn check_scripts_before_the_runtime(prefix: &str) {
    // Before the runtime: the scripts open, never create, so they report
    // that the graph is not up and leave nothing behind.
    let o = py("read_mocap.py", &["--prefix", prefix, "--timeout", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("does not exist"), "{}", text(&o));
}

/// Waits for the speech service's topic and subscribes this test to the utterances.
fn subscribe_utterances(node: &IpcNode, files: &RunFiles) -> Subscriber<Utterance> {
    // This test's own observer of the utterances, opened with the graph's QoS
    // once the speech service made the topic.
    let mut heard = None;
    let up = sge_tests::procs::wait_until(Duration::from_secs(60), || {
        heard = sge_ipc::Subscriber::create(node, &sge_ipc::topic::SPEECH_UTTERANCE).ok();
        heard.is_some()
    });
    assert!(
        up,
        "no sge/speech/utterance: {}",
        sge_tests::tail_logs(&files.run_dir, 20)
    );
    heard.unwrap()
}

/// Checks that read_belief.py reads sane belief states.
fn check_belief_states(prefix: &str) {
    // Belief state: sane values.
    let o = py(
        "read_belief.py",
        &["--prefix", prefix, "--timeout", "30", "--count", "2"],
    );
    assert!(o.status.success(), "{}", text(&o));
    let states = json_lines(&o);
    assert_eq!(states.len(), 2);
    for (i, s) in states.iter().enumerate() {
        let n = s["belief_count"].as_u64().unwrap();
        // The core's first state, sent before any observation (born at the
        // 1 ns floor), holds no belief yet; it is still in the topic's
        // history when the reader comes before the first frame (a loaded
        // machine). Any later state holds the world's objects.
        if n == 0 && i == 0 && s["header"]["born_at_ns"] == 1 {
            continue;
        }
        assert!((1..=16).contains(&n), "{s}");
        let beliefs = s["beliefs"].as_array().unwrap();
        assert_eq!(beliefs.len() as u64, n);
        assert!(
            beliefs
                .iter()
                .all(|b| !b["percepts"].as_object().unwrap().is_empty()),
            "{s}"
        );
        // The same key as `sge echo --json` (sge-observe's decoder).
        assert!(
            beliefs
                .iter()
                .all(|b| b["belief_id"].is_u64() && b.get("id").is_none()),
            "{s}"
        );
        assert_ne!(s["state_id"], 0);
        assert!(s["header"]["published_at_ns"].as_u64().unwrap() > 0);
    }
}

/// Checks read_mocap.py's tracked, named bodies, and the C example's decoding of its dump.
fn check_mocap_frames(g: &Graph, prefix: &str) {
    // A mocap frame: the simulated world's bodies, tracked, with names.
    let dump = g.path("mocap.raw");
    let o = py(
        "read_mocap.py",
        &[
            "--prefix",
            prefix,
            "--timeout",
            "30",
            "--count",
            "3",
            "--dump",
            dump.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let frames = json_lines(&o);
    assert_eq!(frames.len(), 3);
    let first = &frames[0];
    let bodies = first["bodies"].as_array().unwrap();
    assert!(!bodies.is_empty(), "{first}");
    assert!(bodies
        .iter()
        .all(|b| !b["name"].as_str().unwrap().is_empty()));
    assert!(bodies.iter().any(|b| b["valid"] == true));
    assert!(frames[2]["frame_number"].as_u64() > first["frame_number"].as_u64());
    // The same bytes through the C example: the same frame numbers.
    let cdir = g.path("c");
    std::fs::create_dir_all(&cdir).unwrap();
    if let Some(exe) = build_c_example(&cdir) {
        let raw = std::fs::read(&dump).unwrap();
        let o = run_decoder(&exe, "sge/mocap/frame", &raw);
        assert!(o.status.success(), "{}", text(&o));
        let out = String::from_utf8_lossy(&o.stdout).to_string();
        for (line, f) in out.lines().zip(&frames) {
            let want = format!("frame {} bodies {}", f["frame_number"], f["body_count"]);
            assert!(line.contains(&want), "C: {line}\nPython: {f}");
        }
        assert_eq!(out.lines().count(), 3);
    }
}

/// Checks that a line said with say.py is parsed and reaches `heard` as a task label.
fn check_said_line_is_heard(prefix: &str, heard: &Subscriber<Utterance>) {
    // A line said from Python, with notify: parsed by the speech service and
    // seen on sge/speech/utterance by this test's own subscriber.
    let said = "Look Leo, it's blue";
    let o = py("say.py", &["--prefix", prefix, "--timeout", "10", said]);
    assert!(o.status.success(), "{}", text(&o));
    let u = &json_lines(&o)[0];
    assert_eq!(u["kind"], "TaskLabel", "{u}");
    assert_eq!(u["labels"][0], "blue", "{u}");
    let mut seen = false;
    let end = std::time::Instant::now() + Duration::from_secs(10);
    while !seen && std::time::Instant::now() < end {
        let _ = heard.wait(Duration::from_millis(200));
        heard
            .drain(|_, utt| {
                if utt.text.as_str() == said {
                    seen = true;
                    assert_eq!(
                        utt.act.kind,
                        sge_types::ScaffoldKind::TaskLabel.as_u8(),
                        "{utt:?}"
                    );
                }
            })
            .expect("receive utterances");
    }
    assert!(seen, "the Python line never reached sge/speech/utterance");
}

/// Checks that camera_png.py writes one camera frame as a valid PNG of the header's size.
fn check_camera_png(g: &Graph, prefix: &str) {
    // One camera frame as a valid PNG of the header's size.
    let png = g.path("frame.png");
    let o = py(
        "camera_png.py",
        &["--prefix", prefix, "--timeout", "30", png.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", text(&o));
    let info = &json_lines(&o)[0];
    let (w, h) = (
        info["width"].as_u64().unwrap(),
        info["height"].as_u64().unwrap(),
    );
    assert!(w > 0 && h > 0, "{info}");
    check_png(&png, w, h);
}

/// Waits for 1,000 mocap frames, then stops the run with SIGINT and checks it exits cleanly.
fn stop_run_after_1000_mocap_frames(g: &mut Graph, node: &IpcNode, files: &RunFiles) {
    // The run's recording, read by the Python mcap package. The counts are
    // compared within 1 % (the bound on a 60 s run), so the run
    // first reaches 1,000 mocap frames (10 s at 100 Hz): on a run of a few
    // seconds a recorder subscribing a few frames after the Vicon service's
    // first sample (seen once in ten runs on a loaded machine) is more than
    // 1 %. Then it is stopped (SIGINT) so that the recorder closes the file
    // and the summary is written.
    let mocap = sge_ipc::Subscriber::create(node, &sge_ipc::topic::MOCAP_FRAME)
        .expect("sge/mocap/frame exists once the run speaks");
    let mut frames = 0u64;
    assert!(
        sge_tests::procs::wait_until(Duration::from_secs(120), || {
            let _ = mocap.drain(|_, _| frames += 1);
            frames >= 1_000
        }),
        "only {frames} mocap frames: {}",
        sge_tests::tail_logs(&files.run_dir, 20)
    );
    g.signal("run", libc::SIGINT);
    let status = g.wait("run", Duration::from_secs(60));
    assert!(
        status.is_some_and(|s| s.success()),
        "sge run: {status:?}\n{}",
        g.log("run")
    );
}

/// Checks the run's recording with check_recording.py, and that a damaged copy is refused.
fn check_recording(g: &Graph, mcap: &Path, mcap_arg: &str, files: &RunFiles) {
    let summary = files.json.to_str().unwrap();
    let o = py("check_recording.py", &[mcap_arg, "--summary", summary]);
    assert!(o.status.success(), "{}", text(&o));
    let report = &json_lines(&o)[0];
    assert_eq!(report["problems"], serde_json::json!([]), "{report}");
    let topics = report["topics"].as_object().unwrap();
    for t in sge_types::services::TOPICS {
        assert!(topics.contains_key(t.service), "{t:?} in {report}");
    }
    assert!(
        topics["sge/mocap/frame"]["run"].as_u64() > Some(100),
        "{report}"
    );
    // A damaged file is refused with a reason, not a traceback.
    let cut = g.path("cut.mcap");
    let data = std::fs::read(mcap).unwrap();
    std::fs::write(&cut, &data[..data.len() / 2]).unwrap();
    let o = py("check_recording.py", &[cut.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("cannot read"), "{}", text(&o));
    assert!(!text(&o).contains("Traceback"), "{}", text(&o));
}

#[test]
fn the_python_examples_work_against_sge_run() {
    let Some(_python) = python_with_iceoryx2() else {
        return;
    };
    sge_tests::build::ensure_built();
    let mut g = Graph::new("clients");
    let prefix = g.prefix().to_string();
    check_scripts_before_the_runtime(&prefix);

    let mcap = g.path("run.mcap");
    let mcap_arg = mcap.to_str().expect("UTF-8 path").to_owned();
    let (_pid, files) = sge_tests::spawn_guide_run_with(&mut g, 60, &["--record", &mcap_arg]);
    let node = g.node("clients-test");
    let heard = subscribe_utterances(&node, &files);

    check_belief_states(&prefix);
    check_mocap_frames(&g, &prefix);
    check_said_line_is_heard(&prefix, &heard);
    check_camera_png(&g, &prefix);

    stop_run_after_1000_mocap_frames(&mut g, &node, &files);
    if !python_package("mcap") {
        return;
    }
    check_recording(&g, &mcap, &mcap_arg, &files);
}
