//! The hierarchical walking engine of the paper's Section 2 (GitHub issue 4), as a library.
//!
//! Layers, one module each:
//! - [`state_machine`]: Idle, Initialize, SingleSupport, DoubleSupport with their timer;
//! - [`footsteps`]: steps `{L_sx, L_sy, T_ss, T_ds}`, alternating feet, reported limit clamps;
//! - [`zmp`]: the reference ZMP of Eq. 3 (double-support range corrected) over the horizon;
//! - [`com_analytic`] and [`preview`]: COM trajectories, the LIPM closed form per step and
//!   Kajita's preview control (the engine's pattern generator);
//! - [`swing`]: swing-foot polynomials;
//! - [`recovery`]: ankle, hip and step strategies;
//! - [`ik`]: leg inverse and forward kinematics;
//! - [`estimator`]: COM estimation from simulated IMU and encoders;
//! - [`controller`]: all of the above from a measured state to a plant command;
//! - [`plant`]: the core balance models per axis, or an external plant;
//! - [`engine`]: the stepped engine (controller + plant + estimator), [`wire`] its snapshots,
//!   [`unit`](mod@unit) its variable table, [`urdf`] its robot for robotics tools.
//!
//! Frames and units: world frame x forward, y left, z up, origin on the ground between the feet
//! at creation; SI units (m, s, rad, N, N m). The core models are sagittal; the engine applies
//! them per horizontal axis (see [`plant`]).

pub mod com_analytic;
pub mod config;
pub mod controller;
#[allow(clippy::module_inception)]
pub mod engine;
pub mod error;
pub mod estimator;
pub mod footsteps;
pub mod ik;
pub mod plant;
pub mod preview;
pub mod recovery;
pub mod state_machine;
pub mod support;
pub mod swing;
pub mod unit;
pub mod urdf;
pub mod wire;
pub mod zmp;

pub use config::{EngineConfig, PlantKind};
pub use controller::{Command, ControllerOutputs, WalkingController};
pub use engine::{EngineOutputs, WalkingEngine};
pub use error::EngineError;
pub use footsteps::{ClampReport, Step};
pub use plant::{PlantCommand, PlantState};
pub use recovery::{RecoverySet, Strategy};
pub use state_machine::WalkState;
