//! `sge speech eval`: the recognizer on voices and noise, with or without enrolment.

use super::*;

#[cfg(feature = "sphinx")]
pub(super) fn eval(args: &EvalArgs) -> Result<()> {
    use sge_hal::speech::sphinx::eval::{evaluate, EvalConfig, TrialSet};
    use sge_hal::speech::sphinx::SphinxModel;
    synth::available().map_err(SpeechDiagError::Tools)?;
    let grammar = Grammar::from_box(&BoxSpec::paper(), &args.robot_name)?;
    let model = SphinxModel::locate(args.model.as_deref())?;
    let options_for = |model: &SphinxModel| options_for(args, model);
    let config = eval_config(args)?;
    let started = std::time::Instant::now();
    let mut progress = |done: usize, total: usize| {
        if done.is_multiple_of(50) || done == total {
            eprintln!(
                "  {done}/{total} trials ({:.0} s)",
                started.elapsed().as_secs_f64()
            );
        }
    };
    let report = if args.enroll {
        let temp = std::env::temp_dir().join(format!("sge-eval-enroll-{}", std::process::id()));
        let root = args.enroll_dir.clone().unwrap_or_else(|| temp.clone());
        let parts = config
            .voices
            .iter()
            .map(|voice| {
                let out = root.join(format!("{}-{}", voice.name, voice.speed));
                let adapted = enroll_speaker(args, &grammar, &model, voice, &config, &out)?;
                let one = EvalConfig {
                    voices: vec![voice.clone()],
                    // The base model's enrolment sentences, and this one's.
                    exclude: config
                        .exclude
                        .union(&enrolled_sentences(Some(&out))?)
                        .cloned()
                        .collect(),
                    ..config.clone()
                };
                Ok(evaluate(
                    &grammar,
                    &adapted,
                    &options_for(&adapted)?,
                    &one,
                    &mut progress,
                )?)
            })
            .collect::<Result<Vec<_>>>();
        if args.enroll_dir.is_none() {
            let _ = std::fs::remove_dir_all(&temp);
        }
        sge_hal::speech::sphinx::eval::EvalReport::combine(&config, parts?)
    } else {
        evaluate(
            &grammar,
            &model,
            &options_for(&model)?,
            &config,
            &mut progress,
        )?
    };
    for t in report
        .trials
        .iter()
        .filter(|t| !t.right && t.set == TrialSet::Noise)
    {
        eprintln!("  ACT FROM NOISE: {} -> {:?}", t.text, t.acts);
    }
    print!("{}", report.tables());
    if args.sweep {
        print_sweep(&grammar, &report);
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)?).map_err(write_error(path))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// The recognizer's options for `model` in an evaluation: the n-best list
/// too (so the sweep covers the competitor gap), and the thresholds not
/// given on the command line the model's own (an adapted model's).
#[cfg(feature = "sphinx")]
fn options_for(
    args: &EvalArgs,
    model: &sge_hal::speech::sphinx::SphinxModel,
) -> Result<sge_hal::speech::sphinx::SphinxOptions> {
    let options = sge_hal::speech::sphinx::SphinxOptions {
        rejection: args
            .reject
            .rejection_over(model.rejection().map_err(SpeechDiagError::Manifest)?),
        nbest: true,
        ..sge_hal::speech::sphinx::SphinxOptions::default()
    };
    eprintln!(
        "  {}: rejection {:?}",
        model.dir().display(),
        options.rejection
    );
    Ok(options)
}

/// The trials `args` ask for: every voice at every speed, the noise, the
/// stride, and an adapted model's enrolment sentences left out.
#[cfg(feature = "sphinx")]
fn eval_config(args: &EvalArgs) -> Result<sge_hal::speech::sphinx::eval::EvalConfig> {
    let voices: Vec<Voice> = args
        .voices
        .iter()
        .flat_map(|v| {
            args.speeds.iter().map(move |&s| Voice {
                name: v.clone(),
                speed: s,
            })
        })
        .collect();
    if voices.is_empty() {
        return Err(SpeechDiagError::Usage("no --voices or --speeds"));
    }
    Ok(sge_hal::speech::sphinx::eval::EvalConfig {
        voices,
        snr_db: args.snr,
        noise: args.noise.parse().map_err(SpeechDiagError::Noise)?,
        stride: args.stride.max(1),
        noise_trials: !args.no_noise_trials,
        exclude: enrolled_sentences(args.model.as_deref())?,
    })
}

/// `model` adapted to `voice` in `out` (`sge speech eval --enroll`: the
/// first `--enroll-sentences` prompts, with `--enroll-snr` the evaluation's
/// noise over them), and the adapted model.
#[cfg(feature = "sphinx")]
fn enroll_speaker(
    args: &EvalArgs,
    grammar: &Grammar,
    model: &sge_hal::speech::sphinx::SphinxModel,
    voice: &Voice,
    config: &sge_hal::speech::sphinx::eval::EvalConfig,
    out: &Path,
) -> Result<sge_hal::speech::sphinx::SphinxModel> {
    use sge_hal::speech::adapt::{self, EnrollRequest, EnrollSource};
    let enrolled = adapt::enroll(&EnrollRequest {
        base_model: model.dir().to_path_buf(),
        out: out.to_path_buf(),
        prompts: adapt::prompts(grammar, args.enroll_sentences),
        source: EnrollSource::Synth {
            voice: voice.clone(),
            noise: args.enroll_snr.map(|snr_db| synth::Mix {
                noise: config.noise,
                snr_db,
            }),
        },
        rejection: Default::default(),
    })?;
    eprintln!(
        "  {} {}: enrolled {} sentences in {:.1} s",
        voice.name, voice.speed, enrolled.manifest.sentences, enrolled.seconds
    );
    Ok(sge_hal::speech::sphinx::SphinxModel::locate(Some(out))?)
}

/// The enrolment sentences of an adapted model folder (left out of an
/// evaluation), or none.
#[cfg_attr(not(feature = "sphinx"), allow(dead_code))]
fn enrolled_sentences(model: Option<&Path>) -> Result<std::collections::BTreeSet<String>> {
    let Some(dir) = model else {
        return Ok(Default::default());
    };
    let manifest =
        sge_hal::speech::adapt::Manifest::read(dir).map_err(SpeechDiagError::Manifest)?;
    Ok(manifest.map_or_else(Default::default, |m| {
        eprintln!(
            "  {} is adapted ({}): its {} enrolment sentences are left out",
            dir.display(),
            m.source,
            m.prompts.len()
        );
        m.prompts.into_iter().map(|p| p.text).collect()
    }))
}

#[cfg(feature = "sphinx")]
fn print_sweep(grammar: &Grammar, report: &sge_hal::speech::sphinx::eval::EvalReport) {
    use sge_hal::speech::sphinx::eval::rejudge;
    use sge_hal::speech::Rejection;
    println!("\n| margin | hidden | word margin | right acts | near misses rejected | noise without act |");
    println!("|---|---|---|---|---|---|");
    let [a, b, c] = rejudge(grammar, report, None);
    println!(
        "| off | off | off | {:.1} % | {:.1} % | {:.1} % |",
        100.0 * a.rate(),
        100.0 * b.rate(),
        100.0 * c.rate()
    );
    let f = |x: f64| {
        if x >= 1e9 {
            "off".to_string()
        } else {
            format!("{x}")
        }
    };
    for margin in [5.0, 6.0, 7.0, 9.0, 12.0, 1e9] {
        for hidden in [0.2, 0.3, 1.0] {
            for word_margin in [15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 50.0, 1e9] {
                let r = Rejection {
                    margin,
                    hidden_speech: hidden,
                    word_margin,
                    word_posterior: 0.0,
                    competitor_gap: 0.0,
                };
                let [a, b, c] = rejudge(grammar, report, Some(&r));
                println!(
                    "| {} | {} | {} | {:.1} % | {:.1} % | {:.1} % |",
                    f(margin),
                    f(hidden),
                    f(word_margin),
                    100.0 * a.rate(),
                    100.0 * b.rate(),
                    100.0 * c.rate()
                );
            }
        }
    }
    println!(
        "\n| margin | hidden | word margin | word posterior | competitor gap | right acts | near misses rejected | noise without act |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for margin in [9.0, 12.0, 1e9] {
        for word_margin in [35.0, 50.0, 1e9] {
            for word_posterior in [0.0, 0.1, 0.3, 0.5] {
                for competitor_gap in [0.0, 0.25, 0.5, 1.0, 2.0] {
                    let r = Rejection {
                        margin,
                        hidden_speech: 0.3,
                        word_margin,
                        word_posterior,
                        competitor_gap,
                    };
                    let [a, b, c] = rejudge(grammar, report, Some(&r));
                    println!(
                        "| {} | 0.3 | {} | {} | {} | {:.1} % | {:.1} % | {:.1} % |",
                        f(margin),
                        f(word_margin),
                        word_posterior,
                        competitor_gap,
                        100.0 * a.rate(),
                        100.0 * b.rate(),
                        100.0 * c.rate()
                    );
                }
            }
        }
    }
}

#[cfg(not(feature = "sphinx"))]
pub(super) fn eval(_args: &EvalArgs) -> Result<()> {
    Err(SpeechDiagError::NoSphinx(""))
}
