//! The capture-point (DCM) controller behind every strategy set. Memoryless: the input depends on
//! the current state plus one flag ([`Memory`]: a flywheel bang-bang under way), which the
//! simulator keeps with the state.
//!
//! - Ankle: desired CMP `c* = xi + k (xi - xi_ref)`, `xi_ref` the foot centre, CoP
//!   `p = clamp(c* - tau_w/(m g), p_min, p_max)`. While `xi` is inside the foot this converges; once
//!   `xi` is beyond an edge the CoP sits on that edge, which is optimal, so the law recovers every
//!   state of the capture band.
//! - Hip: when `xi` is beyond what the ankle can hold ("emergency") full torque towards `xi`, then
//!   braking as late as the angle limit allows (one-step look-ahead), ending at rest: Pratt's
//!   bang-bang profile, which is optimal; once started it runs to its end, and meanwhile the CoP
//!   is the constant that lands the capture point on the foot centre when the profile ends
//!   (clamped to the foot: at the edge of the recoverable region it sits on the foot edge, as in
//!   Pratt's analysis). Otherwise a critically
//!   damped hip servo returns the flywheel to zero, its CMP shift limited to half of the capture
//!   point's margin in the foot. Without the hip strategy a stiff servo locks the hip.
//! - Height: in an emergency `zdd = +zdd_max` while the COM decelerates towards the CMP (more
//!   effective gravity, more deceleration) and `-zdd_max` while it accelerates away; otherwise
//!   the vertical velocity is brought to zero. Braking keeps the height in its range.
//!
//! Every output is saturated: `|tau_w| <= tau_max`, `|zdd| <= zdd_max`, CoP in the foot.

use super::StrategySet;
use crate::model::{BalanceModel, Input, Outputs, State};
use crate::params::Params;

/// Capture point in m: with the hip free (flywheel torque an input) the model's own, with the hip
/// locked the rigid-body one, `x + xdot/omega_locked`.
pub fn capture_point<M: BalanceModel + ?Sized>(model: &M, s: &State, hip_free: bool) -> f64 {
    capture_point_of(model, &model.outputs(s, &Input::default()), hip_free)
}

/// [`capture_point`] from the state's outputs at zero input (`free`), for callers that have
/// them already.
pub fn capture_point_of<M: BalanceModel + ?Sized>(
    model: &M,
    free: &Outputs,
    hip_free: bool,
) -> f64 {
    if hip_free {
        return free.cp;
    }
    free.x + free.xd / model.lipm().omega_locked
}

/// The capture-point interval a set can hold indefinitely: the foot with the ankle, otherwise
/// only the ankle point itself (no other state stays balanced without CoP modulation).
pub fn holdable(p: &Params, set: StrategySet) -> (f64, f64) {
    if set.ankle {
        (p.cop_min(), p.cop_max())
    } else {
        (0.0, 0.0)
    }
}

/// The controller's one piece of memory: whether a flywheel bang-bang is under way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Memory {
    /// Direction (+1/-1) of the bang-bang in progress, 0 when none.
    pub bang: i8,
}

/// What [`control`] needs of a run that does not change during it: the strategy set, the
/// capture-point interval it holds, that interval's centre (the capture point's reference) and
/// the weight that turns flywheel torque into a CMP shift. Made once per run, not at every
/// control sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    /// The strategies in use.
    pub set: StrategySet,
    /// The holdable capture-point interval ([`holdable`]), m.
    pub holdable: (f64, f64),
    /// Its centre, m.
    pub centre: f64,
    /// `m g` of the model's LIPM equivalent, N.
    pub mg: f64,
}

impl Law {
    /// The law of `set` on `model` with the parameters `p`.
    pub fn new<M: BalanceModel + ?Sized>(model: &M, p: &Params, set: StrategySet) -> Self {
        let (p_min, p_max) = holdable(p, set);
        Self {
            set,
            holdable: (p_min, p_max),
            centre: 0.5 * (p_min + p_max),
            mg: model.lipm().mass * p.g,
        }
    }
}

/// Inputs from the strategy set for the state `s` (push force zero; the caller adds it), and the
/// controller memory to keep if this input is applied. `free` is the outputs of `s` at zero
/// input, `model.outputs(s, &Input::default())`: the run loop has them from its monitor. `law`
/// is [`Law::new`] of the same model and parameters.
#[inline(always)]
pub fn control<M: BalanceModel + ?Sized>(
    model: &M,
    p: &Params,
    law: &Law,
    s: &State,
    free: &Outputs,
    memory: Memory,
) -> (Input, Memory) {
    let mut memory = memory;
    let layout = model.layout();
    let lipm = model.lipm();
    let Law {
        set,
        holdable: (p_min, p_max),
        centre,
        mg,
    } = *law;
    let o = free;
    let xi = capture_point_of(model, free, set.hip);
    let c_star = xi + p.k_dcm * (xi - centre);
    let emergency = xi > p_max || xi < p_min;
    let cop_guess = c_star.clamp(p_min, p_max);

    let mut u = Input {
        cop: cop_guess,
        ..Input::default()
    };
    if let Some(fi) = layout.flywheel {
        u.tau_w = if set.hip {
            flywheel_torque(model, p, s, &u, fi, emergency, xi, mg, &mut memory)
        } else {
            hip_lock_torque(model, s, &u, fi, p.dt)
        };
    }
    let bang_cop = match (memory.bang, layout.flywheel) {
        (0, _) | (_, None) => None,
        (dir, Some(fi)) => {
            let (_, b) = flywheel_accel(model, s, &u, fi);
            let profile = BangProfile::remaining(
                f64::from(dir),
                s[fi],
                s[fi + 1],
                b * p.tau_max,
                p.theta_max,
            );
            profile.cop_landing_at(
                centre,
                xi,
                lipm.omega,
                f64::from(dir) * p.tau_max / mg,
                p.dt,
            )
        }
    };
    u.cop = match bang_cop {
        Some(cop) => cop.clamp(p_min, p_max),
        None if set.hip => (c_star - u.tau_w / mg).clamp(p_min, p_max),
        None => cop_guess,
    };
    if let (true, Some(hi)) = (set.height, layout.height) {
        let cmp = u.cop + u.tau_w / mg;
        let toward = (o.x - cmp) * o.xd < 0.0;
        u.zdd = vertical_acceleration(p, s[hi], s[hi + 1], emergency, toward);
    }
    (u, memory)
}

/// The rest of a bang-bang flywheel profile: accelerate for `t1`, brake for `t2`, ending at rest
/// at the angle limit (the flywheel's own drift `a0` neglected; exact for the LIPPFM).
#[derive(Debug, Clone, Copy, PartialEq)]
struct BangProfile {
    t1: f64,
    t2: f64,
}

impl BangProfile {
    /// From the flywheel angle and rate, the bang direction `dir`, the acceleration `alpha` that
    /// full torque gives, and the angle limit.
    fn remaining(dir: f64, theta: f64, rate: f64, alpha: f64, limit: f64) -> Self {
        let (a, r) = (dir * theta, dir * rate);
        if alpha <= 0.0 {
            return Self { t1: 0.0, t2: 0.0 };
        }
        // Peak rate r1 where braking must start: a + (r1^2 - r^2)/(2 alpha) + r1^2/(2 alpha) = limit.
        let r1 = (alpha * (limit - a) + 0.5 * r * r).max(0.0).sqrt();
        if r1 >= r {
            Self {
                t1: (r1 - r) / alpha,
                t2: r1 / alpha,
            }
        } else {
            Self {
                t1: 0.0,
                t2: r.max(0.0) / alpha,
            }
        }
    }

    /// The constant CoP that, held over the rest of the profile, brings the capture point `xi` to
    /// `target`: from `xi_dot = omega (xi - p - tau/(m g))`, with `shift = +-tau_max/(m g)`.
    /// `None` when the profile is (nearly) over.
    fn cop_landing_at(&self, target: f64, xi: f64, omega: f64, shift: f64, dt: f64) -> Option<f64> {
        let total = self.t1 + self.t2;
        if total < dt {
            return None;
        }
        let (e1, e) = ((-omega * self.t1).exp(), (-omega * total).exp());
        // I = integral of omega e^{-omega s} (tau(s)/(m g)) ds over the profile.
        let i = shift * ((1.0 - e1) - (e1 - e));
        let grow = 1.0 / e;
        Some((grow * (xi - i) - target) / (grow - 1.0))
    }
}

/// Torque of a stiff hip servo that keeps the flywheel at zero relative to the body when the hip
/// strategy is off (a structural joint, not a strategy: not limited to `tau_max`).
fn hip_lock_torque<M: BalanceModel + ?Sized>(
    model: &M,
    s: &State,
    u: &Input,
    fi: usize,
    dt: f64,
) -> f64 {
    let (a0, b) = flywheel_accel(model, s, u, fi);
    if b <= 0.0 {
        return 0.0;
    }
    // Deadbeat over a few steps: critically damped at 1/(10 dt).
    let w = 0.1 / dt;
    (-(w * w) * s[fi] - 2.0 * w * s[fi + 1] - a0) / b
}

/// Rate-index acceleration of the flywheel as an affine function of the torque: `(a0, b)`.
fn flywheel_accel<M: BalanceModel + ?Sized>(
    model: &M,
    s: &State,
    u: &Input,
    fi: usize,
) -> (f64, f64) {
    let a0 = model.derivative(s, &Input { tau_w: 0.0, ..*u })[fi + 1];
    let a1 = model.derivative(s, &Input { tau_w: 1.0, ..*u })[fi + 1];
    (a0, a1 - a0)
}

/// What the flywheel torque law does with a desired torque near the angle limit.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Limited {
    /// The desired torque is safe.
    Free(f64),
    /// Full braking.
    Brake(f64),
    /// The torque that brings the rate to zero within this step.
    Stop(f64),
}

impl Limited {
    fn torque(self) -> f64 {
        match self {
            Limited::Free(t) | Limited::Brake(t) | Limited::Stop(t) => t,
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn flywheel_torque<M: BalanceModel + ?Sized>(
    model: &M,
    p: &Params,
    s: &State,
    u: &Input,
    fi: usize,
    emergency: bool,
    xi: f64,
    mg: f64,
    memory: &mut Memory,
) -> f64 {
    let (theta, rate) = (s[fi], s[fi + 1]);
    let (a0, b) = flywheel_accel(model, s, u, fi);
    let (tau_max, theta_max, dt) = (p.tau_max, p.theta_max, p.dt);
    if b <= 0.0 || tau_max <= 0.0 {
        return 0.0;
    }
    if emergency && memory.bang == 0 {
        memory.bang = if xi > p.cop_max() { 1 } else { -1 };
    }
    let desired = if memory.bang != 0 {
        // Once started the bang-bang runs to its end, the flywheel at rest at its limit:
        // stopping early because xi re-entered the foot would let the braking push it out again.
        tau_max * f64::from(memory.bang)
    } else {
        // Critically damped hip servo towards zero. Beyond the torque that holds the hip still
        // (-a0/b), it may shift the CMP by half the capture point's margin in the foot.
        let w = p.return_omega;
        let tau = (-(w * w) * theta - 2.0 * w * rate - a0) / b;
        let margin = (p.cop_max() - xi).min(xi - p.cop_min()).max(0.0);
        let hold = (a0 / b).abs();
        tau.clamp(-hold - 0.5 * margin * mg, hold + 0.5 * margin * mg)
    };
    let limited = limit_braking(
        theta,
        rate,
        a0,
        b,
        desired.clamp(-tau_max, tau_max),
        tau_max,
        theta_max,
        dt,
    );
    if memory.bang != 0 && matches!(limited, Limited::Stop(_)) {
        memory.bang = 0;
    }
    limited.torque()
}

/// Overrides `desired` with braking when one step of it would leave too little room to stop
/// before `|angle| = limit`. Works for any double integrator `angle_dd = a0 + b u`, `|u| <= u_max`.
#[allow(clippy::too_many_arguments)]
fn limit_braking(
    angle: f64,
    rate: f64,
    a0: f64,
    b: f64,
    desired: f64,
    u_max: f64,
    limit: f64,
    dt: f64,
) -> Limited {
    let acc = a0 + b * desired;
    let rate1 = rate + acc * dt;
    let angle1 = angle + rate * dt + 0.5 * acc * dt * dt;
    if rate1 == 0.0 {
        return Limited::Free(desired);
    }
    let dir = rate1.signum();
    let brake = -dir * u_max;
    let decel = -(a0 + b * brake) * dir;
    // Aim slightly inside the limit: the one-step prediction holds a0 constant over the step.
    let room = limit * (1.0 - 1e-4) - dir * angle1;
    let must_brake = decel <= 0.0 || room <= 0.0 || rate1 * rate1 / (2.0 * decel) >= room;
    if !must_brake {
        return Limited::Free(desired);
    }
    let stop = (-rate / dt - a0) / b;
    if stop.abs() <= u_max && (stop - desired) * dir <= 0.0 {
        Limited::Stop(stop)
    } else {
        Limited::Brake(brake)
    }
}

fn vertical_acceleration(p: &Params, dz: f64, dzd: f64, emergency: bool, toward: bool) -> f64 {
    let a = p.zdd_max;
    if a <= 0.0 {
        return 0.0;
    }
    let desired = if emergency {
        if toward {
            a
        } else {
            -a
        }
    } else {
        (-dzd / p.dt).clamp(-a, a)
    };
    // Height range as a symmetric-enough band about nominal: [z_min - zc, z_max - zc].
    let (lo, hi) = (p.z_min - p.zc, p.z_max - p.zc);
    let centre = 0.5 * (lo + hi);
    let half = 0.5 * (hi - lo);
    limit_braking(dz - centre, dzd, 0.0, 1.0, desired, a, half, p.dt).torque()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn braking_keeps_a_double_integrator_within_its_limit() {
        let (dt, limit, u_max) = (1e-3, 0.5, 2.0);
        let (mut x, mut v) = (0.0f64, 0.0f64);
        let mut peak = 0.0f64;
        for _ in 0..5000 {
            let u = limit_braking(x, v, 0.0, 1.0, u_max, u_max, limit, dt).torque();
            x += v * dt + 0.5 * u * dt * dt;
            v += u * dt;
            peak = peak.max(x);
        }
        assert!(peak <= limit + 1e-9, "peak {peak}");
        assert!(peak > limit - 1e-3, "peak {peak}");
        assert!(v.abs() < 1e-6, "v {v}");
    }
}
