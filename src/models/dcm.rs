//! Test-only model (feature `test-model`): the LIPM written in capture-point coordinates.
//!
//! It exists to prove the registry: registered with one line in [`crate::models`], it is picked
//! up by every generic test (physics invariants, FMU export, study, telemetry signals) without any
//! other file naming it. The physics is the LIPM's (Kajita 1991), `xdd = omega^2 (x - p) + F/m`,
//! `omega = sqrt(g/Z_c)`, in the state `[xi, x]` with the capture point `xi = x + xdot/omega`:
//! `x_dot = omega (xi - x)` and `xi_dot = xdot + xdd/omega = omega (xi - p) + F/(m omega)`.
//! A different state and different arithmetic from [`super::lipm::Lipm`], so agreement with the
//! closed forms tests the generic machinery rather than a copy of one model.

use crate::model::{
    BalanceModel, Capabilities, Input, LipmEquivalent, ModelInfo, Outputs, RegisteredModel, State,
    StateVar,
};
use crate::params::Params;

/// The capture-point-coordinate LIPM's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dcm {
    /// COM height in m.
    pub zc: f64,
    /// Lumped mass in kg.
    pub mass: f64,
    /// Gravity in m/s^2.
    pub g: f64,
}

const STATES: &[StateVar] = &[
    StateVar {
        name: "dcm.xi",
        si_unit: "m",
        description: "capture point (DCM), stance-ankle frame",
    },
    StateVar {
        name: "com.x",
        si_unit: "m",
        description: "COM position, stance-ankle frame",
    },
];

impl Dcm {
    /// Natural frequency `sqrt(g/Z_c)` in 1/s.
    pub fn omega(&self) -> f64 {
        (self.g / self.zc).sqrt()
    }
}

impl RegisteredModel for Dcm {
    const INFO: ModelInfo = ModelInfo {
        name: "dcm",
        display_name: "DCM",
        summary: "Test-only: the linear inverted pendulum in capture-point coordinates",
        capabilities: Capabilities::NONE,
        tag: 200,
        linear: true,
        relative_hip: false,
    };
    fn from_params(p: &Params) -> Self {
        Self {
            zc: p.zc,
            mass: p.lumped_mass(),
            g: p.g,
        }
    }
}

impl BalanceModel for Dcm {
    fn states(&self) -> &'static [StateVar] {
        STATES
    }
    fn initial_state(&self, x0: f64, xd0: f64) -> State {
        let mut s = State::zeros();
        s[0] = x0 + xd0 / self.omega();
        s[1] = x0;
        s
    }
    fn derivative(&self, s: &State, u: &Input) -> State {
        let w = self.omega();
        let mut d = State::zeros();
        d[0] = w * (s[0] - u.cop) + u.push / (self.mass * w);
        d[1] = w * (s[0] - s[1]);
        d
    }
    fn outputs(&self, s: &State, u: &Input) -> Outputs {
        Outputs {
            x: s[1],
            xd: self.omega() * (s[0] - s[1]),
            z: self.zc,
            zd: 0.0,
            zmp: u.cop,
            cp: s[0],
            cmp: u.cop,
            theta_w: 0.0,
            theta_w_dot: 0.0,
        }
    }
    fn lipm(&self) -> LipmEquivalent {
        LipmEquivalent {
            omega: self.omega(),
            omega_locked: self.omega(),
            mass: self.mass,
        }
    }
}
