//! A unit's 3D scene ([`ipm::telemetry::scene`]) as Rerun entities under
//! `/world/<run>/<unit>/`: one entity per part (`foot`, `band`, `body/links`, `body/masses`,
//! `body/flywheel`, `points`, `push`), the fixed parts static, the moving ones sent column-wise
//! over the poses of a batch (one `send_columns` per part). A walking robot's named frames (its
//! URDF links posed by the joint angles, and the frame the camera follows) go on
//! `/world/<run>/<unit>/frames/<frame>`, so the URDF that Rerun's loader reads (`ipm view`)
//! moves with the engine.

use re_sdk::log::TimeColumn;
use re_sdk::{EntityPath, RecordingStream, SerializedComponentColumn};
use re_sdk_types::archetypes::{
    Arrows3D, Boxes3D, CoordinateFrame, LineStrips3D, Points3D, Transform3D, ViewCoordinates,
};
use re_sdk_types::components::{Color, FillMode, LineStrip3D, RotationAxisAngle, TransformFrameId};
use re_sdk_types::datatypes::{Angle, Quaternion};

use ipm::telemetry::scene::{Ball, Cuboid, Frame, Shape};

use crate::ids::TIMELINE;

type ComponentColumns = Vec<SerializedComponentColumn>;

/// Instances per pose.
fn lengths<T>(rows: &[&[T]]) -> Vec<usize> {
    rows.iter().map(|r| r.len()).collect()
}

fn f32s([x, y, z]: [f64; 3]) -> [f32; 3] {
    [x as f32, y as f32, z as f32]
}

fn color([r, g, b]: [u8; 3]) -> Color {
    Color::from_rgb(r, g, b)
}

/// A rotation of `pitch` rad about +y.
fn pitch_quat(pitch: f64) -> Quaternion {
    let (s, c) = (0.5 * pitch).sin_cos();
    Quaternion::from_xyzw([0.0, s as f32, 0.0, c as f32])
}

/// Logs the parts that never move, once, as static rows, and that z is up.
pub fn log_fixed(
    rec: &RecordingStream,
    base: &str,
    shapes: &[Shape],
) -> Result<(), Box<dyn std::error::Error>> {
    rec.log_static(base, &ViewCoordinates::RIGHT_HAND_Z_UP())?;
    for shape in shapes {
        let path = format!("{base}/{}", shape.name());
        match shape {
            Shape::Boxes(_, boxes) => rec.log_static(path, &boxes_row(boxes))?,
            Shape::Lines(_, strips, rgb) => rec.log_static(
                path,
                &LineStrips3D::new(strips.iter().map(|s| strip(s)))
                    .with_colors([color(*rgb)])
                    .with_radii([0.008f32]),
            )?,
            Shape::Balls(_, balls) => rec.log_static(
                path,
                &Points3D::new(balls.iter().map(|b| f32s(b.centre)))
                    .with_colors(balls.iter().map(|b| color(b.rgb)))
                    .with_labels(balls.iter().map(|b| b.label)),
            )?,
            Shape::Arrows(..) | Shape::Frames(..) => {}
        }
    }
    Ok(())
}

/// The entity a frame's transform is logged on: `<base>/frames/<frame name>`, one frame per
/// entity (a relation is logged on one entity only).
pub fn frame_entity(base: &str, child: &str) -> String {
    format!("{base}/frames/{child}")
}

/// Sends each frame of the poses on its own entity: a `Transform3D` per pose from its parent
/// (the unit's entity frame when it has none) to it, and the entity's `CoordinateFrame` (what a
/// view with that entity as origin looks from).
fn send_frames(
    rec: &RecordingStream,
    base: &str,
    index: impl Fn() -> [TimeColumn; 1],
    rows: &[&[Frame]],
) -> Result<(), Box<dyn std::error::Error>> {
    let Some(first) = rows.first() else {
        return Ok(());
    };
    let unit_frame = TransformFrameId::from_entity_path(&EntityPath::from(base));
    for (k, frame) in first.iter().enumerate() {
        let of_frame = || rows.iter().filter_map(move |r| r.get(k));
        let n = rows.len();
        let parent = frame
            .parent
            .as_deref()
            .map_or_else(|| unit_frame.clone(), TransformFrameId::new);
        let child = TransformFrameId::new(&frame.child);
        let mut columns: ComponentColumns =
            Transform3D::update_fields()
                .with_many_translation(of_frame().map(|f| f32s(f.translation)))
                .with_many_rotation_axis_angle(of_frame().map(|f| {
                    RotationAxisAngle::new(f32s(f.axis), Angle::from_radians(f.angle as f32))
                }))
                .with_many_parent_frame(std::iter::repeat_n(parent, n))
                .with_many_child_frame(std::iter::repeat_n(child.clone(), n))
                .columns(vec![1; n])?
                .collect();
        columns.extend(
            CoordinateFrame::update_fields()
                .with_many_frame(std::iter::repeat_n(child, n))
                .columns(vec![1; n])?,
        );
        rec.send_columns(frame_entity(base, &frame.child), index(), columns)?;
    }
    Ok(())
}

fn boxes_row(boxes: &[Cuboid]) -> Boxes3D {
    Boxes3D::from_centers_and_half_sizes(
        boxes.iter().map(|b| f32s(b.centre)),
        boxes.iter().map(|b| f32s(b.half)),
    )
    .with_quaternions(boxes.iter().map(|b| pitch_quat(b.pitch)))
    .with_colors(boxes.iter().map(|b| color(b.rgb)))
    .with_labels(boxes.iter().map(|b| b.label))
    .with_fill_mode(FillMode::Solid)
}

fn strip(points: &[[f64; 3]]) -> LineStrip3D {
    LineStrip3D::from_iter(points.iter().map(|p| f32s(*p)))
}

/// Sends the moving parts of `poses` (one shape list per pose, every list with the same parts
/// in the same order, as [`ipm::telemetry::scene::UnitScene::shapes`] makes them) at `times`.
pub fn send_poses(
    rec: &RecordingStream,
    base: &str,
    times: &[f64],
    poses: &[Vec<Shape>],
) -> Result<(), Box<dyn std::error::Error>> {
    let Some(first) = poses.first() else {
        return Ok(());
    };
    let index = || {
        [TimeColumn::new_duration_secs(
            TIMELINE,
            times.iter().copied(),
        )]
    };
    for (part, shape) in first.iter().enumerate() {
        let of_part = || poses.iter().filter_map(move |p| p.get(part));
        let columns = match shape {
            Shape::Balls(..) => balls_columns(of_part().map(|s| match s {
                Shape::Balls(_, b) => b.as_slice(),
                _ => &[],
            }))?,
            Shape::Lines(_, _, rgb) => lines_columns(
                of_part().map(|s| match s {
                    Shape::Lines(_, l, _) => l.as_slice(),
                    _ => &[],
                }),
                *rgb,
            )?,
            Shape::Boxes(..) => {
                let rows: Vec<&[Cuboid]> = of_part()
                    .map(|s| match s {
                        Shape::Boxes(_, b) => b.as_slice(),
                        _ => &[],
                    })
                    .collect();
                if rows.iter().all(|r| r.is_empty()) {
                    // A part this unit does not have (no flywheel): no entity at all.
                    continue;
                }
                boxes_columns(&rows)?
            }
            Shape::Arrows(_, _, rgb) => arrows_columns(
                of_part().map(|s| match s {
                    Shape::Arrows(_, a, _) => a.as_slice(),
                    _ => &[],
                }),
                *rgb,
            )?,
            Shape::Frames(..) => {
                let rows: Vec<&[Frame]> = of_part()
                    .map(|s| match s {
                        Shape::Frames(_, f) => f.as_slice(),
                        _ => &[],
                    })
                    .collect();
                send_frames(rec, base, index, &rows)?;
                continue;
            }
        };
        rec.send_columns(format!("{base}/{}", shape.name()), index(), columns)?;
    }
    Ok(())
}

fn balls_columns<'a>(
    rows: impl Iterator<Item = &'a [Ball]>,
) -> Result<ComponentColumns, re_sdk::SerializationError> {
    let rows: Vec<&[Ball]> = rows.collect();
    let all = || rows.iter().flat_map(|r| r.iter());
    let cols = Points3D::update_fields()
        .with_positions(all().map(|b| f32s(b.centre)))
        .with_radii(all().map(|b| b.radius as f32))
        .with_colors(all().map(|b| color(b.rgb)))
        .with_labels(all().map(|b| b.label))
        .columns(lengths(&rows))?
        .collect::<ComponentColumns>();
    Ok(cols)
}

fn lines_columns<'a>(
    rows: impl Iterator<Item = &'a [Vec<[f64; 3]>]>,
    rgb: [u8; 3],
) -> Result<ComponentColumns, re_sdk::SerializationError> {
    let rows: Vec<&[Vec<[f64; 3]>]> = rows.collect();
    let all = || rows.iter().flat_map(|r| r.iter());
    let cols = LineStrips3D::update_fields()
        .with_strips(all().map(|s| strip(s)))
        .with_colors(all().map(|_| color(rgb)))
        .with_radii(all().map(|_| 0.006f32))
        .columns(lengths(&rows))?
        .collect::<ComponentColumns>();
    Ok(cols)
}

fn boxes_columns(rows: &[&[Cuboid]]) -> Result<ComponentColumns, re_sdk::SerializationError> {
    let all = || rows.iter().flat_map(|r| r.iter());
    let cols = Boxes3D::update_fields()
        .with_centers(all().map(|b| f32s(b.centre)))
        .with_half_sizes(all().map(|b| f32s(b.half)))
        .with_quaternions(all().map(|b| pitch_quat(b.pitch)))
        .with_colors(all().map(|b| color(b.rgb)))
        .with_many_fill_mode(all().map(|_| FillMode::Solid))
        .columns(lengths(rows))?
        .collect::<ComponentColumns>();
    Ok(cols)
}

fn arrows_columns<'a>(
    rows: impl Iterator<Item = &'a [([f64; 3], [f64; 3])]>,
    rgb: [u8; 3],
) -> Result<ComponentColumns, re_sdk::SerializationError> {
    let rows: Vec<&[([f64; 3], [f64; 3])]> = rows.collect();
    let all = || rows.iter().flat_map(|r| r.iter());
    let cols = Arrows3D::update_fields()
        .with_origins(all().map(|(o, _)| f32s(*o)))
        .with_vectors(all().map(|(_, v)| f32s(*v)))
        .with_colors(all().map(|_| color(rgb)))
        .with_radii(all().map(|_| 0.008f32))
        .columns(lengths(&rows))?
        .collect::<ComponentColumns>();
    Ok(cols)
}
