//! [`ViconReceiver`]: the stateful side of the object stream — frame order,
//! gaps, rate and error counts.

use super::{parse, ViconPacket, ViconParseError};

/// **\[decision\]** A frame number more than this many frames *older* than
/// the last one is not a reordered datagram but a restarted sender (Vicon
/// Tracker restarted, or the simulator): the receiver resynchronises on it
/// instead of rejecting every frame from then on. 1000 frames is 10 s at
/// 100 Hz — far beyond any reordering on a LAN or loopback.
pub const DEFAULT_RESTART_WINDOW: u32 = 1000;

/// **\[decision\]** A frame number more than this many frames *ahead* of
/// the last is a suspect jump (100 frames: 1 s at 100 Hz). It is held, not
/// accepted: if the next newer frame continues from it, the jump was real
/// (the sender skipped, or a 1 s outage) and the stream moves on, having
/// lost that one frame; if the stream continues from before it, it was one
/// bad datagram, dropped and counted as `frame_jump`. Without this, a single
/// datagram numbered up to [`DEFAULT_RESTART_WINDOW`] frames ahead made
/// every real frame after it stale.
pub const SUSPECT_JUMP: u32 = 100;

/// Errors counted per kind, indexed like
/// [`ViconParseError::KIND_NAMES`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ViconErrorCounts(pub [u64; 9]);

impl ViconErrorCounts {
    /// The count of the kind named `name` (see
    /// [`ViconParseError::KIND_NAMES`]).
    pub fn get(&self, name: &str) -> Option<u64> {
        ViconParseError::KIND_NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| self.0[i])
    }

    /// The total over all kinds.
    pub fn total(&self) -> u64 {
        self.0.iter().sum()
    }

    /// `(kind name, count)` pairs, every kind.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, u64)> + '_ {
        ViconParseError::KIND_NAMES
            .iter()
            .copied()
            .zip(self.0.iter().copied())
    }
}

/// What a [`ViconReceiver`] has seen.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ViconStats {
    /// Datagrams offered to [`ViconReceiver::receive`].
    pub datagrams: u64,
    /// Datagrams accepted.
    pub accepted: u64,
    /// Distinct frames accepted (a frame split over several datagrams counts
    /// once).
    pub frames: u64,
    /// Frame numbers skipped between consecutive accepted frames (lost
    /// datagrams or frames the sender dropped).
    pub missed_frames: u64,
    /// Number of skips (one skip may miss many frames).
    pub gap_events: u64,
    /// The largest single skip, in frames.
    pub largest_gap: u64,
    /// Resynchronisations on a restarted sender (see
    /// [`DEFAULT_RESTART_WINDOW`]).
    pub restarts: u64,
    /// Frames per second of arrival, smoothed (exponential moving average of
    /// the interval between new frames, α = 0.1); 0 until two frames.
    pub rate_hz: f64,
    /// Errors by kind.
    pub errors: ViconErrorCounts,
}

/// Parses datagrams in arrival order, rejecting frames older than the last
/// accepted one ([`ViconParseError::StaleFrame`]) and measuring gaps and
/// rate. Time is passed in (CLOCK_MONOTONIC ns of arrival); the receiver
/// reads no clock.
#[derive(Debug, Clone)]
pub struct ViconReceiver {
    last_frame: Option<u32>,
    /// A frame that jumped more than [`SUSPECT_JUMP`] ahead, held until the
    /// next newer frame says whether the stream follows it.
    suspect: Option<u32>,
    last_arrival_ns: Option<u64>,
    interval_ewma_ns: f64,
    restart_window: u32,
    stats: ViconStats,
}

impl Default for ViconReceiver {
    fn default() -> Self {
        Self::new()
    }
}

impl ViconReceiver {
    /// A receiver with the [`DEFAULT_RESTART_WINDOW`].
    pub fn new() -> Self {
        Self::with_restart_window(DEFAULT_RESTART_WINDOW)
    }

    /// A receiver that treats a frame more than `window` frames older than
    /// the last as a sender restart.
    pub fn with_restart_window(window: u32) -> Self {
        Self {
            last_frame: None,
            suspect: None,
            last_arrival_ns: None,
            interval_ewma_ns: 0.0,
            restart_window: window,
            stats: ViconStats::default(),
        }
    }

    /// The counters so far.
    pub fn stats(&self) -> &ViconStats {
        &self.stats
    }

    /// The last accepted frame number.
    pub fn last_frame(&self) -> Option<u32> {
        self.last_frame
    }

    /// Parses one datagram that arrived at `arrival_ns`, checks its frame
    /// order and updates the statistics. Every error is counted by kind.
    ///
    /// # Errors
    /// Every error of [`parse`](super::parse), and
    /// [`ViconParseError::StaleFrame`] for a frame number older than the last
    /// accepted one (within the restart window; frame numbers compare with
    /// wrap-around).
    pub fn receive(
        &mut self,
        bytes: &[u8],
        arrival_ns: u64,
    ) -> Result<ViconPacket, ViconParseError> {
        self.stats.datagrams += 1;
        let result = parse(bytes).and_then(|p| self.order(p, arrival_ns));
        if let Err(e) = &result {
            self.stats.errors.0[e.kind_index()] += 1;
        }
        result
    }

    fn order(&mut self, p: ViconPacket, arrival_ns: u64) -> Result<ViconPacket, ViconParseError> {
        let frame = p.frame_number;
        if let Some(suspect) = self.suspect.take() {
            // The next frame decides: newer than the suspect and within
            // reach of it, the stream jumped; otherwise the suspect was one
            // bad datagram and the stream goes on from `last_frame`.
            let from_suspect = frame.wrapping_sub(suspect);
            if from_suspect != 0 && from_suspect <= SUSPECT_JUMP {
                if let Some(last) = self.last_frame {
                    // Lost: the frames up to the suspect, and the suspect
                    // itself (held and dropped).
                    self.count_gap(u64::from(suspect.wrapping_sub(last)));
                }
                self.last_frame = Some(suspect);
            }
        }
        match self.last_frame {
            None => self.new_frame(frame, arrival_ns, 0),
            Some(last) if frame == last => {} // the same frame, continued
            Some(last) => {
                let back = last.wrapping_sub(frame);
                let ahead = frame.wrapping_sub(last);
                if back <= self.restart_window && back < ahead {
                    return Err(ViconParseError::StaleFrame { frame, last });
                }
                if ahead > SUSPECT_JUMP && ahead < (1u32 << 31) {
                    self.suspect = Some(frame);
                    return Err(ViconParseError::FrameJump { frame, last });
                }
                if ahead < (1u32 << 31) {
                    self.new_frame(frame, arrival_ns, u64::from(ahead - 1));
                } else {
                    // Far in the past: the sender restarted.
                    self.stats.restarts += 1;
                    self.last_arrival_ns = None;
                    self.new_frame(frame, arrival_ns, 0);
                }
            }
        }
        self.stats.accepted += 1;
        Ok(p)
    }

    /// Counts `missed` frames skipped in one gap.
    fn count_gap(&mut self, missed: u64) {
        if missed > 0 {
            self.stats.missed_frames += missed;
            self.stats.gap_events += 1;
            self.stats.largest_gap = self.stats.largest_gap.max(missed);
        }
    }

    fn new_frame(&mut self, frame: u32, arrival_ns: u64, missed: u64) {
        self.last_frame = Some(frame);
        self.stats.frames += 1;
        self.count_gap(missed);
        if let Some(prev) = self.last_arrival_ns {
            let dt = arrival_ns.saturating_sub(prev) as f64;
            self.interval_ewma_ns = if self.interval_ewma_ns == 0.0 {
                dt
            } else {
                0.9 * self.interval_ewma_ns + 0.1 * dt
            };
            if self.interval_ewma_ns > 0.0 {
                self.stats.rate_hz = 1e9 / self.interval_ewma_ns;
            }
        }
        self.last_arrival_ns = Some(arrival_ns);
    }
}
