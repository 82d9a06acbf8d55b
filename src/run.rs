//! The run loop: a model, its state, the controller and the recovery monitor, stepped in time.
//!
//! [`Simulator`] is plain `Copy` data (no heap, no handles), so an FMU can snapshot and restore it
//! bit-exactly, and the study, the FMUs and the tests all step the very same code. The loop knows
//! nothing about files or networks: [`run_case`] hands each [`Sample`] to an [`Observer`].
//!
//! # Recovered and fallen
//! *Recovered* holds at an instant when the robot is in static balance: `|xdot| <= rest_tol`
//! and `|x - CMP| <= rest_tol/omega` (so `|xdd| <= omega rest_tol`); the COM (plus a held leg's
//! nothing) is over the foot; the capture point is where the run can hold it indefinitely (the
//! foot with the ankle strategy, otherwise the ankle point itself); with a flywheel `|theta_w_dot| <= rest_tol`;
//! with height control `|zdot| <= rest_tol` and the height within its range; and no limit is
//! exceeded. A study run ends at the first such instant, or as not recovered at the horizon.
//! *Fallen* is latched at the first instant when: the state is not finite; the capture point is
//! beyond reach, i.e. beyond the foot edge by more than the largest CMP shift the run's
//! actuators could still add (`tau_max/(m g)` with the hip; 0.01 m with height control; 0.05 m
//! for the nonlinear IP, whose linear capture point is approximate), since from there it diverges
//! whatever the controller does (the capture point of a locked-hip Enhanced LIPPFM uses its
//! rigid-body omega); the COM is more than 0.25 m beyond the foot; or the flywheel
//! angle or the height leaves its range.

use serde::Serialize;

use crate::integrate::{rk4, split_interval};
use crate::model::{BalanceModel, Input, Outputs, State};
use crate::models::{Model, ModelKind, WithModel};
use crate::params::{ParamError, Params};
use crate::strategy::{balance, StrategyError, StrategySet};

/// State components smaller than this (in SI units) are set to zero after every step.
pub const FLUSH_BELOW: f64 = 1e-150;

/// Extra room in m the fall monitor gives the capture point of a nonlinear model
/// ([`crate::model::ModelInfo::linear`] false) beyond what the actuators can reach: its capture
/// point is only the linearised one.
pub const NONLINEAR_REACH_MARGIN: f64 = 0.05;

/// Who drives the model's inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Control {
    /// The built-in capture-point controller with the given strategies.
    Strategy(StrategySet),
    /// The external inputs (CoP, torque, vertical acceleration), saturated to the limits.
    External,
}

// The codes are stable: variable tables and saved states use them.
crate::codec::stable_codes! {
    /// Why a run was declared fallen.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
    pub enum FallReason {
        /// The capture point left the region any remaining actuation can bring back.
        CapturePointBeyondReach = 0,
        /// The COM is far outside the support.
        ComFarOutsideFoot = 1,
        /// The flywheel angle exceeded its limit.
        FlywheelAngleLimit = 2,
        /// The height left its range.
        HeightRange = 3,
        /// The state became NaN or infinite.
        NotFinite = 4,
    }
}

impl FallReason {
    /// Short text for files and logs.
    pub fn as_str(self) -> &'static str {
        match self {
            FallReason::CapturePointBeyondReach => "capture point beyond reach",
            FallReason::ComFarOutsideFoot => "COM far outside the foot",
            FallReason::FlywheelAngleLimit => "flywheel angle limit exceeded",
            FallReason::HeightRange => "height out of range",
            FallReason::NotFinite => "state not finite",
        }
    }
}

/// Where a run stands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Outcome {
    /// Neither recovered nor fallen yet.
    Running,
    /// Met the recovery criterion at `time` s (and has not fallen since).
    Recovered {
        /// First time the criterion held, s.
        time: f64,
    },
    /// Fell at `time` s.
    Fallen {
        /// Detection time, s.
        time: f64,
        /// Why.
        reason: FallReason,
    },
}

/// Recovery bookkeeping: outcome and the peaks of every actuator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Monitor {
    /// Current outcome.
    pub outcome: Outcome,
    /// Whether the recovery criterion holds right now.
    pub at_rest: bool,
    /// Largest `|CoP|` applied, m.
    pub peak_cop: f64,
    /// Largest `|tau_w|` applied, N m.
    pub peak_torque: f64,
    /// Largest `|theta_w|` reached, rad.
    pub peak_theta: f64,
    /// Largest `|zdd|` applied, m/s^2.
    pub peak_zdd: f64,
    /// External input values that were saturated to a limit.
    pub clamped_inputs: u64,
}

impl Monitor {
    fn new() -> Self {
        Self {
            outcome: Outcome::Running,
            at_rest: false,
            peak_cop: 0.0,
            peak_torque: 0.0,
            peak_theta: 0.0,
            peak_zdd: 0.0,
            clamped_inputs: 0,
        }
    }

    /// Whether the run has fallen.
    pub fn fallen(&self) -> bool {
        matches!(self.outcome, Outcome::Fallen { .. })
    }
}

/// An input that is not a finite number.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "input `{name}` = {} is not a finite number",
    crate::text::number(*.value)
)]
pub struct InputError {
    /// Input name.
    pub name: &'static str,
    /// Value given.
    pub value: f64,
}

/// A model with its state, controller, clock and monitor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Simulator {
    /// The model.
    pub model: Model,
    /// Parameters the model was built from (and limits, gains, step).
    pub params: Params,
    /// Who drives the inputs.
    pub control: Control,
    /// Current state.
    pub state: State,
    /// Time origin of the step counter, s.
    pub t0: f64,
    /// Internal steps since `t0`.
    pub steps: u64,
    /// External inputs last set.
    pub external: Input,
    /// Input applied during the last step.
    pub applied: Input,
    /// Controller memory.
    pub memory: balance::Memory,
    /// Recovery bookkeeping.
    pub monitor: Monitor,
    /// The monitor's thresholds, derived from `model`, `params` and `control` (which stay as
    /// they were built: change any of them through a new simulator).
    pub(crate) limits: Limits,
}

impl Simulator {
    /// A simulator at time `t0` from COM position `x0` (m) and velocity `xd0` (m/s).
    pub fn new(
        kind: ModelKind,
        params: Params,
        control: Control,
        x0: f64,
        xd0: f64,
        t0: f64,
    ) -> Result<Self, SetupError> {
        let model = Model::new(kind, &params)?;
        if let Control::Strategy(set) = control {
            set.check(kind)?;
        }
        for (name, value) in [("x0", x0), ("xdot0", xd0), ("start time", t0)] {
            if !value.is_finite() {
                return Err(SetupError::Input(InputError { name, value }));
            }
        }
        let mut sim = Self {
            model,
            params,
            control,
            state: model.initial_state(x0, xd0),
            t0,
            steps: 0,
            external: Input::default(),
            applied: Input::default(),
            memory: balance::Memory::default(),
            monitor: Monitor::new(),
            limits: Limits::of(&model, &params, control),
        };
        sim.applied = sim.input_now();
        sim.assess();
        Ok(sim)
    }

    /// Current time: start plus a whole number of internal steps (after a partial step, the
    /// exact end of that interval).
    pub fn time(&self) -> f64 {
        self.time_after(self.steps)
    }

    /// The time `steps` internal steps after `t0`.
    fn time_after(&self, steps: u64) -> f64 {
        // Through i64: the same value for any count below 2^63, in one instruction where u64's
        // conversion takes several.
        self.t0 + steps as i64 as f64 * self.params.dt
    }

    /// Sets the external inputs (push always applies; the rest only under [`Control::External`]).
    pub fn set_external(&mut self, u: Input) -> Result<(), InputError> {
        for (name, value) in [
            ("cop", u.cop),
            ("tau_w", u.tau_w),
            ("zdd", u.zdd),
            ("push", u.push),
        ] {
            if !value.is_finite() {
                return Err(InputError { name, value });
            }
        }
        self.external = u;
        Ok(())
    }

    /// The external inputs last set.
    pub fn external(&self) -> Input {
        self.external
    }

    /// The input that applies at the current state (controller output or saturated external).
    pub fn input_now(&self) -> Input {
        self.input_and_memory().0
    }

    /// The current sample: time, outputs, the input that applies now and the monitor's flags.
    pub fn sample(&self) -> Sample {
        let mut s = Sample::EMPTY;
        self.sample_into(&mut s);
        s
    }

    /// [`Simulator::sample`], made in `out` (where an observer keeps it): written there as it
    /// is made, not made elsewhere and copied.
    #[inline]
    pub fn sample_into(&self, out: &mut Sample) {
        // Field by field: each value goes to `out` as it is made (the outputs by the model).
        let input = self.input_now();
        out.time = self.time();
        out.outputs = self.model.outputs(&self.state, &input);
        out.input = input;
        out.at_rest = self.monitor.at_rest;
        out.fallen = self.monitor.fallen();
    }

    /// Runs the code `make` builds from this simulator on its concrete model
    /// ([`Model::with_owner`]).
    #[inline]
    fn with_model<'a, F: WithModel>(
        &'a mut self,
        make: impl FnOnce(&'a mut Self) -> F,
    ) -> F::Output {
        Model::with_owner(self, |s| &s.model, make)
    }

    fn input_and_memory(&self) -> (Input, balance::Memory) {
        self.model.with(InputNow(self))
    }

    /// [`Simulator::input_and_memory`] on the concrete model, the state's outputs at zero input
    /// (`free`) given.
    #[inline(always)]
    fn input_with<M: BalanceModel>(&self, model: &M, free: &Outputs) -> (Input, balance::Memory) {
        let p = &self.params;
        let mut memory = self.memory;
        let caps = self.model.kind().capabilities();
        let mut u = match self.control {
            Control::Strategy(_) => {
                let law = &self.limits.law;
                let (u, m) = balance::control(model, p, law, &self.state, free, self.memory);
                memory = m;
                u
            }
            Control::External => Input {
                cop: self.external.cop.clamp(p.cop_min(), p.cop_max()),
                tau_w: if caps.flywheel {
                    self.external.tau_w.clamp(-p.tau_max, p.tau_max)
                } else {
                    0.0
                },
                zdd: if caps.height {
                    self.external.zdd.clamp(-p.zdd_max, p.zdd_max)
                } else {
                    0.0
                },
                push: 0.0,
            },
        };
        u.push = self.external.push;
        (u, memory)
    }

    /// The input applied during the last step.
    pub fn applied(&self) -> Input {
        self.applied
    }

    /// Outputs at the current state under the input that applies now.
    pub fn outputs(&self) -> Outputs {
        self.model.outputs(&self.state, &self.input_now())
    }

    /// Advances by `h` s: whole internal steps plus at most one partial step, ending exactly at
    /// the interval's end. The controller is sampled at the start of every internal step.
    pub fn advance(&mut self, h: f64) {
        self.advance_until_fall(h, |_| false);
    }

    /// [`Simulator::advance`], ending early, right after the internal step at which the run
    /// falls, if it had not fallen before and `ends(reason)` says the fall ends the run. Returns
    /// whether it ended early. The state is then exactly the one that whole internal steps from
    /// the start of the interval up to the fall give (what `advance(dt)` repeated gives).
    pub fn advance_until_fall(&mut self, h: f64, ends: impl Fn(FallReason) -> bool) -> bool {
        self.with_model(|sim| Advance { sim, h, ends })
    }

    /// [`Simulator::advance_until_fall`] on the concrete model.
    fn advance_with<M: BalanceModel>(
        &mut self,
        model: &M,
        h: f64,
        ends: impl Fn(FallReason) -> bool,
    ) -> bool {
        let (whole, rest) = split_interval(h, self.params.dt);
        // The clock at the interval's start, read only if a partial step needs the end.
        let start = self.steps;
        let was_fallen = self.monitor.fallen();
        let newly_ends = |m: &Monitor| match m.outcome {
            Outcome::Fallen { reason, .. } => !was_fallen && ends(reason),
            _ => false,
        };
        // The monitor's zero-input outputs of a state are the controller's too: computed once.
        let mut free = model.outputs(&self.state, &Input::default());
        if whole == 1 {
            // The usual FMI step (h = dt) out of the loop: the loop's set-up (the loads of what
            // stays fixed over its steps) costs more than one step saves from it.
            free = self.one_step(model, &free);
            if newly_ends(&self.monitor) {
                return true;
            }
        } else {
            for _ in 0..whole {
                free = self.whole_step(model, &free);
                if newly_ends(&self.monitor) {
                    return true;
                }
            }
        }
        if rest > 0.0 {
            let end = self.time_after(start) + h;
            self.step_with(model, rest, &free);
            self.t0 = end;
            self.steps = 0;
            self.assess_with(model);
        }
        false
    }

    /// [`Simulator::whole_step`] as a call of its own, for an interval of one step.
    #[inline(never)]
    fn one_step<M: BalanceModel>(&mut self, model: &M, free: &Outputs) -> Outputs {
        self.whole_step(model, free)
    }

    /// One internal step of `dt` and the monitor after it; returns the new state's zero-input
    /// outputs, given the current state's (`free`). Inlined into its loops: the controller,
    /// RK4 and the monitor then share registers and the limits loaded once per loop.
    #[inline(always)]
    fn whole_step<M: BalanceModel>(&mut self, model: &M, free: &Outputs) -> Outputs {
        self.step_with(model, self.params.dt, free);
        self.steps += 1;
        self.assess_with(model)
    }

    /// Takes internal steps while the outcome is [`Outcome::Running`], at most `max_steps`: what
    /// `advance(dt)` repeated under that condition does, with the thresholds and the model's
    /// dispatch settled once for the whole run. Returns the steps taken.
    pub fn advance_while_running(&mut self, max_steps: u64) -> u64 {
        self.with_model(|sim| WhileRunning { sim, max_steps })
    }

    #[inline(always)]
    fn step_with<M: BalanceModel>(&mut self, model: &M, h: f64, free: &Outputs) {
        let (u, memory) = self.input_with(model, free);
        self.memory = memory;
        if matches!(self.control, Control::External) {
            let e = self.external;
            let clamped = (u.cop != e.cop) as u64
                + (u.tau_w != e.tau_w && e.tau_w != 0.0) as u64
                + (u.zdd != e.zdd && e.zdd != 0.0) as u64;
            self.monitor.clamped_inputs += clamped;
        }
        let m = &mut self.monitor;
        m.peak_cop = m.peak_cop.max(u.cop.abs());
        m.peak_torque = m.peak_torque.max(u.tau_w.abs());
        m.peak_zdd = m.peak_zdd.max(u.zdd.abs());
        self.applied = u;
        self.state = rk4(model, &self.state, &u, h);
        // A run at rest decays towards zero; flushing far below any physical resolution keeps
        // the state out of subnormal numbers, which cost 10-100x per operation. (Only the
        // model's own states: the derivative leaves the rest of the vector at zero.)
        for v in self.state.iter_mut().take(model.states().len()) {
            // A select, not a branch: the same values, fewer instructions.
            *v = if v.abs() < FLUSH_BELOW { 0.0 } else { *v };
        }
    }

    /// Updates the monitor for the current state.
    fn assess(&mut self) {
        self.with_model(Assess);
    }

    /// Updates the monitor for the current state on the concrete model; returns the state's
    /// outputs at zero input, which the next step's controller needs.
    #[inline(always)]
    fn assess_with<M: BalanceModel>(&mut self, model: &M) -> Outputs {
        let (p, lim) = (&self.params, &self.limits);
        let o = model.outputs(&self.state, &self.applied);
        let free = model.outputs(&self.state, &Input::default());
        let layout = model.layout();
        self.monitor.peak_theta = self.monitor.peak_theta.max(o.theta_w.abs());
        let xi = balance::capture_point_of(model, &free, lim.hip_free);
        let dz = layout.height.map_or(0.0, |i| self.state[i]);

        // The model's own states (the rest of the vector stays zero, see `rk4`).
        let own = model.states().len();
        let fall = if !self.state.iter().take(own).all(|v| v.is_finite()) {
            Some(FallReason::NotFinite)
        } else if layout.flywheel.is_some() && o.theta_w.abs() > lim.theta {
            Some(FallReason::FlywheelAngleLimit)
        } else if dz < lim.height.0 || dz > lim.height.1 {
            Some(FallReason::HeightRange)
        } else if xi > lim.reach.1 || xi < lim.reach.0 {
            Some(FallReason::CapturePointBeyondReach)
        } else if (o.x - lim.foot_centre).abs() > lim.com_far {
            Some(FallReason::ComFarOutsideFoot)
        } else {
            None
        };
        if let Some(reason) = fall {
            self.monitor.at_rest = false;
            if !self.monitor.fallen() {
                self.monitor.outcome = Outcome::Fallen {
                    time: self.time(),
                    reason,
                };
            }
            return free;
        }
        let x_sys = o.x;
        let tol = p.rest_tol;
        let at_rest = o.xd.abs() <= tol
            && (x_sys - o.cmp).abs() <= lim.rest_x
            && (lim.rest_xi.0..=lim.rest_xi.1).contains(&xi)
            && (lim.foot.0..=lim.foot.1).contains(&x_sys)
            && (layout.flywheel.is_none() || o.theta_w_dot.abs() <= tol)
            && (layout.height.is_none() || o.zd.abs() <= tol);
        self.monitor.at_rest = at_rest && !self.monitor.fallen();
        if self.monitor.at_rest && matches!(self.monitor.outcome, Outcome::Running) {
            self.monitor.outcome = Outcome::Recovered { time: self.time() };
        }
        free
    }
}

/// The fall and rest thresholds of [`Simulator::assess_with`], fixed for a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Limits {
    /// Whether the capture point is the hip-free one.
    hip_free: bool,
    /// The controller's fixed numbers (for external control: those of every strategy, which
    /// the reach and rest thresholds use).
    law: balance::Law,
    /// The capture-point interval of the rest criterion: the holdable one, widened by 1e-12.
    rest_xi: (f64, f64),
    /// The foot (the CoP range), m.
    foot: (f64, f64),
    /// The foot's centre, m.
    foot_centre: f64,
    /// The capture-point interval beyond which the run has fallen.
    reach: (f64, f64),
    /// The height-excursion range, with its tolerance.
    height: (f64, f64),
    /// The flywheel angle limit, with its tolerance.
    theta: f64,
    /// How far from the foot centre the COM may go.
    com_far: f64,
    /// The rest tolerance on `|x - CMP|`.
    rest_x: f64,
}

impl Limits {
    /// The thresholds of a run of `model` built from `p` under `control`.
    pub(crate) fn of(model: &Model, p: &Params, control: Control) -> Limits {
        let (set, hip_free) = match control {
            Control::Strategy(set) => (set, set.hip),
            Control::External => (
                StrategySet {
                    ankle: true,
                    hip: true,
                    height: true,
                },
                true,
            ),
        };
        let law = balance::Law::new(model, p, set);
        let (lo, hi) = law.holdable;
        let lipm = model.lipm();
        let reach = reach_margin(model.kind(), p, control, law.mg);
        Limits {
            hip_free,
            law,
            rest_xi: (lo - 1e-12, hi + 1e-12),
            foot: (p.cop_min(), p.cop_max()),
            foot_centre: p.foot_centre(),
            reach: (lo - reach, hi + reach),
            height: (p.z_min - p.zc - 1e-9, p.z_max - p.zc + 1e-9),
            theta: p.theta_max + 1e-7,
            com_far: 0.25 + 0.5 * p.foot_length,
            rest_x: p.rest_tol / lipm.omega,
        }
    }
}

/// How far beyond the foot the capture point may be before no actuator can bring it back.
/// `mg` is the weight of the model's LIPM equivalent, N.
fn reach_margin(kind: ModelKind, p: &Params, control: Control, mg: f64) -> f64 {
    let (hip, height) = match control {
        Control::Strategy(s) => (s.hip, s.height),
        Control::External => (true, true),
    };
    let caps = kind.capabilities();
    let mut margin = 1e-9;
    if hip && caps.flywheel {
        margin += p.tau_max / mg;
    }
    if height && caps.height {
        margin += 0.01;
    }
    if !kind.info().linear {
        margin += NONLINEAR_REACH_MARGIN;
    }
    margin
}

/// [`Simulator::input_and_memory`] as [`WithModel`] code.
struct InputNow<'a>(&'a Simulator);

impl WithModel for InputNow<'_> {
    type Output = (Input, balance::Memory);
    fn call<M: BalanceModel>(self, model: &M) -> Self::Output {
        let free = model.outputs(&self.0.state, &Input::default());
        self.0.input_with(model, &free)
    }
}

/// [`Simulator::advance_until_fall`] as [`WithModel`] code.
struct Advance<'a, E> {
    sim: &'a mut Simulator,
    h: f64,
    ends: E,
}

impl<E: Fn(FallReason) -> bool> WithModel for Advance<'_, E> {
    type Output = bool;
    fn call<M: BalanceModel>(self, model: &M) -> bool {
        self.sim.advance_with(model, self.h, self.ends)
    }
}

/// [`Simulator::advance_while_running`] as [`WithModel`] code.
struct WhileRunning<'a> {
    sim: &'a mut Simulator,
    max_steps: u64,
}

impl WithModel for WhileRunning<'_> {
    type Output = u64;
    fn call<M: BalanceModel>(self, model: &M) -> u64 {
        let sim = self.sim;
        let mut free = model.outputs(&sim.state, &Input::default());
        let mut taken = 0;
        while taken < self.max_steps && matches!(sim.monitor.outcome, Outcome::Running) {
            free = sim.whole_step(model, &free);
            taken += 1;
        }
        taken
    }
}

/// [`Simulator::assess`] as [`WithModel`] code.
struct Assess<'a>(&'a mut Simulator);

impl WithModel for Assess<'_> {
    type Output = Outputs;
    fn call<M: BalanceModel>(self, model: &M) -> Outputs {
        self.0.assess_with(model)
    }
}

/// Why a simulator could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// Bad parameters.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A strategy the model cannot use.
    #[error(transparent)]
    Strategy(#[from] StrategyError),
    /// A non-finite initial condition.
    #[error(transparent)]
    Input(#[from] InputError),
}

/// One sample of a run, as handed to observers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Simulation time, s.
    pub time: f64,
    /// Outputs at that time.
    pub outputs: Outputs,
    /// Input applied from that time on.
    pub input: Input,
    /// Whether the recovery criterion holds.
    pub at_rest: bool,
    /// Whether the run has fallen.
    pub fallen: bool,
}

impl Sample {
    /// All zero: the room a sample is then made in ([`Simulator::sample_into`]).
    pub const EMPTY: Sample = Sample {
        time: 0.0,
        outputs: Outputs {
            x: 0.0,
            xd: 0.0,
            z: 0.0,
            zd: 0.0,
            zmp: 0.0,
            cp: 0.0,
            cmp: 0.0,
            theta_w: 0.0,
            theta_w_dot: 0.0,
        },
        input: Input {
            cop: 0.0,
            tau_w: 0.0,
            zdd: 0.0,
            push: 0.0,
        },
        at_rest: false,
        fallen: false,
    };
}

/// Receives every sample of a run (CSV writers, telemetry publishers, test probes).
pub trait Observer {
    /// Called once per internal step, starting at the initial state (by the default
    /// [`Observer::on_sample_of`]).
    fn on_sample(&mut self, sample: &Sample);
    /// Takes the current sample of `sim`, as [`Observer::on_sample`] does (the run loops call
    /// this one). An observer that keeps samples overrides it to make the sample where it
    /// keeps them ([`Simulator::sample_into`]), since copying a sample only just written makes
    /// the simulation thread wait (measured in BENCHMARKS.md, sixth round).
    fn on_sample_of(&mut self, sim: &Simulator) {
        self.on_sample(&sim.sample());
    }
    /// Whether samples should be taken at all: a sample costs an evaluation of
    /// the controller and the outputs, which a run nobody watches skips.
    fn wants_samples(&self) -> bool {
        true
    }
}

/// An observer that discards everything.
pub struct NoObserver;

impl Observer for NoObserver {
    fn on_sample(&mut self, _: &Sample) {}
    fn wants_samples(&self) -> bool {
        false
    }
}

/// The result of one study run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RunResult {
    /// Final outcome (`Running` means the horizon was reached).
    pub outcome: Outcome,
    /// Monitor at the end (peaks).
    pub monitor: Monitor,
}

impl RunResult {
    /// Whether the run recovered (and did not fall).
    pub fn recovered(&self) -> bool {
        matches!(self.outcome, Outcome::Recovered { .. })
    }
}

/// Runs from `(x0, xd0)` under `set` until recovered, fallen or `params.horizon`.
pub fn run_case(
    kind: ModelKind,
    params: &Params,
    set: StrategySet,
    x0: f64,
    xd0: f64,
    observer: &mut dyn Observer,
) -> Result<RunResult, SetupError> {
    let mut sim = Simulator::new(kind, *params, Control::Strategy(set), x0, xd0, 0.0)?;
    let max_steps = (params.horizon / params.dt).ceil() as u64;
    if observer.wants_samples() {
        for _ in 0..=max_steps {
            observer.on_sample_of(&sim);
            if !matches!(sim.monitor.outcome, Outcome::Running) {
                break;
            }
            sim.advance(params.dt);
        }
    } else {
        // The same steps, unwatched: no sample is made.
        sim.advance_while_running(max_steps + 1);
    }
    Ok(RunResult {
        outcome: sim.monitor.outcome,
        monitor: sim.monitor,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Initial velocities that recover and that fall, for every model under its full strategy.
    fn cases() -> Vec<Simulator> {
        let p = Params::default();
        let mut sims = Vec::new();
        for kind in ModelKind::ALL {
            let caps = kind.capabilities();
            let set = StrategySet {
                ankle: true,
                hip: caps.flywheel,
                height: caps.height,
            };
            for xd0 in [0.05, 0.3, 0.5, 0.8] {
                let sim = Simulator::new(kind, p, Control::Strategy(set), 0.0, xd0, 0.0);
                sims.push(sim.expect("default parameters"));
            }
        }
        sims
    }

    #[test]
    fn unwatched_runs_take_the_steps_one_step_advances_take() {
        for start in cases() {
            let (mut fast, mut slow) = (start, start);
            let taken = fast.advance_while_running(3000);
            let mut n = 0;
            while n < 3000 && matches!(slow.monitor.outcome, Outcome::Running) {
                slow.advance(slow.params.dt);
                n += 1;
            }
            assert_eq!((taken, fast), (n, slow), "{}", start.model.kind());
        }
    }

    #[test]
    fn a_step_that_ends_at_a_fall_stops_where_whole_steps_reach_it() {
        let mut falls = 0;
        // (A run fallen from the start is not stepped: units end it before advancing.)
        for start in cases().into_iter().filter(|s| !s.monitor.fallen()) {
            let mut long = start;
            let ended = long.advance_until_fall(2.0, |_| true);
            let mut short = start;
            while !short.monitor.fallen() && short.time() < start.time() + 2.0 - 1e-9 {
                short.advance(short.params.dt);
            }
            if ended {
                falls += 1;
                assert!(short.monitor.fallen());
            }
            assert_eq!(long, short, "{}", start.model.kind());
        }
        assert!(falls >= 3, "{falls} of the runs fell during the step");
    }
}
