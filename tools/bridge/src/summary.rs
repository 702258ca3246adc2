//! What a bridge did: per topic counts, its peers, the sessions refused
//! ([`crate::refusals`]), and its security; the table printed at exit and
//! the `--json` summary.

use serde::Serialize;

use crate::refusals::Snapshot;
use crate::security::SecuritySummary;
use crate::Direction;

/// Per topic: what the bridge did.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TopicCounts {
    /// The topic.
    pub topic: String,
    /// Its zenoh key.
    pub key: String,
    /// Which way.
    pub direction: Direction,
    /// `--rate`, if any.
    pub max_hz: Option<f64>,
    /// Samples forwarded (export: put on zenoh; import: published locally).
    pub forwarded: u64,
    /// Their bytes (header + payload).
    pub bytes: u64,
    /// Samples left out by the rate limit.
    pub rate_limited: u64,
    /// Samples dropped because a bounded queue was full.
    pub dropped: u64,
    /// Samples the export's subscriber lost before the bridge read them
    /// (gaps in a source's sequence numbers; the graph's safe overflow).
    pub lost: u64,
    /// Imported samples refused: wrong type, size, length or wire format.
    pub rejected: u64,
    /// Sends that failed (zenoh put, iceoryx2 loan or send).
    pub errors: u64,
    /// The last refusal or error, if any.
    pub last_error: Option<String>,
    /// Export only: the topic does not exist locally (yet); retried.
    pub waiting: bool,
}

/// What a bridge did, at its end.
#[derive(Debug, Clone, Serialize)]
pub struct BridgeSummary {
    /// The local prefix.
    pub prefix: String,
    /// This bridge's zenoh id.
    pub zenoh_id: String,
    /// Wall seconds from start to finish.
    pub seconds: f64,
    /// Per topic, in the registry's order.
    pub topics: Vec<TopicCounts>,
    /// zenoh peers connected at the end.
    pub peers: usize,
    /// The most peers connected at once while it ran (`sge bridge` looks
    /// every 50 ms; [`crate::Bridge::peers`] each time it is called).
    pub peers_max: usize,
    /// Sessions refused while it ran, both ways ([`crate::refusals`]).
    pub refusals: Snapshot,
    /// What protected it.
    pub security: SecuritySummary,
}

impl BridgeSummary {
    /// A table for a terminal.
    pub fn text(&self) -> String {
        let mut s = format!(
            "sge bridge on prefix {}: {:.1} s\n  {:<24} {:>3} {:>9} {:>12} {:>8} {:>8} {:>6} {:>8} {:>6}\n",
            self.prefix,
            self.seconds,
            "topic",
            "dir",
            "forwarded",
            "bytes",
            "rate-cut",
            "dropped",
            "lost",
            "rejected",
            "errors"
        );
        for t in &self.topics {
            s.push_str(&format!(
                "  {:<24} {:>3} {:>9} {:>12} {:>8} {:>8} {:>6} {:>8} {:>6}{}\n",
                t.topic,
                arrow(t.direction),
                t.forwarded,
                t.bytes,
                t.rate_limited,
                t.dropped,
                t.lost,
                t.rejected,
                t.errors,
                t.last_error
                    .as_ref()
                    .map(|e| format!("  last: {e}"))
                    .unwrap_or_default()
            ));
        }
        s.push_str(&refusal_line(&self.refusals, self.peers));
        s.push('\n');
        s
    }
}

/// One line: peers, and every kind of refusal (the exit table's last line).
pub fn refusal_line(r: &Snapshot, peers: usize) -> String {
    let mut s = format!(
        "  peers {peers}; sessions refused here {} (user/password {}, TLS {}); refused by the \
         peer {}; unreachable {}; access denied {}",
        r.refused_here(),
        r.auth,
        r.tls,
        r.by_peer,
        r.unreachable,
        r.acl_denied
    );
    if !r.counted {
        s.push_str(" (not counted: another tracing subscriber)");
    }
    if let Some(l) = &r.last {
        s.push_str(&format!("; last: {l}"));
    }
    s
}

/// The arrow of a direction in a table.
pub fn arrow(d: Direction) -> &'static str {
    match d {
        Direction::Export => "->",
        Direction::Import => "<-",
    }
}
