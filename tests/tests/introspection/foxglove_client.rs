//! A minimal Foxglove WebSocket protocol client for the live view's test:
//! it offers the subprotocol `foxglove.sdk.v1` (what the Foxglove SDK's
//! server negotiates; the older name `foxglove.websocket.v1` is refused),
//! reads the advertised channels, subscribes to some by topic and decodes
//! the binary message frames (opcode 0x01, subscription id u32 LE, log time
//! u64 LE, payload).

use std::collections::BTreeMap;
use std::net::TcpStream;
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

/// The subprotocol offered (inline schemas in the advertisements).
pub const SUBPROTOCOL: &str = "foxglove.sdk.v1";

/// The protocol's older subprotocol name, which the SDK's server refuses.
pub const LEGACY_SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// One advertised channel.
#[derive(Debug, Clone)]
pub struct Channel {
    /// The channel id.
    pub id: u64,
    /// Its topic.
    pub topic: String,
    /// Message encoding.
    pub encoding: String,
    /// Schema name.
    pub schema_name: String,
    /// Schema encoding.
    pub schema_encoding: String,
    /// Whether the schema is non-empty.
    pub has_schema: bool,
}

/// One decoded message frame.
#[derive(Debug, Clone)]
pub struct Received {
    /// The log time (ns).
    pub log_time_ns: u64,
    /// The payload.
    pub payload: Vec<u8>,
}

/// What the client saw.
#[derive(Debug, Default)]
pub struct Seen {
    /// The subprotocol the server accepted.
    pub subprotocol: Option<String>,
    /// The server's name (serverInfo).
    pub server_name: Option<String>,
    /// The advertised channels.
    pub channels: Vec<Channel>,
    /// The first message of each subscribed topic.
    pub messages: BTreeMap<String, Received>,
    /// Binary frames that were not a well-formed message of a subscription.
    pub bad_frames: u64,
    /// What went wrong, if anything (the test prints it).
    pub error: Option<String>,
    /// How a handshake offering only [`LEGACY_SUBPROTOCOL`] ended.
    pub legacy_handshake: Option<String>,
}

fn channel(v: &Value) -> Option<Channel> {
    Some(Channel {
        id: v["id"].as_u64()?,
        topic: v["topic"].as_str()?.to_string(),
        encoding: v["encoding"].as_str()?.to_string(),
        schema_name: v["schemaName"].as_str().unwrap_or_default().to_string(),
        schema_encoding: v["schemaEncoding"].as_str().unwrap_or_default().to_string(),
        has_schema: v["schema"].as_str().is_some_and(|s| !s.is_empty()),
    })
}

/// Decodes a binary message frame: `(subscription id, message)`.
pub fn decode_message(b: &[u8]) -> Option<(u32, Received)> {
    if b.len() < 13 || b[0] != 0x01 {
        return None;
    }
    let sub = u32::from_le_bytes(b[1..5].try_into().ok()?);
    let log_time_ns = u64::from_le_bytes(b[5..13].try_into().ok()?);
    Some((
        sub,
        Received {
            log_time_ns,
            payload: b[13..].to_vec(),
        },
    ))
}

/// Connects to `ws://127.0.0.1:{port}`, waits until a channel of every
/// topic of `want` is advertised, subscribes to them and collects the first
/// message of each, all within `timeout`.
pub fn observe(port: u16, want: &[&str], timeout: Duration) -> Seen {
    let mut seen = Seen::default();
    if let Err(e) = run(port, want, timeout, &mut seen) {
        seen.error = Some(e);
    }
    seen.legacy_handshake = Some(match connect(port, LEGACY_SUBPROTOCOL) {
        Ok(_) => "accepted".into(),
        Err(e) => e,
    });
    seen
}

type Response = tungstenite::handshake::client::Response;

fn connect(port: u16, subprotocol: &str) -> Result<(WebSocket<TcpStream>, Response), String> {
    let tcp = TcpStream::connect(("127.0.0.1", port)).map_err(|e| format!("connect: {e}"))?;
    tcp.set_read_timeout(Some(Duration::from_millis(200)))
        .map_err(|e| e.to_string())?;
    let mut req = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .map_err(|e| e.to_string())?;
    req.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        subprotocol.parse().expect("a header value"),
    );
    tungstenite::client(req, tcp).map_err(|e| format!("handshake: {e}"))
}

fn run(port: u16, want: &[&str], timeout: Duration, seen: &mut Seen) -> Result<(), String> {
    let end = Instant::now() + timeout;
    let (mut ws, resp) = connect(port, SUBPROTOCOL)?;
    seen.subprotocol = resp
        .headers()
        .get("Sec-WebSocket-Protocol")
        .and_then(|v| v.to_str().ok())
        .map(str::to_string);
    let mut subs: BTreeMap<u32, String> = BTreeMap::new();
    while Instant::now() < end {
        if subs.is_empty()
            && want
                .iter()
                .all(|t| seen.channels.iter().any(|c| c.topic == *t))
        {
            subscribe(&mut ws, want, seen, &mut subs)?;
        }
        if !subs.is_empty() && subs.values().all(|t| seen.messages.contains_key(t)) {
            return Ok(());
        }
        match ws.read() {
            Ok(Message::Text(t)) => {
                let v: Value = serde_json::from_str(&t).map_err(|e| format!("{e}: {t}"))?;
                match v["op"].as_str() {
                    Some("serverInfo") => {
                        seen.server_name = v["name"].as_str().map(str::to_string);
                    }
                    Some("advertise") => {
                        for c in v["channels"].as_array().into_iter().flatten() {
                            seen.channels
                                .push(channel(c).ok_or_else(|| format!("bad channel {c}"))?);
                        }
                    }
                    _ => {}
                }
            }
            Ok(Message::Binary(b)) => match decode_message(&b) {
                Some((id, m)) if subs.contains_key(&id) => {
                    seen.messages.entry(subs[&id].clone()).or_insert(m);
                }
                _ => seen.bad_frames += 1,
            },
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => return Err(format!("read: {e}")),
        }
    }
    Err(format!(
        "timed out: {} channels advertised, messages of {:?}",
        seen.channels.len(),
        seen.messages.keys().collect::<Vec<_>>()
    ))
}

fn subscribe(
    ws: &mut WebSocket<TcpStream>,
    want: &[&str],
    seen: &Seen,
    subs: &mut BTreeMap<u32, String>,
) -> Result<(), String> {
    let mut list = Vec::new();
    for (i, t) in want.iter().enumerate() {
        let c = seen
            .channels
            .iter()
            .find(|c| c.topic == *t)
            .expect("checked");
        let id = i as u32 + 1;
        subs.insert(id, t.to_string());
        list.push(json!({"id": id, "channelId": c.id}));
    }
    let msg = json!({"op": "subscribe", "subscriptions": list}).to_string();
    ws.send(Message::text(msg))
        .map_err(|e| format!("subscribe: {e}"))
}
