//! `ipm-fmu-package OUT_DIR [LIBRARY]`: writes the six FMUs (`OUT_DIR/<Model>.fmu`).
//!
//! Without LIBRARY it runs `cargo build --release -p ipm-fmu --lib` first (through
//! `ipm::fmu_package::build_and_package`), so the FMUs always carry the current binary: a
//! `cargo run` of this program compiles the shared library too but does not refresh the copy in
//! the target folder, which could then be stale. With LIBRARY it packages that file as it is.
//!
//! Typical use: `cargo run --release -p ipm-fmu --bin ipm-fmu-package -- OUT_DIR`.

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args = std::env::args_os().skip(1);
    let Some(out_dir) = args.next().map(PathBuf::from) else {
        eprintln!("usage: ipm-fmu-package OUT_DIR [LIBRARY]");
        return ExitCode::from(2);
    };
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
