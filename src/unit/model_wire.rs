//! The model unit's snapshot bytes: its configuration, inputs and every field of the
//! simulator, in a fixed order (see [`crate::codec`]). The model inside the simulator is not
//! written: it is a pure function of the model kind and the simulator's parameters, rebuilt on
//! reading. Decoding validates every value and names the first problem.

use super::model::{parse_control, ModelUnit};
use super::Snapshot;
use super::{vr_named, VarType};
use crate::codec::{CodecError, Reader, Writer};
use crate::model::{Input, MAX_STATES};
use crate::models::{Model, ModelKind};
use crate::run::{Control, FallReason, Limits, Monitor, Outcome, Simulator};
use crate::strategy::{balance, StrategySet};

/// Inputs set through the variable table are finite; a state holding others was not made here.
fn finite_input(u: &Input, what: &str) -> Result<(), CodecError> {
    let Input {
        cop,
        tau_w,
        zdd,
        push,
    } = *u;
    if [cop, tau_w, zdd, push].iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(CodecError::invalid(what, "not all finite"))
    }
}

fn kind_tag(kind: ModelKind) -> u8 {
    kind.info().tag
}

fn encode_simulator(w: &mut Writer, sim: &Simulator) {
    // Exhaustive destructuring: a new Simulator field fails to compile here until it is written.
    let Simulator {
        model: _,
        params,
        control,
        state,
        t0,
        steps,
        external,
        applied,
        memory,
        monitor,
        limits: _,
    } = sim;
    w.put(params);
    match control {
        Control::Strategy(set) => {
            w.u8(0);
            let StrategySet { ankle, hip, height } = *set;
            for b in [ankle, hip, height] {
                w.bool(b);
            }
        }
        Control::External => {
            w.u8(1);
            for _ in 0..3 {
                w.bool(false);
            }
        }
    }
    w.u32(MAX_STATES as u32);
    for v in state.iter() {
        w.f64(*v);
    }
    w.f64(*t0);
    w.u64(*steps);
    w.put(external);
    w.put(applied);
    let balance::Memory { bang } = *memory;
    w.u8(bang as u8);
    let Monitor {
        outcome,
        at_rest,
        peak_cop,
        peak_torque,
        peak_theta,
        peak_zdd,
        clamped_inputs,
    } = *monitor;
    match outcome {
        Outcome::Running => {
            w.u8(0);
            w.f64(0.0);
            w.u8(0);
        }
        Outcome::Recovered { time } => {
            w.u8(1);
            w.f64(time);
            w.u8(0);
        }
        Outcome::Fallen { time, reason } => {
            w.u8(2);
            w.f64(time);
            w.put(&reason);
        }
    }
    w.bool(at_rest);
    for v in [peak_cop, peak_torque, peak_theta, peak_zdd] {
        w.f64(v);
    }
    w.u64(clamped_inputs);
}

fn decode_simulator(r: &mut Reader<'_>, kind: ModelKind) -> Result<Simulator, CodecError> {
    let params = r.get("simulator parameters")?;
    let model = Model::new(kind, &params)
        .map_err(|e| CodecError::invalid("simulator parameters", e.to_string()))?;
    let tag = r.u8("control")?;
    let set = StrategySet {
        ankle: r.bool("control")?,
        hip: r.bool("control")?,
        height: r.bool("control")?,
    };
    let control = match tag {
        0 => {
            set.check(kind)
                .map_err(|e| CodecError::invalid("control", e.to_string()))?;
            Control::Strategy(set)
        }
        1 => Control::External,
        t => return Err(CodecError::invalid("control", format!("unknown tag {t}"))),
    };
    let n = r.u32("state size")? as usize;
    if n != MAX_STATES {
        return Err(CodecError::invalid(
            "state size",
            format!("{n}, this build has {MAX_STATES}"),
        ));
    }
    let mut state = crate::model::State::zeros();
    for v in state.iter_mut() {
        // Any value, NaN included: a fallen run's state is restored exactly as it was.
        *v = r.f64("state")?;
    }
    let t0 = r.finite("t0")?;
    let steps = r.u64("steps")?;
    let external: Input = r.get("external input")?;
    finite_input(&external, "external input")?;
    // Any value: a fallen run's last input is restored exactly as it was.
    let applied = r.get("applied input")?;
    let bang = r.u8("controller memory")? as i8;
    if !(-1..=1).contains(&bang) {
        return Err(CodecError::invalid(
            "controller memory",
            format!("bang {bang} is not -1, 0 or 1"),
        ));
    }
    let outcome_tag = r.u8("outcome")?;
    let time = r.f64("outcome time")?;
    let reason_code = r.u8("fall reason")?;
    let outcome = match outcome_tag {
        0 => Outcome::Running,
        1 => Outcome::Recovered { time },
        2 => Outcome::Fallen {
            time,
            reason: FallReason::from_code(reason_code).ok_or_else(|| {
                CodecError::invalid("fall reason", format!("unknown code {reason_code}"))
            })?,
        },
        t => return Err(CodecError::invalid("outcome", format!("unknown tag {t}"))),
    };
    let at_rest = r.bool("at rest")?;
    let peaks = [
        r.f64("peaks")?,
        r.f64("peaks")?,
        r.f64("peaks")?,
        r.f64("peaks")?,
    ];
    let clamped_inputs = r.u64("clamped inputs")?;
    Ok(Simulator {
        limits: Limits::of(&model, &params, control),
        model,
        params,
        control,
        state,
        t0,
        steps,
        external,
        applied,
        memory: balance::Memory { bang },
        monitor: Monitor {
            outcome,
            at_rest,
            peak_cop: peaks[0],
            peak_torque: peaks[1],
            peak_theta: peaks[2],
            peak_zdd: peaks[3],
            clamped_inputs,
        },
    })
}

/// Appends the unit's bytes.
impl Snapshot for ModelUnit {
    fn write_snapshot(&self, out: &mut Vec<u8>) {
        encode_unit(self, out);
    }
    fn read_snapshot(&self, bytes: &[u8]) -> Result<Self, CodecError> {
        decode_unit(bytes, self).map_err(|e| e.inside("model unit"))
    }
}

fn encode_unit(unit: &ModelUnit, out: &mut Vec<u8>) {
    let mut w = Writer(std::mem::take(out));
    w.u8(kind_tag(unit.kind));
    w.put(&unit.params);
    w.f64(unit.x0);
    w.f64(unit.xd0);
    w.text(&unit.strategy);
    w.bool(unit.stop_on_fall);
    w.put(&unit.input);
    w.f64(unit.anchor);
    match unit.sim() {
        Some(sim) => {
            w.bool(true);
            encode_simulator(&mut w, sim);
        }
        None => w.bool(false),
    }
    match &unit.moved_from {
        Some((anchor, state)) => {
            w.bool(true);
            w.f64(*anchor);
            for v in state.iter() {
                w.f64(*v);
            }
        }
        None => w.bool(false),
    }
    *out = w.0;
}

/// Reads a unit of `template`'s model from `bytes` (all of them).
fn decode_unit(bytes: &[u8], template: &ModelUnit) -> Result<ModelUnit, CodecError> {
    let mut r = Reader::new(bytes);
    let kind = template.kind;
    let tag = r.u8("model")?;
    if tag != kind_tag(kind) {
        return Err(CodecError::invalid(
            "model",
            format!("the state is of model tag {tag}, this instance is {kind}"),
        ));
    }
    let mut unit = template.clone();
    unit.params = r.get("parameters")?;
    // Written through the table, so the initial conditions are checked as on any write.
    for what in ["init.x0", "init.xd0"] {
        let value = r.f64(what)?;
        let vr = vr_named(unit.variables(), VarType::Real, what);
        let vr = vr.ok_or_else(|| CodecError::invalid(what, "not in the variable table"))?;
        unit.set_real(vr, value, false)
            .map_err(|e| CodecError::invalid(what, e.to_string()))?;
    }
    let strategy = r.text("strategy")?;
    parse_control(kind, &strategy).map_err(|e| CodecError::invalid("strategy", e.to_string()))?;
    unit.strategy = strategy;
    unit.stop_on_fall = r.bool("stop_on_fall")?;
    unit.input = r.get("inputs")?;
    finite_input(&unit.input, "inputs")?;
    unit.anchor = r.finite("anchor")?;
    unit.set_sim(if r.bool("simulator present")? {
        Some(decode_simulator(&mut r, kind)?)
    } else {
        None
    });
    unit.moved_from = if r.bool("anchor move present")? {
        let anchor = r.finite("anchor moved from")?;
        let mut state = crate::model::State::zeros();
        for v in state.iter_mut() {
            *v = r.f64("state the anchor moved from")?;
        }
        Some((anchor, state))
    } else {
        None
    };
    r.finish("the model unit")?;
    Ok(unit)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_bit_exact_for_every_model() {
        for kind in ModelKind::ALL {
            let mut unit = ModelUnit::new(kind);
            unit.anchor = 0.03;
            unit.initialize(0.25).ok();
            if let Some(sim) = unit.sim_mut() {
                sim.advance(0.1234);
            }
            // An anchor moved since the last step (its origin is part of the state).
            unit.set_real(
                vr_named(unit.variables(), VarType::Real, "input.anchor").unwrap_or(0),
                0.05,
                true,
            )
            .ok();
            assert!(unit.moved_from.is_some(), "{kind}");
            let mut bytes = Vec::new();
            encode_unit(&unit, &mut bytes);
            let back = decode_unit(&bytes, &ModelUnit::new(kind))
                .unwrap_or_else(|e| panic!("{kind}: {e}"));
            assert_eq!(back, unit, "{kind}");
            let mut again = Vec::new();
            encode_unit(&back, &mut again);
            assert_eq!(again, bytes, "{kind}");
            assert!(decode_unit(&bytes[..bytes.len() - 1], &ModelUnit::new(kind)).is_err());
        }
    }
}
