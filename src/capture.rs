//! Closed-form capture-point results used as theory overlays and test references.
//!
//! For a LIPM-type model `xi_dot = omega (xi - CMP)`. With the CoP limited to `[p_min, p_max]` a
//! state is recoverable by the ankle alone iff `p_min <= xi <= p_max` (Pratt 2006). A flywheel with
//! `|tau| <= tau_max`, `|theta| <= theta_max`, inertia J, starting at rest, widens that band on each
//! side by at most `(tau_max/(m g)) (1 - exp(-omega T1))^2`, `T1 = sqrt(J theta_max / tau_max)`,
//! reached by the bang-bang profile `+tau_max` for T1, `-tau_max` for T1.

/// LIPM closed form for constant CoP p: `(x(t), xdot(t))`.
pub fn lipm_closed_form(x0: f64, xd0: f64, p: f64, omega: f64, t: f64) -> (f64, f64) {
    let (c, s) = ((omega * t).cosh(), (omega * t).sinh());
    (
        p + (x0 - p) * c + xd0 / omega * s,
        (x0 - p) * omega * s + xd0 * c,
    )
}

/// LIPM orbital energy about p: `xdot^2/2 - omega^2 (x - p)^2/2` (conserved for constant p).
pub fn orbital_energy(x: f64, xd: f64, p: f64, omega: f64) -> f64 {
    0.5 * xd * xd - 0.5 * omega * omega * (x - p) * (x - p)
}

/// Pratt's bang-bang widening of the capture band in m (one side).
pub fn flywheel_widening(
    tau_max: f64,
    theta_max: f64,
    inertia: f64,
    mass: f64,
    g: f64,
    omega: f64,
) -> f64 {
    if tau_max <= 0.0 || theta_max <= 0.0 {
        return 0.0;
    }
    let t1 = (inertia * theta_max / tau_max).sqrt();
    let e = 1.0 - (-omega * t1).exp();
    tau_max / (mass * g) * e * e
}

/// Largest recoverable initial velocity at `x0` for a capture band `[p_min - w, p_max + w]` in the
/// capture point `x0 + xdot0/omega`: `omega (p_max + w - x0)`.
pub fn max_recoverable_velocity(p_max: f64, widening: f64, x0: f64, omega: f64) -> f64 {
    omega * (p_max + widening - x0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_conserves_orbital_energy() {
        let w = (9.81f64 / 0.45).sqrt();
        let e0 = orbital_energy(0.03, 0.2, 0.01, w);
        for t in [0.1, 0.5, 1.0] {
            let (x, xd) = lipm_closed_form(0.03, 0.2, 0.01, w, t);
            assert!((orbital_energy(x, xd, 0.01, w) - e0).abs() < 1e-12);
        }
    }

    #[test]
    fn widening_vanishes_without_flywheel_and_is_bounded_by_cmp_shift() {
        assert_eq!(flywheel_widening(0.0, 0.6, 0.08, 10.5, 9.81, 4.67), 0.0);
        let w = flywheel_widening(5.0, 1e6, 0.08, 10.5, 9.81, 4.67);
        assert!(w <= 5.0 / (10.5 * 9.81) && w > 0.99 * 5.0 / (10.5 * 9.81));
    }
}
