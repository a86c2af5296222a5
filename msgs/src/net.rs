//! Typed publishers and subscribers over zenoh (the synchronous API), with liveliness.
//!
//! - A [`Node`] is one zenoh session with the node's liveliness token
//!   `footfall/<robot>/alive/<node>`.
//! - [`Publisher::publish`] stamps the header (time of validity, sequence number, source) and
//!   sends CDR; control-path topics go out at real-time priority and are dropped rather than
//!   queued when the link is congested.
//! - [`Subscriber`] decodes and validates every sample as it arrives, before it is queued: an
//!   invalid one is counted, logged with its key and reason, and dropped without taking a slot,
//!   so garbage on a topic cannot evict valid messages. Control-path subscribers keep only the
//!   newest valid messages (drop-oldest, [`CONTROL_DEPTH`]): a late plan is worth nothing once a
//!   newer one has arrived; the others queue up to [`FIFO_DEPTH`] and then hold the sender back.

use std::collections::VecDeque;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use zenoh::handlers::{FifoChannel, FifoChannelHandler};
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
    Zenoh(#[source] zenoh::Error),
    #[error("configuration as JSON")]
    ConfigJson(#[source] serde_json::Error),
    #[error("starting the thread that announces the configuration")]
    Thread(#[source] std::io::Error),
}

fn z(e: zenoh::Error) -> NetError {
    NetError::Zenoh(e)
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

    /// A typed subscriber on `topic`: samples are decoded and validated on arrival (on zenoh's
    /// thread) and only valid messages are queued.
    pub fn subscriber<M: Message + Send + 'static>(
        &self,
        topic: Topic,
    ) -> Result<Subscriber<M>, NetError> {
        let key = topic.key(&self.robot);
        let (depth, drop_oldest) = if topic.is_control_path() {
            (CONTROL_DEPTH, true)
        } else {
            (FIFO_DEPTH, false)
        };
        let queue = Arc::new(Queue {
            items: Mutex::new(VecDeque::new()),
            arrived: Condvar::new(),
            space: Condvar::new(),
            depth,
            drop_oldest,
            closed: AtomicBool::new(false),
        });
        let counts = Arc::new(Counts::default());
        let (q, c) = (queue.clone(), counts.clone());
        let inner = self
            .session
            .declare_subscriber(key.clone())
            .callback(move |s: Sample| {
                let bytes = s.payload().to_bytes();
                match decode::<M>(&bytes) {
                    Ok(m) => {
                        c.received.fetch_add(1, Ordering::Relaxed);
                        q.push(m);
                    }
                    Err(e) => reject::<M>(&c, s.key_expr().as_str(), &e),
                }
            })
            .wait()
            .map_err(z)?;
        Ok(Subscriber {
            queue,
            _inner: inner,
            key,
            counts,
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
            .map_err(NetError::Thread)?;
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

/// Received and dropped message counts of one subscriber.
#[derive(Debug, Default)]
pub struct Counts {
    pub received: AtomicU64,
    pub invalid: AtomicU64,
}

/// Logs an invalid message: the first, then every 1000th (a flood must not flood the log too).
fn reject<M: Message>(counts: &Counts, key: &str, e: &Invalid) {
    count_invalid(counts, key, M::TYPE_NAME, e);
}

/// Counts an invalid message of type `type_name` received on `key` and logs it with its key and
/// reason: the first, then every 1000th. For a subscriber that decodes samples itself.
pub fn count_invalid(counts: &Counts, key: &str, type_name: &str, e: &Invalid) {
    let n = counts.invalid.fetch_add(1, Ordering::Relaxed) + 1;
    if n == 1 || n.is_multiple_of(1000) {
        tracing::warn!(key, reason = %e, dropped = n, "invalid {type_name} dropped");
    }
}

/// The valid messages waiting for a subscriber's reader.
struct Queue<M> {
    items: Mutex<VecDeque<M>>,
    arrived: Condvar,
    space: Condvar,
    depth: usize,
    /// Full: drop the oldest (control path), or hold the sender until there is room.
    drop_oldest: bool,
    /// The reader is gone: a held sender lets go.
    closed: AtomicBool,
}

impl<M> Queue<M> {
    fn lock(&self) -> std::sync::MutexGuard<'_, VecDeque<M>> {
        self.items.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn push(&self, m: M) {
        let mut items = self.lock();
        while items.len() >= self.depth {
            if self.drop_oldest {
                items.pop_front();
            } else if self.closed.load(Ordering::Relaxed) {
                return;
            } else {
                items = self
                    .space
                    .wait_timeout(items, Duration::from_millis(100))
                    .unwrap_or_else(|p| p.into_inner())
                    .0;
            }
        }
        items.push_back(m);
        self.arrived.notify_one();
    }

    fn pop(&self) -> Option<M> {
        let m = self.lock().pop_front();
        if m.is_some() {
            self.space.notify_one();
        }
        m
    }

    fn pop_until(&self, end: Instant) -> Option<M> {
        let mut items = self.lock();
        loop {
            if let Some(m) = items.pop_front() {
                self.space.notify_one();
                return Some(m);
            }
            let now = Instant::now();
            if now >= end {
                return None;
            }
            items = self
                .arrived
                .wait_timeout(items, end - now)
                .unwrap_or_else(|p| p.into_inner())
                .0;
        }
    }
}

/// A typed subscriber that validates every sample before queueing it.
pub struct Subscriber<M> {
    queue: Arc<Queue<M>>,
    _inner: ZSubscriber<()>,
    key: String,
    counts: Arc<Counts>,
}

impl<M> Drop for Subscriber<M> {
    fn drop(&mut self) {
        self.queue.closed.store(true, Ordering::Relaxed);
        self.queue.space.notify_all();
    }
}

impl<M: Message> Subscriber<M> {
    /// The next valid message, if one is waiting.
    pub fn try_recv(&self) -> Option<M> {
        self.queue.pop()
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
        self.queue.pop_until(Instant::now() + timeout)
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
