//! # ipm-fmu: the FMI side of ipm
//!
//! Everything that crosses the FMI boundary lives in this crate: the export (the FMU binary, a
//! cdylib), the co-simulation master with its importer ([`cosim`]), and the packaging of one
//! `.fmu` per unit ([`package`]). The core library `ipm` has no FFI.
//!
//! One shared library serves all seven units: each `.fmu` carries a copy of it named after its
//! model identifier, and `fmi2Instantiate` picks the unit by the GUID the importer passes (the
//! GUIDs are hashes of the generated model descriptions, see [`crate::package`]). Every unit
//! implements [`ipm::unit::Unit`]; the FMI code here is written once for all of them.
//!
//! Layers of the export, outermost first:
//! - [`exports`]: the 34 C functions; argument conversion only, every `unsafe` with its reason;
//! - `boundary`: panic guard, state-machine check, failure logging, defensive array reads;
//! - `instance`: one FMU instance in safe Rust (time, stepping, values, FMU states);
//! - `any_unit`: the unit an instance runs (a model or the walking engine);
//! - `machine`, `logger`, `snapshot`, `envelope`, `resource`: the state chart, the importer's
//!   logger, FMU states and their byte format, the resource URI;
//! - `telemetry`: the Zenoh stream of an instance's outputs (`telemetry.*` parameters).
//!
//! The models, controllers, engine and integrator are the `ipm` crate's, stepped exactly as the
//! library steps them, so an FMU run and a direct `ipm` run agree bit for bit. There is no
//! global mutable state of ours (Zenoh keeps its runtime threads once an instance streams).

#![warn(unsafe_op_in_unsafe_fn)]

mod any_unit;
mod boundary;
pub mod cosim;
mod envelope;
pub mod exports;
mod failure;
mod instance;
mod json;
mod logger;
mod machine;
pub mod package;
mod resource;
mod snapshot;
mod telemetry;
pub mod types;
