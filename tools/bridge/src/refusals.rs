//! Sessions refused, counted from zenoh's own log events.
//!
//! zenoh's API reports only the transports that opened
//! (`peers_zid`, transport events): a session refused during its
//! handshake leaves no trace there. zenoh does log each refusal, through
//! `tracing`, from the place that refused it; the bridge installs a
//! `tracing` subscriber that counts those events and nothing else (it
//! prints none of zenoh's log, whose debug level holds the config):
//!
//! | counter | zenoh's event (target, level) |
//! |---|---|
//! | `auth` | `zenoh_transport::unicast::establishment::accept`, DEBUG, `UsrPwd extension - …` (no, or a wrong, user/password) |
//! | `tls` | `zenoh_link_tls::unicast`, WARN, the TLS accept loop's error (a handshake that failed: no, or an untrusted, certificate; not TLS at all) |
//! | `by_peer` | `zenoh::net::runtime::orchestrator`, DEBUG, `Unable to connect to configured peer …` whose reason is the peer's answer (a close message, a certificate, a TLS alert, user/password) |
//! | `unreachable` | the same event for any other reason (nobody listens there yet) |
//! | `acl_denied` | `zenoh::net::routing::interceptor::access_control`, TRACE, `… is unauthorized to Put (ingress) …` or `Delete (ingress)`: a peer's data refused (not the decisions zenoh precomputes for a key, see [`classify`]) |
//!
//! The texts are zenoh 1.10's (`Cargo.lock`); the system test
//! `tests/tests/bridge_security.rs` fails if an upgrade changes them. The
//! counters are the process's: zenoh's runtime is shared by every session
//! of a process, and its events do not say which session refused. A
//! [`crate::Bridge`] reports the change since its start.
//!
//! # Examples
//!
//! ```
//! use sge_bridge::refusals::{classify, Refusal};
//!
//! let accept = "zenoh_transport::unicast::establishment::accept";
//! let wrong = "UsrPwd extension - Recv OpenSyn. Invalid password. at accept.rs:1.";
//! assert_eq!(classify(accept, tracing::Level::DEBUG, wrong), Some(Refusal::Auth));
//! let orchestrator = "zenoh::net::runtime::orchestrator";
//! let down = "Unable to connect to configured peer tcp/127.0.0.1:7447! Connection refused";
//! assert_eq!(classify(orchestrator, tracing::Level::DEBUG, down), Some(Refusal::Unreachable));
//! ```

use std::fmt::Write as _;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

use serde::Serialize;
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::filter::Targets;
use tracing_subscriber::layer::{Context, Layer, SubscriberExt};

const ACCEPT: &str = "zenoh_transport::unicast::establishment::accept";
const TLS: &str = "zenoh_link_tls::unicast";
const ORCHESTRATOR: &str = "zenoh::net::runtime::orchestrator";
const ACL: &str = "zenoh::net::routing::interceptor::access_control";

/// A kind of refusal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// A peer's session refused here: no, or a wrong, user/password.
    Auth,
    /// A peer's TLS handshake failed here.
    Tls,
    /// Our session refused by the peer we connect to.
    ByPeer,
    /// Our connection attempt found nobody (connection refused, timeout).
    Unreachable,
    /// A message of a peer refused by the access control.
    AclDenied,
}

impl Refusal {
    fn index(self) -> usize {
        self as usize
    }

    /// The line printed at the first refusal of this kind.
    fn first_line(self, message: &str) -> Option<String> {
        let what = match self {
            Refusal::Auth => "refused a peer's session: no, or a wrong, user/password",
            Refusal::Tls => {
                "refused a peer's TLS handshake (no certificate, an untrusted one, or not TLS)"
            }
            Refusal::ByPeer => {
                "the peer refused this bridge's session (wrong --user/--password-file, a \
                 certificate it does not accept, or one of its own it cannot prove)"
            }
            Refusal::AclDenied => "access control refused a peer's message (a key not bridged)",
            Refusal::Unreachable => return None,
        };
        Some(format!("sge bridge: {what}: {message}"))
    }
}

/// Which refusal a zenoh log event is, if any (the table of the module
/// docs).
pub fn classify(target: &str, level: Level, message: &str) -> Option<Refusal> {
    if target.starts_with(ACCEPT) && message.contains("UsrPwd extension") {
        return Some(Refusal::Auth);
    }
    if target.starts_with(TLS) && level == Level::WARN {
        return Some(Refusal::Tls);
    }
    if target.starts_with(ORCHESTRATOR)
        && message.starts_with("Unable to connect to configured peer")
    {
        let m = message.to_ascii_lowercase();
        let answered = [
            "close message",
            "certificate",
            "alert",
            "usrpwd",
            "handshake",
        ]
        .iter()
        .any(|s| m.contains(s));
        return Some(if answered {
            Refusal::ByPeer
        } else {
            Refusal::Unreachable
        });
    }
    if target.starts_with(ACL) {
        return acl_line(message);
    }
    None
}

std::thread_local! {
    /// This thread is inside zenoh's `compute_keyexpr_cache` of the
    /// ingress access control.
    static PRECOMPUTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// One event of zenoh's access control: `Some(AclDenied)` for a peer's
/// put or delete refused. zenoh logs one line per decision, and also
/// precomputes every kind of decision for a key the peer declares
/// ("caching permissions for `K`", then Query, Reply, Put, Delete, …,
/// Declare Liveliness Subscriber, on the same thread): those lines are
/// no message of the peer, and are skipped. Egress decisions are ours.
fn acl_line(message: &str) -> Option<Refusal> {
    if message.starts_with("ACL (ingress): caching permissions for") {
        PRECOMPUTING.set(true);
        return None;
    }
    let cached = message.starts_with("Using cached result:");
    if !cached && PRECOMPUTING.get() {
        if message.contains("Declare Liveliness Subscriber (ingress)") {
            PRECOMPUTING.set(false);
        }
        return None;
    }
    let data = ["Put (ingress)", "Delete (ingress)"]
        .iter()
        .any(|m| message.contains(&format!(" is unauthorized to {m} ")));
    data.then_some(Refusal::AclDenied)
}

struct Counts {
    n: [AtomicU64; 5],
    /// The message of the last refusal (not of `Unreachable`).
    last: Mutex<Option<String>>,
}

static COUNTS: Counts = Counts {
    n: [const { AtomicU64::new(0) }; 5],
    last: Mutex::new(None),
};

/// The process's refusals so far (or since a [`Snapshot::since`] base).
#[derive(Debug, Clone, Default, Serialize, PartialEq, Eq)]
pub struct Snapshot {
    /// Peers' sessions refused here for their user/password.
    pub auth: u64,
    /// Peers' TLS handshakes refused here.
    pub tls: u64,
    /// Our sessions the peer refused.
    pub by_peer: u64,
    /// Our connection attempts that found nobody.
    pub unreachable: u64,
    /// Peers' messages the access control refused.
    pub acl_denied: u64,
    /// zenoh's message of the last refusal (not of `unreachable`).
    pub last: Option<String>,
    /// `false` if the counting subscriber could not be installed (another
    /// `tracing` subscriber was first): the counts are then all 0.
    pub counted: bool,
}

impl Snapshot {
    /// Peers' sessions refused here: `auth + tls`.
    pub fn refused_here(&self) -> u64 {
        self.auth + self.tls
    }

    /// The counts since `base`.
    pub fn since(&self, base: &Snapshot) -> Snapshot {
        Snapshot {
            auth: self.auth - base.auth,
            tls: self.tls - base.tls,
            by_peer: self.by_peer - base.by_peer,
            unreachable: self.unreachable - base.unreachable,
            acl_denied: self.acl_denied - base.acl_denied,
            last: (self.auth != base.auth
                || self.tls != base.tls
                || self.by_peer != base.by_peer
                || self.acl_denied != base.acl_denied)
                .then(|| self.last.clone())
                .flatten(),
            counted: self.counted,
        }
    }
}

/// The counts now.
pub fn snapshot() -> Snapshot {
    let n = |k: Refusal| COUNTS.n[k.index()].load(Ordering::Relaxed);
    let last = COUNTS.last.lock().ok().and_then(|l| l.clone());
    Snapshot {
        auth: n(Refusal::Auth),
        tls: n(Refusal::Tls),
        by_peer: n(Refusal::ByPeer),
        unreachable: n(Refusal::Unreachable),
        acl_denied: n(Refusal::AclDenied),
        last,
        counted: INSTALLED.get().copied().unwrap_or(false),
    }
}

fn count(kind: Refusal, message: String) {
    let before = COUNTS.n[kind.index()].fetch_add(1, Ordering::Relaxed);
    if before == 0 {
        if let Some(line) = kind.first_line(&message) {
            eprintln!("{line}");
        }
    }
    if kind != Refusal::Unreachable {
        if let Ok(mut l) = COUNTS.last.lock() {
            *l = Some(message);
        }
    }
}

/// The message of an event, at most 512 bytes of it.
#[derive(Default)]
struct Message(String);

impl Visit for Message {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.0, "{value:?}");
            keep(&mut self.0, 512);
        }
    }
}

/// zenoh's message without its source location (` at /…/file.rs:N.`)
/// and the link's debug dump (` on: TransportLinkUnicast { … }`).
fn tidy(message: &str) -> String {
    let mut m = message;
    for cut in [" at /", " on: TransportLinkUnicast"] {
        if let Some(i) = m.find(cut) {
            m = &m[..i];
        }
    }
    m.to_string()
}

/// Cuts `s` to at most `max` bytes, on a character boundary.
fn keep(s: &mut String, max: usize) {
    if s.len() > max {
        let mut end = max;
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        s.truncate(end);
    }
}

struct Counter;

impl<S: Subscriber> Layer<S> for Counter {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let meta = event.metadata();
        let mut m = Message::default();
        event.record(&mut m);
        if let Some(kind) = classify(meta.target(), *meta.level(), &m.0) {
            count(kind, tidy(&m.0));
        }
    }
}

static INSTALLED: OnceLock<bool> = OnceLock::new();
static WARNED: AtomicBool = AtomicBool::new(false);

/// Installs the counting subscriber as the process's `tracing` default
/// (once; later calls return the first result). Only the four targets of
/// the table reach it, at their levels: every other event of zenoh is
/// disabled at its call site. `false` (with one warning on stderr) if
/// another subscriber was installed first.
pub fn install() -> bool {
    let ok = *INSTALLED.get_or_init(|| {
        let targets = Targets::new()
            .with_target(ACCEPT, Level::DEBUG)
            .with_target(TLS, Level::WARN)
            .with_target(ORCHESTRATOR, Level::DEBUG)
            .with_target(ACL, Level::TRACE);
        let subscriber = tracing_subscriber::registry().with(Counter.with_filter(targets));
        tracing::subscriber::set_global_default(subscriber).is_ok()
    });
    if !ok && !WARNED.swap(true, Ordering::Relaxed) {
        eprintln!(
            "sge bridge: warning: another tracing subscriber is installed: refused sessions are \
             not counted"
        );
    }
    ok
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zenohs_refusals_are_told_from_its_other_events() {
        let d = Level::DEBUG;
        for (target, level, message, want) in [
            (ACCEPT, d, "UsrPwd extension - Recv OpenSyn. Invalid password. at usrpwd.rs:424.", Some(Refusal::Auth)),
            (ACCEPT, d, "UsrPwd extension - Recv InitSyn. Expected extension. at usrpwd.rs:380.", Some(Refusal::Auth)),
            (ACCEPT, d, "New transport link accepted from a to b", None),
            (TLS, Level::WARN, "peer sent no certificates. Hint: increase the system open file limit.", Some(Refusal::Tls)),
            (TLS, d, "Accepted TLS connection on 127.0.0.1:1", None),
            (
                ORCHESTRATOR,
                d,
                "Unable to connect to configured peer tls/127.0.0.1:1! Received a close message (reason GENERIC) in response to an OpenSyn on: x. Retry in 1s.",
                Some(Refusal::ByPeer),
            ),
            (
                ORCHESTRATOR,
                d,
                "Unable to connect to configured peer tls/127.0.0.1:1! Can not create a new TLS link bound to \"localhost\": invalid peer certificate: UnknownIssuer",
                Some(Refusal::ByPeer),
            ),
            (
                ORCHESTRATOR,
                d,
                "Unable to connect to configured peer tcp/127.0.0.1:1! Can not create a new TCP link bound to 127.0.0.1:1: Connection refused (os error 111)",
                Some(Refusal::Unreachable),
            ),
            (ORCHESTRATOR, d, "Successfully connected to configured peer tcp/127.0.0.1:1", None),
            (ACL, Level::TRACE, "ab12 on Interface(lo) is unauthorized to Put (ingress) on sge/belief/*", Some(Refusal::AclDenied)),
            (ACL, Level::TRACE, "ab12 on Interface(lo) is unauthorized to Query (ingress) on sge/belief/*", None),
            (ACL, Level::TRACE, "Using cached result: ab12 is unauthorized to Put (ingress) on sge/**", Some(Refusal::AclDenied)),
            (ACL, Level::TRACE, "Using cached result: ab12 is authorized to Put (ingress) on sge/belief/state", None),
            (ACL, Level::TRACE, "ab12 on Interface(lo) is unauthorized to Declare Liveliness Subscriber (egress) on sge/belief/state", None),
            ("zenoh::api::session", d, "UsrPwd extension - Recv OpenSyn. Invalid password.", None),
        ] {
            assert_eq!(classify(target, level, message), want, "{target}: {message}");
        }
    }

    #[test]
    fn access_controls_precomputed_decisions_are_no_peers_messages() {
        let line = |m: &str| classify(ACL, Level::TRACE, m);
        let pre = |action: &str| {
            format!(
                "ab12 on Interface(lo) is unauthorized to {action} (ingress) on sge/belief/state"
            )
        };
        assert_eq!(
            line("ACL (ingress): caching permissions for `sge/belief/state` ..."),
            None
        );
        for action in [
            "Query",
            "Reply",
            "Put",
            "Delete",
            "Declare/Undeclare Subscriber",
            "Liveliness Query",
        ] {
            assert_eq!(line(&pre(action)), None, "{action}");
        }
        assert_eq!(line("ab12 on Interface(lo) is authorized to Declare Liveliness Subscriber (ingress) on sge/belief/state"), None);
        // Then the peer's own messages count again.
        assert_eq!(
            line("Using cached result: ab12 is unauthorized to Put (ingress) on sge/belief/state"),
            Some(Refusal::AclDenied)
        );
        assert_eq!(line(&pre("Delete")), Some(Refusal::AclDenied));
        // Egress decisions are ours.
        let egress = "ACL (egress): caching permissions for `x` ...";
        assert_eq!(line(egress), None);
        assert_eq!(
            line("ab12 on Interface(lo) is unauthorized to Put (egress) on x"),
            None
        );
    }

    #[test]
    fn a_bridge_sees_the_counts_since_its_start() {
        let base = Snapshot {
            auth: 2,
            unreachable: 5,
            last: Some("old".into()),
            counted: true,
            ..Snapshot::default()
        };
        let now = Snapshot {
            auth: 3,
            tls: 1,
            unreachable: 9,
            last: Some("new".into()),
            ..base.clone()
        };
        let d = now.since(&base);
        assert_eq!(
            (d.auth, d.tls, d.unreachable, d.refused_here()),
            (1, 1, 4, 2)
        );
        assert_eq!(d.last.as_deref(), Some("new"));
        // Only unreachable attempts since: no refusal to show.
        let quiet = Snapshot {
            unreachable: 6,
            ..base.clone()
        };
        assert_eq!(quiet.since(&base).last, None);
    }

    #[test]
    fn messages_lose_zenohs_source_locations_and_link_dumps() {
        assert_eq!(
            tidy("UsrPwd extension - Recv OpenSyn. Invalid password. at /root/.cargo/x/usrpwd.rs:424."),
            "UsrPwd extension - Recv OpenSyn. Invalid password."
        );
        assert_eq!(
            tidy("Unable to connect to configured peer tls/localhost:1! Received a close message (reason GENERIC) in response to an OpenSyn on: TransportLinkUnicast { link: x } at /root/y.rs:1."),
            "Unable to connect to configured peer tls/localhost:1! Received a close message (reason GENERIC) in response to an OpenSyn"
        );
    }

    #[test]
    fn a_message_is_kept_to_512_bytes_on_a_character() {
        let mut m = "é".repeat(400);
        keep(&mut m, 512);
        assert_eq!(m, "é".repeat(256));
        let mut odd = format!("x{}", "é".repeat(400));
        keep(&mut odd, 512);
        assert_eq!(odd.len(), 511);
        let mut short = "short".to_string();
        keep(&mut short, 512);
        assert_eq!(short, "short");
    }
}
