//! Foxglove's well-known messages in our MCAP files, with the `foxglove` crate's protobuf
//! schemas: `foxglove.SceneUpdate` draws each unit's scene in the 3D panel (written field by
//! field, [`encode_scene`]: it is the one written at every pose), `foxglove.Log` lists the
//! events in the Log panel, `foxglove.FrameTransforms` pose a walking robot's links (the URDF
//! the main job writes beside the recording) in the 3D panel (these two encoded by the crate).

use foxglove::schemas::{
    line_primitive, log, FrameTransform, FrameTransforms, Log, Quaternion, Timestamp, Vector3,
};
use foxglove::Encode;

use super::format::time_nanos;
use super::protobuf::Proto3;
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

/// Simulation time in s as a Foxglove timestamp's seconds and nanoseconds (negative and
/// non-finite times clamp to 0; u32 seconds hold 136 years of simulation).
fn sec_nsec(time: f64) -> (u32, u32) {
    let ns = time_nanos(time);
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    (sec, (ns % 1_000_000_000) as u32)
}

/// Simulation time in s as a Foxglove timestamp (negative and non-finite times clamp to 0).
pub fn timestamp(time: f64) -> Timestamp {
    let (sec, nsec) = sec_nsec(time);
    Timestamp::new(sec, nsec)
}

// The writers below put the fields of Foxglove's messages (`foxglove/*.proto`, as the
// `foxglove` crate's schemas number them) in field-number order.

/// `Vector3` / `Point3` fields.
fn xyz(w: &mut Proto3<'_>, [x, y, z]: [f64; 3]) {
    w.double(1, x);
    w.double(2, y);
    w.double(3, z);
}

/// `Color` fields: an 8-bit colour, opaque.
fn rgb8(w: &mut Proto3<'_>, [r, g, b]: [u8; 3]) {
    w.double(1, f64::from(r) / 255.0);
    w.double(2, f64::from(g) / 255.0);
    w.double(3, f64::from(b) / 255.0);
    w.double(4, 1.0);
}

/// `Pose` fields: at `[x, y, z]`, turned by `yaw` about z and then `pitch` about y (rad).
fn pose(w: &mut Proto3<'_>, at: [f64; 3], yaw: f64, pitch: f64) {
    // Most poses are not turned: sin_cos(0) is (0, 1) exactly, without the call.
    let half_sin_cos = |a: f64| {
        if a == 0.0 {
            (0.0, 1.0)
        } else {
            (0.5 * a).sin_cos()
        }
    };
    let (sy, cy) = half_sin_cos(yaw);
    let (sp, cp) = half_sin_cos(pitch);
    // position, then orientation: q = q_yaw * q_pitch.
    w.message(1, |v| xyz(v, at));
    w.message(2, |q| {
        q.double(1, -sy * sp);
        q.double(2, cy * sp);
        q.double(3, sy * cp);
        q.double(4, cy * cp);
    });
}

/// One pose of a unit's scene ([`super::scene`]) as a `foxglove.SceneUpdate` holding the scene
/// entity `unit` (replacing its previous pose), encoded into `out` (cleared first): balls as
/// spheres (labelled points also get a text), boxes as cubes, polylines as line strips, arrows
/// as arrows. Written field by field, the bytes prost writes for the same message: a recorded
/// unit has a pose every 10 ms, and building the message's structs first cost more than
/// writing its state samples.
pub fn encode_scene(unit: &str, time: f64, shapes: &[Shape], out: &mut Vec<u8>) {
    out.clear();
    Proto3(out).message(2, |e| {
        // SceneUpdate.entities
        let (sec, nsec) = sec_nsec(time);
        // timestamp: sec, nsec
        e.message(1, |t| {
            t.varint(1, sec.into());
            t.varint(2, nsec.into());
        });
        e.string(2, SCENE_FRAME); // frame_id
        e.string(3, unit); // id
        for shape in shapes {
            let Shape::Arrows(_, arrows, rgb) = shape else {
                continue;
            };
            // arrows
            for &(origin, v) in arrows {
                let length = v[0].hypot(v[2]);
                // Foxglove's arrow points along +x of its pose.
                let (yaw, pitch) = if v[0] < 0.0 {
                    (std::f64::consts::PI, -v[2].atan2(-v[0]))
                } else {
                    (0.0, -v[2].atan2(v[0]))
                };
                e.message(7, |a| {
                    a.message(1, |p| pose(p, origin, yaw, pitch));
                    a.double(2, 0.8 * length); // shaft_length
                    a.double(3, 0.015); // shaft_diameter
                    a.double(4, 0.2 * length); // head_length
                    a.double(5, 0.04); // head_diameter
                    a.message(6, |c| rgb8(c, *rgb));
                });
            }
        }
        for shape in shapes {
            let Shape::Boxes(_, boxes) = shape else {
                continue;
            };
            // cubes
            for b in boxes {
                e.message(8, |c| {
                    c.message(1, |p| pose(p, b.centre, 0.0, b.pitch));
                    c.message(2, |v| xyz(v, b.half.map(|h| 2.0 * h))); // size
                    c.message(3, |k| rgb8(k, b.rgb));
                });
            }
        }
        for shape in shapes {
            let Shape::Balls(_, balls) = shape else {
                continue;
            };
            // spheres
            for b in balls {
                e.message(9, |s| {
                    s.message(1, |p| pose(p, b.centre, 0.0, 0.0));
                    s.message(2, |v| xyz(v, [2.0 * b.radius; 3])); // size
                    s.message(3, |k| rgb8(k, b.rgb));
                });
            }
        }
        for shape in shapes {
            let Shape::Lines(_, strips, rgb) = shape else {
                continue;
            };
            // lines
            for strip in strips {
                e.message(11, |l| {
                    l.varint(1, line_primitive::Type::LineStrip as u64); // type
                    l.message(2, |p| pose(p, [0.0; 3], 0.0, 0.0));
                    l.double(3, 0.015); // thickness
                    for &at in strip {
                        l.message(5, |v| xyz(v, at)); // points
                    }
                    l.message(6, |k| rgb8(k, *rgb));
                });
            }
        }
        for shape in shapes {
            // The labelled points get their label above them.
            let Shape::Balls("points", balls) = shape else {
                continue;
            };
            // texts
            for b in balls {
                let [x, y, z] = b.centre;
                e.message(13, |t| {
                    t.message(1, |p| pose(p, [x, y, z + 0.04], 0.0, 0.0));
                    t.varint(2, 1); // billboard
                    t.double(3, 12.0); // font_size
                    t.varint(4, 1); // scale_invariant
                    t.message(5, |k| rgb8(k, b.rgb));
                    t.string(6, b.label); // text
                });
            }
        }
    });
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
    use foxglove::schemas::SceneUpdate;
    use foxglove::Decode;

    fn decoded(unit: &str, time: f64, shapes: &[Shape]) -> (Vec<u8>, SceneUpdate) {
        let mut buf = vec![1, 2, 3];
        encode_scene(unit, time, shapes, &mut buf);
        let back = SceneUpdate::decode(buf.as_slice()).expect("decodes");
        (buf, back)
    }

    fn every_part() -> Vec<Shape> {
        vec![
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
            Shape::Boxes(
                "body/flywheel",
                vec![Cuboid {
                    centre: [0.0, 0.0, 0.9],
                    half: [0.03, 0.06, 0.1],
                    pitch: 0.3,
                    rgb: [40, 160, 150],
                    label: "flywheel",
                }],
            ),
        ]
    }

    #[test]
    fn a_scene_decodes_with_every_part_where_the_shapes_say() {
        let (_, back) = decoded("lipm", 1.25, &every_part());
        assert!(back.deletions.is_empty());
        let [e] = back.entities.as_slice() else {
            panic!("one entity, got {}", back.entities.len());
        };
        assert_eq!((e.id.as_str(), e.frame_id.as_str()), ("lipm", "world"));
        assert_eq!(e.timestamp, Some(Timestamp::new(1, 250_000_000)));
        assert_eq!(
            e.lines[0].points[1],
            foxglove::schemas::Point3 {
                x: 0.03,
                y: 0.0,
                z: 0.8
            }
        );
        assert_eq!(e.lines[0].thickness, 0.015);
        assert_eq!(
            (
                e.cubes.len(),
                e.spheres.len(),
                e.texts.len(),
                e.arrows.len()
            ),
            (2, 1, 1, 1)
        );
        // Boxes in the order of their shapes, sized by their half sizes.
        let size = e.cubes[1].size.as_ref().expect("size");
        assert_eq!((size.x, size.y, size.z), (0.06, 0.12, 0.2));
        let q = e.cubes[1]
            .pose
            .as_ref()
            .and_then(|p| p.orientation.as_ref())
            .expect("orientation");
        // A pitch of 0.3 rad about +y.
        assert!((q.y - 0.15f64.sin()).abs() < 1e-15 && (q.w - 0.15f64.cos()).abs() < 1e-15);
        let sphere = &e.spheres[0];
        assert_eq!(sphere.size.as_ref().map(|s| s.x), Some(0.04));
        let colour = sphere.color.as_ref().expect("colour");
        assert_eq!(
            (colour.r, colour.g, colour.b, colour.a),
            (7.0 / 255.0, 8.0 / 255.0, 9.0 / 255.0, 1.0)
        );
        let text = &e.texts[0];
        assert_eq!(text.text, "COM");
        assert!(text.billboard && text.scale_invariant && text.font_size == 12.0);
        let above = text.pose.as_ref().and_then(|p| p.position.as_ref());
        assert_eq!(above.map(|v| (v.x, v.z)), Some((0.03, 0.8 + 0.04)));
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
    fn a_scene_is_the_bytes_the_foxglove_crate_writes_for_it() {
        // Also long strips: nested lengths of one, two and three bytes.
        let strip = |n: usize| (0..n).map(|i| [i as f64 * 0.01, 0.02, 0.5]).collect();
        let mut shapes = every_part();
        shapes.push(Shape::Lines("trail", vec![strip(3), strip(600)], [1, 1, 1]));
        for (unit, time, shapes) in [
            ("lipm", 1.25, every_part()),
            ("walking", 3.0, shapes),
            ("", 0.0, Vec::new()),
        ] {
            let (ours, back) = decoded(unit, time, &shapes);
            let mut theirs = Vec::new();
            encode(&back, &mut theirs).expect("encodes");
            assert_eq!(ours, theirs, "{unit} at {time}");
        }
    }

    #[test]
    fn a_backward_push_arrow_points_backward() {
        let (_, s) = decoded(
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
