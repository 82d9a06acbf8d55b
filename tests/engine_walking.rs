//! Walking: ZMP inside the support polygon, COM tracking, footholds, stop, snapshots, external
//! plant. Expected footholds and support polygons are computed here from the step definition
//! and the foot size, independently of the engine's planner and hull code.

use ipm::engine::plant::InternalPlant;
use ipm::engine::*;
use ipm::models::Model;
use ipm::params::Params;

const W: f64 = 0.10; // nominal foot separation (EngineConfig default)

/// Whether `p` is inside the convex hull of `pts` (brute force: outside iff some line through
/// two points has every point on one side and `p` strictly on the other).
fn in_hull(pts: &[[f64; 2]], p: [f64; 2], tol: f64) -> bool {
    for a in pts {
        for b in pts {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = dx.hypot(dy);
            if len < 1e-12 {
                continue;
            }
            let side = |q: [f64; 2]| (dx * (q[1] - a[1]) - dy * (q[0] - a[0])) / len;
            let all_left = pts.iter().all(|q| side(*q) >= -1e-12);
            if all_left && side(p) < -tol {
                return false;
            }
        }
    }
    true
}

fn corners(ankle: [f64; 3], p: &Params) -> [[f64; 2]; 4] {
    let (heel, toe, hw) = (
        p.ankle_from_heel,
        p.foot_length - p.ankle_from_heel,
        0.5 * p.foot_width,
    );
    [
        [ankle[0] - heel, ankle[1] - hw],
        [ankle[0] + toe, ankle[1] - hw],
        [ankle[0] + toe, ankle[1] + hw],
        [ankle[0] - heel, ankle[1] + hw],
    ]
}

struct WalkLog {
    touchdowns: Vec<[f64; 2]>,
    max_com_error: f64,
    max_zmp_outside: bool,
    final_state: WalkState,
    engine: WalkingEngine,
}

fn walk(step: Step, steps: u64, estimator: bool) -> WalkLog {
    let p = Params::default();
    let cfg = EngineConfig {
        estimator,
        ..EngineConfig::default()
    };
    let mut e = WalkingEngine::new(cfg, p, 0.0).unwrap();
    assert!(!e.command(Command::Walk(step)).any());
    e.command(Command::Start);
    let mut log = WalkLog {
        touchdowns: vec![],
        max_com_error: 0.0,
        max_zmp_outside: false,
        final_state: WalkState::Idle,
        engine: e.clone(),
    };
    let mut prev = e.outputs().state();
    let mut stopped = false;
    for _ in 0..20_000 {
        e.step();
        let o = *e.outputs();
        assert!(!o.fallen, "fell at {}", o.time);
        let c = &o.controller;
        // Support polygon from the outputs: in single support the foot that does not swing.
        let zmp = o.zmp;
        let inside = if o.state() == WalkState::SingleSupport {
            let support = 1 - c.swing_foot.index();
            in_hull(&corners(c.feet[support], &p), zmp, 1e-9)
        } else {
            let mut pts = corners(c.feet[0], &p).to_vec();
            pts.extend(corners(c.feet[1], &p));
            in_hull(&pts, zmp, 1e-9)
        };
        log.max_zmp_outside |= !inside;
        if o.state() != WalkState::Idle {
            let err = (o.com[0] - c.com_ref[0]).hypot(o.com[1] - c.com_ref[1]);
            log.max_com_error = log.max_com_error.max(err);
        }
        if prev == WalkState::SingleSupport && o.state() == WalkState::DoubleSupport {
            let f = c.feet[c.swing_foot.index()];
            log.touchdowns.push([f[0], f[1]]);
            assert!(f[2].abs() < 1e-12, "the foot lands on the ground");
        }
        if o.steps_done >= steps && !stopped {
            e.command(Command::Stop);
            stopped = true;
        }
        if stopped && o.state() == WalkState::Idle {
            break;
        }
        prev = o.state();
    }
    log.final_state = e.outputs().state();
    log.engine = e;
    log
}

/// Footholds from Eq. 2 by hand: the landing foot alternates, `L_sx` ahead and `W + s L_sy`
/// to its side.
fn expected_footholds(step: Step, first_left: bool, n: usize) -> Vec<[f64; 2]> {
    let mut side = if first_left { 1.0 } else { -1.0 };
    let mut f = [0.0, side * W / 2.0];
    let mut out = Vec::new();
    for _ in 0..n {
        side = -side;
        f = [f[0] + step.l_sx, f[1] + side * (W + side * step.l_sy)];
        out.push(f);
    }
    out
}

#[test]
fn ten_forward_steps_keep_the_zmp_in_the_support_polygon_and_land_where_planned() {
    let step = Step {
        l_sx: 0.05,
        l_sy: 0.0,
        t_ss: 0.3,
        t_ds: 0.1,
    };
    let log = walk(step, 10, true);
    assert!(!log.max_zmp_outside, "actual ZMP left the support polygon");
    // Tolerance 5 mm: the estimator's noise and the stabiliser keep the COM within it.
    assert!(
        log.max_com_error < 5e-3,
        "COM tracking error {:.4} m",
        log.max_com_error
    );
    let expected = expected_footholds(step, true, 10);
    assert!(
        log.touchdowns.len() >= 11,
        "{} touch-downs",
        log.touchdowns.len()
    );
    for (got, want) in log.touchdowns.iter().zip(&expected) {
        assert!(
            (got[0] - want[0]).abs() < 1e-12 && (got[1] - want[1]).abs() < 1e-12,
            "{got:?} vs {want:?}"
        );
    }
    // The closing step puts the feet side by side and the engine is back in Idle.
    assert_eq!(log.final_state, WalkState::Idle);
    let f = log.engine.outputs().controller.feet;
    assert!(
        (f[0][0] - f[1][0]).abs() < 1e-12 && ((f[0][1] - f[1][1]) - W).abs() < 1e-12,
        "{f:?}"
    );
}

#[test]
fn lateral_walk_keeps_the_zmp_in_the_support_polygon_and_the_feet_apart() {
    let step = Step {
        l_sx: 0.0,
        l_sy: 0.02,
        t_ss: 0.3,
        t_ds: 0.1,
    };
    let log = walk(step, 8, false);
    assert!(!log.max_zmp_outside);
    // Without the estimator the stabiliser tracks the preview COM within 1 mm.
    assert!(
        log.max_com_error < 1e-3,
        "COM tracking error {:.5} m",
        log.max_com_error
    );
    // Walking left: the right foot supports first, the left foot lands W + L_sy to its left.
    let expected = expected_footholds(step, false, 8);
    for (got, want) in log.touchdowns.iter().zip(&expected) {
        assert!(
            (got[0] - want[0]).abs() < 1e-12 && (got[1] - want[1]).abs() < 1e-12,
            "{got:?} vs {want:?}"
        );
    }
    let moved = log.engine.outputs().com[1];
    assert!(
        moved > 8.0 * 0.02 - 0.03,
        "the COM moved left by {moved:.3} m"
    );
}

#[test]
fn snapshot_restores_the_engine_bit_exactly_and_it_evolves_identically() {
    let mut e = WalkingEngine::new(EngineConfig::default(), Params::default(), 0.0).unwrap();
    e.command(Command::Velocity { vx: 0.1, vy: 0.02 });
    e.command(Command::Start);
    e.advance(1.2345);
    e.set_push(10.0, -3.0).unwrap();
    let bytes = e.to_bytes();
    let mut copy = WalkingEngine::from_bytes(&bytes).unwrap();
    assert_eq!(copy, e);
    for _ in 0..800 {
        e.step();
        copy.step();
    }
    assert_eq!(copy.to_bytes(), e.to_bytes());
    assert!(WalkingEngine::from_bytes(&bytes[..bytes.len() - 1]).is_err());
    assert!(WalkingEngine::from_bytes(b"nonsense").is_err());
}

#[test]
fn external_plant_driven_by_the_same_model_reproduces_the_internal_run() {
    let p = Params::default();
    let internal_cfg = EngineConfig {
        estimator: false,
        ..EngineConfig::default()
    };
    let external_cfg = EngineConfig {
        plant: PlantKind::External,
        ..internal_cfg
    };
    let mut a = WalkingEngine::new(internal_cfg, p, 0.0).unwrap();
    let mut b = WalkingEngine::new(external_cfg, p, 0.0).unwrap();
    let model = Model::new(internal_cfg.model, &p).unwrap();
    let mut plant = InternalPlant::new(model, [0.0, 0.0], b.plant_command().anchor);
    for e in [&mut a, &mut b] {
        e.command(Command::Walk(Step {
            l_sx: 0.04,
            l_sy: 0.0,
            t_ss: 0.3,
            t_ds: 0.1,
        }));
        e.command(Command::Start);
    }
    for _ in 0..3000 {
        a.step();
        // Master loop: command out, plant integrated outside, state back in.
        let cmd = b.plant_command();
        plant.step(&cmd, [0.0, 0.0], p.dt);
        b.advance(p.dt);
        b.set_plant_state(plant.truth()).unwrap();
        b.set_plant_state(plant.truth()).unwrap(); // setting twice replays the same tick
    }
    let (oa, ob) = (a.outputs(), b.outputs());
    assert_eq!(oa.com, ob.com);
    assert_eq!(oa.zmp, ob.zmp);
    assert_eq!(oa.controller.feet, ob.controller.feet);
}
