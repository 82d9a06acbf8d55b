//! Collects samples of one unit into columnar [`StateBatch`]es, and reads run-loop samples
//! through the signal extractors. Used by the Zenoh publisher and by direct recording alike.

use crate::run::Sample;

use super::format::{Signal, StateBatch};
use super::signals::{model_signals, Extractor};
use crate::model::ModelKind;

/// Builds batches of a fixed signal list.
#[derive(Debug, Clone)]
pub struct RowBuffer {
    run: String,
    unit: String,
    signals: Vec<Signal>,
    extractors: Vec<Option<Extractor>>,
    capacity: usize,
    seq: u64,
    time: Vec<f64>,
    values: Vec<Vec<f64>>,
}

impl RowBuffer {
    /// A buffer for `signals`, sending a batch every `capacity` samples (at least 1).
    pub fn new(run: &str, unit: &str, signals: Vec<Signal>, capacity: usize) -> Self {
        let capacity = capacity.max(1);
        // Any signal a run-loop sample carries gets its extractor, looked up by name, so
        // `push_sample` works for every signal list built from the variable tables.
        let all = model_signals(ModelKind::Elippfm);
        let extractors = signals
            .iter()
            .map(|s| all.iter().find(|(a, _)| a.name == s.name).map(|(_, e)| *e))
            .collect();
        let n = signals.len();
        Self {
            run: run.to_string(),
            unit: unit.to_string(),
            signals,
            extractors,
            capacity,
            seq: 0,
            time: Vec::with_capacity(capacity),
            values: (0..n).map(|_| Vec::with_capacity(capacity)).collect(),
        }
    }

    /// The signals, in column order.
    pub fn signals(&self) -> &[Signal] {
        &self.signals
    }

    /// Samples buffered now.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether nothing is buffered.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Whether the buffer holds a full batch.
    pub fn is_full(&self) -> bool {
        self.time.len() >= self.capacity
    }

    /// Adds one sample: `values` in signal order (missing values become NaN, extra ones are
    /// ignored).
    pub fn push(&mut self, time: f64, values: &[f64]) {
        self.time.push(time);
        for (i, col) in self.values.iter_mut().enumerate() {
            col.push(values.get(i).copied().unwrap_or(f64::NAN));
        }
    }

    /// Adds a run-loop sample; signals a sample does not carry get NaN.
    pub fn push_sample(&mut self, s: &Sample) {
        self.time.push(s.time);
        for (col, ex) in self.values.iter_mut().zip(&self.extractors) {
            col.push(ex.map_or(f64::NAN, |f| f(s)));
        }
    }

    /// The buffered samples as a batch (`None` if empty); the buffer starts over.
    pub fn take(&mut self) -> Option<StateBatch> {
        if self.time.is_empty() {
            return None;
        }
        let cap = self.capacity;
        let batch = StateBatch {
            run: self.run.clone(),
            unit: self.unit.clone(),
            seq: self.seq,
            signals: self.signals.clone(),
            time: std::mem::replace(&mut self.time, Vec::with_capacity(cap)),
            values: self
                .values
                .iter_mut()
                .map(|c| std::mem::replace(c, Vec::with_capacity(cap)))
                .collect(),
        };
        self.seq += 1;
        Some(batch)
    }
}
