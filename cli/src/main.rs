//! The `ipm` command. Everything it does is in the `ipm_cli` library, one module per subcommand.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    ipm_cli::logging::init();
    match ipm_cli::Cli::parse().run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
