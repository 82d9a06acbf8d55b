//! The walking engine's error types, a leaf module: what the engine refuses and why a snapshot
//! does not decode (the controller, the engine and the snapshot codec all report them).

use super::config::ConfigError;
use super::preview::PreviewError;
use crate::params::ParamError;

/// Why the engine refused something.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// Bad core parameters.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// Bad engine configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The preview gains could not be designed.
    #[error(transparent)]
    Preview(#[from] PreviewError),
    /// A non-finite input; it was ignored.
    #[error(
        "input `{name}` = {} is not a finite number; ignored",
        crate::text::number(*.value)
    )]
    NotFinite {
        /// Input name.
        name: &'static str,
        /// Value given.
        value: f64,
    },
    /// `set_plant_state` on an engine with an internal plant.
    #[error("the engine simulates its own plant; configure PlantKind::External to set it")]
    InternalPlant,
    /// A snapshot that does not decode.
    #[error(transparent)]
    Snapshot(#[from] WireError),
}

/// A snapshot that cannot be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    /// Not an engine snapshot of this format version.
    #[error("not an ipm walking-engine snapshot (bad magic or version)")]
    Magic,
    /// The data ended early.
    #[error("snapshot truncated")]
    Truncated,
    /// Bytes left over after the engine.
    #[error("snapshot has {0} trailing bytes")]
    Trailing(usize),
    /// A value that does not decode (an unknown enum code, invalid parameters).
    #[error("snapshot holds an invalid {0}")]
    Invalid(&'static str),
}
