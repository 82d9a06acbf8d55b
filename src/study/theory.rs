//! Capture-point theory per model and strategy set: the band of capture points a set can
//! recover, as drawn over the maps and compared with the bisection.

use serde::Serialize;

use crate::capture::flywheel_widening;
use crate::model::BalanceModel;
use crate::models::{Model, ModelKind};
use crate::params::Params;
use crate::strategy::{balance::holdable, StrategySet};

/// The recoverable band `lo <= x0 + xdot0/omega <= hi` (x0 the whole robot's COM).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    /// Frequency in the capture point, 1/s.
    pub omega: f64,
    /// Lower capture-point bound, m.
    pub lo: f64,
    /// Upper capture-point bound, m.
    pub hi: f64,
    /// Whether the band is exact for this model and set (else an approximation for reference).
    pub exact: bool,
    /// Flywheel widening included, m.
    pub widening: f64,
}

impl Band {
    /// Whether `(x0, xdot0)` lies inside the band.
    pub fn contains(&self, x0: f64, xd0: f64) -> bool {
        let xi = x0 + xd0 / self.omega;
        self.lo <= xi && xi <= self.hi
    }

    /// The velocity on the band's upper edge at `x0`.
    pub fn max_velocity(&self, x0: f64) -> f64 {
        self.omega * (self.hi - x0)
    }
}

/// The theoretical band of `set` on `kind`.
///
/// Exact: the ankle band of every LIPM-type model (a locked-hip Enhanced LIPPFM uses its
/// rigid-body omega) and Pratt's widening for LIPPFM with the hip. Approximate: the nonlinear IP
/// (linearised), the Enhanced LIPPFM with the hip (its relative hip angle is limited: widening with
/// the effective inertia `1/(1/I_w + 1/gamma)`), and every set with height control (drawn without
/// the height effect, which has no closed form).
pub fn band(kind: ModelKind, set: StrategySet, p: &Params) -> Band {
    let model = Model::new(kind, p).unwrap_or(Model::Lipm(crate::models::lipm::Lipm::new(p)));
    let l = model.lipm();
    let (lo, hi) = holdable(p, set);
    let omega = if set.hip { l.omega } else { l.omega_locked };
    let widening = if set.ankle && set.hip && kind.capabilities().flywheel {
        let inertia = model.hip_inertia();
        flywheel_widening(p.tau_max, p.theta_max, inertia, l.mass, p.g, omega)
    } else {
        0.0
    };
    let info = kind.info();
    let exact = info.linear && !set.height && !(set.hip && info.relative_hip);
    Band {
        omega,
        lo: lo - widening,
        hi: hi + widening,
        exact,
        widening,
    }
}
