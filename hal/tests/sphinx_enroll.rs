//! MLLR speaker adaptation (`sge speech enroll`, issue 14): enrolment on a
//! voice the stock model hears badly makes that voice's *other* sentences
//! recognized, measured side by side with the stock model in one run; and
//! a recording of the wrong sentence is refused by name.
//!
//! Needs `--features sphinx`, the model (apt-get install
//! pocketsphinx-en-us), espeak-ng + sox, and the adaptation tools
//! (apt-get install sphinxtrain pocketsphinx sphinxbase-utils). Without them
//! each test prints why and skips; `SGE_REQUIRE_SPHINX=1` (CI) makes a
//! missing prerequisite a failure.
#![cfg(feature = "sphinx")]

mod common;

use std::path::PathBuf;

use sge_hal::speech::adapt::{self, EnrollError, EnrollRequest, EnrollSource, Manifest};
use sge_hal::speech::grammar::Grammar;
use sge_hal::speech::sphinx::{recognize_spoken, SphinxModel, SphinxOptions};
use sge_hal::speech::synth::{self, Voice};
use sge_hal::speech::Rejection;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sge-enroll-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Right acts of `voice` on the grammar's even-numbered sentences (never
/// enrolment sentences), every 4th: 41 sentences.
fn right_acts(model: &SphinxModel, voice: &Voice) -> (usize, usize) {
    let grammar = Grammar::paper();
    let sentences: Vec<_> = grammar.sentences().into_iter().step_by(4).collect();
    let jobs: Vec<(String, Voice)> = sentences
        .iter()
        .map(|s| (s.text.clone(), voice.clone()))
        .collect();
    let threads = std::thread::available_parallelism()
        .map_or(2, |n| n.get())
        .clamp(1, 4);
    // Each model with its own thresholds (an adapted model's are tighter).
    let options = SphinxOptions {
        rejection: Some(model.rejection().expect("a readable manifest")),
        ..SphinxOptions::default()
    };
    let hyps =
        recognize_spoken(&grammar, model, &options, &jobs, threads).expect("speak and decode");
    let right = sentences
        .iter()
        .zip(&hyps)
        .filter(|(s, h)| !h.rejected && grammar.parse(&h.text).ok().as_ref() == Some(&s.utterance))
        .count();
    (right, sentences.len())
}

#[test]
fn enrolment_makes_a_badly_heard_voice_recognized() {
    let Some(stock) = common::prerequisites("enrolment_makes_a_badly_heard_voice_recognized", true)
    else {
        return;
    };
    // en-029 at 130 wpm: a voice the stock model gets wrong most of the time
    // (docs/speech.md: 24 % right acts), never used to tune anything.
    let voice = Voice {
        name: "en-029".into(),
        speed: 130,
    };
    let out = temp_dir("adapted");
    let grammar = Grammar::paper();
    let request = EnrollRequest {
        base_model: sge_hal::speech::model::model_dir(None),
        out: out.clone(),
        prompts: adapt::prompts(&grammar, 20),
        source: EnrollSource::Synth {
            voice: voice.clone(),
            noise: None,
        },
        // Thresholds stored with the model are the ones its recognizers use.
        rejection: Rejection {
            margin: 8.5,
            ..Rejection::default()
        },
    };
    let report = adapt::enroll(&request).expect("enroll");
    assert_eq!(report.manifest.aligned, 20);
    assert!(report
        .utterances
        .iter()
        .all(|u| u.loglik_per_frame.is_some()));
    let manifest = Manifest::read(&out).unwrap().expect("a manifest");
    assert_eq!(manifest, report.manifest);
    assert!(manifest.prompts.iter().all(|p| p.sentence % 2 == 1));
    // A second enrolment into the same folder is refused, the model kept.
    let again = adapt::enroll(&request).unwrap_err();
    assert!(matches!(again, EnrollError::OutExists(_)), "{again}");

    let adapted = SphinxModel::locate(Some(&out)).expect("the folder is a model");
    assert_eq!(adapted.rejection(), Ok(request.rejection));
    assert_eq!(stock.rejection(), Ok(Rejection::default()));
    let (stock_right, n) = right_acts(&stock, &voice);
    let (adapted_right, _) = right_acts(&adapted, &voice);
    eprintln!("en-029 130 wpm, {n} held-out sentences: stock {stock_right} right, adapted {adapted_right}");
    // Measured 10/41 → 41/41 (docs/speech.md); the floors leave room for
    // other machines' espeak-ng builds.
    assert!(adapted_right * 100 >= n * 80, "adapted {adapted_right}/{n}");
    assert!(
        adapted_right >= stock_right + n / 4,
        "stock {stock_right}, adapted {adapted_right} of {n}"
    );
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_recording_of_another_sentence_is_refused_by_name() {
    let Some(stock) =
        common::prerequisites("a_recording_of_another_sentence_is_refused_by_name", true)
    else {
        return;
    };
    let grammar = Grammar::paper();
    let prompts = adapt::prompts(&grammar, 4);
    let voice = Voice {
        name: "en-gb-x-rp".into(),
        speed: 150,
    };
    let recordings = temp_dir("recordings");
    std::fs::create_dir_all(&recordings).unwrap();
    for (i, p) in prompts.iter().enumerate() {
        // enroll02 says "No" instead of its prompt.
        let text = if i == 2 { "No" } else { p.text.as_str() };
        let samples = synth::say(text, &voice).unwrap();
        sge_hal::speech::audio::write_wav(
            &recordings.join(format!("{}.wav", p.id)),
            &samples,
            16_000,
        )
        .unwrap();
    }
    let audio = adapt::enrolment_audio(&prompts, &EnrollSource::Recordings(recordings.clone()))
        .expect("the files themselves are fine");
    let err = adapt::check::check_recordings(&grammar, &stock, &recordings, &prompts, &audio)
        .unwrap_err();
    let EnrollError::Recordings { problems, .. } = &err else {
        panic!("{err}");
    };
    assert_eq!(problems.len(), 1, "{problems:#?}");
    assert!(
        problems[0].contains("enroll02") && problems[0].contains("heard"),
        "{err}"
    );
    // The right recordings pass.
    let right: Vec<_> = prompts
        .iter()
        .cloned()
        .enumerate()
        .filter(|(i, _)| *i != 2)
        .map(|(_, p)| p)
        .collect();
    let right_audio: Vec<_> = audio
        .iter()
        .cloned()
        .enumerate()
        .filter(|(i, _)| *i != 2)
        .map(|(_, a)| a)
        .collect();
    adapt::check::check_recordings(&grammar, &stock, &recordings, &right, &right_audio)
        .expect("right sentences pass");
    std::fs::remove_dir_all(&recordings).unwrap();
}

#[test]
fn enrolment_noise_is_mixed_at_the_asked_snr() {
    if common::prerequisites("enrolment_noise_is_mixed_at_the_asked_snr", true).is_none() {
        return;
    }
    use sge_hal::speech::synth::{with_noise, Mix, Noise};
    let tone: Vec<i16> = (0..32_000)
        .map(|i| (8000.0 * (i as f64 * 0.07).sin()) as i16)
        .collect();
    let power = |s: &[f64]| s.iter().map(|x| x * x).sum::<f64>() / s.len() as f64;
    for (kind, snr) in [(Noise::White, 15.0), (Noise::Pink, 5.0)] {
        let mix = Mix {
            noise: kind,
            snr_db: snr,
        };
        let mixed = with_noise(std::slice::from_ref(&tone), mix).unwrap();
        let noise: Vec<f64> = mixed[0]
            .iter()
            .zip(&tone)
            .map(|(&m, &t)| f64::from(m) - f64::from(t))
            .collect();
        let speech: Vec<f64> = tone.iter().map(|&t| f64::from(t)).collect();
        let got = 10.0 * (power(&speech) / power(&noise)).log10();
        assert!(
            (got - snr).abs() < 0.5,
            "{kind:?}: {got:.2} dB, asked {snr}"
        );
    }
    // Two utterances get different stretches of the noise.
    let white = Mix {
        noise: Noise::White,
        snr_db: 15.0,
    };
    let two = with_noise(&[tone.clone(), tone.clone()], white).unwrap();
    assert_ne!(two[0], two[1]);
}
