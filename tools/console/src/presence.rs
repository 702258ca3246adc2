//! Whether the graph is there to hear the teacher. A sentence published on
//! a topic that nobody reads is lost, so before the console publishes (and
//! every [`PROBE_PERIOD`] for the page) it asks iceoryx2 who subscribes to
//! the two topics it publishes on: `sge/speech/text` (read by the graph's
//! speech service; the page is "connected" when something reads it) and
//! `sge/speech/utterance` (read by the core; pointing needs it). Only
//! subscribers of live nodes count, and not the console's own
//! ([`CONSOLE_NODES`]: its observer taps both topics). The services are
//! opened, never created, and not kept open.
//!
//! # Examples
//!
//! ```
//! use sge_console::presence::probe;
//!
//! let t = sge_ipc::TestPrefix::new();
//! let node = sge_ipc::node("sge-console-say", t.config()).unwrap();
//! let alone = probe(&node, t.prefix().as_str());
//! assert!(!alone.connected());
//! assert!(alone.why.contains("sge/speech/text"), "{}", alone.why);
//! ```

use std::collections::BTreeSet;
use std::fmt::Debug;
use std::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::PortFactory;
use sge_ipc::topic::Topic;
use sge_ipc::{topic, IpcNode};
use sge_types::SampleHeader;

/// How often the publisher thread asks whether the graph is there.
pub const PROBE_PERIOD: Duration = Duration::from_millis(500);
/// The console's own node names: their subscribers are not the graph.
pub const CONSOLE_NODES: [&str; 2] = ["sge-console", crate::say::SAY_NODE];

/// Who listens on the console's two topics.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Listeners {
    /// Subscribers of the graph on `sge/speech/text`.
    pub text: usize,
    /// Subscribers of the graph on `sge/speech/utterance`.
    pub utterance: usize,
    /// Why nothing reads `sge/speech/text` (empty when something does).
    pub why: String,
    /// Why nothing reads `sge/speech/utterance` (empty when something does).
    pub why_not_pointing: String,
}

impl Listeners {
    /// The graph hears the teacher's sentences (`sge/speech/text` has a
    /// reader): what the page shows as connected. Pointing also needs
    /// `utterance` (a console behind a one-way bridge has sentences only,
    /// docs/hosts.md).
    pub fn connected(&self) -> bool {
        self.text > 0
    }
}

/// Subscribers on `topic` of live nodes that are not the console's;
/// `Err`: the topic cannot be opened (does not exist, most often).
fn graph_subscribers<T: Debug + ZeroCopySend + 'static>(
    node: &IpcNode,
    topic: &Topic<T>,
) -> Result<usize, String> {
    let name = ServiceName::new(topic.name).map_err(|e| format!("{e:?}"))?;
    let service = node
        .service_builder(&name)
        .publish_subscribe::<T>()
        .user_header::<SampleHeader>()
        .open()
        .map_err(|e| format!("{e:?}"))?;
    let mut graph_nodes = BTreeSet::new();
    service
        .nodes(|state| {
            if let NodeState::Alive(view) = &state {
                let ours = view
                    .details()
                    .as_ref()
                    .is_some_and(|d| CONSOLE_NODES.contains(&d.name().as_str()));
                if !ours {
                    graph_nodes.insert(*view.id());
                }
            }
            CallbackProgression::Continue
        })
        .map_err(|e| format!("{e:?}"))?;
    let mut n = 0;
    service.dynamic_config().list_subscribers(|s| {
        if graph_nodes.contains(&s.node_id) {
            n += 1;
        }
        CallbackProgression::Continue
    });
    Ok(n)
}

/// Who of the graph on `prefix` listens, through `node`.
pub fn probe(node: &IpcNode, prefix: &str) -> Listeners {
    let explain = |name: &str, r: &Result<usize, String>| -> String {
        let what = match r {
            Ok(0) => format!("nothing reads {name}"),
            Ok(_) => return String::new(),
            Err(_) => format!("{name} does not exist"),
        };
        format!("no graph on prefix {prefix}: {what} (is `sge run --prefix {prefix}` running?)")
    };
    let text = graph_subscribers(node, &topic::SPEECH_TEXT);
    let utterance = graph_subscribers(node, &topic::SPEECH_UTTERANCE);
    Listeners {
        why: explain(topic::SPEECH_TEXT.name, &text),
        why_not_pointing: explain(topic::SPEECH_UTTERANCE.name, &utterance),
        text: text.unwrap_or(0),
        utterance: utterance.unwrap_or(0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sge_ipc::{Subscriber, TestPrefix};

    #[test]
    fn only_the_graphs_live_subscribers_count() {
        let t = TestPrefix::new();
        let prefix = t.prefix().as_str();
        let say = sge_ipc::node(crate::say::SAY_NODE, t.config()).unwrap();
        assert_eq!(probe(&say, prefix).text, 0);
        // The console's own observer taps both topics: not the graph.
        let console = sge_ipc::node("sge-console", t.config()).unwrap();
        let _tap_text = Subscriber::create(&console, &topic::SPEECH_TEXT).unwrap();
        let _tap_utt = Subscriber::create(&console, &topic::SPEECH_UTTERANCE).unwrap();
        let l = probe(&say, prefix);
        assert_eq!((l.text, l.utterance), (0, 0), "{l:?}");
        assert!(l.why.contains("nothing reads sge/speech/text"), "{}", l.why);
        // The speech service reads the text: connected, pointing not yet.
        let speech = sge_ipc::node("sge-speech", t.config()).unwrap();
        let text = Subscriber::create(&speech, &topic::SPEECH_TEXT).unwrap();
        let l = probe(&say, prefix);
        assert_eq!((l.text, l.utterance), (1, 0));
        assert!(l.connected() && l.why.is_empty(), "{l:?}");
        assert!(
            l.why_not_pointing
                .contains("nothing reads sge/speech/utterance"),
            "{}",
            l.why_not_pointing
        );
        // And the core the utterances: pointing too.
        let core = sge_ipc::node("sge-core", t.config()).unwrap();
        let utt = Subscriber::create(&core, &topic::SPEECH_UTTERANCE).unwrap();
        let l = probe(&say, prefix);
        assert_eq!((l.text, l.utterance), (1, 1), "{l:?}");
        assert!(l.why_not_pointing.is_empty());
        // The speech service goes away: not connected again.
        drop(text);
        drop(speech);
        assert_eq!(probe(&say, prefix).text, 0);
        drop(utt);
    }
}
