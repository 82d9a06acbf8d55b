//! The recorder: subscribes to a key expression and writes every message into sinks until
//! stopped.
//!
//! [`Ingest`] is the network-free core: it checks each message against its key, counts and
//! skips malformed or foreign ones, notices gaps in the sequence numbers and writes the rest.
//! [`Recorder`] feeds it from a Zenoh subscriber through a bounded queue (when the files fall
//! behind, the queue fills and the back-pressure reaches the publishers, whose puts use
//! congestion control `Block`), asks a unit's parameters from its queryable when it joins
//! late, and checkpoints the files about once a second so that a crash loses at most that.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde::Serialize;
use zenoh::Wait;

use super::format::{decode, Message};
use super::keys::{self, StreamKind};
use super::session::{Role, TelemetrySession, ZenohOptions};
use super::sink::{Sink, Sinks};
use super::TelemetryError;

/// What a recorder saw.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RecorderStats {
    /// Messages received (good or not).
    pub messages: u64,
    /// Samples written.
    pub samples: u64,
    /// State batches written.
    pub batches: u64,
    /// Events written.
    pub events: u64,
    /// Parameter sets written (one per unit).
    pub params: u64,
    /// Messages skipped because they did not decode or did not match their key.
    pub malformed: u64,
    /// Messages skipped because their key is outside `ipm/<run>/<unit>/<stream>`.
    pub foreign: u64,
    /// Messages known missing from gaps in the sequence numbers.
    pub missing_messages: u64,
    /// The last skip reason.
    pub last_skip: Option<String>,
}

#[derive(Default)]
struct UnitSeen {
    next_state: u64,
    next_event: u64,
    params: bool,
}

/// Samples written per (run, unit), shared with the `received` queryable.
type Written = Arc<Mutex<HashMap<(String, String), u64>>>;

/// Checks, counts and writes messages (no network).
pub struct Ingest {
    sinks: Sinks,
    stats: RecorderStats,
    units: HashMap<(String, String), UnitSeen>,
    written: Written,
}

impl Ingest {
    /// Writes into `sinks`.
    pub fn new(sinks: Sinks) -> Self {
        Self {
            sinks,
            stats: RecorderStats::default(),
            units: HashMap::new(),
            written: Written::default(),
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> &RecorderStats {
        &self.stats
    }

    fn skip(&mut self, foreign: bool, key: &str, why: String) {
        if foreign {
            self.stats.foreign += 1;
        } else {
            self.stats.malformed += 1;
        }
        let n = self.stats.foreign + self.stats.malformed;
        // The first ten skips are logged, then one in a thousand: a flood must not drown the log.
        if n <= 10 || n.is_multiple_of(1000) {
            tracing::warn!("skipped message #{n} on `{key}`: {why}");
        }
        self.stats.last_skip = Some(format!("{key}: {why}"));
    }

    /// Handles one message; `Ok(Some((run, unit)))` when a unit without parameters showed up
    /// (the caller may ask for them). Errors are sink errors only (the files cannot be written).
    pub fn handle(
        &mut self,
        key: &str,
        payload: &[u8],
    ) -> Result<Option<(String, String)>, TelemetryError> {
        self.stats.messages += 1;
        let Some((run, unit, stream)) = keys::parse(key) else {
            self.skip(true, key, "key outside ipm/<run>/<unit>/<stream>".into());
            return Ok(None);
        };
        let msg = match decode(payload) {
            Ok(m) => m,
            Err(e) => {
                self.skip(false, key, e.to_string());
                return Ok(None);
            }
        };
        let (mrun, munit) = msg.origin();
        let kind_ok = matches!(
            (&msg, stream),
            (Message::State(_), StreamKind::State)
                | (Message::Event(_), StreamKind::Event)
                | (Message::Params(_), StreamKind::Params)
        );
        if mrun != run || munit != unit || !kind_ok {
            let why = format!(
                "the message is a {} of {mrun}/{munit}, the key says {} of {run}/{unit}",
                match &msg {
                    Message::State(_) => "state",
                    Message::Event(_) => "event",
                    Message::Params(_) => "params",
                },
                stream.as_str()
            );
            self.skip(false, key, why);
            return Ok(None);
        }
        let id = (run.to_string(), unit.to_string());
        let is_new = !self.units.contains_key(&id);
        if is_new {
            // From its first message on, a unit gets an answer (0 so far) to `received`: a
            // publisher that hears nothing knows no ipm recorder is there and stops asking.
            if let Ok(mut w) = self.written.lock() {
                w.entry(id.clone()).or_default();
            }
        }
        let seen = self.units.entry(id.clone()).or_default();
        let wants_params = is_new && !matches!(msg, Message::Params(_));
        match msg {
            Message::State(b) => {
                if b.seq > seen.next_state {
                    self.stats.missing_messages += b.seq - seen.next_state;
                }
                seen.next_state = seen.next_state.max(b.seq + 1);
                let n = b.len() as u64;
                self.sinks.state_shared(Arc::new(b))?;
                self.stats.batches += 1;
                self.stats.samples += n;
                if let Ok(mut w) = self.written.lock() {
                    *w.entry(id.clone()).or_default() += n;
                }
            }
            Message::Event(e) => {
                if e.seq > seen.next_event {
                    self.stats.missing_messages += e.seq - seen.next_event;
                }
                seen.next_event = seen.next_event.max(e.seq + 1);
                self.sinks.event(&e)?;
                self.stats.events += 1;
            }
            Message::Params(p) => {
                // Announced once and served on request: keep the first copy only.
                if !seen.params {
                    seen.params = true;
                    self.sinks.params(&p)?;
                    self.stats.params += 1;
                }
            }
        }
        Ok(wants_params.then_some(id))
    }

    /// Samples of `run`/`unit` handed to the files so far.
    pub fn written(&self, run: &str, unit: &str) -> u64 {
        self.written.lock().map_or(0, |w| {
            w.get(&(run.to_string(), unit.to_string()))
                .copied()
                .unwrap_or(0)
        })
    }

    /// Makes the files crash-safe up to now.
    pub fn checkpoint(&mut self) -> Result<(), TelemetryError> {
        self.sinks.checkpoint()
    }

    /// Finishes every file; their paths.
    pub fn finish(&mut self) -> Result<Vec<PathBuf>, TelemetryError> {
        self.sinks.finish_all()
    }
}

/// Where and what a recorder subscribes to.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderConfig {
    /// Key expression, e.g. `ipm/**` or `ipm/run1/**`.
    pub key_expr: String,
    /// Session endpoints (default: listen on `tcp/127.0.0.1:7447`).
    pub zenoh: ZenohOptions,
    /// Messages queued between Zenoh and the files before back-pressure.
    pub queue_len: usize,
    /// Payload bytes queued between Zenoh and the files before back-pressure (a few huge
    /// messages must not take the memory many small ones would not); one message larger than
    /// this still passes, alone.
    pub queue_bytes: usize,
    /// Wall time between checkpoints of the files.
    pub checkpoint_every: Duration,
}

impl RecorderConfig {
    /// Defaults: 1024 queued messages of at most 64 MiB in all, a checkpoint every second.
    pub fn new(key_expr: impl Into<String>) -> Self {
        Self {
            key_expr: key_expr.into(),
            zenoh: ZenohOptions::default(),
            queue_len: 1024,
            queue_bytes: 64 << 20,
            checkpoint_every: Duration::from_secs(1),
        }
    }
}

type Incoming = (String, Vec<u8>);

/// How long a stopping recorder still answers `received` queries.
const RECEIVED_LINGER: Duration = Duration::from_millis(300);

/// The `received` queryable: for `ipm/<run>/<unit>/received`, the samples of that unit written
/// so far, as decimal text (no reply for a unit never seen).
fn serve_received(
    session: &TelemetrySession,
    written: &Written,
) -> Result<zenoh::query::Queryable<()>, TelemetryError> {
    let written = Arc::clone(written);
    let pattern = format!("{}/*/*/{}", keys::ROOT, StreamKind::Received.as_str());
    session
        .session
        .declare_queryable(pattern.clone())
        .callback(move |q| {
            let key = q.key_expr().as_str().to_string();
            let Some((run, unit, StreamKind::Received)) = keys::parse(&key) else {
                return;
            };
            let n = written
                .lock()
                .ok()
                .and_then(|w| w.get(&(run.to_string(), unit.to_string())).copied());
            if let Some(n) = n {
                if let Err(e) = q.reply(key.clone(), n.to_string()).wait() {
                    tracing::warn!("replying to {key}: {e}");
                }
            }
        })
        .wait()
        .map_err(|e| TelemetryError::Zenoh(format!("declaring the queryable {pattern}: {e}")))
}

/// A Zenoh subscriber writing into sinks.
pub struct Recorder {
    session: TelemetrySession,
    subscriber: Option<zenoh::pubsub::Subscriber<()>>,
    /// Answers `ipm/<run>/<unit>/received` with the samples of that unit written so far.
    received: Option<zenoh::query::Queryable<()>>,
    tx: SyncSender<Incoming>,
    rx: Receiver<Incoming>,
    /// Payload bytes in the queue now (the subscriber adds, the recording loop subtracts).
    queued_bytes: Arc<AtomicUsize>,
    /// Set when the loop stops reading: a subscriber waiting for room gives up waiting.
    closing: Arc<AtomicBool>,
    ingest: Ingest,
    checkpoint_every: Duration,
}

impl Recorder {
    /// Opens the session and subscribes. A recorder that cannot start leaves no file behind:
    /// the sinks' files (created already) are removed again.
    pub fn start(config: &RecorderConfig, mut sinks: Sinks) -> Result<Self, TelemetryError> {
        let queued_bytes = Arc::new(AtomicUsize::new(0));
        let closing = Arc::new(AtomicBool::new(false));
        match Self::subscribe(config, Arc::clone(&queued_bytes), Arc::clone(&closing)) {
            Ok((session, subscriber, tx, rx)) => {
                let ingest = Ingest::new(sinks);
                let received = match serve_received(&session, &ingest.written) {
                    Ok(q) => Some(q),
                    Err(e) => {
                        // Publishers then report their samples as unconfirmed: nothing is lost.
                        tracing::warn!("{e}");
                        None
                    }
                };
                Ok(Self {
                    session,
                    subscriber: Some(subscriber),
                    received,
                    tx,
                    rx,
                    queued_bytes,
                    closing,
                    ingest,
                    checkpoint_every: config.checkpoint_every,
                })
            }
            Err(e) => {
                sinks.discard();
                Err(e)
            }
        }
    }

    #[allow(clippy::type_complexity)]
    fn subscribe(
        config: &RecorderConfig,
        queued_bytes: Arc<AtomicUsize>,
        closing: Arc<AtomicBool>,
    ) -> Result<
        (
            TelemetrySession,
            zenoh::pubsub::Subscriber<()>,
            SyncSender<Incoming>,
            Receiver<Incoming>,
        ),
        TelemetryError,
    > {
        let session = TelemetrySession::open(&config.zenoh, Role::Recorder)?;
        let (tx, rx) = mpsc::sync_channel::<Incoming>(config.queue_len.max(1));
        let cb_tx = tx.clone();
        let limit = config.queue_bytes.max(1);
        let subscriber = session
            .session
            .declare_subscriber(config.key_expr.clone())
            .callback(move |s| {
                let n = s.payload().len();
                // Blocking here when the queue is full (in messages or bytes) is the
                // back-pressure we want: Zenoh then holds the publisher back.
                while queued_bytes.load(Ordering::Acquire) > 0
                    && queued_bytes.load(Ordering::Acquire) + n > limit
                    && !closing.load(Ordering::Acquire)
                {
                    std::thread::sleep(Duration::from_millis(1));
                }
                queued_bytes.fetch_add(n, Ordering::AcqRel);
                let payload = s.payload().to_bytes().into_owned();
                let _ = cb_tx.send((s.key_expr().as_str().to_string(), payload));
            })
            .wait()
            .map_err(|e| {
                TelemetryError::Zenoh(format!("subscribing to `{}`: {e}", config.key_expr))
            })?;
        Ok((session, subscriber, tx, rx))
    }

    /// Counters so far.
    pub fn stats(&self) -> &RecorderStats {
        self.ingest.stats()
    }

    fn ask_params(&self, run: &str, unit: &str) {
        let key = keys::key(run, unit, StreamKind::Params);
        let tx = self.tx.clone();
        let queued = Arc::clone(&self.queued_bytes);
        let asked = self
            .session
            .session
            .get(key.clone())
            .callback(move |reply| {
                if let Ok(s) = reply.result() {
                    let payload = s.payload().to_bytes().into_owned();
                    let n = payload.len();
                    // Counted like a subscribed message, since the loop subtracts every one.
                    queued.fetch_add(n, Ordering::AcqRel);
                    if tx
                        .try_send((s.key_expr().as_str().to_string(), payload))
                        .is_err()
                    {
                        queued.fetch_sub(n, Ordering::AcqRel);
                    }
                }
            })
            .wait();
        if let Err(e) = asked {
            tracing::warn!("asking {key}: {e}");
        }
    }

    fn handle(&mut self, (key, payload): Incoming) -> Result<(), TelemetryError> {
        self.queued_bytes.fetch_sub(payload.len(), Ordering::AcqRel);
        if let Some((run, unit)) = self.ingest.handle(&key, &payload)? {
            self.ask_params(&run, &unit);
        }
        Ok(())
    }

    /// Records until `stop` is set (or, with `until`, until that many samples arrived), then
    /// stops subscribing, writes what is queued and finishes the files.
    pub fn run(
        mut self,
        stop: &AtomicBool,
        until_samples: Option<u64>,
    ) -> Result<(RecorderStats, Vec<PathBuf>), TelemetryError> {
        let mut last_checkpoint = Instant::now();
        let result = loop {
            if stop.load(Ordering::SeqCst)
                || until_samples.is_some_and(|n| self.ingest.stats().samples >= n)
            {
                break Ok(());
            }
            match self.rx.recv_timeout(Duration::from_millis(100)) {
                Ok(m) => {
                    if let Err(e) = self.handle(m) {
                        break Err(e);
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break Ok(()),
            }
            if last_checkpoint.elapsed() >= self.checkpoint_every {
                last_checkpoint = Instant::now();
                if let Err(e) = self.ingest.checkpoint() {
                    break Err(e);
                }
            }
        };
        self.closing.store(true, Ordering::Release);
        if let Some(s) = self.subscriber.take() {
            let _ = s.undeclare().wait();
        }
        let mut result = result;
        if result.is_ok() {
            while let Ok(m) = self.rx.try_recv() {
                if let Err(e) = self.handle(m) {
                    result = Err(e);
                    break;
                }
            }
        }
        let finished = self.ingest.finish();
        let stats = self.ingest.stats().clone();
        if let Some(q) = self.received.take() {
            // A publisher still asking what was written (it asks every few tens of ms while it
            // closes) gets the final count, not silence, when the recorder ends right after the
            // last sample (`--samples N`, a signal).
            std::thread::sleep(RECEIVED_LINGER);
            let _ = q.undeclare().wait();
        }
        self.session.clone().close();
        result?;
        Ok((stats, finished?))
    }
}
