//! [`Publisher<T>`] and [`Subscriber<T>`]: the ports of a fixed-size
//! [`Topic<T>`], each paired with its port on the event service of the same
//! name.
//!
//! A publisher stamps every sample's [`SampleHeader`] (its own `sequence`
//! counter from 0, the caller's `born_at_ns`, `published_at_ns` =
//! [`now_ns`](crate::now_ns) just before sending, its `source_id`) and
//! notifies [`SAMPLE_EVENT`] after `send`, so a subscriber sleeping in a
//! WaitSet on [`Subscriber::listener`] wakes up.
//!
//! A subscriber's [`WakeMode`] says whether it can sleep: an [`Event`]
//! subscriber (the default, [`Subscriber::create`]) has a listener on the
//! event service; a [`Poll`] subscriber ([`Subscriber::create_polling`]) has
//! none and never makes a syscall to receive; an [`AnyWake`] subscriber
//! ([`Subscriber::create_with`]) has one if asked at run time. A publisher
//! notifies only the listeners that exist: with only polling subscribers on
//! a topic, `notify` finds no listener (a check of a counter in shared
//! memory) and makes no syscall, so a busy-polled hop costs what raw
//! iceoryx2's does.
//!
//! # Examples
//!
//! ```
//! use iceoryx2::prelude::*;
//! use sge_ipc::{topic, Publisher, Subscriber, TestPrefix};
//! use sge_types::Heartbeat;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-doc-pubsub", t.config())?;
//! let mut publisher = Publisher::create(&node, &topic::CORE_HEARTBEAT, 7)?;
//! let subscriber = Subscriber::create(&node, &topic::CORE_HEARTBEAT)?;
//!
//! let seq = publisher.send_copy(Heartbeat::new(sge_ipc::now_ns(), 0), sge_ipc::now_ns())?;
//! assert_eq!(seq, 0);
//!
//! // Wake on the event, then drain the samples.
//! let waitset = WaitSetBuilder::new().create::<ipc::Service>()?;
//! let guard = waitset.attach_notification(subscriber.listener())?;
//! let mut got = 0;
//! waitset.wait_and_process_once_with_timeout(
//!     |id| {
//!         if id.has_event_from(&guard) {
//!             got += subscriber.drain(|header, beat| {
//!                 assert_eq!(header.source_id, 7);
//!                 assert_eq!(beat.sequence, 0);
//!             }).unwrap_or(0);
//!         }
//!         CallbackProgression::Continue
//!     },
//!     core::time::Duration::from_secs(1),
//! )?;
//! assert_eq!(got, 1);
//! # Ok(())
//! # }
//! ```

use core::fmt::Debug;

use iceoryx2::port::listener::{Listener, ListenerCreateError};
use iceoryx2::port::notifier::{Notifier, NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::update_connections::{ConnectionFailure, UpdateConnections};
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use sge_types::SampleHeader;

use crate::topic::{Qos, Topic, EVENT_ID_MAX_VALUE, NOTIFIER_DEAD_EVENT, SAMPLE_EVENT};
use crate::IpcNode;

/// The pub-sub service of a fixed-size topic.
pub type PubSubService<T> = publish_subscribe::PortFactory<ipc::Service, T, SampleHeader>;
/// An event service (same name as its pub-sub service).
pub type EventService = event::PortFactory<ipc::Service>;
/// A received sample of a fixed-size topic (derefs to the payload;
/// `user_header()` is the [`SampleHeader`]).
pub type TopicSample<T> = Sample<ipc::Service, T, SampleHeader>;

/// Opening a topic's services failed.
#[derive(Debug, thiserror::Error)]
pub enum ServiceOpenError {
    /// The topic name is not a valid iceoryx2 service name.
    #[error("invalid service name {0:?}")]
    InvalidName(&'static str),
    /// The publish-subscribe service could not be opened or created.
    #[error("cannot open or create the publish-subscribe service {name:?}: {source:?}; {detail}")]
    PubSub {
        /// The service name.
        name: &'static str,
        /// The iceoryx2 error.
        source: PublishSubscribeOpenOrCreateError,
        /// What the existing service is like: the limits that differ from
        /// the topic's [`Qos`] (another client created it), or the likely
        /// causes when it cannot be inspected.
        detail: String,
    },
    /// The event service could not be opened or created.
    #[error("cannot open or create the event service {name:?}: {source:?}")]
    Event {
        /// The service name.
        name: &'static str,
        /// The iceoryx2 error.
        source: EventOpenOrCreateError,
    },
}

/// Creating a [`Publisher`] failed.
#[derive(Debug, thiserror::Error)]
pub enum PublisherOpenError {
    /// The services could not be opened.
    #[error(transparent)]
    Service(#[from] ServiceOpenError),
    /// The publisher port could not be created.
    #[error("cannot create a publisher on {name:?}: {source:?} (all publisher slots in use?)")]
    Publisher {
        /// The service name.
        name: &'static str,
        /// The iceoryx2 error.
        source: PublisherCreateError,
    },
    /// The notifier port could not be created.
    #[error("cannot create a notifier on {name:?}: {source:?}")]
    Notifier {
        /// The service name.
        name: &'static str,
        /// The iceoryx2 error.
        source: NotifierCreateError,
    },
}

/// Creating a [`Subscriber`] failed.
#[derive(Debug, thiserror::Error)]
pub enum SubscriberOpenError {
    /// The services could not be opened.
    #[error(transparent)]
    Service(#[from] ServiceOpenError),
    /// The subscriber port could not be created.
    #[error("cannot create a subscriber on {name:?}: {source:?} (all subscriber slots in use?)")]
    Subscriber {
        /// The service name.
        name: &'static str,
        /// The iceoryx2 error.
        source: SubscriberCreateError,
    },
    /// The listener port could not be created.
    #[error("cannot create a listener on {name:?}: {source:?}")]
    Listener {
        /// The service name.
        name: &'static str,
        /// The iceoryx2 error.
        source: ListenerCreateError,
    },
}

/// Publishing one sample failed.
#[derive(Debug, thiserror::Error)]
pub enum PublishError {
    /// No sample could be loaned (all loaned, or out of memory).
    #[error("cannot loan a sample: {0:?}")]
    Loan(LoanError),
    /// The sample could not be delivered.
    #[error("cannot send a sample: {0:?}")]
    Send(SendError),
    /// The sample was sent (its sequence number is used) but the event
    /// notification failed: sleeping subscribers wake only on the next one.
    #[error("sample {sequence} sent but the notification failed: {source:?}")]
    Notify {
        /// The sequence number of the sent sample.
        sequence: u64,
        /// The iceoryx2 error.
        source: NotifierNotifyError,
    },
    /// [`Publisher::serve_late_subscribers`]: a connection to a new
    /// subscriber failed, so it did not get the history (it gets the next
    /// sample).
    #[error("cannot connect to a new subscriber to hand it the history: {0:?}")]
    Connect(ConnectionFailure),
}

/// Opens (or creates) the publish-subscribe service of `topic` with every
/// limit of its [`Qos`].
///
/// # Errors
/// [`ServiceOpenError`] if the name is invalid or iceoryx2 refuses.
pub fn open_pubsub<T: Debug + ZeroCopySend + 'static>(
    node: &IpcNode,
    topic: &Topic<T>,
) -> Result<PubSubService<T>, ServiceOpenError> {
    let q = topic.qos;
    q.apply(
        node.service_builder(&service_name(topic.name)?)
            .publish_subscribe::<T>()
            .user_header::<SampleHeader>(),
    )
    .open_or_create()
    .map_err(|source| {
        // Inspect the existing service (opened without requirements)
        // to say which limit differs.
        let existing = service_name(topic.name).ok().and_then(|n| {
            node.service_builder(&n)
                .publish_subscribe::<T>()
                .user_header::<SampleHeader>()
                .open()
                .ok()
        });
        ServiceOpenError::PubSub {
            name: topic.name,
            source,
            detail: existing_limits(existing.as_ref().map(|s| s.static_config()), &q),
        }
    })
}

/// Why an existing pub-sub service cannot be opened with `q`: the limits in
/// which `existing` (its static config; `None`: it could not be opened
/// without requirements either) falls short of `q` (iceoryx2 needs at least
/// the requested limits, and the same overflow mode).
pub(crate) fn existing_limits(
    existing: Option<&iceoryx2::service::static_config::publish_subscribe::StaticConfig>,
    q: &Qos,
) -> String {
    let generic = "a peer with another payload type or header created it (rebuild all services \
                   from one revision), or stale files of a crashed run remain (run \
                   `sge_ipc::remove_stale_nodes`)";
    let Some(c) = existing else {
        return generic.to_string();
    };
    let mut short = Vec::new();
    for (what, theirs, ours) in [
        ("history_size", c.history_size(), q.history_size),
        (
            "subscriber_max_buffer_size",
            c.subscriber_max_buffer_size(),
            q.subscriber_max_buffer_size,
        ),
        (
            "subscriber_max_borrowed_samples",
            c.subscriber_max_borrowed_samples(),
            q.subscriber_max_borrowed_samples,
        ),
        ("max_publishers", c.max_publishers(), q.max_publishers),
        ("max_subscribers", c.max_subscribers(), q.max_subscribers),
        ("max_nodes", c.max_nodes(), q.max_nodes),
    ] {
        if theirs < ours {
            short.push(format!("{what} {theirs} (sge needs {ours})"));
        }
    }
    if c.has_safe_overflow() != q.safe_overflow {
        short.push(format!(
            "safe_overflow {} (sge needs {})",
            c.has_safe_overflow(),
            q.safe_overflow
        ));
    }
    if short.is_empty() {
        return generic.to_string();
    }
    format!(
        "another client created the topic with other limits: {}; stop it, or let it open the \
         topic with sge's limits (sge_ipc::topic)",
        short.join(", ")
    )
}

/// Opens (or creates) the event service named `name` with the limits
/// matching `qos`: notifiers = publishers, listeners = subscribers, the same
/// node limit, [`NOTIFIER_DEAD_EVENT`] when a dead notifier is removed.
///
/// # Errors
/// [`ServiceOpenError`] if the name is invalid or iceoryx2 refuses.
pub fn open_event(
    node: &IpcNode,
    name: &'static str,
    qos: &Qos,
) -> Result<EventService, ServiceOpenError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_notifiers(qos.max_publishers)
        .max_listeners(qos.max_subscribers)
        .max_nodes(qos.max_nodes)
        .event_id_max_value(EVENT_ID_MAX_VALUE)
        .notifier_dead_event(NOTIFIER_DEAD_EVENT)
        .open_or_create()
        .map_err(|source| ServiceOpenError::Event { name, source })
}

pub(crate) fn service_name(name: &'static str) -> Result<ServiceName, ServiceOpenError> {
    ServiceName::new(name).map_err(|_| ServiceOpenError::InvalidName(name))
}

/// The event service of a topic and a notifier on it that sends
/// [`SAMPLE_EVENT`] (shared by the typed and the frame publishers).
pub(crate) fn open_notifier(
    node: &IpcNode,
    name: &'static str,
    qos: &Qos,
) -> Result<(EventService, Notifier<ipc::Service>), PublisherOpenError> {
    let event = open_event(node, name, qos)?;
    let notifier = event
        .notifier_builder()
        .default_event_id(SAMPLE_EVENT)
        .create()
        .map_err(|source| PublisherOpenError::Notifier { name, source })?;
    Ok((event, notifier))
}

/// The event service of a topic and a listener on it (shared by the typed
/// and the frame subscribers).
pub(crate) fn open_listener(
    node: &IpcNode,
    name: &'static str,
    qos: &Qos,
) -> Result<(EventService, Listener<ipc::Service>), SubscriberOpenError> {
    let event = open_event(node, name, qos)?;
    let listener = event
        .listener_builder()
        .create()
        .map_err(|source| SubscriberOpenError::Listener { name, source })?;
    Ok((event, listener))
}

/// How a subscriber learns that samples arrived (sealed: [`Event`],
/// [`Poll`], [`AnyWake`]).
pub trait WakeMode: sealed::Sealed + Debug + 'static {
    /// The listener port this mode holds (`()` for [`Poll`]).
    #[doc(hidden)]
    type Port: Debug;
    /// The listener, if this subscriber has one.
    #[doc(hidden)]
    fn port_listener(port: &Self::Port) -> Option<&Listener<ipc::Service>>;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for super::Event {}
    impl Sealed for super::Poll {}
    impl Sealed for super::AnyWake {}
}

/// A subscriber that can sleep: it has a listener on the topic's event
/// service, so every publisher's `notify` wakes it (one syscall per
/// listener per sample).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Event;

/// A busy-polled subscriber: no listener, so receiving never makes a
/// syscall and publishers do not notify it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Poll;

/// A subscriber whose mode is chosen at run time
/// ([`Subscriber::create_with`]): a listener if it will sleep, none if it
/// will be polled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AnyWake;

impl WakeMode for Event {
    type Port = Listener<ipc::Service>;
    fn port_listener(port: &Self::Port) -> Option<&Listener<ipc::Service>> {
        Some(port)
    }
}

impl WakeMode for Poll {
    type Port = ();
    fn port_listener(_: &Self::Port) -> Option<&Listener<ipc::Service>> {
        None
    }
}

impl WakeMode for AnyWake {
    type Port = Option<Listener<ipc::Service>>;
    fn port_listener(port: &Self::Port) -> Option<&Listener<ipc::Service>> {
        port.as_ref()
    }
}

/// Consumes a listener's pending notifications without blocking (0 for no
/// listener: then no syscall).
pub(crate) fn clear_listener(listener: Option<&Listener<ipc::Service>>) -> u64 {
    listener.map_or(0, |l| l.try_wait(|_| {}).unwrap_or(0))
}

/// A publisher of topic `T` that stamps headers and notifies after sending.
#[derive(Debug)]
pub struct Publisher<T: Debug + ZeroCopySend + 'static> {
    name: &'static str,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, T, SampleHeader>,
    notifier: Notifier<ipc::Service>,
    sequence: u64,
    source_id: u32,
    /// This process's run identity ([`crate::run_id`]), in every header.
    run_id: u32,
    /// The topic's history size (0: nothing to hand a late subscriber).
    history_size: usize,
    /// The subscriber count [`Self::serve_late_subscribers`] last saw.
    subscribers_seen: usize,
    // Kept alive for the ports (declared last: dropped after them).
    service: PubSubService<T>,
    _event: EventService,
}

impl<T: Debug + ZeroCopySend + 'static> Publisher<T> {
    /// Opens `topic`'s services and creates a publisher (at most
    /// `publisher_max_loaned_samples` loans) and a notifier; every header
    /// carries `source_id`.
    ///
    /// # Errors
    /// [`PublisherOpenError`] if a service or port cannot be created.
    pub fn create(
        node: &IpcNode,
        topic: &Topic<T>,
        source_id: u32,
    ) -> Result<Self, PublisherOpenError> {
        let service = open_pubsub(node, topic)?;
        let (event, notifier) = open_notifier(node, topic.name, &topic.qos)?;
        let publisher = service
            .publisher_builder()
            .max_loaned_samples(topic.qos.publisher_max_loaned_samples)
            .create()
            .map_err(|source| PublisherOpenError::Publisher {
                name: topic.name,
                source,
            })?;
        Ok(Self {
            name: topic.name,
            publisher,
            notifier,
            sequence: 0,
            source_id,
            run_id: crate::run_id(),
            history_size: topic.qos.history_size,
            subscribers_seen: 0,
            service,
            _event: event,
        })
    }

    /// The service name.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Hands a subscriber that joined since the last call the topic's
    /// history now (a state topic's current value, like a ROS 2
    /// transient-local subscription), rather than at the next send:
    /// iceoryx2 delivers a publisher's history only when the publisher
    /// updates its connections, which `send` does. Call it from the
    /// publisher's loop, at least as often as a late subscriber should wait
    /// (the core calls it every step); when a subscriber came, the topic's
    /// event is notified so that a sleeping subscriber wakes and reads it.
    /// Connecting costs a check of a counter in shared memory when no
    /// subscriber came or went. Without history (`history_size` 0) it does
    /// nothing. Returns whether the subscribers changed (and were woken).
    ///
    /// # Errors
    /// [`PublishError::Connect`] (the subscriber gets the next sample), or
    /// [`PublishError::Notify`] (it got the history but was not woken).
    pub fn serve_late_subscribers(&mut self) -> Result<bool, PublishError> {
        if self.history_size == 0 {
            return Ok(false);
        }
        // Counted before connecting: a subscriber that comes in between is
        // connected now and woken at the next call.
        let subscribers = self.service.dynamic_config().number_of_subscribers();
        self.publisher
            .update_connections()
            .map_err(PublishError::Connect)?;
        let changed = subscribers != self.subscribers_seen;
        self.subscribers_seen = subscribers;
        if !changed || subscribers == 0 {
            return Ok(false);
        }
        self.notifier
            .notify()
            .map_err(|source| PublishError::Notify {
                sequence: self.sequence.saturating_sub(1),
                source,
            })?;
        Ok(true)
    }

    /// The sequence number the next sample will carry (= samples sent).
    pub fn next_sequence(&self) -> u64 {
        self.sequence
    }

    /// Sends `value` (copied once into shared memory), born at `born_at_ns`;
    /// returns its sequence number.
    ///
    /// # Errors
    /// [`PublishError`]; after `Notify` the sample was sent.
    pub fn send_copy(&mut self, value: T, born_at_ns: u64) -> Result<u64, PublishError> {
        let mut sample = self.publisher.loan_uninit().map_err(PublishError::Loan)?;
        let sequence = self.sequence;
        *sample.user_header_mut() = SampleHeader {
            run_id: self.run_id,
            ..SampleHeader::new(sequence, born_at_ns, crate::now_ns(), self.source_id)
        };
        let sample = sample.write_payload(value);
        self.finish(sample, sequence)
    }

    /// Sends a sample built in place in shared memory: the loan is
    /// initialised with `T::default()` written straight into it (for the
    /// `sge-types` payloads `Default` is a `const EMPTY`, so that is one
    /// write of the payload's size, no stack temporary and no copy of a
    /// value built elsewhere), then `fill` edits it where it lies. Build a
    /// large payload here rather than copying one in. Returns the sequence
    /// number.
    ///
    /// # Errors
    /// [`PublishError`]; after `Notify` the sample was sent.
    pub fn send_with(
        &mut self,
        born_at_ns: u64,
        fill: impl FnOnce(&mut T),
    ) -> Result<u64, PublishError>
    where
        T: Default,
    {
        let sample = self.publisher.loan_uninit().map_err(PublishError::Loan)?;
        // `write_payload` moves the value into the loan: with `Default` a
        // constant, the compiler writes it there directly.
        let mut sample = sample.write_payload(T::default());
        fill(sample.payload_mut());
        let sequence = self.sequence;
        *sample.user_header_mut() = SampleHeader {
            run_id: self.run_id,
            ..SampleHeader::new(sequence, born_at_ns, crate::now_ns(), self.source_id)
        };
        self.finish(sample, sequence)
    }

    fn finish(
        &mut self,
        sample: iceoryx2::sample_mut::SampleMut<ipc::Service, T, SampleHeader>,
        sequence: u64,
    ) -> Result<u64, PublishError> {
        sample.send().map_err(PublishError::Send)?;
        self.sequence += 1;
        self.notifier
            .notify()
            .map_err(|source| PublishError::Notify { sequence, source })?;
        Ok(sequence)
    }
}

/// A subscriber of topic `T`; in [`Event`] mode (the default) with the
/// listener of its event service, in [`Poll`] mode without (see
/// [`WakeMode`]).
#[derive(Debug)]
pub struct Subscriber<T: Debug + ZeroCopySend + 'static, M: WakeMode = Event> {
    name: &'static str,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, SampleHeader>,
    listener: M::Port,
    _service: PubSubService<T>,
    _event: Option<EventService>,
}

impl<T: Debug + ZeroCopySend + 'static> Subscriber<T, Event> {
    /// Opens `topic`'s services and creates a subscriber (buffer of
    /// `subscriber_max_buffer_size`) and a listener.
    ///
    /// # Errors
    /// [`SubscriberOpenError`] if a service or port cannot be created.
    pub fn create(node: &IpcNode, topic: &Topic<T>) -> Result<Self, SubscriberOpenError> {
        let (event, listener) = open_listener(node, topic.name, &topic.qos)?;
        Self::open(node, topic, listener, Some(event))
    }

    /// The listener to attach to a WaitSet (`attach_notification`).
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    /// Sleeps until a publisher's "sample sent" event reaches this
    /// subscriber, or `timeout` passes; `true` if an event came. Read the
    /// samples with [`drain`](Self::drain) afterwards.
    ///
    /// # Errors
    /// [`SampleWaitError`] if the listener's wait fails.
    pub fn wait(&self, timeout: core::time::Duration) -> Result<bool, SampleWaitError> {
        self.listener
            .timed_wait(|_| {}, timeout)
            .map(|n| n > 0)
            .map_err(SampleWaitError)
    }
}

/// Waiting for a sample's event failed ([`Subscriber::wait`]).
#[derive(Debug, thiserror::Error)]
#[error("waiting for a sample event failed: {0:?}")]
pub struct SampleWaitError(pub iceoryx2::port::listener::ListenerWaitError);

impl<T: Debug + ZeroCopySend + 'static> Subscriber<T, Poll> {
    /// Opens `topic`'s pub-sub service and creates a subscriber without a
    /// listener, for a busy-polling loop: publishers do not notify it and
    /// [`receive`](Self::receive) / [`drain`](Self::drain) make no syscall.
    ///
    /// # Errors
    /// [`SubscriberOpenError`] if the service or the port cannot be created.
    pub fn create_polling(node: &IpcNode, topic: &Topic<T>) -> Result<Self, SubscriberOpenError> {
        Self::open(node, topic, (), None)
    }
}

impl<T: Debug + ZeroCopySend + 'static> Subscriber<T, AnyWake> {
    /// A subscriber with a listener if `wait` (it will sleep in a WaitSet),
    /// without one if not (it will be busy-polled).
    ///
    /// # Errors
    /// [`SubscriberOpenError`] if a service or port cannot be created.
    pub fn create_with(
        node: &IpcNode,
        topic: &Topic<T>,
        wait: bool,
    ) -> Result<Self, SubscriberOpenError> {
        if wait {
            let (event, listener) = open_listener(node, topic.name, &topic.qos)?;
            Self::open(node, topic, Some(listener), Some(event))
        } else {
            Self::open(node, topic, None, None)
        }
    }

    /// The listener, if this subscriber was created to wait.
    pub fn listener(&self) -> Option<&Listener<ipc::Service>> {
        self.listener.as_ref()
    }
}

impl<T: Debug + ZeroCopySend + 'static, M: WakeMode> Subscriber<T, M> {
    fn open(
        node: &IpcNode,
        topic: &Topic<T>,
        listener: M::Port,
        event: Option<EventService>,
    ) -> Result<Self, SubscriberOpenError> {
        let service = open_pubsub(node, topic)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(topic.qos.subscriber_max_buffer_size)
            .create()
            .map_err(|source| SubscriberOpenError::Subscriber {
                name: topic.name,
                source,
            })?;
        Ok(Self {
            name: topic.name,
            subscriber,
            listener,
            _service: service,
            _event: event,
        })
    }

    /// The service name.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// `true` if this subscriber has a listener (it can sleep in a WaitSet
    /// and publishers notify it).
    pub fn has_listener(&self) -> bool {
        M::port_listener(&self.listener).is_some()
    }

    /// Consumes the pending event notifications without blocking; returns
    /// how many there were (0 without a listener, and then no syscall).
    /// Call when the WaitSet reports this listener, before draining the
    /// samples.
    pub fn clear_events(&self) -> u64 {
        clear_listener(M::port_listener(&self.listener))
    }

    /// The next sample, if any.
    ///
    /// # Errors
    /// iceoryx2's [`ReceiveError`].
    pub fn receive(&self) -> Result<Option<TopicSample<T>>, ReceiveError> {
        self.subscriber.receive()
    }

    /// Clears the pending events (if there is a listener), then calls `f`
    /// with the header and payload of every buffered sample, oldest first;
    /// returns how many.
    ///
    /// # Errors
    /// iceoryx2's [`ReceiveError`] (samples before the error were handled).
    pub fn drain(&self, mut f: impl FnMut(&SampleHeader, &T)) -> Result<usize, ReceiveError> {
        self.clear_events();
        let mut n = 0;
        while let Some(sample) = self.subscriber.receive()? {
            f(sample.user_header(), sample.payload());
            n += 1;
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests;
