//! The Zenoh [`Publisher`]: a run-loop [`Observer`] that batches samples and streams them.
//!
//! The simulation thread only appends numbers to column buffers; every full batch (or, at the
//! latest, every `max_delay` of wall time) moves through a bounded queue to a sender thread
//! that encodes JSON and puts it with congestion control `Block`. When that queue is full the
//! batch is dropped and counted, so the simulation is never held up by the network and never
//! fails because of it: [`Publisher::close`] reports what was sent and what was lost.
//! It is `Send`, starts Zenoh only when constructed (an FMU builds one only when its telemetry
//! is switched on) and frees everything at `close` or drop.

use std::sync::mpsc::{self, Receiver, SyncSender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde::Serialize;
use serde_json::Value;
use zenoh::qos::CongestionControl;
use zenoh::Wait;

use super::format::{encode_event, encode_params, encode_state, Event, EventKind, Signal};
use super::keys::{check_chunk, key, StreamKind};
use super::rows::{Destination, RowBlock, UnitStream};
use super::session::{Role, TelemetrySession, ZenohOptions};
use super::TelemetryError;
use crate::run::{Observer, Sample, Simulator};

/// How a publisher batches and where it connects.
#[derive(Debug, Clone, PartialEq)]
pub struct PublisherConfig {
    /// Run id (a key chunk).
    pub run: String,
    /// Unit name (a key chunk), e.g. the model or the FMU instance name.
    pub unit: String,
    /// Where the session listens and connects (ignored by [`Publisher::with_session`]).
    pub zenoh: ZenohOptions,
    /// Samples per batch message.
    pub batch_len: usize,
    /// A partial batch is sent once its first sample is this old (wall time).
    pub max_delay: Duration,
    /// Batches the queue to the sender thread holds before new ones are dropped.
    pub queue_len: usize,
    /// At start, wait up to this long for a subscriber to match (0: do not wait).
    pub wait_for_subscriber: Duration,
    /// At close, wait up to this long for queued batches to go out.
    pub close_timeout: Duration,
}

impl PublisherConfig {
    /// Defaults: 1000 samples per batch, 50 ms max delay, 256 queued batches, no wait for a
    /// subscriber, 5 s to drain at close; the session connects to `tcp/127.0.0.1:7447`.
    pub fn new(run: impl Into<String>, unit: impl Into<String>) -> Self {
        Self {
            run: run.into(),
            unit: unit.into(),
            zenoh: ZenohOptions::default(),
            batch_len: 1000,
            max_delay: Duration::from_millis(50),
            queue_len: 256,
            wait_for_subscriber: Duration::ZERO,
            close_timeout: Duration::from_secs(5),
        }
    }
}

/// What a publisher did, reported by [`Publisher::close`].
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PublisherStats {
    /// Samples handed to the publisher.
    pub samples: u64,
    /// Samples put on the network.
    pub samples_sent: u64,
    /// Samples lost: queue full, a failed put, or still queued when close timed out.
    pub samples_dropped: u64,
    /// Batch messages put.
    pub batches_sent: u64,
    /// Events put.
    pub events_sent: u64,
    /// Events lost.
    pub events_dropped: u64,
    /// Whether a subscriber matched within `wait_for_subscriber` (always true if not waited).
    pub subscriber_matched: bool,
    /// The last put error, if any.
    pub last_error: Option<String>,
    /// Whether close gave up waiting for the sender thread.
    pub close_timed_out: bool,
    /// Samples a recorder confirmed it wrote (its `received` queryable), asked before the
    /// session closes; `None` when no recorder answered. Fewer than `samples_sent` means some
    /// were lost on the way (a router, a closed link) although they were put.
    pub samples_confirmed: Option<u64>,
}

impl PublisherStats {
    /// Samples put but not confirmed by any recorder that answered (0 when none answered).
    pub fn unconfirmed(&self) -> u64 {
        self.samples_confirmed
            .map_or(0, |c| self.samples_sent.saturating_sub(c))
    }

    /// What the recorders confirmed, for reports: `; all confirmed by a recorder`, `; 12 of them
    /// not confirmed by a recorder`, or nothing when no recorder answered.
    pub fn confirmation(&self) -> String {
        match self.samples_confirmed {
            None => String::new(),
            Some(_) if self.unconfirmed() == 0 => "; all confirmed by a recorder".into(),
            Some(_) => format!(
                "; {} of them not confirmed by a recorder",
                self.unconfirmed()
            ),
        }
    }
}

enum Outgoing {
    State(RowBlock),
    Event(Event),
}

/// Streams one unit's samples and events on `ipm/<run>/<unit>/{state,event}` and serves its
/// parameters on `ipm/<run>/<unit>/params`.
pub struct Publisher {
    stream: UnitStream,
    queue: Queue,
    /// When the first sample buffered now came.
    batch_started: Instant,
    max_delay: Duration,
    close_timeout: Duration,
    done: Option<Receiver<PublisherStats>>,
    worker: Option<JoinHandle<()>>,
    own_session: Option<TelemetrySession>,
}

/// The publisher's end of the queue to its sender thread: the [`Destination`] of its stream.
/// It never blocks: what does not fit is counted as dropped.
struct Queue {
    tx: Option<SyncSender<Outgoing>>,
    stats: PublisherStats,
}

impl Destination for Queue {
    fn rows(&mut self, block: RowBlock) {
        let n = block.len() as u64;
        let sent = self
            .tx
            .as_ref()
            .is_some_and(|tx| tx.try_send(Outgoing::State(block)).is_ok());
        if !sent {
            self.stats.samples_dropped += n;
        }
    }
    fn event(&mut self, event: Event) {
        if let Some(tx) = &self.tx {
            if tx.try_send(Outgoing::Event(event)).is_err() {
                self.stats.events_dropped += 1;
            }
        }
    }
}

impl Publisher {
    /// Opens its own Zenoh session from `config.zenoh` and starts publishing. `signals` fixes
    /// the columns (see [`super::signals::model_signals`]); `params` is a JSON object
    /// announced once and served to late recorders.
    pub fn open(
        config: PublisherConfig,
        signals: Vec<Signal>,
        params: Value,
    ) -> Result<Self, TelemetryError> {
        check_chunk("run id", &config.run)?;
        check_chunk("unit name", &config.unit)?;
        let session = TelemetrySession::open(&config.zenoh, Role::Publisher)?;
        let mut p = Self::with_session(&session, config, signals, params)?;
        p.own_session = Some(session);
        Ok(p)
    }

    /// Publishes on an existing session (several units of one process share it).
    pub fn with_session(
        session: &TelemetrySession,
        config: PublisherConfig,
        signals: Vec<Signal>,
        params: Value,
    ) -> Result<Self, TelemetryError> {
        check_chunk("run id", &config.run)?;
        check_chunk("unit name", &config.unit)?;
        let z = &session.session;
        let zerr = |what: &str| {
            let what = what.to_string();
            move |e: zenoh::Error| TelemetryError::Zenoh(format!("{what}: {e}"))
        };
        let (run, unit) = (config.run.as_str(), config.unit.as_str());
        let state_key = key(run, unit, StreamKind::State);
        let declare = |k: String| {
            z.declare_publisher(k.clone())
                .congestion_control(CongestionControl::Block)
                .wait()
                .map_err(zerr(&format!("declaring a publisher on {k}")))
        };
        let state = declare(state_key.clone())?;
        let events = declare(key(run, unit, StreamKind::Event))?;
        let params_key = key(run, unit, StreamKind::Params);
        let stream = UnitStream::new(run, unit, signals, config.batch_len);
        let announce = encode_params(&stream.announcement(params));
        let served = announce.clone();
        let reply_key = params_key.clone();
        let queryable = z
            .declare_queryable(params_key.clone())
            .callback(move |q| {
                if let Err(e) = q.reply(reply_key.clone(), served.clone()).wait() {
                    tracing::warn!("replying to a params query: {e}");
                }
            })
            .wait()
            .map_err(zerr(&format!("declaring the queryable {params_key}")))?;
        let mut stats = PublisherStats {
            subscriber_matched: true,
            ..Default::default()
        };
        if !config.wait_for_subscriber.is_zero() {
            stats.subscriber_matched = wait_for_match(&state, config.wait_for_subscriber);
            if !stats.subscriber_matched {
                tracing::warn!(
                    "no subscriber on {state_key} after {:?}; publishing anyway",
                    config.wait_for_subscriber
                );
            }
        }
        z.put(params_key.clone(), announce)
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(zerr(&format!("announcing {params_key}")))?;

        let (tx, rx) = mpsc::sync_channel::<Outgoing>(config.queue_len.max(1));
        let (done_tx, done_rx) = mpsc::channel();
        let asker = z.clone();
        let received_key = key(run, unit, StreamKind::Received);
        // Half the close time for the recorder's confirmation, the rest for draining.
        let confirm_within = config.close_timeout / 2;
        let worker = std::thread::Builder::new()
            .name(format!("ipm-pub-{unit}"))
            .spawn(move || {
                let _queryable = queryable;
                let mut s = PublisherStats::default();
                for msg in rx {
                    match msg {
                        // Columns and bytes are made here, off the simulation thread.
                        Outgoing::State(rows) => {
                            let b = rows.into_batch();
                            match state.put(encode_state(&b)).wait() {
                                Ok(()) => {
                                    s.samples_sent += b.len() as u64;
                                    s.batches_sent += 1;
                                }
                                Err(e) => {
                                    s.samples_dropped += b.len() as u64;
                                    s.last_error = Some(e.to_string());
                                }
                            }
                        }
                        Outgoing::Event(e) => match events.put(encode_event(&e)).wait() {
                            Ok(()) => s.events_sent += 1,
                            Err(err) => {
                                s.events_dropped += 1;
                                s.last_error = Some(err.to_string());
                            }
                        },
                    }
                }
                // Holding the session open while a recorder confirms also lets what is still
                // in flight arrive: through a router the tail was lost when it closed at once.
                let listened = state.matching_status().wait().is_ok_and(|m| m.matching());
                if s.samples_sent > 0 && listened {
                    s.samples_confirmed =
                        confirmed(&asker, &received_key, s.samples_sent, confirm_within);
                }
                let _ = done_tx.send(s);
            })
            .map_err(|e| TelemetryError::Zenoh(format!("starting the sender thread: {e}")))?;
        Ok(Self {
            stream,
            queue: Queue {
                tx: Some(tx),
                stats,
            },
            batch_started: Instant::now(),
            max_delay: config.max_delay,
            close_timeout: config.close_timeout,
            done: Some(done_rx),
            worker: Some(worker),
            own_session: None,
        })
    }

    /// The signals, in column order.
    pub fn signals(&self) -> &[Signal] {
        self.stream.signals()
    }

    /// Adds one sample given as values in signal order (engines and FMUs that read their
    /// variables themselves). Never blocks on the network.
    pub fn push(&mut self, time: f64, values: &[f64]) {
        self.stream.push(time, values, &mut self.queue);
        self.after_sample();
    }

    /// Sends an event now (after the samples buffered so far). Never blocks on the network.
    pub fn event(&mut self, time: f64, kind: EventKind, detail: &str) {
        self.stream
            .event(time, kind, detail.to_string(), &mut self.queue);
    }

    /// Sends the buffered samples now, however few.
    pub fn flush(&mut self) {
        self.stream.flush(&mut self.queue);
    }

    /// Counters so far (sent counts arrive with [`Publisher::close`]).
    pub fn stats(&self) -> &PublisherStats {
        &self.queue.stats
    }

    /// Sends what is buffered, waits up to `close_timeout` for the queue to drain, closes its
    /// own session and reports.
    pub fn close(mut self) -> PublisherStats {
        self.shutdown()
    }

    fn shutdown(&mut self) -> PublisherStats {
        self.flush();
        drop(self.queue.tx.take());
        let mut stats = self.queue.stats.clone();
        if let Some(done) = self.done.take() {
            match done.recv_timeout(self.close_timeout) {
                Ok(w) => {
                    stats.samples_sent = w.samples_sent;
                    stats.batches_sent = w.batches_sent;
                    stats.events_sent = w.events_sent;
                    stats.samples_dropped += w.samples_dropped;
                    stats.events_dropped += w.events_dropped;
                    stats.last_error = w.last_error.or(stats.last_error);
                    stats.samples_confirmed = w.samples_confirmed;
                    if let Some(h) = self.worker.take() {
                        let _ = h.join();
                    }
                }
                Err(_) => {
                    // The sender is stuck in a blocked put: leave it, count what is unsent.
                    stats.close_timed_out = true;
                    stats.samples_dropped = stats.samples - stats.samples_sent;
                }
            }
        }
        if let Some(s) = self.own_session.take() {
            s.close();
        }
        self.queue.stats = stats.clone();
        stats
    }

    /// Counts the sample; notes when a batch starts, and sends one that has waited
    /// `max_delay` however few rows it holds (the stream itself sends full ones).
    #[inline]
    fn after_sample(&mut self) {
        self.queue.stats.samples = self.stream.samples();
        let buffered = self.stream.buffered();
        // Reading the clock costs ~20 ns: at a batch's first sample, then every 64th only.
        if buffered == 1 {
            self.batch_started = Instant::now();
        } else if buffered.is_multiple_of(64)
            && buffered != 0
            && self.batch_started.elapsed() >= self.max_delay
        {
            self.flush();
        }
    }
}

/// How long a closing publisher asks before it concludes that no ipm recorder listens.
const NO_RECORDER_AFTER: Duration = Duration::from_millis(300);

/// Asks the recorders how many samples of the unit they wrote (`key` is its `received` key)
/// until one has all `sent` or `within` has passed; the highest count any answered.
fn confirmed(session: &zenoh::Session, key: &str, sent: u64, within: Duration) -> Option<u64> {
    let start = Instant::now();
    let deadline = start + within;
    let mut best: Option<u64> = None;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        // A recorder of ours answers for every unit it has seen; silence means the subscriber
        // is something else (a Python script, a bridge): do not hold the close for it.
        if left.is_zero() || (best.is_none() && start.elapsed() >= NO_RECORDER_AFTER) {
            return best;
        }
        if let Ok(replies) = session
            .get(key)
            .timeout(left.min(Duration::from_millis(250)))
            .wait()
        {
            while let Ok(reply) = replies.recv() {
                let n = reply.result().ok().and_then(|s| {
                    String::from_utf8(s.payload().to_bytes().into_owned())
                        .ok()?
                        .trim()
                        .parse::<u64>()
                        .ok()
                });
                if let Some(n) = n {
                    best = Some(best.map_or(n, |b| b.max(n)));
                }
            }
        }
        if best.is_some_and(|b| b >= sent) {
            return best;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn wait_for_match(p: &zenoh::pubsub::Publisher<'_>, limit: Duration) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        if p.matching_status().wait().is_ok_and(|m| m.matching()) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    false
}

impl Observer for Publisher {
    /// Sends the events the sample implies (push start/end, recovered, fallen), then buffers
    /// it. Events go first so that a recorder holding a unit's last sample has every event
    /// up to it (Zenoh keeps one session's order at one priority).
    fn on_sample(&mut self, sample: &Sample) {
        self.stream.sample(sample, &mut self.queue);
        self.after_sample();
    }

    /// As [`Observer::on_sample`], the sample written straight into the batch.
    fn on_sample_of(&mut self, sim: &Simulator) {
        self.stream.sample_of(sim, &mut self.queue);
        self.after_sample();
    }
}

impl Drop for Publisher {
    fn drop(&mut self) {
        if self.queue.tx.is_some() {
            let s = self.shutdown();
            if s.samples_dropped > 0 {
                tracing::warn!(
                    "telemetry {}/{}: {} of {} samples not sent",
                    self.stream.run(),
                    self.stream.unit(),
                    s.samples_dropped,
                    s.samples
                );
            }
        }
    }
}
