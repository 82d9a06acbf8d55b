//! The engine unit's snapshot bytes: configuration, inputs, command bookkeeping and the engine
//! itself in the engine's own bit-exact format ([`WalkingEngine::to_bytes`], `IPMWALK`),
//! length-prefixed. Decoding checks the configuration, every input and the engine snapshot.

use super::{EngineUnit, UnitInputs};
use crate::codec::{CodecError, Reader, Writer};
use crate::engine::config::PlantKind;
use crate::engine::engine::WalkingEngine;
use crate::engine::plant::PlantState;
use crate::engine::EngineConfig;
use crate::params::Params;
use crate::unit::Snapshot;

/// Appends the unit's bytes.
impl Snapshot for EngineUnit {
    fn write_snapshot(&self, out: &mut Vec<u8>) {
        let mut w = Writer(std::mem::take(out));
        encode(self, &mut w);
        *out = w.0;
    }
    fn read_snapshot(&self, bytes: &[u8]) -> Result<Self, CodecError> {
        decode(bytes, self).map_err(|e| e.inside("engine unit"))
    }
}

fn encode(u: &EngineUnit, w: &mut Writer) {
    w.put(&u.params);
    w.put(&u.config);
    w.put(&u.stop_on_fall);
    let UnitInputs {
        real,
        plant,
        start,
        stop,
    } = u.inputs;
    w.put(&real);
    w.put(&plant);
    w.put(&start);
    w.put(&stop);
    w.put(&u.inputs_dirty);
    w.put(&u.sent);
    w.put(&u.last_edges);
    // The engine in its own envelope (`IPMWALK`, versioned), length-prefixed.
    match &u.engine {
        Some(e) => {
            w.bool(true);
            w.bytes(&e.to_bytes());
        }
        None => w.bool(false),
    }
}

/// Reads a unit from `bytes` (all of them); `template` supplies the variable table.
fn decode(bytes: &[u8], template: &EngineUnit) -> Result<EngineUnit, CodecError> {
    let mut r = Reader::new(bytes);
    let params: Params = r.get("parameters")?;
    let config: EngineConfig = r.get("configuration")?;
    config
        .validate(&params)
        .map_err(|e| CodecError::invalid("configuration", e.to_string()))?;
    let stop_on_fall = r.get("stop_on_fall")?;
    let real: [f64; 6] = r.get("inputs")?;
    let plant: PlantState = r.get("plant inputs")?;
    if !real.iter().all(|v| v.is_finite()) || !plant.is_finite() {
        return Err(CodecError::invalid("inputs", "not all finite"));
    }
    let start = r.get("command.start")?;
    let stop = r.get("command.stop")?;
    let inputs_dirty = r.get("input flag")?;
    // NaN marks "nothing sent yet", so any value is legal here.
    let sent = r.get("sent command")?;
    let last_edges = r.get("edges")?;
    let engine = if r.bool("engine present")? {
        let engine = WalkingEngine::from_bytes(r.bytes("engine")?)?;
        let external = engine.controller.config.plant == PlantKind::External;
        if external != (config.plant == PlantKind::External) {
            return Err(CodecError::invalid(
                "engine",
                "the engine and the configuration disagree on the plant",
            ));
        }
        Some(engine)
    } else {
        None
    };
    r.finish("the engine unit")?;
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
