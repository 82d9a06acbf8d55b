//! Fixed-step classical Runge-Kutta (RK4) that integrates exactly over any interval.
//!
//! An interval h is split into whole internal steps of `dt` plus at most one partial step, so a
//! communication step that is not a multiple of `dt` still ends exactly at `t + h`. Intervals
//! within a relative 1e-9 of a whole number of steps (the ULP jitter of `t_{n+1} - t_n` that FMI
//! masters send) count as whole. Inputs are held constant over each step (zero-order hold).

use crate::model::{BalanceModel, Input, State};

/// One RK4 step of length `h` from `s` under the constant input `u`.
///
/// Only the model's own states (the first `model.states().len()` entries) are integrated; the
/// rest of the vector, whose derivative every model leaves at zero, is carried over unchanged,
/// as adding `0 * h` would (the registry's tests check the zero derivative for every model).
/// On a concrete model the count is a constant, so the stages cost what the model's states
/// need (2 numbers for the LIPM), not the whole vector. Per entry the arithmetic is exactly
/// `s + k1 (h/2)` and so on, in the textbook's order.
#[inline(always)]
pub fn rk4<M: BalanceModel + ?Sized>(model: &M, s: &State, u: &Input, h: f64) -> State {
    let n = model.states().len().min(s.len());
    let stage = |k: &State, c: f64| {
        let mut t = *s;
        for i in 0..n {
            t[i] = s[i] + k[i] * c;
        }
        t
    };
    let k1 = model.derivative(s, u);
    let k2 = model.derivative(&stage(&k1, 0.5 * h), u);
    let k3 = model.derivative(&stage(&k2, 0.5 * h), u);
    let k4 = model.derivative(&stage(&k3, h), u);
    let mut next = *s;
    for i in 0..n {
        next[i] = s[i] + (k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i]) * (h / 6.0);
    }
    next
}

/// Splits an interval `h` into `(whole steps of dt, remaining partial step)`.
/// The remainder is 0.0 when `h` is a whole number of steps up to 1e-9 relative.
pub fn split_interval(h: f64, dt: f64) -> (u64, f64) {
    if h.is_nan() || dt.is_nan() || h <= 0.0 || dt <= 0.0 {
        return (0, 0.0);
    }
    if h == dt {
        // The common communication step of one internal step, without the rounding below
        // (which says the same).
        return (1, 0.0);
    }
    let k = h / dt;
    let nearest = k.round();
    if (k - nearest).abs() <= 1e-9 * nearest.max(1.0) {
        return (nearest as u64, 0.0);
    }
    let whole = k.floor();
    (whole as u64, h - whole * dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_counts_whole_steps_and_remainder() {
        assert_eq!(split_interval(0.1, 0.001), (100, 0.0));
        assert_eq!(split_interval(0.10000000000000003, 0.001), (100, 0.0));
        assert_eq!(split_interval(0.3 - 0.2, 0.001), (100, 0.0));
        let (n, r) = split_interval(0.0105, 0.001);
        assert_eq!(n, 10);
        assert!((r - 0.0005).abs() < 1e-15);
        assert_eq!(split_interval(0.0004, 0.001).0, 0);
        assert_eq!(split_interval(-1.0, 0.001), (0, 0.0));
        assert_eq!(split_interval(f64::NAN, 0.001), (0, 0.0));
    }
}
