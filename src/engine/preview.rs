//! Kajita's ZMP preview control (2003) in the augmented-state (integral) form of Katayama (1985).
//!
//! Model: the cart-table, one per horizontal axis, state `X = [x, xd, xdd]` (COM position m,
//! velocity m/s, acceleration m/s^2), input the COM jerk `u` (m/s^3) held constant over the
//! preview step `dt` (s), output the cart-table ZMP `p = x - (z_c/g) xdd`, which is exactly the
//! LIPM's ZMP for a COM at constant height `z_c`. Exact discretisation:
//! `A = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]]`, `B = [dt^3/6, dt^2/2, dt]`, `C = [1, 0, -z_c/g]`.
//!
//! Augmented state `[e_k, dX_k]` with `e_k = C X_k - r_k` and `dX_k = X_k - X_{k-1}`, input
//! `du_k = u_k - u_{k-1}`: `[e; dX]_{k+1} = [[1, C A], [0, A]] [e; dX]_k + [C B; B] du_k - [1; 0] dr_{k+1}`.
//! Cost `sum Q_e e^2 + dX^T Q_x dX + R du^2`. With `P` the DARE solution, `K = (R + Bt^T P Bt)^-1`,
//! the optimal law is `du_k = -G [e_k; dX_k] + sum_{j=1..N} g_j (r_{k+j} - r_{k+j-1})` with
//! `G = K Bt^T P At` and `g_j = K Bt^T (Ac^T)^{j-1} P [1; 0]`, `Ac = At - Bt G`: summing it gives the
//! integral of the ZMP error, state feedback and the preview of the future reference. Being
//! incremental it is translation invariant, so a re-synchronised state needs no integrator reset.

use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, RowVector3, Vector3, Vector4};

/// Design of a preview controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreviewDesign {
    /// Preview (control) step, s.
    pub dt: f64,
    /// Cart-table height `z_c = g / omega^2`, m.
    pub z_c: f64,
    /// Gravity, m/s^2.
    pub g: f64,
    /// Preview horizon, s (`N = round(horizon / dt)` future samples).
    pub horizon: f64,
    /// Weight on the ZMP error, 1/m^2.
    pub q_e: f64,
    /// Weight on the state increments (applied to all three), consistent units.
    pub q_x: f64,
    /// Weight on the jerk increment, s^6/m^2.
    pub r: f64,
}

/// Why gains could not be designed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PreviewError {
    /// A design value is not finite or not positive where it must be.
    #[error("preview design value `{0}` is invalid")]
    Invalid(&'static str),
    /// The Riccati iteration met a singular matrix or did not converge.
    #[error("the discrete algebraic Riccati equation did not converge: {0}")]
    Riccati(&'static str),
}

/// The cart-table of a design: `(A, B, C)`.
pub fn cart_table(d: &PreviewDesign) -> (Matrix3<f64>, Vector3<f64>, RowVector3<f64>) {
    let dt = d.dt;
    let a = Matrix3::new(1.0, dt, 0.5 * dt * dt, 0.0, 1.0, dt, 0.0, 0.0, 1.0);
    let b = Vector3::new(dt * dt * dt / 6.0, 0.5 * dt * dt, dt);
    let c = RowVector3::new(1.0, 0.0, -d.z_c / d.g);
    (a, b, c)
}

/// The augmented system `(At, Bt, Qt)` of a design.
pub fn augmented(d: &PreviewDesign) -> (Matrix4<f64>, Vector4<f64>, Matrix4<f64>) {
    let (a, b, c) = cart_table(d);
    let ca = c * a;
    let mut at = Matrix4::zeros();
    at[(0, 0)] = 1.0;
    for j in 0..3 {
        at[(0, j + 1)] = ca[j];
        for i in 0..3 {
            at[(i + 1, j + 1)] = a[(i, j)];
        }
    }
    let cb = (c * b)[0];
    let bt = Vector4::new(cb, b[0], b[1], b[2]);
    let qt = Matrix4::from_diagonal(&Vector4::new(d.q_e, d.q_x, d.q_x, d.q_x));
    (at, bt, qt)
}

/// Solves `P = Q + A^T P A - A^T P B (R + B^T P B)^-1 B^T P A` by the structure-preserving
/// doubling algorithm (quadratic convergence), for a single input with weight `r > 0`.
pub fn solve_dare(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    q: &Matrix4<f64>,
    r: f64,
) -> Result<Matrix4<f64>, PreviewError> {
    if r.is_nan() || r <= 0.0 {
        return Err(PreviewError::Invalid("r"));
    }
    let mut ak = *a;
    let mut gk = b * b.transpose() / r;
    let mut hk = *q;
    for _ in 0..200 {
        let w = Matrix4::identity() + gk * hk;
        let winv = w
            .try_inverse()
            .ok_or(PreviewError::Riccati("singular I + G H"))?;
        let aw = ak * winv;
        let a1 = aw * ak;
        let g1 = gk + aw * gk * ak.transpose();
        let h1 = hk + ak.transpose() * hk * winv * ak;
        let change = (h1 - hk).abs().max();
        let scale = h1.abs().max();
        ak = a1;
        gk = g1;
        hk = h1;
        if !scale.is_finite() {
            return Err(PreviewError::Riccati("diverged"));
        }
        if change <= 1e-15 * scale {
            // Symmetrise (the doubling keeps H symmetric only up to rounding), then polish.
            return Ok(newton_refine(a, b, q, r, (hk + hk.transpose()) * 0.5));
        }
    }
    Err(PreviewError::Riccati("no convergence in 200 doublings"))
}

/// The DARE residual `F(P) = Q + A^T P A - A^T P B (R + B^T P B)^-1 B^T P A - P`.
fn residual_matrix(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    q: &Matrix4<f64>,
    r: f64,
    p: &Matrix4<f64>,
) -> Matrix4<f64> {
    let pa = p * a;
    let bpa = b.transpose() * pa;
    let k = 1.0 / (r + (b.transpose() * p * b)[0]);
    q + a.transpose() * pa - (bpa.transpose() * bpa) * k - p
}

/// Newton (Hewer) steps on the doubling result: the doubling's accumulated rounding leaves a
/// residual near 1e-9 relative; each step solves the Stein equation
/// `D - Ac^T D Ac = F(P)` (as a 16 x 16 Kronecker system) and adds `D`.
fn newton_refine(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    q: &Matrix4<f64>,
    r: f64,
    mut p: Matrix4<f64>,
) -> Matrix4<f64> {
    for _ in 0..3 {
        let f = residual_matrix(a, b, q, r, &p);
        let k = 1.0 / (r + (b.transpose() * p * b)[0]);
        let g = (b.transpose() * p * a) * k;
        let act = (a - b * g).transpose();
        // vec(Ac^T D Ac) = (Ac^T kron Ac^T) vec(D), column-major.
        let m = DMatrix::from_fn(16, 16, |row, col| {
            let (i, j) = (row % 4, row / 4);
            let (l, n) = (col % 4, col / 4);
            let kron = act[(j, n)] * act[(i, l)];
            f64::from(u8::from(row == col)) - kron
        });
        let rhs = DVector::from_fn(16, |row, _| f[(row % 4, row / 4)]);
        let Some(d) = m.lu().solve(&rhs) else { break };
        let step = Matrix4::from_fn(|i, j| d[i + 4 * j]);
        let next = p + (step + step.transpose()) * 0.5;
        if residual_matrix(a, b, q, r, &next).abs().max() >= f.abs().max() {
            break;
        }
        p = next;
    }
    p
}

/// Largest absolute entry of the DARE residual for `p`.
pub fn dare_residual(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    q: &Matrix4<f64>,
    r: f64,
    p: &Matrix4<f64>,
) -> f64 {
    residual_matrix(a, b, q, r, p).abs().max()
}

/// Designed gains.
#[derive(Debug, Clone, PartialEq)]
pub struct PreviewGains {
    /// The design.
    pub design: PreviewDesign,
    /// DARE solution of the augmented system.
    pub p: Matrix4<f64>,
    /// Gain on the ZMP error `e_k` (`G[0]`).
    pub k_e: f64,
    /// Gains on the state increments `dX_k` (`G[1..4]`).
    pub k_x: [f64; 3],
    /// Preview gains `g_1 .. g_N` on the future reference increments.
    pub preview: Vec<f64>,
}

impl PreviewGains {
    /// Solves the DARE and computes the feedback and preview gains.
    pub fn new(design: PreviewDesign) -> Result<Self, PreviewError> {
        let checks = [
            ("dt", design.dt),
            ("z_c", design.z_c),
            ("g", design.g),
            ("horizon", design.horizon),
            ("q_e", design.q_e),
            ("r", design.r),
        ];
        for (name, v) in checks {
            if !(v.is_finite() && v > 0.0) {
                return Err(PreviewError::Invalid(name));
            }
        }
        if !(design.q_x.is_finite() && design.q_x >= 0.0) {
            return Err(PreviewError::Invalid("q_x"));
        }
        let (at, bt, qt) = augmented(&design);
        let p = solve_dare(&at, &bt, &qt, design.r)?;
        let k = 1.0 / (design.r + (bt.transpose() * p * bt)[0]);
        let g = (bt.transpose() * p * at) * k;
        let ac = at - bt * g;
        let n = (design.horizon / design.dt).round().max(1.0) as usize;
        let mut preview = Vec::with_capacity(n);
        let mut x = p * Vector4::new(1.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            preview.push(k * (bt.transpose() * x)[0]);
            x = ac.transpose() * x;
        }
        Ok(Self {
            design,
            p,
            k_e: g[0],
            k_x: [g[1], g[2], g[3]],
            preview,
        })
    }

    /// Number of preview samples N.
    pub fn horizon_samples(&self) -> usize {
        self.preview.len()
    }

    /// DARE residual of the stored solution (largest absolute entry).
    pub fn residual(&self) -> f64 {
        let (at, bt, qt) = augmented(&self.design);
        dare_residual(&at, &bt, &qt, self.design.r, &self.p)
    }
}

/// One axis of the preview controller: the cart-table state now, at the last preview instant,
/// and the jerk being applied.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PreviewAxis {
    /// Cart-table state `[x m, xd m/s, xdd m/s^2]` now.
    pub x: [f64; 3],
    /// State at the last preview instant.
    pub x_prev: [f64; 3],
    /// Jerk held since the last preview instant, m/s^3.
    pub u: f64,
}

impl PreviewAxis {
    /// At rest at position `pos` (m), as if it had been there forever.
    pub fn at_rest(pos: f64) -> Self {
        let x = [pos, 0.0, 0.0];
        Self {
            x,
            x_prev: x,
            u: 0.0,
        }
    }

    /// Cart-table ZMP `x - (z_c/g) xdd`, m.
    pub fn zmp(&self, d: &PreviewDesign) -> f64 {
        self.x[0] - d.z_c / d.g * self.x[2]
    }

    /// The preview law at a preview instant: `r0` is the reference now (m) and `preview_sum`
    /// is `sum_j g_j (r_{k+j} - r_{k+j-1})` (m/s^3), computed by the caller from the timeline.
    pub fn control(&mut self, gains: &PreviewGains, r0: f64, preview_sum: f64) {
        let d = &gains.design;
        let e = self.zmp(d) - r0;
        let dx: [f64; 3] = [
            self.x[0] - self.x_prev[0],
            self.x[1] - self.x_prev[1],
            self.x[2] - self.x_prev[2],
        ];
        let feedback =
            gains.k_e * e + gains.k_x[0] * dx[0] + gains.k_x[1] * dx[1] + gains.k_x[2] * dx[2];
        self.u += preview_sum - feedback;
        self.x_prev = self.x;
    }

    /// Advances the cart-table by `h` s with the held jerk (exact for a triple integrator).
    pub fn propagate(&mut self, h: f64) {
        let [x, xd, xdd] = self.x;
        let u = self.u;
        self.x = [
            x + xd * h + 0.5 * xdd * h * h + u * h * h * h / 6.0,
            xd + xdd * h + 0.5 * u * h * h,
            xdd + u * h,
        ];
    }

    /// Re-synchronises the cart-table with a measured state (step recovery re-plans from the
    /// actual COM): the state becomes `[x, xd, xdd]` and the previous preview-instant state is
    /// set to the one that would have led here under the held jerk, so the increment law sees
    /// a consistent history; `since` is the time since the last preview instant, s.
    pub fn resync(&mut self, x: f64, xd: f64, xdd: f64, since: f64) {
        self.x = [x, xd, xdd];
        let mut back = *self;
        back.propagate(-since);
        self.x_prev = back.x;
    }
}
