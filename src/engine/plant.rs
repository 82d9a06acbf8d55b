//! The simulated robot: one core balance model per horizontal axis, or an external plant.
//!
//! Physical reading: the LIPM-family models are linear and decoupled in x and y for a COM at
//! constant height, so the sagittal (x) and lateral (y) motion are two instances of the same
//! [`Model`] (paper's models, Table 1 parameters): the x instance takes the CoP x, the torso-pitch
//! flywheel torque and the push x; the y instance the CoP y, a hip-roll flywheel torque and the
//! push y. Each instance is expressed, as the core expects, relative to its pivot, the
//! **anchor** (the stance ankle; between the feet when standing). When the anchor moves to the
//! new stance foot the state is re-expressed about it (COM position and velocity kept, the
//! flywheel and height sub-states kept): exact for the linear models, a simplified support
//! exchange for the nonlinear IP. The COM height and vertical velocity are the sagittal
//! instance's. Approximations, all inherited from the core: TMIPM/MMIPM hold their swing leg
//! in the core's fixed pose, the IP's two planar pendulums do not couple.
//! The engine can instead take its plant from outside ([`PlantState`] in, [`PlantCommand`] out).

use crate::integrate::rk4;
use crate::model::{BalanceModel, Input, State};
use crate::models::Model;

/// The plant's COM and flywheel state, world frame (what a controller measures).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantState {
    /// COM position `[x, y]`, m.
    pub pos: [f64; 2],
    /// COM velocity `[xd, yd]`, m/s.
    pub vel: [f64; 2],
    /// COM height, m.
    pub z: f64,
    /// Vertical COM velocity, m/s.
    pub zd: f64,
    /// Flywheel angle per axis (torso pitch for x, hip roll for y), rad; 0 without a flywheel.
    pub flywheel: [f64; 2],
    /// Flywheel rate per axis, rad/s.
    pub flywheel_rate: [f64; 2],
}

impl PlantState {
    /// Whether every value is finite.
    pub fn is_finite(&self) -> bool {
        self.pos
            .iter()
            .chain(&self.vel)
            .chain(&self.flywheel)
            .chain(&self.flywheel_rate)
            .all(|v| v.is_finite())
            && self.z.is_finite()
            && self.zd.is_finite()
    }
}

/// What the controller sends to the plant for the next interval.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantCommand {
    /// CoP (= ZMP) `[x, y]`, world frame, m; always inside the support polygon.
    pub cop: [f64; 2],
    /// Flywheel torque per axis, N m (x: torso pitch, y: hip roll); CMP shift `tau/(m g)`.
    pub tau: [f64; 2],
    /// Pivot of the plant models (stance ankle, or between the feet when standing), world, m.
    pub anchor: [f64; 2],
}

/// The internal plant: one model instance and state per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InternalPlant {
    /// The model (same parameters for both axes).
    pub model: Model,
    /// State per axis, relative to the anchor.
    pub states: [State; 2],
    /// Current anchor, world, m.
    pub anchor: [f64; 2],
    /// Inputs applied during the last step, per axis (CoP relative to the anchor).
    pub applied: [Input; 2],
}

impl InternalPlant {
    /// At rest with the COM over `com` (world, m), anchored at `anchor`.
    pub fn new(model: Model, com: [f64; 2], anchor: [f64; 2]) -> Self {
        let states = [
            model.initial_state(com[0] - anchor[0], 0.0),
            model.initial_state(com[1] - anchor[1], 0.0),
        ];
        Self {
            model,
            states,
            anchor,
            applied: [Input::default(); 2],
        }
    }

    /// The true state, world frame.
    pub fn truth(&self) -> PlantState {
        let ox = self.model.outputs(&self.states[0], &self.applied[0]);
        let oy = self.model.outputs(&self.states[1], &self.applied[1]);
        PlantState {
            pos: [self.anchor[0] + ox.x, self.anchor[1] + oy.x],
            vel: [ox.xd, oy.xd],
            z: ox.z,
            zd: ox.zd,
            flywheel: [ox.theta_w, oy.theta_w],
            flywheel_rate: [ox.theta_w_dot, oy.theta_w_dot],
        }
    }

    /// Re-expresses both states about a new anchor (COM position and velocity kept).
    pub fn reanchor(&mut self, anchor: [f64; 2]) {
        if anchor == self.anchor {
            return;
        }
        let layout = self.model.layout();
        for (i, state) in self.states.iter_mut().enumerate() {
            let s = *state;
            let o = self.model.outputs(&s, &Input::default());
            let mut n = self
                .model
                .initial_state(o.x + self.anchor[i] - anchor[i], o.xd);
            for j in [layout.flywheel, layout.height].into_iter().flatten() {
                n[j] = s[j];
                n[j + 1] = s[j + 1];
            }
            *state = n;
        }
        self.anchor = anchor;
    }

    /// Advances `h` s under the command and the push force `[fx, fy]` (N) with RK4.
    pub fn step(&mut self, cmd: &PlantCommand, push: [f64; 2], h: f64) {
        self.reanchor(cmd.anchor);
        for (i, (state, applied)) in self
            .states
            .iter_mut()
            .zip(self.applied.iter_mut())
            .enumerate()
        {
            let u = Input {
                cop: cmd.cop[i] - self.anchor[i],
                tau_w: cmd.tau[i],
                zdd: 0.0,
                push: push[i],
            };
            *applied = u;
            *state = rk4(&self.model, state, &u, h);
        }
    }

    /// Whether the states are finite.
    pub fn is_finite(&self) -> bool {
        self.states.iter().all(|s| s.iter().all(|v| v.is_finite()))
    }
}
