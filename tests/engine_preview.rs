//! COM generation: preview control (DARE, ZMP-step response), the analytic LIPM per step, the
//! reference ZMP of Eq. 3 and the bounded capture point, against closed forms.

use ipm::capture::lipm_closed_form;
use ipm::engine::com_analytic::{bounded_capture_point, step_com, AxisStep};
use ipm::engine::preview::{augmented, dare_residual, PreviewAxis, PreviewDesign, PreviewGains};
use ipm::engine::support::Vec2;
use ipm::engine::zmp::reference;
use ipm::integrate::rk4;
use ipm::model::{BalanceModel, Input};
use ipm::models::{Model, ModelKind};
use ipm::params::Params;

fn design(dt: f64) -> PreviewDesign {
    PreviewDesign {
        dt,
        z_c: 0.45,
        g: 9.81,
        horizon: 1.6,
        q_e: 1.0,
        q_x: 0.0,
        r: 1e-6,
    }
}

#[test]
fn riccati_solution_satisfies_the_dare() {
    for dt in [0.005, 0.01, 0.001] {
        let g = PreviewGains::new(design(dt)).unwrap();
        let res = g.residual();
        let (a, b, q) = augmented(&g.design);
        assert_eq!(res, dare_residual(&a, &b, &q, g.design.r, &g.p));
        println!(
            "dt {dt}: DARE residual {res:e} (|P| max {:e})",
            g.p.abs().max()
        );
        // Relative to |P| the residual is at rounding level for every step; in absolute terms
        // below 1e-9 for the engine's 5 ms design (|P| grows like 1/dt^3, so at 1 ms the
        // absolute residual is 1e-16 |P|, about 4e-9).
        assert!(
            res / g.p.abs().max() < 1e-12,
            "dt {dt}: relative residual {:e}",
            res / g.p.abs().max()
        );
        if dt >= 0.005 {
            assert!(res < 1e-9, "dt {dt}: residual {res:e}");
        }
        // P is symmetric positive definite and the closed loop is stable.
        assert!((g.p - g.p.transpose()).abs().max() == 0.0);
        assert!(g.p.cholesky().is_some());
        let k = 1.0 / (g.design.r + (b.transpose() * g.p * b)[0]);
        let ac = a - b * ((b.transpose() * g.p * a) * k);
        let rho = ac
            .complex_eigenvalues()
            .iter()
            .map(|l| l.norm())
            .fold(0.0, f64::max);
        assert!(rho < 1.0, "spectral radius {rho}");
    }
}

/// Runs one preview axis on `r(t)` for `t_end` s and returns `(t, x, xd, zmp)` samples.
fn run(g: &PreviewGains, r: impl Fn(f64) -> f64, t_end: f64) -> Vec<(f64, f64, f64, f64)> {
    let dt = g.design.dt;
    let mut a = PreviewAxis::at_rest(r(0.0));
    let mut out = Vec::new();
    let steps = (t_end / dt).round() as usize;
    for k in 0..steps {
        let t = k as f64 * dt;
        let mut sum = 0.0;
        let mut prev = r(t);
        for (j, gj) in g.preview.iter().enumerate() {
            let rj = r(t + (j + 1) as f64 * dt);
            sum += gj * (rj - prev);
            prev = rj;
        }
        a.control(g, r(t), sum);
        out.push((t, a.x[0], a.x[1], a.zmp(&g.design)));
        a.propagate(dt);
    }
    out
}

#[test]
fn com_tracks_a_zmp_step_with_anticipation_and_no_steady_state_error() {
    let g = PreviewGains::new(design(0.005)).unwrap();
    let step_at = 2.0;
    let r = |t: f64| if t < step_at { 0.0 } else { 0.1 };
    let log = run(&g, r, 6.0);
    let at = |t: f64| log[(t / 0.005).round() as usize];
    // Integral action: zero steady-state error, the COM at rest over the new ZMP.
    let (_, x, xd, p) = at(5.995);
    assert!(
        (x - 0.1).abs() < 1e-6 && xd.abs() < 1e-6 && (p - 0.1).abs() < 1e-6,
        "x {x} xd {xd} p {p}"
    );
    // Preview: the COM starts moving before the step...
    assert!(
        at(step_at - 0.3).1 > 1e-3,
        "anticipation {}",
        at(step_at - 0.3).1
    );
    // ...which the LIPM allows only if the ZMP first moves the other way (x'' = g/z (x - p) > 0
    // needs p < x), and before the step nothing moves without the preview.
    let min_p = log
        .iter()
        .filter(|s| s.0 < step_at)
        .map(|s| s.3)
        .fold(f64::INFINITY, f64::min);
    assert!(min_p < -1e-3, "ZMP dips backwards first: {min_p}");
    // Symmetry of the optimal transfer: about half way at the step time.
    let mid = at(step_at).1;
    assert!((mid - 0.05).abs() < 0.01, "x at the step {mid}");
    // The COM never overshoots the new support by more than 1 mm.
    assert!(log.iter().all(|s| s.1 < 0.101));
}

#[test]
fn analytic_lipm_step_matches_the_cosh_sinh_closed_form_and_rk4() {
    let p = Params::default();
    let w = (p.g / p.zc).sqrt();
    let step = AxisStep {
        support: 0.02,
        next: 0.12,
        t_ss: 0.3,
        t_ds: 0.1,
    };
    let (x0, xd0) = (-0.01, 0.35);
    // Single support: constant ZMP, core closed form.
    for t in [0.0, 0.1, 0.2, 0.3] {
        let s = step_com(x0, xd0, &step, w, t);
        let (x, xd) = lipm_closed_form(x0, xd0, step.support, w, t);
        assert!((s.x - x).abs() < 1e-14 && (s.xd - xd).abs() < 1e-14);
        assert!((s.xdd - w * w * (s.x - step.support)).abs() < 1e-12);
    }
    // Double support: the linear ZMP ramp, against RK4 on the core LIPM with the ramp as input.
    let model = Model::new(
        ModelKind::Lipm,
        &Params {
            lump_legs: 1.0,
            ..p
        },
    )
    .unwrap();
    let h = 1e-5;
    let mut s = model.initial_state(x0, xd0);
    let n = ((step.t_ss + step.t_ds) / h).round() as usize;
    for k in 0..n {
        let t = k as f64 * h;
        let cop = reference(
            Vec2::new(step.support, 0.0),
            Vec2::new(step.next, 0.0),
            step.t_ss,
            step.t_ds,
            t + 0.5 * h,
        )
        .x;
        s = rk4(
            &model,
            &s,
            &Input {
                cop,
                ..Input::default()
            },
            h,
        );
    }
    let end = step_com(x0, xd0, &step, w, step.t_ss + step.t_ds);
    let o = model.outputs(&s, &Input::default());
    assert!(
        (o.x - end.x).abs() < 1e-8 && (o.xd - end.xd).abs() < 1e-7,
        "{} vs {}",
        o.x,
        end.x
    );
}

#[test]
fn reference_zmp_follows_eq3_with_the_corrected_double_support() {
    let (f0, f1) = (Vec2::new(0.0, 0.05), Vec2::new(0.06, -0.05));
    let (t_ss, t_ds) = (0.3, 0.1);
    assert_eq!(reference(f0, f1, t_ss, t_ds, 0.0), f0);
    assert_eq!(reference(f0, f1, t_ss, t_ds, 0.2999), f0);
    // T_ss <= t < T_ss + T_ds: linear from f_i by f_{i+1} - f_i (the printed range T_ss..T_ds
    // would be empty here since T_ds < T_ss).
    let q = reference(f0, f1, t_ss, t_ds, t_ss + 0.25 * t_ds);
    assert!(
        (q.x - 0.015).abs() < 1e-15 && (q.y - 0.025).abs() < 1e-15,
        "{q:?}"
    );
    let end = reference(f0, f1, t_ss, t_ds, t_ss + t_ds);
    assert_eq!(end, f1);
}

#[test]
fn bounded_capture_point_is_the_discounted_future_zmp() {
    let w = (9.81f64 / 0.45).sqrt();
    let c = bounded_capture_point(|_| [0.03, -0.02], w, 0.005, 1.2);
    assert!((c[0] - 0.03).abs() < 1e-15 && (c[1] + 0.02).abs() < 1e-15);
    // A ZMP step of 0.1 m at T: xi(0) = 0.1 e^{-w T}.
    let t_step = 0.4;
    let c = bounded_capture_point(
        |t| if t < t_step { [0.0, 0.0] } else { [0.1, 0.0] },
        w,
        0.001,
        2.0,
    );
    let exact = 0.1 * (-w * t_step).exp();
    assert!((c[0] - exact).abs() < 1e-4 * 0.1, "{} vs {exact}", c[0]);
}
