//! Foxglove's well-known messages in our MCAP files, built with the `foxglove` crate (its
//! protobuf schemas and encoding): `foxglove.SceneUpdate` draws each unit's scene in the 3D panel,
//! `foxglove.Log` lists the events in the Log panel, `foxglove.FrameTransforms` pose a walking
//! robot's links (the URDF the main job writes beside the recording) in the 3D panel.

use foxglove::schemas::{
    line_primitive, log, ArrowPrimitive, Color, CubePrimitive, FrameTransform, FrameTransforms,
    LinePrimitive, Log, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
    TextPrimitive, Timestamp, Vector3,
};
use foxglove::Encode;

use super::format::time_nanos;
use super::scene::Shape;

/// Frame of every scene entity (the 3D panel's display frame).
pub const SCENE_FRAME: &str = "world";

/// `(name, encoding, data)` of the schema of a Foxglove message type.
pub fn schema<M: Encode>() -> Option<(String, String, Vec<u8>)> {
    M::get_schema().map(|s| (s.name, s.encoding, s.data.into_owned()))
}

/// Encodes `m` into `out` (cleared first).
pub fn encode<M: Encode>(m: &M, out: &mut Vec<u8>) -> Result<(), String> {
    out.clear();
    m.encode(out).map_err(|e| e.to_string())
}

/// Simulation time in s as a Foxglove timestamp (negative and non-finite times clamp to 0;
/// u32 seconds hold 136 years of simulation).
pub fn timestamp(time: f64) -> Timestamp {
    let ns = time_nanos(time);
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

fn point([x, y, z]: [f64; 3]) -> Point3 {
    Point3 { x, y, z }
}

fn rgb8([r, g, b]: [u8; 3]) -> Option<Color> {
    Some(Color {
        r: f64::from(r) / 255.0,
        g: f64::from(g) / 255.0,
        b: f64::from(b) / 255.0,
        a: 1.0,
    })
}

/// A pose at `[x, y, z]` turned by `yaw` about z and then `pitch` about y (rad).
fn pose([x, y, z]: [f64; 3], yaw: f64, pitch: f64) -> Option<Pose> {
    let (sy, cy) = (0.5 * yaw).sin_cos();
    let (sp, cp) = (0.5 * pitch).sin_cos();
    Some(Pose {
        position: Some(Vector3 { x, y, z }),
        // q = q_yaw * q_pitch.
        orientation: Some(Quaternion {
            x: -sy * sp,
            y: cy * sp,
            z: sy * cp,
            w: cy * cp,
        }),
    })
}

fn size([x, y, z]: [f64; 3]) -> Option<Vector3> {
    Some(Vector3 { x, y, z })
}

/// One pose of a unit's scene ([`super::scene`]) as the scene entity `unit`, replacing its
/// previous pose: balls as spheres (labelled points also get a text), boxes as cubes, polylines
/// as line strips, arrows as arrows.
pub fn scene_update(unit: &str, time: f64, shapes: &[Shape]) -> SceneUpdate {
    let mut e = SceneEntity {
        timestamp: Some(timestamp(time)),
        frame_id: SCENE_FRAME.into(),
        id: unit.into(),
        ..Default::default()
    };
    for shape in shapes {
        match shape {
            Shape::Balls(name, balls) => {
                for b in balls {
                    e.spheres.push(SpherePrimitive {
                        pose: pose(b.centre, 0.0, 0.0),
                        size: size([2.0 * b.radius; 3]),
                        color: rgb8(b.rgb),
                    });
                    if *name == "points" {
                        let [x, y, z] = b.centre;
                        e.texts.push(TextPrimitive {
                            pose: pose([x, y, z + 0.04], 0.0, 0.0),
                            billboard: true,
                            font_size: 12.0,
                            scale_invariant: true,
                            color: rgb8(b.rgb),
                            text: b.label.into(),
                        });
                    }
                }
            }
            Shape::Boxes(_, boxes) => e.cubes.extend(boxes.iter().map(|c| CubePrimitive {
                pose: pose(c.centre, 0.0, c.pitch),
                size: size(c.half.map(|h| 2.0 * h)),
                color: rgb8(c.rgb),
            })),
            Shape::Lines(_, strips, rgb) => e.lines.extend(strips.iter().map(|l| LinePrimitive {
                r#type: line_primitive::Type::LineStrip as i32,
                pose: pose([0.0; 3], 0.0, 0.0),
                thickness: 0.015,
                scale_invariant: false,
                points: l.iter().copied().map(point).collect(),
                color: rgb8(*rgb),
                ..Default::default()
            })),
            // The frames of a robot's links: a scene entity draws in one frame, so nothing here.
            Shape::Frames(..) => {}
            Shape::Arrows(_, arrows, rgb) => {
                e.arrows.extend(arrows.iter().map(|&(origin, v)| {
                    let length = v[0].hypot(v[2]);
                    // Foxglove's arrow points along +x of its pose.
                    let (yaw, pitch) = if v[0] < 0.0 {
                        (std::f64::consts::PI, -v[2].atan2(-v[0]))
                    } else {
                        (0.0, -v[2].atan2(v[0]))
                    };
                    ArrowPrimitive {
                        pose: pose(origin, yaw, pitch),
                        shaft_length: 0.8 * length,
                        shaft_diameter: 0.015,
                        head_length: 0.2 * length,
                        head_diameter: 0.04,
                        color: rgb8(*rgb),
                    }
                }))
            }
        }
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    }
}

/// An event as a Log record: `kind: detail`, named by the unit, WARNING for falls.
pub fn event_log(time: f64, line: &str, unit: &str, warning: bool) -> Log {
    Log {
        timestamp: Some(timestamp(time)),
        level: if warning {
            log::Level::Warning
        } else {
            log::Level::Info
        } as i32,
        message: line.into(),
        name: unit.into(),
        file: String::new(),
        line: 0,
    }
}

/// The named frames of `shapes` ([`Shape::Frames`]: a robot's links by its joint angles) as
/// `foxglove.FrameTransforms` at `time`, each from its parent (a frame without one from
/// [`SCENE_FRAME`]); `None` when the scene has none.
pub fn frame_transforms(time: f64, shapes: &[Shape]) -> Option<FrameTransforms> {
    let transforms: Vec<FrameTransform> = shapes
        .iter()
        .filter_map(|s| match s {
            Shape::Frames(_, frames) => Some(frames),
            _ => None,
        })
        .flatten()
        .map(|f| {
            let (s, c) = (0.5 * f.angle).sin_cos();
            let [x, y, z] = f.translation;
            FrameTransform {
                timestamp: Some(timestamp(time)),
                parent_frame_id: f.parent.clone().unwrap_or_else(|| SCENE_FRAME.into()),
                child_frame_id: f.child.clone(),
                translation: Some(Vector3 { x, y, z }),
                rotation: Some(Quaternion {
                    x: f.axis[0] * s,
                    y: f.axis[1] * s,
                    z: f.axis[2] * s,
                    w: c,
                }),
            }
        })
        .collect();
    (!transforms.is_empty()).then_some(FrameTransforms { transforms })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::telemetry::scene::{Ball, Cuboid};
    use foxglove::Decode;

    #[test]
    fn a_scene_round_trips_with_every_part() {
        let shapes = vec![
            Shape::Boxes(
                "foot",
                vec![Cuboid {
                    centre: [0.0, 0.0, -0.01],
                    half: [0.05, 0.04, 0.01],
                    pitch: 0.0,
                    rgb: [1, 2, 3],
                    label: "foot",
                }],
            ),
            Shape::Lines(
                "body/links",
                vec![vec![[0.0; 3], [0.03, 0.0, 0.8]]],
                [4, 5, 6],
            ),
            Shape::Balls(
                "points",
                vec![Ball {
                    centre: [0.03, 0.0, 0.8],
                    radius: 0.02,
                    rgb: [7, 8, 9],
                    label: "COM",
                }],
            ),
            Shape::Arrows(
                "push",
                vec![([-0.2, 0.0, 0.8], [0.23, 0.0, 0.0])],
                [9, 9, 9],
            ),
        ];
        let s = scene_update("lipm", 1.25, &shapes);
        let mut buf = Vec::new();
        encode(&s, &mut buf).expect("encodes");
        let back = SceneUpdate::decode(buf.as_slice()).expect("decodes");
        assert_eq!(back, s);
        let e = &back.entities[0];
        assert_eq!((e.id.as_str(), e.frame_id.as_str()), ("lipm", "world"));
        assert_eq!(e.timestamp, Some(Timestamp::new(1, 250_000_000)));
        assert_eq!(e.lines[0].points[1], point([0.03, 0.0, 0.8]));
        assert_eq!((e.cubes.len(), e.spheres.len(), e.texts.len()), (1, 1, 1));
        assert_eq!(e.texts[0].text, "COM");
        let arrow = &e.arrows[0];
        assert!((arrow.shaft_length + arrow.head_length - 0.23).abs() < 1e-12);
        let (name, encoding, data) = schema::<SceneUpdate>().expect("a schema");
        assert_eq!(
            (name.as_str(), encoding.as_str()),
            ("foxglove.SceneUpdate", "protobuf")
        );
        assert!(!data.is_empty());
    }

    #[test]
    fn a_backward_push_arrow_points_backward() {
        let s = scene_update(
            "u",
            0.0,
            &[Shape::Arrows(
                "push",
                vec![([0.2, 0.0, 0.5], [-0.2, 0.0, 0.0])],
                [0; 3],
            )],
        );
        let q = s.entities[0].arrows[0]
            .pose
            .as_ref()
            .and_then(|p| p.orientation.as_ref())
            .expect("orientation");
        // Turned half way round about z: +x becomes -x.
        assert!((q.z.abs() - 1.0).abs() < 1e-12 && q.w.abs() < 1e-12);
    }

    #[test]
    fn timestamps_clamp_bad_times_to_zero() {
        assert_eq!(timestamp(f64::NAN), Timestamp::new(0, 0));
        assert_eq!(timestamp(-1.0), Timestamp::new(0, 0));
        assert_eq!(timestamp(2.5e-9), Timestamp::new(0, 3));
    }
}
