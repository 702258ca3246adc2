//! [`evaluate`]: the recognizer as a new user meets it — every sentence of
//! the grammar and every [`NEAR_MISSES`] phrase spoken by espeak-ng with
//! the chosen voices and speeds, optionally mixed with noise at an SNR, fed
//! as one stream (noise or silence between the utterances) to one
//! long-lived recognizer; plus silence and steady noise alone, which must
//! give no act. `sge speech eval` prints the tables and writes the JSON.

use std::collections::BTreeMap;
use std::time::Instant;

use super::{SphinxModel, SphinxOptions, SphinxRecognizer, SpokenError};
use crate::speech::grammar::{Grammar, Utterance};
use crate::speech::recognizer::{Hypothesis, Recognizer};
use crate::speech::reject::Rejection;
use crate::speech::synth::{self, Noise, NoiseTape, Voice};

/// The shipped near-miss list (`near_misses.txt`: wrong name, unknown
/// object or colour, partial sentences), one phrase a line, `#` comments.
pub const NEAR_MISSES: &str = include_str!("near_misses.txt");

/// The phrases of [`NEAR_MISSES`].
pub fn near_misses() -> Vec<&'static str> {
    NEAR_MISSES
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect()
}

/// What to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalConfig {
    /// Voices and speeds: every pair is a speaker.
    pub voices: Vec<Voice>,
    /// Mix `noise` at this SNR (dB, speech power over its loud frames
    /// against the noise's); `None`: clean speech, silence between.
    pub snr_db: Option<f64>,
    /// The noise for `snr_db`.
    pub noise: Noise,
    /// Every `stride`-th grammar sentence (1: all).
    pub stride: usize,
    /// Also run the silence and steady-noise trials (0 acts expected).
    pub noise_trials: bool,
    /// Grammar sentences left out (the enrolment sentences of an adapted
    /// model, [`crate::speech::adapt::Manifest`]: evaluation stays on
    /// sentences the model was not adapted on).
    pub exclude: std::collections::BTreeSet<String>,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            voices: vec![Voice::default()],
            snr_db: None,
            noise: Noise::White,
            stride: 1,
            noise_trials: true,
            exclude: std::collections::BTreeSet::new(),
        }
    }
}

/// A trial's set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TrialSet {
    /// A grammar sentence: one right act expected.
    InGrammar,
    /// A near-miss phrase: no act expected.
    NearMiss,
    /// Silence or noise alone: no act (and no utterance) expected.
    Noise,
}

/// One utterance the recognizer passed on during a trial.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Heard {
    /// The hypothesis text (the rejection text when rejected).
    pub text: String,
    /// The grammar search's words.
    pub words: String,
    /// Rejected.
    pub rejected: bool,
    /// The rejection margin.
    pub margin: Option<f64>,
    /// The hidden speech.
    pub hidden_speech: Option<f64>,
    /// The largest per-word margin.
    pub word_margin: Option<f64>,
    /// The smallest lattice word posterior of the best path.
    pub word_posterior: Option<f64>,
    /// The n-best competitor's gap per frame (`None` without rejection or
    /// without a competitor).
    pub competitor_gap: Option<f64>,
    /// Utterance frames.
    pub frames: Option<u32>,
    /// The act the words parse to, rejected or not (`Debug` form).
    pub act: Option<String>,
    /// The n-best list: words, path score, worst word margin, act.
    pub alternatives: Vec<(String, i32, f64, Option<String>)>,
}

/// One trial's outcome.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Trial {
    /// Its set.
    pub set: TrialSet,
    /// What was said (or the noise, e.g. `pink 30 s`).
    pub text: String,
    /// The speaker, e.g. `en-us+f3 130`.
    pub speaker: String,
    /// What the recognizer passed on.
    pub heard: Vec<Heard>,
    /// The acts those parse to (kind and details, `Debug` form).
    pub acts: Vec<String>,
    /// The expected act (`Debug` form; in grammar only).
    pub expected: Option<String>,
    /// In grammar: exactly the expected act; otherwise: no act.
    pub right: bool,
    /// Seconds of audio fed (the utterance with its lead and tail).
    pub audio_seconds: f64,
    /// Seconds the recognizer spent on it.
    pub decode_seconds: f64,
}

/// Right / total of a group.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct Tally {
    /// Right trials.
    pub right: usize,
    /// Trials.
    pub total: usize,
}

impl Tally {
    /// Right / total (1 when empty).
    pub fn rate(&self) -> f64 {
        if self.total == 0 {
            1.0
        } else {
            self.right as f64 / self.total as f64
        }
    }
}

/// The evaluation's result.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EvalReport {
    /// The SNR (None: clean).
    pub snr_db: Option<f64>,
    /// The noise mixed in.
    pub noise: &'static str,
    /// In-grammar right acts per speaker.
    pub in_grammar: BTreeMap<String, Tally>,
    /// Near misses rejected per speaker.
    pub near_miss: BTreeMap<String, Tally>,
    /// Silence/noise trials with no act.
    pub noise_only: Tally,
    /// Most frequent sentence confusions: (said, heard, count).
    pub confusions: Vec<(String, String, usize)>,
    /// Most frequent word substitutions in wrong acts: (said, heard, count).
    pub word_confusions: Vec<(String, String, usize)>,
    /// Seconds of audio fed to the recognizer.
    pub audio_seconds: f64,
    /// Seconds the recognizer spent on it (one thread).
    pub decode_seconds: f64,
    /// Every trial.
    pub trials: Vec<Trial>,
}

impl EvalReport {
    /// Several reports as one (their trials together, the tables
    /// recomputed): e.g. one per speaker, each with the model adapted to it.
    pub fn combine(config: &EvalConfig, parts: Vec<EvalReport>) -> EvalReport {
        let (mut trials, mut audio_s, mut decode_s) = (Vec::new(), 0.0, 0.0);
        for p in parts {
            trials.extend(p.trials);
            audio_s += p.audio_seconds;
            decode_s += p.decode_seconds;
        }
        report(config, trials, audio_s, decode_s)
    }

    /// Real-time factor: decode time / audio time (one core).
    pub fn rtf(&self) -> f64 {
        self.decode_seconds / self.audio_seconds.max(1e-9)
    }

    /// The real-time factor over the spoken trials only (no noise-alone
    /// trials, which the detector drops before the decoder).
    pub fn speech_rtf(&self) -> f64 {
        let (a, d) = self
            .trials
            .iter()
            .filter(|t| t.set != TrialSet::Noise)
            .fold((0.0, 0.0), |(a, d), t| {
                (a + t.audio_seconds, d + t.decode_seconds)
            });
        d / f64::max(a, 1e-9)
    }

    /// The sum of a table.
    pub fn total(table: &BTreeMap<String, Tally>) -> Tally {
        table.values().fold(Tally::default(), |a, t| Tally {
            right: a.right + t.right,
            total: a.total + t.total,
        })
    }

    /// The tables as text.
    pub fn tables(&self) -> String {
        let mut s = String::new();
        let cond = self.snr_db.map_or("clean".to_string(), |d| {
            format!("{} noise at {d} dB SNR", self.noise)
        });
        s += &format!("condition: {cond}\n\n| speaker | right acts (in grammar) | near misses rejected |\n|---|---|---|\n");
        for (k, t) in &self.in_grammar {
            let n = self.near_miss.get(k).copied().unwrap_or_default();
            s += &format!("| {k} | {} | {} |\n", fmt_tally(t), fmt_tally(&n));
        }
        s += &format!(
            "| all | **{}** | **{}** |\n",
            fmt_tally(&Self::total(&self.in_grammar)),
            fmt_tally(&Self::total(&self.near_miss))
        );
        if self.noise_only.total > 0 {
            s += &format!(
                "\nsilence / steady noise alone with no act: {}\n",
                fmt_tally(&self.noise_only)
            );
        }
        s += &format!(
            "real-time factor (decode, one thread): {:.3} over the spoken trials \
             ({:.1} s of silence or noise around each utterance included), {:.3} over all \
             ({:.1} s for {:.1} s of audio)\n",
            self.speech_rtf(),
            LEAD_S + TAIL_S,
            self.rtf(),
            self.decode_seconds,
            self.audio_seconds
        );
        if !self.word_confusions.is_empty() {
            s += "\nworst word confusions (said -> heard, in wrong acts):\n";
            for (a, b, n) in self.word_confusions.iter().take(10) {
                s += &format!("  {n:>3}  {a} -> {b}\n");
            }
        }
        if !self.confusions.is_empty() {
            s += "\nworst sentence confusions (said -> heard):\n";
            for (a, b, n) in self.confusions.iter().take(15) {
                s += &format!("  {n:>3}  {a:?} -> {b:?}\n");
            }
        }
        s
    }
}

fn fmt_tally(t: &Tally) -> String {
    format!("{}/{} = {:.1} %", t.right, t.total, 100.0 * t.rate())
}

/// Lead and tail around each utterance (s): longer than the detector's
/// hangover, so each utterance ends within its trial.
const LEAD_S: f64 = 0.6;
const TAIL_S: f64 = 1.0;

/// Evaluates the recognizer built from `grammar`, `model`, `options` on
/// `config` (module docs); `progress(done, total)` after each trial.
///
/// # Errors
/// [`SpokenError`]: a recognizer that cannot start, espeak-ng/sox, decoding.
pub fn evaluate(
    grammar: &Grammar,
    model: &SphinxModel,
    options: &SphinxOptions,
    config: &EvalConfig,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<EvalReport, SpokenError> {
    let sentences: Vec<_> = grammar
        .sentences()
        .into_iter()
        .step_by(config.stride.max(1))
        .filter(|s| !config.exclude.contains(&s.text))
        .collect();
    let misses = near_misses();
    let mut jobs: Vec<(TrialSet, String, Option<Utterance>, Voice)> = Vec::new();
    for v in &config.voices {
        for s in &sentences {
            jobs.push((
                TrialSet::InGrammar,
                s.text.clone(),
                Some(s.utterance.clone()),
                v.clone(),
            ));
        }
        for m in &misses {
            jobs.push((TrialSet::NearMiss, m.to_string(), None, v.clone()));
        }
    }
    let mut tape = match config.snr_db {
        Some(_) => Some(NoiseTape::new(synth::noise(config.noise, 30.0, 1.0)?)),
        None => None,
    };
    let mut rec = SphinxRecognizer::new(grammar, model, options)?;
    let (mut audio_s, mut decode_s) = (0.0, 0.0);
    let mut trials = Vec::new();
    let noise_jobs = if config.noise_trials {
        noise_trials()
    } else {
        Vec::new()
    };
    let total = jobs.len() + noise_jobs.len();
    // Synthesis on a second thread, decoding on this one.
    let (tx, rx) = std::sync::mpsc::sync_channel::<Result<Vec<i16>, synth::SynthError>>(8);
    std::thread::scope(|scope| -> Result<(), SpokenError> {
        let texts: Vec<(String, Voice)> = jobs.iter().map(|j| (j.1.clone(), j.3.clone())).collect();
        scope.spawn(move || {
            for (t, v) in texts {
                if tx.send(synth::say(&t, &v)).is_err() {
                    return;
                }
            }
        });
        for (i, (set, text, expected, voice)) in jobs.iter().enumerate() {
            let speech = rx
                .recv()
                .map_err(|_| synth::SynthError::Espeak("the synthesis thread stopped".into()))??;
            let lead = (LEAD_S * 16_000.0) as usize;
            let tail = (TAIL_S * 16_000.0) as usize;
            let mut mixed: Vec<f64> = vec![0.0; lead];
            mixed.extend(speech.iter().map(|&x| f64::from(x)));
            mixed.resize(lead + speech.len() + tail, 0.0);
            if let (Some(tape), Some(snr)) = (tape.as_mut(), config.snr_db) {
                tape.mix_into(&mut mixed, &speech, snr);
            }
            let samples = synth::to_samples(&mixed);
            let (heard, a, d) = stream_through(&mut rec, &samples, false)?;
            audio_s += a;
            decode_s += d;
            let mut t = judge(
                grammar,
                *set,
                text,
                &speaker(voice),
                expected.as_ref(),
                heard,
            );
            (t.audio_seconds, t.decode_seconds) = (a, d);
            trials.push(t);
            progress(i + 1, total);
        }
        Ok(())
    })?;
    // Silence and noise alone, through a fresh recognizer each (a stream
    // that starts with them), then ended.
    for (k, (name, samples)) in noise_jobs.into_iter().enumerate() {
        let samples = samples?;
        let mut fresh = SphinxRecognizer::new(grammar, model, options)?;
        let (heard, a, d) = stream_through(&mut fresh, &samples, true)?;
        audio_s += a;
        decode_s += d;
        let mut t = judge(grammar, TrialSet::Noise, &name, "-", None, heard);
        (t.audio_seconds, t.decode_seconds) = (a, d);
        trials.push(t);
        progress(jobs.len() + k + 1, total);
    }
    Ok(report(config, trials, audio_s, decode_s))
}

/// The silence and noise trials (3–60 s; quiet to loud).
#[allow(clippy::type_complexity)]
fn noise_trials() -> Vec<(String, Result<Vec<i16>, synth::SynthError>)> {
    let mut out = Vec::new();
    for s in [3.0, 30.0, 60.0] {
        out.push((
            format!("zeros {s} s"),
            Ok(vec![0i16; (s * 16_000.0) as usize]),
        ));
    }
    for kind in [Noise::White, Noise::Pink, Noise::Room] {
        for (s, gain) in [(3.0, 0.3), (10.0, 0.01), (60.0, 0.05)] {
            out.push((
                format!("{} {s} s vol {gain}", kind.name()),
                synth::noise(kind, s, gain),
            ));
        }
    }
    out
}

fn speaker(v: &Voice) -> String {
    format!("{} {}", v.name, v.speed)
}

/// Feeds `samples` in 2048-sample chunks (and `finish`es when `end`):
/// the utterances passed on, the audio and the decode seconds.
fn stream_through(
    rec: &mut SphinxRecognizer,
    samples: &[i16],
    end: bool,
) -> Result<(Vec<Hypothesis>, f64, f64), SpokenError> {
    let mut heard = Vec::new();
    let t = Instant::now();
    for c in samples.chunks(2048) {
        rec.feed(c, &mut |h| heard.push(h))?;
    }
    if end {
        rec.finish(&mut |h| heard.push(h))?;
    }
    Ok((
        heard,
        samples.len() as f64 / 16_000.0,
        t.elapsed().as_secs_f64(),
    ))
}

fn judge(
    grammar: &Grammar,
    set: TrialSet,
    text: &str,
    speaker: &str,
    expected: Option<&Utterance>,
    heard: Vec<Hypothesis>,
) -> Trial {
    let parsed: Vec<Utterance> = heard
        .iter()
        .filter_map(|h| grammar.parse(&h.text).ok())
        .collect();
    let right = match expected {
        Some(e) => parsed.len() == 1 && &parsed[0] == e,
        None => parsed.is_empty(),
    };
    Trial {
        set,
        text: text.to_string(),
        speaker: speaker.to_string(),
        heard: heard
            .iter()
            .map(|h| Heard {
                text: h.text.clone(),
                words: h.words.clone(),
                rejected: h.rejected,
                margin: h.evidence.map(|e| e.margin()),
                hidden_speech: h.evidence.map(|e| e.hidden_speech()),
                word_margin: h.evidence.map(|e| e.worst_word_margin),
                word_posterior: h.evidence.map(|e| e.min_word_posterior),
                competitor_gap: h
                    .evidence
                    .map(|e| e.competitor_gap)
                    .filter(|g| g.is_finite()),
                frames: h.evidence.map(|e| e.frames),
                alternatives: h
                    .alternatives
                    .iter()
                    .map(|a| {
                        (
                            a.words.clone(),
                            a.score,
                            a.worst_word_margin,
                            grammar.parse(&a.words).ok().map(|u| format!("{u:?}")),
                        )
                    })
                    .collect(),
                act: grammar.parse(&h.words).ok().map(|u| format!("{u:?}")),
            })
            .collect(),
        acts: parsed.iter().map(|u| format!("{u:?}")).collect(),
        expected: expected.map(|u| format!("{u:?}")),
        right,
        audio_seconds: 0.0,
        decode_seconds: 0.0,
    }
}

/// What a wrong trial was heard as, for the confusion table.
fn heard_as(t: &Trial) -> String {
    match t.heard.as_slice() {
        [] => "(nothing)".to_string(),
        [h] if h.rejected => format!(
            "rejected ({})",
            if h.words.is_empty() { "-" } else { &h.words }
        ),
        [h] => h.words.clone(),
        many => many
            .iter()
            .map(|h| h.words.as_str())
            .collect::<Vec<_>>()
            .join(" | "),
    }
}

fn normalize(s: &str) -> Vec<String> {
    s.split_whitespace()
        .map(|w| {
            w.trim_matches(|c: char| !c.is_alphanumeric() && c != '\'')
                .to_lowercase()
        })
        // The grammar takes both spellings for the same word.
        .map(|w| if w == "its" { "it's".to_string() } else { w })
        .filter(|w| !w.is_empty())
        .collect()
}

/// Word substitutions of the best alignment of `a` with `b`.
fn substitutions(a: &[String], b: &[String]) -> Vec<(String, String)> {
    let (n, m) = (a.len(), b.len());
    let mut d = vec![vec![0usize; m + 1]; n + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=n {
        for j in 1..=m {
            let sub = d[i - 1][j - 1] + usize::from(a[i - 1] != b[j - 1]);
            d[i][j] = sub.min(d[i - 1][j] + 1).min(d[i][j - 1] + 1);
        }
    }
    let (mut i, mut j, mut out) = (n, m, Vec::new());
    while i > 0 && j > 0 {
        let sub = d[i - 1][j - 1] + usize::from(a[i - 1] != b[j - 1]);
        if d[i][j] == sub {
            if a[i - 1] != b[j - 1] {
                out.push((a[i - 1].clone(), b[j - 1].clone()));
            }
            i -= 1;
            j -= 1;
        } else if d[i][j] == d[i - 1][j] + 1 {
            out.push((a[i - 1].clone(), "(deleted)".into()));
            i -= 1;
        } else {
            out.push(("(inserted)".into(), b[j - 1].clone()));
            j -= 1;
        }
    }
    out
}

fn report(config: &EvalConfig, trials: Vec<Trial>, audio_s: f64, decode_s: f64) -> EvalReport {
    let mut in_grammar: BTreeMap<String, Tally> = BTreeMap::new();
    let mut near_miss: BTreeMap<String, Tally> = BTreeMap::new();
    let mut noise_only = Tally::default();
    let mut conf: BTreeMap<(String, String), usize> = BTreeMap::new();
    let mut words: BTreeMap<(String, String), usize> = BTreeMap::new();
    for t in &trials {
        let tally = match t.set {
            TrialSet::InGrammar => in_grammar.entry(t.speaker.clone()).or_default(),
            TrialSet::NearMiss => near_miss.entry(t.speaker.clone()).or_default(),
            TrialSet::Noise => &mut noise_only,
        };
        tally.total += 1;
        tally.right += usize::from(t.right);
        if !t.right {
            *conf.entry((t.text.clone(), heard_as(t))).or_default() += 1;
            if t.set == TrialSet::InGrammar && t.heard.len() == 1 && !t.heard[0].rejected {
                for p in substitutions(&normalize(&t.text), &normalize(&t.heard[0].words)) {
                    *words.entry(p).or_default() += 1;
                }
            }
        }
    }
    let sorted = |m: BTreeMap<(String, String), usize>| {
        let mut v: Vec<(String, String, usize)> =
            m.into_iter().map(|((a, b), n)| (a, b, n)).collect();
        v.sort_by(|x, y| y.2.cmp(&x.2).then_with(|| x.0.cmp(&y.0)));
        v
    };
    EvalReport {
        snr_db: config.snr_db,
        noise: config.noise.name(),
        in_grammar,
        near_miss,
        noise_only,
        confusions: sorted(conf),
        word_confusions: sorted(words),
        audio_seconds: audio_s,
        decode_seconds: decode_s,
        trials,
    }
}

/// The rates the report's trials would have with `rejection` (`None`:
/// off): in-grammar right acts, near misses rejected, noise trials without
/// an act. Re-judges each heard utterance from its measures and words, so
/// one run gives the whole trade-off (`sge speech eval --sweep`).
pub fn rejudge(
    grammar: &Grammar,
    report: &EvalReport,
    rejection: Option<&Rejection>,
) -> [Tally; 3] {
    let mut out = [Tally::default(); 3];
    for t in &report.trials {
        let accepted: Vec<Utterance> = t
            .heard
            .iter()
            .filter(|h| {
                !h.words.is_empty()
                    && rejection.is_none_or(|r| {
                        h.margin.is_none_or(|m| m <= r.margin)
                            && h.hidden_speech.is_none_or(|x| x <= r.hidden_speech)
                            && h.word_margin.is_none_or(|w| w <= r.word_margin)
                            && h.word_posterior.is_none_or(|p| p >= r.word_posterior)
                            && h.competitor_gap.is_none_or(|g| g >= r.competitor_gap)
                    })
            })
            .filter_map(|h| grammar.parse(&h.words).ok())
            .collect();
        let (i, right) = match t.set {
            TrialSet::InGrammar => {
                let expected = grammar.parse(&t.text).ok();
                (
                    0,
                    accepted.len() == 1 && expected.as_ref() == accepted.first(),
                )
            }
            TrialSet::NearMiss => (1, accepted.is_empty()),
            TrialSet::Noise => (2, accepted.is_empty()),
        };
        out[i].total += 1;
        out[i].right += usize::from(right);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_near_miss_is_in_the_grammar() {
        let g = Grammar::paper();
        let misses = near_misses();
        assert!(misses.len() >= 30, "{}", misses.len());
        for m in misses {
            assert!(g.parse(m).is_err(), "{m:?} parses: {:?}", g.parse(m));
        }
    }

    #[test]
    fn substitutions_align_words() {
        let w = |s: &str| normalize(s);
        assert_eq!(
            substitutions(&w("Look Leo, it's closed"), &w("look leo it's blue")),
            vec![("closed".to_string(), "blue".to_string())]
        );
        let s = substitutions(&w("Leo, let's make it red"), &w("leo is it red"));
        assert_eq!(s.len(), 2, "{s:?}"); // let's -> is, make deleted
        assert!(substitutions(&w("good job"), &w("good job")).is_empty());
    }
}
