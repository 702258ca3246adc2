//! `sge echo TOPIC [--count N] [--json]`: print every sample of a topic,
//! decoded with the `sge-types` registry (not hex).
//!
//! A text line per sample: sequence, source, the age of the sample
//! (receive − publish time) and the payload's [`Wire::line`](crate::decode::Wire::line);
//! `--json` prints one JSON object per line (`topic`, `header`, `payload`,
//! and `problems` when the sample carries bad values). Camera frames show
//! their header and size, never the pixels. A sample with bad values (an
//! unknown enum byte, a count over capacity, bad UTF-8) is printed with its
//! problems and counted; the count is on stderr at the end.
//!
//! # Examples
//!
//! ```
//! use sge_observe::echo::format_sample;
//! use sge_observe::{decode::Wire, RawSample};
//! use sge_types::{services, Heartbeat, SampleHeader};
//!
//! let h = SampleHeader::new(4, 100, 200, 1);
//! let beat = Heartbeat::new(200, 4);
//! let s = RawSample { header: h, user_header: h.bytes(), payload: beat.bytes() };
//! let info = services::topic(services::CORE_HEARTBEAT).unwrap();
//! let (json, problems) = format_sample(info, &s, 1_200, true);
//! assert_eq!(problems, 0);
//! let v: serde_json::Value = serde_json::from_str(&json).unwrap();
//! assert_eq!(v["payload"]["sequence"], 4);
//! assert_eq!(v["header"]["source_id"], 1);
//! let (text, _) = format_sample(info, &s, 1_200, false);
//! assert!(text.starts_with("[seq 4 src 1 age 0.001 ms] beat 4"), "{text}");
//! ```

use std::io::Write;
use std::time::{Duration, Instant};

use serde_json::json;
use sge_types::services::{PayloadKind, TopicInfo};

use super::hz::WatchError;
use super::{watch, Observer, RawSample};
use crate::decode::{decode, Decoded};

/// The options of `sge echo`.
#[derive(Debug, Clone, clap::Args)]
pub struct EchoArgs {
    /// The topic (a service name of the registry, e.g. sge/learner/event).
    pub topic: String,
    /// Stop after this many samples.
    #[arg(long)]
    pub count: Option<u64>,
    /// Stop after this many seconds.
    #[arg(long)]
    pub seconds: Option<f64>,
    /// One JSON object per sample.
    #[arg(long)]
    pub json: bool,
    /// The iceoryx2 prefix of the graph (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
}

fn decode_or_error(type_name: &str, bytes: &[u8]) -> Decoded {
    decode(type_name, bytes).unwrap_or_else(|e| Decoded {
        json: serde_json::Value::Null,
        line: format!("<undecodable: {e}>"),
        problems: vec![e.to_string()],
    })
}

/// One sample as `sge echo` prints it (without the newline), and how many
/// problems it has; `recv_ns` is when it was received.
pub fn format_sample(
    info: &TopicInfo,
    s: &RawSample<'_>,
    recv_ns: u64,
    as_json: bool,
) -> (String, usize) {
    let header = decode_or_error(info.user_header.type_name, s.user_header);
    let payload = match info.payload_kind {
        PayloadKind::Fixed => decode_or_error(info.payload.type_name, s.payload),
        PayloadKind::Slice => {
            let mut problems = Vec::new();
            let want = header.json["stride"].as_u64().unwrap_or(0)
                * header.json["height"].as_u64().unwrap_or(0);
            if (s.payload.len() as u64) < want {
                problems.push(format!(
                    "payload of {} bytes is shorter than stride × height = {want}",
                    s.payload.len()
                ));
            }
            Decoded {
                json: json!({"bytes": s.payload.len()}),
                line: format!("{} bytes", s.payload.len()),
                problems,
            }
        }
    };
    let mut problems = header.problems.clone();
    problems.extend(payload.problems.iter().cloned());
    let age_ms = recv_ns.saturating_sub(s.header.published_at_ns) as f64 / 1e6;
    let text = if as_json {
        let mut v = json!({"topic": info.service, "header": header.json,
                           "payload": payload.json, "age_ms": age_ms});
        if !problems.is_empty() {
            v["problems"] = json!(problems);
        }
        v.to_string()
    } else {
        let extra = if info.payload_kind == PayloadKind::Slice {
            format!("{} ", header.line)
        } else {
            String::new()
        };
        let mut t = format!(
            "[seq {} src {} age {age_ms:.3} ms] {extra}{}",
            s.header.sequence, s.header.source_id, payload.line
        );
        if !problems.is_empty() {
            t.push_str(&format!("  !! {}", problems.join("; ")));
        }
        t
    };
    (text, problems.len())
}

/// What `sge echo` saw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EchoSummary {
    /// Samples printed.
    pub samples: u64,
    /// Of which with problems.
    pub invalid: u64,
}

/// Runs `sge echo`, printing to stdout.
///
/// # Errors
/// [`WatchError`].
pub fn command(args: &EchoArgs) -> Result<EchoSummary, WatchError> {
    let t0 = Instant::now();
    if let Some(s) = args.seconds {
        if !(s > 0.0 && s.is_finite()) {
            return Err(WatchError::Usage(format!(
                "--seconds must be a positive number, got {s}"
            )));
        }
    }
    if args.count == Some(0) {
        return Err(WatchError::Usage("--count must be at least 1".into()));
    }
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let obs = Observer::new(
        &format!("sge-echo-{}", std::process::id()),
        args.prefix.as_deref(),
    )?;
    let taps = [obs.tap(&args.topic)?];
    let info = taps[0].info();
    let deadline = args.seconds.map(|s| t0 + Duration::from_secs_f64(s));
    let mut summary = EchoSummary {
        samples: 0,
        invalid: 0,
    };
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let mut failed = None;
    let mut broken_pipe = false;
    watch(&taps, deadline, Duration::from_millis(5), || {
        let now = sge_ipc::now_ns();
        let r = taps[0].drain(&mut |s| {
            if args.count.is_some_and(|c| summary.samples >= c) || broken_pipe {
                return;
            }
            let (line, problems) = format_sample(info, &s, now, args.json);
            if writeln!(out, "{line}").is_err() {
                broken_pipe = true;
            }
            summary.samples += 1;
            summary.invalid += u64::from(problems > 0);
        });
        if let Err(e) = r {
            failed = Some(e);
            return false;
        }
        let _ = out.flush();
        !broken_pipe && args.count.is_none_or(|c| summary.samples < c)
    })?;
    if let Some(e) = failed {
        return Err(e.into());
    }
    if summary.invalid > 0 {
        eprintln!(
            "sge echo: {} of {} samples had bad values (marked !!)",
            summary.invalid, summary.samples
        );
    }
    Ok(summary)
}
