//! The topology of a process graph: `sge run --check` validates the
//! connections the graph declares, and `sge graph --dot` draws them.
//!
//! A graph declares, per process, the topics it `publishes` and
//! `subscribes` to, each with its payload type (see [`crate::graph`]). The
//! check holds them against the `sge-types` registry
//! ([`sge_types::services::TOPICS`]) and the QoS table of `sge-ipc`
//! ([`sge_ipc::topic::qos`]):
//! - every topic is one of the registry's ([`Problem::UnknownTopic`]);
//! - every declared type is the registry's type of that topic
//!   ([`Problem::TypeMismatch`]);
//! - in every condition (SELF, GUIDE), every subscription that is not
//!   `optional` has a publisher among the processes started in that
//!   condition ([`Problem::Dangling`]);
//! - no topic has more publishers or subscribers than its QoS allows
//!   ([`Problem::TooManyPorts`]), and no process declares a port twice
//!   ([`Problem::DuplicatePort`]).
//!
//! # Examples
//!
//! ```
//! use sge_launch::check::{check, Problem};
//! use sge_launch::graph::Graph;
//!
//! // The shipped graph is whole.
//! assert!(check(&Graph::default_graph().unwrap()).is_ok());
//!
//! // The core listens for mocap frames, but nobody publishes them.
//! let g = Graph::parse(r#"
//!     [[process]]
//!     name = "core"
//!     binary = "sge-core"
//!     subscribes = [{ topic = "sge/mocap/frame", type = "sge::MocapFrame" }]
//! "#).unwrap();
//! let report = check(&g);
//! assert!(matches!(&report.problems[0], Problem::Dangling { topic, .. } if topic == "sge/mocap/frame"));
//! assert!(report.to_string().contains("nobody publishes sge/mocap/frame"));
//! ```

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::{self, Write as _};

use sge_types::services::{self, PayloadKind, TopicInfo};

use crate::graph::{Condition, Graph, Port, ProcessSpec};

/// The conditions a graph is checked in.
const CONDITIONS: [Condition; 2] = [Condition::SelfLearning, Condition::Guide];

/// One thing wrong with a graph's connections.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Problem {
    /// A port names a topic the registry does not know.
    UnknownTopic {
        /// The process.
        process: String,
        /// The topic as written.
        topic: String,
    },
    /// A port's type is not the registry's type of its topic.
    TypeMismatch {
        /// The process.
        process: String,
        /// The topic.
        topic: String,
        /// The type the graph declares.
        declared: String,
        /// The registry's type.
        expected: String,
    },
    /// A required subscription has no publisher in some condition.
    Dangling {
        /// The subscribing process.
        process: String,
        /// The topic.
        topic: String,
        /// The conditions in which nobody publishes it.
        conditions: Vec<Condition>,
    },
    /// More publishers or subscribers than the topic's QoS allows.
    TooManyPorts {
        /// The topic.
        topic: String,
        /// `publishers` or `subscribers`.
        kind: &'static str,
        /// The processes.
        processes: Vec<String>,
        /// The QoS limit.
        max: usize,
    },
    /// A process declares the same topic twice in one list.
    DuplicatePort {
        /// The process.
        process: String,
        /// The topic.
        topic: String,
    },
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Problem::UnknownTopic { process, topic } => write!(
                f,
                "process {process:?}: unknown topic {topic:?} (not in the sge-types registry; \
                 `sge graph --topics` lists the known ones)"
            ),
            Problem::TypeMismatch {
                process,
                topic,
                declared,
                expected,
            } => write!(
                f,
                "process {process:?}: topic {topic} carries {expected}, the graph says {declared}"
            ),
            Problem::Dangling {
                process,
                topic,
                conditions,
            } => {
                let c: Vec<&str> = conditions.iter().map(|c| c.name()).collect();
                write!(
                    f,
                    "process {process:?} subscribes to {topic}, but nobody publishes {topic} in {} \
                     (add a publisher, or mark the subscription optional = true)",
                    c.join(" and ")
                )
            }
            Problem::TooManyPorts {
                topic,
                kind,
                processes,
                max,
            } => write!(
                f,
                "topic {topic}: {} {kind} ({}) but its QoS allows {max}",
                processes.len(),
                processes.join(", ")
            ),
            Problem::DuplicatePort { process, topic } => {
                write!(f, "process {process:?} declares {topic} twice")
            }
        }
    }
}

/// What [`check`] found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CheckReport {
    /// Everything wrong, in graph order.
    pub problems: Vec<Problem>,
    /// Topics published in the graph that no process of it subscribes to
    /// (fine: tools, recorders and the supervisor read them), for the record.
    pub unread: Vec<String>,
    /// Processes checked.
    pub processes: usize,
    /// Connections (publisher → subscriber pairs) in the GUIDE condition.
    pub connections: usize,
}

impl CheckReport {
    /// No problem found.
    pub fn is_ok(&self) -> bool {
        self.problems.is_empty()
    }
}

impl fmt::Display for CheckReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_ok() {
            write!(
                f,
                "graph ok: {} processes, {} connections",
                self.processes, self.connections
            )?;
            if !self.unread.is_empty() {
                write!(f, "; read outside the graph: {}", self.unread.join(", "))?;
            }
            return Ok(());
        }
        writeln!(f, "graph has {} problem(s):", self.problems.len())?;
        for p in &self.problems {
            writeln!(f, "  - {p}")?;
        }
        Ok(())
    }
}

/// The type name a graph file uses for a topic's payload: the registry's
/// type name, or `[u8]` for a slice of `u8`.
pub fn registry_type(info: &TopicInfo) -> String {
    match info.payload_kind {
        PayloadKind::Fixed => info.payload.type_name.to_string(),
        PayloadKind::Slice => format!("[{}]", info.payload.type_name),
    }
}

fn check_ports(p: &ProcessSpec, ports: &[Port], out: &mut Vec<Problem>) {
    let mut seen = BTreeSet::new();
    for port in ports {
        if !seen.insert(port.topic.as_str()) {
            out.push(Problem::DuplicatePort {
                process: p.name.clone(),
                topic: port.topic.clone(),
            });
        }
        match services::topic(&port.topic) {
            None => out.push(Problem::UnknownTopic {
                process: p.name.clone(),
                topic: port.topic.clone(),
            }),
            Some(info) => {
                let expected = registry_type(info);
                if port.type_name != expected {
                    out.push(Problem::TypeMismatch {
                        process: p.name.clone(),
                        topic: port.topic.clone(),
                        declared: port.type_name.clone(),
                        expected,
                    });
                }
            }
        }
    }
}

/// Checks a graph's connections; see the module docs for the rules.
pub fn check(graph: &Graph) -> CheckReport {
    let mut problems = Vec::new();
    for p in &graph.processes {
        check_ports(p, &p.publishes, &mut problems);
        check_ports(p, &p.subscribes, &mut problems);
    }
    // Dangling subscriptions, per condition; one problem per subscription.
    let mut dangling: BTreeMap<(usize, usize), Vec<Condition>> = BTreeMap::new();
    for cond in CONDITIONS {
        let published: BTreeSet<&str> = graph
            .processes_for(cond)
            .flat_map(|p| p.publishes.iter().map(|q| q.topic.as_str()))
            .collect();
        for (pi, p) in graph.processes.iter().enumerate() {
            if p.only_in.is_some_and(|c| c != cond) {
                continue;
            }
            for (si, s) in p.subscribes.iter().enumerate() {
                if !s.optional && !published.contains(s.topic.as_str()) {
                    dangling.entry((pi, si)).or_default().push(cond);
                }
            }
        }
    }
    for ((pi, si), conditions) in dangling {
        let p = &graph.processes[pi];
        problems.push(Problem::Dangling {
            process: p.name.clone(),
            topic: p.subscribes[si].topic.clone(),
            conditions,
        });
    }
    // Port counts against the QoS, in the condition that starts the most.
    for cond in CONDITIONS {
        let mut pubs: BTreeMap<&str, Vec<String>> = BTreeMap::new();
        let mut subs: BTreeMap<&str, Vec<String>> = BTreeMap::new();
        for p in graph.processes_for(cond) {
            for q in &p.publishes {
                pubs.entry(&q.topic).or_default().push(p.name.clone());
            }
            for q in &p.subscribes {
                subs.entry(&q.topic).or_default().push(p.name.clone());
            }
        }
        for (kind, map) in [("publishers", &pubs), ("subscribers", &subs)] {
            for (topic, processes) in map {
                let Some(qos) = sge_ipc::topic::qos(topic) else {
                    continue;
                };
                let max = if kind == "publishers" {
                    qos.max_publishers
                } else {
                    qos.max_subscribers
                };
                let problem = Problem::TooManyPorts {
                    topic: topic.to_string(),
                    kind,
                    processes: processes.clone(),
                    max,
                };
                if processes.len() > max && !problems.contains(&problem) {
                    problems.push(problem);
                }
            }
        }
    }
    let (unread, connections) = wiring(graph, Condition::Guide);
    CheckReport {
        problems,
        unread,
        processes: graph.processes.len(),
        connections,
    }
}

/// Topics published but not subscribed to in `cond`, and the number of
/// publisher → subscriber pairs.
fn wiring(graph: &Graph, cond: Condition) -> (Vec<String>, usize) {
    let procs: Vec<&ProcessSpec> = graph.processes_for(cond).collect();
    let mut unread = BTreeSet::new();
    let mut connections = 0;
    for p in &procs {
        for q in &p.publishes {
            let readers = procs
                .iter()
                .filter(|s| s.subscribes.iter().any(|x| x.topic == q.topic))
                .count();
            if readers == 0 {
                unread.insert(q.topic.clone());
            }
            connections += readers;
        }
    }
    (unread.into_iter().collect(), connections)
}

/// The graph in Graphviz DOT: processes as boxes, topics as ellipses
/// labelled with their type, an edge per publication and subscription.
/// Processes started in one condition only are dashed and say so; optional
/// subscriptions are dashed edges.
///
/// ```
/// use sge_launch::{check::dot, graph::Graph};
/// let d = dot(&Graph::default_graph().unwrap());
/// assert!(d.starts_with("digraph sge {"));
/// assert!(d.contains("\"p:vicon\" -> \"t:sge/mocap/frame\""));
/// assert!(d.contains("\"t:sge/mocap/frame\" -> \"p:core\""));
/// ```
pub fn dot(graph: &Graph) -> String {
    let mut s = String::from("digraph sge {\n  rankdir=LR;\n  node [fontname=\"Helvetica\"];\n");
    let esc = |x: &str| x.replace('\\', "\\\\").replace('"', "\\\"");
    for p in &graph.processes {
        let (style, note) = match p.only_in {
            Some(c) => (", style=dashed", format!("\\n(only {})", c.name())),
            None => ("", String::new()),
        };
        let _ = writeln!(
            s,
            "  \"p:{n}\" [shape=box, label=\"{n}\\n{b}{note}\"{style}];",
            n = esc(&p.name),
            b = esc(&p.binary),
        );
    }
    let mut topics: BTreeMap<&str, &str> = BTreeMap::new();
    for p in &graph.processes {
        for q in p.publishes.iter().chain(&p.subscribes) {
            topics.insert(&q.topic, &q.type_name);
        }
    }
    for (t, ty) in &topics {
        let _ = writeln!(
            s,
            "  \"t:{t}\" [shape=ellipse, label=\"{t}\\n{ty}\"];",
            t = esc(t),
            ty = esc(ty)
        );
    }
    for p in &graph.processes {
        for q in &p.publishes {
            let _ = writeln!(s, "  \"p:{}\" -> \"t:{}\";", esc(&p.name), esc(&q.topic));
        }
        for q in &p.subscribes {
            let style = if q.optional { " [style=dashed]" } else { "" };
            let _ = writeln!(
                s,
                "  \"t:{}\" -> \"p:{}\"{style};",
                esc(&q.topic),
                esc(&p.name)
            );
        }
    }
    s.push_str("}\n");
    s
}

/// Every topic of the registry with its graph-file type, one per line.
pub fn topic_list() -> String {
    let mut s = String::new();
    for t in services::TOPICS {
        let _ = writeln!(s, "{:<24} {}", t.service, registry_type(t));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph(text: &str) -> Graph {
        Graph::parse(text).unwrap()
    }

    #[test]
    fn the_shipped_graph_is_whole_and_declares_every_service() {
        let g = Graph::default_graph().unwrap();
        let r = check(&g);
        assert!(r.is_ok(), "{r}");
        assert!(r.connections >= 15, "{r}");
        // Every process declares at least one connection.
        for p in &g.processes {
            assert!(
                !p.publishes.is_empty() || !p.subscribes.is_empty(),
                "{} declares no topic",
                p.name
            );
        }
        // Every topic of the registry that a service of ours uses appears.
        let used: BTreeSet<&str> = g
            .processes
            .iter()
            .flat_map(|p| p.publishes.iter().chain(&p.subscribes))
            .map(|q| q.topic.as_str())
            .collect();
        for t in services::TOPICS {
            assert!(used.contains(t.service), "{} not in the graph", t.service);
        }
    }

    #[test]
    fn a_dangling_subscription_is_named_with_its_conditions() {
        let g = graph(
            r#"
            [[process]]
            name = "teacher"
            binary = "sge-teacher"
            only_in = "guide"
            publishes = [{ topic = "sge/speech/text", type = "sge::TextLine" }]
            [[process]]
            name = "speech"
            binary = "sge-speech"
            subscribes = [{ topic = "sge/speech/text", type = "sge::TextLine" }]
        "#,
        );
        let r = check(&g);
        assert_eq!(
            r.problems,
            [Problem::Dangling {
                process: "speech".into(),
                topic: "sge/speech/text".into(),
                conditions: vec![Condition::SelfLearning],
            }]
        );
        assert!(r
            .to_string()
            .contains("nobody publishes sge/speech/text in self"));
        // Optional: fine in both.
        let g = graph(
            r#"
            [[process]]
            name = "speech"
            binary = "sge-speech"
            subscribes = [{ topic = "sge/speech/text", type = "sge::TextLine", optional = true }]
        "#,
        );
        assert!(check(&g).is_ok());
    }

    #[test]
    fn unknown_topics_wrong_types_and_duplicates_are_problems() {
        let g = graph(
            r#"
            [[process]]
            name = "a"
            binary = "x"
            publishes = [
                { topic = "sge/mocap/frames", type = "sge::MocapFrame" },
                { topic = "sge/camera/frame", type = "sge::CameraFrame" },
                { topic = "sge/belief/state", type = "sge::BeliefState" },
                { topic = "sge/belief/state", type = "sge::BeliefState" },
            ]
        "#,
        );
        let r = check(&g);
        assert_eq!(r.problems.len(), 3, "{r}");
        assert!(
            matches!(&r.problems[0], Problem::UnknownTopic { topic, .. } if topic == "sge/mocap/frames")
        );
        assert!(
            matches!(&r.problems[1], Problem::TypeMismatch { expected, .. } if expected == "[u8]")
        );
        assert!(matches!(&r.problems[2], Problem::DuplicatePort { .. }));
    }

    #[test]
    fn more_publishers_than_the_qos_allows_is_a_problem() {
        // Camera frames allow one publisher.
        let g = graph(
            r#"
            [[process]]
            name = "a"
            binary = "x"
            publishes = [{ topic = "sge/camera/frame", type = "[u8]" }]
            [[process]]
            name = "b"
            binary = "y"
            publishes = [{ topic = "sge/camera/frame", type = "[u8]" }]
        "#,
        );
        let r = check(&g);
        assert_eq!(r.problems.len(), 1, "{r}");
        assert!(r
            .to_string()
            .contains("2 publishers (a, b) but its QoS allows 1"));
    }

    #[test]
    fn unknown_port_fields_are_rejected_at_parse() {
        let e = Graph::parse(
            "[[process]]\nname=\"a\"\nbinary=\"x\"\npublishes=[{ topic=\"sge/belief/state\", type=\"sge::BeliefState\", optional=true }]",
        )
        .unwrap_err();
        assert!(e.to_string().contains("optional"), "{e}");
    }

    #[test]
    fn dot_draws_every_process_topic_and_edge() {
        let g = Graph::default_graph().unwrap();
        let d = dot(&g);
        for p in &g.processes {
            assert!(
                d.contains(&format!("\"p:{}\" [shape=box", p.name)),
                "{}",
                p.name
            );
            for q in &p.publishes {
                assert!(d.contains(&format!("\"p:{}\" -> \"t:{}\";", p.name, q.topic)));
            }
            for q in &p.subscribes {
                assert!(d.contains(&format!("\"t:{}\" -> \"p:{}\"", q.topic, p.name)));
            }
        }
        assert!(d.contains("(only guide)"));
        assert!(d.trim_end().ends_with('}'));
    }
}
