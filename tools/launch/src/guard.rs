//! The group guard: stops every process group of the graph when the
//! supervisor dies, even by SIGKILL, grandchildren included.
//!
//! `PR_SET_PDEATHSIG` reaches only the supervisor's own children; a process
//! one of them started (a grandchild) would be orphaned. The guard is a
//! small `/bin/sh` loop, detached (a double fork: not a child of `sge run`,
//! in its own process group, deaf to SIGINT/SIGTERM/SIGHUP), that reads the
//! process group of every start from a pipe. When the pipe closes without
//! the word `done` (the supervisor died), it sends SIGTERM to every group,
//! and SIGKILL 2 s later. A clean shutdown writes `done` and the guard exits
//! without touching anything.

use std::io::Write;
use std::os::unix::process::CommandExt;
use std::process::{ChildStdin, Command, Stdio};

/// The guard's script (POSIX sh).
/// (A background list's stdin is /dev/null unless redirected explicitly:
/// hence `3<&0` … `<&3`.)
const SCRIPT: &str = r#"exec 3<&0
(
  trap '' INT TERM HUP
  pgs=''
  while read -r line; do
    [ "$line" = done ] && exit 0
    pgs="$pgs $line"
  done
  for p in $pgs; do kill -TERM "-$p" 2>/dev/null; done
  sleep 2
  for p in $pgs; do kill -KILL "-$p" 2>/dev/null; done
) <&3 >/dev/null 2>&1 &"#;

/// The supervisor's end of the guard's pipe.
#[derive(Debug)]
pub struct Guard {
    pipe: Option<ChildStdin>,
}

impl Guard {
    /// Starts the detached guard.
    ///
    /// # Errors
    /// The OS error if `/bin/sh` cannot be started.
    pub fn start() -> std::io::Result<Self> {
        let mut cmd = Command::new("/bin/sh");
        cmd.args(["-c", SCRIPT])
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .process_group(0);
        #[allow(unsafe_code)] // pre_exec
        // SAFETY: the closure only makes syscalls (fcntl/close_range).
        unsafe {
            cmd.pre_exec(|| {
                crate::fds::cloexec_above_stdio();
                Ok(())
            });
        }
        let mut launcher = cmd.spawn()?;
        let pipe = launcher.stdin.take();
        // The launcher exits at once (the guard runs in the background).
        launcher.wait()?;
        Ok(Self { pipe })
    }

    /// Tells the guard about a new process group.
    pub fn watch(&mut self, pgid: u32) {
        if let Some(p) = &mut self.pipe {
            if writeln!(p, "{pgid}").and_then(|()| p.flush()).is_err() {
                // The guard is gone; nothing more to tell it.
                self.pipe = None;
            }
        }
    }

    /// A clean shutdown: the guard exits without signalling anything.
    pub fn release(&mut self) {
        if let Some(mut p) = self.pipe.take() {
            let _ = writeln!(p, "done");
        }
    }
}
