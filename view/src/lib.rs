//! The live view (issue 16): a node that serves the Foxglove WebSocket protocol, so that the
//! Foxglove app shows a walk as it happens.
//!
//! - Every message on `footfall/<robot>/**` that names one of footfall's topics is validated
//!   ([`scene::decode_input`]; an invalid one is counted, logged with its key and reason, and
//!   dropped, as every node does) and forwarded as it arrived, on a channel named by its key
//!   (the same topic name as in an MCAP recording, so one Foxglove layout serves both), with
//!   message encoding `cdr` and the type's `ros2msg` schema from `footfall-msgs`
//!   ([`footfall_msgs::Topic::schema`], what the recorder writes). A channel is advertised when
//!   its first message arrives.
//! - A `foxglove.SceneUpdate` on `footfall/<robot>/view/scene` draws the walker's links from
//!   `robot/state`, its true pose from `sim/truth`, the true and the mapped terrain, the current
//!   plan's footholds and the last scan's rays ([`scene`]); a `foxglove.FrameTransform` on
//!   `footfall/<robot>/view/tf` moves frame `walker` with the hip, for a 3D panel that follows
//!   the walk (`deploy/foxglove/footfall.json` is such a layout).
//! - Like every node it announces its configuration on `footfall/<robot>/config`; its
//!   liveliness token is `footfall/<robot>/alive/view` (and `.../view/ready` once
//!   the server listens and the subscriber is declared); `.../view/client` is up while a
//!   Foxglove client is connected (`footfall sim --view` waits for it before the walk starts).
//!
//! The WebSocket subprotocol is the foxglove crate's: `foxglove.sdk.v1` (channel
//! advertisements with inline schemas), the messages of Foxglove's `foxglove.websocket.v1`
//! specification under the SDK's name; the crate refuses a client that offers only the old name.

pub mod cli;
pub mod scene;

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use footfall_model::terrain::{Terrain, TerrainError};
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{alive_key, count_invalid, Counts, NetError, Node};
use footfall_msgs::{Clock, Topic, MESSAGE_ENCODING, SCHEMA_ENCODING};
use foxglove::messages::{FrameTransform, SceneUpdate, Timestamp};
use foxglove::{Channel, Context, RawChannel, Schema, WebSocketServerHandle};
use serde::{Deserialize, Serialize};
use zenoh::liveliness::LivelinessToken;
use zenoh::sample::{Sample, SampleKind};
use zenoh::Wait;

use crate::scene::{decode_input, Scene};

/// Where the WebSocket server listens by default (Foxglove's own default port).
pub const DEFAULT_LISTEN: &str = "127.0.0.1:8765";
/// The view's node name (liveliness `footfall/<robot>/alive/view`).
pub const NODE_NAME: &str = "view";
/// The liveliness token, under `footfall/<robot>/alive/`, that is up while a client is connected.
pub const CLIENT_TOKEN: &str = "view/client";
/// The scene is sent again after this long without a change (a client that subscribes after
/// the walk has ended still sees where it ended).
pub const SCENE_REFRESH: Duration = Duration::from_secs(1);

/// The scene's topic for `robot`.
pub fn scene_topic(robot: &str) -> String {
    format!("footfall/{robot}/view/scene")
}

/// The walker frame's transform topic for `robot`.
pub fn tf_topic(robot: &str) -> String {
    format!("footfall/{robot}/view/tf")
}

/// The view's configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewConfig {
    /// The WebSocket server's `HOST:PORT` (port 0: any free port).
    pub listen: String,
    /// The true terrain to draw (TOML); `None`: the file the simulated robot announces in its
    /// configuration, when this machine can read it (an all-in-sim run).
    pub terrain: Option<PathBuf>,
    /// Scene updates per second at most (wall clock; the messages themselves are all forwarded).
    pub scene_hz: f64,
    pub net: NetConfig,
}

impl Default for ViewConfig {
    fn default() -> Self {
        ViewConfig {
            listen: DEFAULT_LISTEN.into(),
            terrain: None,
            scene_hz: 30.0,
            net: NetConfig::default(),
        }
    }
}

impl footfall_msgs::node::NodeConfig for ViewConfig {
    fn net_mut(&mut self) -> &mut NetConfig {
        &mut self.net
    }
    fn set_clock(&mut self, _clock: Clock) {}
}

/// Why the view could not start.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("listen address `{0}`: expected HOST:PORT, e.g. {DEFAULT_LISTEN}")]
    BadAddress(String),
    #[error("{addr} is already in use (another footfall view, or a Foxglove bridge?): choose another with --listen HOST:PORT")]
    PortInUse {
        addr: String,
        #[source]
        source: std::io::Error,
    },
    #[error("starting the WebSocket server on {addr}")]
    Server {
        addr: String,
        #[source]
        source: foxglove::FoxgloveError,
    },
    #[error("reading the terrain {}", path.display())]
    TerrainRead {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("terrain {}", path.display())]
    Terrain {
        path: PathBuf,
        #[source]
        source: TerrainError,
    },
    #[error("scene_hz {0}: must be positive")]
    SceneRate(f64),
    #[error(transparent)]
    Net(#[from] NetError),
    #[error("zenoh")]
    Zenoh(#[source] zenoh::Error),
}

/// What the view has passed on so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ViewCounts {
    /// Valid messages forwarded.
    pub forwarded: u64,
    /// Messages dropped as invalid.
    pub invalid: u64,
    /// Samples on keys that name no footfall topic (not forwarded: they have no schema).
    pub unknown: u64,
    /// Channels advertised for footfall's topics.
    pub channels: u64,
    /// Scene updates sent.
    pub scenes: u64,
}

/// What the zenoh callback and the view's loop share.
struct Shared {
    ctx: Arc<Context>,
    channels: Mutex<HashMap<String, Arc<RawChannel>>>,
    scene: Mutex<SceneState>,
    scene_channel: Channel<SceneUpdate>,
    tf_channel: Channel<FrameTransform>,
    counts: Counts,
    unknown: AtomicU64,
    scenes: AtomicU64,
    scene_period: Duration,
}

struct SceneState {
    scene: Scene,
    sent: Option<Instant>,
}

impl Shared {
    fn on_sample(&self, key: &str, bytes: &[u8]) {
        let Some(topic) = Topic::from_key(key) else {
            if self.unknown.fetch_add(1, Ordering::Relaxed) == 0 {
                tracing::info!(key, "not forwarded: the key names no footfall topic");
            }
            return;
        };
        let input = match decode_input(topic, bytes) {
            Ok(i) => i,
            Err(e) => return count_invalid(&self.counts, key, topic.type_name(), &e),
        };
        self.counts.received.fetch_add(1, Ordering::Relaxed);
        if let Some(ch) = self.channel(key, topic) {
            ch.log(bytes);
        }
        let mut s = self.scene.lock().unwrap_or_else(|p| p.into_inner());
        let moved = s.scene.on_input(&input);
        if moved && s.sent.is_none_or(|t| t.elapsed() >= self.scene_period) {
            self.send_scene(&mut s);
        }
    }

    /// The channel of `key`, advertised on first sight with the topic's schema.
    fn channel(&self, key: &str, topic: Topic) -> Option<Arc<RawChannel>> {
        let mut channels = self.channels.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(c) = channels.get(key) {
            return Some(c.clone());
        }
        let schema = Schema::new(
            topic.type_name(),
            SCHEMA_ENCODING,
            topic.schema().as_bytes(),
        );
        match self
            .ctx
            .channel_builder(key)
            .message_encoding(MESSAGE_ENCODING)
            .schema(schema)
            .build_raw()
        {
            Ok(c) => {
                tracing::info!(key, schema = topic.type_name(), "advertised");
                channels.insert(key.to_owned(), c.clone());
                Some(c)
            }
            Err(e) => {
                tracing::warn!(key, reason = %e, "cannot advertise the channel");
                None
            }
        }
    }

    fn send_scene(&self, s: &mut SceneState) {
        let now = Timestamp::now();
        if let Some(tf) = s.scene.walker_transform(now) {
            self.tf_channel.log(&tf);
        }
        self.scene_channel.log(&s.scene.update(now));
        s.sent = Some(Instant::now());
        self.scenes.fetch_add(1, Ordering::Relaxed);
    }
}

/// A running view: the WebSocket server, the zenoh session and its subscriber.
pub struct View {
    server: Option<WebSocketServerHandle>,
    node: Option<Node>,
    subscriber: Option<zenoh::pubsub::Subscriber<()>>,
    shared: Arc<Shared>,
    client_token: Option<LivelinessToken>,
    host: String,
}

/// `HOST:PORT` (a bracketed IPv6 host too) into its parts.
pub fn parse_listen(listen: &str) -> Result<(String, u16), ViewError> {
    let bad = || ViewError::BadAddress(listen.to_owned());
    let (host, port) = listen.rsplit_once(':').ok_or_else(bad)?;
    let host = host.trim_start_matches('[').trim_end_matches(']');
    if host.is_empty() {
        return Err(bad());
    }
    Ok((host.to_owned(), port.parse().map_err(|_| bad())?))
}

impl View {
    /// Listen for Foxglove on `cfg.listen`, open the zenoh session and forward
    /// `footfall/<robot>/**`. Fails cleanly when the address is taken.
    pub fn start(cfg: &ViewConfig) -> Result<View, ViewError> {
        let (host, port) = parse_listen(&cfg.listen)?;
        if !(cfg.scene_hz > 0.0 && cfg.scene_hz.is_finite()) {
            return Err(ViewError::SceneRate(cfg.scene_hz));
        }
        let terrain = match &cfg.terrain {
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|source| ViewError::TerrainRead {
                    path: p.clone(),
                    source,
                })?;
                Some(
                    Terrain::from_toml_str(&text).map_err(|source| ViewError::Terrain {
                        path: p.clone(),
                        source,
                    })?,
                )
            }
            None => None,
        };
        let robot = cfg.net.robot.clone();
        let ctx = Context::new();
        let mut info = HashMap::new();
        info.insert("robot".to_owned(), robot.clone());
        let server = ctx
            .websocket_server()
            .name("footfall-view")
            .server_info(info)
            .bind(host.clone(), port)
            .start_blocking()
            .map_err(|source| match source {
                foxglove::FoxgloveError::Bind(e) if e.kind() == std::io::ErrorKind::AddrInUse => {
                    ViewError::PortInUse {
                        addr: cfg.listen.clone(),
                        source: e,
                    }
                }
                source => ViewError::Server {
                    addr: cfg.listen.clone(),
                    source,
                },
            })?;
        let shared = Arc::new(Shared {
            scene_channel: ctx.channel_builder(scene_topic(&robot)).build(),
            tf_channel: ctx.channel_builder(tf_topic(&robot)).build(),
            ctx,
            channels: Mutex::new(HashMap::new()),
            scene: Mutex::new(SceneState {
                scene: Scene::new(terrain),
                sent: None,
            }),
            counts: Counts::default(),
            unknown: AtomicU64::new(0),
            scenes: AtomicU64::new(0),
            scene_period: Duration::from_secs_f64(1.0 / cfg.scene_hz),
        });
        let mut node = Node::open(NODE_NAME, &cfg.net)?;
        node.announce_config(cfg)?;
        let s = shared.clone();
        let subscriber = node
            .session()
            .declare_subscriber(format!("footfall/{robot}/**"))
            .callback(move |sample: Sample| {
                if sample.kind() == SampleKind::Put {
                    s.on_sample(sample.key_expr().as_str(), &sample.payload().to_bytes());
                }
            })
            .wait()
            .map_err(ViewError::Zenoh)?;
        node.declare_ready()?;
        let view = View {
            server: Some(server),
            node: Some(node),
            subscriber: Some(subscriber),
            shared,
            client_token: None,
            host,
        };
        tracing::info!(url = %view.url(), robot, "serving the Foxglove WebSocket protocol");
        Ok(view)
    }

    /// The address to open in Foxglove: `ws://HOST:PORT` (the port actually bound).
    pub fn url(&self) -> String {
        let port = self.server.as_ref().map_or(0, |s| s.port());
        if self.host.contains(':') {
            format!("ws://[{}]:{port}", self.host)
        } else {
            format!("ws://{}:{port}", self.host)
        }
    }

    /// The port the WebSocket server listens on.
    pub fn port(&self) -> u16 {
        self.server.as_ref().map_or(0, |s| s.port())
    }

    /// Foxglove clients connected now.
    pub fn clients(&self) -> usize {
        self.server.as_ref().map_or(0, |s| s.client_count())
    }

    /// The keys advertised so far (one channel each), sorted.
    pub fn topics(&self) -> Vec<String> {
        let mut keys: Vec<String> = self
            .shared
            .channels
            .lock()
            .map(|c| c.keys().cloned().collect())
            .unwrap_or_default();
        keys.sort();
        keys
    }

    pub fn counts(&self) -> ViewCounts {
        let channels = self.shared.channels.lock().map_or(0, |c| c.len() as u64);
        ViewCounts {
            forwarded: self.shared.counts.received.load(Ordering::Relaxed),
            invalid: self.shared.counts.invalid.load(Ordering::Relaxed),
            unknown: self.shared.unknown.load(Ordering::Relaxed),
            channels,
            scenes: self.shared.scenes.load(Ordering::Relaxed),
        }
    }

    /// Housekeeping, a few times a second: the client token follows the connected clients; a
    /// scene unchanged for [`SCENE_REFRESH`] is sent again.
    pub fn tick(&mut self) {
        let clients = self.clients();
        if clients > 0 && self.client_token.is_none() {
            if let Some(node) = &self.node {
                let key = alive_key(node.robot(), CLIENT_TOKEN);
                match node.session().liveliness().declare_token(key).wait() {
                    Ok(t) => self.client_token = Some(t),
                    Err(e) => tracing::warn!(reason = %e, "declaring the client token"),
                }
            }
            tracing::info!(clients, "a Foxglove client connected");
        } else if clients == 0 && self.client_token.is_some() {
            self.client_token = None;
            tracing::info!("no Foxglove client connected");
        }
        let mut s = self.shared.scene.lock().unwrap_or_else(|p| p.into_inner());
        if s.sent.is_none_or(|t| t.elapsed() >= SCENE_REFRESH) {
            self.shared.send_scene(&mut s);
        }
    }

    /// Stop forwarding, close the clients' connections and the session.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        if let Some(s) = self.subscriber.take() {
            let _ = s.undeclare().wait();
        }
        self.client_token = None;
        if let Some(server) = self.server.take() {
            server.stop().wait_blocking();
        }
        if let Some(n) = self.node.take() {
            let _ = n.close();
        }
    }
}

impl Drop for View {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// Run the view until `stop` is set (Ctrl-C, SIGTERM); `on_start` is told once it serves.
pub fn run(
    cfg: &ViewConfig,
    stop: &AtomicBool,
    on_start: impl FnOnce(&View),
) -> Result<ViewCounts, ViewError> {
    let mut view = View::start(cfg)?;
    on_start(&view);
    while !stop.load(Ordering::Relaxed) {
        view.tick();
        std::thread::sleep(Duration::from_millis(50));
    }
    let counts = view.counts();
    view.stop();
    Ok(counts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn listen_addresses_parse_or_say_what_they_expect() {
        assert_eq!(
            parse_listen("127.0.0.1:8765").unwrap(),
            ("127.0.0.1".into(), 8765)
        );
        assert_eq!(parse_listen("[::1]:0").unwrap(), ("::1".into(), 0));
        for bad in ["8765", "localhost", ":80", "host:port", "h:70000"] {
            let e = parse_listen(bad).unwrap_err().to_string();
            assert!(e.contains("HOST:PORT"), "{bad}: {e}");
        }
    }

    #[test]
    fn the_default_configuration_listens_where_foxglove_looks() {
        let c = ViewConfig::default();
        assert_eq!(c.listen, "127.0.0.1:8765");
        assert_eq!(c.net.robot, "sim");
        assert!(!c.net.multicast);
    }
}
