//! The command line of the live view: `footfall-view` and `footfall view` run [`run`] with
//! [`Args`].

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Parser;
use footfall_msgs::NodeArgs;

use crate::ViewConfig;

/// The live view: every footfall topic and a 3D scene of the walk, for the Foxglove app.
#[derive(Parser, Debug, Clone)]
#[command(
    name = "footfall-view",
    about = "The live view: every footfall topic and a 3D scene of the walk, served to Foxglove",
    long_about = "The live view: serves the Foxglove WebSocket protocol on --listen HOST:PORT \
(default 127.0.0.1:8765) and forwards every footfall/<robot>/** topic as a channel named by its \
key, with message encoding cdr and the message type's ros2msg schema (package footfall_msgs, the \
schemas the recorder writes), advertised when its first message arrives; invalid messages are \
counted, logged and dropped. It also draws the walk as a foxglove.SceneUpdate on \
footfall/<robot>/view/scene: the walker's links from robot/state (its true pose from sim/truth, \
pale), the true terrain (--terrain, else the file the simulated robot announces), perception's \
mapped terrain, the current plan's footholds and the last scan's rays; frame `walker` \
(footfall/<robot>/view/tf) follows the hip.\n\n\
Open the printed address in Foxglove (Open connection > Foxglove WebSocket) and import the \
layout deploy/foxglove/footfall.json (the scene, energy and plan time). The view is a zenoh peer \
like every node (multicast scouting off): connect it to the stack's nodes with --connect, or \
listen with --zenoh-listen where the nodes connect (footfall sim --peer). `footfall sim --view` \
starts it with the stack and waits for Foxglove before walking.\n\n\
Examples:\n  \
footfall sim --view                                   # the stack and the view; open ws://127.0.0.1:8765\n  \
footfall view --zenoh-listen tcp/127.0.0.1:7450 &  footfall sim --peer tcp/127.0.0.1:7450\n  \
footfall-view --listen 0.0.0.0:8765 --robot biped --connect tls/biped.local:7447 --config view.json5"
)]
pub struct Args {
    /// Where Foxglove connects: the WebSocket server's HOST:PORT [default: 127.0.0.1:8765].
    #[arg(long, value_name = "HOST:PORT")]
    pub listen: Option<String>,
    /// The true terrain to draw (TOML) [default: the file the simulated robot announces in its
    /// configuration, when this machine can read it].
    #[arg(long, value_name = "FILE")]
    pub terrain: Option<PathBuf>,
    /// JSON5 configuration file (`listen`, `terrain`, `scene_hz`, `net`; every field optional,
    /// the flags override it).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Robot name: forwards footfall/<robot>/** (default `sim`).
    #[arg(long)]
    pub robot: Option<String>,
    /// Zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeat for each node).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7450 (repeat for several).
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_listen: Vec<String>,
}

impl Args {
    /// The configuration: the file (or the defaults), then the flags on top.
    pub fn config(&self) -> anyhow::Result<ViewConfig> {
        let node = NodeArgs {
            config: self.config.clone(),
            robot: self.robot.clone(),
            listen: self.zenoh_listen.clone(),
            connect: self.connect.clone(),
            clock: None,
        };
        let mut cfg: ViewConfig = node.load()?;
        if let Some(l) = &self.listen {
            cfg.listen.clone_from(l);
        }
        if let Some(t) = &self.terrain {
            cfg.terrain = Some(t.clone());
        }
        Ok(cfg)
    }
}

/// Serve until Ctrl-C or SIGTERM; prints the address to open on stdout.
pub fn run(a: Args) -> anyhow::Result<()> {
    footfall_msgs::process::init_logging();
    let stop = footfall_msgs::process::stop_on_signal().context("installing the Ctrl-C handler")?;
    let cfg = a.config()?;
    let counts = crate::run(&cfg, &stop, |v| {
        println!("open {} in Foxglove", v.url());
    })?;
    tracing::info!(?counts, "stopped");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_flags_make_the_configuration() {
        Args::command().debug_assert();
        let a = Args::try_parse_from([
            "footfall-view",
            "--listen",
            "0.0.0.0:9000",
            "--robot",
            "biped",
            "--connect",
            "tcp/127.0.0.1:7447",
        ])
        .unwrap();
        let c = a.config().unwrap();
        assert_eq!(c.listen, "0.0.0.0:9000");
        assert_eq!(c.net.robot, "biped");
        assert_eq!(c.net.connect, vec!["tcp/127.0.0.1:7447".to_string()]);
        let d = Args::try_parse_from(["footfall-view"])
            .unwrap()
            .config()
            .unwrap();
        assert_eq!(d, ViewConfig::default());
    }
}
