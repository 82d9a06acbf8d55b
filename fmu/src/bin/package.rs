//! `ipm-fmu-package OUT_DIR [LIBRARY]`: writes the seven FMUs (`OUT_DIR/<Model>.fmu`, the six
//! balance models and `WalkingEngine.fmu`).
//!
//! Without LIBRARY it runs `cargo build --release -p ipm-fmu --lib` first (through
//! `ipm::fmu_package::build_and_package`), so the FMUs always carry the current binary: a
//! `cargo run` of this program compiles the shared library too but does not refresh the copy in
//! the target folder, which could then be stale. With LIBRARY it packages that file as it is.
//!
//! `ipm-fmu-package --write-root-description` regenerates the checked-in `modelDescription.xml`
//! at the repository root (the walking engine's); `--check-root-description` exits 1 if it is
//! out of date.
//!
//! Typical use: `cargo run --release -p ipm-fmu --bin ipm-fmu-package -- OUT_DIR`.

use std::path::PathBuf;
use std::process::ExitCode;

use ipm::fmu_package::{root_description, root_description_path, write_root_description};

const USAGE: &str = "usage: ipm-fmu-package OUT_DIR [LIBRARY] | --write-root-description | --check-root-description";

fn main() -> ExitCode {
    let mut args = std::env::args_os().skip(1);
    let Some(first) = args.next() else {
        eprintln!("{USAGE}");
        return ExitCode::from(2);
    };
    if first == "--write-root-description" {
        return match write_root_description() {
            Ok(path) => {
                println!("{}", path.display());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("ipm-fmu-package: {e}");
                ExitCode::FAILURE
            }
        };
    }
    if first == "--check-root-description" {
        let path = root_description_path();
        let current = std::fs::read_to_string(&path).unwrap_or_default();
        if current == root_description() {
            println!("{} is up to date", path.display());
            return ExitCode::SUCCESS;
        }
        eprintln!(
            "{} differs from the generated description; run `cargo run -p ipm-fmu --bin ipm-fmu-package -- --write-root-description`",
            path.display()
        );
        return ExitCode::FAILURE;
    }
    if first.to_string_lossy().starts_with("--") {
        eprintln!("{USAGE}");
        return ExitCode::from(2);
    }
    let out_dir = PathBuf::from(first);
    let written = match args.next() {
        Some(library) => ipm::fmu_package::package_all(&PathBuf::from(library), &out_dir),
        None => ipm::fmu_package::build_and_package(&out_dir),
    };
    match written {
        Ok(paths) => {
            for p in paths {
                println!("{}", p.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("ipm-fmu-package: {e}");
            ExitCode::FAILURE
        }
    }
}
