//! The walking-engine unit, which reads and writes a running engine by value reference through
//! its variable table ([`ENGINE_ROWS`], declared in `variables`), in the style of
//! [`crate::unit`] (FMI 2.0 vocabulary, no FMI calls).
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

use std::sync::OnceLock;

mod row;
mod snapshot;
mod variables;

pub use row::{At, Each, EngineRow, EngineValue, Group, Joint, Now, JOINTS};
pub use variables::{
    engine_variables, ConfigReal, EngineBinding, EngineVariable, CONFIG_REALS, ENGINE_ROWS,
};

use super::config::{EngineConfig, PlantKind};
use super::controller::Command;
use super::engine::{EngineOutputs, WalkingEngine};
use super::footsteps::Step;
use super::plant::PlantState;
use crate::params::{Params, PARAMS};
use crate::unit::{
    check_settable, lookup, Causality, StepEnd, StepReport, Unit, UnitError, UnitKind, VarType,
    VariableTable,
};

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
    variables: &'static VariableTable<EngineBinding>,
}

/// What a unit holds while its own table is built from its start values.
static NO_TABLE: VariableTable<EngineBinding> = VariableTable::empty();

/// The engine's variable table, built on first use.
fn table() -> &'static VariableTable<EngineBinding> {
    static TABLE: OnceLock<VariableTable<EngineBinding>> = OnceLock::new();
    TABLE.get_or_init(|| VariableTable::new(variables::variables_of(&EngineUnit::without_table())))
}

impl Default for EngineUnit {
    fn default() -> Self {
        Self::new()
    }
}

/// Start value of `command.vx`, m/s: with `command.start` true by default, the default
/// experiment of WalkingEngine.fmu walks forward instead of standing still.
pub const DEFAULT_VX: f64 = 0.1;

impl EngineUnit {
    /// A unit with every start value of its table.
    pub fn new() -> Self {
        Self {
            variables: table(),
            ..Self::without_table()
        }
    }

    /// A unit holding the start values, with an empty variable table: what the table's start
    /// values are read from.
    fn without_table() -> Self {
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
            variables: &NO_TABLE,
        }
    }

    /// The variable table.
    pub fn variables(&self) -> &'static VariableTable<EngineBinding> {
        self.variables
    }

    fn find(&self, t: VarType, vr: u32) -> Result<&'static EngineVariable, UnitError> {
        lookup(self.variables, t, vr)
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

    /// Runs `read` on what the outputs are read from now (zero before initialisation).
    fn read_now<R>(&self, read: impl FnOnce(&Now) -> R) -> R {
        let blank = EngineOutputs::default();
        let now = match &self.engine {
            Some(e) => Now {
                outputs: e.outputs(),
                command: e.plant_command(),
                running: true,
            },
            None => Now {
                outputs: &blank,
                command: Default::default(),
                running: false,
            },
        };
        read(&now)
    }

    /// Reads a Real variable (0 for outputs before initialisation).
    pub fn get_real(&self, vr: u32) -> Result<f64, UnitError> {
        let var = self.find(VarType::Real, vr)?;
        Ok(match var.binding {
            EngineBinding::Param(i) => PARAMS[i].get(&self.params),
            EngineBinding::Config(i) => CONFIG_REALS[i].get(&self.config),
            binding => match binding.row() {
                Some((row, at)) => match row.value {
                    EngineValue::Real { get, .. } => get(self),
                    EngineValue::Output(get) => self.read_now(|n| get(n, at)),
                    _ => 0.0,
                },
                None => 0.0,
            },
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
        Ok(match var.binding.row().map(|(row, _)| row.value) {
            Some(EngineValue::Integer { get, .. }) => get(self),
            Some(EngineValue::Count(get)) => self.read_now(get),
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
            EngineBinding::Config(i) => CONFIG_REALS[i].set(&mut self.config, value),
            binding => match binding.row().map(|(row, _)| row.value) {
                Some(EngineValue::Real { set, .. }) => set(self, value),
                _ => return Err(UnitError::UnknownVr { kind: "Real", vr }),
            },
        }
        self.mark_input(causality);
        Ok(())
    }

    /// Writes an Integer variable.
    pub fn set_integer(&mut self, vr: u32, value: i32, initialized: bool) -> Result<(), UnitError> {
        let var = self.find(VarType::Integer, vr)?;
        check_settable(var, initialized)?;
        let Some(EngineValue::Integer { set, .. }) = var.binding.row().map(|(row, _)| row.value)
        else {
            return Err(UnitError::UnknownVr {
                kind: "Integer",
                vr,
            });
        };
        let name = var.name.clone();
        set(self, value).map_err(|allowed| UnitError::BadValue {
            name,
            value: value.to_string(),
            allowed: allowed.into(),
        })
    }

    /// Reads a Boolean variable.
    pub fn get_boolean(&self, vr: u32) -> Result<bool, UnitError> {
        let var = self.find(VarType::Boolean, vr)?;
        Ok(match var.binding.row() {
            Some((row, at)) => match row.value {
                EngineValue::Flag { get, .. } => get(self),
                EngineValue::Status(get) => self.read_now(|n| get(n, at)),
                _ => false,
            },
            None => false,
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
        match var.binding.row().map(|(row, _)| row.value) {
            Some(EngineValue::Flag { set, .. }) => set(self, value),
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
        match var.binding.row().map(|(row, _)| row.value) {
            Some(EngineValue::Text { get, .. }) => Ok(get(self)),
            Some(EngineValue::Label(get)) => Ok(self.read_now(get)),
            _ => Err(UnitError::UnknownVr { kind: "String", vr }),
        }
    }

    /// Writes a String variable (checked here).
    pub fn set_string(&mut self, vr: u32, value: &str, initialized: bool) -> Result<(), UnitError> {
        let var = self.find(VarType::String, vr)?;
        check_settable(var, initialized)?;
        let Some(EngineValue::Text { set, .. }) = var.binding.row().map(|(row, _)| row.value)
        else {
            return Err(UnitError::UnknownVr { kind: "String", vr });
        };
        let name = var.name.clone();
        set(self, value).map_err(|allowed| UnitError::BadValue {
            name,
            value: value.to_string(),
            allowed: allowed.into(),
        })
    }

    /// Whether the robot has fallen.
    pub fn fallen(&self) -> bool {
        self.engine.as_ref().is_some_and(|e| e.outputs().fallen)
    }
}

/// What a fall of the engine is reported as (its reasons are logged by the engine itself).
const FALL_REASON: &str = "COM outside the support polygon or a limit exceeded";

impl Unit for EngineUnit {
    type Binding = EngineBinding;

    fn kind(&self) -> UnitKind {
        UnitKind::WalkingEngine
    }
    fn variables(&self) -> &VariableTable<EngineBinding> {
        self.variables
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
        *self = Self::new();
    }
}
