//! The wire format: versioned JSON messages for state batches, events and run parameters.
//!
//! Every message is one JSON object with `"format": "ipm-telemetry"`, `"version": 1` and a
//! `"type"` of `state`, `event` or `params`, so Python (or `jq`) decodes it with the standard
//! library alone. A state message is a *batch* of samples of one unit in columns: `time` holds
//! N simulation times in s and `values[i]` the N values of `signals[i]`, whose name and unit
//! come from the unit's variable table. A value that is not a finite number travels as `null`.
//! `seq` counts messages of one type per unit from 0, so a receiver sees what it missed.
//! This module knows the format only: no network, no files. Full description: docs/telemetry.md.

use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::Value;

/// Value of every message's `format` field.
pub const FORMAT: &str = "ipm-telemetry";
/// Version of the format described here; receivers reject other versions.
pub const VERSION: u32 = 1;

/// A signal's name and unit, as in the unit's variable table (`com.x`, `m`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Signal {
    /// Structured name; the part before the first dot is its group (`com`, `applied`).
    pub name: String,
    /// Unit symbol, empty for flags and pure numbers (flags are sent as 0 or 1).
    pub unit: String,
}

impl Signal {
    /// A signal from a name and a unit.
    pub fn new(name: impl Into<String>, unit: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            unit: unit.into(),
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

/// N samples of one unit, in columns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    #[serde(serialize_with = "ser_column", deserialize_with = "de_column")]
    pub time: Vec<f64>,
    /// One column per signal, each as long as `time`.
    #[serde(serialize_with = "ser_columns", deserialize_with = "de_columns")]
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
    /// The name used on the wire and in files.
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
    /// JSON, but not of this format.
    #[error("`format` is {0:?}, expected \"ipm-telemetry\"")]
    Foreign(String),
    /// This format, another version.
    #[error("format version {0} is not supported (this build reads version 1)")]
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

/// Encodes a state batch.
pub fn encode_state(b: &StateBatch) -> Vec<u8> {
    encode("state", b)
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
        Some("state") => {
            let b: StateBatch = serde_json::from_slice(bytes)?;
            b.check()?;
            Ok(Message::State(b))
        }
        Some("event") => Ok(Message::Event(serde_json::from_slice(bytes)?)),
        Some("params") => Ok(Message::Params(serde_json::from_slice(bytes)?)),
        other => Err(FormatError::Type(other.unwrap_or("").to_string())),
    }
}

fn ser_column<S: Serializer>(col: &[f64], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(col.len()))?;
    for v in col {
        // JSON has no NaN or infinity: they travel as null.
        if v.is_finite() {
            seq.serialize_element(v)?;
        } else {
            seq.serialize_element(&Option::<f64>::None)?;
        }
    }
    seq.end()
}

struct Col<'a>(&'a [f64]);

impl Serialize for Col<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        ser_column(self.0, s)
    }
}

fn ser_columns<S: Serializer>(cols: &[Vec<f64>], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(cols.len()))?;
    for c in cols {
        seq.serialize_element(&Col(c))?;
    }
    seq.end()
}

fn de_column<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let raw: Vec<Option<f64>> = Vec::deserialize(d)?;
    Ok(raw.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect())
}

fn de_columns<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Vec<f64>>, D::Error> {
    let raw: Vec<Vec<Option<f64>>> = Vec::deserialize(d)?;
    if raw.len() > 100_000 {
        return Err(D::Error::custom("more than 100000 value columns"));
    }
    Ok(raw
        .into_iter()
        .map(|c| c.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect())
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn state_batch_round_trips_with_nan_as_null() {
        let bytes = encode_state(&batch());
        let text = std::str::from_utf8(&bytes).unwrap();
        assert!(text.contains("\"format\":\"ipm-telemetry\""), "{text}");
        assert!(text.contains("null"), "{text}");
        let Message::State(b) = decode(&bytes).unwrap() else {
            panic!("not a state")
        };
        assert_eq!(b.time, vec![0.0, 0.001]);
        assert!(b.values[0][1].is_nan());
        assert_eq!(b.values[1], vec![0.0, 1.0]);
    }

    #[test]
    fn foreign_and_malformed_messages_are_named() {
        assert!(matches!(decode(b"not json"), Err(FormatError::Json(_))));
        assert!(matches!(
            decode(br#"{"format":"other"}"#),
            Err(FormatError::Foreign(_))
        ));
        assert!(matches!(
            decode(br#"{"format":"ipm-telemetry","version":9,"type":"state"}"#),
            Err(FormatError::Version(9))
        ));
        let mut b = batch();
        b.values[1].pop();
        assert!(matches!(
            decode(&encode_state(&b)),
            Err(FormatError::Shape(_))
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
