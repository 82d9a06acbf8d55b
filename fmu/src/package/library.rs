//! Finds the FMU binary (the `ipm-fmu` cdylib) to package.
//!
//! The `ipm` command depends on `ipm-fmu`, so the cargo invocation that builds the command also
//! builds the cdylib, with the same features, into the profile's `deps/` folder beside it. Taking
//! that library avoids a second cargo build with another feature set (which compiled Zenoh and
//! its dependencies a second time: 11 minutes on a fresh 2-core machine). A binary that has no
//! library beside it (copied elsewhere) builds one with cargo; cargo reports every artifact as
//! JSON (`--message-format`), which gives the real path whatever `CARGO_TARGET_DIR`,
//! `build.target-dir` or profile settings say.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use super::PackageError;

/// The file name of the cdylib on this platform (`libipm_fmu.so`, `ipm_fmu.dll`, ...).
pub fn library_file_name() -> String {
    format!(
        "{}ipm_fmu{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    )
}

/// The cdylib built by the same cargo invocation as the executable in `exe_dir`: cargo writes it
/// to `<profile>/deps/` (and copies it to `<profile>/` when `ipm-fmu` itself was asked for);
/// test executables live in `deps/` themselves. `deps/` comes first: the copy beside the
/// executable may be left from an earlier build.
pub fn library_beside(exe_dir: &Path) -> Option<PathBuf> {
    let name = library_file_name();
    [exe_dir.join("deps").join(&name), exe_dir.join(&name)]
        .into_iter()
        .find(|p| p.is_file())
}

/// The library to package: [`library_beside`] the running executable, else [`build_library`].
pub fn find_library() -> Result<PathBuf, PackageError> {
    let exe = std::env::current_exe()
        .map_err(|e| PackageError::Cargo(format!("cannot locate this executable: {e}")))?;
    match exe.parent().and_then(library_beside) {
        Some(path) => Ok(path),
        None => build_library(),
    }
}

/// Runs `cargo build --release` of this workspace's default members (the `ipm` command, which
/// builds the cdylib as a dependency: the same features as `cargo run --release`), with the
/// test-only model when this build has it, and returns the path of the shared library built.
/// The `CARGO` variable names cargo when set, as it is under cargo itself. Cargo's progress and
/// diagnostics go to this process's stderr.
pub fn build_library() -> Result<PathBuf, PackageError> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../Cargo.toml");
    let mut child = Command::new(&cargo)
        .args([
            "build",
            "--release",
            "--message-format=json-render-diagnostics",
        ])
        // The library serves the same registry as this build of the packager.
        .args(cfg!(feature = "test-model").then_some("--features=ipm/test-model"))
        .arg("--manifest-path")
        .arg(&manifest)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|source| {
            PackageError::Cargo(format!("cannot run {}: {source}", cargo.to_string_lossy()))
        })?;
    let suffix = std::env::consts::DLL_SUFFIX;
    let mut library = None;
    if let Some(out) = child.stdout.take() {
        for line in BufReader::new(out).lines() {
            let line =
                line.map_err(|e| PackageError::Cargo(format!("reading cargo output: {e}")))?;
            if let Some(path) = cdylib_in_message(&line, suffix) {
                library = Some(path);
            }
        }
    }
    let status = child
        .wait()
        .map_err(|e| PackageError::Cargo(format!("waiting for cargo: {e}")))?;
    if !status.success() {
        return Err(PackageError::Cargo(format!(
            "`cargo build --release` failed ({status})"
        )));
    }
    library.ok_or_else(|| PackageError::Cargo("cargo built no ipm_fmu shared library".into()))
}

/// The `ipm_fmu` cdylib path in one line of cargo's JSON output, if it reports one.
fn cdylib_in_message(line: &str, suffix: &str) -> Option<PathBuf> {
    let msg: serde_json::Value = serde_json::from_str(line).ok()?;
    if msg.get("reason")?.as_str()? != "compiler-artifact" {
        return None;
    }
    let target = msg.get("target")?;
    if target.get("name")?.as_str()? != "ipm_fmu" {
        return None;
    }
    let is_cdylib = target
        .get("kind")?
        .as_array()?
        .iter()
        .any(|k| k.as_str() == Some("cdylib"));
    if !is_cdylib {
        return None;
    }
    msg.get("filenames")?
        .as_array()?
        .iter()
        .filter_map(|f| f.as_str())
        .find(|f| f.ends_with(suffix))
        .map(PathBuf::from)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_cdylib_in_cargo_json() {
        let line = r#"{"reason":"compiler-artifact","target":{"name":"ipm_fmu","kind":["cdylib","rlib"]},"filenames":["/t/release/libipm_fmu.so","/t/release/libipm_fmu.rlib"]}"#;
        assert_eq!(
            cdylib_in_message(line, ".so"),
            Some(PathBuf::from("/t/release/libipm_fmu.so"))
        );
        let other = r#"{"reason":"compiler-artifact","target":{"name":"ipm","kind":["lib"]},"filenames":["/t/libipm.rlib"]}"#;
        assert_eq!(cdylib_in_message(other, ".so"), None);
        assert_eq!(cdylib_in_message("Compiling ...", ".so"), None);
    }

    #[test]
    fn the_library_in_deps_comes_first() {
        let dir = tempfile::tempdir().expect("temp dir");
        assert_eq!(library_beside(dir.path()), None);
        let name = library_file_name();
        std::fs::write(dir.path().join(&name), b"old").expect("write");
        assert_eq!(library_beside(dir.path()), Some(dir.path().join(&name)));
        std::fs::create_dir(dir.path().join("deps")).expect("mkdir");
        std::fs::write(dir.path().join("deps").join(&name), b"new").expect("write");
        assert_eq!(
            library_beside(dir.path()),
            Some(dir.path().join("deps").join(&name))
        );
    }
}
