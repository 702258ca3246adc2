//! `sge speech recognize` and `say`'s recognition: one file or sentence, reported.

use super::*;

/// What `recognize` prints.
#[cfg_attr(not(feature = "sphinx"), allow(dead_code))]
#[derive(Debug, serde::Serialize)]
struct Report<'a> {
    source: &'a str,
    hypothesis: String,
    /// The grammar search's words, also when rejected.
    heard: String,
    rejected: bool,
    garbage_margin: Option<f64>,
    hidden_speech: Option<f64>,
    confidence: f32,
    seconds: f64,
    /// The scaffolding act's kind (`DidNotParse` when it does not parse).
    act: String,
    action: String,
    labels: Vec<String>,
    point_target: String,
}

#[cfg_attr(not(feature = "sphinx"), allow(dead_code))]
fn print_report(r: &Report<'_>, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string(r)?);
    } else {
        println!("{}: {:.2} s", r.source, r.seconds);
        match (r.garbage_margin, r.hidden_speech) {
            (Some(m), Some(h)) => println!(
                "hypothesis: {:?} (heard {:?}; rejected: {}, garbage margin {m:.2}/frame, \
                 hidden speech {:.0} %, confidence {:.2})",
                r.hypothesis,
                r.heard,
                r.rejected,
                100.0 * h,
                r.confidence
            ),
            _ => println!("hypothesis: {:?} (rejected: {})", r.hypothesis, r.rejected),
        }
        let mut act = r.act.clone();
        if !r.action.is_empty() {
            act += &format!(" action={}", r.action);
        }
        if !r.labels.is_empty() {
            act += &format!(" labels={}", r.labels.join(","));
        }
        if !r.point_target.is_empty() {
            act += &format!(" target={}", r.point_target);
        }
        println!("act: {act}");
    }
    Ok(())
}

#[cfg(feature = "sphinx")]
pub(super) fn recognize(source: &str, samples: &[i16], options: &RecognizeOptions) -> Result<()> {
    use sge_hal::speech::sphinx::{SphinxModel, SphinxOptions, SphinxRecognizer};
    use sge_hal::speech::Recognizer;
    let (spec, grammar) = box_grammar(options.box_file.as_deref(), &options.robot_name)?;
    let model = SphinxModel::locate(options.model.as_deref())?;
    let own = model.rejection().map_err(SpeechDiagError::Manifest)?;
    let sphinx_options = SphinxOptions {
        rejection: options.reject.rejection_over(own),
        ..SphinxOptions::default()
    };
    let mut recognizer = SphinxRecognizer::new(&grammar, &model, &sphinx_options)?;
    let h = recognizer.recognize(samples)?;
    let u = sge_hal::speech::utterance_from_text(&grammar, &spec, &h.text, 0);
    let kind = u
        .act
        .kind()
        .map_or_else(|e| format!("{e:?}"), |k| format!("{k:?}"));
    print_report(
        &Report {
            source,
            hypothesis: h.text.clone(),
            heard: h.words.clone(),
            rejected: h.rejected,
            garbage_margin: h.evidence.map(|e| e.margin()),
            hidden_speech: h.evidence.map(|e| e.hidden_speech()),
            confidence: h.confidence,
            seconds: samples.len() as f64 / f64::from(audio::SAMPLE_RATE),
            act: kind,
            action: u.act.action.as_str().to_string(),
            labels: u
                .act
                .labels()
                .iter()
                .map(|l| l.as_str().to_string())
                .collect(),
            point_target: u.act.point_target.as_str().to_string(),
        },
        options.json,
    )
}

#[cfg(not(feature = "sphinx"))]
pub(super) fn recognize(
    _source: &str,
    _samples: &[i16],
    _options: &RecognizeOptions,
) -> Result<()> {
    Err(SpeechDiagError::NoSphinx(
        "; `sge speech say` with --out or --raw works without it",
    ))
}
