//! `ipm fmu`: one .fmu per unit, from the FMU library this build made.

use std::path::{Path, PathBuf};

use clap::Args;

use ipm::study;
use ipm_fmu::package::{build_and_package, package_all, write_root_description};

use crate::CliResult;

/// `ipm fmu` arguments.
#[derive(Args)]
pub struct FmuArgs {
    /// Output folder.
    #[arg(long, default_value = "out/fmu")]
    out: PathBuf,
    /// Package this FMU library as it is, instead of the one this build made.
    #[arg(long, value_name = "FILE")]
    library: Option<PathBuf>,
    /// Instead: regenerate the checked-in modelDescription.xml at the repository root (the
    /// walking engine's description, kept equal to the generated one by a test).
    #[arg(long, conflicts_with_all = ["out", "library"])]
    write_root_description: bool,
}

/// Runs `ipm fmu`.
pub fn run(args: &FmuArgs) -> CliResult {
    if args.write_root_description {
        println!("fmu: {}", write_root_description()?.display());
        return Ok(());
    }
    match &args.library {
        Some(library) => {
            check_out(&args.out)?;
            for f in package_all(library, &args.out)? {
                println!("fmu: {}", f.display());
            }
            Ok(())
        }
        None => package_into(&args.out),
    }
}

/// Packages every unit's FMU into `out`.
pub fn package_into(out: &Path) -> CliResult {
    check_out(out)?;
    for f in &build_and_package(out)? {
        println!("fmu: {}", f.display());
    }
    Ok(())
}

/// Checked before a build; the message says what was being written.
fn check_out(out: &Path) -> CliResult {
    study::output::check_writable(out).map_err(|e| match e {
        study::output::OutputError::Io { path, source } => {
            format!("cannot write the FMUs into {}: {source}", path.display())
        }
        other => other.to_string(),
    })?;
    Ok(())
}
