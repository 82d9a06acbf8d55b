//! Ground-plane geometry: 2D points, feet and the support polygon.
//!
//! World frame: x forward, y left, z up, origin on the ground where the engine was created.
//! A foot is a rectangle around its ankle: `ankle_from_heel` behind, `foot_length -
//! ankle_from_heel` ahead, `foot_width / 2` to each side (core [`Params`] values). The support
//! polygon is one foot in single support and the convex hull of both in double support.

use std::ops::{Add, Mul, Sub};

use crate::params::Params;

/// A point or vector on the ground plane, m (world frame: x forward, y left).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Vec2 {
    /// Forward component, m.
    pub x: f64,
    /// Leftward component, m.
    pub y: f64,
}

impl Vec2 {
    /// A vector from its components (m).
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// Component by axis index: 0 = x (sagittal), 1 = y (lateral).
    pub fn axis(self, i: usize) -> f64 {
        if i == 0 {
            self.x
        } else {
            self.y
        }
    }

    /// From `[x, y]`.
    pub fn from_array(a: [f64; 2]) -> Self {
        Self { x: a[0], y: a[1] }
    }

    /// As `[x, y]`.
    pub fn to_array(self) -> [f64; 2] {
        [self.x, self.y]
    }

    /// Dot product, m^2.
    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }

    /// z component of the cross product, m^2 (positive when `o` is counter-clockwise of `self`).
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }

    /// Euclidean length, m.
    pub fn norm(self) -> f64 {
        self.x.hypot(self.y)
    }

    /// Midpoint of two points.
    pub fn midpoint(self, o: Vec2) -> Vec2 {
        (self + o) * 0.5
    }

    /// Whether both components are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}

impl Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}

impl Mul<f64> for Vec2 {
    type Output = Vec2;
    fn mul(self, k: f64) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}

// The codes are stable: variable tables and saved states use them.
crate::codec::stable_codes! {
    /// Which foot.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
    pub enum Foot {
        /// Left foot (+y side).
        #[default]
        Left = 0,
        /// Right foot (-y side).
        Right = 1,
    }
}

impl Foot {
    /// The other foot.
    pub fn other(self) -> Foot {
        match self {
            Foot::Left => Foot::Right,
            Foot::Right => Foot::Left,
        }
    }

    /// +1 for the left foot, -1 for the right: the sign of its lateral offset from the body.
    pub fn side(self) -> f64 {
        match self {
            Foot::Left => 1.0,
            Foot::Right => -1.0,
        }
    }

    /// Array index: left 0, right 1.
    pub fn index(self) -> usize {
        match self {
            Foot::Left => 0,
            Foot::Right => 1,
        }
    }
}

/// Foot rectangle about the ankle, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootShape {
    /// Ankle to heel (extent behind the ankle), m.
    pub heel: f64,
    /// Ankle to toe (extent ahead of the ankle), m.
    pub toe: f64,
    /// Half the foot width, m.
    pub half_width: f64,
}

impl FootShape {
    /// From the core parameters (`robot.foot_length`, `robot.ankle_from_heel`, `robot.foot_width`).
    pub fn from_params(p: &Params) -> Self {
        Self {
            heel: p.ankle_from_heel,
            toe: p.foot_length - p.ankle_from_heel,
            half_width: 0.5 * p.foot_width,
        }
    }

    /// Corners of the foot with its ankle at `a`, counter-clockwise from the rear right.
    pub fn corners(&self, a: Vec2) -> [Vec2; 4] {
        [
            Vec2::new(a.x - self.heel, a.y - self.half_width),
            Vec2::new(a.x + self.toe, a.y - self.half_width),
            Vec2::new(a.x + self.toe, a.y + self.half_width),
            Vec2::new(a.x - self.heel, a.y + self.half_width),
        ]
    }

    /// The CoP range `[lo, hi]` along axis `i` (0 = x, 1 = y) of the foot with its ankle at `a`.
    pub fn range(&self, a: Vec2, i: usize) -> (f64, f64) {
        if i == 0 {
            (a.x - self.heel, a.x + self.toe)
        } else {
            (a.y - self.half_width, a.y + self.half_width)
        }
    }
}

/// A convex support polygon on the ground (at most 8 vertices, counter-clockwise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupportPolygon {
    vertices: [Vec2; 8],
    count: usize,
}

impl SupportPolygon {
    /// One foot with its ankle at `ankle`.
    pub fn single(shape: &FootShape, ankle: Vec2) -> Self {
        let mut vertices = [Vec2::default(); 8];
        vertices[..4].copy_from_slice(&shape.corners(ankle));
        Self { vertices, count: 4 }
    }

    /// The convex hull of two feet.
    pub fn double(shape: &FootShape, a: Vec2, b: Vec2) -> Self {
        let mut pts = [Vec2::default(); 8];
        pts[..4].copy_from_slice(&shape.corners(a));
        pts[4..].copy_from_slice(&shape.corners(b));
        convex_hull(pts)
    }

    /// The vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices[..self.count]
    }

    /// Whether `p` lies inside or within `tol` m outside every edge.
    pub fn contains(&self, p: Vec2, tol: f64) -> bool {
        let v = self.vertices();
        (0..v.len()).all(|i| {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            let edge = b - a;
            let len = edge.norm();
            len == 0.0 || edge.cross(p - a) / len >= -tol
        })
    }

    /// The point of the polygon closest to `p` (`p` itself when inside).
    pub fn project(&self, p: Vec2) -> Vec2 {
        if self.contains(p, 0.0) {
            return p;
        }
        let v = self.vertices();
        let mut best = v[0];
        let mut best_d = f64::INFINITY;
        for i in 0..v.len() {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            let edge = b - a;
            let len2 = edge.dot(edge);
            let s = if len2 > 0.0 {
                ((p - a).dot(edge) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = a + edge * s;
            let d = (p - q).norm();
            if d < best_d {
                best_d = d;
                best = q;
            }
        }
        best
    }

    /// Distance from `p` to the polygon, m (0 inside).
    pub fn distance(&self, p: Vec2) -> f64 {
        (p - self.project(p)).norm()
    }
}

/// Andrew's monotone chain on eight points, without heap.
fn convex_hull(mut pts: [Vec2; 8]) -> SupportPolygon {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let mut hull = [Vec2::default(); 16];
    let mut k = 0usize;
    // Lower hull, then upper hull; collinear points are dropped (cross <= 0).
    for p in pts.iter() {
        while k >= 2 && (hull[k - 1] - hull[k - 2]).cross(*p - hull[k - 2]) <= 0.0 {
            k -= 1;
        }
        hull[k] = *p;
        k += 1;
    }
    let lower = k + 1;
    for p in pts.iter().rev().skip(1) {
        while k >= lower && (hull[k - 1] - hull[k - 2]).cross(*p - hull[k - 2]) <= 0.0 {
            k -= 1;
        }
        hull[k] = *p;
        k += 1;
    }
    let count = (k - 1).min(8);
    let mut vertices = [Vec2::default(); 8];
    vertices[..count].copy_from_slice(&hull[..count]);
    SupportPolygon { vertices, count }
}
