//! Two-mass inverted pendulum (Albert and Gerth 2003): main mass m_c at height Z_c plus the swing
//! leg's mass m_s = m_1 + m_2 + m_3 concentrated at the swing ankle.
//!
//! Solving the two-mass ZMP equation for the main mass gives (paper-notes item 3; the printed
//! Eq. 6 has the mass ratio upside down)
//! `xdd_c = omega^2 x_c - alpha p + beta`, `alpha = g/z_c + (m_s/(m_c z_c))(zdd_s + g)`,
//! `beta = (m_s/(m_c z_c))(x_s (zdd_s + g) - xdd_s z_s)`. With the swing leg held (see
//! [`super::leg`]) `x_s` moves with `x_c`, and the equation is solved for `xdd_c` including that
//! coupling. `m_s -> 0` gives the LIPM back.

use super::leg::{HeldLegPendulum, STATES};
use crate::model::{
    BalanceModel, Capabilities, Figure, Input, LipmEquivalent, ModelInfo, Outputs, RegisteredModel,
    State, StateVar,
};
use crate::params::Params;

/// TMIPM: main mass plus the swing-leg mass at the held swing ankle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tmipm {
    /// The held-leg pendulum with two bodies.
    pub body: HeldLegPendulum,
}

impl Tmipm {
    /// From the parameter table.
    pub fn new(p: &Params) -> Self {
        let pose = HeldLegPendulum::pose(p);
        let swing = (p.leg_mass(), pose.ankle.0, p.zc + pose.ankle.1);
        Self {
            body: HeldLegPendulum::new(p, &[swing]),
        }
    }
}

impl RegisteredModel for Tmipm {
    const INFO: ModelInfo = ModelInfo {
        name: "tmipm",
        display_name: "TMIPM",
        summary: "Two-mass inverted pendulum: main mass plus the swing leg (Albert 2003)",
        capabilities: Capabilities::NONE,
        tag: 2,
        linear: true,
        relative_hip: false,
    };
    fn from_params(p: &Params) -> Self {
        Self::new(p)
    }
}

impl BalanceModel for Tmipm {
    fn states(&self) -> &'static [StateVar] {
        STATES
    }
    fn initial_state(&self, x0: f64, xd0: f64) -> State {
        self.body.initial_state(x0, xd0)
    }
    fn derivative(&self, s: &State, u: &Input) -> State {
        self.body.derivative(s, u)
    }
    fn outputs(&self, s: &State, u: &Input) -> Outputs {
        self.body.outputs(s, u)
    }
    fn lipm(&self) -> LipmEquivalent {
        self.body.lipm()
    }
    fn figure(&self, out: &Outputs) -> Figure {
        self.body.figure(out, ["main mass", "swing leg", "", ""])
    }
}
