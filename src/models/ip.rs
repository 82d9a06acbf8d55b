//! Nonlinear inverted pendulum (Hemami 1977): a point mass m on a massless rod of fixed length L
//! (`robot.l0`) hinged at the ankle, standing on a foot whose CoP is the input.
//!
//! With `x = L sin(theta)`, `z = L cos(theta)`, moment balance about the CoP,
//! `z xdd = (x - p)(g + zdd) + z F/m`, becomes
//! `theta_dd (L^2 - p L sin(theta)) = g (L sin(theta) - p) + p L theta_d^2 cos(theta) + L cos(theta) F/m`.
//! At small angles this is the LIPM with `Z_c = L`. State `[theta, theta_dot]`; the capture point
//! uses the linearised `omega = sqrt(g/L)` (it is exact only at small angles).

use crate::model::{
    BalanceModel, Capabilities, Input, LipmEquivalent, ModelInfo, Outputs, RegisteredModel, State,
    StateVar,
};
use crate::params::Params;

/// IP parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ip {
    /// Rod length in m.
    pub length: f64,
    /// Point mass in kg.
    pub mass: f64,
    /// Gravity in m/s^2.
    pub g: f64,
}

const STATES: &[StateVar] = &[
    StateVar {
        name: "pendulum.theta",
        si_unit: "rad",
        description: "pendulum angle from the vertical, forward positive",
    },
    StateVar {
        name: "pendulum.theta_d",
        si_unit: "rad/s",
        description: "pendulum angular rate",
    },
];

impl Ip {
    /// From the parameter table: length `robot.l0`, the lumped mass.
    pub fn new(p: &Params) -> Self {
        Self {
            length: p.l0,
            mass: p.lumped_mass(),
            g: p.g,
        }
    }

    fn omega(&self) -> f64 {
        (self.g / self.length).sqrt()
    }
}

impl RegisteredModel for Ip {
    const INFO: ModelInfo = ModelInfo {
        name: "ip",
        display_name: "IP",
        summary: "Nonlinear inverted pendulum of fixed length on a foot (Hemami 1977)",
        capabilities: Capabilities::NONE,
        tag: 0,
        linear: false,
        relative_hip: false,
    };
    fn from_params(p: &Params) -> Self {
        Self::new(p)
    }
}

impl BalanceModel for Ip {
    fn states(&self) -> &'static [StateVar] {
        STATES
    }
    fn initial_state(&self, x0: f64, xd0: f64) -> State {
        let l = self.length;
        let theta = (x0 / l).clamp(-1.0, 1.0).asin();
        let mut s = State::zeros();
        s[0] = theta;
        s[1] = xd0 / (l * theta.cos());
        s
    }
    fn derivative(&self, s: &State, u: &Input) -> State {
        let (l, g, p) = (self.length, self.g, u.cop);
        let (sn, cs) = s[0].sin_cos();
        let num = g * (l * sn - p) + p * l * s[1] * s[1] * cs + l * cs * u.push / self.mass;
        let mut d = State::zeros();
        d[0] = s[1];
        d[1] = num / (l * (l - p * sn));
        d
    }
    fn outputs(&self, s: &State, u: &Input) -> Outputs {
        let l = self.length;
        let (sn, cs) = s[0].sin_cos();
        let x = l * sn;
        let xd = l * cs * s[1];
        Outputs {
            x,
            xd,
            z: l * cs,
            zd: -l * sn * s[1],
            zmp: u.cop,
            cp: x + xd / self.omega(),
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
