//! `sge topic list` and `sge topic info TOPIC` (like `ros2 topic list -t`
//! and `ros2 topic info -v`): the live topics of a prefix, from iceoryx2's
//! service list, each with its type and its publisher and subscriber
//! counts; and one topic's publishers and subscribers (from the service's
//! dynamic config: the node's name, id and process), its QoS as the service
//! was created (buffer sizes, limits, history) and its types.
//!
//! Inspecting opens a topic's service and no port: the counts are the
//! graph's own, and no subscriber of ours makes a state topic hand out its
//! history. The inspector's node is left out of every list.
//!
//! # Examples
//!
//! ```
//! use sge_ipc::{topic, Publisher, TestPrefix};
//! use sge_observe::topic::{info, list};
//!
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-doc-topic", t.config()).unwrap();
//! assert!(list(&node).unwrap().is_empty());
//! let _p = Publisher::create(&node, &topic::CORE_HEARTBEAT, 3).unwrap();
//! let topics = list(&node).unwrap();
//! assert_eq!(topics.len(), 1);
//! assert_eq!(topics[0].topic, "sge/core/heartbeat");
//! assert_eq!(topics[0].type_name, "sge::Heartbeat");
//! assert_eq!((topics[0].publishers, topics[0].subscribers), (Some(1), Some(0)));
//! let d = info(&node, "sge/core/heartbeat", t.prefix().as_str()).unwrap();
//! assert_eq!(d.qos.subscriber_max_buffer_size, 4);
//! assert_eq!(d.publishers[0].node_name, "sge-doc-topic");
//! ```

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::service::static_config::message_type_details::TypeDetail;
use iceoryx2::service::static_config::messaging_pattern::MessagingPattern;
use iceoryx2::service::static_config::publish_subscribe::StaticConfig;
use serde::Serialize;
use sge_types::services;

use crate::tap::TapError;
use crate::Observer;

/// One live publish-subscribe topic of a prefix.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TopicSummary {
    /// The service name.
    pub topic: String,
    /// The payload type name as the service was created (`sge::…`).
    pub type_name: String,
    /// Publishers (`None`: not a registry topic, so not opened).
    pub publishers: Option<usize>,
    /// Subscribers, the inspector's own left out (`None`: as above).
    pub subscribers: Option<usize>,
    /// A topic of the `sge-types` registry.
    pub registry: bool,
}

/// A port (publisher or subscriber) of a topic.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct PortView {
    /// The node's name ("" if unreadable).
    pub node_name: String,
    /// The node's unique id.
    pub node_id: String,
    /// The node's process id, if readable.
    pub pid: Option<u32>,
    /// A subscriber's buffer size.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub buffer_size: Option<usize>,
}

/// A topic's QoS as the service was created.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct QosView {
    /// Samples a late subscriber receives.
    pub history_size: usize,
    /// Samples buffered per subscriber.
    pub subscriber_max_buffer_size: usize,
    /// Samples a subscriber may hold at once.
    pub subscriber_max_borrowed_samples: usize,
    /// Publishers.
    pub max_publishers: usize,
    /// Subscribers.
    pub max_subscribers: usize,
    /// Nodes.
    pub max_nodes: usize,
    /// A full buffer drops its oldest sample.
    pub safe_overflow: bool,
}

/// A type of a topic: its name, size and alignment.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TypeView {
    /// The type name.
    pub name: String,
    /// `size_of`, bytes (a slice's element).
    pub size: usize,
    /// Alignment, bytes.
    pub alignment: usize,
}

/// `sge topic info`: one topic in detail.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TopicDetails {
    /// The service name.
    pub topic: String,
    /// The payload type.
    pub payload: TypeView,
    /// The user header type.
    pub user_header: TypeView,
    /// The QoS of the service.
    pub qos: QosView,
    /// The QoS is the registry's (`sge_ipc::topic`).
    pub qos_is_the_registrys: bool,
    /// The publishers.
    pub publishers: Vec<PortView>,
    /// The subscribers (the inspector left out).
    pub subscribers: Vec<PortView>,
}

/// Why a prefix's topics could not be listed.
#[derive(Debug, thiserror::Error)]
pub enum TopicListError {
    /// iceoryx2's service list failed.
    #[error("cannot list the services of the prefix: {0}; check the permissions of /dev/shm and /tmp/iceoryx2")]
    List(String),
}

fn type_view(t: &TypeDetail) -> TypeView {
    TypeView {
        name: t.type_name().to_string(),
        size: t.size(),
        alignment: t.alignment(),
    }
}

fn qos_view(c: &StaticConfig) -> QosView {
    QosView {
        history_size: c.history_size(),
        subscriber_max_buffer_size: c.subscriber_max_buffer_size(),
        subscriber_max_borrowed_samples: c.subscriber_max_borrowed_samples(),
        max_publishers: c.max_publishers(),
        max_subscribers: c.max_subscribers(),
        max_nodes: c.max_nodes(),
        safe_overflow: c.has_safe_overflow(),
    }
}

/// The static config and the ports of an opened service.
type Opened = (StaticConfig, Vec<PortView>, Vec<PortView>);

/// Opens `$name` (payload `$p`, header `$h`) without requirements and no
/// port: its static config and ports ([`ports_of`]), `None` if it does not
/// exist with those types. (A macro: iceoryx2's `open` is one method for
/// sized payloads and another for slices.)
macro_rules! open_ports {
    ($node:expr, $name:expr, $p:ty, $h:ty) => {
        ServiceName::new($name).ok().and_then(|n| {
            $node
                .service_builder(&n)
                .publish_subscribe::<$p>()
                .user_header::<$h>()
                .open()
                .ok()
                .map(|svc| ports_of($node, &svc))
        })
    };
}

/// The static config and the ports of an opened service, the inspector's
/// node left out.
fn ports_of<P, H>(
    node: &Node<ipc::Service>,
    svc: &iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, P, H>,
) -> Opened
where
    P: std::fmt::Debug + iceoryx2::prelude::IceoryxSend + ?Sized,
    H: std::fmt::Debug + ZeroCopySend,
{
    let own = *node.id();
    let names = node_names(node.config());
    let view = |id: &iceoryx2::identifiers::UniqueNodeId, buffer_size| {
        let (node_name, pid) = names
            .iter()
            .find(|(i, _, _)| i == id)
            .map(|(_, n, p)| (n.clone(), *p))
            .unwrap_or_default();
        PortView {
            node_name,
            node_id: id.value().to_string(),
            pid,
            buffer_size,
        }
    };
    let (mut pubs, mut subs) = (Vec::new(), Vec::new());
    svc.dynamic_config().list_publishers(|p| {
        pubs.push(view(&p.node_id, None));
        CallbackProgression::Continue
    });
    svc.dynamic_config().list_subscribers(|s| {
        if s.node_id != own {
            subs.push(view(&s.node_id, Some(s.buffer_size)));
        }
        CallbackProgression::Continue
    });
    (*svc.static_config(), pubs, subs)
}

/// `(id, name, pid)` of every live node of the domain.
fn node_names(
    cfg: &iceoryx2::config::Config,
) -> Vec<(iceoryx2::identifiers::UniqueNodeId, String, Option<u32>)> {
    let mut out = Vec::new();
    let _ = Node::<ipc::Service>::list(cfg, |state| {
        if let NodeState::Alive(view) = state {
            if let Some(d) = view.details() {
                let pid = u32::try_from(d.process_id().value()).ok();
                out.push((*view.id(), d.name().to_string(), pid));
            }
        }
        CallbackProgression::Continue
    });
    out
}

/// Opens a registry topic by name with its types.
fn open_registry(node: &Node<ipc::Service>, name: &str) -> Option<Opened> {
    use sge_types::*;
    match name {
        services::MOCAP_FRAME => open_ports!(node, name, MocapFrame, SampleHeader),
        services::SPEECH_UTTERANCE => open_ports!(node, name, Utterance, SampleHeader),
        services::CAMERA_DETECTIONS => open_ports!(node, name, CameraDetections, SampleHeader),
        services::BELIEF_STATE => open_ports!(node, name, BeliefState, SampleHeader),
        services::MOTOR_COMMAND | services::SIM_ACTUATION => {
            open_ports!(node, name, MotorCommand, SampleHeader)
        }
        services::MOTOR_STATUS | services::SIM_ACTUATION_DONE => {
            open_ports!(node, name, MotorStatus, SampleHeader)
        }
        services::FACE_CUE => open_ports!(node, name, FaceCue, SampleHeader),
        services::LEARNER_EVENT => open_ports!(node, name, LearnerEvent, SampleHeader),
        services::CORE_HEARTBEAT => open_ports!(node, name, Heartbeat, SampleHeader),
        services::SIM_SOUND => open_ports!(node, name, SoundLevel, SampleHeader),
        services::SPEECH_TEXT => open_ports!(node, name, TextLine, SampleHeader),
        services::CORE_STEP => open_ports!(node, name, CoreStep, SampleHeader),
        services::CORE_TASK => open_ports!(node, name, TaskSummary, SampleHeader),
        services::CAMERA_FRAME | services::SIM_CAMERA_RAW => {
            open_ports!(node, name, [u8], CameraFrameHeader)
        }
        _ => None,
    }
}

/// Every live publish-subscribe topic of the node's prefix, sorted by
/// name, each with its type and port counts.
///
/// # Errors
/// [`TopicListError`].
pub fn list(node: &Node<ipc::Service>) -> Result<Vec<TopicSummary>, TopicListError> {
    let mut found = Vec::new();
    ipc::Service::list(node.config(), |details| {
        if let MessagingPattern::PublishSubscribe(c) = details.static_details.messaging_pattern() {
            found.push((
                details.static_details.name().as_str().to_string(),
                c.message_type_details().payload.type_name().to_string(),
            ));
        }
        CallbackProgression::Continue
    })
    .map_err(|e| TopicListError::List(format!("{e:?}")))?;
    found.sort();
    found.dedup();
    Ok(found
        .into_iter()
        .map(|(topic, type_name)| {
            let ports = open_registry(node, &topic);
            TopicSummary {
                registry: services::topic(&topic).is_some(),
                publishers: ports.as_ref().map(|(_, p, _)| p.len()),
                subscribers: ports.as_ref().map(|(_, _, s)| s.len()),
                topic,
                type_name,
            }
        })
        .collect())
}

/// One registry topic in detail.
///
/// # Errors
/// [`TapError::UnknownTopic`] (not a registry topic), or
/// [`TapError::NoSuchTopic`] (it does not exist on `prefix`, or with
/// another type).
pub fn info(
    node: &Node<ipc::Service>,
    topic: &str,
    prefix: &str,
) -> Result<TopicDetails, TapError> {
    if services::topic(topic).is_none() {
        return Err(TapError::UnknownTopic(topic.to_string()));
    }
    let (c, publishers, subscribers) =
        open_registry(node, topic).ok_or_else(|| TapError::NoSuchTopic {
            service: topic.to_string(),
            prefix: prefix.to_string(),
        })?;
    let qos = qos_view(&c);
    let registry = sge_ipc::topic::qos(topic).map(|q| QosView {
        history_size: q.history_size,
        subscriber_max_buffer_size: q.subscriber_max_buffer_size,
        subscriber_max_borrowed_samples: q.subscriber_max_borrowed_samples,
        max_publishers: q.max_publishers,
        max_subscribers: q.max_subscribers,
        max_nodes: q.max_nodes,
        safe_overflow: q.safe_overflow,
    });
    let types = c.message_type_details();
    Ok(TopicDetails {
        topic: topic.to_string(),
        payload: type_view(&types.payload),
        user_header: type_view(&types.user_header),
        qos_is_the_registrys: registry.as_ref() == Some(&qos),
        qos,
        publishers,
        subscribers,
    })
}

/// `sge topic`: the live topics of a graph.
#[derive(Debug, Clone, clap::Args)]
pub struct TopicCli {
    /// What to show.
    #[command(subcommand)]
    pub command: TopicCommand,
}

/// The verbs of `sge topic`.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum TopicCommand {
    /// The live topics of the prefix, each with its type and its publisher and subscriber counts.
    List(TopicListArgs),
    /// One topic: its publishers and subscribers (node name, id, pid), its QoS, its types.
    Info(TopicInfoArgs),
}

/// The options of `sge topic list`.
#[derive(Debug, Clone, clap::Args)]
pub struct TopicListArgs {
    /// The iceoryx2 prefix of the graph (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// One JSON array of objects instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The options of `sge topic info`.
#[derive(Debug, Clone, clap::Args)]
pub struct TopicInfoArgs {
    /// The topic (a service name of the registry, e.g. sge/belief/state).
    pub topic: String,
    /// The iceoryx2 prefix of the graph (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// One JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Why `sge topic` failed.
#[derive(Debug, thiserror::Error)]
pub enum TopicCommandError {
    /// The node.
    #[error(transparent)]
    Observer(#[from] crate::ObserverError),
    /// Listing.
    #[error(transparent)]
    List(#[from] TopicListError),
    /// The topic.
    #[error(transparent)]
    Tap(#[from] TapError),
}

fn count(n: Option<usize>) -> String {
    n.map_or_else(|| "-".into(), |n| n.to_string())
}

/// The table `sge topic list` prints.
pub fn list_text(topics: &[TopicSummary]) -> String {
    let mut out = format!("{:<26} {:<22} {:>4} {:>4}\n", "TOPIC", "TYPE", "PUB", "SUB");
    for t in topics {
        out.push_str(&format!(
            "{:<26} {:<22} {:>4} {:>4}\n",
            t.topic,
            t.type_name,
            count(t.publishers),
            count(t.subscribers)
        ));
    }
    out
}

fn ports_text(what: &str, ports: &[PortView]) -> String {
    let mut out = format!("{what}: {}\n", ports.len());
    for p in ports {
        let pid = p.pid.map_or_else(|| "?".into(), |p| p.to_string());
        let buffer = p
            .buffer_size
            .map_or_else(String::new, |b| format!(" buffer {b}"));
        out.push_str(&format!(
            "  {} (pid {pid}, node {}){buffer}\n",
            if p.node_name.is_empty() {
                "?"
            } else {
                &p.node_name
            },
            p.node_id
        ));
    }
    out
}

/// The text `sge topic info` prints.
pub fn info_text(d: &TopicDetails) -> String {
    let q = &d.qos;
    let mut out = format!(
        "topic: {}\ntype: {} ({} bytes, align {})\nuser header: {} ({} bytes)\n\
         qos: history {}, subscriber buffer {}, borrowed {}, max publishers {}, \
         max subscribers {}, max nodes {}, safe overflow {}{}\n",
        d.topic,
        d.payload.name,
        d.payload.size,
        d.payload.alignment,
        d.user_header.name,
        d.user_header.size,
        q.history_size,
        q.subscriber_max_buffer_size,
        q.subscriber_max_borrowed_samples,
        q.max_publishers,
        q.max_subscribers,
        q.max_nodes,
        if q.safe_overflow { "yes" } else { "no" },
        if d.qos_is_the_registrys {
            " (the registry's)"
        } else {
            " (NOT the registry's: sge_ipc::topic)"
        }
    );
    out.push_str(&ports_text("publishers", &d.publishers));
    out.push_str(&ports_text("subscribers", &d.subscribers));
    out
}

fn to_json<T: Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
}

/// Runs `sge topic list|info`, printing to stdout.
///
/// # Errors
/// [`TopicCommandError`].
pub fn command(cli: &TopicCli) -> Result<(), TopicCommandError> {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let name = format!("sge-topic-{}", std::process::id());
    match &cli.command {
        TopicCommand::List(a) => {
            let obs = Observer::new(&name, a.prefix.as_deref())?;
            let topics = list(obs.node())?;
            if a.json {
                println!("{}", to_json(&topics));
            } else if topics.is_empty() {
                println!("no topics on prefix {}", obs.prefix());
            } else {
                print!("{}", list_text(&topics));
            }
        }
        TopicCommand::Info(a) => {
            let obs = Observer::new(&name, a.prefix.as_deref())?;
            let d = info(obs.node(), &a.topic, obs.prefix())?;
            if a.json {
                println!("{}", to_json(&d));
            } else {
                print!("{}", info_text(&d));
            }
        }
    }
    Ok(())
}
