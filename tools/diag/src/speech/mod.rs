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
    /// Evaluate the recognizer on synthesized speech.
    Eval(EvalArgs),
    /// Adapt the acoustic model to a speaker (MLLR).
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

/// Writes `text` spoken by `voice` as a 16 kHz mono WAV file (the mock
/// teacher's recording for `sge speech recognize` or `sge-speech --audio`).
///
/// # Errors
/// espeak-ng/sox missing or failing; the file's I/O error.
pub fn say_to_wav(text: &str, voice: &Voice, path: &Path) -> Result<()> {
    let samples = synth::say(text, voice)?;
    audio::write_wav(path, &samples, audio::SAMPLE_RATE).map_err(write_error(path))
}

mod enroll;
mod eval;
mod recognize;

use enroll::enroll;
use eval::eval;
use recognize::recognize;
