//! The walking controller: state machine, footstep plan, ZMP reference, preview control,
//! stabiliser and recovery, swing foot and IK, from a measured plant state to a plant command.
//!
//! It knows nothing about the plant's internals: [`WalkingController::tick`] takes a
//! [`PlantState`] (measured or estimated, world frame) and returns a [`PlantCommand`] (CoP and
//! flywheel torques, world frame). Time is passed in; the controller advances its cart-table to
//! each new time first, so calling `tick` twice at the same time on copies gives the same result.

use std::sync::Arc;

use super::com_analytic::bounded_capture_point;
use super::config::EngineConfig;
use super::error::EngineError;
use super::footsteps::{
    recovery_foothold, validate_step, ClampReport, Foothold, FootstepPlan, Step, StepLimits,
    PLAN_LEN,
};
use super::ik::{LegGeometry, LegJoints};
use super::plant::{PlantCommand, PlantState};
use super::preview::{PreviewAxis, PreviewDesign, PreviewGains};
use super::recovery::{
    hip_lock_torque, hip_torque, residual_at_touchdown, HipServo, Strategy, StrategyEvent,
};
use super::state_machine::{PhaseDurations, StateMachine, Transition, WalkState};
use super::support::{Foot, FootShape, SupportPolygon, Vec2};
use super::swing::SwingTrajectory;
use super::zmp::{TimelineInput, ZmpTimeline};
use crate::model::{BalanceModel, Input, State};
use crate::models::Model;
use crate::params::Params;

/// A command to the walking engine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Start walking (from Idle: Initialize, then steps); cancels a pending stop.
    Start,
    /// Stop: the next free step closes the feet side by side, then Idle.
    Stop,
    /// Walk with these step lengths and durations (checked and clamped against the limits).
    Walk(Step),
    /// Walk at this velocity (m/s, world x forward, y left) with the current step durations:
    /// `L_sx = vx (T_ss + T_ds)`, `L_sy = vy (T_ss + T_ds)`.
    Velocity {
        /// Forward velocity, m/s.
        vx: f64,
        /// Leftward velocity, m/s.
        vy: f64,
    },
}

/// What the controller computed at its last tick (world frame, m, s, rad, N m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerOutputs {
    /// State-machine state.
    pub state: WalkState,
    /// Strategy in use.
    pub strategy: Strategy,
    /// Reference ZMP of Eq. 3 now, m.
    pub zmp_ref: [f64; 2],
    /// ZMP of the preview controller's cart-table now, m.
    pub zmp_preview: [f64; 2],
    /// Reference COM position (cart-table), m.
    pub com_ref: [f64; 2],
    /// Reference COM velocity, m/s.
    pub com_ref_vel: [f64; 2],
    /// Reference capture point, m.
    pub cp_ref: [f64; 2],
    /// Measured capture point `x + xd/omega`, m.
    pub cp: [f64; 2],
    /// CoP commanded (inside the support polygon), m.
    pub cop: [f64; 2],
    /// Flywheel torques commanded, N m.
    pub tau: [f64; 2],
    /// Ankle positions `[x, y, z]` of the left and right foot, m.
    pub feet: [[f64; 3]; 2],
    /// Swing-foot ankle position, m (the last swing foot's position when not swinging).
    pub swing: [f64; 3],
    /// Whether a foot is swinging.
    pub swinging: bool,
    /// Which foot swings (or swung last).
    pub swing_foot: Foot,
    /// Commanded joint angles of the left and right leg, rad.
    pub joints: [LegJoints; 2],
    /// Whether each leg's IK target was reachable.
    pub ik_reachable: [bool; 2],
    /// The next [`PLANNED_FOOTHOLDS`] footholds of the plan, `[x, y]`, m: the first is where
    /// the swing foot lands (after a recovery step re-aims, the re-aimed one). Past the plan's
    /// end, and in Idle, they repeat the last foothold there is (drawn as nothing new).
    pub planned: [[f64; 2]; PLANNED_FOOTHOLDS],
}

/// How many footholds ahead the controller reports (`plan.<k>.x`, `plan.<k>.y`): a step and a
/// half of walking is what a person watching a recovery looks ahead at.
pub const PLANNED_FOOTHOLDS: usize = 3;

/// The planned footholds as variable names call them, nearest first (`plan.next.x`: where the
/// swing foot lands).
pub const PLANNED_NAMES: [&str; PLANNED_FOOTHOLDS] = ["next", "second", "third"];

/// Commands waiting for the next tick: start/stop (the last one wins) and a validated step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PendingCommands {
    /// `Some(true)` start, `Some(false)` stop.
    pub run: Option<bool>,
    /// A validated walking command.
    pub walk: Option<Step>,
}

/// The walking controller. Plain data plus shared immutable preview gains.
#[derive(Debug, Clone, PartialEq)]
pub struct WalkingController {
    /// Engine configuration.
    pub config: EngineConfig,
    /// Core parameters (robot, limits, gains, dt).
    pub params: Params,
    /// Preview gains (derived from `config` and `params`; shared, never mutated).
    pub gains: Arc<PreviewGains>,
    /// Natural frequency the controller uses, 1/s.
    pub omega: f64,
    /// Mass that turns flywheel torque into a CMP shift, kg.
    pub mass: f64,
    /// Flywheel angular acceleration per unit torque, 1/(kg m^2); 0 without a flywheel.
    pub hip_accel: f64,
    /// Whether the hip must be held by a lock servo when the hip strategy is off.
    pub hip_lock: bool,
    /// State machine.
    pub sm: StateMachine,
    /// Footstep plan (meaningful outside Idle).
    pub plan: FootstepPlan,
    /// Current walking command.
    pub command: Step,
    /// A stop has been planned.
    pub stop_pending: bool,
    /// Ankle positions of the left and right foot, m.
    pub feet: [[f64; 3]; 2],
    /// Midpoint of the feet when standing, m.
    pub stand_point: Vec2,
    /// Current (or last) swing trajectory.
    pub swing: SwingTrajectory,
    /// Which foot swings.
    pub swing_foot: Foot,
    /// Whether a foot is swinging.
    pub swinging: bool,
    /// Preview controller per axis.
    pub preview: [PreviewAxis; 2],
    /// Time of the last preview instant, s.
    pub last_preview: f64,
    /// Time of the next preview instant, s.
    pub next_preview: f64,
    /// Time of the last tick, s.
    pub last_time: f64,
    /// Strategy in use.
    pub strategy: Strategy,
    /// The current step was re-aimed by the step strategy.
    pub step_latched: bool,
    /// Last strategy change.
    pub last_event: StrategyEvent,
    /// Number of strategy changes.
    pub events: u64,
    /// Number of clamp reports (commands or plans a limit changed).
    pub clamps: u64,
    /// Last clamp report.
    pub last_clamp: ClampReport,
    /// Outputs of the last tick.
    pub out: ControllerOutputs,
}

/// Flywheel acceleration per unit torque of a model at rest (0 without a flywheel).
fn flywheel_accel(model: &Model) -> f64 {
    let Some(fi) = model.layout().flywheel else {
        return 0.0;
    };
    let s = State::zeros();
    let a0 = model.derivative(&s, &Input::default())[fi + 1];
    let a1 = model.derivative(
        &s,
        &Input {
            tau_w: 1.0,
            ..Input::default()
        },
    )[fi + 1];
    a1 - a0
}

impl WalkingController {
    /// A standing controller with the feet either side of `stand_point` at time `t0`.
    pub fn new(
        config: EngineConfig,
        params: Params,
        stand_point: Vec2,
        t0: f64,
    ) -> Result<Self, EngineError> {
        params.validate()?;
        config.validate(&params)?;
        let model = Model::new(config.model, &params)?;
        let lipm = model.lipm();
        let hip_accel = flywheel_accel(&model);
        let omega = if config.recovery.hip && hip_accel > 0.0 {
            lipm.omega
        } else {
            lipm.omega_locked
        };
        let gains = Arc::new(PreviewGains::new(Self::design(&config, &params, omega))?);
        let half = 0.5 * config.foot_separation;
        let feet = [
            [stand_point.x, stand_point.y + half, 0.0],
            [stand_point.x, stand_point.y - half, 0.0],
        ];
        let command = config.default_step();
        let first = Foothold {
            foot: Foot::Left,
            pos: Vec2::new(feet[0][0], feet[0][1]),
        };
        let (plan, _) = FootstepPlan::new(
            first,
            command,
            config.foot_separation,
            &config.limits(),
            false,
        );
        let preview = [
            PreviewAxis::at_rest(stand_point.x),
            PreviewAxis::at_rest(stand_point.y),
        ];
        let mut c = Self {
            config,
            params,
            gains,
            omega,
            mass: lipm.mass,
            hip_accel,
            hip_lock: config.model.info().relative_hip,
            sm: StateMachine {
                origin: t0,
                ..StateMachine::default()
            },
            plan,
            command,
            stop_pending: false,
            feet,
            stand_point,
            swing: SwingTrajectory::default(),
            swing_foot: Foot::Right,
            swinging: false,
            preview,
            last_preview: t0,
            next_preview: t0,
            last_time: t0,
            strategy: Strategy::None,
            step_latched: false,
            last_event: StrategyEvent::default(),
            events: 0,
            clamps: 0,
            last_clamp: ClampReport::default(),
            out: ControllerOutputs::default(),
        };
        c.swing.target = Vec2::new(feet[1][0], feet[1][1]);
        c.out.feet = feet;
        c.out.swing = feet[1];
        Ok(c)
    }

    /// The preview design for a configuration: cart-table height `g / omega^2`.
    pub fn design(config: &EngineConfig, params: &Params, omega: f64) -> PreviewDesign {
        PreviewDesign {
            dt: config.preview_dt,
            z_c: params.g / (omega * omega),
            g: params.g,
            horizon: config.preview_horizon,
            q_e: config.preview_qe,
            q_x: 0.0,
            r: config.preview_r,
        }
    }

    fn limits(&self) -> StepLimits {
        self.config.limits()
    }

    fn note(&mut self, report: ClampReport, context: &str) {
        if report.any() {
            report.warn(context);
            self.clamps += 1;
            self.last_clamp = report;
        }
    }

    /// Applies a command now and returns what the limits changed (also logged and counted).
    pub fn command(&mut self, cmd: Command) -> ClampReport {
        match cmd {
            Command::Start => {
                match self.sm.state {
                    WalkState::Idle => self.sm.start_pending = true,
                    _ if self.stop_pending => {
                        self.stop_pending = false;
                        let r = self.replan(false);
                        self.note(r, "restart plan");
                    }
                    _ => {}
                }
                ClampReport::default()
            }
            Command::Stop => {
                match self.sm.state {
                    WalkState::Idle => self.sm.start_pending = false,
                    _ if !self.stop_pending && !self.plan.closing => {
                        self.stop_pending = true;
                        self.replan(true);
                    }
                    _ => {}
                }
                ClampReport::default()
            }
            Command::Walk(step) => self.set_walk(step),
            Command::Velocity { vx, vy } => {
                let t = self.command.period();
                self.set_walk(Step {
                    l_sx: vx * t,
                    l_sy: vy * t,
                    t_ss: self.command.t_ss,
                    t_ds: self.command.t_ds,
                })
            }
        }
    }

    fn set_walk(&mut self, requested: Step) -> ClampReport {
        let (step, report) = validate_step(requested, &self.limits());
        self.note(report, "walk command");
        if let Some(step) = step {
            self.command = step;
            if self.sm.state != WalkState::Idle && !self.stop_pending {
                let r = self.replan(false);
                self.note(r, "footstep plan");
            }
        }
        report
    }

    /// Re-plans the steps not yet begun from the current command.
    fn replan(&mut self, stopping: bool) -> ClampReport {
        let (timing_first, first) = match self.sm.state {
            WalkState::Initialize => (0, 1),
            _ => (1, 2),
        };
        for k in timing_first..first.min(self.plan.len) {
            self.plan.steps[k].t_ss = self.command.t_ss;
            self.plan.steps[k].t_ds = self.command.t_ds;
        }
        let (w, limits) = (self.config.foot_separation, self.limits());
        self.plan
            .replan_from(first, self.command, w, &limits, stopping)
    }

    /// Applies queued commands (used by the engine at the start of a tick).
    pub fn apply_pending(&mut self, pending: &PendingCommands) {
        if let Some(step) = pending.walk {
            self.command(Command::Walk(step));
        }
        match pending.run {
            Some(true) => {
                self.command(Command::Start);
            }
            Some(false) => {
                self.command(Command::Stop);
            }
            None => {}
        }
    }

    /// The support polygon now: the stance foot in single support, both feet otherwise.
    pub fn support_polygon(&self) -> SupportPolygon {
        let shape = FootShape::from_params(&self.params);
        let xy = |f: [f64; 3]| Vec2::new(f[0], f[1]);
        match self.sm.state {
            WalkState::SingleSupport => SupportPolygon::single(&shape, self.plan.footholds[0].pos),
            _ => SupportPolygon::double(&shape, xy(self.feet[0]), xy(self.feet[1])),
        }
    }

    /// Pivot of the plant models: the stance ankle while walking, between the feet in Idle.
    pub fn anchor(&self) -> [f64; 2] {
        match self.sm.state {
            WalkState::Idle => self.stand_point.to_array(),
            _ => self.plan.footholds[0].pos.to_array(),
        }
    }

    /// The foot the estimator's leg kinematics starts from, and its ankle position.
    pub fn kinematic_foot(&self) -> (Foot, [f64; 3]) {
        let foot = match self.sm.state {
            WalkState::Idle => Foot::Left,
            _ => self.plan.footholds[0].foot,
        };
        (foot, self.feet[foot.index()])
    }

    /// The leg geometry of the IK.
    pub fn leg(&self) -> LegGeometry {
        LegGeometry {
            thigh: self.params.l_thigh,
            shin: self.params.l_shin,
            knee_max: self.config.knee_max,
            roll_max: self.config.roll_max,
        }
    }

    fn transitions(&mut self, now: f64) {
        for _ in 0..4 {
            let d = PhaseDurations {
                t_init: self.config.t_init,
                t_ss: self.plan.steps[0].t_ss,
                t_ds: self.plan.steps[0].t_ds,
                closing: self.plan.is_closing_step(0),
            };
            let Some(transition) = self.sm.update(now, &d) else {
                break;
            };
            match transition {
                Transition::Started => self.on_start(),
                Transition::LiftOff => self.begin_swing(),
                Transition::NextStep => {
                    let (w, limits) = (self.config.foot_separation, self.limits());
                    let r = self.plan.advance(self.command, w, &limits);
                    self.note(r, "footstep plan");
                    self.step_latched = false;
                    self.begin_swing();
                }
                Transition::TouchDown => {
                    let t = self.swing.target;
                    self.feet[self.swing_foot.index()] = [t.x, t.y, 0.0];
                    self.swinging = false;
                }
                Transition::Stopped => {
                    self.stand_point = Vec2::new(self.feet[0][0], self.feet[0][1])
                        .midpoint(Vec2::new(self.feet[1][0], self.feet[1][1]));
                    self.stop_pending = false;
                    self.step_latched = false;
                }
            }
        }
    }

    fn on_start(&mut self) {
        // Step away from the side the walk goes to: the far foot supports first.
        let support = if self.command.l_sy > 0.0 {
            Foot::Right
        } else {
            Foot::Left
        };
        let f = self.feet[support.index()];
        let first = Foothold {
            foot: support,
            pos: Vec2::new(f[0], f[1]),
        };
        let (w, limits) = (self.config.foot_separation, self.limits());
        let (plan, r) = FootstepPlan::new(first, self.command, w, &limits, false);
        self.plan = plan;
        self.stop_pending = false;
        self.note(r, "footstep plan");
        self.stand_point = Vec2::new(self.feet[0][0], self.feet[0][1])
            .midpoint(Vec2::new(self.feet[1][0], self.feet[1][1]));
    }

    fn begin_swing(&mut self) {
        self.swing_foot = self.plan.footholds[0].foot.other();
        let f = self.feet[self.swing_foot.index()];
        let from = Vec2::new(f[0], f[1]);
        let to = if self.plan.len >= 2 {
            self.plan.footholds[1].pos
        } else {
            from
        };
        self.swing =
            SwingTrajectory::new(from, to, self.plan.steps[0].t_ss, self.config.step_height);
        self.swinging = true;
    }

    fn preview_update(&mut self, timeline: &ZmpTimeline, now: f64) {
        let gains = &*self.gains;
        let dt = gains.design.dt;
        let mut sampler = timeline.sampler();
        let r0 = sampler.sample(0.0);
        let mut prev = r0;
        let mut sum = [0.0; 2];
        for (j, g) in gains.preview.iter().enumerate() {
            let r = sampler.sample((j + 1) as f64 * dt);
            sum[0] += g * (r.x - prev.x);
            sum[1] += g * (r.y - prev.y);
            prev = r;
        }
        for (i, (axis, s)) in self.preview.iter_mut().zip(sum).enumerate() {
            axis.control(gains, r0.axis(i), s);
        }
        self.last_preview = now;
        self.next_preview += dt;
        if self.next_preview <= now + 1e-9 {
            self.next_preview = now + dt;
        }
    }

    /// One control tick at engine time `now` from the measured state: returns the command for
    /// the interval that starts now.
    pub fn tick(&mut self, now: f64, meas: &PlantState) -> PlantCommand {
        let h = now - self.last_time;
        if h > 0.0 {
            for p in self.preview.iter_mut() {
                p.propagate(h);
            }
        }
        self.last_time = now;
        self.transitions(now);
        let timer = self.sm.timer(now);
        let timeline = ZmpTimeline::build(&TimelineInput {
            state: self.sm.state,
            timer,
            t_init: self.config.t_init,
            stand_point: self.stand_point,
            plan: &self.plan,
        });
        if now >= self.next_preview - 1e-9 {
            self.preview_update(&timeline, now);
        }
        let design = self.gains.design;
        let w = self.omega;
        let k = self.params.k_dcm;
        let recovery = self.config.recovery;
        let mut p_ref = [0.0; 2];
        let mut xi_ref = [0.0; 2];
        let mut xi = [0.0; 2];
        let mut e = [0.0; 2];
        let mut p_des = [0.0; 2];
        for i in 0..2 {
            let a = &self.preview[i];
            p_ref[i] = a.zmp(&design);
            xi_ref[i] = a.x[0] + a.x[1] / w;
            xi[i] = meas.pos[i] + meas.vel[i] / w;
            e[i] = xi[i] - xi_ref[i];
            p_des[i] = if recovery.ankle {
                p_ref[i] + (1.0 + k) * e[i]
            } else {
                p_ref[i]
            };
        }
        let polygon = self.support_polygon();
        let demand = Vec2::from_array(p_des);
        let residual = demand - polygon.project(demand);
        let mg = self.mass * self.params.g;
        let mut tau = [0.0; 2];
        let mut hip_used = false;
        if self.hip_accel > 0.0 {
            let servo = HipServo {
                tau_max: self.params.tau_max,
                theta_max: self.params.theta_max,
                accel_per_torque: self.hip_accel,
                return_omega: self.params.return_omega,
            };
            for (i, t) in tau.iter_mut().enumerate() {
                let (theta, rate) = (meas.flywheel[i], meas.flywheel_rate[i]);
                if recovery.hip {
                    let hip =
                        hip_torque(&servo, mg * residual.axis(i), theta, rate, self.params.dt);
                    *t = hip.tau;
                    hip_used |= hip.recovering;
                } else if self.hip_lock {
                    *t = hip_lock_torque(self.hip_accel, theta, rate, self.params.dt);
                }
            }
        }
        let cop = polygon.project(demand - Vec2::from_array(tau) * (1.0 / mg));
        if recovery.step && self.sm.state == WalkState::SingleSupport {
            self.step_strategy(now, timer, &timeline, xi, meas, cop, tau);
        }
        let strategy = if self.step_latched {
            Strategy::Step
        } else if hip_used {
            Strategy::Hip
        } else if recovery.ankle {
            Strategy::Ankle
        } else {
            Strategy::None
        };
        if strategy != self.strategy {
            tracing::debug!(
                "t = {now:.3} s: strategy {} -> {}",
                self.strategy.name(),
                strategy.name()
            );
            self.last_event = StrategyEvent {
                time: now,
                from: self.strategy,
                to: strategy,
            };
            self.events += 1;
            self.strategy = strategy;
        }
        if self.swinging {
            self.feet[self.swing_foot.index()] = self.swing.sample(timer).pos;
        }
        self.fill_outputs(&timeline, xi, xi_ref, cop, tau, meas);
        PlantCommand {
            cop: cop.to_array(),
            tau,
            anchor: self.anchor(),
        }
    }

    /// The step strategy in single support (see [`super::recovery`]): compares the measured
    /// capture point with the bounded LIPM capture point of the planned ZMP, predicts the error
    /// at touch-down with the ankle (and, for the decision, the hip) pushing as far as they can,
    /// and moves the swing target so that the plan absorbs what is left.
    #[allow(clippy::too_many_arguments)]
    fn step_strategy(
        &mut self,
        now: f64,
        timer: f64,
        timeline: &ZmpTimeline,
        xi: [f64; 2],
        meas: &PlantState,
        cop: Vec2,
        tau: [f64; 2],
    ) {
        let t_left = self.plan.steps[0].t_ss - timer;
        if t_left < self.config.min_retarget_time || self.plan.len < 2 {
            return;
        }
        let w = self.omega;
        let dt = self.gains.design.dt;
        let mut sampler = timeline.sampler();
        let xi_plan = bounded_capture_point(
            |t| sampler.sample(t).to_array(),
            w,
            dt,
            self.config.preview_horizon,
        );
        let shape = FootShape::from_params(&self.params);
        let stance = self.plan.footholds[0];
        let r_now = timeline.at(0.0);
        let mg = self.mass * self.params.g;
        let hip_margin = if self.config.recovery.hip && self.hip_accel > 0.0 {
            self.params.tau_max / mg
        } else {
            0.0
        };
        let mut decide = [0.0; 2];
        let mut place = [0.0; 2];
        for i in 0..2 {
            let e = xi[i] - xi_plan[i];
            let (lo, hi) = shape.range(stance.pos, i);
            let ankle = match (self.config.recovery.ankle, e > 0.0) {
                (false, _) => 0.0,
                (true, true) => (hi - r_now.axis(i)).max(0.0),
                (true, false) => (r_now.axis(i) - lo).max(0.0),
            };
            decide[i] = residual_at_touchdown(e, w, t_left, ankle + hip_margin);
            // The hip's bang-bang must brake before its angle limit, so placement counts on the
            // ankle alone.
            place[i] = residual_at_touchdown(e, w, t_left, ankle);
        }
        if decide[0].abs().max(decide[1].abs()) <= self.config.step_threshold {
            return;
        }
        // Moving the next footholds by D moves the planned capture point at touch-down by
        // rho D: the double-support ramp still starts on the stance foot.
        let t_ds = self.plan.steps[0].t_ds;
        let rho = if t_ds > 0.0 {
            (1.0 - (-w * t_ds).exp()) / (w * t_ds)
        } else {
            1.0
        };
        let planned = self.plan.footholds[1];
        let desired = planned.pos + Vec2::from_array(place) * (1.0 / rho);
        let (foothold, report) =
            recovery_foothold(stance, self.swing_foot, desired, &self.limits());
        self.note(report, "recovery step");
        if (foothold.pos - planned.pos).norm() < 1e-4 {
            return;
        }
        self.plan.footholds[1] = foothold;
        let (width, limits) = (self.config.foot_separation, self.limits());
        let r = self
            .plan
            .replan_from(2, self.command, width, &limits, self.stop_pending);
        self.note(r, "footstep plan after a recovery step");
        self.swing.retarget(timer, foothold.pos);
        // Re-plan the COM from where it is: the reference restarts at the measured state.
        let since = now - self.last_preview;
        let w2 = w * w;
        for (i, axis) in self.preview.iter_mut().enumerate() {
            let cmp = cop.axis(i) + tau[i] / mg;
            axis.resync(meas.pos[i], meas.vel[i], w2 * (meas.pos[i] - cmp), since);
        }
        self.step_latched = true;
        tracing::debug!(
            "t = {now:.3} s: step strategy re-aims the {:?} foot to ({:.3}, {:.3})",
            self.swing_foot,
            foothold.pos.x,
            foothold.pos.y
        );
    }

    fn fill_outputs(
        &mut self,
        timeline: &ZmpTimeline,
        xi: [f64; 2],
        xi_ref: [f64; 2],
        cop: Vec2,
        tau: [f64; 2],
        meas: &PlantState,
    ) {
        let design = self.gains.design;
        let leg = self.leg();
        let mut joints = [LegJoints::default(); 2];
        let mut reach = [true; 2];
        for foot in [Foot::Left, Foot::Right] {
            let i = foot.index();
            let hip = [
                self.preview[0].x[0],
                self.preview[1].x[0] + foot.side() * self.config.hip_offset,
                meas.z,
            ];
            let f = self.feet[i];
            let sol = leg.inverse([f[0] - hip[0], f[1] - hip[1], f[2] - hip[2]]);
            joints[i] = sol.joints;
            reach[i] = sol.reachable;
        }
        let zmp_ref = timeline.at(0.0);
        self.out = ControllerOutputs {
            state: self.sm.state,
            strategy: self.strategy,
            zmp_ref: zmp_ref.to_array(),
            zmp_preview: [self.preview[0].zmp(&design), self.preview[1].zmp(&design)],
            com_ref: [self.preview[0].x[0], self.preview[1].x[0]],
            com_ref_vel: [self.preview[0].x[1], self.preview[1].x[1]],
            cp_ref: xi_ref,
            cp: xi,
            cop: cop.to_array(),
            tau,
            feet: self.feet,
            swing: self.feet[self.swing_foot.index()],
            swinging: self.swinging,
            swing_foot: self.swing_foot,
            joints,
            ik_reachable: reach,
            planned: self.planned_footholds(),
        };
    }

    /// `plan.footholds[1..=PLANNED_FOOTHOLDS]`, the last valid one repeated past the plan's end;
    /// in Idle (no plan) the stance feet.
    fn planned_footholds(&self) -> [[f64; 2]; PLANNED_FOOTHOLDS] {
        let len = self.plan.len.min(PLAN_LEN);
        std::array::from_fn(|k| {
            if self.sm.state == WalkState::Idle || len == 0 {
                let f = self.feet[k % 2];
                return [f[0], f[1]];
            }
            self.plan.footholds[(k + 1).min(len - 1)].pos.to_array()
        })
    }
}
