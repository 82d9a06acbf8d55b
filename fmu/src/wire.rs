//! The serialized FMU state: a pointer-free, versioned byte format.
//!
//! Layout (all integers little-endian, every f64 as its IEEE bits, so a round trip is bit-exact):
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `IPMFMUST` |
//! | 4 | format version ([`FORMAT_VERSION`]) |
//! | 32 | SHA-256 of the FMU's GUID (a state only fits the model that made it) |
//! | 8 | payload length n |
//! | n | payload: [`RunState`] field by field, the simulator's every field |
//! | 32 | SHA-256 of everything before it |
//!
//! The model inside the simulator is not written: it is a pure function of the model kind and
//! the simulator's parameters, rebuilt on reading. Decoding validates everything and fails with
//! a message naming the first problem; nothing is trusted, no length is used before it is
//! checked.

use sha2::{Digest, Sha256};

use ipm::model::{Input, Model, ModelKind, MAX_STATES};
use ipm::params::{Params, PARAMS};
use ipm::run::{Control, FallReason, Monitor, Outcome, Simulator};
use ipm::strategy::{balance, StrategySet};
use ipm::unit::{parse_control, Binding, ModelUnit};

use crate::machine::Machine;
use crate::snapshot::RunState;

/// The magic bytes that open every serialized state.
pub const MAGIC: &[u8; 8] = b"IPMFMUST";
/// The current format version; bump it whenever the payload changes.
pub const FORMAT_VERSION: u32 = 1;
const HEADER: usize = 8 + 4 + 32 + 8;
const CHECKSUM: usize = 32;

/// SHA-256 of a GUID text, as stored in the header.
pub fn guid_hash(guid: &str) -> [u8; 32] {
    Sha256::digest(guid.as_bytes()).into()
}

struct Writer(Vec<u8>);

impl Writer {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn bool(&mut self, v: bool) {
        self.u8(u8::from(v));
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn opt_f64(&mut self, v: Option<f64>) {
        self.bool(v.is_some());
        self.f64(v.unwrap_or(0.0));
    }
    fn text(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.0.extend_from_slice(s.as_bytes());
    }
    fn input(&mut self, u: &Input) {
        let Input {
            cop,
            tau_w,
            zdd,
            push,
        } = *u;
        for v in [cop, tau_w, zdd, push] {
            self.f64(v);
        }
    }
    fn params(&mut self, p: &Params) {
        self.u32(PARAMS.len() as u32);
        for spec in PARAMS {
            self.f64(spec.get(p));
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

type Fail = String;

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], Fail> {
        let end = self.at.checked_add(n).filter(|e| *e <= self.bytes.len());
        let end = end.ok_or_else(|| format!("the state ends inside {what}"))?;
        let out = &self.bytes[self.at..end];
        self.at = end;
        Ok(out)
    }
    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], Fail> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N, what)?);
        Ok(a)
    }
    fn u8(&mut self, what: &str) -> Result<u8, Fail> {
        Ok(self.array::<1>(what)?[0])
    }
    fn bool(&mut self, what: &str) -> Result<bool, Fail> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(format!("{what}: {b} is not a boolean")),
        }
    }
    fn u32(&mut self, what: &str) -> Result<u32, Fail> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }
    fn u64(&mut self, what: &str) -> Result<u64, Fail> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }
    fn f64(&mut self, what: &str) -> Result<f64, Fail> {
        Ok(f64::from_bits(self.u64(what)?))
    }
    fn finite(&mut self, what: &str) -> Result<f64, Fail> {
        let v = self.f64(what)?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("{what} = {v} is not finite"))
        }
    }
    fn opt_f64(&mut self, what: &str) -> Result<Option<f64>, Fail> {
        let some = self.bool(what)?;
        let v = self.finite(what)?;
        Ok(some.then_some(v))
    }
    fn text(&mut self, what: &str) -> Result<String, Fail> {
        let n = self.u32(what)? as usize;
        let bytes = self.take(n, what)?;
        String::from_utf8(bytes.to_vec()).map_err(|_| format!("{what} is not UTF-8"))
    }
    fn input(&mut self, what: &str, finite: bool) -> Result<Input, Fail> {
        let mut v = [0.0; 4];
        for x in &mut v {
            *x = if finite {
                self.finite(what)?
            } else {
                self.f64(what)?
            };
        }
        Ok(Input {
            cop: v[0],
            tau_w: v[1],
            zdd: v[2],
            push: v[3],
        })
    }
    fn params(&mut self, what: &str) -> Result<Params, Fail> {
        let n = self.u32(what)? as usize;
        if n != PARAMS.len() {
            return Err(format!(
                "{what}: {n} parameters, this build has {}",
                PARAMS.len()
            ));
        }
        let mut p = Params::default();
        for spec in PARAMS {
            let v = self.f64(what)?;
            p.set(spec.name, v).map_err(|e| format!("{what}: {e}"))?;
        }
        Ok(p)
    }
}

fn kind_tag(kind: ModelKind) -> u8 {
    ModelKind::ALL.iter().position(|k| *k == kind).unwrap_or(0) as u8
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
    } = sim;
    w.params(params);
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
    w.input(external);
    w.input(applied);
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
            w.u8(reason as u8);
        }
    }
    w.bool(at_rest);
    for v in [peak_cop, peak_torque, peak_theta, peak_zdd] {
        w.f64(v);
    }
    w.u64(clamped_inputs);
}

const REASONS: [FallReason; 5] = [
    FallReason::CapturePointBeyondReach,
    FallReason::ComFarOutsideFoot,
    FallReason::FlywheelAngleLimit,
    FallReason::HeightRange,
    FallReason::NotFinite,
];

fn decode_simulator(r: &mut Reader<'_>, kind: ModelKind) -> Result<Simulator, Fail> {
    let params = r.params("simulator parameters")?;
    let model = Model::new(kind, &params).map_err(|e| format!("simulator parameters: {e}"))?;
    let tag = r.u8("control")?;
    let set = StrategySet {
        ankle: r.bool("control")?,
        hip: r.bool("control")?,
        height: r.bool("control")?,
    };
    let control = match tag {
        0 => {
            set.check(kind).map_err(|e| format!("control: {e}"))?;
            Control::Strategy(set)
        }
        1 => Control::External,
        t => return Err(format!("control: unknown tag {t}")),
    };
    let n = r.u32("state size")? as usize;
    if n != MAX_STATES {
        return Err(format!("state size {n}, this build has {MAX_STATES}"));
    }
    let mut state = ipm::model::State::zeros();
    for v in state.iter_mut() {
        // Any value, NaN included: a fallen run's state is restored exactly as it was.
        *v = r.f64("state")?;
    }
    let t0 = r.finite("t0")?;
    let steps = r.u64("steps")?;
    let external = r.input("external input", true)?;
    let applied = r.input("applied input", false)?;
    let bang = r.u8("controller memory")? as i8;
    if !(-1..=1).contains(&bang) {
        return Err(format!("controller memory: bang {bang} is not -1, 0 or 1"));
    }
    let outcome_tag = r.u8("outcome")?;
    let time = r.f64("outcome time")?;
    let reason = r.u8("fall reason")?;
    let outcome = match outcome_tag {
        0 => Outcome::Running,
        1 => Outcome::Recovered { time },
        2 => Outcome::Fallen {
            time,
            reason: *REASONS
                .get(usize::from(reason))
                .ok_or_else(|| format!("fall reason: unknown tag {reason}"))?,
        },
        t => return Err(format!("outcome: unknown tag {t}")),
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

/// Serializes a run for the FMU whose GUID hashes to `guid`.
pub fn encode(run: &RunState, guid: &[u8; 32]) -> Vec<u8> {
    let mut w = Writer(Vec::with_capacity(1024));
    w.0.extend_from_slice(MAGIC);
    w.u32(FORMAT_VERSION);
    w.0.extend_from_slice(guid);
    w.u64(0); // payload length, patched below
    let RunState {
        machine,
        start_time,
        stop_time,
        tolerance,
        time,
        terminated,
        dirty,
        unit,
    } = run;
    w.u8(kind_tag(unit.kind));
    w.u8(machine.tag());
    w.f64(*start_time);
    w.opt_f64(*stop_time);
    w.opt_f64(*tolerance);
    w.f64(*time);
    w.bool(*terminated);
    w.bool(*dirty);
    // The unit's configuration (its variable table is static and not written).
    w.params(&unit.params);
    w.f64(unit.x0);
    w.f64(unit.xd0);
    w.text(&unit.strategy);
    w.bool(unit.stop_on_fall);
    w.input(&unit.input);
    match &unit.sim {
        Some(sim) => {
            w.bool(true);
            encode_simulator(&mut w, sim);
        }
        None => w.bool(false),
    }
    let payload = (w.0.len() - HEADER) as u64;
    w.0[HEADER - 8..HEADER].copy_from_slice(&payload.to_le_bytes());
    let sum: [u8; 32] = Sha256::digest(&w.0).into();
    w.0.extend_from_slice(&sum);
    w.0
}

/// Reads a serialized run, checking magic, version, GUID, length, checksum and every value;
/// `template` is a fresh unit of this instance's model (it supplies the variable table).
pub fn decode(bytes: &[u8], guid: &[u8; 32], template: &ModelUnit) -> Result<RunState, Fail> {
    if bytes.len() < HEADER + CHECKSUM {
        return Err(format!(
            "{} bytes are too few for a serialized state (at least {})",
            bytes.len(),
            HEADER + CHECKSUM
        ));
    }
    let mut r = Reader { bytes, at: 0 };
    if r.take(8, "magic")? != MAGIC {
        return Err("not an ipm FMU state (bad magic)".into());
    }
    let version = r.u32("version")?;
    if version != FORMAT_VERSION {
        return Err(format!(
            "state format version {version}, this build reads {FORMAT_VERSION}"
        ));
    }
    if r.array::<32>("GUID hash")? != *guid {
        return Err("the state belongs to another FMU (GUID differs)".into());
    }
    let payload = r.u64("payload length")?;
    let expected = (HEADER as u64)
        .checked_add(payload)
        .and_then(|n| n.checked_add(CHECKSUM as u64));
    if expected != Some(bytes.len() as u64) {
        return Err(format!(
            "payload length {payload} does not match the {} bytes given",
            bytes.len()
        ));
    }
    let body = bytes.len() - CHECKSUM;
    let sum: [u8; 32] = Sha256::digest(&bytes[..body]).into();
    if sum[..] != bytes[body..] {
        return Err("checksum mismatch: the state is corrupted".into());
    }
    let mut r = Reader {
        bytes: &bytes[..body],
        at: HEADER,
    };
    let kind = template.kind;
    let tag = r.u8("model")?;
    if tag != kind_tag(kind) {
        return Err(format!(
            "the state is of model tag {tag}, this instance is {kind}"
        ));
    }
    let machine_tag = r.u8("life-cycle state")?;
    let machine = Machine::from_tag(machine_tag)
        .filter(|m| *m != Machine::Fatal)
        .ok_or_else(|| format!("life-cycle state: bad tag {machine_tag}"))?;
    let start_time = r.finite("start time")?;
    let stop_time = r.opt_f64("stop time")?;
    let tolerance = r.opt_f64("tolerance")?;
    let time = r.finite("time")?;
    let terminated = r.bool("terminated")?;
    let dirty = r.bool("dirty")?;
    let mut unit = template.clone();
    unit.params = r.params("parameters")?;
    for (binding, what) in [(Binding::X0, "init.x0"), (Binding::Xd0, "init.xd0")] {
        let value = r.f64(what)?;
        let vr = unit
            .variables()
            .iter()
            .find(|v| v.binding == binding)
            .map(|v| v.vr);
        let vr = vr.ok_or_else(|| format!("{what}: not in the variable table"))?;
        unit.set_real(vr, value, false).map_err(|e| e.to_string())?;
    }
    let strategy = r.text("strategy")?;
    parse_control(kind, &strategy).map_err(|e| format!("strategy: {e}"))?;
    unit.strategy = strategy;
    unit.stop_on_fall = r.bool("stop_on_fall")?;
    unit.input = r.input("inputs", true)?;
    unit.sim = if r.bool("simulator present")? {
        Some(decode_simulator(&mut r, kind)?)
    } else {
        None
    };
    if r.at != r.bytes.len() {
        return Err(format!(
            "{} unread bytes after the state",
            r.bytes.len() - r.at
        ));
    }
    if machine.initialized() && machine != Machine::Error && unit.sim.is_none() {
        return Err("a state after initialisation must hold a simulator".into());
    }
    Ok(RunState {
        machine,
        start_time,
        stop_time,
        tolerance,
        time,
        terminated,
        dirty,
        unit,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stepped(kind: ModelKind) -> RunState {
        let mut unit = ModelUnit::new(kind);
        unit.initialize(0.25).ok();
        if let Some(sim) = unit.sim.as_mut() {
            sim.advance(0.1234);
        }
        RunState {
            machine: Machine::StepComplete,
            time: 0.3734,
            stop_time: Some(5.0),
            ..RunState::new(unit)
        }
    }

    #[test]
    fn round_trip_is_bit_exact_for_every_model() {
        for kind in ModelKind::ALL {
            let g = guid_hash(&ipm::fmu_package::guid(kind));
            let run = stepped(kind);
            let bytes = encode(&run, &g);
            let back =
                decode(&bytes, &g, &ModelUnit::new(kind)).unwrap_or_else(|e| panic!("{kind}: {e}"));
            assert_eq!(encode(&back, &g), bytes, "{kind}");
            assert_eq!(back.unit, run.unit, "{kind}");
        }
    }

    #[test]
    fn every_corruption_is_rejected_with_a_reason() {
        let kind = ModelKind::Lipm;
        let g = guid_hash(&ipm::fmu_package::guid(kind));
        let template = ModelUnit::new(kind);
        let bytes = encode(&stepped(kind), &g);
        for i in [
            0,
            9,
            20,
            HEADER - 1,
            HEADER + 3,
            bytes.len() / 2,
            bytes.len() - 1,
        ] {
            let mut bad = bytes.clone();
            bad[i] ^= 0x40;
            assert!(decode(&bad, &g, &template).is_err(), "flipped byte {i}");
        }
        assert!(decode(&bytes[..bytes.len() - 1], &g, &template).is_err());
        assert!(decode(&[], &g, &template).is_err());
        let other = guid_hash(&ipm::fmu_package::guid(ModelKind::Ip));
        assert!(decode(&bytes, &other, &template)
            .unwrap_err()
            .contains("GUID"));
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(decode(&longer, &g, &template).is_err());
    }
}
