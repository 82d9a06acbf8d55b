//! One unit's stream, the one path every recording takes: [`UnitStream`] batches a unit's
//! samples and numbers its events, in stream order, and hands both to a [`Destination`] (the
//! Zenoh publisher's sender, a file sink). The run loop, the FMU, the walking run and the
//! co-simulation master all feed it the same way while they run.
//!
//! The simulation thread only appends: a run-loop [`Sample`] made in the buffer
//! ([`UnitStream::sample_of`]) or copied into it, or a row of values to one flat buffer.
//! Reading each signal out of the samples and turning rows into the format's columns happen on
//! the thread that sends or writes them ([`RowBlock::into_batch`]).

use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use serde_json::Value;

use crate::run::{Sample, Simulator};
use crate::unit::Observed;

use super::format::{Event, EventKind, RunParams, Signal, StateBatch};
use super::signals::{sample_values, EventDetector, SampleEvents, SignalReader};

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
            run: self.rows.columns.run.clone(),
            unit: self.rows.columns.unit.clone(),
            signals: self.rows.columns.signals.clone(),
            params,
            software: super::software(),
        }
    }

    /// The run id.
    pub fn run(&self) -> &str {
        &self.rows.columns.run
    }

    /// The unit name.
    pub fn unit(&self) -> &str {
        &self.rows.columns.unit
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
    #[inline]
    pub fn sample(&mut self, s: &Sample, to: &mut impl Destination) {
        let events = self.detector.detect(s);
        if !events.is_empty() {
            self.events_at(s.time, events, to);
        }
        self.samples += 1;
        self.rows.push_sample(s);
        self.hand_over_if_full(to);
    }

    /// The current sample of `sim`, as [`UnitStream::sample`] takes it, written straight into
    /// the buffer (the simulation thread's step: no copy of a sample only just written).
    #[inline]
    pub fn sample_of(&mut self, sim: &Simulator, to: &mut impl Destination) {
        let Some(s) = self.rows.push_sample_of(sim) else {
            self.sample(&sim.sample(), to);
            return;
        };
        let events = self.detector.detect(s);
        if !events.is_empty() {
            self.events_before_last(events, to);
        }
        self.samples += 1;
        self.hand_over_if_full(to);
    }

    /// The events of the sample just written in place, handed over before its row (which
    /// comes out of the buffer meanwhile: the rows before it go first).
    #[cold]
    #[inline(never)]
    fn events_before_last(&mut self, events: SampleEvents, to: &mut impl Destination) {
        let last = self.rows.pop_sample();
        debug_assert!(
            last.is_some(),
            "the sample just made in place is the last one"
        );
        if let Some(last) = last {
            self.events_at(last.time, events, to);
            self.rows.push_sample(&last);
        }
    }

    /// The events a sample implies; kept out of [`UnitStream::sample`], which the simulation
    /// thread runs at every step, since few samples have any.
    #[cold]
    #[inline(never)]
    fn events_at(&mut self, time: f64, events: SampleEvents, to: &mut impl Destination) {
        for kind in events {
            self.event(time, kind, String::new(), to);
        }
    }

    /// An event now, after the rows buffered so far.
    pub fn event(&mut self, time: f64, kind: EventKind, detail: String, to: &mut impl Destination) {
        self.flush(to);
        let e = Event {
            run: self.rows.columns.run.clone(),
            unit: self.rows.columns.unit.clone(),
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

/// What every block of one stream shares: whose it is, its columns and the spare buffers.
/// Blocks hold it by reference, so handing one over copies no string.
#[derive(Debug)]
struct Columns {
    run: String,
    unit: String,
    signals: Vec<Signal>,
    /// How each signal is read from a run-loop sample.
    readers: Vec<SignalReader>,
    spares: Mutex<Spares>,
}

impl Columns {
    /// The spare buffers. They are a list of empty buffers, whole after any panic, so a
    /// poisoned lock is taken as it is.
    fn spares(&self) -> MutexGuard<'_, Spares> {
        self.spares.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// Buffers of blocks that were read (or dropped), for the next blocks: the simulation thread
/// then writes into memory it already has, where a new block would be a fresh allocation
/// whose pages fault in (and a freed one may go back to the system).
#[derive(Debug)]
struct Spares {
    rows: Pool<f64>,
    samples: Pool<Sample>,
}

/// Spare buffers kept per stream and kind. At real-time rates one block fills while the one
/// before is read, so one spare is in use at a time; more would only hold memory (a full
/// block is 120 kB), and when the sender falls behind every block is queued anyway.
const SPARES: usize = 2;

/// Empty buffers of one kind, each with room for a block.
#[derive(Debug)]
struct Pool<T> {
    free: Vec<Vec<T>>,
    /// Values per block.
    room: usize,
}

impl<T> Pool<T> {
    fn new(room: usize) -> Self {
        Self {
            free: Vec::new(),
            room,
        }
    }

    /// An empty buffer with room for a block: a spare if there is one.
    fn take(&mut self) -> Vec<T> {
        self.free
            .pop()
            .unwrap_or_else(|| Vec::with_capacity(self.room))
    }

    /// Keeps `v` for a later block if it is full-size and fewer than [`SPARES`] are kept.
    fn give(&mut self, mut v: Vec<T>) {
        if v.capacity() >= self.room && self.free.len() < SPARES {
            v.clear();
            self.free.push(v);
        }
    }
}

/// Builds batches of a fixed signal list.
#[derive(Debug, Clone)]
pub struct RowBuffer {
    columns: Arc<Columns>,
    /// Values per row: the time and the signals (`columns.signals.len() + 1`, held here for
    /// the pushes).
    width: usize,
    /// Samples per block (the spare buffers in `columns` are made with room for it; held here
    /// for the check at every sample).
    capacity: usize,
    /// Samples buffered now, of either kind (asked at every sample, so counted, not divided).
    len: usize,
    seq: u64,
    /// Row-major: time, then the signals, per sample pushed as values.
    rows: Vec<f64>,
    /// Run-loop samples, as they came (empty while `rows` holds any: the order is kept).
    samples: Vec<Sample>,
}

/// Rows taken out of a [`RowBuffer`], not yet in columns. Its buffers go back to the stream's
/// spares when it is dropped.
#[derive(Debug, Clone)]
pub struct RowBlock {
    columns: Arc<Columns>,
    seq: u64,
    rows: Vec<f64>,
    samples: Vec<Sample>,
}

impl RowBlock {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.rows.len() / (self.columns.signals.len() + 1) + self.samples.len()
    }

    /// Whether the block holds no sample.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty() && self.samples.is_empty()
    }

    /// The samples in columns, as the format sends them: rows first, then the run-loop
    /// samples, each signal read out of them here.
    pub fn into_batch(self) -> StateBatch {
        let width = self.columns.signals.len() + 1;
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
        for (column, reader) in values.iter_mut().zip(&self.columns.readers) {
            column.extend(observed.iter().map(|o| reader.read(o)));
        }
        StateBatch {
            time,
            values,
            run: self.columns.run.clone(),
            unit: self.columns.unit.clone(),
            seq: self.seq,
            signals: self.columns.signals.clone(),
        }
    }
}

impl Drop for RowBlock {
    fn drop(&mut self) {
        let mut spares = self.columns.spares();
        spares.rows.give(std::mem::take(&mut self.rows));
        spares.samples.give(std::mem::take(&mut self.samples));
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
        let mut rows = Pool::new(capacity * width);
        let first = rows.take();
        let spares = Spares {
            rows,
            samples: Pool::new(capacity),
        };
        Self {
            rows: first,
            columns: Arc::new(Columns {
                run: run.to_string(),
                unit: unit.to_string(),
                signals,
                readers,
                spares: Mutex::new(spares),
            }),
            width,
            capacity,
            len: 0,
            seq: 0,
            samples: Vec::new(),
        }
    }

    /// The signals, in column order.
    pub fn signals(&self) -> &[Signal] {
        &self.columns.signals
    }

    /// Samples buffered now.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is buffered.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether the buffer holds a full batch.
    #[inline]
    pub fn is_full(&self) -> bool {
        self.len() >= self.capacity
    }

    /// Adds one sample: `values` in signal order (missing values become NaN, extra ones are
    /// ignored).
    pub fn push(&mut self, time: f64, values: &[f64]) {
        self.len += 1;
        if !self.samples.is_empty() {
            self.rows_from_samples();
        }
        self.rows.push(time);
        let n = self.width - 1;
        self.rows
            .extend((0..n).map(|i| values.get(i).copied().unwrap_or(f64::NAN)));
    }

    /// Adds a run-loop sample (a copy: its signals are read when the block becomes a batch);
    /// signals a sample does not carry get NaN.
    #[inline]
    pub fn push_sample(&mut self, s: &Sample) {
        // One copy into room that is already there.
        self.len += 1;
        if self.rows.is_empty() && self.samples.len() < self.samples.capacity() {
            self.samples.push(*s);
        } else {
            self.push_sample_first_or_after_rows(s);
        }
    }

    /// Adds the current sample of `sim`, made where it is kept, and returns it; `None` (nothing
    /// added) when there is no room reserved or rows of values came first
    /// ([`RowBuffer::push_sample`] then takes it).
    #[inline]
    pub fn push_sample_of(&mut self, sim: &Simulator) -> Option<&Sample> {
        if !self.rows.is_empty() || self.samples.len() == self.samples.capacity() {
            return None;
        }
        self.samples.push(Sample::EMPTY);
        let slot = self.samples.last_mut()?;
        sim.sample_into(slot);
        self.len += 1;
        Some(slot)
    }

    /// Takes the last run-loop sample back out (`None` if the last one is a row of values).
    fn pop_sample(&mut self) -> Option<Sample> {
        let last = self.samples.pop()?;
        self.len -= 1;
        Some(last)
    }

    /// [`RowBuffer::push_sample`] into a buffer with no room reserved yet, or after rows of
    /// values (a stream that mixes both: a row too, to keep the order).
    #[cold]
    fn push_sample_first_or_after_rows(&mut self, s: &Sample) {
        if self.rows.is_empty() {
            if self.samples.capacity() == 0 {
                self.samples.reserve_exact(self.capacity);
            }
            self.samples.push(*s);
        } else {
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
        self.rows.extend(sample_values(s, &self.columns.readers));
    }

    /// The buffered rows (`None` if empty); the buffer starts over.
    pub fn take_block(&mut self) -> Option<RowBlock> {
        if self.is_empty() {
            return None;
        }
        // The next block's buffer of the kind this one used, made here rather than at a push.
        let (rows, samples) = if self.samples.is_empty() {
            let next = self.columns.spares().rows.take();
            (std::mem::replace(&mut self.rows, next), Vec::new())
        } else {
            let next = self.columns.spares().samples.take();
            (Vec::new(), std::mem::replace(&mut self.samples, next))
        };
        let block = RowBlock {
            columns: Arc::clone(&self.columns),
            seq: self.seq,
            rows,
            samples,
        };
        self.seq += 1;
        self.len = 0;
        Some(block)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The buffered samples as a batch, as a sender makes it.
    fn batch(r: &mut RowBuffer) -> Option<StateBatch> {
        r.take_block().map(RowBlock::into_batch)
    }

    #[test]
    fn rows_become_columns_in_signal_order() {
        let signals = vec![Signal::new("com.x", "m"), Signal::new("cp", "m")];
        let mut r = RowBuffer::new("r", "u", signals, 2);
        r.push(0.0, &[1.0, 2.0]);
        assert!(!r.is_full());
        r.push(0.5, &[3.0]);
        assert!(r.is_full());
        let b = batch(&mut r).expect("a batch");
        assert_eq!(b.time, [0.0, 0.5]);
        assert_eq!(b.values[0], [1.0, 3.0]);
        assert_eq!(b.values[1][0], 2.0);
        assert!(b.values[1][1].is_nan());
        assert!(r.is_empty() && batch(&mut r).is_none());
        r.push(1.0, &[0.0, 0.0]);
        assert_eq!(batch(&mut r).map(|b| b.seq), Some(1));
    }

    /// A block's buffer, once the block is dropped, takes the next-but-one block's samples: the
    /// simulation thread writes into memory it has had before.
    #[test]
    fn dropped_blocks_lend_their_buffers_to_later_blocks() {
        let sample = Sample::EMPTY;
        let mut r = RowBuffer::new("r", "u", vec![Signal::new("com.x", "m")], 3);
        let mut block = || {
            (0..3).for_each(|_| r.push_sample(&sample));
            r.take_block().expect("a block")
        };
        let first = block();
        let first_buffer = first.samples.as_ptr();
        assert_eq!(first.len(), 3);
        drop(first);
        let second = block();
        assert_ne!(second.samples.as_ptr(), first_buffer);
        let third = block();
        assert_eq!(third.samples.as_ptr(), first_buffer);
        assert_eq!(third.into_batch().time, [0.0; 3]);
        drop(second);
        // Rows of values likewise.
        r.push(1.0, &[2.0]);
        let rows = r.take_block().expect("a block of rows");
        assert_eq!(Some(r.columns.spares().samples.free.len()), Some(2));
        drop(rows);
        assert_eq!(Some(r.columns.spares().rows.free.len()), Some(1));
    }

    /// Run-loop samples are kept as they are and read out when the block becomes a batch; a
    /// stream mixing them with rows of values keeps its order either way round.
    #[test]
    fn samples_are_read_out_at_the_batch_in_stream_order() {
        let signals = vec![Signal::new("com.x", "m"), Signal::new("applied.cop", "m")];
        let sample = |t: f64| {
            let mut s = Sample {
                time: t,
                ..Sample::EMPTY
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
        let b = batch(&mut r).expect("a batch");
        assert_eq!(b.time, [0.0, 0.5, 1.0, 1.5]);
        assert_eq!(b.values[0], [0.0, 5.0, 7.0, 15.0]);
        assert_eq!(b.values[1], [0.0, -0.5, 8.0, -1.5]);
        r.push_sample(&sample(2.0));
        let b = batch(&mut r).expect("a second batch");
        assert_eq!(
            (b.seq, b.time.as_slice(), b.values[0].as_slice()),
            (1, &[2.0][..], &[20.0][..])
        );
    }

    /// Once room is reserved, the sample is made in the buffer and is the simulator's; before
    /// that, and while rows of values are buffered, nothing is added (the copy path keeps the
    /// order then).
    #[test]
    fn a_sample_is_made_in_the_buffer_only_where_it_keeps_the_order() {
        use crate::models::ModelKind;
        use crate::params::Params;
        use crate::run::Control;
        use crate::strategy::StrategySet;

        let p = Params::default();
        let sim = Simulator::new(
            ModelKind::Lipm,
            p,
            Control::Strategy(StrategySet::ANKLE),
            0.01,
            0.2,
            0.0,
        )
        .expect("a simulator");
        let mut r = RowBuffer::new("r", "u", vec![Signal::new("com.x", "m")], 4);
        assert!(r.push_sample_of(&sim).is_none(), "no room reserved yet");
        assert_eq!(r.len(), 0);
        r.push_sample(&sim.sample());
        assert_eq!(r.push_sample_of(&sim).copied(), Some(sim.sample()));
        assert_eq!((r.len(), r.samples.len()), (2, 2));
        let block = r.take_block().expect("a block");
        assert_eq!(block.samples.len(), 2);
        r.push(1.0, &[2.0]);
        assert!(r.push_sample_of(&sim).is_none(), "after a row of values");
        assert_eq!((r.len(), r.samples.len()), (1, 0));
    }

    /// What a stream hands over, in order (batches and events as their debug text: NaN
    /// columns compare equal that way).
    #[derive(Default)]
    struct Handed(Vec<String>);

    impl Destination for Handed {
        fn rows(&mut self, block: RowBlock) {
            self.0.push(format!("{:?}", block.into_batch()));
        }
        fn event(&mut self, event: Event) {
            self.0.push(format!("{event:?}"));
        }
    }

    /// A sample made in place ([`UnitStream::sample_of`]) is handed over as a copied one is:
    /// the same batches, and each event before the row of its sample, also when the event
    /// falls inside a block or the stream began with a row of values.
    #[test]
    fn samples_made_in_place_are_handed_over_as_copies_are() {
        use crate::model::Input;
        use crate::models::ModelKind;
        use crate::params::Params;
        use crate::run::Control;
        use crate::strategy::StrategySet;

        let kind = ModelKind::Lipm;
        let p = Params::default();
        let mut sim = Simulator::new(
            kind,
            p,
            Control::Strategy(StrategySet::ANKLE),
            0.0,
            0.0,
            0.0,
        )
        .expect("a simulator");
        let signals = super::super::signals::model_signals(kind);
        let (mut copied, mut in_place) = (Handed::default(), Handed::default());
        let mut a = UnitStream::new("r", "u", signals.clone(), 7);
        let mut b = UnitStream::new("r", "u", signals, 7);
        a.push(-1.0, &[1.0], &mut copied);
        b.push(-1.0, &[1.0], &mut in_place);
        for i in 0..3000 {
            let push = if (100..150).contains(&i) { 20.0 } else { 0.0 };
            let _ = sim.set_external(Input {
                push,
                ..Input::default()
            });
            a.sample(&sim.sample(), &mut copied);
            b.sample_of(&sim, &mut in_place);
            if i == 1000 || i == 1003 {
                // Rows of values between samples, right after a block and inside one.
                a.push(sim.time(), &[2.0], &mut copied);
                b.push(sim.time(), &[2.0], &mut in_place);
            }
            sim.advance(p.dt);
        }
        a.flush(&mut copied);
        b.flush(&mut in_place);
        let events = |h: &Handed| h.0.iter().filter(|e| e.starts_with("Event")).count();
        assert!(events(&copied) >= 3, "push start, push end, recovered");
        assert_eq!(copied.0.len(), in_place.0.len());
        for (x, y) in copied.0.iter().zip(&in_place.0) {
            assert_eq!(x, y);
        }
        assert_eq!(a.samples(), b.samples());
    }
}
