//! `sge speech`: the speech diagnostics (docs/speech.md).
//!
//! - `sge speech recognize FILE.wav [--json]`: CMU Sphinx's hypothesis for a
//!   recording and the scaffolding act it parses to (needs the `sphinx`
//!   feature: `cargo build -p sge-tools --features sphinx`).
//! - `sge speech say "TEXT" [--voice V] [--speed S] [--out FILE.wav | --raw]`:
//!   the mock teacher's voice (espeak-ng → 16 kHz mono). `--out` writes a WAV
//!   file, `--raw` writes raw PCM to stdout for
//!   `sge-speech --backend sphinx --audio -`; with neither the audio is
//!   recognized in-process and printed like `recognize`.
//! - `sge speech eval --voices V1,V2 --speeds S1,S2 [--snr DB] [--json PATH]`:
//!   every grammar sentence and the shipped near-miss list spoken by each
//!   voice × speed (noise mixed at `--snr`), through one long-lived
//!   recognizer, plus silence and noise alone: the right-act and rejection
//!   tables, the worst confusions, the real-time factor.
//! - `sge speech prompts [--sentences N]`: the enrolment sentences to record,
//!   one `ID<TAB>TEXT` line each (record `ID.wav` for each).
//! - `sge speech enroll --out DIR (--voice V --speed S | --recordings DIR)`:
//!   MLLR speaker adaptation ([`sge_hal::speech::adapt`]); `DIR` is a model
//!   folder for `--model DIR` of every recognizing command and `sge-speech`.
//!
//! # Examples
//!
//! ```
//! use clap::Parser;
//! use sge_diag::speech::{SpeechCommand, SpeechDiagArgs};
//!
//! #[derive(Parser)]
//! struct Cli {
//!     #[command(flatten)]
//!     speech: SpeechDiagArgs,
//! }
//! let cli = Cli::parse_from(["sge", "say", "good job", "--voice", "en", "--out", "a.wav"]);
//! match cli.speech.command {
//!     SpeechCommand::Say { text, voice, .. } => {
//!         assert_eq!(text, "good job");
//!         assert_eq!(voice, "en");
//!     }
//!     _ => unreachable!(),
//! }
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};

use sge_hal::puzzle_box::{BoxLoadError, BoxSpec};
use sge_hal::speech::adapt::EnrollError;
use sge_hal::speech::audio;
use sge_hal::speech::audio::AudioReadError;
use sge_hal::speech::grammar::Grammar;
use sge_hal::speech::grammar::GrammarBuildError;
use sge_hal::speech::model::model_dir;
use sge_hal::speech::synth::SynthError;
use sge_hal::speech::synth::{self, Voice};

type Result<T, E = SpeechDiagError> = std::result::Result<T, E>;

/// Why `sge speech …` failed.
#[derive(Debug, thiserror::Error)]
pub enum SpeechDiagError {
    /// espeak-ng or sox is missing (the message says how to install them).
    #[error("{0}")]
    Tools(String),
    /// Synthesizing a sentence failed.
    #[error(transparent)]
    Synth(#[from] SynthError),
    /// A WAV file could not be read.
    #[error(transparent)]
    Audio(#[from] AudioReadError),
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Standard output could not be written.
    #[error("cannot write to standard output: {0}")]
    Stdout(#[source] std::io::Error),
    /// The box file is unusable.
    #[error(transparent)]
    Box(#[from] BoxLoadError),
    /// The box's phrases do not make a grammar.
    #[error(transparent)]
    Grammar(#[from] GrammarBuildError),
    /// Enrolment failed.
    #[error(transparent)]
    Enroll(#[from] EnrollError),
    /// An adapted model's manifest or thresholds are unusable.
    #[error("{0}")]
    Manifest(String),
    /// The options do not make a request.
    #[error("{0}")]
    Usage(&'static str),
    /// `--noise` names no noise.
    #[error("--noise: {0}")]
    Noise(String),
    /// JSON output could not be made.
    #[error("cannot encode JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// This build has no CMU Sphinx.
    #[error(
        "this sge was built without CMU Sphinx: rebuild with `cargo build --release -p sge \
         --features sphinx` (needs apt-get install libpocketsphinx-dev pocketsphinx-en-us){0}"
    )]
    NoSphinx(&'static str),
    /// The acoustic model could not be found or opened.
    #[cfg(feature = "sphinx")]
    #[error(transparent)]
    Model(#[from] sge_hal::speech::sphinx::SphinxModelError),
    /// The recognizer could not be made.
    #[cfg(feature = "sphinx")]
    #[error(transparent)]
    Recognizer(#[from] sge_hal::speech::sphinx::RecognizerInitError),
    /// Decoding failed.
    #[cfg(feature = "sphinx")]
    #[error(transparent)]
    Decode(#[from] sge_hal::speech::sphinx::DecodeError),
    /// An evaluation trial failed.
    #[cfg(feature = "sphinx")]
    #[error(transparent)]
    Spoken(#[from] sge_hal::speech::sphinx::SpokenError),
}

fn write_error(path: &Path) -> impl FnOnce(std::io::Error) -> SpeechDiagError + '_ {
    move |source| SpeechDiagError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// `sge speech …`.
#[derive(Debug, Clone, clap::Args)]
pub struct SpeechDiagArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: SpeechCommand,
}

/// Options shared by the recognizing commands.
#[derive(Debug, Clone, clap::Args)]
pub struct RecognizeOptions {
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Sphinx model directory (default env SGE_SPHINX_MODEL, else Debian's).
    #[arg(long, value_name = "DIR")]
    pub model: Option<PathBuf>,
    /// Box file whose grammar to use; default: the paper box.
    #[arg(long = "box", value_name = "FILE")]
    pub box_file: Option<PathBuf>,
    /// The robot's name in the grammar.
    #[arg(long, default_value = "Leo")]
    pub robot_name: String,
    /// Rejection of out-of-grammar speech.
    #[command(flatten)]
    pub reject: sge_hal::speech::RejectArgs,
}

/// The `sge speech` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
#[allow(clippy::large_enum_variant)]
pub enum SpeechCommand {
    /// Evaluate the recognizer on synthesized speech (docs/speech.md).
    Eval(EvalArgs),
    /// Adapt the acoustic model to a speaker (MLLR, docs/speech.md).
    Enroll(EnrollArgs),
    /// Print the enrolment sentences to record (`ID<TAB>TEXT`).
    Prompts(PromptArgs),
    /// Recognize a WAV file (16 kHz mono 16-bit; other formats through sox).
    Recognize {
        /// The recording.
        file: PathBuf,
        /// Options.
        #[command(flatten)]
        options: RecognizeOptions,
    },
    /// Speak TEXT with espeak-ng (16 kHz mono).
    Say {
        /// What to say.
        text: String,
        /// espeak-ng voice.
        #[arg(long, default_value = "en-us")]
        voice: String,
        /// Words per minute.
        #[arg(long, default_value_t = 160)]
        speed: u32,
        /// Write a WAV file.
        #[arg(long, value_name = "FILE.wav", conflicts_with = "raw")]
        out: Option<PathBuf>,
        /// Write raw 16 kHz mono s16le PCM to stdout.
        #[arg(long)]
        raw: bool,
        /// Options of the in-process recognition (neither --out nor --raw).
        #[command(flatten)]
        options: RecognizeOptions,
    },
}

/// `sge speech eval`.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {
    /// espeak-ng voices, comma-separated (e.g. `en-gb-scotland,en-us+f3`).
    #[arg(long, value_delimiter = ',', default_value = "en-us")]
    pub voices: Vec<String>,
    /// Speeds in words per minute, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "160")]
    pub speeds: Vec<u32>,
    /// Mix noise at this signal-to-noise ratio (dB); default clean.
    #[arg(long, value_name = "DB")]
    pub snr: Option<f64>,
    /// The noise for --snr: white, pink or room.
    #[arg(long, default_value = "white")]
    pub noise: String,
    /// Every N-th grammar sentence only (a quicker run).
    #[arg(long, default_value_t = 1)]
    pub stride: usize,
    /// Skip the silence/noise-alone trials.
    #[arg(long)]
    pub no_noise_trials: bool,
    /// Also print the rates over a grid of rejection thresholds (the
    /// trials re-judged from their measures: for tuning).
    #[arg(long)]
    pub sweep: bool,
    /// Write the whole report (every trial) as JSON here.
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,
    /// Sphinx model directory (default env SGE_SPHINX_MODEL, else Debian's).
    #[arg(long, value_name = "DIR")]
    pub model: Option<PathBuf>,
    /// The robot's name in the grammar (the near-miss list is for `Leo` and
    /// the paper box).
    #[arg(long, default_value = "Leo")]
    pub robot_name: String,
    /// Rejection of out-of-grammar speech.
    #[command(flatten)]
    pub reject: sge_hal::speech::RejectArgs,
    /// Adapt the model to each speaker first (`sge speech enroll` on
    /// synthesized sentences), then evaluate each speaker with its own
    /// model on the sentences it was not enrolled on.
    #[arg(long)]
    pub enroll: bool,
    /// Enrolment sentences per speaker, with --enroll.
    #[arg(long, default_value_t = 20, requires = "enroll")]
    pub enroll_sentences: usize,
    /// With --enroll: mix the --noise into the enrolment sentences at this
    /// SNR (dB): enrolment in the noise of use. Default: clean enrolment.
    #[arg(long, value_name = "DB", requires = "enroll")]
    pub enroll_snr: Option<f64>,
    /// Keep the adapted models in this folder (one sub-folder per speaker),
    /// with --enroll; default: a temporary folder, removed afterwards.
    #[arg(long, value_name = "DIR", requires = "enroll")]
    pub enroll_dir: Option<PathBuf>,
}

/// Which grammar the enrolment sentences come from.
#[derive(Debug, Clone, clap::Args)]
pub struct PromptArgs {
    /// How many sentences (the grammar's odd-numbered ones, spread over it).
    #[arg(long, default_value_t = 20)]
    pub sentences: usize,
    /// Box file whose grammar to use; default: the paper box.
    #[arg(long = "box", value_name = "FILE")]
    pub box_file: Option<PathBuf>,
    /// The robot's name in the grammar.
    #[arg(long, default_value = "Leo")]
    pub robot_name: String,
}

/// `sge speech enroll`.
#[derive(Debug, Clone, clap::Args)]
pub struct EnrollArgs {
    /// The adapted model folder to write (new or empty).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Synthesize the sentences with this espeak-ng voice.
    #[arg(
        long,
        conflicts_with = "recordings",
        required_unless_present = "recordings"
    )]
    pub voice: Option<String>,
    /// Words per minute of --voice.
    #[arg(long, default_value_t = 160)]
    pub speed: u32,
    /// A folder with one recording per prompt, `ID.wav` (`sge speech prompts`).
    #[arg(long, value_name = "DIR")]
    pub recordings: Option<PathBuf>,
    /// The model to adapt (default env SGE_SPHINX_MODEL, else Debian's).
    #[arg(long, value_name = "DIR")]
    pub model: Option<PathBuf>,
    /// The sentences.
    #[command(flatten)]
    pub prompts: PromptArgs,
    /// Rejection thresholds to store with the model (its recognizers use
    /// them where they are given none); default: the defaults.
    #[command(flatten)]
    pub reject: sge_hal::speech::RejectArgs,
    /// Print the result as one JSON object.
    #[arg(long)]
    pub json: bool,
}

impl PromptArgs {
    /// The grammar the prompts come from.
    fn grammar(&self) -> Result<Grammar> {
        Ok(box_grammar(self.box_file.as_deref(), &self.robot_name)?.1)
    }
}

fn enroll(args: &EnrollArgs) -> Result<()> {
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

/// Runs `sge speech …`.
///
/// # Errors
/// Missing programs or model, unreadable audio, a build without `sphinx`.
pub fn command(args: &SpeechDiagArgs) -> Result<()> {
    match &args.command {
        SpeechCommand::Eval(e) => eval(e),
        SpeechCommand::Enroll(e) => enroll(e),
        SpeechCommand::Prompts(p) => {
            for prompt in sge_hal::speech::adapt::prompts(&p.grammar()?, p.sentences) {
                println!("{}\t{}", prompt.id, prompt.text);
            }
            Ok(())
        }
        SpeechCommand::Recognize { file, options } => {
            let samples = audio::read_wav(file)?;
            recognize(&file.display().to_string(), &samples, options)
        }
        SpeechCommand::Say {
            text,
            voice,
            speed,
            out,
            raw,
            options,
        } => {
            synth::available().map_err(SpeechDiagError::Tools)?;
            let voice = Voice {
                name: voice.clone(),
                speed: *speed,
            };
            let samples = synth::say(text, &voice)?;
            if let Some(path) = out {
                audio::write_wav(path, &samples, audio::SAMPLE_RATE).map_err(write_error(path))?;
                eprintln!(
                    "wrote {} ({:.2} s, 16 kHz mono)",
                    path.display(),
                    samples.len() as f64 / f64::from(audio::SAMPLE_RATE)
                );
                Ok(())
            } else if *raw {
                let bytes: Vec<u8> = samples.iter().flat_map(|s| s.to_le_bytes()).collect();
                let mut stdout = std::io::stdout().lock();
                stdout
                    .write_all(&bytes)
                    .and_then(|()| stdout.flush())
                    .map_err(SpeechDiagError::Stdout)?;
                Ok(())
            } else {
                recognize(&format!("say {text:?}"), &samples, options)
            }
        }
    }
}

/// The box of `--box FILE` (default: the paper box) and its grammar for
/// the robot `robot_name`.
fn box_grammar(box_file: Option<&Path>, robot_name: &str) -> Result<(BoxSpec, Grammar)> {
    let spec = match box_file {
        Some(p) => BoxSpec::load(p)?,
        None => BoxSpec::paper(),
    };
    let grammar = Grammar::from_box(&spec, robot_name)?;
    Ok((spec, grammar))
}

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
fn recognize(source: &str, samples: &[i16], options: &RecognizeOptions) -> Result<()> {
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
fn recognize(_source: &str, _samples: &[i16], _options: &RecognizeOptions) -> Result<()> {
    Err(SpeechDiagError::NoSphinx(
        "; `sge speech say` with --out or --raw works without it",
    ))
}

/// Writes `text` spoken by `voice` as a 16 kHz mono WAV file (the mock
/// teacher's recording for `sge speech recognize` or `sge-speech --audio`).
///
/// # Errors
/// espeak-ng/sox missing or failing; the file's I/O error.
pub fn say_to_wav(text: &str, voice: &Voice, path: &Path) -> Result<()> {
    let samples = synth::say(text, voice)?;
    audio::write_wav(path, &samples, audio::SAMPLE_RATE).map_err(write_error(path))
}

#[cfg(feature = "sphinx")]
fn eval(args: &EvalArgs) -> Result<()> {
    use sge_hal::speech::sphinx::eval::{evaluate, EvalConfig, TrialSet};
    use sge_hal::speech::sphinx::{SphinxModel, SphinxOptions};
    synth::available().map_err(SpeechDiagError::Tools)?;
    let grammar = Grammar::from_box(&BoxSpec::paper(), &args.robot_name)?;
    let model = SphinxModel::locate(args.model.as_deref())?;
    // The n-best list too, so that the sweep covers the competitor gap; the
    // thresholds not given are the model's own (an adapted model's).
    let options_for = |model: &SphinxModel| -> Result<SphinxOptions> {
        let options = SphinxOptions {
            rejection: args
                .reject
                .rejection_over(model.rejection().map_err(SpeechDiagError::Manifest)?),
            nbest: true,
            ..SphinxOptions::default()
        };
        eprintln!(
            "  {}: rejection {:?}",
            model.dir().display(),
            options.rejection
        );
        Ok(options)
    };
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
    let config = EvalConfig {
        voices,
        snr_db: args.snr,
        noise: args.noise.parse().map_err(SpeechDiagError::Noise)?,
        stride: args.stride.max(1),
        noise_trials: !args.no_noise_trials,
        exclude: enrolled_sentences(args.model.as_deref())?,
    };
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
fn eval(_args: &EvalArgs) -> Result<()> {
    Err(SpeechDiagError::NoSphinx(""))
}
