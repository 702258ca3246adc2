//! `sge-ipc`: the only crate of the SGE runtime that knows iceoryx2 QoS.
//!
//! - [`Prefix`] and [`node`]: the domain of a process (`--prefix`, else env
//!   `SGE_IOX2_PREFIX`, else `sge_`) as an iceoryx2 [`Config`](iceoryx2::config::Config)
//!   with `global.prefix` set, and a named node in it; the config is built
//!   in code ([`base_config`]: no "No config file was loaded" warning).
//! - [`topic`]: the QoS table; one [`Topic<T>`](topic::Topic) constant per
//!   fixed-size topic (service name, payload type, every limit), and the two
//!   [`FrameTopic`](topic::FrameTopic)s of camera frames.
//! - [`Publisher<T>`] / [`Subscriber<T>`]: a topic's ports plus its event
//!   service of the same name; the publisher stamps
//!   [`SampleHeader`](sge_types::SampleHeader) (sequence, `born_at_ns`,
//!   `published_at_ns`, `source_id`) and notifies after `send`; an [`Event`]
//!   subscriber exposes its listener for a WaitSet, a [`Poll`] one has none
//!   (no syscall to receive, and publishers do not notify it).
//! - [`FramePublisher`] / [`FrameSubscriber`]: `[u8]` camera frames with a
//!   [`CameraFrameHeader`](sge_types::CameraFrameHeader), written in loaned
//!   memory, PowerOfTwo growth, deliberately small buffers.
//! - [`now_ns`]: `CLOCK_MONOTONIC` nanoseconds, shared by all processes.
//! - [`list_nodes`]: the nodes of a domain, alive or dead.
//! - [`remove_stale_nodes`], [`is_prefix_file`], [`prefix_files`],
//!   [`remove_prefix_files`], [`TestPrefix`]: cleanup after crashes and
//!   tests, each prefix's files matched by iceoryx2's exact shapes.
//! - [`Stop`]: the one stop signal of every process.
//! - [`service`]: the skeleton of every service process: [`SetupError`],
//!   [`open_node`], [`init_tracing`], the [`Stop`] signal and the
//!   [`WaitLoop`] (the WaitSet loop calling the service's step).
//!
//! `iceoryx2` is re-exported ([`iceoryx2`]) so services use exactly this
//! version for WaitSets and the like.
//!
//! # Examples
//!
//! A sensor publishes, a consumer sleeps in a WaitSet until the sample
//! arrives:
//!
//! ```
//! use iceoryx2::prelude::*;
//! use sge_ipc::{topic, Prefix, Publisher, Subscriber};
//! use sge_types::{FixedStr, MocapFrame, RigidBody};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! // In a binary: `Prefix::resolve(args.prefix.as_deref())?`.
//! # let test = sge_ipc::TestPrefix::new();
//! # let prefix: &Prefix = test.prefix();
//! let config = prefix.config();
//! let node = sge_ipc::node("sge-vicon", &config)?;
//! let mut mocap = Publisher::create(&node, &topic::MOCAP_FRAME, 1)?;
//! let consumer = Subscriber::create(&node, &topic::MOCAP_FRAME)?;
//!
//! let born = sge_ipc::now_ns(); // e.g. UDP packet arrival
//! mocap.send_with(born, |frame: &mut MocapFrame| {
//!     frame.frame_number = 1;
//!     let _ = frame.try_push(RigidBody::new(
//!         FixedStr::new("slider").unwrap(),
//!         [30.0, 0.0, 0.0],
//!         [0.0, 0.0, 0.0, 1.0],
//!         [0.0, 0.0, 0.0],
//!     ));
//! })?;
//!
//! let waitset = WaitSetBuilder::new().create::<ipc::Service>()?;
//! let guard = waitset.attach_notification(consumer.listener())?;
//! let mut bodies = 0;
//! waitset.wait_and_process_once_with_timeout(
//!     |id| {
//!         if id.has_event_from(&guard) {
//!             let _ = consumer.drain(|header, frame| {
//!                 assert_eq!(header.born_at_ns, born);
//!                 bodies += frame.bodies().len();
//!             });
//!         }
//!         CallbackProgression::Continue
//!     },
//!     core::time::Duration::from_secs(1),
//! )?;
//! assert_eq!(bodies, 1);
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]
// Only the clock calls into libc (clock_gettime); it allows itself.
#![deny(unsafe_code)]

pub mod base_config;
pub mod cleanup;
pub mod clock;
pub mod frame;
pub mod nodes;
pub mod prefix;
pub mod pubsub;
pub mod realtime;
pub mod run_id;
pub mod service;
pub mod stop;
pub mod test_prefix;
pub mod topic;

pub use iceoryx2;

pub use cleanup::{
    is_prefix_file, prefix_files, remove_prefix_files, remove_stale_nodes, StaleCleanup,
};
pub use clock::now_ns;
pub use frame::{FrameInfo, FramePublisher, FrameSubscriber};
pub use nodes::{list_nodes, NodeInfo, NodeListError};
pub use prefix::{
    config_for, iox2_config_toml, node, IpcNode, NodeCreateError, Prefix, PrefixError,
    DEFAULT_PREFIX, PREFIX_ENV,
};
pub use pubsub::{
    AnyWake, Event, Poll, PublishError, Publisher, PublisherOpenError, SampleWaitError,
    ServiceOpenError, Subscriber, SubscriberOpenError, TopicSample, WakeMode,
};
pub use run_id::{new_run_id, run_id, run_id_from, RUN_ID_ENV};
pub use service::{exit_code, init_tracing, open_node, LoopEnd, SetupError, WaitLoop, Wake};
pub use stop::Stop;
pub use test_prefix::TestPrefix;
