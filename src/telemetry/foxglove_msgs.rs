//! Foxglove's well-known messages in our MCAP files, built with the `foxglove` crate (its
//! protobuf schemas and encoding): `foxglove.SceneUpdate` draws the pendulum in the 3D panel,
//! `foxglove.Log` lists the events in the Log panel.

use foxglove::schemas::{
    line_primitive, log, Color, LinePrimitive, Log, Point3, Pose, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};
use foxglove::Encode;

use super::format::time_nanos;
use super::pendulum::{COP_RGB, CP_RGB};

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

fn point(x: f64, z: f64) -> Point3 {
    Point3 { x, y: 0.0, z }
}

fn rgb(r: f64, g: f64, b: f64) -> Option<Color> {
    Some(Color { r, g, b, a: 1.0 })
}

fn rgb8([r, g, b]: [u8; 3]) -> Option<Color> {
    rgb(
        f64::from(r) / 255.0,
        f64::from(g) / 255.0,
        f64::from(b) / 255.0,
    )
}

fn at(x: f64, z: f64) -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x, y: 0.0, z }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    })
}

fn ball(x: f64, z: f64, diameter: f64, color: Option<Color>) -> SpherePrimitive {
    SpherePrimitive {
        pose: at(x, z),
        size: Some(Vector3 {
            x: diameter,
            y: diameter,
            z: diameter,
        }),
        color,
    }
}

/// One pose of a unit's pendulum as a scene entity `unit` (replacing its previous pose): the
/// leg from the ankle (origin) to the COM `(x, z)`, the COM as a ball, and, where streamed,
/// the CoP and the capture point on the ground, in the colours of [`super::pendulum`].
pub fn pendulum_scene(
    unit: &str,
    time: f64,
    com: (f64, f64),
    cop: Option<f64>,
    cp: Option<f64>,
) -> SceneUpdate {
    let (x, z) = com;
    let mut spheres = vec![ball(x, z, 0.08, rgb(0.9, 0.9, 0.9))];
    if let Some(c) = cop {
        spheres.push(ball(c, 0.0, 0.03, rgb8(COP_RGB)));
    }
    if let Some(c) = cp {
        spheres.push(ball(c, 0.0, 0.03, rgb8(CP_RGB)));
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![SceneEntity {
            timestamp: Some(timestamp(time)),
            frame_id: SCENE_FRAME.into(),
            id: unit.into(),
            lines: vec![LinePrimitive {
                r#type: line_primitive::Type::LineStrip as i32,
                pose: at(0.0, 0.0),
                thickness: 0.02,
                scale_invariant: false,
                points: vec![point(0.0, 0.0), point(x, z)],
                color: rgb(0.7, 0.7, 0.7),
                ..Default::default()
            }],
            spheres,
            ..Default::default()
        }],
    }
}

/// Moves the pendulum of a scene made by [`pendulum_scene`] with the same `cop`/`cp`
/// presence (the caller keeps that constant): only numbers change, nothing is allocated.
pub fn move_pendulum(
    scene: &mut SceneUpdate,
    time: f64,
    com: (f64, f64),
    cop: Option<f64>,
    cp: Option<f64>,
) {
    let Some(e) = scene.entities.first_mut() else {
        return;
    };
    let (x, z) = com;
    e.timestamp = Some(timestamp(time));
    if let Some(end) = e.lines.first_mut().and_then(|l| l.points.get_mut(1)) {
        *end = point(x, z);
    }
    let ground = [cop, cp].into_iter().flatten().map(|g| (g, 0.0));
    for (ball, (bx, bz)) in e
        .spheres
        .iter_mut()
        .zip(std::iter::once((x, z)).chain(ground))
    {
        ball.pose = at(bx, bz);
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

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::Decode;

    #[test]
    fn a_scene_round_trips_with_the_leg_from_ankle_to_com() {
        let s = pendulum_scene("lipm", 1.25, (0.03, 0.8), Some(0.01), Some(0.05));
        let mut buf = Vec::new();
        encode(&s, &mut buf).expect("encodes");
        let back = SceneUpdate::decode(buf.as_slice()).expect("decodes");
        assert_eq!(back, s);
        let e = &back.entities[0];
        assert_eq!((e.id.as_str(), e.frame_id.as_str()), ("lipm", "world"));
        assert_eq!(e.timestamp, Some(Timestamp::new(1, 250_000_000)));
        assert_eq!(e.lines[0].points, vec![point(0.0, 0.0), point(0.03, 0.8)]);
        let centres: Vec<(f64, f64)> = e
            .spheres
            .iter()
            .filter_map(|b| b.pose.as_ref().and_then(|p| p.position.as_ref()))
            .map(|p| (p.x, p.z))
            .collect();
        assert_eq!(centres, vec![(0.03, 0.8), (0.01, 0.0), (0.05, 0.0)]);
        let mut moved = pendulum_scene("lipm", 0.0, (0.0, 0.8), Some(0.0), Some(0.0));
        move_pendulum(&mut moved, 1.25, (0.03, 0.8), Some(0.01), Some(0.05));
        assert_eq!(
            moved, s,
            "moving a scene gives the scene made at the new pose"
        );
        let (name, encoding, data) = schema::<SceneUpdate>().expect("a schema");
        assert_eq!(
            (name.as_str(), encoding.as_str()),
            ("foxglove.SceneUpdate", "protobuf")
        );
        assert!(!data.is_empty());
    }

    #[test]
    fn timestamps_clamp_bad_times_to_zero() {
        assert_eq!(timestamp(f64::NAN), Timestamp::new(0, 0));
        assert_eq!(timestamp(-1.0), Timestamp::new(0, 0));
        assert_eq!(timestamp(2.5e-9), Timestamp::new(0, 3));
    }
}
