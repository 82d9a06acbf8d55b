//! Co-simulation master: loads FMI 2.0 Co-Simulation .fmu files, connects outputs to inputs by
//! name from a connection file, and steps them with a fixed communication step.
//!
//! [`importer`] is the only place here with `unsafe`: it loads an FMU's shared library and
//! calls its C functions. [`description`] reads modelDescription.xml, [`connections`] parses the
//! connection file, [`master`] runs the system and streams the CSV.

pub mod connections;
pub mod description;
pub mod importer;
pub mod master;

pub use connections::{Connection, ConnectionError, StreamWiring, SystemSpec};
pub use master::{
    run_system, run_system_recorded, run_system_with, CosimError, CosimResult, Recording, StepGrid,
    MAX_STEPS,
};
