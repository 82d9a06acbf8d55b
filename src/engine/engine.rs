//! The walking engine: controller, plant (internal or external) and state estimator, stepped
//! with a fixed step `dt` (core `sim.dt`, default 1 ms).
//!
//! Time is `t0 + n dt` (after a partial step, the exact end of that interval becomes the new
//! `t0`). Invariant: between calls, [`WalkingEngine::plant_command`] is the command for the
//! interval that starts at [`WalkingEngine::time`], computed from the plant state at that time.
//! One engine step integrates the plant over `dt` with that command (internal plant), moves the
//! clock, checks for a fall and computes the next command. With an external plant the master
//! sets the plant state ([`WalkingEngine::set_plant_state`]) at the current time, which
//! recomputes the current command from it (the tick is replayed from a copy, so doing so
//! repeatedly is harmless), reads the command, integrates its plant and calls `advance`.
//!
//! Fallen (latched): the true state is not finite, the COM ground projection is more than
//! `fall_distance` from the support polygon, or a flywheel exceeds its angle limit. A fallen
//! engine freezes (time still advances, nothing moves), so its outputs stay finite.

use super::config::{EngineConfig, PlantKind};
use super::controller::{Command, ControllerOutputs, PendingCommands, WalkingController};
use super::error::EngineError;
use super::estimator::Estimator;
use super::footsteps::{validate_step, ClampReport, Step};
use super::plant::{InternalPlant, PlantCommand, PlantState};
use super::recovery::Strategy;
use super::state_machine::WalkState;
use super::support::Vec2;
use crate::integrate::split_interval;
use crate::models::Model;
use crate::params::Params;

/// Everything the engine reports at its current time (world frame: x forward, y left, z up;
/// m, m/s, rad, N m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EngineOutputs {
    /// Engine time, s.
    pub time: f64,
    /// True COM position `[x, y, z]`, m.
    pub com: [f64; 3],
    /// True COM velocity `[xd, yd, zd]`, m/s.
    pub com_vel: [f64; 3],
    /// COM position the controller used (estimate, or truth without the estimator), m.
    pub com_measured: [f64; 2],
    /// COM velocity the controller used, m/s.
    pub com_vel_measured: [f64; 2],
    /// Actual ZMP (= the CoP applied to the plant), m.
    pub zmp: [f64; 2],
    /// True capture point `x + xd/omega`, m.
    pub cp: [f64; 2],
    /// Controller outputs (state, strategy, references, feet, joints, commands).
    pub controller: ControllerOutputs,
    /// Fallen (latched).
    pub fallen: bool,
    /// Clamp reports so far (commands and plans changed by a limit, rejected commands).
    pub clamps: u64,
    /// Strategy changes so far.
    pub strategy_events: u64,
    /// Steps completed so far.
    pub steps_done: u64,
}

impl EngineOutputs {
    /// State-machine state.
    pub fn state(&self) -> WalkState {
        self.controller.state
    }

    /// Strategy in use.
    pub fn strategy(&self) -> Strategy {
        self.controller.strategy
    }
}

/// The plant side.
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(clippy::large_enum_variant)] // plain data kept inline so snapshots stay heap-free
pub enum Plant {
    /// Simulated inside the engine.
    Internal(InternalPlant),
    /// Outside: the last state the master set.
    External(PlantState),
}

/// What a tick replays from when the external plant state is set again at the same time.
#[derive(Debug, Clone, PartialEq)]
pub struct TickStart {
    /// Controller before the tick.
    pub controller: WalkingController,
    /// Estimator before the tick.
    pub estimator: Estimator,
    /// Commands the tick applied.
    pub pending: PendingCommands,
}

/// The walking engine. `Clone + PartialEq`; [`WalkingEngine::to_bytes`] and
/// [`WalkingEngine::from_bytes`] snapshot and restore it bit-exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct WalkingEngine {
    /// Controller.
    pub controller: WalkingController,
    /// Plant.
    pub plant: Plant,
    /// State estimator.
    pub estimator: Estimator,
    /// Commands waiting for the next tick.
    pub pending: PendingCommands,
    /// Replay point of the current tick (external plant only).
    pub tick_start: Option<TickStart>,
    /// Push force `[fx, fy]` on the COM, N (held until changed).
    pub push: [f64; 2],
    /// Time origin of the step counter, s.
    pub t0: f64,
    /// Whole steps since `t0`.
    pub steps: u64,
    /// Command for the interval starting now.
    pub command: PlantCommand,
    /// Fallen (latched).
    pub fallen: bool,
    /// Outputs now.
    pub outputs: EngineOutputs,
}

impl WalkingEngine {
    /// An engine standing at rest with the feet either side of the origin at time `t0` (s).
    pub fn new(config: EngineConfig, params: Params, t0: f64) -> Result<Self, EngineError> {
        if !t0.is_finite() {
            return Err(EngineError::NotFinite {
                name: "start time",
                value: t0,
            });
        }
        let controller = WalkingController::new(config, params, Vec2::default(), t0)?;
        let model = Model::new(config.model, &params)?;
        let anchor = controller.anchor();
        let internal = InternalPlant::new(model, [0.0, 0.0], anchor);
        let truth = internal.truth();
        let plant = match config.plant {
            PlantKind::Internal => Plant::Internal(internal),
            PlantKind::External => Plant::External(truth),
        };
        let estimator = Estimator::new(
            config.estimator_config(&params),
            config.noise_seed,
            truth.pos,
            truth.vel,
        );
        let mut engine = Self {
            controller,
            plant,
            estimator,
            pending: PendingCommands::default(),
            tick_start: None,
            push: [0.0; 2],
            t0,
            steps: 0,
            command: PlantCommand::default(),
            fallen: false,
            outputs: EngineOutputs::default(),
        };
        engine.control_now();
        Ok(engine)
    }

    /// Engine time, s.
    pub fn time(&self) -> f64 {
        self.t0 + self.steps as f64 * self.controller.params.dt
    }

    /// Queues a command for the next tick. Walking commands are checked now: the report says
    /// what the limits changed or whether the command was rejected (also logged with
    /// `tracing::warn!` and counted in the outputs).
    pub fn command(&mut self, cmd: Command) -> ClampReport {
        let limits = self.controller.config.limits();
        let step = match cmd {
            Command::Start => {
                self.pending.run = Some(true);
                return ClampReport::default();
            }
            Command::Stop => {
                self.pending.run = Some(false);
                return ClampReport::default();
            }
            Command::Walk(step) => step,
            Command::Velocity { vx, vy } => {
                let base = self.pending.walk.unwrap_or(self.controller.command);
                let t = base.period();
                Step {
                    l_sx: vx * t,
                    l_sy: vy * t,
                    ..base
                }
            }
        };
        let (checked, report) = validate_step(step, &limits);
        if report.any() {
            report.warn("walk command");
            self.controller.clamps += 1;
            self.controller.last_clamp = report;
            self.outputs.clamps = self.controller.clamps;
        }
        if let Some(s) = checked {
            self.pending.walk = Some(s);
        }
        report
    }

    /// Sets the push force `[fx, fy]` in N (world frame, on the COM), held until changed.
    /// Non-finite values are rejected and the previous force kept.
    pub fn set_push(&mut self, fx: f64, fy: f64) -> Result<(), EngineError> {
        for (name, value) in [("push.fx", fx), ("push.fy", fy)] {
            if !value.is_finite() {
                tracing::warn!("push force {name} = {value} rejected");
                return Err(EngineError::NotFinite { name, value });
            }
        }
        self.push = [fx, fy];
        Ok(())
    }

    /// Sets the external plant's state at the current time and recomputes the current command
    /// from it. Non-finite states are rejected.
    pub fn set_plant_state(&mut self, state: PlantState) -> Result<(), EngineError> {
        if !state.is_finite() {
            return Err(EngineError::NotFinite {
                name: "plant state",
                value: f64::NAN,
            });
        }
        match &mut self.plant {
            Plant::Internal(_) => return Err(EngineError::InternalPlant),
            Plant::External(s) => *s = state,
        }
        if let Some(start) = self.tick_start.take() {
            // Replay the current tick from its start, with the commands it applied and any
            // queued since (they would have applied at the next tick; now is as good).
            self.controller = start.controller;
            self.estimator = start.estimator;
            let later = self.pending;
            self.pending = PendingCommands {
                run: later.run.or(start.pending.run),
                walk: later.walk.or(start.pending.walk),
            };
        }
        self.assess();
        if !self.fallen {
            self.control_now();
        }
        Ok(())
    }

    /// The command for the interval starting now (CoP, flywheel torques, anchor).
    pub fn plant_command(&self) -> PlantCommand {
        self.command
    }

    /// The outputs now.
    pub fn outputs(&self) -> &EngineOutputs {
        &self.outputs
    }

    /// The plant's true state now.
    pub fn truth(&self) -> PlantState {
        match &self.plant {
            Plant::Internal(p) => p.truth(),
            Plant::External(s) => *s,
        }
    }

    /// Advances by `h` s: whole engine steps plus at most one partial step, ending exactly at
    /// `time() + h`. Non-positive or non-finite `h` does nothing.
    pub fn advance(&mut self, h: f64) {
        let end = self.time() + h;
        let dt = self.controller.params.dt;
        let (whole, rest) = split_interval(h, dt);
        for _ in 0..whole {
            self.step_plant(dt);
            self.steps += 1;
            self.after_step();
        }
        if rest > 0.0 {
            self.step_plant(rest);
            self.t0 = end;
            self.steps = 0;
            self.after_step();
        }
    }

    /// One engine step of `dt`.
    pub fn step(&mut self) {
        let dt = self.controller.params.dt;
        self.advance(dt);
    }

    fn step_plant(&mut self, h: f64) {
        if self.fallen {
            return;
        }
        if let Plant::Internal(p) = &mut self.plant {
            p.step(&self.command, self.push, h);
        }
    }

    fn after_step(&mut self) {
        if self.fallen {
            self.outputs.time = self.time();
            return;
        }
        self.assess();
        if self.fallen {
            self.outputs.time = self.time();
            self.outputs.fallen = true;
            return;
        }
        self.control_now();
    }

    fn assess(&mut self) {
        if self.fallen {
            return;
        }
        let truth = self.truth();
        let finite = truth.is_finite() && self.plant_finite();
        let distance = self
            .controller
            .support_polygon()
            .distance(Vec2::from_array(truth.pos));
        let limit = self.controller.params.theta_max + 1e-3;
        let flywheel =
            self.controller.hip_accel > 0.0 && truth.flywheel.iter().any(|a| a.abs() > limit);
        if !finite
            || distance.is_nan()
            || distance > self.controller.config.fall_distance
            || flywheel
        {
            self.fallen = true;
            self.outputs.fallen = true;
            tracing::info!(
                "t = {:.3} s: fallen (COM {:.3} m from the support polygon{})",
                self.time(),
                distance,
                if flywheel {
                    ", flywheel angle limit"
                } else {
                    ""
                }
            );
        }
    }

    fn plant_finite(&self) -> bool {
        match &self.plant {
            Plant::Internal(p) => p.is_finite(),
            Plant::External(s) => s.is_finite(),
        }
    }

    /// Computes the command for the interval starting now from the plant state now.
    fn control_now(&mut self) {
        let now = self.time();
        let truth = self.truth();
        if matches!(self.plant, Plant::External(_)) {
            self.tick_start = Some(TickStart {
                controller: self.controller.clone(),
                estimator: self.estimator,
                pending: self.pending,
            });
        }
        let pending = std::mem::take(&mut self.pending);
        self.controller.apply_pending(&pending);
        let meas = if self.controller.config.estimator {
            self.estimate(now, &truth)
        } else {
            truth
        };
        self.command = self.controller.tick(now, &meas);
        let w = self.controller.omega;
        self.outputs = EngineOutputs {
            time: now,
            com: [truth.pos[0], truth.pos[1], truth.z],
            com_vel: [truth.vel[0], truth.vel[1], truth.zd],
            com_measured: meas.pos,
            com_vel_measured: meas.vel,
            zmp: self.command.cop,
            cp: [
                truth.pos[0] + truth.vel[0] / w,
                truth.pos[1] + truth.vel[1] / w,
            ],
            controller: self.controller.out,
            fallen: self.fallen,
            clamps: self.controller.clamps,
            strategy_events: self.controller.events,
            steps_done: self.controller.sm.steps_done,
        };
    }

    /// Simulated IMU and encoders from the true state, then the Kalman update.
    fn estimate(&mut self, now: f64, truth: &PlantState) -> PlantState {
        let h = now - self.controller.last_time;
        if h > 0.0 {
            let accel = self.estimator.imu(truth.vel, h);
            let (foot, ankle) = self.controller.kinematic_foot();
            let offset = foot.side() * self.controller.config.hip_offset;
            let hip = [truth.pos[0], truth.pos[1] + offset, truth.z];
            let leg = self.controller.leg();
            let sol = leg.inverse([ankle[0] - hip[0], ankle[1] - hip[1], ankle[2] - hip[2]]);
            let mut j = sol.joints;
            for a in [&mut j.hip_roll, &mut j.hip_pitch, &mut j.knee] {
                *a = self.estimator.encoder(*a);
            }
            let d = leg.forward(&j);
            let pos = [ankle[0] - d[0], ankle[1] - d[1] - offset];
            self.estimator.update(h, accel, pos);
        }
        let (pos, vel) = self.estimator.estimate();
        PlantState { pos, vel, ..*truth }
    }
}
