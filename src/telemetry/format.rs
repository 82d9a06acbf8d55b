//! The stream format, version 2: binary state batches, JSON events and run parameters.
//!
//! A state message is a *batch* of samples of one unit in columns, binary so that a million
//! samples a second cost memory copies, not number formatting and parsing: the 4 bytes
//! `IPMS`, a little-endian `u16` version and a `u16` 0, a `u32` header length H, H bytes of
//! a UTF-8 JSON header (`format`, `version`, `type: "state"`, `run`, `unit`, `seq`,
//! `signals` with names and units, `samples` N), zero padding to a multiple of 8 bytes, and
//! then `(1 + signals) * N` little-endian IEEE-754 doubles: the N simulation times in s,
//! then the N values of each signal in order. NaN and infinities travel as they are, and
//! every value arrives bit for bit. Python decodes it with `struct`, `json` and `array`.
//! Events and parameters are rare and stay UTF-8 JSON objects with `"format":
//! "ipm-telemetry"`, `"version": 2` and a `"type"` of `event` or `params`.
//! `seq` counts messages of one type per unit from 0, so a receiver sees what it missed.
//! This module knows the format only: no network, no files. Full description: docs/telemetry.md.

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Value of every message's `format` field.
pub const FORMAT: &str = "ipm-telemetry";
/// Version of the format described here; receivers reject other versions.
pub const VERSION: u32 = 2;
/// First bytes of a binary state batch.
pub const STATE_MAGIC: [u8; 4] = *b"IPMS";
/// Bytes before a state batch's JSON header: magic, version, reserved, header length.
const STATE_PREFIX: usize = 12;
/// Largest JSON header of a state batch a receiver accepts.
const MAX_STATE_HEADER: usize = 1 << 20;

/// A signal's name and unit, as in the unit's variable table (`com.x`, `m`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Signal {
    /// Structured name; the part before the first dot is its group (`com`, `applied`).
    pub name: String,
    /// Unit symbol, empty for flags and pure numbers (flags are sent as 0 or 1).
    #[serde(rename = "unit")]
    pub si_unit: String,
}

impl Signal {
    /// A signal from a name and a unit.
    pub fn new(name: impl Into<String>, unit: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            si_unit: unit.into(),
        }
    }

    /// The group (text before the first dot) and the field (the rest); no dot: no group.
    pub fn split(&self) -> (Option<&str>, &str) {
        match self.name.split_once('.') {
            Some((group, field)) => (Some(group), field),
            None => (None, &self.name),
        }
    }
}

/// Simulation time in s as whole nanoseconds, the time of MCAP records and Foxglove
/// timestamps (negative and non-finite times clamp to 0).
pub fn time_nanos(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}

/// Group of the signals without a dot (`cp`, `zmp`, `recovered`).
pub const MAIN_GROUP: &str = "main";

/// One signal group: its name and its (field, column) pairs.
pub type SignalGroup<'a> = (&'a str, Vec<(&'a str, usize)>);

/// Signals grouped by [`Signal::split`], in order of first appearance; the signals without a
/// group form [`MAIN_GROUP`]. MCAP channels and Rerun entities both follow it.
pub fn signal_groups(signals: &[Signal]) -> Vec<SignalGroup<'_>> {
    let mut out: Vec<SignalGroup<'_>> = Vec::new();
    for (i, s) in signals.iter().enumerate() {
        let (g, field) = s.split();
        let g = g.unwrap_or(MAIN_GROUP);
        match out.iter_mut().find(|(name, _)| *name == g) {
            Some((_, fields)) => fields.push((field, i)),
            None => out.push((g, vec![(field, i)])),
        }
    }
    out
}

/// N samples of one unit, in columns.
#[derive(Debug, Clone, PartialEq)]
pub struct StateBatch {
    /// Run id.
    pub run: String,
    /// Unit (model or engine instance) name.
    pub unit: String,
    /// Message counter of this unit's state messages, from 0.
    pub seq: u64,
    /// The signals, in column order.
    pub signals: Vec<Signal>,
    /// Simulation time of each sample, s.
    pub time: Vec<f64>,
    /// One column per signal, each as long as `time`.
    pub values: Vec<Vec<f64>>,
}

impl StateBatch {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether the batch holds no sample.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Checks the shape: one column per signal, every column as long as `time`.
    pub fn check(&self) -> Result<(), FormatError> {
        if self.values.len() != self.signals.len() {
            return Err(FormatError::Shape(format!(
                "{} signals but {} value columns",
                self.signals.len(),
                self.values.len()
            )));
        }
        for (s, col) in self.signals.iter().zip(&self.values) {
            if col.len() != self.time.len() {
                return Err(FormatError::Shape(format!(
                    "signal `{}` has {} values for {} times",
                    s.name,
                    col.len(),
                    self.time.len()
                )));
            }
        }
        Ok(())
    }
}

/// What happened in a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// An external push force started (became non-zero).
    PushStart,
    /// The push force ended (back to zero).
    PushEnd,
    /// The controller switched strategy (detail: the new one).
    StrategySwitch,
    /// A footstep was placed (detail: where).
    StepPlaced,
    /// The recovery criterion started to hold.
    Recovered,
    /// The run fell (detail: why).
    Fallen,
}

impl EventKind {
    /// The name used in the stream and in files.
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::PushStart => "push_start",
            EventKind::PushEnd => "push_end",
            EventKind::StrategySwitch => "strategy_switch",
            EventKind::StepPlaced => "step_placed",
            EventKind::Recovered => "recovered",
            EventKind::Fallen => "fallen",
        }
    }
}

/// One event of one unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Run id.
    pub run: String,
    /// Unit name.
    pub unit: String,
    /// Message counter of this unit's events, from 0.
    pub seq: u64,
    /// Simulation time, s.
    pub time: f64,
    /// What happened.
    pub kind: EventKind,
    /// Free text (strategy name, step position, fall reason); may be empty.
    #[serde(default)]
    pub detail: String,
}

/// A run's parameters, announced once and served on request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunParams {
    /// Run id.
    pub run: String,
    /// Unit name.
    pub unit: String,
    /// The unit's signals (as in its state batches).
    pub signals: Vec<Signal>,
    /// Parameters: a JSON object of name to value (numbers, strings, ...).
    pub params: Value,
    /// Software versions (`ipm`, `format`, ...).
    #[serde(default)]
    pub software: Value,
}

/// Any message of the format.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    /// A batch of samples.
    State(StateBatch),
    /// An event.
    Event(Event),
    /// Run parameters.
    Params(RunParams),
}

impl Message {
    /// The run and unit the message belongs to.
    pub fn origin(&self) -> (&str, &str) {
        match self {
            Message::State(b) => (&b.run, &b.unit),
            Message::Event(e) => (&e.run, &e.unit),
            Message::Params(p) => (&p.run, &p.unit),
        }
    }
}

/// Why bytes are not a message of this format.
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// Not JSON, or JSON of the wrong shape.
    #[error("not an ipm-telemetry message: {0}")]
    Json(#[from] serde_json::Error),
    /// A binary state batch cut short or padded wrongly.
    #[error("malformed binary state batch: {0}")]
    Binary(String),
    /// JSON, but not of this format.
    #[error("`format` is {0:?}, expected \"ipm-telemetry\"")]
    Foreign(String),
    /// This format, another version.
    #[error("format version {0} is not supported (this build reads version 2)")]
    Version(u64),
    /// An unknown `type`.
    #[error("unknown message type {0:?}")]
    Type(String),
    /// Columns that do not fit together.
    #[error("malformed state batch: {0}")]
    Shape(String),
}

#[derive(Serialize)]
struct Envelope<'a, T> {
    format: &'static str,
    version: u32,
    #[serde(rename = "type")]
    kind: &'static str,
    #[serde(flatten)]
    body: &'a T,
}

fn encode<T: Serialize>(kind: &'static str, body: &T) -> Vec<u8> {
    let env = Envelope {
        format: FORMAT,
        version: VERSION,
        kind,
        body,
    };
    // Serialising plain structs of strings, numbers and JSON values cannot fail.
    serde_json::to_vec(&env).unwrap_or_default()
}

#[derive(Serialize, Deserialize)]
struct StateHeader<'a> {
    format: std::borrow::Cow<'a, str>,
    version: u32,
    #[serde(rename = "type")]
    kind: std::borrow::Cow<'a, str>,
    run: std::borrow::Cow<'a, str>,
    unit: std::borrow::Cow<'a, str>,
    seq: u64,
    signals: std::borrow::Cow<'a, [Signal]>,
    samples: u64,
}

/// Encodes a state batch (binary, see the module documentation).
pub fn encode_state(b: &StateBatch) -> Vec<u8> {
    use std::borrow::Cow;
    let header = StateHeader {
        format: Cow::Borrowed(FORMAT),
        version: VERSION,
        kind: Cow::Borrowed("state"),
        run: Cow::Borrowed(&b.run),
        unit: Cow::Borrowed(&b.unit),
        seq: b.seq,
        signals: Cow::Borrowed(&b.signals),
        samples: b.len() as u64,
    };
    // Serialising strings and numbers cannot fail.
    let json = serde_json::to_vec(&header).unwrap_or_default();
    let start = (STATE_PREFIX + json.len()).div_ceil(8) * 8;
    let mut out = Vec::with_capacity(start + 8 * b.len() * (1 + b.values.len()));
    out.extend_from_slice(&STATE_MAGIC);
    out.extend_from_slice(&(VERSION as u16).to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&json);
    out.resize(start, 0);
    for col in std::iter::once(&b.time).chain(&b.values) {
        for v in col {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

fn binary(why: impl Into<String>) -> FormatError {
    FormatError::Binary(why.into())
}

/// Decodes a binary state batch (the bytes start with [`STATE_MAGIC`]).
fn decode_state(bytes: &[u8]) -> Result<StateBatch, FormatError> {
    let word = |at: usize, n: usize| {
        bytes
            .get(at..at + n)
            .ok_or_else(|| binary(format!("{} bytes, shorter than its prefix", bytes.len())))
    };
    let version = u16::from_le_bytes([word(4, 2)?[0], word(4, 2)?[1]]);
    if u32::from(version) != VERSION {
        return Err(FormatError::Version(u64::from(version)));
    }
    let h = word(8, 4)?;
    let hlen = u32::from_le_bytes([h[0], h[1], h[2], h[3]]) as usize;
    if hlen > MAX_STATE_HEADER {
        return Err(binary(format!(
            "header length {hlen} exceeds {MAX_STATE_HEADER}"
        )));
    }
    let json = bytes
        .get(STATE_PREFIX..STATE_PREFIX + hlen)
        .ok_or_else(|| binary(format!("header of {hlen} bytes cut short")))?;
    let head: StateHeader<'_> = serde_json::from_slice(json)?;
    if head.format != FORMAT {
        return Err(FormatError::Foreign(head.format.into_owned()));
    }
    if head.version != VERSION {
        return Err(FormatError::Version(u64::from(head.version)));
    }
    if head.kind != "state" {
        return Err(FormatError::Type(head.kind.into_owned()));
    }
    let start = (STATE_PREFIX + hlen).div_ceil(8) * 8;
    let n = usize::try_from(head.samples).map_err(|_| binary("sample count too large"))?;
    let columns = head.signals.len() + 1;
    let body = bytes.get(start..).unwrap_or_default();
    let expected = n
        .checked_mul(columns)
        .and_then(|c| c.checked_mul(8))
        .ok_or_else(|| binary("sample count too large"))?;
    if body.len() != expected {
        return Err(binary(format!(
            "{} samples of {} signals need {expected} bytes of values, the message has {}",
            n,
            columns - 1,
            body.len()
        )));
    }
    let mut cols = body.chunks_exact(8 * n.max(1)).map(|c| {
        c.chunks_exact(8)
            .map(|w| f64::from_le_bytes([w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]]))
            .collect::<Vec<f64>>()
    });
    let time = if n == 0 {
        Vec::new()
    } else {
        cols.next().unwrap_or_default()
    };
    let values = if n == 0 {
        vec![Vec::new(); columns - 1]
    } else {
        cols.collect()
    };
    Ok(StateBatch {
        run: head.run.into_owned(),
        unit: head.unit.into_owned(),
        seq: head.seq,
        signals: head.signals.into_owned(),
        time,
        values,
    })
}

/// Encodes an event.
pub fn encode_event(e: &Event) -> Vec<u8> {
    encode("event", e)
}

/// Encodes run parameters.
pub fn encode_params(p: &RunParams) -> Vec<u8> {
    encode("params", p)
}

#[derive(Deserialize)]
struct Header {
    format: Option<String>,
    version: Option<u64>,
    #[serde(rename = "type")]
    kind: Option<String>,
}

/// Decodes any message, checking format, version and (for batches) shape.
pub fn decode(bytes: &[u8]) -> Result<Message, FormatError> {
    if bytes.starts_with(&STATE_MAGIC) {
        let b = decode_state(bytes)?;
        b.check()?;
        return Ok(Message::State(b));
    }
    // Two passes over the bytes (header, then the typed body) are cheaper than one parse into
    // a JSON tree: a batch holds thousands of numbers.
    let header: Header = serde_json::from_slice(bytes)?;
    match header.format.as_deref() {
        Some(FORMAT) => {}
        other => return Err(FormatError::Foreign(other.unwrap_or("").to_string())),
    }
    match header.version {
        Some(v) if v == u64::from(VERSION) => {}
        other => return Err(FormatError::Version(other.unwrap_or(0))),
    }
    match header.kind.as_deref() {
        Some("state") => Err(FormatError::Binary(
            "a state batch in JSON: version 2 sends state batches in binary".into(),
        )),
        Some("event") => Ok(Message::Event(serde_json::from_slice(bytes)?)),
        Some("params") => Ok(Message::Params(serde_json::from_slice(bytes)?)),
        other => Err(FormatError::Type(other.unwrap_or("").to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signals_group_by_their_prefix_in_order_of_first_appearance() {
        let sig: Vec<Signal> = ["com.x", "cp", "applied.cop", "com.xd", "fallen"]
            .iter()
            .map(|n| Signal::new(*n, ""))
            .collect();
        assert_eq!(
            signal_groups(&sig),
            vec![
                ("com", vec![("x", 0), ("xd", 3)]),
                (MAIN_GROUP, vec![("cp", 1), ("fallen", 4)]),
                ("applied", vec![("cop", 2)]),
            ]
        );
    }

    fn batch() -> StateBatch {
        StateBatch {
            run: "r1".into(),
            unit: "lipm".into(),
            seq: 3,
            signals: vec![Signal::new("com.x", "m"), Signal::new("fallen", "")],
            time: vec![0.0, 0.001],
            values: vec![vec![0.01, f64::NAN], vec![0.0, 1.0]],
        }
    }

    #[test]
    fn state_batch_round_trips_bit_for_bit() {
        let mut b0 = batch();
        b0.values[0][0] = f64::from_bits(0x7ff8_0000_dead_beef);
        let bytes = encode_state(&b0);
        assert_eq!(&bytes[..4], b"IPMS");
        assert_eq!(bytes.len() % 8, 0);
        let Message::State(b) = decode(&bytes).unwrap() else {
            panic!("not a state")
        };
        assert_eq!(b.time, vec![0.0, 0.001]);
        assert_eq!(b.values[0][0].to_bits(), 0x7ff8_0000_dead_beef);
        assert!(b.values[0][1].is_nan());
        assert_eq!(b.values[1], vec![0.0, 1.0]);
        assert_eq!((b.run.as_str(), b.unit.as_str(), b.seq), ("r1", "lipm", 3));
        let mut empty = batch();
        empty.time.clear();
        empty.values.iter_mut().for_each(Vec::clear);
        let Message::State(e) = decode(&encode_state(&empty)).unwrap() else {
            panic!("not a state")
        };
        assert!(e.is_empty() && e.values.len() == 2);
    }

    #[test]
    fn truncated_or_padded_batches_are_named() {
        let bytes = encode_state(&batch());
        for cut in [5, 11, 20, bytes.len() - 1] {
            let err = decode(&bytes[..cut]).unwrap_err();
            assert!(matches!(err, FormatError::Binary(_)), "{cut}: {err}");
        }
        let mut long = bytes.clone();
        long.extend_from_slice(&[0; 8]);
        assert!(matches!(decode(&long), Err(FormatError::Binary(_))));
        let mut v9 = bytes;
        v9[4] = 9;
        assert!(matches!(decode(&v9), Err(FormatError::Version(9))));
    }

    #[test]
    fn foreign_and_malformed_messages_are_named() {
        assert!(matches!(decode(b"not json"), Err(FormatError::Json(_))));
        assert!(matches!(
            decode(br#"{"format":"other"}"#),
            Err(FormatError::Foreign(_))
        ));
        assert!(matches!(
            decode(br#"{"format":"ipm-telemetry","version":9,"type":"event"}"#),
            Err(FormatError::Version(9))
        ));
        assert!(matches!(
            decode(br#"{"format":"ipm-telemetry","version":2,"type":"state"}"#),
            Err(FormatError::Binary(_))
        ));
    }

    #[test]
    fn events_use_snake_case_kinds() {
        let e = Event {
            run: "r".into(),
            unit: "u".into(),
            seq: 0,
            time: 0.5,
            kind: EventKind::PushStart,
            detail: String::new(),
        };
        let bytes = encode_event(&e);
        assert!(std::str::from_utf8(&bytes)
            .unwrap()
            .contains("\"kind\":\"push_start\""));
        assert_eq!(decode(&bytes).unwrap(), Message::Event(e));
    }
}
