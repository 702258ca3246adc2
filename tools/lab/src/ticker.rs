//! Progress of a long lab command, one tick per finished session: a bar on
//! a terminal, and off a terminal (a CI log, `2> file`, a pipe) one line per
//! finished session, so a log shows that the work goes on and how far.
//!
//! # Examples
//! ```
//! use sge_lab::ticker::{Progress, SharedLines};
//!
//! let lines = SharedLines::default();
//! let p = Progress::lines(2, "experiment", Box::new(lines.clone()));
//! p.tick();
//! p.tick();
//! p.finish();
//! let text = lines.text();
//! assert!(text.contains("experiment: session 1/2 done"), "{text}");
//! assert!(text.contains("experiment: session 2/2 done"), "{text}");
//! ```

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Where progress goes.
enum Sink {
    /// An indicatif bar on the terminal.
    Bar(indicatif::ProgressBar),
    /// One line per tick.
    Lines(Mutex<Box<dyn Write + Send>>),
}

/// The progress of `total` sessions of one phase (`what`); [`tick`](Self::tick)
/// may be called from many threads.
pub struct Progress {
    sink: Sink,
    total: u64,
    done: AtomicU64,
    what: String,
    t0: Instant,
}

impl Progress {
    /// On stderr: a bar when stderr is a terminal, else lines.
    pub fn stderr(total: u64, what: &str) -> Self {
        if std::io::stderr().is_terminal() {
            Self::with_sink(total, what, Sink::Bar(bar(total, what)))
        } else {
            Self::lines(total, what, Box::new(std::io::stderr()))
        }
    }

    /// One line per finished session into `out`.
    pub fn lines(total: u64, what: &str, out: Box<dyn Write + Send>) -> Self {
        Self::with_sink(total, what, Sink::Lines(Mutex::new(out)))
    }

    fn with_sink(total: u64, what: &str, sink: Sink) -> Self {
        Self {
            sink,
            total,
            done: AtomicU64::new(0),
            what: what.to_owned(),
            t0: Instant::now(),
        }
    }

    /// One session finished.
    pub fn tick(&self) {
        let n = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        match &self.sink {
            Sink::Bar(b) => b.inc(1),
            Sink::Lines(out) => {
                // A poisoned lock only means another tick panicked mid-line.
                let mut out = out
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner);
                // A progress line that cannot be written is not worth failing the experiment for.
                let _ = writeln!(
                    out,
                    "sge experiment: {}: session {n}/{} done ({:.1} s)",
                    self.what,
                    self.total,
                    self.t0.elapsed().as_secs_f64()
                );
                let _ = out.flush();
            }
        }
    }

    /// The phase is over: the bar is cleared (lines stay).
    pub fn finish(self) {
        if let Sink::Bar(b) = &self.sink {
            b.finish_and_clear();
        }
    }
}

fn bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} sessions ({what})"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// A writer whose text can be read back: the progress lines of a test, or
/// of a caller that logs them elsewhere.
#[derive(Clone, Default)]
pub struct SharedLines(Arc<Mutex<Vec<u8>>>);

impl SharedLines {
    /// The text written so far.
    pub fn text(&self) -> String {
        let bytes = self
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        String::from_utf8_lossy(&bytes).into_owned()
    }
}

impl Write for SharedLines {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}
