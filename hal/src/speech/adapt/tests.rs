//! Enrolment's unit tests (no SphinxTrain needed; the whole enrolment is
//! tested in `hal/tests/sphinx_enroll.rs`).

use std::collections::BTreeSet;

use super::*;
use crate::speech::grammar::Grammar;

#[test]
fn prompts_are_odd_numbered_sentences_spread_over_the_grammar() {
    let g = Grammar::paper();
    let all = g.sentences();
    let p = prompts(&g, 20);
    assert_eq!(p.len(), 20);
    assert!(
        p.iter().all(|p| p.sentence % 2 == 1),
        "disjoint from any even eval stride"
    );
    assert!(p.iter().all(|p| all[p.sentence].text == p.text));
    let distinct: BTreeSet<usize> = p.iter().map(|p| p.sentence).collect();
    assert_eq!(distinct.len(), 20);
    assert_eq!(p[0].id, "enroll00");
    assert_eq!(p[19].id, "enroll19");
    // Spread: from the first templates to the last (the label pairs).
    assert!(p[0].sentence < 10 && p[19].sentence > 140, "{p:?}");
    // More than one pass over the list: every odd sentence, then no more.
    let odd = all.len() / 2;
    assert_eq!(prompts(&g, 1000).len(), odd);
    assert!(prompts(&g, 0).is_empty());
}

#[test]
fn transcripts_are_the_grammars_words_with_pauses() {
    let p = |text: &str| Prompt {
        id: "x".into(),
        text: text.into(),
        sentence: 1,
    };
    assert_eq!(
        p("Look Leo, it's blue").transcript(),
        "look leo <sil> it's blue"
    );
    assert_eq!(p("Leo, is it open?").transcript(), "leo <sil> is it open");
    assert_eq!(
        p("Look Leo, it's red, and it's closed").transcript(),
        "look leo <sil> it's red <sil> and it's closed"
    );
    assert_eq!(p("Good job").transcript(), "good job");
    assert_eq!(p("the on-off switch").transcript(), "the on off switch");
}

#[test]
fn bw_log_lines_give_frames_and_likelihood() {
    let log = "\
INFO: something
utt>     0                  enroll00  252    0    96 46  15 8 2.059891e-202 -1.817681e+02 -4.580556e+04 utt 0.025x 1.132e upd 0.025x
utt>     1                  enroll01  178    0    64 47
utt>     2                  enroll02  216    0    80 56  14 7 1.855864e-202 -1.801673e+02 -3.891615e+04 utt 0.026x 1.077e
";
    let u = parse_bw_log(log);
    assert_eq!(u.len(), 3);
    assert_eq!(u[0].id, "enroll00");
    assert_eq!(u[0].frames, 252);
    assert_eq!(u[0].loglik_per_frame, Some(-181.7681));
    assert_eq!(u[1].loglik_per_frame, None, "no scores: not aligned");
    assert_eq!(u[2].loglik_per_frame, Some(-180.1673));
    assert!(parse_bw_log("utt> garbage").is_empty());
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("sge-adapt-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tone(seconds: f64, amplitude: f64) -> Vec<i16> {
    // A 300 Hz tone whose loudness swings at 4 Hz, like syllables.
    let n = (seconds * 16_000.0) as usize;
    (0..n)
        .map(|i| {
            let t = i as f64 / 16_000.0;
            let env = 0.5 + 0.5 * (2.0 * std::f64::consts::PI * 4.0 * t).sin();
            (amplitude * env * (2.0 * std::f64::consts::PI * 300.0 * t).sin()) as i16
        })
        .collect()
}

#[test]
fn bad_recordings_are_all_reported_by_name() {
    let dir = temp_dir("recordings");
    let g = Grammar::paper();
    let p = prompts(&g, 5);
    // enroll00: fine-looking; 01: missing; 02: too short; 03: silence; 04: not a WAV.
    audio::write_wav(&dir.join("enroll00.wav"), &tone(1.5, 8000.0), 16_000).unwrap();
    audio::write_wav(&dir.join("enroll02.wav"), &tone(0.1, 8000.0), 16_000).unwrap();
    audio::write_wav(&dir.join("enroll03.wav"), &vec![0i16; 32_000], 16_000).unwrap();
    std::fs::write(dir.join("enroll04.wav"), b"not audio").unwrap();
    let err = enrolment_audio(&p, &EnrollSource::Recordings(dir.clone())).unwrap_err();
    let EnrollError::Recordings { problems, .. } = &err else {
        panic!("{err}");
    };
    assert_eq!(problems.len(), 4, "{problems:#?}");
    let text = err.to_string();
    for (id, why) in [
        ("enroll01", "missing"),
        ("enroll02", "shorter than"),
        ("enroll03", "no speech"),
        ("enroll04", "not a WAV"),
    ] {
        assert!(
            problems.iter().any(|l| l.contains(id) && l.contains(why)),
            "{id}: {why} in {text}"
        );
    }
    assert!(!text.contains("enroll00"), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_existing_model_folder_is_never_overwritten() {
    let dir = temp_dir("exists");
    std::fs::write(dir.join("keep"), b"x").unwrap();
    let request = EnrollRequest {
        base_model: "/usr/share/pocketsphinx/model/en-us".into(),
        out: dir.clone(),
        prompts: prompts(&Grammar::paper(), 2),
        source: EnrollSource::Recordings(dir.clone()),
        rejection: Default::default(),
    };
    match enroll(&request) {
        // On a machine with the tools and model: refused for the folder.
        Err(EnrollError::OutExists(d)) => assert_eq!(d, dir),
        // Without them, the missing part is named first.
        Err(EnrollError::MissingTool { .. } | EnrollError::BaseModel { .. }) => {}
        other => panic!("{other:?}"),
    }
    assert_eq!(std::fs::read(dir.join("keep")).unwrap(), b"x");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_manifest_round_trips_and_its_absence_is_not_an_error() {
    let dir = temp_dir("manifest");
    assert_eq!(Manifest::read(&dir).unwrap(), None);
    let m = Manifest {
        base_model: "/base".into(),
        source: "synth:en-029@130".into(),
        sentences: 2,
        aligned: 2,
        audio_s: 3.5,
        base_loglik_per_frame: -180.5,
        rejection: Some(crate::speech::Rejection::default()),
        prompts: prompts(&Grammar::paper(), 2),
    };
    std::fs::write(dir.join(MANIFEST), toml::to_string(&m).unwrap()).unwrap();
    let back = Manifest::read(&dir).unwrap().unwrap();
    assert_eq!(back, m);
    assert_eq!(back.sentence_indices().len(), 2);
    std::fs::write(dir.join(MANIFEST), "sentences = \"many\"").unwrap();
    assert!(Manifest::read(&dir).unwrap_err().contains(MANIFEST));
    std::fs::remove_dir_all(&dir).unwrap();
}
