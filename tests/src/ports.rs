//! Who holds which port on a running graph, seen from outside: for every
//! topic of the `sge-types` registry, the names of the nodes that have a
//! publisher and a subscriber on it, read from iceoryx2's dynamic service
//! config. A test holds this against the `publishes`/`subscribes` the graph
//! file declares.

use std::collections::{BTreeMap, BTreeSet};

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::PortFactory;
use sge_types::services;

/// The node names holding publishers and subscribers of one topic.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PortOwners {
    /// Nodes with a publisher.
    pub publishers: BTreeSet<String>,
    /// Nodes with a subscriber.
    pub subscribers: BTreeSet<String>,
}

type Ids = (Vec<UniqueNodeId>, Vec<UniqueNodeId>);

/// Opens `$name` with payload `$t` and user header `$h`; the node ids of its
/// publishers and subscribers, or `None` if the service does not exist.
macro_rules! ids_of {
    ($node:expr, $name:expr, $t:ty, $h:ty) => {{
        let ids: Option<Ids> = (|| {
            let svc = $node
                .service_builder(&$name.try_into().ok()?)
                .publish_subscribe::<$t>()
                .user_header::<$h>()
                .open()
                .ok()?;
            let mut pubs = Vec::new();
            let mut subs = Vec::new();
            svc.dynamic_config().list_publishers(|p| {
                pubs.push(p.node_id);
                CallbackProgression::Continue
            });
            svc.dynamic_config().list_subscribers(|s| {
                subs.push(s.node_id);
                CallbackProgression::Continue
            });
            Some((pubs, subs))
        })();
        ids
    }};
}

/// Every registry topic that exists in `cfg`'s prefix, with its port
/// owners by node name (`observer` names this function's own node, which
/// holds no port and is left out).
///
/// # Panics
/// If the observer node cannot be created.
pub fn port_owners(cfg: &iceoryx2::config::Config, observer: &str) -> BTreeMap<String, PortOwners> {
    let node = NodeBuilder::new()
        .name(&NodeName::new(observer).expect("valid node name"))
        .config(cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .expect("observer node");
    let mut names: BTreeMap<UniqueNodeId, String> = BTreeMap::new();
    let _ = Node::<ipc::Service>::list(cfg, |state| {
        if let NodeState::Alive(view) = state {
            if let Some(d) = view.details() {
                names.insert(*view.id(), d.name().to_string());
            }
        }
        CallbackProgression::Continue
    });
    let mut out = BTreeMap::new();
    for t in services::TOPICS {
        use sge_types::*;
        let ids = match t.service {
            services::MOCAP_FRAME => ids_of!(node, t.service, MocapFrame, SampleHeader),
            services::SPEECH_UTTERANCE => ids_of!(node, t.service, Utterance, SampleHeader),
            services::CAMERA_DETECTIONS => {
                ids_of!(node, t.service, CameraDetections, SampleHeader)
            }
            services::BELIEF_STATE => ids_of!(node, t.service, BeliefState, SampleHeader),
            services::MOTOR_COMMAND | services::SIM_ACTUATION => {
                ids_of!(node, t.service, MotorCommand, SampleHeader)
            }
            services::MOTOR_STATUS | services::SIM_ACTUATION_DONE => {
                ids_of!(node, t.service, MotorStatus, SampleHeader)
            }
            services::FACE_CUE => ids_of!(node, t.service, FaceCue, SampleHeader),
            services::LEARNER_EVENT => ids_of!(node, t.service, LearnerEvent, SampleHeader),
            services::CORE_HEARTBEAT => ids_of!(node, t.service, Heartbeat, SampleHeader),
            services::SIM_SOUND => ids_of!(node, t.service, SoundLevel, SampleHeader),
            services::SPEECH_TEXT => ids_of!(node, t.service, TextLine, SampleHeader),
            services::CORE_STEP => ids_of!(node, t.service, CoreStep, SampleHeader),
            services::CORE_TASK => ids_of!(node, t.service, TaskSummary, SampleHeader),
            services::CAMERA_FRAME | services::SIM_CAMERA_RAW => {
                ids_of!(node, t.service, [u8], CameraFrameHeader)
            }
            other => panic!("topic {other} has no type here: add it to tests/src/ports.rs"),
        };
        let Some((pubs, subs)) = ids else { continue };
        let name = |id: &UniqueNodeId| names.get(id).cloned().unwrap_or_else(|| format!("{id}"));
        out.insert(
            t.service.to_string(),
            PortOwners {
                publishers: pubs.iter().map(name).collect(),
                subscribers: subs.iter().map(name).collect(),
            },
        );
    }
    out
}
