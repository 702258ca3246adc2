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
#[derive(Debug, Clone, Default)]
pub struct RateStats {
    samples: u64,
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
    /// Received: (samples − 1) / (last − first publish time), Hz; 0 with
    /// fewer than 2 samples.
    pub rate_hz: f64,
    /// Published: 1 / the mean interval between sequence numbers (lost
    /// samples included), Hz.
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
    /// Counts a sample with this header, received at `recv_ns`
    /// (`CLOCK_MONOTONIC`).
    pub fn push(&mut self, h: &SampleHeader, recv_ns: u64) {
        self.samples += 1;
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
        let span = match (self.first_pub_ns, self.last_pub_ns) {
            (Some(a), Some(b)) if b > a => (b - a) as f64,
            _ => 0.0,
        };
        let rate_hz = if self.samples >= 2 && span > 0.0 {
            (self.samples - 1) as f64 / span * 1e9
        } else {
            0.0
        };
        let per = |x: f64| {
            if self.samples > 0 {
                x / self.samples as f64
            } else {
                0.0
            }
        };
        RateReport {
            samples: self.samples,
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
    /// One line for a terminal.
    pub fn line(&self) -> String {
        format!(
            "rate {:8.2} Hz  jitter {:6.3} ms  min {:7.3} max {:7.3} ms  gaps {} (lost {})  \
             age {:8.1} ms  n {}",
            self.rate_hz,
            self.jitter_ms,
            self.interval_ms_min,
            self.interval_ms_max,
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
    let mut stats = RateStats::default();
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
        });
        if let Err(e) = r {
            failed = Some(e);
            return false;
        }
        if !args.json && Instant::now() >= next_line {
            next_line += Duration::from_secs(1);
            println!("{}", stats.report(sge_ipc::now_ns()).line());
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
        assert!((r.rate_hz - 100.0).abs() < 1e-6, "{}", r.rate_hz);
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
    }
}
