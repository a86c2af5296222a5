//! Recording: a zenoh callback hands every sample to an unbounded queue; one writer thread
//! writes MCAP from it, so a slow disk delays the file but never drops a message.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{alive_key, Node};
use footfall_msgs::{Header, Topic, CDR_LE, MESSAGE_ENCODING, SCHEMA_ENCODING};
use zenoh::Wait;

use crate::{io_err, now_ns, RecorderError};

/// What to do with samples on keys that name no footfall topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UnknownKeys {
    /// Record them on a channel without a schema (schema id 0), bytes as received.
    #[default]
    Record,
    /// Leave them out (they are still counted in the report).
    Skip,
}

/// What and where to record.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    pub net: NetConfig,
    /// The recorder's node name (liveliness token `footfall/<robot>/alive/<name>`; once its
    /// subscribers are declared it also declares `.../alive/<name>/ready`).
    pub node_name: String,
    /// The output file; with splitting, `<stem>-000.<ext>`, `<stem>-001.<ext>`, ...
    pub out: PathBuf,
    /// Key expressions to record; empty records `footfall/**`.
    pub topics: Vec<String>,
    /// Start a new file once this one reaches about this many bytes (within one chunk).
    pub split_size: Option<u64>,
    /// Start a new file after this much receive time.
    pub split_duration: Option<Duration>,
    /// Close the open chunk at least this often, so a crash loses at most this much.
    pub flush_interval: Duration,
    /// Close a chunk once it holds this many uncompressed bytes.
    pub chunk_size: u64,
    pub unknown_keys: UnknownKeys,
}

impl RecordOptions {
    pub fn new(net: NetConfig, out: impl Into<PathBuf>) -> RecordOptions {
        RecordOptions {
            net,
            node_name: "recorder".into(),
            out: out.into(),
            topics: Vec::new(),
            split_size: None,
            split_duration: None,
            flush_interval: Duration::from_secs(1),
            chunk_size: 768 * 1024,
            unknown_keys: UnknownKeys::Record,
        }
    }
}

/// Counts of one key.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct TopicStats {
    /// The message type, when the key names a footfall topic.
    pub type_name: Option<String>,
    pub received: u64,
    pub bytes: u64,
    /// Places where header.seq jumped forward by more than one (per publishing source).
    pub gaps: u64,
    /// Messages missing by those jumps.
    pub missing: u64,
    /// Messages whose seq did not increase (a restarted publisher, or reordering).
    pub out_of_order: u64,
    /// Messages without a decodable footfall header (no sequence number to check).
    pub no_header: u64,
    /// Distinct header.source values.
    pub sources: u64,
}

/// What a recording session received and wrote.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RecordReport {
    pub files: Vec<PathBuf>,
    /// Per key.
    pub topics: BTreeMap<String, TopicStats>,
    pub received: u64,
    /// Messages written (received less skipped unknown keys).
    pub written: u64,
    pub payload_bytes: u64,
    /// Bytes of the files written.
    pub file_bytes: u64,
    pub chunks_flushed: u64,
    /// Receive-time span of the written messages, s.
    pub duration_s: f64,
    /// The largest backlog of the writer's queue seen, messages.
    pub max_queue: u64,
}

impl RecordReport {
    /// Total messages missing by sequence gaps.
    pub fn missing(&self) -> u64 {
        self.topics.values().map(|t| t.missing).sum()
    }

    /// A table: key, received, gaps, missing.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<36} {:>9} {:>11} {:>6} {:>8} {:>6}\n",
            "key", "received", "bytes", "gaps", "missing", "reord"
        );
        for (k, t) in &self.topics {
            s += &format!(
                "{k:<36} {:>9} {:>11} {:>6} {:>8} {:>6}\n",
                t.received, t.bytes, t.gaps, t.missing, t.out_of_order
            );
        }
        s += &format!(
            "{} messages received, {} written to {} file(s), {} bytes on disk, {:.2} s, {} missing by sequence gaps\n",
            self.received,
            self.written,
            self.files.len(),
            self.file_bytes,
            self.duration_s,
            self.missing()
        );
        s
    }
}

/// The header of a footfall message read straight from its CDR bytes (any message type: the
/// header comes first in each). `None` for bytes that do not start with one.
pub fn parse_header(bytes: &[u8]) -> Option<Header> {
    if bytes.len() < 24 || bytes[..4] != CDR_LE {
        return None;
    }
    let u64_at = |i: usize| u64::from_le_bytes(bytes[i..i + 8].try_into().expect("8 bytes"));
    let n = u32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes")) as usize;
    // CDR strings count their terminating NUL
    if n == 0 || bytes.len() < 24 + n || bytes[24 + n - 1] != 0 {
        return None;
    }
    let source = std::str::from_utf8(&bytes[24..24 + n - 1]).ok()?.to_owned();
    Some(Header {
        stamp_ns: u64_at(4),
        seq: u64_at(12),
        source,
    })
}

/// The name of file `index` of a split recording: `run.mcap` → `run-003.mcap`.
pub fn split_path(out: &Path, index: usize) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording".into());
    let ext = out
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mcap".into());
    out.with_file_name(format!("{stem}-{index:03}.{ext}"))
}

enum Incoming {
    Sample {
        key: String,
        data: Vec<u8>,
        log_time: u64,
    },
    Stop,
}

/// A running recording session.
pub struct Recorder {
    node: Option<Node>,
    subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    _ready: Option<zenoh::liveliness::LivelinessToken>,
    tx: mpsc::Sender<Incoming>,
    writer: Option<JoinHandle<Result<(), RecorderError>>>,
    report: Arc<Mutex<RecordReport>>,
}

impl Recorder {
    /// Open the session, create the first file, declare the subscribers and start writing.
    pub fn start(opts: &RecordOptions) -> Result<Recorder, RecorderError> {
        if opts.flush_interval.is_zero() {
            return Err(RecorderError::Invalid(
                "flush interval must be positive".into(),
            ));
        }
        if opts.split_size == Some(0) {
            return Err(RecorderError::Invalid("split size must be positive".into()));
        }
        if opts.split_duration.is_some_and(|d| d.is_zero()) {
            return Err(RecorderError::Invalid(
                "split duration must be positive".into(),
            ));
        }
        let keys: Vec<String> = if opts.topics.is_empty() {
            vec!["footfall/**".into()]
        } else {
            opts.topics.clone()
        };
        for k in &keys {
            zenoh::key_expr::KeyExpr::try_from(k.as_str())
                .map_err(|e| RecorderError::Invalid(format!("key expression `{k}`: {e}")))?;
        }
        let split = opts.split_size.is_some() || opts.split_duration.is_some();
        let first = if split {
            split_path(&opts.out, 0)
        } else {
            opts.out.clone()
        };
        // create the file before joining the mesh: a bad path fails fast
        let file = McapFile::create(&first, opts)?;
        let node = Node::open(&opts.node_name, &opts.net)?;
        let report = Arc::new(Mutex::new(RecordReport::default()));
        let (tx, rx) = mpsc::channel::<Incoming>();
        let queued = Arc::new(AtomicU64::new(0));
        let w = Writer {
            queued: queued.clone(),
            opts: opts.clone(),
            split,
            file: Some(file),
            index: 0,
            report: report.clone(),
            last_seq: HashMap::new(),
            first_log: None,
        };
        let writer = std::thread::Builder::new()
            .name("recorder-writer".into())
            .spawn(move || w.run(rx))
            .map_err(|e| RecorderError::Invalid(format!("cannot start the writer thread: {e}")))?;
        let mut subscribers = Vec::new();
        for k in &keys {
            let tx = tx.clone();
            let queued = queued.clone();
            let sub = node
                .session()
                .declare_subscriber(k.clone())
                .callback(move |s: zenoh::sample::Sample| {
                    if s.kind() != zenoh::sample::SampleKind::Put {
                        return;
                    }
                    let log_time = now_ns();
                    queued.fetch_add(1, Ordering::Relaxed);
                    let _ = tx.send(Incoming::Sample {
                        key: s.key_expr().as_str().to_owned(),
                        data: s.payload().to_bytes().into_owned(),
                        log_time,
                    });
                })
                .wait()
                .map_err(RecorderError::Zenoh)?;
            subscribers.push(sub);
        }
        let ready = node
            .session()
            .liveliness()
            .declare_token(alive_key(
                node.robot(),
                &format!("{}/ready", opts.node_name),
            ))
            .wait()
            .map_err(RecorderError::Zenoh)?;
        tracing::info!(file = %first.display(), keys = ?keys, "recording");
        Ok(Recorder {
            node: Some(node),
            subscribers,
            _ready: Some(ready),
            tx,
            writer: Some(writer),
            report,
        })
    }

    /// The counts so far.
    pub fn report(&self) -> RecordReport {
        self.report.lock().map(|r| r.clone()).unwrap_or_default()
    }

    /// Stop subscribing, write everything received, finish the file (summary and index) and
    /// close the session.
    pub fn stop(mut self) -> Result<RecordReport, RecorderError> {
        self.shutdown()?;
        Ok(self.report())
    }

    fn shutdown(&mut self) -> Result<(), RecorderError> {
        for s in self.subscribers.drain(..) {
            let _ = s.undeclare().wait();
        }
        let _ = self.tx.send(Incoming::Stop);
        let result = match self.writer.take() {
            Some(w) => w.join().unwrap_or_else(|_| {
                Err(RecorderError::Invalid("the writer thread panicked".into()))
            }),
            None => Ok(()),
        };
        self._ready = None;
        if let Some(n) = self.node.take() {
            let _ = n.close();
        }
        result
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if self.writer.is_some() {
            if let Err(e) = self.shutdown() {
                tracing::error!("finishing the recording: {e}");
            }
        }
    }
}

/// Record until `stop` is set (Ctrl-C, SIGTERM), then finish the file.
///
/// ```no_run
/// use std::sync::atomic::AtomicBool;
/// use footfall_msgs::config::NetConfig;
/// let stop = AtomicBool::new(false);
/// let opts = footfall_recorder::RecordOptions::new(NetConfig::default(), "walk.mcap");
/// let report = footfall_recorder::record(&opts, &stop).unwrap();
/// print!("{}", report.table());
/// ```
pub fn record(opts: &RecordOptions, stop: &AtomicBool) -> Result<RecordReport, RecorderError> {
    let r = Recorder::start(opts)?;
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(20));
    }
    r.stop()
}

/// A `File` behind a buffer that knows its position without asking the OS.
struct Counting {
    inner: BufWriter<File>,
    pos: Arc<AtomicU64>,
}

impl Write for Counting {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.pos.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for Counting {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        if to == SeekFrom::Current(0) {
            return Ok(self.pos.load(Ordering::Relaxed));
        }
        let p = self.inner.seek(to)?;
        self.pos.store(p, Ordering::Relaxed);
        Ok(p)
    }
}

struct McapFile {
    path: PathBuf,
    w: mcap::Writer<Counting>,
    /// Bytes handed to the file so far.
    pos: Arc<AtomicU64>,
    channels: HashMap<String, u16>,
    /// Uncompressed bytes given to the open chunk.
    pending: u64,
    last_flush: Instant,
    first_log: Option<u64>,
}

impl McapFile {
    fn create(path: &Path, opts: &RecordOptions) -> Result<McapFile, RecorderError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        }
        let f = File::create(path).map_err(io_err(path))?;
        let pos = Arc::new(AtomicU64::new(0));
        let out = Counting {
            inner: BufWriter::with_capacity(1 << 20, f),
            pos: pos.clone(),
        };
        let w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(opts.chunk_size))
            // chunks are assembled in memory and written whole: a killed recorder leaves complete
            // chunks and at most one partial record at the end
            .disable_seeking(true)
            .compression_threads(0)
            .library(concat!("footfall-recorder ", env!("CARGO_PKG_VERSION")))
            .create(out)
            .map_err(|source| RecorderError::Mcap {
                path: path.to_owned(),
                source,
            })?;
        Ok(McapFile {
            path: path.to_owned(),
            w,
            pos,
            channels: HashMap::new(),
            pending: 0,
            last_flush: Instant::now(),
            first_log: None,
        })
    }

    fn channel(&mut self, key: &str) -> Result<u16, RecorderError> {
        if let Some(id) = self.channels.get(key) {
            return Ok(*id);
        }
        let schema = match Topic::from_key(key) {
            Some(t) => self
                .w
                .add_schema(t.type_name(), SCHEMA_ENCODING, t.schema().as_bytes())
                .map_err(|source| RecorderError::Mcap {
                    path: self.path.clone(),
                    source,
                })?,
            None => 0,
        };
        let id = self
            .w
            .add_channel(schema, key, MESSAGE_ENCODING, &BTreeMap::new())
            .map_err(|source| RecorderError::Mcap {
                path: self.path.clone(),
                source,
            })?;
        self.channels.insert(key.to_owned(), id);
        Ok(id)
    }

    fn write(
        &mut self,
        key: &str,
        data: &[u8],
        log_time: u64,
        publish_time: u64,
        sequence: u32,
    ) -> Result<(), RecorderError> {
        let channel_id = self.channel(key)?;
        self.first_log.get_or_insert(log_time);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time,
            publish_time,
        };
        self.w
            .write_to_known_channel(&header, data)
            .map_err(|source| RecorderError::Mcap {
                path: self.path.clone(),
                source,
            })?;
        // message record overhead: opcode, length, channel, sequence, two times
        self.pending += data.len() as u64 + 31;
        Ok(())
    }

    /// Close the open chunk and hand everything to the OS.
    fn flush(&mut self) -> Result<bool, RecorderError> {
        self.last_flush = Instant::now();
        if self.pending == 0 {
            return Ok(false);
        }
        self.pending = 0;
        self.w.flush().map_err(|source| RecorderError::Mcap {
            path: self.path.clone(),
            source,
        })?;
        Ok(true)
    }

    /// Bytes on disk plus the open chunk's uncompressed size (an upper bound).
    fn size_estimate(&self) -> u64 {
        self.pos.load(Ordering::Relaxed) + self.pending
    }

    fn finish(mut self) -> Result<u64, RecorderError> {
        self.w.finish().map_err(|source| RecorderError::Mcap {
            path: self.path.clone(),
            source,
        })?;
        let mut out = self.w.into_inner();
        out.flush().map_err(io_err(&self.path))?;
        out.inner
            .get_ref()
            .sync_data()
            .map_err(io_err(&self.path))?;
        Ok(out.pos.load(Ordering::Relaxed))
    }
}

struct Writer {
    opts: RecordOptions,
    split: bool,
    file: Option<McapFile>,
    index: usize,
    report: Arc<Mutex<RecordReport>>,
    /// Last header.seq per (key, source).
    last_seq: HashMap<(String, String), u64>,
    first_log: Option<u64>,
    /// Samples handed over and not yet written.
    queued: Arc<AtomicU64>,
}

impl Writer {
    fn run(mut self, rx: mpsc::Receiver<Incoming>) -> Result<(), RecorderError> {
        let result = self.run_inner(&rx);
        // finish the file whatever happened, so what was written stays readable
        let finished = match self.file.take() {
            Some(f) => self.close(f),
            None => Ok(()),
        };
        result.and(finished)
    }

    fn run_inner(&mut self, rx: &mpsc::Receiver<Incoming>) -> Result<(), RecorderError> {
        let tick = Duration::from_millis(50);
        loop {
            match rx.recv_timeout(tick) {
                Ok(Incoming::Stop) => return Ok(()),
                Ok(Incoming::Sample {
                    key,
                    data,
                    log_time,
                }) => {
                    let backlog = self.queued.fetch_sub(1, Ordering::Relaxed);
                    if let Ok(mut r) = self.report.lock() {
                        r.max_queue = r.max_queue.max(backlog);
                    }
                    self.on_sample(&key, &data, log_time)?;
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => return Ok(()),
            }
            self.maybe_flush()?;
        }
    }

    fn maybe_flush(&mut self) -> Result<(), RecorderError> {
        let interval = self.opts.flush_interval;
        if let Some(f) = self.file.as_mut() {
            if f.last_flush.elapsed() >= interval && f.flush()? {
                if let Ok(mut r) = self.report.lock() {
                    r.chunks_flushed += 1;
                }
            }
        }
        Ok(())
    }

    fn on_sample(&mut self, key: &str, data: &[u8], log_time: u64) -> Result<(), RecorderError> {
        let topic = Topic::from_key(key);
        let header = parse_header(data);
        let write = topic.is_some() || self.opts.unknown_keys == UnknownKeys::Record;
        {
            let mut r = self.report.lock().unwrap_or_else(|e| e.into_inner());
            r.received += 1;
            let t = r.topics.entry(key.to_owned()).or_default();
            if t.type_name.is_none() {
                t.type_name = topic.map(|tp| tp.type_name().to_owned());
            }
            t.received += 1;
            t.bytes += data.len() as u64;
            match &header {
                None => t.no_header += 1,
                Some(h) => {
                    let k = (key.to_owned(), h.source.clone());
                    match self.last_seq.get(&k) {
                        None => t.sources += 1,
                        Some(&last) if h.seq == last + 1 => {}
                        Some(&last) if h.seq > last + 1 => {
                            t.gaps += 1;
                            t.missing += h.seq - last - 1;
                        }
                        Some(_) => t.out_of_order += 1,
                    }
                    self.last_seq.insert(k, h.seq);
                }
            }
            if write {
                r.written += 1;
                r.payload_bytes += data.len() as u64;
                let first = *self.first_log.get_or_insert(log_time);
                r.duration_s = r
                    .duration_s
                    .max(log_time.saturating_sub(first) as f64 * 1e-9);
            }
        }
        if !write {
            return Ok(());
        }
        self.maybe_split(log_time)?;
        let publish_time = header.as_ref().map(|h| h.stamp_ns).unwrap_or(log_time);
        let sequence = header.as_ref().map(|h| h.seq as u32).unwrap_or(0);
        let f = self.file.as_mut().expect("a file is open while recording");
        f.write(key, data, log_time, publish_time, sequence)
    }

    fn maybe_split(&mut self, log_time: u64) -> Result<(), RecorderError> {
        if !self.split {
            return Ok(());
        }
        let f = self.file.as_mut().expect("a file is open while recording");
        let by_size = self
            .opts
            .split_size
            .is_some_and(|s| f.first_log.is_some() && f.size_estimate() >= s);
        let by_time = self.opts.split_duration.is_some_and(|d| {
            f.first_log
                .is_some_and(|t0| log_time.saturating_sub(t0) >= d.as_nanos() as u64)
        });
        if by_size || by_time {
            let old = self.file.take().expect("open");
            self.close(old)?;
            self.index += 1;
            let path = split_path(&self.opts.out, self.index);
            tracing::info!(file = %path.display(), "next split");
            self.file = Some(McapFile::create(&path, &self.opts)?);
        }
        Ok(())
    }

    fn close(&mut self, f: McapFile) -> Result<(), RecorderError> {
        let path = f.path.clone();
        let bytes = f.finish()?;
        let mut r = self.report.lock().unwrap_or_else(|e| e.into_inner());
        r.files.push(path);
        r.file_bytes += bytes;
        Ok(())
    }
}
