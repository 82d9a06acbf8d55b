//! Why a unit refused a read, a write, an initialisation or a step: one error for every unit
//! kind, typed up to the FMI boundary (which alone turns it into a log message). A leaf module.

use std::borrow::Cow;

use crate::engine::config::ConfigError;
use crate::engine::error::EngineError;
use crate::params::ParamError;
use crate::run::{InputError, SetupError};

/// Why a unit rejected a read or write.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnitError {
    /// No variable of that type has this value reference.
    #[error("unknown {kind} value reference {vr}")]
    UnknownVr {
        /// Type name.
        kind: &'static str,
        /// The reference.
        vr: u32,
    },
    /// Writing a variable that is not writable now.
    #[error("variable `{name}` cannot be set {when}")]
    NotSettable {
        /// Variable name.
        name: String,
        /// In which phase.
        when: &'static str,
    },
    /// A value outside what the variable accepts.
    #[error("variable `{name}` = {value} is invalid: {allowed}")]
    BadValue {
        /// Name.
        name: String,
        /// Value (text).
        value: String,
        /// What is allowed.
        allowed: Cow<'static, str>,
    },
    /// A bad initial condition.
    #[error(
        "initial condition `{name}` = {} is invalid: must be a finite number in [{}, {}]",
        crate::text::number(*.value),
        crate::text::number(*.min),
        crate::text::number(*.max)
    )]
    Initial {
        /// Name.
        name: &'static str,
        /// Value.
        value: f64,
        /// Lowest value allowed.
        min: f64,
        /// Highest value allowed.
        max: f64,
    },
    /// A bad parameter value.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A bad input value.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A bad strategy name.
    #[error("{0}")]
    Strategy(String),
    /// A setup problem at initialisation.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// A bad walking-engine setting.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The walking engine refused.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// A step or read of the simulation before initialisation.
    #[error("the unit has not been initialised")]
    NotInitialized,
    /// A `telemetry.*` parameter read or written on the unit itself.
    #[error("`{0}` is a setting of the FMU instance, not of the simulation unit")]
    InstanceSetting(&'static str),
}
