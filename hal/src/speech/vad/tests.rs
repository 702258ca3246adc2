//! The detector's unit tests on generated signals (no model, no sox).

use super::*;
use rand::{Rng, SeedableRng};

const SR: usize = 16_000;

fn noise(seconds: f64, rms: f64, seed: u64) -> Vec<i16> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let n = (seconds * SR as f64) as usize;
    // Uniform in ±a has RMS a/√3.
    let a = rms * 3f64.sqrt();
    (0..n).map(|_| rng.gen_range(-a..a) as i16).collect()
}

/// Speech-like: a 150 Hz pulse train's harmonics (up to 3 kHz) switched on
/// and off as 4 syllables per second (180 ms on, 70 ms off), `rms` peak.
fn syllables(seconds: f64, rms: f64) -> Vec<i16> {
    let n = (seconds * SR as f64) as usize;
    (0..n)
        .map(|i| {
            let t = i as f64 / SR as f64;
            let phase = (t * 4.0).fract();
            if phase >= 0.72 {
                return 0;
            }
            // A syllable's rise and fall.
            let envelope = (std::f64::consts::PI * phase / 0.72).sin();
            let v: f64 = (1..20)
                .map(|h| (2.0 * std::f64::consts::PI * 150.0 * h as f64 * t).sin() / h as f64)
                .sum();
            (v * rms * 0.8 * envelope) as i16
        })
        .collect()
}

fn mix(a: &mut [i16], b: &[i16]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x = x.saturating_add(*y);
    }
}

fn run(samples: &[i16], chunk: usize) -> (Vec<Segment>, VadCounters) {
    let mut vad = Vad::new(VadConfig::default());
    let mut out = Vec::new();
    for c in samples.chunks(chunk.max(1)) {
        vad.push(c, &mut |s| out.push(s));
    }
    vad.finish(&mut |s| out.push(s));
    (out, vad.counters())
}

#[test]
fn zeros_and_steady_noise_give_no_segment() {
    for seconds in [3.0, 30.0] {
        let (segs, c) = run(&vec![0; (seconds * SR as f64) as usize], 1024);
        assert!(segs.is_empty(), "{seconds} s of zeros: {c:?}");
        assert_eq!(c.active_frames, 0);
    }
    // Noise from the first sample, and noise starting after silence (the
    // floor has to catch up: the steady-level test drops that segment).
    for rms in [30.0, 300.0, 3000.0] {
        let (segs, c) = run(&noise(8.0, rms, 1), 2048);
        assert!(segs.is_empty(), "noise rms {rms}: {c:?}");
        let mut s = vec![0i16; 3 * SR];
        s.extend(noise(8.0, rms, 2));
        let (segs, c) = run(&s, 4096);
        assert!(segs.is_empty(), "silence then noise rms {rms}: {c:?}");
    }
}

#[test]
fn speech_after_any_leading_silence_is_one_segment() {
    for lead in [0.3, 1.5, 5.0, 30.0] {
        let mut s = vec![0i16; (lead * SR as f64) as usize];
        let speech_at = s.len();
        s.extend(syllables(2.0, 3000.0));
        s.extend(vec![0i16; SR]);
        let (segs, c) = run(&s, 2048);
        assert_eq!(segs.len(), 1, "lead {lead} s: {c:?}");
        let seg = &segs[0];
        // Starts within the pre-roll before the speech, ends after it.
        let start = seg.start as usize;
        assert!(
            start <= speech_at && speech_at - start <= 21 * HOP,
            "{start} vs {speech_at}"
        );
        assert!(
            seg.samples.len() >= 2 * SR - 2 * HOP,
            "{}",
            seg.samples.len()
        );
        assert!(seg.modulation_db > 10.0, "{}", seg.modulation_db);
    }
}

#[test]
fn speech_in_steady_noise_is_found_and_the_noise_is_not() {
    let mut s = noise(4.0, 100.0, 3);
    let mut speech = vec![0i16; 2 * SR];
    speech.extend(syllables(1.5, 1500.0));
    speech.resize(4 * SR, 0);
    mix(&mut s, &speech);
    let (segs, c) = run(&s, 1000);
    assert_eq!(segs.len(), 1, "{c:?}");
    let start = segs[0].start as usize;
    assert!(
        (2 * SR - 21 * HOP..=2 * SR + 5 * HOP).contains(&start),
        "{start}"
    );
}

#[test]
fn chunk_size_does_not_change_the_segments() {
    let mut s = vec![0i16; SR];
    s.extend(syllables(1.0, 2000.0));
    s.extend(vec![0i16; SR]);
    s.extend(syllables(0.8, 2000.0));
    s.extend(vec![0i16; SR]);
    let (a, _) = run(&s, 1);
    let (b, _) = run(&s, 160);
    let (c, _) = run(&s, s.len());
    assert_eq!(a.len(), 2);
    assert_eq!(a, b);
    assert_eq!(a, c);
}

#[test]
fn long_speech_is_cut_at_the_bound_and_clicks_are_dropped() {
    let config = VadConfig::default();
    let (segs, c) = run(&syllables(20.0, 2000.0), 4096);
    assert!(segs.len() >= 2, "{c:?}");
    assert!(segs[0].cut && segs[0].samples.len() <= config.max_frames * HOP + 20 * HOP);
    assert_eq!(c.cut, segs.iter().filter(|s| s.cut).count() as u64);
    // A 50 ms click in silence.
    let mut s = vec![0i16; SR];
    s.extend(syllables(0.05, 8000.0));
    s.extend(vec![0i16; SR]);
    let (segs, c) = run(&s, 512);
    assert!(segs.is_empty(), "{c:?}");
    assert_eq!(c.dropped_short, 1);
}

#[test]
fn a_primed_detector_finds_speech_at_the_first_sample() {
    let mut s = syllables(1.5, 3000.0);
    s.extend(vec![0i16; SR / 2]);
    let segs = segments(&s, VadConfig::default());
    assert_eq!(segs.len(), 1);
    assert_eq!(segs[0].start, 0);
}

#[test]
fn the_fft_finds_a_sine_in_its_band() {
    let a = Analyzer::new();
    let sine: Vec<i16> = (0..WINDOW)
        .map(|i| {
            (8000.0 * (2.0 * std::f64::consts::PI * 1200.0 * i as f64 / 16_000.0).sin()) as i16
        })
        .collect();
    let (bands, total) = a.bands(&sine);
    // 1200 Hz is in band 3 (1000–1500 Hz), 12 dB below full scale.
    let loudest = (0..BANDS)
        .max_by(|&x, &y| bands[x].total_cmp(&bands[y]))
        .unwrap();
    assert_eq!(loudest, 3);
    assert!((total + 12.2).abs() < 1.0, "{total}");
}
