//! The walking engine recorded directly: a push-recovery run of the engine unit (walking on its
//! own plant with its default parameters) into a sink, every Real output at every step plus the
//! push, with its events (push start and end, strategy switches, footsteps, a fall). The main
//! job writes it to `out/walking/`; the viewer draws the robot from it.

use serde_json::{json, Value};

use super::format::{EventKind, Signal};
use super::rows::UnitStream;
use super::signals::OutputEvents;
use super::sink::{Sink, SinkOut};
use super::TelemetryError;
use crate::engine::unit::EngineUnit;
use crate::unit::{vr_named, Causality, VarType};

/// Samples per batch handed to the sink.
const BATCH: usize = 1000;

/// The push of a walking run: a constant force over an interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkingPush {
    /// Length of the run, s.
    pub seconds: f64,
    /// Step of the engine, s.
    pub step: f64,
    /// When the push starts, s.
    pub at: f64,
    /// How long it acts, s.
    pub duration: f64,
    /// Force on the COM `(x forward, y left)`, N.
    pub force: (f64, f64),
}

impl Default for WalkingPush {
    /// 8 s of walking at 1 ms with a 4 N s forward push (40 N for 0.1 s) at 3 s, mid-gait: the
    /// engine recovers it with its default strategies (ankle, hip, then a step).
    fn default() -> Self {
        Self {
            seconds: 8.0,
            step: 1e-3,
            at: 3.0,
            duration: 0.1,
            force: (40.0, 0.0),
        }
    }
}

fn engine_error(e: impl std::fmt::Display) -> TelemetryError {
    TelemetryError::Run(format!("the walking engine: {e}"))
}

/// Runs the engine with `push` and records it into `sink` as unit `unit` of run `run`; the
/// samples written. The run stops early if the robot falls (the fall is recorded).
pub fn record_walking_push(
    sink: &mut dyn Sink,
    run: &str,
    unit: &str,
    push: &WalkingPush,
) -> Result<u64, TelemetryError> {
    let mut engine = EngineUnit::new();
    let real = |name: &str| {
        vr_named(engine.variables(), VarType::Real, name)
            .ok_or_else(|| engine_error(format!("no Real variable `{name}`")))
    };
    let (fx, fy) = (real("push.fx")?, real("push.fy")?);
    let outputs: Vec<(u32, Signal)> = engine
        .variables()
        .iter()
        .filter(|v| v.causality == Causality::Output && v.var_type() == VarType::Real)
        .map(|v| (v.vr, Signal::new(&v.name, v.si_unit)))
        .collect();
    let steps_vr = vr_named(engine.variables(), VarType::Integer, "steps.done");
    let mut signals: Vec<Signal> = outputs.iter().map(|(_, s)| s.clone()).collect();
    signals.push(Signal::new("push.fx", "N"));
    signals.push(Signal::new("push.fy", "N"));
    let mut params = serde_json::Map::new();
    params.insert("engine".into(), json!("WalkingEngine"));
    params.insert("push.at".into(), json!(push.at));
    params.insert("push.duration".into(), json!(push.duration));
    params.insert("push.fx".into(), json!(push.force.0));
    params.insert("push.fy".into(), json!(push.force.1));
    for (name, v) in crate::params::Params::default().entries() {
        params.insert(name.into(), json!(v));
    }
    let mut stream = UnitStream::new(run, unit, signals, BATCH);
    let mut out = SinkOut::new(sink);
    out.params(&stream.announcement(Value::Object(params)));
    engine.initialize(0.0).map_err(engine_error)?;
    let vrs: Vec<u32> = outputs.iter().map(|(vr, _)| *vr).collect();
    let mut values = vec![0.0; vrs.len() + 2];
    let strategy_vr = vr_named(engine.variables(), VarType::String, "strategy");
    let outputs_now = |e: &EngineUnit| {
        (
            steps_vr.and_then(|vr| e.get_integer(vr).ok()),
            strategy_vr.and_then(|vr| e.get_string(vr).ok().map(str::to_string)),
        )
    };
    let (steps, strategy) = outputs_now(&engine);
    let mut engine_events = OutputEvents::new(steps, strategy.as_deref());
    let n = (push.seconds / push.step).round() as u64;
    let mut pushing = false;
    for k in 0..n {
        if out.failed() {
            break;
        }
        let t = k as f64 * push.step;
        let on = t >= push.at - 1e-12 && t < push.at + push.duration - 1e-12;
        if on != pushing {
            let kind = if on {
                EventKind::PushStart
            } else {
                EventKind::PushEnd
            };
            let detail = format!("{} N, {} N", push.force.0, push.force.1);
            stream.event(t, kind, detail, &mut out);
            pushing = on;
        }
        let (px, py) = if on { push.force } else { (0.0, 0.0) };
        engine.set_real(fx, px, true).map_err(engine_error)?;
        engine.set_real(fy, py, true).map_err(engine_error)?;
        let report = engine.do_step(push.step).map_err(engine_error)?;
        let now = t + push.step;
        engine
            .get_reals(&vrs, &mut values[..vrs.len()])
            .map_err(engine_error)?;
        values[vrs.len()] = px;
        values[vrs.len() + 1] = py;
        let (steps, strategy) = outputs_now(&engine);
        for (kind, detail) in engine_events.detect(steps, strategy.as_deref()) {
            stream.event(now, kind, detail, &mut out);
        }
        stream.push(now, &values, &mut out);
        if let Some((time, why)) = report.fell {
            stream.event(time, EventKind::Fallen, why.to_string(), &mut out);
            break;
        }
    }
    stream.flush(&mut out);
    out.finish()?;
    Ok(stream.samples())
}
