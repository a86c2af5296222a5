//! `footfall-recorder`: record every footfall topic to MCAP, replay a recording, plot a walk.
//! All logic is in the library; this parses arguments, joins the mesh and waits for Ctrl-C.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use footfall_msgs::config::NetConfig;
use footfall_msgs::NodeArgs;
use footfall_recorder as rec;

#[derive(Parser)]
#[command(
    name = "footfall-recorder",
    about = "Record footfall's topics to MCAP, replay a recording onto the topics, plot a walk",
    long_about = "Record footfall's topics to MCAP, replay a recording onto the topics, plot a walk.\n\n\
Recordings are MCAP files with one channel per zenoh key, CDR messages and ros2msg schemas: \
Foxglove, ROS 2 tooling and Python's mcap-ros2-support read them without footfall.\n\n\
Examples:\n  \
footfall-recorder record --connect tcp/127.0.0.1:7447 --out walk.mcap\n  \
footfall-recorder info walk.mcap\n  \
footfall-recorder replay walk.mcap --rate 0.5 --topics 'footfall/sim/robot/**'\n  \
footfall-recorder report walk.mcap --out walk-report --terrain deploy/terrains/box.toml"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

/// How to join the zenoh mesh (peer mode, multicast scouting off unless asked for).
#[derive(Args, Clone)]
struct Net {
    /// --config here is a NetConfig file (JSON5: robot, mode, listen, connect, multicast,
    /// zenoh_config); the recorder has no clock of its own, so --clock is ignored.
    #[command(flatten)]
    node: NodeArgs,
    /// Shorthand for --connect tcp/127.0.0.1:PORT: a node on this machine (repeatable).
    #[arg(long, value_name = "PORT")]
    peer: Vec<u16>,
    /// A full zenoh configuration file (JSON5), e.g. with TLS for laptop + robot.
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<PathBuf>,
    /// Enable multicast scouting (off by default; loopback setups need none).
    #[arg(long)]
    multicast: bool,
    /// This node's name (its liveliness token footfall/<robot>/alive/<name>).
    #[arg(long)]
    name: Option<String>,
}

impl Net {
    fn config(&self) -> Result<NetConfig> {
        let mut c: NetConfig = self.node.load()?;
        c.connect
            .extend(self.peer.iter().map(|p| format!("tcp/127.0.0.1:{p}")));
        if self.zenoh_config.is_some() {
            c.zenoh_config.clone_from(&self.zenoh_config);
        }
        c.multicast |= self.multicast;
        Ok(c)
    }
}

#[derive(Subcommand)]
enum Cmd {
    /// Record footfall/** (or the given keys) to an MCAP file until Ctrl-C or SIGTERM.
    ///
    /// A chunk is flushed at least every second, so a crash loses at most the last second; Ctrl-C
    /// and SIGTERM finish the file with its summary and index. At the end it prints the messages
    /// received per key and the sequence gaps found in their headers.
    Record {
        #[command(flatten)]
        net: Net,
        /// Output file (with splitting: FILE-000.mcap, FILE-001.mcap, ...).
        #[arg(long, short, default_value = "footfall.mcap")]
        out: PathBuf,
        /// Key expressions to record (default footfall/**), e.g. 'footfall/sim/robot/*'.
        #[arg(long, num_args = 1..)]
        topics: Vec<String>,
        /// Start a new file once one reaches about this many bytes.
        #[arg(long, value_name = "BYTES")]
        split_size: Option<u64>,
        /// Start a new file after this many seconds.
        #[arg(long, value_name = "S")]
        split_duration: Option<f64>,
        /// Keys that name no footfall topic are recorded (without schema) unless this is given.
        #[arg(long)]
        skip_unknown: bool,
        /// Stop by itself after this many seconds.
        #[arg(long, value_name = "S")]
        duration: Option<f64>,
        /// Print the final report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Republish a recording on its keys with the recorded timing (scaled by --rate).
    ///
    /// An unfinished recording (the recorder was killed) replays what it holds; replay says
    /// where the file ends.
    Replay {
        #[command(flatten)]
        net: Net,
        file: PathBuf,
        /// Speed factor: 2 replays twice as fast, 0.5 at half speed.
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
        /// Start over at the end, until Ctrl-C.
        #[arg(long = "loop")]
        looping: bool,
        /// Key expressions to replay (default: all).
        #[arg(long, num_args = 1..)]
        topics: Vec<String>,
        /// Skip this many seconds of the recording's start.
        #[arg(long, value_name = "S", default_value_t = 0.0)]
        start_offset: f64,
        /// Wait at most this long for subscribers before the first message, s.
        #[arg(long, value_name = "S", default_value_t = 2.0)]
        wait: f64,
        #[arg(long)]
        json: bool,
    },
    /// Plot a walk from a recording: PNG and SVG figures and summary.txt in --out.
    ///
    /// Figures: walk (the robot as a stick figure at every touchdown over the true and the
    /// mapped terrain with the planned and executed footholds, after Fig 7.8, and below it the
    /// next three), position error (executed - planned foothold per step, Fig 7.10), energy per
    /// step, planning time per step with its deadline and misses; terrain (truth vs map);
    /// actuators (a 5-link's joint torques and rates against its modules' peak torque and top
    /// speed; empty, saying why, for other robots).
    Report {
        file: PathBuf,
        /// Output folder.
        #[arg(long, short)]
        out: PathBuf,
        /// The true terrain (TOML terrain file) for the walk, the terrain figure and the map
        /// error [default: the terrain file the recorded sim config names, if readable].
        #[arg(long, value_name = "FILE")]
        terrain: Option<PathBuf>,
        /// Robot whose keys to use (default: the one with the most messages).
        #[arg(long)]
        robot: Option<String>,
        /// Also write walk.gif: the robot walking, a frame every 0.1 s of sim time, in a window
        /// that follows it over the true terrain, the map then and the footholds.
        #[arg(long)]
        animate: bool,
        #[arg(long)]
        json: bool,
    },
    /// What a recording holds: channels, counts, and whether it was finished.
    Info {
        file: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Sustained messages/s and MB/s the recorder writes with zero loss on loopback.
    Bench {
        /// Seconds to publish for.
        #[arg(long, default_value_t = 3.0)]
        seconds: f64,
        #[arg(long)]
        json: bool,
    },
}

fn stop_flag() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    // the "termination" feature makes this handle SIGTERM and SIGHUP too
    ctrlc::set_handler(move || {
        if s.swap(true, Ordering::SeqCst) {
            // a second Ctrl-C: give up at once
            std::process::exit(130);
        }
    })
    .context("installing the Ctrl-C / SIGTERM handler")?;
    Ok(stop)
}

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "info,zenoh=warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Record {
            net,
            out,
            topics,
            split_size,
            split_duration,
            skip_unknown,
            duration,
            json,
        } => {
            let mut o = rec::RecordOptions::new(net.config()?, out);
            if let Some(n) = &net.name {
                o.node_name.clone_from(n);
            }
            o.topics = topics;
            o.split_size = split_size;
            o.split_duration = match split_duration {
                Some(s) if !(s.is_finite() && s > 0.0) => {
                    bail!("--split-duration {s}: must be a positive number of seconds")
                }
                s => s.map(Duration::from_secs_f64),
            };
            if skip_unknown {
                o.unknown_keys = rec::UnknownKeys::Skip;
            }
            let stop = stop_flag()?;
            if let Some(d) = duration {
                let s = stop.clone();
                std::thread::spawn(move || {
                    std::thread::sleep(Duration::from_secs_f64(d.max(0.0)));
                    s.store(true, Ordering::SeqCst);
                });
            }
            let r = rec::record(&o, &stop)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                print!("{}", r.table());
                for f in &r.files {
                    println!("wrote {}", f.display());
                }
            }
            if r.missing() > 0 {
                tracing::warn!(missing = r.missing(), "messages missing by sequence gaps");
            }
        }
        Cmd::Replay {
            net,
            file,
            rate,
            looping,
            topics,
            start_offset,
            wait,
            json,
        } => {
            let mut o = rec::ReplayOptions::new(net.config()?, file);
            if let Some(n) = &net.name {
                o.node_name.clone_from(n);
            }
            o.rate = rate;
            o.looping = looping;
            o.topics = topics;
            o.start_offset_s = start_offset;
            o.wait_for_subscribers = Duration::from_secs_f64(wait.max(0.0));
            let stop = stop_flag()?;
            let r = rec::replay(&o, &stop)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!("{}", r.recording);
                println!(
                    "published {} messages in {:.3} s ({} pass(es){})",
                    r.published,
                    r.wall_s,
                    r.passes,
                    if r.stopped { ", stopped" } else { "" }
                );
            }
        }
        Cmd::Report {
            file,
            out,
            terrain,
            robot,
            animate,
            json,
        } => {
            let mut o = rec::ReportOptions::new(file, out);
            o.terrain = terrain;
            o.robot = robot;
            o.animate = animate;
            let s = rec::report(&o)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&s)?);
            } else {
                print!("{}", s.text);
                for f in &s.files {
                    println!("wrote {}", f.display());
                }
            }
        }
        Cmd::Info { file, json } => {
            let r = rec::read_recording(&file)?;
            if json {
                let channels: Vec<_> = r
                    .channels
                    .values()
                    .map(|c| {
                        serde_json::json!({
                            "topic": c.topic, "messages": c.messages, "bytes": c.bytes,
                            "schema": c.schema.as_ref().map(|s| &s.0),
                        })
                    })
                    .collect();
                println!(
                    "{}",
                    serde_json::to_string_pretty(&serde_json::json!({
                        "file": r.path, "complete": r.complete, "truncation": r.truncation,
                        "messages": r.messages.len(), "duration_s": r.duration_s(),
                        "readable_bytes": r.readable_bytes, "file_bytes": r.file_bytes,
                        "channels": channels,
                    }))?
                );
            } else {
                println!("{}", r.describe());
                for c in r.channels.values() {
                    let schema = c
                        .schema
                        .as_ref()
                        .map(|s| s.0.as_str())
                        .unwrap_or("(no schema)");
                    println!("  {:<36} {:>8} msgs  {}", c.topic, c.messages, schema);
                }
            }
        }
        Cmd::Bench { seconds, json } => {
            let r = rec::bench_record(&rec::BenchOptions {
                seconds,
                ..Default::default()
            })?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!(
                    "recorded {} of {} messages in {:.2} s: {:.0} messages/s, {:.2} MB/s payload, {:.2} MB/s written, lost {}",
                    r.recorded, r.published, r.seconds, r.messages_per_s, r.payload_mb_per_s,
                    r.file_mb_per_s, r.lost
                );
            }
            if r.lost > 0 {
                bail!("{} messages lost", r.lost);
            }
        }
    }
    Ok(())
}
