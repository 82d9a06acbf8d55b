//! The balance-model variable table, declared once as data: [`MODEL_ROWS`] holds every row a
//! model unit declares itself (name, value reference, causality, unit, description, which models
//! have it and how it is read and written), [`model_variables`] expands it for one model with the
//! rows generated from other tables ([`PARAMS`], the model's states, the telemetry parameters).
//!
//! The modelDescription.xml, the unit's value-reference dispatch ([`ModelUnit`]) and the
//! telemetry signals ([`crate::telemetry::signals`]) all read these rows, so a variable's facts
//! are written here and nowhere else. Start values are not written at all: a row's start is what
//! its getter reads from a fresh unit, so the table and [`ModelUnit::new`] cannot disagree.

use super::{default_strategy, parse_control, ModelUnit};
use crate::model::{Capabilities, Input, Outputs};
use crate::models::ModelKind;
use crate::params::PARAMS;
use crate::run::Sample;
use crate::unit::telemetry::{telemetry_variables, TelemetryField};
use crate::unit::{Causality, Initial, Start, UnitError, Variability, Variable};

/// What a variable of a model table is bound to: where its row was declared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Binding {
    /// A row of [`PARAMS`].
    Param(usize),
    /// A row of [`MODEL_ROWS`].
    Row(usize),
    /// A model state (index into the state vector).
    State(usize),
    /// A `telemetry.*` parameter: its value is held by the FMU instance, not by the unit.
    Telemetry(TelemetryField),
}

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
    fn world(&self, x: f64) -> f64 {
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
    pub unit: &'static str,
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
fn with_flywheel(c: Capabilities) -> bool {
    c.flywheel
}

/// Models with a height strategy (vertical COM acceleration) have the row.
fn with_height(c: Capabilities) -> bool {
    c.height
}

impl ModelRow {
    /// A fixed parameter.
    const fn parameter(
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
            unit: "",
            description,
            range: None,
            depends_on: &[],
            present: every_model,
            value,
        }
    }

    /// A continuous Real input held by the unit, starting at 0.
    const fn input(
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
            unit,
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
    const fn output(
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
            unit,
            description,
            range: None,
            depends_on: &[],
            present: every_model,
            value: ModelValue::Output(get),
        }
    }

    /// A discrete Boolean output.
    const fn status(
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
            unit: "",
            description,
            range: None,
            depends_on: &[],
            present: every_model,
            value: ModelValue::Status(get),
        }
    }

    /// This row with a unit.
    const fn unit(self, unit: &'static str) -> Self {
        ModelRow { unit, ..self }
    }

    /// This row with an allowed range.
    const fn range(self, min: f64, max: f64) -> Self {
        ModelRow {
            range: Some((min, max)),
            ..self
        }
    }

    /// This row only in the models `present` accepts.
    const fn only(self, present: fn(Capabilities) -> bool) -> Self {
        ModelRow { present, ..self }
    }

    /// This output with its direct dependencies (direct feedthrough only in external mode;
    /// declared so masters can order their calls).
    const fn depends_on(self, depends_on: &'static [u32]) -> Self {
        ModelRow { depends_on, ..self }
    }

    /// This held Real streamed as a telemetry signal, with its value in a recorded sample.
    const fn streamed(self, signal: fn(&Observed) -> f64) -> Self {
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

    /// The value of this row's telemetry signal in `o`, if the row is streamed: every output
    /// (Booleans as 0 or 1) and the held Reals marked [`ModelRow::streamed`].
    pub fn signal(&self, o: &Observed) -> Option<f64> {
        match self.value {
            ModelValue::Output(get) => Some(get(o)),
            ModelValue::Status(get) => Some(if get(&o.flags) { 1.0 } else { 0.0 }),
            ModelValue::Real {
                signal: Some(get), ..
            } => Some(get(o)),
            _ => None,
        }
    }

    /// Whether this row is a telemetry signal (see [`ModelRow::signal`]).
    pub const fn is_signal(&self) -> bool {
        matches!(
            self.value,
            ModelValue::Output(_)
                | ModelValue::Status(_)
                | ModelValue::Real {
                    signal: Some(_),
                    ..
                }
        )
    }
}

/// The number of parameters, as the first value reference after them.
const N_PARAMS: u32 = PARAMS.len() as u32;

/// First value reference of the inputs.
pub(super) const VR_INPUTS: u32 = 100;
/// `input.cop`.
const VR_COP: u32 = VR_INPUTS;
/// `input.tau_w`.
const VR_TAU_W: u32 = VR_INPUTS + 1;
/// `input.zdd`.
const VR_ZDD: u32 = VR_INPUTS + 2;
/// `input.push`.
const VR_PUSH: u32 = VR_INPUTS + 3;
/// `input.anchor`.
const VR_ANCHOR: u32 = VR_INPUTS + 4;
/// First value reference of the Real outputs.
pub(super) const VR_OUTPUTS: u32 = 200;

/// The CoP is saturated to the foot around the anchor, so where it lands depends on both.
const COP_AND_ANCHOR: &[u32] = &[VR_COP, VR_ANCHOR];

/// First value reference of the state outputs (`state.*`, generated from the model's states).
pub(super) const VR_STATES: u32 = 300;

/// The rows every balance-model unit declares itself, in table order. Value references:
/// parameters 0.. ([`PARAMS`], then the initial conditions), inputs 100.., outputs 200..,
/// states 300..; Boolean and String variables have their own (type-scoped) references from 0.
/// A reference stays with its row in every model, also where the model lacks the row.
pub const MODEL_ROWS: &[ModelRow] = &[
    ModelRow::parameter(
        "init.x0",
        N_PARAMS,
        "initial COM position, stance-ankle frame",
        ModelValue::Real {
            get: |u| u.x0,
            set: |u, v| u.x0 = v,
            signal: None,
        },
    )
    .unit("m")
    .range(-0.5, 0.5),
    ModelRow::parameter(
        "init.xd0",
        N_PARAMS + 1,
        "initial COM velocity (a push already applied)",
        ModelValue::Real {
            get: |u| u.xd0,
            set: |u, v| u.xd0 = v,
            signal: None,
        },
    )
    .unit("m/s")
    .range(-0.5, 0.5),
    ModelRow::parameter(
        "strategy",
        0,
        "built-in recovery controller: none, ankle, hip, height or a + combination the model supports; external: the inputs drive the model",
        ModelValue::Text {
            start: default_strategy_text,
            get: |u| &u.strategy,
            set: |u, text| {
                parse_control(u.kind, text)?;
                u.strategy = text.to_string();
                Ok(())
            },
        },
    ),
    ModelRow::parameter(
        "stop_on_fall",
        0,
        "true: a fall ends the simulation (doStep returns fmi2Discard, terminated)",
        ModelValue::Flag {
            get: |u| u.stop_on_fall,
            set: |u, v| u.stop_on_fall = v,
        },
    ),
    ModelRow::input(
        "input.cop",
        VR_COP,
        "m",
        "CoP, world frame (strategy external), saturated to the foot around input.anchor",
        |u| u.input.cop,
        |u, v| u.input.cop = v,
    ),
    ModelRow::input(
        "input.tau_w",
        VR_TAU_W,
        "N.m",
        "flywheel/hip torque (strategy external), saturated to +-tau_max",
        |u| u.input.tau_w,
        |u, v| u.input.tau_w = v,
    )
    .only(with_flywheel),
    ModelRow::input(
        "input.zdd",
        VR_ZDD,
        "m/s2",
        "vertical COM acceleration (strategy external), saturated to +-zdd_max",
        |u| u.input.zdd,
        |u, v| u.input.zdd = v,
    )
    .only(with_height),
    ModelRow::input(
        "input.push",
        VR_PUSH,
        "N",
        "external horizontal push on the COM, forward positive (every strategy)",
        |u| u.input.push,
        |u, v| u.input.push = v,
    )
    // Streamed so a recording shows when and how hard the robot was pushed.
    .streamed(|o| o.applied.push),
    ModelRow::input(
        "input.anchor",
        VR_ANCHOR,
        "m",
        "world position of the pivot (stance ankle); a change re-expresses the state about it, COM position and velocity kept",
        |u| u.anchor,
        ModelUnit::move_anchor,
    ),
    ModelRow::output(
        "com.x",
        VR_OUTPUTS,
        "m",
        "horizontal position of the whole robot's COM, world frame",
        |o| o.world(o.outputs.x),
    ),
    ModelRow::output("com.xd", VR_OUTPUTS + 1, "m/s", "COM horizontal velocity", |o| {
        o.outputs.xd
    }),
    ModelRow::output("com.z", VR_OUTPUTS + 2, "m", "COM height", |o| o.outputs.z),
    ModelRow::output("com.zd", VR_OUTPUTS + 3, "m/s", "COM vertical velocity", |o| {
        o.outputs.zd
    }),
    ModelRow::output(
        "zmp",
        VR_OUTPUTS + 4,
        "m",
        "ZMP (equal to the CoP applied), world frame",
        |o| o.world(o.outputs.zmp),
    )
    .depends_on(COP_AND_ANCHOR),
    ModelRow::output(
        "cp",
        VR_OUTPUTS + 5,
        "m",
        "capture point (DCM) x + xdot/omega, world frame",
        |o| o.world(o.outputs.cp),
    ),
    ModelRow::output(
        "cmp",
        VR_OUTPUTS + 6,
        "m",
        "centroidal moment pivot p + tau_w/(m g), world frame",
        |o| o.world(o.outputs.cmp),
    )
    .depends_on(&[VR_COP, VR_TAU_W, VR_ZDD, VR_ANCHOR]),
    ModelRow::output("flywheel.theta", VR_OUTPUTS + 7, "rad", "flywheel angle", |o| {
        o.outputs.theta_w
    })
    .only(with_flywheel),
    ModelRow::output("flywheel.theta_d", VR_OUTPUTS + 8, "rad/s", "flywheel rate", |o| {
        o.outputs.theta_w_dot
    })
    .only(with_flywheel),
    ModelRow::output(
        "applied.cop",
        VR_OUTPUTS + 9,
        "m",
        "CoP applied (controller or saturated input), world frame",
        |o| o.world(o.applied.cop),
    )
    .depends_on(COP_AND_ANCHOR),
    ModelRow::output("applied.tau_w", VR_OUTPUTS + 10, "N.m", "flywheel torque applied", |o| {
        o.applied.tau_w
    })
    .depends_on(&[VR_TAU_W])
    .only(with_flywheel),
    ModelRow::output(
        "applied.zdd",
        VR_OUTPUTS + 11,
        "m/s2",
        "vertical acceleration applied",
        |o| o.applied.zdd,
    )
    .depends_on(&[VR_ZDD])
    .only(with_height),
    ModelRow::status(
        "recovered",
        1,
        "the robot is in static balance now (see the recovery criterion)",
        |f| f.at_rest,
    ),
    ModelRow::status("fallen", 2, "the robot has fallen (latched)", |f| f.fallen),
];

/// The start of `strategy` for `kind`: every strategy the model has.
pub fn default_strategy_text(kind: ModelKind) -> &'static str {
    match default_strategy(kind) {
        s if s.hip && s.height => "ankle+hip+height",
        s if s.hip => "ankle+hip",
        _ => "ankle",
    }
}

/// The variable table of `kind`'s unit: the [`PARAMS`] rows, the [`MODEL_ROWS`] the model has,
/// its states and the telemetry parameters, in that order.
pub fn model_variables(kind: ModelKind) -> Vec<Variable> {
    variables_of(&ModelUnit::without_table(kind))
}

/// The variable table of `fresh`'s model, start values read from `fresh`.
pub(super) fn variables_of(fresh: &ModelUnit) -> Vec<Variable> {
    let kind = fresh.kind;
    let caps = kind.capabilities();
    let mut v = Vec::new();
    for (i, spec) in PARAMS.iter().enumerate() {
        v.push(Variable {
            name: spec.name.to_string(),
            vr: i as u32,
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            initial: Initial::Exact,
            start: Start::Real(Some(spec.get(&fresh.params))),
            unit: spec.unit,
            description: spec.description.to_string(),
            min: Some(spec.min),
            max: Some(spec.max),
            nominal: (spec.default > 0.0).then_some(spec.default),
            binding: Binding::Param(i),
            depends_on: Vec::new(),
        });
    }
    let has = |row: &ModelRow| (row.present)(caps);
    let has_input = |vr: &&u32| {
        MODEL_ROWS
            .iter()
            .any(|r| r.causality == Causality::Input && r.vr == **vr && has(r))
    };
    for (i, row) in MODEL_ROWS.iter().enumerate().filter(|(_, r)| has(r)) {
        let start = match row.value {
            ModelValue::Real { get, .. } => Start::Real(Some(get(fresh))),
            ModelValue::Output(_) => Start::Real(None),
            ModelValue::Flag { get, .. } => Start::Boolean(Some(get(fresh))),
            ModelValue::Status(_) => Start::Boolean(None),
            ModelValue::Text { start, .. } => Start::String(Some(start(kind))),
        };
        v.push(Variable {
            name: row.name.to_string(),
            vr: row.vr,
            causality: row.causality,
            variability: row.variability,
            initial: Initial::of(row.causality),
            start,
            unit: row.unit,
            description: row.description.to_string(),
            min: row.range.map(|(lo, _)| lo),
            max: row.range.map(|(_, hi)| hi),
            nominal: None,
            binding: Binding::Row(i),
            depends_on: row.depends_on.iter().filter(has_input).copied().collect(),
        });
    }
    for (i, s) in fresh.model_states().iter().enumerate() {
        v.push(Variable {
            name: format!("state.{}", s.name),
            vr: VR_STATES + i as u32,
            causality: Causality::Output,
            variability: Variability::Continuous,
            initial: Initial::Calculated,
            start: Start::Real(None),
            unit: s.unit,
            description: s.description.to_string(),
            min: None,
            max: None,
            nominal: None,
            binding: Binding::State(i),
            depends_on: Vec::new(),
        });
    }
    v.extend(telemetry_variables(Binding::Telemetry));
    v
}
