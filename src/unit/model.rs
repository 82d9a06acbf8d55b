//! The balance-model unit, [`ModelUnit`], which reads and writes a running [`Simulator`]
//! through its variable table ([`MODEL_ROWS`], declared in `table`).
//!
//! Frames: the model's own state is relative to its pivot, the stance ankle. The `input.anchor`
//! input places that pivot in a world frame (0 by default, so the world and ankle frames agree);
//! the COM, ZMP, capture point, CMP and CoP inputs and outputs are world-frame positions. Moving
//! the anchor re-expresses the state about the new pivot with the COM position and velocity
//! kept (exact for the linear models), which lets a walking engine move the stance foot.

use std::cell::OnceCell;
use std::sync::OnceLock;

mod row;
mod table;

use super::telemetry::TelemetryField;
use super::{
    check_settable, lookup, Causality, RowBinding, StepEnd, StepReport, Unit, UnitError, UnitKind,
    VarType, Variable, VariableTable,
};
use crate::model::{BalanceModel, Input, State, StateVar};
use crate::models::ModelKind;
use crate::params::{Params, PARAMS};
use crate::run::{Control, FallReason, InputError, Outcome, Sample, Simulator};
use crate::strategy::StrategySet;
pub use row::{Flags, ModelRow, ModelValue, Observed, SignalRead};
use table::variables_of;
pub use table::{default_strategy_text, model_variables, Binding, MODEL_ROWS};
#[cfg(test)]
use table::{VR_INPUTS, VR_OUTPUTS, VR_STATES};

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

/// A balance-model unit: configuration plus, after initialisation, the running simulator.
///
/// The variable table is one per model kind and process, so cloning a unit, or `clone_from`
/// into an existing one as FMU state snapshots do, copies only the configuration and the
/// simulator.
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
    /// The simulator, once initialised (its state relative to the anchor); read through
    /// [`ModelUnit::sim`], changed through [`ModelUnit::sim_mut`] so that `sampled` follows.
    sim: Option<Simulator>,
    /// The simulator's sample as it is now, made on the first read after a change: a master
    /// reads the outputs once or more per step, and each read would evaluate the controller and
    /// the model's outputs again otherwise.
    sampled: SampleMemo,
    /// The pivot and simulator state that anchor moves since the last step start from (`None`
    /// until the anchor moves). Every move re-expresses this state, not the one the previous
    /// move made, so a step depends on the last anchor set before it only, however many were
    /// set at that communication point (re-expressing twice rounds differently).
    pub moved_from: Option<(f64, State)>,
    variables: &'static VariableTable<Binding>,
}

/// A [`Sample`] computed from the simulator on first use, cleared by every change to it.
///
/// Equal whatever it holds (a unit's value is its configuration and simulator; the memo is
/// only a copy of what they give), so units compare, clone and snapshot as before.
#[derive(Debug, Clone, Default)]
struct SampleMemo(OnceCell<Sample>);

impl PartialEq for SampleMemo {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// What a unit holds while its own table is built from its start values.
static NO_TABLE: VariableTable<Binding> = VariableTable::empty();

/// The variable table of `kind`'s units, built on first use.
fn table_of(kind: ModelKind) -> &'static VariableTable<Binding> {
    static TABLES: [OnceLock<VariableTable<Binding>>; ModelKind::COUNT] =
        [const { OnceLock::new() }; ModelKind::COUNT];
    TABLES[kind as usize]
        .get_or_init(|| VariableTable::new(variables_of(&ModelUnit::without_table(kind))))
}

/// How the Real variable at a value reference is read: the table's binding resolved once per
/// kind, so a read is one index and one call (`fmi2GetReal` reads every output per step).
#[derive(Debug, Clone, Copy)]
enum RealRead {
    /// No Real variable of the unit's own: unknown, or a `telemetry.*` setting.
    None,
    /// A row of [`PARAMS`].
    Param(usize),
    /// A value the unit holds (initial condition, input).
    Held(fn(&ModelUnit) -> f64),
    /// An output of the simulation now.
    Output(fn(&Observed) -> f64),
    /// A model state (index into the state vector).
    State(usize),
}

/// The Real reads of `kind`'s units by value reference, made from its table on first use.
fn reads_of(kind: ModelKind) -> &'static [RealRead] {
    static READS: [OnceLock<Vec<RealRead>>; ModelKind::COUNT] =
        [const { OnceLock::new() }; ModelKind::COUNT];
    READS[kind as usize].get_or_init(|| {
        let reals = table_of(kind)
            .rows()
            .iter()
            .filter(|v| v.var_type() == VarType::Real);
        let mut reads =
            vec![RealRead::None; reals.clone().map(|v| v.vr as usize + 1).max().unwrap_or(0)];
        for v in reals {
            reads[v.vr as usize] = match v.binding {
                Binding::Param(i) => RealRead::Param(i),
                Binding::Row(r) => match MODEL_ROWS[r].value {
                    ModelValue::Real { get, .. } => RealRead::Held(get),
                    ModelValue::Output(get) => RealRead::Output(get),
                    _ => RealRead::None,
                },
                Binding::State(i) => RealRead::State(i),
                Binding::Telemetry(_) => RealRead::None,
            };
        }
        reads
    })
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
            sampled: self.sampled.clone(),
            moved_from: self.moved_from,
            variables: self.variables,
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
        self.sampled.clone_from(&source.sampled);
        self.moved_from = source.moved_from;
        self.variables = source.variables;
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

impl ModelUnit {
    /// A unit with every start value of its table.
    pub fn new(kind: ModelKind) -> Self {
        // The read index is made with the unit, not at its first read: reads never allocate.
        reads_of(kind);
        Self {
            variables: table_of(kind),
            ..Self::without_table(kind)
        }
    }

    /// A unit holding the start values, with an empty variable table: what the table's start
    /// values are read from.
    fn without_table(kind: ModelKind) -> Self {
        Self {
            kind,
            params: Params::default(),
            x0: 0.0,
            xd0: default_xd0(kind),
            strategy: default_strategy_text(kind).to_string(),
            stop_on_fall: false,
            input: Input::default(),
            anchor: 0.0,
            sim: None,
            sampled: SampleMemo::default(),
            moved_from: None,
            variables: &NO_TABLE,
        }
    }

    /// The state variables of the unit's model.
    fn model_states(&self) -> &'static [StateVar] {
        let model = crate::models::Model::new(self.kind, &self.params)
            .expect("default parameters are valid");
        model.states()
    }

    /// The simulator, once initialised.
    pub fn sim(&self) -> Option<&Simulator> {
        self.sim.as_ref()
    }

    /// The simulator to change, once initialised.
    pub fn sim_mut(&mut self) -> Option<&mut Simulator> {
        self.sampled.0.take();
        self.sim.as_mut()
    }

    /// Replaces the simulator (`None`: back to not initialised).
    pub fn set_sim(&mut self, sim: Option<Simulator>) {
        self.sampled.0.take();
        self.sim = sim;
    }

    /// The simulator's sample now (made once per change of the simulator).
    fn sample(&self) -> Option<&Sample> {
        let sim = self.sim.as_ref()?;
        Some(self.sampled.0.get_or_init(|| sim.sample()))
    }

    /// The unit's variable table.
    pub fn variables(&self) -> &'static VariableTable<Binding> {
        self.variables
    }

    fn find(&self, t: VarType, vr: u32) -> Result<&'static Variable, UnitError> {
        lookup(self.variables, t, vr)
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
        self.set_sim(Some(sim));
        self.moved_from = None;
        Ok(())
    }

    /// Reads a Real variable.
    pub fn get_real(&self, vr: u32) -> Result<f64, UnitError> {
        let mut x = [0.0];
        self.get_reals(&[vr], &mut x)?;
        Ok(x[0])
    }

    /// Reads several Real variables into `out` (same length as `vrs`, any order, duplicates
    /// allowed), evaluating the controller and outputs at most once for the whole batch.
    /// On an unknown reference the values before it are written and the error names it.
    pub fn get_reals(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), UnitError> {
        let reads = reads_of(self.kind);
        let mut observed = None;
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let read = usize::try_from(*vr).ok().and_then(|i| reads.get(i));
            *slot = match read {
                Some(RealRead::Output(get)) => get(observed.get_or_insert_with(|| self.observe())),
                Some(RealRead::Held(get)) => get(self),
                Some(RealRead::Param(i)) => PARAMS[*i].get(&self.params),
                Some(RealRead::State(i)) => self.sim.as_ref().map_or(0.0, |s| s.state[*i]),
                // Not a Real of this unit: the table's lookup says why (unknown, or held by the
                // FMU instance).
                None | Some(RealRead::None) => {
                    self.find(VarType::Real, *vr)?;
                    0.0
                }
            };
        }
        Ok(())
    }

    /// The monitor's flags now (false before initialisation).
    fn flags(&self) -> Flags {
        self.sim.as_ref().map_or_else(Flags::default, |s| Flags {
            at_rest: s.monitor.at_rest,
            fallen: s.monitor.fallen(),
        })
    }

    /// What the Real outputs read now: the applied input and outputs of the simulation (zero
    /// before initialisation) and the anchor.
    fn observe(&self) -> Observed {
        let mut o = self
            .sample()
            .map_or_else(Observed::default, Observed::of_sample);
        o.anchor = self.anchor;
        o
    }

    /// Reads a Boolean variable.
    pub fn get_boolean(&self, vr: u32) -> Result<bool, UnitError> {
        let var = self.find(VarType::Boolean, vr)?;
        Ok(match row_value(var.binding) {
            Some(ModelValue::Flag { get, .. }) => get(self),
            Some(ModelValue::Status(get)) => get(&self.flags()),
            _ => false,
        })
    }

    /// Reads a String variable.
    pub fn get_string(&self, vr: u32) -> Result<&str, UnitError> {
        let var = self.find(VarType::String, vr)?;
        match row_value(var.binding) {
            Some(ModelValue::Text { get, .. }) => Ok(get(self)),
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
        self.sampled.0.take();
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

    /// Writes a Real variable; `initialized` says whether initialisation has ended. The
    /// checks follow the row: a parameter's range, an input's finiteness (the simulator then
    /// gets the new inputs).
    pub fn set_real(&mut self, vr: u32, value: f64, initialized: bool) -> Result<(), UnitError> {
        let var = self.find(VarType::Real, vr)?;
        check_settable(var, initialized)?;
        let (binding, min, max) = (var.binding, var.min, var.max);
        match binding {
            Binding::Param(i) => {
                PARAMS[i].check(value)?;
                self.params.set(PARAMS[i].name, value)?;
            }
            Binding::Row(r) => {
                let row = &MODEL_ROWS[r];
                let ModelValue::Real { set, .. } = row.value else {
                    return Err(UnitError::UnknownVr { kind: "Real", vr });
                };
                if row.causality == Causality::Input {
                    if !value.is_finite() {
                        return Err(InputError {
                            name: row.name,
                            value,
                        }
                        .into());
                    }
                    set(self, value);
                    let u = self.relative_input();
                    if let Some(sim) = self.sim_mut() {
                        sim.set_external(u)?;
                    }
                } else {
                    let in_range =
                        min.is_none_or(|lo| value >= lo) && max.is_none_or(|hi| value <= hi);
                    if !value.is_finite() || !in_range {
                        return Err(UnitError::Initial {
                            name: row.name,
                            value,
                            min: min.unwrap_or(f64::NEG_INFINITY),
                            max: max.unwrap_or(f64::INFINITY),
                        });
                    }
                    set(self, value);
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
        match row_value(var.binding) {
            Some(ModelValue::Flag { set, .. }) => set(self, value),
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
        match row_value(var.binding) {
            Some(ModelValue::Text { set, .. }) => set(self, value),
            _ => Err(UnitError::UnknownVr { kind: "String", vr }),
        }
    }

    /// Whether the run has fallen.
    pub fn fallen(&self) -> bool {
        self.sim
            .as_ref()
            .is_some_and(|s| matches!(s.monitor.outcome, Outcome::Fallen { .. }))
    }

    /// Advances the simulator by `h` s. A fall with `stop_on_fall`, or a state that is no longer
    /// finite, ends the run at the instant of the fall: the simulator stops right after the
    /// internal step that detected it, so outputs and time are the fall's. Allocation-free.
    pub fn do_step(&mut self, h: f64) -> Result<StepReport, UnitError> {
        let stop_on_fall = self.stop_on_fall;
        // The step starts from the state as the anchor set last left it.
        self.moved_from = None;
        let Some(sim) = self.sim_mut() else {
            return Err(UnitError::NotInitialized);
        };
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
        // What the report compares with: the monitor and clock before the step (not a copy of
        // the whole simulator, which a step that ends at a fall no longer needs: it stops there).
        let (before, start) = (sim.monitor.outcome, sim.time());
        let ended = sim.advance_until_fall(h, ends_run);
        let fell = match (before, sim.monitor.outcome) {
            (Outcome::Fallen { .. }, _) => None,
            (_, Outcome::Fallen { time, reason }) => Some((time, reason)),
            _ => None,
        };
        let recovered = match (before, sim.monitor.outcome) {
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
            // `ended` unless the fall came at the interval's end, its last (partial) step.
            debug_assert!(ended || fall_time == sim.time());
            report.end = StepEnd::Ended {
                elapsed: sim.time() - start,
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
    fn variables(&self) -> &VariableTable<Binding> {
        self.variables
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

/// How the declared row behind `binding` is read and written (`None` for a row generated from
/// another table).
fn row_value(binding: Binding) -> Option<ModelValue> {
    match binding {
        Binding::Row(r) => Some(MODEL_ROWS[r].value),
        _ => None,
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
