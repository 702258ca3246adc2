//! # sge-bridge
//!
//! `sge bridge`: chosen topics of the local iceoryx2 graph to and from
//! zenoh key expressions, so `sge echo`, `sge record`, a console or a
//! camera service run on a second machine (docs/hosts.md).
//!
//! ```text
//! sge bridge [--prefix P] [--export sge/belief/**,…] [--import sge/camera/frame,…]
//!            [--listen tls/0.0.0.0:7447 | --connect tls/HOST:7447]
//!            [--tls-cert PEM --tls-key PEM --tls-ca PEM [--tls-client-auth]]
//!            [--user NAME --password-file FILE] [--credentials-file FILE] [--insecure]
//!            [--rate sge/camera/frame=5 …] [--key-prefix NS] [--seconds N] [--json PATH]
//! ```
//!
//! - **Who may connect** ([`security`]): TLS on `tls/` endpoints (mutual
//!   with `--tls-client-auth`), zenoh's user/password authentication, and
//!   zenoh's access control limited to the bridged keys. An endpoint that
//!   is not loopback (or `--scout`) without authentication is refused
//!   unless `--insecure`; loopback needs nothing. Refused sessions are
//!   counted ([`refusals`]) in the stats and the summary.
//! - **Direction is explicit.** `--export` topics go local → zenoh,
//!   `--import` topics zenoh → local; a topic in both lists is refused
//!   (it would loop), so a bridge never re-exports what it imported. The
//!   lists are zenoh key expressions matched against the registry
//!   (`sge_types::services::TOPICS`): `sge/belief/**`, `sge/*/frame`, or a
//!   topic's name; one that matches no topic is refused.
//! - **Key expressions**: a topic's zenoh key is its service name
//!   (`sge/belief/state`), under `--key-prefix NS` if given
//!   (`NS/sge/belief/state`).
//! - **Bytes unchanged**: the user header and payload exactly as in shared
//!   memory (the header's sequence, source and times too), with a text
//!   attachment naming the registry type ([`envelope`]). An importer refuses
//!   and counts a sample whose type, size or length does not fit.
//! - **Rates**: `--rate TOPIC=HZ` forwards at most HZ samples a second of
//!   that topic (in either direction); the rest are counted.
//! - **Never blocks the graph**: the exporter is one more subscriber
//!   (iceoryx2's safe overflow: a slow bridge loses its own oldest
//!   samples, counted from sequence gaps); exported samples go through a
//!   bounded queue to a zenoh sender thread, imported ones through a
//!   bounded queue to the publishing thread; a full queue drops the newest
//!   and counts it.
//! - Imports publish with the topic's `sge_ipc::topic` QoS and notify its
//!   event service like every publisher of the graph (the ports of
//!   `sge replay`); on a prefix where no graph runs they create the
//!   services with that QoS.
//! - An export whose (fixed-size) topic does not exist locally yet creates
//!   it with that QoS and subscribes at once, so a publisher that comes
//!   later and sends straight away (a console's first sentence, `sge speech
//!   say`) loses nothing; a frame topic waits for its publisher (retried
//!   every half second, `waiting` in the counts).
//!
//! # Examples
//!
//! ```
//! use sge_bridge::{plan, BridgeError, Direction};
//!
//! let routes = plan(&["sge/belief/**".into()], &["sge/speech/text".into()], &[]).unwrap();
//! assert_eq!(routes.len(), 2);
//! assert_eq!(routes[0].info.service, "sge/belief/state");
//! assert_eq!(routes[0].direction, Direction::Export);
//! assert_eq!(routes[1].direction, Direction::Import);
//! // One topic both ways would loop: refused.
//! let err = plan(&["sge/belief/state".into()], &["sge/belief/**".into()], &[]).unwrap_err();
//! assert!(matches!(err, BridgeError::BothWays(_)), "{err}");
//! ```
#![forbid(unsafe_code)]

pub mod bench;
mod config;
pub mod envelope;
mod forward;
pub mod refusals;
pub mod security;
pub mod summary;

#[cfg(test)]
mod tests;

use std::path::PathBuf;
use std::time::Duration;

use serde::Serialize;
use sge_types::services::{TopicInfo, TOPICS};
use zenoh::key_expr::KeyExpr;

pub use forward::{Bridge, BridgeOptions};
pub use summary::{BridgeSummary, TopicCounts};

/// Why a bridge could not start or run.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// A `--export` / `--import` / `--rate` pattern is not a key expression.
    #[error("{pattern:?} is not a zenoh key expression: {reason}")]
    Pattern {
        /// The pattern.
        pattern: String,
        /// zenoh's reason.
        reason: String,
    },
    /// A pattern matches no registry topic.
    #[error("{0:?} matches no topic; the topics are: {list}", list = sge_observe::tap::topic_names().join(", "))]
    NoTopic(String),
    /// A topic is both exported and imported.
    #[error(
        "{0} is in --export and --import: a bridge forwards a topic one way only (both ways would \
         loop)"
    )]
    BothWays(&'static str),
    /// A `--rate` that is not `TOPIC=HZ` with HZ > 0, or names no bridged topic.
    #[error("--rate {0}")]
    Rate(String),
    /// Nothing to bridge, or no way to reach a peer.
    #[error("{0}")]
    Usage(String),
    /// The security options refuse the command line: an endpoint that is
    /// not loopback without authentication, or an inconsistent set of
    /// `--tls-*` / `--user` / `--password-file` / `--credentials-file`.
    /// `sge` exits 2 (usage) on it.
    #[error("{0}")]
    Insecure(String),
    /// The prefix.
    #[error(transparent)]
    Prefix(#[from] sge_ipc::PrefixError),
    /// zenoh refused the config or the session.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// An iceoryx2 port of the bridge could not be created.
    #[error("{0}")]
    Port(String),
    /// A thread of the bridge failed or panicked.
    #[error("bridge thread: {0}")]
    Thread(String),
    /// Writing the summary.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
}

impl BridgeError {
    /// The command line is refused ([`BridgeError::Insecure`]): the exit
    /// code is usage's.
    pub fn is_usage(&self) -> bool {
        matches!(self, Self::Insecure(_))
    }
}

/// Which way a topic goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Local iceoryx2 → zenoh.
    Export,
    /// zenoh → local iceoryx2.
    Import,
}

/// One bridged topic.
#[derive(Debug, Clone, Copy)]
pub struct Route {
    /// The registry entry.
    pub info: &'static TopicInfo,
    /// Which way.
    pub direction: Direction,
    /// At most this many samples a second (`--rate`).
    pub max_hz: Option<f64>,
}

impl Route {
    /// The shortest interval between two forwarded samples.
    pub fn min_interval(&self) -> Option<Duration> {
        self.max_hz.map(|hz| Duration::from_secs_f64(1.0 / hz))
    }
}

fn key_expr(pattern: &str) -> Result<KeyExpr<'static>, BridgeError> {
    KeyExpr::try_from(pattern.to_string()).map_err(|e| BridgeError::Pattern {
        pattern: pattern.into(),
        reason: e.to_string(),
    })
}

fn matching(pattern: &str) -> Result<Vec<&'static TopicInfo>, BridgeError> {
    let ke = key_expr(pattern)?;
    let mut out = Vec::new();
    for t in TOPICS {
        if ke.includes(&key_expr(t.service)?) {
            out.push(t);
        }
    }
    if out.is_empty() {
        return Err(BridgeError::NoTopic(pattern.into()));
    }
    Ok(out)
}

/// Parses one `--rate TOPIC=HZ`.
///
/// # Errors
/// [`BridgeError::Rate`].
pub fn parse_rate(text: &str) -> Result<(String, f64), BridgeError> {
    let (topic, hz) = text
        .split_once('=')
        .ok_or_else(|| BridgeError::Rate(format!("{text:?}: expected TOPIC=HZ")))?;
    let hz: f64 = hz
        .trim()
        .parse()
        .map_err(|_| BridgeError::Rate(format!("{text:?}: {hz:?} is not a number")))?;
    if !(hz > 0.0 && hz.is_finite()) {
        return Err(BridgeError::Rate(format!("{text:?}: HZ must be > 0")));
    }
    Ok((topic.trim().to_string(), hz))
}

/// The routes of `--export`, `--import` and `--rate` (patterns as in the
/// module docs), in the registry's order.
///
/// # Errors
/// [`BridgeError`]: a bad pattern, one matching nothing, a topic both
/// ways, a rate for a topic not bridged.
pub fn plan(
    export: &[String],
    import: &[String],
    rates: &[(String, f64)],
) -> Result<Vec<Route>, BridgeError> {
    let mut dir: Vec<(&'static TopicInfo, Direction)> = Vec::new();
    for (list, d) in [(export, Direction::Export), (import, Direction::Import)] {
        for p in list {
            for info in matching(p)? {
                match dir.iter().find(|(i, _)| i.service == info.service) {
                    Some((_, other)) if *other != d => {
                        return Err(BridgeError::BothWays(info.service))
                    }
                    Some(_) => {}
                    None => dir.push((info, d)),
                }
            }
        }
    }
    let mut routes: Vec<Route> = TOPICS
        .iter()
        .filter_map(|t| {
            dir.iter()
                .find(|(i, _)| i.service == t.service)
                .map(|(info, d)| Route {
                    info,
                    direction: *d,
                    max_hz: None,
                })
        })
        .collect();
    for (pattern, hz) in rates {
        let hit = matching(pattern).map_err(|e| BridgeError::Rate(format!("{pattern}: {e}")))?;
        let mut any = false;
        for r in routes
            .iter_mut()
            .filter(|r| hit.iter().any(|h| h.service == r.info.service))
        {
            r.max_hz = Some(*hz);
            any = true;
        }
        if !any {
            return Err(BridgeError::Rate(format!(
                "{pattern}={hz}: no bridged topic matches (add it to --export or --import)"
            )));
        }
    }
    Ok(routes)
}

/// The options of `sge bridge`.
#[derive(Debug, Clone, clap::Args)]
pub struct BridgeArgs {
    /// The iceoryx2 prefix of the local graph (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Topics to send to zenoh (key expressions over the registry, comma-separated: sge/belief/**,sge/face/cue).
    #[arg(long, value_delimiter = ',')]
    pub export: Vec<String>,
    /// Topics to receive from zenoh and publish locally (same form).
    #[arg(long, value_delimiter = ',')]
    pub import: Vec<String>,
    /// A zenoh endpoint to listen on (tls/0.0.0.0:7447, tcp/127.0.0.1:7447); repeatable.
    #[arg(long)]
    pub listen: Vec<String>,
    /// A zenoh endpoint to connect to (tls/HOST:7447, tcp/127.0.0.1:7447); repeatable.
    #[arg(long)]
    pub connect: Vec<String>,
    /// At most HZ samples a second of TOPIC (TOPIC=HZ; repeatable).
    #[arg(long = "rate")]
    pub rates: Vec<String>,
    /// Put every key under this zenoh prefix (NS/sge/...): several robots on one zenoh network.
    #[arg(long)]
    pub key_prefix: Option<String>,
    /// Find peers by zenoh's multicast scouting and gossip too (needs authentication; off by default: only --listen/--connect).
    #[arg(long)]
    pub scout: bool,
    /// Samples each bounded queue (export → zenoh, zenoh → import) holds before it drops.
    #[arg(long, default_value_t = 16)]
    pub queue: usize,
    /// Stop after this many seconds (default: until Ctrl-C).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Print a stats line every this many seconds on stderr (0: never).
    #[arg(long, default_value_t = 5.0)]
    pub stats_every: f64,
    /// Write the summary (per topic counts) as JSON here at exit.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// TLS, user/password, --insecure.
    #[command(flatten)]
    pub security: security::SecurityArgs,
}

/// Runs `sge bridge` until `--seconds` or a signal; prints the summary.
///
/// # Errors
/// [`BridgeError`].
pub fn command(args: &BridgeArgs) -> Result<BridgeSummary, BridgeError> {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let rates = args
        .rates
        .iter()
        .map(|r| parse_rate(r))
        .collect::<Result<Vec<_>, _>>()?;
    let routes = plan(&args.export, &args.import, &rates)?;
    let (security, warnings) = security::Security::from_args(&args.security)?;
    for w in warnings {
        eprintln!("sge bridge: warning: {w}");
    }
    let prefix = sge_ipc::Prefix::resolve(args.prefix.as_deref())?;
    let stop = sge_ipc::Stop::install_handlers().map_err(|source| BridgeError::Io {
        path: "signal handlers".into(),
        source,
    })?;
    let opts = BridgeOptions {
        prefix: prefix.as_str().to_string(),
        routes,
        listen: args.listen.clone(),
        connect: args.connect.clone(),
        key_prefix: args.key_prefix.clone(),
        scout: args.scout,
        queue: args.queue,
        security,
    };
    let mut bridge = Bridge::start(&opts, stop.clone())?;
    eprintln!("{}", bridge.banner());
    let t0 = std::time::Instant::now();
    let every = (args.stats_every > 0.0).then(|| Duration::from_secs_f64(args.stats_every));
    let mut next_stats = every.map(|e| t0 + e);
    let end = args
        .seconds
        .map(|s| t0 + Duration::from_secs_f64(s.max(0.0)));
    while stop.count() == 0 && end.is_none_or(|e| std::time::Instant::now() < e) {
        bridge.check_threads()?;
        // Samples the peers for `peers_max`.
        bridge.peers();
        std::thread::sleep(Duration::from_millis(50));
        if let (Some(n), Some(e)) = (next_stats, every) {
            if std::time::Instant::now() >= n {
                eprintln!("{}", bridge.stats_line());
                next_stats = Some(n + e);
            }
        }
    }
    stop.request();
    let summary = bridge.finish()?;
    print!("{}", summary.text());
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&summary).unwrap_or_default();
        std::fs::write(path, text).map_err(|source| BridgeError::Io {
            path: path.display().to_string(),
            source,
        })?;
    }
    Ok(summary)
}
