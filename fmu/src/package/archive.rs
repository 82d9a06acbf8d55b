//! The .fmu archive: a zip with `modelDescription.xml` at its root and the binary at
//! `binaries/<platform>/<modelIdentifier><suffix>`, written atomically (temp file + rename) so a
//! crash never leaves a half-written FMU under the final name. Entry order, timestamps and
//! permissions are fixed, so the same inputs give the same bytes.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

use super::PackageError;

/// The FMI 2.0 platform folder and shared-library suffix of the platform this crate is built for.
pub fn platform() -> Result<(&'static str, &'static str), PackageError> {
    let folder = match (std::env::consts::OS, std::env::consts::ARCH) {
        // FMI 2.0 predates Linux on aarch64; tools use linux64 for it too.
        ("linux", "x86_64" | "aarch64") => "linux64",
        ("linux", "x86") => "linux32",
        ("macos", _) => "darwin64",
        ("windows", "x86_64") => "win64",
        ("windows", "x86") => "win32",
        (os, arch) => return Err(PackageError::UnsupportedPlatform { os, arch }),
    };
    Ok((folder, std::env::consts::DLL_SUFFIX))
}

/// One file of an archive.
pub struct Entry<'a> {
    /// Path inside the archive, forward slashes.
    pub name: String,
    /// Contents.
    pub data: &'a [u8],
    /// Unix permission bits.
    pub mode: u32,
}

/// Writes `entries` as a zip to `path`, via a temporary file in the same folder renamed over
/// `path` at the end.
pub fn write_atomically(path: &Path, entries: &[Entry<'_>]) -> Result<(), PackageError> {
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "fmu".into());
    let tmp: PathBuf = dir.join(format!(".{file_name}.{}.tmp", std::process::id()));
    let result = write_zip(&tmp, entries).and_then(|()| {
        fs::rename(&tmp, path).map_err(|source| PackageError::Io {
            path: path.to_path_buf(),
            source,
        })
    });
    if result.is_err() {
        // Best effort: the temp file is garbage now; the error that matters is already in hand.
        let _ = fs::remove_file(&tmp);
    }
    result
}

fn write_zip(tmp: &Path, entries: &[Entry<'_>]) -> Result<(), PackageError> {
    let io = |source| PackageError::Io {
        path: tmp.to_path_buf(),
        source,
    };
    let file = fs::File::create(tmp).map_err(io)?;
    let mut zip = ZipWriter::new(file);
    // A fixed timestamp keeps archives reproducible (zip stores local time without a zone).
    let stamp = DateTime::from_date_and_time(2026, 12, 13, 0, 0, 0)
        .map_err(|_| PackageError::Zip("bad timestamp".into()))?;
    for entry in entries {
        let options = SimpleFileOptions::default()
            .compression_method(CompressionMethod::Deflated)
            .last_modified_time(stamp)
            .unix_permissions(entry.mode);
        zip.start_file(entry.name.as_str(), options)
            .map_err(|e| PackageError::Zip(e.to_string()))?;
        zip.write_all(entry.data).map_err(io)?;
    }
    let file = zip.finish().map_err(|e| PackageError::Zip(e.to_string()))?;
    file.sync_all().map_err(io)?;
    Ok(())
}
