//! Camera frames: [`FramePublisher`] and [`FrameSubscriber`] of a
//! [`FrameTopic`] (`sge/camera/frame`, `sge/sim/camera_raw`): a `[u8]` slice
//! payload with a [`CameraFrameHeader`] user header, written in place in
//! loaned shared memory (true zero-copy).
//!
//! Memory is pre-allocated for the worst case, so the buffers are small on
//! purpose ([`Qos::frames`](crate::topic::Qos::frames): one subscriber
//! buffer, one loan, two subscribers). The publisher's
//! `initial_max_slice_len` is the caller's (e.g. `640 × 480 × 3`); a larger
//! frame makes iceoryx2 grow the segment with
//! [`AllocationStrategy::PowerOfTwo`].
//!
//! # Examples
//!
//! ```
//! use sge_ipc::{topic, FrameInfo, FramePublisher, FrameSubscriber, TestPrefix};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = TestPrefix::new();
//! let node = sge_ipc::node("sge-doc-frames", t.config())?;
//! let info = FrameInfo::rgb3(4, 2, 9);
//! let mut publisher = FramePublisher::create(&node, &topic::CAMERA_FRAME, info.len(), 0)?;
//! let subscriber = FrameSubscriber::create(&node, &topic::CAMERA_FRAME)?;
//!
//! // Loan, write the pixels in shared memory, send.
//! let sample = publisher.loan(info.len())?;
//! let sample = sample.write_from_fn(|i| (i % 251) as u8);
//! publisher.send(sample, info, sge_ipc::now_ns())?;
//!
//! let frame = subscriber.receive()?.expect("a frame");
//! assert_eq!(frame.user_header().width, 4);
//! assert_eq!(frame.payload().len() as u64, frame.user_header().frame_len());
//! # Ok(())
//! # }
//! ```

use core::mem::MaybeUninit;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::{LoanError, ReceiveError};
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::sample_mut::SampleMut;
use iceoryx2::sample_mut_uninit::SampleMutUninit;
use iceoryx2::service::port_factory::publish_subscribe;
use sge_types::camera::PIXEL_FORMAT_RGB3;
use sge_types::{CameraFrameHeader, SampleHeader};

use crate::pubsub::{
    clear_listener, open_listener, open_notifier, service_name, Event, EventService, Poll,
    PublishError, ServiceOpenError, WakeMode,
};
use crate::pubsub::{PublisherOpenError, SubscriberOpenError};
use crate::topic::FrameTopic;
use crate::IpcNode;

/// The pub-sub service of a camera frame topic.
pub type FrameService = publish_subscribe::PortFactory<ipc::Service, [u8], CameraFrameHeader>;
/// A loaned, not yet written frame.
pub type FrameLoan = SampleMutUninit<ipc::Service, [MaybeUninit<u8>], CameraFrameHeader>;
/// A loaned, written frame, ready for [`FramePublisher::send`].
pub type FrameSample = SampleMut<ipc::Service, [u8], CameraFrameHeader>;
/// A received frame (the payload is the pixels, `user_header()` the
/// [`CameraFrameHeader`]).
pub type ReceivedFrame = Sample<ipc::Service, [u8], CameraFrameHeader>;

/// The pixel layout of one frame (the [`CameraFrameHeader`] fields besides
/// the timing, which the publisher stamps).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameInfo {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels (rows).
    pub height: u32,
    /// Bytes per row.
    pub stride: u32,
    /// FourCC.
    pub pixel_format: u32,
    /// Camera frame counter.
    pub frame_number: u64,
}

impl FrameInfo {
    /// Packed RGB3 with `stride = width × 3`.
    pub const fn rgb3(width: u32, height: u32, frame_number: u64) -> Self {
        Self {
            width,
            height,
            stride: width.saturating_mul(3),
            pixel_format: PIXEL_FORMAT_RGB3,
            frame_number,
        }
    }

    /// `stride × height` bytes.
    pub const fn len(&self) -> usize {
        self.stride as usize * self.height as usize
    }

    /// `true` for a zero-sized frame.
    pub const fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Opens (or creates) the pub-sub service of a frame topic with every limit
/// of its QoS.
///
/// # Errors
/// [`ServiceOpenError`] if the name is invalid or iceoryx2 refuses.
pub fn open_frames(node: &IpcNode, topic: &FrameTopic) -> Result<FrameService, ServiceOpenError> {
    let q = topic.qos;
    q.apply(
        node.service_builder(&service_name(topic.name)?)
            .publish_subscribe::<[u8]>()
            .user_header::<CameraFrameHeader>(),
    )
    .open_or_create()
    .map_err(|source| {
        // The existing service, opened without requirements: which
        // limit differs.
        let existing = crate::pubsub::service_name(topic.name).ok().and_then(|n| {
            node.service_builder(&n)
                .publish_subscribe::<[u8]>()
                .user_header::<CameraFrameHeader>()
                .open()
                .ok()
        });
        ServiceOpenError::PubSub {
            name: topic.name,
            source,
            detail: crate::pubsub::existing_limits(
                existing.as_ref().map(|s| s.static_config()),
                &q,
            ),
        }
    })
}

/// Publishes frames of one camera (or the simulator's renderer).
#[derive(Debug)]
pub struct FramePublisher {
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, [u8], CameraFrameHeader>,
    notifier: Notifier<ipc::Service>,
    sequence: u64,
    source_id: u32,
    /// This process's run identity ([`crate::run_id`]), in every header.
    run_id: u32,
    _service: FrameService,
    _event: EventService,
}

impl FramePublisher {
    /// A publisher whose shared memory initially fits frames of
    /// `initial_max_slice_len` bytes (PowerOfTwo growth beyond).
    ///
    /// # Errors
    /// [`PublisherOpenError`] if a service or port cannot be created.
    pub fn create(
        node: &IpcNode,
        topic: &FrameTopic,
        initial_max_slice_len: usize,
        source_id: u32,
    ) -> Result<Self, PublisherOpenError> {
        let service = open_frames(node, topic)?;
        let (event, notifier) = open_notifier(node, topic.name, &topic.qos)?;
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(initial_max_slice_len.max(1))
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .max_loaned_samples(topic.qos.publisher_max_loaned_samples)
            .create()
            .map_err(|source| PublisherOpenError::Publisher {
                name: topic.name,
                source,
            })?;
        Ok(Self {
            publisher,
            notifier,
            sequence: 0,
            source_id,
            run_id: crate::run_id(),
            _service: service,
            _event: event,
        })
    }

    /// Loans `len` bytes of shared memory; write them (`write_from_fn`,
    /// `write_from_slice`, or `payload_mut()` + `assume_init`), then
    /// [`FramePublisher::send`].
    ///
    /// # Errors
    /// iceoryx2's [`LoanError`] (e.g. the one loan is still out).
    pub fn loan(&mut self, len: usize) -> Result<FrameLoan, LoanError> {
        self.publisher.loan_slice_uninit(len)
    }

    /// Stamps the header (sequence, `born_at_ns`, now, source id, `info`)
    /// and sends the written frame, then notifies. Returns the sequence.
    ///
    /// # Errors
    /// [`PublishError`]; after `Notify` the frame was sent.
    pub fn send(
        &mut self,
        mut sample: FrameSample,
        info: FrameInfo,
        born_at_ns: u64,
    ) -> Result<u64, PublishError> {
        let sequence = self.sequence;
        *sample.user_header_mut() = CameraFrameHeader {
            header: SampleHeader {
                run_id: self.run_id,
                ..SampleHeader::new(sequence, born_at_ns, crate::now_ns(), self.source_id)
            },
            width: info.width,
            height: info.height,
            stride: info.stride,
            pixel_format: info.pixel_format,
            frame_number: info.frame_number,
        };
        sample.send().map_err(PublishError::Send)?;
        self.sequence += 1;
        self.notifier
            .notify()
            .map_err(|source| PublishError::Notify { sequence, source })?;
        Ok(sequence)
    }
}

/// Receives frames; in [`Event`] mode (the default) with a listener for
/// WaitSet attachment, in [`Poll`] mode without (see [`WakeMode`]).
#[derive(Debug)]
pub struct FrameSubscriber<M: WakeMode = Event> {
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, [u8], CameraFrameHeader>,
    listener: M::Port,
    _service: FrameService,
    _event: Option<EventService>,
}

impl FrameSubscriber<Event> {
    /// A subscriber with a one-frame buffer, and a listener.
    ///
    /// # Errors
    /// [`SubscriberOpenError`] if a service or port cannot be created.
    pub fn create(node: &IpcNode, topic: &FrameTopic) -> Result<Self, SubscriberOpenError> {
        let (event, listener) = open_listener(node, topic.name, &topic.qos)?;
        Self::open(node, topic, listener, Some(event))
    }

    /// The listener to attach to a WaitSet.
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }
}

impl FrameSubscriber<Poll> {
    /// A subscriber with a one-frame buffer and no listener, for a
    /// busy-polling loop (publishers do not notify it; receiving makes no
    /// syscall).
    ///
    /// # Errors
    /// [`SubscriberOpenError`] if the service or the port cannot be created.
    pub fn create_polling(node: &IpcNode, topic: &FrameTopic) -> Result<Self, SubscriberOpenError> {
        Self::open(node, topic, (), None)
    }
}

impl<M: WakeMode> FrameSubscriber<M> {
    fn open(
        node: &IpcNode,
        topic: &FrameTopic,
        listener: M::Port,
        event: Option<EventService>,
    ) -> Result<Self, SubscriberOpenError> {
        let service = open_frames(node, topic)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(topic.qos.subscriber_max_buffer_size)
            .create()
            .map_err(|source| SubscriberOpenError::Subscriber {
                name: topic.name,
                source,
            })?;
        Ok(Self {
            subscriber,
            listener,
            _service: service,
            _event: event,
        })
    }

    /// Consumes pending notifications; returns how many (0 without a
    /// listener, and then no syscall).
    pub fn clear_events(&self) -> u64 {
        clear_listener(M::port_listener(&self.listener))
    }

    /// The next frame, if any. Check `payload().len() >= frame_len()` before
    /// reading pixels: the header comes from another process.
    ///
    /// # Errors
    /// iceoryx2's [`ReceiveError`].
    pub fn receive(&self) -> Result<Option<ReceivedFrame>, ReceiveError> {
        self.subscriber.receive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{topic, TestPrefix};

    #[test]
    fn frames_larger_than_the_initial_size_still_go_through() {
        let t = TestPrefix::new();
        let node = crate::node("sge-ipc-frame-test", t.config()).unwrap();
        let mut p = FramePublisher::create(&node, &topic::SIM_CAMERA_RAW, 64, 2).unwrap();
        let s = FrameSubscriber::create(&node, &topic::SIM_CAMERA_RAW).unwrap();
        let info = FrameInfo::rgb3(32, 16, 1);
        assert!(info.len() > 64);
        let sample = p.loan(info.len()).unwrap();
        let sample = sample.write_from_fn(|i| i as u8);
        assert_eq!(p.send(sample, info, 11).unwrap(), 0);
        let f = s.receive().unwrap().unwrap();
        assert_eq!(f.payload().len(), info.len());
        assert_eq!(f.user_header().header.born_at_ns, 11);
        assert_eq!(f.user_header().header.source_id, 2);
        assert_eq!(f.user_header().frame_len(), info.len() as u64);
    }

    #[test]
    fn a_polling_frame_subscriber_receives_without_a_listener() {
        let t = TestPrefix::new();
        let node = crate::node("sge-ipc-frame-poll-test", t.config()).unwrap();
        let mut p = FramePublisher::create(&node, &topic::SIM_CAMERA_RAW, 64, 2).unwrap();
        let s = FrameSubscriber::create_polling(&node, &topic::SIM_CAMERA_RAW).unwrap();
        assert_eq!(p.notifier.notify().unwrap(), 0, "no listener to notify");
        let info = FrameInfo::rgb3(4, 4, 1);
        let sample = p.loan(info.len()).unwrap().write_from_fn(|i| i as u8);
        p.send(sample, info, 3).unwrap();
        assert_eq!(s.clear_events(), 0);
        let f = s.receive().unwrap().unwrap();
        assert_eq!(f.payload()[5], 5);
    }
}
