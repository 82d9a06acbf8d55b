//! Push recovery during walking: ankle, hip and step strategies.
//!
//! The stabiliser asks for a CoP `p_des = p_ref + (1 + k)(xi - xi_ref)` per axis (capture-point
//! tracking: with `xi_dot = omega (xi - CMP)` the error decays as `e^{-k omega t}`; `k` is the
//! core's `control.k_dcm`). Then, as in the core controller (`strategy::balance`):
//! - **ankle**: the CoP is the projection of the demand onto the support polygon;
//! - **hip**: what the polygon cannot take is asked of the flywheel (torso pitch in x, hip roll
//!   in y): `tau = m g (p_des - p_ankle)` moves the CMP `p + tau/(m g)` onto the demand, within
//!   `|tau| <= tau_max` and braked so that `|theta| <= theta_max`; otherwise a critically damped
//!   servo returns the flywheel to zero (its CMP shift is compensated by the ankle);
//! - **step**: in single support the capture point is predicted to touch-down with the CMP
//!   pushed as far as ankle and hip allow. If the tracking error still left then exceeds a
//!   threshold, no non-stepping strategy can recover within the step: the swing foot is re-aimed
//!   at the planned foothold shifted by that predicted error (the capture point offset by the
//!   plan's own capture-point-to-foot offset), within reach, and the walk re-planned from it.

use super::com_analytic::capture_point_after;

/// Which recovery strategies the controller may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecoverySet {
    /// CoP feedback within the support polygon (without it the CoP follows the plan only).
    pub ankle: bool,
    /// Flywheel (hip) torque.
    pub hip: bool,
    /// Foot placement.
    pub step: bool,
}

impl RecoverySet {
    /// Ankle only.
    pub const ANKLE: RecoverySet = RecoverySet {
        ankle: true,
        hip: false,
        step: false,
    };
    /// Ankle and hip.
    pub const ANKLE_HIP: RecoverySet = RecoverySet {
        ankle: true,
        hip: true,
        step: false,
    };
    /// All three.
    pub const ALL: RecoverySet = RecoverySet {
        ankle: true,
        hip: true,
        step: true,
    };

    /// Text form: `ankle+hip+step`, `none`.
    pub fn name(&self) -> &'static str {
        match (self.ankle, self.hip, self.step) {
            (false, false, false) => "none",
            (true, false, false) => "ankle",
            (false, true, false) => "hip",
            (false, false, true) => "step",
            (true, true, false) => "ankle+hip",
            (true, false, true) => "ankle+step",
            (false, true, true) => "hip+step",
            (true, true, true) => "ankle+hip+step",
        }
    }

    /// Parses a `+`-separated set (`ankle`, `hip`, `step`) or `none`.
    pub fn parse(text: &str) -> Option<Self> {
        let t = text.trim().to_ascii_lowercase();
        if t == "none" {
            return Some(RecoverySet {
                ankle: false,
                hip: false,
                step: false,
            });
        }
        let mut set = RecoverySet {
            ankle: false,
            hip: false,
            step: false,
        };
        for part in t.split('+') {
            let flag = match part.trim() {
                "ankle" => &mut set.ankle,
                "hip" => &mut set.hip,
                "step" => &mut set.step,
                _ => return None,
            };
            if *flag {
                return None;
            }
            *flag = true;
        }
        Some(set)
    }
}

// The codes are stable: variable tables and saved states use them.
crate::codec::stable_codes! {
    /// The strategy in use, from the least to the most drastic.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default)]
    pub enum Strategy {
        /// No feedback (standing or walking on the plan alone).
        #[default]
        None = 0,
        /// CoP modulation within the support polygon.
        Ankle = 1,
        /// Flywheel torque beyond what the polygon allows.
        Hip = 2,
        /// The current step was re-aimed (latched until the step ends).
        Step = 3,
    }
}

impl Strategy {
    /// Name for logs and string outputs.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::None => "none",
            Strategy::Ankle => "ankle",
            Strategy::Hip => "hip",
            Strategy::Step => "step",
        }
    }
}

/// A change of the strategy in use.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StrategyEvent {
    /// Engine time, s.
    pub time: f64,
    /// Strategy before.
    pub from: Strategy,
    /// Strategy after.
    pub to: Strategy,
}

/// Limits and tuning of one flywheel axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HipServo {
    /// Torque limit, N m.
    pub tau_max: f64,
    /// Angle limit, rad.
    pub theta_max: f64,
    /// Flywheel angular acceleration per unit torque, 1/(kg m^2).
    pub accel_per_torque: f64,
    /// Natural frequency of the return to zero, rad/s.
    pub return_omega: f64,
}

/// What the hip decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HipTorque {
    /// Torque, N m.
    pub tau: f64,
    /// Whether the torque serves recovery (not only the return to zero or braking).
    pub recovering: bool,
}

/// Hip torque for a recovery demand `demand` (N m), flywheel angle `theta` (rad) and rate
/// `rate` (rad/s): the demand if there is one, else the return servo. Braking at full torque
/// overrides both when, one control step `dt` ahead, the stopping distance
/// `rate^2 / (2 b tau_max)` would exceed the room left before `theta_max`.
pub fn hip_torque(s: &HipServo, demand: f64, theta: f64, rate: f64, dt: f64) -> HipTorque {
    let b = s.accel_per_torque;
    if b.is_nan() || b <= 0.0 || s.tau_max.is_nan() || s.tau_max <= 0.0 {
        return HipTorque {
            tau: 0.0,
            recovering: false,
        };
    }
    let w = s.return_omega;
    let servo = (-(w * w) * theta - 2.0 * w * rate) / b;
    let recovering = demand.abs() > 1e-9;
    let wanted = if recovering { demand } else { servo }.clamp(-s.tau_max, s.tau_max);
    let rate1 = rate + b * wanted * dt;
    let theta1 = theta + rate * dt + 0.5 * b * wanted * dt * dt;
    if rate1 == 0.0 {
        return HipTorque {
            tau: wanted,
            recovering,
        };
    }
    let dir = rate1.signum();
    let room = s.theta_max * (1.0 - 1e-3) - dir * theta1;
    let stop = rate1 * rate1 / (2.0 * b * s.tau_max);
    if room <= 0.0 || stop >= room {
        // The exact torque that stops the flywheel this step, if it is within the limit.
        let halt = -rate / (b * dt);
        let tau = if halt.abs() <= s.tau_max {
            halt
        } else {
            -dir * s.tau_max
        };
        return HipTorque {
            tau,
            recovering: false,
        };
    }
    HipTorque {
        tau: wanted,
        recovering,
    }
}

/// Torque of a stiff hip lock that holds the flywheel at zero (used when the hip strategy is off
/// but the model has a hip joint, as in the core): critically damped at `0.1/dt`, not limited.
pub fn hip_lock_torque(accel_per_torque: f64, theta: f64, rate: f64, dt: f64) -> f64 {
    if accel_per_torque.is_nan() || accel_per_torque <= 0.0 {
        return 0.0;
    }
    let w = 0.1 / dt;
    (-(w * w) * theta - 2.0 * w * rate) / accel_per_torque
}

/// The capture-point error left at touch-down, m, after pushing the CMP as far as `margin` m
/// (>= 0) towards the error for the remaining `t_left` s: with the error `e` growing as
/// `xi_dot = omega (xi - CMP)`, `e(T) = e0 E - d (E - 1)`, `E = e^{omega T}`. Zero when the
/// non-stepping strategies can cancel it within the step.
pub fn residual_at_touchdown(e0: f64, omega: f64, t_left: f64, margin: f64) -> f64 {
    let dir = e0.signum();
    let left = capture_point_after(e0.abs(), margin.max(0.0), omega, t_left.max(0.0));
    if left > 0.0 {
        dir * left
    } else {
        0.0
    }
}
