//! Liveness of the sensor sources: a topic of
//! [`sge_ipc::topic::SENSOR_DEADLINES`] that received no sample for longer
//! than its deadline is reported silent (once per silence, within one poll
//! of the deadline), and back when samples come again; each silence and
//! each dead publisher (iceoryx2's notifier-dead event) is counted.
//!
//! # Examples
//!
//! ```
//! use std::time::{Duration, Instant};
//! use sge_launch::liveness::{Change, Liveness};
//!
//! let mut l = Liveness::for_sensors();
//! let t0 = Instant::now();
//! assert!(l.update(&[("sge/mocap/frame", 5)], t0).is_empty());
//! // No new sample for 1.2 s (deadline 1 s): silent.
//! let c = l.update(&[("sge/mocap/frame", 5)], t0 + Duration::from_millis(1200));
//! assert!(matches!(c[..], [Change::Silent { .. }]));
//! let c = l.update(&[("sge/mocap/frame", 6)], t0 + Duration::from_millis(1300));
//! assert!(matches!(c[..], [Change::Back { .. }]));
//! assert_eq!(l.records()[0].silences, 1);
//! ```

use std::time::{Duration, Instant};

use serde::Serialize;

/// A change of a source's liveness.
#[derive(Debug, Clone, PartialEq)]
pub enum Change {
    /// No sample for longer than the deadline.
    Silent {
        /// The topic.
        topic: &'static str,
        /// Time since its last sample, ms.
        for_ms: f64,
        /// Its deadline, ms.
        deadline_ms: f64,
    },
    /// Samples again after a silence.
    Back {
        /// The topic.
        topic: &'static str,
        /// How long it was without samples, ms.
        after_ms: f64,
    },
}

impl std::fmt::Display for Change {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Change::Silent {
                topic,
                for_ms,
                deadline_ms,
            } => write!(
                f,
                "{topic}: no sample for {for_ms:.0} ms (deadline {deadline_ms:.0} ms): its source is silent"
            ),
            Change::Back { topic, after_ms } => {
                write!(f, "{topic}: samples again after {after_ms:.0} ms")
            }
        }
    }
}

/// One topic's liveness figures (in `sge run --json` as `liveness`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LivenessRecord {
    /// The topic.
    pub topic: &'static str,
    /// Its deadline, ms.
    pub deadline_ms: f64,
    /// Silences seen.
    pub silences: u32,
    /// The longest silence, ms (to its end, or to now if it lasts).
    pub longest_silence_ms: f64,
    /// The latest detection after the deadline, ms: how late a silence
    /// was reported (the supervisor's poll period bounds it).
    pub detection_delay_max_ms: f64,
    /// Publishers that died (notifier-dead events).
    pub publisher_deaths: u64,
    /// Silent when the run ended.
    pub silent_at_end: bool,
}

/// How long a source of the graph may take to send its first sample after
/// the graph started (processes load, connect and warm up) before it is
/// reported silent; after its first sample, its own deadline applies.
pub const STARTUP_GRACE: Duration = Duration::from_secs(5);

#[derive(Debug)]
struct Track {
    topic: &'static str,
    deadline: Duration,
    count: u64,
    last_sample: Option<Instant>,
    /// A source of the graph that has sent nothing yet: silent once
    /// `STARTUP_GRACE` has passed since this instant (the graph's start).
    expected_since: Option<Instant>,
    silent: bool,
    record: LivenessRecord,
}

/// The liveness of every sensor topic.
#[derive(Debug)]
pub struct Liveness {
    tracks: Vec<Track>,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

impl Liveness {
    /// Tracks every topic of [`sge_ipc::topic::SENSOR_DEADLINES`].
    pub fn for_sensors() -> Self {
        Self {
            tracks: sge_ipc::topic::SENSOR_DEADLINES
                .iter()
                .map(|&(topic, deadline)| Track {
                    topic,
                    deadline,
                    count: 0,
                    last_sample: None,
                    expected_since: None,
                    silent: false,
                    record: LivenessRecord {
                        topic,
                        deadline_ms: ms(deadline),
                        silences: 0,
                        longest_silence_ms: 0.0,
                        detection_delay_max_ms: 0.0,
                        publisher_deaths: 0,
                        silent_at_end: false,
                    },
                })
                .collect(),
        }
    }

    /// Marks the topics of `published` (the sensor topics a process of the
    /// graph publishes) as expected from `start`: one that sends nothing
    /// within [`STARTUP_GRACE`] of it is silent (a source that never
    /// starts, or crash-loops from its start). Without this, a topic is
    /// watched from its first sample only (its source may not be in the
    /// graph).
    pub fn expect(&mut self, published: &[&str], start: Instant) {
        for t in &mut self.tracks {
            if published.contains(&t.topic) {
                t.expected_since = Some(start);
            }
        }
    }

    /// Feeds the sample counts per topic at `now`; returns the changes.
    pub fn update(&mut self, counts: &[(&'static str, u64)], now: Instant) -> Vec<Change> {
        let mut out = Vec::new();
        for t in &mut self.tracks {
            let Some(&(_, n)) = counts.iter().find(|(name, _)| *name == t.topic) else {
                continue;
            };
            if n > t.count {
                t.count = n;
                if t.silent {
                    t.silent = false;
                    let after = t.last_sample.map_or(0.0, |l| ms(now - l));
                    t.record.longest_silence_ms = t.record.longest_silence_ms.max(after);
                    out.push(Change::Back {
                        topic: t.topic,
                        after_ms: after,
                    });
                }
                t.last_sample = Some(now);
                continue;
            }
            let (last, deadline) = match (t.last_sample, t.expected_since) {
                (Some(last), _) => (last, t.deadline),
                (None, Some(start)) => (start, STARTUP_GRACE.max(t.deadline)),
                (None, None) => continue,
            };
            let gap = now.saturating_duration_since(last);
            if !t.silent && gap > deadline {
                t.silent = true;
                t.record.silences += 1;
                t.record.detection_delay_max_ms =
                    t.record.detection_delay_max_ms.max(ms(gap - deadline));
                out.push(Change::Silent {
                    topic: t.topic,
                    for_ms: ms(gap),
                    deadline_ms: ms(deadline),
                });
            }
        }
        out
    }

    /// Counts dead publishers of `topic`.
    pub fn publisher_died(&mut self, topic: &str, n: u64) {
        if let Some(t) = self.tracks.iter_mut().find(|t| t.topic == topic) {
            t.record.publisher_deaths += n;
        }
    }

    /// The figures of every topic; an ongoing silence counts up to `now`.
    pub fn finish(&mut self, now: Instant) -> Vec<LivenessRecord> {
        for t in &mut self.tracks {
            t.record.silent_at_end = t.silent;
            if let (true, Some(l)) = (t.silent, t.last_sample.or(t.expected_since)) {
                t.record.longest_silence_ms = t.record.longest_silence_ms.max(ms(now - l));
            }
        }
        self.records()
    }

    /// The figures so far.
    pub fn records(&self) -> Vec<LivenessRecord> {
        self.tracks.iter().map(|t| t.record.clone()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn silence_is_detected_once_within_a_poll_of_the_deadline_and_counted() {
        let mut l = Liveness::for_sensors();
        let t0 = Instant::now();
        let at = |m: u64| t0 + Duration::from_millis(m);
        // Never published: never silent.
        assert!(l.update(&[("sge/sim/sound", 0)], at(10_000)).is_empty());
        let mut changes = Vec::new();
        for step in 0..=300u64 {
            // 10 ms polls; samples stop at 500 ms, resume at 2500 ms.
            let m = step * 10;
            let n = if m < 500 {
                m / 10
            } else if m < 2500 {
                49
            } else {
                m / 10
            };
            changes.extend(l.update(&[("sge/mocap/frame", n)], at(m)));
        }
        assert_eq!(changes.len(), 2, "{changes:?}");
        let Change::Silent { for_ms, .. } = changes[0] else {
            panic!("{changes:?}")
        };
        assert!((1000.0..=1020.0).contains(&for_ms), "{for_ms}");
        let Change::Back { after_ms, .. } = changes[1] else {
            panic!("{changes:?}")
        };
        assert!((2000.0..=2020.0).contains(&after_ms), "{after_ms}");
        let r = l.finish(at(3000));
        let m = r.iter().find(|r| r.topic == "sge/mocap/frame").unwrap();
        assert_eq!(m.silences, 1);
        assert!(m.detection_delay_max_ms <= 20.0, "{m:?}");
        assert!(!m.silent_at_end);
        l.publisher_died("sge/mocap/frame", 1);
        assert_eq!(l.records()[0].publisher_deaths, 1);
    }

    /// A source of the graph that never sends is silent once the start-up
    /// grace has passed; one not in the graph is never reported.
    #[test]
    fn a_source_that_never_publishes_is_silent_after_the_startup_grace() {
        let mut l = Liveness::for_sensors();
        let t0 = Instant::now();
        l.expect(&["sge/mocap/frame"], t0);
        let counts = [("sge/mocap/frame", 0), ("sge/sim/sound", 0)];
        assert!(l.update(&counts, t0 + STARTUP_GRACE).is_empty());
        let c = l.update(&counts, t0 + STARTUP_GRACE + Duration::from_millis(10));
        assert!(
            matches!(
                c[..],
                [Change::Silent {
                    topic: "sge/mocap/frame",
                    ..
                }]
            ),
            "{c:?}"
        );
        let r = l.finish(t0 + Duration::from_secs(8));
        let m = r.iter().find(|r| r.topic == "sge/mocap/frame").unwrap();
        assert!(m.silent_at_end && m.silences == 1, "{m:?}");
        assert!((m.longest_silence_ms - 8000.0).abs() < 1.0, "{m:?}");
        let s = r.iter().find(|r| r.topic == "sge/sim/sound").unwrap();
        assert_eq!(s.silences, 0);
    }
}
