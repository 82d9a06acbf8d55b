//! The shape of a balance-model row ([`ModelRow`]): its columns, how its value is read and
//! written ([`ModelValue`]), what outputs are computed from ([`Observed`], [`Flags`]) and the
//! constructors the table in `table` is written with.

use super::ModelUnit;
use crate::model::{Capabilities, Input, Outputs};
use crate::models::ModelKind;
use crate::run::Sample;
use crate::unit::{Causality, Start, UnitError, Variability};

/// What the Real outputs of a model are computed from: the applied input and the model's
/// outputs at one instant (as in a run-loop [`Sample`]), and the world position of the pivot.
/// Outputs read it instead of the unit so that a unit and a recorded sample are read by the
/// same accessor.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Observed {
    /// The model's outputs, ankle frame.
    pub outputs: Outputs,
    /// The input that applies now (controller output or saturated external input), ankle frame.
    pub applied: Input,
    /// The monitor's flags.
    pub flags: Flags,
    /// World position of the pivot, m (`input.anchor`; 0 for a run-loop sample).
    pub anchor: f64,
}

/// What the Boolean outputs of a model are read from: the monitor's flags (apart from
/// [`Observed`], since reading them needs no evaluation of the controller).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Flags {
    /// The recovery criterion holds now.
    pub at_rest: bool,
    /// The run has fallen (latched).
    pub fallen: bool,
}

/// How a telemetry signal is read from an [`Observed`] ([`ModelRow::signal`]).
#[derive(Debug, Clone, Copy)]
pub enum SignalRead {
    /// A number of the observation.
    Value(fn(&Observed) -> f64),
    /// A monitor flag, streamed as 0 or 1.
    Flag(fn(&Flags) -> bool),
}

impl SignalRead {
    /// The signal's value in `o`.
    #[inline]
    pub fn read(self, o: &Observed) -> f64 {
        match self {
            SignalRead::Value(get) => get(o),
            SignalRead::Flag(get) => {
                if get(&o.flags) {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }
}

impl Observed {
    /// A run-loop sample, whose frame is the world frame (anchor 0).
    pub fn of_sample(s: &Sample) -> Self {
        Observed {
            outputs: s.outputs,
            applied: s.input,
            flags: Flags {
                at_rest: s.at_rest,
                fallen: s.fallen,
            },
            anchor: 0.0,
        }
    }

    /// An ankle-frame position in the world frame.
    pub(super) fn world(&self, x: f64) -> f64 {
        shift(self.anchor, x)
    }
}

/// `a + x`, except that a zero anchor leaves `x` exactly as it is (`0.0 + -0.0` is `+0.0`), so
/// a unit that never moves its anchor reports the model's own numbers bit for bit.
fn shift(anchor: f64, x: f64) -> f64 {
    if anchor == 0.0 {
        x
    } else {
        anchor + x
    }
}

/// How a row's value is read and written: its FMI type follows from the variant.
#[derive(Debug, Clone, Copy)]
pub enum ModelValue {
    /// A Real the unit holds (initial condition or input); written after the unit's checks
    /// (range for parameters, finite for inputs). `signal`: what a recorded sample streams
    /// under this name, if it does.
    Real {
        /// Reads the value.
        get: fn(&ModelUnit) -> f64,
        /// Writes a checked value.
        set: fn(&mut ModelUnit, f64),
        /// The value in a recorded sample, for a row that is streamed.
        signal: Option<fn(&Observed) -> f64>,
    },
    /// A Real output, computed from the simulation now (and streamed).
    Output(fn(&Observed) -> f64),
    /// A Boolean the unit holds.
    Flag {
        /// Reads the value.
        get: fn(&ModelUnit) -> bool,
        /// Writes the value.
        set: fn(&mut ModelUnit, bool),
    },
    /// A Boolean output, read from the monitor now (and streamed as 0 or 1).
    Status(fn(&Flags) -> bool),
    /// A String the unit holds; its start depends on the model. (The start is a function of
    /// the model rather than read from a fresh unit, as for the other rows, because FMI start
    /// texts are static and the unit owns its text.)
    Text {
        /// The start value of `kind`'s unit.
        start: fn(ModelKind) -> &'static str,
        /// Reads the value.
        get: fn(&ModelUnit) -> &str,
        /// Checks and writes a value.
        set: fn(&mut ModelUnit, &str) -> Result<(), UnitError>,
    },
}

impl ModelValue {
    /// The type and start value: what a held value reads in `fresh`, none for an output.
    pub(super) fn start(&self, fresh: &ModelUnit) -> Start {
        match *self {
            ModelValue::Real { get, .. } => Start::Real(Some(get(fresh))),
            ModelValue::Output(_) => Start::Real(None),
            ModelValue::Flag { get, .. } => Start::Boolean(Some(get(fresh))),
            ModelValue::Status(_) => Start::Boolean(None),
            ModelValue::Text { start, .. } => Start::String(Some(start(fresh.kind))),
        }
    }
}

/// One declared row of a balance-model table.
#[derive(Debug, Clone, Copy)]
pub struct ModelRow {
    /// Structured name.
    pub name: &'static str,
    /// Value reference (scoped per type).
    pub vr: u32,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// Unit symbol (empty if none).
    pub si_unit: &'static str,
    /// Description.
    pub description: &'static str,
    /// Allowed range of a Real parameter (checked on write, declared as min and max).
    pub range: Option<(f64, f64)>,
    /// Real inputs (value references) an output reads at the same instant, where the model has
    /// them.
    pub depends_on: &'static [u32],
    /// Whether a model has this row.
    pub present: fn(Capabilities) -> bool,
    /// How the value is read and written.
    pub value: ModelValue,
}

/// Every model has the row.
fn every_model(_: Capabilities) -> bool {
    true
}

/// Models with a flywheel (hip torque) have the row.
pub(super) fn with_flywheel(c: Capabilities) -> bool {
    c.flywheel
}

/// Models with a height strategy (vertical COM acceleration) have the row.
pub(super) fn with_height(c: Capabilities) -> bool {
    c.height
}

impl ModelRow {
    /// A fixed parameter.
    pub(super) const fn parameter(
        name: &'static str,
        vr: u32,
        description: &'static str,
        value: ModelValue,
    ) -> Self {
        ModelRow {
            name,
            vr,
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            si_unit: "",
            description,
            range: None,
            depends_on: &[],
            present: every_model,
            value,
        }
    }

    /// A continuous Real input held by the unit, starting at 0.
    pub(super) const fn input(
        name: &'static str,
        vr: u32,
        unit: &'static str,
        description: &'static str,
        get: fn(&ModelUnit) -> f64,
        set: fn(&mut ModelUnit, f64),
    ) -> Self {
        ModelRow {
            name,
            vr,
            causality: Causality::Input,
            variability: Variability::Continuous,
            si_unit: unit,
            description,
            range: None,
            depends_on: &[],
            present: every_model,
            value: ModelValue::Real {
                get,
                set,
                signal: None,
            },
        }
    }

    /// A continuous Real output.
    pub(super) const fn output(
        name: &'static str,
        vr: u32,
        unit: &'static str,
        description: &'static str,
        get: fn(&Observed) -> f64,
    ) -> Self {
        ModelRow {
            name,
            vr,
            causality: Causality::Output,
            variability: Variability::Continuous,
            si_unit: unit,
            description,
            range: None,
            depends_on: &[],
            present: every_model,
            value: ModelValue::Output(get),
        }
    }

    /// A discrete Boolean output.
    pub(super) const fn status(
        name: &'static str,
        vr: u32,
        description: &'static str,
        get: fn(&Flags) -> bool,
    ) -> Self {
        ModelRow {
            name,
            vr,
            causality: Causality::Output,
            variability: Variability::Discrete,
            si_unit: "",
            description,
            range: None,
            depends_on: &[],
            present: every_model,
            value: ModelValue::Status(get),
        }
    }

    /// This row with a unit.
    pub(super) const fn si_unit(self, unit: &'static str) -> Self {
        ModelRow {
            si_unit: unit,
            ..self
        }
    }

    /// This row with an allowed range.
    pub(super) const fn range(self, min: f64, max: f64) -> Self {
        ModelRow {
            range: Some((min, max)),
            ..self
        }
    }

    /// This row only in the models `present` accepts.
    pub(super) const fn only(self, present: fn(Capabilities) -> bool) -> Self {
        ModelRow { present, ..self }
    }

    /// This output with its direct dependencies (direct feedthrough only in external mode;
    /// declared so masters can order their calls).
    pub(super) const fn depends_on(self, depends_on: &'static [u32]) -> Self {
        ModelRow { depends_on, ..self }
    }

    /// This held Real streamed as a telemetry signal, with its value in a recorded sample.
    pub(super) const fn streamed(self, signal: fn(&Observed) -> f64) -> Self {
        match self.value {
            ModelValue::Real { get, set, .. } => ModelRow {
                value: ModelValue::Real {
                    get,
                    set,
                    signal: Some(signal),
                },
                ..self
            },
            _ => self,
        }
    }

    /// How this row's telemetry signal is read from an observation, if the row is streamed:
    /// every output (Booleans as 0 or 1) and the held Reals marked `streamed` (see
    /// [`ModelRow`]).
    pub fn signal(&self) -> Option<SignalRead> {
        match self.value {
            ModelValue::Output(get) => Some(SignalRead::Value(get)),
            ModelValue::Status(get) => Some(SignalRead::Flag(get)),
            ModelValue::Real {
                signal: Some(get), ..
            } => Some(SignalRead::Value(get)),
            _ => None,
        }
    }

    /// Whether this row is a telemetry signal (see [`ModelRow::signal`]).
    pub fn is_signal(&self) -> bool {
        self.signal().is_some()
    }
}
