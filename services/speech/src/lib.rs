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
//! against the JSGF generated from the same grammar; every
//! hypothesis goes through the same [`Grammar::parse`] and is published the
//! same way (out-of-grammar speech is rejected to `DidNotParse`). The text
//! topic keeps working. The drivers are in `sge-hal`: the recognizer
//! (`sge_hal::speech::sphinx`, feature `sphinx` forwarded to `sge-hal`),
//! [`audio`](sge_hal::speech::audio) and
//! [`synth`](sge_hal::speech::synth); this crate is the configuration,
//! the ports and the loop. See docs/speech.md.
//!
//! # Examples
//!
//! ```
//! use sge_hal::puzzle_box::BoxSpec;
//! use sge_hal::speech::grammar::Grammar;
//! use sge_hal::speech::utterance_from_text;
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
#![forbid(unsafe_code)]

use std::io::{BufRead, IsTerminal};
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use sge_hal::puzzle_box::{BoxLoadError, BoxSpec};
use sge_hal::speech::audio;
use sge_hal::speech::grammar::{Grammar, GrammarBuildError};
use sge_hal::speech::{act_from, fixed_text, sentence, RejectArgs};
use sge_ipc::{topic, Publisher, SetupError, Stop, Subscriber, WaitLoop};
use sge_types::{FixedStr, ScaffoldAct, ScaffoldKind, TextLine, Utterance};

mod reject_log;
pub use reject_log::LOG_TEXT_MAX;
use reject_log::{clip, RateLimit};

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
    /// `-` (raw 16 kHz mono s16le PCM on stdin), `unix:PATH` (the same PCM
    /// from clients of a Unix socket: `sge console --audio-socket PATH`
    /// push-to-talk), or a WAV file.
    #[arg(long, default_value = "mic")]
    pub audio: audio::AudioSource,
    /// Sphinx model directory (with `en-us/` and `cmudict-en-us.dict`);
    /// default env SGE_SPHINX_MODEL, else Debian's
    /// /usr/share/pocketsphinx/model/en-us.
    #[arg(long, value_name = "DIR")]
    pub model: Option<PathBuf>,
    /// Sphinx rejection of out-of-grammar speech (shared with `sge speech`).
    #[command(flatten)]
    pub reject: RejectArgs,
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
    /// The prefix, the node, a port or the WaitSet.
    #[error(transparent)]
    Setup(#[from] SetupError),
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
    SphinxModel(#[from] sge_hal::speech::sphinx::SphinxModelError),
    /// The Sphinx decoder.
    #[error("cannot start CMU Sphinx: {0}")]
    SphinxInit(String),
    /// The audio source.
    #[error(transparent)]
    Audio(#[from] audio::AudioOpenError),
    /// The audio device or the decoder failed while running.
    #[error("speech input stopped: {0}")]
    AudioFailed(String),
}
sge_ipc::setup_error_conversions!(SpeechError);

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
    /// Typed lines (topic or stdin) refused by the sentence rule
    /// (`sge_hal::speech::sentence`: blank, over 128 bytes, or with a
    /// control character such as NUL): published as `DidNotParse`, never
    /// parsed.
    pub refused_text: u64,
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

/// Parses lines and publishes utterances.
pub struct SpeechService {
    grammar: Grammar,
    spec: BoxSpec,
    publisher: Publisher<Utterance>,
    counters: SpeechCounters,
    /// The log of rejected lines (one line per second at most).
    reject_log: RateLimit,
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
            reject_log: RateLimit::default(),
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
        // Bytes after the first NUL that are not padding: a sentence with a
        // NUL inside, which a `FixedStr` would cut at the NUL. It is checked
        // whole (and refused, as the console refuses it), not acted on as
        // its first part.
        let content = raw_text.as_bytes().len();
        if let Some(last) = raw_text.bytes[content..].iter().rposition(|&b| b != 0) {
            let whole = String::from_utf8_lossy(&raw_text.bytes[..=content + last]).into_owned();
            return self.handle_str(&whole, false, 1.0, spoken_at_ns, source);
        }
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

    /// Handles one stdin line: not UTF-8 → counted in `bad_utf8` and sent as
    /// did-not-parse; cut (longer than [`STDIN_LINE_MAX`]) → counted in
    /// `truncated`.
    pub fn handle_stdin(&mut self, line: &StdinLine) -> ScaffoldKind {
        if line.cut {
            self.counters.truncated += 1;
        }
        match stdin_text(line) {
            Ok(t) => self.handle_str(t, false, 1.0, 0, LineSource::Stdin),
            Err(lossy) => {
                self.counters.bad_utf8 += 1;
                self.handle_str(&lossy, true, 1.0, 0, LineSource::Stdin)
            }
        }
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
        // Typed text follows the console's rule: a control character (NUL,
        // a line break) is refused, not stripped and acted on.
        let refused = match source {
            LineSource::Topic | LineSource::Stdin if !force_did_not_parse => {
                sentence::check_sentence(text).err()
            }
            _ => None,
        };
        if let Some(e) = refused {
            self.counters.refused_text += 1;
            if let Some(suppressed) = self.reject_log.allow(now) {
                tracing::warn!(text = %clip(&text.escape_debug().to_string()), error = %e, suppressed, "sentence refused; sent as did-not-parse");
            }
        }
        let parsed = if force_did_not_parse || refused.is_some() {
            Err(None)
        } else {
            self.grammar.parse(text).map_err(Some)
        };
        let act = match &parsed {
            Ok(p) => match act_from(&self.spec, p) {
                Some(a) => a,
                None => {
                    self.counters.unrepresentable += 1;
                    if let Some(suppressed) = self.reject_log.allow(now) {
                        let (text, act) = (clip(text), format!("{p:?}"));
                        tracing::warn!(%text, act = %clip(&act), suppressed, "parsed act does not fit the wire type; sent as did-not-parse");
                    }
                    ScaffoldAct::EMPTY
                }
            },
            Err(e) => {
                // Rate-limited and truncated: a flood of garbage must not
                // flood the log.
                if let Some(suppressed) = self.reject_log.allow(now) {
                    let text = clip(text);
                    match e {
                        Some(e) => {
                            let e = e.to_string();
                            tracing::info!(%text, error = %clip(&e), suppressed, "did not parse")
                        }
                        // Refused by the sentence rule: logged above.
                        None if refused.is_some() => {}
                        None => {
                            tracing::warn!(%text, suppressed, "text is not UTF-8; sent as did-not-parse")
                        }
                    }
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
                tracing::warn!(error = %e, text = %clip(text), "cannot publish an utterance");
            }
        }
        kind
    }
}

/// The most bytes of one stdin line that are kept (the wire type holds 128;
/// the rest of a longer line is read and dropped, never buffered whole).
pub const STDIN_LINE_MAX: usize = 512;

/// One line read from stdin: its first [`STDIN_LINE_MAX`] bytes, without
/// the line end, and whether it was longer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StdinLine {
    /// The bytes kept (any bytes: UTF-8 is checked by the caller).
    pub bytes: Vec<u8>,
    /// The line was longer than [`STDIN_LINE_MAX`] and was cut.
    pub cut: bool,
}

/// Reads the next line from `r`, keeping at most `max` bytes of it (the
/// rest up to the newline is consumed and dropped). Bytes are not checked
/// for UTF-8 here, so a bad byte never ends the reading. `Ok(None)` at the
/// end of the input.
///
/// # Errors
/// The reader's I/O error.
pub fn read_bounded_line(r: &mut impl BufRead, max: usize) -> std::io::Result<Option<StdinLine>> {
    let mut line = StdinLine {
        bytes: Vec::new(),
        cut: false,
    };
    let mut any = false;
    loop {
        let buf = match r.fill_buf() {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if buf.is_empty() {
            return Ok(any.then_some(line));
        }
        any = true;
        let (chunk, done) = match buf.iter().position(|&b| b == b'\n') {
            Some(i) => (&buf[..i], Some(i + 1)),
            None => (buf, None),
        };
        let room = max.saturating_sub(line.bytes.len());
        if chunk.len() > room {
            line.cut = true;
        }
        line.bytes
            .extend_from_slice(&chunk[..chunk.len().min(room)]);
        let used = done.unwrap_or(buf.len());
        r.consume(used);
        if done.is_some() {
            if line.bytes.last() == Some(&b'\r') {
                line.bytes.pop();
            }
            return Ok(Some(line));
        }
    }
}

/// A stdin line as text: `Ok` if it is UTF-8 (a cut line loses a partial
/// character at its end), `Err(lossy text)` if not.
pub fn stdin_text(line: &StdinLine) -> Result<&str, String> {
    match std::str::from_utf8(&line.bytes) {
        Ok(t) => Ok(t),
        // Cut in the middle of a character: keep the whole ones.
        Err(e) if line.cut && e.error_len().is_none() => {
            Ok(std::str::from_utf8(&line.bytes[..e.valid_up_to()]).unwrap_or_default())
        }
        Err(_) => Err(String::from_utf8_lossy(&line.bytes).into_owned()),
    }
}

fn spawn_stdin_reader() -> mpsc::Receiver<StdinLine> {
    // Bounded: a flood of lines waits in the pipe, not in memory.
    let (tx, rx) = mpsc::sync_channel(64);
    let spawned = std::thread::Builder::new()
        .name("sge-speech-stdin".into())
        .spawn(move || {
            let stdin = std::io::stdin();
            let mut lock = stdin.lock();
            loop {
                match read_bounded_line(&mut lock, STDIN_LINE_MAX) {
                    Ok(Some(l)) => {
                        if tx.send(l).is_err() {
                            return;
                        }
                    }
                    Ok(None) => return,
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

/// Runs `sge-speech` until SIGINT/SIGTERM or `stop`.
///
/// # Errors
/// [`SpeechError`].
pub fn run(args: &SpeechArgs, stop: &Stop) -> Result<SpeechCounters, SpeechError> {
    let (prefix, node) = sge_ipc::open_node("sge-speech", args.prefix.as_deref())?;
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
    // Poll stdin's channel every 20 ms; otherwise wake on the topic or every
    // 100 ms to check `stop`.
    let timeout = Duration::from_millis(if stdin.is_some() || recognized.is_some() {
        20
    } else {
        100
    });
    let mut lines: Vec<(FixedStr<128>, u64)> = Vec::new();
    let mut failed: Option<String> = None;
    let mut step = || {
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
                        service.handle_stdin(&l);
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
                    Ok(Ok(r)) => {
                        service.handle_recognized(&r.text, r.confidence, r.spoken_at_ns);
                    }
                    Ok(Err(e)) => {
                        tracing::error!(error = %e, "speech input failed; stopping");
                        failed = Some(e);
                        stop.request();
                        recognized = None;
                        break;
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
    };
    WaitLoop::new()
        .listener(text.listener())
        .timeout(timeout)
        .run(stop, |_| step())?;
    let counters = service.counters();
    tracing::info!(?counters, "speech stopped");
    match failed {
        Some(e) => Err(SpeechError::AudioFailed(e)),
        None => Ok(counters),
    }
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

/// What the recognizer thread sends: an utterance, or why the audio
/// stopped (a live device that ended or failed, a decode error); the
/// channel closes at the end of a recording.
pub type RecognizerEvent = Result<Recognized, String>;

/// Starts the Sphinx recognizer thread on `args.audio`; its utterances
/// arrive on the returned channel (closed at the end of the audio).
///
/// # Errors
/// [`SpeechError::SphinxNotBuilt`] without the `sphinx` feature; a missing
/// model, a grammar word missing from the dictionary, or an audio source
/// that cannot be opened.
#[cfg(not(feature = "sphinx"))]
pub fn start_recognizer(
    _args: &SpeechArgs,
) -> Result<mpsc::Receiver<RecognizerEvent>, SpeechError> {
    Err(SpeechError::SphinxNotBuilt)
}

/// Starts the Sphinx recognizer thread on `args.audio`; its utterances
/// arrive on the returned channel (closed at the end of a recording; a
/// live microphone that ends, or a decode error, is sent as an `Err`).
/// The microphone must give samples within
/// [`audio::MIC_START_TIMEOUT`], else this fails naming the recorder's
/// error.
///
/// # Errors
/// [`SpeechError::SphinxNotBuilt`] without the `sphinx` feature; a missing
/// model, a grammar word missing from the dictionary, or an audio source
/// that cannot be opened.
#[cfg(feature = "sphinx")]
pub fn start_recognizer(args: &SpeechArgs) -> Result<mpsc::Receiver<RecognizerEvent>, SpeechError> {
    use sge_hal::speech::sphinx::{self, SphinxRecognizer};
    use sge_hal::speech::{Hypothesis, Recognizer};
    let model = sphinx::SphinxModel::locate(args.model.as_deref())?;
    let spec = match &args.box_file {
        Some(p) => BoxSpec::load(p)?,
        None => BoxSpec::paper(),
    };
    let grammar = Grammar::from_box(&spec, &args.robot_name)?;
    // The thresholds not given are the model's own (an adapted model's).
    let own = model.rejection().map_err(SpeechError::SphinxInit)?;
    let options = sphinx::SphinxOptions {
        rejection: args.reject.rejection_over(own),
        ..sphinx::SphinxOptions::default()
    };
    tracing::info!(model = %model.dir().display(), rejection = ?options.rejection, "sphinx model");
    let mut stream = audio::AudioStream::open(&args.audio)?;
    let (tx, rx) = mpsc::channel();
    let (ready_tx, ready_rx) = mpsc::channel::<Result<(), String>>();
    let source = args.audio.clone();
    std::thread::Builder::new()
        .name("sge-speech-sphinx".into())
        .spawn(move || {
            // The decoder is not Send: it lives on this thread.
            let mut recognizer = match SphinxRecognizer::new(&grammar, &model, &options) {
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
            let mut send = |h: Hypothesis| {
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
                let _ = tx.send(Ok(r));
            };
            let live = stream.is_live();
            let failure = loop {
                match stream.next_chunk(&mut chunk) {
                    Ok(true) => {
                        if let Err(e) = recognizer.feed(&chunk, &mut send) {
                            break Some(format!("sphinx decode failed: {e}"));
                        }
                    }
                    Ok(false) if live => {
                        break Some(format!("the microphone ({source:?}) stopped giving audio"))
                    }
                    Ok(false) => break None,
                    Err(e) => break Some(format!("audio read failed: {e}")),
                }
            };
            if let Err(e) = recognizer.finish(&mut send) {
                let _ = tx.send(Err(format!(
                    "sphinx decode failed at the end of the audio: {e}"
                )));
                return;
            }
            let vad = recognizer.vad_counters();
            tracing::info!(?vad, "sphinx audio ended");
            if let Some(e) = failure {
                let _ = tx.send(Err(e));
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
