//! System tests of the deployment commands (docs/deploy.md): `sge doctor`
//! against missing and present devices, `sge run` refusing a graph whose
//! devices are missing, `sge install-service` verified by systemd, and the
//! supervisor applying the real-time settings.

use std::io::{BufRead, BufReader, Write};
use std::net::{TcpListener, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

const SGE: &str = env!("CARGO_BIN_EXE_sge");

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A temp folder of this test, removed at the end.
struct Temp(PathBuf);
impl Temp {
    fn new(tag: &str) -> Self {
        let d = std::env::temp_dir().join(format!("sge-deploy-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Self(d)
    }
}
impl Drop for Temp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn prefix(tag: &str) -> String {
    format!("dpl{tag}{}_", std::process::id())
}

fn sge(args: &[&str]) -> Output {
    Command::new(SGE)
        .args(args)
        .env("IOX2_LOG_LEVEL", "error")
        .output()
        .unwrap()
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn free_udp_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn closed_tcp_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The shipped robot graph with its device options replaced and without
/// the real-time settings (tested on their own below).
fn robot_graph(dir: &Path, edits: &[(&str, &str)]) -> PathBuf {
    let mut g = std::fs::read_to_string(manifest().join("../launch/graph/robot.toml")).unwrap();
    for line in [
        "cpu_affinity = [1]\n",
        "sched_fifo_priority = 50\n",
        "mlockall = true\n",
    ] {
        assert!(g.contains(line));
        g = g.replace(line, "");
    }
    for (from, to) in edits {
        assert!(g.contains(from), "{from} not in robot.toml");
        g = g.replace(from, to);
    }
    let p = dir.join("graph.toml");
    std::fs::write(&p, g).unwrap();
    p
}

/// Graph edits that make every device certainly missing on any machine.
fn missing_devices(vicon_port: u16, motor_port: u16) -> Vec<(&'static str, String)> {
    vec![
        ("0.0.0.0:51001", format!("127.0.0.1:{vicon_port}")),
        ("/dev/video0", "/nonexistent/video9".into()),
        (
            "/usr/share/pocketsphinx/model/en-us",
            "/nonexistent/sphinx-model".into(),
        ),
        (
            "\"--audio\", \"mic\"",
            "\"--audio\", \"/nonexistent/speech.wav\"".into(),
        ),
        (
            "tcp:192.168.10.2:5700",
            format!("tcp:127.0.0.1:{motor_port}"),
        ),
    ]
}

fn as_edits<'a>(v: &'a [(&'static str, String)]) -> Vec<(&'static str, &'a str)> {
    v.iter().map(|(a, b)| (*a, b.as_str())).collect()
}

/// The failed required checks of a `--json` checklist.
fn failed(json: &str) -> Vec<String> {
    let v: serde_json::Value = serde_json::from_str(json).unwrap();
    v["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["status"] == "fail" && c["required"] == true)
        .map(|c| c["name"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn the_doctor_passes_the_simulated_graph() {
    let t = Temp::new("sim");
    let cp = t.0.join("cp/checkpoint.bin");
    let o = sge(&[
        "doctor",
        "--prefix",
        &prefix("s"),
        "--vicon-port",
        &free_udp_port().to_string(),
        "--checkpoint",
        cp.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    for name in [
        "vicon",
        "camera",
        "motor driver",
        "iceoryx2 prefix",
        "shared memory",
        "open files",
        "checkpoint folder",
    ] {
        assert!(
            out.contains(&format!("] {name}: ")),
            "{name} missing:\n{out}"
        );
    }
    assert!(!out.contains("[FAIL]"), "{out}");
}

#[test]
fn the_doctor_names_each_missing_device_with_its_fix_and_run_refuses_with_the_same_causes() {
    let t = Temp::new("missing");
    let edits = missing_devices(free_udp_port(), closed_tcp_port());
    let graph = robot_graph(&t.0, &as_edits(&edits));
    let g = graph.to_str().unwrap();
    let p = prefix("m");
    let o = sge(&["doctor", "--graph", g, "--prefix", &p, "--listen-s", "0.3"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}{err}");
    let expected = [
        "vicon",
        "camera",
        "speech model",
        "speech audio",
        "motor driver",
    ];
    for name in expected {
        let i = out
            .find(&format!("[FAIL] {name}: "))
            .unwrap_or_else(|| panic!("{name} not failed:\n{out}"));
        let next = out[i..].lines().nth(1).unwrap_or("");
        assert!(
            next.trim_start().starts_with("fix: "),
            "{name} has no fix:\n{out}"
        );
    }
    assert!(
        out.contains("/nonexistent/video9") && out.contains("/nonexistent/sphinx-model"),
        "{out}"
    );

    let o = sge(&[
        "doctor",
        "--graph",
        g,
        "--prefix",
        &p,
        "--listen-s",
        "0.3",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let mut names = failed(&text(&o).0);
    names.sort();
    let mut want: Vec<String> = expected.iter().map(|s| s.to_string()).collect();
    want.sort();
    assert_eq!(names, want);

    // `sge run` refuses before starting anything, naming the same causes.
    let run_dir = t.0.join("run");
    let o = sge(&[
        "run",
        "--graph",
        g,
        "--prefix",
        &p,
        "--no-build",
        "--quiet",
        "--seconds",
        "5",
        "--run-dir",
        run_dir.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert!(!o.status.success(), "{out}{err}");
    for name in expected {
        assert!(
            err.contains(&format!("  {name}: ")),
            "{name} not named:\n{err}"
        );
    }
    assert!(err.contains("fix: "), "{err}");
    let logs = std::fs::read_dir(&run_dir).map(|d| d.count()).unwrap_or(0);
    assert_eq!(logs, 0, "a process was started");
}

#[test]
fn the_shipped_robot_graph_fails_exactly_when_a_check_fails_and_every_failure_has_a_fix() {
    let o = sge(&[
        "doctor",
        "--graph",
        "robot",
        "--prefix",
        &prefix("r"),
        "--listen-s",
        "0.3",
    ]);
    let (out, err) = text(&o);
    let fails = out.lines().filter(|l| l.starts_with("[FAIL]")).count();
    assert_eq!(o.status.success(), fails == 0, "{out}{err}");
    let lines: Vec<&str> = out.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        if l.starts_with("[FAIL]") {
            assert!(
                lines
                    .get(i + 1)
                    .is_some_and(|n| n.trim_start().starts_with("fix: ")),
                "{l}"
            );
        }
    }
    // This graph names every device it needs.
    for name in [
        "vicon",
        "camera",
        "speech model",
        "microphone",
        "motor driver",
        "real-time (core)",
    ] {
        assert!(
            out.contains(&format!("] {name}: ")),
            "{name} not checked:\n{out}"
        );
    }
}

/// Sends Vicon datagrams with `bodies` to `port` until stopped.
fn vicon_sender(
    port: u16,
    bodies: Vec<String>,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<()> {
    use sge_hal::vicon::{encode, ViconObject, ViconPacket};
    std::thread::spawn(move || {
        let s = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut frame = 1;
        while !stop.load(Ordering::Relaxed) {
            let mut p = ViconPacket::new(frame);
            for b in &bodies {
                p.try_push(ViconObject::new(b, [0.0; 3], [0.0; 3]).unwrap())
                    .unwrap();
            }
            let _ = s.send_to(&encode(&p), ("127.0.0.1", port));
            frame += 1;
            std::thread::sleep(Duration::from_millis(10)); // the stream's 100 Hz pace
        }
    })
}

/// A robot controller that greets and answers PING, until the test ends.
fn controller() -> u16 {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = l.local_addr().unwrap().port();
    std::thread::spawn(move || {
        for s in l.incoming() {
            let Ok(s) = s else { return };
            let mut out = s.try_clone().unwrap();
            for line in BufReader::new(s).lines() {
                let Ok(line) = line else { break };
                let reply = match line.split(' ').next() {
                    Some("HELLO") => "OK HELLO lab-arm",
                    Some("PING") => "PONG",
                    _ => "ERR 0 unknown",
                };
                if writeln!(out, "{reply}").is_err() {
                    break;
                }
            }
        }
    });
    port
}

#[test]
fn present_devices_pass_the_doctor() {
    let t = Temp::new("present");
    let perception =
        std::fs::read_to_string(manifest().join("../../services/step/perception/puzzle_box.toml"))
            .unwrap();
    let v: toml::Value = toml::from_str(&perception).unwrap();
    let bodies: Vec<String> = v["objects"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|o| o.get("body").and_then(|b| b.as_str()).map(String::from))
        .collect();
    assert!(!bodies.is_empty());
    let vport = free_udp_port();
    let cport = controller();
    let stop = Arc::new(AtomicBool::new(false));
    let sender = vicon_sender(vport, bodies.clone(), stop.clone());
    let vicon = format!("127.0.0.1:{vport}");
    let driver = format!("tcp:127.0.0.1:{cport}");
    let graph = robot_graph(
        &t.0,
        &[
            ("0.0.0.0:51001", &vicon),
            ("tcp:192.168.10.2:5700", &driver),
        ],
    );
    let o = sge(&[
        "doctor",
        "--graph",
        graph.to_str().unwrap(),
        "--prefix",
        &prefix("p"),
        "--listen-s",
        "0.5",
        "--json",
    ]);
    stop.store(true, Ordering::Relaxed);
    sender.join().unwrap();
    let (out, err) = text(&o);
    let v: serde_json::Value =
        serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}{err}"));
    let check = |name: &str| {
        v["checks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == name)
            .unwrap_or_else(|| panic!("no {name}: {out}"))
            .clone()
    };
    let vicon = check("vicon");
    assert_eq!(vicon["status"], "pass", "{vicon}");
    for b in &bodies {
        assert!(
            vicon["detail"].as_str().unwrap().contains(b.as_str()),
            "{vicon}"
        );
    }
    let motor = check("motor driver");
    assert_eq!(motor["status"], "pass", "{motor}");
    assert!(motor["detail"].as_str().unwrap().contains("lab-arm"));
    // The camera and the speech devices of this graph are still required.
    assert_eq!(check("camera")["required"], true);
}

#[test]
fn install_service_writes_units_that_systemd_accepts() {
    let t = Temp::new("unit");
    for scope in ["--user", "--system"] {
        let path =
            t.0.join(format!("sge-robot{scope}.service").replace("--", "-"));
        let o = sge(&[
            "install-service",
            scope,
            "--sge",
            SGE,
            "--output",
            path.to_str().unwrap(),
            "--run-as",
            "root",
        ]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{scope}: {out}{err}");
        let unit = std::fs::read_to_string(&path).unwrap();
        assert!(unit.contains("run --graph robot"), "{unit}");
        assert!(unit.contains("StateDirectory=sge-robot") && unit.contains("Restart=on-failure"));
        if out.contains("systemd-analyze verify skipped") {
            println!(
                "{scope}: {}",
                out.lines().find(|l| l.contains("skipped")).unwrap()
            );
        } else {
            assert!(out.contains("systemd-analyze verify: ok"), "{scope}: {out}");
        }
    }
    // A unit systemd rejects is an error, not a written success.
    let bad = t.0.join("bad.service");
    let o = sge(&[
        "install-service",
        "--sge",
        "/nonexistent/sge",
        "--output",
        bad.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).1.contains("/nonexistent/sge"));
}

#[test]
fn the_supervisor_applies_affinity_and_sched_fifo_or_refuses_naming_the_capability() {
    use sge_launch::deploy::rt::{allowed_cpus, try_sched_fifo};
    let t = Temp::new("rt");
    let cpu = *allowed_cpus().unwrap().last().unwrap();
    let out = t.0.join("rt.txt");
    let graph = t.0.join("rt.toml");
    std::fs::write(
        &graph,
        format!(
            r#"
[[process]]
name = "probe"
binary = "/bin/sh"
args = ["-c", "grep Cpus_allowed_list /proc/self/status > {out}.tmp; awk '{{{{print \"policy\", $41}}}}' /proc/self/stat >> {out}.tmp; mv {out}.tmp {out}; sleep 30"]
restart = "never"
cpu_affinity = [{cpu}]
sched_fifo_priority = 1
"#,
            out = out.display()
        ),
    )
    .unwrap();
    let o = sge(&[
        "run",
        "--graph",
        graph.to_str().unwrap(),
        "--prefix",
        &prefix("t"),
        "--no-build",
        "--quiet",
        "--seconds",
        "3",
        "--run-dir",
        t.0.join("run").to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&o);
    if try_sched_fifo(1).is_ok() {
        let got = std::fs::read_to_string(&out).unwrap_or_else(|e| panic!("{e}: {stdout}{stderr}"));
        assert!(
            got.contains(&format!("Cpus_allowed_list:\t{cpu}\n")),
            "{got}"
        );
        // Field 41 of /proc/PID/stat is the policy: 1 = SCHED_FIFO.
        assert!(got.contains("policy 1"), "{got}");
    } else {
        assert!(!o.status.success());
        assert!(
            stderr.contains("sched_fifo_priority") && stderr.contains("CAP_SYS_NICE"),
            "{stderr}"
        );
        assert!(!out.exists());
    }
}
