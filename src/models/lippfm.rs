//! Linear inverted pendulum plus flywheel (Pratt 2006), with the paper's CoP input.
//!
//! Massless telescopic legs keep the lumped mass m at height L = Z_c; a flywheel of inertia I_w
//! at the COM is driven by the hip torque tau_w, whose reaction acts on the body:
//! `xdd = omega^2 (x - p) - tau_w/(m L) + F/m`, `theta_dd = tau_w / I_w`
//! (Eq. 8 with row 3 of A corrected to `theta_dot = theta_dot`). Equivalently
//! `xdd = omega^2 (x - CMP)` with `CMP = p + tau_w/(m g)`. State `[x, xdot, theta, theta_dot]`,
//! theta measured from the vertical.

use crate::model::{
    BalanceModel, Capabilities, Figure, Flywheel, Input, LipmEquivalent, ModelInfo, Outputs,
    RegisteredModel, State, StateLayout, StateVar,
};
use crate::params::Params;

/// LIPPFM parameters, with the numbers the equations use at every evaluation worked out once
/// (the same values the expressions give each time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lippfm {
    /// COM height L in m.
    zc: f64,
    /// Lumped mass m in kg.
    mass: f64,
    /// Flywheel inertia I_w in kg m^2.
    inertia: f64,
    /// `omega^2 = g/L` in 1/s^2.
    w2: f64,
    /// `omega = sqrt(g/L)` in 1/s.
    omega: f64,
    /// `m L` in kg m: turns flywheel torque into a COM acceleration.
    m_zc: f64,
    /// `m g` in N: turns flywheel torque into a CMP shift.
    mg: f64,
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
    StateVar {
        name: "flywheel.theta",
        si_unit: "rad",
        description: "flywheel angle from the vertical",
    },
    StateVar {
        name: "flywheel.theta_d",
        si_unit: "rad/s",
        description: "flywheel rate",
    },
];

impl Lippfm {
    /// From the parameter table: `robot.zc`, the lumped mass, `robot.flywheel_inertia`.
    pub fn new(p: &Params) -> Self {
        let mass = p.lumped_mass();
        let w2 = p.g / p.zc;
        Self {
            zc: p.zc,
            mass,
            inertia: p.flywheel_inertia,
            w2,
            omega: w2.sqrt(),
            m_zc: mass * p.zc,
            mg: mass * p.g,
        }
    }

    /// Natural frequency `sqrt(g/L)` in 1/s.
    pub fn omega(&self) -> f64 {
        self.omega
    }
}

impl RegisteredModel for Lippfm {
    const INFO: ModelInfo = ModelInfo {
        name: "lippfm",
        display_name: "LIPPFM",
        summary: "Linear inverted pendulum plus flywheel (Pratt 2006)",
        capabilities: Capabilities::FLYWHEEL,
        tag: 4,
        linear: true,
        relative_hip: false,
    };
    fn from_params(p: &Params) -> Self {
        Self::new(p)
    }
}

impl BalanceModel for Lippfm {
    fn states(&self) -> &'static [StateVar] {
        STATES
    }
    fn layout(&self) -> StateLayout {
        StateLayout {
            flywheel: Some(2),
            height: None,
        }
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
        d[1] = w2 * (s[0] - u.cop) - u.tau_w / self.m_zc + u.push / self.mass;
        d[2] = s[3];
        d[3] = u.tau_w / self.inertia;
        d
    }
    fn outputs(&self, s: &State, u: &Input) -> Outputs {
        Outputs {
            x: s[0],
            xd: s[1],
            z: self.zc,
            zd: 0.0,
            zmp: u.cop,
            cp: s[0] + s[1] / self.omega(),
            cmp: u.cop + u.tau_w / self.mg,
            theta_w: s[2],
            theta_w_dot: s[3],
        }
    }
    fn lipm(&self) -> LipmEquivalent {
        LipmEquivalent {
            omega: self.omega(),
            omega_locked: self.omega(),
            mass: self.mass,
        }
    }
    fn hip_inertia(&self) -> f64 {
        self.inertia
    }
    fn figure(&self, out: &Outputs) -> Figure {
        // Pratt's flywheel: the whole mass at the COM on a massless leg, the flywheel turning
        // there by its absolute angle.
        Figure {
            masses: vec![("mass", (out.x, out.z), self.mass)],
            links: vec![vec![(0.0, 0.0), (out.x, out.z)]],
            flywheel: Some(Flywheel::new(
                (out.x, out.z),
                out.theta_w,
                self.mass,
                self.inertia,
            )),
        }
    }
}
