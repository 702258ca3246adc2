//! [`SampleHeader`]: the iceoryx2 user header of every fixed-size topic.
//!
//! Every hop's latency and the end-to-end latency can be computed from samples
//! alone: `born_at_ns` is carried forward unchanged from the sensor sample that
//! caused a derived sample, `published_at_ns` is set by each publisher.
//! All times are `CLOCK_MONOTONIC` nanoseconds, shared by the processes of one
//! machine.
//!
//! # Examples
//!
//! ```
//! use sge_types::SampleHeader;
//!
//! // The Vicon packet arrived at t = 1.000 s, was published 20 µs later.
//! let header = SampleHeader::new(7, 1_000_000_000, 1_000_020_000, 1);
//! assert_eq!(header.published_at_ns - header.born_at_ns, 20_000);
//! assert_eq!(header.run_id, 0); // a sample of no run (a standalone process)
//! ```

use crate::ZeroCopySend;

/// Sequence number and timestamps of one sample (the user header of every
/// fixed-size topic; the camera frame topic embeds it in
/// [`CameraFrameHeader`](crate::CameraFrameHeader)).
///
/// Layout (size 32, align 8): `sequence` @0, `born_at_ns` @8,
/// `published_at_ns` @16, `source_id` @24, `run_id` @28.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
#[type_name("sge::SampleHeader")]
#[repr(C)]
pub struct SampleHeader {
    /// Per-publisher sequence number, starting at 0 and incremented by 1 per
    /// sample sent; a gap means lost (overflowed) samples.
    pub sequence: u64,
    /// `CLOCK_MONOTONIC` ns when the data was born: sensor data arrival (e.g.
    /// the UDP packet or camera frame), or for derived samples the `born_at_ns`
    /// of the input that caused it.
    pub born_at_ns: u64,
    /// `CLOCK_MONOTONIC` ns just before this sample was sent.
    pub published_at_ns: u64,
    /// Identifies the publishing instance (e.g. one per camera or per process
    /// restart), chosen by the service's configuration.
    pub source_id: u32,
    /// The run of the graph that published the sample: the `SGE_RUN_ID`
    /// that `sge run` gives each of its processes (0: a process started on
    /// its own, a mock, a foreign client). The supervisor and the core count
    /// only the samples of their own run; the others are foreign.
    pub run_id: u32,
}

impl SampleHeader {
    /// All fields zero.
    pub const EMPTY: Self = Self {
        sequence: 0,
        born_at_ns: 0,
        published_at_ns: 0,
        source_id: 0,
        run_id: 0,
    };

    /// A header with the padding zeroed.
    pub const fn new(sequence: u64, born_at_ns: u64, published_at_ns: u64, source_id: u32) -> Self {
        Self {
            sequence,
            born_at_ns,
            published_at_ns,
            source_id,
            run_id: 0,
        }
    }
}

const _: () = assert!(size_of::<SampleHeader>() == 32 && align_of::<SampleHeader>() == 8);
