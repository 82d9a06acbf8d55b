//! # ipm: inverted-pendulum balance models for humanoid push recovery
//!
//! The six models of Kasaei, Lau and Pereira's comparison study (IP, LIPM, TMIPM, MMIPM, LIPPFM,
//! Enhanced LIPPFM), each derived from the multi-body ZMP equation with the paper's misprints
//! corrected; a capture-point controller for the ankle, hip and height strategies; an exact
//! fixed-step integrator; and the push-recovery study.
//!
//! Data flow: [`params::Params`] -> [`models::Model`] -> [`run::Simulator`] (RK4 +
//! [`strategy::balance`] + recovery monitor) -> [`run::Observer`]s and [`study`] outputs.
//! The FMI export boundary is the `ipm-fmu` crate; the only FFI here is the co-simulation
//! master's FMU importer ([`cosim::importer`]).

pub mod capture;
pub mod cosim;
pub mod engine;
pub mod fmu_package;
pub mod integrate;
pub mod model;
pub mod models;
pub mod params;
pub mod run;
pub mod strategy;
pub mod study;
#[cfg(feature = "telemetry-publish")]
pub mod telemetry;
pub mod unit;
