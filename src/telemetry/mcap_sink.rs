//! MCAP recording: zstd chunks, one state channel per unit, protobuf messages.
//!
//! Channels: `ipm/<run>/<unit>/state`, one protobuf message `ipm.State` per sample with `time`
//! and every signal of the unit as a flat `double` field (`com.x` is the field `com_x`; schema
//! encoding `protobuf`, a `FileDescriptorSet`; see [`super::protobuf`]). One message per sample
//! rather than one per signal group: each message costs a 16-byte index entry outside the
//! compressed chunk and a record header inside it, which made about half of a file's bytes.
//! Beside it: `ipm/<run>/<unit>/event` (JSON with a `jsonschema`) and the same events as Foxglove's
//! well-known `foxglove.Log` on `ipm/<run>/<unit>/log` (Foxglove's Log panel lists them), and,
//! for units with `com.x` and `com.z`, their 3D scene ([`super::scene`]: body, foot, labelled
//! points, push, capture band) as a `foxglove.SceneUpdate` on `ipm/<run>/<unit>/scene` every
//! 10 ms of simulation time (the 3D panel; see [`super::foxglove_msgs`]), and for a walking
//! robot its links' `foxglove.FrameTransforms` on `ipm/<run>/<unit>/tf` (the URDF written
//! beside the recording then moves in Foxglove's 3D panel). Channel metadata: `run`, `unit`,
//! `signals` (the original names, in field order after `time`) and `units`.
//! Beyond [`OWN_CHANNEL_UNITS`] units (a study's whole grid) the next units share channels per
//! run and signal list: `ipm/<run>/units/state` (message `ipm.StateUnits`, metadata `unit` =
//! `units`, `shared` = `true`), each
//! message ending with a `string` field naming its unit ([`FlatMessage::shared`]), events on
//! `ipm/<run>/units/event` (JSON with `unit`) and `.../units/log`, and no scene.
//! `log_time = publish_time =` simulation time in ns, so Foxglove and PlotJuggler plot on the
//! simulation clock. Metadata records: `ipm` (format and software versions, written first)
//! and one `params` record per unit (written when its parameters arrive). A write error (a
//! full disk) stops the sink: the file keeps every chunk written before it, and
//! `ipm record --recover` makes it readable.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use foxglove::schemas::{FrameTransforms, Log, SceneUpdate};

use super::format::{time_nanos, Event, EventKind, RunParams, Signal, StateBatch};
use super::foxglove_msgs::{encode, encode_scene, event_log, frame_transforms, schema};
use super::keys::{key, StreamKind};
use super::mcap_writer::McapWriter;
use super::protobuf::FlatMessage;
use super::scene::{pose_rows, UnitScene};
use super::sink::{create_new_file, FileIdentity, Sink};
use super::TelemetryError;

/// Uncompressed bytes per chunk: what a crash can lose at most (with the 1 s checkpoints).
const CHUNK_SIZE: usize = 1 << 20;
/// zstd level of the chunks. Measured on a study recording: -3 writes 1.7x faster than level 1
/// for 5-8 % more bytes (8 % on the main job's `edges.mcap`, `benches/mcap_size.py`); -7
/// another 1.1x faster for 17 % more. Compression is most of what a recording costs, so the
/// fast levels pay.
const ZSTD_LEVEL: i32 = -3;

fn quoted(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"?\"".into())
}

/// The protobuf message of a state channel: `ipm.State` (`ipm.StateUnits` when shared).
const STATE_MESSAGE: &str = "State";

/// The state channel of a unit (or of the units sharing it): its id and its message type,
/// whose fields after `time` are the signals in column order.
struct StateChannel {
    id: u16,
    message: FlatMessage,
}

fn event_schema() -> Value {
    json!({
        "title": "ipm event",
        "type": "object",
        "properties": {
            "time": {"type": "number", "description": "simulation time, s"},
            "kind": {"type": "string", "enum": ["push_start", "push_end", "strategy_switch", "step_placed", "recovered", "fallen"]},
            "detail": {"type": "string"},
            "unit": {"type": "string", "description": "the unit, on channels units share (ipm/<run>/units/event)"}
        }
    })
}

/// A unit's scene channel: its id, the time of its last pose, and how the unit is drawn.
struct Scene {
    id: u16,
    /// The unit's `FrameTransforms` channel, once it has frames (a walking robot).
    tf: Option<u16>,
    last: f64,
    drawing: UnitScene,
}

/// Writes telemetry into an MCAP file.
pub struct McapSink<W: Write = BufWriter<File>> {
    writer: Option<McapWriter<W>>,
    path: PathBuf,
    /// Per unit: its signal list (the first one it sent) and where its samples go.
    states: HashMap<(String, String), (Vec<Signal>, Layout)>,
    /// Channels units share (beyond [`OWN_CHANNEL_UNITS`]): per run and signal list.
    shared: Vec<StateChannel>,
    /// Which of `shared` serves a run and signal list (a lookup per new unit: a grid has many).
    shared_index: HashMap<(String, Vec<Signal>), usize>,
    /// Per unit: the JSON event channel and its `foxglove.Log` twin (shared ones too).
    events: HashMap<(String, String), (u16, u16)>,
    /// Per run: the event channels units share.
    shared_events: HashMap<String, (u16, u16)>,
    /// Units with channels of their own.
    own_units: usize,
    /// The walking robot whose link frames the file holds (the first one).
    frames_owner: Option<(String, String)>,
    /// Per unit with a scene: its scene channel, last pose and drawing.
    scenes: HashMap<(String, String), Scene>,
    /// Per unit: its announced parameters (which model to draw, with what foot).
    announced: HashMap<(String, String), RunParams>,
    buf: Vec<u8>,
    fmt: ryu::Buffer,
    failed: Option<String>,
    refused: Refused,
    /// The file created, checked again at the finish (a file removed meanwhile is an error).
    identity: Option<FileIdentity>,
}

/// What a sink did not record, and why: a peer may send anything, and one that would end the
/// file (more channels than MCAP's `u16` ids, a unit changing its columns) is counted and
/// skipped instead, so the rest of the recording is kept.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Refused {
    /// State batches not written.
    pub batches: u64,
    /// Their samples.
    pub samples: u64,
    /// Events not written.
    pub events: u64,
    /// The first reason.
    pub first: Option<String>,
}

/// Channels kept free for a unit's event, log, scene and frame (`tf`) channels when its state
/// channel is added, so a unit that is recorded gets all of its channels.
const PER_UNIT_EXTRA: usize = 4;

/// The `unit` of shared channels (their topics are `ipm/<run>/units/...`); each message names
/// its unit.
pub const SHARED_UNIT: &str = "units";
/// The channel metadata key that marks a shared channel (`"true"`): a unit may be named
/// `units` too, so the topic alone does not tell.
pub const SHARED_KEY: &str = "shared";

/// Units recorded on channels of their own (each 4 or 5: state, events, log, scene, frames);
/// later units share one channel per run and signal list (`ipm/<run>/units/...`, the unit
/// a field of every message) and have no scene, so a study's whole grid fits the 65535
/// channels MCAP allows.
pub const OWN_CHANNEL_UNITS: usize = 1000;

/// Where a unit's samples go.
enum Layout {
    /// A channel of its own.
    Own(StateChannel),
    /// An entry of `McapSink::shared`.
    Shared(usize),
}

impl McapSink<BufWriter<File>> {
    /// Creates the file at `path`, or at a numbered free name if it exists (never overwrites).
    pub fn create(path: &Path) -> Result<Self, TelemetryError> {
        let (file, path) = create_new_file(path)?;
        let identity = FileIdentity::of(&file);
        let mut sink = Self::from_writer(BufWriter::with_capacity(1 << 20, file), path)?;
        sink.identity = identity;
        Ok(sink)
    }
}

impl<W: Write> McapSink<W> {
    /// A sink over any writer (`path` names it in messages).
    pub fn from_writer(w: W, path: PathBuf) -> Result<Self, TelemetryError> {
        let library = format!("ipm {}", env!("CARGO_PKG_VERSION"));
        let mut writer = McapWriter::new(w, &library, CHUNK_SIZE, ZSTD_LEVEL).map_err(|e| {
            TelemetryError::Mcap {
                path: path.clone(),
                message: e.to_string(),
            }
        })?;
        let mut meta = BTreeMap::new();
        if let Value::Object(m) = super::software() {
            for (k, v) in m {
                meta.insert(k, v.as_str().map_or_else(|| v.to_string(), str::to_string));
            }
        }
        writer
            .metadata("ipm", &meta)
            .map_err(|e| TelemetryError::Mcap {
                path: path.clone(),
                message: e.to_string(),
            })?;
        Ok(Self {
            writer: Some(writer),
            path,
            states: HashMap::new(),
            shared: Vec::new(),
            shared_index: HashMap::new(),
            events: HashMap::new(),
            shared_events: HashMap::new(),
            own_units: 0,
            frames_owner: None,
            scenes: HashMap::new(),
            announced: HashMap::new(),
            buf: Vec::with_capacity(512),
            fmt: ryu::Buffer::new(),
            failed: None,
            refused: Refused::default(),
            identity: None,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.writer.as_ref().map_or(0, McapWriter::message_count)
    }

    fn fail(&mut self, e: std::io::Error) -> TelemetryError {
        let message = format!(
            "{e}; the file keeps every chunk written before this error (run `ipm record --recover {}` to make it readable)",
            self.path.display()
        );
        self.failed = Some(message.clone());
        // Writing on would only fail again: stop here, without the summary.
        self.writer = None;
        TelemetryError::Mcap {
            path: self.path.clone(),
            message,
        }
    }

    fn writer(&mut self) -> Result<&mut McapWriter<W>, TelemetryError> {
        match (&mut self.writer, &self.failed) {
            (Some(w), _) => Ok(w),
            (None, failed) => Err(TelemetryError::Mcap {
                path: self.path.clone(),
                message: failed
                    .clone()
                    .unwrap_or_else(|| "the file is already finished".into()),
            }),
        }
    }

    /// A channel for a Foxglove message type `M` on `topic`.
    fn add_foxglove_channel<M: foxglove::Encode>(
        &mut self,
        topic: &str,
        run: &str,
        unit: &str,
    ) -> Result<u16, TelemetryError> {
        let Some((name, encoding, data)) = schema::<M>() else {
            return Err(TelemetryError::Mcap {
                path: self.path.clone(),
                message: format!("no schema for the Foxglove message of {topic}"),
            });
        };
        let meta = BTreeMap::from([
            ("run".to_string(), run.to_string()),
            ("unit".to_string(), unit.to_string()),
        ]);
        let w = self.writer()?;
        let sid = w.add_schema(&name, &encoding, &data);
        let r = w.add_channel(sid, topic, &encoding, meta);
        r.map_err(|e| self.fail(e))
    }

    /// Writes a batch's scene poses (every [`super::scene::POSE_EVERY`]) as scene updates.
    fn scene(&mut self, b: &StateBatch) -> Result<(), TelemetryError> {
        let k = (b.run.clone(), b.unit.clone());
        let mut scene = match self.scenes.remove(&k) {
            Some(s) => s,
            None => {
                // The announcement is only needed to start the drawing.
                let announced = self.announced.remove(&k);
                let Some(drawing) = UnitScene::new(b, announced.as_ref()) else {
                    return Ok(());
                };
                if self.writer()?.channels_left() == 0 {
                    return Ok(());
                }
                let topic = format!("ipm/{}/{}/scene", b.run, b.unit);
                let id = self.add_foxglove_channel::<SceneUpdate>(&topic, &b.run, &b.unit)?;
                Scene {
                    id,
                    tf: None,
                    last: f64::NEG_INFINITY,
                    drawing,
                }
            }
        };
        let rows = pose_rows(&b.time, &mut scene.last);
        let mut buf = std::mem::take(&mut self.buf);
        let mut result = Ok(());
        for r in rows {
            let t = b.time[r];
            let mut shapes = scene.drawing.fixed_shapes();
            shapes.extend(scene.drawing.shapes(b, r));
            encode_scene(&b.unit, t, &shapes, &mut buf);
            let tf = frame_transforms(t, &shapes);
            let t = time_nanos(t);
            let w = self.writer()?;
            if let Err(e) = w.message(scene.id, t, t, &buf) {
                result = Err(self.fail(e));
                break;
            }
            let Some(tf) = tf else { continue };
            // Link frames are named as the URDF's links: the file's first robot owns them.
            if *self.frames_owner.get_or_insert_with(|| k.clone()) != k {
                continue;
            }
            let id = match scene.tf {
                Some(id) => id,
                None if self.writer()?.channels_left() == 0 => continue,
                None => {
                    let topic = format!("ipm/{}/{}/tf", b.run, b.unit);
                    let id =
                        self.add_foxglove_channel::<FrameTransforms>(&topic, &b.run, &b.unit)?;
                    scene.tf = Some(id);
                    id
                }
            };
            if let Err(message) = encode(&tf, &mut buf) {
                result = Err(TelemetryError::Mcap {
                    path: self.path.clone(),
                    message,
                });
                break;
            }
            let w = self.writer()?;
            if let Err(e) = w.message(id, t, t, &buf) {
                result = Err(self.fail(e));
                break;
            }
        }
        self.buf = buf;
        self.scenes.insert(k, scene);
        result
    }

    /// What was not recorded so far.
    pub fn refused(&self) -> &Refused {
        &self.refused
    }

    fn refuse_batch(&mut self, b: &StateBatch, why: &str) {
        let r = &mut self.refused;
        r.batches += 1;
        r.samples += b.len() as u64;
        if r.first.is_none() {
            tracing::warn!(
                "{}: not recording {}/{}: {why}",
                self.path.display(),
                b.run,
                b.unit
            );
            r.first = Some(format!("{}/{}: {why}", b.run, b.unit));
        }
    }

    fn refuse_event(&mut self, why: &str) {
        let r = &mut self.refused;
        r.events += 1;
        if r.first.is_none() {
            tracing::warn!("{}: not recording events: {why}", self.path.display());
            r.first = Some(why.to_string());
        }
    }

    /// Where a new unit's samples go: channels of its own while fewer than
    /// [`OWN_CHANNEL_UNITS`] units have them (and they fit), else the channels its run's units
    /// with the same signals share; `None` when not even those fit.
    fn layout_of(&mut self, b: &StateBatch) -> Result<Option<Layout>, TelemetryError> {
        // A unit whose events came first already holds its place among the units with
        // channels of their own.
        let placed = self.events.contains_key(&(b.run.clone(), b.unit.clone()));
        if (placed || self.own_units < OWN_CHANNEL_UNITS)
            && self.writer()?.channels_left() > PER_UNIT_EXTRA
        {
            let channel = self.add_state_channel(b, false)?;
            if !placed {
                self.own_units += 1;
            }
            return Ok(Some(Layout::Own(channel)));
        }
        let shared_key = (b.run.clone(), b.signals.clone());
        if let Some(&i) = self.shared_index.get(&shared_key) {
            return Ok(Some(Layout::Shared(i)));
        }
        if self.writer()?.channels_left() < 3 {
            return Ok(None);
        }
        let channel = self.add_state_channel(b, true)?;
        self.shared.push(channel);
        self.shared_index.insert(shared_key, self.shared.len() - 1);
        Ok(Some(Layout::Shared(self.shared.len() - 1)))
    }

    /// Adds the state channel of a unit (with `shared`, of every unit of its run with that
    /// signal list: `ipm/<run>/units/state`, the unit in each message).
    fn add_state_channel(
        &mut self,
        b: &StateBatch,
        shared: bool,
    ) -> Result<StateChannel, TelemetryError> {
        let names: Vec<&str> = b.signals.iter().map(|s| s.name.as_str()).collect();
        let message = if shared {
            FlatMessage::shared(STATE_MESSAGE, &names)
        } else {
            FlatMessage::new(STATE_MESSAGE, &names)
        };
        let units: BTreeMap<&str, &str> = b
            .signals
            .iter()
            .map(|s| (s.name.as_str(), s.si_unit.as_str()))
            .collect();
        let unit = if shared { SHARED_UNIT } else { b.unit.as_str() };
        let mut meta = BTreeMap::from([
            ("run".to_string(), b.run.clone()),
            ("unit".to_string(), unit.to_string()),
            (
                "signals".to_string(),
                serde_json::to_string(&names).unwrap_or_default(),
            ),
            (
                "units".to_string(),
                serde_json::to_string(&units).unwrap_or_default(),
            ),
        ]);
        if shared {
            meta.insert(SHARED_KEY.to_string(), "true".to_string());
        }
        let topic = key(&b.run, unit, StreamKind::State);
        let w = self.writer()?;
        let sid = w.add_schema(&message.full_name, "protobuf", &message.descriptor_set());
        let id = w
            .add_channel(sid, &topic, "protobuf", meta)
            .map_err(|e| self.fail(e))?;
        Ok(StateChannel { id, message })
    }
}

impl<W: Write> Sink for McapSink<W> {
    fn params(&mut self, p: &RunParams) -> Result<(), TelemetryError> {
        self.announced
            .insert((p.run.clone(), p.unit.clone()), p.clone());
        let mut meta = BTreeMap::from([
            ("run".to_string(), p.run.clone()),
            ("unit".to_string(), p.unit.clone()),
            (
                "signals".to_string(),
                serde_json::to_string(&p.signals).unwrap_or_default(),
            ),
        ]);
        match &p.params {
            Value::Object(m) => {
                for (k, v) in m {
                    meta.insert(
                        format!("param.{k}"),
                        v.as_str().map_or_else(|| v.to_string(), str::to_string),
                    );
                }
            }
            other => {
                meta.insert("params".into(), other.to_string());
            }
        }
        meta.insert("software".into(), p.software.to_string());
        let r = self.writer()?.metadata("params", &meta);
        r.map_err(|e| self.fail(e))
    }

    fn state(&mut self, b: &StateBatch) -> Result<(), TelemetryError> {
        let k = (b.run.clone(), b.unit.clone());
        let (signals, layout) = match self.states.remove(&k) {
            Some((signals, layout)) if signals == b.signals => (signals, layout),
            Some(first) => {
                self.states.insert(k, first);
                self.refuse_batch(b, "a unit sent other columns than in its first batch");
                return Ok(());
            }
            None => match self.layout_of(b)? {
                Some(layout) => (b.signals.clone(), layout),
                None => {
                    self.refuse_batch(b, "the file holds as many channels as MCAP allows");
                    return Ok(());
                }
            },
        };
        let (c, unit) = match &layout {
            Layout::Own(channel) => (channel, None),
            Layout::Shared(i) => (&self.shared[*i], Some(b.unit.as_str())),
        };
        let mut buf = std::mem::take(&mut self.buf);
        let mut result = Ok(());
        for row in 0..b.len() {
            let t = time_nanos(b.time[row]);
            let values = std::iter::once(b.time[row]).chain(b.values.iter().map(|col| col[row]));
            match unit {
                None => c.message.encode(&mut buf, values),
                Some(unit) => c.message.encode_shared(&mut buf, values, unit),
            }
            let Some(w) = self.writer.as_mut() else {
                break;
            };
            if let Err(e) = w.message(c.id, t, t, &buf) {
                result = Err(e);
                break;
            }
        }
        self.buf = buf;
        let own = matches!(layout, Layout::Own(_));
        self.states.insert(k, (signals, layout));
        let result = match result {
            Err(e) => Err(self.fail(e)),
            Ok(()) => self.writer().map(|_| ()),
        };
        // Units on shared channels are many (a study's grid): no scene of their own.
        result.and_then(|()| if own { self.scene(b) } else { Ok(()) })
    }

    fn event(&mut self, e: &Event) -> Result<(), TelemetryError> {
        let k = (e.run.clone(), e.unit.clone());
        // A unit on shared channels (or one that will be: its events may come first) writes
        // its events to its run's shared event channels.
        let shared = match self.states.get(&k) {
            Some((_, layout)) => matches!(layout, Layout::Shared(_)),
            None => self.own_units >= OWN_CHANNEL_UNITS && !self.events.contains_key(&k),
        };
        let known = if shared {
            self.shared_events.get(&e.run)
        } else {
            self.events.get(&k)
        };
        let (id, log_id) = match known {
            Some(ids) => *ids,
            None => {
                if self.writer()?.channels_left() < 2 {
                    self.refuse_event("the file holds as many channels as MCAP allows");
                    return Ok(());
                }
                let unit = if shared { SHARED_UNIT } else { e.unit.as_str() };
                let topic = key(&e.run, unit, StreamKind::Event);
                let mut meta = BTreeMap::from([
                    ("run".to_string(), e.run.clone()),
                    ("unit".to_string(), unit.to_string()),
                ]);
                if shared {
                    meta.insert(SHARED_KEY.to_string(), "true".to_string());
                }
                let schema = event_schema().to_string();
                let w = self.writer()?;
                let sid = w.add_schema("ipm.event", "jsonschema", schema.as_bytes());
                let r = w.add_channel(sid, &topic, "json", meta);
                let id = r.map_err(|err| self.fail(err))?;
                let log_topic = format!("ipm/{}/{unit}/log", e.run);
                let log = self.add_foxglove_channel::<Log>(&log_topic, &e.run, unit)?;
                if shared {
                    self.shared_events.insert(e.run.clone(), (id, log));
                } else {
                    // Events before any state: the unit takes its place among those with
                    // channels of their own now, so its samples follow it there.
                    if !self.states.contains_key(&k) {
                        self.own_units += 1;
                    }
                    self.events.insert(k, (id, log));
                }
                (id, log)
            }
        };
        let mut text = String::new();
        let _ = write!(
            text,
            "{{\"time\":{},\"kind\":\"{}\",\"detail\":{}",
            if e.time.is_finite() {
                self.fmt.format_finite(e.time).to_string()
            } else {
                "null".into()
            },
            e.kind.as_str(),
            quoted(&e.detail)
        );
        if shared {
            let _ = write!(text, ",\"unit\":{}", quoted(&e.unit));
        }
        text.push('}');
        let t = time_nanos(e.time);
        let line = if e.detail.is_empty() {
            e.kind.as_str().to_string()
        } else {
            format!("{}: {}", e.kind.as_str(), e.detail)
        };
        let mut log = std::mem::take(&mut self.buf);
        let record = event_log(e.time, &line, &e.unit, e.kind == EventKind::Fallen);
        if let Err(message) = encode(&record, &mut log) {
            self.buf = log;
            return Err(TelemetryError::Mcap {
                path: self.path.clone(),
                message,
            });
        }
        let w = self.writer()?;
        let r = w
            .message(id, t, t, text.as_bytes())
            .and_then(|()| w.message(log_id, t, t, &log));
        self.buf = log;
        r.map_err(|err| self.fail(err))
    }

    fn checkpoint(&mut self) -> Result<(), TelemetryError> {
        let r = self.writer()?.checkpoint();
        r.map_err(|e| self.fail(e))
    }

    fn finish(&mut self) -> Result<PathBuf, TelemetryError> {
        if let Some(msg) = &self.failed {
            return Err(TelemetryError::Mcap {
                path: self.path.clone(),
                message: msg.clone(),
            });
        }
        let Some(mut w) = self.writer.take() else {
            return Ok(self.path.clone());
        };
        if self.refused != Refused::default() {
            let r = &self.refused;
            tracing::warn!(
                "{}: {} state batches ({} samples) and {} events not recorded: {}",
                self.path.display(),
                r.batches,
                r.samples,
                r.events,
                r.first.as_deref().unwrap_or("")
            );
            let meta = BTreeMap::from([
                ("batches".to_string(), r.batches.to_string()),
                ("samples".to_string(), r.samples.to_string()),
                ("events".to_string(), r.events.to_string()),
                ("reason".to_string(), r.first.clone().unwrap_or_default()),
            ]);
            if let Err(e) = w.metadata("refused", &meta) {
                return Err(self.fail(e));
            }
        }
        match w.finish() {
            Ok(_) => match self.identity {
                Some(id) => id.check(&self.path).map(|()| self.path.clone()),
                None => Ok(self.path.clone()),
            },
            Err(e) => Err(self.fail(e)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A recording whose folder is removed while it is written ends with an error naming the
    /// file and the loss, never with "wrote"; a folder given as the file is refused at once.
    #[test]
    fn a_file_removed_while_recording_is_an_error_and_a_folder_is_no_file_name() {
        let dir = tempfile::tempdir().expect("temp dir");
        let sub = dir.path().join("out");
        let mut sink = McapSink::create(&sub.join("rec.mcap")).expect("sink");
        sink.state(&batch("u", &["com.x".to_string()]))
            .expect("state");
        std::fs::remove_dir_all(&sub).expect("remove the folder");
        let e = sink.finish().expect_err("the file is gone");
        assert!(
            e.to_string().contains("removed while it was being written"),
            "{e}"
        );
        let e = McapSink::create(dir.path()).err().expect("a folder");
        assert!(e.to_string().contains("a folder, not a file name"), "{e}");
        assert_eq!(
            std::fs::read_dir(dir.path()).expect("dir").count(),
            0,
            "nothing created"
        );
    }

    fn batch(unit: &str, names: &[String]) -> StateBatch {
        StateBatch {
            run: "r".into(),
            unit: unit.into(),
            seq: 0,
            signals: names.iter().map(|n| Signal::new(n, "m")).collect(),
            time: vec![0.5],
            values: vec![vec![1.0]; names.len()],
        }
    }

    /// A peer that would need more channels than MCAP has, or changes a unit's columns, loses
    /// those batches only: counted, written into the file as `refused` metadata, and the
    /// recording before and after them is intact and readable.
    #[test]
    fn batches_beyond_the_channel_limit_or_with_changed_columns_are_counted_and_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let mut sink = McapSink::create(&dir.path().join("rec.mcap")).unwrap();
        let good = batch("good", &["com.x".to_string()]);
        sink.state(&good).unwrap();
        sink.state(&batch("good", &["zmp".to_string()])).unwrap();
        assert_eq!(sink.refused().batches, 1);
        // A peer announcing a new run in every batch: each needs a channel, until none is left.
        let hostile = 66_000;
        for i in 0..hostile {
            let mut b = batch("hostile", &["com.x".to_string()]);
            b.run = format!("h{i}");
            sink.state(&b).unwrap();
        }
        let over = sink.refused().batches - 1;
        assert!(over > 0, "the channels ran out");
        assert_eq!(sink.refused().samples, over + 1);
        sink.state(&good).unwrap();
        let path = sink.finish().unwrap();
        let bytes = std::fs::read(path).unwrap();
        let msgs: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        let good_msgs = msgs
            .iter()
            .filter(|m| m.channel.topic == "ipm/r/good/state")
            .count();
        assert_eq!(good_msgs, 2);
        assert_eq!(msgs.len() as u64, 2 + hostile - over);
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let index = summary
            .metadata_indexes
            .iter()
            .find(|m| m.name == "refused")
            .expect("a refused record");
        let refused = mcap::read::metadata(&bytes, index).unwrap();
        assert_eq!(refused.metadata["batches"], (over + 1).to_string());
    }

    #[test]
    fn one_protobuf_message_per_sample_with_every_signal() {
        let signals = vec![
            Signal::new("com.x", "m"),
            Signal::new("zmp", "m"),
            Signal::new("com.xd", "m/s"),
            Signal::new("fallen", ""),
        ];
        let b = StateBatch {
            run: "r".into(),
            unit: "u".into(),
            seq: 0,
            signals,
            time: vec![0.5, 0.75],
            values: vec![
                vec![0.25, 0.5],
                vec![f64::NAN, 1.0],
                vec![-1.0, -2.0],
                vec![0.0, 1.0],
            ],
        };
        let mut sink = McapSink::from_writer(Vec::new(), "mem.mcap".into()).unwrap();
        sink.state(&b).unwrap();
        let bytes = sink.writer.take().unwrap().finish().unwrap();
        let msgs: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        let topics: Vec<&str> = msgs.iter().map(|m| m.channel.topic.as_str()).collect();
        // One message per sample, every signal in it.
        assert_eq!(topics, ["ipm/r/u/state", "ipm/r/u/state"]);
        let first = &msgs[0];
        assert_eq!(
            first.channel.metadata["signals"],
            r#"["com.x","zmp","com.xd","fallen"]"#
        );
        assert_eq!(first.channel.message_encoding, "protobuf");
        let schema = first.channel.schema.as_ref().unwrap();
        assert_eq!(
            (schema.name.as_str(), schema.encoding.as_str()),
            ("ipm.State", "protobuf")
        );
        // time and the four signals: five tagged doubles, in column order.
        assert_eq!(first.data.len(), 45);
        assert_eq!(first.data[1..9], 0.5f64.to_le_bytes());
        assert_eq!(first.data[28..36], (-1.0f64).to_le_bytes());
        assert_eq!(msgs[1].log_time, 750_000_000);
        let (values, unit) = crate::telemetry::protobuf::decode_flat_shared(&msgs[1].data).unwrap();
        assert_eq!(values, [0.75, 0.5, 1.0, -2.0, 1.0]);
        assert_eq!(unit, None);
    }
}
