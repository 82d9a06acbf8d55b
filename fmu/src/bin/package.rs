//! `ipm-fmu-package OUT_DIR [LIBRARY]`: writes the six FMUs (`OUT_DIR/<Model>.fmu`) from the
//! `ipm_fmu` shared library that cargo built next to this program (or from LIBRARY).
//!
//! `cargo run --release -p ipm-fmu --bin ipm-fmu-package -- OUT_DIR` builds the library and this
//! program together, so the FMUs always carry the current binary.

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args = std::env::args_os().skip(1);
    let Some(out_dir) = args.next().map(PathBuf::from) else {
        eprintln!("usage: ipm-fmu-package OUT_DIR [LIBRARY]");
        return ExitCode::from(2);
    };
    let library = match args.next() {
        Some(lib) => PathBuf::from(lib),
        None => {
            let exe = match std::env::current_exe() {
                Ok(exe) => exe,
                Err(e) => {
                    eprintln!("ipm-fmu-package: cannot locate this program: {e}");
                    return ExitCode::FAILURE;
                }
            };
            let name = format!(
                "{}ipm_fmu{}",
                std::env::consts::DLL_PREFIX,
                std::env::consts::DLL_SUFFIX
            );
            exe.parent().map(|d| d.join(name)).unwrap_or_default()
        }
    };
    match ipm::fmu_package::package_all(&library, &out_dir) {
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
