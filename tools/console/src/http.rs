//! The console's HTTP side (axum): the page, its live events, and what the
//! teacher sends. Every input from the browser is checked before anything
//! is published — its content type, size, UTF-8, JSON shape, text length,
//! control characters, object and feedback names — and a refusal is a
//! clear HTTP error (`{"error": …}`) and a counter ([`Counters`],
//! `GET /api/counters`).
//!
//! | route | what |
//! |---|---|
//! | `GET /`, `/console.js`, `/console.css` | the page (embedded) |
//! | `GET /api/box` | objects, grammar sentences, feedback sentences ([`BoxInfo`]) |
//! | `GET /api/state` | the latest state (as the first event of `/api/events`) |
//! | `GET /api/events` | server-sent events: a snapshot, then every change |
//! | `GET /api/counters` | the refusal and publish counters |
//! | `POST /api/say` | `{"text": "Leo, try to press the button"}` → `sge/speech/text` |
//! | `POST /api/feedback` | `{"kind": "positive"}` or `"negative"` → "Good job" / "No" |
//! | `POST /api/point` | `{"object": "lid"}` → a `Point` act on `sge/speech/utterance` |
//! | `POST /api/audio` | 16 kHz mono s16le PCM (`application/octet-stream`) → the recognizer |
//!
//! Before any route, [`crate::access::guard`] checks the request's Host and
//! Origin and the access token (421, 403, 401). The POST routes also ask
//! for `application/json` (or `application/octet-stream`): a browser sends
//! those cross-origin only after a CORS preflight, which this server never
//! grants. A body must arrive within [`Limits::body_timeout`] (408) and fit
//! [`Limits::max_body`] (413). What the graph cannot hear is refused, not
//! lost: 503 `not_connected` ([`crate::presence`]).

use std::convert::Infallible;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use axum::body::{Body, Bytes};
use axum::extract::State;
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use futures_util::StreamExt;
use serde_json::{json, Value};
use tokio::sync::broadcast::error::RecvError;
use tokio::sync::watch;

use super::access::{self, Access};
use super::info::BoxInfo;
use super::live::Shared;
use super::say::{self, Request, SayFailure, Sayer};
use super::serve::{ConnCounters, Limits};

/// The most bytes of a JSON request body.
pub const JSON_BODY_MAX: usize = 4096;
/// The most bytes of one sentence (the wire type's `TextLine` holds 128).
pub const TEXT_MAX: usize = 128;
/// The longest push-to-talk recording, seconds (the recognizer's
/// endpointer bounds an utterance to 15 s).
pub const AUDIO_MAX_SECONDS: usize = 15;
/// The most bytes of one push-to-talk recording (16 kHz, 2 bytes a sample).
pub const AUDIO_BODY_MAX: usize = AUDIO_MAX_SECONDS * 16_000 * 2;

const INDEX_HTML: &str = include_str!("page/index.html");
const CONSOLE_JS: &str = include_str!("page/console.js");
const CONSOLE_CSS: &str = include_str!("page/console.css");

/// Why a request was refused, each with its counter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Not the content type the route asks for (415).
    ContentType,
    /// The body is over the route's limit (413).
    TooLarge,
    /// The body is not UTF-8 (400).
    NotUtf8,
    /// Not a JSON object with the route's string field (400).
    BadJson,
    /// An empty or blank sentence (422).
    EmptyText,
    /// A sentence over [`TEXT_MAX`] bytes (422).
    TextTooLong,
    /// A sentence with control characters (422).
    ControlCharacter,
    /// Not an object of the loaded box (422).
    UnknownObject,
    /// Not `positive` or `negative` (422).
    UnknownFeedback,
    /// Audio of odd length or empty (422).
    BadAudio,
    /// Push-to-talk is off or the recognizer unreachable (503).
    AudioUnavailable,
    /// The Host header is not a name of this console (421).
    Host,
    /// The Origin header is not this console's page (403).
    Origin,
    /// No token: no cookie, no `Authorization: Bearer` (401).
    Unauthorized,
    /// A wrong `?token=` in the URL (401).
    BadToken,
    /// The body did not arrive within the body timeout (408).
    BodyTimeout,
    /// Nothing of the graph reads the topic (503).
    NotConnected,
}

impl Refusal {
    const ALL: [Refusal; 17] = [
        Refusal::ContentType,
        Refusal::TooLarge,
        Refusal::NotUtf8,
        Refusal::BadJson,
        Refusal::EmptyText,
        Refusal::TextTooLong,
        Refusal::ControlCharacter,
        Refusal::UnknownObject,
        Refusal::UnknownFeedback,
        Refusal::BadAudio,
        Refusal::AudioUnavailable,
        Refusal::Host,
        Refusal::Origin,
        Refusal::Unauthorized,
        Refusal::BadToken,
        Refusal::BodyTimeout,
        Refusal::NotConnected,
    ];

    /// The counter's name.
    pub fn name(self) -> &'static str {
        match self {
            Refusal::ContentType => "content_type",
            Refusal::TooLarge => "too_large",
            Refusal::NotUtf8 => "not_utf8",
            Refusal::BadJson => "bad_json",
            Refusal::EmptyText => "empty_text",
            Refusal::TextTooLong => "text_too_long",
            Refusal::ControlCharacter => "control_character",
            Refusal::UnknownObject => "unknown_object",
            Refusal::UnknownFeedback => "unknown_feedback",
            Refusal::BadAudio => "bad_audio",
            Refusal::AudioUnavailable => "audio_unavailable",
            Refusal::Host => "host",
            Refusal::Origin => "origin",
            Refusal::Unauthorized => "unauthorized",
            Refusal::BadToken => "bad_token",
            Refusal::BodyTimeout => "body_timeout",
            Refusal::NotConnected => "not_connected",
        }
    }

    fn status(self) -> StatusCode {
        match self {
            Refusal::ContentType => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            Refusal::TooLarge => StatusCode::PAYLOAD_TOO_LARGE,
            Refusal::NotUtf8 | Refusal::BadJson => StatusCode::BAD_REQUEST,
            Refusal::AudioUnavailable | Refusal::NotConnected => StatusCode::SERVICE_UNAVAILABLE,
            Refusal::Host => StatusCode::MISDIRECTED_REQUEST,
            Refusal::Origin => StatusCode::FORBIDDEN,
            Refusal::Unauthorized | Refusal::BadToken => StatusCode::UNAUTHORIZED,
            Refusal::BodyTimeout => StatusCode::REQUEST_TIMEOUT,
            _ => StatusCode::UNPROCESSABLE_ENTITY,
        }
    }
}

/// The console's counters: refusals by reason, what was published, and
/// publish failures.
#[derive(Debug, Default)]
pub struct Counters {
    refused: [AtomicU64; Refusal::ALL.len()],
    /// Sentences published on `sge/speech/text`.
    pub said: AtomicU64,
    /// Pointing acts published on `sge/speech/utterance`.
    pub pointed: AtomicU64,
    /// Push-to-talk recordings sent to the recognizer.
    pub recordings: AtomicU64,
    /// Publishes (or audio sends) that failed.
    pub publish_errors: AtomicU64,
    /// What happened to connections (the server's limits).
    pub connections: ConnCounters,
}

impl Counters {
    fn refuse(&self, r: Refusal) {
        self.refused[r as usize].fetch_add(1, Ordering::Relaxed);
    }

    /// How many requests were refused for `r`.
    pub fn refused(&self, r: Refusal) -> u64 {
        self.refused[r as usize].load(Ordering::Relaxed)
    }

    /// Every counter as JSON.
    pub fn to_json(&self) -> Value {
        let refused: serde_json::Map<String, Value> = Refusal::ALL
            .iter()
            .map(|r| (r.name().to_string(), json!(self.refused(*r))))
            .collect();
        json!({
            "refused": refused,
            "said": self.said.load(Ordering::Relaxed),
            "pointed": self.pointed.load(Ordering::Relaxed),
            "recordings": self.recordings.load(Ordering::Relaxed),
            "publish_errors": self.publish_errors.load(Ordering::Relaxed),
            "connections": self.connections.to_json(),
        })
    }

    /// Two lines for the exit: what was published and refused, then the
    /// connections.
    pub fn line(&self) -> String {
        let refused: Vec<String> = Refusal::ALL
            .iter()
            .filter(|r| self.refused(**r) > 0)
            .map(|r| format!("{} {}", r.name(), self.refused(*r)))
            .collect();
        format!(
            "said {}, pointed {}, recordings {}, publish errors {}, refused: {}",
            self.said.load(Ordering::Relaxed),
            self.pointed.load(Ordering::Relaxed),
            self.recordings.load(Ordering::Relaxed),
            self.publish_errors.load(Ordering::Relaxed),
            if refused.is_empty() {
                "none".to_string()
            } else {
                refused.join(", ")
            },
        ) + "\nsge console: "
            + &self.connections.line()
    }
}

/// A refused request: status, reason, and a sentence for the teacher.
#[derive(Debug)]
pub struct Refused(pub Refusal, pub String);

impl IntoResponse for Refused {
    fn into_response(self) -> Response {
        let body = Json(json!({"error": self.1, "reason": self.0.name()}));
        (self.0.status(), body).into_response()
    }
}

/// The console's HTTP application.
#[derive(Debug, Clone)]
pub struct App {
    info: Arc<BoxInfo>,
    shared: Arc<Shared>,
    sayer: Sayer,
    access: Arc<Access>,
    limits: Limits,
    shutdown: Arc<watch::Sender<bool>>,
    /// The counters (shared with the exit line).
    pub counters: Arc<Counters>,
}

impl App {
    /// The application over `info`, the observer's `shared` state and the
    /// publisher thread `sayer`, behind `access`, with the default
    /// [`Limits`].
    pub fn new(info: BoxInfo, shared: Arc<Shared>, sayer: Sayer, access: Access) -> App {
        App {
            info: Arc::new(info),
            shared,
            sayer,
            access: Arc::new(access),
            limits: Limits::default(),
            shutdown: Arc::new(watch::channel(false).0),
            counters: Arc::new(Counters::default()),
        }
    }

    /// With other limits.
    pub fn with_limits(mut self, limits: Limits) -> App {
        self.limits = limits;
        self
    }

    /// The limits.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The access rules.
    pub fn access(&self) -> &Access {
        &self.access
    }

    /// Stops the server ([`crate::serve::serve`]) and ends the event streams.
    pub fn shutdown(&self) {
        self.shutdown.send_replace(true);
    }

    /// A receiver that turns `true` on [`App::shutdown`].
    pub fn shutdown_signal(&self) -> watch::Receiver<bool> {
        self.shutdown.subscribe()
    }

    /// The routes.
    pub fn router(&self) -> Router {
        Router::new()
            .route(
                "/",
                get(|| async { static_file(INDEX_HTML, "text/html; charset=utf-8") }),
            )
            .route(
                "/console.js",
                get(|| async { static_file(CONSOLE_JS, "text/javascript; charset=utf-8") }),
            )
            .route(
                "/console.css",
                get(|| async { static_file(CONSOLE_CSS, "text/css; charset=utf-8") }),
            )
            .route("/api/box", get(box_info))
            .route("/api/state", get(state))
            .route("/api/counters", get(counters))
            .route("/api/events", get(events))
            .route("/api/say", post(say_text))
            .route("/api/feedback", post(feedback))
            .route("/api/point", post(point))
            .route("/api/audio", post(audio))
            .layer(axum::middleware::from_fn_with_state(
                self.clone(),
                access::guard,
            ))
            .with_state(self.clone())
    }

    /// Counts a refusal and makes its answer.
    pub(crate) fn refuse(&self, r: Refusal, why: impl Into<String>) -> Refused {
        self.counters.refuse(r);
        Refused(r, why.into())
    }

    /// The body of a POST as bytes, checked for its content type, its size
    /// (`max`, and at most [`Limits::max_body`]) and its time.
    async fn body(
        &self,
        headers: &HeaderMap,
        body: Body,
        content_type: &str,
        max: usize,
    ) -> Result<Bytes, Refused> {
        let ct = headers
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .unwrap_or_default();
        let essence = ct.split(';').next().unwrap_or_default().trim();
        if !essence.eq_ignore_ascii_case(content_type) {
            return Err(self.refuse(
                Refusal::ContentType,
                format!("send {content_type}, not {ct:?}"),
            ));
        }
        let max = max.min(self.limits.max_body);
        let timeout = self.limits.body_timeout;
        match tokio::time::timeout(timeout, axum::body::to_bytes(body, max)).await {
            Ok(Ok(bytes)) => Ok(bytes),
            Ok(Err(_)) => {
                Err(self.refuse(Refusal::TooLarge, format!("the body is over {max} bytes")))
            }
            Err(_) => Err(self.refuse(
                Refusal::BodyTimeout,
                format!("the body did not arrive within {} s", timeout.as_secs_f64()),
            )),
        }
    }

    /// A JSON body's string field `field`.
    async fn json_field(
        &self,
        headers: &HeaderMap,
        body: Body,
        field: &str,
    ) -> Result<String, Refused> {
        let bytes = self
            .body(headers, body, "application/json", JSON_BODY_MAX)
            .await?;
        let text = std::str::from_utf8(&bytes)
            .map_err(|e| self.refuse(Refusal::NotUtf8, format!("the body is not UTF-8: {e}")))?;
        let v: Value = serde_json::from_str(text)
            .map_err(|e| self.refuse(Refusal::BadJson, format!("the body is not JSON: {e}")))?;
        match v.get(field).and_then(Value::as_str) {
            Some(s) => Ok(s.to_string()),
            None => Err(self.refuse(
                Refusal::BadJson,
                format!("the body needs a string field {field:?}"),
            )),
        }
    }

    async fn publish(&self, request: Request) -> Response {
        let pointing = matches!(request, Request::Point(_));
        match self.sayer.publish(request).await {
            Ok(p) => {
                if pointing {
                    self.counters.pointed.fetch_add(1, Ordering::Relaxed);
                } else {
                    self.counters.said.fetch_add(1, Ordering::Relaxed);
                }
                Json(json!({"topic": p.topic, "sequence": p.sequence})).into_response()
            }
            Err(SayFailure::NotConnected(why)) => self
                .refuse(
                    Refusal::NotConnected,
                    format!("not connected, nothing was sent: {why}"),
                )
                .into_response(),
            Err(SayFailure::Publish(e)) => {
                self.counters.publish_errors.fetch_add(1, Ordering::Relaxed);
                (StatusCode::SERVICE_UNAVAILABLE, Json(json!({"error": e}))).into_response()
            }
        }
    }
}

fn static_file(body: &'static str, content_type: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

async fn box_info(State(app): State<App>) -> Json<BoxInfo> {
    Json((*app.info).clone())
}

async fn state(State(app): State<App>) -> Json<Value> {
    Json(app.shared.snapshot())
}

async fn counters(State(app): State<App>) -> Json<Value> {
    Json(app.counters.to_json())
}

async fn events(State(app): State<App>) -> impl IntoResponse {
    let mut stop = app.shutdown_signal();
    let keep_alive = app.limits.keep_alive_interval();
    let rx = app.shared.subscribe();
    let first = Arc::<str>::from(app.shared.snapshot().to_string());
    let stream = futures_util::stream::unfold(
        (Some(first), rx, app.shared),
        |(pending, mut rx, shared)| async move {
            if let Some(e) = pending {
                return Some((
                    Ok::<_, Infallible>(Event::default().data(&*e)),
                    (None, rx, shared),
                ));
            }
            match rx.recv().await {
                Ok(e) => Some((Ok(Event::default().data(&*e)), (None, rx, shared))),
                // Fell behind: start over from the current state.
                Err(RecvError::Lagged(_)) => {
                    let snap = shared.snapshot().to_string();
                    Some((Ok(Event::default().data(snap)), (None, rx, shared)))
                }
                Err(RecvError::Closed) => None,
            }
        },
    );
    // Ends at shutdown, so the server's graceful stop does not wait on it.
    let stream = stream.take_until(async move {
        let _ = stop.wait_for(|s| *s).await;
    });
    Sse::new(stream).keep_alive(KeepAlive::new().interval(keep_alive))
}

/// Checks a sentence: not blank, at most [`TEXT_MAX`] bytes, no control
/// characters. Any words are allowed: what does not parse reaches the robot
/// as "did not parse", as from a microphone (R9.1).
pub fn check_sentence(text: &str) -> Result<&str, (Refusal, String)> {
    let t = text.trim();
    if t.is_empty() {
        return Err((
            Refusal::EmptyText,
            "say something: the sentence is empty".into(),
        ));
    }
    if t.len() > TEXT_MAX {
        return Err((
            Refusal::TextTooLong,
            format!("the sentence is {} bytes; at most {TEXT_MAX}", t.len()),
        ));
    }
    if t.chars().any(char::is_control) {
        return Err((
            Refusal::ControlCharacter,
            "the sentence has control characters (a line break, a tab?)".into(),
        ));
    }
    Ok(t)
}

async fn say_text(State(app): State<App>, headers: HeaderMap, body: Body) -> Response {
    let text = match app.json_field(&headers, body, "text").await {
        Ok(t) => t,
        Err(r) => return r.into_response(),
    };
    match check_sentence(&text) {
        Ok(t) => app.publish(Request::Say(t.to_string())).await,
        Err((r, why)) => app.refuse(r, why).into_response(),
    }
}

async fn feedback(State(app): State<App>, headers: HeaderMap, body: Body) -> Response {
    let kind = match app.json_field(&headers, body, "kind").await {
        Ok(k) => k,
        Err(r) => return r.into_response(),
    };
    match app.info.feedback_sentence(&kind) {
        Some(s) => app.publish(Request::Say(s.to_string())).await,
        None => app
            .refuse(
                Refusal::UnknownFeedback,
                format!("feedback is \"positive\" or \"negative\", not {kind:?}"),
            )
            .into_response(),
    }
}

async fn point(State(app): State<App>, headers: HeaderMap, body: Body) -> Response {
    let object = match app.json_field(&headers, body, "object").await {
        Ok(o) => o,
        Err(r) => return r.into_response(),
    };
    if !app.info.is_object(&object) {
        let known: Vec<&str> = app.info.objects.iter().map(|o| o.name.as_str()).collect();
        let shown: String = object.chars().take(40).collect();
        return app
            .refuse(
                Refusal::UnknownObject,
                format!(
                    "{shown:?} is not an object of the box {}; the objects are {}",
                    app.info.name,
                    known.join(", ")
                ),
            )
            .into_response();
    }
    app.publish(Request::Point(object)).await
}

async fn audio(State(app): State<App>, headers: HeaderMap, body: Body) -> Response {
    let Some(socket) = app.sayer.audio_socket().map(|p| p.to_path_buf()) else {
        return app
            .refuse(
                Refusal::AudioUnavailable,
                "push-to-talk is off: start sge console with --audio-socket PATH and \
                 sge-speech with --backend sphinx --audio unix:PATH (docs/console.md)",
            )
            .into_response();
    };
    let pcm = match app
        .body(&headers, body, "application/octet-stream", AUDIO_BODY_MAX)
        .await
    {
        Ok(b) => b,
        Err(r) => return r.into_response(),
    };
    if pcm.is_empty() || pcm.len() % 2 == 1 {
        return app
            .refuse(
                Refusal::BadAudio,
                format!(
                    "audio is 16 kHz mono 16-bit PCM: an even, non-zero number of bytes, got {}",
                    pcm.len()
                ),
            )
            .into_response();
    }
    let sent = tokio::task::spawn_blocking(move || say::send_audio(&socket, &pcm)).await;
    match sent {
        Ok(Ok(samples)) => {
            app.counters.recordings.fetch_add(1, Ordering::Relaxed);
            Json(json!({"samples": samples})).into_response()
        }
        Ok(Err(e)) => app.refuse(Refusal::AudioUnavailable, e).into_response(),
        Err(e) => {
            app.counters.publish_errors.fetch_add(1, Ordering::Relaxed);
            (
                StatusCode::INTERNAL_SERVER_ERROR,
                Json(json!({"error": format!("the audio task failed: {e}")})),
            )
                .into_response()
        }
    }
}

#[cfg(test)]
pub(crate) mod tests;
