//! Generic checks over every registered model ([`ModelKind::ALL`]): what any model must satisfy
//! to be in the registry, written once so a new model is checked without a test naming it.
//! Physics against closed forms (initial COM state, upright equilibrium, the capture point's
//! divergence from the CMP at omega), the study against capture-point theory, and the telemetry
//! signals of the variable table. The FMU export is checked the same way by `tests/fmu_import.rs`
//! (every output of each packaged FMU equals the library's bit for bit).
//!
//! `cargo test --release --workspace --features ipm/test-model --test registry --test fmu_import` adds the
//! test-only model (`src/models/dcm.rs`): the proof that registering a model is all a new model
//! needs. `tests/run.sh` runs both ways.

use ipm::model::{BalanceModel, Input};
use ipm::models::{Model, ModelKind};
use ipm::params::Params;
use ipm::run::{Control, Simulator};
use ipm::study::{run_study, StudyConfig};
use ipm::unit::{model_variables, Causality};

fn external(kind: ModelKind, x0: f64, xd0: f64, u: Input) -> Simulator {
    let mut sim = Simulator::new(kind, Params::default(), Control::External, x0, xd0, 0.0)
        .expect("valid setup");
    sim.set_external(u).expect("finite input");
    sim
}

#[cfg(feature = "test-model")]
#[test]
fn the_test_model_is_registered() {
    assert!(ModelKind::ALL.iter().any(|k| k.name() == "dcm"));
}

#[test]
fn every_model_starts_at_the_requested_whole_body_com_state() {
    for kind in ModelKind::ALL {
        for (x0, xd0) in [(0.0, 0.0), (0.03, -0.2), (-0.1, 0.4)] {
            let o = external(kind, x0, xd0, Input::default()).outputs();
            assert!((o.x - x0).abs() < 1e-12, "{kind}: x {} vs {x0}", o.x);
            assert!((o.xd - xd0).abs() < 1e-12, "{kind}: xd {} vs {xd0}", o.xd);
        }
    }
}

#[test]
fn every_model_is_drawn_with_its_whole_mass_centred_on_its_com() {
    // The figure recordings draw must be the model's own bodies: their masses add up to the
    // model's and their centre of mass is the COM the outputs give.
    for kind in ModelKind::ALL {
        let model = Model::new(kind, &Params::default()).expect("model");
        for (x0, xd0) in [(0.0, 0.0), (0.03, -0.2), (-0.05, 0.4)] {
            let o = external(kind, x0, xd0, Input::default()).outputs();
            let f = model.figure(&o);
            let total: f64 = f.masses.iter().map(|m| m.2).sum();
            let mass = model.lipm().mass;
            assert!(
                (total - mass).abs() < 1e-9,
                "{kind}: {total} kg drawn of {mass}"
            );
            let centre = |axis: fn(&(f64, f64)) -> f64| {
                f.masses.iter().map(|m| m.2 * axis(&m.1)).sum::<f64>() / total
            };
            let (cx, cz) = (centre(|p| p.0), centre(|p| p.1));
            assert!(
                (cx - o.x).abs() < 1e-9,
                "{kind}: drawn COM x {cx} vs {}",
                o.x
            );
            assert!(
                (cz - o.z).abs() < 1e-9,
                "{kind}: drawn COM z {cz} vs {}",
                o.z
            );
            // Every link starts on the ground at the ankle or at another link's end.
            assert!(
                f.links.iter().all(|l| l.len() >= 2),
                "{kind}: degenerate link"
            );
            assert_eq!(
                f.links[0][0],
                (0.0, 0.0),
                "{kind}: the stance leg starts at the ankle"
            );
        }
    }
}

#[test]
fn every_model_stays_in_upright_equilibrium() {
    for kind in ModelKind::ALL {
        let m = Model::new(kind, &Params::default()).expect("defaults are valid");
        let s = m.initial_state(0.0, 0.0);
        assert!(
            m.derivative(&s, &Input::default())
                .iter()
                .all(|d| *d == 0.0),
            "{kind}: the upright rest state is an equilibrium"
        );
        let o = m.outputs(&s, &Input::default());
        assert_eq!((o.x, o.xd, o.cp, o.cmp, o.zmp), (0.0, 0.0, 0.0, 0.0, 0.0));
    }
}

/// `rk4` integrates only a model's own states (`states()`, the first entries of the vector)
/// and carries the rest over: right only if the model's derivative leaves the rest at zero, and
/// its initial state and layout put nothing there. Checked away from equilibrium, under every
/// input, and against the whole-vector RK4 formula written out here.
#[test]
fn every_model_keeps_to_its_own_states() {
    let u = Input {
        cop: 0.01,
        tau_w: 0.5,
        zdd: 0.3,
        push: 2.0,
    };
    for kind in ModelKind::ALL {
        let m = Model::new(kind, &Params::default()).expect("defaults are valid");
        let n = m.states().len();
        let mut s = m.initial_state(0.02, 0.1);
        for (i, v) in s.iter_mut().enumerate().take(n) {
            *v += 1e-3 * (i as f64 + 1.0);
        }
        assert!(s.iter().skip(n).all(|v| *v == 0.0), "{kind}: initial state");
        let layout = m.layout();
        for j in [layout.flywheel, layout.height].into_iter().flatten() {
            assert!(j + 1 < n, "{kind}: layout index {j} outside its {n} states");
        }
        let d = m.derivative(&s, &u);
        assert!(
            d.iter().skip(n).all(|v| *v == 0.0),
            "{kind}: derivative beyond its {n} states: {d:?}"
        );
        let h = 1e-3;
        let k1 = m.derivative(&s, &u);
        let k2 = m.derivative(&(s + k1 * (0.5 * h)), &u);
        let k3 = m.derivative(&(s + k2 * (0.5 * h)), &u);
        let k4 = m.derivative(&(s + k3 * h), &u);
        let whole = s + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        let got = ipm::integrate::rk4(&m, &s, &u, h);
        for i in 0..s.len() {
            assert_eq!(
                got[i].to_bits(),
                whole[i].to_bits(),
                "{kind}: entry {i}: {} vs {}",
                got[i],
                whole[i]
            );
        }
    }
}

/// For every LIPM-type model `xi_dot = omega (xi - c)` with the CMP `c = p + tau/(m g)`, so
/// under constant inputs `xi(t) - c = (xi(0) - c) exp(omega t)`: the capture point's closed form.
#[test]
fn every_linear_model_capture_point_diverges_from_the_cmp_at_omega() {
    let p = Params::default();
    for kind in ModelKind::ALL.into_iter().filter(|k| k.info().linear) {
        let m = Model::new(kind, &p).expect("defaults are valid");
        let l = m.lipm();
        let tau = if kind.capabilities().flywheel {
            0.5
        } else {
            0.0
        };
        let u = Input {
            cop: 0.01,
            tau_w: tau,
            ..Input::default()
        };
        let mut sim = external(kind, 0.005, 0.02, u);
        let o0 = sim.outputs();
        let c = u.cop + tau / (l.mass * p.g);
        assert!((o0.cmp - c).abs() < 1e-15, "{kind}: CMP {} vs {c}", o0.cmp);
        for k in 1..=5 {
            sim.advance(0.1);
            let t = 0.1 * f64::from(k);
            let want = c + (o0.cp - c) * (l.omega * t).exp();
            let got = sim.outputs().cp;
            assert!(
                ((got - want) / (want - c)).abs() < 1e-8,
                "{kind} t = {t}: capture point {got} vs closed form {want}"
            );
        }
    }
}

#[test]
fn every_exact_band_holds_at_every_grid_point_of_the_study() {
    let mut cfg = StudyConfig::paper();
    cfg.models = ModelKind::ALL.to_vec();
    let res = run_study(&cfg).expect("the paper's study runs");
    for kind in ModelKind::ALL {
        let combos: Vec<_> = res.combos.iter().filter(|c| c.model == kind).collect();
        assert!(!combos.is_empty(), "{kind}: every model is in the study");
        for c in combos {
            assert_eq!(c.total, 231);
            if c.band.exact {
                assert_eq!(c.theory_mismatches, 0, "{kind} {}", c.set);
            }
        }
    }
}

#[cfg(feature = "telemetry-publish")]
#[test]
fn every_model_streams_every_output_of_its_table() {
    use ipm::telemetry::signals::{model_signals, SignalReader};
    for kind in ModelKind::ALL {
        let signals = model_signals(kind);
        let outputs: Vec<String> = model_variables(kind)
            .into_iter()
            .filter(|v| v.causality == Causality::Output && !v.name.starts_with("state."))
            .map(|v| v.name)
            .collect();
        for name in &outputs {
            assert!(
                signals.iter().any(|s| &s.name == name),
                "{kind}: output {name} is streamed"
            );
        }
        for s in &signals {
            assert!(
                SignalReader::named(&s.name).streams(),
                "{kind}: signal {} has a value in every sample",
                s.name
            );
        }
    }
}
