//! The balance-model units: the variable table of each of the six models ([`model_variables`])
//! and [`ModelUnit`], which reads and writes a running [`Simulator`] through it.
//!
//! Frames: the model's own state is relative to its pivot, the stance ankle. The `input.anchor`
//! input places that pivot in a world frame (0 by default, so the world and ankle frames agree);
//! the COM, ZMP, capture point, CMP and CoP inputs and outputs are world-frame positions. Moving
//! the anchor re-expresses the state about the new pivot with the COM position and velocity
//! kept (exact for the linear models), which lets a walking engine move the stance foot.

use std::sync::Arc;

use super::telemetry::{telemetry_variables, TelemetryField};
use super::{
    check_settable, lookup, Causality, Initial, RowBinding, Start, StepEnd, StepReport, Unit,
    UnitError, UnitKind, VarType, Variability, Variable,
};
use crate::model::{BalanceModel, Input, State};
use crate::models::ModelKind;
use crate::params::{Params, PARAMS};
use crate::run::{Control, FallReason, InputError, Outcome, Simulator};
use crate::strategy::StrategySet;

/// What a variable is bound to in the unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Binding {
    /// A row of [`PARAMS`].
    Param(usize),
    /// Initial COM position.
    X0,
    /// Initial COM velocity.
    Xd0,
    /// The strategy string (`none`, `ankle`, `ankle+hip`, ..., or `external`).
    Strategy,
    /// Whether a fall ends the run.
    StopOnFall,
    /// An input field.
    In(InputField),
    /// An output signal.
    Out(OutputField),
    /// A model state (index into the state vector).
    State(usize),
    /// A `telemetry.*` parameter: its value is held by the FMU instance, not by the unit.
    Telemetry(TelemetryField),
}

/// The model inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputField {
    /// CoP in m.
    Cop,
    /// Flywheel torque in N m.
    TauW,
    /// Vertical COM acceleration in m/s^2.
    Zdd,
    /// Horizontal push force in N.
    Push,
    /// World position of the pivot (stance ankle) in m.
    Anchor,
}

/// The model outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputField {
    /// COM x.
    X,
    /// COM xdot.
    Xd,
    /// COM z.
    Z,
    /// COM zdot.
    Zd,
    /// ZMP.
    Zmp,
    /// Capture point.
    Cp,
    /// CMP.
    Cmp,
    /// Flywheel angle.
    ThetaW,
    /// Flywheel rate.
    ThetaWDot,
    /// Applied CoP.
    AppliedCop,
    /// Applied flywheel torque.
    AppliedTau,
    /// Applied vertical acceleration.
    AppliedZdd,
    /// At rest (recovery criterion holds now).
    Recovered,
    /// Fallen (latched).
    Fallen,
}

/// The default strategy of a model's unit: every actuator it has.
pub fn default_strategy(kind: ModelKind) -> StrategySet {
    let caps = kind.capabilities();
    StrategySet {
        ankle: true,
        hip: caps.flywheel,
        height: caps.height,
    }
}

/// The default initial COM velocity of a model's unit, m/s: a push its default strategy
/// recovers from within the default experiment's 5 s. With the ankle alone the capture point
/// `xd0/omega` must stay inside the 5 cm front half of the foot (0.15 m/s gives about 3.4 cm,
/// recovered in about 1.2 s); for the flywheel models 0.24 m/s puts it beyond the foot, a push
/// only the hip strategy recovers from (in about 3.5 s).
pub fn default_xd0(kind: ModelKind) -> f64 {
    if kind.capabilities().flywheel {
        0.24
    } else {
        0.15
    }
}

/// First value reference of the inputs (parameters take 0..PARAMS.len()+2).
const VR_INPUTS: u32 = 100;
/// First value reference of the outputs.
const VR_OUTPUTS: u32 = 200;
/// First value reference of the state outputs.
const VR_STATES: u32 = 300;

/// One output row of the table: name, field, unit, description, direct inputs, present.
type OutputRow = (
    &'static str,
    OutputField,
    &'static str,
    &'static str,
    Vec<u32>,
    bool,
);

/// The variable table of a balance-model unit. Value references: parameters 0.., initial
/// conditions after them, inputs 100.., outputs 200.., states 300..; Boolean and String
/// variables have their own (type-scoped) references starting at 0.
pub fn model_variables(kind: ModelKind) -> Vec<Variable> {
    let caps = kind.capabilities();
    let defaults = Params::default();
    let mut v = Vec::new();
    for (i, spec) in PARAMS.iter().enumerate() {
        v.push(Variable {
            name: spec.name.to_string(),
            vr: i as u32,
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            initial: Initial::Exact,
            start: Start::Real(Some(spec.get(&defaults))),
            unit: spec.unit,
            description: spec.description.to_string(),
            min: Some(spec.min),
            max: Some(spec.max),
            nominal: (spec.default > 0.0).then_some(spec.default),
            binding: Binding::Param(i),
            depends_on: Vec::new(),
        });
    }
    let n = PARAMS.len() as u32;
    let init = |name: &str, vr, start, unit, description: &str, binding| Variable {
        name: name.to_string(),
        vr,
        causality: Causality::Parameter,
        variability: Variability::Fixed,
        initial: Initial::Exact,
        start: Start::Real(Some(start)),
        unit,
        description: description.to_string(),
        min: Some(-0.5),
        max: Some(0.5),
        nominal: None,
        binding,
        depends_on: Vec::new(),
    };
    v.push(init(
        "init.x0",
        n,
        0.0,
        "m",
        "initial COM position, stance-ankle frame",
        Binding::X0,
    ));
    v.push(init(
        "init.xd0",
        n + 1,
        default_xd0(kind),
        "m/s",
        "initial COM velocity (a push already applied)",
        Binding::Xd0,
    ));
    v.push(Variable {
        name: "strategy".into(),
        vr: 0,
        causality: Causality::Parameter,
        variability: Variability::Fixed,
        initial: Initial::Exact,
        start: Start::String(Some(match default_strategy(kind) {
            s if s.hip && s.height => "ankle+hip+height",
            s if s.hip => "ankle+hip",
            _ => "ankle",
        })),
        unit: "",
        description: "built-in recovery controller: none, ankle, hip, height or a + combination the model supports; external: the inputs drive the model".into(),
        min: None,
        max: None,
        nominal: None,
        binding: Binding::Strategy,
        depends_on: Vec::new(),
    });
    v.push(Variable {
        name: "stop_on_fall".into(),
        vr: 0,
        causality: Causality::Parameter,
        variability: Variability::Fixed,
        initial: Initial::Exact,
        start: Start::Boolean(Some(false)),
        unit: "",
        description: "true: a fall ends the simulation (doStep returns fmi2Discard, terminated)"
            .into(),
        min: None,
        max: None,
        nominal: None,
        binding: Binding::StopOnFall,
        depends_on: Vec::new(),
    });
    let inputs: [(&str, InputField, &str, &str, bool); 5] = [
        (
            "input.cop",
            InputField::Cop,
            "m",
            "CoP, world frame (strategy external), saturated to the foot around input.anchor",
            true,
        ),
        (
            "input.tau_w",
            InputField::TauW,
            "N.m",
            "flywheel/hip torque (strategy external), saturated to +-tau_max",
            caps.flywheel,
        ),
        (
            "input.zdd",
            InputField::Zdd,
            "m/s2",
            "vertical COM acceleration (strategy external), saturated to +-zdd_max",
            caps.height,
        ),
        (
            "input.push",
            InputField::Push,
            "N",
            "external horizontal push on the COM, forward positive (every strategy)",
            true,
        ),
        (
            "input.anchor",
            InputField::Anchor,
            "m",
            "world position of the pivot (stance ankle); a change re-expresses the state about it, COM position and velocity kept",
            true,
        ),
    ];
    let mut input_vrs = Vec::new();
    for (i, (name, field, unit, description, used)) in inputs.into_iter().enumerate() {
        if !used {
            continue;
        }
        let vr = VR_INPUTS + i as u32;
        input_vrs.push((field, vr));
        v.push(Variable {
            name: name.into(),
            vr,
            causality: Causality::Input,
            variability: Variability::Continuous,
            initial: Initial::Unset,
            start: Start::Real(Some(0.0)),
            unit,
            description: description.into(),
            min: None,
            max: None,
            nominal: None,
            binding: Binding::In(field),
            depends_on: Vec::new(),
        });
    }
    let vr_of = |f: InputField| input_vrs.iter().find(|(g, _)| *g == f).map(|(_, vr)| *vr);
    // Direct feedthrough only in external mode; declared so masters can order their calls.
    let through = |fields: &[InputField]| {
        fields
            .iter()
            .filter_map(|f| vr_of(*f))
            .collect::<Vec<u32>>()
    };
    let cop_tau = through(&[
        InputField::Cop,
        InputField::TauW,
        InputField::Zdd,
        InputField::Anchor,
    ]);
    // The CoP is saturated to the foot around the anchor, so where it lands depends on both.
    let cop_anchor = through(&[InputField::Cop, InputField::Anchor]);
    let outputs: Vec<OutputRow> = vec![
        (
            "com.x",
            OutputField::X,
            "m",
            "horizontal position of the whole robot's COM, world frame",
            vec![],
            true,
        ),
        (
            "com.xd",
            OutputField::Xd,
            "m/s",
            "COM horizontal velocity",
            vec![],
            true,
        ),
        ("com.z", OutputField::Z, "m", "COM height", vec![], true),
        (
            "com.zd",
            OutputField::Zd,
            "m/s",
            "COM vertical velocity",
            vec![],
            true,
        ),
        (
            "zmp",
            OutputField::Zmp,
            "m",
            "ZMP (equal to the CoP applied), world frame",
            cop_anchor.clone(),
            true,
        ),
        (
            "cp",
            OutputField::Cp,
            "m",
            "capture point (DCM) x + xdot/omega, world frame",
            vec![],
            true,
        ),
        (
            "cmp",
            OutputField::Cmp,
            "m",
            "centroidal moment pivot p + tau_w/(m g), world frame",
            cop_tau.clone(),
            true,
        ),
        (
            "flywheel.theta",
            OutputField::ThetaW,
            "rad",
            "flywheel angle",
            vec![],
            caps.flywheel,
        ),
        (
            "flywheel.theta_d",
            OutputField::ThetaWDot,
            "rad/s",
            "flywheel rate",
            vec![],
            caps.flywheel,
        ),
        (
            "applied.cop",
            OutputField::AppliedCop,
            "m",
            "CoP applied (controller or saturated input), world frame",
            cop_anchor,
            true,
        ),
        (
            "applied.tau_w",
            OutputField::AppliedTau,
            "N.m",
            "flywheel torque applied",
            through(&[InputField::TauW]),
            caps.flywheel,
        ),
        (
            "applied.zdd",
            OutputField::AppliedZdd,
            "m/s2",
            "vertical acceleration applied",
            through(&[InputField::Zdd]),
            caps.height,
        ),
    ];
    for (i, (name, field, unit, description, deps, used)) in outputs.into_iter().enumerate() {
        if !used {
            continue;
        }
        v.push(Variable {
            name: name.into(),
            vr: VR_OUTPUTS + i as u32,
            causality: Causality::Output,
            variability: Variability::Continuous,
            initial: Initial::Calculated,
            start: Start::Real(None),
            unit,
            description: description.into(),
            min: None,
            max: None,
            nominal: None,
            binding: Binding::Out(field),
            depends_on: deps,
        });
    }
    for (i, (name, field, description)) in [
        (
            "recovered",
            OutputField::Recovered,
            "the robot is in static balance now (see the recovery criterion)",
        ),
        (
            "fallen",
            OutputField::Fallen,
            "the robot has fallen (latched)",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        v.push(Variable {
            name: name.into(),
            vr: 1 + i as u32,
            causality: Causality::Output,
            variability: Variability::Discrete,
            initial: Initial::Calculated,
            start: Start::Boolean(None),
            unit: "",
            description: description.into(),
            min: None,
            max: None,
            nominal: None,
            binding: Binding::Out(field),
            depends_on: Vec::new(),
        });
    }
    let model = crate::models::Model::new(kind, &defaults).expect("default parameters are valid");
    for (i, s) in model.states().iter().enumerate() {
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

/// A balance-model unit: configuration plus, after initialisation, the running simulator.
///
/// The variable table is shared (`Arc`), so cloning a unit, or `clone_from` into an existing one
/// as FMU state snapshots do, copies only the configuration and the simulator.
#[derive(Debug, PartialEq)]
pub struct ModelUnit {
    /// Which model.
    pub kind: ModelKind,
    /// Parameters (applied at initialisation).
    pub params: Params,
    /// Initial COM position, m.
    pub x0: f64,
    /// Initial COM velocity, m/s.
    pub xd0: f64,
    /// The strategy text as set.
    pub strategy: String,
    /// Whether a fall ends the run.
    pub stop_on_fall: bool,
    /// Inputs as set; the CoP is world frame here (the simulator gets it relative to the anchor).
    pub input: Input,
    /// World position of the pivot, m (`input.anchor`).
    pub anchor: f64,
    /// The simulator, once initialised (its state relative to the anchor).
    pub sim: Option<Simulator>,
    /// The pivot and simulator state that anchor moves since the last step start from (`None`
    /// until the anchor moves). Every move re-expresses this state, not the one the previous
    /// move made, so a step depends on the last anchor set before it only, however many were
    /// set at that communication point (re-expressing twice rounds differently).
    pub moved_from: Option<(f64, State)>,
    variables: Arc<[Variable]>,
}

impl Clone for ModelUnit {
    fn clone(&self) -> Self {
        Self {
            kind: self.kind,
            params: self.params,
            x0: self.x0,
            xd0: self.xd0,
            strategy: self.strategy.clone(),
            stop_on_fall: self.stop_on_fall,
            input: self.input,
            anchor: self.anchor,
            sim: self.sim,
            moved_from: self.moved_from,
            variables: Arc::clone(&self.variables),
        }
    }

    /// Field by field, reusing the strategy text's buffer: no allocation once it is large enough.
    fn clone_from(&mut self, source: &Self) {
        self.kind = source.kind;
        self.params = source.params;
        self.x0 = source.x0;
        self.xd0 = source.xd0;
        self.strategy.clone_from(&source.strategy);
        self.stop_on_fall = source.stop_on_fall;
        self.input = source.input;
        self.anchor = source.anchor;
        self.sim = source.sim;
        self.moved_from = source.moved_from;
        if !Arc::ptr_eq(&self.variables, &source.variables) {
            self.variables = Arc::clone(&source.variables);
        }
    }
}

/// Parses a strategy text into a control mode for `kind`.
pub fn parse_control(kind: ModelKind, text: &str) -> Result<Control, UnitError> {
    if text.trim().eq_ignore_ascii_case("external") {
        return Ok(Control::External);
    }
    let set: StrategySet = text
        .parse()
        .map_err(|e: crate::strategy::StrategyError| UnitError::Strategy(e.to_string()))?;
    set.check(kind)
        .map_err(|e| UnitError::Strategy(e.to_string()))?;
    Ok(Control::Strategy(set))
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

impl ModelUnit {
    /// A unit with every start value of its table.
    pub fn new(kind: ModelKind) -> Self {
        let variables: Arc<[Variable]> = model_variables(kind).into();
        let real_start = |b: Binding| {
            variables
                .iter()
                .find_map(|v| match (&v.start, v.binding == b) {
                    (Start::Real(Some(x)), true) => Some(*x),
                    _ => None,
                })
        };
        let strategy = variables
            .iter()
            .find_map(|v| match (&v.binding, &v.start) {
                (Binding::Strategy, Start::String(Some(s))) => Some(s.to_string()),
                _ => None,
            })
            .unwrap_or_else(|| "ankle".into());
        Self {
            kind,
            params: Params::default(),
            x0: real_start(Binding::X0).unwrap_or(0.0),
            xd0: real_start(Binding::Xd0).unwrap_or_else(|| default_xd0(kind)),
            strategy,
            stop_on_fall: false,
            input: Input::default(),
            anchor: 0.0,
            sim: None,
            moved_from: None,
            variables,
        }
    }

    /// The unit's variable table.
    pub fn variables(&self) -> &[Variable] {
        &self.variables
    }

    fn find(&self, t: VarType, vr: u32) -> Result<&Variable, UnitError> {
        lookup(&self.variables, t, vr)
    }

    /// The simulator's input: the CoP relative to the anchor.
    fn relative_input(&self) -> Input {
        Input {
            cop: self.input.cop - self.anchor,
            ..self.input
        }
    }

    /// Builds the simulator from the configuration (at the end of initialisation).
    pub fn initialize(&mut self, t0: f64) -> Result<(), UnitError> {
        let control = parse_control(self.kind, &self.strategy)?;
        let mut sim = Simulator::new(self.kind, self.params, control, self.x0, self.xd0, t0)?;
        sim.set_external(self.relative_input())?;
        self.sim = Some(sim);
        self.moved_from = None;
        Ok(())
    }

    /// Reads a Real variable.
    pub fn get_real(&self, vr: u32) -> Result<f64, UnitError> {
        self.get_real_cached(vr, &mut None)
    }

    /// Reads several Real variables into `out` (same length as `vrs`, any order, duplicates
    /// allowed), evaluating the controller and outputs at most once for the whole batch.
    /// On an unknown reference the values before it are written and the error names it.
    pub fn get_reals(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), UnitError> {
        let mut cache = None;
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = self.get_real_cached(*vr, &mut cache)?;
        }
        Ok(())
    }

    /// The applied input and the outputs now (zero before initialisation), ankle frame.
    fn now(&self) -> (Input, crate::model::Outputs) {
        match &self.sim {
            Some(s) => {
                let applied = s.input_now();
                (applied, s.model.outputs(&s.state, &applied))
            }
            None => Default::default(),
        }
    }

    fn get_real_cached(
        &self,
        vr: u32,
        cache: &mut Option<(Input, crate::model::Outputs)>,
    ) -> Result<f64, UnitError> {
        let var = self.find(VarType::Real, vr)?;
        let sim = self.sim.as_ref();
        let (applied, out) = match var.binding {
            Binding::Out(_) => *cache.get_or_insert_with(|| self.now()),
            _ => Default::default(),
        };
        let a = self.anchor;
        Ok(match var.binding {
            Binding::Param(i) => PARAMS[i].get(&self.params),
            Binding::X0 => self.x0,
            Binding::Xd0 => self.xd0,
            Binding::In(f) => match f {
                InputField::Cop => self.input.cop,
                InputField::TauW => self.input.tau_w,
                InputField::Zdd => self.input.zdd,
                InputField::Push => self.input.push,
                InputField::Anchor => self.anchor,
            },
            Binding::Out(f) => match f {
                OutputField::X => shift(a, out.x),
                OutputField::Xd => out.xd,
                OutputField::Z => out.z,
                OutputField::Zd => out.zd,
                OutputField::Zmp => shift(a, out.zmp),
                OutputField::Cp => shift(a, out.cp),
                OutputField::Cmp => shift(a, out.cmp),
                OutputField::ThetaW => out.theta_w,
                OutputField::ThetaWDot => out.theta_w_dot,
                OutputField::AppliedCop => shift(a, applied.cop),
                OutputField::AppliedTau => applied.tau_w,
                OutputField::AppliedZdd => applied.zdd,
                OutputField::Recovered | OutputField::Fallen => 0.0,
            },
            Binding::State(i) => sim.map_or(0.0, |s| s.state[i]),
            Binding::Strategy | Binding::StopOnFall | Binding::Telemetry(_) => 0.0,
        })
    }

    /// Reads a Boolean variable.
    pub fn get_boolean(&self, vr: u32) -> Result<bool, UnitError> {
        let var = self.find(VarType::Boolean, vr)?;
        let m = self.sim.as_ref().map(|s| s.monitor);
        Ok(match var.binding {
            Binding::StopOnFall => self.stop_on_fall,
            Binding::Out(OutputField::Recovered) => m.is_some_and(|m| m.at_rest),
            Binding::Out(OutputField::Fallen) => m.is_some_and(|m| m.fallen()),
            _ => false,
        })
    }

    /// Reads a String variable.
    pub fn get_string(&self, vr: u32) -> Result<&str, UnitError> {
        let var = self.find(VarType::String, vr)?;
        match var.binding {
            Binding::Strategy => Ok(&self.strategy),
            _ => Err(UnitError::UnknownVr { kind: "String", vr }),
        }
    }

    /// Moves the pivot to `anchor` (world, m): the state is re-expressed about it with the COM
    /// position and velocity kept and the flywheel and height sub-states unchanged.
    fn move_anchor(&mut self, anchor: f64) {
        let old = self.anchor;
        self.anchor = anchor;
        if anchor == old {
            return;
        }
        if let Some(sim) = self.sim.as_mut() {
            let (from, s) = *self.moved_from.get_or_insert((old, sim.state));
            if anchor == from {
                sim.state = s;
                return;
            }
            let o = sim.model.outputs(&s, &Input::default());
            let mut n = sim.model.initial_state(o.x + from - anchor, o.xd);
            let layout = sim.model.layout();
            for j in [layout.flywheel, layout.height].into_iter().flatten() {
                n[j] = s[j];
                n[j + 1] = s[j + 1];
            }
            sim.state = n;
        }
    }

    /// Writes a Real variable; `initialized` says whether initialisation has ended.
    pub fn set_real(&mut self, vr: u32, value: f64, initialized: bool) -> Result<(), UnitError> {
        let var = self.find(VarType::Real, vr)?;
        check_settable(var, initialized)?;
        let (binding, min, max) = (var.binding, var.min, var.max);
        match binding {
            Binding::Param(i) => {
                PARAMS[i].check(value)?;
                self.params.set(PARAMS[i].name, value)?;
            }
            Binding::X0 | Binding::Xd0 => {
                let name = if binding == Binding::X0 {
                    "init.x0"
                } else {
                    "init.xd0"
                };
                let in_range = min.is_none_or(|lo| value >= lo) && max.is_none_or(|hi| value <= hi);
                if !value.is_finite() || !in_range {
                    return Err(UnitError::Initial {
                        name,
                        value,
                        min: min.unwrap_or(f64::NEG_INFINITY),
                        max: max.unwrap_or(f64::INFINITY),
                    });
                }
                if binding == Binding::X0 {
                    self.x0 = value;
                } else {
                    self.xd0 = value;
                }
            }
            Binding::In(f) => {
                if !value.is_finite() {
                    return Err(InputError {
                        name: var_static_name(f),
                        value,
                    }
                    .into());
                }
                match f {
                    InputField::Cop => self.input.cop = value,
                    InputField::TauW => self.input.tau_w = value,
                    InputField::Zdd => self.input.zdd = value,
                    InputField::Push => self.input.push = value,
                    InputField::Anchor => self.move_anchor(value),
                }
                let u = self.relative_input();
                if let Some(sim) = self.sim.as_mut() {
                    sim.set_external(u)?;
                }
            }
            _ => return Err(UnitError::UnknownVr { kind: "Real", vr }),
        }
        Ok(())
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
        match var.binding {
            Binding::StopOnFall => self.stop_on_fall = value,
            _ => {
                return Err(UnitError::UnknownVr {
                    kind: "Boolean",
                    vr,
                })
            }
        }
        Ok(())
    }

    /// Writes a String variable (the strategy is checked against the model here).
    pub fn set_string(&mut self, vr: u32, value: &str, initialized: bool) -> Result<(), UnitError> {
        let var = self.find(VarType::String, vr)?;
        check_settable(var, initialized)?;
        match var.binding {
            Binding::Strategy => {
                parse_control(self.kind, value)?;
                self.strategy = value.to_string();
            }
            _ => return Err(UnitError::UnknownVr { kind: "String", vr }),
        }
        Ok(())
    }

    /// Whether the run has fallen.
    pub fn fallen(&self) -> bool {
        self.sim
            .as_ref()
            .is_some_and(|s| matches!(s.monitor.outcome, Outcome::Fallen { .. }))
    }

    /// Advances the simulator by `h` s. A fall with `stop_on_fall`, or a state that is no longer
    /// finite, ends the run at the instant of the fall: the simulator is replayed whole steps up
    /// to it (bit-identical to the run that detected it), so outputs and time are the fall's.
    /// Allocation-free.
    pub fn do_step(&mut self, h: f64) -> Result<StepReport, UnitError> {
        let stop_on_fall = self.stop_on_fall;
        let Some(sim) = self.sim.as_mut() else {
            return Err(UnitError::NotInitialized);
        };
        // The step starts from the state as the anchor set last left it.
        self.moved_from = None;
        let ends_run = |reason: FallReason| stop_on_fall || reason == FallReason::NotFinite;
        if let Outcome::Fallen { time, reason } = sim.monitor.outcome {
            if ends_run(reason) {
                return Ok(StepReport {
                    end: StepEnd::Ended {
                        elapsed: 0.0,
                        fall_time: time,
                        reason: reason.as_str(),
                        earlier: true,
                    },
                    fell: None,
                    recovered: None,
                });
            }
        }
        let before = *sim;
        sim.advance(h);
        let fell = match (before.monitor.fallen(), sim.monitor.outcome) {
            (false, Outcome::Fallen { time, reason }) => Some((time, reason)),
            _ => None,
        };
        let recovered = match (before.monitor.outcome, sim.monitor.outcome) {
            (Outcome::Recovered { .. }, _) => None,
            (_, Outcome::Recovered { time }) => Some(time),
            _ => None,
        };
        let mut report = StepReport {
            end: StepEnd::Completed,
            fell: fell.map(|(t, r)| (t, r.as_str())),
            recovered,
        };
        if let Some((fall_time, reason)) = fell.filter(|(_, r)| ends_run(*r)) {
            if fall_time < sim.time() {
                let dt = before.params.dt;
                let n = ((fall_time - before.time()) / dt).round().max(0.0) as u64;
                *sim = before;
                for _ in 0..n {
                    sim.advance(dt);
                }
            }
            report.end = StepEnd::Ended {
                elapsed: sim.time() - before.time(),
                fall_time,
                reason: reason.as_str(),
                earlier: false,
            };
        }
        Ok(report)
    }
}

impl Unit for ModelUnit {
    type Binding = Binding;

    fn kind(&self) -> UnitKind {
        UnitKind::Model(self.kind)
    }
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn get_reals(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), UnitError> {
        ModelUnit::get_reals(self, vrs, out)
    }
    fn get_integer(&self, vr: u32) -> Result<i32, UnitError> {
        Err(UnitError::UnknownVr {
            kind: "Integer",
            vr,
        })
    }
    fn get_boolean(&self, vr: u32) -> Result<bool, UnitError> {
        ModelUnit::get_boolean(self, vr)
    }
    fn get_string(&self, vr: u32) -> Result<&str, UnitError> {
        ModelUnit::get_string(self, vr)
    }
    fn set_real(&mut self, vr: u32, value: f64, initialized: bool) -> Result<(), UnitError> {
        ModelUnit::set_real(self, vr, value, initialized)
    }
    fn set_integer(&mut self, vr: u32, _: i32, _: bool) -> Result<(), UnitError> {
        Err(UnitError::UnknownVr {
            kind: "Integer",
            vr,
        })
    }
    fn set_boolean(&mut self, vr: u32, value: bool, initialized: bool) -> Result<(), UnitError> {
        ModelUnit::set_boolean(self, vr, value, initialized)
    }
    fn set_string(&mut self, vr: u32, value: &str, initialized: bool) -> Result<(), UnitError> {
        ModelUnit::set_string(self, vr, value, initialized)
    }
    fn initialize(&mut self, t0: f64) -> Result<(), UnitError> {
        ModelUnit::initialize(self, t0)
    }
    fn is_initialized(&self) -> bool {
        self.sim.is_some()
    }
    fn do_step(&mut self, h: f64) -> Result<StepReport, UnitError> {
        ModelUnit::do_step(self, h)
    }
    fn reset(&mut self) {
        let fresh = ModelUnit::new(self.kind);
        self.clone_from(&fresh);
    }
}

fn var_static_name(f: InputField) -> &'static str {
    match f {
        InputField::Cop => "input.cop",
        InputField::TauW => "input.tau_w",
        InputField::Zdd => "input.zdd",
        InputField::Push => "input.push",
        InputField::Anchor => "input.anchor",
    }
}

impl RowBinding for Binding {
    fn telemetry(self) -> Option<TelemetryField> {
        match self {
            Binding::Telemetry(f) => Some(f),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_have_unique_names_and_typed_vrs() {
        for kind in ModelKind::ALL {
            let vars = model_variables(kind);
            let mut names: Vec<&str> = vars.iter().map(|v| v.name.as_str()).collect();
            names.sort();
            names.dedup();
            assert_eq!(names.len(), vars.len(), "{kind}");
            let mut vrs: Vec<(u8, u32)> = vars.iter().map(|v| (v.var_type() as u8, v.vr)).collect();
            vrs.sort();
            vrs.dedup();
            assert_eq!(vrs.len(), vars.len(), "{kind}");
        }
    }

    #[test]
    fn unit_rejects_bad_writes_by_name() {
        let mut u = ModelUnit::new(ModelKind::Lipm);
        assert!(u
            .set_real(0, -1.0, false)
            .unwrap_err()
            .to_string()
            .contains("robot.m_c"));
        assert!(matches!(
            u.set_real(9999, 1.0, false),
            Err(UnitError::UnknownVr { .. })
        ));
        assert!(u.set_string(0, "ankle+hip", false).is_err());
        u.initialize(0.0).unwrap();
        assert!(matches!(
            u.set_real(0, 8.0, true),
            Err(UnitError::NotSettable { .. })
        ));
        assert!(u.set_real(103, f64::NAN, true).is_err());
        u.set_real(103, 5.0, true).unwrap();
        assert!(u.get_real(200).unwrap().is_finite());
    }

    #[test]
    fn the_anchor_translates_the_motion_and_moving_it_keeps_the_com() {
        // Translation invariance: pivot and CoP shifted by d give the same motion shifted by d.
        let d = 0.07;
        let mut a = ModelUnit::new(ModelKind::Lippfm);
        let mut b = ModelUnit::new(ModelKind::Lippfm);
        for u in [&mut a, &mut b] {
            u.set_string(0, "external", false).unwrap();
            u.set_real(VR_INPUTS + 1, 0.3, false).unwrap(); // flywheel torque
        }
        b.set_real(VR_INPUTS + 4, d, false).unwrap(); // input.anchor
        a.set_real(VR_INPUTS, 0.01, false).unwrap(); // input.cop
        b.set_real(VR_INPUTS, 0.01 + d, false).unwrap();
        a.initialize(0.0).unwrap();
        b.initialize(0.0).unwrap();
        let x = |u: &ModelUnit, vr| u.get_real(vr).unwrap();
        for _ in 0..200 {
            a.do_step(0.001).unwrap();
            b.do_step(0.001).unwrap();
        }
        // com.x, com.xd, zmp, cp, cmp, flywheel angle and rate.
        for (out, shift) in [(0, d), (1, 0.0), (4, d), (5, d), (6, d), (7, 0.0), (8, 0.0)] {
            let (va, vb) = (x(&a, VR_OUTPUTS + out), x(&b, VR_OUTPUTS + out));
            assert!(
                (vb - (va + shift)).abs() < 1e-12,
                "output {out}: {vb} vs {va}"
            );
        }
        // Moving the pivot later keeps the COM where it is; the ankle-frame state moves.
        let (com, rel) = (x(&b, VR_OUTPUTS), x(&b, VR_STATES));
        b.set_real(VR_INPUTS + 4, d + 0.05, true).unwrap();
        assert!((x(&b, VR_OUTPUTS) - com).abs() < 1e-15);
        assert!((x(&b, VR_STATES) - (rel - 0.05)).abs() < 1e-15);
    }
}
