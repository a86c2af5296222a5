//! Typed publishers and subscribers over zenoh (the synchronous API), with liveliness.
//!
//! - A [`Node`] is one zenoh session with the node's liveliness token
//!   `footfall/<robot>/alive/<node>`.
//! - [`Publisher::publish`] stamps the header (time of validity, sequence number, source) and
//!   sends CDR; control-path topics go out at real-time priority and are dropped rather than
//!   queued when the link is congested.
//! - [`Subscriber`] decodes and validates every sample: an invalid one is counted, logged with
//!   its key and reason, and dropped. Control-path subscribers keep only the newest samples
//!   (drop-oldest ring buffer): a late plan is worth nothing once a newer one has arrived.

use std::marker::PhantomData;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use zenoh::handlers::{FifoChannel, FifoChannelHandler, RingChannel, RingChannelHandler};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber as ZSubscriber;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::{Sample, SampleKind};
use zenoh::Wait;

use crate::config::{ConfigError, NetConfig};
use crate::{decode, encode, Invalid, Message, Topic};

/// Depth of the drop-oldest buffer of control-path subscribers.
pub const CONTROL_DEPTH: usize = 8;
/// Depth of the FIFO of other subscribers.
pub const FIFO_DEPTH: usize = 4096;

#[derive(Debug, thiserror::Error)]
pub enum NetError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error("configuration as JSON")]
    ConfigJson(#[source] serde_json::Error),
}

fn z(e: zenoh::Error) -> NetError {
    NetError::Zenoh(e.to_string())
}

/// One node's zenoh session.
pub struct Node {
    session: zenoh::Session,
    robot: String,
    name: String,
    _token: LivelinessToken,
    ready: Option<LivelinessToken>,
    announcer: Option<Announcer>,
}

/// The thread that republishes a node's configuration; stops and joins when dropped.
struct Announcer {
    stop: Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Drop for Announcer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// How often a node republishes its configuration.
pub const CONFIG_PERIOD: Duration = Duration::from_secs(1);

impl Node {
    /// Open the session and declare the node's liveliness token.
    pub fn open(name: &str, net: &NetConfig) -> Result<Node, NetError> {
        let session = zenoh::open(net.zenoh()?).wait().map_err(z)?;
        let token = session
            .liveliness()
            .declare_token(alive_key(&net.robot, name))
            .wait()
            .map_err(z)?;
        Ok(Node {
            session,
            robot: net.robot.clone(),
            name: name.to_owned(),
            _token: token,
            ready: None,
            announcer: None,
        })
    }

    pub fn robot(&self) -> &str {
        &self.robot
    }
    pub fn name(&self) -> &str {
        &self.name
    }
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    /// Declare `footfall/<robot>/alive/<node>/ready`: call it once the node's subscribers are
    /// declared, so whoever waits for it knows that what it publishes next is received.
    pub fn declare_ready(&mut self) -> Result<(), NetError> {
        let key = format!("{}/ready", alive_key(&self.robot, &self.name));
        self.ready = Some(
            self.session
                .liveliness()
                .declare_token(key)
                .wait()
                .map_err(z)?,
        );
        Ok(())
    }

    /// A typed publisher on `topic`.
    pub fn publisher<M: Message>(&self, topic: Topic) -> Result<Publisher<M>, NetError> {
        let key = topic.key(&self.robot);
        let mut b = self.session.declare_publisher(key.clone());
        if topic.is_control_path() {
            b = b
                .priority(Priority::RealTime)
                .congestion_control(CongestionControl::Drop)
                .express(true);
        } else {
            b = b.congestion_control(CongestionControl::Block);
        }
        Ok(Publisher {
            inner: b.wait().map_err(z)?,
            key,
            seq: 0,
            source: self.name.clone(),
            _m: PhantomData,
        })
    }

    /// A typed subscriber on `topic`.
    pub fn subscriber<M: Message>(&self, topic: Topic) -> Result<Subscriber<M>, NetError> {
        let key = topic.key(&self.robot);
        let b = self.session.declare_subscriber(key.clone());
        let rx = if topic.is_control_path() {
            Rx::Ring(b.with(RingChannel::new(CONTROL_DEPTH)).wait().map_err(z)?)
        } else {
            Rx::Fifo(b.with(FifoChannel::new(FIFO_DEPTH)).wait().map_err(z)?)
        };
        Ok(Subscriber {
            rx,
            key,
            counts: Arc::new(Counts::default()),
            _m: PhantomData,
        })
    }

    /// Put raw bytes on a key (tests and fault injection).
    pub fn put_raw(&self, key: &str, bytes: Vec<u8>) -> Result<(), NetError> {
        self.session.put(key, bytes).wait().map_err(z)
    }

    /// Watch the liveliness of another node of this robot.
    pub fn watch(&self, node: &str) -> Result<Liveliness, NetError> {
        let sub = self
            .session
            .liveliness()
            .declare_subscriber(alive_key(&self.robot, node))
            .history(true)
            .with(FifoChannel::new(64))
            .wait()
            .map_err(z)?;
        Ok(Liveliness { sub, alive: false })
    }

    /// Publish the node's configuration (`cfg` as JSON, every default filled in) on `config`
    /// now and every [`CONFIG_PERIOD`] until the node closes, so that a recorder that joins
    /// later still records it. Calling it again replaces the configuration announced.
    pub fn announce_config<C: serde::Serialize>(&mut self, cfg: &C) -> Result<(), NetError> {
        let json = serde_json::to_string(cfg).map_err(NetError::ConfigJson)?;
        self.announcer = None;
        let mut publisher = self.publisher::<crate::NodeConfig>(Topic::Config)?;
        let mut msg = crate::NodeConfig {
            node: self.name.clone(),
            json,
            ..Default::default()
        };
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name(format!("{}-config", self.name))
            .spawn(move || {
                // a recorder that is already up gets it at once, not a period later
                let end = std::time::Instant::now() + CONFIG_PERIOD;
                while !publisher.has_subscribers() && std::time::Instant::now() < end {
                    if flag.load(Ordering::Relaxed) {
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(10));
                }
                loop {
                    if publisher.publish(&mut msg, 0).is_err() {
                        return;
                    }
                    let next = std::time::Instant::now() + CONFIG_PERIOD;
                    while std::time::Instant::now() < next {
                        if flag.load(Ordering::Relaxed) {
                            return;
                        }
                        std::thread::sleep(Duration::from_millis(20));
                    }
                }
            })
            .map_err(|e| NetError::Zenoh(format!("starting the config thread: {e}")))?;
        self.announcer = Some(Announcer {
            stop,
            thread: Some(thread),
        });
        Ok(())
    }

    /// Close the session (undeclares everything).
    pub fn close(mut self) -> Result<(), NetError> {
        self.announcer = None;
        self.session.close().wait().map_err(z)
    }
}

/// `footfall/<robot>/alive/<node>`.
pub fn alive_key(robot: &str, node: &str) -> String {
    format!("footfall/{robot}/alive/{node}")
}

/// Whether a watched node is up, from its liveliness token.
pub struct Liveliness {
    sub: ZSubscriber<FifoChannelHandler<Sample>>,
    alive: bool,
}

impl Liveliness {
    /// Process liveliness changes; true while the node's token is present.
    pub fn alive(&mut self) -> bool {
        while let Ok(Some(s)) = self.sub.try_recv() {
            self.alive = s.kind() == SampleKind::Put;
        }
        self.alive
    }

    /// Wait until the node is up, at most `timeout`.
    pub fn wait_alive(&mut self, timeout: Duration) -> bool {
        let end = std::time::Instant::now() + timeout;
        while !self.alive() {
            let now = std::time::Instant::now();
            if now >= end {
                return false;
            }
            if let Ok(Some(s)) = self.sub.recv_timeout(end - now) {
                self.alive = s.kind() == SampleKind::Put;
            }
        }
        true
    }
}

/// A typed publisher.
pub struct Publisher<M> {
    inner: zenoh::pubsub::Publisher<'static>,
    key: String,
    seq: u64,
    source: String,
    _m: PhantomData<M>,
}

impl<M: Message> Publisher<M> {
    /// Stamp the header (time of validity `stamp_ns`, the next sequence number, this node as the
    /// source) and publish.
    pub fn publish(&mut self, msg: &mut M, stamp_ns: u64) -> Result<(), NetError> {
        let h = msg.header_mut();
        h.stamp_ns = stamp_ns;
        h.seq = self.seq;
        h.source.clone_from(&self.source);
        self.seq += 1;
        self.inner.put(encode(msg)).wait().map_err(z)
    }

    pub fn key(&self) -> &str {
        &self.key
    }

    /// Whether some subscriber matches this publisher's key.
    pub fn has_subscribers(&self) -> bool {
        self.inner
            .matching_status()
            .wait()
            .map(|m| m.matching())
            .unwrap_or(false)
    }

    /// Wait at most `timeout` for a matching subscriber; true when there is one.
    pub fn wait_for_subscribers(&self, timeout: Duration) -> bool {
        let end = std::time::Instant::now() + timeout;
        while !self.has_subscribers() {
            if std::time::Instant::now() >= end {
                return false;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        true
    }

    /// The sequence number the next message will carry.
    pub fn next_seq(&self) -> u64 {
        self.seq
    }
}

enum Rx {
    Ring(ZSubscriber<RingChannelHandler<Sample>>),
    Fifo(ZSubscriber<FifoChannelHandler<Sample>>),
}

/// Received and dropped message counts of one subscriber.
#[derive(Debug, Default)]
pub struct Counts {
    pub received: AtomicU64,
    pub invalid: AtomicU64,
}

/// A typed subscriber that validates every sample.
pub struct Subscriber<M> {
    rx: Rx,
    key: String,
    counts: Arc<Counts>,
    _m: PhantomData<M>,
}

impl<M: Message> Subscriber<M> {
    fn accept(&self, s: Sample) -> Option<M> {
        let bytes = s.payload().to_bytes();
        match decode::<M>(&bytes) {
            Ok(m) => {
                self.counts.received.fetch_add(1, Ordering::Relaxed);
                Some(m)
            }
            Err(e) => {
                self.reject(s.key_expr().as_str(), &e);
                None
            }
        }
    }

    fn reject(&self, key: &str, e: &Invalid) {
        let n = self.counts.invalid.fetch_add(1, Ordering::Relaxed) + 1;
        tracing::warn!(key, reason = %e, dropped = n, "invalid {} dropped", M::TYPE_NAME);
    }

    fn raw_try(&self) -> Option<Sample> {
        match &self.rx {
            Rx::Ring(r) => r.try_recv().ok().flatten(),
            Rx::Fifo(r) => r.try_recv().ok().flatten(),
        }
    }

    fn raw_timeout(&self, d: Duration) -> Option<Sample> {
        match &self.rx {
            Rx::Ring(r) => r.recv_timeout(d).ok().flatten(),
            Rx::Fifo(r) => r.recv_timeout(d).ok().flatten(),
        }
    }

    /// The next valid message, if one is waiting.
    pub fn try_recv(&self) -> Option<M> {
        while let Some(s) = self.raw_try() {
            if let Some(m) = self.accept(s) {
                return Some(m);
            }
        }
        None
    }

    /// Every valid message waiting, oldest first.
    pub fn drain(&self) -> Vec<M> {
        std::iter::from_fn(|| self.try_recv()).collect()
    }

    /// The newest valid message among those waiting.
    pub fn latest(&self) -> Option<M> {
        let mut last = None;
        while let Some(m) = self.try_recv() {
            last = Some(m);
        }
        last
    }

    /// Wait at most `timeout` for the next valid message.
    pub fn recv_timeout(&self, timeout: Duration) -> Option<M> {
        let end = std::time::Instant::now() + timeout;
        loop {
            if let Some(m) = self.try_recv() {
                return Some(m);
            }
            let now = std::time::Instant::now();
            if now >= end {
                return None;
            }
            let s = self.raw_timeout(end - now)?;
            if let Some(m) = self.accept(s) {
                return Some(m);
            }
        }
    }

    pub fn key(&self) -> &str {
        &self.key
    }
    pub fn received(&self) -> u64 {
        self.counts.received.load(Ordering::Relaxed)
    }
    pub fn invalid(&self) -> u64 {
        self.counts.invalid.load(Ordering::Relaxed)
    }
    /// Shared handle on the counts (for a node's status line).
    pub fn counts(&self) -> Arc<Counts> {
        self.counts.clone()
    }
}

/// A free TCP port on 127.0.0.1 (bind to port 0 and release it), for tests and `footfall sim`.
pub fn free_port() -> std::io::Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0")?;
    Ok(l.local_addr()?.port())
}
