//! Recording without Zenoh: a run-loop observer writing straight into sinks, and the study's
//! chosen runs (re-run with that observer). The co-simulation master records its runs itself, as
//! it steps (`ipm_fmu::cosim::Recording`).
//!
//! The study records either the bisection's two edge runs of every (model, strategy set), the
//! last recovered and the first fallen initial velocity at `x0` (the most informative pair:
//! they bracket the largest recoverable push), or every grid run. Runs are deterministic, so a
//! re-run reproduces the study's numbers exactly.

use serde::Serialize;
use serde_json::{json, Map, Value};

use super::format::Signal;
use super::keys::sanitize;
use super::publisher::{Publisher, PublisherConfig, PublisherStats};
use super::rows::UnitStream;
use super::session::TelemetrySession;
use super::signals::model_signals;
use super::sink::{Sink, SinkOut};
use super::TelemetryError;
use crate::models::ModelKind;
use crate::params::Params;
use crate::run::{run_case, Observer, Sample, Simulator};
use crate::strategy::StrategySet;
use crate::study::StudyResults;

/// Samples per batch handed to the sinks.
const BATCH: usize = 1000;

/// An observer that writes one unit's samples and events into a sink (its [`UnitStream`] into
/// a [`SinkOut`]); the first sink error is kept (and later samples dropped) so the simulation
/// itself never fails.
pub struct DirectRecorder<'a> {
    out: SinkOut<'a>,
    stream: UnitStream,
}

impl<'a> DirectRecorder<'a> {
    /// Writes the parameters, then records `signals` of every sample.
    pub fn new(
        sink: &'a mut dyn Sink,
        run: &str,
        unit: &str,
        signals: Vec<Signal>,
        params: Value,
    ) -> Self {
        let stream = UnitStream::new(run, unit, signals, BATCH);
        let mut out = SinkOut::new(sink);
        out.params(&stream.announcement(params));
        Self { out, stream }
    }

    /// Writes what is buffered; the samples recorded, or the first sink error.
    pub fn finish(mut self) -> Result<u64, TelemetryError> {
        self.stream.flush(&mut self.out);
        self.out.finish()?;
        Ok(self.stream.samples())
    }
}

impl Observer for DirectRecorder<'_> {
    fn on_sample(&mut self, s: &Sample) {
        self.stream.sample(s, &mut self.out);
    }

    fn on_sample_of(&mut self, sim: &Simulator) {
        self.stream.sample_of(sim, &mut self.out);
    }
}

/// Which study runs to record.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunSelection {
    /// The bisection's last recovered and first fallen run of each (model, set).
    Edges,
    /// Every grid run.
    Grid,
}

/// One run to re-run and record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChosenRun {
    /// Unit name (a key chunk): `lipm_ankle_recovered`, `lipm_ankle_x0.02_v-0.3`.
    pub unit: String,
    /// Model.
    pub model: ModelKind,
    /// Strategy set.
    pub set: StrategySet,
    /// Initial COM position, m.
    pub x0: f64,
    /// Initial COM velocity, m/s.
    pub xd0: f64,
    /// `recovered` / `fallen` for bisection edges, `grid` otherwise.
    pub role: &'static str,
}

/// The runs `selection` picks from a study's results.
pub fn chosen_runs(res: &StudyResults, selection: RunSelection) -> Vec<ChosenRun> {
    let tag =
        |m: ModelKind, s: StrategySet| sanitize(&format!("{}_{}", m.name(), s)).replace('+', "-");
    match selection {
        RunSelection::Edges => res
            .combos
            .iter()
            .flat_map(|c| {
                let b = c.bisection;
                [("recovered", b.recovered), ("fallen", b.fallen)]
                    .into_iter()
                    .filter_map(move |(role, v)| {
                        v.map(|xd0| ChosenRun {
                            unit: format!("{}_{role}", tag(c.model, c.set)),
                            model: c.model,
                            set: c.set,
                            x0: b.x0,
                            xd0,
                            role,
                        })
                    })
            })
            .collect(),
        RunSelection::Grid => res
            .cases
            .iter()
            .map(|r| ChosenRun {
                unit: format!(
                    "{}_x{}_v{}",
                    tag(r.case.model, r.case.set),
                    r.case.x0,
                    r.case.xd0
                ),
                model: r.case.model,
                set: r.case.set,
                x0: r.case.x0,
                xd0: r.case.xd0,
                role: "grid",
            })
            .collect(),
    }
}

/// The parameters announced for a chosen run: model, strategies, initial condition, role and
/// every robot parameter.
pub fn run_params(run: &ChosenRun, p: &Params) -> Value {
    let mut m = Map::new();
    m.insert("model".into(), json!(run.model.name()));
    m.insert("strategies".into(), json!(run.set.to_string()));
    m.insert("x0".into(), json!(run.x0));
    m.insert("xdot0".into(), json!(run.xd0));
    m.insert("role".into(), json!(run.role));
    for (name, v) in p.entries() {
        m.insert(name.into(), json!(v));
    }
    Value::Object(m)
}

/// Re-runs the chosen study runs into `sink`; the number of samples written.
pub fn record_study(
    res: &StudyResults,
    selection: RunSelection,
    run_id: &str,
    sink: &mut dyn Sink,
) -> Result<u64, TelemetryError> {
    let mut total = 0;
    for run in chosen_runs(res, selection) {
        let signals = model_signals(run.model);
        let mut rec = DirectRecorder::new(
            sink,
            run_id,
            &run.unit,
            signals,
            run_params(&run, &res.params),
        );
        // The study already ran this case successfully, so setup cannot fail here.
        let ran = run_case(run.model, &res.params, run.set, run.x0, run.xd0, &mut rec);
        total += rec.finish()?;
        if let Err(e) = ran {
            tracing::warn!("re-running {}: {e}", run.unit);
        }
    }
    Ok(total)
}

/// Re-runs the chosen study runs, each published by its own [`Publisher`] on `session`.
pub fn publish_study(
    res: &StudyResults,
    selection: RunSelection,
    session: &TelemetrySession,
    template: &PublisherConfig,
) -> Result<PublisherStats, TelemetryError> {
    let mut sum = PublisherStats {
        subscriber_matched: true,
        ..Default::default()
    };
    for run in chosen_runs(res, selection) {
        let signals = model_signals(run.model);
        let mut cfg = template.clone();
        cfg.unit = run.unit.clone();
        let mut p = Publisher::with_session(session, cfg, signals, run_params(&run, &res.params))?;
        if let Err(e) = run_case(run.model, &res.params, run.set, run.x0, run.xd0, &mut p) {
            tracing::warn!("re-running {}: {e}", run.unit);
        }
        let s = p.close();
        sum.samples += s.samples;
        sum.samples_sent += s.samples_sent;
        sum.samples_dropped += s.samples_dropped;
        sum.batches_sent += s.batches_sent;
        sum.events_sent += s.events_sent;
        sum.events_dropped += s.events_dropped;
        sum.subscriber_matched &= s.subscriber_matched;
        sum.close_timed_out |= s.close_timed_out;
        if let Some(c) = s.samples_confirmed {
            sum.samples_confirmed = Some(sum.samples_confirmed.unwrap_or(0) + c);
        }
        if s.last_error.is_some() {
            sum.last_error = s.last_error;
        }
    }
    Ok(sum)
}
