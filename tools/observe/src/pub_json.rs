//! `sge pub TOPIC JSON [--count N] [--rate HZ]` (like `ros2 topic pub`):
//! publishes a typed sample of a registry topic, built from JSON, the
//! reverse of [`Wire::to_json`](crate::decode::Wire::to_json).
//!
//! The JSON is an object with the fields `sge echo --json` shows in
//! `payload`; a field left out keeps its empty value, and the time fields
//! left out or `0` are stamped with the publish time. A field that is not
//! the type's, a value of the wrong kind or out of range, a string longer
//! than its field, an unknown enum name: a clear error naming the field
//! ([`PubError`]); nothing is published. The samples go out through
//! `sge_ipc::Publisher` with the topic's QoS, like any process of the graph
//! (a header with sequence, times and `--source-id`).
//!
//! The topics whose samples a person types: `sge/speech/text`,
//! `sge/face/cue`, `sge/motor/command`, `sge/sim/actuation`,
//! `sge/sim/sound`, `sge/core/heartbeat`. The others (poses, beliefs,
//! detections, learner events, traces: arrays of nested records) are
//! refused with the list of these.
//!
//! # Examples
//!
//! ```
//! use sge_observe::pub_json::{from_json, PubError};
//! use sge_types::TextLine;
//!
//! let line: TextLine = from_json(r#"{"text": "this is a button"}"#, 7).unwrap();
//! assert_eq!(line.text.as_str(), "this is a button");
//! assert_eq!(line.spoken_at_ns, 7); // stamped
//! let err = from_json::<TextLine>(r#"{"txt": "hi"}"#, 7).unwrap_err();
//! assert!(matches!(err, PubError::UnknownField { .. }));
//! assert!(err.to_string().contains("txt"), "{err}");
//! ```

use std::time::{Duration, Instant};

use serde_json::{Map, Value};
use sge_ipc::topic::{self, Topic};
use sge_ipc::{PublishError, Publisher, PublisherOpenError};
use sge_types::{
    FaceCue, FixedStr, Heartbeat, MotorCommand, SoundLevel, TextLine, TransparencyCue,
};

use crate::decode::Wire;
use crate::Observer;

/// Why `sge pub` refused or failed.
#[derive(Debug, thiserror::Error)]
pub enum PubError {
    /// Not JSON.
    #[error("the sample is not JSON: {0}")]
    Json(String),
    /// JSON, but not an object.
    #[error("the sample must be a JSON object of {type_name}'s fields, got {got}")]
    NotAnObject {
        /// The type.
        type_name: &'static str,
        /// What it was.
        got: String,
    },
    /// A field the type does not have.
    #[error("{type_name} has no field {field:?}; its fields: {fields}")]
    UnknownField {
        /// The type.
        type_name: &'static str,
        /// The field.
        field: String,
        /// The type's fields.
        fields: String,
    },
    /// A field of the wrong kind, out of range or too long.
    #[error("field {field:?} of {type_name}: {why}")]
    BadField {
        /// The type.
        type_name: &'static str,
        /// The field.
        field: String,
        /// What is wrong.
        why: String,
    },
    /// A topic `sge pub` does not build from JSON.
    #[error(
        "sge pub does not build samples of {topic}; it publishes on {list}",
        list = PUBLISHABLE.join(", ")
    )]
    NotPublishable {
        /// The topic.
        topic: String,
    },
    /// Not a topic of the registry.
    #[error("unknown topic {0:?}; the topics sge pub publishes on: {list}", list = PUBLISHABLE.join(", "))]
    UnknownTopic(String),
    /// A bad option.
    #[error("{0}")]
    Usage(String),
    /// The node.
    #[error(transparent)]
    Observer(#[from] crate::ObserverError),
    /// The publisher.
    #[error(transparent)]
    Open(#[from] PublisherOpenError),
    /// Publishing.
    #[error(transparent)]
    Publish(#[from] PublishError),
}

impl PubError {
    /// `true` if the command line or the sample is wrong (exit code 2),
    /// not the graph.
    pub fn is_usage(&self) -> bool {
        !matches!(self, Self::Observer(_) | Self::Open(_) | Self::Publish(_))
    }
}

/// The topics `sge pub` publishes on.
pub const PUBLISHABLE: &[&str] = &[
    sge_types::services::SPEECH_TEXT,
    sge_types::services::FACE_CUE,
    sge_types::services::MOTOR_COMMAND,
    sge_types::services::SIM_ACTUATION,
    sge_types::services::SIM_SOUND,
    sge_types::services::CORE_HEARTBEAT,
];

/// The fields of a JSON object, read one by one by a [`FromJson`] type;
/// the ones it did not read are refused by name.
#[derive(Debug)]
pub struct Fields {
    type_name: &'static str,
    obj: Map<String, Value>,
    names: Vec<&'static str>,
}

impl Fields {
    fn bad(&self, field: &str, why: String) -> PubError {
        PubError::BadField {
            type_name: self.type_name,
            field: field.to_string(),
            why,
        }
    }

    fn take(&mut self, field: &'static str) -> Option<Value> {
        self.names.push(field);
        self.obj.remove(field)
    }

    fn u64(&mut self, field: &'static str, default: u64) -> Result<u64, PubError> {
        match self.take(field) {
            None => Ok(default),
            Some(v) => v
                .as_u64()
                .ok_or_else(|| self.bad(field, format!("expected an unsigned integer, got {v}"))),
        }
    }

    fn u32(&mut self, field: &'static str, default: u32) -> Result<u32, PubError> {
        let v = self.u64(field, u64::from(default))?;
        u32::try_from(v).map_err(|_| self.bad(field, format!("{v} is over {}", u32::MAX)))
    }

    fn f32(&mut self, field: &'static str, default: f32) -> Result<f32, PubError> {
        match self.take(field) {
            None => Ok(default),
            Some(v) => match v.as_f64() {
                Some(x) if x.is_finite() && x.abs() <= f64::from(f32::MAX) => Ok(x as f32),
                _ => Err(self.bad(field, format!("expected a finite number, got {v}"))),
            },
        }
    }

    fn bool(&mut self, field: &'static str, default: bool) -> Result<bool, PubError> {
        match self.take(field) {
            None => Ok(default),
            Some(v) => v
                .as_bool()
                .ok_or_else(|| self.bad(field, format!("expected true or false, got {v}"))),
        }
    }

    fn str<const N: usize>(&mut self, field: &'static str) -> Result<FixedStr<N>, PubError> {
        match self.take(field) {
            None => Ok(FixedStr::EMPTY),
            Some(Value::String(s)) => FixedStr::new(&s).map_err(|e| self.bad(field, e.to_string())),
            Some(v) => Err(self.bad(field, format!("expected a string, got {v}"))),
        }
    }

    fn finish(self) -> Result<(), PubError> {
        match self.obj.keys().next() {
            None => Ok(()),
            Some(field) => Err(PubError::UnknownField {
                type_name: self.type_name,
                field: field.clone(),
                fields: self.names.join(", "),
            }),
        }
    }
}

/// A registry payload `sge pub` builds from JSON.
pub trait FromJson: Wire + Sized {
    /// The value of these fields; the time fields absent or 0 are `now_ns`.
    ///
    /// # Errors
    /// [`PubError`] naming the field.
    #[doc(hidden)]
    fn from_fields(f: &mut Fields, now_ns: u64) -> Result<Self, PubError>;
}

/// A time field: absent or 0 → `now_ns`.
fn time(v: u64, now_ns: u64) -> u64 {
    if v == 0 {
        now_ns
    } else {
        v
    }
}

impl FromJson for TextLine {
    fn from_fields(f: &mut Fields, now_ns: u64) -> Result<Self, PubError> {
        let text = f.str("text")?;
        Ok(Self::new(text, time(f.u64("spoken_at_ns", 0)?, now_ns)))
    }
}

impl FromJson for Heartbeat {
    fn from_fields(f: &mut Fields, now_ns: u64) -> Result<Self, PubError> {
        let at = time(f.u64("at_ns", 0)?, now_ns);
        Ok(Self::new(at, f.u64("sequence", 0)?))
    }
}

impl FromJson for SoundLevel {
    fn from_fields(f: &mut Fields, now_ns: u64) -> Result<Self, PubError> {
        let db = f.f32("level_db", 0.0)?;
        let playing = f.bool("playing", false)?;
        Ok(Self::new(db, playing, time(f.u64("at_ns", 0)?, now_ns)))
    }
}

impl FromJson for MotorCommand {
    fn from_fields(f: &mut Fields, now_ns: u64) -> Result<Self, PubError> {
        Ok(Self {
            command_seq: f.u64("command_seq", 0)?,
            issued_at_ns: time(f.u64("issued_at_ns", 0)?, now_ns),
            deadline_ns: f.u64("deadline_ns", 0)?,
            duration_ns: f.u64("duration_ns", 0)?,
            action: f.str("action")?,
            target_object: f.str("target_object")?,
        })
    }
}

impl FromJson for FaceCue {
    fn from_fields(f: &mut Fields, now_ns: u64) -> Result<Self, PubError> {
        let emitted = time(f.u64("emitted_at_ns", 0)?, now_ns);
        let duration_ms = f.u32("duration_ms", 0)?;
        let cue = match f.take("cue") {
            None => TransparencyCue::LookAtObject,
            Some(Value::String(name)) => TransparencyCue::ALL
                .iter()
                .copied()
                .find(|c| c.name() == name)
                .ok_or_else(|| {
                    let names: Vec<&str> = TransparencyCue::ALL.iter().map(|c| c.name()).collect();
                    f.bad(
                        "cue",
                        format!("unknown cue {name:?}; the cues: {}", names.join(", ")),
                    )
                })?,
            Some(v) => return Err(f.bad("cue", format!("expected a cue name, got {v}"))),
        };
        let target = f.str("target_object")?;
        Ok(Self::new(cue, target, duration_ms, emitted))
    }
}

/// The value of type `T` that `json` describes, its time fields stamped
/// with `now_ns` where absent or 0.
///
/// # Errors
/// [`PubError::Json`], [`PubError::NotAnObject`], [`PubError::UnknownField`],
/// [`PubError::BadField`].
pub fn from_json<T: FromJson>(json: &str, now_ns: u64) -> Result<T, PubError> {
    let v: Value = serde_json::from_str(json).map_err(|e| PubError::Json(e.to_string()))?;
    let Value::Object(obj) = v else {
        return Err(PubError::NotAnObject {
            type_name: T::TYPE_NAME,
            got: v.to_string(),
        });
    };
    let mut f = Fields {
        type_name: T::TYPE_NAME,
        obj,
        names: Vec::new(),
    };
    let value = T::from_fields(&mut f, now_ns)?;
    f.finish()?;
    Ok(value)
}

/// The options of `sge pub`.
#[derive(Debug, Clone, clap::Args)]
pub struct PubArgs {
    /// The topic: sge/speech/text, sge/face/cue, sge/motor/command, sge/sim/actuation, sge/sim/sound or sge/core/heartbeat.
    pub topic: String,
    /// The sample as a JSON object of the payload's fields, e.g. '{"text": "this is a button"}'; fields left out are empty, time fields left out or 0 are stamped.
    pub json: String,
    /// Publish this many samples.
    #[arg(long, default_value_t = 1)]
    pub count: u64,
    /// Samples per second with --count > 1.
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// The source id in the samples' headers.
    #[arg(long, default_value_t = 0)]
    pub source_id: u32,
    /// The iceoryx2 prefix of the graph (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
}

/// Builds every sample (so a bad one refuses before any is sent), then
/// publishes them `period` apart; returns how many were sent.
fn publish_on<T: FromJson + ZeroCopySendable>(
    obs: &Observer,
    t: &Topic<T>,
    args: &PubArgs,
) -> Result<u64, PubError> {
    let _: T = from_json(&args.json, sge_ipc::now_ns())?;
    let mut p = Publisher::create(obs.node(), t, args.source_id)?;
    let period = Duration::from_secs_f64(1.0 / args.rate);
    let start = Instant::now();
    for i in 0..args.count {
        let due = start + period.mul_f64(i as f64);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        // Re-stamped at each send: the time fields that were left to us.
        let v: T = from_json(&args.json, sge_ipc::now_ns())?;
        match p.send_copy(v, sge_ipc::now_ns()) {
            Ok(_) | Err(PublishError::Notify { .. }) => {}
            Err(e) => return Err(e.into()),
        }
    }
    Ok(args.count)
}

/// The payload types `sge pub` can publish.
pub trait ZeroCopySendable: iceoryx2::prelude::ZeroCopySend + std::fmt::Debug + 'static {}
impl<T: iceoryx2::prelude::ZeroCopySend + std::fmt::Debug + 'static> ZeroCopySendable for T {}

/// Runs `sge pub`; returns how many samples were published.
///
/// # Errors
/// [`PubError`]; [`PubError::is_usage`] says whether the sample or the
/// command line is at fault.
pub fn command(args: &PubArgs) -> Result<u64, PubError> {
    if args.count == 0 {
        return Err(PubError::Usage("--count must be at least 1".into()));
    }
    if !(args.rate > 0.0 && args.rate.is_finite()) {
        return Err(PubError::Usage(format!(
            "--rate must be a positive number, got {}",
            args.rate
        )));
    }
    if sge_types::services::topic(&args.topic).is_none() {
        return Err(PubError::UnknownTopic(args.topic.clone()));
    }
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let obs = Observer::new(
        &format!("sge-pub-{}", std::process::id()),
        args.prefix.as_deref(),
    )?;
    let n = match args.topic.as_str() {
        s if s == topic::SPEECH_TEXT.name => publish_on(&obs, &topic::SPEECH_TEXT, args)?,
        s if s == topic::FACE_CUE.name => publish_on(&obs, &topic::FACE_CUE, args)?,
        s if s == topic::MOTOR_COMMAND.name => publish_on(&obs, &topic::MOTOR_COMMAND, args)?,
        s if s == topic::SIM_ACTUATION.name => publish_on(&obs, &topic::SIM_ACTUATION, args)?,
        s if s == topic::SIM_SOUND.name => publish_on(&obs, &topic::SIM_SOUND, args)?,
        s if s == topic::CORE_HEARTBEAT.name => publish_on(&obs, &topic::CORE_HEARTBEAT, args)?,
        other => {
            return Err(PubError::NotPublishable {
                topic: other.to_string(),
            })
        }
    };
    eprintln!(
        "sge pub: {n} sample(s) on {} (prefix {})",
        args.topic,
        obs.prefix()
    );
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_field_is_read_and_stamped() {
        let c: MotorCommand = from_json(
            r#"{"command_seq": 3, "action": "Slider-Right", "target_object": "slider", "duration_ns": 5}"#,
            99,
        )
        .unwrap();
        assert_eq!((c.command_seq, c.issued_at_ns, c.duration_ns), (3, 99, 5));
        assert_eq!(c.action.as_str(), "Slider-Right");
        let cue: FaceCue = from_json(r#"{"cue": "Nod", "duration_ms": 300}"#, 7).unwrap();
        assert_eq!(cue.cue(), Ok(TransparencyCue::Nod));
        assert_eq!((cue.duration_ms, cue.emitted_at_ns), (300, 7));
        let s: SoundLevel =
            from_json(r#"{"level_db": -20.5, "playing": true, "at_ns": 4}"#, 7).unwrap();
        assert_eq!((s.level_db, s.playing, s.at_ns), (-20.5, 1, 4));
        let b: Heartbeat = from_json("{}", 8).unwrap();
        assert_eq!((b.at_ns, b.sequence), (8, 0));
    }

    #[test]
    fn bad_json_names_the_field() {
        let field = |e: PubError| match e {
            PubError::BadField { field, .. } | PubError::UnknownField { field, .. } => field,
            other => panic!("{other}"),
        };
        let e = from_json::<FaceCue>(r#"{"cue": "Wink"}"#, 1).unwrap_err();
        assert!(
            e.to_string().contains("unknown cue \"Wink\"") && e.to_string().contains("Nod"),
            "{e}"
        );
        assert_eq!(field(e), "cue");
        let long = format!(r#"{{"action": "{}"}}"#, "x".repeat(40));
        assert_eq!(
            field(from_json::<MotorCommand>(&long, 1).unwrap_err()),
            "action"
        );
        let e = from_json::<SoundLevel>(r#"{"playing": "yes"}"#, 1).unwrap_err();
        assert_eq!(field(e), "playing");
        let e = from_json::<FaceCue>(r#"{"duration_ms": 5000000000}"#, 1).unwrap_err();
        assert_eq!(field(e), "duration_ms");
        let e = from_json::<Heartbeat>(r#"{"sequence": -1}"#, 1).unwrap_err();
        assert_eq!(field(e), "sequence");
        let e = from_json::<TextLine>(r#"{"text": "a", "extra": 1}"#, 1).unwrap_err();
        assert!(
            e.to_string().contains("its fields: text, spoken_at_ns"),
            "{e}"
        );
        assert_eq!(field(e), "extra");
        assert!(matches!(
            from_json::<TextLine>("[1]", 1),
            Err(PubError::NotAnObject { .. })
        ));
        assert!(matches!(
            from_json::<TextLine>("{", 1),
            Err(PubError::Json(_))
        ));
        assert!(from_json::<TextLine>("{", 1).unwrap_err().is_usage());
    }
}
