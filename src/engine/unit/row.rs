//! The shape of an engine row ([`EngineRow`]): its columns, how its value is read and written
//! ([`EngineValue`]), what outputs are read from ([`Now`]), how rows repeat per axis, leg or
//! joint ([`Group`], [`Each`]) and the constructors the table in `variables` is written with.

use super::EngineUnit;
use crate::engine::controller::PLANNED_NAMES;
use crate::engine::engine::EngineOutputs;
use crate::engine::ik::LegJoints;
use crate::engine::plant::PlantCommand;
use crate::unit::{Causality, Start, Variability};

/// Which instance of a repeated row a variable is: its leg, its axis or joint, and the planned
/// foothold (0 where the row does not repeat over them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct At {
    /// Leg: 0 left, 1 right.
    pub leg: usize,
    /// Axis (0 x, 1 y, 2 z) or joint (an index into [`JOINTS`]).
    pub i: usize,
    /// Planned foothold: 0 the next one, up to [`PLANNED_FOOTHOLDS`](crate::engine::controller::PLANNED_FOOTHOLDS) - 1.
    pub ahead: usize,
}

/// What a group of rows repeats over; instances are numbered (value references, table order)
/// instance by instance, every row of the group in each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Each {
    /// Once.
    One,
    /// The first `n` axes of x, y, z (`{axis}` in names and descriptions).
    Axes(usize),
    /// Each leg (`{leg}`), then the three axes.
    LegAxes,
    /// Each leg, then each of [`JOINTS`] (`{joint}`).
    LegJoints,
    /// Each leg.
    Legs,
    /// Each planned foothold ahead (`{k}`: [`PLANNED_NAMES`]), then the first `n` axes.
    AheadAxes(usize),
}

/// The legs, as named in variable names.
const LEGS: [&str; 2] = ["left", "right"];
/// The axes, as named in variable names.
const AXES: [&str; 3] = ["x", "y", "z"];

/// A joint of a leg.
#[derive(Debug, Clone, Copy)]
pub struct Joint {
    /// Name in variable names (`{joint}`).
    pub name: &'static str,
    /// Where a leg's joint angles hold it.
    pub angle: fn(&LegJoints) -> f64,
}

/// The joints of a leg, in value-reference order.
pub const JOINTS: [Joint; 5] = [
    Joint {
        name: "hip_roll",
        angle: |q| q.hip_roll,
    },
    Joint {
        name: "hip_pitch",
        angle: |q| q.hip_pitch,
    },
    Joint {
        name: "knee",
        angle: |q| q.knee,
    },
    Joint {
        name: "ankle_pitch",
        angle: |q| q.ankle_pitch,
    },
    Joint {
        name: "ankle_roll",
        angle: |q| q.ankle_roll,
    },
];

impl Each {
    /// Every instance in order, with the words its placeholders stand for.
    pub(super) fn instances(self) -> Vec<(At, Vec<(&'static str, &'static str)>)> {
        let legs = 0..LEGS.len();
        match self {
            Each::One => vec![(At::default(), Vec::new())],
            Each::Axes(n) => (0..n)
                .map(|i| (At { i, ..At::default() }, vec![("{axis}", AXES[i])]))
                .collect(),
            Each::LegAxes => legs
                .flat_map(|leg| {
                    (0..AXES.len()).map(move |i| {
                        (
                            At { leg, i, ahead: 0 },
                            vec![("{leg}", LEGS[leg]), ("{axis}", AXES[i])],
                        )
                    })
                })
                .collect(),
            Each::LegJoints => legs
                .flat_map(|leg| {
                    JOINTS.iter().enumerate().map(move |(i, joint)| {
                        (
                            At { leg, i, ahead: 0 },
                            vec![("{leg}", LEGS[leg]), ("{joint}", joint.name)],
                        )
                    })
                })
                .collect(),
            Each::Legs => legs
                .map(|leg| {
                    (
                        At {
                            leg,
                            ..At::default()
                        },
                        vec![("{leg}", LEGS[leg])],
                    )
                })
                .collect(),
            Each::AheadAxes(n) => (0..PLANNED_NAMES.len())
                .flat_map(|ahead| {
                    (0..n).map(move |i| {
                        (
                            At { i, ahead, leg: 0 },
                            vec![("{k}", PLANNED_NAMES[ahead]), ("{axis}", AXES[i])],
                        )
                    })
                })
                .collect(),
        }
    }
}

/// What the engine's outputs are read from at one instant.
#[derive(Debug, Clone, Copy)]
pub struct Now<'a> {
    /// The engine's outputs (all zero before initialisation).
    pub outputs: &'a EngineOutputs,
    /// What the engine asks an external plant to apply.
    pub command: PlantCommand,
    /// Whether the engine has been built.
    pub running: bool,
}

/// How a row's value is read and written: its FMI type follows from the variant.
#[derive(Debug, Clone, Copy)]
pub enum EngineValue {
    /// A Real the unit holds (a parameter or an input), written once checked finite.
    Real {
        /// Reads the value.
        get: fn(&EngineUnit) -> f64,
        /// Writes a finite value.
        set: fn(&mut EngineUnit, f64),
    },
    /// A Real output of instance `At`.
    Output(fn(&Now, At) -> f64),
    /// An Integer the unit holds.
    Integer {
        /// Reads the value.
        get: fn(&EngineUnit) -> i32,
        /// Writes a value, or says what is allowed.
        set: fn(&mut EngineUnit, i32) -> Result<(), &'static str>,
    },
    /// An Integer output.
    Count(fn(&Now) -> i32),
    /// A Boolean the unit holds.
    Flag {
        /// Reads the value.
        get: fn(&EngineUnit) -> bool,
        /// Writes the value.
        set: fn(&mut EngineUnit, bool),
    },
    /// A Boolean output of instance `At`.
    Status(fn(&Now, At) -> bool),
    /// A String the unit holds.
    Text {
        /// Reads the value.
        get: fn(&EngineUnit) -> &'static str,
        /// Parses and writes a value, or says what is allowed.
        set: fn(&mut EngineUnit, &str) -> Result<(), String>,
    },
    /// A String output.
    Label(fn(&Now) -> &'static str),
}

impl EngineValue {
    /// The type and start value: what a held value reads in `fresh`, none for an output.
    pub(super) fn start(&self, fresh: &EngineUnit) -> Start {
        match *self {
            EngineValue::Real { get, .. } => Start::Real(Some(get(fresh))),
            EngineValue::Output(_) => Start::Real(None),
            EngineValue::Integer { get, .. } => Start::Integer(Some(get(fresh))),
            EngineValue::Count(_) => Start::Integer(None),
            EngineValue::Flag { get, .. } => Start::Boolean(Some(get(fresh))),
            EngineValue::Status(_) => Start::Boolean(None),
            EngineValue::Text { get, .. } => Start::String(Some(get(fresh))),
            EngineValue::Label(_) => Start::String(None),
        }
    }
}

/// One declared row of the engine's table.
#[derive(Debug, Clone, Copy)]
pub struct EngineRow {
    /// Structured name; `{axis}`, `{leg}`, `{joint}` stand for the instance of a repeated row.
    pub name: &'static str,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// Unit symbol (empty if none).
    pub si_unit: &'static str,
    /// Description, with the placeholders of `name` and `{models}` (the registered models).
    pub description: &'static str,
    /// Allowed range of an Integer parameter (declared as min and max).
    pub range: Option<(f64, f64)>,
    /// The output reads the external plant's state inputs at the same instant.
    pub feedthrough: bool,
    /// How the value is read and written.
    pub value: EngineValue,
}

impl EngineRow {
    /// A row of `causality` and `variability` without unit, range or feedthrough.
    pub(super) const fn new(
        name: &'static str,
        causality: Causality,
        variability: Variability,
        description: &'static str,
        value: EngineValue,
    ) -> Self {
        EngineRow {
            name,
            causality,
            variability,
            si_unit: "",
            description,
            range: None,
            feedthrough: false,
            value,
        }
    }

    /// A fixed parameter.
    pub(super) const fn parameter(
        name: &'static str,
        description: &'static str,
        value: EngineValue,
    ) -> Self {
        Self::new(
            name,
            Causality::Parameter,
            Variability::Fixed,
            description,
            value,
        )
    }

    /// A Real input.
    pub(super) const fn input(
        name: &'static str,
        variability: Variability,
        unit: &'static str,
        description: &'static str,
        get: fn(&EngineUnit) -> f64,
        set: fn(&mut EngineUnit, f64),
    ) -> Self {
        Self::new(
            name,
            Causality::Input,
            variability,
            description,
            EngineValue::Real { get, set },
        )
        .si_unit(unit)
    }

    /// A continuous Real output.
    pub(super) const fn output(
        name: &'static str,
        unit: &'static str,
        description: &'static str,
        get: fn(&Now, At) -> f64,
    ) -> Self {
        Self::new(
            name,
            Causality::Output,
            Variability::Continuous,
            description,
            EngineValue::Output(get),
        )
        .si_unit(unit)
    }

    /// A discrete output (Integer, Boolean or String).
    pub(super) const fn discrete(
        name: &'static str,
        description: &'static str,
        value: EngineValue,
    ) -> Self {
        Self::new(
            name,
            Causality::Output,
            Variability::Discrete,
            description,
            value,
        )
    }

    /// This row with a unit.
    pub(super) const fn si_unit(self, unit: &'static str) -> Self {
        EngineRow {
            si_unit: unit,
            ..self
        }
    }

    /// This output reading the plant inputs at the same instant (direct feedthrough).
    pub(super) const fn feedthrough(self) -> Self {
        EngineRow {
            feedthrough: true,
            ..self
        }
    }
}

/// Rows repeated over `each`, numbered from `vr`.
#[derive(Debug, Clone, Copy)]
pub struct Group {
    /// Value reference of the first instance of the first row.
    pub vr: u32,
    /// What the rows repeat over.
    pub each: Each,
    /// The rows.
    pub rows: &'static [EngineRow],
}

impl Group {
    /// Rows declared once each, numbered from `vr`.
    pub(super) const fn one(vr: u32, rows: &'static [EngineRow]) -> Self {
        Group {
            vr,
            each: Each::One,
            rows,
        }
    }
}
