//! Replay: republish a recording's messages on their keys, bytes as recorded (those of a channel
//! an earlier footfall recorded with a schema since extended upgraded to today's encoding,
//! [`crate::Recording::payload`], so that today's nodes decode them), with the recorded receive
//! timing scaled by a rate.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use footfall_msgs::config::NetConfig;
use footfall_msgs::net::Node;
use footfall_msgs::Topic;
use zenoh::key_expr::KeyExpr;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

use crate::{read_recording, RecorderError};

/// What to replay and how.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    pub net: NetConfig,
    pub node_name: String,
    pub file: PathBuf,
    /// 1 is the recorded speed, 2 twice as fast.
    pub rate: f64,
    /// Start over at the end until stopped.
    pub looping: bool,
    /// Key expressions to replay; empty replays every channel.
    pub topics: Vec<String>,
    /// Skip this much of the recording's start, s.
    pub start_offset_s: f64,
    /// Before the first message, wait at most this long for a subscriber on every key.
    pub wait_for_subscribers: Duration,
}

impl ReplayOptions {
    pub fn new(net: NetConfig, file: impl Into<PathBuf>) -> ReplayOptions {
        ReplayOptions {
            net,
            node_name: "replay".into(),
            file: file.into(),
            rate: 1.0,
            looping: false,
            topics: Vec::new(),
            start_offset_s: 0.0,
            wait_for_subscribers: Duration::from_secs(2),
        }
    }
}

/// What a replay published.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ReplayReport {
    pub published: u64,
    pub per_topic: BTreeMap<String, u64>,
    /// Passes through the recording (more than one with looping).
    pub passes: u64,
    /// How much the file holds and, for an unfinished file, where it ends.
    pub recording: String,
    pub complete: bool,
    pub wall_s: f64,
    /// Stopped before the end.
    pub stopped: bool,
}

/// Replay a recording until its end (or `stop`, or forever with looping).
///
/// The file is read linearly, so an unfinished recording replays what it holds; the report's
/// `recording` says how much that is and where the file ends.
pub fn replay(opts: &ReplayOptions, stop: &AtomicBool) -> Result<ReplayReport, RecorderError> {
    if !(opts.rate.is_finite() && opts.rate > 0.0) {
        return Err(RecorderError::Invalid(format!(
            "rate {} must be a positive number",
            opts.rate
        )));
    }
    if !(opts.start_offset_s.is_finite() && opts.start_offset_s >= 0.0) {
        return Err(RecorderError::Invalid(format!(
            "start offset {} must be zero or more seconds",
            opts.start_offset_s
        )));
    }
    let filters = opts
        .topics
        .iter()
        .map(|k| {
            KeyExpr::try_from(k.clone())
                .map_err(|e| RecorderError::Invalid(format!("key expression `{k}`: {e}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let keep = |topic: &str| {
        filters.is_empty()
            || KeyExpr::try_from(topic)
                .map(|k| filters.iter().any(|f| f.intersects(&k)))
                .unwrap_or(false)
    };
    let rec = read_recording(&opts.file)?;
    if let Some(why) = &rec.truncation {
        tracing::warn!(
            "{}: not finished ({why}); replaying what it holds",
            opts.file.display()
        );
    }
    rec.check_schemas(keep)?;
    let selected: Vec<_> = rec.messages.iter().filter(|m| keep(&m.topic)).collect();
    if selected.is_empty() {
        return Err(RecorderError::NoMessages {
            path: opts.file.clone(),
            detail: if rec.messages.is_empty() {
                rec.truncation.clone().unwrap_or_default()
            } else {
                format!("none on the keys {:?}", opts.topics)
            },
        });
    }
    let t_first = selected.iter().map(|m| m.log_time).min().unwrap_or(0);
    let t0 = t_first + (opts.start_offset_s * 1e9) as u64;
    let start = selected.partition_point(|m| m.log_time < t0);
    let selected = &selected[start.min(selected.len())..];
    if selected.is_empty() {
        return Err(RecorderError::Invalid(format!(
            "start offset {} s is past the end of the recording ({:.3} s)",
            opts.start_offset_s,
            rec.duration_s()
        )));
    }

    let node = Node::open(&opts.node_name, &opts.net)?;
    let mut publishers = BTreeMap::new();
    for m in selected {
        if publishers.contains_key(&*m.topic) {
            continue;
        }
        let mut b = node
            .session()
            .declare_publisher(m.topic.to_string())
            .congestion_control(CongestionControl::Block);
        if Topic::from_key(&m.topic).is_some_and(|t| t.is_control_path()) {
            b = b.priority(Priority::RealTime).express(true);
        }
        let p = b.wait().map_err(RecorderError::Zenoh)?;
        publishers.insert(m.topic.to_string(), p);
    }
    let deadline = Instant::now() + opts.wait_for_subscribers;
    loop {
        let unmatched: Vec<&String> = publishers
            .iter()
            .filter(|(_, p)| {
                !p.matching_status()
                    .wait()
                    .map(|s| s.matching())
                    .unwrap_or(false)
            })
            .map(|(k, _)| k)
            .collect();
        if unmatched.is_empty() {
            break;
        }
        if Instant::now() >= deadline || stop.load(Ordering::Relaxed) {
            tracing::info!(keys = ?unmatched, "no subscriber yet; replaying anyway");
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }

    let mut report = ReplayReport {
        recording: rec.describe(),
        complete: rec.complete,
        ..Default::default()
    };
    let wall0 = Instant::now();
    'passes: loop {
        report.passes += 1;
        let pass0 = Instant::now();
        let first = selected[0].log_time;
        for m in selected {
            let due = Duration::from_nanos(
                ((m.log_time.saturating_sub(first)) as f64 / opts.rate) as u64,
            );
            loop {
                if stop.load(Ordering::Relaxed) {
                    report.stopped = true;
                    break 'passes;
                }
                let now = pass0.elapsed();
                if now >= due {
                    break;
                }
                std::thread::sleep((due - now).min(Duration::from_millis(50)));
            }
            let p = &publishers[&*m.topic];
            p.put(rec.payload(m).into_owned())
                .wait()
                .map_err(RecorderError::Zenoh)?;
            report.published += 1;
            *report.per_topic.entry(m.topic.to_string()).or_default() += 1;
        }
        if !opts.looping {
            break;
        }
    }
    report.wall_s = wall0.elapsed().as_secs_f64();
    drop(publishers);
    let _ = node.close();
    Ok(report)
}
