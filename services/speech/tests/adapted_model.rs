//! A model folder's own rejection thresholds (an adapted model's
//! `enroll.toml`, `sge speech enroll --reject-…`) are the service's where
//! its command line gives none, a threshold on the command line wins, and
//! a damaged manifest stops the service at start, naming the file. Skips
//! (saying so) without the Sphinx model or espeak-ng/sox;
//! `SGE_REQUIRE_SPHINX=1` (CI) makes that a failure.
#![cfg(feature = "sphinx")]

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::Parser;
use sge_hal::speech::grammar::Grammar;
use sge_hal::speech::synth::{self, Voice};
use sge_speech::{start_recognizer, SpeechArgs};

/// A model folder with Debian's files (linked) and `manifest` as its
/// `enroll.toml`.
fn model_folder(dir: &Path, manifest: &str) -> PathBuf {
    let base = sge_hal::speech::model::model_dir(None);
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    std::os::unix::fs::symlink(base.join("en-us"), dir.join("en-us")).unwrap();
    std::os::unix::fs::symlink(
        base.join("cmudict-en-us.dict"),
        dir.join("cmudict-en-us.dict"),
    )
    .unwrap();
    std::fs::write(dir.join("enroll.toml"), manifest).unwrap();
    dir.to_path_buf()
}

fn manifest(margin: f64) -> String {
    format!(
        "base_model = \"/usr/share/pocketsphinx/model/en-us\"\nsource = \"test\"\nsentences = 0\n\
         aligned = 0\naudio_s = 0.0\nbase_loglik_per_frame = 0.0\nprompts = []\n\n[rejection]\n\
         margin = {margin}\nhidden_speech = 0.3\nword_margin = 35.0\nword_posterior = 0.0\n\
         competitor_gap = 0.0\n"
    )
}

/// `sge-speech --backend sphinx --model MODEL --audio WAV ARGS…`.
fn sphinx_args(model: &Path, wav: &Path, args: &[&str]) -> SpeechArgs {
    let mut argv = vec![
        "sge-speech",
        "--backend",
        "sphinx",
        "--model",
        model.to_str().unwrap(),
        "--audio",
        wav.to_str().unwrap(),
    ];
    argv.extend_from_slice(args);
    SpeechArgs::parse_from(argv)
}

/// What the service hears in `wav` with `model` and the extra `args`.
fn hear(model: &Path, wav: &Path, args: &[&str]) -> String {
    let rx = start_recognizer(&sphinx_args(model, wav, args)).expect("the recognizer");
    // A deadline on a loaded machine, not a wait: the utterance comes when
    // the file's speech ends.
    rx.recv_timeout(Duration::from_secs(60))
        .expect("an utterance from the file")
        .expect("no audio error")
        .text
}

#[test]
fn a_models_own_thresholds_apply_unless_the_command_line_gives_one() {
    if !common::prerequisites("a_models_own_thresholds_apply_unless_the_command_line_gives_one") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("sge-adapted-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let wav = dir.join("press.wav");
    let mut samples = vec![0i16; 8_000];
    samples.extend(synth::say("Leo, try to press the button", &Voice::default()).unwrap());
    samples.extend(vec![0i16; 16_000]);
    sge_hal::speech::audio::write_wav(&wav, &samples, 16_000).unwrap();
    let grammar = Grammar::paper();
    let kind = |text: &str| grammar.parse(text).map(|u| u.kind()).ok();

    // The defaults: heard as the sentence.
    let stock = model_folder(&dir.join("stock"), &manifest(9.0));
    assert_eq!(kind(&hear(&stock, &wav, &[])), Some("action_suggestion"));
    // A model whose own margin rejects everything: rejected…
    let strict = model_folder(&dir.join("strict"), &manifest(-1e9));
    let heard = hear(&strict, &wav, &[]);
    assert_eq!(
        kind(&heard),
        None,
        "rejected with the model's margin, heard {heard:?}"
    );
    // …unless the command line gives the margin.
    assert_eq!(
        kind(&hear(&strict, &wav, &["--reject-margin", "9"])),
        Some("action_suggestion")
    );
    // A damaged manifest is an error at start that names it.
    let broken = model_folder(&dir.join("broken"), "sentences = [");
    let err = start_recognizer(&sphinx_args(&broken, &wav, &[])).expect_err("refused");
    assert!(err.to_string().contains("enroll.toml"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
