//! # ipm-fmu: FMI 2.0 Co-Simulation FMUs of the six balance models and the walking engine
//!
//! One shared library serves all seven units: each `.fmu` carries a copy of it named after its
//! model identifier, and `fmi2Instantiate` picks the unit by the GUID the importer passes (the
//! GUIDs are hashes of the generated model descriptions, see [`ipm::fmu_package`]). Every unit
//! implements [`ipm::unit::Unit`]; the FMI code here is written once for all of them.
//!
//! Layers, outermost first:
//! - [`exports`]: the 34 C functions; argument conversion only, every `unsafe` with its reason;
//! - `boundary`: panic guard, state-machine check, failure logging, defensive array reads;
//! - `instance`: one FMU instance in safe Rust (time, stepping, values, FMU states);
//! - `any_unit`: the unit an instance runs (a model or the walking engine);
//! - `machine`, `logger`, `snapshot`, `wire`, `resource`: the state chart, the importer's
//!   logger, FMU states and their byte format, the resource URI;
//! - `telemetry`: the Zenoh stream of an instance's outputs (`telemetry.*` parameters).
//!
//! The models, controllers, engine and integrator are the `ipm` crate's, stepped exactly as the
//! library steps them, so an FMU run and a direct `ipm` run agree bit for bit. There is no
//! global mutable state of ours (Zenoh keeps its runtime threads once an instance streams).

#![warn(unsafe_op_in_unsafe_fn)]

mod any_unit;
mod boundary;
pub mod exports;
mod failure;
mod instance;
mod json;
mod logger;
mod machine;
mod resource;
mod snapshot;
mod telemetry;
pub mod types;
mod wire;
