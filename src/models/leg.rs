//! Swing-leg kinematics and the held-leg multi-mass pendulum that TMIPM and MMIPM share.
//!
//! In the push-recovery scenario the robot stands in single support and does not step, so the
//! swing leg is held at a fixed pose relative to the hip: hip at the main mass (height Z_c),
//! swing ankle at `(swing_foot_x, swing_lift)`, knee bent forward (planar two-link IK with
//! L_1, L_2). Every mass i then moves with the main mass: `x_i = x_c + dx_i`, `xdd_i = xdd_c`,
//! `zdd_i = 0`. The ZMP equation `sum m_i [z_i xdd_i - (x_i - p) g] = z_c F` gives
//! `xdd_c = [g sum m_i (x_c + dx_i - p) + z_c F] / sum m_i z_i`: a LIPM of the whole robot's COM
//! `x = x_c + sum m_i dx_i / M` at the effective height `sum m_i z_i / M`. The state is the main
//! mass; outputs and initial conditions use the whole robot's COM, as for every other model.
//! Note (paper-notes item 4): the swing-leg term depends on p and x_c, it is not exogenous.

use crate::model::{Figure, Input, LipmEquivalent, Outputs, State, StateVar};
use crate::params::Params;

/// Planar two-link leg pose: positions relative to the hip, z up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegPose {
    /// Knee `(x, z)` relative to the hip in m.
    pub knee: (f64, f64),
    /// Ankle `(x, z)` relative to the hip in m.
    pub ankle: (f64, f64),
}

/// Knee-forward two-link IK for an ankle at `(ax, az)` relative to the hip. The target is
/// assumed reachable (parameter validation guarantees it for the held pose).
pub fn leg_pose(l1: f64, l2: f64, ax: f64, az: f64) -> LegPose {
    let d = ax.hypot(az).max(1e-12);
    // Distance along hip->ankle to the foot of the knee's perpendicular (law of cosines).
    let a = (l1 * l1 - l2 * l2 + d * d) / (2.0 * d);
    let h = (l1 * l1 - a * a).max(0.0).sqrt();
    let (ux, uz) = (ax / d, az / d);
    // Perpendicular that points forward (+x) for a leg hanging down.
    let (px, pz) = (-uz, ux);
    LegPose {
        knee: (a * ux + h * px, a * uz + h * pz),
        ankle: (ax, az),
    }
}

/// Up to four point masses carried rigidly with the main mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldLegPendulum {
    /// `(mass kg, dx m, z m)` of each body; entry 0 is the main mass at `(0, Z_c)`.
    pub bodies: [(f64, f64, f64); 4],
    /// Number of used entries.
    pub count: usize,
    /// Height of the main mass (where the push acts) in m.
    pub zc: f64,
    /// Gravity in m/s^2.
    pub g: f64,
    /// The held swing-leg pose, relative to the hip (the main mass).
    pub swing: LegPose,
}

/// States of the held-leg models: the main mass.
pub const STATES: &[StateVar] = &[
    StateVar {
        name: "main.x",
        si_unit: "m",
        description: "main-mass position, stance-ankle frame",
    },
    StateVar {
        name: "main.xd",
        si_unit: "m/s",
        description: "main-mass velocity",
    },
];

impl HeldLegPendulum {
    /// The held swing-leg pose from the parameters.
    pub fn pose(p: &Params) -> LegPose {
        leg_pose(p.l_thigh, p.l_shin, p.swing_foot_x, p.swing_lift - p.zc)
    }

    /// Main mass plus the given leg bodies `(mass, dx, z)`.
    pub fn new(p: &Params, leg: &[(f64, f64, f64)]) -> Self {
        let mut bodies = [(0.0, 0.0, 0.0); 4];
        bodies[0] = (p.m_c, 0.0, p.zc);
        for (slot, b) in bodies[1..].iter_mut().zip(leg) {
            *slot = *b;
        }
        Self {
            bodies,
            count: 1 + leg.len().min(3),
            zc: p.zc,
            g: p.g,
            swing: Self::pose(p),
        }
    }

    fn used(&self) -> &[(f64, f64, f64)] {
        &self.bodies[..self.count]
    }

    /// Total mass in kg.
    pub fn mass(&self) -> f64 {
        self.used().iter().map(|b| b.0).sum()
    }

    /// `sum m_i z_i` in kg m.
    fn mz(&self) -> f64 {
        self.used().iter().map(|b| b.0 * b.2).sum()
    }

    /// `sum m_i dx_i` in kg m.
    fn mdx(&self) -> f64 {
        self.used().iter().map(|b| b.0 * b.1).sum()
    }

    /// Effective height `sum m_i z_i / M` in m.
    pub fn effective_height(&self) -> f64 {
        self.mz() / self.mass()
    }

    /// Derivative of `[x_c, xdot_c]`.
    pub fn derivative(&self, s: &State, u: &Input) -> State {
        let m = self.mass();
        let mut d = State::zeros();
        d[0] = s[1];
        d[1] = (self.g * (m * (s[0] - u.cop) + self.mdx()) + self.zc * u.push) / self.mz();
        d
    }

    /// Horizontal offset of the whole robot's COM from the main mass, m.
    pub fn com_offset(&self) -> f64 {
        self.mdx() / self.mass()
    }

    /// Main-mass state for a whole-robot COM at `x0` moving at `xd0`.
    pub fn initial_state(&self, x0: f64, xd0: f64) -> State {
        let mut s = State::zeros();
        s[0] = x0 - self.com_offset();
        s[1] = xd0;
        s
    }

    /// The figure for whole-robot outputs `out`: the main mass on the stance leg, the swing leg
    /// (hip, knee, ankle) held under it, and the bodies named by `names` (main mass first) at
    /// their positions.
    pub fn figure(&self, out: &Outputs, names: [&'static str; 4]) -> Figure {
        let xc = out.x - self.com_offset();
        let hip = (xc, self.zc);
        let rel = |(dx, dz): (f64, f64)| (xc + dx, self.zc + dz);
        Figure {
            masses: self
                .used()
                .iter()
                .zip(names)
                .map(|(&(m, dx, z), name)| (name, (xc + dx, z), m))
                .collect(),
            links: vec![
                vec![(0.0, 0.0), hip],
                vec![hip, rel(self.swing.knee), rel(self.swing.ankle)],
            ],
            flywheel: None,
        }
    }

    /// Outputs of the whole robot's COM.
    pub fn outputs(&self, s: &State, u: &Input) -> Outputs {
        let l = self.lipm();
        let x = s[0] + self.com_offset();
        Outputs {
            x,
            xd: s[1],
            z: self.effective_height(),
            zd: 0.0,
            zmp: u.cop,
            cp: x + s[1] / l.omega,
            cmp: u.cop,
            theta_w: 0.0,
            theta_w_dot: 0.0,
        }
    }

    /// `omega = sqrt(g M / sum m_i z_i)`.
    pub fn lipm(&self) -> LipmEquivalent {
        let m = self.mass();
        let omega = (self.g * m / self.mz()).sqrt();
        LipmEquivalent {
            omega,
            omega_locked: omega,
            mass: m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leg_pose_has_link_lengths_and_forward_knee() {
        let pose = leg_pose(0.28, 0.28, 0.02, -0.40);
        let (kx, kz) = pose.knee;
        assert!((kx.hypot(kz) - 0.28).abs() < 1e-12);
        assert!(((pose.ankle.0 - kx).hypot(pose.ankle.1 - kz) - 0.28).abs() < 1e-12);
        assert!(kx > 0.0);
    }
}
