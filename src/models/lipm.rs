//! Linear inverted pendulum (Kajita 1991): a point mass m at constant height Z_c.
//!
//! Moment balance about the CoP with `zdd = 0`: `xdd = omega^2 (x - p) + F/m`, `omega = sqrt(g/Z_c)`
//! (Eqs. 4-5 of the paper, correct as printed). State `[x, xdot]`.

use crate::model::{
    BalanceModel, Capabilities, Input, LipmEquivalent, ModelInfo, Outputs, RegisteredModel, State,
    StateVar,
};
use crate::params::Params;

/// LIPM parameters, with the two numbers the equations use at every evaluation worked out once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lipm {
    /// COM height in m.
    zc: f64,
    /// Lumped mass in kg.
    mass: f64,
    /// `omega^2 = g/Z_c` in 1/s^2 (a division each derivative would otherwise repeat).
    w2: f64,
    /// `omega = sqrt(g/Z_c)` in 1/s.
    omega: f64,
}

const STATES: &[StateVar] = &[
    StateVar {
        name: "com.x",
        si_unit: "m",
        description: "COM position, stance-ankle frame",
    },
    StateVar {
        name: "com.xd",
        si_unit: "m/s",
        description: "COM velocity",
    },
];

impl Lipm {
    /// From the parameter table: height `robot.zc`, the lumped mass.
    pub fn new(p: &Params) -> Self {
        let w2 = p.g / p.zc;
        Self {
            zc: p.zc,
            mass: p.lumped_mass(),
            w2,
            omega: w2.sqrt(),
        }
    }

    /// Natural frequency `sqrt(g/Z_c)` in 1/s.
    pub fn omega(&self) -> f64 {
        self.omega
    }
}

impl RegisteredModel for Lipm {
    const INFO: ModelInfo = ModelInfo {
        name: "lipm",
        display_name: "LIPM",
        summary: "Linear inverted pendulum (Kajita 1991)",
        capabilities: Capabilities::NONE,
        tag: 1,
        linear: true,
        relative_hip: false,
    };
    fn from_params(p: &Params) -> Self {
        Self::new(p)
    }
}

impl BalanceModel for Lipm {
    fn states(&self) -> &'static [StateVar] {
        STATES
    }
    fn initial_state(&self, x0: f64, xd0: f64) -> State {
        let mut s = State::zeros();
        s[0] = x0;
        s[1] = xd0;
        s
    }
    fn derivative(&self, s: &State, u: &Input) -> State {
        let w2 = self.w2;
        let mut d = State::zeros();
        d[0] = s[1];
        d[1] = w2 * (s[0] - u.cop) + u.push / self.mass;
        d
    }
    fn outputs(&self, s: &State, u: &Input) -> Outputs {
        let w = self.omega();
        Outputs {
            x: s[0],
            xd: s[1],
            z: self.zc,
            zd: 0.0,
            zmp: u.cop,
            cp: s[0] + s[1] / w,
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
