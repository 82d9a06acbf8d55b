//! FMU packaging: modelDescription.xml from the variable tables, GUIDs, and the .fmu archives.
//!
//! Pure Rust and no FFI: [`model_description`] renders the XML of a unit (one of the six models,
//! or the walking engine) from its variable table, [`guid`] hashes it, and [`package_all`] zips
//! the XML with one shared library (the `ipm-fmu` cdylib, which serves all seven units and
//! dispatches on the GUID) renamed to each model identifier. [`build_and_package`] first finds
//! that library ([`find_library`]). [`root_description`] is the walking engine's description as checked
//! in at the repository root. Files are written atomically; nothing here loads the library.

mod archive;
mod description;
mod guid;
mod library;
pub mod units;

use std::fs;
use std::path::{Path, PathBuf};

use ipm::unit::UnitKind;

pub use archive::platform;
pub use description::{
    DEFAULT_START_TIME, DEFAULT_STEP_SIZE, DEFAULT_STOP_TIME, ENGINE_STOP_TIME,
    GENERATION_DATE_AND_TIME, LOG_CATEGORIES,
};
pub use guid::{guid, model_for_guid, unit_for_guid, GUID_PLACEHOLDER};
pub use library::{build_library, find_library, library_beside, library_file_name};

/// Why packaging failed; each variant names the file or the step at fault.
#[derive(Debug, thiserror::Error)]
pub enum PackageError {
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Writing the zip failed.
    #[error("writing the FMU archive: {0}")]
    Zip(String),
    /// Building the library with cargo failed.
    #[error("building the FMU binary: {0}")]
    Cargo(String),
    /// No FMI 2.0 platform folder is defined for this platform.
    #[error("no FMI 2.0 binary folder for {os}/{arch}")]
    UnsupportedPlatform {
        /// Operating system.
        os: &'static str,
        /// Architecture.
        arch: &'static str,
    },
}

/// The modelDescription.xml of a unit's FMU, with its [`guid`].
pub fn model_description(kind: impl Into<UnitKind>) -> String {
    let kind = kind.into();
    description::render(kind, &guid(kind))
}

/// The checked-in `modelDescription.xml` at the repository root: the walking engine's.
pub fn root_description() -> String {
    model_description(UnitKind::WalkingEngine)
}

/// Path of the checked-in root description in this source tree.
pub fn root_description_path() -> PathBuf {
    // This crate is `fmu/` in the workspace; the file is at the workspace root.
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../modelDescription.xml")
}

/// Writes [`root_description`] to [`root_description_path`] (atomically).
pub fn write_root_description() -> Result<PathBuf, PackageError> {
    let path = root_description_path();
    let tmp = path.with_extension("xml.tmp");
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| PackageError::Io { path, source }
    };
    fs::write(&tmp, root_description()).map_err(io(&tmp))?;
    fs::rename(&tmp, &path).map_err(io(&path))?;
    Ok(path)
}

/// The file name of a unit's FMU: `<modelIdentifier>.fmu`.
pub fn fmu_file_name(kind: impl Into<UnitKind>) -> String {
    format!("{}.fmu", kind.into().identifier())
}

/// Writes `out_dir/<Model>.fmu` for one unit: its description plus `library` (the built
/// `ipm-fmu` shared library) as `binaries/<platform>/<Model><suffix>`. Returns the path.
pub fn package(
    kind: impl Into<UnitKind>,
    library: &Path,
    out_dir: &Path,
) -> Result<PathBuf, PackageError> {
    let binary = fs::read(library).map_err(|source| PackageError::Io {
        path: library.to_path_buf(),
        source,
    })?;
    package_bytes(kind.into(), &binary, out_dir)
}

fn package_bytes(kind: UnitKind, binary: &[u8], out_dir: &Path) -> Result<PathBuf, PackageError> {
    let (folder, suffix) = platform()?;
    let xml = model_description(kind);
    let path = out_dir.join(fmu_file_name(kind));
    let entries = [
        archive::Entry {
            name: "modelDescription.xml".into(),
            data: xml.as_bytes(),
            mode: 0o644,
        },
        archive::Entry {
            name: format!("binaries/{folder}/{}{suffix}", kind.identifier()),
            data: binary,
            mode: 0o755,
        },
    ];
    archive::write_atomically(&path, &entries)?;
    Ok(path)
}

/// Packages all seven units (six models, the walking engine) with an already built `library`
/// into `out_dir` (created if missing).
pub fn package_all(library: &Path, out_dir: &Path) -> Result<Vec<PathBuf>, PackageError> {
    fs::create_dir_all(out_dir).map_err(|source| PackageError::Io {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let binary = fs::read(library).map_err(|source| PackageError::Io {
        path: library.to_path_buf(),
        source,
    })?;
    UnitKind::ALL
        .iter()
        .map(|kind| package_bytes(*kind, &binary, out_dir))
        .collect()
}

/// Finds the FMU binary of this build ([`find_library`]) and writes `out_dir/<Model>.fmu`
/// for all seven units, in [`UnitKind::ALL`] order (`WalkingEngine.fmu` last). Returns the
/// paths written.
pub fn build_and_package(out_dir: &Path) -> Result<Vec<PathBuf>, PackageError> {
    let library = find_library()?;
    package_all(&library, out_dir)
}
