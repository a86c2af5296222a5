//! footfall's messages: one serde type per topic of DESIGN.md, each with a [`Header`] (time of
//! validity, sequence number, source).
//!
//! - Encoding: little-endian CDR with the 4-byte encapsulation header that ROS 2 uses
//!   ([`encode`], [`decode`]), so recordings decode with ROS 2 tooling.
//! - Schemas: each type's `ros2msg` text in package `footfall_msgs` ([`Message::SCHEMA`]), with its
//!   nested definitions appended in the MCAP convention; the msgs tests check it field for field
//!   against Python's `mcap-ros2-support`.
//! - Validation on receipt ([`Message::validate`]): finite numbers, sane and consistent sizes.
//! - Key expressions ([`Topic`]) and typed zenoh publishers and subscribers ([`net`]).

pub mod config;
pub mod net;
pub mod node;
pub mod process;
pub mod secure;
pub mod testing;
mod types;

pub use node::{Clock, NodeArgs};
pub use types::*;

use serde::{de::DeserializeOwned, Serialize};

/// The largest array any message may carry (elements); larger is invalid.
pub const MAX_ARRAY: usize = 1 << 16;
/// The largest encoded message accepted (bytes).
pub const MAX_MESSAGE_BYTES: u64 = 8 << 20;

/// Why a received message was dropped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Invalid {
    #[error("not CDR: {0}")]
    Decode(String),
    #[error("not little-endian CDR (encapsulation header {0:02x?})")]
    Encapsulation([u8; 4]),
    #[error("field `{field}` is not finite ({value})")]
    NotFinite { field: &'static str, value: f64 },
    #[error("field `{field}` has {len} elements, more than {max}")]
    TooLong {
        field: &'static str,
        len: usize,
        max: usize,
    },
    #[error("field `{field}`: {reason}")]
    Inconsistent { field: &'static str, reason: String },
}

/// A message of one topic.
pub trait Message: Serialize + DeserializeOwned + Clone + std::fmt::Debug + Send + 'static {
    /// `footfall_msgs/msg/Name`.
    const TYPE_NAME: &'static str;
    /// The `ros2msg` definition, nested types appended.
    const SCHEMA: &'static str;
    fn header(&self) -> &Header;
    fn header_mut(&mut self) -> &mut Header;
    /// Checks beyond what decoding checks: finite numbers, sizes.
    fn validate(&self) -> Result<(), Invalid>;
}

/// The CDR encapsulation header of little-endian plain CDR.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Encode as little-endian CDR with the encapsulation header.
pub fn encode<M: Message>(msg: &M) -> Vec<u8> {
    // Every message type is a plain struct of numbers, strings and sequences: CDR serialization
    // of such a value cannot fail.
    cdr::serialize::<_, _, cdr::CdrLe>(msg, cdr::Infinite)
        .unwrap_or_else(|e| panic!("CDR encoding of {} failed: {e}", M::TYPE_NAME))
}

/// Decode and validate.
pub fn decode<M: Message>(bytes: &[u8]) -> Result<M, Invalid> {
    if bytes.len() < 4 {
        return Err(Invalid::Decode(format!(
            "{} bytes, shorter than the encapsulation header",
            bytes.len()
        )));
    }
    let head = [bytes[0], bytes[1], bytes[2], bytes[3]];
    if head != CDR_LE {
        return Err(Invalid::Encapsulation(head));
    }
    let msg: M = cdr::deserialize_from(bytes, cdr::Bounded(MAX_MESSAGE_BYTES))
        .map_err(|e| Invalid::Decode(e.to_string()))?;
    msg.validate()?;
    Ok(msg)
}

/// Validation helpers for the message types.
pub(crate) mod check {
    use super::{Invalid, MAX_ARRAY};

    pub fn finite(field: &'static str, v: f64) -> Result<(), Invalid> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(Invalid::NotFinite { field, value: v })
        }
    }

    pub fn all_finite(field: &'static str, v: &[f64]) -> Result<(), Invalid> {
        len(field, v.len())?;
        v.iter().try_for_each(|x| finite(field, *x))
    }

    pub fn len(field: &'static str, n: usize) -> Result<(), Invalid> {
        if n > MAX_ARRAY {
            Err(Invalid::TooLong {
                field,
                len: n,
                max: MAX_ARRAY,
            })
        } else {
            Ok(())
        }
    }

    pub fn same_len(field: &'static str, n: usize, expected: usize) -> Result<(), Invalid> {
        if n == expected {
            Ok(())
        } else {
            Err(Invalid::Inconsistent {
                field,
                reason: format!("{n} elements, expected {expected}"),
            })
        }
    }
}
