//! `sge logs [NAME]`: the process logs of a run (as `dora logs` or
//! `journalctl -u`): the run folder of a prefix (the running one, else the
//! newest, [`crate::runs`]) or `--run DIR`; without NAME the list of its
//! logs, with NAME the last `--lines` lines of `NAME.log`, and with
//! `--follow` what is appended after them, until Ctrl-C or the run ends.
//!
//! # Examples
//! ```
//! use sge_launch::logs::{print_logs, LogsArgs};
//!
//! let dir = std::env::temp_dir().join(format!("sge-logs-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! std::fs::write(dir.join("core.log"), "one\ntwo\nthree\n").unwrap();
//! let args = LogsArgs { name: Some("core".into()), prefix: None, follow: false, run: Some(dir.clone()), lines: 2 };
//! let mut out = Vec::new();
//! print_logs(&args, &std::env::temp_dir(), &sge_ipc::Stop::new(), &mut out).unwrap();
//! assert_eq!(String::from_utf8(out).unwrap(), "two\nthree\n");
//! std::fs::remove_dir_all(dir).unwrap();
//! ```

use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use sge_ipc::{Prefix, Stop};

use crate::runs::{is_running, parse_run_name, run_folders};

/// The options of `sge logs`.
#[derive(Debug, Clone, clap::Args)]
pub struct LogsArgs {
    /// The process whose log to print (e.g. `core`); without it, the list of logs.
    pub name: Option<String>,
    /// The run's iceoryx2 prefix (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Keep printing what is appended, until Ctrl-C or the run ends.
    #[arg(long, short = 'f')]
    pub follow: bool,
    /// The run folder (default: the prefix's running run, else its newest).
    #[arg(long)]
    pub run: Option<PathBuf>,
    /// How many of the last lines to print.
    #[arg(long, short = 'n', default_value_t = 20)]
    pub lines: usize,
}

/// Why `sge logs` failed.
#[derive(Debug, thiserror::Error)]
pub enum LogsError {
    /// The prefix is unusable.
    #[error(transparent)]
    Prefix(#[from] sge_ipc::PrefixError),
    /// No run folder of the prefix.
    #[error(
        "no run folder of prefix {prefix} in {root}: start one with `sge run --prefix {prefix}`, \
         or name a folder with --run DIR"
    )]
    NoRun {
        /// The prefix.
        prefix: String,
        /// Where it was looked for.
        root: String,
    },
    /// NAME is not a plain process name.
    #[error("invalid process name {0:?}: use a name of the graph, such as `core`")]
    BadName(String),
    /// No such log in the run folder.
    #[error("no log {name}.log in {dir}; its logs: {available}")]
    NoLog {
        /// The name asked for.
        name: String,
        /// The run folder.
        dir: String,
        /// The logs there.
        available: String,
    },
    /// A file could not be read, or the output written.
    #[error("{what}: {source}")]
    Io {
        /// What failed.
        what: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> LogsError {
    let what = what.into();
    move |source| LogsError::Io { what, source }
}

/// The run folder `args` asks for, looked for under `root`.
///
/// # Errors
/// [`LogsError::Prefix`], [`LogsError::NoRun`].
pub fn find_run(args: &LogsArgs, root: &Path) -> Result<PathBuf, LogsError> {
    if let Some(dir) = &args.run {
        return Ok(dir.clone());
    }
    let prefix = Prefix::resolve(args.prefix.as_deref())?;
    let runs = run_folders(root, Some(prefix.as_str()));
    runs.iter()
        .find(|r| r.running)
        .or(runs.first())
        .map(|r| r.path.clone())
        .ok_or_else(|| LogsError::NoRun {
            prefix: prefix.to_string(),
            root: root.display().to_string(),
        })
}

/// The process names with a log in `dir`, sorted.
fn log_names(dir: &Path) -> Result<Vec<String>, LogsError> {
    let entries = std::fs::read_dir(dir).map_err(io(format!("cannot list {}", dir.display())))?;
    let mut names: Vec<String> = entries
        .filter_map(Result::ok)
        .filter_map(|e| e.file_name().into_string().ok())
        .filter_map(|n| n.strip_suffix(".log").map(str::to_owned))
        .collect();
    names.sort();
    Ok(names)
}

/// Whether `name` is a plain process name: letters, digits, `_`, `-`, `.`,
/// not starting with `.` (no path, no `..`).
fn plain_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'))
}

/// Whether the run of folder `dir` still goes on.
fn dir_running(dir: &Path) -> bool {
    let pid = dir
        .file_name()
        .and_then(|n| n.to_str())
        .and_then(parse_run_name)
        .map_or(0, |(_, pid)| pid);
    is_running(dir, pid)
}

/// Runs `sge logs`, with run folders under `root` (the temp folder), writing to `out`.
///
/// # Errors
/// [`LogsError`].
pub fn print_logs(
    args: &LogsArgs,
    root: &Path,
    stop: &Stop,
    out: &mut dyn Write,
) -> Result<(), LogsError> {
    let dir = find_run(args, root)?;
    let names = log_names(&dir)?;
    let w = io("cannot write the output");
    let Some(name) = &args.name else {
        let state = if dir_running(&dir) {
            "running"
        } else {
            "finished"
        };
        writeln!(out, "run folder {} ({state})", dir.display()).map_err(w)?;
        for n in &names {
            let meta = std::fs::metadata(dir.join(format!("{n}.log")));
            let size = meta.map(|m| m.len()).unwrap_or(0);
            writeln!(out, "  {n:<16} {size:>10} bytes").map_err(io("cannot write the output"))?;
        }
        return Ok(());
    };
    if !plain_name(name) {
        return Err(LogsError::BadName(name.clone()));
    }
    if args.follow && !names.contains(name) && wait_for_log(&dir, name, stop) {
        return print_logs(args, root, stop, out);
    }
    if !names.contains(name) {
        return Err(LogsError::NoLog {
            name: name.clone(),
            dir: dir.display().to_string(),
            available: if names.is_empty() {
                "none".into()
            } else {
                names.join(", ")
            },
        });
    }
    let path = dir.join(format!("{name}.log"));
    let what = format!("cannot read {}", path.display());
    let mut file = std::fs::File::open(&path).map_err(io(what.clone()))?;
    let mut text = Vec::new();
    file.read_to_end(&mut text).map_err(io(what.clone()))?;
    out.write_all(tail(&text, args.lines)).map_err(w)?;
    if args.follow {
        follow(&mut file, text.len() as u64, &dir, stop, out, &what)?;
    }
    Ok(())
}

/// With `--follow` on a run that has not yet started the process: waits
/// (every 100 ms) until `NAME.log` appears; `false` if the run ends or
/// `stop` comes first.
fn wait_for_log(dir: &Path, name: &str, stop: &Stop) -> bool {
    let path = dir.join(format!("{name}.log"));
    while dir_running(dir) && !stop.should_stop() {
        if path.exists() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    path.exists()
}

/// The last `n` lines of `text` (a last line without a newline counts).
pub fn tail(text: &[u8], n: usize) -> &[u8] {
    if n == 0 {
        return &[];
    }
    let body = text.strip_suffix(b"\n").unwrap_or(text);
    let mut seen = 0;
    for (i, b) in body.iter().enumerate().rev() {
        if *b == b'\n' {
            seen += 1;
            if seen == n {
                return &text[i + 1..];
            }
        }
    }
    text
}

/// Prints what is appended to `file` from `offset` on, every 100 ms, until
/// `stop` or the run of `dir` ends (then what is left is printed). A log
/// that shrinks (rewritten) is printed again from its start.
fn follow(
    file: &mut std::fs::File,
    mut offset: u64,
    dir: &Path,
    stop: &Stop,
    out: &mut dyn Write,
    what: &str,
) -> Result<(), LogsError> {
    let mut buf = Vec::new();
    loop {
        let ended = !dir_running(dir);
        let len = file.metadata().map_err(io(what))?.len();
        if len < offset {
            offset = 0;
        }
        if len > offset {
            file.seek(SeekFrom::Start(offset)).map_err(io(what))?;
            buf.clear();
            file.read_to_end(&mut buf).map_err(io(what))?;
            offset += buf.len() as u64;
            out.write_all(&buf).map_err(io("cannot write the output"))?;
            out.flush().map_err(io("cannot write the output"))?;
        }
        if ended || stop.should_stop() {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Runs `sge logs` on the temp folder, printing on stdout.
///
/// # Errors
/// [`LogsError`].
pub fn command(args: &LogsArgs) -> Result<(), LogsError> {
    let stop = if args.follow {
        Stop::install_handlers().map_err(io("cannot install the SIGINT/SIGTERM handlers"))?
    } else {
        Stop::new()
    };
    let mut out = std::io::stdout().lock();
    match print_logs(args, &std::env::temp_dir(), &stop, &mut out) {
        // `sge logs core | head`: the reader has what it wanted.
        Err(LogsError::Io { source, .. }) if source.kind() == std::io::ErrorKind::BrokenPipe => {
            Ok(())
        }
        r => r,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runs::RunDirLock;

    struct Root(PathBuf);
    impl Root {
        fn new(name: &str) -> Self {
            let p = std::env::temp_dir().join(format!("sge-logs-{}-{name}", std::process::id()));
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).unwrap();
            Self(p)
        }
    }
    impl Drop for Root {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn args(name: Option<&str>) -> LogsArgs {
        LogsArgs {
            name: name.map(str::to_owned),
            prefix: Some("lg_".into()),
            follow: false,
            run: None,
            lines: 2,
        }
    }

    fn run(args: &LogsArgs, root: &Path) -> Result<String, LogsError> {
        let mut out = Vec::new();
        print_logs(args, root, &Stop::new(), &mut out)?;
        Ok(String::from_utf8(out).unwrap())
    }

    #[test]
    fn the_running_run_wins_over_newer_finished_ones_and_names_are_listed() {
        let root = Root::new("find");
        let old = root.0.join("sge-run-lg_4200001");
        let new = root.0.join("sge-run-lg_4200002");
        for (d, t) in [(&old, 100), (&new, 200)] {
            std::fs::create_dir_all(d).unwrap();
            drop(RunDirLock::acquire(d, false).unwrap());
            crate::runs::tests::started_at(d, t);
        }
        std::fs::write(old.join("core.log"), "a\nb\nc\n").unwrap();
        std::fs::write(old.join("world.log"), "w\n").unwrap();
        std::fs::write(new.join("core.log"), "new\n").unwrap();
        // The newest when none runs.
        assert_eq!(find_run(&args(None), &root.0).unwrap(), new);
        let _live = RunDirLock::acquire(&old, false).unwrap();
        assert_eq!(find_run(&args(None), &root.0).unwrap(), old);
        let list = run(&args(None), &root.0).unwrap();
        assert!(list.contains("(running)"), "{list}");
        assert!(list.contains("core") && list.contains("world"), "{list}");
        assert_eq!(run(&args(Some("core")), &root.0).unwrap(), "b\nc\n");
        let e = run(&args(Some("nope")), &root.0).unwrap_err();
        assert!(e.to_string().contains("core, world"), "{e}");
        // No path out of the run folder.
        for bad in ["../core", "/etc/passwd", ".hidden", ""] {
            let e = run(&args(Some(bad)), &root.0).unwrap_err();
            assert!(matches!(e, LogsError::BadName(_)), "{bad}: {e}");
        }
        let mut other = args(None);
        other.prefix = Some("none_".into());
        assert!(matches!(
            run(&other, &root.0).unwrap_err(),
            LogsError::NoRun { .. }
        ));
    }

    #[test]
    fn follow_waits_for_a_log_the_running_run_has_not_made_yet() {
        let root = Root::new("later");
        let dir = root.0.join("sge-run-lg_4200004");
        std::fs::create_dir_all(&dir).unwrap();
        let lock = RunDirLock::acquire(&dir, false).unwrap();
        let mut a = args(Some("core"));
        a.follow = true;
        let log = dir.join("core.log");
        let writer = std::thread::spawn(move || {
            std::fs::write(&log, "late\n").unwrap();
            drop(lock); // the run ends
        });
        // Whether the thread wrote before or after the first look: the
        // log is printed, and follow ends with the run.
        let out = run(&a, &root.0).unwrap();
        writer.join().unwrap();
        assert_eq!(out, "late\n");
    }

    #[test]
    fn tail_counts_lines() {
        assert_eq!(tail(b"a\nb\nc\n", 2), b"b\nc\n");
        assert_eq!(tail(b"a\nb\nc", 2), b"b\nc");
        assert_eq!(tail(b"a\n", 5), b"a\n");
        assert_eq!(tail(b"a\nb\n", 0), b"");
    }

    #[test]
    fn follow_prints_what_is_appended_until_the_run_ends() {
        let root = Root::new("follow");
        let dir = root.0.join("sge-run-lg_4200003");
        std::fs::create_dir_all(&dir).unwrap();
        let lock = RunDirLock::acquire(&dir, false).unwrap();
        let log = dir.join("core.log");
        std::fs::write(&log, "before\n").unwrap();
        let mut a = args(Some("core"));
        a.follow = true;
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let writer = {
            let log = log.clone();
            std::thread::spawn(move || {
                // After follow printed the tail: the first read is done
                // once the main thread saw "before" (signalled below).
                rx.recv().unwrap();
                let mut f = std::fs::OpenOptions::new().append(true).open(&log).unwrap();
                writeln!(f, "after").unwrap();
                drop(lock); // the run ends
            })
        };
        struct Signal(Option<std::sync::mpsc::Sender<()>>, Vec<u8>);
        impl Write for Signal {
            fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
                self.1.extend_from_slice(b);
                if let Some(tx) = self.0.take() {
                    let _ = tx.send(());
                }
                Ok(b.len())
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let mut out = Signal(Some(tx), Vec::new());
        print_logs(&a, &root.0, &Stop::new(), &mut out).unwrap();
        writer.join().unwrap();
        assert_eq!(String::from_utf8(out.1).unwrap(), "before\nafter\n");
    }
}
