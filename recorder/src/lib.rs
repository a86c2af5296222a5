//! Record every footfall topic to MCAP, replay a recording onto the topics, and plot a walk from
//! a recording (DESIGN.md, "recorder"; the plots are the thesis' Fig 7.10 and its companions).
//!
//! - [`record`] / [`Recorder`]: subscribe to `footfall/**` (or given key expressions) and write
//!   MCAP, one channel per key, message encoding `cdr`, schema encoding `ros2msg` with the schema
//!   from `footfall-msgs`, zstd chunks. A chunk is closed and handed to the OS at least every
//!   `flush_interval` (1 s), so a crash loses at most that much; stopping finishes the file with
//!   its summary and index. Keys that name no footfall topic are recorded too, on a channel with
//!   no schema (schema id 0): a recorder keeps what was on the wire, and replay republishes it.
//! - [`read_recording`]: every message of a file, read linearly over the data section (not from
//!   the summary), so a truncated file yields what it holds and says where it ends.
//! - [`replay`]: republish a recording with its timing scaled by a rate.
//! - [`report`]: PNG and SVG plots and a text summary of a walk, among them the walk itself
//!   ([`touchdown_poses`]: the robot at every touchdown, as drawn).
//! - [`bench_record`]: sustained messages/s and MB/s recorded with zero loss on loopback.

mod bench;
mod read;
mod record;
mod replay;
mod report;
mod walk;

use std::path::PathBuf;

pub use bench::{bench_record, BenchOptions, BenchResult};
pub use read::{check_channel, read_recording, ChannelInfo, RecordedMessage, Recording};
pub use record::{
    parse_header, record, split_path, RecordOptions, RecordReport, Recorder, TopicStats,
    UnknownKeys,
};
pub use replay::{replay, ReplayOptions, ReplayReport};
pub use report::{report, ActuatorLoads, JointLoad, ReportOptions, ReportSummary};
pub use walk::{touchdown_poses, PoseSource, TouchdownPose, TouchdownPoses};

/// Why recording, replay or a report failed.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: the file is empty (0 bytes), not an MCAP recording", path.display())]
    Empty { path: PathBuf },
    #[error("{}: not an MCAP file: it starts with {head:02x?}, an MCAP file starts with the magic 89 4d 43 41 50 30 0d 0a (\"\\x89MCAP0\\r\\n\")", path.display())]
    NotMcap { path: PathBuf, head: Vec<u8> },
    #[error("{}: {reason}", path.display())]
    Corrupt { path: PathBuf, reason: String },
    #[error("{}: channel `{topic}` has an unknown schema: {reason}", path.display())]
    UnknownSchema {
        path: PathBuf,
        topic: String,
        reason: String,
    },
    #[error("{}: holds no messages{}", path.display(), if detail.is_empty() { String::new() } else { format!(" ({detail})") })]
    NoMessages { path: PathBuf, detail: String },
    #[error("writing {}: {source}", path.display())]
    Mcap {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error(transparent)]
    Net(#[from] footfall_msgs::net::NetError),
    #[error("zenoh: {0}")]
    Zenoh(#[source] zenoh::Error),
    #[error("{0}")]
    NotReady(&'static str),
    #[error("invalid option: {0}")]
    Invalid(String),
    #[error("drawing {}: {reason}", path.display())]
    Plot { path: PathBuf, reason: String },
    #[error("terrain {}: {source}", path.display())]
    Terrain {
        path: PathBuf,
        source: footfall_model::terrain::TerrainError,
    },
}

pub(crate) fn io_err(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> RecorderError + '_ {
    move |source| RecorderError::Io {
        path: path.to_owned(),
        source,
    }
}

/// Nanoseconds since the Unix epoch, the clock of `log_time`.
pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}
