//! Latency samples: an HDR histogram per series, summarised in µs, and the
//! points of its CDF for the report.

use hdrhistogram::Histogram;
use serde::Serialize;

/// One series of latencies (ns), recorded into an HDR histogram
/// (1 ns … 100 s, 3 significant digits).
#[derive(Debug, Clone)]
pub struct Series {
    hist: Histogram<u64>,
    /// Values that did not fit the histogram's range (counted, not recorded).
    pub out_of_range: u64,
}

impl Default for Series {
    fn default() -> Self {
        Self::new()
    }
}

impl Series {
    /// An empty series.
    pub fn new() -> Self {
        Self {
            // Constant bounds within hdrhistogram's limits: cannot fail.
            hist: Histogram::new_with_bounds(1, 100_000_000_000, 3)
                .expect("constant histogram bounds are valid"),
            out_of_range: 0,
        }
    }

    /// Records one latency in ns (0 is recorded as 1 ns).
    pub fn record(&mut self, ns: u64) {
        if self.hist.record(ns.max(1)).is_err() {
            self.out_of_range += 1;
        }
    }

    /// Number of recorded values.
    pub fn len(&self) -> u64 {
        self.hist.len()
    }

    /// `true` when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.hist.is_empty()
    }

    /// The value at quantile `q` in µs (0 when empty).
    pub fn quantile_us(&self, q: f64) -> f64 {
        if self.hist.is_empty() {
            return 0.0;
        }
        self.hist.value_at_quantile(q) as f64 / 1000.0
    }

    /// The summary of the series.
    pub fn summary(&self) -> Summary {
        Summary {
            n: self.len(),
            p50_us: self.quantile_us(0.5),
            p90_us: self.quantile_us(0.9),
            p99_us: self.quantile_us(0.99),
            p999_us: self.quantile_us(0.999),
            max_us: if self.is_empty() {
                0.0
            } else {
                self.hist.max() as f64 / 1000.0
            },
        }
    }

    /// CDF points (latency µs, cumulative fraction) at 200 quantiles.
    pub fn cdf(&self) -> Vec<(f64, f64)> {
        if self.hist.is_empty() {
            return Vec::new();
        }
        (0..=200)
            .map(|i| {
                let q = f64::from(i) / 200.0;
                (self.hist.value_at_quantile(q) as f64 / 1000.0, q)
            })
            .collect()
    }
}

/// Percentiles of a series, µs.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct Summary {
    /// Samples.
    pub n: u64,
    /// Median.
    pub p50_us: f64,
    /// 90th percentile.
    pub p90_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// 99.9th percentile.
    pub p999_us: f64,
    /// Largest.
    pub max_us: f64,
}

/// `a / b`, or 0 when `b` is 0.
pub fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_come_from_the_recorded_values() {
        let mut s = Series::new();
        for v in 1..=1000u64 {
            s.record(v * 1000);
        }
        let m = s.summary();
        assert_eq!(m.n, 1000);
        assert!((m.p50_us - 500.0).abs() < 1.0, "{m:?}");
        assert!((m.p99_us - 990.0).abs() < 1.0, "{m:?}");
        assert!((m.max_us - 1000.0).abs() < 1.0, "{m:?}");
        let cdf = s.cdf();
        assert_eq!(cdf.len(), 201);
        assert!(cdf.windows(2).all(|w| w[0].0 <= w[1].0));
        assert_eq!(Series::new().summary(), Summary::default());
        assert_eq!(ratio(3.0, 0.0), 0.0);
    }
}
