//! `sge speech prompts` and `sge speech enroll` from the command line: the
//! prompts a teacher records, and every refusal with its reason. (The
//! adaptation itself is tested in `hal/tests/sphinx_enroll.rs`.)

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use sge_hal::speech::grammar::Grammar;

const SGE: &str = env!("CARGO_BIN_EXE_sge");

fn sge(args: &[&str]) -> Output {
    Command::new(SGE).args(args).output().expect("run sge")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sge-enroll-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `sge speech enroll --out OUT ARGS…`, which must fail: its stderr.
fn enroll_fails(out: &Path, args: &[&str]) -> String {
    let mut all = vec!["speech", "enroll", "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    let o = sge(&all);
    assert!(!o.status.success(), "{all:?} succeeded: {o:?}");
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// Whether this machine can enroll at all (SphinxTrain, the model).
fn can_enroll() -> bool {
    sge_hal::speech::adapt::tools().is_ok()
        && sge_hal::speech::model::model_dir(None)
            .join("en-us/sendump")
            .is_file()
}

#[test]
fn prompts_are_grammar_sentences_with_file_ids() {
    let out = sge(&["speech", "prompts", "--sentences", "12"]);
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 12, "{text}");
    let g = Grammar::paper();
    for (i, l) in lines.iter().enumerate() {
        let (id, sentence) = l.split_once('\t').expect("ID<TAB>TEXT");
        assert_eq!(id, format!("enroll{i:02}"));
        assert!(g.parse(sentence).is_ok(), "{sentence:?} is the grammar's");
    }
    // Another robot name, another grammar.
    let out = sge(&[
        "speech",
        "prompts",
        "--sentences",
        "3",
        "--robot-name",
        "Kismet",
    ]);
    assert!(String::from_utf8(out.stdout).unwrap().contains("Kismet"));
}

#[test]
fn enroll_needs_exactly_one_source() {
    let dir = temp_dir("source");
    let out_dir = dir.join("model");
    let both = enroll_fails(
        &out_dir,
        &["--voice", "en", "--recordings", dir.to_str().unwrap()],
    );
    assert!(both.contains("cannot be used with"), "{both}");
    let neither = enroll_fails(&out_dir, &[]);
    assert!(neither.contains("--voice"), "{neither}");
    let no_reject = enroll_fails(&out_dir, &["--voice", "en", "--no-reject"]);
    assert!(no_reject.contains("not stored"), "{no_reject}");
    assert!(!out_dir.exists(), "nothing written");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn enroll_refuses_an_existing_model_and_names_missing_recordings() {
    let dir = temp_dir("refusals");
    let model = dir.join("model");
    std::fs::create_dir_all(&model).unwrap();
    std::fs::write(model.join("keep.txt"), b"mine").unwrap();
    let err = enroll_fails(&model, &["--voice", "en"]);
    if !can_enroll() {
        assert!(err.contains("apt-get install"), "{err}");
        eprintln!("SKIPPED the rest: no SphinxTrain or model here ({err})");
        return;
    }
    assert!(err.contains("already exists"), "{err}");
    assert_eq!(std::fs::read(model.join("keep.txt")).unwrap(), b"mine");

    // Two recordings of three: the missing one is named, nothing written.
    let recordings = dir.join("rec");
    std::fs::create_dir_all(&recordings).unwrap();
    let tone: Vec<i16> = (0..24_000)
        .map(|i| ((i as f64 * 0.12).sin() * 6000.0 * (1.0 + (i as f64 / 2000.0).sin())) as i16)
        .collect();
    for id in ["enroll00", "enroll02"] {
        sge_hal::speech::audio::write_wav(&recordings.join(format!("{id}.wav")), &tone, 16_000)
            .unwrap();
    }
    let fresh = dir.join("fresh");
    let err = enroll_fails(
        &fresh,
        &[
            "--recordings",
            recordings.to_str().unwrap(),
            "--sentences",
            "3",
        ],
    );
    assert!(err.contains("enroll01.wav: missing"), "{err}");
    assert!(
        !fresh.join("en-us").exists(),
        "no model folder from a failed enrolment"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
