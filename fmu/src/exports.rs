//! The 34 functions of the FMI 2.0 common and Co-Simulation API, exported under their exact C
//! names. Each one only converts C arguments (NULL checks, lengths, `fmi2Boolean` to `bool`)
//! and hands over to the instance through `with_instance`, which checks the state machine and
//! catches panics. Functions the FMUs do not support still exist and return `fmi2Error` with a
//! message, so every importer can bind the full set.

#![allow(non_snake_case)] // the standard's names

use std::ffi::c_char;

use crate::boundary::{c_bytes, c_str, guarded, instance_ptr, slice, slice_mut, with_instance};
use crate::instance::{Failure, Instance, InstantiateArgs, Status};
use crate::logger::{c_text, send, Category, Level};
use crate::machine::Call;
use crate::types::*;

/// `fmi2GetTypesPlatform`: `"default"`; callable before any instance exists.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`: `"2.0"`; callable before any instance exists.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: a new Co-Simulation instance of the model whose GUID is `fmuGUID`, or
/// NULL (after logging why, when there is a logger).
///
/// # Safety
/// FMI contract: the strings are NULL or NUL-terminated, `functions` is NULL or points to a
/// valid `fmi2CallbackFunctions`.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: Fmi2String,
    fmuType: Fmi2Type,
    fmuGUID: Fmi2String,
    fmuResourceLocation: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    loggingOn: Fmi2Boolean,
) -> Fmi2Component {
    guarded(std::ptr::null_mut(), || {
        if functions.is_null() || !functions.is_aligned() {
            return std::ptr::null_mut();
        }
        // SAFETY: non-NULL and aligned; points to the importer's callback struct (contract). It
        // is copied, so the importer may free it after this call.
        let callbacks = unsafe { *functions };
        let env = callbacks.component_environment;
        let refuse = |name: &str, message: &str| {
            send(
                callbacks.logger,
                env,
                &c_text(name),
                FMI2_ERROR,
                Category::Error,
                message,
            );
            std::ptr::null_mut()
        };
        // SAFETY: NUL-terminated or NULL by contract (for all three strings).
        let name = match unsafe { c_str(instanceName, "instanceName") } {
            Ok(Some(n)) if !n.is_empty() => n,
            Ok(_) => {
                return refuse(
                    "(unnamed)",
                    "fmi2Instantiate: instanceName is NULL or empty",
                )
            }
            Err(Failure(m)) => return refuse("(unnamed)", &format!("fmi2Instantiate: {m}")),
        };
        // SAFETY: as above.
        let guid = match unsafe { c_str(fmuGUID, "fmuGUID") } {
            Ok(Some(g)) if !g.is_empty() => g,
            Ok(_) => return refuse(name, "fmi2Instantiate: fmuGUID is NULL or empty"),
            Err(Failure(m)) => return refuse(name, &format!("fmi2Instantiate: {m}")),
        };
        // SAFETY: as above. An unreadable location only means "no resources".
        let resources = unsafe { c_str(fmuResourceLocation, "fmuResourceLocation") }
            .ok()
            .flatten();
        let args = InstantiateArgs {
            name,
            fmu_type: fmuType,
            guid,
            resources,
            logger: callbacks.logger,
            environment: env,
            logging_on: loggingOn != 0,
        };
        match Instance::new(&args) {
            Ok(instance) => Box::into_raw(instance).cast(),
            Err(message) => refuse(name, &message),
        }
    })
}

/// `fmi2FreeInstance`: frees the instance and its FMU states, from any state; NULL is a no-op.
///
/// # Safety
/// `c` is NULL or an instance from `fmi2Instantiate` not freed before.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    guarded((), || {
        // SAFETY: contract of this function.
        if let Some(ptr) = unsafe { instance_ptr(c) } {
            // SAFETY: a live instance made by `Box::into_raw` in fmi2Instantiate; ownership
            // returns to Rust here exactly once (the tag is cleared before the drop).
            let mut instance = unsafe { Box::from_raw(ptr) };
            if instance.wants(Level::Trace) {
                instance.log(Level::Trace, "fmi2FreeInstance");
            }
            // Without fmi2Terminate the stream is still open: close it (bounded) and report
            // while the logger is still valid.
            instance.stop_telemetry("fmi2FreeInstance");
            instance.retire();
            drop(instance);
        }
    })
}

/// `fmi2SetDebugLogging`: `nCategories == 0` switches every category.
///
/// # Safety
/// `categories` points to `nCategories` C strings (if `nCategories > 0`).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    loggingOn: Fmi2Boolean,
    nCategories: usize,
    categories: *const Fmi2String,
) -> Fmi2Status {
    // SAFETY: `c` per contract; the closure reads only the arrays of this call.
    unsafe {
        with_instance(c, Call::SetDebugLogging, |i| {
            let list = slice(categories, nCategories, "categories")?;
            let mut names = Vec::with_capacity(list.len());
            for (k, p) in list.iter().enumerate() {
                let name = c_bytes(*p, "category")?
                    .ok_or_else(|| Failure(format!("category {k} is NULL")))?;
                names.push(name);
            }
            i.set_debug_logging(loggingOn != 0, &names)
        })
    }
}

/// `fmi2SetupExperiment`: start and stop time (`stopTimeDefined == 0` means no stop time).
///
/// # Safety
/// `c` is an instance from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    toleranceDefined: Fmi2Boolean,
    tolerance: Fmi2Real,
    startTime: Fmi2Real,
    stopTimeDefined: Fmi2Boolean,
    stopTime: Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe {
        with_instance(c, Call::SetupExperiment, |i| {
            i.setup_experiment(
                (toleranceDefined != 0).then_some(tolerance),
                startTime,
                (stopTimeDefined != 0).then_some(stopTime),
            )
        })
    }
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// `c` is an instance from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe {
        with_instance(
            c,
            Call::EnterInitializationMode,
            Instance::enter_initialization_mode,
        )
    }
}

/// `fmi2ExitInitializationMode`: builds the simulator from the values set.
///
/// # Safety
/// `c` is an instance from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe {
        with_instance(
            c,
            Call::ExitInitializationMode,
            Instance::exit_initialization_mode,
        )
    }
}

/// `fmi2Terminate`.
///
/// # Safety
/// `c` is an instance from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe { with_instance(c, Call::Terminate, Instance::terminate) }
}

/// `fmi2Reset`: back to the post-instantiation state (also from the error state).
///
/// # Safety
/// `c` is an instance from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe { with_instance(c, Call::Reset, Instance::reset) }
}

/// `fmi2GetReal`.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (if `nvr > 0`).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` per contract; the arrays are the ones of this call.
    unsafe {
        with_instance(c, Call::GetReal, |i| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            i.get_real(vrs, out)
        })
    }
}

/// `fmi2GetInteger` (the walking engine's codes and counters; the models have none).
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (if `nvr > 0`).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Integer,
) -> Fmi2Status {
    // SAFETY: `c` per contract; the arrays are the ones of this call.
    unsafe {
        with_instance(c, Call::GetInteger, |i| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            i.get_integer(vrs, out)
        })
    }
}

/// `fmi2GetBoolean`.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (if `nvr > 0`).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: `c` per contract; the arrays are the ones of this call.
    unsafe {
        with_instance(c, Call::GetBoolean, |i| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            i.get_boolean(vrs, out)
        })
    }
}

/// `fmi2GetString`: the strings belong to the instance and stay valid until its next call.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (if `nvr > 0`).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2String,
) -> Fmi2Status {
    // SAFETY: `c` per contract; the arrays are the ones of this call.
    unsafe {
        with_instance(c, Call::GetString, |i| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            i.get_string(vrs, out)
        })
    }
}

/// `fmi2SetReal`.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (if `nvr > 0`).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` per contract; the arrays are the ones of this call.
    unsafe {
        with_instance(c, Call::SetReal, |i| {
            let vrs = slice(vr, nvr, "vr")?;
            let values = slice(value, nvr, "value")?;
            i.set_real(vrs, values)
        })
    }
}

/// `fmi2SetInteger` (the walking engine's `estimator.seed`; the models have none).
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (if `nvr > 0`).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Integer,
) -> Fmi2Status {
    // SAFETY: `c` per contract; the arrays are the ones of this call.
    unsafe {
        with_instance(c, Call::SetInteger, |i| {
            let vrs = slice(vr, nvr, "vr")?;
            let values = slice(value, nvr, "value")?;
            i.set_integer(vrs, values)
        })
    }
}

/// `fmi2SetBoolean`: any non-zero value is true.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (if `nvr > 0`).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: `c` per contract; the arrays are the ones of this call.
    unsafe {
        with_instance(c, Call::SetBoolean, |i| {
            let vrs = slice(vr, nvr, "vr")?;
            let values = slice(value, nvr, "value")?;
            i.set_boolean(vrs, values)
        })
    }
}

/// `fmi2SetString`: the texts are copied.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (if `nvr > 0`), each string NUL-terminated.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2String,
) -> Fmi2Status {
    // SAFETY: `c` per contract; the arrays and strings are the ones of this call.
    unsafe {
        with_instance(c, Call::SetString, |i| {
            let vrs = slice(vr, nvr, "vr")?;
            let ptrs = slice(value, nvr, "value")?;
            let mut texts = Vec::with_capacity(ptrs.len());
            for (k, p) in ptrs.iter().enumerate() {
                let what = format!("value[{k}]");
                texts.push(c_str(*p, &what)?.ok_or_else(|| Failure(format!("{what} is NULL")))?);
            }
            i.set_string(vrs, &texts)
        })
    }
}

/// `fmi2GetFMUstate`: `*FMUstate == NULL` makes a new state, otherwise overwrites that one.
///
/// # Safety
/// `FMUstate` points to a writable `fmi2FMUstate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: Fmi2Component,
    FMUstate: *mut Fmi2FmuState,
) -> Fmi2Status {
    // SAFETY: `c` per contract; `FMUstate` is this call's out-pointer.
    unsafe {
        with_instance(c, Call::GetFmuState, |i| {
            let slot = slice_mut(FMUstate, 1, "FMUstate")?;
            slot[0] = i.get_fmu_state(slot[0] as usize)? as Fmi2FmuState;
            Ok(Status::Ok)
        })
    }
}

/// `fmi2SetFMUstate`: restores a state made by this instance.
///
/// # Safety
/// `c` is an instance from `fmi2Instantiate`; `FMUstate` is only compared, never read.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, FMUstate: Fmi2FmuState) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe { with_instance(c, Call::SetFmuState, |i| i.set_fmu_state(FMUstate as usize)) }
}

/// `fmi2FreeFMUstate`: frees `*FMUstate` and sets it to NULL (`*FMUstate == NULL` is a no-op).
///
/// # Safety
/// `FMUstate` points to a writable `fmi2FMUstate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: Fmi2Component,
    FMUstate: *mut Fmi2FmuState,
) -> Fmi2Status {
    // SAFETY: `c` per contract; `FMUstate` is this call's in/out pointer.
    unsafe {
        with_instance(c, Call::FreeFmuState, |i| {
            let slot = slice_mut(FMUstate, 1, "FMUstate")?;
            i.free_fmu_state(slot[0] as usize)?;
            slot[0] = std::ptr::null_mut();
            Ok(Status::Ok)
        })
    }
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// `size` points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    FMUstate: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    // SAFETY: `c` per contract; `size` is this call's out-pointer.
    unsafe {
        with_instance(c, Call::SerializedFmuStateSize, |i| {
            let out = slice_mut(size, 1, "size")?;
            out[0] = i.serialize(FMUstate as usize)?.len();
            Ok(Status::Ok)
        })
    }
}

/// `fmi2SerializeFMUstate`: writes the state's bytes (`size` must be at least
/// `fmi2SerializedFMUstateSize`).
///
/// # Safety
/// `serializedState` points to `size` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    FMUstate: Fmi2FmuState,
    serializedState: *mut Fmi2Byte,
    size: usize,
) -> Fmi2Status {
    // SAFETY: `c` per contract; the buffer is this call's.
    unsafe {
        with_instance(c, Call::SerializeFmuState, |i| {
            let bytes = i.serialize(FMUstate as usize)?;
            if size < bytes.len() {
                return Err(Failure(format!(
                    "size {size} is too small for the {} bytes of this state",
                    bytes.len()
                )));
            }
            let out = slice_mut(serializedState.cast::<u8>(), bytes.len(), "serializedState")?;
            out.copy_from_slice(&bytes);
            Ok(Status::Ok)
        })
    }
}

/// `fmi2DeSerializeFMUstate`: validates the bytes and stores them in `*FMUstate` (a new state
/// when it is NULL).
///
/// # Safety
/// `serializedState` points to `size` bytes, `FMUstate` to a writable `fmi2FMUstate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    serializedState: *const Fmi2Byte,
    size: usize,
    FMUstate: *mut Fmi2FmuState,
) -> Fmi2Status {
    // SAFETY: `c` per contract; the buffers are this call's.
    unsafe {
        with_instance(c, Call::DeSerializeFmuState, |i| {
            let bytes = slice(serializedState.cast::<u8>(), size, "serializedState")?;
            let slot = slice_mut(FMUstate, 1, "FMUstate")?;
            slot[0] = i.deserialize(bytes, slot[0] as usize)? as Fmi2FmuState;
            Ok(Status::Ok)
        })
    }
}

/// `fmi2GetDirectionalDerivative`: not provided (`providesDirectionalDerivative="false"`).
///
/// # Safety
/// `c` is an instance from `fmi2Instantiate`; no array is read.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    _vUnknown_ref: *const Fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const Fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const Fmi2Real,
    _dvUnknown: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe {
        with_instance(c, Call::GetDirectionalDerivative, |_| {
            Err(Failure("directional derivatives are not provided (providesDirectionalDerivative=\"false\")".into()))
        })
    }
}

/// `fmi2SetRealInputDerivatives`: not supported (`canInterpolateInputs="false"`).
///
/// # Safety
/// `c` is an instance from `fmi2Instantiate`; no array is read.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const Fmi2Integer,
    _value: *const Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe {
        with_instance(c, Call::SetRealInputDerivatives, |_| {
            Err(Failure(
                "input derivatives are not supported (canInterpolateInputs=\"false\")".into(),
            ))
        })
    }
}

/// `fmi2GetRealOutputDerivatives`: not supported (`maxOutputDerivativeOrder="0"`).
///
/// # Safety
/// `c` is an instance from `fmi2Instantiate`; no array is read.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const Fmi2Integer,
    _value: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe {
        with_instance(c, Call::GetRealOutputDerivatives, |_| {
            Err(Failure(
                "output derivatives are not supported (maxOutputDerivativeOrder=\"0\")".into(),
            ))
        })
    }
}

/// `fmi2DoStep`: one communication step of `communicationStepSize` from
/// `currentCommunicationPoint`; `fmi2Discard` when the robot falls with `stop_on_fall`.
///
/// # Safety
/// `c` is an instance from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    currentCommunicationPoint: Fmi2Real,
    communicationStepSize: Fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe {
        with_instance(c, Call::DoStep, |i| {
            i.do_step(currentCommunicationPoint, communicationStepSize)
        })
    }
}

/// `fmi2CancelStep`: steps are synchronous, so there is never one to cancel.
///
/// # Safety
/// `c` is an instance from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe {
        with_instance(c, Call::CancelStep, |_| {
            Err(Failure("no asynchronous step is in progress".into()))
        })
    }
}

/// The message and status for a status kind that does not apply to a getter.
fn not_applicable(i: &Instance, call: Call, kind: Fmi2StatusKind) -> Result<Status, Failure> {
    let name = match kind {
        FMI2_DO_STEP_STATUS => "fmi2DoStepStatus",
        FMI2_PENDING_STATUS => "fmi2PendingStatus",
        FMI2_LAST_SUCCESSFUL_TIME => "fmi2LastSuccessfulTime",
        FMI2_TERMINATED => "fmi2Terminated",
        other => return Err(Failure(format!("{other} is not an fmi2StatusKind"))),
    };
    i.log(
        Level::Discard,
        &format!(
            "{}: status kind {name} does not apply (no asynchronous steps)",
            call.name()
        ),
    );
    Ok(Status::Discard)
}

/// `fmi2GetStatus`: no kind applies (steps are never pending), so `fmi2Discard`.
///
/// # Safety
/// `value` points to a writable `fmi2Status`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: Fmi2Component,
    s: Fmi2StatusKind,
    value: *mut Fmi2Status,
) -> Fmi2Status {
    // SAFETY: `c` per contract; `value` is this call's out-pointer.
    unsafe {
        with_instance(c, Call::GetStatus, |i| {
            slice_mut(value, 1, "value")?;
            not_applicable(i, Call::GetStatus, s)
        })
    }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` (the end of the last step, or the fall).
///
/// # Safety
/// `value` points to a writable `fmi2Real`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: Fmi2Component,
    s: Fmi2StatusKind,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` per contract; `value` is this call's out-pointer.
    unsafe {
        with_instance(c, Call::GetRealStatus, |i| {
            let out = slice_mut(value, 1, "value")?;
            if s == FMI2_LAST_SUCCESSFUL_TIME {
                out[0] = i.last_successful_time();
                return Ok(Status::Ok);
            }
            not_applicable(i, Call::GetRealStatus, s)
        })
    }
}

/// `fmi2GetIntegerStatus`: no kind applies.
///
/// # Safety
/// `value` points to a writable `fmi2Integer`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Fmi2Component,
    s: Fmi2StatusKind,
    value: *mut Fmi2Integer,
) -> Fmi2Status {
    // SAFETY: `c` per contract; `value` is this call's out-pointer.
    unsafe {
        with_instance(c, Call::GetIntegerStatus, |i| {
            slice_mut(value, 1, "value")?;
            not_applicable(i, Call::GetIntegerStatus, s)
        })
    }
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` (the robot fell with `stop_on_fall`).
///
/// # Safety
/// `value` points to a writable `fmi2Boolean`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Fmi2Component,
    s: Fmi2StatusKind,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: `c` per contract; `value` is this call's out-pointer.
    unsafe {
        with_instance(c, Call::GetBooleanStatus, |i| {
            let out = slice_mut(value, 1, "value")?;
            if s == FMI2_TERMINATED {
                out[0] = if i.terminated() {
                    FMI2_TRUE
                } else {
                    FMI2_FALSE
                };
                return Ok(Status::Ok);
            }
            not_applicable(i, Call::GetBooleanStatus, s)
        })
    }
}

/// `fmi2GetStringStatus`: no kind applies (`fmi2PendingStatus` needs asynchronous steps).
///
/// # Safety
/// `value` points to a writable `fmi2String`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Fmi2Component,
    s: Fmi2StatusKind,
    value: *mut Fmi2String,
) -> Fmi2Status {
    // SAFETY: `c` per contract; `value` is this call's out-pointer.
    unsafe {
        with_instance(c, Call::GetStringStatus, |i| {
            slice_mut(value, 1, "value")?;
            not_applicable(i, Call::GetStringStatus, s)
        })
    }
}
