//! The bridge's wire format on zenoh: the sample's bytes unchanged as the
//! payload, and a one-line text attachment that names the registry type,
//! so an importer can refuse what does not fit its topic.
//!
//! Payload: the user header's bytes, then the payload's bytes, exactly as
//! they were in shared memory (a fixed-size topic: `SampleHeader` +
//! the value; a camera topic: `CameraFrameHeader` + the pixels).
//!
//! Attachment (ASCII, fields separated by one space):
//!
//! ```text
//! sge-bridge/1 <payload type> <payload size> <header type> <header size>
//! sge-bridge/1 sge::BeliefState 8464 sge::SampleHeader 32
//! ```
//!
//! The sizes are the registry's (`sge_types::services::TOPICS`: for a
//! slice topic, the size of one element). An importer checks, in this
//! order: the attachment is there, it is this format's version, the types
//! and sizes are its topic's, and the payload's length fits (a fixed-size
//! topic: header + value exactly; a camera topic: header + `stride ×
//! height` of the frame header).
//!
//! # Examples
//!
//! ```
//! use sge_bridge::envelope::{attachment, check, Reject};
//! use sge_types::{services, SampleHeader, Heartbeat};
//! use sge_observe::decode::Wire;
//!
//! let info = services::topic(services::CORE_HEARTBEAT).unwrap();
//! let att = attachment(info);
//! assert!(att.starts_with("sge-bridge/1 sge::Heartbeat "));
//! let mut bytes = SampleHeader::new(1, 2, 3, 4).bytes().to_vec();
//! bytes.extend_from_slice(Heartbeat::new(3, 1).bytes());
//! assert_eq!(check(info, Some(att.as_bytes()), &bytes), Ok(()));
//! // One byte short: refused.
//! let err = check(info, Some(att.as_bytes()), &bytes[1..]).unwrap_err();
//! assert!(matches!(err, Reject::Length { .. }), "{err}");
//! // Another topic's attachment on this key: refused.
//! let other = attachment(services::topic(services::BELIEF_STATE).unwrap());
//! let err = check(info, Some(other.as_bytes()), &bytes).unwrap_err();
//! assert!(err.to_string().contains("sge::BeliefState"), "{err}");
//! ```

use sge_types::services::{PayloadKind, TopicInfo};
use sge_types::CameraFrameHeader;

use sge_observe::decode::Wire;

/// The format's name and version, the attachment's first field.
pub const MAGIC: &str = "sge-bridge/1";

/// Why an imported sample was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Reject {
    /// No attachment: not sent by `sge bridge`.
    #[error("no attachment (not sent by sge bridge?)")]
    NoAttachment,
    /// The attachment is not of this format.
    #[error("attachment {0:?} is not of the form `{MAGIC} TYPE SIZE HEADER SIZE`")]
    Malformed(String),
    /// Another version of the format.
    #[error("wire format {got:?}, this bridge speaks {MAGIC} (another sge revision?)")]
    Version {
        /// What the attachment says.
        got: String,
    },
    /// Another type or size than the registry's for this topic.
    #[error("type mismatch on {topic}: the sample says {got}, the registry says {expected}")]
    Type {
        /// The topic.
        topic: &'static str,
        /// `payload size / header size` of the registry.
        expected: String,
        /// The same from the attachment.
        got: String,
    },
    /// The payload's length does not fit the type.
    #[error("length mismatch on {topic}: {got} bytes, expected {expected}")]
    Length {
        /// The topic.
        topic: &'static str,
        /// What would fit.
        expected: String,
        /// The length received.
        got: usize,
    },
}

/// The attachment of every sample of `info`'s topic.
pub fn attachment(info: &TopicInfo) -> String {
    format!(
        "{MAGIC} {} {} {} {}",
        info.payload.type_name,
        info.payload.size,
        info.user_header.type_name,
        info.user_header.size
    )
}

fn describe(payload: &str, psize: &str, header: &str, hsize: &str) -> String {
    format!("{payload} ({psize} B) with {header} ({hsize} B)")
}

/// Checks a received sample (`attachment`, then the `data` length) against
/// `info`'s topic.
///
/// # Errors
/// [`Reject`], the first check that fails.
pub fn check(
    info: &'static TopicInfo,
    attachment: Option<&[u8]>,
    data: &[u8],
) -> Result<(), Reject> {
    let att = attachment.ok_or(Reject::NoAttachment)?;
    let text = std::str::from_utf8(att)
        .map_err(|_| Reject::Malformed(String::from_utf8_lossy(att).into_owned()))?;
    let fields: Vec<&str> = text.split(' ').collect();
    let first = fields.first().copied().unwrap_or_default();
    if first != MAGIC {
        if first.starts_with("sge-bridge/") {
            return Err(Reject::Version { got: first.into() });
        }
        return Err(Reject::Malformed(text.into()));
    }
    let [_, payload, psize, header, hsize] = fields[..] else {
        return Err(Reject::Malformed(text.into()));
    };
    let (ep, eh) = (
        info.payload.size.to_string(),
        info.user_header.size.to_string(),
    );
    if payload != info.payload.type_name
        || psize != ep
        || header != info.user_header.type_name
        || hsize != eh
    {
        return Err(Reject::Type {
            topic: info.service,
            expected: describe(info.payload.type_name, &ep, info.user_header.type_name, &eh),
            got: describe(payload, psize, header, hsize),
        });
    }
    let hs = info.user_header.size;
    match info.payload_kind {
        PayloadKind::Fixed => {
            let want = hs + info.payload.size;
            if data.len() != want {
                return Err(Reject::Length {
                    topic: info.service,
                    expected: want.to_string(),
                    got: data.len(),
                });
            }
        }
        PayloadKind::Slice => {
            let frame = data
                .get(..hs)
                .and_then(|h| CameraFrameHeader::from_bytes(h).ok());
            let Some(frame) = frame else {
                return Err(Reject::Length {
                    topic: info.service,
                    expected: format!("at least {hs} (the frame header)"),
                    got: data.len(),
                });
            };
            let pixels = frame.stride as usize * frame.height as usize;
            if data.len() - hs != pixels * info.payload.size {
                return Err(Reject::Length {
                    topic: info.service,
                    expected: format!(
                        "{hs} + {} ({}x{} stride {})",
                        pixels, frame.width, frame.height, frame.stride
                    ),
                    got: data.len(),
                });
            }
        }
    }
    Ok(())
}
