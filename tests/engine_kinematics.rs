//! Leg IK against its forward kinematics, unreachable targets, and swing-foot boundary values.

use ipm::engine::ik::{LegGeometry, LegJoints};
use ipm::engine::support::Vec2;
use ipm::engine::swing::{Quintic, SwingTrajectory};

fn leg() -> LegGeometry {
    LegGeometry {
        thigh: 0.28,
        shin: 0.28,
        knee_max: 2.5,
        roll_max: 0.8,
    }
}

#[test]
fn forward_kinematics_of_the_ik_solution_reproduces_the_foot_target() {
    let g = leg();
    let mut worst = 0.0f64;
    for ix in -6..=6 {
        for iy in -4..=4 {
            for iz in 0..6 {
                let d = [0.03 * ix as f64, 0.03 * iy as f64, -0.30 - 0.04 * iz as f64];
                let sol = g.inverse(d);
                let reach = d.iter().map(|v| v * v).sum::<f64>().sqrt();
                if reach > g.max_reach() - 1e-6 || reach < g.min_reach() + 1e-6 {
                    continue;
                }
                assert!(sol.reachable, "{d:?}");
                let f = g.forward(&sol.joints);
                for k in 0..3 {
                    worst = worst.max((f[k] - d[k]).abs());
                }
                // Foot flat: the ankle cancels the leg's pitch and roll.
                let j = sol.joints;
                assert!(
                    (j.ankle_pitch + j.hip_pitch - j.knee).abs() < 1e-15
                        && (j.ankle_roll + j.hip_roll).abs() < 1e-15
                );
                assert!(j.knee >= 0.0, "the knee bends forward");
            }
        }
    }
    assert!(worst < 1e-9, "FK(IK(target)) off by {worst:e} m");
}

#[test]
fn straight_leg_geometry_matches_the_link_lengths() {
    // Independent fact: the straight leg hangs L1 + L2 below the hip; a 90-degree knee with the
    // thigh horizontal forward puts the ankle at (L1, 0, -L2).
    let g = leg();
    let down = g.forward(&LegJoints::default());
    assert!((down[2] + 0.56).abs() < 1e-15 && down[0].abs() < 1e-15);
    let bent = g.forward(&LegJoints {
        hip_pitch: std::f64::consts::FRAC_PI_2,
        knee: std::f64::consts::FRAC_PI_2,
        ..LegJoints::default()
    });
    assert!(
        (bent[0] - 0.28).abs() < 1e-15 && (bent[2] + 0.28).abs() < 1e-15,
        "{bent:?}"
    );
}

#[test]
fn unreachable_targets_are_clamped_and_flagged_never_nan() {
    let g = leg();
    let targets = [
        [0.0, 0.0, -0.70],
        [0.5, 0.0, -0.5],
        [0.0, 0.0, -0.01],
        [0.0, 0.0, 0.3],
        [0.0, 0.5, -0.1],
        [f64::NAN, 0.0, -0.4],
        [f64::INFINITY, 0.0, -0.4],
    ];
    for d in targets {
        let sol = g.inverse(d);
        assert!(!sol.reachable, "{d:?} flagged");
        let j = sol.joints;
        for v in [j.hip_roll, j.hip_pitch, j.knee, j.ankle_pitch, j.ankle_roll] {
            assert!(v.is_finite(), "{d:?} gives finite joints");
        }
    }
    // Too far straight down: clamped to the straight leg along the same direction.
    let sol = g.inverse([0.0, 0.0, -0.70]);
    let f = g.forward(&sol.joints);
    assert!((f[2] + 0.56).abs() < 1e-9 && sol.joints.knee.abs() < 1e-6);
}

#[test]
fn quintic_meets_its_boundary_conditions() {
    let q = Quintic::new([0.1, 0.3, -2.0], [0.4, 0.0, 0.0], 0.3);
    let [p0, v0, a0] = q.eval(0.0);
    let [p1, v1, a1] = q.eval(0.3);
    assert!((p0 - 0.1).abs() < 1e-15 && (v0 - 0.3).abs() < 1e-15 && (a0 + 2.0).abs() < 1e-15);
    assert!(
        (p1 - 0.4).abs() < 1e-12 && v1.abs() < 1e-11 && a1.abs() < 1e-9,
        "{p1} {v1} {a1}"
    );
    // Velocity is the derivative of position (central difference).
    let h = 1e-6;
    let fd = (q.eval(0.1 + h)[0] - q.eval(0.1 - h)[0]) / (2.0 * h);
    assert!((fd - q.eval(0.1)[1]).abs() < 1e-7);
}

#[test]
fn swing_foot_lifts_to_the_step_height_and_lands_at_rest() {
    let s = SwingTrajectory::new(Vec2::new(0.0, -0.05), Vec2::new(0.1, -0.05), 0.3, 0.03);
    let start = s.sample(0.0);
    let mid = s.sample(0.15);
    let end = s.sample(0.3);
    assert_eq!(start.pos, [0.0, -0.05, 0.0]);
    assert!((mid.pos[2] - 0.03).abs() < 1e-15 && (mid.pos[0] - 0.05).abs() < 1e-12);
    assert!((end.pos[0] - 0.1).abs() < 1e-12 && end.pos[2].abs() < 1e-15);
    assert!(start.vel.iter().chain(&end.vel).all(|v| v.abs() < 1e-10));
    // Re-targeting mid-swing keeps position and velocity continuous and lands on the new target.
    let mut r = s;
    let before = r.sample(0.1);
    r.retarget(0.1, Vec2::new(0.15, -0.07));
    let after = r.sample(0.1);
    for k in 0..3 {
        assert!(
            (before.pos[k] - after.pos[k]).abs() < 1e-12
                && (before.vel[k] - after.vel[k]).abs() < 1e-9
        );
    }
    let land = r.sample(0.3);
    assert!(
        (land.pos[0] - 0.15).abs() < 1e-12
            && (land.pos[1] + 0.07).abs() < 1e-12
            && land.vel.iter().all(|v| v.abs() < 1e-9)
    );
}
