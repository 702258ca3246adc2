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
//! Nothing is published to nobody: before each request, and every
//! [`PROBE_PERIOD`] for the page, the thread asks whether the graph reads
//! the two topics ([`presence::probe`]). While it does not, a request for
//! that topic is refused with [`SayFailure::NotConnected`] (503 `not_connected`), the page
//! shows "not connected" ([`Shared::set_graph`]), and stderr says so once
//! per change.
//!
//! The publishers are created on the first request the graph can hear (a
//! console started before the graph does not create the services early),
//! with the QoS of `sge_ipc::topic`, and every header carries
//! [`CONSOLE_SOURCE_ID`].

use std::io::Write;
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Arc;
use std::thread::JoinHandle;

use sge_hal::speech::fixed_text;
use sge_ipc::{topic, Publisher};
use sge_types::{FixedStr, ScaffoldAct, ScaffoldKind, TextLine, Utterance};
use tokio::sync::oneshot;

use crate::live::Shared;
use crate::presence::{self, Listeners, PROBE_PERIOD};

/// The name of the publisher thread's node.
pub const SAY_NODE: &str = "sge-console-say";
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

/// Why a request was not published.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SayFailure {
    /// Nothing of the graph reads the topic: the teacher would not be heard.
    #[error("not connected: {0}")]
    NotConnected(String),
    /// The publisher could not be made, or the publish failed.
    #[error("{0}")]
    Publish(String),
}

type Reply = oneshot::Sender<Result<Published, SayFailure>>;

/// The handle of the publisher thread.
#[derive(Debug, Clone)]
pub struct Sayer {
    tx: mpsc::Sender<(Request, Reply)>,
    audio_socket: Option<PathBuf>,
}

impl Sayer {
    /// Publishes `request`; the reply says where, or why not.
    pub async fn publish(&self, request: Request) -> Result<Published, SayFailure> {
        let stopped = || SayFailure::Publish("the publisher thread stopped".to_string());
        let (reply, rx) = oneshot::channel();
        self.tx.send((request, reply)).map_err(|_| stopped())?;
        rx.await.map_err(|_| stopped())?
    }

    /// The push-to-talk socket, if on.
    pub fn audio_socket(&self) -> Option<&Path> {
        self.audio_socket.as_deref()
    }
}

/// Starts the publisher thread on `prefix`; it tells `shared` whether the
/// graph is there. The thread ends (its node removed) within
/// [`PROBE_PERIOD`] of the last [`Sayer`] clone being dropped: join it.
///
/// # Errors
/// [`SayError`]: the prefix is unusable or the thread cannot be started.
pub fn spawn(
    prefix: &str,
    audio_socket: Option<PathBuf>,
    shared: Arc<Shared>,
) -> Result<(Sayer, JoinHandle<()>), SayError> {
    let prefix = sge_ipc::Prefix::resolve(Some(prefix))?;
    let (tx, rx) = mpsc::channel::<(Request, Reply)>();
    let thread = std::thread::Builder::new()
        .name("sge-console-say".into())
        .spawn(move || publisher_thread(&prefix, &rx, &shared))
        .map_err(SayError::Thread)?;
    Ok((Sayer { tx, audio_socket }, thread))
}

/// The publisher thread: requests as they come, and a probe of the graph
/// every [`PROBE_PERIOD`]; ends when every [`Sayer`] is gone.
fn publisher_thread(
    prefix: &sge_ipc::Prefix,
    rx: &mpsc::Receiver<(Request, Reply)>,
    shared: &Shared,
) {
    let node = sge_ipc::node(SAY_NODE, &prefix.config())
        .map_err(|e| format!("cannot create the console's publisher node: {e}"));
    // Declared after the node: dropped before it.
    let mut ports: Option<Ports> = None;
    let probe = || -> Listeners {
        let l = match &node {
            Ok(n) => presence::probe(n, prefix.as_str()),
            Err(e) => Listeners {
                text: 0,
                utterance: 0,
                why: e.clone(),
                why_not_pointing: e.clone(),
            },
        };
        if shared.set_graph(l.connected(), &l.why) {
            if l.connected() {
                eprintln!("sge console: connected: the graph on prefix {prefix} hears the page");
            } else {
                eprintln!(
                    "sge console: not connected: {}; the page says so and what the teacher \
                     sends is refused (503) until the graph is there",
                    l.why
                );
            }
        }
        l
    };
    probe();
    loop {
        let (request, reply) = match rx.recv_timeout(PROBE_PERIOD) {
            Ok(r) => r,
            Err(RecvTimeoutError::Timeout) => {
                probe();
                continue;
            }
            Err(RecvTimeoutError::Disconnected) => break,
        };
        let heard = probe();
        let (listeners, why) = match request {
            Request::Say(_) => (heard.text, heard.why),
            Request::Point(_) => (heard.utterance, heard.why_not_pointing),
        };
        let r = match (&node, listeners) {
            (_, 0) => Err(SayFailure::NotConnected(why)),
            (Err(e), _) => Err(SayFailure::Publish(e.clone())),
            (Ok(n), _) => match &mut ports {
                Some(p) => p.publish(&request),
                None => Ports::open(n).and_then(|p| ports.insert(p).publish(&request)),
            }
            .map_err(SayFailure::Publish),
        };
        let _ = reply.send(r);
    }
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
}

impl Ports {
    fn open(node: &sge_ipc::IpcNode) -> Result<Ports, String> {
        let text = Publisher::create(node, &topic::SPEECH_TEXT, CONSOLE_SOURCE_ID)
            .map_err(|e| format!("cannot publish on {}: {e}", topic::SPEECH_TEXT.name))?;
        let utterance = Publisher::create(node, &topic::SPEECH_UTTERANCE, CONSOLE_SOURCE_ID)
            .map_err(|e| format!("cannot publish on {}: {e}", topic::SPEECH_UTTERANCE.name))?;
        Ok(Ports { text, utterance })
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
