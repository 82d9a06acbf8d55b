//! Writes a study's files into an output folder without ever leaving it half-written.
//!
//! Everything is first written into a fresh staging folder next to the target, then moved into
//! place file by file; a failure before that leaves earlier results untouched. The folder also
//! lists what the study wrote (`.ipm-study-files`), so the maps of an earlier study with other
//! models or strategies are removed rather than left beside the new ones as if they were
//! current; files of anyone else stay. A staging folder left by a study that was killed is
//! removed by the next one.

use std::fs;
use std::path::{Path, PathBuf};

use super::figures::{write_all, FigureError};
use super::records::{runs_csv, runs_json};
use super::runner::StudyResults;
use super::summary::summary_md;

/// An output failure naming the path.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file-system operation failed.
    #[error("cannot write study output {path}: {source}")]
    Io {
        /// The path concerned.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A figure failed.
    #[error(transparent)]
    Figure(#[from] FigureError),
    /// JSON serialisation failed.
    #[error("cannot encode runs.json: {0}")]
    Json(#[from] serde_json::Error),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Checks that `dir` can be created and written, before any work is done.
pub fn check_writable(dir: &Path) -> Result<(), OutputError> {
    fs::create_dir_all(dir).map_err(io(dir))?;
    let probe = dir.join(format!(".ipm-write-check-{}", std::process::id()));
    fs::write(&probe, b"ok").map_err(io(&probe))?;
    fs::remove_file(&probe).map_err(io(&probe))
}

/// The list of the files a study wrote into its folder, one name per line.
const MANIFEST: &str = ".ipm-study-files";
const STAGING: &str = ".staging-";

/// Writes every output of `res` into `dir`; returns the files written, sorted.
pub fn write_study(dir: &Path, res: &StudyResults) -> Result<Vec<PathBuf>, OutputError> {
    check_writable(dir)?;
    remove_dead_staging(dir);
    let stage = dir.join(format!("{STAGING}{}", std::process::id()));
    if stage.exists() {
        fs::remove_dir_all(&stage).map_err(io(&stage))?;
    }
    fs::create_dir_all(&stage).map_err(io(&stage))?;
    let result = stage_and_move(dir, &stage, res);
    let _ = fs::remove_dir_all(&stage);
    let written = result?;
    replace_manifest(dir, &written)?;
    Ok(written)
}

/// Removes the files the previous study listed that this one did not write, then lists this
/// one's. Only plain names from the list are touched, never a path.
fn replace_manifest(dir: &Path, written: &[PathBuf]) -> Result<(), OutputError> {
    let manifest = dir.join(MANIFEST);
    let names: Vec<String> = written
        .iter()
        .filter_map(|p| p.file_name()?.to_str().map(str::to_string))
        .collect();
    if let Ok(old) = fs::read_to_string(&manifest) {
        for stale in old.lines().filter(|n| !names.iter().any(|w| w == n)) {
            let plain = !stale.is_empty()
                && !stale.starts_with('.')
                && !stale.contains(['/', '\\'])
                && Path::new(stale).file_name() == Some(stale.as_ref());
            let path = dir.join(stale);
            if plain && path.is_file() {
                fs::remove_file(&path).map_err(io(&path))?;
            }
        }
    }
    let mut text = names.join("\n");
    text.push('\n');
    fs::write(&manifest, text).map_err(io(&manifest))
}

/// Removes staging folders whose study process has ended (killed before it could clean up).
/// Only where a process can be looked up (`/proc`); elsewhere they are left.
fn remove_dead_staging(dir: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name.to_str().and_then(|n| n.strip_prefix(STAGING)) else {
            continue;
        };
        let alive = pid.parse::<u32>().is_ok_and(|pid| {
            pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists()
        });
        if !alive && e.path().is_dir() {
            if let Err(err) = fs::remove_dir_all(e.path()) {
                tracing::warn!("removing {}: {err}", e.path().display());
            }
        }
    }
}

fn stage_and_move(
    dir: &Path,
    stage: &Path,
    res: &StudyResults,
) -> Result<Vec<PathBuf>, OutputError> {
    let write = |name: &str, bytes: &[u8]| -> Result<(), OutputError> {
        let path = stage.join(name);
        fs::write(&path, bytes).map_err(io(&path))
    };
    write("runs.csv", runs_csv(res).as_bytes())?;
    let mut json = serde_json::to_string_pretty(&runs_json(res))?;
    json.push('\n');
    write("runs.json", json.as_bytes())?;
    let figures = write_all(stage, res)?;
    write("summary.md", summary_md(res, &figures).as_bytes())?;
    let mut names: Vec<PathBuf> = fs::read_dir(stage)
        .map_err(io(stage))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    names.sort();
    let mut done = Vec::new();
    for src in names {
        let Some(name) = src.file_name() else {
            continue;
        };
        let dst = dir.join(name);
        fs::rename(&src, &dst).map_err(io(&dst))?;
        done.push(dst);
    }
    Ok(done)
}
