//! What the teacher says through the page: one thread with its own node and
//! two publishers (iceoryx2 ports stay on the thread that made them).
//!
//! - Sentences go to `sge/speech/text` as `sge::TextLine`, with the event
//!   notify, exactly as the simulated teacher and the tools publish them:
//!   `sge-speech` parses them with the box's grammar, and what it heard
//!   (an act, or "did not parse") comes back on `sge/speech/utterance`.
//! - Pointing is not speech (R9: "pointing at an object → attention"): it
//!   goes to `sge/speech/utterance` as a `Point` act carrying the object,
//!   the way the core hears it from any source.
//! - Push-to-talk audio (16 kHz mono s16le PCM from the browser) is written
//!   to the Unix socket `sge-speech --backend sphinx --audio unix:PATH`
//!   reads, followed by [`TRAILING_SILENCE_MS`] of silence so the
//!   recognizer's endpointer closes the utterance: the recognizer, its
//!   grammar and its rejection are those of the graph's speech service.
//!
//! The publishers are created on the first request (a console started
//! before the graph does not create the services early), with the QoS of
//! `sge_ipc::topic`, and every header carries [`CONSOLE_SOURCE_ID`].

use std::io::Write;
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::sync::mpsc;

use sge_hal::speech::fixed_text;
use sge_ipc::{topic, Publisher};
use sge_types::{FixedStr, ScaffoldAct, ScaffoldKind, TextLine, Utterance};
use tokio::sync::oneshot;

/// The `source_id` in the headers of everything the console publishes.
pub const CONSOLE_SOURCE_ID: u32 = 0xC0;
/// Silence appended to each push-to-talk recording, ms.
pub const TRAILING_SILENCE_MS: u32 = 800;

/// One thing to publish.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Request {
    /// A sentence for `sge/speech/text` (already validated: ≤ 128 bytes).
    Say(String),
    /// A pointing act at an object of the box (already validated).
    Point(String),
}

/// What was published: the topic and the sample's sequence number.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Published {
    /// The topic.
    pub topic: &'static str,
    /// The sample's sequence number.
    pub sequence: u64,
}

type Reply = oneshot::Sender<Result<Published, String>>;

/// The handle of the publisher thread.
#[derive(Debug, Clone)]
pub struct Sayer {
    tx: mpsc::Sender<(Request, Reply)>,
    audio_socket: Option<PathBuf>,
}

impl Sayer {
    /// Publishes `request`; the reply says where, or why not.
    pub async fn publish(&self, request: Request) -> Result<Published, String> {
        let (reply, rx) = oneshot::channel();
        self.tx
            .send((request, reply))
            .map_err(|_| "the publisher thread stopped".to_string())?;
        rx.await
            .map_err(|_| "the publisher thread stopped".to_string())?
    }

    /// The push-to-talk socket, if on.
    pub fn audio_socket(&self) -> Option<&Path> {
        self.audio_socket.as_deref()
    }
}

/// Starts the publisher thread on `prefix`.
///
/// # Errors
/// [`SayError`]: the prefix is unusable or the thread cannot be started.
pub fn spawn(prefix: &str, audio_socket: Option<PathBuf>) -> Result<Sayer, SayError> {
    let prefix = sge_ipc::Prefix::resolve(Some(prefix))?;
    let (tx, rx) = mpsc::channel::<(Request, Reply)>();
    std::thread::Builder::new()
        .name("sge-console-say".into())
        .spawn(move || {
            let mut ports: Option<Ports> = None;
            for (request, reply) in rx {
                let r = match &mut ports {
                    Some(p) => p.publish(&request),
                    None => match Ports::open(&prefix) {
                        Ok(p) => ports.insert(p).publish(&request),
                        Err(e) => Err(e),
                    },
                };
                let _ = reply.send(r);
            }
        })
        .map_err(SayError::Thread)?;
    Ok(Sayer { tx, audio_socket })
}

/// Why the page's publisher could not start.
#[derive(Debug, thiserror::Error)]
pub enum SayError {
    /// The prefix is unusable.
    #[error(transparent)]
    Prefix(#[from] sge_ipc::PrefixError),
    /// Its thread could not be started.
    #[error("cannot start the publisher thread: {0}")]
    Thread(#[source] std::io::Error),
}

struct Ports {
    text: Publisher<TextLine>,
    utterance: Publisher<Utterance>,
    // Declared last: dropped after its ports.
    _node: sge_ipc::IpcNode,
}

impl Ports {
    fn open(prefix: &sge_ipc::Prefix) -> Result<Ports, String> {
        let node = sge_ipc::node("sge-console-say", &prefix.config())
            .map_err(|e| format!("cannot create the console's publisher node: {e}"))?;
        let text = Publisher::create(&node, &topic::SPEECH_TEXT, CONSOLE_SOURCE_ID)
            .map_err(|e| format!("cannot publish on {}: {e}", topic::SPEECH_TEXT.name))?;
        let utterance = Publisher::create(&node, &topic::SPEECH_UTTERANCE, CONSOLE_SOURCE_ID)
            .map_err(|e| format!("cannot publish on {}: {e}", topic::SPEECH_UTTERANCE.name))?;
        Ok(Ports {
            text,
            utterance,
            _node: node,
        })
    }

    fn publish(&mut self, request: &Request) -> Result<Published, String> {
        let now = sge_ipc::now_ns();
        match request {
            Request::Say(sentence) => {
                let (fixed, _) = fixed_text::<128>(sentence);
                self.text
                    .send_copy(TextLine::new(fixed, now), now)
                    .map(|sequence| Published {
                        topic: topic::SPEECH_TEXT.name,
                        sequence,
                    })
                    .map_err(|e| format!("cannot publish the sentence: {e}"))
            }
            Request::Point(object) => {
                let u = point_utterance(object, now)?;
                self.utterance
                    .send_copy(u, now)
                    .map(|sequence| Published {
                        topic: topic::SPEECH_UTTERANCE.name,
                        sequence,
                    })
                    .map_err(|e| format!("cannot publish the pointing act: {e}"))
            }
        }
    }
}

/// The utterance of pointing at `object`: a `Point` act with the object as
/// its `point_target`, the text `(points at OBJECT)` for transcripts.
///
/// # Errors
/// An object name longer than the wire type's 23 bytes.
///
/// # Examples
///
/// ```
/// use sge_console::say::point_utterance;
/// use sge_types::ScaffoldKind;
///
/// let u = point_utterance("lid", 5).unwrap();
/// assert_eq!(u.act.kind(), Ok(ScaffoldKind::Point));
/// assert_eq!(u.act.point_target, "lid");
/// assert_eq!(u.text, "(points at lid)");
/// assert!(point_utterance(&"x".repeat(40), 5).is_err());
/// ```
pub fn point_utterance(object: &str, now_ns: u64) -> Result<Utterance, String> {
    let mut act = ScaffoldAct::new(ScaffoldKind::Point);
    act.point_target = FixedStr::new(object)
        .map_err(|_| format!("the object name {object:?} does not fit the wire type"))?;
    Ok(Utterance {
        spoken_at_ns: now_ns,
        confidence: 1.0,
        act,
        text: fixed_text::<128>(&format!("(points at {object})")).0,
    })
}

/// Writes one push-to-talk recording (16 kHz mono s16le bytes) and
/// [`TRAILING_SILENCE_MS`] of silence to the recognizer's socket. Blocking:
/// call it off the async runtime.
///
/// # Errors
/// The socket is missing, refuses, or breaks, with the path and what to check.
pub fn send_audio(socket: &Path, pcm: &[u8]) -> Result<usize, String> {
    let mut s = UnixStream::connect(socket).map_err(|e| {
        format!(
            "cannot reach the speech recognizer at {}: {e} (is sge-speech running with \
             --backend sphinx --audio unix:{}?)",
            socket.display(),
            socket.display()
        )
    })?;
    let silence =
        vec![0u8; (sge_hal::speech::audio::SAMPLE_RATE * TRAILING_SILENCE_MS / 1000 * 2) as usize];
    s.write_all(pcm)
        .and_then(|_| s.write_all(&silence))
        .and_then(|_| s.flush())
        .map_err(|e| format!("sending audio to {} failed: {e}", socket.display()))?;
    Ok(pcm.len() / 2)
}
