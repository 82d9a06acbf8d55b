//! Swing-foot trajectories: quintic polynomials in x and y, a lift profile in z.
//!
//! Horizontal: a quintic from the lift-off position (or, after a re-target, from the current
//! position, velocity and acceleration) to the touch-down position with zero velocity and
//! acceleration at touch-down: no impact velocity, no jerk step at the ends. Vertical:
//! `z(s) = 64 h s^3 (1 - s)^3`, `s = t / T_ss`, which peaks at the step height `h` at mid-swing
//! and has zero velocity and acceleration at lift-off and touch-down. The massless swing leg of
//! the paper's planner (its trajectory does not feed back into the COM dynamics here).

use super::support::Vec2;

/// `p(tau) = sum c_k tau^k` on `tau` in `[0, duration]`, clamped outside.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Quintic {
    /// Coefficients `c_0 .. c_5` (m, m/s, m/s^2, ...).
    pub c: [f64; 6],
    /// Length of the interval, s.
    pub duration: f64,
}

impl Quintic {
    /// From `(p0, v0, a0)` to `(p1, v1, a1)` in `duration` s (units m, m/s, m/s^2).
    pub fn new(start: [f64; 3], end: [f64; 3], duration: f64) -> Self {
        let [p0, v0, a0] = start;
        let [p1, v1, a1] = end;
        let t = duration;
        if t.is_nan() || t <= 0.0 {
            return Self {
                c: [p1, 0.0, 0.0, 0.0, 0.0, 0.0],
                duration: 0.0,
            };
        }
        let d = p1 - p0;
        let (t2, t3) = (t * t, t * t * t);
        let c3 = (20.0 * d - (8.0 * v1 + 12.0 * v0) * t - (3.0 * a0 - a1) * t2) / (2.0 * t3);
        let c4 =
            (-30.0 * d + (14.0 * v1 + 16.0 * v0) * t + (3.0 * a0 - 2.0 * a1) * t2) / (2.0 * t3 * t);
        let c5 = (12.0 * d - 6.0 * (v1 + v0) * t + (a1 - a0) * t2) / (2.0 * t3 * t2);
        Self {
            c: [p0, v0, 0.5 * a0, c3, c4, c5],
            duration,
        }
    }

    /// `(p, v, a)` at `tau` s (clamped to the interval).
    pub fn eval(&self, tau: f64) -> [f64; 3] {
        let t = tau.clamp(0.0, self.duration);
        let c = &self.c;
        let p = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
        let v = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])));
        let a = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]));
        [p, v, a]
    }
}

/// Swing-foot position (m, world frame) with velocity (m/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SwingSample {
    /// Position `[x, y, z]`, m.
    pub pos: [f64; 3],
    /// Velocity `[x, y, z]`, m/s.
    pub vel: [f64; 3],
}

/// One swing: horizontal quintics that start at step time `t_begin` and a lift profile over
/// the whole single support.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SwingTrajectory {
    /// Horizontal quintics (x, y) in the local time `t - t_begin`.
    pub xy: [Quintic; 2],
    /// Step time at which the quintics start (0 at lift-off, later after a re-target), s.
    pub t_begin: f64,
    /// Single-support duration, s.
    pub t_ss: f64,
    /// Peak foot height, m.
    pub height: f64,
    /// Touch-down target, m.
    pub target: Vec2,
}

impl SwingTrajectory {
    /// From `from` at rest (lift-off) to `to` in `t_ss` s with peak height `height`.
    pub fn new(from: Vec2, to: Vec2, t_ss: f64, height: f64) -> Self {
        let q = |a: f64, b: f64| Quintic::new([a, 0.0, 0.0], [b, 0.0, 0.0], t_ss);
        Self {
            xy: [q(from.x, to.x), q(from.y, to.y)],
            t_begin: 0.0,
            t_ss,
            height,
            target: to,
        }
    }

    /// Sample at step time `t` (s from lift-off).
    pub fn sample(&self, t: f64) -> SwingSample {
        let [x, vx, _] = self.xy[0].eval(t - self.t_begin);
        let [y, vy, _] = self.xy[1].eval(t - self.t_begin);
        let (z, vz) = lift(self.height, self.t_ss, t);
        SwingSample {
            pos: [x, y, z],
            vel: [vx, vy, vz],
        }
    }

    /// Re-targets at step time `t` to `to`, continuing from the current position, velocity and
    /// acceleration so the foot path stays smooth; the lift profile is kept.
    pub fn retarget(&mut self, t: f64, to: Vec2) {
        let remaining = (self.t_ss - t).max(0.0);
        let local = t - self.t_begin;
        let sx = self.xy[0].eval(local);
        let sy = self.xy[1].eval(local);
        self.xy = [
            Quintic::new(sx, [to.x, 0.0, 0.0], remaining),
            Quintic::new(sy, [to.y, 0.0, 0.0], remaining),
        ];
        self.t_begin = t;
        self.target = to;
    }
}

/// Lift profile `64 h s^3 (1-s)^3` and its rate at step time `t`.
fn lift(height: f64, t_ss: f64, t: f64) -> (f64, f64) {
    if t_ss.is_nan() || t_ss <= 0.0 {
        return (0.0, 0.0);
    }
    let s = (t / t_ss).clamp(0.0, 1.0);
    let q = s * (1.0 - s);
    let z = 64.0 * height * q * q * q;
    // d/ds [s^3 (1-s)^3] = 3 q^2 (1 - 2 s).
    let vz = 64.0 * height * 3.0 * q * q * (1.0 - 2.0 * s) / t_ss;
    (z, vz)
}
