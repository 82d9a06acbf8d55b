//! The FMI 2.0 Co-Simulation state machine: the states of an instance and, for every function,
//! the states in which it may be called (the masks of the standard's state chart). Every entry
//! point checks its mask before doing anything else.

/// Where an instance is in its life cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Machine {
    /// After `fmi2Instantiate` or `fmi2Reset`: start values may be set.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    InitializationMode,
    /// Ready for the next `fmi2DoStep`.
    StepComplete,
    /// `fmi2DoStep` returned `fmi2Discard` (the robot fell with `stop_on_fall`).
    StepFailed,
    /// After `fmi2Terminate`.
    Terminated,
    /// A call returned `fmi2Error`: only getters, FMU-state functions, Reset and Free remain.
    Error,
    /// A call returned `fmi2Fatal` (an internal panic): only `fmi2FreeInstance` remains.
    Fatal,
}

impl Machine {
    /// Every state, in tag order.
    pub const ALL: [Machine; 7] = [
        Machine::Instantiated,
        Machine::InitializationMode,
        Machine::StepComplete,
        Machine::StepFailed,
        Machine::Terminated,
        Machine::Error,
        Machine::Fatal,
    ];

    const fn bit(self) -> u8 {
        1 << self as u8
    }

    /// A stable number for serialized states.
    pub fn tag(self) -> u8 {
        self as u8
    }

    /// The state with tag `tag`.
    pub fn from_tag(tag: u8) -> Option<Machine> {
        Machine::ALL.get(usize::from(tag)).copied()
    }

    /// Whether initialisation has ended (fixed parameters are frozen).
    pub fn initialized(self) -> bool {
        !matches!(self, Machine::Instantiated | Machine::InitializationMode)
    }
}

const INSTANTIATED: u8 = Machine::Instantiated.bit();
const INIT: u8 = Machine::InitializationMode.bit();
const STEP_COMPLETE: u8 = Machine::StepComplete.bit();
const STEP_FAILED: u8 = Machine::StepFailed.bit();
const TERMINATED: u8 = Machine::Terminated.bit();
const ERROR: u8 = Machine::Error.bit();
const ALL_BUT_FATAL: u8 = INSTANTIATED | INIT | STEP_COMPLETE | STEP_FAILED | TERMINATED | ERROR;
const GETTERS: u8 = INIT | STEP_COMPLETE | STEP_FAILED | TERMINATED | ERROR;
const SETTERS: u8 = INSTANTIATED | INIT | STEP_COMPLETE;

/// An FMI function that acts on an instance (`fmi2FreeInstance` is legal in every state and
/// needs no mask).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)] // each variant is the FMI function of the same name
pub enum Call {
    SetDebugLogging,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializedFmuStateSize,
    SerializeFmuState,
    DeSerializeFmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

impl Call {
    /// The C name, for log messages.
    pub fn name(self) -> &'static str {
        match self {
            Call::SetDebugLogging => "fmi2SetDebugLogging",
            Call::SetupExperiment => "fmi2SetupExperiment",
            Call::EnterInitializationMode => "fmi2EnterInitializationMode",
            Call::ExitInitializationMode => "fmi2ExitInitializationMode",
            Call::Terminate => "fmi2Terminate",
            Call::Reset => "fmi2Reset",
            Call::GetReal => "fmi2GetReal",
            Call::GetInteger => "fmi2GetInteger",
            Call::GetBoolean => "fmi2GetBoolean",
            Call::GetString => "fmi2GetString",
            Call::SetReal => "fmi2SetReal",
            Call::SetInteger => "fmi2SetInteger",
            Call::SetBoolean => "fmi2SetBoolean",
            Call::SetString => "fmi2SetString",
            Call::GetFmuState => "fmi2GetFMUstate",
            Call::SetFmuState => "fmi2SetFMUstate",
            Call::FreeFmuState => "fmi2FreeFMUstate",
            Call::SerializedFmuStateSize => "fmi2SerializedFMUstateSize",
            Call::SerializeFmuState => "fmi2SerializeFMUstate",
            Call::DeSerializeFmuState => "fmi2DeSerializeFMUstate",
            Call::GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            Call::SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            Call::GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            Call::DoStep => "fmi2DoStep",
            Call::CancelStep => "fmi2CancelStep",
            Call::GetStatus => "fmi2GetStatus",
            Call::GetRealStatus => "fmi2GetRealStatus",
            Call::GetIntegerStatus => "fmi2GetIntegerStatus",
            Call::GetBooleanStatus => "fmi2GetBooleanStatus",
            Call::GetStringStatus => "fmi2GetStringStatus",
        }
    }

    fn mask(self) -> u8 {
        match self {
            Call::SetDebugLogging | Call::Reset => ALL_BUT_FATAL,
            Call::SetupExperiment | Call::EnterInitializationMode => INSTANTIATED,
            Call::ExitInitializationMode => INIT,
            Call::Terminate => STEP_COMPLETE | STEP_FAILED,
            Call::GetReal | Call::GetInteger | Call::GetBoolean | Call::GetString => GETTERS,
            Call::SetReal | Call::SetInteger | Call::SetBoolean | Call::SetString => SETTERS,
            Call::GetFmuState
            | Call::SetFmuState
            | Call::FreeFmuState
            | Call::SerializedFmuStateSize
            | Call::SerializeFmuState
            | Call::DeSerializeFmuState => ALL_BUT_FATAL,
            Call::GetDirectionalDerivative => GETTERS,
            Call::SetRealInputDerivatives => SETTERS,
            Call::GetRealOutputDerivatives => STEP_COMPLETE | STEP_FAILED | TERMINATED | ERROR,
            Call::DoStep => STEP_COMPLETE,
            // Steps are synchronous, so no step is ever in progress to cancel.
            Call::CancelStep => 0,
            Call::GetStatus
            | Call::GetRealStatus
            | Call::GetIntegerStatus
            | Call::GetBooleanStatus
            | Call::GetStringStatus => STEP_COMPLETE | STEP_FAILED | TERMINATED,
        }
    }

    /// Whether this call is legal in `state`.
    pub fn allowed_in(self, state: Machine) -> bool {
        self.mask() & state.bit() != 0
    }

    /// The states in which this call is legal, for messages.
    pub fn allowed_states(self) -> Vec<Machine> {
        Machine::ALL
            .into_iter()
            .filter(|m| self.allowed_in(*m))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_but_free_instance_survives_fatal() {
        let every = [
            Call::SetDebugLogging,
            Call::SetupExperiment,
            Call::EnterInitializationMode,
            Call::ExitInitializationMode,
            Call::Terminate,
            Call::Reset,
            Call::GetReal,
            Call::GetInteger,
            Call::GetBoolean,
            Call::GetString,
            Call::SetReal,
            Call::SetInteger,
            Call::SetBoolean,
            Call::SetString,
            Call::GetFmuState,
            Call::SetFmuState,
            Call::FreeFmuState,
            Call::SerializedFmuStateSize,
            Call::SerializeFmuState,
            Call::DeSerializeFmuState,
            Call::GetDirectionalDerivative,
            Call::SetRealInputDerivatives,
            Call::GetRealOutputDerivatives,
            Call::DoStep,
            Call::CancelStep,
            Call::GetStatus,
            Call::GetRealStatus,
            Call::GetIntegerStatus,
            Call::GetBooleanStatus,
            Call::GetStringStatus,
        ];
        assert!(every.iter().all(|c| !c.allowed_in(Machine::Fatal)));
        assert!(!Call::Reset.allowed_in(Machine::Fatal));
        assert!(!Call::GetReal.allowed_in(Machine::Fatal));
    }

    #[test]
    fn error_state_keeps_getters_states_reset() {
        for call in [
            Call::GetReal,
            Call::GetFmuState,
            Call::SetFmuState,
            Call::Reset,
        ] {
            assert!(call.allowed_in(Machine::Error), "{call:?}");
        }
        for call in [
            Call::DoStep,
            Call::SetReal,
            Call::Terminate,
            Call::ExitInitializationMode,
        ] {
            assert!(!call.allowed_in(Machine::Error), "{call:?}");
        }
    }

    #[test]
    fn do_step_needs_a_completed_initialisation() {
        assert!(!Call::DoStep.allowed_in(Machine::Instantiated));
        assert!(!Call::DoStep.allowed_in(Machine::InitializationMode));
        assert!(Call::DoStep.allowed_in(Machine::StepComplete));
        assert!(!Call::DoStep.allowed_in(Machine::StepFailed));
        assert!(!Call::GetReal.allowed_in(Machine::Instantiated));
    }

    #[test]
    fn tags_round_trip() {
        for m in Machine::ALL {
            assert_eq!(Machine::from_tag(m.tag()), Some(m));
        }
        assert_eq!(Machine::from_tag(7), None);
    }
}
