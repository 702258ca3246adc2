//! Where the progress line and the supervisor's event messages go: stderr,
//! one line rewritten in place on a terminal, plain lines otherwise.

use std::io::Write;

use crate::supervise::Event;

/// Where the progress line and event messages go.
pub(crate) struct Reporter {
    pub(crate) on: bool,
    pub(crate) tty: bool,
    pub(crate) line_shown: bool,
}

impl Reporter {
    pub(crate) fn event(&mut self, msg: &str) {
        if !self.on {
            return;
        }
        let mut err = std::io::stderr().lock();
        if self.line_shown {
            let _ = write!(err, "\r\x1b[K");
            self.line_shown = false;
        }
        let _ = writeln!(err, "sge run: {msg}");
    }

    pub(crate) fn progress(&mut self, line: &str) {
        if !self.on {
            return;
        }
        let mut err = std::io::stderr().lock();
        if self.tty {
            let _ = write!(err, "\r\x1b[K{line}");
            self.line_shown = true;
        } else {
            let _ = writeln!(err, "{line}");
        }
        let _ = err.flush();
    }

    pub(crate) fn end_line(&mut self) {
        if self.on && self.line_shown {
            let _ = writeln!(std::io::stderr());
            self.line_shown = false;
        }
    }
}

/// One line for a supervisor event; a crash or a give-up also names the
/// cause from the process's log in `run_dir`.
pub(crate) fn describe_with_cause(event: &Event, run_dir: &std::path::Path) -> String {
    let line = describe(event);
    let name = match event {
        Event::Exited { name, exit, .. } if !exit.success => name,
        Event::GaveUp { name } => name,
        _ => return line,
    };
    match crate::supervise::log_cause(&run_dir.join(format!("{name}.log"))) {
        Some(cause) => format!("{line}\n  cause: {cause}"),
        None => line,
    }
}

/// One line for a supervisor event.
pub(crate) fn describe(event: &Event) -> String {
    match event {
        Event::Exited {
            name,
            pid,
            exit,
            restart_in: Some(d),
        } => format!(
            "{name} (pid {pid}) ended: {exit}; restarting in {} ms",
            d.as_millis()
        ),
        Event::Exited {
            name,
            pid,
            exit,
            restart_in: None,
        } => format!("{name} (pid {pid}) ended: {exit}; not restarted"),
        Event::Restarted {
            name,
            pid,
            restarts,
        } => format!("{name} restarted (pid {pid}, restart {restarts})"),
        Event::RestartFailed { name, error } => format!("{name}: restart failed: {error}"),
        Event::GaveUp { name } => format!("{name}: no restarts left; it stays down"),
    }
}
