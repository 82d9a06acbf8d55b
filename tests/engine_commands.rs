//! Bad commands are rejected or clamped with a report and a warning; random command sequences
//! never make the engine produce NaN; the engine unit's variable table and value references.

use std::io::Write;
use std::sync::{Arc, Mutex};

use ipm::engine::unit::{engine_variables, EngineUnit};
use ipm::engine::*;
use ipm::params::Params;
use ipm::unit::{Causality, Start};

#[derive(Clone, Default)]
struct Captured(Arc<Mutex<Vec<u8>>>);

impl Write for Captured {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if let Ok(mut v) = self.0.lock() {
            v.extend_from_slice(buf);
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn with_captured_warnings(f: impl FnOnce()) -> String {
    let sink = Captured::default();
    let writer = sink.clone();
    let subscriber = tracing_subscriber::fmt()
        .with_writer(move || writer.clone())
        .with_ansi(false)
        .finish();
    tracing::subscriber::with_default(subscriber, f);
    let bytes = sink.0.lock().map(|v| v.clone()).unwrap_or_default();
    String::from_utf8_lossy(&bytes).into_owned()
}

#[test]
fn bad_commands_are_clamped_or_rejected_with_a_report_and_a_warning() {
    let mut e = WalkingEngine::new(EngineConfig::default(), Params::default(), 0.0).unwrap();
    let limits = EngineConfig::default().limits();
    let log = with_captured_warnings(|| {
        let r = e.command(Command::Walk(Step {
            l_sx: 0.5,
            l_sy: -0.2,
            t_ss: -0.3,
            t_ds: -1.0,
        }));
        assert!(!r.rejected);
        assert_eq!(r.l_sx.map(|c| c.applied), Some(limits.max_step_x));
        assert_eq!(r.l_sy.map(|c| c.applied), Some(-limits.max_step_y));
        assert_eq!(r.t_ss.map(|c| c.applied), Some(limits.t_ss_range.0));
        assert_eq!(r.t_ds.map(|c| c.applied), Some(limits.t_ds_range.0));
        let r = e.command(Command::Walk(Step {
            l_sx: f64::NAN,
            l_sy: 0.0,
            t_ss: 0.3,
            t_ds: 0.1,
        }));
        assert!(r.rejected && r.any());
        let r = e.command(Command::Velocity {
            vx: f64::INFINITY,
            vy: 0.0,
        });
        assert!(r.rejected);
        assert!(e.set_push(f64::NAN, 0.0).is_err());
    });
    assert!(log.contains("WARN"), "warnings logged: {log}");
    assert!(log.contains("L_sx 0.5 clamped to 0.1"), "{log}");
    assert!(log.contains("rejected"), "{log}");
    assert!(e.outputs().clamps >= 3);
    // The clamped command is the one walked: the first step lands max_step_x ahead.
    e.command(Command::Start);
    for _ in 0..3000 {
        e.step();
    }
    let o = e.outputs();
    assert!(!o.fallen);
    let ahead = o.controller.feet[0][0].max(o.controller.feet[1][0]);
    assert!(ahead > 2.0 * limits.max_step_x - 1e-9, "walked {ahead} m");
}

#[test]
fn the_lateral_foot_distance_limit_is_enforced_and_reported() {
    use ipm::engine::footsteps::{next_foothold, Foothold};
    use ipm::engine::support::{Foot, Vec2};
    let limits = EngineConfig::default().limits();
    let left = Foothold {
        foot: Foot::Left,
        pos: Vec2::new(0.0, 0.05),
    };
    // A right step inward by 0.06 m would leave 0.04 m between the ankles: clamped to 0.07.
    let (f, r) = next_foothold(
        left,
        &Step {
            l_sx: 0.0,
            l_sy: 0.06,
            t_ss: 0.3,
            t_ds: 0.1,
        },
        0.10,
        &limits,
    );
    assert_eq!(f.foot, Foot::Right);
    assert!((left.pos.y - f.pos.y - limits.min_foot_distance).abs() < 1e-15);
    assert_eq!(
        r.foot_distance.map(|c| c.applied),
        Some(limits.min_foot_distance)
    );
}

/// xorshift64 for the fuzz (test-local, deterministic).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn value(&mut self) -> f64 {
        match self.next() % 10 {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => -1e9,
            3 => 1e9,
            4 => -self.unit(),
            _ => self.unit() * 0.6 - 0.1,
        }
    }
}

fn all_finite(o: &EngineOutputs, c: &PlantCommand) -> bool {
    let ctl = &o.controller;
    let mut v: Vec<f64> = vec![o.time];
    v.extend(o.com);
    v.extend(o.com_vel);
    v.extend(o.com_measured);
    v.extend(o.com_vel_measured);
    v.extend(o.zmp);
    v.extend(o.cp);
    for a in [
        ctl.zmp_ref,
        ctl.zmp_preview,
        ctl.com_ref,
        ctl.com_ref_vel,
        ctl.cp_ref,
        ctl.cp,
        ctl.cop,
        ctl.tau,
        c.cop,
        c.tau,
        c.anchor,
    ] {
        v.extend(a);
    }
    v.extend(ctl.feet.iter().flatten());
    v.extend(ctl.swing);
    for j in ctl.joints {
        v.extend([j.hip_roll, j.hip_pitch, j.knee, j.ankle_pitch, j.ankle_roll]);
    }
    v.iter().all(|x| x.is_finite())
}

#[test]
fn random_command_sequences_never_produce_nan() {
    let mut rng = Rng(0x5EED_1234_ABCD_0001);
    let models = ipm::models::ModelKind::ALL;
    let mut fallen = 0;
    for seq in 0..3000 {
        let cfg = EngineConfig {
            model: models[seq % models.len()],
            estimator: seq % 2 == 0,
            ..EngineConfig::default()
        };
        let mut e = WalkingEngine::new(cfg, Params::default(), 0.0).unwrap();
        for tick in 0..300 {
            if tick % 25 == 0 {
                let cmd = match rng.next() % 5 {
                    0 => Command::Start,
                    1 => Command::Stop,
                    2 => Command::Velocity {
                        vx: rng.value(),
                        vy: rng.value(),
                    },
                    _ => Command::Walk(Step {
                        l_sx: rng.value(),
                        l_sy: rng.value(),
                        t_ss: rng.value(),
                        t_ds: rng.value(),
                    }),
                };
                e.command(cmd);
                let (fx, fy) = (rng.value() * 100.0, rng.value() * 100.0);
                let _ = e.set_push(
                    if fx.is_finite() {
                        fx.clamp(-200.0, 200.0)
                    } else {
                        fx
                    },
                    if fy.is_finite() {
                        fy.clamp(-200.0, 200.0)
                    } else {
                        fy
                    },
                );
            }
            // Odd step sizes too: partial steps must stay finite.
            if tick % 50 == 49 {
                e.advance(0.0037);
            } else {
                e.step();
            }
            assert!(
                all_finite(e.outputs(), &e.plant_command()),
                "sequence {seq} tick {tick}"
            );
        }
        fallen += usize::from(e.outputs().fallen);
    }
    println!("{fallen} of 3000 random sequences fell (finite throughout)");
}

#[test]
fn engine_variables_have_unique_names_and_typed_references() {
    let vars = engine_variables();
    let mut names: Vec<&str> = vars.iter().map(|v| v.name.as_str()).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), vars.len());
    let mut vrs: Vec<(u8, u32)> = vars.iter().map(|v| (v.var_type() as u8, v.vr)).collect();
    vrs.sort();
    vrs.dedup();
    assert_eq!(vrs.len(), vars.len());
    for name in [
        "command.vx",
        "command.start",
        "push.fx",
        "com.x",
        "zmp_ref.x",
        "foot.left.x",
        "state",
        "strategy",
        "joint.left.knee",
        "fallen",
    ] {
        assert!(vars.iter().any(|v| v.name == name), "{name}");
    }
}

#[test]
fn engine_unit_walks_from_its_inputs_and_rejects_bad_writes() {
    let vars = engine_variables();
    let vr = |name: &str| vars.iter().find(|v| v.name == name).map(|v| v.vr).unwrap();
    let mut u = EngineUnit::new();
    assert!(u.set_real(vr("walk.t_ss"), f64::NAN, false).is_err());
    assert!(u.set_string(vr("engine.model"), "banana", false).is_err());
    u.set_string(vr("engine.recovery"), "ankle+hip", false)
        .unwrap();
    u.initialize(0.0).unwrap();
    assert!(
        u.set_real(vr("walk.t_ss"), 0.4, true).is_err(),
        "fixed after initialisation"
    );
    assert!(
        u.set_real(vr("com.x"), 1.0, true).is_err(),
        "outputs are not settable"
    );
    u.set_real(vr("command.vx"), 0.1, true).unwrap();
    u.set_boolean(vr("command.start"), true, true).unwrap();
    for _ in 0..200 {
        u.do_step(0.01).unwrap();
    }
    let state = u.get_string(vr("state")).unwrap();
    assert!(
        state == "single_support" || state == "double_support",
        "{state}"
    );
    let x = u.get_real(vr("com.x")).unwrap();
    assert!(x > 0.1, "walked forward {x}");
    assert!(!u.get_boolean(vr("fallen")).unwrap());
    assert_eq!(u.get_string(vr("engine.recovery")).unwrap(), "ankle+hip");
    for v in vars
        .iter()
        .filter(|v| v.causality == Causality::Output && matches!(v.start, Start::Real(_)))
    {
        assert!(u.get_real(v.vr).unwrap().is_finite(), "{}", v.name);
    }
}

/// `initialize` is a pure function of the values set: building a unit again (as an FMU did
/// for every read in Initialization Mode) gives exactly the unit built once, so the start edge
/// of `command.start` (true by default) is never spent on a build that is thrown away.
#[test]
fn initializing_again_gives_the_unit_built_once() {
    let vars = engine_variables();
    let vr = |name: &str| vars.iter().find(|v| v.name == name).map(|v| v.vr).unwrap();
    for plant in ["internal", "external"] {
        let mut once = EngineUnit::new();
        once.set_string(vr("engine.plant"), plant, false).unwrap();
        let mut again = once.clone();
        once.initialize(0.0).unwrap();
        again.initialize(0.0).unwrap();
        again.initialize(0.0).unwrap();
        assert!(again == once, "{plant}: a second build differs");
        for _ in 0..100 {
            once.do_step(0.01).unwrap();
            again.do_step(0.01).unwrap();
        }
        let code = vr("state.code");
        assert_eq!(again.get_integer(code), once.get_integer(code), "{plant}");
        if plant == "internal" {
            assert_ne!(once.get_integer(code).unwrap(), 0, "walking");
        }
    }
}
