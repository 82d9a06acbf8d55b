//! The walking engine's robot as a URDF, generated from the parameters: what robotics tools
//! (Foxglove's 3D panel, RViz, simulators) load to draw or simulate it.
//!
//! Links: `pelvis` (the root, at the COM as the engine models it) with the `torso` fixed on
//! top; per leg (`left` at +y, `right` at -y) `hip` (after hip roll), `thigh`, `shin`, `ankle`
//! (after ankle pitch) and `foot`. Joints, revolute, in the IK's chain order
//! ([`super::ik`]): `<leg>_hip_roll` (about x), `<leg>_hip_pitch`, `<leg>_knee`,
//! `<leg>_ankle_pitch` (about y), `<leg>_ankle_roll` (about x), with the engine's signs: a
//! positive hip or ankle pitch swings the distal segment forward (+x), so its axis is -y; a
//! positive knee flexion swings the shin back (+y); a positive roll swings the foot left (+x
//! axis). The joint angles the engine outputs (`joint.<leg>.<joint>`) therefore pose this
//! robot as the engine's forward kinematics does. Masses are the paper's (`robot.m_*`), each
//! segment a uniform rod (torso: the flywheel's inertia), the feet boxes of the foot's size.

use std::fmt::Write as _;

use super::config::EngineConfig;
use crate::params::Params;

/// The legs: name and side (+1 left, -1 right).
const LEGS: [(&str, f64); 2] = [("left", 1.0), ("right", -1.0)];

/// Inertia of a uniform rod of mass `m` and length `l` about its centre, across it.
fn rod(m: f64, l: f64) -> f64 {
    m * l * l / 12.0
}

fn inertial(out: &mut String, mass: f64, at: [f64; 3], across: f64, along: f64) {
    let _ = write!(
        out,
        r#"    <inertial>
      <origin xyz="{} {} {}" rpy="0 0 0"/>
      <mass value="{mass}"/>
      <inertia ixx="{across}" ixy="0" ixz="0" iyy="{across}" iyz="0" izz="{along}"/>
    </inertial>
"#,
        at[0], at[1], at[2]
    );
}

fn visual(out: &mut String, at: [f64; 3], geometry: &str, material: &str) {
    let _ = write!(
        out,
        r#"    <visual>
      <origin xyz="{} {} {}" rpy="0 0 0"/>
      <geometry>{geometry}</geometry>
      <material name="{material}"/>
    </visual>
"#,
        at[0], at[1], at[2]
    );
}

#[allow(clippy::too_many_arguments)] // a URDF joint: every attribute named at the call
fn joint(
    out: &mut String,
    name: &str,
    parent: &str,
    child: &str,
    at: [f64; 3],
    axis: [f64; 3],
    limits: (f64, f64),
) {
    let _ = write!(
        out,
        r#"  <joint name="{name}" type="revolute">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="{} {} {}" rpy="0 0 0"/>
    <axis xyz="{} {} {}"/>
    <limit lower="{}" upper="{}" effort="100" velocity="20"/>
  </joint>
"#,
        at[0], at[1], at[2], axis[0], axis[1], axis[2], limits.0, limits.1
    );
}

/// The robot's name in the URDF (Rerun's URDF loader puts its geometry under `/<name>`).
pub const ROBOT_NAME: &str = "ipm_walker";
/// The root link: the pelvis, upright, midway between the hip joints.
pub const ROOT_LINK: &str = "pelvis";

/// A revolute joint of a leg: what the URDF declares and what a viewer poses it by.
#[derive(Debug, Clone, PartialEq)]
pub struct LegJoint {
    /// `<leg>_<joint>`, e.g. `left_knee`.
    pub name: String,
    /// Parent link.
    pub parent: String,
    /// Child link.
    pub child: String,
    /// The child's origin in the parent link at zero angle, m.
    pub origin: [f64; 3],
    /// Rotation axis (unit) in the parent link.
    pub axis: [f64; 3],
    /// Joint limits, rad.
    pub limits: (f64, f64),
    /// The engine output that holds its angle (`joint.<leg>.<joint>`).
    pub output: String,
}

/// The leg joints, left leg first, each in the IK's chain order from the pelvis down.
pub fn leg_joints(p: &Params, c: &EngineConfig) -> Vec<LegJoint> {
    let roll = (-c.roll_max, c.roll_max);
    let pitch = (-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2);
    let mut out = Vec::new();
    for (leg, side) in LEGS {
        let link = |part: &str| format!("{leg}_{part}");
        let chain = [
            (
                "hip_roll",
                ROOT_LINK.to_string(),
                link("hip"),
                [0.0, side * c.hip_offset, 0.0],
                [1.0, 0.0, 0.0],
                roll,
            ),
            (
                "hip_pitch",
                link("hip"),
                link("thigh"),
                [0.0; 3],
                [0.0, -1.0, 0.0],
                pitch,
            ),
            (
                "knee",
                link("thigh"),
                link("shin"),
                [0.0, 0.0, -p.l_thigh],
                [0.0, 1.0, 0.0],
                (0.0, c.knee_max),
            ),
            (
                "ankle_pitch",
                link("shin"),
                link("ankle"),
                [0.0, 0.0, -p.l_shin],
                [0.0, -1.0, 0.0],
                pitch,
            ),
            (
                "ankle_roll",
                link("ankle"),
                link("foot"),
                [0.0; 3],
                [1.0, 0.0, 0.0],
                roll,
            ),
        ];
        for (joint, parent, child, origin, axis, limits) in chain {
            out.push(LegJoint {
                name: format!("{leg}_{joint}"),
                parent,
                child,
                origin,
                axis,
                limits,
                output: format!("joint.{leg}.{joint}"),
            });
        }
    }
    out
}

/// The robot of `p` (masses, lengths, foot) and `c` (hip offset, joint limits) as URDF text.
pub fn robot_urdf(p: &Params, c: &EngineConfig) -> String {
    let mut u = format!(
        r#"<?xml version="1.0"?>
<!-- Generated by ipm from its parameters (ipm::engine::urdf); the walking engine's robot. -->
<robot name="{ROBOT_NAME}">
  <material name="body"><color rgba="0.43 0.51 0.59 1"/></material>
  <material name="torso"><color rgba="0.16 0.63 0.59 1"/></material>
  <material name="foot"><color rgba="0.75 0.75 0.75 1"/></material>
"#,
    );
    let torso = (12.0 * p.flywheel_inertia / p.m_c).sqrt();
    let pelvis_width = 2.0 * c.hip_offset + 0.04;
    let _ = writeln!(u, "  <link name=\"{ROOT_LINK}\">");
    visual(
        &mut u,
        [0.0; 3],
        &format!(r#"<box size="0.06 {pelvis_width} 0.04"/>"#),
        "body",
    );
    u.push_str("  </link>\n  <link name=\"torso\">\n");
    inertial(
        &mut u,
        p.m_c,
        [0.0, 0.0, 0.5 * torso],
        p.flywheel_inertia,
        0.0,
    );
    visual(
        &mut u,
        [0.0, 0.0, 0.5 * torso],
        &format!(r#"<box size="0.1 0.16 {torso}"/>"#),
        "torso",
    );
    u.push_str(
        r#"  </link>
  <joint name="torso_fixed" type="fixed">
    <parent link="pelvis"/>
    <child link="torso"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
"#,
    );
    let (heel, toe) = (-p.ankle_from_heel, p.foot_length - p.ankle_from_heel);
    for (leg, _) in LEGS {
        let link = |part: &str| format!("{leg}_{part}");
        for (part, mass, length) in [
            ("hip", 0.0, 0.0),
            ("thigh", p.m_thigh, p.l_thigh),
            ("shin", p.m_shin, p.l_shin),
            ("ankle", 0.0, 0.0),
        ] {
            let _ = writeln!(u, "  <link name=\"{}\">", link(part));
            if length > 0.0 {
                let centre = [0.0, 0.0, -0.5 * length];
                inertial(&mut u, mass, centre, rod(mass, length), 0.0);
                visual(
                    &mut u,
                    centre,
                    &format!(r#"<cylinder radius="0.02" length="{length}"/>"#),
                    "body",
                );
            }
            u.push_str("  </link>\n");
        }
        let _ = writeln!(u, "  <link name=\"{}\">", link("foot"));
        let foot_centre = [0.5 * (heel + toe), 0.0, -0.01];
        inertial(
            &mut u,
            p.m_foot,
            foot_centre,
            rod(p.m_foot, p.foot_length),
            0.0,
        );
        visual(
            &mut u,
            foot_centre,
            &format!(r#"<box size="{} {} 0.02"/>"#, p.foot_length, p.foot_width),
            "foot",
        );
        u.push_str("  </link>\n");
    }
    for j in leg_joints(p, c) {
        joint(
            &mut u, &j.name, &j.parent, &j.child, j.origin, j.axis, j.limits,
        );
    }
    u.push_str("</robot>\n");
    u
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_robot_has_the_five_joints_of_each_leg_and_the_papers_masses() {
        let (p, c) = (Params::default(), EngineConfig::default());
        let u = robot_urdf(&p, &c);
        for leg in ["left", "right"] {
            for j in ["hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"] {
                assert_eq!(
                    u.matches(&format!("<joint name=\"{leg}_{j}\" type=\"revolute\">"))
                        .count(),
                    1
                );
            }
        }
        let masses: f64 = u
            .split("<mass value=\"")
            .skip(1)
            .filter_map(|s| s.split('"').next()?.parse::<f64>().ok())
            .sum();
        let expected = p.m_c + 2.0 * (p.m_thigh + p.m_shin + p.m_foot);
        assert!(
            (masses - expected).abs() < 1e-12,
            "{masses} kg vs {expected}"
        );
    }
}
