//! Variable tables and simulation units: every unit (one per balance model, and the walking
//! engine) declared once as data, behind one [`Unit`] trait.
//!
//! Each unit kind declares its variables once, as a const table of rows that say how each value
//! is read and written ([`MODEL_ROWS`] for the balance models, [`crate::engine::unit::ENGINE_ROWS`]
//! for the engine, both in the style of [`crate::params::PARAMS`]). Expanded for one unit, with
//! the rows generated from other tables, they become [`Variable`]s: name, value reference,
//! causality, variability, initial, type and start, unit, description and range, plus a binding
//! `B` that says which declared row the variable comes from ([`Binding`],
//! [`crate::engine::unit::EngineBinding`]). The FMUs' modelDescription.xml, their value-reference dispatch, telemetry signal
//! names and the docs all derive from these tables. The vocabulary (causality, variability,
//! initial) is FMI 2.0's, but nothing here calls or knows the FMI C API.
//!
//! One word, one meaning: a *unit* is a simulation unit (a balance model or the walking engine:
//! one FMU, one telemetry stream `ipm/<run>/<unit>/...`); the physical unit of a value is its
//! `si_unit` (FMI's `unit` attribute, `m`, `rad/s`).

mod error;
mod model;
mod model_wire;
pub mod telemetry;
mod variable_table;

pub use error::UnitError;
pub use model::{
    default_strategy, default_strategy_text, default_xd0, model_variables, parse_control, Binding,
    ModelRow, ModelUnit, ModelValue, Observed, SignalRead, MODEL_ROWS,
};
pub use telemetry::{telemetry_variables, TelemetryField, TelemetrySettings};
pub use variable_table::VariableTable;

use crate::models::ModelKind;

/// Who sets or reads a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set before the run (or, if tunable, between steps).
    Parameter,
    /// Set by the environment every step.
    Input,
    /// Computed by the unit.
    Output,
}

/// When a variable may change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    /// Fixed after initialisation.
    Fixed,
    /// May change between steps.
    Tunable,
    /// Piecewise constant.
    Discrete,
    /// Changes continuously.
    Continuous,
}

/// How a variable's start value is defined.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    /// The start value is used as given.
    Exact,
    /// Computed from other variables at initialisation.
    Calculated,
    /// No `initial` attribute (inputs).
    Unset,
}

impl Initial {
    /// The `initial` of every row of `causality` here: parameters are exact, outputs
    /// calculated, inputs have none.
    pub fn of(causality: Causality) -> Initial {
        match causality {
            Causality::Parameter => Initial::Exact,
            Causality::Input => Initial::Unset,
            Causality::Output => Initial::Calculated,
        }
    }
}

/// A variable's type and start value. Calculated outputs have none (`None`): FMI 2.0 forbids a
/// start value on `initial="calculated"`.
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    /// Real.
    Real(Option<f64>),
    /// Integer (`fmi2Integer`, a C `int`).
    Integer(Option<i32>),
    /// Boolean.
    Boolean(Option<bool>),
    /// String.
    String(Option<&'static str>),
}

/// The four FMI 2.0 scalar types, for value-reference lookups (references are scoped per type).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// `fmi2Real`.
    Real,
    /// `fmi2Integer`.
    Integer,
    /// `fmi2Boolean`.
    Boolean,
    /// `fmi2String`.
    String,
}

impl VarType {
    /// The type's name as FMI writes it (`Real`, `Integer`, ...).
    pub fn name(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
        }
    }
}

impl Start {
    /// The scalar type.
    pub fn var_type(&self) -> VarType {
        match self {
            Start::Real(_) => VarType::Real,
            Start::Integer(_) => VarType::Integer,
            Start::Boolean(_) => VarType::Boolean,
            Start::String(_) => VarType::String,
        }
    }
}

/// One row of a unit's variable table; `B` is what the row is bound to inside its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable<B = Binding> {
    /// Structured name (`robot.zc`, `com.x`, `state.theta`).
    pub name: String,
    /// Value reference, unique per type within the unit.
    pub vr: u32,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// Initial.
    pub initial: Initial,
    /// Type and start value.
    pub start: Start,
    /// Unit symbol (empty if none).
    pub si_unit: &'static str,
    /// Description.
    pub description: String,
    /// Lower bound, where meaningful.
    pub min: Option<f64>,
    /// Upper bound, where meaningful.
    pub max: Option<f64>,
    /// Scale used by tools for relative tolerances, where meaningful.
    pub nominal: Option<f64>,
    /// What it is bound to.
    pub binding: B,
    /// Inputs an output depends on directly (value references of Real inputs).
    pub depends_on: Vec<u32>,
}

impl<B> Variable<B> {
    /// The scalar type.
    pub fn var_type(&self) -> VarType {
        self.start.var_type()
    }

    /// Whether this row is the variable of type `t` with reference `vr`.
    pub fn is(&self, t: VarType, vr: u32) -> bool {
        self.vr == vr && self.var_type() == t
    }
}

/// The value reference of the variable of type `t` named `name` in a table.
pub fn vr_named<B>(vars: &[Variable<B>], t: VarType, name: &str) -> Option<u32> {
    vars.iter()
        .find(|v| v.name == name && v.var_type() == t)
        .map(|v| v.vr)
}

/// What the shared lookup needs to know of a row's binding.
pub trait RowBinding: Copy {
    /// The `telemetry.*` setting the row stands for, if it is one: such rows are held by the FMU
    /// instance, not by the unit.
    fn telemetry(self) -> Option<TelemetryField>;
}

/// The variable of type `t` with reference `vr` that the unit itself holds (every unit kind
/// looks its rows up this way).
pub fn lookup<B: RowBinding>(
    table: &VariableTable<B>,
    t: VarType,
    vr: u32,
) -> Result<&Variable<B>, UnitError> {
    let var = table
        .find(t, vr)
        .ok_or_else(|| UnitError::UnknownVr { kind: t.name(), vr })?;
    match var.binding.telemetry() {
        Some(f) => Err(UnitError::InstanceSetting(telemetry::telemetry_name(f))),
        None => Ok(var),
    }
}

/// [`settable`] as a [`UnitError`] naming the variable.
pub fn check_settable<B>(var: &Variable<B>, initialized: bool) -> Result<(), UnitError> {
    settable(var, initialized).map_err(|when| UnitError::NotSettable {
        name: var.name.clone(),
        when,
    })
}

/// Why a write is refused by causality and phase, if it is (the same rule for every unit):
/// inputs always; parameters before the end of initialisation, or later if tunable; never an
/// output. The text completes "variable `x` cannot be set ...".
pub fn settable<B>(var: &Variable<B>, initialized: bool) -> Result<(), &'static str> {
    match var.causality {
        Causality::Input => Ok(()),
        Causality::Parameter if !initialized || var.variability == Variability::Tunable => Ok(()),
        Causality::Parameter => Err("after initialisation (it is fixed)"),
        Causality::Output => Err("(it is an output)"),
    }
}

/// Every kind of unit the FMUs serve; the GUID and model identifier are per kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum UnitKind {
    /// A balance model with its capture-point controller.
    Model(ModelKind),
    /// The walking engine (controller, planner, internal or external plant).
    WalkingEngine,
}

impl UnitKind {
    /// Every unit kind: the models in [`ModelKind::ALL`] order, then the walking engine.
    pub const ALL: [UnitKind; ModelKind::COUNT + 1] = {
        let mut all = [UnitKind::WalkingEngine; ModelKind::COUNT + 1];
        let mut i = 0;
        while i < ModelKind::COUNT {
            all[i] = UnitKind::Model(ModelKind::ALL[i]);
            i += 1;
        }
        all
    };

    /// The walking engine's tag in saved states (models carry their own,
    /// [`crate::model::ModelInfo::tag`]).
    pub const ENGINE_TAG: u8 = 6;

    /// The FMI model identifier (also the .fmu and binary file name).
    pub fn identifier(self) -> &'static str {
        match self {
            UnitKind::Model(k) => k.display_name(),
            UnitKind::WalkingEngine => "WalkingEngine",
        }
    }

    /// A small stable number for serialized states: the model's registered tag, or
    /// [`UnitKind::ENGINE_TAG`].
    pub fn tag(self) -> u8 {
        match self {
            UnitKind::Model(k) => k.info().tag,
            UnitKind::WalkingEngine => UnitKind::ENGINE_TAG,
        }
    }

    /// The kind with tag `tag`.
    pub fn from_tag(tag: u8) -> Option<UnitKind> {
        UnitKind::ALL.into_iter().find(|k| k.tag() == tag)
    }
}

impl From<ModelKind> for UnitKind {
    fn from(k: ModelKind) -> Self {
        UnitKind::Model(k)
    }
}

impl std::fmt::Display for UnitKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.identifier())
    }
}

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepEnd {
    /// The whole interval was simulated.
    Completed,
    /// The run ended (a fall with `stop_on_fall`, or a state that is no longer finite): the
    /// unit stopped `elapsed` s into the interval, at the fall. `earlier` says the fall happened
    /// before this step (then `elapsed` is 0).
    Ended {
        /// Time simulated in this step, s.
        elapsed: f64,
        /// Unit time of the fall, s.
        fall_time: f64,
        /// Why it fell.
        reason: &'static str,
        /// The fall happened before this step.
        earlier: bool,
    },
}

/// What a step did, for the caller to report (allocation-free).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// How it ended.
    pub end: StepEnd,
    /// The robot fell during this step: unit time and reason.
    pub fell: Option<(f64, &'static str)>,
    /// The recovery criterion started to hold during this step, at this unit time.
    pub recovered: Option<f64>,
}

impl StepReport {
    /// A completed step without events.
    pub const COMPLETED: StepReport = StepReport {
        end: StepEnd::Completed,
        fell: None,
        recovered: None,
    };
}

/// A unit's state as pointer-free bytes that restore it exactly
/// (`read_snapshot(write_snapshot(u)) == u`): implemented beside each unit's codec, which knows
/// the unit's fields (the unit itself does not need to know its codec).
pub trait Snapshot: Sized {
    /// Appends the unit's configuration, inputs and simulation state as bytes.
    fn write_snapshot(&self, out: &mut Vec<u8>);
    /// A unit of this kind restored from [`Snapshot::write_snapshot`] bytes, every value
    /// checked; `self` supplies the variable table.
    fn read_snapshot(&self, bytes: &[u8]) -> Result<Self, crate::codec::CodecError>;
}

/// A simulation unit read and written by value reference: what an FMU instance runs.
///
/// Values are accessed through the unit's variable table; `initialized` says whether
/// initialisation has ended (fixed parameters are then frozen). Its state saves and restores
/// through [`Snapshot`].
pub trait Unit: Snapshot + Clone + PartialEq + std::fmt::Debug + Send + 'static {
    /// What a table row is bound to.
    type Binding: Copy + PartialEq + std::fmt::Debug;

    /// Which unit this is.
    fn kind(&self) -> UnitKind;
    /// The variable table (the same one for every unit of a kind).
    fn variables(&self) -> &VariableTable<Self::Binding>;
    /// Reads Real variables into `out` (same length as `vrs`; any order, duplicates allowed).
    fn get_reals(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), UnitError>;
    /// Reads an Integer variable.
    fn get_integer(&self, vr: u32) -> Result<i32, UnitError>;
    /// Reads a Boolean variable.
    fn get_boolean(&self, vr: u32) -> Result<bool, UnitError>;
    /// Reads a String variable.
    fn get_string(&self, vr: u32) -> Result<&str, UnitError>;
    /// Writes a Real variable.
    fn set_real(&mut self, vr: u32, value: f64, initialized: bool) -> Result<(), UnitError>;
    /// Writes an Integer variable.
    fn set_integer(&mut self, vr: u32, value: i32, initialized: bool) -> Result<(), UnitError>;
    /// Writes a Boolean variable.
    fn set_boolean(&mut self, vr: u32, value: bool, initialized: bool) -> Result<(), UnitError>;
    /// Writes a String variable.
    fn set_string(&mut self, vr: u32, value: &str, initialized: bool) -> Result<(), UnitError>;
    /// Builds the running simulation from the configuration at time `t0` (s).
    fn initialize(&mut self, t0: f64) -> Result<(), UnitError>;
    /// Whether [`Unit::initialize`] has built the simulation.
    fn is_initialized(&self) -> bool;
    /// Brings outputs up to date with inputs set since the last step (direct feedthrough);
    /// called before outputs are read (the FMU calls it on a copy, so reads never move the
    /// run) and at the start of a step. The default has nothing to do.
    fn refresh(&mut self) -> Result<(), UnitError> {
        Ok(())
    }
    /// Whether inputs set since the last step still wait to reach the simulation, so that
    /// [`Unit::refresh`] would change the unit (outputs read then are computed on a copy, see
    /// the FMU crate). The default applies inputs as they are set: none wait.
    fn has_pending_inputs(&self) -> bool {
        false
    }
    /// Advances by `h` s (positive, finite).
    fn do_step(&mut self, h: f64) -> Result<StepReport, UnitError>;
    /// Back to the start values, not initialised.
    fn reset(&mut self);
}
