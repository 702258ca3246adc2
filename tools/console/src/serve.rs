//! The console's HTTP/1 server: its own accept loop on hyper, so that no
//! client can hold the page hostage ([`Limits`], docs/console.md).
//!
//! - **A connection cap** ([`Limits::max_connections`], below the process's
//!   file limit). When every slot is taken, the oldest connection that has
//!   no request in flight (idle, or still sending its request head) is
//!   closed to make room; when every slot has a request in flight, the new
//!   connection is closed at once. Both are counted ([`ConnCounters`]). So
//!   thousands of idle connections cost at most the cap in descriptors, and
//!   a fresh request still gets a slot.
//! - **A header timeout** ([`Limits::header_timeout`]): the request head
//!   must be complete this long after the connection opens or after the
//!   previous response (hyper's header read timer), so half a header
//!   (slowloris) is closed, and an idle keep-alive connection too.
//! - **An idle timeout** ([`Limits::idle_timeout`]): a connection on which
//!   no byte moves either way for this long is closed (a client that stops
//!   reading its answer; event streams send a keep-alive comment well
//!   within it).
//! - **A body timeout and size** ([`Limits::body_timeout`],
//!   [`Limits::max_body`]): enforced where a route reads its body
//!   ([`crate::http`]).
//! - **A bounded shutdown**: on [`crate::http::App::shutdown`] the loop stops
//!   accepting, the event streams end, every connection is asked to close,
//!   and whatever is still open after [`SHUTDOWN_GRACE`] is dropped.
//! - **TLS** when given an acceptor ([`crate::tls`]); its handshake is
//!   bounded by the header timeout.
//!
//! # Examples
//!
//! ```
//! use sge_console::serve::Limits;
//! let l = Limits::default();
//! assert!(l.header_timeout < l.idle_timeout);
//! assert!(l.max_connections < 1024); // below the usual file limit
//! ```

use std::collections::BTreeMap;
use std::pin::Pin;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::{Duration, Instant};

use axum::body::Bytes;
use hyper::body::Incoming;
use hyper_util::rt::{TokioIo, TokioTimer};
use serde_json::{json, Value};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{watch, Notify};
use tokio::task::JoinSet;
use tower::ServiceExt;

use crate::http::App;

/// Default of [`Limits::header_timeout`].
pub const DEFAULT_HEADER_TIMEOUT: Duration = Duration::from_secs(10);
/// Default of [`Limits::body_timeout`].
pub const DEFAULT_BODY_TIMEOUT: Duration = Duration::from_secs(10);
/// Default of [`Limits::idle_timeout`].
pub const DEFAULT_IDLE_TIMEOUT: Duration = Duration::from_secs(60);
/// Default of [`Limits::max_connections`].
pub const DEFAULT_MAX_CONNECTIONS: usize = 256;
/// How long connections get to close at shutdown before they are dropped.
pub const SHUTDOWN_GRACE: Duration = Duration::from_millis(500);
/// The most bytes hyper buffers of one connection (the request head and
/// body reads).
pub const MAX_BUF: usize = 64 * 1024;
/// How much earlier than a timeout's end a silent close still counts as it.
const TIMER_SLACK: Duration = Duration::from_millis(50);
/// The most header fields in a request.
pub const MAX_HEADERS: usize = 64;

/// The server's limits (every one an option of `sge console`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// A request head must be complete this long after the connection
    /// opened or the previous response went out (`--header-timeout`).
    pub header_timeout: Duration,
    /// A request body must be complete this long after its head
    /// (`--body-timeout`).
    pub body_timeout: Duration,
    /// A connection on which nothing moves for this long is closed
    /// (`--idle-timeout`).
    pub idle_timeout: Duration,
    /// The most open connections (`--max-connections`).
    pub max_connections: usize,
    /// The largest request body, bytes (`--max-body`); JSON bodies are
    /// also held to [`crate::http::JSON_BODY_MAX`].
    pub max_body: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            header_timeout: DEFAULT_HEADER_TIMEOUT,
            body_timeout: DEFAULT_BODY_TIMEOUT,
            idle_timeout: DEFAULT_IDLE_TIMEOUT,
            max_connections: DEFAULT_MAX_CONNECTIONS,
            max_body: crate::http::AUDIO_BODY_MAX,
        }
    }
}

impl Limits {
    /// How often an event stream sends a keep-alive comment: 10 s, or half
    /// the idle timeout if that is shorter.
    pub fn keep_alive_interval(&self) -> Duration {
        Duration::from_secs(10).min(self.idle_timeout / 2)
    }
}

/// What happened to connections.
#[derive(Debug, Default)]
pub struct ConnCounters {
    /// Connections accepted (given a slot).
    pub accepted: AtomicU64,
    /// Connections closed at once: every slot had a request in flight.
    pub refused_full: AtomicU64,
    /// Idle connections closed to make room for a new one.
    pub evicted: AtomicU64,
    /// Connections closed because their request head was not complete in time.
    pub header_timeouts: AtomicU64,
    /// Connections closed because nothing moved on them.
    pub idle_timeouts: AtomicU64,
    /// TLS handshakes that failed or timed out.
    pub tls_failures: AtomicU64,
    /// Errors of `accept` (the file limit, …).
    pub accept_errors: AtomicU64,
    /// Connections still open after the shutdown grace, dropped.
    pub dropped_at_shutdown: AtomicU64,
}

fn bump(c: &AtomicU64) {
    c.fetch_add(1, Ordering::Relaxed);
}

impl ConnCounters {
    fn fields(&self) -> [(&'static str, u64); 8] {
        let g = |c: &AtomicU64| c.load(Ordering::Relaxed);
        [
            ("accepted", g(&self.accepted)),
            ("refused_full", g(&self.refused_full)),
            ("evicted", g(&self.evicted)),
            ("header_timeouts", g(&self.header_timeouts)),
            ("idle_timeouts", g(&self.idle_timeouts)),
            ("tls_failures", g(&self.tls_failures)),
            ("accept_errors", g(&self.accept_errors)),
            ("dropped_at_shutdown", g(&self.dropped_at_shutdown)),
        ]
    }

    /// Every counter as JSON.
    pub fn to_json(&self) -> Value {
        let m: serde_json::Map<String, Value> = self
            .fields()
            .iter()
            .map(|(k, v)| (k.to_string(), json!(v)))
            .collect();
        Value::Object(m)
    }

    /// One line for the exit: `connections: accepted 12, evicted 3, …`
    /// (zero counters left out after `accepted`).
    pub fn line(&self) -> String {
        let parts: Vec<String> = self
            .fields()
            .iter()
            .enumerate()
            .filter(|(i, (_, v))| *i == 0 || *v > 0)
            .map(|(_, (k, v))| format!("{} {v}", k.replace('_', " ")))
            .collect();
        format!("connections: {}", parts.join(", "))
    }
}

/// One connection's slot state: its requests in flight, and the signal
/// that it is evicted.
#[derive(Debug, Default)]
struct SlotState {
    in_flight: AtomicUsize,
    evict: Notify,
}

/// The open connections, oldest first.
#[derive(Debug)]
struct Slots {
    max: usize,
    next: AtomicU64,
    open: Mutex<BTreeMap<u64, Arc<SlotState>>>,
}

/// A connection's place in [`Slots`]; freed when dropped.
struct Slot {
    id: u64,
    state: Arc<SlotState>,
    slots: Arc<Slots>,
}

impl Drop for Slot {
    fn drop(&mut self) {
        self.slots.lock().remove(&self.id);
    }
}

impl Slots {
    fn new(max: usize) -> Arc<Slots> {
        Arc::new(Slots {
            max: max.max(1),
            next: AtomicU64::new(0),
            open: Mutex::new(BTreeMap::new()),
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, BTreeMap<u64, Arc<SlotState>>> {
        // Every update is one insert or remove: a panic elsewhere leaves
        // the map consistent.
        self.open.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A slot for a new connection, evicting the oldest connection with no
    /// request in flight when full; `None` when every slot is busy.
    fn admit(self: &Arc<Self>, counters: &ConnCounters) -> Option<Slot> {
        let mut open = self.lock();
        if open.len() >= self.max {
            let victim = open
                .iter()
                .find(|(_, s)| s.in_flight.load(Ordering::Acquire) == 0)
                .map(|(id, _)| *id)?;
            if let Some(s) = open.remove(&victim) {
                s.evict.notify_one();
                bump(&counters.evicted);
            }
        }
        let id = self.next.fetch_add(1, Ordering::Relaxed);
        let state = Arc::new(SlotState::default());
        open.insert(id, Arc::clone(&state));
        Some(Slot {
            id,
            state,
            slots: Arc::clone(self),
        })
    }
}

/// Marks a request in flight on its connection until dropped (with the
/// response body, when hyper has written it all).
struct InFlight(Arc<SlotState>);

impl InFlight {
    fn start(state: &Arc<SlotState>) -> InFlight {
        state.in_flight.fetch_add(1, Ordering::AcqRel);
        InFlight(Arc::clone(state))
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        self.0.in_flight.fetch_sub(1, Ordering::AcqRel);
    }
}

/// A response body that keeps its request in flight while it is sent.
struct Tracked {
    body: axum::body::Body,
    _in_flight: InFlight,
}

impl http_body::Body for Tracked {
    type Data = Bytes;
    type Error = axum::Error;

    fn poll_frame(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<http_body::Frame<Bytes>, axum::Error>>> {
        Pin::new(&mut self.body).poll_frame(cx)
    }

    fn is_end_stream(&self) -> bool {
        self.body.is_end_stream()
    }

    fn size_hint(&self) -> http_body::SizeHint {
        self.body.size_hint()
    }
}

/// When a byte last moved on a connection, either way.
#[derive(Debug, Clone)]
struct Activity {
    epoch: Instant,
    last_ms: Arc<AtomicU64>,
}

impl Activity {
    fn new() -> Activity {
        Activity {
            epoch: Instant::now(),
            last_ms: Arc::new(AtomicU64::new(0)),
        }
    }

    fn touch(&self) {
        let ms = u64::try_from(self.epoch.elapsed().as_millis()).unwrap_or(u64::MAX);
        self.last_ms.store(ms, Ordering::Relaxed);
    }

    fn idle_for(&self) -> Duration {
        let last = Duration::from_millis(self.last_ms.load(Ordering::Relaxed));
        self.epoch.elapsed().saturating_sub(last)
    }
}

/// A stream that records its [`Activity`].
struct Watched<S> {
    inner: S,
    activity: Activity,
}

impl<S: AsyncRead + Unpin> AsyncRead for Watched<S> {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<std::io::Result<()>> {
        let before = buf.filled().len();
        let r = Pin::new(&mut self.inner).poll_read(cx, buf);
        if matches!(r, Poll::Ready(Ok(()))) && buf.filled().len() > before {
            self.activity.touch();
        }
        r
    }
}

impl<S: AsyncWrite + Unpin> AsyncWrite for Watched<S> {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<std::io::Result<usize>> {
        let r = Pin::new(&mut self.inner).poll_write(cx, buf);
        if matches!(r, Poll::Ready(Ok(n)) if n > 0) {
            self.activity.touch();
        }
        r
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[std::io::IoSlice<'_>],
    ) -> Poll<std::io::Result<usize>> {
        let r = Pin::new(&mut self.inner).poll_write_vectored(cx, bufs);
        if matches!(r, Poll::Ready(Ok(n)) if n > 0) {
            self.activity.touch();
        }
        r
    }

    fn is_write_vectored(&self) -> bool {
        self.inner.is_write_vectored()
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.inner).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }
}

/// Resolves once `rx` says stop (or its sender is gone).
async fn stopped(rx: &mut watch::Receiver<bool>) {
    let _ = rx.wait_for(|s| *s).await;
}

/// What every connection task shares.
struct Ctx {
    app: App,
    router: axum::Router,
    tls: Option<tokio_rustls::TlsAcceptor>,
}

impl Ctx {
    fn limits(&self) -> &Limits {
        self.app.limits()
    }

    fn counters(&self) -> &ConnCounters {
        &self.app.counters.connections
    }
}

/// Serves `app` on `listener` (over TLS with `tls`) until
/// [`App::shutdown`]; returns when every connection is closed, or dropped
/// after [`SHUTDOWN_GRACE`].
pub async fn serve(listener: TcpListener, app: App, tls: Option<tokio_rustls::TlsAcceptor>) {
    let mut shutdown = app.shutdown_signal();
    let ctx = Arc::new(Ctx {
        router: app.router(),
        app,
        tls,
    });
    let slots = Slots::new(ctx.limits().max_connections);
    let mut tasks = JoinSet::new();
    let mut accept_error_said = false;
    loop {
        let accepted = tokio::select! {
            r = listener.accept() => r,
            () = stopped(&mut shutdown) => break,
        };
        while tasks.try_join_next().is_some() {}
        match accepted {
            Ok((stream, _peer)) => match slots.admit(ctx.counters()) {
                Some(slot) => {
                    bump(&ctx.counters().accepted);
                    tasks.spawn(connection(stream, Arc::clone(&ctx), slot, shutdown.clone()));
                }
                // Closed at once: every slot has a request in flight.
                None => bump(&ctx.counters().refused_full),
            },
            Err(e) => {
                bump(&ctx.counters().accept_errors);
                if !accept_error_said {
                    eprintln!("sge console: accept failed: {e} (counted; said once)");
                    accept_error_said = true;
                }
                // Out of descriptors: let connections close before trying again.
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
        }
    }
    drop(listener);
    let closed = tokio::time::timeout(SHUTDOWN_GRACE, async {
        while tasks.join_next().await.is_some() {}
    })
    .await;
    if closed.is_err() {
        let left = u64::try_from(tasks.len()).unwrap_or(u64::MAX);
        ctx.counters()
            .dropped_at_shutdown
            .fetch_add(left, Ordering::Relaxed);
        tasks.abort_all();
    }
}

/// One connection: TLS if on, then HTTP/1 until it closes, times out, is
/// evicted, or the server stops.
async fn connection(
    stream: TcpStream,
    ctx: Arc<Ctx>,
    slot: Slot,
    mut shutdown: watch::Receiver<bool>,
) {
    let _ = stream.set_nodelay(true);
    let activity = Activity::new();
    let watched = Watched {
        inner: stream,
        activity: activity.clone(),
    };
    let Some(acceptor) = ctx.tls.clone() else {
        return http1(watched, &ctx, &slot, &activity, shutdown).await;
    };
    let handshake = tokio::time::timeout(ctx.limits().header_timeout, acceptor.accept(watched));
    let tls = tokio::select! {
        r = handshake => r,
        () = slot.state.evict.notified() => return,
        () = stopped(&mut shutdown) => return,
    };
    match tls {
        Ok(Ok(s)) => http1(s, &ctx, &slot, &activity, shutdown).await,
        Ok(Err(_)) | Err(_) => bump(&ctx.counters().tls_failures),
    }
}

/// HTTP/1 on `io` with the limits of `ctx`.
async fn http1<I>(
    io: I,
    ctx: &Ctx,
    slot: &Slot,
    activity: &Activity,
    mut shutdown: watch::Receiver<bool>,
) where
    I: AsyncRead + AsyncWrite + Unpin + Send + 'static,
{
    let router = ctx.router.clone();
    let state = Arc::clone(&slot.state);
    let service = hyper::service::service_fn(move |req: hyper::Request<Incoming>| {
        let router = router.clone();
        let in_flight = InFlight::start(&state);
        async move {
            let response = router.oneshot(req.map(axum::body::Body::new)).await?;
            Ok::<_, std::convert::Infallible>(response.map(|body| Tracked {
                body,
                _in_flight: in_flight,
            }))
        }
    });
    let limits = *ctx.limits();
    let mut builder = hyper::server::conn::http1::Builder::new();
    builder
        .timer(TokioTimer::new())
        .header_read_timeout(limits.header_timeout)
        .keep_alive(true)
        .max_buf_size(MAX_BUF)
        .max_headers(MAX_HEADERS);
    let conn = builder.serve_connection(TokioIo::new(io), service);
    tokio::pin!(conn);
    let mut tick = tokio::time::interval((limits.idle_timeout / 4).max(Duration::from_millis(10)));
    let mut draining = false;
    loop {
        tokio::select! {
            r = conn.as_mut() => {
                // hyper ends an idle keep-alive connection whose next head
                // is late without an error: tell it by the silence.
                let late = match r {
                    Err(e) => e.is_timeout(),
                    Ok(()) => !draining && activity.idle_for() + TIMER_SLACK >= limits.header_timeout,
                };
                if late {
                    bump(&ctx.counters().header_timeouts);
                }
                return;
            }
            () = slot.state.evict.notified() => return,
            () = stopped(&mut shutdown), if !draining => {
                conn.as_mut().graceful_shutdown();
                draining = true;
            }
            _ = tick.tick() => {
                if activity.idle_for() >= limits.idle_timeout {
                    bump(&ctx.counters().idle_timeouts);
                    return;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
