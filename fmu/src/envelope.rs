//! The serialized FMU state: a pointer-free, versioned byte envelope around the unit's own
//! snapshot bytes ([`ipm::unit::Unit::write_snapshot`]).
//!
//! Layout (all integers little-endian, every f64 as its IEEE bits, so a round trip is bit-exact):
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `IPMFMUST` |
//! | 4 | format version ([`FORMAT_VERSION`]) |
//! | 32 | SHA-256 of the FMU's GUID (a state only fits the unit that made it) |
//! | 8 | payload length n |
//! | n | payload: unit tag, life-cycle state, clocks, flags, then the unit's bytes (length-prefixed) |
//! | 32 | SHA-256 of everything before it |
//!
//! For a balance model the unit's bytes are its configuration and every field of the simulator;
//! for the walking engine its configuration, inputs and the engine's own `IPMWALK` snapshot.
//! Decoding validates everything and fails with a message naming the first problem; nothing is
//! trusted, no length is used before it is checked.

use sha2::{Digest, Sha256};

use ipm::codec::{CodecError, Reader, Writer};
use ipm::unit::UnitKind;

use crate::any_unit::AnyUnit;
use crate::machine::Machine;
use crate::snapshot::RunState;

/// The magic bytes that open every serialized state.
pub const MAGIC: &[u8; 8] = b"IPMFMUST";
/// The current format version; bump it whenever the payload changes (2: unit bytes
/// length-prefixed, unit kinds beyond the six models, the model anchor; 3: where the model
/// anchor moved from since the last step; 4: one codec for every unit, lengths as `u64` and
/// absent times as a single byte; 5: the walking engine's planned footholds).
pub const FORMAT_VERSION: u32 = 5;
const HEADER: usize = 8 + 4 + 32 + 8;
const CHECKSUM: usize = 32;

/// SHA-256 of a GUID text, as stored in the header.
pub fn guid_hash(guid: &str) -> [u8; 32] {
    Sha256::digest(guid.as_bytes()).into()
}

/// Serializes a run for the FMU whose GUID hashes to `guid`.
pub fn encode(run: &RunState, guid: &[u8; 32]) -> Vec<u8> {
    let mut w = Writer::with_capacity(1024);
    w.raw(MAGIC);
    w.u32(FORMAT_VERSION);
    w.raw(guid);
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
    w.u8(unit.kind().tag());
    w.u8(machine.tag());
    w.f64(*start_time);
    w.put(stop_time);
    w.put(tolerance);
    w.f64(*time);
    w.bool(*terminated);
    w.bool(*dirty);
    let mut bytes = Vec::with_capacity(1024);
    unit.write_snapshot(&mut bytes);
    w.bytes(&bytes);
    let payload = (w.0.len() - HEADER) as u64;
    w.0[HEADER - 8..HEADER].copy_from_slice(&payload.to_le_bytes());
    let sum: [u8; 32] = Sha256::digest(&w.0).into();
    w.0.extend_from_slice(&sum);
    w.0
}

/// Reads a serialized run, checking magic, version, GUID, length, checksum and every value;
/// `template` is a fresh unit of this instance (it supplies the kind and the variable table).
pub fn decode(bytes: &[u8], guid: &[u8; 32], template: &AnyUnit) -> Result<RunState, CodecError> {
    let bad = |what: &str, why: String| CodecError::invalid(what, why);
    if bytes.len() < HEADER + CHECKSUM {
        return Err(bad(
            "the FMU state",
            format!(
                "{} bytes are too few for a serialized state (at least {})",
                bytes.len(),
                HEADER + CHECKSUM
            ),
        ));
    }
    let mut r = Reader::new(bytes);
    if r.take(8, "magic")? != MAGIC {
        return Err(bad("magic", "not an ipm FMU state".into()));
    }
    let version = r.u32("version")?;
    if version != FORMAT_VERSION {
        let era = if version < FORMAT_VERSION {
            "an older build of this FMU wrote it"
        } else {
            "a newer build of this FMU wrote it"
        };
        return Err(bad(
            "version",
            format!(
                "state format version {version}, this build reads only version \
                 {FORMAT_VERSION} ({era}); get the state again from this FMU"
            ),
        ));
    }
    if r.array::<32>("GUID hash")? != *guid {
        return Err(bad(
            "GUID hash",
            "the state belongs to another FMU (GUID differs)".into(),
        ));
    }
    let payload = r.u64("payload length")?;
    let expected = (HEADER as u64)
        .checked_add(payload)
        .and_then(|n| n.checked_add(CHECKSUM as u64));
    if expected != Some(bytes.len() as u64) {
        return Err(bad(
            "payload length",
            format!("{payload} does not match the {} bytes given", bytes.len()),
        ));
    }
    let body = bytes.len() - CHECKSUM;
    let sum: [u8; 32] = Sha256::digest(&bytes[..body]).into();
    if sum[..] != bytes[body..] {
        return Err(bad("checksum", "mismatch: the state is corrupted".into()));
    }
    let mut r = Reader::at(&bytes[..body], HEADER);
    let kind = template.kind();
    let tag = r.u8("unit")?;
    if UnitKind::from_tag(tag) != Some(kind) {
        return Err(bad(
            "unit",
            format!("the state is of unit tag {tag}, this instance is {kind}"),
        ));
    }
    let machine_tag = r.u8("life-cycle state")?;
    let machine = Machine::from_tag(machine_tag)
        .filter(|m| *m != Machine::Fatal)
        .ok_or_else(|| bad("life-cycle state", format!("bad tag {machine_tag}")))?;
    let start_time = r.finite("start time")?;
    let stop_time = finite_opt(r.get("stop time")?, "stop time")?;
    let tolerance = finite_opt(r.get("tolerance")?, "tolerance")?;
    let time = r.finite("time")?;
    let terminated = r.bool("terminated")?;
    let dirty = r.bool("dirty")?;
    let unit = template.read_snapshot(r.bytes("unit state")?)?;
    r.finish("the state")?;
    if machine.initialized() && machine != Machine::Error && !unit.is_initialized() {
        return Err(bad(
            "unit state",
            "a state after initialisation must hold a running unit".into(),
        ));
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

/// A time that is absent or finite.
fn finite_opt(v: Option<f64>, what: &str) -> Result<Option<f64>, CodecError> {
    match v {
        Some(x) if !x.is_finite() => Err(CodecError::invalid(what, format!("{x} is not finite"))),
        _ => Ok(v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipm::models::ModelKind;

    fn stepped(kind: UnitKind) -> RunState {
        let mut unit = AnyUnit::new(kind);
        unit.initialize(0.25).ok();
        unit.do_step(0.1234).ok();
        RunState {
            machine: Machine::StepComplete,
            time: 0.3734,
            stop_time: Some(5.0),
            ..RunState::new(unit)
        }
    }

    #[test]
    fn round_trip_is_bit_exact_for_every_unit() {
        for kind in UnitKind::ALL {
            let g = guid_hash(&crate::package::guid(kind));
            let run = stepped(kind);
            let bytes = encode(&run, &g);
            let back =
                decode(&bytes, &g, &AnyUnit::new(kind)).unwrap_or_else(|e| panic!("{kind}: {e}"));
            assert_eq!(encode(&back, &g), bytes, "{kind}");
            assert_eq!(back.unit, run.unit, "{kind}");
        }
    }

    #[test]
    fn every_corruption_is_rejected_with_a_reason() {
        for kind in [UnitKind::Model(ModelKind::Lipm), UnitKind::WalkingEngine] {
            let g = guid_hash(&crate::package::guid(kind));
            let template = AnyUnit::new(kind);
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
                assert!(
                    decode(&bad, &g, &template).is_err(),
                    "{kind}: flipped byte {i}"
                );
            }
            assert!(decode(&bytes[..bytes.len() - 1], &g, &template).is_err());
            assert!(decode(&[], &g, &template).is_err());
            let other = guid_hash(&crate::package::guid(ModelKind::Ip));
            assert!(decode(&bytes, &other, &template)
                .unwrap_err()
                .to_string()
                .contains("GUID"));
            let mut longer = bytes.clone();
            longer.push(0);
            assert!(decode(&longer, &g, &template).is_err());
        }
    }

    /// States of older formats (`IPMFMUST` versions 2 and 3, 4 before the walking engine reported its planned footholds)
    /// are refused by their version, with the reason, before anything else is read, even when
    /// their checksum is valid; a newer one is refused too.
    #[test]
    fn other_format_versions_are_refused_with_a_clear_message() {
        let kind = UnitKind::Model(ModelKind::Lippfm);
        let g = guid_hash(&crate::package::guid(kind));
        let current = encode(&stepped(kind), &g);
        assert_eq!(current[8..12], FORMAT_VERSION.to_le_bytes());
        assert!(decode(&current, &g, &AnyUnit::new(kind)).is_ok());
        for (version, era) in [
            (2u32, "older build"),
            (3, "older build"),
            (4, "older build"),
            (6, "newer build"),
        ] {
            let mut bytes = current.clone();
            bytes[8..12].copy_from_slice(&version.to_le_bytes());
            let body = bytes.len() - CHECKSUM;
            let sum: [u8; 32] = Sha256::digest(&bytes[..body]).into();
            bytes[body..].copy_from_slice(&sum);
            let e = decode(&bytes, &g, &AnyUnit::new(kind))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!("state format version {version}")) && e.contains(era),
                "{e}"
            );
        }
    }

    /// A failure deep inside a unit's bytes names the field path, from the unit down.
    #[test]
    fn a_bad_value_inside_the_engine_names_its_field() {
        let run = stepped(UnitKind::WalkingEngine);
        let mut unit = Vec::new();
        run.unit.write_snapshot(&mut unit);
        // The engine's bytes are the unit's last field: cut short, their length no longer fits.
        let e = run
            .unit
            .read_snapshot(&unit[..unit.len() - 9])
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("engine unit.engine: length"), "{e}");
    }
}
