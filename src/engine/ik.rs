//! Leg inverse and forward kinematics: hip roll, hip pitch, knee, ankle pitch, ankle roll.
//!
//! Frames: the pelvis is upright and not yawed, so its axes are the world's (x forward, y left,
//! z up); `d` is the ankle position relative to the hip joint in m. Chain: hip roll about x,
//! then hip pitch, knee and ankle pitch about the rolled y axis, then ankle roll; the foot is
//! kept flat (ankle pitch and roll cancel the leg's), the knee bends forward.
//! Angles in rad: pitch angles are positive when they swing the distal segment forward (+x),
//! the knee is the flexion (>= 0, straight leg 0), hip roll is positive when it swings the foot
//! to the left (+y). With `phi_t = hip_pitch` and `phi_s = hip_pitch - knee` (thigh and shin
//! angles from the vertical in the leg plane) the forward kinematics is
//! `dx = l1 sin(phi_t) + l2 sin(phi_s)`, `r = l1 cos(phi_t) + l2 cos(phi_s)`,
//! `dy = r sin(roll)`, `dz = -r cos(roll)`.

/// Joint angles of one leg, rad.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegJoints {
    /// Hip roll, rad (positive swings the foot left).
    pub hip_roll: f64,
    /// Hip pitch, rad (positive swings the thigh forward).
    pub hip_pitch: f64,
    /// Knee flexion, rad (0 straight, positive bent with the knee forward).
    pub knee: f64,
    /// Ankle pitch, rad (keeps the foot flat: `-(hip_pitch - knee)`).
    pub ankle_pitch: f64,
    /// Ankle roll, rad (keeps the foot flat: `-hip_roll`).
    pub ankle_roll: f64,
}

/// Leg dimensions and joint limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegGeometry {
    /// Thigh length `L_1`, m.
    pub thigh: f64,
    /// Shin length `L_2`, m.
    pub shin: f64,
    /// Largest knee flexion, rad (sets the shortest hip-ankle distance).
    pub knee_max: f64,
    /// Largest `|hip roll|`, rad.
    pub roll_max: f64,
}

/// An IK solution and whether the target had to be changed to reach it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IkSolution {
    /// The joint angles (always finite).
    pub joints: LegJoints,
    /// Whether the target was reachable; `false` means it was clamped to the nearest pose.
    pub reachable: bool,
}

impl LegGeometry {
    /// Longest hip-ankle distance (straight leg), m.
    pub fn max_reach(&self) -> f64 {
        self.thigh + self.shin
    }

    /// Shortest hip-ankle distance (knee at `knee_max`), m.
    pub fn min_reach(&self) -> f64 {
        let (a, b) = (self.thigh, self.shin);
        (a * a + b * b + 2.0 * a * b * self.knee_max.cos())
            .max(0.0)
            .sqrt()
    }

    /// Ankle position relative to the hip for the joint angles, m.
    pub fn forward(&self, j: &LegJoints) -> [f64; 3] {
        let phi_t = j.hip_pitch;
        let phi_s = j.hip_pitch - j.knee;
        let dx = self.thigh * phi_t.sin() + self.shin * phi_s.sin();
        let r = self.thigh * phi_t.cos() + self.shin * phi_s.cos();
        [dx, r * j.hip_roll.sin(), -r * j.hip_roll.cos()]
    }

    /// Joint angles that put the ankle at `d` (m, relative to the hip) with the foot flat.
    /// Unreachable targets (too far, too close, too far sideways, non-finite) are clamped to
    /// the nearest reachable pose along the same direction and flagged.
    pub fn inverse(&self, d: [f64; 3]) -> IkSolution {
        if !d.iter().all(|v| v.is_finite()) {
            return IkSolution {
                joints: LegJoints::default(),
                reachable: false,
            };
        }
        let mut reachable = true;
        let [dx, dy, dz] = d;
        let mut roll = dy.atan2(-dz);
        if roll.abs() > self.roll_max {
            roll = roll.clamp(-self.roll_max, self.roll_max);
            reachable = false;
        }
        // Distance below the hip in the rolled leg plane (negative if the foot is above it).
        let (sr, cr) = roll.sin_cos();
        let mut r = dy * sr - dz * cr;
        let mut x = dx;
        let mut dist = x.hypot(r);
        let (lo, hi) = (self.min_reach(), self.max_reach());
        if dist > hi || dist < lo || r <= 0.0 {
            reachable = false;
            if r <= 0.0 {
                r = r.abs().max(1e-9);
            }
            dist = x.hypot(r);
            let target = dist.clamp(lo, hi);
            let k = if dist > 0.0 { target / dist } else { 1.0 };
            if dist > 0.0 {
                x *= k;
                r *= k;
            } else {
                r = target;
            }
            dist = target;
        }
        // Residual off-plane component when roll was clamped is dropped: flagged above.
        let (l1, l2) = (self.thigh, self.shin);
        let cos_knee_inner = ((l1 * l1 + l2 * l2 - dist * dist) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
        let knee = std::f64::consts::PI - cos_knee_inner.acos();
        let beta = x.atan2(r);
        let cos_alpha = if dist > 0.0 {
            ((l1 * l1 + dist * dist - l2 * l2) / (2.0 * l1 * dist)).clamp(-1.0, 1.0)
        } else {
            1.0
        };
        let hip_pitch = beta + cos_alpha.acos();
        let joints = LegJoints {
            hip_roll: roll,
            hip_pitch,
            knee,
            ankle_pitch: -(hip_pitch - knee),
            ankle_roll: -roll,
        };
        IkSolution { joints, reachable }
    }
}
