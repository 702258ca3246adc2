//! `sge speech enroll`: MLLR adaptation of the acoustic model to a speaker.

use super::*;

pub(super) fn enroll(args: &EnrollArgs) -> Result<()> {
    use sge_hal::speech::adapt::{self, EnrollRequest, EnrollSource};
    let source = match (&args.voice, &args.recordings) {
        (Some(v), None) => EnrollSource::Synth {
            voice: Voice {
                name: v.clone(),
                speed: args.speed,
            },
            noise: None,
        },
        // Absolute in the manifest: it says where the recordings were.
        (None, Some(d)) => EnrollSource::Recordings(d.canonicalize().unwrap_or_else(|_| d.clone())),
        _ => {
            return Err(SpeechDiagError::Usage(
                "give either --voice or --recordings",
            ))
        }
    };
    if args.reject.no_reject {
        return Err(SpeechDiagError::Usage(
            "--no-reject is not stored with a model: give it to the recognizer (sge-speech, sge speech recognize)",
        ));
    }
    let grammar = args.prompts.grammar()?;
    let request = EnrollRequest {
        base_model: model_dir(args.model.as_deref()),
        out: args.out.clone(),
        prompts: adapt::prompts(&grammar, args.prompts.sentences),
        source,
        rejection: args.reject.rejection().unwrap_or_default(),
    };
    let ready = adapt::preflight(&request)?;
    let audio = adapt::enrolment_audio(&request.prompts, &request.source)?;
    if let EnrollSource::Recordings(dir) = &request.source {
        check_recordings(&grammar, &request, dir, &audio)?;
    }
    let report = adapt::enroll_audio(&request, ready, &audio)?;
    let m = &report.manifest;
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "model": request.out,
                "source": m.source,
                "sentences": m.sentences,
                "aligned": m.aligned,
                "audio_s": m.audio_s,
                "base_loglik_per_frame": m.base_loglik_per_frame,
                "seconds": report.seconds,
            })
        );
    } else {
        println!(
            "enrolled {} sentences ({:.1} s of audio from {}), all aligned, mean log-likelihood \
             {:.1}/frame under the base model; {:.1} s",
            m.sentences, m.audio_s, m.source, m.base_loglik_per_frame, report.seconds
        );
        println!(
            "adapted model: {} (use it with --model {0}; work files in {0}/enroll)",
            request.out.display()
        );
    }
    Ok(())
}

/// Recordings whose words are mostly not their prompt's are refused
/// (`sge_hal::speech::adapt::check`); without the `sphinx` feature they
/// are taken as they are, with a warning.
#[cfg(feature = "sphinx")]
fn check_recordings(
    grammar: &Grammar,
    request: &sge_hal::speech::adapt::EnrollRequest,
    dir: &Path,
    audio: &[Vec<i16>],
) -> Result<()> {
    let model = sge_hal::speech::sphinx::SphinxModel::locate(Some(&request.base_model))?;
    sge_hal::speech::adapt::check::check_recordings(grammar, &model, dir, &request.prompts, audio)?;
    Ok(())
}

#[cfg(not(feature = "sphinx"))]
fn check_recordings(
    _grammar: &Grammar,
    _request: &sge_hal::speech::adapt::EnrollRequest,
    _dir: &Path,
    _audio: &[Vec<i16>],
) -> Result<()> {
    eprintln!(
        "warning: this sge was built without CMU Sphinx, so the recordings are not checked \
         against their prompts (a recording of another sentence would be enrolled as that prompt)"
    );
    Ok(())
}
