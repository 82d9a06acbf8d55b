//! The shipped co-simulation example (`examples/cosim/walking_lippfm.txt`: WalkingEngine.fmu
//! with an external plant on two LIPPFM.fmu instances) run by `ipm_fmu::cosim::run_system`, against
//! the same system built in-process from the library: a `WalkingEngine` with an external plant and
//! two `ModelUnit` plants, exchanged in the master's Jacobi order (read all outputs at t_k, set all
//! inputs, record, step engine then plants). Expected: equal bit for bit (tolerance 0). Also
//! against the engine's own internal plant (the same two LIPPFM axes inside the engine, no
//! exchange delay), within a stated tolerance, and the robot walks forward without falling.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ipm::engine::{Command, EngineConfig, PlantKind, PlantState, Step, WalkingEngine};
use ipm::models::ModelKind;
use ipm::params::Params;
use ipm::unit::ModelUnit;
use ipm_fmu::cosim::{run_system, SystemSpec};

fn fmu_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        if let Some(dir) = std::env::var_os("IPM_FMU_DIR") {
            return PathBuf::from(dir);
        }
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cosim_walking_fmus");
        ipm_fmu::package::build_and_package(&dir).expect("build and package the FMUs");
        dir
    })
}

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/cosim/walking_lippfm.txt")
}

/// The example with its FMU paths pointing at the freshly packaged FMUs.
fn example_spec(dir: &Path) -> SystemSpec {
    let text = fs::read_to_string(example()).expect("example connection file");
    let text = text.replace("../../out/fmu", &fmu_dir().display().to_string());
    SystemSpec::parse(&text, dir, "walking_lippfm.txt").expect("the example parses")
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = fs::read_to_string(path).expect("csv");
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    (header, rows)
}

/// The example's `set` values for one instance, by variable name.
fn sets(spec: &SystemSpec, instance: &str) -> BTreeMap<String, String> {
    spec.sets
        .iter()
        .filter(|(i, ..)| i == instance)
        .map(|(_, v, text, _)| (v.clone(), text.clone()))
        .collect()
}

/// A plant as the example configures it: LIPPFM, external strategy, long foot, at rest.
fn plant(spec: &SystemSpec, instance: &str) -> ModelUnit {
    let mut u = ModelUnit::new(ModelKind::Lippfm);
    let vars = u.variables().to_vec();
    for (name, text) in sets(spec, instance) {
        let v = vars
            .iter()
            .find(|v| v.name == name)
            .expect("plant variable");
        match name.as_str() {
            "strategy" => u.set_string(v.vr, &text, false).expect("strategy"),
            _ => u
                .set_real(v.vr, text.parse().expect("number"), false)
                .expect("plant parameter"),
        }
    }
    u.initialize(0.0).expect("plant initialises");
    u
}

fn vr(u: &ModelUnit, name: &str) -> u32 {
    u.variables()
        .iter()
        .find(|v| v.name == name)
        .map(|v| v.vr)
        .expect("variable")
}

/// The engine as the example configures it, started as the FMU starts it (the unit's
/// initialisation: plant state set, walking command and start edge sent, push set, plant state
/// set again).
fn engine(spec: &SystemSpec, plant: PlantKind) -> WalkingEngine {
    let s = sets(spec, "engine");
    assert_eq!(s.get("engine.model").map(String::as_str), Some("lippfm"));
    let vx: f64 = s["command.vx"].parse().expect("vx");
    let cfg = EngineConfig {
        plant,
        ..EngineConfig::default()
    };
    let mut e = WalkingEngine::new(cfg, Params::default(), 0.0).expect("engine");
    let start = PlantState {
        z: 0.45,
        ..PlantState::default()
    };
    if plant == PlantKind::External {
        e.set_plant_state(start).expect("plant state");
    }
    let period = cfg.t_ss + cfg.t_ds;
    e.command(Command::Walk(Step {
        l_sx: vx * period,
        l_sy: 0.0 * period,
        t_ss: cfg.t_ss,
        t_ds: cfg.t_ds,
    }));
    e.command(Command::Start);
    e.set_push(0.0, 0.0).expect("push");
    if plant == PlantKind::External {
        e.set_plant_state(start).expect("plant state");
    }
    e
}

/// One CSV row of the in-process system, in the example's `record` order.
fn row(t: f64, e: &WalkingEngine, px: &ModelUnit, py: &ModelUnit, header: &[String]) -> Vec<f64> {
    let o = e.outputs();
    let c = &o.controller;
    let mut r = vec![t];
    for name in &header[1..] {
        r.push(match name.as_str() {
            "engine.com.x" => o.com[0],
            "engine.com.y" => o.com[1],
            "engine.zmp.x" => o.zmp[0],
            "engine.zmp.y" => o.zmp[1],
            "engine.zmp_ref.x" => c.zmp_ref[0],
            "engine.zmp_ref.y" => c.zmp_ref[1],
            "engine.cp.x" => o.cp[0],
            "engine.cp.y" => o.cp[1],
            "engine.foot.left.x" => c.feet[0][0],
            "engine.foot.left.y" => c.feet[0][1],
            "engine.foot.right.x" => c.feet[1][0],
            "engine.foot.right.y" => c.feet[1][1],
            "engine.swing.z" => c.swing[2],
            "engine.state.code" => f64::from(c.state.code()),
            "engine.strategy.code" => f64::from(c.strategy.code()),
            "engine.steps.done" => o.steps_done as f64,
            "engine.fallen" => f64::from(u8::from(o.fallen)),
            "plant_x.com.x" => px.get_real(vr(px, "com.x")).expect("com.x"),
            "plant_y.com.x" => py.get_real(vr(py, "com.x")).expect("com.x"),
            other => panic!("the test does not know the recorded column {other}"),
        });
    }
    r
}

/// The example system stepped in-process in the master's order.
fn in_process(spec: &SystemSpec, header: &[String]) -> Vec<Vec<f64>> {
    let mut e = engine(spec, PlantKind::External);
    let (mut px, mut py) = (plant(spec, "plant_x"), plant(spec, "plant_y"));
    let n = ((spec.stop - spec.start) / spec.step).round() as u64;
    let mut rows = Vec::new();
    for k in 0..=n {
        let t = spec.start + k as f64 * spec.step;
        // (1) every connected output at t_k ...
        let cmd = e.plant_command();
        let get = |u: &ModelUnit, name| u.get_real(vr(u, name)).expect("plant output");
        let state = PlantState {
            pos: [get(&px, "com.x"), get(&py, "com.x")],
            vel: [get(&px, "com.xd"), get(&py, "com.xd")],
            z: get(&px, "com.z"),
            zd: get(&px, "com.zd"),
            flywheel: [get(&px, "flywheel.theta"), get(&py, "flywheel.theta")],
            flywheel_rate: [get(&px, "flywheel.theta_d"), get(&py, "flywheel.theta_d")],
        };
        // (2) ... into every connected input ...
        for (u, axis) in [(&mut px, 0), (&mut py, 1)] {
            for (name, value) in [
                ("input.cop", cmd.cop[axis]),
                ("input.tau_w", cmd.tau[axis]),
                ("input.anchor", cmd.anchor[axis]),
            ] {
                let r = vr(u, name);
                u.set_real(r, value, true).expect("plant input");
            }
        }
        e.set_plant_state(state).expect("plant state");
        // (3) the row ...
        rows.push(row(t, &e, &px, &py, header));
        if k == n {
            break;
        }
        // (4) ... and every instance steps, in file order.
        e.advance(spec.step);
        px.do_step(spec.step).expect("plant x");
        py.do_step(spec.step).expect("plant y");
    }
    rows
}

#[test]
fn the_example_cosimulation_equals_the_in_process_system_bit_for_bit() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = example_spec(dir.path());
    let csv = dir.path().join("walk.csv");
    let res = run_system(&spec, &csv, &dir.path().join("work")).expect("co-simulation runs");
    assert_eq!(res.stopped_by, None);
    let (header, rows) = read_csv(&csv);
    let expected = in_process(&spec, &header);
    assert_eq!(rows.len(), expected.len());
    for (got, want) in rows.iter().zip(&expected) {
        for ((g, w), name) in got.iter().zip(want).zip(&header) {
            assert_eq!(
                g.to_bits(),
                w.to_bits(),
                "t = {}: {name}: {g} vs {w}",
                got[0]
            );
        }
    }
    // It walks: several steps, forward, never fallen, the feet advancing.
    let col = |name: &str| header.iter().position(|h| h == name).expect("column");
    let last = rows.last().expect("rows");
    assert!(
        last[col("engine.steps.done")] >= 6.0,
        "{}",
        last[col("engine.steps.done")]
    );
    assert!(
        last[col("engine.com.x")] > 0.25,
        "{}",
        last[col("engine.com.x")]
    );
    assert!(rows.iter().all(|r| r[col("engine.fallen")] == 0.0));
    assert!(last[col("engine.foot.left.x")] > 0.2 && last[col("engine.foot.right.x")] > 0.2);
}

/// The engine's internal plant is the same two LIPPFM axes without the exchange: the
/// co-simulated walk, one 1 ms measurement delay apart, stays within 1 mm of it (measured: 0.38 mm).
const INTERNAL_TOLERANCE: f64 = 0.001;

#[test]
fn the_cosimulated_walk_stays_close_to_the_engines_internal_plant() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = example_spec(dir.path());
    let header: Vec<String> = ["time", "engine.com.x", "engine.com.y"]
        .map(String::from)
        .to_vec();
    let cosim = in_process(&spec, &header);
    let mut e = engine(&spec, PlantKind::Internal);
    let mut worst: f64 = 0.0;
    for r in &cosim {
        let o = e.outputs();
        worst = worst
            .max((o.com[0] - r[1]).abs())
            .max((o.com[1] - r[2]).abs());
        e.advance(spec.step);
    }
    println!("largest COM difference, co-simulated vs internal plant: {worst:.2e} m");
    assert!(worst < INTERNAL_TOLERANCE, "{worst}");
}
