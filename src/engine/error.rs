//! The walking engine's error type, a leaf module: what the engine refuses (the controller and
//! the engine report it).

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
}
