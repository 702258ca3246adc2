//! The voice-activity detector and endpointer in front of the recognizer:
//! 16 kHz samples in, speech segments out. Silence and steady noise never
//! leave it, so they never reach the grammar search (a grammar-constrained
//! decoder forces every sound onto some sentence: 30 s of zeros used to
//! become "no").
//!
//! Per 10 ms frame (25 ms Hann window, 512-point FFT) the energy of
//! [`BANDS`] frequency bands (250–6000 Hz) is compared with a per-band
//! noise floor, the minimum of the band's smoothed energy over the last
//! [`VadConfig::floor_window`] frames (minimum statistics: it follows a
//! noise that starts or changes within that window, and speech, which has
//! gaps, does not raise it). A frame is *active* when at least
//! [`VadConfig::min_bands`] bands are [`VadConfig::band_db`] above their
//! floor and the frame is above an absolute level ([`VadConfig::abs_db`]).
//!
//! A segment opens at the first active frame (with
//! [`VadConfig::pre_roll`] frames of audio before it) and closes after
//! [`VadConfig::hangover`] inactive frames, or at
//! [`VadConfig::max_frames`] (a bounded utterance for the decoder). It is
//! passed on only if it has [`VadConfig::min_active`] active frames and its
//! speech band is *modulated*: the spread (90th − 10th percentile) of its
//! frames' energy from the first active one is at least
//! [`VadConfig::min_modulation_db`]. Speech rises and falls with its
//! syllables and stops (≥ 10 dB); a noise that just started keeps a flat
//! level (≈ 1–2 dB) while the floor catches up and after.
//!
//! # Examples
//!
//! ```
//! use sge_hal::speech::vad::{Vad, VadConfig};
//!
//! let mut vad = Vad::new(VadConfig::default());
//! let mut segments = Vec::new();
//! vad.push(&vec![0i16; 16_000 * 5], &mut |s| segments.push(s.samples.len()));
//! vad.finish(&mut |s| segments.push(s.samples.len()));
//! assert!(segments.is_empty()); // 5 s of zeros: no speech
//! ```

use std::collections::VecDeque;

/// Samples per frame hop (10 ms at 16 kHz).
pub const HOP: usize = 160;
/// Samples per analysis window (25 ms).
const WINDOW: usize = 400;
/// FFT length.
const NFFT: usize = 512;
/// Band edges in Hz: [`BANDS`] bands between consecutive edges.
const EDGES: [f64; 9] = [
    250.0, 500.0, 750.0, 1000.0, 1500.0, 2000.0, 3000.0, 4000.0, 6000.0,
];
/// Bands compared with their floor.
pub const BANDS: usize = EDGES.len() - 1;
/// The speech band (its first and last band index) whose modulation is
/// measured: 250–3000 Hz.
const SPEECH_BANDS: std::ops::Range<usize> = 0..6;

/// The detector's thresholds (all in frames of 10 ms, or dB).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VadConfig {
    /// A band is loud when its energy is this far above its floor.
    pub band_db: f64,
    /// A frame is active when at least this many bands are loud.
    pub min_bands: usize,
    /// And when its energy (250–6000 Hz) is above this level, dB relative
    /// to a full-scale sine (quieter is silence whatever the floor).
    pub abs_db: f64,
    /// The noise floor is the minimum over this many frames.
    pub floor_window: usize,
    /// Inactive frames that end a segment.
    pub hangover: usize,
    /// Frames of audio kept before a segment's first active frame.
    pub pre_roll: usize,
    /// A segment with fewer active frames is dropped (a click).
    pub min_active: usize,
    /// A segment whose frames' speech-band energy (from the first active
    /// frame) spreads less than this (90th − 10th percentile, dB) is
    /// dropped as steady noise.
    pub min_modulation_db: f64,
    /// A segment is cut at this many frames (the decoder's bound).
    pub max_frames: usize,
}

impl Default for VadConfig {
    /// Thresholds measured on espeak-ng speech, silence and sox noise
    /// (docs/speech.md, "Voice activity").
    fn default() -> Self {
        VadConfig {
            band_db: 9.0,
            min_bands: 2,
            abs_db: -65.0,
            floor_window: 100,
            hangover: 50,
            pre_roll: 20,
            min_active: 15,
            min_modulation_db: 6.0,
            max_frames: 1500,
        }
    }
}

/// Why a segment was dropped (counted in [`VadCounters`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dropped {
    /// Too few active frames.
    Short,
    /// A flat level: steady noise.
    Steady,
}

/// What the detector has seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VadCounters {
    /// Frames analysed.
    pub frames: u64,
    /// Active frames.
    pub active_frames: u64,
    /// Segments passed on.
    pub segments: u64,
    /// Segments cut at [`VadConfig::max_frames`].
    pub cut: u64,
    /// Segments dropped as too short.
    pub dropped_short: u64,
    /// Segments dropped as steady noise.
    pub dropped_steady: u64,
}

/// One speech segment.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Its samples (pre-roll, speech, the hangover).
    pub samples: Vec<i16>,
    /// The stream sample index of its first sample.
    pub start: u64,
    /// Active frames in it.
    pub active_frames: usize,
    /// The spread of its frames' speech-band energy (dB).
    pub modulation_db: f64,
    /// Cut at [`VadConfig::max_frames`] (the speech went on).
    pub cut: bool,
}

/// The per-band noise floor: minimum statistics over a window, kept as
/// the minima of sub-windows.
#[derive(Debug, Clone)]
struct Floor {
    sub_len: usize,
    /// Completed sub-windows' minima (per band), oldest first.
    minima: VecDeque<[f64; BANDS]>,
    current: [f64; BANDS],
    in_current: usize,
    subs: usize,
}

impl Floor {
    fn new(window: usize) -> Floor {
        let subs = 8;
        Floor {
            sub_len: (window / subs).max(1),
            minima: VecDeque::with_capacity(subs),
            current: [f64::INFINITY; BANDS],
            in_current: 0,
            subs,
        }
    }

    /// Adds a frame's (smoothed) band energies.
    fn push(&mut self, bands: &[f64; BANDS]) {
        for (c, b) in self.current.iter_mut().zip(bands) {
            *c = c.min(*b);
        }
        self.in_current += 1;
        if self.in_current == self.sub_len {
            if self.minima.len() == self.subs {
                self.minima.pop_front();
            }
            self.minima.push_back(self.current);
            self.current = [f64::INFINITY; BANDS];
            self.in_current = 0;
        }
    }

    /// The floor of band `b` (the minimum over the window, the current
    /// sub-window included).
    fn get(&self, b: usize) -> f64 {
        self.minima
            .iter()
            .map(|m| m[b])
            .fold(self.current[b], f64::min)
    }
}

/// A 512-point complex FFT, in place (iterative radix 2).
fn fft(re: &mut [f64; NFFT], im: &mut [f64; NFFT]) {
    let mut j = 0;
    for i in 1..NFFT {
        let mut bit = NFFT >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= NFFT {
        let ang = -2.0 * std::f64::consts::PI / len as f64;
        for start in (0..NFFT).step_by(len) {
            for k in 0..len / 2 {
                let (s, c) = (ang * k as f64).sin_cos();
                let (a, b) = (start + k, start + k + len / 2);
                let tr = re[b] * c - im[b] * s;
                let ti = re[b] * s + im[b] * c;
                re[b] = re[a] - tr;
                im[b] = im[a] - ti;
                re[a] += tr;
                im[a] += ti;
            }
        }
        len <<= 1;
    }
}

/// The frame analysis: window, FFT, band energies in dB.
#[derive(Debug, Clone)]
struct Analyzer {
    hann: Vec<f64>,
    /// FFT bin ranges of the bands.
    bins: [(usize, usize); BANDS],
    /// dB of a full-scale sine through the same analysis (the reference).
    reference: f64,
}

impl Analyzer {
    fn new() -> Analyzer {
        let hann: Vec<f64> = (0..WINDOW)
            .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / WINDOW as f64).cos())
            .collect();
        let bin = |hz: f64| ((hz * NFFT as f64 / 16_000.0).round() as usize).min(NFFT / 2);
        let mut bins = [(0, 0); BANDS];
        for (b, w) in bins.iter_mut().zip(EDGES.windows(2)) {
            *b = (bin(w[0]), bin(w[1]));
        }
        let mut a = Analyzer {
            hann,
            bins,
            reference: 0.0,
        };
        let sine: Vec<i16> = (0..WINDOW)
            .map(|i| {
                (32_767.0 * (2.0 * std::f64::consts::PI * 1000.0 * i as f64 / 16_000.0).sin())
                    as i16
            })
            .collect();
        let (_, total) = a.bands(&sine);
        a.reference = total;
        a
    }

    /// Band energies (dB) and the total over the bands (dB, relative to
    /// [`Analyzer::reference`] once it is set).
    fn bands(&self, window: &[i16]) -> ([f64; BANDS], f64) {
        let mut re = [0.0; NFFT];
        let mut im = [0.0; NFFT];
        let mean = window.iter().map(|&s| f64::from(s)).sum::<f64>() / window.len().max(1) as f64;
        for ((r, &s), w) in re.iter_mut().zip(window).zip(&self.hann) {
            *r = (f64::from(s) - mean) * w;
        }
        fft(&mut re, &mut im);
        let mut out = [0.0; BANDS];
        let mut total = 0.0;
        for (o, &(lo, hi)) in out.iter_mut().zip(&self.bins) {
            let e: f64 = (lo..hi).map(|k| re[k] * re[k] + im[k] * im[k]).sum();
            total += e;
            // 1e-3: the energy of a window of ±1 LSB noise is far above it,
            // so digital silence gets a finite, very low level.
            *o = 10.0 * (e + 1e-3).log10() - self.reference;
        }
        (out, 10.0 * (total + 1e-3).log10() - self.reference)
    }
}

/// An open segment.
#[derive(Debug, Clone)]
struct Open {
    samples: Vec<i16>,
    start: u64,
    active: usize,
    /// Inactive frames since the last active one.
    quiet: usize,
    /// The speech-band energies (dB) of its frames from the first active
    /// one.
    levels: Vec<f64>,
}

/// The detector. Push samples in any chunk size; segments come out through
/// the callback as they end.
#[derive(Debug, Clone)]
pub struct Vad {
    config: VadConfig,
    analyzer: Analyzer,
    floor: Floor,
    /// Smoothed band energies (the floor's input).
    smooth: Option<[f64; BANDS]>,
    /// Samples not yet framed (less than a window).
    pending: Vec<i16>,
    /// The stream index of `pending[0]`.
    pending_start: u64,
    /// The last `pre_roll` frames' hops, for a segment's start.
    history: VecDeque<i16>,
    open: Option<Open>,
    counters: VadCounters,
}

impl Vad {
    /// A detector with `config`.
    pub fn new(config: VadConfig) -> Vad {
        Vad {
            floor: Floor::new(config.floor_window),
            config,
            analyzer: Analyzer::new(),
            smooth: None,
            pending: Vec::with_capacity(WINDOW * 4),
            pending_start: 0,
            history: VecDeque::with_capacity(config.pre_roll * HOP + HOP),
            open: None,
            counters: VadCounters::default(),
        }
    }

    /// The counters.
    pub fn counters(&self) -> VadCounters {
        self.counters
    }

    /// Sets every band's floor from a whole recording before it is pushed:
    /// the 10th percentile of the band energies of its frames above
    /// [`VadConfig::abs_db`] (digital silence left out, so that zeros after
    /// a recording do not hide its noise). For a file, whose first frames
    /// may already be speech (a stream learns its floor from the noise
    /// before the first word).
    pub fn prime(&mut self, samples: &[i16]) {
        let mut per_band: Vec<Vec<f64>> = vec![Vec::new(); BANDS];
        for w in frame_windows(samples) {
            let (bands, total) = self.analyzer.bands(w);
            if total <= self.config.abs_db {
                continue;
            }
            for (v, b) in per_band.iter_mut().zip(bands) {
                v.push(b);
            }
        }
        if per_band[0].is_empty() {
            return;
        }
        let mut floor = [0.0; BANDS];
        for (f, v) in floor.iter_mut().zip(&mut per_band) {
            *f = percentile(v, 0.1);
        }
        for _ in 0..self.config.floor_window {
            self.floor.push(&floor);
        }
        self.smooth = Some(floor);
    }

    /// Pushes samples; every segment that ends in them goes to `on_segment`.
    pub fn push(&mut self, samples: &[i16], on_segment: &mut dyn FnMut(Segment)) {
        self.pending.extend_from_slice(samples);
        let mut used = 0;
        while self.pending.len() - used >= WINDOW {
            let window: Vec<i16> = self.pending[used..used + WINDOW].to_vec();
            let at = self.pending_start + used as u64;
            self.frame(&window, at, on_segment);
            used += HOP;
        }
        self.pending.drain(..used);
        self.pending_start += used as u64;
    }

    /// Ends the stream: a segment still open is judged and passed on.
    pub fn finish(&mut self, on_segment: &mut dyn FnMut(Segment)) {
        if let Some(mut open) = self.open.take() {
            let rest = self.pending.len().min(WINDOW);
            open.samples.extend_from_slice(&self.pending[..rest]);
            self.close(open, false, on_segment);
        }
        self.pending_start += self.pending.len() as u64;
        self.pending.clear();
        self.history.clear();
    }

    /// One frame: its window starts at stream index `at`; its hop is the
    /// window's first [`HOP`] samples.
    fn frame(&mut self, window: &[i16], at: u64, on_segment: &mut dyn FnMut(Segment)) {
        self.counters.frames += 1;
        let (bands, total) = self.analyzer.bands(window);
        let smooth = match self.smooth {
            // A first-order smoothing (τ ≈ 30 ms) before the minimum.
            Some(s) => {
                let mut n = s;
                for (n, b) in n.iter_mut().zip(&bands) {
                    *n = 0.7 * *n + 0.3 * b;
                }
                n
            }
            None => bands,
        };
        self.smooth = Some(smooth);
        let loud = (0..BANDS)
            .filter(|&b| bands[b] > self.floor.get(b) + self.config.band_db)
            .count();
        let active = loud >= self.config.min_bands && total > self.config.abs_db;
        // The floor learns after the decision, so a frame is compared with
        // the noise before it.
        self.floor.push(&smooth);
        let hop = &window[..HOP];
        if active {
            self.counters.active_frames += 1;
        }
        let level = speech_level(&bands);
        match &mut self.open {
            None if active => {
                let mut samples: Vec<i16> = self.history.iter().copied().collect();
                let start = at - samples.len() as u64;
                samples.extend_from_slice(hop);
                self.open = Some(Open {
                    samples,
                    start,
                    active: 1,
                    quiet: 0,
                    levels: vec![level],
                });
            }
            None => {}
            Some(open) => {
                open.samples.extend_from_slice(hop);
                open.levels.push(level);
                if active {
                    open.active += 1;
                    open.quiet = 0;
                } else {
                    open.quiet += 1;
                }
                let ended = open.quiet >= self.config.hangover;
                let cut = !ended && open.samples.len() / HOP >= self.config.max_frames;
                if ended || cut {
                    if let Some(open) = self.open.take() {
                        self.close(open, cut, on_segment);
                    }
                }
            }
        }
        self.history.extend(hop);
        let keep = self.config.pre_roll * HOP;
        while self.history.len() > keep {
            self.history.pop_front();
        }
    }

    fn close(&mut self, mut open: Open, cut: bool, on_segment: &mut dyn FnMut(Segment)) {
        // Keep at most 300 ms of the trailing quiet frames.
        let drop_tail = open.quiet.saturating_sub(30) * HOP;
        open.samples
            .truncate(open.samples.len().saturating_sub(drop_tail));
        let modulation_db = if open.levels.len() >= 2 {
            let mut l = open.levels.clone();
            percentile(&mut l, 0.9) - percentile(&mut l, 0.1)
        } else {
            0.0
        };
        if open.active < self.config.min_active {
            self.counters.dropped_short += 1;
            tracing::trace!(active = open.active, "vad: segment too short, dropped");
            return;
        }
        if modulation_db < self.config.min_modulation_db {
            self.counters.dropped_steady += 1;
            tracing::debug!(
                modulation_db,
                active = open.active,
                "vad: steady sound, dropped"
            );
            return;
        }
        self.counters.segments += 1;
        if cut {
            self.counters.cut += 1;
        }
        on_segment(Segment {
            samples: open.samples,
            start: open.start,
            active_frames: open.active,
            modulation_db,
            cut,
        });
    }
}

/// The speech band's energy (dB) of a frame's bands.
fn speech_level(bands: &[f64; BANDS]) -> f64 {
    let e: f64 = bands[SPEECH_BANDS]
        .iter()
        .map(|d| 10f64.powf(d / 10.0))
        .sum();
    10.0 * e.max(1e-30).log10()
}

/// The analysis windows of a whole recording, one per hop.
fn frame_windows(samples: &[i16]) -> impl Iterator<Item = &[i16]> {
    (0..)
        .map(|i| i * HOP)
        .take_while(move |&s| s + WINDOW <= samples.len())
        .map(move |s| &samples[s..s + WINDOW])
}

/// The `q` quantile of `v` (sorted in place; `v` not empty).
fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i.min(v.len() - 1)]
}

/// The segments of a whole recording: a detector [`primed`](Vad::prime)
/// on it, pushed all of it, finished.
pub fn segments(samples: &[i16], config: VadConfig) -> Vec<Segment> {
    let mut vad = Vad::new(config);
    vad.prime(samples);
    let mut out = Vec::new();
    vad.push(samples, &mut |s| out.push(s));
    vad.finish(&mut |s| out.push(s));
    out
}

#[cfg(test)]
mod tests;
