//! Reads one of our MCAP recordings ([`super::mcap_sink`]) back into the stream's records
//! (parameters, batches, events) and hands them to any [`Sink`]: `ipm view FILE.mcap` shows an
//! MCAP file with the same layout, plots and 3D scene as the `.rrd` written beside it.
//!
//! What is read: the `params` metadata records (a unit's announcement), the state channels
//! `ipm/<run>/<unit>/state` (protobuf, the signals named in the channel's `signals` metadata;
//! the per-group channels `.../state/<group>` of older files too) and the event channels `ipm/<run>/<unit>/event` (JSON). The Foxglove
//! channels (`scene`, `log`, `tf`) are skipped: they are drawn again from the states. Units on
//! shared channels (`ipm/<run>/units/...`, a study's grid) are told apart by the unit each
//! message names. A sample may span several messages of one time (the group channels of older
//! files), so a unit's sample is complete when a message of that unit arrives at another time. A file cut short (a crash) is read up to
//! its first damaged record; what was read is kept and the reason is reported.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use mcap::read::{LinearReader, MessageStream};
use mcap::records::Record;
use serde_json::Value;

use super::format::{Event, EventKind, RunParams, Signal, StateBatch};
use super::mcap_sink::SHARED_KEY;
use super::protobuf::decode_flat_shared;
use super::sink::Sink;
use super::TelemetryError;

/// Samples per batch handed to the sink: what the recorder's batches hold at most.
const BATCH_SAMPLES: usize = 1000;
/// Rows held over all units before every unit's complete rows are handed over.
const MAX_PENDING_ROWS: usize = 200_000;

/// What a replay read.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Replayed {
    /// `params` records read (a unit's announcement; a unit that announced itself again counts
    /// again).
    pub units: usize,
    /// Samples handed over, over all units.
    pub samples: u64,
    /// Events handed over.
    pub events: u64,
    /// Messages of channels that are not ours (or Foxglove's copies of ours), skipped.
    pub skipped: u64,
    /// Why reading stopped before the end of the file, if it did (a damaged record).
    pub stopped_at: Option<String>,
}

/// A state channel: its run, its unit (`None`: shared, each message names its unit) and the
/// signals of its fields.
struct StateChannel {
    run: String,
    unit: Option<String>,
    signals: Vec<Signal>,
}

/// A unit's samples being gathered.
struct UnitRows {
    signals: Vec<Signal>,
    seq: u64,
    time: Vec<f64>,
    values: Vec<Vec<f64>>,
    events: u64,
    /// The channels that wrote into the open (last) row.
    open: Vec<u16>,
}

impl UnitRows {
    fn new(signals: Vec<Signal>) -> Self {
        let n = signals.len();
        Self {
            signals,
            seq: 0,
            time: Vec::new(),
            values: vec![Vec::new(); n],
            events: 0,
            open: Vec::new(),
        }
    }

    /// The row for a message of `channel` at `time`: the open one if it is at that time and
    /// the channel has not written into it yet, else a new one (columns no message fills stay
    /// NaN). Two samples at the same time (a restart) stay two rows.
    fn row_at(&mut self, channel: u16, time: f64) -> usize {
        let same_time = self
            .time
            .last()
            .is_some_and(|t| t.to_bits() == time.to_bits());
        if same_time && !self.open.contains(&channel) {
            self.open.push(channel);
            return self.time.len() - 1;
        }
        self.open.clear();
        self.open.push(channel);
        self.time.push(time);
        for col in &mut self.values {
            col.push(f64::NAN);
        }
        self.time.len() - 1
    }

    /// The complete rows as a batch (all but the open one unless `all`).
    fn take(&mut self, key: &(String, String), all: bool) -> Option<StateBatch> {
        let keep = usize::from(!all).min(self.time.len());
        let n = self.time.len() - keep;
        if n == 0 {
            return None;
        }
        if all {
            self.open.clear();
        }
        let time: Vec<f64> = self.time.drain(..n).collect();
        let values = self
            .values
            .iter_mut()
            .map(|c| c.drain(..n).collect())
            .collect();
        let b = StateBatch {
            run: key.0.clone(),
            unit: key.1.clone(),
            seq: self.seq,
            signals: self.signals.clone(),
            time,
            values,
        };
        self.seq += 1;
        Some(b)
    }
}

fn mcap_error(path: &Path, message: impl Into<String>) -> TelemetryError {
    TelemetryError::Mcap {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// A unit's announcement from a `params` metadata record (`None` for other records).
fn announcement(m: &mcap::records::Metadata) -> Option<RunParams> {
    if m.name != "params" {
        return None;
    }
    let get = |k: &str| m.metadata.get(k).cloned();
    let signals = serde_json::from_str(&get("signals")?).ok()?;
    let params = match get("params") {
        Some(text) => serde_json::from_str(&text).unwrap_or(Value::String(text)),
        None => Value::Object(
            m.metadata
                .iter()
                .filter_map(|(k, v)| Some((k.strip_prefix("param.")?.to_string(), v)))
                // Numbers and flags were written as JSON text, strings as themselves.
                .map(|(k, v)| {
                    (
                        k,
                        serde_json::from_str(v).unwrap_or(Value::String(v.clone())),
                    )
                })
                .collect(),
        ),
    };
    Some(RunParams {
        run: get("run")?,
        unit: get("unit")?,
        signals,
        params,
        software: get("software")
            .and_then(|s| serde_json::from_str(&s).ok())
            .unwrap_or(Value::Null),
    })
}

/// Whether a topic is a state channel's: `.../state` (one message per sample), or
/// `.../state/<group>` as in files written before it (one message per sample and group).
fn is_state_topic(topic: &str) -> bool {
    topic.ends_with("/state") || topic.contains("/state/")
}

/// The unit and signals of a state channel, from its metadata.
fn state_channel_meta(meta: &BTreeMap<String, String>) -> Option<((String, String), Vec<Signal>)> {
    let names: Vec<String> = serde_json::from_str(meta.get("signals")?).ok()?;
    let units: BTreeMap<String, String> = meta
        .get("units")
        .and_then(|u| serde_json::from_str(u).ok())
        .unwrap_or_default();
    let signals = names
        .into_iter()
        .map(|n| {
            let unit = units.get(&n).cloned().unwrap_or_default();
            Signal::new(n, unit)
        })
        .collect();
    Some((
        (meta.get("run")?.clone(), meta.get("unit")?.clone()),
        signals,
    ))
}

/// An event from its JSON message.
fn event_of(unit: &(String, String), seq: u64, data: &[u8]) -> Result<Event, String> {
    let v: Value = serde_json::from_slice(data).map_err(|e| format!("event JSON: {e}"))?;
    let kind: EventKind = serde_json::from_value(v["kind"].clone())
        .map_err(|_| format!("unknown event kind {}", v["kind"]))?;
    Ok(Event {
        run: unit.0.clone(),
        unit: unit.1.clone(),
        seq,
        time: v["time"].as_f64().unwrap_or(f64::NAN),
        kind,
        detail: v["detail"].as_str().unwrap_or_default().to_string(),
    })
}

/// An MCAP file read into memory, checked to be one, ready to [`McapFile::replay`].
#[derive(Debug)]
pub struct McapFile {
    path: PathBuf,
    bytes: Vec<u8>,
}

impl McapFile {
    /// Reads the file at `path`; refused when it does not start like an MCAP file (so that a
    /// caller creates no output for it).
    pub fn open(path: &Path) -> Result<Self, TelemetryError> {
        let bytes = std::fs::read(path).map_err(|source| TelemetryError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        if !bytes.starts_with(mcap::MAGIC) {
            return Err(mcap_error(
                path,
                "not an MCAP file (it does not start with the MCAP magic)",
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
            bytes,
        })
    }

    /// Hands the recording to `sink` (not finished: the caller finishes it).
    pub fn replay(&self, sink: &mut dyn Sink) -> Result<Replayed, TelemetryError> {
        replay(&self.path, &self.bytes, sink)
    }
}

/// Why reading stopped: a message that is not what its channel says, or the sink failing.
enum Stop {
    Message(String),
    Sink(TelemetryError),
}

impl From<TelemetryError> for Stop {
    fn from(e: TelemetryError) -> Self {
        Stop::Sink(e)
    }
}

/// What the message pass keeps.
struct Replay<'a> {
    sink: &'a mut dyn Sink,
    units: HashMap<(String, String), UnitRows>,
    /// Per channel id: the state channel it is (`None`: not one of ours).
    states: HashMap<u16, Option<StateChannel>>,
    /// Per (channel, unit): where the channel's fields go in the unit's columns.
    columns: HashMap<(u16, String), Vec<usize>>,
    /// Complete rows gathered and not yet handed over, over all units.
    complete: usize,
}

impl Replay<'_> {
    fn message(&mut self, m: &mcap::Message<'_>, out: &mut Replayed) -> Result<(), Stop> {
        let topic = &m.channel.topic;
        let meta = &m.channel.metadata;
        let shared = meta.get(SHARED_KEY).is_some_and(|v| v == "true");
        if topic.ends_with("/event") && m.channel.message_encoding == "json" {
            let Some(mut key) = meta.get("run").cloned().zip(meta.get("unit").cloned()) else {
                out.skipped += 1;
                return Ok(());
            };
            if shared {
                // A shared event channel: the unit is in the event.
                let v: Value = serde_json::from_slice(&m.data)
                    .map_err(|e| Stop::Message(format!("event JSON: {e}")))?;
                key.1 = v["unit"]
                    .as_str()
                    .ok_or_else(|| Stop::Message("an event without its unit".into()))?
                    .to_string();
            }
            let rows = self
                .units
                .entry(key.clone())
                .or_insert_with(|| UnitRows::new(Vec::new()));
            // Samples before the event go first, as they were streamed.
            if let Some(b) = rows.take(&key, true) {
                out.samples += b.len() as u64;
                self.sink.state(&b)?;
            }
            let e = event_of(&key, rows.events, &m.data).map_err(Stop::Message)?;
            rows.events += 1;
            self.sink.event(&e)?;
            out.events += 1;
            return Ok(());
        }
        let channel = self.states.entry(m.channel.id).or_insert_with(|| {
            if m.channel.message_encoding != "protobuf" || !is_state_topic(topic) {
                return None;
            }
            let ((run, unit), signals) = state_channel_meta(meta)?;
            let unit = (!shared).then_some(unit);
            Some(StateChannel { run, unit, signals })
        });
        let Some(channel) = channel else {
            out.skipped += 1;
            return Ok(());
        };
        let (values, named) = decode_flat_shared(&m.data).map_err(Stop::Message)?;
        let unit = channel.unit.clone().or(named).ok_or_else(|| {
            Stop::Message("a message of a shared channel without its unit".into())
        })?;
        let (&time, fields) = values
            .split_first()
            .ok_or_else(|| Stop::Message("a message without time".into()))?;
        if fields.len() != channel.signals.len() {
            return Err(Stop::Message(format!(
                "{} fields where the channel names {}",
                fields.len(),
                channel.signals.len()
            )));
        }
        let key = (channel.run.clone(), unit);
        let rows = self
            .units
            .entry(key.clone())
            .or_insert_with(|| UnitRows::new(Vec::new()));
        let cols = self
            .columns
            .entry((m.channel.id, key.1.clone()))
            .or_insert_with(|| {
                channel
                    .signals
                    .iter()
                    .map(
                        |s| match rows.signals.iter().position(|t| t.name == s.name) {
                            Some(i) => i,
                            // A unit without an announcement: its columns as its channels name them.
                            None => {
                                rows.signals.push(s.clone());
                                rows.values.push(vec![f64::NAN; rows.time.len()]);
                                rows.signals.len() - 1
                            }
                        },
                    )
                    .collect()
            });
        let before = rows.time.len();
        let row = rows.row_at(m.channel.id, time);
        for (&col, &v) in cols.iter().zip(fields) {
            rows.values[col][row] = v;
        }
        // A new row completes the one before it.
        if rows.time.len() > before && before > 0 {
            self.complete += 1;
        }
        if rows.time.len() > BATCH_SAMPLES {
            if let Some(b) = rows.take(&key, false) {
                self.complete = self.complete.saturating_sub(b.len());
                out.samples += b.len() as u64;
                self.sink.state(&b)?;
            }
        }
        // Many units open at once (a study's grid on shared channels): their complete rows go
        // out before memory holds more than this many.
        if self.complete > MAX_PENDING_ROWS {
            for (key, rows) in self.units.iter_mut() {
                if let Some(b) = rows.take(key, false) {
                    out.samples += b.len() as u64;
                    self.sink.state(&b)?;
                }
            }
            self.complete = 0;
        }
        Ok(())
    }
}

fn replay(path: &Path, bytes: &[u8], sink: &mut dyn Sink) -> Result<Replayed, TelemetryError> {
    let options = mcap::read::Options::IgnoreEndMagic.into();
    let mut out = Replayed::default();

    // The announcements first: they tell each unit's signals in their original order.
    let mut units: HashMap<(String, String), UnitRows> = HashMap::new();
    let reader = LinearReader::new_with_options(bytes, options)
        .map_err(|e| mcap_error(path, format!("not an MCAP file: {e}")))?;
    for rec in reader {
        match rec {
            Ok(Record::Metadata(m)) => {
                if let Some(p) = announcement(&m) {
                    sink.params(&p)?;
                    units
                        .entry((p.run.clone(), p.unit.clone()))
                        .or_insert_with(|| UnitRows::new(p.signals.clone()));
                    out.units += 1;
                }
            }
            Ok(_) => {}
            Err(e) => {
                out.stopped_at = Some(e.to_string());
                break;
            }
        }
    }

    let mut state = Replay {
        sink,
        units,
        states: HashMap::new(),
        columns: HashMap::new(),
        complete: 0,
    };
    let stream = MessageStream::new_with_options(bytes, options)
        .map_err(|e| mcap_error(path, e.to_string()))?;
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                out.stopped_at.get_or_insert_with(|| e.to_string());
                break;
            }
        };
        match state.message(&m, &mut out) {
            Ok(()) => {}
            // A message that is not what its channel says: what came before is kept, and the
            // reason is reported (a file of a newer build, or damaged in a way CRCs miss).
            Err(Stop::Message(why)) => {
                out.stopped_at = Some(format!("{}: {why}", m.channel.topic));
                break;
            }
            Err(Stop::Sink(e)) => return Err(e),
        }
    }
    let Replay {
        sink, mut units, ..
    } = state;
    let mut keys: Vec<_> = units.keys().cloned().collect();
    keys.sort();
    for key in keys {
        if let Some(b) = units.get_mut(&key).and_then(|rows| rows.take(&key, true)) {
            out.samples += b.len() as u64;
            sink.state(&b)?;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::super::mcap_sink::{McapSink, OWN_CHANNEL_UNITS};
    use super::*;

    /// What a sink was handed.
    #[derive(Default)]
    struct Collect {
        params: Vec<RunParams>,
        states: Vec<StateBatch>,
        events: Vec<Event>,
    }

    impl Sink for Collect {
        fn params(&mut self, p: &RunParams) -> Result<(), TelemetryError> {
            self.params.push(p.clone());
            Ok(())
        }
        fn state(&mut self, b: &StateBatch) -> Result<(), TelemetryError> {
            self.states.push(b.clone());
            Ok(())
        }
        fn event(&mut self, e: &Event) -> Result<(), TelemetryError> {
            self.events.push(e.clone());
            Ok(())
        }
        fn checkpoint(&mut self) -> Result<(), TelemetryError> {
            Ok(())
        }
        fn finish(&mut self) -> Result<PathBuf, TelemetryError> {
            Ok(PathBuf::new())
        }
    }

    /// Everything `path` hands a sink.
    fn read_back(path: &Path) -> (Replayed, Collect) {
        let mut got = Collect::default();
        let read = McapFile::open(path)
            .expect("open")
            .replay(&mut got)
            .expect("replay");
        (read, got)
    }

    fn unit_batch(unit: &str, seq: u64, t0: usize, n: usize) -> StateBatch {
        let signals = vec![
            Signal::new("com.x", "m"),
            Signal::new("zmp", "m"),
            Signal::new("com.xd", "m/s"),
        ];
        let time: Vec<f64> = (t0..t0 + n).map(|k| k as f64 * 1e-3).collect();
        let values = (0..3)
            .map(|c| time.iter().map(|t| (t * 7.0 + c as f64).sin()).collect())
            .collect();
        StateBatch {
            run: "r".into(),
            unit: unit.into(),
            seq,
            signals,
            time,
            values,
        }
    }

    /// Everything our MCAP sink writes comes back: each unit's announcement, every sample of
    /// every signal bit for bit (in the announced column order; a unit never announced comes
    /// back in its channels' order), and the events in order.
    #[test]
    fn a_recording_reads_back_as_it_was_streamed() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("rec.mcap");
        let mut sink = McapSink::create(&path).expect("sink");
        let announce = RunParams {
            run: "r".into(),
            unit: "a".into(),
            signals: unit_batch("a", 0, 0, 1).signals,
            params: serde_json::json!({"model": "lipm", "robot.mass": 40.0}),
            software: serde_json::json!({"ipm": "test"}),
        };
        sink.params(&announce).expect("params");
        let sent = [
            unit_batch("a", 0, 0, 700),
            unit_batch("b", 0, 0, 300),
            unit_batch("a", 1, 700, 900),
        ];
        for b in &sent[..2] {
            sink.state(b).expect("state");
        }
        let event = Event {
            run: "r".into(),
            unit: "a".into(),
            seq: 0,
            time: 0.6995,
            kind: EventKind::PushStart,
            detail: "50 N".into(),
        };
        sink.event(&event).expect("event");
        sink.state(&sent[2]).expect("state");
        sink.finish().expect("finish");

        let (read, got) = read_back(&path);
        assert_eq!(read.stopped_at, None);
        assert_eq!((read.units, read.samples, read.events), (1, 1900, 1));
        assert_eq!(got.params, [announce]);
        assert_eq!(got.events, [event]);
        for unit in ["a", "b"] {
            let want: Vec<&StateBatch> = sent.iter().filter(|b| b.unit == unit).collect();
            let back: Vec<&StateBatch> = got.states.iter().filter(|b| b.unit == unit).collect();
            if unit == "a" {
                assert!(back.iter().all(|b| b.signals == want[0].signals));
            }
            let times: Vec<f64> = back.iter().flat_map(|b| b.time.clone()).collect();
            let want_times: Vec<f64> = want.iter().flat_map(|b| b.time.clone()).collect();
            assert_eq!(times, want_times, "{unit}");
            let column = |batches: &[&StateBatch], name: &str| -> Vec<u64> {
                batches
                    .iter()
                    .flat_map(|b| {
                        let c = b
                            .signals
                            .iter()
                            .position(|s| s.name == name)
                            .expect("signal");
                        b.values[c].iter().map(|v| v.to_bits()).collect::<Vec<_>>()
                    })
                    .collect()
            };
            for s in &want[0].signals {
                assert_eq!(
                    column(&back, &s.name),
                    column(&want, &s.name),
                    "{unit} {}",
                    s.name
                );
            }
        }
    }

    /// A study's grid: beyond the units with channels of their own the rest share channels,
    /// the file holds all of them (far more than MCAP's channel ids could give each its own),
    /// and every unit reads back with its samples and events.
    #[test]
    fn units_beyond_their_own_channels_share_them_and_read_back_apart() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("grid.mcap");
        let mut sink = McapSink::create(&path).expect("sink");
        // 10 rows a unit: more rows open at once than the replay holds (its flush path runs).
        let n = OWN_CHANNEL_UNITS + 20_000;
        for u in 0..n {
            let unit = format!("u{u}");
            sink.event(&Event {
                run: "r".into(),
                unit: unit.clone(),
                seq: 0,
                time: 0.0,
                kind: EventKind::Recovered,
                detail: String::new(),
            })
            .expect("event");
            let mut b = unit_batch(&unit, 0, u % 7, 10);
            b.values[0] = vec![u as f64; 10];
            sink.state(&b).expect("state");
        }
        assert_eq!(sink.refused().batches, 0, "{:?}", sink.refused());
        sink.finish().expect("finish");
        let (read, got) = read_back(&path);
        assert!(10 * n > MAX_PENDING_ROWS);
        // Each unit whose events came before its samples keeps both on one layout: the units
        // with event channels of their own are those with state channels of their own.
        let bytes = std::fs::read(&path).expect("read");
        let summary = mcap::Summary::read(&bytes)
            .expect("summary")
            .expect("a summary");
        let own = |kind: &str| -> std::collections::BTreeSet<String> {
            summary
                .channels
                .values()
                .filter(|c| c.topic.contains(kind) && !c.metadata.contains_key("shared"))
                .map(|c| c.metadata["unit"].clone())
                .collect()
        };
        assert_eq!(own("/state").len(), OWN_CHANNEL_UNITS);
        assert_eq!(own("/state"), own("/event"));
        assert_eq!((read.samples, read.events), (10 * n as u64, n as u64));
        let mut seen = std::collections::HashSet::new();
        for b in &got.states {
            let u: usize = b.unit[1..].parse().expect("unit number");
            let c = b
                .signals
                .iter()
                .position(|s| s.name == "com.x")
                .expect("com.x");
            assert!(b.values[c].iter().all(|v| *v == u as f64), "{}", b.unit);
            seen.insert(u);
        }
        assert_eq!(seen.len(), n);
        assert!(got.events.iter().all(|e| e.kind == EventKind::Recovered));
    }

    /// A unit may be called `units` (the shared channels' topic word): its own channels are
    /// still its own.
    #[test]
    fn a_unit_named_like_the_shared_channels_reads_back() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("units.mcap");
        let mut sink = McapSink::create(&path).expect("sink");
        sink.state(&unit_batch("units", 0, 0, 5)).expect("state");
        sink.finish().expect("finish");
        let (read, got) = read_back(&path);
        assert_eq!((read.samples, read.stopped_at), (5, None));
        assert!(got.states.iter().all(|b| b.unit == "units"));
    }

    #[test]
    fn a_file_that_is_not_mcap_is_refused() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("notes.mcap");
        std::fs::write(&path, "plain text").expect("write");
        let e = McapFile::open(&path).expect_err("not MCAP");
        assert!(e.to_string().contains("not an MCAP file"), "{e}");
    }
}
