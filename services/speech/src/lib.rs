//! `sge-speech`: text lines → the R9 grammar → `sge/speech/utterance`.
//!
//! The text backend: lines arrive as `sge::TextLine` on `sge/speech/text`
//! (the simulated teacher, tools, a console) and, with `--stdin on` (or
//! `auto` when stdin is a terminal), from standard input. Each line is parsed
//! by [`Grammar::from_box`] (`--box`, default the paper box) and published as
//! one `sge::Utterance` with its `ScaffoldAct` filled in. A line that does
//! not parse becomes a `DidNotParse` act carrying the text — never dropped
//! (R9.1: the learner shows confusion). Counters by kind are logged at exit.
//!
//! The Sphinx backend (`--backend sphinx`, cargo feature `sphinx`): audio
//! from `--audio` (`mic`, `-` for raw 16 kHz PCM on stdin, or a WAV file) is
//! cut into utterances by PocketSphinx's voice activity detector and decoded
//! against the JSGF generated from the same grammar (module `sphinx`); every
//! hypothesis goes through the same [`Grammar::parse`] and is published the
//! same way (out-of-grammar speech is rejected to `DidNotParse`). The text
//! topic keeps working. [`audio`] reads and writes the audio, [`synth`]
//! speaks text with espeak-ng for tests and the mock teacher. See
//! docs/speech.md.
//!
//! # Examples
//!
//! ```
//! use sge_hal::puzzle_box::BoxSpec;
//! use sge_hal::speech::grammar::Grammar;
//! use sge_speech::utterance_from_text;
//! use sge_types::ScaffoldKind;
//!
//! let spec = BoxSpec::paper();
//! let grammar = Grammar::from_box(&spec, "Leo").unwrap();
//! let u = utterance_from_text(&grammar, &spec, "Leo, try to press the button", 7);
//! assert_eq!(u.act.kind(), Ok(ScaffoldKind::ActionSuggestion));
//! assert_eq!(u.act.action, "Button-Press");
//! assert_eq!(u.act.point_target, "button"); // the object the action is on
//! assert_eq!(u.spoken_at_ns, 7);
//!
//! let u = utterance_from_text(&grammar, &spec, "Leo, dance!", 8);
//! assert_eq!(u.act.kind(), Ok(ScaffoldKind::DidNotParse));
//! assert_eq!(u.text, "Leo, dance!");
//! ```
#![deny(missing_docs)]

pub mod audio;
#[cfg(feature = "sphinx")]
pub mod sphinx;
pub mod synth;

use std::io::{BufRead, IsTerminal};
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use sge_hal::puzzle_box::{BoxLoadError, BoxSpec};
use sge_hal::speech::grammar::{Feedback, Grammar, GrammarBuildError, Utterance as Parsed};
use sge_ipc::{iceoryx2, topic, Publisher, Subscriber};
use sge_types::{FixedStr, ScaffoldAct, ScaffoldKind, TextLine, Utterance};

/// The default Sphinx rejection margin (`--reject-margin`; tuned on
/// espeak-ng speech, docs/speech.md).
pub const DEFAULT_REJECT_MARGIN: f64 = 9.0;

/// The default Sphinx hidden-speech threshold (`--reject-hidden`; tuned on
/// espeak-ng speech, docs/speech.md).
pub const DEFAULT_REJECT_HIDDEN: f64 = 0.3;

/// Parses a fraction in 0..=1 (`--reject-hidden`).
fn parse_fraction(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|e| format!("{s:?}: {e}"))?;
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is not a fraction in 0..=1"))
    }
}

/// When to read standard input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StdinMode {
    /// Only when stdin is a terminal (a person typing); a pipe, a file or
    /// `/dev/null` under a launcher is ignored.
    Auto,
    /// Always (e.g. `echo "good job" | sge-speech --stdin on`).
    On,
    /// Never: only the topic.
    Off,
}

/// Where utterances come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Backend {
    /// Text lines only (topic and stdin).
    Text,
    /// Audio through CMU Sphinx (`--audio`), plus the text topic. Needs the
    /// `sphinx` cargo feature.
    Sphinx,
}

/// Command-line arguments of `sge-speech`.
#[derive(Debug, Clone, clap::Parser)]
#[command(
    name = "sge-speech",
    about = "Text -> R9 grammar -> sge/speech/utterance"
)]
pub struct SpeechArgs {
    /// iceoryx2 prefix (default: env SGE_IOX2_PREFIX, else `sge_`).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Box file whose phrases and labels make the grammar; default: the paper box.
    #[arg(long = "box", value_name = "FILE")]
    pub box_file: Option<PathBuf>,
    /// The robot's name in the grammar.
    #[arg(long, default_value = "Leo")]
    pub robot_name: String,
    /// Read lines from standard input too.
    #[arg(long, value_enum, default_value_t = StdinMode::Auto)]
    pub stdin: StdinMode,
    /// `source_id` stamped into every sample header.
    #[arg(long, default_value_t = 0)]
    pub source_id: u32,
    /// `text`: lines from the topic and stdin; `sphinx`: audio (`--audio`)
    /// recognized by CMU Sphinx, plus the topic.
    #[arg(long, value_enum, default_value_t = Backend::Text)]
    pub backend: Backend,
    /// Sphinx audio: `mic` (default microphone via `sox -d` or `arecord`),
    /// `-` (raw 16 kHz mono s16le PCM on stdin), or a WAV file.
    #[arg(long, default_value = "mic")]
    pub audio: audio::AudioSource,
    /// Sphinx model directory (with `en-us/` and `cmudict-en-us.dict`);
    /// default env SGE_SPHINX_MODEL, else Debian's
    /// /usr/share/pocketsphinx/model/en-us.
    #[arg(long, value_name = "DIR")]
    pub model: Option<PathBuf>,
    /// Sphinx rejection of out-of-grammar speech.
    #[command(flatten)]
    pub reject: RejectArgs,
}

/// The Sphinx rejection options (`sge-speech`, `sge speech recognize|say`).
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct RejectArgs {
    /// Sphinx rejection threshold: per-frame score advantage of the free
    /// phone search over the grammar above which speech is "did not parse".
    /// Lower rejects more out-of-grammar speech and more real sentences
    /// (docs/speech.md has the measured trade-off).
    #[arg(long, default_value_t = DEFAULT_REJECT_MARGIN)]
    pub reject_margin: f64,
    /// Sphinx rejection threshold: the fraction of the phone search's speech
    /// that the grammar search explains as silence above which speech is
    /// "did not parse" (0..=1; docs/speech.md).
    #[arg(long, default_value_t = DEFAULT_REJECT_HIDDEN, value_parser = parse_fraction)]
    pub reject_hidden: f64,
    /// Sphinx: no rejection (every sound is forced onto a sentence).
    #[arg(long)]
    pub no_reject: bool,
}

#[cfg(feature = "sphinx")]
impl RejectArgs {
    /// The recognizer's rejection (`None` with `--no-reject`).
    pub fn rejection(&self) -> Option<sphinx::Rejection> {
        (!self.no_reject).then_some(sphinx::Rejection {
            margin: self.reject_margin,
            hidden_speech: self.reject_hidden,
        })
    }
}

/// Why the speech service could not start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum SpeechError {
    /// The box file.
    #[error(transparent)]
    Box(#[from] BoxLoadError),
    /// The grammar.
    #[error("cannot build the grammar of this box: {0}")]
    Grammar(#[from] GrammarBuildError),
    /// The prefix.
    #[error(transparent)]
    Prefix(#[from] sge_ipc::PrefixError),
    /// The node.
    #[error(transparent)]
    Node(#[from] sge_ipc::NodeCreateError),
    /// The publisher.
    #[error(transparent)]
    Publisher(#[from] sge_ipc::PublisherOpenError),
    /// The subscriber.
    #[error(transparent)]
    Subscriber(#[from] sge_ipc::SubscriberOpenError),
    /// The WaitSet.
    #[error("iceoryx2 WaitSet failed: {0}")]
    WaitSet(String),
    /// `--backend sphinx` in a build without the feature.
    #[error(
        "this sge-speech was built without CMU Sphinx; rebuild with \
         `cargo build -p sge-speech --features sphinx` (needs apt-get install \
         libpocketsphinx-dev pocketsphinx-en-us), or use --backend text"
    )]
    SphinxNotBuilt,
    /// The Sphinx model.
    #[cfg(feature = "sphinx")]
    #[error(transparent)]
    SphinxModel(#[from] sphinx::SphinxModelError),
    /// The Sphinx decoder.
    #[error("cannot start CMU Sphinx: {0}")]
    SphinxInit(String),
    /// The audio source.
    #[error(transparent)]
    Audio(#[from] audio::AudioOpenError),
}

/// Counters of the speech service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SpeechCounters {
    /// Lines from the topic.
    pub topic_lines: u64,
    /// Lines from stdin.
    pub stdin_lines: u64,
    /// Utterances recognized from audio (Sphinx backend).
    pub audio_utterances: u64,
    /// Utterances published, by `ScaffoldKind` value.
    pub by_kind: [u64; 9],
    /// Lines whose bytes were not valid UTF-8 (published as `DidNotParse`
    /// with the valid prefix).
    pub bad_utf8: u64,
    /// Lines longer than 128 bytes (the text is cut at a character boundary).
    pub truncated: u64,
    /// Parsed acts whose names did not fit the wire type (published as
    /// `DidNotParse`).
    pub unrepresentable: u64,
    /// Publish failures.
    pub publish_errors: u64,
}

impl SpeechCounters {
    /// Utterances published.
    pub fn published(&self) -> u64 {
        self.by_kind.iter().sum()
    }
}

/// `text` cut to at most `N` bytes at a character boundary, NULs removed.
pub fn fixed_text<const N: usize>(text: &str) -> (FixedStr<N>, bool) {
    let clean: std::borrow::Cow<'_, str> = if text.contains('\0') {
        text.replace('\0', "").into()
    } else {
        text.into()
    };
    let mut end = clean.len().min(N);
    while !clean.is_char_boundary(end) {
        end -= 1;
    }
    (
        FixedStr::new(&clean[..end]).unwrap_or_default(),
        end < clean.len(),
    )
}

fn push_label(act: &mut ScaffoldAct, label: &str) -> bool {
    match FixedStr::<16>::new(label) {
        Ok(l) => act.try_push_label(l).is_ok(),
        Err(_) => false,
    }
}

/// The wire act of a parsed utterance, or `None` when a name does not fit
/// its field (an action name over 32 bytes, a label over 16).
pub fn act_from(spec: &BoxSpec, parsed: &Parsed) -> Option<ScaffoldAct> {
    let one_label = |kind, label: &str| {
        let mut act = ScaffoldAct::new(kind);
        push_label(&mut act, label).then_some(act)
    };
    match parsed {
        Parsed::ActionSuggestion { action } => {
            let mut act = ScaffoldAct::new(ScaffoldKind::ActionSuggestion);
            act.action = FixedStr::new(action).ok()?;
            if let Some(a) = spec.actions().iter().find(|a| &a.name == action) {
                act.point_target = FixedStr::new(&a.object).unwrap_or_default();
            }
            Some(act)
        }
        Parsed::TaskLabel { labels } => {
            let mut act = ScaffoldAct::new(ScaffoldKind::TaskLabel);
            labels
                .iter()
                .all(|l| push_label(&mut act, l))
                .then_some(act)
        }
        Parsed::TaskTest { label } => one_label(ScaffoldKind::TaskTest, label),
        Parsed::PreLabel { label } => one_label(ScaffoldKind::PreLabel, label),
        Parsed::Query { label } => one_label(ScaffoldKind::Query, label),
        Parsed::Feedback(Feedback::Positive) => {
            Some(ScaffoldAct::new(ScaffoldKind::PositiveFeedback))
        }
        Parsed::Feedback(Feedback::Negative) => {
            Some(ScaffoldAct::new(ScaffoldKind::NegativeFeedback))
        }
        Parsed::Point { object } => {
            let mut act = ScaffoldAct::new(ScaffoldKind::Point);
            act.point_target = FixedStr::new(object).ok()?;
            Some(act)
        }
    }
}

/// Parses `text` and builds the utterance sample (confidence 1.0: typed or
/// simulated text). Anything that does not parse, or does not fit the wire
/// type, is a `DidNotParse` act with the text.
pub fn utterance_from_text(
    grammar: &Grammar,
    spec: &BoxSpec,
    text: &str,
    spoken_at_ns: u64,
) -> Utterance {
    let act = match grammar.parse(text) {
        Ok(parsed) => act_from(spec, &parsed).unwrap_or(ScaffoldAct::EMPTY),
        Err(_) => ScaffoldAct::EMPTY,
    };
    Utterance {
        spoken_at_ns,
        confidence: 1.0,
        act,
        text: fixed_text::<128>(text).0,
    }
}

/// Parses lines and publishes utterances.
pub struct SpeechService {
    grammar: Grammar,
    spec: BoxSpec,
    publisher: Publisher<Utterance>,
    counters: SpeechCounters,
}

/// Where a line came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineSource {
    /// `sge/speech/text`.
    Topic,
    /// Standard input.
    Stdin,
    /// The speech recognizer (Sphinx backend).
    Audio,
}

impl SpeechService {
    /// Loads the box and the grammar, opens the utterance publisher on
    /// `node`.
    ///
    /// # Errors
    /// [`SpeechError`].
    pub fn new(node: &sge_ipc::IpcNode, args: &SpeechArgs) -> Result<Self, SpeechError> {
        let spec = match &args.box_file {
            Some(p) => BoxSpec::load(p)?,
            None => BoxSpec::paper(),
        };
        let grammar = Grammar::from_box(&spec, &args.robot_name)?;
        let publisher = Publisher::create(node, &topic::SPEECH_UTTERANCE, args.source_id)?;
        Ok(Self {
            grammar,
            spec,
            publisher,
            counters: SpeechCounters::default(),
        })
    }

    /// The counters.
    pub fn counters(&self) -> SpeechCounters {
        self.counters
    }

    /// Handles one line: parse, publish, count. Returns the kind published.
    pub fn handle(
        &mut self,
        raw_text: &FixedStr<128>,
        spoken_at_ns: u64,
        source: LineSource,
    ) -> ScaffoldKind {
        match raw_text.try_as_str() {
            Ok(t) => self.handle_str(t, false, 1.0, spoken_at_ns, source),
            Err(_) => {
                self.counters.bad_utf8 += 1;
                self.handle_str(raw_text.as_str(), true, 1.0, spoken_at_ns, source)
            }
        }
    }

    /// Handles one line of text (see [`SpeechService::handle`]).
    pub fn handle_line(
        &mut self,
        text: &str,
        spoken_at_ns: u64,
        source: LineSource,
    ) -> ScaffoldKind {
        self.handle_str(text, false, 1.0, spoken_at_ns, source)
    }

    /// Handles one recognized utterance (Sphinx backend): its text goes
    /// through the same [`Grammar::parse`] as typed text; `confidence` is
    /// the recognizer's.
    pub fn handle_recognized(
        &mut self,
        text: &str,
        confidence: f32,
        spoken_at_ns: u64,
    ) -> ScaffoldKind {
        self.handle_str(text, false, confidence, spoken_at_ns, LineSource::Audio)
    }

    fn handle_str(
        &mut self,
        text: &str,
        force_did_not_parse: bool,
        confidence: f32,
        spoken_at_ns: u64,
        source: LineSource,
    ) -> ScaffoldKind {
        match source {
            LineSource::Topic => self.counters.topic_lines += 1,
            LineSource::Stdin => self.counters.stdin_lines += 1,
            LineSource::Audio => self.counters.audio_utterances += 1,
        }
        let now = sge_ipc::now_ns();
        let spoken = if spoken_at_ns == 0 { now } else { spoken_at_ns };
        let parsed = if force_did_not_parse {
            Err(None)
        } else {
            self.grammar.parse(text).map_err(Some)
        };
        let act = match &parsed {
            Ok(p) => match act_from(&self.spec, p) {
                Some(a) => a,
                None => {
                    self.counters.unrepresentable += 1;
                    tracing::warn!(text, act = ?p, "parsed act does not fit the wire type; sent as did-not-parse");
                    ScaffoldAct::EMPTY
                }
            },
            Err(e) => {
                match e {
                    Some(e) => tracing::info!(text, error = %e, "did not parse"),
                    None => tracing::warn!(text, "text is not UTF-8; sent as did-not-parse"),
                }
                ScaffoldAct::EMPTY
            }
        };
        let (fixed, cut) = fixed_text::<128>(text);
        if cut {
            self.counters.truncated += 1;
        }
        let u = Utterance {
            spoken_at_ns: spoken,
            confidence,
            act,
            text: fixed,
        };
        let kind = u.act.kind().unwrap_or(ScaffoldKind::DidNotParse);
        match self.publisher.send_copy(u, now) {
            Ok(_) => {
                self.counters.by_kind[usize::from(kind.as_u8()).min(8)] += 1;
                tracing::debug!(text, ?kind, ?source, "utterance");
            }
            Err(e) => {
                self.counters.publish_errors += 1;
                tracing::warn!(error = %e, text, "cannot publish an utterance");
            }
        }
        kind
    }
}

fn spawn_stdin_reader() -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    let spawned = std::thread::Builder::new()
        .name("sge-speech-stdin".into())
        .spawn(move || {
            let stdin = std::io::stdin();
            for line in stdin.lock().lines() {
                match line {
                    Ok(l) => {
                        if tx.send(l).is_err() {
                            return;
                        }
                    }
                    Err(e) => {
                        tracing::warn!(error = %e, "stdin read failed; reading only sge/speech/text");
                        return;
                    }
                }
            }
        });
    if let Err(e) = spawned {
        tracing::warn!(error = %e, "cannot start the stdin reader; reading only sge/speech/text");
    }
    rx
}

/// Runs `sge-speech` until SIGINT/SIGTERM or `stop()`.
///
/// # Errors
/// [`SpeechError`].
pub fn run(args: &SpeechArgs, stop: &dyn Fn() -> bool) -> Result<SpeechCounters, SpeechError> {
    let prefix = sge_ipc::Prefix::resolve(args.prefix.as_deref())?;
    let node = sge_ipc::node("sge-speech", &prefix.config())?;
    let mut service = SpeechService::new(&node, args)?;
    let text = Subscriber::create(&node, &topic::SPEECH_TEXT)?;
    let audio_on_stdin = args.backend == Backend::Sphinx && args.audio == audio::AudioSource::Stdin;
    let read_stdin = !audio_on_stdin
        && match args.stdin {
            StdinMode::On => true,
            StdinMode::Off => false,
            StdinMode::Auto => std::io::stdin().is_terminal(),
        };
    let mut recognized = match args.backend {
        Backend::Text => None,
        Backend::Sphinx => Some(start_recognizer(args)?),
    };
    let mut stdin = read_stdin.then(spawn_stdin_reader);
    tracing::info!(prefix = %prefix, stdin = read_stdin, "speech ready");
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| SpeechError::WaitSet(format!("{e:?}")))?;
    let guard = waitset
        .attach_notification(text.listener())
        .map_err(|e| SpeechError::WaitSet(format!("{e:?}")))?;
    // Poll stdin's channel every 20 ms; otherwise wake on the topic or every
    // 100 ms to check `stop`.
    let timeout = Duration::from_millis(if stdin.is_some() || recognized.is_some() {
        20
    } else {
        100
    });
    let mut lines: Vec<(FixedStr<128>, u64)> = Vec::new();
    loop {
        if stop() {
            break;
        }
        match waitset.wait_and_process_once_with_timeout(
            |id| {
                let _ = id.has_event_from(&guard);
                CallbackProgression::Continue
            },
            timeout,
        ) {
            Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => break,
            Ok(_) => {}
            Err(e) => return Err(SpeechError::WaitSet(format!("{e:?}"))),
        }
        lines.clear();
        if let Err(e) = text.drain(|_, l| lines.push((l.text, l.spoken_at_ns))) {
            tracing::warn!(error = ?e, "cannot receive text lines");
        }
        for (t, at) in &lines {
            service.handle(t, *at, LineSource::Topic);
        }
        if let Some(rx) = &stdin {
            loop {
                match rx.try_recv() {
                    Ok(l) => {
                        service.handle_line(l.trim_end_matches('\r'), 0, LineSource::Stdin);
                    }
                    Err(mpsc::TryRecvError::Empty) => break,
                    Err(mpsc::TryRecvError::Disconnected) => {
                        tracing::info!("stdin closed; reading only sge/speech/text");
                        stdin = None;
                        break;
                    }
                }
            }
        }
        if let Some(rx) = &recognized {
            loop {
                match rx.try_recv() {
                    Ok(r) => {
                        service.handle_recognized(&r.text, r.confidence, r.spoken_at_ns);
                    }
                    Err(mpsc::TryRecvError::Empty) => break,
                    Err(mpsc::TryRecvError::Disconnected) => {
                        tracing::info!("audio ended; reading only sge/speech/text");
                        recognized = None;
                        break;
                    }
                }
            }
        }
    }
    let counters = service.counters();
    tracing::info!(?counters, "speech stopped");
    Ok(counters)
}

/// One utterance from the recognizer thread.
#[derive(Debug, Clone, PartialEq)]
pub struct Recognized {
    /// The hypothesis (or the rejection text).
    pub text: String,
    /// The recognizer's confidence.
    pub confidence: f32,
    /// When the utterance started (CLOCK_MONOTONIC ns).
    pub spoken_at_ns: u64,
}

/// Starts the Sphinx recognizer thread on `args.audio`; its utterances
/// arrive on the returned channel (closed at the end of the audio).
///
/// # Errors
/// [`SpeechError::SphinxNotBuilt`] without the `sphinx` feature; a missing
/// model, a grammar word missing from the dictionary, or an audio source
/// that cannot be opened.
#[cfg(not(feature = "sphinx"))]
pub fn start_recognizer(_args: &SpeechArgs) -> Result<mpsc::Receiver<Recognized>, SpeechError> {
    Err(SpeechError::SphinxNotBuilt)
}

/// Starts the Sphinx recognizer thread on `args.audio`; its utterances
/// arrive on the returned channel (closed at the end of the audio).
///
/// # Errors
/// [`SpeechError::SphinxNotBuilt`] without the `sphinx` feature; a missing
/// model, a grammar word missing from the dictionary, or an audio source
/// that cannot be opened.
#[cfg(feature = "sphinx")]
pub fn start_recognizer(args: &SpeechArgs) -> Result<mpsc::Receiver<Recognized>, SpeechError> {
    let model = sphinx::SphinxModel::locate(args.model.as_deref())?;
    let spec = match &args.box_file {
        Some(p) => BoxSpec::load(p)?,
        None => BoxSpec::paper(),
    };
    let grammar = Grammar::from_box(&spec, &args.robot_name)?;
    let options = sphinx::SphinxOptions {
        rejection: args.reject.rejection(),
        ..sphinx::SphinxOptions::default()
    };
    let mut stream = audio::AudioStream::open(&args.audio)?;
    let (tx, rx) = mpsc::channel();
    let (ready_tx, ready_rx) = mpsc::channel::<Result<(), String>>();
    let source = args.audio.clone();
    std::thread::Builder::new()
        .name("sge-speech-sphinx".into())
        .spawn(move || {
            // The decoder is not Send: it lives on this thread.
            let mut recognizer = match sphinx::Recognizer::new(&grammar, &model, &options) {
                Ok(r) => {
                    let _ = ready_tx.send(Ok(()));
                    r
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e.to_string()));
                    return;
                }
            };
            tracing::info!(?source, "sphinx listening");
            let mut chunk = Vec::new();
            let mut send = |h: sphinx::Hypothesis| {
                let dur_ns = h.samples as u64 * 1_000_000_000 / u64::from(audio::SAMPLE_RATE);
                let r = Recognized {
                    text: h.text,
                    confidence: h.confidence,
                    spoken_at_ns: sge_ipc::now_ns().saturating_sub(dur_ns),
                };
                tracing::debug!(
                    text = %r.text,
                    words = %h.words,
                    rejected = h.rejected,
                    margin = ?h.evidence.map(|e| e.margin()),
                    hidden_speech = ?h.evidence.map(|e| e.hidden_speech()),
                    "sphinx utterance"
                );
                let _ = tx.send(r);
            };
            loop {
                match stream.next_chunk(&mut chunk) {
                    Ok(true) => {
                        if let Err(e) = recognizer.feed(&chunk, &mut send) {
                            tracing::warn!(error = %e, "sphinx decode failed; audio stopped");
                            return;
                        }
                    }
                    Ok(false) => break,
                    Err(e) => {
                        tracing::warn!(error = %e, "audio read failed; audio stopped");
                        break;
                    }
                }
            }
            if let Err(e) = recognizer.finish(&mut send) {
                tracing::warn!(error = %e, "sphinx decode failed at the end of the audio");
            }
        })
        .map_err(|e| SpeechError::SphinxInit(e.to_string()))?;
    match ready_rx.recv() {
        Ok(Ok(())) => Ok(rx),
        Ok(Err(e)) => Err(SpeechError::SphinxInit(e)),
        Err(_) => Err(SpeechError::SphinxInit(
            "the recognizer thread stopped".into(),
        )),
    }
}

/// A text line for `sge/speech/text` (cut to 128 bytes at a character
/// boundary).
pub fn text_line(text: &str, spoken_at_ns: u64) -> TextLine {
    TextLine::new(fixed_text::<128>(text).0, spoken_at_ns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fractions_outside_0_1_are_refused() {
        assert_eq!(parse_fraction("0.3"), Ok(0.3));
        assert_eq!(parse_fraction("1"), Ok(1.0));
        assert!(parse_fraction("1.5").unwrap_err().contains("0..=1"));
        assert!(parse_fraction("-0.1").is_err());
        assert!(parse_fraction("NaN").is_err());
        assert!(parse_fraction("x").is_err());
    }

    #[test]
    fn text_is_cut_at_a_character_boundary() {
        let (f, cut) = fixed_text::<4>("abcdé");
        assert!(cut);
        assert_eq!(f, "abcd");
        let (f, cut) = fixed_text::<4>("abé");
        assert!(!cut);
        assert_eq!(f, "abé");
        let (f, cut) = fixed_text::<4>("abcé"); // 'é' does not fit whole
        assert!(cut);
        assert_eq!(f, "abc");
        assert_eq!(fixed_text::<8>("a\0b").0, "ab");
    }

    #[test]
    fn acts_that_do_not_fit_the_wire_are_refused() {
        let spec = BoxSpec::paper();
        let long = "x".repeat(40);
        assert!(act_from(
            &spec,
            &Parsed::ActionSuggestion {
                action: long.clone()
            }
        )
        .is_none());
        assert!(act_from(&spec, &Parsed::TaskTest { label: long }).is_none());
        let a = act_from(
            &spec,
            &Parsed::TaskLabel {
                labels: vec!["open".into(), "green".into()],
            },
        )
        .unwrap();
        assert_eq!(a.labels().len(), 2);
        let p = act_from(
            &spec,
            &Parsed::Point {
                object: "lid".into(),
            },
        )
        .unwrap();
        assert_eq!(p.kind(), Ok(ScaffoldKind::Point));
        assert_eq!(p.point_target, "lid");
    }
}
