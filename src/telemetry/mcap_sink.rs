//! MCAP recording: zstd chunks, one JSON message per sample, `jsonschema` schemas.
//!
//! Channels: `ipm/<run>/<unit>/state` (one per unit: every signal of a sample in one message,
//! the signal groups as small objects, `{"time":0.01,"com":{"x":..,"xd":..},"zmp":..}`) and
//! `ipm/<run>/<unit>/event`. `log_time = publish_time =` simulation time in ns, so Foxglove and
//! PlotJuggler plot on the simulation clock. Metadata records: `ipm` (format and software
//! versions, written first) and one `params` record per unit (written when its parameters
//! arrive). A write error (a full disk) stops the sink: the file keeps every chunk written
//! before it, and `ipm record --recover` makes it readable.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use serde_json::{json, Map, Value};

use super::format::{Event, RunParams, Signal, StateBatch};
use super::keys::{key, Stream};
use super::sink::{create_new_file, Sink};
use super::TelemetryError;

/// Uncompressed bytes per chunk: what a crash can lose at most (with the 1 s checkpoints).
const CHUNK_SIZE: u64 = 1 << 20;

/// The per-sample JSON layout of one signal list: text pieces around the values.
#[derive(Debug, Clone)]
struct Template {
    /// `pieces[i]` comes before value slot `i`; the last piece closes the object.
    pieces: Vec<String>,
    /// Column of each value slot (`None`: the time).
    slots: Vec<Option<usize>>,
}

/// A group name (`None`: a top-level signal) and its fields with their column numbers.
type Group<'a> = (Option<&'a str>, Vec<(&'a str, usize)>);

/// Signals grouped by their prefix, in order of first appearance.
fn groups(signals: &[Signal]) -> Vec<Group<'_>> {
    let mut out: Vec<Group<'_>> = Vec::new();
    for (i, s) in signals.iter().enumerate() {
        match s.split() {
            (Some(g), field) => match out.iter_mut().find(|(name, _)| *name == Some(g)) {
                Some((_, fields)) => fields.push((field, i)),
                None => out.push((Some(g), vec![(field, i)])),
            },
            (None, name) => out.push((None, vec![(name, i)])),
        }
    }
    out
}

fn quoted(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"?\"".into())
}

impl Template {
    fn new(signals: &[Signal]) -> Self {
        let mut pieces = vec![String::from("{\"time\":")];
        let mut slots = vec![None];
        let mut cur = String::new();
        for (group, fields) in groups(signals) {
            match group {
                None => {
                    let (name, col) = fields[0];
                    cur.push_str(&format!(",{}:", quoted(name)));
                    pieces.push(std::mem::take(&mut cur));
                    slots.push(Some(col));
                }
                Some(g) => {
                    cur.push_str(&format!(",{}:{{", quoted(g)));
                    for (k, (field, col)) in fields.iter().enumerate() {
                        if k > 0 {
                            cur.push(',');
                        }
                        cur.push_str(&format!("{}:", quoted(field)));
                        pieces.push(std::mem::take(&mut cur));
                        slots.push(Some(*col));
                    }
                    cur.push('}');
                }
            }
        }
        cur.push('}');
        pieces.push(cur);
        Self { pieces, slots }
    }

    /// Writes sample `row` of `b` into `out`.
    fn render(&self, b: &StateBatch, row: usize, out: &mut String, fmt: &mut ryu::Buffer) {
        out.clear();
        for (piece, slot) in self.pieces.iter().zip(&self.slots) {
            out.push_str(piece);
            let v = match slot {
                None => b.time[row],
                Some(c) => b.values[*c][row],
            };
            if v.is_finite() {
                out.push_str(fmt.format_finite(v));
            } else {
                out.push_str("null");
            }
        }
        if let Some(last) = self.pieces.last() {
            out.push_str(last);
        }
    }
}

/// The JSON schema of a signal list's messages.
fn state_schema(unit: &str, signals: &[Signal]) -> Value {
    let number = |unit: &str| {
        let description = if unit.is_empty() {
            "dimensionless (flags: 0 or 1)".to_string()
        } else {
            format!("unit: {unit}")
        };
        json!({"type": "number", "description": description})
    };
    let mut props = Map::new();
    props.insert(
        "time".into(),
        json!({"type": "number", "description": "simulation time, s"}),
    );
    for (group, fields) in groups(signals) {
        match group {
            None => {
                let (name, col) = fields[0];
                props.insert(name.into(), number(&signals[col].unit));
            }
            Some(g) => {
                let mut inner = Map::new();
                for (field, col) in fields {
                    inner.insert(field.into(), number(&signals[col].unit));
                }
                props.insert(g.into(), json!({"type": "object", "properties": inner}));
            }
        }
    }
    json!({
        "title": format!("ipm state of {unit}"),
        "type": "object",
        "properties": props,
    })
}

fn event_schema() -> Value {
    json!({
        "title": "ipm event",
        "type": "object",
        "properties": {
            "time": {"type": "number", "description": "simulation time, s"},
            "kind": {"type": "string", "enum": ["push_start", "push_end", "strategy_switch", "step_placed", "recovered", "fallen"]},
            "detail": {"type": "string"}
        }
    })
}

/// Simulation time in s to MCAP nanoseconds (negative and non-finite times clamp to 0).
fn nanos(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}

struct StateChannel {
    id: u16,
    template: Template,
}

/// Writes telemetry into an MCAP file.
pub struct McapSink<W: Write + Seek = BufWriter<File>> {
    writer: Option<Writer<W>>,
    path: PathBuf,
    states: HashMap<(String, String, Vec<Signal>), StateChannel>,
    events: HashMap<(String, String), u16>,
    sequence: u32,
    line: String,
    fmt: ryu::Buffer,
    failed: Option<String>,
    messages: u64,
}

impl McapSink<BufWriter<File>> {
    /// Creates the file at `path`, or at a numbered free name if it exists (never overwrites).
    pub fn create(path: &Path) -> Result<Self, TelemetryError> {
        let (file, path) = create_new_file(path)?;
        Self::from_writer(BufWriter::with_capacity(1 << 20, file), path)
    }
}

impl<W: Write + Seek> McapSink<W> {
    /// A sink over any seekable writer (`path` names it in messages).
    pub fn from_writer(w: W, path: PathBuf) -> Result<Self, TelemetryError> {
        let options = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .chunk_size(Some(CHUNK_SIZE))
            .profile("")
            .library(format!("ipm {}", env!("CARGO_PKG_VERSION")));
        let mcap_err = |e: mcap::McapError| TelemetryError::Mcap {
            path: path.clone(),
            message: e.to_string(),
        };
        let mut writer = options.create(w).map_err(mcap_err)?;
        let mut meta = BTreeMap::new();
        if let Value::Object(m) = super::software() {
            for (k, v) in m {
                meta.insert(k, v.as_str().map_or_else(|| v.to_string(), str::to_string));
            }
        }
        writer
            .write_metadata(&Metadata {
                name: "ipm".into(),
                metadata: meta,
            })
            .map_err(mcap_err)?;
        Ok(Self {
            writer: Some(writer),
            path,
            states: HashMap::new(),
            events: HashMap::new(),
            sequence: 0,
            line: String::with_capacity(512),
            fmt: ryu::Buffer::new(),
            failed: None,
            messages: 0,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    fn fail(&mut self, e: mcap::McapError) -> TelemetryError {
        let message = format!(
            "{e}; the file keeps every chunk written before this error (run `ipm record --recover {}` to make it readable)",
            self.path.display()
        );
        self.failed = Some(message.clone());
        // Writing on would only fail again: stop here, without the summary.
        if let Some(w) = self.writer.take() {
            drop(w.into_inner());
        }
        TelemetryError::Mcap {
            path: self.path.clone(),
            message,
        }
    }

    fn writer(&mut self) -> Result<&mut Writer<W>, TelemetryError> {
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

    fn state_channel(&mut self, b: &StateBatch) -> Result<&StateChannel, TelemetryError> {
        let k = (b.run.clone(), b.unit.clone(), b.signals.clone());
        if !self.states.contains_key(&k) {
            let schema = state_schema(&b.unit, &b.signals).to_string();
            let units: BTreeMap<&str, &str> = b
                .signals
                .iter()
                .map(|s| (s.name.as_str(), s.unit.as_str()))
                .collect();
            let meta = BTreeMap::from([
                ("run".to_string(), b.run.clone()),
                ("unit".to_string(), b.unit.clone()),
                (
                    "units".to_string(),
                    serde_json::to_string(&units).unwrap_or_default(),
                ),
            ]);
            let topic = key(&b.run, &b.unit, Stream::State);
            let w = self.writer()?;
            let id = w
                .add_schema(
                    &format!("ipm.state.{}", b.unit),
                    "jsonschema",
                    schema.as_bytes(),
                )
                .and_then(|sid| w.add_channel(sid, &topic, "json", &meta));
            let id = id.map_err(|e| self.fail(e))?;
            self.states.insert(
                k.clone(),
                StateChannel {
                    id,
                    template: Template::new(&b.signals),
                },
            );
        }
        self.states.get(&k).ok_or_else(|| TelemetryError::Mcap {
            path: self.path.clone(),
            message: "channel table lost an entry".into(),
        })
    }
}

impl<W: Write + Seek> Sink for McapSink<W> {
    fn params(&mut self, p: &RunParams) -> Result<(), TelemetryError> {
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
        let r = self.writer()?.write_metadata(&Metadata {
            name: "params".into(),
            metadata: meta,
        });
        r.map_err(|e| self.fail(e))
    }

    fn state(&mut self, b: &StateBatch) -> Result<(), TelemetryError> {
        let (id, template) = {
            let c = self.state_channel(b)?;
            (c.id, c.template.clone())
        };
        let mut line = std::mem::take(&mut self.line);
        let mut fmt = ryu::Buffer::new();
        let mut result = Ok(());
        for row in 0..b.len() {
            template.render(b, row, &mut line, &mut fmt);
            let t = nanos(b.time[row]);
            let header = MessageHeader {
                channel_id: id,
                sequence: self.sequence,
                log_time: t,
                publish_time: t,
            };
            self.sequence = self.sequence.wrapping_add(1);
            let w = self.writer()?;
            if let Err(e) = w.write_to_known_channel(&header, line.as_bytes()) {
                result = Err(self.fail(e));
                break;
            }
            self.messages += 1;
        }
        self.line = line;
        result
    }

    fn event(&mut self, e: &Event) -> Result<(), TelemetryError> {
        let k = (e.run.clone(), e.unit.clone());
        let id = match self.events.get(&k) {
            Some(id) => *id,
            None => {
                let topic = key(&e.run, &e.unit, Stream::Event);
                let meta = BTreeMap::from([
                    ("run".to_string(), e.run.clone()),
                    ("unit".to_string(), e.unit.clone()),
                ]);
                let schema = event_schema().to_string();
                let w = self.writer()?;
                let id = w
                    .add_schema("ipm.event", "jsonschema", schema.as_bytes())
                    .and_then(|sid| w.add_channel(sid, &topic, "json", &meta))
                    .map_err(|err| self.fail(err))?;
                self.events.insert(k, id);
                id
            }
        };
        let mut text = String::new();
        let _ = write!(
            text,
            "{{\"time\":{},\"kind\":\"{}\",\"detail\":{}}}",
            if e.time.is_finite() {
                self.fmt.format_finite(e.time).to_string()
            } else {
                "null".into()
            },
            e.kind.as_str(),
            quoted(&e.detail)
        );
        let t = nanos(e.time);
        let header = MessageHeader {
            channel_id: id,
            sequence: self.sequence,
            log_time: t,
            publish_time: t,
        };
        self.sequence = self.sequence.wrapping_add(1);
        let r = self
            .writer()?
            .write_to_known_channel(&header, text.as_bytes());
        r.map_err(|err| self.fail(err))?;
        self.messages += 1;
        Ok(())
    }

    fn checkpoint(&mut self) -> Result<(), TelemetryError> {
        let r = self.writer()?.flush();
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
        if let Err(e) = w.finish() {
            self.writer = Some(w);
            return Err(self.fail(e));
        }
        let mut inner = w.into_inner();
        inner.flush().map_err(|source| TelemetryError::Io {
            path: self.path.clone(),
            source,
        })?;
        Ok(self.path.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_render_as_grouped_json_matching_the_schema() {
        let signals = vec![
            Signal::new("com.x", "m"),
            Signal::new("zmp", "m"),
            Signal::new("com.xd", "m/s"),
        ];
        let b = StateBatch {
            run: "r".into(),
            unit: "u".into(),
            seq: 0,
            signals: signals.clone(),
            time: vec![0.5],
            values: vec![vec![0.25], vec![f64::NAN], vec![-1.0]],
        };
        let mut out = String::new();
        Template::new(&signals).render(&b, 0, &mut out, &mut ryu::Buffer::new());
        let v: Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["time"], 0.5);
        assert_eq!(v["com"]["x"], 0.25);
        assert_eq!(v["com"]["xd"], -1.0);
        assert!(v["zmp"].is_null());
        let schema = state_schema("u", &signals);
        assert_eq!(
            schema["properties"]["com"]["properties"]["xd"]["type"],
            "number"
        );
    }
}
