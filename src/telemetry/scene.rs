//! The 3D scene of a balance-model unit, drawn the same by both recordings (Rerun's `/world`
//! entities, MCAP's `foxglove.SceneUpdate`): the body as its model is ([`BalanceModel::figure`]),
//! the foot with its CoP range, the COM, ZMP, capture point and CMP as labelled points, the push
//! as an arrow while it acts, and the band of capture points the strategy set can recover on
//! the ground.
//!
//! Frame: x forward, y left, z up, metres, the stance ankle at the origin; the models are
//! sagittal, so everything but the foot's width lies in y = 0. Poses are thinned to one per
//! [`POSE_EVERY`] of simulation time. The scene knows its model from the unit's announced
//! parameters (`model` of a study run, `fmi.model_identifier` of an FMU); a unit without them is
//! drawn as a LIPM (its whole mass at the COM on a massless leg).

use serde_json::Value;

use super::format::{RunParams, StateBatch};
use crate::engine::config::EngineConfig;
use crate::engine::controller::PLANNED_NAMES;
use crate::engine::ik::{LegGeometry, LegJoints};
use crate::engine::urdf::{leg_joints, LegJoint, ROOT_LINK};
use crate::model::{BalanceModel, Figure, Outputs};
use crate::models::{Model, ModelKind};
use crate::params::Params;
use crate::strategy::StrategySet;
use crate::study::theory;

/// Simulation time between two drawn poses, s: 100 poses per simulated second are smooth to
/// watch and a tenth of the samples of a 1 kHz run.
pub const POSE_EVERY: f64 = 0.01;

/// Colour of the COM (dark grey).
pub const COM_RGB: [u8; 3] = [60, 60, 60];
/// Colour of the ZMP (the CoP), orange.
pub const ZMP_RGB: [u8; 3] = [230, 120, 20];
/// Colour of the capture point, blue.
pub const CP_RGB: [u8; 3] = [30, 120, 230];
/// Colour of the CMP, purple.
pub const CMP_RGB: [u8; 3] = [150, 60, 190];
/// Colour of the body's masses and links (steel blue-grey).
pub const BODY_RGB: [u8; 3] = [110, 130, 150];
/// Colour of the flywheel (the upper body), teal.
pub const FLYWHEEL_RGB: [u8; 3] = [40, 160, 150];
/// Colour of the foot, light grey.
pub const FOOT_RGB: [u8; 3] = [190, 190, 190];
/// Colour of the push arrow, red.
pub const PUSH_RGB: [u8; 3] = [220, 40, 40];
/// Colour of the recoverable capture-point band on the ground, green.
pub const BAND_RGB: [u8; 3] = [60, 170, 80];

/// Arrow length per newton of push, m/N: a 50 N push is drawn 0.25 m long.
pub const PUSH_M_PER_N: f64 = 0.005;

/// Half width of the drawn foot (y), m: the models are sagittal, the width is for the eye.
const FOOT_HALF_WIDTH: f64 = 0.04;
/// Thickness of the drawn foot, m (its top is the ground, z = 0).
const FOOT_THICKNESS: f64 = 0.02;

/// A ball: a point mass or a labelled point.
#[derive(Debug, Clone, PartialEq)]
pub struct Ball {
    /// Centre `[x, y, z]`, m.
    pub centre: [f64; 3],
    /// Radius, m.
    pub radius: f64,
    /// Colour.
    pub rgb: [u8; 3],
    /// What it is (`COM`, `thigh`, ...).
    pub label: &'static str,
}

/// A box turned about the y axis (pitch).
#[derive(Debug, Clone, PartialEq)]
pub struct Cuboid {
    /// Centre `[x, y, z]`, m.
    pub centre: [f64; 3],
    /// Half sizes along its own axes, m.
    pub half: [f64; 3],
    /// Rotation about +y, rad (a positive angle tips its top forward, +x).
    pub pitch: f64,
    /// Colour.
    pub rgb: [u8; 3],
    /// What it is.
    pub label: &'static str,
}

/// One part of the scene, under a stable name (the Rerun entity `/world/<run>/<unit>/<name>`).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Balls.
    Balls(&'static str, Vec<Ball>),
    /// Polylines of one colour.
    Lines(&'static str, Vec<Vec<[f64; 3]>>, [u8; 3]),
    /// Boxes.
    Boxes(&'static str, Vec<Cuboid>),
    /// Arrows `(origin, vector)` of one colour; none while nothing is pushing.
    Arrows(&'static str, Vec<([f64; 3], [f64; 3])>, [u8; 3]),
    /// Named coordinate frames (the robot's links, by its URDF's joints, and the frame a camera
    /// follows); nothing drawn.
    Frames(&'static str, Vec<Frame>),
}

/// A named coordinate frame placed in its parent: translation, then a rotation about `axis`.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The parent frame; `None`: the unit's own frame (world, z up).
    pub parent: Option<String>,
    /// This frame's name (a URDF link name, or [`follow_frame`]).
    pub child: String,
    /// Where its origin is in the parent, m.
    pub translation: [f64; 3],
    /// Rotation axis (unit), in the parent.
    pub axis: [f64; 3],
    /// Rotation angle, rad.
    pub angle: f64,
}

/// The frame that follows a walking robot (its COM over the ground, not turning): what the
/// viewer's camera looks from, so the robot stays in view as it walks.
pub fn follow_frame(run: &str, unit: &str) -> String {
    format!("{run}/{unit}/follow")
}

impl Shape {
    /// The part's name.
    pub fn name(&self) -> &'static str {
        match self {
            Shape::Balls(n, ..)
            | Shape::Lines(n, ..)
            | Shape::Boxes(n, ..)
            | Shape::Arrows(n, ..)
            | Shape::Frames(n, ..) => n,
        }
    }
}

/// Columns of a batch the scene is drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Columns {
    x: usize,
    z: usize,
    xd: Option<usize>,
    zmp: Option<usize>,
    cp: Option<usize>,
    cmp: Option<usize>,
    theta: Option<usize>,
    push: Option<usize>,
}

impl Columns {
    fn of(b: &StateBatch) -> Option<Self> {
        let col = |name: &str| b.signals.iter().position(|s| s.name == name);
        Some(Self {
            x: col("com.x")?,
            z: col("com.z")?,
            xd: col("com.xd"),
            zmp: col("zmp"),
            cp: col("cp"),
            cmp: col("cmp"),
            theta: col("flywheel.theta"),
            push: col("input.push"),
        })
    }
}

/// Columns of a walking engine's batch: its legs and what it balances on.
#[derive(Debug, Clone, PartialEq, Eq)]
struct RobotColumns {
    com: [usize; 3],
    /// Ankle x, y, z of the left and right foot.
    feet: [[usize; 3]; 2],
    /// Hip roll, hip pitch, knee of the left and right leg.
    joints: [[usize; 3]; 2],
    zmp: Option<[usize; 2]>,
    zmp_ref: Option<[usize; 2]>,
    cp: Option<[usize; 2]>,
    push: Option<[usize; 2]>,
    /// The planned footholds ahead (`plan.next.x`, ...), nearest first; none from an engine
    /// that does not report its plan.
    plan: Vec<[usize; 2]>,
}

/// The legs' names, in the order of [`RobotColumns::feet`].
const LEGS: [&str; 2] = ["left", "right"];

impl RobotColumns {
    fn of(b: &StateBatch) -> Option<Self> {
        let col = |name: String| b.signals.iter().position(|s| s.name == name);
        let xyz = |prefix: &str| -> Option<[usize; 3]> {
            Some([
                col(format!("{prefix}.x"))?,
                col(format!("{prefix}.y"))?,
                col(format!("{prefix}.z"))?,
            ])
        };
        let xy = |prefix: &str| -> Option<[usize; 2]> {
            Some([col(format!("{prefix}.x"))?, col(format!("{prefix}.y"))?])
        };
        let leg = |leg: &str| -> Option<[usize; 3]> {
            Some([
                col(format!("joint.{leg}.hip_roll"))?,
                col(format!("joint.{leg}.hip_pitch"))?,
                col(format!("joint.{leg}.knee"))?,
            ])
        };
        Some(Self {
            com: xyz("com")?,
            feet: [xyz("foot.left")?, xyz("foot.right")?],
            joints: [leg(LEGS[0])?, leg(LEGS[1])?],
            zmp: xy("zmp"),
            zmp_ref: xy("zmp_ref"),
            cp: xy("cp"),
            push: col("push.fx".into())
                .zip(col("push.fy".into()))
                .map(|(x, y)| [x, y]),
            plan: PLANNED_NAMES
                .iter()
                .map_while(|k| xy(&format!("plan.{k}")))
                .collect(),
        })
    }
}

/// What a unit's body is.
#[derive(Debug, Clone)]
enum Body {
    /// A balance model in the sagittal plane.
    Model {
        columns: Columns,
        model: Model,
        /// Capture points the unit's strategy set recovers, if known.
        band: Option<(f64, f64)>,
    },
    /// The walking engine's robot: two 5-DoF legs under a pelvis, drawn from its joint angles.
    Robot {
        columns: RobotColumns,
        leg: LegGeometry,
        /// The URDF's leg joints with the column of each angle.
        joints: Vec<(LegJoint, usize)>,
        /// The frame the camera follows.
        follow: String,
    },
}

/// What a walking robot's scene remembers between poses: where its feet landed (kept as
/// footprints) and where the swing foot went.
#[derive(Debug, Clone, Default)]
struct Trail {
    footprints: Vec<[f64; 3]>,
    on_ground: [bool; 2],
    swing: std::collections::VecDeque<[f64; 3]>,
}

/// Footprints kept (the most recent).
const MAX_FOOTPRINTS: usize = 200;
/// Swing-foot positions kept: one second of poses.
const SWING_PATH_POSES: usize = 100;
/// Colour of the footprints the robot left, a lighter grey than its feet.
pub const FOOTPRINT_RGB: [u8; 3] = [225, 225, 225];
/// Colour of the planned footholds' outlines, the blue of the capture point they are placed by.
pub const PLAN_RGB: [u8; 3] = CP_RGB;
/// Colour of the swing foot's path, gold.
pub const SWING_RGB: [u8; 3] = [200, 170, 40];

impl Trail {
    /// Notes an ankle: a foot that reaches the ground leaves a footprint, one in the air
    /// extends the swing path.
    fn note(&mut self, side: usize, ankle: [f64; 3], grounded: bool) {
        if grounded && !self.on_ground[side] {
            if self.footprints.len() == MAX_FOOTPRINTS {
                self.footprints.remove(0);
            }
            self.footprints.push(ankle);
        }
        if !grounded {
            if self.swing.len() == SWING_PATH_POSES {
                self.swing.pop_front();
            }
            self.swing.push_back(ankle);
        }
        self.on_ground[side] = grounded;
    }
}

/// How one unit is drawn: its body (a model, or the walking robot) with the parameters of its
/// announcement, and the columns of its batches.
#[derive(Debug, Clone)]
pub struct UnitScene {
    body: Body,
    trail: Trail,
    /// Heel and toe x relative to the ankle, m.
    foot: (f64, f64),
    /// Foot width, m.
    foot_width: f64,
}

impl UnitScene {
    /// The scene of a unit whose batches look like `b` (`None` without `com.x` and `com.z`:
    /// nothing to draw), with its announced parameters if any arrived.
    pub fn new(b: &StateBatch, announced: Option<&RunParams>) -> Option<Self> {
        let params = announced.map(|a| &a.params);
        let p = params.map_or_else(Params::default, parameters);
        let foot = (-p.ankle_from_heel, p.foot_length - p.ankle_from_heel);
        if let Some(columns) = RobotColumns::of(b) {
            let leg = LegGeometry {
                thigh: p.l_thigh,
                shin: p.l_shin,
                // Drawing only: the limits do not matter.
                knee_max: std::f64::consts::PI,
                roll_max: std::f64::consts::FRAC_PI_2,
            };
            let mut config = EngineConfig::default();
            if let Some(offset) = params.and_then(|a| a.get("walk.hip_offset")?.as_f64()) {
                config.hip_offset = offset;
            }
            let col = |name: &str| b.signals.iter().position(|s| s.name == name);
            let joints = leg_joints(&p, &config)
                .into_iter()
                .filter_map(|j| col(&j.output).map(|c| (j, c)))
                .collect();
            return Some(Self {
                body: Body::Robot {
                    columns,
                    leg,
                    joints,
                    follow: follow_frame(&b.run, &b.unit),
                },
                trail: Trail::default(),
                foot,
                foot_width: p.foot_width,
            });
        }
        let columns = Columns::of(b)?;
        let kind = params.and_then(model_kind);
        let model = kind
            .and_then(|k| Model::new(k, &p).ok())
            .unwrap_or_else(|| Model::Lipm(crate::models::lipm::Lipm::new(&p)));
        let band = kind.zip(params.and_then(strategies)).map(|(k, set)| {
            let band = theory::band(k, set, &p);
            (band.lo, band.hi)
        });
        Some(Self {
            body: Body::Model {
                columns,
                model,
                band,
            },
            trail: Trail::default(),
            foot,
            foot_width: 2.0 * FOOT_HALF_WIDTH,
        })
    }

    /// The parts that never move: a model's foot and its recoverable capture-point band (the
    /// robot's feet move: none).
    pub fn fixed_shapes(&self) -> Vec<Shape> {
        let Body::Model { band, .. } = &self.body else {
            return Vec::new();
        };
        let mut shapes = vec![self.foot_shape()];
        if let Some((lo, hi)) = *band {
            shapes.push(Shape::Lines(
                "band",
                vec![vec![[lo, 0.0, 0.002], [hi, 0.0, 0.002]]],
                BAND_RGB,
            ));
        }
        shapes
    }

    /// The moving parts in row `r` of `b` (a batch of the same unit, rows in time order),
    /// always the same parts in the same order: the body, the labelled points and the push (no
    /// arrow while none acts); for the robot also its footprints and swing path so far.
    pub fn shapes(&mut self, b: &StateBatch, r: usize) -> Vec<Shape> {
        match &self.body {
            Body::Model { columns, model, .. } => self.model_shapes(columns, model, b, r),
            Body::Robot { columns, leg, .. } => {
                let (columns, leg) = (columns.clone(), *leg);
                let (mut shapes, pelvis) = self.robot_shapes(&columns, &leg, b, r);
                if let Body::Robot { joints, follow, .. } = &self.body {
                    let frames = robot_frames(&columns, joints, follow, (b, r), pelvis);
                    shapes.push(Shape::Frames("frames", frames));
                }
                shapes
            }
        }
    }

    fn model_shapes(&self, c: &Columns, model: &Model, b: &StateBatch, r: usize) -> Vec<Shape> {
        let v = |i: usize| b.values.get(i).and_then(|col| col.get(r)).copied();
        let opt = |i: Option<usize>| i.and_then(v);
        let (x, z) = (v(c.x).unwrap_or(0.0), v(c.z).unwrap_or(0.0));
        let out = Outputs {
            x,
            xd: opt(c.xd).unwrap_or(0.0),
            z,
            theta_w: opt(c.theta).unwrap_or(0.0),
            ..Outputs::default()
        };
        let mut shapes = body_shapes(&model.figure(&out));
        let ground = |label, i: Option<usize>, rgb| {
            opt(i).map(|g| Ball {
                centre: [g, 0.0, 0.0],
                radius: 0.012,
                rgb,
                label,
            })
        };
        let mut points = vec![Ball {
            centre: [x, 0.0, z],
            radius: 0.02,
            rgb: COM_RGB,
            label: "COM",
        }];
        points.extend(
            [
                ground("ZMP", c.zmp, ZMP_RGB),
                ground("CP", c.cp, CP_RGB),
                ground("CMP", c.cmp, CMP_RGB),
            ]
            .into_iter()
            .flatten(),
        );
        shapes.push(Shape::Balls("points", points));
        let push = opt(c.push).filter(|f| *f != 0.0 && f.is_finite());
        // The arrow ends at the COM, coming from the side the force pushes from.
        let arrows = push
            .map(|f| {
                let len = f * PUSH_M_PER_N;
                vec![([x - len, 0.0, z], [len, 0.0, 0.0])]
            })
            .unwrap_or_default();
        shapes.push(Shape::Arrows("push", arrows, PUSH_RGB));
        shapes
    }

    fn foot_shape(&self) -> Shape {
        Shape::Boxes("foot", vec![self.sole([0.0; 3], "foot (CoP range)")])
    }

    /// A foot's sole under the ankle at `ankle`, its top at the ankle's height.
    fn sole(&self, ankle: [f64; 3], label: &'static str) -> Cuboid {
        let (heel, toe) = self.foot;
        let [x, y, z] = ankle;
        Cuboid {
            centre: [x + 0.5 * (heel + toe), y, z - 0.5 * FOOT_THICKNESS],
            half: [
                0.5 * (toe - heel),
                0.5 * self.foot_width,
                0.5 * FOOT_THICKNESS,
            ],
            pitch: 0.0,
            rgb: FOOT_RGB,
            label,
        }
    }

    /// Outlines (closed, just above the ground) of the planned footholds not yet stood on: a
    /// foothold the plan repeats, or where a foot already stands, is drawn once or not at all.
    fn planned_outlines(&self, c: &RobotColumns, v: &dyn Fn(usize) -> f64) -> Vec<Vec<[f64; 3]>> {
        let near = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-3;
        let standing: Vec<[f64; 2]> = c
            .feet
            .iter()
            .map(|f| [v(f[0]), v(f[1]), v(f[2])])
            .filter(|f| f[2].abs() < 1e-3)
            .map(|f| [f[0], f[1]])
            .collect();
        let mut drawn: Vec<[f64; 2]> = Vec::new();
        for &[x, y] in &c.plan {
            let at = [v(x), v(y)];
            let seen = drawn.iter().chain(&standing).any(|&p| near(p, at));
            if at.iter().all(|c| c.is_finite()) && !seen {
                drawn.push(at);
            }
        }
        drawn
            .iter()
            .map(|&[x, y]| {
                let corners = self.sole_corners([x, y, 0.0]);
                corners
                    .iter()
                    .chain(corners.first())
                    .map(|&(cx, cy)| [cx, cy, 0.003])
                    .collect()
            })
            .collect()
    }

    /// The corners of a sole on the ground plane, counter-clockwise.
    fn sole_corners(&self, [x, y, _]: [f64; 3]) -> [(f64, f64); 4] {
        let (heel, toe) = self.foot;
        let w = 0.5 * self.foot_width;
        [
            (x + heel, y - w),
            (x + toe, y - w),
            (x + toe, y + w),
            (x + heel, y + w),
        ]
    }

    fn robot_shapes(
        &mut self,
        c: &RobotColumns,
        leg: &LegGeometry,
        b: &StateBatch,
        r: usize,
    ) -> (Vec<Shape>, [f64; 3]) {
        let v = |i: usize| cell(b, r, i);
        let xyz = |[x, y, z]: [usize; 3]| [v(x), v(y), v(z)];
        let com = xyz(c.com);
        let mut balls = Vec::new();
        let mut links = Vec::new();
        let mut soles = Vec::new();
        let mut support = Vec::new();
        let mut hips = Vec::new();
        for (side, name) in LEGS.iter().enumerate() {
            let ankle = xyz(c.feet[side]);
            let [roll, pitch, knee] = c.joints[side].map(v);
            let p = robot_leg(leg, ankle, roll, pitch, knee);
            links.push(vec![p.hip, p.knee, ankle]);
            hips.push(p.hip);
            for (at, what) in [(p.hip, "hip"), (p.knee, "knee"), (ankle, "ankle")] {
                balls.push(Ball {
                    centre: at,
                    radius: 0.02,
                    rgb: BODY_RGB,
                    label: joint_label(name, what),
                });
            }
            soles.push(self.sole(ankle, if side == 0 { "left foot" } else { "right foot" }));
            // A foot on the ground (within 1 mm) supports.
            let grounded = ankle[2].abs() < 1e-3;
            self.trail.note(side, ankle, grounded);
            if grounded {
                support.extend(self.sole_corners(ankle));
            }
        }
        let pelvis = [
            0.5 * (hips[0][0] + hips[1][0]),
            0.5 * (hips[0][1] + hips[1][1]),
            0.5 * (hips[0][2] + hips[1][2]),
        ];
        links.push(vec![hips[0], hips[1]]);
        let torso = Cuboid {
            centre: [pelvis[0], pelvis[1], pelvis[2] + 0.15],
            half: [0.05, 0.08, 0.15],
            pitch: 0.0,
            rgb: FLYWHEEL_RGB,
            label: "torso",
        };
        let ground = |label, i: Option<[usize; 2]>, rgb| {
            i.map(|[x, y]| Ball {
                centre: [v(x), v(y), 0.0],
                radius: 0.012,
                rgb,
                label,
            })
        };
        let mut points = vec![Ball {
            centre: com,
            radius: 0.02,
            rgb: COM_RGB,
            label: "COM",
        }];
        points.extend(
            [
                ground("ZMP", c.zmp, ZMP_RGB),
                ground("ZMP ref", c.zmp_ref, BAND_RGB),
                ground("CP", c.cp, CP_RGB),
            ]
            .into_iter()
            .flatten(),
        );
        let hull = convex_hull(&support);
        let polygon: Vec<[f64; 3]> = hull
            .iter()
            .chain(hull.first())
            .map(|&(x, y)| [x, y, 0.001])
            .collect();
        let push = c
            .push
            .map(|[fx, fy]| [v(fx), v(fy)])
            .filter(|f| f.iter().all(|c| c.is_finite()) && (f[0] != 0.0 || f[1] != 0.0));
        let arrows = push
            .map(|[fx, fy]| {
                let vec = [fx * PUSH_M_PER_N, fy * PUSH_M_PER_N, 0.0];
                vec![([com[0] - vec[0], com[1] - vec[1], com[2]], vec)]
            })
            .unwrap_or_default();
        let footprints = self
            .trail
            .footprints
            .iter()
            .map(|&at| Cuboid {
                rgb: FOOTPRINT_RGB,
                ..self.sole([at[0], at[1], at[2] - 0.002], "footprint")
            })
            .collect();
        let swing = vec![self.trail.swing.iter().copied().collect()];
        let planned = self.planned_outlines(c, &v);
        let shapes = vec![
            Shape::Boxes("footprints", footprints),
            Shape::Lines("planned", planned, PLAN_RGB),
            Shape::Lines("swing_path", swing, SWING_RGB),
            Shape::Boxes("feet", soles),
            Shape::Lines("support", vec![polygon], BAND_RGB),
            Shape::Lines("body/links", links, BODY_RGB),
            Shape::Balls("body/joints", balls),
            Shape::Boxes("body/torso", vec![torso]),
            Shape::Balls("points", points),
            Shape::Arrows("push", arrows, PUSH_RGB),
        ];
        (shapes, pelvis)
    }
}

/// Column `i` of row `r` (0 where the batch has no such cell: drawing never fails).
fn cell(b: &StateBatch, r: usize, i: usize) -> f64 {
    b.values
        .get(i)
        .and_then(|col| col.get(r))
        .copied()
        .unwrap_or(0.0)
}

/// The robot's frames at row `r`, given the pelvis (the URDF's root, upright, midway between
/// the hips the engine's kinematics puts over the ankles, as [`UnitScene::shapes`] draws it):
/// each leg joint's child link by its angle, and the frame the camera follows (the COM over the
/// ground).
fn robot_frames(
    c: &RobotColumns,
    joints: &[(LegJoint, usize)],
    follow: &str,
    (b, r): (&StateBatch, usize),
    pelvis: [f64; 3],
) -> Vec<Frame> {
    let com = c.com.map(|i| cell(b, r, i));
    let mut frames = vec![
        Frame {
            parent: None,
            child: follow.to_string(),
            translation: [com[0], com[1], 0.0],
            axis: [0.0, 0.0, 1.0],
            angle: 0.0,
        },
        Frame {
            parent: None,
            child: ROOT_LINK.to_string(),
            translation: pelvis,
            axis: [0.0, 0.0, 1.0],
            angle: 0.0,
        },
    ];
    frames.extend(joints.iter().map(|(j, col)| Frame {
        parent: Some(j.parent.clone()),
        child: j.child.clone(),
        translation: j.origin,
        axis: j.axis,
        angle: cell(b, r, *col),
    }));
    frames
}

/// A kinematic chain's end in its base frame: rotation (row-major) and position (the tests
/// chain the URDF's frames with it, against the engine's own kinematics).
#[cfg(test)]
#[derive(Debug, Clone, Copy)]
struct Chain {
    rot: [[f64; 3]; 3],
    at: [f64; 3],
}

#[cfg(test)]
impl Default for Chain {
    fn default() -> Self {
        Self {
            rot: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            at: [0.0; 3],
        }
    }
}

#[cfg(test)]
impl Chain {
    /// The chain extended by a joint at `origin` (in the current end frame) turning `angle`
    /// about `axis` (Rodrigues' formula).
    fn then(self, origin: [f64; 3], axis: [f64; 3], angle: f64) -> Self {
        let at =
            [0, 1, 2].map(|i| self.at[i] + (0..3).map(|k| self.rot[i][k] * origin[k]).sum::<f64>());
        let (s, c) = angle.sin_cos();
        let [x, y, z] = axis;
        let t = 1.0 - c;
        let r = [
            [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
            [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
            [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
        ];
        let rot =
            [0, 1, 2].map(|i| [0, 1, 2].map(|j| (0..3).map(|k| self.rot[i][k] * r[k][j]).sum()));
        Self { rot, at }
    }
}

/// Where a robot leg's joints are, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegPoints {
    /// Hip joint, m.
    pub hip: [f64; 3],
    /// Knee, m.
    pub knee: [f64; 3],
}

/// The hip and knee of a leg whose ankle is at `ankle` with joint angles hip roll, hip pitch
/// and knee: the engine's forward kinematics ([`LegGeometry::forward`]) run from the ankle up
/// (the pelvis is upright, so the hip is the ankle minus the hip-to-ankle vector).
pub fn robot_leg(
    leg: &LegGeometry,
    ankle: [f64; 3],
    roll: f64,
    pitch: f64,
    knee: f64,
) -> LegPoints {
    let joints = LegJoints {
        hip_roll: roll,
        hip_pitch: pitch,
        knee,
        ..LegJoints::default()
    };
    let d = leg.forward(&joints);
    let hip = [ankle[0] - d[0], ankle[1] - d[1], ankle[2] - d[2]];
    // The thigh alone: the same chain with a zero-length shin.
    let thigh = LegGeometry { shin: 0.0, ..*leg }.forward(&joints);
    LegPoints {
        hip,
        knee: [hip[0] + thigh[0], hip[1] + thigh[1], hip[2] + thigh[2]],
    }
}

fn joint_label(leg: &str, joint: &str) -> &'static str {
    match (leg, joint) {
        ("left", "hip") => "left hip",
        ("left", "knee") => "left knee",
        ("left", "ankle") => "left ankle",
        ("right", "hip") => "right hip",
        ("right", "knee") => "right knee",
        _ => "right ankle",
    }
}

/// The convex hull of points in the plane, counter-clockwise (Andrew's monotone chain).
fn convex_hull(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut p: Vec<(f64, f64)> = points.to_vec();
    p.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// The body parts of a figure: links, masses (balls of the mass's density-like size) and the
/// flywheel as the torso it stands for.
fn body_shapes(f: &Figure) -> Vec<Shape> {
    let on_plane = |(x, z): (f64, f64)| [x, 0.0, z];
    let links = f
        .links
        .iter()
        .map(|l| l.iter().copied().map(on_plane).collect())
        .collect();
    let masses = f
        .masses
        .iter()
        .map(|&(label, at, kg)| Ball {
            centre: on_plane(at),
            // Volume in proportion to mass (3 cm for 1 kg, 6.6 cm for the whole 10.5 kg robot),
            // small enough not to hide the leg.
            radius: (0.03 * kg.max(0.0).cbrt()).max(0.015),
            rgb: BODY_RGB,
            label,
        })
        .collect();
    let flywheel = f
        .flywheel
        .iter()
        .map(|w| Cuboid {
            centre: on_plane(w.centre),
            half: [0.03, 0.06, 0.5 * w.length],
            pitch: w.angle,
            rgb: FLYWHEEL_RGB,
            label: "flywheel (upper body)",
        })
        .collect();
    vec![
        Shape::Lines("body/links", links, BODY_RGB),
        Shape::Balls("body/masses", masses),
        Shape::Boxes("body/flywheel", flywheel),
    ]
}

/// The robot parameters among announced ones (names as in `ipm params`; others ignored), on
/// top of the defaults.
fn parameters(announced: &Value) -> Params {
    let mut p = Params::default();
    if let Some(map) = announced.as_object() {
        for (name, v) in map {
            if let Some(v) = v.as_f64() {
                // Names that are not parameters (`x0`, `telemetry.wait`) are not an error here.
                let _ = p.set(name, v);
            }
        }
    }
    if p.validate().is_err() {
        return Params::default();
    }
    p
}

/// The model a unit announced: `model` (a study run: `lipm`) or `fmi.model_identifier` (an
/// FMU: `LIPM`).
fn model_kind(announced: &Value) -> Option<ModelKind> {
    let name = ["model", "fmi.model_identifier"]
        .iter()
        .find_map(|k| announced.get(k)?.as_str())?;
    name.parse().ok()
}

/// The strategy set a unit announced: `strategies` (a study run) or `strategy` (an FMU).
fn strategies(announced: &Value) -> Option<StrategySet> {
    ["strategies", "strategy"]
        .iter()
        .find_map(|k| announced.get(k)?.as_str()?.parse().ok())
}

/// Rows of `times` drawn as poses: the first at or after `*last + POSE_EVERY`, then every
/// [`POSE_EVERY`]; `*last` becomes the time of the last row taken (start with
/// `f64::NEG_INFINITY`). Times a hair early by rounding (1e-12 s) still count.
pub fn pose_rows(times: &[f64], last: &mut f64) -> Vec<usize> {
    let mut rows = Vec::new();
    for (r, &t) in times.iter().enumerate() {
        if t >= *last + POSE_EVERY - 1e-12 {
            rows.push(r);
            *last = t;
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::telemetry::format::Signal;
    use serde_json::json;

    fn batch(names: &[&str], row: &[f64]) -> StateBatch {
        StateBatch {
            run: "r".into(),
            unit: "u".into(),
            seq: 0,
            signals: names.iter().map(|n| Signal::new(*n, "m")).collect(),
            time: vec![0.0],
            values: row.iter().map(|v| vec![*v]).collect(),
        }
    }

    fn announced(params: Value) -> RunParams {
        RunParams {
            run: "r".into(),
            unit: "u".into(),
            signals: Vec::new(),
            params,
            software: Value::Null,
        }
    }

    fn band(scene: &UnitScene) -> Option<(f64, f64)> {
        match scene.body {
            Body::Model { band, .. } => band,
            Body::Robot { .. } => None,
        }
    }

    fn part<'a>(shapes: &'a [Shape], name: &str) -> &'a Shape {
        shapes
            .iter()
            .find(|s| s.name() == name)
            .unwrap_or_else(|| panic!("no part {name}"))
    }

    #[test]
    fn poses_are_taken_every_ten_milliseconds_across_batches() {
        let times: Vec<f64> = (0..25).map(|k| k as f64 * 1e-3).collect();
        let mut last = f64::NEG_INFINITY;
        assert_eq!(pose_rows(&times[..15], &mut last), vec![0, 10]);
        // The next batch goes on where the first stopped: 0.020 s is its sixth row.
        assert_eq!(pose_rows(&times[15..], &mut last), vec![5]);
        assert_eq!(last, times[20]);
    }

    #[test]
    fn a_batch_without_com_height_draws_nothing() {
        assert!(UnitScene::new(&batch(&["com.x", "cp"], &[0.0, 0.0]), None).is_none());
        assert!(UnitScene::new(&batch(&["cp", "com.z", "com.x"], &[0.0; 3]), None).is_some());
    }

    #[test]
    fn the_points_sit_where_the_signals_say_and_the_push_acts_only_while_it_pushes() {
        let names = ["com.x", "com.z", "zmp", "cp", "cmp", "input.push"];
        let b = batch(&names, &[0.03, 0.45, 0.01, 0.05, 0.02, 40.0]);
        let mut scene = UnitScene::new(&b, None).expect("scene");
        let shapes = scene.shapes(&b, 0);
        let Shape::Balls(_, points) = part(&shapes, "points") else {
            panic!("points are balls")
        };
        let at: Vec<(&str, [f64; 3])> = points.iter().map(|p| (p.label, p.centre)).collect();
        assert_eq!(
            at,
            [
                ("COM", [0.03, 0.0, 0.45]),
                ("ZMP", [0.01, 0.0, 0.0]),
                ("CP", [0.05, 0.0, 0.0]),
                ("CMP", [0.02, 0.0, 0.0])
            ]
        );
        let Shape::Arrows(_, arrows, _) = part(&shapes, "push") else {
            panic!("push is an arrow")
        };
        // 40 N forward: 0.2 m long, ending at the COM.
        assert_eq!(arrows.len(), 1);
        let (origin, vector) = arrows[0];
        assert!((vector[0] - 40.0 * PUSH_M_PER_N).abs() < 1e-12);
        assert!((origin[0] + vector[0] - 0.03).abs() < 1e-12);
        let calm = batch(&names, &[0.03, 0.45, 0.01, 0.05, 0.02, 0.0]);
        let Shape::Arrows(_, none, _) = part(&scene.shapes(&calm, 0), "push").clone() else {
            panic!("push is an arrow")
        };
        assert!(none.is_empty());
    }

    #[test]
    fn the_announced_model_and_strategies_give_its_figure_and_capture_band() {
        let b = batch(&["com.x", "com.z", "flywheel.theta"], &[0.0, 0.45, 0.3]);
        let study_run = announced(json!({"model": "lipm", "strategies": "ankle"}));
        let mut lipm = UnitScene::new(&b, Some(&study_run)).expect("scene");
        // The ankle alone holds capture points over the foot: [-ankle_from_heel, toe].
        let p = Params::default();
        assert_eq!(
            band(&lipm),
            Some((-p.ankle_from_heel, p.foot_length - p.ankle_from_heel))
        );
        let fmu = announced(json!({"fmi.model_identifier": "LIPPFM", "strategy": "ankle+hip"}));
        let mut lippfm = UnitScene::new(&b, Some(&fmu)).expect("scene");
        let Shape::Boxes(_, wheel) = part(&lippfm.shapes(&b, 0), "body/flywheel").clone() else {
            panic!("the flywheel is a box")
        };
        assert_eq!(wheel.len(), 1);
        assert_eq!(wheel[0].pitch, 0.3);
        let (lo, hi) = band(&lippfm).expect("band");
        assert!(lo < -p.ankle_from_heel && hi > p.foot_length - p.ankle_from_heel);
        let Shape::Boxes(_, none) = part(&lipm.shapes(&b, 0), "body/flywheel").clone() else {
            panic!("the flywheel is a box")
        };
        assert!(none.is_empty(), "the LIPM has no flywheel");
    }

    #[test]
    fn a_robot_leg_is_the_engines_kinematics_from_the_ankle_up() {
        let leg = LegGeometry {
            thigh: 0.28,
            shin: 0.26,
            knee_max: 2.0,
            roll_max: 0.5,
        };
        let ankle = [0.3, -0.05, 0.02];
        let (roll, pitch, knee) = (0.1, 0.35, 0.6);
        let p = robot_leg(&leg, ankle, roll, pitch, knee);
        let dist = |a: [f64; 3], b: [f64; 3]| {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        };
        assert!((dist(p.hip, p.knee) - 0.28).abs() < 1e-12);
        assert!((dist(p.knee, ankle) - 0.26).abs() < 1e-12);
        let joints = LegJoints {
            hip_roll: roll,
            hip_pitch: pitch,
            knee,
            ..LegJoints::default()
        };
        let d = leg.forward(&joints);
        for k in 0..3 {
            assert!((p.hip[k] + d[k] - ankle[k]).abs() < 1e-12);
        }
        // The knee bends forward of the hip-ankle line.
        assert!(p.knee[0] > 0.5 * (p.hip[0] + ankle[0]));
    }

    #[test]
    fn the_support_polygon_is_the_hull_of_the_feet() {
        let square = [
            (0.0, 0.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (0.0, 1.0),
            (0.5, 0.5),
            (1.0, 0.0),
        ];
        assert_eq!(
            convex_hull(&square),
            vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
        );
        assert_eq!(convex_hull(&[(0.0, 0.0)]), vec![(0.0, 0.0)]);
    }

    /// The frames a robot's URDF is posed by, chained from the pelvis through each leg's five
    /// joints (the URDF's axes and signs), put each foot where the engine's own forward
    /// kinematics ([`LegGeometry::forward`]) does; the follow frame sits under the COM.
    #[test]
    fn the_urdf_frames_chain_to_the_engines_forward_kinematics() {
        let p = Params::default();
        let config = EngineConfig::default();
        let leg = LegGeometry {
            thigh: p.l_thigh,
            shin: p.l_shin,
            knee_max: 3.0,
            roll_max: 1.5,
        };
        let pelvis = [0.31, -0.02, 0.52];
        let angles = [
            [0.08, 0.3, 0.7, -0.4, -0.08],
            [-0.05, -0.2, 0.4, -0.2, 0.05],
        ];
        let mut signals = Vec::new();
        let mut values = Vec::new();
        let mut push = |name: String, v: f64| {
            signals.push(Signal::new(name, ""));
            values.push(vec![v]);
        };
        for (a, v) in ["x", "y", "z"].iter().zip([0.3, 0.01, 0.5]) {
            push(format!("com.{a}"), v);
        }
        for (side, name) in LEGS.iter().enumerate() {
            let [roll, pitch, knee, ankle_pitch, ankle_roll] = angles[side];
            let j = LegJoints {
                hip_roll: roll,
                hip_pitch: pitch,
                knee,
                ankle_pitch,
                ankle_roll,
            };
            let side_y = if side == 0 { 1.0 } else { -1.0 };
            let d = leg.forward(&j);
            let hip = [pelvis[0], pelvis[1] + side_y * config.hip_offset, pelvis[2]];
            for (i, a) in ["x", "y", "z"].iter().enumerate() {
                push(format!("foot.{name}.{a}"), hip[i] + d[i]);
            }
            for (jn, v) in ["hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"]
                .iter()
                .zip(angles[side])
            {
                push(format!("joint.{name}.{jn}"), v);
            }
        }
        let b = StateBatch {
            run: "r".into(),
            unit: "engine".into(),
            seq: 0,
            signals,
            time: vec![0.0],
            values,
        };
        let mut scene = UnitScene::new(&b, None).expect("a robot");
        let shapes = scene.shapes(&b, 0);
        let Some(Shape::Frames(_, frames)) = shapes.last() else {
            panic!("no frames: {shapes:?}");
        };
        let by_child = |c: &str| frames.iter().find(|f| f.child == c).expect(c);
        let root = by_child(ROOT_LINK);
        for (k, want) in pelvis.iter().enumerate() {
            assert!((root.translation[k] - want).abs() < 1e-12, "{root:?}");
        }
        let follow = by_child("r/engine/follow");
        assert_eq!(follow.translation, [0.3, 0.01, 0.0]);
        for (side, name) in LEGS.iter().enumerate() {
            // Walk up from the foot to the pelvis, then chain down.
            let mut path = Vec::new();
            let mut link = format!("{name}_foot");
            while link != ROOT_LINK {
                let f = by_child(&link);
                path.push(f);
                link = f.parent.clone().expect("a parent link");
            }
            let chain = path.iter().rev().fold(Chain::default(), |c, f| {
                c.then(f.translation, f.axis, f.angle)
            });
            let foot: Vec<f64> = ["x", "y", "z"]
                .iter()
                .map(|a| {
                    let c = b
                        .signals
                        .iter()
                        .position(|s| s.name == format!("foot.{name}.{a}"));
                    b.values[c.expect("foot")][0]
                })
                .collect();
            for k in 0..3 {
                assert!(
                    (root.translation[k] + chain.at[k] - foot[k]).abs() < 1e-12,
                    "{name} axis {k}: {:?} vs {foot:?}",
                    chain.at
                );
            }
            assert_eq!(path.len(), 5, "{side}");
        }
    }

    #[test]
    fn a_landed_foot_leaves_a_footprint_and_the_swing_its_path() {
        let mut trail = Trail::default();
        // Both feet start on the ground: their footholds are the first two prints.
        trail.note(0, [0.0, 0.05, 0.0], true);
        trail.note(1, [0.0, -0.05, 0.0], true);
        for k in 1..=3 {
            trail.note(1, [0.05 * f64::from(k), -0.05, 0.02], false);
        }
        trail.note(1, [0.2, -0.05, 0.0], true);
        trail.note(1, [0.2, -0.05, 0.0], true);
        assert_eq!(
            trail.footprints,
            vec![[0.0, 0.05, 0.0], [0.0, -0.05, 0.0], [0.2, -0.05, 0.0]]
        );
        assert_eq!(trail.swing.len(), 3);
    }
}
