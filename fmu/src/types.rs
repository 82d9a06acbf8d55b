//! The FMI 2.0 C types, declared here rather than taken from a bindgen crate so the plain build
//! needs no libclang. Enums that arrive from C (`fmi2Type`, `fmi2StatusKind`) are plain integers
//! checked by value: a Rust enum holding an out-of-range discriminant would be undefined
//! behaviour. The test module checks every signature against the standard's headers (fmi-sys).

use std::ffi::{c_char, c_int, c_uint, c_void};

/// `fmi2Component`: the instance handle.
pub type Fmi2Component = *mut c_void;
/// `fmi2ComponentEnvironment`: the importer's opaque pointer passed back to the logger.
pub type Fmi2ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`: an opaque FMU state handle.
pub type Fmi2FmuState = *mut c_void;
/// `fmi2ValueReference`.
pub type Fmi2ValueReference = c_uint;
/// `fmi2Real`.
pub type Fmi2Real = f64;
/// `fmi2Integer`.
pub type Fmi2Integer = c_int;
/// `fmi2Boolean`: a C `int`, any non-zero value is true.
pub type Fmi2Boolean = c_int;
/// `fmi2String`: a NUL-terminated C string.
pub type Fmi2String = *const c_char;
/// `fmi2Byte`.
pub type Fmi2Byte = c_char;
/// `fmi2Status` (a C enum: `unsigned int` on our platforms).
pub type Fmi2Status = c_uint;
/// `fmi2Type`.
pub type Fmi2Type = c_uint;
/// `fmi2StatusKind`.
pub type Fmi2StatusKind = c_uint;

/// `fmi2OK`.
pub const FMI2_OK: Fmi2Status = 0;
/// `fmi2Warning`.
pub const FMI2_WARNING: Fmi2Status = 1;
/// `fmi2Discard`.
pub const FMI2_DISCARD: Fmi2Status = 2;
/// `fmi2Error`.
pub const FMI2_ERROR: Fmi2Status = 3;
/// `fmi2Fatal`.
pub const FMI2_FATAL: Fmi2Status = 4;

/// `fmi2ModelExchange`.
pub const FMI2_MODEL_EXCHANGE: Fmi2Type = 0;
/// `fmi2CoSimulation`.
pub const FMI2_CO_SIMULATION: Fmi2Type = 1;

/// `fmi2DoStepStatus`.
pub const FMI2_DO_STEP_STATUS: Fmi2StatusKind = 0;
/// `fmi2PendingStatus`.
pub const FMI2_PENDING_STATUS: Fmi2StatusKind = 1;
/// `fmi2LastSuccessfulTime`.
pub const FMI2_LAST_SUCCESSFUL_TIME: Fmi2StatusKind = 2;
/// `fmi2Terminated`.
pub const FMI2_TERMINATED: Fmi2StatusKind = 3;

/// `fmi2True`.
pub const FMI2_TRUE: Fmi2Boolean = 1;
/// `fmi2False`.
pub const FMI2_FALSE: Fmi2Boolean = 0;

/// `fmi2CallbackLogger`: printf-like, so it is always called with `"%s"` and the message.
pub type Fmi2CallbackLogger = Option<
    unsafe extern "C" fn(
        Fmi2ComponentEnvironment,
        Fmi2String,
        Fmi2Status,
        Fmi2String,
        Fmi2String,
        ...
    ),
>;
/// `fmi2CallbackAllocateMemory` (unused: `canNotUseMemoryManagementFunctions="true"`).
pub type Fmi2CallbackAllocateMemory = Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>;
/// `fmi2CallbackFreeMemory` (unused).
pub type Fmi2CallbackFreeMemory = Option<unsafe extern "C" fn(*mut c_void)>;
/// `fmi2StepFinished` (unused: no asynchronous steps).
pub type Fmi2StepFinished = Option<unsafe extern "C" fn(Fmi2ComponentEnvironment, Fmi2Status)>;

/// `fmi2CallbackFunctions`, field for field. NULL function pointers read as `None`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct Fmi2CallbackFunctions {
    /// Logger; may be NULL (then nothing is logged).
    pub logger: Fmi2CallbackLogger,
    /// Memory allocator.
    pub allocate_memory: Fmi2CallbackAllocateMemory,
    /// Memory release.
    pub free_memory: Fmi2CallbackFreeMemory,
    /// Asynchronous step notification.
    pub step_finished: Fmi2StepFinished,
    /// Passed back as the logger's first argument.
    pub component_environment: Fmi2ComponentEnvironment,
}

#[cfg(test)]
mod abi_matches_the_standard_headers {
    //! Compile-time proof that every export has exactly the standard's signature: each
    //! `const _: fmi2XTYPE = Some(fmi2X)` fails to build on any difference in a parameter or
    //! return type. fmi-sys generates these types from the official FMI 2.0 headers.
    use super::*;
    use crate::exports::*;
    use fmi_sys::fmi2 as h;

    const _: h::fmi2GetTypesPlatformTYPE = Some(fmi2GetTypesPlatform);
    const _: h::fmi2GetVersionTYPE = Some(fmi2GetVersion);
    const _: h::fmi2SetDebugLoggingTYPE = Some(fmi2SetDebugLogging);
    const _: h::fmi2FreeInstanceTYPE = Some(fmi2FreeInstance);
    const _: h::fmi2SetupExperimentTYPE = Some(fmi2SetupExperiment);
    const _: h::fmi2EnterInitializationModeTYPE = Some(fmi2EnterInitializationMode);
    const _: h::fmi2ExitInitializationModeTYPE = Some(fmi2ExitInitializationMode);
    const _: h::fmi2TerminateTYPE = Some(fmi2Terminate);
    const _: h::fmi2ResetTYPE = Some(fmi2Reset);
    const _: h::fmi2GetRealTYPE = Some(fmi2GetReal);
    const _: h::fmi2GetIntegerTYPE = Some(fmi2GetInteger);
    const _: h::fmi2GetBooleanTYPE = Some(fmi2GetBoolean);
    const _: h::fmi2GetStringTYPE = Some(fmi2GetString);
    const _: h::fmi2SetRealTYPE = Some(fmi2SetReal);
    const _: h::fmi2SetIntegerTYPE = Some(fmi2SetInteger);
    const _: h::fmi2SetBooleanTYPE = Some(fmi2SetBoolean);
    const _: h::fmi2SetStringTYPE = Some(fmi2SetString);
    const _: h::fmi2GetFMUstateTYPE = Some(fmi2GetFMUstate);
    const _: h::fmi2SetFMUstateTYPE = Some(fmi2SetFMUstate);
    const _: h::fmi2FreeFMUstateTYPE = Some(fmi2FreeFMUstate);
    const _: h::fmi2SerializedFMUstateSizeTYPE = Some(fmi2SerializedFMUstateSize);
    const _: h::fmi2SerializeFMUstateTYPE = Some(fmi2SerializeFMUstate);
    const _: h::fmi2DeSerializeFMUstateTYPE = Some(fmi2DeSerializeFMUstate);
    const _: h::fmi2GetDirectionalDerivativeTYPE = Some(fmi2GetDirectionalDerivative);
    const _: h::fmi2SetRealInputDerivativesTYPE = Some(fmi2SetRealInputDerivatives);
    const _: h::fmi2GetRealOutputDerivativesTYPE = Some(fmi2GetRealOutputDerivatives);
    const _: h::fmi2DoStepTYPE = Some(fmi2DoStep);
    const _: h::fmi2CancelStepTYPE = Some(fmi2CancelStep);
    const _: h::fmi2GetStatusTYPE = Some(fmi2GetStatus);
    const _: h::fmi2GetRealStatusTYPE = Some(fmi2GetRealStatus);
    const _: h::fmi2GetIntegerStatusTYPE = Some(fmi2GetIntegerStatus);
    const _: h::fmi2GetBooleanStatusTYPE = Some(fmi2GetBooleanStatus);
    const _: h::fmi2GetStringStatusTYPE = Some(fmi2GetStringStatus);

    /// `fmi2Instantiate` takes our own callback struct; the shim checks every other parameter
    /// type through the call, and the layout test below checks the struct.
    unsafe extern "C" fn instantiate_shim(
        name: h::fmi2String,
        fmu_type: h::fmi2Type,
        guid: h::fmi2String,
        resources: h::fmi2String,
        functions: *const h::fmi2CallbackFunctions,
        visible: h::fmi2Boolean,
        logging_on: h::fmi2Boolean,
    ) -> h::fmi2Component {
        // SAFETY: a pure forwarding shim (never called; only type-checked); the two callback
        // structs have the same layout, which `callback_struct_layout_is_identical` checks.
        unsafe {
            fmi2Instantiate(
                name,
                fmu_type,
                guid,
                resources,
                functions.cast(),
                visible,
                logging_on,
            )
        }
    }
    const _: h::fmi2InstantiateTYPE = Some(instantiate_shim);

    /// Field types are identical (the assignment would not compile otherwise).
    fn _same_field_types(c: Fmi2CallbackFunctions) -> h::fmi2CallbackFunctions {
        h::fmi2CallbackFunctions {
            logger: c.logger,
            allocateMemory: c.allocate_memory,
            freeMemory: c.free_memory,
            stepFinished: c.step_finished,
            componentEnvironment: c.component_environment,
        }
    }

    #[test]
    fn callback_struct_layout_is_identical() {
        use std::mem::{align_of, offset_of, size_of};
        assert_eq!(
            size_of::<Fmi2CallbackFunctions>(),
            size_of::<h::fmi2CallbackFunctions>()
        );
        assert_eq!(
            align_of::<Fmi2CallbackFunctions>(),
            align_of::<h::fmi2CallbackFunctions>()
        );
        assert_eq!(
            offset_of!(Fmi2CallbackFunctions, logger),
            offset_of!(h::fmi2CallbackFunctions, logger)
        );
        assert_eq!(
            offset_of!(Fmi2CallbackFunctions, allocate_memory),
            offset_of!(h::fmi2CallbackFunctions, allocateMemory)
        );
        assert_eq!(
            offset_of!(Fmi2CallbackFunctions, free_memory),
            offset_of!(h::fmi2CallbackFunctions, freeMemory)
        );
        assert_eq!(
            offset_of!(Fmi2CallbackFunctions, step_finished),
            offset_of!(h::fmi2CallbackFunctions, stepFinished)
        );
        assert_eq!(
            offset_of!(Fmi2CallbackFunctions, component_environment),
            offset_of!(h::fmi2CallbackFunctions, componentEnvironment)
        );
    }

    #[test]
    fn enum_values_match_the_headers() {
        assert_eq!(FMI2_OK, h::fmi2Status_fmi2OK);
        assert_eq!(FMI2_WARNING, h::fmi2Status_fmi2Warning);
        assert_eq!(FMI2_DISCARD, h::fmi2Status_fmi2Discard);
        assert_eq!(FMI2_ERROR, h::fmi2Status_fmi2Error);
        assert_eq!(FMI2_FATAL, h::fmi2Status_fmi2Fatal);
        assert_eq!(FMI2_MODEL_EXCHANGE, h::fmi2Type_fmi2ModelExchange);
        assert_eq!(FMI2_CO_SIMULATION, h::fmi2Type_fmi2CoSimulation);
        assert_eq!(FMI2_DO_STEP_STATUS, h::fmi2StatusKind_fmi2DoStepStatus);
        assert_eq!(FMI2_PENDING_STATUS, h::fmi2StatusKind_fmi2PendingStatus);
        assert_eq!(
            FMI2_LAST_SUCCESSFUL_TIME,
            h::fmi2StatusKind_fmi2LastSuccessfulTime
        );
        assert_eq!(FMI2_TERMINATED, h::fmi2StatusKind_fmi2Terminated);
    }
}
