//! What every node shares: the clock it runs on, the command-line flags common to all node
//! binaries, and the way a configuration file plus those flags become the node's configuration.
//!
//! A node binary flattens [`NodeArgs`] into its own clap arguments, turns them into its public
//! serde `Config` with [`NodeArgs::load`] (the file, or the config's `Default`, with the flags
//! on top), then calls its library's `run(config, stop)`.

use std::path::PathBuf;

use serde::{de::DeserializeOwned, Deserialize, Serialize};

use crate::config::{self, ConfigError, NetConfig};

/// Which clock drives a node.
///
/// - `lockstep`: the session waits for what it needs (the robot for its plan, the planner for the
///   map of exactly the scans before a touchdown, perception publishes after every scan). Runs
///   are deterministic and independent of the machine's speed.
/// - `realtime`: nobody waits; the planner has a deadline and the robot takes whatever plan has
///   arrived. What a robot does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Clock {
    #[default]
    Lockstep,
    Realtime,
}

impl Clock {
    pub fn name(self) -> &'static str {
        match self {
            Clock::Lockstep => "lockstep",
            Clock::Realtime => "realtime",
        }
    }
}

impl std::fmt::Display for Clock {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Clock {
    type Err = String;
    fn from_str(s: &str) -> Result<Clock, String> {
        match s {
            "lockstep" => Ok(Clock::Lockstep),
            "realtime" => Ok(Clock::Realtime),
            other => Err(format!("clock `{other}`: expected lockstep or realtime")),
        }
    }
}

/// A node's configuration: serde, with `Default` as the one source of defaults, holding the
/// zenoh session settings and the clock.
pub trait NodeConfig: Serialize + DeserializeOwned + Default {
    /// The zenoh session settings.
    fn net_mut(&mut self) -> &mut NetConfig;
    /// Set the clock (nodes without one ignore it).
    fn set_clock(&mut self, clock: Clock);
}

/// A bare session configuration is a node configuration too (the recorder's: it has no clock).
impl NodeConfig for NetConfig {
    fn net_mut(&mut self) -> &mut NetConfig {
        self
    }
    fn set_clock(&mut self, _clock: Clock) {}
}

/// The flags every node binary has; `#[command(flatten)]` them into its arguments.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct NodeArgs {
    /// JSON5 configuration file (every field optional; the flags below override it). The
    /// examples in deploy/config/ list every field with its default.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Robot name: every key is footfall/<robot>/... (default `sim`).
    #[arg(long)]
    pub robot: Option<String>,
    /// Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeat for several).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Zenoh endpoint to connect to, e.g. tcp/192.168.1.20:7447 (repeat for several).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// lockstep (wait for what each step needs: deterministic) or realtime (nobody waits).
    #[arg(long, value_enum)]
    pub clock: Option<Clock>,
}

impl NodeArgs {
    /// The configuration: the file (or `T::default()`), then these flags on top.
    pub fn load<T: NodeConfig>(&self) -> Result<T, ConfigError> {
        let mut cfg: T = match &self.config {
            Some(p) => config::load(p)?,
            None => T::default(),
        };
        self.apply(&mut cfg);
        Ok(cfg)
    }

    /// Put the flags that were given over `cfg`.
    pub fn apply<T: NodeConfig>(&self, cfg: &mut T) {
        if let Some(c) = self.clock {
            cfg.set_clock(c);
        }
        let net = cfg.net_mut();
        if let Some(r) = &self.robot {
            net.robot.clone_from(r);
        }
        net.override_endpoints(self.listen.clone(), self.connect.clone());
    }
}
