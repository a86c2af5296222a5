//! Reading a recording linearly over its data section: every message of every complete record,
//! whether or not the file was finished with its summary.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use footfall_msgs::{
    upgrade_payload, Topic, LEGACY_SCHEMAS, MESSAGE_ENCODING, SCHEMA_ENCODING, TOPICS,
};

use crate::{io_err, RecorderError};

const MAGIC: &[u8] = mcap::MAGIC;
const OP_DATA_END: u8 = 0x0F;
const OP_CHUNK: u8 = 0x06;

/// One channel of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelInfo {
    pub id: u16,
    /// The zenoh key it was recorded from.
    pub topic: String,
    pub message_encoding: String,
    /// Schema name, encoding and text; `None` for a channel without a schema (an unknown key).
    pub schema: Option<(String, String, String)>,
    /// Messages of the channel in the readable part of the file.
    pub messages: u64,
    pub bytes: u64,
}

/// One recorded message.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedMessage {
    pub channel: u16,
    pub topic: Arc<str>,
    /// Receive time at the recorder, ns since the Unix epoch.
    pub log_time: u64,
    /// The header's time of validity when decodable, else the receive time.
    pub publish_time: u64,
    pub sequence: u32,
    /// The payload exactly as received (CDR with its encapsulation header for footfall topics).
    pub data: Vec<u8>,
}

/// The readable content of an MCAP file.
#[derive(Debug, Clone)]
pub struct Recording {
    pub path: PathBuf,
    pub file_bytes: u64,
    /// Bytes from the start up to the end of the last complete data-section record.
    pub readable_bytes: u64,
    pub channels: BTreeMap<u16, ChannelInfo>,
    /// In file order (receive order).
    pub messages: Vec<RecordedMessage>,
    /// The file ends with its data-end record, summary, footer and magic, and the summary agrees.
    pub complete: bool,
    /// Why the file is not complete, and where it ends.
    pub truncation: Option<String>,
    /// The summary's message count, when the summary was read.
    pub summary_messages: Option<u64>,
}

impl Recording {
    /// Log time of the first and last message, ns.
    pub fn time_range(&self) -> Option<(u64, u64)> {
        let first = self.messages.iter().map(|m| m.log_time).min()?;
        let last = self.messages.iter().map(|m| m.log_time).max()?;
        Some((first, last))
    }

    /// Seconds covered by the messages.
    pub fn duration_s(&self) -> f64 {
        self.time_range()
            .map(|(a, b)| (b - a) as f64 * 1e-9)
            .unwrap_or(0.0)
    }

    /// One line: complete or where it ends, and how much it holds.
    pub fn describe(&self) -> String {
        let holds = format!(
            "{} messages on {} channels over {:.3} s",
            self.messages.len(),
            self.channels.len(),
            self.duration_s()
        );
        match &self.truncation {
            None => format!(
                "{}: complete (summary and index present): {holds}",
                self.path.display()
            ),
            Some(why) => format!(
                "{}: not finished ({why}); holds {holds}, up to byte {} of {} (log time {} ns)",
                self.path.display(),
                self.readable_bytes,
                self.file_bytes,
                self.time_range().map(|r| r.1).unwrap_or(0)
            ),
        }
    }

    /// The channel of a message.
    pub fn channel(&self, m: &RecordedMessage) -> Option<&ChannelInfo> {
        self.channels.get(&m.channel)
    }

    /// A message's payload as this footfall encodes its type: the recorded bytes, or for a
    /// channel recorded with one of the [`LEGACY_SCHEMAS`] the bytes upgraded to today's
    /// encoding (the fields appended since, empty: [`upgrade_payload`]). Decode with
    /// [`footfall_msgs::decode`].
    pub fn payload<'a>(&self, m: &'a RecordedMessage) -> std::borrow::Cow<'a, [u8]> {
        let legacy = self.channel(m).and_then(|c| {
            let (name, _, text) = c.schema.as_ref()?;
            LEGACY_SCHEMAS
                .iter()
                .any(|l| l.type_name == name && l.schema == text)
                .then(|| upgrade_payload(name, text, &m.data))
                .flatten()
        });
        legacy.unwrap_or(std::borrow::Cow::Borrowed(&m.data))
    }

    /// Check every channel whose topic `keep` accepts against footfall's schemas
    /// ([`check_channel`]).
    pub fn check_schemas(&self, keep: impl Fn(&str) -> bool) -> Result<(), RecorderError> {
        for c in self.channels.values().filter(|c| keep(&c.topic)) {
            check_channel(c).map_err(|reason| RecorderError::UnknownSchema {
                path: self.path.clone(),
                topic: c.topic.clone(),
                reason,
            })?;
        }
        Ok(())
    }
}

/// Whether a channel is one footfall wrote and can use: message encoding `cdr`; a schema, if any,
/// in `ros2msg` that is one of footfall's with the same text, or one an earlier footfall wrote
/// that this one upgrades ([`LEGACY_SCHEMAS`], [`Recording::payload`]); a key that names a
/// footfall topic has that topic's schema. A key that names no topic may have no schema
/// (recorded raw).
/// Returns the channel's topic, if any.
pub fn check_channel(c: &ChannelInfo) -> Result<Option<Topic>, String> {
    if c.message_encoding != MESSAGE_ENCODING {
        return Err(format!(
            "message encoding `{}`, footfall records `{MESSAGE_ENCODING}`",
            c.message_encoding
        ));
    }
    let topic = Topic::from_key(&c.topic);
    match (&c.schema, topic) {
        (None, None) => Ok(None),
        (None, Some(t)) => Err(format!(
            "no schema, but the key is footfall's `{}` topic",
            t.suffix()
        )),
        (Some((name, encoding, text)), t) => {
            if encoding != SCHEMA_ENCODING {
                return Err(format!(
                    "schema `{name}` has encoding `{encoding}`, footfall writes `{SCHEMA_ENCODING}`"
                ));
            }
            let Some((known, _, schema)) = TOPICS.iter().find(|(_, n, _)| n == name) else {
                return Err(format!(
                    "schema `{name}` is none of footfall's message types ({})",
                    TOPICS.iter().map(|t| t.1).collect::<Vec<_>>().join(", ")
                ));
            };
            if let Some(t) = t {
                if t != *known {
                    return Err(format!(
                        "schema `{name}` on the key of footfall's `{}` topic, which carries `{}`",
                        t.suffix(),
                        t.type_name()
                    ));
                }
            }
            let legacy = LEGACY_SCHEMAS
                .iter()
                .any(|l| l.type_name == name && l.schema == text);
            if text != schema && !legacy {
                return Err(format!(
                    "schema `{name}` differs from this footfall's definition of it (recorded by another version?)"
                ));
            }
            Ok(t)
        }
    }
}

/// Read every message of an MCAP file linearly over its data section.
///
/// A file that was not finished (the recorder was killed, the disk filled) yields the messages
/// of its complete chunks and says in [`Recording::truncation`] where and why it ends. Not an
/// MCAP file, an empty file, or a damaged chunk are errors that say so.
pub fn read_recording(path: &Path) -> Result<Recording, RecorderError> {
    let buf = std::fs::read(path).map_err(io_err(path))?;
    parse(path, &buf)
}

fn parse(path: &Path, buf: &[u8]) -> Result<Recording, RecorderError> {
    if buf.is_empty() {
        return Err(RecorderError::Empty {
            path: path.to_owned(),
        });
    }
    if buf.len() < MAGIC.len() || &buf[..MAGIC.len()] != MAGIC {
        if MAGIC.starts_with(buf) {
            return Err(RecorderError::Corrupt {
                path: path.to_owned(),
                reason: format!(
                    "only {} bytes, part of the MCAP magic: the recorder wrote nothing more",
                    buf.len()
                ),
            });
        }
        return Err(RecorderError::NotMcap {
            path: path.to_owned(),
            head: buf[..buf.len().min(8)].to_vec(),
        });
    }

    // Walk the top-level records to find the end of the last complete one.
    let mut pos = MAGIC.len();
    let mut truncation = None;
    let mut data_end = false;
    loop {
        if pos == buf.len() {
            truncation = Some(format!(
                "ends after a complete record at byte {pos}, without the data-end record, summary and footer"
            ));
            break;
        }
        if buf.len() - pos < 9 {
            truncation = Some(format!(
                "ends inside a record header at byte {pos} ({} bytes of 9)",
                buf.len() - pos
            ));
            break;
        }
        let op = buf[pos];
        let len = u64::from_le_bytes(buf[pos + 1..pos + 9].try_into().expect("8 bytes"));
        let end = (pos as u64 + 9).checked_add(len);
        match end {
            Some(end) if end <= buf.len() as u64 => {
                pos = end as usize;
                if op == OP_DATA_END {
                    data_end = true;
                    break;
                }
            }
            _ => {
                let what = if op == OP_CHUNK { "chunk" } else { "record" };
                truncation = Some(format!(
                    "ends inside a {what} (opcode {op:#04x}) that starts at byte {pos}"
                ));
                break;
            }
        }
    }
    let readable = pos;

    let mut summary_messages = None;
    if data_end {
        match mcap::Summary::read(buf) {
            Ok(Some(s)) => summary_messages = s.stats.map(|st| st.message_count),
            Ok(None) => truncation = Some("no summary after the data section".into()),
            Err(e) => truncation = Some(format!("the summary is unreadable: {e}")),
        }
    }

    let mut channels: BTreeMap<u16, ChannelInfo> = BTreeMap::new();
    let mut names: BTreeMap<u16, Arc<str>> = BTreeMap::new();
    let mut messages = Vec::new();
    let stream = mcap::MessageStream::new_with_options(
        &buf[..readable],
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .map_err(|e| RecorderError::Corrupt {
        path: path.to_owned(),
        reason: e.to_string(),
    })?;
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                let reason = format!("a damaged record after {} messages: {e}", messages.len());
                if messages.is_empty() {
                    return Err(RecorderError::Corrupt {
                        path: path.to_owned(),
                        reason,
                    });
                }
                truncation = Some(reason);
                break;
            }
        };
        let id = m.channel.id;
        let c = channels.entry(id).or_insert_with(|| ChannelInfo {
            id,
            topic: m.channel.topic.clone(),
            message_encoding: m.channel.message_encoding.clone(),
            schema: m.channel.schema.as_ref().map(|s| {
                (
                    s.name.clone(),
                    s.encoding.clone(),
                    String::from_utf8_lossy(&s.data).into_owned(),
                )
            }),
            messages: 0,
            bytes: 0,
        });
        c.messages += 1;
        c.bytes += m.data.len() as u64;
        let topic = names
            .entry(id)
            .or_insert_with(|| Arc::from(m.channel.topic.as_str()))
            .clone();
        messages.push(RecordedMessage {
            channel: id,
            topic,
            log_time: m.log_time,
            publish_time: m.publish_time,
            sequence: m.sequence,
            data: m.data.into_owned(),
        });
    }
    if let Some(n) = summary_messages {
        if n != messages.len() as u64 && truncation.is_none() {
            truncation = Some(format!(
                "the summary counts {n} messages, the data section holds {}",
                messages.len()
            ));
        }
    }
    Ok(Recording {
        path: path.to_owned(),
        file_bytes: buf.len() as u64,
        readable_bytes: readable as u64,
        channels,
        messages,
        complete: truncation.is_none(),
        truncation,
        summary_messages,
    })
}
