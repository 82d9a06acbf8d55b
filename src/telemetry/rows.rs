//! One unit's stream, the one path every recording takes: [`UnitStream`] batches a unit's
//! samples and numbers its events, in stream order, and hands both to a [`Destination`] (the
//! Zenoh publisher's sender, a file sink). The run loop, the FMU, the walking run and the
//! co-simulation master all feed it the same way while they run.
//!
//! The simulation thread only appends: a run-loop [`Sample`] as it is (a copy), or a row of
//! values to one flat buffer. Reading each signal out of the samples and turning rows into the
//! format's columns happen on the thread that sends or writes them ([`RowBlock::into_batch`]).

use serde_json::Value;

use crate::run::Sample;
use crate::unit::Observed;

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
    /// Row-major: time, then the signals, per sample pushed as values.
    rows: Vec<f64>,
    /// Run-loop samples, as they came (empty while `rows` holds any: the order is kept).
    samples: Vec<Sample>,
}

/// Rows taken out of a [`RowBuffer`], not yet in columns.
#[derive(Debug, Clone, PartialEq)]
pub struct RowBlock {
    run: String,
    unit: String,
    signals: Vec<Signal>,
    readers: Vec<SignalReader>,
    seq: u64,
    rows: Vec<f64>,
    samples: Vec<Sample>,
}

impl RowBlock {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.rows.len() / (self.signals.len() + 1) + self.samples.len()
    }

    /// Whether the block holds no sample.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty() && self.samples.is_empty()
    }

    /// The samples in columns, as the format sends them: rows first, then the run-loop
    /// samples, each signal read out of them here.
    pub fn into_batch(self) -> StateBatch {
        let width = self.signals.len() + 1;
        let n_rows = self.rows.len() / width;
        let n = n_rows + self.samples.len();
        let mut time = Vec::with_capacity(n);
        let mut values: Vec<Vec<f64>> = (1..width).map(|_| Vec::with_capacity(n)).collect();
        for r in 0..n_rows {
            time.push(self.rows[r * width]);
            for (c, column) in values.iter_mut().enumerate() {
                column.push(self.rows[r * width + 1 + c]);
            }
        }
        // A column at a time: one getter over every sample.
        let observed: Vec<Observed> = self.samples.iter().map(Observed::of_sample).collect();
        time.extend(self.samples.iter().map(|s| s.time));
        for (column, reader) in values.iter_mut().zip(&self.readers) {
            column.extend(observed.iter().map(|o| reader.read(o)));
        }
        StateBatch {
            time,
            values,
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
            samples: Vec::new(),
        }
    }

    /// The signals, in column order.
    pub fn signals(&self) -> &[Signal] {
        &self.signals
    }

    /// Samples buffered now.
    pub fn len(&self) -> usize {
        // Asked at every sample (`is_full`): no division while only run-loop samples are held.
        if self.rows.is_empty() {
            return self.samples.len();
        }
        self.rows.len() / (self.signals.len() + 1) + self.samples.len()
    }

    /// Whether nothing is buffered.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty() && self.samples.is_empty()
    }

    /// Whether the buffer holds a full batch.
    pub fn is_full(&self) -> bool {
        self.len() >= self.capacity
    }

    /// Adds one sample: `values` in signal order (missing values become NaN, extra ones are
    /// ignored).
    pub fn push(&mut self, time: f64, values: &[f64]) {
        self.rows_from_samples();
        self.rows.push(time);
        let n = self.signals.len();
        self.rows
            .extend((0..n).map(|i| values.get(i).copied().unwrap_or(f64::NAN)));
    }

    /// Adds a run-loop sample (a copy: its signals are read when the block becomes a batch);
    /// signals a sample does not carry get NaN.
    pub fn push_sample(&mut self, s: &Sample) {
        if self.rows.is_empty() {
            if self.samples.capacity() == 0 {
                self.samples.reserve_exact(self.capacity);
            }
            self.samples.push(*s);
        } else {
            // After rows of values (a stream that mixes both): a row too, to keep the order.
            self.push_row_of(s);
        }
    }

    /// Turns the buffered samples into rows, before a row of values follows them.
    fn rows_from_samples(&mut self) {
        for s in std::mem::take(&mut self.samples) {
            self.push_row_of(&s);
        }
    }

    /// A run-loop sample as a row: time, then each signal read out of it.
    fn push_row_of(&mut self, s: &Sample) {
        self.rows.push(s.time);
        self.rows.extend(sample_values(s, &self.readers));
    }

    /// The buffered rows (`None` if empty); the buffer starts over.
    pub fn take_block(&mut self) -> Option<RowBlock> {
        if self.is_empty() {
            return None;
        }
        // The next block's buffer of the kind this one used, made here rather than at a push.
        let (rows, samples) = if self.samples.is_empty() {
            let cap = self.capacity * (self.signals.len() + 1);
            (
                std::mem::replace(&mut self.rows, Vec::with_capacity(cap)),
                Vec::new(),
            )
        } else {
            let cap = self.capacity;
            (
                Vec::new(),
                std::mem::replace(&mut self.samples, Vec::with_capacity(cap)),
            )
        };
        let block = RowBlock {
            run: self.run.clone(),
            unit: self.unit.clone(),
            signals: self.signals.clone(),
            readers: self.readers.clone(),
            seq: self.seq,
            rows,
            samples,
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

    /// Run-loop samples are kept as they are and read out when the block becomes a batch; a
    /// stream mixing them with rows of values keeps its order either way round.
    #[test]
    fn samples_are_read_out_at_the_batch_in_stream_order() {
        let signals = vec![Signal::new("com.x", "m"), Signal::new("applied.cop", "m")];
        let sample = |t: f64| {
            let mut s = Sample {
                time: t,
                outputs: Default::default(),
                input: Default::default(),
                at_rest: false,
                fallen: false,
            };
            s.outputs.x = 10.0 * t;
            s.input.cop = -t;
            s
        };
        let mut r = RowBuffer::new("r", "u", signals, 10);
        r.push_sample(&sample(0.0));
        r.push_sample(&sample(0.5));
        r.push(1.0, &[7.0, 8.0]);
        r.push_sample(&sample(1.5));
        assert_eq!(r.len(), 4);
        let b = r.take().expect("a batch");
        assert_eq!(b.time, [0.0, 0.5, 1.0, 1.5]);
        assert_eq!(b.values[0], [0.0, 5.0, 7.0, 15.0]);
        assert_eq!(b.values[1], [0.0, -0.5, 8.0, -1.5]);
        r.push_sample(&sample(2.0));
        let b = r.take().expect("a second batch");
        assert_eq!(
            (b.seq, b.time.as_slice(), b.values[0].as_slice()),
            (1, &[2.0][..], &[20.0][..])
        );
    }
}
