//! The walking engine's variable table and a unit that reads and writes a running engine by
//! value reference, in the style of [`crate::unit`] (FMI 2.0 vocabulary, no FMI calls).
//!
//! A row is a [`crate::unit::Variable`] with an [`EngineBinding`] ([`EngineVariable`]); the unit
//! implements [`crate::unit::Unit`], so the FMU, its description and its GUID treat it exactly as
//! a balance-model unit. Value references are scoped per type. Real: core parameters 0.., engine
//! settings 50.., command and push inputs 100.., external-plant inputs 130.., outputs 200...
//! Integer: parameter 0, outputs 10... Boolean: parameters 0.., inputs 10.., outputs 20...
//! String: parameters 0.., outputs 10...
//!
//! Commands: `command.start` / `command.stop` act on a rising edge; `command.vx`, `command.vy`
//! (m/s), `command.t_ss`, `command.t_ds` (s) form a walking command whenever one of them changes
//! (checked against the limits; clamps are logged and counted in `clamp.count`).
//! With `engine.plant = external` the `plant.*` inputs carry the plant state and the `cmd.*`
//! outputs (direct feedthrough) the CoP and torques to apply; with `internal` they are ignored.
//! Inputs reach the engine lazily: [`EngineUnit::refresh`] (before outputs are read) or the next
//! step sends whatever changed, so outputs read after setting inputs reflect them. The FMU
//! refreshes a copy for reads, so only the values an input has at the step count.
//! `stop_on_fall` ends the run at a fall as for the model units.

use std::sync::Arc;

mod snapshot;

use super::config::{EngineConfig, PlantKind};
use super::controller::Command;
use super::engine::{EngineOutputs, WalkingEngine};
use super::footsteps::Step;
use super::plant::PlantState;
use super::recovery::RecoverySet;
use crate::models::ModelKind;
use crate::params::{Params, PARAMS};
use crate::unit::telemetry::{telemetry_variables, TelemetryField};
use crate::unit::{
    check_settable, lookup, Causality, Initial, RowBinding, Start, StepEnd, StepReport, Unit,
    UnitError, UnitKind, VarType, Variability, Variable,
};

/// An engine setting with a Real value.
#[derive(Debug, Clone, Copy)]
pub struct ConfigReal {
    /// Variable name.
    pub name: &'static str,
    /// Unit symbol.
    pub unit: &'static str,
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
}

macro_rules! config_reals {
    ($( $field:ident : $name:literal, $unit:literal, $desc:literal; )*) => {
        /// The engine's Real settings, in value-reference order (from 50).
        pub const CONFIG_REALS: &[ConfigReal] = &[
            $( ConfigReal { name: $name, unit: $unit, description: $desc, get: |c| c.$field, set: |c, v| c.$field = v }, )*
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

/// Real inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RealInput {
    /// Commanded forward velocity, m/s.
    Vx,
    /// Commanded leftward velocity, m/s.
    Vy,
    /// Commanded single support, s.
    TSs,
    /// Commanded double support, s.
    TDs,
    /// Push force x, N.
    PushX,
    /// Push force y, N.
    PushY,
    /// External plant state field.
    Plant(PlantField),
}

/// Fields of the external plant state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantField {
    /// COM x, m.
    X,
    /// COM y, m.
    Y,
    /// COM xd, m/s.
    Xd,
    /// COM yd, m/s.
    Yd,
    /// COM z, m.
    Z,
    /// COM zd, m/s.
    Zd,
    /// Flywheel angle x (torso pitch), rad.
    ThetaX,
    /// Flywheel angle y (hip roll), rad.
    ThetaY,
    /// Flywheel rate x, rad/s.
    ThetaDx,
    /// Flywheel rate y, rad/s.
    ThetaDy,
}

/// Real outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RealOutput {
    /// True COM position, axis 0..3.
    Com(usize),
    /// True COM velocity, axis 0..3.
    ComVel(usize),
    /// Reference COM, axis 0..2.
    ComRef(usize),
    /// Eq. 3 reference ZMP, axis.
    ZmpRef(usize),
    /// Preview cart-table ZMP, axis.
    ZmpPreview(usize),
    /// Actual ZMP (CoP applied), axis.
    Zmp(usize),
    /// Capture point (true state), axis.
    Cp(usize),
    /// Reference capture point, axis.
    CpRef(usize),
    /// Foot ankle position: foot index, axis.
    Foot(usize, usize),
    /// Swing-foot position, axis.
    Swing(usize),
    /// Commanded CoP, axis.
    CmdCop(usize),
    /// Commanded flywheel torque, axis.
    CmdTau(usize),
    /// Plant anchor, axis.
    CmdAnchor(usize),
    /// Joint angle: leg index, joint index (hip roll, hip pitch, knee, ankle pitch, ankle roll).
    Joint(usize, usize),
}

/// Integer outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntOutput {
    /// State code.
    StateCode,
    /// Strategy code.
    StrategyCode,
    /// Clamp reports so far.
    ClampCount,
    /// Strategy changes so far.
    StrategyEvents,
    /// Steps completed.
    StepsDone,
}

/// What an engine variable is bound to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EngineBinding {
    /// A row of the core [`PARAMS`].
    Param(usize),
    /// A row of [`CONFIG_REALS`].
    Config(usize),
    /// `engine.model` (String parameter).
    Model,
    /// `engine.recovery` (String parameter).
    Recovery,
    /// `engine.plant` (String parameter).
    PlantMode,
    /// `estimator.enabled` (Boolean parameter).
    Estimator,
    /// `estimator.seed` (Integer parameter).
    Seed,
    /// `stop_on_fall` (Boolean parameter).
    StopOnFall,
    /// A Real input.
    In(RealInput),
    /// `command.start` (Boolean input, rising edge).
    Start,
    /// `command.stop` (Boolean input, rising edge).
    Stop,
    /// A Real output.
    Out(RealOutput),
    /// An Integer output.
    IntOut(IntOutput),
    /// `state` (String output).
    StateName,
    /// `strategy` (String output).
    StrategyName,
    /// `fallen` (Boolean output).
    Fallen,
    /// `swinging` (Boolean output).
    Swinging,
    /// IK reachability of a leg (Boolean output).
    Reachable(usize),
    /// A `telemetry.*` parameter: its value is held by the FMU instance, not by the unit.
    Telemetry(TelemetryField),
}

/// One row of the engine's variable table.
pub type EngineVariable = Variable<EngineBinding>;

const VR_CONFIG: u32 = 50;
const VR_INPUTS: u32 = 100;
const VR_PLANT: u32 = 130;
const VR_OUTPUTS: u32 = 200;

const PLANT_FIELDS: [(PlantField, &str, &str, &str); 10] = [
    (
        PlantField::X,
        "plant.x",
        "m",
        "external plant COM x, world frame",
    ),
    (
        PlantField::Y,
        "plant.y",
        "m",
        "external plant COM y, world frame",
    ),
    (
        PlantField::Xd,
        "plant.xd",
        "m/s",
        "external plant COM x velocity",
    ),
    (
        PlantField::Yd,
        "plant.yd",
        "m/s",
        "external plant COM y velocity",
    ),
    (PlantField::Z, "plant.z", "m", "external plant COM height"),
    (
        PlantField::Zd,
        "plant.zd",
        "m/s",
        "external plant COM vertical velocity",
    ),
    (
        PlantField::ThetaX,
        "plant.theta_x",
        "rad",
        "external plant flywheel angle (torso pitch)",
    ),
    (
        PlantField::ThetaY,
        "plant.theta_y",
        "rad",
        "external plant flywheel angle (hip roll)",
    ),
    (
        PlantField::ThetaDx,
        "plant.theta_d_x",
        "rad/s",
        "external plant flywheel rate (torso pitch)",
    ),
    (
        PlantField::ThetaDy,
        "plant.theta_d_y",
        "rad/s",
        "external plant flywheel rate (hip roll)",
    ),
];

const JOINTS: [&str; 5] = ["hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"];
const LEGS: [&str; 2] = ["left", "right"];
const AXES: [&str; 3] = ["x", "y", "z"];

#[allow(clippy::too_many_arguments)] // one row of the table, every column named at the call
fn row(
    name: String,
    vr: u32,
    causality: Causality,
    variability: Variability,
    start: Start,
    unit: &'static str,
    description: String,
    binding: EngineBinding,
) -> EngineVariable {
    let initial = match causality {
        Causality::Parameter => Initial::Exact,
        Causality::Input => Initial::Unset,
        Causality::Output => Initial::Calculated,
    };
    EngineVariable {
        name,
        vr,
        causality,
        variability,
        initial,
        start,
        unit,
        description,
        min: None,
        max: None,
        nominal: None,
        binding,
        depends_on: Vec::new(),
    }
}

/// The engine unit's variable table.
pub fn engine_variables() -> Vec<EngineVariable> {
    use Causality::{Input, Output, Parameter};
    use Variability::{Continuous, Discrete, Fixed};
    let p = Params::default();
    let c = EngineConfig::default();
    let mut v = Vec::new();
    for (i, spec) in PARAMS.iter().enumerate() {
        let mut r = row(
            spec.name.into(),
            i as u32,
            Parameter,
            Fixed,
            Start::Real(Some(spec.get(&p))),
            spec.unit,
            spec.description.into(),
            EngineBinding::Param(i),
        );
        r.min = Some(spec.min);
        r.max = Some(spec.max);
        v.push(r);
    }
    for (i, spec) in CONFIG_REALS.iter().enumerate() {
        v.push(row(
            spec.name.into(),
            VR_CONFIG + i as u32,
            Parameter,
            Fixed,
            Start::Real(Some(spec.get(&c))),
            spec.unit,
            spec.description.into(),
            EngineBinding::Config(i),
        ));
    }
    let mut seed = row(
        "estimator.seed".into(),
        0,
        Parameter,
        Fixed,
        Start::Integer(Some(i32::try_from(c.noise_seed).unwrap_or(i32::MAX))),
        "",
        "seed of the sensor noise".into(),
        EngineBinding::Seed,
    );
    seed.min = Some(0.0);
    seed.max = Some(f64::from(i32::MAX));
    v.push(seed);
    v.push(row(
        "engine.model".into(),
        0,
        Parameter,
        Fixed,
        Start::String(Some("lippfm")),
        "",
        format!(
            "robot model of the controller and of the simulated plant: {}",
            ModelKind::name_list(", ", ", ")
        ),
        EngineBinding::Model,
    ));
    v.push(row(
        "engine.recovery".into(),
        1,
        Parameter,
        Fixed,
        Start::String(Some("ankle+hip+step")),
        "",
        "recovery strategies: ankle, hip, step or a + combination, or none".into(),
        EngineBinding::Recovery,
    ));
    v.push(row(
        "engine.plant".into(),
        2,
        Parameter,
        Fixed,
        Start::String(Some("internal")),
        "",
        "internal: the engine simulates the model; external: plant.* in, cmd.* out".into(),
        EngineBinding::PlantMode,
    ));
    v.push(row(
        "estimator.enabled".into(),
        0,
        Parameter,
        Fixed,
        Start::Boolean(Some(true)),
        "",
        "the controller sees the estimated COM (simulated IMU + encoders) instead of the true one"
            .into(),
        EngineBinding::Estimator,
    ));
    v.push(row(
        "stop_on_fall".into(),
        1,
        Parameter,
        Fixed,
        Start::Boolean(Some(false)),
        "",
        "true: a fall ends the simulation (doStep returns fmi2Discard, terminated)".into(),
        EngineBinding::StopOnFall,
    ));
    let inputs: [(RealInput, &str, &str, f64, &str); 6] = [
        (
            RealInput::Vx,
            "command.vx",
            "m/s",
            DEFAULT_VX,
            "commanded forward velocity (L_sx = vx (T_ss + T_ds))",
        ),
        (
            RealInput::Vy,
            "command.vy",
            "m/s",
            0.0,
            "commanded leftward velocity (L_sy = vy (T_ss + T_ds))",
        ),
        (
            RealInput::TSs,
            "command.t_ss",
            "s",
            c.t_ss,
            "commanded single-support duration",
        ),
        (
            RealInput::TDs,
            "command.t_ds",
            "s",
            c.t_ds,
            "commanded double-support duration",
        ),
        (
            RealInput::PushX,
            "push.fx",
            "N",
            0.0,
            "push force on the COM, x (forward)",
        ),
        (
            RealInput::PushY,
            "push.fy",
            "N",
            0.0,
            "push force on the COM, y (left)",
        ),
    ];
    for (i, (b, name, unit, start, desc)) in inputs.into_iter().enumerate() {
        let variability = if i < 4 { Discrete } else { Continuous };
        v.push(row(
            name.into(),
            VR_INPUTS + i as u32,
            Input,
            variability,
            Start::Real(Some(start)),
            unit,
            desc.into(),
            EngineBinding::In(b),
        ));
    }
    let plant_vrs: Vec<u32> = (0..PLANT_FIELDS.len() as u32)
        .map(|i| VR_PLANT + i)
        .collect();
    for (i, (f, name, unit, desc)) in PLANT_FIELDS.into_iter().enumerate() {
        let start = if f == PlantField::Z { 0.45 } else { 0.0 };
        v.push(row(
            name.into(),
            VR_PLANT + i as u32,
            Input,
            Continuous,
            Start::Real(Some(start)),
            unit,
            desc.into(),
            EngineBinding::In(RealInput::Plant(f)),
        ));
    }
    v.push(row(
        "command.start".into(),
        10,
        Input,
        Discrete,
        Start::Boolean(Some(true)),
        "",
        "start walking on a rising edge (true at initialisation counts as one: by default the engine starts walking)".into(),
        EngineBinding::Start,
    ));
    v.push(row(
        "command.stop".into(),
        11,
        Input,
        Discrete,
        Start::Boolean(Some(false)),
        "",
        "stop walking (closing step, then Idle) on a rising edge".into(),
        EngineBinding::Stop,
    ));
    let mut outs: Vec<(RealOutput, String, &'static str, String, Variability, bool)> = Vec::new();
    for (a, axis) in AXES.iter().enumerate() {
        outs.push((
            RealOutput::Com(a),
            format!("com.{axis}"),
            "m",
            format!("true COM {axis}, world frame"),
            Continuous,
            false,
        ));
    }
    for (a, axis) in AXES.iter().enumerate() {
        outs.push((
            RealOutput::ComVel(a),
            format!("com.v{axis}"),
            "m/s",
            format!("true COM velocity {axis}"),
            Continuous,
            false,
        ));
    }
    for (a, axis) in AXES.iter().take(2).enumerate() {
        outs.push((
            RealOutput::ComRef(a),
            format!("com_ref.{axis}"),
            "m",
            format!("reference COM {axis} (preview cart-table)"),
            Continuous,
            false,
        ));
        outs.push((
            RealOutput::ZmpRef(a),
            format!("zmp_ref.{axis}"),
            "m",
            format!("reference ZMP {axis} (Eq. 3)"),
            Continuous,
            false,
        ));
        outs.push((
            RealOutput::ZmpPreview(a),
            format!("zmp_preview.{axis}"),
            "m",
            format!("preview cart-table ZMP {axis}"),
            Continuous,
            false,
        ));
        outs.push((
            RealOutput::Zmp(a),
            format!("zmp.{axis}"),
            "m",
            format!("actual ZMP {axis} (CoP applied)"),
            Continuous,
            true,
        ));
        outs.push((
            RealOutput::Cp(a),
            format!("cp.{axis}"),
            "m",
            format!("capture point {axis} of the true state"),
            Continuous,
            false,
        ));
        outs.push((
            RealOutput::CpRef(a),
            format!("cp_ref.{axis}"),
            "m",
            format!("reference capture point {axis}"),
            Continuous,
            false,
        ));
    }
    for (l, leg) in LEGS.iter().enumerate() {
        for (a, axis) in AXES.iter().enumerate() {
            outs.push((
                RealOutput::Foot(l, a),
                format!("foot.{leg}.{axis}"),
                "m",
                format!("{leg} ankle {axis}, world frame"),
                Continuous,
                false,
            ));
        }
    }
    for (a, axis) in AXES.iter().enumerate() {
        outs.push((
            RealOutput::Swing(a),
            format!("swing.{axis}"),
            "m",
            format!("swing ankle {axis} (last swing foot when not swinging)"),
            Continuous,
            false,
        ));
    }
    for (a, axis) in AXES.iter().take(2).enumerate() {
        outs.push((
            RealOutput::CmdCop(a),
            format!("cmd.cop.{axis}"),
            "m",
            format!("CoP to apply, {axis}, world frame"),
            Continuous,
            true,
        ));
        outs.push((
            RealOutput::CmdTau(a),
            format!("cmd.tau.{axis}"),
            "N.m",
            format!("flywheel torque to apply about the {axis} axis model"),
            Continuous,
            true,
        ));
        outs.push((
            RealOutput::CmdAnchor(a),
            format!("cmd.anchor.{axis}"),
            "m",
            format!("plant pivot (stance ankle) {axis}"),
            Discrete,
            false,
        ));
    }
    for (l, leg) in LEGS.iter().enumerate() {
        for (j, joint) in JOINTS.iter().enumerate() {
            outs.push((
                RealOutput::Joint(l, j),
                format!("joint.{leg}.{joint}"),
                "rad",
                format!("commanded {leg} {joint} angle"),
                Continuous,
                false,
            ));
        }
    }
    for (i, (b, name, unit, desc, variability, through)) in outs.into_iter().enumerate() {
        let mut r = row(
            name,
            VR_OUTPUTS + i as u32,
            Output,
            variability,
            Start::Real(None),
            unit,
            desc,
            EngineBinding::Out(b),
        );
        if through {
            r.depends_on = plant_vrs.clone();
        }
        v.push(r);
    }
    let counts = [
        (
            IntOutput::StateCode,
            "state.code",
            "state: 0 idle, 1 initialize, 2 single support, 3 double support",
        ),
        (
            IntOutput::StrategyCode,
            "strategy.code",
            "strategy in use: 0 none, 1 ankle, 2 hip, 3 step",
        ),
        (
            IntOutput::ClampCount,
            "clamp.count",
            "commands or plans changed by a limit so far",
        ),
        (
            IntOutput::StrategyEvents,
            "strategy.events",
            "strategy changes so far",
        ),
        (IntOutput::StepsDone, "steps.done", "steps completed"),
    ];
    for (i, (b, name, desc)) in counts.into_iter().enumerate() {
        v.push(row(
            name.into(),
            10 + i as u32,
            Output,
            Discrete,
            Start::Integer(None),
            "",
            desc.into(),
            EngineBinding::IntOut(b),
        ));
    }
    v.push(row(
        "state".into(),
        10,
        Output,
        Discrete,
        Start::String(None),
        "",
        "state-machine state name".into(),
        EngineBinding::StateName,
    ));
    v.push(row(
        "strategy".into(),
        11,
        Output,
        Discrete,
        Start::String(None),
        "",
        "strategy in use: none, ankle, hip, step".into(),
        EngineBinding::StrategyName,
    ));
    v.push(row(
        "fallen".into(),
        20,
        Output,
        Discrete,
        Start::Boolean(None),
        "",
        "the robot has fallen (latched)".into(),
        EngineBinding::Fallen,
    ));
    v.push(row(
        "swinging".into(),
        21,
        Output,
        Discrete,
        Start::Boolean(None),
        "",
        "a foot is swinging".into(),
        EngineBinding::Swinging,
    ));
    v.push(row(
        "ik.left.reachable".into(),
        22,
        Output,
        Discrete,
        Start::Boolean(None),
        "",
        "the left foot target was reachable".into(),
        EngineBinding::Reachable(0),
    ));
    v.push(row(
        "ik.right.reachable".into(),
        23,
        Output,
        Discrete,
        Start::Boolean(None),
        "",
        "the right foot target was reachable".into(),
        EngineBinding::Reachable(1),
    ));
    v.extend(telemetry_variables(EngineBinding::Telemetry));
    v
}

/// Inputs as set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitInputs {
    /// `[vx, vy, t_ss, t_ds, fx, fy]`.
    pub real: [f64; 6],
    /// External plant state.
    pub plant: PlantState,
    /// `command.start`, `command.stop`.
    pub start: bool,
    /// See `start`.
    pub stop: bool,
}

/// The engine unit: configuration, inputs and, after initialisation, the engine.
#[derive(Debug, Clone, PartialEq)]
pub struct EngineUnit {
    /// Core parameters.
    pub params: Params,
    /// Engine configuration.
    pub config: EngineConfig,
    /// Whether a fall ends the run.
    pub stop_on_fall: bool,
    /// Inputs as set.
    pub inputs: UnitInputs,
    /// Inputs changed since they were last sent to the engine.
    pub inputs_dirty: bool,
    /// Walking-command inputs last sent to the engine.
    pub sent: [f64; 4],
    /// Edge detectors of `command.start` / `command.stop`.
    pub last_edges: [bool; 2],
    /// The engine, once initialised.
    pub engine: Option<WalkingEngine>,
    variables: Arc<[EngineVariable]>,
}

impl Default for EngineUnit {
    fn default() -> Self {
        Self::new()
    }
}

fn plant_get(s: &PlantState, f: PlantField) -> f64 {
    match f {
        PlantField::X => s.pos[0],
        PlantField::Y => s.pos[1],
        PlantField::Xd => s.vel[0],
        PlantField::Yd => s.vel[1],
        PlantField::Z => s.z,
        PlantField::Zd => s.zd,
        PlantField::ThetaX => s.flywheel[0],
        PlantField::ThetaY => s.flywheel[1],
        PlantField::ThetaDx => s.flywheel_rate[0],
        PlantField::ThetaDy => s.flywheel_rate[1],
    }
}

fn plant_set(s: &mut PlantState, f: PlantField, v: f64) {
    match f {
        PlantField::X => s.pos[0] = v,
        PlantField::Y => s.pos[1] = v,
        PlantField::Xd => s.vel[0] = v,
        PlantField::Yd => s.vel[1] = v,
        PlantField::Z => s.z = v,
        PlantField::Zd => s.zd = v,
        PlantField::ThetaX => s.flywheel[0] = v,
        PlantField::ThetaY => s.flywheel[1] = v,
        PlantField::ThetaDx => s.flywheel_rate[0] = v,
        PlantField::ThetaDy => s.flywheel_rate[1] = v,
    }
}

fn real_input_index(b: RealInput) -> Option<usize> {
    Some(match b {
        RealInput::Vx => 0,
        RealInput::Vy => 1,
        RealInput::TSs => 2,
        RealInput::TDs => 3,
        RealInput::PushX => 4,
        RealInput::PushY => 5,
        RealInput::Plant(_) => return None,
    })
}

/// Start value of `command.vx`, m/s: with `command.start` true by default, the default
/// experiment of WalkingEngine.fmu walks forward instead of standing still.
pub const DEFAULT_VX: f64 = 0.1;

/// A count as an `fmi2Integer`, saturated (a run would need 68 years of 1 ms steps to get there).
fn count(n: u64) -> i32 {
    i32::try_from(n).unwrap_or(i32::MAX)
}

impl EngineUnit {
    /// A unit with every start value of its table.
    pub fn new() -> Self {
        let config = EngineConfig::default();
        let plant = PlantState {
            z: 0.45,
            ..PlantState::default()
        };
        let real = [DEFAULT_VX, 0.0, config.t_ss, config.t_ds, 0.0, 0.0];
        Self {
            params: Params::default(),
            config,
            stop_on_fall: false,
            inputs: UnitInputs {
                real,
                plant,
                start: true,
                stop: false,
            },
            inputs_dirty: false,
            sent: [DEFAULT_VX, 0.0, config.t_ss, config.t_ds],
            last_edges: [false; 2],
            engine: None,
            variables: engine_variables().into(),
        }
    }

    /// The variable table.
    pub fn variables(&self) -> &[EngineVariable] {
        &self.variables
    }

    fn find(&self, t: VarType, vr: u32) -> Result<&EngineVariable, UnitError> {
        lookup(&self.variables, t, vr)
    }

    /// Builds the engine from the configuration and inputs at time `t0`.
    ///
    /// Everything the run remembers between calls starts here as in a fresh unit, so the
    /// result depends only on the values set, however often the unit was built before: the
    /// edge detectors are cleared (a `command.start` held true is the rising edge that starts
    /// the walk, as documented), the walking command counts as never sent.
    pub fn initialize(&mut self, t0: f64) -> Result<(), UnitError> {
        let mut engine = WalkingEngine::new(self.config, self.params, t0)?;
        if self.config.plant == PlantKind::External {
            engine.set_plant_state(self.inputs.plant)?;
        }
        self.engine = Some(engine);
        self.sent = [f64::NAN; 4];
        self.last_edges = [false; 2];
        self.apply_inputs()?;
        Ok(())
    }

    /// Sends changed inputs to the engine: walking command, edges, push, plant state.
    fn apply_inputs(&mut self) -> Result<(), UnitError> {
        let Some(engine) = self.engine.as_mut() else {
            return Ok(());
        };
        self.inputs_dirty = false;
        let r = self.inputs.real;
        let walk = [r[0], r[1], r[2], r[3]];
        if walk
            .iter()
            .zip(&self.sent)
            .any(|(a, b)| a.to_bits() != b.to_bits())
        {
            let period = r[2] + r[3];
            engine.command(Command::Walk(Step {
                l_sx: r[0] * period,
                l_sy: r[1] * period,
                t_ss: r[2],
                t_ds: r[3],
            }));
            self.sent = walk;
        }
        for (i, (now, cmd)) in [
            (self.inputs.start, Command::Start),
            (self.inputs.stop, Command::Stop),
        ]
        .into_iter()
        .enumerate()
        {
            if now && !self.last_edges[i] {
                engine.command(cmd);
            }
            self.last_edges[i] = now;
        }
        engine.set_push(r[4], r[5])?;
        if self.config.plant == PlantKind::External {
            engine.set_plant_state(self.inputs.plant)?;
        }
        Ok(())
    }

    /// Sends inputs set since the last step to the engine now, so outputs reflect them (the
    /// external plant's state feeds through to the `cmd.*` outputs at the same instant).
    pub fn refresh(&mut self) -> Result<(), UnitError> {
        if self.inputs_dirty {
            self.apply_inputs()?;
        }
        Ok(())
    }

    /// Advances the engine by `h` s (after sending changed inputs). With `stop_on_fall` a fall
    /// ends the step at the engine step where it was detected (a fallen engine freezes, so its
    /// outputs there are those of the fall) and the report says so.
    pub fn do_step(&mut self, h: f64) -> Result<StepReport, UnitError> {
        self.refresh()?;
        let stop_on_fall = self.stop_on_fall;
        let Some(e) = self.engine.as_mut() else {
            return Err(UnitError::NotInitialized);
        };
        let start = e.time();
        if e.outputs().fallen {
            if stop_on_fall {
                return Ok(StepReport {
                    end: StepEnd::Ended {
                        elapsed: 0.0,
                        fall_time: start,
                        reason: "fallen",
                        earlier: true,
                    },
                    fell: None,
                    recovered: None,
                });
            }
            e.advance(h);
            return Ok(StepReport::COMPLETED);
        }
        if !stop_on_fall {
            e.advance(h);
            let fell = e.outputs().fallen.then_some((e.time(), FALL_REASON));
            return Ok(StepReport {
                fell,
                ..StepReport::COMPLETED
            });
        }
        // Engine step by engine step, so the fall instant is known: `advance(dt)` is exactly one
        // iteration of `advance(h)`'s loop.
        let dt = e.controller.params.dt;
        let (whole, rest) = crate::integrate::split_interval(h, dt);
        for _ in 0..whole {
            e.advance(dt);
            if e.outputs().fallen {
                return Ok(Self::ended(e.time() - start, e.time()));
            }
        }
        if rest > 0.0 {
            e.advance(rest);
            if e.outputs().fallen {
                return Ok(Self::ended(e.time() - start, e.time()));
            }
        }
        Ok(StepReport::COMPLETED)
    }

    fn ended(elapsed: f64, at: f64) -> StepReport {
        StepReport {
            end: StepEnd::Ended {
                elapsed,
                fall_time: at,
                reason: FALL_REASON,
                earlier: false,
            },
            fell: Some((at, FALL_REASON)),
            recovered: None,
        }
    }

    /// Reads a Real variable (0 for outputs before initialisation).
    pub fn get_real(&self, vr: u32) -> Result<f64, UnitError> {
        let var = self.find(VarType::Real, vr)?;
        let o = self.engine.as_ref().map(|e| e.outputs());
        let cmd = self
            .engine
            .as_ref()
            .map(|e| e.plant_command())
            .unwrap_or_default();
        let blank = EngineOutputs::default();
        let o = o.unwrap_or(&blank);
        let c = &o.controller;
        Ok(match var.binding {
            EngineBinding::Param(i) => PARAMS[i].get(&self.params),
            EngineBinding::Config(i) => CONFIG_REALS[i].get(&self.config),
            EngineBinding::In(RealInput::Plant(f)) => plant_get(&self.inputs.plant, f),
            EngineBinding::In(b) => real_input_index(b).map_or(0.0, |i| self.inputs.real[i]),
            EngineBinding::Out(out) => match out {
                RealOutput::Com(a) => o.com[a],
                RealOutput::ComVel(a) => o.com_vel[a],
                RealOutput::ComRef(a) => c.com_ref[a],
                RealOutput::ZmpRef(a) => c.zmp_ref[a],
                RealOutput::ZmpPreview(a) => c.zmp_preview[a],
                RealOutput::Zmp(a) => o.zmp[a],
                RealOutput::Cp(a) => o.cp[a],
                RealOutput::CpRef(a) => c.cp_ref[a],
                RealOutput::Foot(l, a) => c.feet[l][a],
                RealOutput::Swing(a) => c.swing[a],
                RealOutput::CmdCop(a) => cmd.cop[a],
                RealOutput::CmdTau(a) => cmd.tau[a],
                RealOutput::CmdAnchor(a) => cmd.anchor[a],
                RealOutput::Joint(l, j) => {
                    let q = &c.joints[l];
                    [q.hip_roll, q.hip_pitch, q.knee, q.ankle_pitch, q.ankle_roll][j]
                }
            },
            _ => 0.0,
        })
    }

    /// Reads several Real variables into `out` (same length as `vrs`).
    pub fn get_reals(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), UnitError> {
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = self.get_real(*vr)?;
        }
        Ok(())
    }

    /// Reads an Integer variable (0 for outputs before initialisation).
    pub fn get_integer(&self, vr: u32) -> Result<i32, UnitError> {
        let var = self.find(VarType::Integer, vr)?;
        let blank = EngineOutputs::default();
        let o = self.engine.as_ref().map_or(&blank, |e| e.outputs());
        Ok(match var.binding {
            EngineBinding::Seed => count(self.config.noise_seed),
            EngineBinding::IntOut(out) => match out {
                IntOutput::StateCode => i32::from(o.controller.state.code()),
                IntOutput::StrategyCode => i32::from(o.controller.strategy.code()),
                IntOutput::ClampCount => count(o.clamps),
                IntOutput::StrategyEvents => count(o.strategy_events),
                IntOutput::StepsDone => count(o.steps_done),
            },
            _ => 0,
        })
    }

    fn mark_input(&mut self, causality: Causality) {
        if causality == Causality::Input {
            self.inputs_dirty = true;
        }
    }

    /// Writes a Real variable; `initialized` says whether initialisation has ended.
    pub fn set_real(&mut self, vr: u32, value: f64, initialized: bool) -> Result<(), UnitError> {
        let var = self.find(VarType::Real, vr)?;
        check_settable(var, initialized)?;
        if !value.is_finite() {
            tracing::warn!("{} = {value} rejected (not finite)", var.name);
            return Err(UnitError::BadValue {
                name: var.name.clone(),
                value: value.to_string(),
                allowed: "a finite number".into(),
            });
        }
        let (binding, causality) = (var.binding, var.causality);
        match binding {
            EngineBinding::Param(i) => self.params.set(PARAMS[i].name, value)?,
            EngineBinding::Config(i) => (CONFIG_REALS[i].set)(&mut self.config, value),
            EngineBinding::In(RealInput::Plant(f)) => plant_set(&mut self.inputs.plant, f, value),
            EngineBinding::In(b) => {
                if let Some(i) = real_input_index(b) {
                    self.inputs.real[i] = value;
                }
            }
            _ => return Err(UnitError::UnknownVr { kind: "Real", vr }),
        }
        self.mark_input(causality);
        Ok(())
    }

    /// Writes an Integer variable.
    pub fn set_integer(&mut self, vr: u32, value: i32, initialized: bool) -> Result<(), UnitError> {
        let var = self.find(VarType::Integer, vr)?;
        check_settable(var, initialized)?;
        match var.binding {
            EngineBinding::Seed => {
                let seed = u64::try_from(value).map_err(|_| UnitError::BadValue {
                    name: var.name.clone(),
                    value: value.to_string(),
                    allowed: "a non-negative integer".into(),
                })?;
                self.config.noise_seed = seed;
            }
            _ => {
                return Err(UnitError::UnknownVr {
                    kind: "Integer",
                    vr,
                })
            }
        }
        Ok(())
    }

    /// Reads a Boolean variable.
    pub fn get_boolean(&self, vr: u32) -> Result<bool, UnitError> {
        let var = self.find(VarType::Boolean, vr)?;
        let blank = EngineOutputs::default();
        let o = self.engine.as_ref().map_or(&blank, |e| e.outputs());
        Ok(match var.binding {
            EngineBinding::Estimator => self.config.estimator,
            EngineBinding::StopOnFall => self.stop_on_fall,
            EngineBinding::Start => self.inputs.start,
            EngineBinding::Stop => self.inputs.stop,
            EngineBinding::Fallen => o.fallen,
            EngineBinding::Swinging => o.controller.swinging,
            EngineBinding::Reachable(l) => self.engine.is_none() || o.controller.ik_reachable[l],
            _ => false,
        })
    }

    /// Writes a Boolean variable.
    pub fn set_boolean(
        &mut self,
        vr: u32,
        value: bool,
        initialized: bool,
    ) -> Result<(), UnitError> {
        let var = self.find(VarType::Boolean, vr)?;
        check_settable(var, initialized)?;
        let causality = var.causality;
        match var.binding {
            EngineBinding::Estimator => self.config.estimator = value,
            EngineBinding::StopOnFall => self.stop_on_fall = value,
            EngineBinding::Start => self.inputs.start = value,
            EngineBinding::Stop => self.inputs.stop = value,
            _ => {
                return Err(UnitError::UnknownVr {
                    kind: "Boolean",
                    vr,
                })
            }
        }
        self.mark_input(causality);
        Ok(())
    }

    /// Reads a String variable.
    pub fn get_string(&self, vr: u32) -> Result<&'static str, UnitError> {
        let var = self.find(VarType::String, vr)?;
        let blank = EngineOutputs::default();
        let o = self.engine.as_ref().map_or(&blank, |e| e.outputs());
        Ok(match var.binding {
            EngineBinding::Model => self.config.model.name(),
            EngineBinding::Recovery => self.config.recovery.name(),
            EngineBinding::PlantMode => plant_mode_name(self.config.plant),
            EngineBinding::StateName => o.controller.state.name(),
            EngineBinding::StrategyName => o.controller.strategy.name(),
            _ => return Err(UnitError::UnknownVr { kind: "String", vr }),
        })
    }

    /// Writes a String variable (checked here).
    pub fn set_string(&mut self, vr: u32, value: &str, initialized: bool) -> Result<(), UnitError> {
        let var = self.find(VarType::String, vr)?;
        check_settable(var, initialized)?;
        let bad = |allowed: &str| UnitError::BadValue {
            name: var.name.clone(),
            value: value.to_string(),
            allowed: allowed.to_string().into(),
        };
        match var.binding {
            EngineBinding::Model => {
                self.config.model = value
                    .parse::<ModelKind>()
                    .map_err(|_| bad(&ModelKind::name_list(", ", " or ")))?;
            }
            EngineBinding::Recovery => {
                self.config.recovery = RecoverySet::parse(value)
                    .ok_or_else(|| bad("none, or ankle, hip, step joined by +"))?;
            }
            EngineBinding::PlantMode => {
                self.config.plant =
                    parse_plant_mode(value).ok_or_else(|| bad("internal or external"))?;
            }
            _ => return Err(UnitError::UnknownVr { kind: "String", vr }),
        }
        Ok(())
    }

    /// Whether the robot has fallen.
    pub fn fallen(&self) -> bool {
        self.engine.as_ref().is_some_and(|e| e.outputs().fallen)
    }
}

/// What a fall of the engine is reported as (its reasons are logged by the engine itself).
const FALL_REASON: &str = "COM outside the support polygon or a limit exceeded";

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

impl Unit for EngineUnit {
    type Binding = EngineBinding;

    fn kind(&self) -> UnitKind {
        UnitKind::WalkingEngine
    }
    fn variables(&self) -> &[EngineVariable] {
        &self.variables
    }
    fn get_reals(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), UnitError> {
        EngineUnit::get_reals(self, vrs, out)
    }
    fn get_integer(&self, vr: u32) -> Result<i32, UnitError> {
        EngineUnit::get_integer(self, vr)
    }
    fn get_boolean(&self, vr: u32) -> Result<bool, UnitError> {
        EngineUnit::get_boolean(self, vr)
    }
    fn get_string(&self, vr: u32) -> Result<&str, UnitError> {
        EngineUnit::get_string(self, vr)
    }
    fn set_real(&mut self, vr: u32, value: f64, init: bool) -> Result<(), UnitError> {
        EngineUnit::set_real(self, vr, value, init)
    }
    fn set_integer(&mut self, vr: u32, value: i32, init: bool) -> Result<(), UnitError> {
        EngineUnit::set_integer(self, vr, value, init)
    }
    fn set_boolean(&mut self, vr: u32, value: bool, init: bool) -> Result<(), UnitError> {
        EngineUnit::set_boolean(self, vr, value, init)
    }
    fn set_string(&mut self, vr: u32, value: &str, init: bool) -> Result<(), UnitError> {
        EngineUnit::set_string(self, vr, value, init)
    }
    fn initialize(&mut self, t0: f64) -> Result<(), UnitError> {
        EngineUnit::initialize(self, t0)
    }
    fn is_initialized(&self) -> bool {
        self.engine.is_some()
    }
    fn refresh(&mut self) -> Result<(), UnitError> {
        EngineUnit::refresh(self)
    }
    fn has_pending_inputs(&self) -> bool {
        self.inputs_dirty
    }
    fn do_step(&mut self, h: f64) -> Result<StepReport, UnitError> {
        EngineUnit::do_step(self, h)
    }
    fn reset(&mut self) {
        let variables = Arc::clone(&self.variables);
        *self = Self {
            variables,
            ..Self::new()
        };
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
