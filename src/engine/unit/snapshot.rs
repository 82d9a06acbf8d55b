//! The engine unit's snapshot bytes: configuration, inputs, command bookkeeping and the engine
//! itself in the engine's own bit-exact format ([`WalkingEngine::to_bytes`], `IPMWALK`),
//! length-prefixed. Decoding checks the configuration, every input and the engine snapshot.

use super::{EngineUnit, UnitInputs};
use crate::engine::config::PlantKind;
use crate::engine::engine::WalkingEngine;
use crate::engine::plant::PlantState;
use crate::engine::wire::{Reader, Wire, WireError};
use crate::engine::EngineConfig;
use crate::params::Params;
use crate::unit::Snapshot;

/// Appends the unit's bytes.
impl Snapshot for EngineUnit {
    fn write_snapshot(&self, out: &mut Vec<u8>) {
        encode(self, out);
    }
    fn read_snapshot(&self, bytes: &[u8]) -> Result<Self, String> {
        decode(bytes, self)
    }
}

fn encode(u: &EngineUnit, out: &mut Vec<u8>) {
    u.params.put(out);
    u.config.put(out);
    u.stop_on_fall.put(out);
    let UnitInputs {
        real,
        plant,
        start,
        stop,
    } = u.inputs;
    real.put(out);
    plant.put(out);
    start.put(out);
    stop.put(out);
    u.inputs_dirty.put(out);
    u.sent.put(out);
    u.last_edges.put(out);
    match &u.engine {
        Some(e) => {
            let bytes = e.to_bytes();
            out.push(1);
            bytes.len().put(out);
            out.extend_from_slice(&bytes);
        }
        None => out.push(0),
    }
}

/// Reads a unit from `bytes` (all of them); `template` supplies the variable table.
fn decode(bytes: &[u8], template: &EngineUnit) -> Result<EngineUnit, String> {
    let mut r = Reader::new(bytes);
    let e = |what: &'static str| move |err: WireError| format!("engine unit {what}: {err}");
    let params = Params::take(&mut r).map_err(e("parameters"))?;
    let config = EngineConfig::take(&mut r).map_err(e("configuration"))?;
    config
        .validate(&params)
        .map_err(|err| format!("engine unit configuration: {err}"))?;
    let stop_on_fall = bool::take(&mut r).map_err(e("stop_on_fall"))?;
    let real = <[f64; 6]>::take(&mut r).map_err(e("inputs"))?;
    let plant = PlantState::take(&mut r).map_err(e("plant inputs"))?;
    if !real.iter().all(|v| v.is_finite()) || !plant.is_finite() {
        return Err("engine unit inputs: not all finite".into());
    }
    let start = bool::take(&mut r).map_err(e("command.start"))?;
    let stop = bool::take(&mut r).map_err(e("command.stop"))?;
    let inputs_dirty = bool::take(&mut r).map_err(e("input flag"))?;
    // NaN marks "nothing sent yet", so any value is legal here.
    let sent = <[f64; 4]>::take(&mut r).map_err(e("sent command"))?;
    let last_edges = <[bool; 2]>::take(&mut r).map_err(e("edges"))?;
    let engine = match u8::take(&mut r).map_err(e("engine flag"))? {
        0 => None,
        1 => {
            let n = usize::take(&mut r).map_err(e("engine length"))?;
            if n > r.remaining() {
                return Err(format!(
                    "engine unit: engine snapshot of {n} bytes, {} left",
                    r.remaining()
                ));
            }
            let at = bytes.len() - r.remaining();
            let engine = WalkingEngine::from_bytes(&bytes[at..at + n]).map_err(e("engine"))?;
            r = Reader::new(&bytes[at + n..]);
            let external = engine.controller.config.plant == PlantKind::External;
            if external != (config.plant == PlantKind::External) {
                return Err("engine unit: engine and configuration disagree on the plant".into());
            }
            Some(engine)
        }
        t => return Err(format!("engine unit: engine flag {t}")),
    };
    if r.remaining() != 0 {
        return Err(format!(
            "{} unread bytes after the engine unit",
            r.remaining()
        ));
    }
    Ok(EngineUnit {
        params,
        config,
        stop_on_fall,
        inputs: UnitInputs {
            real,
            plant,
            start,
            stop,
        },
        inputs_dirty,
        sent,
        last_edges,
        engine,
        ..template.clone()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_restored_walking_unit_continues_bit_identically() {
        let mut u = EngineUnit::new();
        let vr = |name: &str| {
            u.variables()
                .iter()
                .find(|v| v.name == name)
                .map(|v| v.vr)
                .unwrap_or(u32::MAX)
        };
        let (vx, go, fx) = (vr("command.vx"), vr("command.start"), vr("push.fx"));
        u.set_real(vx, 0.1, false).unwrap();
        u.set_boolean(go, true, false).unwrap();
        u.initialize(0.0).unwrap();
        for _ in 0..700 {
            u.do_step(0.001).unwrap();
        }
        u.set_real(fx, 5.0, true).unwrap(); // pending: not yet sent to the engine
        let mut bytes = Vec::new();
        u.write_snapshot(&mut bytes);
        let mut back = u.read_snapshot(&bytes).unwrap();
        assert_eq!(back, u);
        for _ in 0..500 {
            u.do_step(0.001).unwrap();
            back.do_step(0.001).unwrap();
        }
        assert_eq!(back, u);
        assert!(u.read_snapshot(&bytes[..bytes.len() - 3]).is_err());
        let mut longer = bytes.clone();
        longer.push(7);
        assert!(u.read_snapshot(&longer).is_err());
    }
}
