//! The individual checks of `sge doctor` ([`super::doctor`]): each one
//! opens the device, binds the socket or connects, and says what to do
//! when it fails. Each returns a [`Check`]; the doctor runs them on threads
//! with a deadline.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::Serialize;

use super::rt::{self, Realtime};

/// The outcome of one check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Works.
    Pass,
    /// Works, but something is worth fixing.
    Warn,
    /// Does not work.
    Fail,
}

/// One line of the checklist.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Check {
    /// What was checked (`vicon`, `camera`, `/dev/shm`, …).
    pub name: String,
    /// A failure makes the doctor (and `sge run`) fail.
    pub required: bool,
    /// The outcome.
    pub status: Status,
    /// What was seen.
    pub detail: String,
    /// What to do, for a warning or a failure.
    pub fix: Option<String>,
}

impl Check {
    /// A passed check.
    pub fn pass(name: impl Into<String>, detail: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            required: true,
            status: Status::Pass,
            detail: detail.into(),
            fix: None,
        }
    }

    /// A failed check with its fix.
    pub fn fail(
        name: impl Into<String>,
        detail: impl Into<String>,
        fix: impl Into<String>,
    ) -> Self {
        Self {
            name: name.into(),
            required: true,
            status: Status::Fail,
            detail: detail.into(),
            fix: Some(fix.into()),
        }
    }

    /// A warning with its fix.
    pub fn warn(
        name: impl Into<String>,
        detail: impl Into<String>,
        fix: impl Into<String>,
    ) -> Self {
        Self {
            status: Status::Warn,
            ..Self::fail(name, detail, fix)
        }
    }

    /// Marks the check as not required (a failure is reported, not fatal).
    pub fn optional(mut self) -> Self {
        self.required = false;
        self
    }

    /// A required check that failed.
    pub fn is_blocking(&self) -> bool {
        self.required && self.status == Status::Fail
    }
}

/// Free and total bytes of the file system holding `path` (`statvfs`).
///
/// # Errors
/// The OS error.
#[allow(unsafe_code)] // statvfs(3)
pub fn fs_space(path: &Path) -> std::io::Result<(u64, u64)> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(path.as_os_str().as_bytes())
        .map_err(|_| std::io::Error::other("path has a NUL byte"))?;
    // SAFETY: statvfs is plain data; all-zero is a valid value.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: a valid C string and out-pointer.
    if unsafe { libc::statvfs(c.as_ptr(), &mut st) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    let frsize = st.f_frsize as u64;
    Ok((st.f_bavail as u64 * frsize, st.f_blocks as u64 * frsize))
}

const MIB: u64 = 1024 * 1024;

/// Shared memory: `/dev/shm` present, writable, at least `min_free` bytes
/// free (iceoryx2 puts its segments there).
pub fn shm(dir: &Path, min_free: u64) -> Check {
    let name = "shared memory";
    let fix = "mount a larger tmpfs (`mount -o remount,size=1G /dev/shm`; \
               docker: --shm-size=1g)";
    let (free, total) = match fs_space(dir) {
        Ok(s) => s,
        Err(e) => return Check::fail(name, format!("{}: {e}", dir.display()), fix),
    };
    if let Err(e) = probe_write(dir) {
        return Check::fail(
            name,
            format!("{} is not writable: {e}", dir.display()),
            "run as a user who may write /dev/shm (mode 1777)",
        );
    }
    let detail = format!(
        "{}: {} MiB free of {} MiB",
        dir.display(),
        free / MIB,
        total / MIB
    );
    if free < min_free {
        Check::fail(name, format!("{detail}; needs {} MiB", min_free / MIB), fix)
    } else {
        Check::pass(name, detail)
    }
}

/// Open files: `ulimit -n` at least `min` (fail) and `recommended` (warn).
pub fn open_files(min: u64, recommended: u64) -> Check {
    let name = "open files";
    let fix = format!(
        "raise the limit: `ulimit -n {recommended}`, systemd LimitNOFILE={recommended}, \
         or /etc/security/limits.d (`USER - nofile {recommended}`)"
    );
    match rt::soft_limit(libc::RLIMIT_NOFILE) {
        Ok(None) => Check::pass(name, "ulimit -n unlimited"),
        Ok(Some(n)) if n < min => Check::fail(
            name,
            format!("ulimit -n is {n}; iceoryx2 needs at least {min}"),
            fix,
        ),
        Ok(Some(n)) if n < recommended => Check::warn(
            name,
            format!("ulimit -n is {n} (at least {recommended} recommended)"),
            fix,
        ),
        Ok(Some(n)) => Check::pass(name, format!("ulimit -n {n}")),
        Err(e) => Check::fail(name, format!("getrlimit: {e}"), fix),
    }
}

fn probe_write(dir: &Path) -> std::io::Result<()> {
    use std::io::Write;
    let p = dir.join(format!(".sge-doctor-{}", std::process::id()));
    let r = std::fs::File::create(&p).and_then(|mut f| {
        f.write_all(b"sge doctor write probe\n")?;
        f.sync_all()
    });
    let _ = std::fs::remove_file(&p);
    r
}

/// The checkpoint folder: exists (or can be created under an existing
/// writable folder), writable, at least `min_free` bytes free.
pub fn checkpoint_dir(checkpoint: &Path, min_free: u64) -> Check {
    let name = "checkpoint folder";
    let dir = checkpoint
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    // The nearest folder that exists: `sge run` creates the rest.
    let mut existing = dir.to_path_buf();
    while !existing.is_dir() {
        match existing.parent() {
            Some(p) => existing = p.to_path_buf(),
            None => break,
        }
    }
    let fix = format!(
        "create {} writable by the service's user (the systemd unit's StateDirectory does), \
         or pass --checkpoint to a folder with room",
        dir.display()
    );
    if let Err(e) = probe_write(&existing) {
        return Check::fail(
            name,
            format!("{} is not writable: {e}", existing.display()),
            fix,
        );
    }
    match fs_space(&existing) {
        Ok((free, _)) if free < min_free => Check::fail(
            name,
            format!(
                "{}: {} MiB free, needs {} MiB",
                existing.display(),
                free / MIB,
                min_free / MIB
            ),
            fix,
        ),
        Ok((free, _)) => Check::pass(
            name,
            format!(
                "{} writable, {} MiB free{}",
                dir.display(),
                free / MIB,
                if existing == dir {
                    ""
                } else {
                    " (created at the start)"
                }
            ),
        ),
        Err(e) => Check::fail(name, format!("{}: {e}", existing.display()), fix),
    }
}

/// The iceoryx2 prefix: no `sge run` holds it and no live node uses it.
pub fn prefix_free(prefix: &str) -> Check {
    let name = "iceoryx2 prefix";
    let fix = format!(
        "stop the graph running under {prefix:?} (`systemctl stop sge-robot`, or Ctrl-C the \
         other `sge run`), or pick another with --prefix"
    );
    if let Err(e) = sge_ipc::Prefix::new(prefix) {
        return Check::fail(name, e.to_string(), "pass a valid --prefix");
    }
    match crate::lock::PrefixLock::acquire(prefix) {
        Ok(lock) => drop(lock),
        Err(crate::lock::LockError::Held { holder, .. }) => {
            return Check::fail(
                name,
                format!("{prefix:?} is held by sge run (pid {holder})"),
                fix,
            )
        }
        Err(e) => return Check::fail(name, e.to_string(), fix),
    }
    let alive = sge_ipc::config_for(prefix)
        .ok()
        .and_then(|cfg| sge_ipc::list_nodes(&cfg).ok())
        .map(|nodes| {
            nodes
                .into_iter()
                .filter(|n| n.alive)
                .map(|n| format!("{} (pid {})", n.name, n.pid.unwrap_or(0)))
                .collect::<Vec<_>>()
        })
        .unwrap_or_default();
    if alive.is_empty() {
        Check::pass(name, format!("{prefix:?} is free"))
    } else {
        Check::fail(
            name,
            format!("live nodes under {prefix:?}: {}", alive.join(", ")),
            fix,
        )
    }
}

/// A process's real-time settings can be granted.
pub fn realtime(process: &str, rt: &Realtime) -> Check {
    let name = format!("real-time ({process})");
    let problems = rt::preflight(rt);
    if problems.is_empty() {
        let mut parts = Vec::new();
        if let Some(c) = &rt.cpu_affinity {
            parts.push(format!("cpu_affinity {c:?}"));
        }
        if let Some(p) = rt.sched_fifo_priority {
            parts.push(format!("SCHED_FIFO {p}"));
        }
        if rt.mlockall {
            parts.push("mlockall".into());
        }
        Check::pass(name, format!("{} can be granted", parts.join(", ")))
    } else {
        Check::fail(
            name,
            problems
                .iter()
                .map(|p| format!("{}: {}", p.setting, p.cause))
                .collect::<Vec<_>>()
                .join("; "),
            problems
                .iter()
                .map(|p| p.fix.clone())
                .collect::<Vec<_>>()
                .join("; "),
        )
    }
}

/// The Vicon stream fed by the simulator: the address can be bound.
pub fn vicon_bindable(addr: &str) -> Check {
    let name = "vicon";
    match std::net::UdpSocket::bind(addr) {
        Ok(_) => Check::pass(
            name,
            format!("{addr} can be bound (the world simulator sends to it)"),
        ),
        Err(e) => Check::fail(
            name,
            format!("cannot bind UDP {addr}: {e}"),
            "another process holds the port (a running sge-vicon? `ss -ulpn`); stop it or pass --vicon-port",
        ),
    }
}

/// The real Vicon stream: datagrams arrive on `addr` within `listen`, at
/// a rate, with the bodies the perception file names.
pub fn vicon_stream(addr: &str, listen: Duration, bodies: &[String]) -> Check {
    use sge_hal::vicon::ViconUdpSource;
    let name = "vicon";
    let sock: std::net::SocketAddr = match addr.parse() {
        Ok(a) => a,
        Err(e) => {
            return Check::fail(
                name,
                format!("--bind {addr:?}: {e}"),
                "set the vicon process's --bind to IP:PORT in the graph",
            )
        }
    };
    let source = match ViconUdpSource::bind(sock, Duration::from_millis(100)) {
        Ok(s) => s,
        Err(e) => {
            return Check::fail(
                name,
                format!("cannot bind UDP {addr}: {e}"),
                "another process holds the port (a running sge-vicon? `ss -ulpn`), or the \
                 address is not one of this PC's (`ip -br addr`)",
            )
        }
    };
    let report = match sge_diag::vicon::listen(&source, listen) {
        Ok(r) => r,
        Err(e) => return Check::fail(name, format!("{e}"), "see `sge vicon listen`"),
    };
    if report.frames == 0 {
        return Check::fail(
            name,
            format!(
                "no Vicon frames on UDP {addr} in {:.1} s ({} datagrams, {} accepted)",
                report.elapsed_s, report.datagrams, report.accepted
            ),
            format!(
                "in Vicon Tracker enable the UDP object stream to this PC's address, port {} \
                 (System > Local Vicon System > UDP Object Stream); check the cable and the \
                 interface (`ip -br addr`), the firewall (UDP {} open), and that --bind in the \
                 graph is this PC's address on the Vicon network or 0.0.0.0; \
                 `sge vicon listen --bind {addr}` shows what arrives",
                sock.port(),
                sock.port()
            ),
        );
    }
    let seen: Vec<&str> = report.objects.iter().map(|o| o.name.as_str()).collect();
    let missing: Vec<&String> = bodies
        .iter()
        .filter(|b| !seen.contains(&b.as_str()))
        .collect();
    let detail = format!(
        "{} frames in {:.1} s ({:.0} Hz), objects {:?}",
        report.frames, report.elapsed_s, report.mean_rate_hz, seen
    );
    if missing.is_empty() {
        Check::pass(name, detail)
    } else {
        Check::fail(
            name,
            format!("{detail}; the perception file's bodies {missing:?} are not tracked"),
            "in Vicon Tracker create and enable objects with exactly these names (or change \
             `body` in the perception file)",
        )
    }
}

/// Where the camera process gets its frames, from its arguments.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CameraPlan {
    /// The V4L2 device.
    pub device: PathBuf,
    /// Width asked for.
    pub width: u32,
    /// Height asked for.
    pub height: u32,
    /// `yuyv` or `mjpeg`.
    pub pixel_format: String,
    /// `--led-region`, as written.
    pub led_region: Option<String>,
}

/// The V4L2 camera opens at the configured size and format, one frame is
/// captured and the LED region looked at.
pub fn camera(plan: &CameraPlan) -> Check {
    use sge_diag::camera::{probe, ProbeOptions, ProbeSource};
    use sge_hal::camera::PixelFormat;
    let name = "camera";
    let dev = plan.device.display();
    if !plan.device.exists() {
        return Check::fail(
            name,
            format!("no camera device {dev}"),
            format!(
                "plug in the camera and check `v4l2-ctl --list-devices` (apt-get install \
                 v4l-utils); set --device in the graph's camera process to its /dev/videoN \
                 (now {dev})"
            ),
        );
    }
    let pixel_format = match plan.pixel_format.as_str() {
        "yuyv" => PixelFormat::Yuyv,
        "mjpeg" => PixelFormat::Mjpeg,
        other => {
            return Check::fail(
                name,
                format!("--pixel-format {other:?}"),
                "use yuyv or mjpeg",
            )
        }
    };
    let led_region = match plan
        .led_region
        .as_deref()
        .map(sge_hal::camera::parse_region)
    {
        None => None,
        Some(Ok(r)) => Some(r),
        Some(Err(e)) => return Check::fail(name, format!("--led-region: {e}"), "fix --led-region"),
    };
    let opts = ProbeOptions {
        source: ProbeSource::V4l,
        device: plan.device.clone(),
        width: plan.width,
        height: plan.height,
        pixel_format,
        led_region,
        png: None,
    };
    match probe(&opts) {
        Err(e @ sge_diag::camera::ProbeError::NoV4l) => Check::fail(
            name,
            format!("{dev} exists, but this sge cannot open it: {e}"),
            "build sge with the camera: cargo build --release -p sge --features v4l",
        ),
        Err(e) => Check::fail(
            name,
            format!(
                "{dev} at {}x{} {}: {e}",
                plan.width, plan.height, plan.pixel_format
            ),
            format!(
                "`sge camera probe --source v4l --device {dev}` lists the sizes and formats the \
                 camera offers; set --width/--height/--pixel-format in the graph to one of them"
            ),
        ),
        Ok(r) if r.width != plan.width || r.height != plan.height => Check::fail(
            name,
            format!(
                "{dev} gave {}x{} instead of {}x{}",
                r.width, r.height, plan.width, plan.height
            ),
            "set --width/--height in the graph to a size the camera offers (`sge camera probe`)",
        ),
        Ok(r) => match &r.led {
            Some(led) => Check::pass(
                name,
                format!(
                    "{dev}: one {}x{} frame; LED {} ({:.0}%) in region {:?}",
                    r.width,
                    r.height,
                    led.colour,
                    led.confidence * 100.0,
                    r.led_region
                ),
            ),
            None => Check::warn(
                name,
                format!(
                    "{dev}: one {}x{} frame, but no LED colour in region {:?}",
                    r.width, r.height, r.led_region
                ),
                "aim the camera at the box with the LED lit, or set --led-region \
                 (`sge camera probe --png frame.png` shows the frame)",
            ),
        },
    }
}

/// The Sphinx model files are there.
pub fn sphinx_model(dir: Option<&Path>) -> Check {
    let name = "speech model";
    let dir = sge_hal::speech::model::model_dir(dir);
    let files = [
        dir.join("en-us/mdef"),
        dir.join("en-us/means"),
        dir.join("cmudict-en-us.dict"),
    ];
    match files.iter().find(|f| !f.is_file()) {
        Some(missing) => Check::fail(
            name,
            format!("no {}", missing.display()),
            "apt-get install pocketsphinx-en-us, or set --model in the graph's speech process \
             to a folder with en-us/ and cmudict-en-us.dict",
        ),
        None => match sge_hal::speech::adapt::Manifest::read(&dir) {
            Ok(None) => Check::pass(name, format!("CMU Sphinx model in {}", dir.display())),
            Ok(Some(m)) => Check::pass(
                name,
                format!(
                    "CMU Sphinx model in {}, adapted to {} ({} sentences)",
                    dir.display(),
                    m.source,
                    m.sentences
                ),
            ),
            Err(why) => Check::fail(
                name,
                format!("the adapted model's manifest is unreadable: {why}"),
                "enroll again with `sge speech enroll --out NEW_DIR`",
            ),
        },
    }
}

/// The push-to-talk socket of the speech service (`--audio unix:PATH`) can
/// be created: its folder exists, and the path is free or a socket (a stale
/// one is replaced by the service).
pub fn audio_socket(path: &Path) -> Check {
    use std::os::unix::fs::FileTypeExt;
    let name = "speech audio";
    let fix = "give --audio unix:PATH a path in an existing folder that is not a file \
               (the speech service creates the socket; `sge console --audio-socket PATH`)";
    let folder = match path.parent() {
        Some(p) if p.as_os_str().is_empty() => Path::new("."),
        Some(p) => p,
        None => return Check::fail(name, format!("unix:{}: no folder", path.display()), fix),
    };
    if !folder.is_dir() {
        return Check::fail(
            name,
            format!(
                "unix:{}: the folder {} does not exist",
                path.display(),
                folder.display()
            ),
            fix,
        );
    }
    match std::fs::symlink_metadata(path) {
        Ok(m) if !m.file_type().is_socket() => Check::fail(
            name,
            format!("unix:{}: exists and is not a socket", path.display()),
            fix,
        ),
        _ => Check::pass(
            name,
            format!(
                "unix:{}: push-to-talk socket (the service listens)",
                path.display()
            ),
        ),
    }
}

/// The microphone gives audio: one second recorded, its level measured.
pub fn microphone(seconds: f64) -> Check {
    use sge_hal::speech::audio::{AudioSource, AudioStream};
    let name = "microphone";
    let fix = "plug in the microphone and check `arecord -l` (apt-get install alsa-utils sox); \
               the service's user must be in the `audio` group; `sox -d -n stat trim 0 1` \
               shows its level";
    let mut stream = match AudioStream::open(&AudioSource::Microphone) {
        Ok(s) => s,
        Err(e) => {
            // The recorders' stderr: ALSA's configuration chatter says little.
            let text = e.to_string();
            let lines: Vec<&str> = text
                .lines()
                .map(|l| l.find("ALSA lib").map_or(l, |i| &l[..i]).trim_end())
                .filter(|l| !l.is_empty())
                .collect();
            return Check::fail(name, lines.join(" "), fix);
        }
    };
    let want = (16_000.0 * seconds) as usize;
    let mut samples: Vec<i16> = Vec::with_capacity(want);
    let mut chunk = Vec::new();
    let t = Instant::now();
    while samples.len() < want && t.elapsed() < Duration::from_secs_f64(seconds + 2.0) {
        match stream.next_chunk(&mut chunk) {
            Ok(true) => samples.extend_from_slice(&chunk),
            Ok(false) => break,
            Err(e) => return Check::fail(name, format!("reading audio: {e}"), fix),
        }
    }
    if samples.len() < want / 2 {
        return Check::fail(
            name,
            format!(
                "only {} samples in {:.1} s (expected {want} at 16 kHz)",
                samples.len(),
                t.elapsed().as_secs_f64()
            ),
            fix,
        );
    }
    let rms =
        (samples.iter().map(|&s| f64::from(s).powi(2)).sum::<f64>() / samples.len() as f64).sqrt();
    let dbfs = 20.0 * (rms.max(1.0) / 32768.0).log10();
    let detail = format!(
        "{:.1} s recorded, level {dbfs:.0} dBFS",
        samples.len() as f64 / 16_000.0
    );
    if samples.iter().all(|&s| s == samples[0]) {
        Check::fail(
            name,
            format!("{detail}: digital silence (muted or the wrong input)"),
            "unmute the capture channel (`alsamixer`, F4) or choose the input (`arecord -L`)",
        )
    } else {
        Check::pass(name, detail)
    }
}

/// The robot controller answers `HELLO` and `PING` (the `sge-link`
/// protocol, `sge_hal::link`).
pub fn motor_driver(host_port: &str, timeout: Duration) -> Check {
    use sge_hal::link::{resolve, LinkConfig, LinkManipulator};
    let name = "motor driver";
    let fix = format!(
        "start the robot controller and check that it listens on {host_port} (`nc -v {}`); \
         set --driver tcp:HOST:PORT in the graph's motor process; the protocol is in \
         docs/deploy.md",
        host_port.replace(':', " ")
    );
    let addr = match resolve(host_port) {
        Ok(a) => a,
        Err(e) => return Check::fail(name, e.to_string(), fix),
    };
    let mut cfg = LinkConfig::new(addr, Vec::<String>::new());
    cfg.connect_timeout = timeout;
    cfg.ack_timeout = timeout;
    match LinkManipulator::connect(cfg).and_then(|mut arm| {
        let rtt = arm.ping()?;
        Ok((arm.controller_name().to_string(), rtt))
    }) {
        Ok((who, rtt)) => Check::pass(
            name,
            format!(
                "controller {who:?} at {addr}, round trip {:.1} ms",
                rtt.as_secs_f64() * 1e3
            ),
        ),
        Err(e) => Check::fail(name, e.to_string(), fix),
    }
}

#[cfg(test)]
mod tests;
