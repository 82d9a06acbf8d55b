//! `fmi2DoStep`, `fmi2GetReal` and overwriting an FMU state allocate nothing: a counting global
//! allocator watches this thread while the exported functions run (called in-process through
//! the rlib, exactly the code the shared library exports).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::{c_void, CString};

use ipm::unit::{Causality, UnitKind, VarType, Variable};
use ipm_fmu::exports::*;
use ipm_fmu::types::*;

struct Counting;

thread_local! {
    static WATCH: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; the bookkeeping touches only const-initialised
// thread-locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if WATCH.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn allocations_in(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    WATCH.with(|w| w.set(true));
    f();
    WATCH.with(|w| w.set(false));
    COUNT.with(Cell::get)
}

fn real_outputs<B>(vars: &[Variable<B>]) -> Vec<u32> {
    vars.iter()
        .filter(|v| v.causality == Causality::Output && v.var_type() == VarType::Real)
        .map(|v| v.vr)
        .collect()
}

#[test]
fn stepping_reading_and_state_overwrite_do_not_allocate() {
    // The probe itself sees allocations.
    assert!(allocations_in(|| drop(std::hint::black_box(vec![1u8; 8]))) >= 1);
    for kind in UnitKind::ALL {
        let guid = CString::new(ipm_fmu::package::guid(kind)).expect("guid");
        let callbacks = Fmi2CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        };
        // SAFETY: valid NUL-terminated strings and a valid callback struct, as FMI requires;
        // every later call passes the instance returned here and arrays of the stated lengths.
        unsafe {
            let c = fmi2Instantiate(
                c"alloc".as_ptr(),
                FMI2_CO_SIMULATION,
                guid.as_ptr(),
                std::ptr::null(),
                &callbacks,
                0,
                0,
            );
            assert!(!c.is_null(), "{kind}");
            if kind == UnitKind::WalkingEngine {
                // Walking, not standing: planner, preview, swing and IK all run.
                let vars = ipm::engine::unit::engine_variables();
                let vr = |name: &str| vars.iter().find(|v| v.name == name).map(|v| v.vr);
                let (vx, go) = (
                    vr("command.vx").unwrap_or(0),
                    vr("command.start").unwrap_or(0),
                );
                assert_eq!(fmi2SetReal(c, &vx, 1, &0.1), FMI2_OK);
                assert_eq!(fmi2SetBoolean(c, &go, 1, &1), FMI2_OK);
            }
            assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 10.0), FMI2_OK);
            assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
            assert_eq!(fmi2ExitInitializationMode(c), FMI2_OK);
            let vrs: Vec<u32> = match kind {
                UnitKind::Model(k) => real_outputs(&ipm::unit::model_variables(k)),
                UnitKind::WalkingEngine => real_outputs(&ipm::engine::unit::engine_variables()),
            };
            let mut out = vec![0.0; vrs.len()];
            let mut state: *mut c_void = std::ptr::null_mut();
            assert_eq!(fmi2GetFMUstate(c, &mut state), FMI2_OK);
            let mut t = 0.0;
            let n = allocations_in(|| {
                for k in 0..2000 {
                    // Whole steps and partial ones (2.5 internal steps).
                    let h = if k % 2 == 0 { 0.001 } else { 0.0025 };
                    assert_eq!(fmi2DoStep(c, t, h, 1), FMI2_OK);
                    t += h;
                    assert_eq!(
                        fmi2GetReal(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()),
                        FMI2_OK
                    );
                    if k % 100 == 0 {
                        assert_eq!(fmi2GetFMUstate(c, &mut state), FMI2_OK);
                    }
                }
            });
            assert_eq!(n, 0, "{kind}: allocations while stepping");
            assert!(out.iter().all(|v| v.is_finite()), "{kind}");
            assert_eq!(fmi2FreeFMUstate(c, &mut state), FMI2_OK);
            fmi2FreeInstance(c);
        }
    }
}
