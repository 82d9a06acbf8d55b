//! Builds the FMU binary (the `ipm-fmu` cdylib) with cargo and finds the library it wrote.
//!
//! Cargo reports every artifact it produces as JSON (`--message-format`), which gives the real
//! path whatever `CARGO_TARGET_DIR`, `build.target-dir` or profile settings say.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};

use super::PackageError;

/// Runs `cargo build --release -p ipm-fmu --lib` (the `CARGO` variable names cargo when set, as
/// it is under cargo itself) in this workspace, and returns the path of the shared library built.
/// Cargo's progress and diagnostics go to this process's stderr.
pub fn build_library() -> Result<PathBuf, PackageError> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml");
    let mut child = Command::new(&cargo)
        .args([
            "build",
            "--release",
            "-p",
            "ipm-fmu",
            "--lib",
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
            "`cargo build --release -p ipm-fmu` failed ({status})"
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
}
