//! Analytic LIPM COM trajectory per step, for the piecewise constant/linear ZMP of Eq. 3.
//!
//! One axis of the LIPM, `xdd = omega^2 (x - p(t))`. For a ZMP linear in time,
//! `p(t) = p0 + pd t`, the particular solution `x_p = p(t)` (its second derivative is zero) plus
//! the homogeneous solution gives the closed form
//! `x(t) = p(t) + (x0 - p0) cosh(wt) + ((xd0 - pd)/w) sinh(wt)`,
//! `xd(t) = pd + (x0 - p0) w sinh(wt) + (xd0 - pd) cosh(wt)`.
//! `pd = 0` is the constant-ZMP case of paper-notes item 2. A step of Eq. 3 is a constant piece
//! for `T_ss` followed by a linear one for `T_ds`; [`step_com`] chains them. The same closed form
//! predicts the capture point: `xi(t) = p + (xi0 - p) e^{wt}` for constant p.

/// COM position (m), velocity (m/s) and acceleration (m/s^2) along one axis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisState {
    /// Position, m.
    pub x: f64,
    /// Velocity, m/s.
    pub xd: f64,
    /// Acceleration, m/s^2.
    pub xdd: f64,
}

/// Closed form for the ZMP `p0 + pd t` after `t` s, from `(x0, xd0)`; `omega` in 1/s.
pub fn linear_zmp(x0: f64, xd0: f64, p0: f64, pd: f64, omega: f64, t: f64) -> AxisState {
    let (c, s) = ((omega * t).cosh(), (omega * t).sinh());
    let p = p0 + pd * t;
    let x = p + (x0 - p0) * c + (xd0 - pd) / omega * s;
    let xd = pd + (x0 - p0) * omega * s + (xd0 - pd) * c;
    AxisState {
        x,
        xd,
        xdd: omega * omega * (x - p),
    }
}

/// Closed form for a constant ZMP `p` after `t` s.
pub fn constant_zmp(x0: f64, xd0: f64, p: f64, omega: f64, t: f64) -> AxisState {
    linear_zmp(x0, xd0, p, 0.0, omega, t)
}

/// One step of Eq. 3 along one axis (positions in m, durations in s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisStep {
    /// Support-foot coordinate `f_i`, m.
    pub support: f64,
    /// Next support coordinate `f_{i+1}`, m.
    pub next: f64,
    /// Single-support duration, s.
    pub t_ss: f64,
    /// Double-support duration, s.
    pub t_ds: f64,
}

/// COM along one axis over a step of Eq. 3: the ZMP at `support` for `t_ss`, then linear to
/// `next` over `t_ds`. Returns the state at step time `t` from `(x0, xd0)` at `t = 0` (times past
/// `t_ss + t_ds` continue with the ZMP held at `next`).
pub fn step_com(x0: f64, xd0: f64, step: &AxisStep, omega: f64, t: f64) -> AxisState {
    let AxisStep {
        support,
        next,
        t_ss,
        t_ds,
    } = *step;
    if t <= t_ss {
        return constant_zmp(x0, xd0, support, omega, t);
    }
    let end_ss = constant_zmp(x0, xd0, support, omega, t_ss);
    let pd = if t_ds > 0.0 {
        (next - support) / t_ds
    } else {
        0.0
    };
    let t_ramp = (t - t_ss).min(t_ds);
    let mid = linear_zmp(end_ss.x, end_ss.xd, support, pd, omega, t_ramp);
    if t <= t_ss + t_ds {
        return mid;
    }
    constant_zmp(mid.x, mid.xd, next, omega, t - t_ss - t_ds)
}

/// Capture point after `t` s with the CMP held at `c`: `c + (xi0 - c) e^{omega t}`, m.
pub fn capture_point_after(xi0: f64, c: f64, omega: f64, t: f64) -> f64 {
    c + (xi0 - c) * (omega * t).exp()
}

/// The capture point of the LIPM solution that stays bounded under the future ZMP `r`:
/// `xi(0) = integral_0^inf omega e^{-omega tau} r(tau) d tau` (integrating
/// `xi_dot = omega (xi - r)` backwards from the far future). Evaluated with the midpoint rule
/// on steps `dt` (s) up to `horizon` (s), the ZMP held at its last value beyond; `r` is sampled
/// at increasing times. Exact for a constant ZMP; error O(dt^2) for piecewise-linear ones.
pub fn bounded_capture_point(
    mut r: impl FnMut(f64) -> [f64; 2],
    omega: f64,
    dt: f64,
    horizon: f64,
) -> [f64; 2] {
    let n = (horizon / dt).ceil().max(1.0) as usize;
    let mut xi = [0.0; 2];
    let mut w_prev = 1.0;
    for j in 0..n {
        let w_next = (-omega * (j + 1) as f64 * dt).exp();
        let p = r((j as f64 + 0.5) * dt);
        for (x, pi) in xi.iter_mut().zip(p) {
            *x += (w_prev - w_next) * pi;
        }
        w_prev = w_next;
    }
    let tail = r(n as f64 * dt);
    for (x, pi) in xi.iter_mut().zip(tail) {
        *x += w_prev * pi;
    }
    xi
}
