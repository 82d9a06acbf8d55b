//! Multiple-mass inverted pendulum (Albert and Gerth 2003): main mass m_c at Z_c plus the swing
//! leg's thigh (m_1, at the thigh midpoint), shin (m_2, at the shin midpoint) and foot (m_3, at
//! the ankle), placed by the planar leg kinematics of [`super::leg`].
//!
//! Eq. 7's sum runs over these three bodies (paper-notes item 4); its "f(t)" depends on p and,
//! through the kinematics, on x_c, so the equation is solved for `xdd_c` with that coupling.

use super::leg::{HeldLegPendulum, STATES};
use crate::model::{
    BalanceModel, Capabilities, Figure, Input, LipmEquivalent, ModelInfo, Outputs, RegisteredModel,
    State, StateVar,
};
use crate::params::Params;

/// MMIPM: main mass plus thigh, shin and foot of the held swing leg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mmipm {
    /// The held-leg pendulum with four bodies.
    pub body: HeldLegPendulum,
}

impl Mmipm {
    /// From the parameter table.
    pub fn new(p: &Params) -> Self {
        let pose = HeldLegPendulum::pose(p);
        let (kx, kz) = pose.knee;
        let (ax, az) = pose.ankle;
        let thigh = (p.m_thigh, 0.5 * kx, p.zc + 0.5 * kz);
        let shin = (p.m_shin, 0.5 * (kx + ax), p.zc + 0.5 * (kz + az));
        let foot = (p.m_foot, ax, p.zc + az);
        Self {
            body: HeldLegPendulum::new(p, &[thigh, shin, foot]),
        }
    }
}

impl RegisteredModel for Mmipm {
    const INFO: ModelInfo = ModelInfo {
        name: "mmipm",
        display_name: "MMIPM",
        summary:
            "Multiple-mass inverted pendulum: thigh, shin and foot of the swing leg (Albert 2003)",
        capabilities: Capabilities::NONE,
        tag: 3,
        linear: true,
        relative_hip: false,
    };
    fn from_params(p: &Params) -> Self {
        Self::new(p)
    }
}

impl BalanceModel for Mmipm {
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
        self.body
            .figure(out, ["main mass", "thigh", "shin", "foot"])
    }
}
