//! The walking engine's variable table, declared once as data: [`ENGINE_ROWS`] holds every row
//! the engine declares itself (name, causality, unit, description and how it is read and
//! written; see `row`), in groups that repeat a row per axis, leg or joint;
//! [`engine_variables`] expands it with the rows generated from other tables ([`PARAMS`],
//! [`CONFIG_REALS`], the telemetry parameters).
//!
//! The modelDescription.xml and the unit's value-reference dispatch ([`super::EngineUnit`]) read
//! these rows, so a variable's facts are written here and nowhere else. Start values are not
//! written at all: a row's start is what its getter reads from a fresh unit.

use super::row::{At, Each, EngineRow, EngineValue, Group, JOINTS};
use super::EngineUnit;
use crate::engine::config::{EngineConfig, PlantKind};
use crate::engine::recovery::RecoverySet;
use crate::models::ModelKind;
use crate::params::PARAMS;
use crate::unit::telemetry::{telemetry_variables, TelemetryField};
use crate::unit::{Causality, Initial, RowBinding, Start, Variability, Variable};

/// An engine setting with a Real value.
#[derive(Debug, Clone, Copy)]
pub struct ConfigReal {
    /// Variable name.
    pub name: &'static str,
    /// Unit symbol.
    pub si_unit: &'static str,
    /// Meaning.
    pub description: &'static str,
    get: fn(&EngineConfig) -> f64,
    set: fn(&mut EngineConfig, f64),
}

impl ConfigReal {
    /// Reads the setting.
    pub fn get(&self, c: &EngineConfig) -> f64 {
        (self.get)(c)
    }

    /// Writes the setting.
    pub fn set(&self, c: &mut EngineConfig, value: f64) {
        (self.set)(c, value)
    }
}

macro_rules! config_reals {
    ($( $field:ident : $name:literal, $unit:literal, $desc:literal; )*) => {
        /// The engine's Real settings, in value-reference order (from 50).
        pub const CONFIG_REALS: &[ConfigReal] = &[
            $( ConfigReal { name: $name, si_unit: $unit, description: $desc, get: |c| c.$field, set: |c, v| c.$field = v }, )*
        ];
    };
}

config_reals! {
    t_ss: "walk.t_ss", "s", "default single-support duration T_ss";
    t_ds: "walk.t_ds", "s", "default double-support duration T_ds";
    t_init: "walk.t_init", "s", "Initialize duration (COM onto the first support foot)";
    step_height: "walk.step_height", "m", "peak swing-foot height";
    foot_separation: "walk.foot_separation", "m", "nominal lateral distance between the ankles";
    hip_offset: "walk.hip_offset", "m", "lateral offset of each hip joint from the pelvis centre";
    max_step_x: "limits.max_step_x", "m", "largest commanded |L_sx|";
    max_step_y: "limits.max_step_y", "m", "largest commanded |L_sy|";
    min_foot_distance: "limits.min_foot_distance", "m", "smallest lateral distance between consecutive footholds";
    max_foot_distance: "limits.max_foot_distance", "m", "largest lateral distance between consecutive footholds";
    max_recovery_x: "limits.max_recovery_x", "m", "largest forward/backward reach of a recovery step";
    t_ss_min: "limits.t_ss_min", "s", "shortest single support";
    t_ss_max: "limits.t_ss_max", "s", "longest single support";
    t_ds_min: "limits.t_ds_min", "s", "shortest double support";
    t_ds_max: "limits.t_ds_max", "s", "longest double support";
    preview_dt: "preview.dt", "s", "preview-control step (a multiple of sim.dt)";
    preview_horizon: "preview.horizon", "s", "preview horizon (>= 1 s)";
    preview_qe: "preview.q_e", "", "preview weight on the ZMP error";
    preview_r: "preview.r", "", "preview weight on the jerk increment";
    step_threshold: "recovery.step_threshold", "m", "predicted touch-down capture-point error that triggers a recovery step";
    min_retarget_time: "recovery.min_retarget_time", "s", "no re-aiming with less single support left";
    fall_distance: "recovery.fall_distance", "m", "fallen when the COM is this far outside the support polygon";
    accel_noise: "estimator.accel_noise", "m/s2", "IMU acceleration noise (standard deviation)";
    encoder_noise: "estimator.encoder_noise", "rad", "joint-encoder noise (standard deviation)";
    knee_max: "ik.knee_max", "rad", "largest knee flexion";
    roll_max: "ik.roll_max", "rad", "largest |hip roll|";
}

/// First value reference of [`CONFIG_REALS`].
const VR_CONFIG: u32 = 50;
/// First value reference of the external plant's state inputs ([`PLANT_INPUTS`]).
const VR_PLANT: u32 = 130;

/// The external plant's state, set with `engine.plant = external`.
const PLANT_INPUTS: &[EngineRow] = {
    use Variability::Continuous;
    &[
        EngineRow::input(
            "plant.x",
            Continuous,
            "m",
            "external plant COM x, world frame",
            |u| u.inputs.plant.pos[0],
            |u, v| u.inputs.plant.pos[0] = v,
        ),
        EngineRow::input(
            "plant.y",
            Continuous,
            "m",
            "external plant COM y, world frame",
            |u| u.inputs.plant.pos[1],
            |u, v| u.inputs.plant.pos[1] = v,
        ),
        EngineRow::input(
            "plant.xd",
            Continuous,
            "m/s",
            "external plant COM x velocity",
            |u| u.inputs.plant.vel[0],
            |u, v| u.inputs.plant.vel[0] = v,
        ),
        EngineRow::input(
            "plant.yd",
            Continuous,
            "m/s",
            "external plant COM y velocity",
            |u| u.inputs.plant.vel[1],
            |u, v| u.inputs.plant.vel[1] = v,
        ),
        EngineRow::input(
            "plant.z",
            Continuous,
            "m",
            "external plant COM height",
            |u| u.inputs.plant.z,
            |u, v| u.inputs.plant.z = v,
        ),
        EngineRow::input(
            "plant.zd",
            Continuous,
            "m/s",
            "external plant COM vertical velocity",
            |u| u.inputs.plant.zd,
            |u, v| u.inputs.plant.zd = v,
        ),
        EngineRow::input(
            "plant.theta_x",
            Continuous,
            "rad",
            "external plant flywheel angle (torso pitch)",
            |u| u.inputs.plant.flywheel[0],
            |u, v| u.inputs.plant.flywheel[0] = v,
        ),
        EngineRow::input(
            "plant.theta_y",
            Continuous,
            "rad",
            "external plant flywheel angle (hip roll)",
            |u| u.inputs.plant.flywheel[1],
            |u, v| u.inputs.plant.flywheel[1] = v,
        ),
        EngineRow::input(
            "plant.theta_d_x",
            Continuous,
            "rad/s",
            "external plant flywheel rate (torso pitch)",
            |u| u.inputs.plant.flywheel_rate[0],
            |u, v| u.inputs.plant.flywheel_rate[0] = v,
        ),
        EngineRow::input(
            "plant.theta_d_y",
            Continuous,
            "rad/s",
            "external plant flywheel rate (hip roll)",
            |u| u.inputs.plant.flywheel_rate[1],
            |u, v| u.inputs.plant.flywheel_rate[1] = v,
        ),
    ]
};

/// The engine's own parameters (Integer 0, String 0.., Boolean 0..).
const SETTINGS: [&[EngineRow]; 3] = [
    &[EngineRow {
        range: Some((0.0, i32::MAX as f64)),
        ..EngineRow::parameter(
            "estimator.seed",
            "seed of the sensor noise",
            EngineValue::Integer {
                get: |u| count(u.config.noise_seed),
                set: |u, v| {
                    u.config.noise_seed = u64::try_from(v).map_err(|_| "a non-negative integer")?;
                    Ok(())
                },
            },
        )
    }],
    &[
        EngineRow::parameter(
            "engine.model",
            "robot model of the controller and of the simulated plant: {models}",
            EngineValue::Text {
                get: |u| u.config.model.name(),
                set: |u, text| {
                    u.config.model = text
                        .parse::<ModelKind>()
                        .map_err(|_| ModelKind::name_list(", ", " or "))?;
                    Ok(())
                },
            },
        ),
        EngineRow::parameter(
            "engine.recovery",
            "recovery strategies: ankle, hip, step or a + combination, or none",
            EngineValue::Text {
                get: |u| u.config.recovery.name(),
                set: |u, text| {
                    u.config.recovery =
                        RecoverySet::parse(text).ok_or("none, or ankle, hip, step joined by +")?;
                    Ok(())
                },
            },
        ),
        EngineRow::parameter(
            "engine.plant",
            "internal: the engine simulates the model; external: plant.* in, cmd.* out",
            EngineValue::Text {
                get: |u| plant_mode_name(u.config.plant),
                set: |u, text| {
                    u.config.plant = parse_plant_mode(text).ok_or("internal or external")?;
                    Ok(())
                },
            },
        ),
    ],
    &[
        EngineRow::parameter(
            "estimator.enabled",
            "the controller sees the estimated COM (simulated IMU + encoders) instead of the true one",
            EngineValue::Flag {
                get: |u| u.config.estimator,
                set: |u, v| u.config.estimator = v,
            },
        ),
        EngineRow::parameter(
            "stop_on_fall",
            "true: a fall ends the simulation (doStep returns fmi2Discard, terminated)",
            EngineValue::Flag {
                get: |u| u.stop_on_fall,
                set: |u, v| u.stop_on_fall = v,
            },
        ),
    ],
];

/// The walking command (discrete: a new command when one of them changes) and the push.
const COMMAND_INPUTS: &[EngineRow] = &[
    EngineRow::input(
        "command.vx",
        Variability::Discrete,
        "m/s",
        "commanded forward velocity (L_sx = vx (T_ss + T_ds))",
        |u| u.inputs.real[0],
        |u, v| u.inputs.real[0] = v,
    ),
    EngineRow::input(
        "command.vy",
        Variability::Discrete,
        "m/s",
        "commanded leftward velocity (L_sy = vy (T_ss + T_ds))",
        |u| u.inputs.real[1],
        |u, v| u.inputs.real[1] = v,
    ),
    EngineRow::input(
        "command.t_ss",
        Variability::Discrete,
        "s",
        "commanded single-support duration",
        |u| u.inputs.real[2],
        |u, v| u.inputs.real[2] = v,
    ),
    EngineRow::input(
        "command.t_ds",
        Variability::Discrete,
        "s",
        "commanded double-support duration",
        |u| u.inputs.real[3],
        |u, v| u.inputs.real[3] = v,
    ),
    EngineRow::input(
        "push.fx",
        Variability::Continuous,
        "N",
        "push force on the COM, x (forward)",
        |u| u.inputs.real[4],
        |u, v| u.inputs.real[4] = v,
    ),
    EngineRow::input(
        "push.fy",
        Variability::Continuous,
        "N",
        "push force on the COM, y (left)",
        |u| u.inputs.real[5],
        |u, v| u.inputs.real[5] = v,
    ),
];

/// `command.start` and `command.stop`, which act on a rising edge.
const EDGE_INPUTS: &[EngineRow] = &[
    EngineRow::new(
        "command.start",
        Causality::Input,
        Variability::Discrete,
        "start walking on a rising edge (true at initialisation counts as one: by default the engine starts walking)",
        EngineValue::Flag {
            get: |u| u.inputs.start,
            set: |u, v| u.inputs.start = v,
        },
    ),
    EngineRow::new(
        "command.stop",
        Causality::Input,
        Variability::Discrete,
        "stop walking (closing step, then Idle) on a rising edge",
        EngineValue::Flag {
            get: |u| u.inputs.stop,
            set: |u, v| u.inputs.stop = v,
        },
    ),
];

/// The references and true values of the COM, ZMP and capture point in the ground plane.
const PLANAR_OUTPUTS: &[EngineRow] = &[
    EngineRow::output(
        "com_ref.{axis}",
        "m",
        "reference COM {axis} (preview cart-table)",
        |n, at| n.outputs.controller.com_ref[at.i],
    ),
    EngineRow::output(
        "zmp_ref.{axis}",
        "m",
        "reference ZMP {axis} (Eq. 3)",
        |n, at| n.outputs.controller.zmp_ref[at.i],
    ),
    EngineRow::output(
        "zmp_preview.{axis}",
        "m",
        "preview cart-table ZMP {axis}",
        |n, at| n.outputs.controller.zmp_preview[at.i],
    ),
    EngineRow::output(
        "zmp.{axis}",
        "m",
        "actual ZMP {axis} (CoP applied)",
        |n, at| n.outputs.zmp[at.i],
    )
    .feedthrough(),
    EngineRow::output(
        "cp.{axis}",
        "m",
        "capture point {axis} of the true state",
        |n, at| n.outputs.cp[at.i],
    ),
    EngineRow::output(
        "cp_ref.{axis}",
        "m",
        "reference capture point {axis}",
        |n, at| n.outputs.controller.cp_ref[at.i],
    ),
];

/// What the engine asks an external plant to apply (`engine.plant = external`).
const PLANT_COMMAND: &[EngineRow] = &[
    EngineRow::output(
        "cmd.cop.{axis}",
        "m",
        "CoP to apply, {axis}, world frame",
        |n, at| n.command.cop[at.i],
    )
    .feedthrough(),
    EngineRow::output(
        "cmd.tau.{axis}",
        "N.m",
        "flywheel torque to apply about the {axis} axis model",
        |n, at| n.command.tau[at.i],
    )
    .feedthrough(),
    EngineRow::discrete(
        "cmd.anchor.{axis}",
        "plant pivot (stance ankle) {axis}",
        EngineValue::Output(|n, at| n.command.anchor[at.i]),
    )
    .si_unit("m"),
];

/// The counters and codes (Integer outputs).
const COUNTS: &[EngineRow] = &[
    EngineRow::discrete(
        "state.code",
        "state: 0 idle, 1 initialize, 2 single support, 3 double support",
        EngineValue::Count(|n| i32::from(n.outputs.controller.state.code())),
    ),
    EngineRow::discrete(
        "strategy.code",
        "strategy in use: 0 none, 1 ankle, 2 hip, 3 step",
        EngineValue::Count(|n| i32::from(n.outputs.controller.strategy.code())),
    ),
    EngineRow::discrete(
        "clamp.count",
        "commands or plans changed by a limit so far",
        EngineValue::Count(|n| count(n.outputs.clamps)),
    ),
    EngineRow::discrete(
        "strategy.events",
        "strategy changes so far",
        EngineValue::Count(|n| count(n.outputs.strategy_events)),
    ),
    EngineRow::discrete(
        "steps.done",
        "steps completed",
        EngineValue::Count(|n| count(n.outputs.steps_done)),
    ),
];

/// The state-machine state and strategy by name (String outputs).
const NAMES: &[EngineRow] = &[
    EngineRow::discrete(
        "state",
        "state-machine state name",
        EngineValue::Label(|n| n.outputs.controller.state.name()),
    ),
    EngineRow::discrete(
        "strategy",
        "strategy in use: none, ankle, hip, step",
        EngineValue::Label(|n| n.outputs.controller.strategy.name()),
    ),
];

/// The flags (Boolean outputs) that do not repeat per leg.
const FLAGS: &[EngineRow] = &[
    EngineRow::discrete(
        "fallen",
        "the robot has fallen (latched)",
        EngineValue::Status(|n, _| n.outputs.fallen),
    ),
    EngineRow::discrete(
        "swinging",
        "a foot is swinging",
        EngineValue::Status(|n, _| n.outputs.controller.swinging),
    ),
];

/// The rows the engine declares itself, in table order after the [`PARAMS`] (Real 0..) and
/// [`CONFIG_REALS`] (Real 50..) rows. Value references are scoped per type: Real inputs 100..,
/// plant inputs 130.., outputs 200..; Integer parameter 0, outputs 10..; Boolean parameters
/// 0.., inputs 10.., outputs 20..; String parameters 0.., outputs 10...
pub const ENGINE_ROWS: &[Group] = &[
    Group::one(0, SETTINGS[0]),
    Group::one(0, SETTINGS[1]),
    Group::one(0, SETTINGS[2]),
    Group::one(100, COMMAND_INPUTS),
    Group::one(VR_PLANT, PLANT_INPUTS),
    Group::one(10, EDGE_INPUTS),
    Group {
        vr: 200,
        each: Each::Axes(3),
        rows: &[EngineRow::output(
            "com.{axis}",
            "m",
            "true COM {axis}, world frame",
            |n, at| n.outputs.com[at.i],
        )],
    },
    Group {
        vr: 203,
        each: Each::Axes(3),
        rows: &[EngineRow::output(
            "com.v{axis}",
            "m/s",
            "true COM velocity {axis}",
            |n, at| n.outputs.com_vel[at.i],
        )],
    },
    Group {
        vr: 206,
        each: Each::Axes(2),
        rows: PLANAR_OUTPUTS,
    },
    Group {
        vr: 218,
        each: Each::LegAxes,
        rows: &[EngineRow::output(
            "foot.{leg}.{axis}",
            "m",
            "{leg} ankle {axis}, world frame",
            |n, at| n.outputs.controller.feet[at.leg][at.i],
        )],
    },
    Group {
        vr: 224,
        each: Each::Axes(3),
        rows: &[EngineRow::output(
            "swing.{axis}",
            "m",
            "swing ankle {axis} (last swing foot when not swinging)",
            |n, at| n.outputs.controller.swing[at.i],
        )],
    },
    Group {
        vr: 227,
        each: Each::Axes(2),
        rows: PLANT_COMMAND,
    },
    Group {
        vr: 233,
        each: Each::LegJoints,
        rows: &[EngineRow::output(
            "joint.{leg}.{joint}",
            "rad",
            "commanded {leg} {joint} angle",
            |n, at| (JOINTS[at.i].angle)(&n.outputs.controller.joints[at.leg]),
        )],
    },
    Group {
        vr: 243,
        each: Each::AheadAxes(2),
        rows: &[EngineRow::output(
            "plan.{k}.{axis}",
            "m",
            "the {k} planned foothold, {axis}, world frame (next: where the swing foot lands; past the plan's end the last one repeats)",
            |n, at| n.outputs.controller.planned[at.ahead][at.i],
        )],
    },
    Group::one(10, COUNTS),
    Group::one(10, NAMES),
    Group::one(20, FLAGS),
    Group {
        vr: 22,
        each: Each::Legs,
        rows: &[EngineRow::discrete(
            "ik.{leg}.reachable",
            "the {leg} foot target was reachable",
            // Reachable until the engine runs: there is no target yet.
            EngineValue::Status(|n, at| !n.running || n.outputs.controller.ik_reachable[at.leg]),
        )],
    },
];

/// What an engine variable is bound to: where its row was declared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EngineBinding {
    /// A row of the core [`PARAMS`].
    Param(usize),
    /// A row of [`CONFIG_REALS`].
    Config(usize),
    /// Row `row` of group `group` of [`ENGINE_ROWS`], instance `at`.
    Row {
        /// Index into [`ENGINE_ROWS`].
        group: usize,
        /// Index into the group's rows.
        row: usize,
        /// Which instance.
        at: At,
    },
    /// A `telemetry.*` parameter: its value is held by the FMU instance, not by the unit.
    Telemetry(TelemetryField),
}

impl EngineBinding {
    /// The declared row and instance behind this binding (`None` for a generated row).
    pub fn row(self) -> Option<(&'static EngineRow, At)> {
        match self {
            EngineBinding::Row { group, row, at } => Some((&ENGINE_ROWS[group].rows[row], at)),
            _ => None,
        }
    }
}

impl RowBinding for EngineBinding {
    fn telemetry(self) -> Option<TelemetryField> {
        match self {
            EngineBinding::Telemetry(f) => Some(f),
            _ => None,
        }
    }
}

/// One row of the engine's variable table.
pub type EngineVariable = Variable<EngineBinding>;

/// The engine unit's variable table.
pub fn engine_variables() -> Vec<EngineVariable> {
    variables_of(&EngineUnit::without_table())
}

/// The engine's variable table, start values read from `fresh`.
pub(super) fn variables_of(fresh: &EngineUnit) -> Vec<EngineVariable> {
    let generated = |name: &str, vr, unit, description: &str, start, binding| EngineVariable {
        name: name.to_string(),
        vr,
        causality: Causality::Parameter,
        variability: Variability::Fixed,
        initial: Initial::of(Causality::Parameter),
        start: Start::Real(Some(start)),
        si_unit: unit,
        description: description.to_string(),
        min: None,
        max: None,
        nominal: None,
        binding,
        depends_on: Vec::new(),
    };
    let mut v = Vec::new();
    for (i, spec) in PARAMS.iter().enumerate() {
        let mut row = generated(
            spec.name,
            i as u32,
            spec.si_unit,
            spec.description,
            spec.get(&fresh.params),
            EngineBinding::Param(i),
        );
        row.min = Some(spec.min);
        row.max = Some(spec.max);
        v.push(row);
    }
    for (i, spec) in CONFIG_REALS.iter().enumerate() {
        v.push(generated(
            spec.name,
            VR_CONFIG + i as u32,
            spec.si_unit,
            spec.description,
            spec.get(&fresh.config),
            EngineBinding::Config(i),
        ));
    }
    let plant_vrs: Vec<u32> = (VR_PLANT..).take(PLANT_INPUTS.len()).collect();
    let models = ModelKind::name_list(", ", ", ");
    for (g, group) in ENGINE_ROWS.iter().enumerate() {
        let mut vr = group.vr;
        for (at, words) in group.each.instances() {
            for (r, row) in group.rows.iter().enumerate() {
                let fill = |text: &str| {
                    let mut text = text.replace("{models}", &models);
                    for (placeholder, word) in &words {
                        text = text.replace(placeholder, word);
                    }
                    text
                };
                v.push(EngineVariable {
                    name: fill(row.name),
                    vr,
                    causality: row.causality,
                    variability: row.variability,
                    initial: Initial::of(row.causality),
                    start: row.value.start(fresh),
                    si_unit: row.si_unit,
                    description: fill(row.description),
                    min: row.range.map(|(lo, _)| lo),
                    max: row.range.map(|(_, hi)| hi),
                    nominal: None,
                    binding: EngineBinding::Row {
                        group: g,
                        row: r,
                        at,
                    },
                    depends_on: if row.feedthrough {
                        plant_vrs.clone()
                    } else {
                        Vec::new()
                    },
                });
                vr += 1;
            }
        }
    }
    v.extend(telemetry_variables(EngineBinding::Telemetry));
    v
}

/// A count as an `fmi2Integer`, saturated (a run would need 68 years of 1 ms steps to get there).
fn count(n: u64) -> i32 {
    i32::try_from(n).unwrap_or(i32::MAX)
}

/// The `engine.plant` text of a plant kind.
fn plant_mode_name(p: PlantKind) -> &'static str {
    match p {
        PlantKind::Internal => "internal",
        PlantKind::External => "external",
    }
}

/// Parses `engine.plant`.
fn parse_plant_mode(text: &str) -> Option<PlantKind> {
    match text.trim().to_ascii_lowercase().as_str() {
        "internal" => Some(PlantKind::Internal),
        "external" => Some(PlantKind::External),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_groups_number_the_real_outputs_without_gaps() {
        // The groups' first references are written by hand: each must follow the last one.
        let mut outputs: Vec<u32> = engine_variables()
            .iter()
            .filter(|v| {
                v.causality == Causality::Output && v.var_type() == crate::unit::VarType::Real
            })
            .map(|v| v.vr)
            .collect();
        let in_order = outputs.clone();
        outputs.sort_unstable();
        assert_eq!(outputs, in_order, "table order is value-reference order");
        let want: Vec<u32> = (200..).take(outputs.len()).collect();
        assert_eq!(outputs, want);
    }
}
