//! MLLR speaker adaptation of the Sphinx acoustic model from a few
//! enrolment sentences (`sge speech enroll`, docs/speech.md "Speaker
//! adaptation").
//!
//! The enrolment sentences come from the R9 grammar itself
//! ([`prompts`]: odd-numbered sentences of [`Grammar::sentences`], so they
//! are disjoint from what `sge speech eval --stride 2` speaks). Their audio
//! is either synthesized by espeak-ng ([`EnrollSource::Synth`]) or recorded
//! by the teacher ([`EnrollSource::Recordings`]: one WAV file per prompt,
//! named by the prompt's id). Then, with Debian's tools:
//!
//! 1. `sphinx_fe` (package `sphinxbase-utils`) extracts the features the
//!    model's `feat.params` asks for;
//! 2. `pocketsphinx_mdef_convert` (package `pocketsphinx`) writes the
//!    model definition as text, and [`sendump`] converts the quantized
//!    mixture weights (Debian ships no `mixture_weights`);
//! 3. SphinxTrain's `bw` (package `sphinxtrain`) collects the Baum–Welch
//!    counts of the enrolment sentences (each must align: one that does
//!    not is refused by name);
//! 4. `mllr_solve` solves one global MLLR transform and `mllr_transform`
//!    applies it to the means.
//!
//! The output folder is a complete model folder, the same layout as
//! Debian's (`en-us/…`, `cmudict-en-us.dict`), with the adapted means and
//! a manifest ([`MANIFEST`]: what was enrolled, how well it aligned). Any
//! recognizer takes it with `--model DIR`; nothing else changes.
//!
//! # Examples
//!
//! ```no_run
//! use sge_hal::speech::adapt::{enroll, prompts, EnrollRequest, EnrollSource};
//! use sge_hal::speech::grammar::Grammar;
//! use sge_hal::speech::synth::Voice;
//!
//! // Needs apt-get install sphinxtrain pocketsphinx sphinxbase-utils espeak-ng sox.
//! let grammar = Grammar::paper();
//! let request = EnrollRequest {
//!     base_model: "/usr/share/pocketsphinx/model/en-us".into(),
//!     out: "leo-voice".into(),
//!     prompts: prompts(&grammar, 20),
//!     source: EnrollSource::Synth {
//!         voice: Voice { name: "en-029".into(), speed: 130 },
//!         noise: None,
//!     },
//!     rejection: Default::default(),
//! };
//! let report = enroll(&request)?;
//! println!("{} sentences aligned, model in {}", report.manifest.aligned, request.out.display());
//! # Ok::<(), sge_hal::speech::adapt::EnrollError>(())
//! ```

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use super::grammar::Grammar;
use super::synth::{self, Voice};
use super::{audio, vad};

#[cfg(feature = "sphinx")]
pub mod check;
pub mod sendump;
mod steps;
#[cfg(test)]
mod tests;

pub use steps::{parse_bw_log, tools, BwUtterance, Tools};

/// The manifest file an enrolled model folder holds.
pub const MANIFEST: &str = "enroll.toml";

/// The shortest enrolment recording accepted, seconds.
pub const MIN_RECORDING_S: f64 = 0.4;
/// The longest enrolment recording accepted, seconds.
pub const MAX_RECORDING_S: f64 = 20.0;

/// One enrolment sentence.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Prompt {
    /// Its file name without `.wav`: `enroll00`, `enroll01`, …
    pub id: String,
    /// What to say, as the grammar writes it.
    pub text: String,
    /// Its index in [`Grammar::sentences`].
    pub sentence: usize,
}

impl Prompt {
    /// The words for the alignment: lower case, punctuation dropped, a
    /// comma (a pause in speech) as an optional-silence marker `<sil>`.
    pub fn transcript(&self) -> String {
        let clauses: Vec<String> = self
            .text
            .split(',')
            .map(|c| crate::speech::grammar::words::words(c).join(" "))
            .filter(|c| !c.is_empty())
            .collect();
        clauses.join(" <sil> ")
    }
}

/// The enrolment sentences: up to `n` of `grammar`'s sentences with odd
/// indices, spread over the whole list (every 8th from index 3, then every
/// 8th from 7, 1 and 5). Odd indices keep them apart from the even ones
/// `sge speech eval --stride 2` (or any even stride) speaks.
pub fn prompts(grammar: &Grammar, n: usize) -> Vec<Prompt> {
    let sentences = grammar.sentences();
    let mut out = Vec::new();
    for start in [3, 7, 1, 5] {
        for i in (start..sentences.len()).step_by(8) {
            if out.len() == n {
                return out;
            }
            out.push(Prompt {
                id: format!("enroll{:02}", out.len()),
                text: sentences[i].text.clone(),
                sentence: i,
            });
        }
    }
    out
}

/// Where the enrolment audio comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum EnrollSource {
    /// espeak-ng speaks every prompt (for measurement and tests), with
    /// `noise` mixed in when given (enrolment in the noise of use).
    Synth {
        /// The voice.
        voice: Voice,
        /// Noise over each sentence.
        noise: Option<synth::Mix>,
    },
    /// `DIR/<id>.wav` for every prompt, recorded by the teacher (any
    /// format sox reads; 16 kHz or more).
    Recordings(PathBuf),
}

/// What to enroll.
#[derive(Debug, Clone, PartialEq)]
pub struct EnrollRequest {
    /// The model to adapt: a folder with `en-us/` and `cmudict-en-us.dict`.
    pub base_model: PathBuf,
    /// The adapted model folder to write (must not exist, or be empty).
    pub out: PathBuf,
    /// The sentences ([`prompts`]).
    pub prompts: Vec<Prompt>,
    /// Their audio.
    pub source: EnrollSource,
    /// The rejection thresholds to store with the model
    /// ([`Manifest::rejection`]).
    pub rejection: crate::speech::Rejection,
}

/// What an enrolled model folder says about itself ([`MANIFEST`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// The model that was adapted.
    pub base_model: PathBuf,
    /// [`source_name`]: `synth:VOICE@SPEED` (with its noise) or
    /// `recordings:DIR`.
    pub source: String,
    /// Sentences enrolled.
    pub sentences: usize,
    /// Sentences `bw` aligned (all of them, or enrolment fails).
    pub aligned: usize,
    /// Enrolment audio, seconds.
    pub audio_s: f64,
    /// Mean log-likelihood per frame of the enrolment audio under the base
    /// model (from `bw`).
    pub base_loglik_per_frame: f64,
    /// The rejection thresholds stored with this model, used for every
    /// threshold a recognizer is not given (`sge speech enroll
    /// --reject-…`, e.g. thresholds tuned on the teacher's own recordings;
    /// the defaults otherwise; absent: the defaults).
    #[serde(default)]
    pub rejection: Option<crate::speech::Rejection>,
    /// The prompts, in order.
    pub prompts: Vec<Prompt>,
}

impl Manifest {
    /// Reads `dir/`[`MANIFEST`]; `Ok(None)` when the folder has none (a
    /// model that was not enrolled here, e.g. Debian's).
    ///
    /// # Errors
    /// An unreadable or malformed manifest, with the path.
    pub fn read(dir: &Path) -> Result<Option<Manifest>, String> {
        let path = dir.join(MANIFEST);
        match std::fs::read_to_string(&path) {
            Ok(text) => toml::from_str(&text)
                .map(Some)
                .map_err(|e| format!("{}: {e}", path.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(format!("{}: {e}", path.display())),
        }
    }

    /// The rejection thresholds of the model folder `dir`: its manifest's,
    /// else (a folder without one, e.g. Debian's) the defaults.
    ///
    /// # Errors
    /// A malformed manifest.
    pub fn rejection_of(dir: &Path) -> Result<crate::speech::Rejection, String> {
        Ok(Manifest::read(dir)?
            .and_then(|m| m.rejection)
            .unwrap_or_default())
    }

    /// The indices in [`Grammar::sentences`] of the enrolled sentences.
    pub fn sentence_indices(&self) -> BTreeSet<usize> {
        self.prompts.iter().map(|p| p.sentence).collect()
    }
}

/// What [`enroll`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct EnrollReport {
    /// The manifest written into the model folder.
    pub manifest: Manifest,
    /// Per sentence, as `bw` aligned it.
    pub utterances: Vec<BwUtterance>,
    /// Wall time of the whole enrolment, seconds.
    pub seconds: f64,
}

/// Why enrolment failed. Every variant names what to do.
#[derive(Debug, thiserror::Error)]
pub enum EnrollError {
    /// A program is not installed.
    #[error("{program} is missing: apt-get install {package}")]
    MissingTool {
        /// The program.
        program: String,
        /// The Debian package that has it.
        package: &'static str,
    },
    /// The base model folder is incomplete.
    #[error("the base model {dir} has no {missing} (apt-get install pocketsphinx-en-us, or pass --model DIR)")]
    BaseModel {
        /// The folder.
        dir: PathBuf,
        /// The missing file.
        missing: PathBuf,
    },
    /// The output folder exists and holds files.
    #[error("{0} already exists and is not empty: choose a new folder (an enrolled model is never overwritten)")]
    OutExists(PathBuf),
    /// No prompts.
    #[error(
        "no enrolment sentences (the grammar has no odd-numbered sentences, or --sentences 0)"
    )]
    NoPrompts,
    /// Recordings missing or unusable: every problem, one per line.
    #[error("the enrolment recordings in {dir} cannot be used:\n{}", problems.join("\n"))]
    Recordings {
        /// The folder.
        dir: PathBuf,
        /// One line per recording: its file and what is wrong.
        problems: Vec<String>,
    },
    /// espeak-ng or sox failed.
    #[error(transparent)]
    Synth(#[from] synth::SynthError),
    /// A word of the prompts is not in the dictionary.
    #[error("words not in the dictionary {dict}: {}", words.join(", "))]
    Words {
        /// The dictionary.
        dict: PathBuf,
        /// The words.
        words: Vec<String>,
    },
    /// A program failed.
    #[error("{program} failed ({status}); its log is {log}:\n{tail}")]
    Tool {
        /// The program.
        program: String,
        /// Its exit status.
        status: String,
        /// Its log file.
        log: PathBuf,
        /// The log's last lines.
        tail: String,
    },
    /// `bw` did not align some sentences: wrong words, or audio that is
    /// not the prompt.
    #[error(
        "these enrolment sentences did not align with their text (was the right sentence read, \
         without a false start?); re-record them: {}",
        ids.join(", ")
    )]
    NotAligned {
        /// Their ids.
        ids: Vec<String>,
    },
    /// The recognizer checking the recordings could not run.
    #[error("checking the recordings with the base model: {0}")]
    Check(String),
    /// The mixture weights.
    #[error(transparent)]
    Sendump(#[from] sendump::SendumpError),
    /// A file of the output folder.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> EnrollError + '_ {
    move |source| EnrollError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The enrolment audio of every prompt, 16 kHz mono: synthesized, or the
/// recordings checked (present, readable, 0.4–20 s, speech found by the
/// detector). Every bad recording is reported at once.
///
/// # Errors
/// [`EnrollError::Recordings`], [`EnrollError::Synth`].
pub fn enrolment_audio(
    prompts: &[Prompt],
    source: &EnrollSource,
) -> Result<Vec<Vec<i16>>, EnrollError> {
    match source {
        EnrollSource::Synth { voice, noise } => {
            synth::available().map_err(|why| EnrollError::MissingTool {
                program: why,
                package: "espeak-ng sox",
            })?;
            let clean = prompts
                .iter()
                .map(|p| synth::say(&p.text, voice))
                .collect::<Result<Vec<_>, _>>()?;
            match noise {
                Some(mix) => Ok(synth::with_noise(&clean, *mix)?),
                None => Ok(clean),
            }
        }
        EnrollSource::Recordings(dir) => {
            let mut problems = Vec::new();
            let mut out = Vec::new();
            for p in prompts {
                let path = dir.join(format!("{}.wav", p.id));
                match check_recording(&path) {
                    Ok(samples) => out.push(samples),
                    Err(why) => {
                        problems.push(format!("{}: {why} (\"{}\")", path.display(), p.text))
                    }
                }
            }
            if problems.is_empty() {
                Ok(out)
            } else {
                Err(EnrollError::Recordings {
                    dir: dir.clone(),
                    problems,
                })
            }
        }
    }
}

/// One recording's samples, or what is wrong with it.
fn check_recording(path: &Path) -> Result<Vec<i16>, String> {
    if !path.exists() {
        return Err("missing".into());
    }
    let samples = audio::read_wav(path).map_err(|e| e.to_string())?;
    let seconds = samples.len() as f64 / f64::from(audio::SAMPLE_RATE);
    if seconds < MIN_RECORDING_S {
        return Err(format!(
            "{seconds:.2} s long, shorter than {MIN_RECORDING_S} s"
        ));
    }
    if seconds > MAX_RECORDING_S {
        return Err(format!(
            "{seconds:.1} s long, longer than {MAX_RECORDING_S} s: one sentence per file"
        ));
    }
    if vad::segments(&samples, vad::VadConfig::default()).is_empty() {
        return Err("no speech found (silence or steady noise only)".into());
    }
    let clipped = samples
        .iter()
        .filter(|s| s.unsigned_abs() >= 32_767)
        .count();
    if clipped * 100 > samples.len() {
        return Err(format!(
            "{:.1} % of the samples are clipped: record at a lower input level",
            100.0 * clipped as f64 / samples.len() as f64
        ));
    }
    Ok(samples)
}

/// Adapts `request.base_model` to the enrolment audio and writes the
/// adapted model folder `request.out` (module docs). The work files (audio,
/// features, counts, logs, the MLLR matrix) stay in `out/enroll/`.
///
/// # Errors
/// [`EnrollError`]; a failed enrolment leaves no model folder behind
/// (`out/en-us/means` is written last, and removed on failure).
pub fn enroll(request: &EnrollRequest) -> Result<EnrollReport, EnrollError> {
    let ready = preflight(request)?;
    // The audio first: a bad recording is reported before anything is written.
    let audio = enrolment_audio(&request.prompts, &request.source)?;
    enroll_audio(request, ready, &audio)
}

/// What [`preflight`] found (the tools, the base model), for [`enroll_audio`].
#[derive(Debug)]
pub struct Preflight {
    tools: Tools,
    base: steps::BaseModel,
}

/// What [`enroll`] checks before it reads any audio: the tools, the base
/// model, the prompts, a new output folder.
///
/// # Errors
/// [`EnrollError`].
pub fn preflight(request: &EnrollRequest) -> Result<Preflight, EnrollError> {
    let tools = tools()?;
    let base = steps::BaseModel::open(&request.base_model)?;
    if request.prompts.is_empty() {
        return Err(EnrollError::NoPrompts);
    }
    if std::fs::read_dir(&request.out).is_ok_and(|mut d| d.next().is_some()) {
        return Err(EnrollError::OutExists(request.out.clone()));
    }
    Ok(Preflight { tools, base })
}

/// [`enroll`] with the audio already read ([`enrolment_audio`]; one
/// entry per prompt), e.g. after `check::check_recordings` (feature `sphinx`).
///
/// # Errors
/// [`EnrollError`].
pub fn enroll_audio(
    request: &EnrollRequest,
    ready: Preflight,
    audio: &[Vec<i16>],
) -> Result<EnrollReport, EnrollError> {
    let started = std::time::Instant::now();
    if audio.len() != request.prompts.len() {
        return Err(EnrollError::Recordings {
            dir: request.out.clone(),
            problems: vec![format!(
                "{} recordings for {} prompts",
                audio.len(),
                request.prompts.len()
            )],
        });
    }
    let result = steps::run(&ready.tools, &ready.base, request, audio);
    if result.is_err() {
        let _ = std::fs::remove_dir_all(request.out.join("en-us"));
        let _ = std::fs::remove_file(request.out.join(MANIFEST));
    }
    let (manifest, utterances) = result?;
    Ok(EnrollReport {
        manifest,
        utterances,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// `synth:VOICE@SPEED[ + NOISE noise at SNR dB SNR]` or `recordings:DIR`.
pub fn source_name(source: &EnrollSource) -> String {
    match source {
        EnrollSource::Synth { voice, noise } => {
            let mut s = format!("synth:{}@{}", voice.name, voice.speed);
            if let Some(m) = noise {
                s += &format!(" + {} noise at {} dB SNR", m.noise.name(), m.snr_db);
            }
            s
        }
        EnrollSource::Recordings(d) => format!("recordings:{}", d.display()),
    }
}
