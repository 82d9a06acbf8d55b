//! Physics checks against closed forms and model reductions, never against our own output.

use ipm::capture::{flywheel_widening, lipm_closed_form, orbital_energy};
use ipm::model::{BalanceModel, Input};
use ipm::models::{Model, ModelKind};
use ipm::params::Params;
use ipm::run::{Control, Simulator};
use ipm::strategy::StrategySet;
use ipm::study::bisect::max_recoverable_velocity;
use ipm::study::{run_study, StudyConfig};

fn external(kind: ModelKind, p: Params, x0: f64, xd0: f64, u: Input) -> Simulator {
    let mut sim = Simulator::new(kind, p, Control::External, x0, xd0, 0.0).expect("valid setup");
    sim.set_external(u).expect("finite input");
    sim
}

#[test]
fn lipm_matches_cosh_sinh_closed_form_over_two_seconds() {
    let p = Params::default();
    let omega = (p.g / p.zc).sqrt();
    let (x0, xd0, cop) = (0.01, -0.05, 0.02);
    let mut sim = external(
        ModelKind::Lipm,
        p,
        x0,
        xd0,
        Input {
            cop,
            ..Input::default()
        },
    );
    for k in 1..=20 {
        sim.advance(0.1);
        let t = 0.1 * k as f64;
        let (x, xd) = lipm_closed_form(x0, xd0, cop, omega, t);
        let o = sim.outputs();
        assert!(((o.x - x) / x).abs() < 1e-9, "t={t}: x {} vs {x}", o.x);
        assert!(
            ((o.xd - xd) / xd).abs() < 1e-9,
            "t={t}: xd {} vs {xd}",
            o.xd
        );
        assert!((sim.time() - t).abs() < 1e-12);
    }
}

#[test]
fn lipm_conserves_orbital_energy() {
    let p = Params::default();
    let omega = (p.g / p.zc).sqrt();
    let (x0, xd0, cop) = (0.03, -0.2, -0.01);
    let e0 = orbital_energy(x0, xd0, cop, omega);
    let mut sim = external(
        ModelKind::Lipm,
        p,
        x0,
        xd0,
        Input {
            cop,
            ..Input::default()
        },
    );
    for _ in 0..20 {
        sim.advance(0.1);
        let o = sim.outputs();
        let e = orbital_energy(o.x, o.xd, cop, omega);
        assert!((e - e0).abs() < 1e-9 * e0.abs().max(1e-3), "{e} vs {e0}");
    }
}

#[test]
fn integration_is_exact_over_communication_steps_that_are_not_multiples_of_dt() {
    let p = Params::default();
    let omega = (p.g / p.zc).sqrt();
    let mut sim = external(ModelKind::Lipm, p, 0.01, 0.0, Input::default());
    for _ in 0..10 {
        sim.advance(0.0105);
    }
    assert!((sim.time() - 0.105).abs() < 1e-15);
    let (x, _) = lipm_closed_form(0.01, 0.0, 0.0, omega, 0.105);
    assert!(((sim.outputs().x - x) / x).abs() < 1e-9);
}

#[test]
fn tmipm_and_mmipm_with_massless_swing_leg_equal_the_lipm() {
    let p = Params {
        m_thigh: 0.0,
        m_shin: 0.0,
        m_foot: 0.0,
        ..Params::default()
    };
    let lipm = Model::new(ModelKind::Lipm, &p).unwrap();
    for kind in [ModelKind::Tmipm, ModelKind::Mmipm] {
        let m = Model::new(kind, &p).unwrap();
        assert!((m.lipm().omega - lipm.lipm().omega).abs() < 1e-15);
        let (mut a, mut b) = (m.initial_state(0.02, 0.1), lipm.initial_state(0.02, 0.1));
        let u = Input {
            cop: 0.01,
            push: 3.0,
            ..Input::default()
        };
        for _ in 0..1000 {
            a = ipm::integrate::rk4(&m, &a, &u, 1e-3);
            b = ipm::integrate::rk4(&lipm, &b, &u, 1e-3);
        }
        assert!((a - b).norm() < 1e-12, "{kind}: {a} vs {b}");
    }
}

#[test]
fn tmipm_swing_mass_enters_the_effective_height() {
    // Two point masses held rigidly: xdd = g M (x - p) / (m_c z_c + m_s z_s).
    let p = Params::default();
    let m = Model::new(ModelKind::Tmipm, &p).unwrap();
    let ms = p.leg_mass();
    let expected = (p.g * (p.m_c + ms) / (p.m_c * p.zc + ms * p.swing_lift)).sqrt();
    assert!((m.lipm().omega - expected).abs() < 1e-12);
}

#[test]
fn lippfm_without_torque_equals_the_lipm() {
    let p = Params::default();
    let u = Input {
        cop: -0.02,
        ..Input::default()
    };
    let mut a = external(ModelKind::Lippfm, p, 0.01, 0.15, u);
    let mut b = external(ModelKind::Lipm, p, 0.01, 0.15, u);
    for _ in 0..100 {
        a.advance(0.01);
        b.advance(0.01);
        assert_eq!(a.outputs().x, b.outputs().x);
        assert_eq!(a.outputs().xd, b.outputs().xd);
    }
}

#[test]
fn lippfm_torque_acts_through_the_cmp() {
    let p = Params::default();
    let m = p.lumped_mass();
    let omega = (p.g / p.zc).sqrt();
    let (cop, tau) = (0.01, 2.0);
    let cmp = cop + tau / (m * p.g);
    let mut sim = external(
        ModelKind::Lippfm,
        p,
        0.0,
        0.1,
        Input {
            cop,
            tau_w: tau,
            ..Input::default()
        },
    );
    sim.advance(1.0);
    let (x, xd) = lipm_closed_form(0.0, 0.1, cmp, omega, 1.0);
    let o = sim.outputs();
    assert!((o.x - x).abs() < 1e-9 * x.abs() && (o.xd - xd).abs() < 1e-9 * xd.abs());
    assert!((o.theta_w_dot - tau / p.flywheel_inertia).abs() < 1e-9);
}

#[test]
fn ip_approaches_lipm_at_small_angles() {
    // LIPM at Z_c = L; the IP's deviation must shrink like the amplitude squared (relative).
    let mut p = Params::default();
    p.zc = p.l0;
    p.z_max = p.l0;
    let mut rel = Vec::new();
    for amp in [1e-2, 1e-3] {
        let u = Input {
            cop: 0.0,
            ..Input::default()
        };
        let mut ip = external(ModelKind::Ip, p, amp, 0.0, u);
        let mut lipm = external(ModelKind::Lipm, p, amp, 0.0, u);
        ip.advance(0.5);
        lipm.advance(0.5);
        rel.push(((ip.outputs().x - lipm.outputs().x) / lipm.outputs().x).abs());
    }
    assert!(rel[1] < 1e-4, "{rel:?}");
    let ratio = rel[0] / rel[1];
    assert!(
        (50.0..200.0).contains(&ratio),
        "relative error should scale with amplitude^2: {rel:?}"
    );
}

#[test]
fn enhanced_lippfm_is_a_lippf_with_its_own_omega() {
    let p = Params::default();
    let m = Model::new(ModelKind::Elippfm, &p).unwrap();
    let (mass, omega) = (m.lipm().mass, m.lipm().omega);
    // gamma = M L^2 + I_p, mu = m l + M L (Kasaei 2017), omega^2 = mu g / gamma.
    let gamma = p.m_c * p.l0 * p.l0 + p.pendulum_inertia;
    let mu = p.leg_mass() * p.pendulum_com + p.m_c * p.l0;
    assert!((omega - (mu * p.g / gamma).sqrt()).abs() < 1e-12);
    let (cop, tau) = (-0.01, 1.5);
    let cmp = cop + tau / (mass * p.g);
    let mut sim = external(
        ModelKind::Elippfm,
        p,
        0.005,
        0.05,
        Input {
            cop,
            tau_w: tau,
            ..Input::default()
        },
    );
    for k in 1..=10 {
        sim.advance(0.1);
        let (x, xd) = lipm_closed_form(0.005, 0.05, cmp, omega, 0.1 * k as f64);
        let o = sim.outputs();
        assert!(((o.x - x) / x).abs() < 1e-9, "{} vs {x}", o.x);
        assert!(((o.xd - xd) / xd).abs() < 1e-9);
    }
}

#[test]
fn enhanced_lippfm_relative_flywheel_angle_follows_the_printed_third_row() {
    // theta_w_dd = -mu (g + zdd)/gamma theta_a - tau_a/gamma + (gamma + I_w)/(gamma I_w) tau_w.
    let p = Params::default();
    let m = Model::new(ModelKind::Elippfm, &p).unwrap();
    let gamma = p.m_c * p.l0 * p.l0 + p.pendulum_inertia;
    let mu = p.leg_mass() * p.pendulum_com + p.m_c * p.l0;
    let s = m.initial_state(0.02, 0.0);
    let u = Input {
        cop: 0.01,
        tau_w: 0.7,
        zdd: 0.05,
        push: 0.0,
    };
    let tau_a = -u.cop * (p.m_c + p.leg_mass()) * (p.g + u.zdd);
    let expected = -mu * (p.g + u.zdd) / gamma * s[0] - tau_a / gamma
        + (gamma + p.flywheel_inertia) / (gamma * p.flywheel_inertia) * u.tau_w;
    assert!((m.derivative(&s, &u)[3] - expected).abs() < 1e-12);
}

#[test]
fn ankle_maps_equal_the_capture_band_at_every_grid_point() {
    let mut cfg = StudyConfig::paper();
    cfg.models = vec![
        ModelKind::Lipm,
        ModelKind::Tmipm,
        ModelKind::Mmipm,
        ModelKind::Lippfm,
        ModelKind::Elippfm,
    ];
    cfg.sets = Some(vec![StrategySet::ANKLE]);
    let res = run_study(&cfg).unwrap();
    for c in &res.combos {
        assert!(c.band.exact);
        assert_eq!(c.total, 231);
        assert_eq!(c.theory_mismatches, 0, "{} {}", c.model, c.set);
    }
    // The LIPM band checked directly from the closed form, independent of the study's own band.
    let p = Params::default();
    let omega = (p.g / p.zc).sqrt();
    for r in res.cases.iter().filter(|r| r.case.model == ModelKind::Lipm) {
        let xi = r.case.x0 + r.case.xd0 / omega;
        assert_eq!(
            r.result.recovered(),
            (-0.05..=0.05).contains(&xi),
            "{:?}",
            r.case
        );
    }
}

#[test]
fn ankle_bisection_matches_the_capture_point_velocity() {
    let p = Params::default();
    for kind in [ModelKind::Lipm, ModelKind::Lippfm] {
        let b = max_recoverable_velocity(kind, StrategySet::ANKLE, &p, 0.0, 1e-4).unwrap();
        let theory = (p.g / p.zc).sqrt() * p.cop_max();
        let (lo, hi) = (b.recovered.unwrap(), b.fallen.unwrap());
        assert!(
            lo <= theory + 1e-6 && theory <= hi + 1e-6,
            "{kind}: [{lo}, {hi}] vs {theory}"
        );
    }
}

#[test]
fn ankle_and_flywheel_band_matches_pratts_bang_bang_widening() {
    // Several inertia / angle / torque limits: the edge must follow Pratt's closed form.
    for (inertia, theta_max, tau_max) in [(0.08, 0.6, 5.0), (0.2, 1.0, 10.0), (0.05, 0.3, 3.0)] {
        let p = Params {
            flywheel_inertia: inertia,
            theta_max,
            tau_max,
            ..Params::default()
        };
        let omega = (p.g / p.zc).sqrt();
        let widening = flywheel_widening(tau_max, theta_max, inertia, p.lumped_mass(), p.g, omega);
        let theory = omega * (p.cop_max() + widening);
        let set = StrategySet {
            ankle: true,
            hip: true,
            height: false,
        };
        let b = max_recoverable_velocity(ModelKind::Lippfm, set, &p, 0.0, 1e-4).unwrap();
        let est = b.estimate().unwrap();
        // The 1 ms zero-order hold moves the switching instant by at most one step.
        assert!(
            (est - theory).abs() < 5e-4,
            "J={inertia} th={theta_max} tau={tau_max}: {est} vs {theory}"
        );
        assert!(widening > 1e-3);
        assert!(est > omega * p.cop_max() + 0.5 * omega * widening);
    }
}

#[test]
fn recovery_respects_every_limit() {
    let mut cfg = StudyConfig::paper();
    cfg.models = vec![ModelKind::Lippfm, ModelKind::Elippfm];
    let res = run_study(&cfg).unwrap();
    let p = Params::default();
    for r in &res.cases {
        let m = r.result.monitor;
        assert!(m.peak_cop <= p.cop_max() + 1e-15);
        if r.case.set.hip {
            assert!(m.peak_torque <= p.tau_max + 1e-12, "{:?}", r.case);
        }
        // A falling Enhanced LIPPFM body can drag the hip past its limit; a recovery never does.
        if r.result.recovered() {
            assert!(
                m.peak_theta <= p.theta_max + 1e-7,
                "{:?} {}",
                r.case,
                m.peak_theta
            );
        }
        assert!(m.peak_zdd <= p.zdd_max + 1e-15);
    }
}

#[test]
fn a_long_run_at_rest_never_reaches_subnormal_numbers() {
    // Ten simulated minutes at rest: the state decays by e^{-omega t}, far past 1e-308.
    let p = Params::default();
    let set = StrategySet {
        ankle: true,
        hip: true,
        height: false,
    };
    let mut sim =
        Simulator::new(ModelKind::Lippfm, p, Control::Strategy(set), 0.0, 0.1, 0.0).unwrap();
    for _ in 0..600 {
        sim.advance(1.0);
        assert!(
            sim.state.iter().all(|v| *v == 0.0 || v.is_normal()),
            "{}",
            sim.state
        );
    }
    assert!(sim.monitor.at_rest);
}
