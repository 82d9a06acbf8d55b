//! The unit an instance runs, whichever of the seven it is: one enum over the two
//! [`ipm::unit::Unit`] implementations, so every FMI operation is written once. Each method
//! forwards to the unit and turns its error into the [`Failure`] the boundary logs.

use ipm::engine::unit::EngineUnit;
use ipm::unit::{Causality, ModelUnit, Snapshot, StepReport, Unit, UnitKind, VarType};

use crate::failure::Failure;
use crate::json::{number, ParamMap};

/// A model unit or the walking-engine unit (boxed: it is much larger).
#[derive(Debug, Clone, PartialEq)]
// The model unit stays inline, as before the engine existed: its states and copies need no heap.
#[allow(clippy::large_enum_variant)]
pub enum AnyUnit {
    /// One of the six balance models.
    Model(ModelUnit),
    /// The walking engine.
    Engine(Box<EngineUnit>),
}

/// Runs `$body` with `$u` bound to a reference to the inner unit, whichever it is.
macro_rules! each {
    ($self:expr, $u:ident => $body:expr) => {
        match $self {
            AnyUnit::Model($u) => $body,
            AnyUnit::Engine(boxed) => {
                let $u = &**boxed;
                $body
            }
        }
    };
}

/// [`each`] for a mutable borrow.
macro_rules! each_mut {
    ($self:expr, $u:ident => $body:expr) => {
        match $self {
            AnyUnit::Model($u) => $body,
            AnyUnit::Engine(boxed) => {
                let $u = &mut **boxed;
                $body
            }
        }
    };
}

fn failure(e: impl std::fmt::Display) -> Failure {
    Failure(e.to_string())
}

impl AnyUnit {
    /// A unit of `kind` with every start value.
    pub fn new(kind: UnitKind) -> Self {
        match kind {
            UnitKind::Model(k) => AnyUnit::Model(ModelUnit::new(k)),
            UnitKind::WalkingEngine => AnyUnit::Engine(Box::new(EngineUnit::new())),
        }
    }

    /// Which unit.
    pub fn kind(&self) -> UnitKind {
        each!(self, u => Unit::kind(u))
    }

    /// Whether `vr` is an output of type `t`.
    pub fn is_output(&self, t: VarType, vr: u32) -> bool {
        each!(self, u => u
            .variables()
            .find(t, vr)
            .is_some_and(|v| v.causality == Causality::Output))
    }

    /// The Real outputs in table order: value reference, name and unit (the telemetry columns).
    pub fn real_outputs(&self) -> Vec<(u32, String, &'static str)> {
        each!(self, u => u
            .variables()
            .iter()
            .filter(|v| v.causality == Causality::Output && v.var_type() == VarType::Real)
            .map(|v| (v.vr, v.name.clone(), v.si_unit))
            .collect())
    }

    /// The value reference of the output `name` of type `t`, if the unit has one.
    pub fn output_vr(&self, name: &str, t: VarType) -> Option<u32> {
        each!(self, u => u
            .variables()
            .iter()
            .find(|v| v.name == name && v.var_type() == t && v.causality == Causality::Output)
            .map(|v| v.vr))
    }

    /// Every parameter the unit holds, by name, with its current value (the `telemetry.*`
    /// settings are the instance's and are not among them).
    pub fn parameter_values(&self) -> ParamMap {
        use serde_json::Value;
        each!(self, u => {
            let mut map = ParamMap::new();
            for v in u.variables().iter().filter(|v| v.causality == Causality::Parameter) {
                let value = match v.var_type() {
                    VarType::Real => {
                        let mut x = [0.0];
                        Unit::get_reals(u, &[v.vr], &mut x).ok().map(|()| number(x[0]))
                    }
                    VarType::Integer => Unit::get_integer(u, v.vr).ok().map(Value::from),
                    VarType::Boolean => Unit::get_boolean(u, v.vr).ok().map(Value::Bool),
                    VarType::String => {
                        Unit::get_string(u, v.vr).ok().map(|s| Value::String(s.into()))
                    }
                };
                if let Some(value) = value {
                    map.insert(v.name.clone(), value);
                }
            }
            map
        })
    }

    /// See [`Unit::get_reals`].
    pub fn get_reals(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), Failure> {
        each!(self, u => Unit::get_reals(u, vrs, out).map_err(failure))
    }
    /// See [`Unit::get_integer`].
    pub fn get_integer(&self, vr: u32) -> Result<i32, Failure> {
        each!(self, u => Unit::get_integer(u, vr).map_err(failure))
    }
    /// See [`Unit::get_boolean`].
    pub fn get_boolean(&self, vr: u32) -> Result<bool, Failure> {
        each!(self, u => Unit::get_boolean(u, vr).map_err(failure))
    }
    /// See [`Unit::get_string`].
    pub fn get_string(&self, vr: u32) -> Result<&str, Failure> {
        each!(self, u => Unit::get_string(u, vr).map_err(failure))
    }
    /// See [`Unit::set_real`].
    pub fn set_real(&mut self, vr: u32, v: f64, init: bool) -> Result<(), Failure> {
        each_mut!(self, u => Unit::set_real(u, vr, v, init).map_err(failure))
    }
    /// See [`Unit::set_integer`].
    pub fn set_integer(&mut self, vr: u32, v: i32, init: bool) -> Result<(), Failure> {
        each_mut!(self, u => Unit::set_integer(u, vr, v, init).map_err(failure))
    }
    /// See [`Unit::set_boolean`].
    pub fn set_boolean(&mut self, vr: u32, v: bool, init: bool) -> Result<(), Failure> {
        each_mut!(self, u => Unit::set_boolean(u, vr, v, init).map_err(failure))
    }
    /// See [`Unit::set_string`].
    pub fn set_string(&mut self, vr: u32, v: &str, init: bool) -> Result<(), Failure> {
        each_mut!(self, u => Unit::set_string(u, vr, v, init).map_err(failure))
    }
    /// See [`Unit::initialize`].
    pub fn initialize(&mut self, t0: f64) -> Result<(), Failure> {
        each_mut!(self, u => Unit::initialize(u, t0).map_err(failure))
    }
    /// See [`Unit::is_initialized`].
    pub fn is_initialized(&self) -> bool {
        each!(self, u => Unit::is_initialized(u))
    }
    /// See [`Unit::refresh`].
    pub fn refresh(&mut self) -> Result<(), Failure> {
        each_mut!(self, u => Unit::refresh(u).map_err(failure))
    }
    /// See [`Unit::has_pending_inputs`].
    pub fn has_pending_inputs(&self) -> bool {
        each!(self, u => Unit::has_pending_inputs(u))
    }
    /// See [`Unit::do_step`].
    pub fn do_step(&mut self, h: f64) -> Result<StepReport, Failure> {
        each_mut!(self, u => Unit::do_step(u, h).map_err(failure))
    }
    /// See [`Unit::write_snapshot`].
    pub fn write_snapshot(&self, out: &mut Vec<u8>) {
        each!(self, u => Snapshot::write_snapshot(u, out))
    }
    /// A unit of this one's kind from snapshot bytes (see [`Unit::read_snapshot`]).
    pub fn read_snapshot(&self, bytes: &[u8]) -> Result<Self, ipm::codec::CodecError> {
        match self {
            AnyUnit::Model(u) => u.read_snapshot(bytes).map(AnyUnit::Model),
            AnyUnit::Engine(u) => u.read_snapshot(bytes).map(|e| AnyUnit::Engine(Box::new(e))),
        }
    }

    /// Copies `source` into `self`, reusing buffers when both are the same kind of unit (FMU
    /// states are overwritten in place).
    pub fn clone_from_unit(&mut self, source: &Self) {
        match (self, source) {
            (AnyUnit::Model(a), AnyUnit::Model(b)) => a.clone_from(b),
            (AnyUnit::Engine(a), AnyUnit::Engine(b)) => (**a).clone_from(b),
            (a, b) => *a = b.clone(),
        }
    }
}
