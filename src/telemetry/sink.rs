//! Where recorded messages go: the [`Sink`] trait (MCAP, Rerun), a fan-out over several sinks
//! that writes each file on its own thread, and file creation that never overwrites.

use std::fs::{File, OpenOptions};
use std::io::ErrorKind;
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc, Condvar, Mutex};
use std::thread::JoinHandle;

use super::format::{Event, RunParams, StateBatch};
use super::rows::{Destination, RowBlock};
use super::TelemetryError;

/// A destination for telemetry messages.
pub trait Sink {
    /// A unit's parameters (may come before, after or between its batches).
    fn params(&mut self, p: &RunParams) -> Result<(), TelemetryError>;
    /// A batch of samples.
    fn state(&mut self, b: &StateBatch) -> Result<(), TelemetryError>;
    /// An event.
    fn event(&mut self, e: &Event) -> Result<(), TelemetryError>;
    /// Makes what was written so far survive a crash (called about once a second).
    fn checkpoint(&mut self) -> Result<(), TelemetryError>;
    /// Completes the file (index, footer); returns its path.
    fn finish(&mut self) -> Result<PathBuf, TelemetryError>;
}

/// A [`Sink`] as the [`Destination`] of unit streams (direct recording: the study's chosen
/// runs, the walking run, the co-simulation master). The first sink error is kept and later
/// messages are dropped, so the simulation feeding it never fails; [`SinkOut::finish`] reports
/// it.
pub struct SinkOut<'a> {
    sink: &'a mut dyn Sink,
    error: Option<TelemetryError>,
}

impl<'a> SinkOut<'a> {
    /// Writes into `sink`.
    pub fn new(sink: &'a mut dyn Sink) -> Self {
        Self { sink, error: None }
    }

    /// Announces a unit's stream ([`super::rows::UnitStream::announcement`]).
    pub fn params(&mut self, p: &RunParams) {
        if self.error.is_none() {
            self.error = self.sink.params(p).err();
        }
    }

    /// Whether a write has failed (what follows is dropped).
    pub fn failed(&self) -> bool {
        self.error.is_some()
    }

    /// The first error, if any write failed.
    pub fn finish(self) -> Result<(), TelemetryError> {
        self.error.map_or(Ok(()), Err)
    }
}

impl Destination for SinkOut<'_> {
    fn rows(&mut self, block: RowBlock) {
        if self.error.is_none() {
            self.error = self.sink.state(&block.into_batch()).err();
        }
    }
    fn event(&mut self, event: Event) {
        if self.error.is_none() {
            self.error = self.sink.event(&event).err();
        }
    }
}

/// Messages queued per sink thread before the sender waits (back-pressure).
const SINK_QUEUE: usize = 16;
/// Bytes of batches queued per sink thread before the sender waits: a few huge batches (a
/// hostile peer's, or a whole study's) hold at most this much behind a slow file, not
/// the 16 queued messages times their size. One batch larger than this still passes, alone.
pub const SINK_QUEUE_BYTES: usize = 64 << 20;

/// The memory a batch holds: its samples and its signal names.
fn batch_bytes(b: &StateBatch) -> usize {
    let names: usize = b
        .signals
        .iter()
        .map(|s| s.name.len() + s.si_unit.len())
        .sum();
    b.len() * (b.values.len() + 1) * std::mem::size_of::<f64>() + names
}

/// Bytes queued to one sink thread (`None` once the thread has ended), and the sender waiting
/// for room.
struct Queued {
    bytes: Mutex<Option<usize>>,
    room: Condvar,
}

impl Queued {
    fn new() -> Self {
        Self {
            bytes: Mutex::new(Some(0)),
            room: Condvar::new(),
        }
    }

    /// Waits until `n` more bytes fit (or nothing is queued, or the thread has ended: the send
    /// then fails), then counts them.
    fn reserve(&self, n: usize) {
        let Ok(mut bytes) = self.bytes.lock() else {
            return;
        };
        while let Some(b) = *bytes {
            if b == 0 || b + n <= SINK_QUEUE_BYTES {
                *bytes = Some(b + n);
                return;
            }
            bytes = match self.room.wait(bytes) {
                Ok(b) => b,
                Err(_) => return,
            };
        }
    }

    /// Counts `n` bytes written out (or dropped), waking the sender.
    fn release(&self, n: usize) {
        if let Ok(mut bytes) = self.bytes.lock() {
            if let Some(b) = bytes.as_mut() {
                *b = b.saturating_sub(n);
            }
        }
        self.room.notify_all();
    }
}

/// Held by a sink thread: however it ends (finished, or a panic in a sink), a sender waiting
/// for room stops waiting.
struct EndsQueue(Arc<Queued>);

impl Drop for EndsQueue {
    fn drop(&mut self) {
        if let Ok(mut bytes) = self.0.bytes.lock() {
            *bytes = None;
        }
        self.0.room.notify_all();
    }
}

enum Cmd {
    Params(Arc<RunParams>),
    State(Arc<StateBatch>),
    Event(Arc<Event>),
    Checkpoint,
    Finish(mpsc::SyncSender<Result<PathBuf, TelemetryError>>),
}

/// One sink on its own thread: the files are written in parallel, and a slow file holds up
/// the feeder only once its queue is full.
struct Worker {
    tx: Option<mpsc::SyncSender<Cmd>>,
    queued: Arc<Queued>,
    error: Arc<Mutex<Option<TelemetryError>>>,
    thread: Option<JoinHandle<()>>,
    finished: bool,
}

impl Worker {
    fn spawn(mut sink: Box<dyn Sink + Send>) -> Self {
        let (tx, rx) = mpsc::sync_channel::<Cmd>(SINK_QUEUE);
        let error = Arc::new(Mutex::new(None));
        let slot = Arc::clone(&error);
        let queued = Arc::new(Queued::new());
        let written = EndsQueue(Arc::clone(&queued));
        let thread = std::thread::Builder::new()
            .name("ipm-sink".into())
            .spawn(move || {
                let mut failed = false;
                for cmd in rx {
                    let bytes = match &cmd {
                        Cmd::State(b) => batch_bytes(b),
                        _ => 0,
                    };
                    let r = match cmd {
                        Cmd::Finish(reply) => {
                            let _ = reply.send(sink.finish());
                            return;
                        }
                        // After an error the sink refuses everything; report the first only.
                        _ if failed => Ok(()),
                        Cmd::Params(p) => sink.params(&p),
                        Cmd::State(b) => sink.state(&b),
                        Cmd::Event(e) => sink.event(&e),
                        Cmd::Checkpoint => sink.checkpoint(),
                    };
                    if bytes > 0 {
                        written.0.release(bytes);
                    }
                    if let Err(e) = r {
                        failed = true;
                        if let Ok(mut s) = slot.lock() {
                            *s = Some(e);
                        }
                    }
                }
            })
            .ok();
        Self {
            tx: Some(tx).filter(|_| thread.is_some()),
            queued,
            error,
            thread,
            finished: false,
        }
    }

    fn gone() -> TelemetryError {
        TelemetryError::Io {
            path: PathBuf::new(),
            source: std::io::Error::other("a recording thread ended unexpectedly"),
        }
    }

    /// Queues `cmd`; the first error the sink reported since the last call, if any.
    fn send(&mut self, cmd: Cmd) -> Result<(), TelemetryError> {
        if let Some(e) = self.error.lock().ok().and_then(|mut s| s.take()) {
            return Err(e);
        }
        let Some(tx) = &self.tx else {
            return Err(Self::gone());
        };
        if let Cmd::State(b) = &cmd {
            self.queued.reserve(batch_bytes(b));
        }
        tx.send(cmd).map_err(|_| Self::gone())
    }

    fn finish(&mut self) -> Result<PathBuf, TelemetryError> {
        if self.finished {
            return Err(Self::gone());
        }
        self.finished = true;
        let (reply, result) = mpsc::sync_channel(1);
        let sent = self
            .tx
            .take()
            .is_some_and(|tx| tx.send(Cmd::Finish(reply)).is_ok());
        let r = if sent {
            result.recv().unwrap_or_else(|_| Err(Self::gone()))
        } else {
            Err(Self::gone())
        };
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        r
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Closing the queue ends the thread after what is queued (the file stays unfinished).
        self.tx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Several sinks fed the same messages, each on its own thread.
#[derive(Default)]
pub struct Sinks {
    workers: Vec<Worker>,
}

impl Sinks {
    /// No sink yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a sink (started on its own thread).
    pub fn push(&mut self, s: Box<dyn Sink + Send>) {
        self.workers.push(Worker::spawn(s));
    }

    /// Whether there is no sink.
    pub fn is_empty(&self) -> bool {
        self.workers.is_empty()
    }

    fn each(&mut self, mut cmd: impl FnMut() -> Cmd) -> Result<(), TelemetryError> {
        // Every sink gets the message even if an earlier one fails; the first error is kept.
        let mut first = Ok(());
        for w in &mut self.workers {
            if let Err(e) = w.send(cmd()) {
                if first.is_ok() {
                    first = Err(e);
                }
            }
        }
        first
    }

    /// A batch without copying it.
    pub fn state_shared(&mut self, b: Arc<StateBatch>) -> Result<(), TelemetryError> {
        self.each(|| Cmd::State(Arc::clone(&b)))
    }

    /// Finishes every sink (after what is queued); the paths written, or the first error.
    pub fn finish_all(&mut self) -> Result<Vec<PathBuf>, TelemetryError> {
        let mut paths = Vec::new();
        let mut first = None;
        for w in &mut self.workers {
            match w.finish() {
                Ok(p) => paths.push(p),
                Err(e) => {
                    if first.is_none() {
                        first = Some(e);
                    }
                }
            }
        }
        match first {
            Some(e) => Err(e),
            None => Ok(paths),
        }
    }
}

impl Sinks {
    /// Ends every sink and removes the files they made (nothing was recorded into them: a
    /// command that could not start leaves no stub behind).
    pub fn discard(&mut self) {
        for w in &mut self.workers {
            if let Ok(path) = w.finish() {
                if path.is_file() {
                    if let Err(e) = std::fs::remove_file(&path) {
                        tracing::warn!("removing {}: {e}", path.display());
                    }
                }
            }
        }
    }
}

impl Sink for Sinks {
    fn params(&mut self, p: &RunParams) -> Result<(), TelemetryError> {
        let p = Arc::new(p.clone());
        self.each(|| Cmd::Params(Arc::clone(&p)))
    }
    fn state(&mut self, b: &StateBatch) -> Result<(), TelemetryError> {
        self.state_shared(Arc::new(b.clone()))
    }
    fn event(&mut self, e: &Event) -> Result<(), TelemetryError> {
        let e = Arc::new(e.clone());
        self.each(|| Cmd::Event(Arc::clone(&e)))
    }
    fn checkpoint(&mut self) -> Result<(), TelemetryError> {
        self.each(|| Cmd::Checkpoint)
    }
    fn finish(&mut self) -> Result<PathBuf, TelemetryError> {
        self.finish_all()
            .map(|p| p.into_iter().next().unwrap_or_default())
    }
}

/// Which file a path names (device and inode), to tell at the end of a recording whether the
/// file written is still the one the path names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FileIdentity(u64, u64);

impl FileIdentity {
    /// The identity of an open file.
    pub fn of(file: &File) -> Option<Self> {
        file.metadata().ok().map(|m| Self::from_meta(&m))
    }

    #[cfg(unix)]
    fn from_meta(m: &std::fs::Metadata) -> Self {
        use std::os::unix::fs::MetadataExt;
        Self(m.dev(), m.ino())
    }

    #[cfg(not(unix))]
    fn from_meta(m: &std::fs::Metadata) -> Self {
        Self(m.len(), 0)
    }

    /// An error when `path` no longer names this file: it (or its folder) was removed or
    /// replaced while it was written, and what was written is gone with it.
    pub fn check(self, path: &Path) -> Result<(), TelemetryError> {
        let gone = |why: &str| TelemetryError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::new(
                ErrorKind::NotFound,
                format!("{why} while it was being written: the recording is lost"),
            ),
        };
        match std::fs::metadata(path) {
            Err(_) => Err(gone("removed")),
            #[cfg(unix)]
            Ok(m) if Self::from_meta(&m) != self => Err(gone("replaced by another file")),
            Ok(_) => Ok(()),
        }
    }
}

/// Creates `path`, or, if it exists, the first free `stem-1.ext`, `stem-2.ext`, ...: a
/// restarted recorder never overwrites a file. Atomic (`create_new`), so two recorders never
/// share a file either.
pub fn create_new_file(path: &Path) -> Result<(File, PathBuf), TelemetryError> {
    // A folder is not a file name: without this, `--mcap /tmp` would write `/tmp-1`.
    let ends_in_separator = path
        .as_os_str()
        .to_string_lossy()
        .ends_with(std::path::is_separator);
    if path.is_dir() || path.file_name().is_none() || ends_in_separator {
        return Err(TelemetryError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::new(
                ErrorKind::IsADirectory,
                "a folder, not a file name (give e.g. FOLDER/run.mcap)",
            ),
        });
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| TelemetryError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path.extension().map(|e| e.to_string_lossy().into_owned());
    for n in 0..10_000u32 {
        let candidate = if n == 0 {
            path.to_path_buf()
        } else {
            let name = match &ext {
                Some(e) => format!("{stem}-{n}.{e}"),
                None => format!("{stem}-{n}"),
            };
            path.with_file_name(name)
        };
        match OpenOptions::new()
            .write(true)
            .read(true)
            .create_new(true)
            .open(&candidate)
        {
            Ok(f) => {
                if n > 0 {
                    tracing::warn!(
                        "{} exists: writing {} instead",
                        path.display(),
                        candidate.display()
                    );
                }
                return Ok((f, candidate));
            }
            Err(e) if e.kind() == ErrorKind::AlreadyExists => continue,
            Err(source) => {
                return Err(TelemetryError::Io {
                    path: candidate,
                    source,
                })
            }
        }
    }
    Err(TelemetryError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(ErrorKind::AlreadyExists, "10000 numbered names taken"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::telemetry::format::Signal;

    /// Fails every batch after the first `ok` ones.
    struct Flaky {
        ok: usize,
        seen: Arc<Mutex<usize>>,
    }

    impl Sink for Flaky {
        fn params(&mut self, _: &RunParams) -> Result<(), TelemetryError> {
            Ok(())
        }
        fn state(&mut self, _: &StateBatch) -> Result<(), TelemetryError> {
            let mut n = self.seen.lock().map_err(|_| Worker::gone())?;
            *n += 1;
            if *n > self.ok {
                return Err(TelemetryError::Io {
                    path: "flaky".into(),
                    source: std::io::Error::from_raw_os_error(28),
                });
            }
            Ok(())
        }
        fn event(&mut self, _: &Event) -> Result<(), TelemetryError> {
            Ok(())
        }
        fn checkpoint(&mut self) -> Result<(), TelemetryError> {
            Ok(())
        }
        fn finish(&mut self) -> Result<PathBuf, TelemetryError> {
            Ok("flaky".into())
        }
    }

    fn batch() -> StateBatch {
        StateBatch {
            run: "r".into(),
            unit: "u".into(),
            seq: 0,
            signals: Vec::new(),
            time: vec![0.0],
            values: Vec::new(),
        }
    }

    #[test]
    fn a_sink_threads_error_reaches_the_feeder_and_the_others_keep_writing() {
        let (bad, good) = (Arc::new(Mutex::new(0)), Arc::new(Mutex::new(0)));
        let mut sinks = Sinks::new();
        sinks.push(Box::new(Flaky {
            ok: 2,
            seen: Arc::clone(&bad),
        }));
        sinks.push(Box::new(Flaky {
            ok: usize::MAX,
            seen: Arc::clone(&good),
        }));
        let mut first_error = None;
        for _ in 0..200 {
            if let Err(e) = sinks.state(&batch()) {
                first_error.get_or_insert(e);
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        let e = first_error.expect("the failing sink's error surfaces");
        assert!(e.to_string().contains("flaky"), "{e}");
        let paths = sinks.finish_all().expect("both finish");
        assert_eq!(paths.len(), 2);
        assert_eq!(
            *good.lock().unwrap(),
            200,
            "the healthy sink saw every batch"
        );
        assert_eq!(*bad.lock().unwrap(), 3, "the failed sink is fed no more");
    }

    /// Takes a batch only when the test opens its gate; counts what it took.
    struct Gated {
        gate: mpsc::Receiver<()>,
        took: Arc<Mutex<usize>>,
    }

    impl Sink for Gated {
        fn params(&mut self, _: &RunParams) -> Result<(), TelemetryError> {
            Ok(())
        }
        fn state(&mut self, _: &StateBatch) -> Result<(), TelemetryError> {
            let _ = self.gate.recv();
            *self.took.lock().map_err(|_| Worker::gone())? += 1;
            Ok(())
        }
        fn event(&mut self, _: &Event) -> Result<(), TelemetryError> {
            Ok(())
        }
        fn checkpoint(&mut self) -> Result<(), TelemetryError> {
            Ok(())
        }
        fn finish(&mut self) -> Result<PathBuf, TelemetryError> {
            Ok("gated".into())
        }
    }

    /// Behind a stalled file, big batches queue up to [`SINK_QUEUE_BYTES`], not
    /// [`SINK_QUEUE`] of them: the feeder waits for room instead.
    #[test]
    fn a_stalled_sink_holds_its_byte_budget_of_batches_not_its_message_count() {
        let (open, gate) = mpsc::channel();
        let took = Arc::new(Mutex::new(0));
        let mut sinks = Sinks::new();
        sinks.push(Box::new(Gated {
            gate,
            took: Arc::clone(&took),
        }));
        // 40 MB each (one column and the time of 2.5 M samples): two do not fit.
        let n = 2_500_000;
        let big = Arc::new(StateBatch {
            time: vec![0.0; n],
            values: vec![vec![0.0; n]],
            signals: vec![Signal::new("x", "")],
            ..batch()
        });
        assert!(2 * batch_bytes(&big) > SINK_QUEUE_BYTES && batch_bytes(&big) < SINK_QUEUE_BYTES);
        let sent = Arc::new(Mutex::new(0));
        let feeder = {
            let sent = Arc::clone(&sent);
            let big = Arc::clone(&big);
            std::thread::spawn(move || {
                for _ in 0..3 {
                    sinks.state_shared(Arc::clone(&big)).expect("queued");
                    *sent.lock().unwrap() += 1;
                }
                sinks
            })
        };
        let settled = |want: usize| {
            let start = std::time::Instant::now();
            while *sent.lock().unwrap() != want && start.elapsed().as_secs() < 10 {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            // Held: the count stays where it is.
            std::thread::sleep(std::time::Duration::from_millis(200));
            *sent.lock().unwrap()
        };
        assert_eq!(
            settled(1),
            1,
            "the second batch waits for room behind the first"
        );
        open.send(()).unwrap();
        assert_eq!(settled(2), 2, "one written: room for one more");
        open.send(()).unwrap();
        open.send(()).unwrap();
        let mut sinks = feeder.join().expect("feeder");
        assert_eq!(*sent.lock().unwrap(), 3);
        sinks.finish_all().expect("finish");
        assert_eq!(*took.lock().unwrap(), 3);
    }
}
