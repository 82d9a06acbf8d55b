//! The balance-model variable table, declared once as data: [`MODEL_ROWS`] holds every row a
//! model unit declares itself (name, value reference, causality, unit, description, which models
//! have it and how it is read and written), [`model_variables`] expands it for one model with the
//! rows generated from other tables ([`PARAMS`], the model's states, the telemetry parameters).
//!
//! The modelDescription.xml, the unit's value-reference dispatch ([`ModelUnit`]) and the
//! telemetry signals ([`crate::telemetry::signals`]) all read these rows, so a variable's facts
//! are written here and nowhere else. Start values are not written at all: a row's start is what
//! its getter reads from a fresh unit, so the table and [`ModelUnit::new`] cannot disagree.

use super::row::{with_flywheel, with_height, ModelRow, ModelValue};
use super::{default_strategy, parse_control, ModelUnit};
use crate::models::ModelKind;
use crate::params::PARAMS;
use crate::unit::telemetry::{telemetry_variables, TelemetryField};
use crate::unit::{Causality, Initial, Start, Variability, Variable};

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
    .si_unit("m")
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
    .si_unit("m/s")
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
            si_unit: spec.si_unit,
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
        v.push(Variable {
            name: row.name.to_string(),
            vr: row.vr,
            causality: row.causality,
            variability: row.variability,
            initial: Initial::of(row.causality),
            start: row.value.start(fresh),
            si_unit: row.si_unit,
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
            si_unit: s.si_unit,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_depend_on_declared_inputs_only() {
        for row in MODEL_ROWS {
            for vr in row.depends_on {
                assert!(
                    MODEL_ROWS
                        .iter()
                        .any(|r| r.causality == Causality::Input && r.vr == *vr),
                    "{}: {vr} is not an input",
                    row.name
                );
            }
        }
    }
}
