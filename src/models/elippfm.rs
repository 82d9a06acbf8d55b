//! Enhanced LIPPFM (Kasaei 2017): a pendulum with mass and inertia (the stance leg) hinged at the
//! ankle, carrying a flywheel (the upper body) at distance L from the ankle.
//!
//! Bodies: pendulum mass m (one leg, m_1 + m_2 + m_3) with its COM at l and inertia I_p about the
//! ankle; flywheel mass M (= m_c) at L = L_0 with inertia I_w about its centre. Inputs: ankle
//! torque `tau_a = -p (m + M)(g + zdd)` from the CoP p of a massless foot, hip torque tau_w between
//! pendulum and flywheel, push F at the COM height. Linearised about upright, angular momentum
//! about the ankle and about the flywheel centre give, with `gamma = M L^2 + I_p` and
//! `mu = m l + M L`:
//! `gamma theta_a_dd = mu (g + zdd) theta_a + tau_a - tau_w + F mu/(m + M)` and
//! `I_w (theta_a_dd + theta_w_dd) = tau_w`.
//! theta_w is the flywheel angle **relative to the pendulum** (the hip angle): only then does the
//! printed third row of Eq. 9 hold (paper-notes item 6), and it is the angle a hip joint limits.
//! Four rigid-body states as the notes ask, plus the height excursion and its rate, integrated
//! from the bounded vertical acceleration so the height range can be enforced; the vertical
//! acceleration enters the dynamics only as `g + zdd`, the lever lengths stay nominal.
//! With zdd = 0 the COM `x = mu theta_a/(m + M)` obeys `xdd = omega^2 (x - CMP)`,
//! `omega^2 = mu g / gamma`, `CMP = p + tau_w/((m + M) g)`: a LIPPF with its own omega.

use crate::model::{
    BalanceModel, Capabilities, Figure, Flywheel, Input, LipmEquivalent, ModelInfo, Outputs,
    RegisteredModel, State, StateLayout, StateVar,
};
use crate::params::Params;

/// Enhanced LIPPFM parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Elippfm {
    /// Pendulum (leg) mass m in kg.
    pub m: f64,
    /// Flywheel (body) mass M in kg.
    pub big_m: f64,
    /// Ankle-to-pendulum-COM distance l in m.
    pub l: f64,
    /// Ankle-to-flywheel distance L in m.
    pub big_l: f64,
    /// Pendulum inertia about the ankle in kg m^2.
    pub i_p: f64,
    /// Flywheel inertia about its centre in kg m^2.
    pub i_w: f64,
    /// Gravity in m/s^2.
    pub g: f64,
}

const STATES: &[StateVar] = &[
    StateVar {
        name: "pendulum.theta",
        si_unit: "rad",
        description: "pendulum angle from the vertical",
    },
    StateVar {
        name: "pendulum.theta_d",
        si_unit: "rad/s",
        description: "pendulum rate",
    },
    StateVar {
        name: "flywheel.theta",
        si_unit: "rad",
        description: "flywheel angle relative to the pendulum (hip angle)",
    },
    StateVar {
        name: "flywheel.theta_d",
        si_unit: "rad/s",
        description: "flywheel rate relative to the pendulum",
    },
    StateVar {
        name: "com.dz",
        si_unit: "m",
        description: "COM height excursion from nominal",
    },
    StateVar {
        name: "com.dzd",
        si_unit: "m/s",
        description: "vertical COM velocity",
    },
];

impl Elippfm {
    /// From the parameter table.
    pub fn new(p: &Params) -> Self {
        Self {
            m: p.leg_mass(),
            big_m: p.m_c,
            l: p.pendulum_com,
            big_l: p.l0,
            i_p: p.pendulum_inertia,
            i_w: p.flywheel_inertia,
            g: p.g,
        }
    }

    /// `gamma = M L^2 + I_p` in kg m^2.
    pub fn gamma(&self) -> f64 {
        self.big_m * self.big_l * self.big_l + self.i_p
    }

    /// `mu = m l + M L` in kg m.
    pub fn mu(&self) -> f64 {
        self.m * self.l + self.big_m * self.big_l
    }

    /// Total mass in kg.
    pub fn mass(&self) -> f64 {
        self.m + self.big_m
    }

    /// Nominal COM height `mu/(m + M)` in m.
    pub fn com_height(&self) -> f64 {
        self.mu() / self.mass()
    }

    /// `omega = sqrt(mu g / gamma)` in 1/s.
    pub fn omega(&self) -> f64 {
        (self.mu() * self.g / self.gamma()).sqrt()
    }
}

impl RegisteredModel for Elippfm {
    const INFO: ModelInfo = ModelInfo {
        name: "elippfm",
        display_name: "ELIPPFM",
        summary: "Enhanced LIPPFM: pendulum with mass and inertia, flywheel on top (Kasaei 2017)",
        capabilities: Capabilities::FLYWHEEL_AND_HEIGHT,
        tag: 5,
        linear: true,
        relative_hip: true,
    };
    fn from_params(p: &Params) -> Self {
        Self::new(p)
    }
}

impl BalanceModel for Elippfm {
    fn states(&self) -> &'static [StateVar] {
        STATES
    }
    fn layout(&self) -> StateLayout {
        StateLayout {
            flywheel: Some(2),
            height: Some(4),
        }
    }
    fn initial_state(&self, x0: f64, xd0: f64) -> State {
        let k = self.mass() / self.mu();
        let mut s = State::zeros();
        s[0] = k * x0;
        s[1] = k * xd0;
        s
    }
    fn derivative(&self, s: &State, u: &Input) -> State {
        let (gamma, mu, m) = (self.gamma(), self.mu(), self.mass());
        let g_eff = self.g + u.zdd;
        let tau_a = -u.cop * m * g_eff;
        let tdd_a = (mu * g_eff * s[0] + tau_a - u.tau_w + u.push * mu / m) / gamma;
        let mut d = State::zeros();
        d[0] = s[1];
        d[1] = tdd_a;
        d[2] = s[3];
        d[3] = u.tau_w / self.i_w - tdd_a;
        d[4] = s[5];
        d[5] = u.zdd;
        d
    }
    fn outputs(&self, s: &State, u: &Input) -> Outputs {
        let k = self.mu() / self.mass();
        let (x, xd) = (k * s[0], k * s[1]);
        Outputs {
            x,
            xd,
            z: self.com_height() + s[4],
            zd: s[5],
            zmp: u.cop,
            cp: x + xd / self.omega(),
            cmp: u.cop + u.tau_w / (self.mass() * (self.g + u.zdd)),
            theta_w: s[2],
            theta_w_dot: s[3],
        }
    }
    fn lipm(&self) -> LipmEquivalent {
        let omega_locked = (self.mu() * self.g / (self.gamma() + self.i_w)).sqrt();
        LipmEquivalent {
            omega: self.omega(),
            omega_locked,
            mass: self.mass(),
        }
    }
    fn hip_inertia(&self) -> f64 {
        1.0 / (1.0 / self.i_w + 1.0 / self.gamma())
    }
    fn figure(&self, out: &Outputs) -> Figure {
        // The leg is the pendulum at the angle the COM gives, in the model's own linearised
        // kinematics (a point at distance r from the ankle is at (r theta, r), lifted by the
        // height excursion), so the drawn masses have exactly the COM of the outputs; the upper
        // body turns with the pendulum plus its relative hip angle.
        let theta_a = out.x * self.mass() / self.mu();
        let lift = out.z - self.com_height();
        let at = |r: f64| (r * theta_a, r + lift);
        let hip = at(self.big_l);
        Figure {
            masses: vec![("leg", at(self.l), self.m), ("upper body", hip, self.big_m)],
            links: vec![vec![(0.0, 0.0), hip]],
            flywheel: Some(Flywheel::new(
                hip,
                theta_a + out.theta_w,
                self.big_m,
                self.i_w,
            )),
        }
    }
}
