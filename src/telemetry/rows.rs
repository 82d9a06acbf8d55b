//! One unit's stream, the one path every recording takes: [`UnitStream`] batches a unit's
//! samples and numbers its events, in stream order, and hands both to a [`Destination`] (the
//! Zenoh publisher's sender, a file sink). The run loop, the FMU, the walking run and the
//! co-simulation master all feed it the same way while they run.
//!
//! The simulation thread only appends a row to one flat buffer (a few ns); turning rows into
//! the format's columns happens on the thread that sends or writes them
//! ([`RowBlock::into_batch`]).

use serde_json::Value;

use crate::run::Sample;

use super::format::{Event, EventKind, RunParams, Signal, StateBatch};
use super::signals::{sample_values, EventDetector, SignalReader};

/// Where a [`UnitStream`] hands its batches and events, in stream order.
pub trait Destination {
    /// A block of samples.
    fn rows(&mut self, block: RowBlock);
    /// An event (every row before it was handed over first).
    fn event(&mut self, event: Event);
}

/// One unit's samples and events on their way to a [`Destination`]: rows are batched, events
/// numbered, and an event always follows the rows before it (so a reader holding a unit's last
/// sample has every event up to it).
#[derive(Debug, Clone)]
pub struct UnitStream {
    rows: RowBuffer,
    detector: EventDetector,
    event_seq: u64,
    samples: u64,
}

impl UnitStream {
    /// The stream of unit `unit` of run `run`: `signals` are its columns, `batch` samples go in
    /// one batch.
    pub fn new(run: &str, unit: &str, signals: Vec<Signal>, batch: usize) -> Self {
        Self {
            rows: RowBuffer::new(run, unit, signals, batch),
            detector: EventDetector::default(),
            event_seq: 0,
            samples: 0,
        }
    }

    /// The announcement of the stream: its columns and `params` (a JSON object).
    pub fn announcement(&self, params: Value) -> RunParams {
        RunParams {
            run: self.rows.run.clone(),
            unit: self.rows.unit.clone(),
            signals: self.rows.signals.clone(),
            params,
            software: super::software(),
        }
    }

    /// The run id.
    pub fn run(&self) -> &str {
        &self.rows.run
    }

    /// The unit name.
    pub fn unit(&self) -> &str {
        &self.rows.unit
    }

    /// The signals, in column order.
    pub fn signals(&self) -> &[Signal] {
        self.rows.signals()
    }

    /// Samples taken so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Samples buffered, not yet handed over.
    pub fn buffered(&self) -> usize {
        self.rows.len()
    }

    /// One sample given as values in signal order (missing values become NaN).
    pub fn push(&mut self, time: f64, values: &[f64], to: &mut impl Destination) {
        self.samples += 1;
        self.rows.push(time, values);
        self.hand_over_if_full(to);
    }

    /// A run-loop sample: first the events it implies (push start/end, recovered, fallen),
    /// then its row.
    pub fn sample(&mut self, s: &Sample, to: &mut impl Destination) {
        let kinds: Vec<EventKind> = self.detector.detect(s).collect();
        for kind in kinds {
            self.event(s.time, kind, String::new(), to);
        }
        self.samples += 1;
        self.rows.push_sample(s);
        self.hand_over_if_full(to);
    }

    /// An event now, after the rows buffered so far.
    pub fn event(&mut self, time: f64, kind: EventKind, detail: String, to: &mut impl Destination) {
        self.flush(to);
        let e = Event {
            run: self.rows.run.clone(),
            unit: self.rows.unit.clone(),
            seq: self.event_seq,
            time,
            kind,
            detail,
        };
        self.event_seq += 1;
        to.event(e);
    }

    /// Hands over the buffered rows now, however few.
    pub fn flush(&mut self, to: &mut impl Destination) {
        if let Some(b) = self.rows.take_block() {
            to.rows(b);
        }
    }

    fn hand_over_if_full(&mut self, to: &mut impl Destination) {
        if self.rows.is_full() {
            self.flush(to);
        }
    }
}

/// Builds batches of a fixed signal list.
#[derive(Debug, Clone)]
pub struct RowBuffer {
    run: String,
    unit: String,
    signals: Vec<Signal>,
    /// How each signal is read from a run-loop sample.
    readers: Vec<SignalReader>,
    capacity: usize,
    seq: u64,
    /// Row-major: time, then the signals, per sample.
    rows: Vec<f64>,
}

/// Rows taken out of a [`RowBuffer`], not yet in columns.
#[derive(Debug, Clone, PartialEq)]
pub struct RowBlock {
    run: String,
    unit: String,
    signals: Vec<Signal>,
    seq: u64,
    rows: Vec<f64>,
}

impl RowBlock {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.rows.len() / (self.signals.len() + 1)
    }

    /// Whether the block holds no sample.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The samples in columns, as the format sends them.
    pub fn into_batch(self) -> StateBatch {
        let width = self.signals.len() + 1;
        let n = self.len();
        let column = |c: usize| -> Vec<f64> { (0..n).map(|r| self.rows[r * width + c]).collect() };
        StateBatch {
            time: column(0),
            values: (1..width).map(column).collect(),
            run: self.run,
            unit: self.unit,
            seq: self.seq,
            signals: self.signals,
        }
    }
}

impl RowBuffer {
    /// A buffer for `signals`, sending a batch every `capacity` samples (at least 1).
    pub fn new(run: &str, unit: &str, signals: Vec<Signal>, capacity: usize) -> Self {
        let capacity = capacity.max(1);
        // Any signal a run-loop sample carries gets its reader, looked up by name once, so
        // `push_sample` works for every signal list built from the variable tables.
        let readers = signals
            .iter()
            .map(|s| SignalReader::named(&s.name))
            .collect();
        let width = signals.len() + 1;
        Self {
            run: run.to_string(),
            unit: unit.to_string(),
            signals,
            readers,
            capacity,
            seq: 0,
            rows: Vec::with_capacity(capacity * width),
        }
    }

    /// The signals, in column order.
    pub fn signals(&self) -> &[Signal] {
        &self.signals
    }

    /// Samples buffered now.
    pub fn len(&self) -> usize {
        self.rows.len() / (self.signals.len() + 1)
    }

    /// Whether nothing is buffered.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Whether the buffer holds a full batch.
    pub fn is_full(&self) -> bool {
        self.len() >= self.capacity
    }

    /// Adds one sample: `values` in signal order (missing values become NaN, extra ones are
    /// ignored).
    pub fn push(&mut self, time: f64, values: &[f64]) {
        self.rows.push(time);
        let n = self.signals.len();
        self.rows
            .extend((0..n).map(|i| values.get(i).copied().unwrap_or(f64::NAN)));
    }

    /// Adds a run-loop sample; signals a sample does not carry get NaN.
    pub fn push_sample(&mut self, s: &Sample) {
        self.rows.push(s.time);
        self.rows.extend(sample_values(s, &self.readers));
    }

    /// The buffered rows (`None` if empty); the buffer starts over.
    pub fn take_block(&mut self) -> Option<RowBlock> {
        if self.rows.is_empty() {
            return None;
        }
        let cap = self.capacity * (self.signals.len() + 1);
        let block = RowBlock {
            run: self.run.clone(),
            unit: self.unit.clone(),
            signals: self.signals.clone(),
            seq: self.seq,
            rows: std::mem::replace(&mut self.rows, Vec::with_capacity(cap)),
        };
        self.seq += 1;
        Some(block)
    }

    /// The buffered samples as a batch (`None` if empty); the buffer starts over.
    pub fn take(&mut self) -> Option<StateBatch> {
        self.take_block().map(RowBlock::into_batch)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_become_columns_in_signal_order() {
        let signals = vec![Signal::new("com.x", "m"), Signal::new("cp", "m")];
        let mut r = RowBuffer::new("r", "u", signals, 2);
        r.push(0.0, &[1.0, 2.0]);
        assert!(!r.is_full());
        r.push(0.5, &[3.0]);
        assert!(r.is_full());
        let b = r.take().expect("a batch");
        assert_eq!(b.time, [0.0, 0.5]);
        assert_eq!(b.values[0], [1.0, 3.0]);
        assert_eq!(b.values[1][0], 2.0);
        assert!(b.values[1][1].is_nan());
        assert!(r.is_empty() && r.take().is_none());
        r.push(1.0, &[0.0, 0.0]);
        assert_eq!(r.take().map(|b| b.seq), Some(1));
    }
}
