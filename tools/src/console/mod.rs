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
//! use sge_tools::console::ConsoleArgs;
//!
//! #[derive(Parser)]
//! struct Cli {
//!     #[command(flatten)]
//!     console: ConsoleArgs,
//! }
//! let cli = Cli::parse_from(["sge", "--prefix", "demo_"]);
//! assert_eq!(cli.console.listen.to_string(), "127.0.0.1:8080"); // loopback by default
//! let info = sge_tools::console::info::BoxInfo::load(None, "Leo").unwrap();
//! assert!(info.sentences.iter().any(|s| s.text == "Leo, try to press the button"));
//! ```

pub mod http;
pub mod info;
pub mod live;
pub mod say;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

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

/// Runs `sge console` until Ctrl-C, SIGTERM or `--seconds`.
///
/// # Errors
/// A bad box file or grammar, an unusable prefix, an address that cannot be
/// bound, or a failed runtime.
pub fn command(args: &ConsoleArgs) -> Result<()> {
    if let Some(s) = args.seconds {
        anyhow::ensure!(
            s > 0.0 && s.is_finite(),
            "--seconds must be a positive number, got {s}"
        );
    }
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let info = info::BoxInfo::load(args.box_file.as_deref(), &args.robot_name)?
        .with_audio(args.audio_socket.is_some());
    let prefix = sge_ipc::Prefix::resolve(args.prefix.as_deref())?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("installing the SIGINT/SIGTERM handlers")?;
    }
    let state = live::Shared::new();
    let observer = live::spawn(prefix.as_str(), Arc::clone(&state), Arc::clone(&stop))?;
    let sayer = say::spawn(prefix.as_str(), args.audio_socket.clone())?;
    let app = http::App::new(info, Arc::clone(&state), sayer);
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .enable_time()
        .build()
        .context("starting the HTTP runtime")?;
    let deadline = args
        .seconds
        .map(|s| Instant::now() + Duration::from_secs_f64(s));
    let listen = args.listen;
    let counters = Arc::clone(&app.counters);
    let stop2 = Arc::clone(&stop);
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(listen)
            .await
            .with_context(|| format!("cannot listen on {listen}"))?;
        let addr = listener.local_addr()?;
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
            .context("the HTTP server failed")
    })?;
    stop.store(true, Ordering::Relaxed);
    // Open SSE streams end with the runtime.
    drop(runtime);
    let observed = observer
        .join()
        .map_err(|_| anyhow::anyhow!("the observer thread panicked"))??;
    eprintln!("sge console: {}", counters.line());
    eprintln!("sge console: {observed}");
    Ok(())
}
