//! # ipm-cli: the `ipm` command
//!
//! One module per subcommand under [`commands`], each an argument struct (clap derive) and a
//! `run` over library calls; [`outputs`] holds the recording flags every command that records
//! shares (`--mcap`, `--rrd`, `--rerun-connect`, the Zenoh endpoints). The core library
//! (`ipm`) knows nothing of clap or progress bars.

use clap::{Parser, Subcommand};

pub mod commands;
pub mod logging;
pub mod outputs;
mod progress;

/// What a command returns: any error, printed as `error: ...` with exit status 2.
pub type CliResult = Result<(), Box<dyn std::error::Error>>;

/// The command line.
#[derive(Parser)]
#[command(
    name = "ipm",
    version,
    about = "Inverted-pendulum balance models, push-recovery study and FMUs"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Action,
}

#[derive(Subcommand)]
enum Action {
    /// Everything: every FMU into OUT/fmu, the study into OUT/study (with its edge runs recorded
    /// to MCAP and Rerun), the walking co-simulation example into OUT/cosim, a walking push
    /// recovery into OUT/walking.
    All(commands::all::AllArgs),
    /// Run the push-recovery study (every model and strategy set over the paper's grid).
    Study(commands::study::StudyCommand),
    /// Package one .fmu per unit (the FMU library of this build; built with cargo if absent).
    Fmu(commands::fmu::FmuArgs),
    /// Run a co-simulation of FMUs connected by a connection file (see `ipm_fmu::cosim`).
    Cosim(commands::cosim::CosimArgs),
    /// Record telemetry from Zenoh into MCAP and Rerun files (or salvage a crashed MCAP).
    Record(commands::record::RecordArgs),
    /// Open a recording (.rrd or .mcap), or the live Zenoh stream, in the Rerun viewer.
    View(commands::view::ViewArgs),
    /// List every parameter with its default, range and meaning.
    Params,
}

impl Cli {
    /// Runs the command.
    pub fn run(&self) -> CliResult {
        match &self.command {
            Action::All(args) => commands::all::run(args),
            Action::Study(args) => commands::study::run(args),
            Action::Fmu(args) => commands::fmu::run(args),
            Action::Cosim(args) => commands::cosim::run(args),
            Action::Record(args) => commands::record::run(args),
            Action::View(args) => commands::view::run(args),
            Action::Params => commands::params::run(),
        }
    }
}
