//! # ipm: inverted-pendulum balance models for humanoid push recovery
//!
//! The six models of Kasaei, Lau and Pereira's comparison study (IP, LIPM, TMIPM, MMIPM, LIPPFM,
//! Enhanced LIPPFM), each derived from the multi-body ZMP equation with the paper's misprints
//! corrected; a capture-point controller for the ankle, hip and height strategies; an exact
//! fixed-step integrator; and the push-recovery study.
//!
//! Data flow: [`params::Params`] -> [`models::Model`] -> [`run::Simulator`] (RK4 +
//! [`strategy::balance`] + recovery monitor) -> [`run::Observer`]s and [`study`] outputs.
//! Everything FMI (the export, the co-simulation master and its importer, the `.fmu` packaging)
//! is the `ipm-fmu` crate, what the Rerun viewer shows is `ipm-viewer`, and the `ipm` command is
//! `ipm-cli`: this crate has no FFI, no `unsafe` and no command-line code.

#![forbid(unsafe_code)]

pub mod capture;
pub mod codec;
pub mod engine;
pub mod integrate;
pub mod model;
pub mod models;
pub mod params;
pub mod run;
pub mod strategy;
pub mod study;
#[cfg(feature = "telemetry-publish")]
pub mod telemetry;
pub mod text;
pub mod unit;
