//! Cost of one communication step of h = 1 ms (one internal RK4 step) for each model, three ways:
//! - `core`: `ipm::run::Simulator::advance` called directly (no FMI at all);
//! - `fmi_inprocess`: the exported `fmi2DoStep` called through the rlib (the FMI boundary:
//!   pointer check, state machine, panic guard, time checks) without a dynamic call;
//! - `fmi_dlopen`: the packaged FMU loaded by the `fmi` crate (dlopen) and stepped through it,
//!   as a native Rust host does.
//!
//! The FMUs come from `IPM_FMU_DIR` or are built and packaged first. Run with
//! `cargo bench --workspace --bench dostep`; benches/fmpy_dostep.py measures the same through
//! fmpy.

use std::ffi::CString;
use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common};
use ipm::models::ModelKind;
use ipm::unit::ModelUnit;
use ipm_fmu::exports::*;
use ipm_fmu::types::*;

const H: f64 = 0.001;
/// Steps of one recovery window: every run restarts from the initial state after this many steps
/// (4 s: the default push is recovered and the robot rests). Endless stepping would let the
/// state decay into subnormal numbers, whose slow arithmetic says nothing about real runs.
const WINDOW: u64 = 4000;

/// The FMUs to load, and whether the bench packaged them (into a folder it then removes).
fn fmu_dir() -> (PathBuf, bool) {
    if let Some(dir) = std::env::var_os("IPM_FMU_DIR") {
        return (PathBuf::from(dir), false);
    }
    let dir = std::env::temp_dir().join(format!("ipm-fmu-bench-{}", std::process::id()));
    if let Err(e) = ipm_fmu::package::build_and_package(&dir) {
        panic!("building the FMUs for the bench: {e}");
    }
    (dir, true)
}

fn bench(c: &mut Criterion) {
    let (dir, packaged) = fmu_dir();
    for kind in ModelKind::ALL {
        let name = kind.display_name();
        let mut group = c.benchmark_group(format!("doStep_1ms/{name}"));

        let mut unit = ModelUnit::new(kind);
        if let Err(e) = unit.initialize(0.0) {
            panic!("{name}: {e}");
        }
        let start = *unit.sim().unwrap_or_else(|| panic!("{name}: no simulator"));
        let mut sim = start;
        let mut k = 0u64;
        group.bench_function("core", |b| {
            b.iter(|| {
                if k.is_multiple_of(WINDOW) {
                    sim = start;
                }
                k += 1;
                black_box(&mut sim).advance(black_box(H))
            })
        });

        let guid = CString::new(ipm_fmu::package::guid(kind)).unwrap_or_default();
        let callbacks = Fmi2CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        };
        let mut state: *mut std::ffi::c_void = std::ptr::null_mut();
        // SAFETY: valid strings and callbacks; the instance is used only below and freed once.
        let comp = unsafe {
            let comp = fmi2Instantiate(
                c"bench".as_ptr(),
                FMI2_CO_SIMULATION,
                guid.as_ptr(),
                std::ptr::null(),
                &callbacks,
                0,
                0,
            );
            assert!(!comp.is_null());
            fmi2SetupExperiment(comp, 0, 0.0, 0.0, 0, 0.0);
            fmi2EnterInitializationMode(comp);
            fmi2ExitInitializationMode(comp);
            fmi2GetFMUstate(comp, &mut state);
            comp
        };
        let mut k = 0u64;
        group.bench_function("fmi_inprocess", |b| {
            b.iter(|| {
                let n = k % WINDOW;
                k += 1;
                // SAFETY: `comp` is a live instance and `state` one of its FMU states.
                unsafe {
                    if n == 0 {
                        fmi2SetFMUstate(comp, state);
                    }
                    // t_n = n h, as masters compute it.
                    black_box(fmi2DoStep(comp, n as f64 * H, H, 1))
                }
            })
        });
        // SAFETY: each freed exactly once, after its last use.
        unsafe {
            fmi2FreeFMUstate(comp, &mut state);
            fmi2FreeInstance(comp);
        }

        let import: Fmi2Import = fmi::import::from_path(dir.join(format!("{name}.fmu")))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut inst = import
            .instantiate_cs("bench", false, false)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        Common::setup_experiment(&mut inst, None, 0.0, None).ok();
        Common::enter_initialization_mode(&mut inst).ok();
        Common::exit_initialization_mode(&mut inst).ok();
        let saved = inst
            .get_fmu_state()
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut k = 0u64;
        group.bench_function("fmi_dlopen", |b| {
            b.iter(|| {
                let n = k % WINDOW;
                k += 1;
                if n == 0 {
                    black_box(inst.set_fmu_state(&saved));
                }
                black_box(inst.do_step(n as f64 * H, H, true).is_ok())
            })
        });
        group.finish();
    }
    if packaged {
        // Seven .fmu files of a few MB each, which no later run reuses.
        let _ = std::fs::remove_dir_all(&dir);
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
