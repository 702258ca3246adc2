//! # sge-console
//!
//! `sge console [--prefix P] [--listen 127.0.0.1:8080]`: a web page for a
//! human teacher, served against a live `sge run` (docs/console.md).
//!
//! The page shows the puzzle box as the robot believes it
//! (`sge/belief/state`) and as the sensors report it (`sge/mocap/frame`,
//! `sge/sim/sound`), Leo's transparency cues drawn as a face
//! (`sge/face/cue`, SGE-SPEC R8 / Table 1), the behavior, drives and task
//! list (`sge/learner/event`), and a transcript of what the teacher said
//! (`sge/speech/text`) next to what the robot heard (`sge/speech/utterance`,
//! "did not parse" included). The teacher types or clicks sentences of the
//! R9 grammar of the loaded box, gives one-click feedback, points at an
//! object, and (with `--audio-socket`) talks through the browser's
//! microphone into `sge-speech`'s recognizer.
//!
//! - [`info`]: what the page needs to know of the box: objects, the
//!   grammar's sentences, the feedback sentences.
//! - [`live`]: the observer thread: taps (opened, never created), decoded
//!   samples, the latest state and the stream of page events.
//! - [`say`]: the publisher thread: text lines with their event notify,
//!   pointing acts, push-to-talk audio.
//! - [`http`]: the axum routes, every browser input validated and counted.
//!
//! The page itself (`page/`) is static HTML, JavaScript and CSS embedded in
//! the binary: no build step.
//!
//! # Examples
//!
//! ```
//! use clap::Parser;
//! use sge_console::ConsoleArgs;
//!
//! #[derive(Parser)]
//! struct Cli {
//!     #[command(flatten)]
//!     console: ConsoleArgs,
//! }
//! let cli = Cli::parse_from(["sge", "--prefix", "demo_"]);
//! assert_eq!(cli.console.listen.to_string(), "127.0.0.1:8080"); // loopback by default
//! let info = sge_console::info::BoxInfo::load(None, "Leo").unwrap();
//! assert!(info.sentences.iter().any(|s| s.text == "Leo, try to press the button"));
//! ```
#![forbid(unsafe_code)]

pub mod http;
pub mod info;
pub mod live;
pub mod say;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// `sge console`.
#[derive(Debug, Clone, clap::Args)]
pub struct ConsoleArgs {
    /// iceoryx2 prefix of the graph (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Address of the web page. Loopback by default: anyone who reaches the
    /// page can teach the robot.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub listen: SocketAddr,
    /// The box file the graph runs (its objects and grammar); default: the paper box.
    #[arg(long = "box", value_name = "FILE")]
    pub box_file: Option<PathBuf>,
    /// The robot's name in the grammar.
    #[arg(long, default_value = "Leo")]
    pub robot_name: String,
    /// Push-to-talk: the Unix socket where `sge-speech --backend sphinx
    /// --audio unix:PATH` reads audio (off without it).
    #[arg(long, value_name = "PATH")]
    pub audio_socket: Option<PathBuf>,
    /// Stop after this many seconds (default: until Ctrl-C or SIGTERM).
    #[arg(long)]
    pub seconds: Option<f64>,
}

/// Why `sge console` failed.
#[derive(Debug, thiserror::Error)]
pub enum ConsoleError {
    /// `--seconds` is not a positive number.
    #[error("--seconds must be a positive number, got {0}")]
    Seconds(f64),
    /// The box file or its grammar is unusable.
    #[error(transparent)]
    Box(#[from] info::BoxInfoError),
    /// The prefix is unusable.
    #[error(transparent)]
    Prefix(#[from] sge_ipc::PrefixError),
    /// The signal handlers could not be installed.
    #[error("cannot install the SIGINT/SIGTERM handlers: {0}")]
    Signals(#[source] std::io::Error),
    /// The observer failed.
    #[error(transparent)]
    Observe(#[from] live::ObserveError),
    /// The publisher could not start.
    #[error(transparent)]
    Say(#[from] say::SayError),
    /// The HTTP runtime could not start.
    #[error("cannot start the HTTP runtime: {0}")]
    Runtime(#[source] std::io::Error),
    /// The address cannot be bound.
    #[error("cannot listen on {addr}: {source}; pass another --listen")]
    Listen {
        /// The address.
        addr: SocketAddr,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The HTTP server failed.
    #[error("the HTTP server failed: {0}")]
    Serve(#[source] std::io::Error),
    /// The observer thread panicked.
    #[error("the observer thread panicked")]
    ObserverPanicked,
}

/// Runs `sge console` until Ctrl-C, SIGTERM or `--seconds`.
///
/// # Errors
/// [`ConsoleError`]: a bad box file or grammar, an unusable prefix, an
/// address that cannot be bound, or a failed runtime.
pub fn command(args: &ConsoleArgs) -> Result<(), ConsoleError> {
    if let Some(s) = args.seconds {
        if !(s > 0.0 && s.is_finite()) {
            return Err(ConsoleError::Seconds(s));
        }
    }
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let info = info::BoxInfo::load(args.box_file.as_deref(), &args.robot_name)?
        .with_audio(args.audio_socket.is_some());
    let prefix = sge_ipc::Prefix::resolve(args.prefix.as_deref())?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(ConsoleError::Signals)?;
    }
    let state = live::Shared::new();
    let observer = live::spawn(prefix.as_str(), Arc::clone(&state), Arc::clone(&stop))?;
    let sayer = say::spawn(prefix.as_str(), args.audio_socket.clone())?;
    let app = http::App::new(info, Arc::clone(&state), sayer);
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .enable_time()
        .build()
        .map_err(ConsoleError::Runtime)?;
    let deadline = args
        .seconds
        .map(|s| Instant::now() + Duration::from_secs_f64(s));
    let listen = args.listen;
    let counters = Arc::clone(&app.counters);
    let stop2 = Arc::clone(&stop);
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(listen)
            .await
            .map_err(|source| ConsoleError::Listen {
                addr: listen,
                source,
            })?;
        let addr = listener.local_addr().map_err(ConsoleError::Serve)?;
        if !addr.ip().is_loopback() {
            eprintln!(
                "sge console: listening on {addr}, not loopback: anyone who reaches it can teach the robot"
            );
        }
        println!(
            "sge console: http://{addr}/ (prefix {})",
            prefix.as_str()
        );
        let shutdown = async move {
            let mut tick = tokio::time::interval(Duration::from_millis(100));
            loop {
                tick.tick().await;
                if stop2.load(Ordering::Relaxed) || deadline.is_some_and(|d| Instant::now() >= d)
                {
                    break;
                }
            }
        };
        axum::serve(listener, app.router())
            .with_graceful_shutdown(shutdown)
            .await
            .map_err(ConsoleError::Serve)
    })?;
    stop.store(true, Ordering::Relaxed);
    // Open SSE streams end with the runtime.
    drop(runtime);
    let observed = observer
        .join()
        .map_err(|_| ConsoleError::ObserverPanicked)??;
    eprintln!("sge console: {}", counters.line());
    eprintln!("sge console: {observed}");
    Ok(())
}
