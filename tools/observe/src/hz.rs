//! `sge hz TOPIC`: the rate of a topic, its jitter, the gaps in its
//! sequence numbers and the age of its last sample, all from the
//! [`SampleHeader`]s (the publisher's clock, not the observer's wake-ups).
//!
//! [`RateStats`] is also what `sge top` shows per topic.
//!
//! # Examples
//!
//! ```
//! use sge_observe::hz::RateStats;
//! use sge_types::SampleHeader;
//!
//! let mut s = RateStats::default();
//! for seq in [0u64, 1, 2, 5, 6] {
//!     // 10 ms apart, received 50 µs after publishing.
//!     let t = 1_000_000_000 + seq * 10_000_000;
//!     s.push(&SampleHeader::new(seq, t - 20_000, t, 1), t + 50_000);
//! }
//! let r = s.report(1_060_000_000);
//! assert!((r.rate_hz - 4.0 / 0.060).abs() < 1e-6); // received
//! assert!((r.publish_rate_hz - 100.0).abs() < 1e-6); // published
//! assert_eq!(r.gaps, 1);
//! assert_eq!(r.lost, 2);
//! assert_eq!(r.samples, 5);
//! assert!((r.age_ms - 0.0).abs() < 1e-9); // the last sample was published at 1.060 s
//! assert!((r.transport_us_mean - 50.0).abs() < 1e-6);
//! ```

use std::collections::HashMap;
use std::time::{Duration, Instant};

use serde::Serialize;
use sge_types::SampleHeader;

use super::{watch, Observer, ObserverError, TapError, WatchEnd};

/// Rate, jitter and gap statistics of one topic.
///
/// The rate is samples over the window's wall time: from
/// [`RateStats::since`]'s start (the observer's attach time, a window's
/// start) to the report's `now`; a [`RateStats::default`] window starts at
/// its first sample's publish time (that sample opens the window and is not
/// counted in the rate). Never 1 / the mean interval, which a burst of a few
/// samples microseconds apart turns into tens of kHz.
#[derive(Debug, Clone, Default)]
pub struct RateStats {
    samples: u64,
    /// The window's start (`None`: the first sample's publish time).
    window_start_ns: Option<u64>,
    /// Samples published at or after the window's start.
    in_window: u64,
    first_pub_ns: Option<u64>,
    last_pub_ns: Option<u64>,
    // Intervals between consecutive samples of the same source, ns.
    intervals: Vec<f64>,
    last_seq: HashMap<u32, (u64, u64)>,
    gaps: u64,
    lost: u64,
    restarts: u64,
    out_of_order: u64,
    transport_ns_sum: f64,
    pipeline_ns_sum: f64,
    pipeline_ns_max: u64,
}

/// What [`RateStats::report`] says.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RateReport {
    /// Samples seen.
    pub samples: u64,
    /// No sample was published in the window: the rate is 0 and the
    /// interval and age figures are `null` in JSON (`NaN` in Rust), not
    /// numbers.
    pub no_new_samples: bool,
    /// Received: samples published in the window / the window's wall time
    /// (window start to now), Hz; 0 without samples.
    pub rate_hz: f64,
    /// Published: 1 / the mean interval between sequence numbers (lost
    /// samples included), Hz; within a burst this is the burst's rate, not
    /// the topic's (read `rate_hz`).
    pub publish_rate_hz: f64,
    /// Mean interval, ms.
    pub interval_ms_mean: f64,
    /// Standard deviation of the intervals, ms.
    pub jitter_ms: f64,
    /// Shortest interval, ms.
    pub interval_ms_min: f64,
    /// Longest interval, ms.
    pub interval_ms_max: f64,
    /// Sequence jumps (> 1) within one source.
    pub gaps: u64,
    /// Samples missing in those jumps.
    pub lost: u64,
    /// A source's sequence went back (a restarted publisher).
    pub restarts: u64,
    /// Samples whose publish time is before the previous one's.
    pub out_of_order: u64,
    /// Now − the last sample's publish time, ms (`NaN` without samples).
    pub age_ms: f64,
    /// Mean receive − publish time, µs (the observer's wake-up included).
    pub transport_us_mean: f64,
    /// Mean publish − born time, ms (the pipeline before the publisher).
    pub pipeline_ms_mean: f64,
    /// Longest publish − born time, ms.
    pub pipeline_ms_max: f64,
}

impl RateStats {
    /// Statistics over a window that starts at `start_ns`
    /// (`CLOCK_MONOTONIC`, as [`sge_ipc::now_ns`]): samples published before
    /// it (a state topic's history) are counted in `samples` but not in the
    /// rate.
    pub fn since(start_ns: u64) -> Self {
        Self {
            window_start_ns: Some(start_ns),
            ..Self::default()
        }
    }

    /// Counts a sample with this header, received at `recv_ns`
    /// (`CLOCK_MONOTONIC`).
    pub fn push(&mut self, h: &SampleHeader, recv_ns: u64) {
        self.samples += 1;
        if self
            .window_start_ns
            .is_none_or(|start| h.published_at_ns >= start)
        {
            self.in_window += 1;
        }
        self.first_pub_ns.get_or_insert(h.published_at_ns);
        if let Some(&(seq, pub_ns)) = self.last_seq.get(&h.source_id) {
            if h.sequence > seq.saturating_add(1) {
                self.gaps += 1;
                self.lost += h.sequence - seq - 1;
            } else if h.sequence <= seq {
                self.restarts += 1;
            }
            if h.published_at_ns >= pub_ns {
                let steps = (h.sequence.saturating_sub(seq)).max(1) as f64;
                if h.sequence > seq {
                    // A gap's interval is spread over the missing samples.
                    let d = (h.published_at_ns - pub_ns) as f64 / steps;
                    self.intervals.push(d);
                }
            } else {
                self.out_of_order += 1;
            }
        }
        self.last_seq
            .insert(h.source_id, (h.sequence, h.published_at_ns));
        self.last_pub_ns = Some(
            self.last_pub_ns
                .map_or(h.published_at_ns, |l| l.max(h.published_at_ns)),
        );
        self.transport_ns_sum += recv_ns.saturating_sub(h.published_at_ns) as f64;
        let pipeline = h.published_at_ns.saturating_sub(h.born_at_ns);
        self.pipeline_ns_sum += pipeline as f64;
        self.pipeline_ns_max = self.pipeline_ns_max.max(pipeline);
    }

    /// Samples counted.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Samples in the window / the window's wall time up to `now_ns`, Hz
    /// (see [`RateStats`]); 0 before the window has any length.
    pub fn rate_hz(&self, now_ns: u64) -> f64 {
        let (start, counted) = match (self.window_start_ns, self.first_pub_ns) {
            (Some(start), _) => (start, self.in_window),
            // The first sample opens the window.
            (None, Some(first)) => (first, self.in_window.saturating_sub(1)),
            (None, None) => return 0.0,
        };
        let span = now_ns.saturating_sub(start);
        if span == 0 {
            return 0.0;
        }
        counted as f64 / span as f64 * 1e9
    }

    /// Samples published in the window.
    pub fn in_window(&self) -> u64 {
        self.in_window
    }

    /// The statistics so far, the age relative to `now_ns`.
    pub fn report(&self, now_ns: u64) -> RateReport {
        let n = self.intervals.len() as f64;
        let mean = if n > 0.0 {
            self.intervals.iter().sum::<f64>() / n
        } else {
            0.0
        };
        let var = if n > 1.0 {
            self.intervals
                .iter()
                .map(|d| (d - mean).powi(2))
                .sum::<f64>()
                / (n - 1.0)
        } else {
            0.0
        };
        let rate_hz = self.rate_hz(now_ns);
        let per = |x: f64| {
            if self.samples > 0 {
                x / self.samples as f64
            } else {
                0.0
            }
        };
        RateReport {
            samples: self.samples,
            no_new_samples: self.in_window == 0,
            rate_hz,
            publish_rate_hz: if mean > 0.0 { 1e9 / mean } else { 0.0 },
            interval_ms_mean: mean / 1e6,
            jitter_ms: var.sqrt() / 1e6,
            interval_ms_min: self.intervals.iter().copied().fold(f64::NAN, f64::min) / 1e6,
            interval_ms_max: self.intervals.iter().copied().fold(f64::NAN, f64::max) / 1e6,
            gaps: self.gaps,
            lost: self.lost,
            restarts: self.restarts,
            out_of_order: self.out_of_order,
            age_ms: self
                .last_pub_ns
                .map_or(f64::NAN, |l| now_ns.saturating_sub(l) as f64 / 1e6),
            transport_us_mean: per(self.transport_ns_sum) / 1e3,
            pipeline_ms_mean: per(self.pipeline_ns_sum) / 1e6,
            pipeline_ms_max: self.pipeline_ns_max as f64 / 1e6,
        }
    }
}

impl RateReport {
    /// One line for a terminal; "no new samples" (with the age of the last
    /// one, if any) when none came in the window, never `NaN`.
    pub fn line(&self) -> String {
        if self.no_new_samples {
            return if self.age_ms.is_finite() {
                format!(
                    "no new samples (last one {:.1} ms old)  n {}",
                    self.age_ms, self.samples
                )
            } else {
                format!("no new samples  n {}", self.samples)
            };
        }
        // One sample has no interval: a dash, not NaN.
        let ms = |v: f64| {
            if v.is_finite() {
                format!("{v:7.3}")
            } else {
                format!("{:>7}", "-")
            }
        };
        format!(
            "rate {:8.2} Hz  jitter {:6.3} ms  min {} max {} ms  gaps {} (lost {})  \
             age {:8.1} ms  n {}",
            self.rate_hz,
            self.jitter_ms,
            ms(self.interval_ms_min),
            ms(self.interval_ms_max),
            self.gaps,
            self.lost,
            self.age_ms,
            self.samples
        )
    }
}

/// The options of `sge hz`.
#[derive(Debug, Clone, clap::Args)]
pub struct HzArgs {
    /// The topic (a service name of the registry, e.g. sge/mocap/frame).
    pub topic: String,
    /// Measure this long, then print the summary and exit (default: until Ctrl-C).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// The iceoryx2 prefix of the graph (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Print the final summary as JSON (one object) instead of text lines.
    #[arg(long)]
    pub json: bool,
}

/// Why `sge hz` or `sge echo` failed.
#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    /// The node or WaitSet.
    #[error(transparent)]
    Observer(#[from] ObserverError),
    /// The topic.
    #[error(transparent)]
    Tap(#[from] TapError),
    /// A bad option.
    #[error("{0}")]
    Usage(String),
}

/// The summary `sge hz --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct HzSummary {
    /// The topic.
    pub topic: String,
    /// The prefix.
    pub prefix: String,
    /// From the start of the command to the first sample, ms (`None`: none came).
    pub attach_ms: Option<f64>,
    /// The statistics.
    #[serde(flatten)]
    pub report: RateReport,
}

/// Runs `sge hz`; returns the summary (also printed).
///
/// # Errors
/// [`WatchError`].
pub fn command(args: &HzArgs) -> Result<HzSummary, WatchError> {
    let t0 = Instant::now();
    if let Some(s) = args.seconds {
        if !(s > 0.0 && s.is_finite()) {
            return Err(WatchError::Usage(format!(
                "--seconds must be a positive number, got {s}"
            )));
        }
    }
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let obs = Observer::new(
        &format!("sge-hz-{}", std::process::id()),
        args.prefix.as_deref(),
    )?;
    let tap = obs.tap(&args.topic)?;
    let deadline = args.seconds.map(|s| t0 + Duration::from_secs_f64(s));
    // The rate is over the wall time from here (a state topic's history,
    // published before, is counted but not in the rate); each text line
    // is over the last second.
    let mut stats = RateStats::since(sge_ipc::now_ns());
    let mut second = stats.clone();
    let mut attach_ms = None;
    let mut next_line = Instant::now() + Duration::from_secs(1);
    let mut failed = None;
    let taps = [tap];
    let end = watch(&taps, deadline, Duration::from_millis(2), || {
        let now = sge_ipc::now_ns();
        let r = taps[0].drain(&mut |s| {
            if attach_ms.is_none() {
                attach_ms = Some(t0.elapsed().as_secs_f64() * 1e3);
            }
            stats.push(&s.header, now);
            second.push(&s.header, now);
        });
        if let Err(e) = r {
            failed = Some(e);
            return false;
        }
        if !args.json && Instant::now() >= next_line {
            next_line += Duration::from_secs(1);
            let now = sge_ipc::now_ns();
            println!("{}", second.report(now).line());
            second = RateStats::since(now);
        }
        true
    })?;
    if let Some(e) = failed {
        return Err(e.into());
    }
    let summary = HzSummary {
        topic: args.topic.clone(),
        prefix: obs.prefix().to_string(),
        attach_ms,
        report: stats.report(sge_ipc::now_ns()),
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&summary).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
        );
    } else {
        if end == WatchEnd::Signal {
            println!();
        }
        println!(
            "{} {}: {}",
            summary.topic,
            summary.prefix,
            summary.report.line()
        );
        match summary.attach_ms {
            Some(ms) => println!("first sample {ms:.1} ms after the start"),
            None => println!("no sample received"),
        }
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jitter_restarts_and_order_are_counted() {
        let mut s = RateStats::default();
        let t = |ms: u64| ms * 1_000_000;
        s.push(&SampleHeader::new(0, t(0), t(0), 7), t(0));
        s.push(&SampleHeader::new(1, t(8), t(8), 7), t(8));
        s.push(&SampleHeader::new(2, t(20), t(20), 7), t(20));
        // The publisher restarted: sequence back to 0.
        s.push(&SampleHeader::new(0, t(30), t(30), 7), t(30));
        let r = s.report(t(40));
        assert_eq!(r.restarts, 1);
        assert_eq!(r.gaps, 0);
        assert!((r.interval_ms_min - 8.0).abs() < 1e-9);
        assert!((r.interval_ms_max - 12.0).abs() < 1e-9);
        assert!(r.jitter_ms > 0.0);
        assert!((r.age_ms - 10.0).abs() < 1e-9);
        // Over the window's wall time: the first sample (0 ms) opens it,
        // three more came by now (40 ms). (Before issue 23 this was 100 Hz:
        // (n − 1) / (last − first), which a burst turns into kHz.)
        assert!((r.rate_hz - 75.0).abs() < 1e-6, "{}", r.rate_hz);
        // Another source interleaved with an older time.
        s.push(&SampleHeader::new(5, t(1), t(1), 8), t(31));
        s.push(&SampleHeader::new(6, t(0), t(0), 8), t(31));
        assert_eq!(s.report(t(40)).out_of_order, 1);
    }

    #[test]
    fn no_samples_is_no_rate() {
        let r = RateStats::default().report(5);
        assert_eq!(r.rate_hz, 0.0);
        assert!(r.age_ms.is_nan());
        assert_eq!(r.samples, 0);
        // Issue 23: said so, never NaN, in text and JSON.
        assert!(r.no_new_samples);
        assert_eq!(r.line(), "no new samples  n 0");
        let v = serde_json::to_value(&r).unwrap();
        assert_eq!(v["no_new_samples"], true);
        assert!(
            v["age_ms"].is_null() && v["interval_ms_min"].is_null(),
            "{v}"
        );
        assert!(!serde_json::to_string(&r).unwrap().contains("NaN"));
    }

    const MS: u64 = 1_000_000;

    /// A topic publishing a burst of 4 samples 20 µs apart every 500 ms.
    fn bursty(stats: &mut RateStats, from_ms: u64, to_ms: u64) {
        let mut seq = 0;
        for burst in (from_ms..to_ms).step_by(500) {
            for k in 0..4 {
                let t = burst * MS + k * 20_000;
                stats.push(&SampleHeader::new(seq, t, t, 1), t + 10_000);
                seq += 1;
            }
        }
    }

    /// Issue 23: `sge hz sge/learner/event` said 26,905 Hz for a topic of
    /// a few samples a second.
    #[test]
    fn a_bursty_topic_has_its_rate_over_the_window_not_within_a_burst() {
        let mut s = RateStats::since(0);
        bursty(&mut s, 100, 4_100);
        let r = s.report(4_100 * MS);
        assert_eq!(r.samples, 32);
        // 32 samples in 4.1 s.
        assert!((r.rate_hz - 32.0 / 4.1).abs() < 1e-9, "{}", r.rate_hz);
        assert!(!r.no_new_samples);
        // A window that saw one burst: 4 samples in 2 s, where
        // (n − 1) / (last − first) said 3 / 60 µs = 50 kHz.
        let mut one = RateStats::since(0);
        bursty(&mut one, 1_000, 1_001);
        let r = one.report(2_000 * MS);
        assert!((r.rate_hz - 2.0).abs() < 1e-9, "{}", r.rate_hz);
        // Without an explicit start the first sample opens the window.
        let mut d = RateStats::default();
        bursty(&mut d, 0, 1_000);
        assert!((d.report(1_000 * MS).rate_hz - 7.0).abs() < 1e-9);
    }

    #[test]
    fn history_before_the_window_is_counted_but_not_in_the_rate() {
        let mut s = RateStats::since(10_000 * MS);
        // A state topic's history: published 4.7 s before the attach.
        s.push(
            &SampleHeader::new(9, 5_300 * MS, 5_300 * MS, 1),
            10_001 * MS,
        );
        let r = s.report(11_000 * MS);
        assert_eq!((r.samples, r.rate_hz), (1, 0.0));
        assert!(r.no_new_samples);
        assert!(
            r.line()
                .starts_with("no new samples (last one 5700.0 ms old)"),
            "{}",
            r.line()
        );
        s.push(
            &SampleHeader::new(10, 10_500 * MS, 10_500 * MS, 1),
            10_501 * MS,
        );
        let r = s.report(12_000 * MS);
        assert!((r.rate_hz - 0.5).abs() < 1e-9, "{}", r.rate_hz);
        assert!(!r.line().contains("NaN"), "{}", r.line());
    }
}
