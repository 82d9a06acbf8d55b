//! The packaged FMUs, loaded with the `fmi` crate (the import side): every output of a
//! stepped FMU equals the core library's bit for bit, instances are independent (two in one
//! process, many on eight threads), FMU states roll back exactly, and `fmi2Reset` returns to the
//! post-instantiate state.
//!
//! The FMUs come from `IPM_FMU_DIR` when set, else they are built and packaged once per run
//! (`ipm::fmu_package::build_and_package`, which runs `cargo build --release -p ipm-fmu`).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::fmi2::Fmi2Error;
use fmi::traits::FmiStatus;
use ipm::model::ModelKind;
use ipm::unit::{model_variables, Binding, Causality, InputField, ModelUnit, Start, Variable};

fn fmu_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        if let Some(dir) = std::env::var_os("IPM_FMU_DIR") {
            return PathBuf::from(dir);
        }
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fmu_import");
        ipm::fmu_package::build_and_package(&dir).expect("build and package the FMUs");
        dir
    })
}

fn import(kind: ModelKind) -> Fmi2Import {
    let path = fmu_dir().join(format!("{}.fmu", kind.display_name()));
    fmi::import::from_path(&path).unwrap_or_else(|e| panic!("import {}: {e}", path.display()))
}

/// The value references the tests read: every Real output, then every Boolean output.
struct Outputs {
    reals: Vec<u32>,
    booleans: Vec<u32>,
}

fn outputs(kind: ModelKind) -> Outputs {
    let vars = model_variables(kind);
    let pick = |real: bool| {
        vars.iter()
            .filter(|v| {
                v.causality == Causality::Output && matches!(v.start, Start::Real(_)) == real
            })
            .map(|v| v.vr)
            .collect()
    };
    Outputs {
        reals: pick(true),
        booleans: pick(false),
    }
}

fn real_vr(kind: ModelKind, binding: Binding) -> u32 {
    let vars: Vec<Variable> = model_variables(kind);
    vars.iter()
        .find(|v| v.binding == binding && matches!(v.start, Start::Real(_)))
        .map(|v| v.vr)
        .expect("variable in table")
}

/// One sample: the bits of every Real output and the Boolean outputs.
type Sample = (Vec<u64>, Vec<bool>);

fn sample_fmu(inst: &mut InstanceCS, o: &Outputs) -> Sample {
    let mut r = vec![0.0; o.reals.len()];
    Common::get_real(inst, &o.reals, &mut r).expect("get_real");
    let mut b = vec![0; o.booleans.len()];
    Common::get_boolean(inst, &o.booleans, &mut b).expect("get_boolean");
    (
        r.iter().map(|x| x.to_bits()).collect(),
        b.iter().map(|x| *x != 0).collect(),
    )
}

fn sample_core(unit: &ModelUnit, o: &Outputs) -> Sample {
    let r = o
        .reals
        .iter()
        .map(|vr| unit.get_real(*vr).expect("core get_real").to_bits())
        .collect();
    let b = o
        .booleans
        .iter()
        .map(|vr| unit.get_boolean(*vr).expect("core get_boolean"))
        .collect();
    (r, b)
}

fn start(inst: &mut InstanceCS, stop: f64) {
    Common::setup_experiment(inst, None, 0.0, Some(stop)).expect("setup");
    Common::enter_initialization_mode(inst).expect("enter init");
    Common::exit_initialization_mode(inst).expect("exit init");
}

/// Steps an FMU and the core side by side with step `h` and compares every output each step.
fn compare_run(kind: ModelKind, inst: &mut InstanceCS, core: &mut ModelUnit, h: f64, steps: usize) {
    let o = outputs(kind);
    assert_eq!(
        sample_fmu(inst, &o),
        sample_core(core, &o),
        "{kind} at t = 0"
    );
    let mut t = 0.0;
    for n in 1..=steps {
        inst.do_step(t, h, true)
            .unwrap_or_else(|e| panic!("{kind}: doStep {n}: {e}"));
        core.sim.as_mut().expect("core initialised").advance(h);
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
            compare_run(kind, &mut inst, &mut core, h, steps);
            // The default experiment shows a recovery: the core says recovered by the end.
            let rec = core
                .sim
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
    let cop = real_vr(kind, Binding::In(InputField::Cop));
    let tau = real_vr(kind, Binding::In(InputField::TauW));
    let zmp = real_vr(kind, Binding::Out(ipm::unit::OutputField::Zmp));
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
        core.sim.as_mut().expect("sim").advance(0.001);
        t += 0.001;
    }
}

#[test]
fn two_instances_of_one_fmu_in_one_process_are_independent() {
    let kind = ModelKind::Lipm;
    let imp = import(kind);
    let xd0 = real_vr(kind, Binding::Xd0);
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
        core_a.sim.as_mut().expect("sim").advance(0.001);
        core_b.sim.as_mut().expect("sim").advance(0.001);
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
                let xd0 = real_vr(kind, Binding::Xd0);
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
                    compare_run(kind, &mut inst, &mut core, 0.001, 700);
                }
            });
        }
    });
}

#[test]
fn fmu_state_rollback_and_serialization_are_bit_exact() {
    for kind in [ModelKind::Lipm, ModelKind::Elippfm] {
        let imp = import(kind);
        let o = outputs(kind);
        let mut inst = imp
            .instantiate_cs("rollback", false, false)
            .expect("instantiate");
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
    let xd0 = real_vr(kind, Binding::Xd0);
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
    let push = real_vr(kind, Binding::In(InputField::Push));
    Common::set_boolean(&mut inst, &[0], &[1]).expect("stop_on_fall");
    Common::set_real(&mut inst, &[real_vr(kind, Binding::Xd0)], &[0.0]).expect("xd0");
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
