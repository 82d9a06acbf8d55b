//! The packaged FMUs, loaded with the `fmi` crate (the import side): every output of a
//! stepped FMU (six models and the walking engine) equals the library's bit for bit, instances
//! are independent (two in one process, many on eight threads), FMU states roll back exactly,
//! `fmi2Reset` returns to the post-instantiate state, and a fall with `stop_on_fall` ends the
//! run with fmi2Discard. The comparisons are generic over [`ipm::unit::Unit`].
//!
//! The FMUs come from `IPM_FMU_DIR` when set, else they are built and packaged once per run
//! (`ipm_fmu::package::build_and_package`: the FMU library cargo built for this test, beside it).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::fmi2::Fmi2Error;
use fmi::traits::FmiStatus;
use ipm::engine::unit::EngineUnit;
use ipm::models::ModelKind;
use ipm::unit::{model_variables, Causality, ModelUnit, Start, Unit, UnitKind, VarType, Variable};

fn fmu_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        if let Some(dir) = std::env::var_os("IPM_FMU_DIR") {
            return PathBuf::from(dir);
        }
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fmu_import");
        ipm_fmu::package::build_and_package(&dir).expect("build and package the FMUs");
        dir
    })
}

fn import(kind: impl Into<UnitKind>) -> Fmi2Import {
    let path = fmu_dir().join(ipm_fmu::package::fmu_file_name(kind));
    fmi::import::from_path(&path).unwrap_or_else(|e| panic!("import {}: {e}", path.display()))
}

/// The value references the tests read: every Real, Integer and Boolean output.
struct Outputs {
    reals: Vec<u32>,
    integers: Vec<u32>,
    booleans: Vec<u32>,
}

fn outputs_of<B>(vars: &[Variable<B>]) -> Outputs {
    let pick = |t: VarType| {
        vars.iter()
            .filter(|v| v.causality == Causality::Output && v.var_type() == t)
            .map(|v| v.vr)
            .collect()
    };
    Outputs {
        reals: pick(VarType::Real),
        integers: pick(VarType::Integer),
        booleans: pick(VarType::Boolean),
    }
}

fn outputs(kind: impl Into<UnitKind>) -> Outputs {
    match kind.into() {
        UnitKind::Model(k) => outputs_of(&model_variables(k)),
        UnitKind::WalkingEngine => outputs_of(&ipm::engine::unit::engine_variables()),
    }
}

/// The engine's value reference of `name` (type-scoped).
fn engine_vr(name: &str) -> u32 {
    ipm::engine::unit::engine_variables()
        .iter()
        .find(|v| v.name == name)
        .map(|v| v.vr)
        .unwrap_or_else(|| panic!("no engine variable {name}"))
}

/// An engine unit told to walk forward at 0.1 m/s, as `walking_fmu` tells the FMU.
fn walking_core() -> EngineUnit {
    let mut core = EngineUnit::new();
    core.set_real(engine_vr("command.vx"), 0.1, false)
        .expect("vx");
    core.set_boolean(engine_vr("command.start"), true, false)
        .expect("start");
    core
}

/// Tells an engine FMU instance (before initialisation) to walk forward at 0.1 m/s.
fn walking_fmu(inst: &mut InstanceCS) {
    Common::set_real(inst, &[engine_vr("command.vx")], &[0.1]).expect("vx");
    Common::set_boolean(inst, &[engine_vr("command.start")], &[1]).expect("start");
}

fn real_vr(kind: ModelKind, name: &str) -> u32 {
    let vars: Vec<Variable> = model_variables(kind);
    vars.iter()
        .find(|v| v.name == name && matches!(v.start, Start::Real(_)))
        .map(|v| v.vr)
        .expect("variable in table")
}

/// One sample: the bits of every Real output, the Integer and the Boolean outputs.
type Sample = (Vec<u64>, Vec<i32>, Vec<bool>);

fn sample_fmu(inst: &mut InstanceCS, o: &Outputs) -> Sample {
    let mut r = vec![0.0; o.reals.len()];
    Common::get_real(inst, &o.reals, &mut r).expect("get_real");
    let mut i = vec![0; o.integers.len()];
    if !i.is_empty() {
        Common::get_integer(inst, &o.integers, &mut i).expect("get_integer");
    }
    let mut b = vec![0; o.booleans.len()];
    Common::get_boolean(inst, &o.booleans, &mut b).expect("get_boolean");
    (
        r.iter().map(|x| x.to_bits()).collect(),
        i,
        b.iter().map(|x| *x != 0).collect(),
    )
}

fn sample_core<U: Unit>(unit: &U, o: &Outputs) -> Sample {
    let mut r = vec![0.0; o.reals.len()];
    unit.get_reals(&o.reals, &mut r).expect("core get_reals");
    let i = o
        .integers
        .iter()
        .map(|vr| unit.get_integer(*vr).expect("core get_integer"))
        .collect();
    let b = o
        .booleans
        .iter()
        .map(|vr| unit.get_boolean(*vr).expect("core get_boolean"))
        .collect();
    (r.iter().map(|x| x.to_bits()).collect(), i, b)
}

fn start(inst: &mut InstanceCS, stop: f64) {
    Common::setup_experiment(inst, None, 0.0, Some(stop)).expect("setup");
    Common::enter_initialization_mode(inst).expect("enter init");
    Common::exit_initialization_mode(inst).expect("exit init");
}

/// Steps an FMU and the core side by side with step `h` and compares every output each step.
fn compare_run<U: Unit>(inst: &mut InstanceCS, core: &mut U, h: f64, steps: usize) {
    let kind = core.kind();
    let o = outputs_of(core.variables());
    assert_eq!(
        sample_fmu(inst, &o),
        sample_core(core, &o),
        "{kind} at t = 0"
    );
    let mut t = 0.0;
    for n in 1..=steps {
        inst.do_step(t, h, true)
            .unwrap_or_else(|e| panic!("{kind}: doStep {n}: {e}"));
        core.do_step(h).expect("core step");
        t = n as f64 * h;
        assert_eq!(
            sample_fmu(inst, &o),
            sample_core(core, &o),
            "{kind} after step {n} (h = {h})"
        );
    }
}

#[test]
fn every_output_matches_the_core_library_bit_for_bit() {
    for kind in ModelKind::ALL {
        let imp = import(kind);
        for h in [0.001, 0.0025] {
            let mut inst = imp
                .instantiate_cs("bitexact", false, false)
                .expect("instantiate");
            start(&mut inst, 10.0);
            let mut core = ModelUnit::new(kind);
            core.initialize(0.0).expect("core initialise");
            let steps = (4.0 / h) as usize;
            compare_run(&mut inst, &mut core, h, steps);
            // The default experiment shows a recovery: the core says recovered by the end.
            let rec = core
                .sim()
                .map(|s| matches!(s.monitor.outcome, ipm::run::Outcome::Recovered { .. }));
            assert_eq!(
                rec,
                Some(true),
                "{kind}: the default start recovers within 4 s"
            );
        }
    }
}

#[test]
fn external_inputs_feed_through_at_the_same_instant() {
    let kind = ModelKind::Lippfm;
    let imp = import(kind);
    let mut inst = imp
        .instantiate_cs("external", false, false)
        .expect("instantiate");
    Common::set_string(
        &mut inst,
        &[0],
        &[std::ffi::CString::new("external").expect("cstring")],
    )
    .expect("strategy");
    start(&mut inst, 5.0);
    let cop = real_vr(kind, "input.cop");
    let tau = real_vr(kind, "input.tau_w");
    let zmp = real_vr(kind, "zmp");
    let mut core = ModelUnit::new(kind);
    core.strategy = "external".into();
    core.initialize(0.0).expect("core initialise");
    let o = outputs(kind);
    let mut t = 0.0;
    for n in 0..200 {
        let u = [
            0.02 * ((n as f64) * 0.1).sin(),
            0.5 * ((n as f64) * 0.05).cos(),
        ];
        Common::set_real(&mut inst, &[cop, tau], &u).expect("set inputs");
        core.set_real(cop, u[0], true).expect("core cop");
        core.set_real(tau, u[1], true).expect("core tau");
        let mut z = [0.0];
        Common::get_real(&mut inst, &[zmp], &mut z).expect("zmp");
        assert_eq!(
            z[0].to_bits(),
            u[0].to_bits(),
            "zmp follows the cop input set at the same instant"
        );
        assert_eq!(
            sample_fmu(&mut inst, &o),
            sample_core(&core, &o),
            "step {n}"
        );
        inst.do_step(t, 0.001, true).expect("step");
        core.sim_mut().expect("sim").advance(0.001);
        t += 0.001;
    }
}

#[test]
fn two_instances_of_one_fmu_in_one_process_are_independent() {
    let kind = ModelKind::Lipm;
    let imp = import(kind);
    let xd0 = real_vr(kind, "init.xd0");
    let mut a = imp.instantiate_cs("a", false, false).expect("a");
    let mut b = imp.instantiate_cs("b", false, false).expect("b");
    Common::set_real(&mut b, &[xd0], &[-0.1]).expect("b xd0");
    start(&mut b, 5.0);
    start(&mut a, 5.0);
    let mut core_a = ModelUnit::new(kind);
    core_a.initialize(0.0).expect("core a");
    let mut core_b = ModelUnit::new(kind);
    core_b.set_real(xd0, -0.1, false).expect("core b xd0");
    core_b.initialize(0.0).expect("core b");
    let o = outputs(kind);
    let mut t = 0.0;
    for n in 1..=1500 {
        // Interleaved, b first: neither instance may see the other's state.
        b.do_step(t, 0.001, true).expect("b step");
        a.do_step(t, 0.001, true).expect("a step");
        core_a.sim_mut().expect("sim").advance(0.001);
        core_b.sim_mut().expect("sim").advance(0.001);
        t = n as f64 * 0.001;
        assert_eq!(sample_fmu(&mut a, &o), sample_core(&core_a, &o));
        assert_eq!(sample_fmu(&mut b, &o), sample_core(&core_b, &o));
    }
    assert_ne!(sample_fmu(&mut a, &o), sample_fmu(&mut b, &o));
}

#[test]
fn eight_threads_each_step_their_own_instances() {
    std::thread::scope(|scope| {
        for thread in 0..8 {
            scope.spawn(move || {
                let kind = ModelKind::ALL[thread % ModelKind::ALL.len()];
                let imp = import(kind);
                let xd0 = real_vr(kind, "init.xd0");
                for round in 0..2 {
                    let v = 0.02 * (thread + round) as f64;
                    let mut inst = imp
                        .instantiate_cs(&format!("t{thread}r{round}"), false, false)
                        .expect("instantiate");
                    Common::set_real(&mut inst, &[xd0], &[v]).expect("xd0");
                    start(&mut inst, 5.0);
                    let mut core = ModelUnit::new(kind);
                    core.set_real(xd0, v, false).expect("core xd0");
                    core.initialize(0.0).expect("core");
                    compare_run(&mut inst, &mut core, 0.001, 700);
                }
            });
        }
    });
}

#[test]
fn fmu_state_rollback_and_serialization_are_bit_exact() {
    for kind in [
        UnitKind::Model(ModelKind::Lipm),
        UnitKind::Model(ModelKind::Elippfm),
        UnitKind::WalkingEngine,
    ] {
        let imp = import(kind);
        let o = outputs(kind);
        let mut inst = imp
            .instantiate_cs("rollback", false, false)
            .expect("instantiate");
        if kind == UnitKind::WalkingEngine {
            walking_fmu(&mut inst);
        }
        start(&mut inst, 5.0);
        let mut t = 0.0;
        for n in 1..=200 {
            inst.do_step(t, 0.001, true).expect("step");
            t = n as f64 * 0.001;
        }
        let t_saved = t;
        let saved = inst.get_fmu_state().expect("get state");
        let run = |inst: &mut InstanceCS| {
            let mut trace = Vec::new();
            let mut t = t_saved;
            for n in 1..=300 {
                inst.do_step(t, 0.001, true).expect("step");
                t = t_saved + n as f64 * 0.001;
                trace.push(sample_fmu(inst, &o));
            }
            trace
        };
        let first = run(&mut inst);
        inst.set_fmu_state(&saved).ok().expect("set state");
        let second = run(&mut inst);
        assert_eq!(first, second, "{kind}: rollback by fmi2SetFMUstate");
        let bytes = inst.serialize_fmu_state(&saved).expect("serialize");
        let restored = inst.deserialize_fmu_state(&bytes).expect("deserialize");
        assert_eq!(
            inst.serialize_fmu_state(&restored)
                .expect("serialize again"),
            bytes
        );
        inst.set_fmu_state(&restored)
            .ok()
            .expect("set deserialized state");
        assert_eq!(
            run(&mut inst),
            first,
            "{kind}: rollback through the serialized bytes"
        );
        // The bytes carry the whole run: a second instance continues exactly the same way.
        let mut other = imp
            .instantiate_cs("other", false, false)
            .expect("instantiate other");
        if kind == UnitKind::WalkingEngine {
            // The rollback window covers walking, not standing still.
            let mut s = [0];
            Common::get_integer(&mut inst, &[engine_vr("state.code")], &mut s).expect("state");
            assert_ne!(s[0], 0, "the engine walks in the rollback window");
        }
        let there = other
            .deserialize_fmu_state(&bytes)
            .expect("deserialize in another instance");
        other.set_fmu_state(&there).ok().expect("set in other");
        assert_eq!(
            run(&mut other),
            first,
            "{kind}: the serialized state moved to another instance"
        );
    }
}

#[test]
fn reset_restores_the_post_instantiate_state() {
    let kind = ModelKind::Lippfm;
    let imp = import(kind);
    let o = outputs(kind);
    let mut inst = imp
        .instantiate_cs("reset", false, false)
        .expect("instantiate");
    let fresh = inst.get_fmu_state().expect("state after instantiate");
    let fresh_bytes = inst.serialize_fmu_state(&fresh).expect("serialize");
    let xd0 = real_vr(kind, "init.xd0");
    Common::set_real(&mut inst, &[xd0], &[0.05]).expect("xd0");
    Common::set_boolean(&mut inst, &[0], &[1]).expect("stop_on_fall");
    start(&mut inst, 3.0);
    for n in 0..100 {
        inst.do_step(n as f64 * 0.01, 0.01, true).expect("step");
    }
    Common::reset(&mut inst).expect("reset");
    let after = inst.get_fmu_state().expect("state after reset");
    assert_eq!(
        inst.serialize_fmu_state(&after).expect("serialize"),
        fresh_bytes
    );
    // And a run after the reset is a fresh run.
    start(&mut inst, 3.0);
    let mut core = ModelUnit::new(kind);
    core.initialize(0.0).expect("core");
    assert_eq!(sample_fmu(&mut inst, &o), sample_core(&core, &o));
}

#[test]
fn a_fall_with_stop_on_fall_ends_with_discard_and_terminated() {
    let kind = ModelKind::Lipm;
    let imp = import(kind);
    let mut inst = imp
        .instantiate_cs("fall", false, false)
        .expect("instantiate");
    let push = real_vr(kind, "input.push");
    Common::set_boolean(&mut inst, &[0], &[1]).expect("stop_on_fall");
    Common::set_real(&mut inst, &[real_vr(kind, "init.xd0")], &[0.0]).expect("xd0");
    start(&mut inst, 5.0);
    Common::set_real(&mut inst, &[push], &[30.0]).expect("push");
    let mut t = 0.0;
    let mut discarded = false;
    for _ in 0..100 {
        match inst.do_step(t, 0.05, true) {
            Ok(_) => t += 0.05,
            Err(Fmi2Error::Discard) => {
                discarded = true;
                break;
            }
            Err(e) => panic!("doStep: {e}"),
        }
    }
    assert!(discarded, "a steady 30 N push topples the LIPM");
    assert!(inst.terminated().expect("terminated status"));
    let last = inst.last_successful_time().expect("last successful time");
    assert!(
        last > t && last <= t + 0.05 + 1e-12,
        "the fall time {last} lies in the failed step from {t}"
    );
    let mut fallen = [0];
    Common::get_boolean(&mut inst, &[2], &mut fallen).expect("fallen flag");
    assert_eq!(fallen, [1]);
    // The failed step leaves the instance in StepFailed: another step is an illegal call.
    assert!(matches!(
        inst.do_step(last, 0.05, true),
        Err(Fmi2Error::Error)
    ));
    assert!(Common::reset(&mut inst).is_ok());
}

#[test]
fn walking_engine_outputs_match_the_library_bit_for_bit() {
    let imp = import(UnitKind::WalkingEngine);
    for h in [0.001, 0.0025] {
        let mut inst = imp
            .instantiate_cs("engine", false, false)
            .expect("instantiate");
        walking_fmu(&mut inst);
        start(&mut inst, 10.0);
        let mut core = walking_core();
        core.initialize(0.0).expect("core initialise");
        compare_run(&mut inst, &mut core, h, (2.5 / h) as usize);
        let mut steps = [0];
        Common::get_integer(&mut inst, &[engine_vr("steps.done")], &mut steps).expect("steps");
        assert!(steps[0] >= 3, "walked {} steps in 2.5 s", steps[0]);
        let mut name = [std::ffi::CString::default()];
        Common::get_string(&mut inst, &[engine_vr("state")], &mut name).expect("state");
        let state = name[0].to_str().expect("utf-8").to_string();
        assert_eq!(
            state,
            core.get_string(engine_vr("state")).expect("core state")
        );
    }
}

#[test]
fn walking_engine_external_plant_feeds_through_at_the_same_instant() {
    let imp = import(UnitKind::WalkingEngine);
    let mut inst = imp
        .instantiate_cs("external", false, false)
        .expect("instantiate");
    let plant = [std::ffi::CString::new("external").expect("cstring")];
    Common::set_string(&mut inst, &[engine_vr("engine.plant")], &plant).expect("plant mode");
    walking_fmu(&mut inst);
    start(&mut inst, 5.0);
    let mut core = walking_core();
    core.set_string(engine_vr("engine.plant"), "external", false)
        .expect("core plant mode");
    core.initialize(0.0).expect("core");
    // Into the Initialize phase, where the controller shifts the COM with the CoP.
    for n in 0..100 {
        inst.do_step(n as f64 * 0.001, 0.001, true).expect("step");
        core.do_step(0.001).expect("core step");
    }
    let cop = engine_vr("cmd.cop.x");
    let (x, xd) = (engine_vr("plant.x"), engine_vr("plant.xd"));
    let mut before = [0.0];
    Common::get_real(&mut inst, &[cop], &mut before).expect("cop");
    // The plant leans forward: the CoP command answers at once, as the library's does.
    Common::set_real(&mut inst, &[x, xd], &[0.01, 0.05]).expect("plant state");
    core.set_real(x, 0.01, true).expect("core x");
    core.set_real(xd, 0.05, true).expect("core xd");
    core.refresh().expect("core refresh");
    let mut after = [0.0];
    Common::get_real(&mut inst, &[cop], &mut after).expect("cop");
    assert_ne!(after[0], before[0], "cmd.cop.x depends on plant.* directly");
    assert_eq!(
        after[0].to_bits(),
        core.get_real(cop).expect("core cop").to_bits()
    );
}

#[test]
fn walking_engine_fall_with_stop_on_fall_ends_with_discard_and_terminated() {
    let imp = import(UnitKind::WalkingEngine);
    let mut inst = imp
        .instantiate_cs("fall", false, false)
        .expect("instantiate");
    let none = [std::ffi::CString::new("none").expect("cstring")];
    Common::set_string(&mut inst, &[engine_vr("engine.recovery")], &none).expect("recovery");
    Common::set_boolean(&mut inst, &[engine_vr("stop_on_fall")], &[1]).expect("stop_on_fall");
    start(&mut inst, 5.0);
    Common::set_real(&mut inst, &[engine_vr("push.fx")], &[60.0]).expect("push");
    let mut t = 0.0;
    let mut discarded = false;
    for _ in 0..100 {
        match inst.do_step(t, 0.05, true) {
            Ok(_) => t += 0.05,
            Err(Fmi2Error::Discard) => {
                discarded = true;
                break;
            }
            Err(e) => panic!("doStep: {e}"),
        }
    }
    assert!(
        discarded,
        "a steady 60 N push topples a robot without recovery"
    );
    assert!(inst.terminated().expect("terminated status"));
    let last = inst.last_successful_time().expect("last successful time");
    assert!(
        last > t && last <= t + 0.05 + 1e-12,
        "the fall time {last} lies in the failed step from {t}"
    );
    let mut fallen = [0];
    Common::get_boolean(&mut inst, &[engine_vr("fallen")], &mut fallen).expect("fallen");
    assert_eq!(fallen, [1]);
    assert!(matches!(
        inst.do_step(last, 0.05, true),
        Err(Fmi2Error::Error)
    ));
    assert!(Common::reset(&mut inst).is_ok());
}
