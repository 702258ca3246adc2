//! # sge-console
//!
//! `sge console [--prefix P] [--listen 127.0.0.1:0]`: a web page for a
//! human teacher, served against a live `sge run` (docs/console.md). It
//! prints the URL to open, with this run's access token:
//! `sge console: http://127.0.0.1:8080/?token=… (prefix sge_)`.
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
//! - [`access`]: who may use them: Host and Origin allow-lists, the token
//!   and its cookie.
//! - [`serve`]: the accept loop and its limits (timeouts, a connection
//!   cap, a bounded shutdown); [`tls`]: optional TLS.
//! - [`presence`]: whether the graph is there to hear the teacher.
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
//! assert_eq!(cli.console.listen.to_string(), "127.0.0.1:0"); // loopback, a free port by default
//! let info = sge_console::info::BoxInfo::load(None, "Leo").unwrap();
//! assert!(info.sentences.iter().any(|s| s.text == "Leo, try to press the button"));
//! ```
#![forbid(unsafe_code)]

pub mod access;
pub mod http;
pub mod info;
pub mod live;
pub mod presence;
pub mod say;
pub mod serve;
pub mod tls;

use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use access::{Access, Token};

/// `sge console`.
#[derive(Debug, Clone, clap::Args)]
pub struct ConsoleArgs {
    /// iceoryx2 prefix of the graph (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Address of the web page. Loopback and a free port by default (the
    /// URL printed at start names it), so two graphs' consoles on one
    /// machine never share a port: anyone who reaches the page with its
    /// token can teach the robot.
    #[arg(long, default_value = "127.0.0.1:0")]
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
    /// Another host name (or IP address) the page may be opened as, besides
    /// the listen address and, on loopback, localhost; repeat for more.
    #[arg(long = "allow-host", value_name = "NAME")]
    pub allow_hosts: Vec<String>,
    /// The access token from this file (only its owner may read it) instead
    /// of a new one per run; env SGE_CONSOLE_TOKEN gives one too.
    #[arg(long, value_name = "PATH")]
    pub token_file: Option<PathBuf>,
    /// No access token: any local user can then teach the robot (loopback only).
    #[arg(long, conflicts_with = "token_file")]
    pub no_token: bool,
    /// Serve TLS with this certificate chain (PEM), with --tls-key.
    #[arg(long, value_name = "PEM", requires = "tls_key")]
    pub tls_cert: Option<PathBuf>,
    /// The TLS private key (PEM), with --tls-cert.
    #[arg(long, value_name = "PEM", requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
    /// Seconds for a request head to arrive (after the connection opens or
    /// the previous response); also bounds idle keep-alive connections.
    #[arg(long, value_name = "S", default_value_t = serve::DEFAULT_HEADER_TIMEOUT.as_secs_f64())]
    pub header_timeout: f64,
    /// Seconds for a request body to arrive after its head.
    #[arg(long, value_name = "S", default_value_t = serve::DEFAULT_BODY_TIMEOUT.as_secs_f64())]
    pub body_timeout: f64,
    /// Seconds a connection may sit with nothing moving either way.
    #[arg(long, value_name = "S", default_value_t = serve::DEFAULT_IDLE_TIMEOUT.as_secs_f64())]
    pub idle_timeout: f64,
    /// The most open connections (idle ones make room for new ones).
    #[arg(long, value_name = "N", default_value_t = serve::DEFAULT_MAX_CONNECTIONS)]
    pub max_connections: usize,
    /// The largest request body, bytes (JSON bodies: at most 4096).
    #[arg(long, value_name = "BYTES", default_value_t = http::AUDIO_BODY_MAX)]
    pub max_body: usize,
}

/// Descriptors kept free beside the connections (iceoryx2, the runtime, …).
pub const RESERVED_FDS: u64 = 128;

/// Why `sge console` failed.
#[derive(Debug, thiserror::Error)]
pub enum ConsoleError {
    /// `--seconds` is not a positive number.
    #[error("--seconds must be a positive number, got {0}")]
    Seconds(f64),
    /// A limit option is out of range.
    #[error("{0}")]
    Limit(String),
    /// The access token cannot be made or read.
    #[error(transparent)]
    Token(#[from] access::TokenError),
    /// The access rules are unusable.
    #[error(transparent)]
    Access(#[from] access::AccessError),
    /// The TLS certificate or key is unusable.
    #[error(transparent)]
    Tls(#[from] tls::TlsError),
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

/// `secs` as a duration, refused unless positive and finite.
fn positive(option: &str, secs: f64) -> Result<Duration, ConsoleError> {
    if secs > 0.0 && secs.is_finite() && secs < 1e9 {
        Ok(Duration::from_secs_f64(secs))
    } else {
        Err(ConsoleError::Limit(format!(
            "{option} must be a positive number of seconds, got {secs}"
        )))
    }
}

/// The soft limit of open files of this process (`/proc/self/limits`), if known.
pub fn open_files_limit() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = text.lines().find(|l| l.starts_with("Max open files"))?;
    line.split_whitespace().nth(3)?.parse().ok()
}

/// The server's limits from the options, checked (the connection cap
/// below the file limit).
///
/// # Errors
/// [`ConsoleError::Limit`] with the option and what to do.
pub fn limits(args: &ConsoleArgs) -> Result<serve::Limits, ConsoleError> {
    let l = serve::Limits {
        header_timeout: positive("--header-timeout", args.header_timeout)?,
        body_timeout: positive("--body-timeout", args.body_timeout)?,
        idle_timeout: positive("--idle-timeout", args.idle_timeout)?,
        max_connections: args.max_connections,
        max_body: args.max_body,
    };
    if l.max_connections == 0 || l.max_body == 0 {
        return Err(ConsoleError::Limit(
            "--max-connections and --max-body must be at least 1".into(),
        ));
    }
    if let Some(files) = open_files_limit() {
        let want = l.max_connections as u64 + RESERVED_FDS;
        if want > files {
            return Err(ConsoleError::Limit(format!(
                "--max-connections {} needs {want} open files, and this process may open {files}: \
                 lower --max-connections or raise the limit (ulimit -n)",
                l.max_connections
            )));
        }
    }
    Ok(l)
}

/// Where the token came from, for the line that shows the URL.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TokenSource {
    Generated,
    File,
    Env,
    None,
}

/// The token: none with `--no-token`, else `--token-file`, else env
/// [`access::TOKEN_ENV`], else a new one.
fn token(args: &ConsoleArgs) -> Result<(Option<Token>, TokenSource), ConsoleError> {
    if args.no_token {
        return Ok((None, TokenSource::None));
    }
    if let Some(path) = &args.token_file {
        return Ok((Some(Token::from_file(path)?), TokenSource::File));
    }
    match std::env::var(access::TOKEN_ENV) {
        Ok(t) if !t.trim().is_empty() => Ok((Some(Token::parse(&t)?), TokenSource::Env)),
        _ => Ok((Some(Token::generate()?), TokenSource::Generated)),
    }
}

/// The URL to open for a console bound at `addr`: an address to listen on
/// everywhere is opened through loopback.
pub fn page_url(addr: SocketAddr, tls: bool) -> String {
    let ip = match addr.ip() {
        IpAddr::V4(v4) if v4.is_unspecified() => IpAddr::V4(Ipv4Addr::LOCALHOST),
        IpAddr::V6(v6) if v6.is_unspecified() => IpAddr::V6(Ipv6Addr::LOCALHOST),
        ip => ip,
    };
    let scheme = if tls { "https" } else { "http" };
    format!("{scheme}://{}/", SocketAddr::new(ip, addr.port()))
}

/// Says where the page is, with the token when this run made it.
fn announce(addr: SocketAddr, access: &Access, source: TokenSource, prefix: &str, tls: bool) {
    let ip = addr.ip();
    if !ip.is_loopback() {
        eprintln!(
            "sge console: listening on {addr}, not loopback: whoever has the token and reaches \
             it can teach the robot"
        );
        if !tls {
            eprintln!(
                "sge console: without --tls-cert/--tls-key the token crosses the network in \
                 clear; prefer listening on 127.0.0.1 behind an ssh tunnel"
            );
        }
    }
    let url = page_url(addr, tls);
    let shown = match (source, access.token()) {
        (TokenSource::Generated, Some(t)) => format!("{url}?token={}", t.as_str()),
        (TokenSource::File, _) => format!("{url}?token=<the token of --token-file>"),
        (TokenSource::Env, _) => format!("{url}?token=<the token of {}>", access::TOKEN_ENV),
        _ => url,
    };
    println!("sge console: {shown} (prefix {prefix})");
    if source == TokenSource::None {
        eprintln!("sge console: --no-token: every user of this machine can teach the robot");
    }
}

/// Runs `sge console` until Ctrl-C, SIGTERM or `--seconds`.
///
/// # Errors
/// [`ConsoleError`]: a bad option, box file or grammar, token or TLS file,
/// an unusable prefix, an address that cannot be bound, or a failed runtime.
pub fn command(args: &ConsoleArgs) -> Result<(), ConsoleError> {
    if let Some(s) = args.seconds {
        if !(s > 0.0 && s.is_finite()) {
            return Err(ConsoleError::Seconds(s));
        }
    }
    let limits = limits(args)?;
    let (token, source) = token(args)?;
    if token.is_none() && !args.listen.ip().is_loopback() {
        return Err(access::AccessError::NoTokenNotLoopback(args.listen).into());
    }
    let tls = match (&args.tls_cert, &args.tls_key) {
        (Some(cert), Some(key)) => Some(tls::acceptor(cert, key)?),
        _ => None,
    };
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
    let (sayer, say_thread) = say::spawn(
        prefix.as_str(),
        args.audio_socket.clone(),
        Arc::clone(&state),
    )?;
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .enable_time()
        .build()
        .map_err(ConsoleError::Runtime)?;
    let deadline = args
        .seconds
        .map(|s| Instant::now() + Duration::from_secs_f64(s));
    let counters = runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind(args.listen)
            .await
            .map_err(|source| ConsoleError::Listen {
                addr: args.listen,
                source,
            })?;
        let addr = listener.local_addr().map_err(ConsoleError::Serve)?;
        let access = Access::new(addr, &args.allow_hosts, token, tls.is_some())?;
        announce(addr, &access, source, prefix.as_str(), tls.is_some());
        let app = http::App::new(info, state, sayer, access).with_limits(limits);
        let counters = Arc::clone(&app.counters);
        let stopper = app.clone();
        let stop2 = Arc::clone(&stop);
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(Duration::from_millis(50));
            loop {
                tick.tick().await;
                if stop2.load(Ordering::Relaxed) || deadline.is_some_and(|d| Instant::now() >= d) {
                    stopper.shutdown();
                    break;
                }
            }
        });
        serve::serve(listener, app, tls).await;
        Ok::<_, ConsoleError>(counters)
    })?;
    stop.store(true, Ordering::Relaxed);
    // The runtime holds the last handles of the publisher thread: it ends
    // and removes its node.
    drop(runtime);
    let said = say_thread.join();
    let observed = observer
        .join()
        .map_err(|_| ConsoleError::ObserverPanicked)??;
    if said.is_err() {
        eprintln!("sge console: the publisher thread panicked");
    }
    eprintln!("sge console: {}", counters.line());
    eprintln!("sge console: {observed}");
    Ok(())
}
