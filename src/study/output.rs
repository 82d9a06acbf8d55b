//! Writes a study's files into an output folder without ever leaving it half-written.
//!
//! Everything is first written into a fresh staging folder next to the target, then moved into
//! place file by file; a failure before that leaves earlier results untouched.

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

/// Writes every output of `res` into `dir`; returns the files written, sorted.
pub fn write_study(dir: &Path, res: &StudyResults) -> Result<Vec<PathBuf>, OutputError> {
    check_writable(dir)?;
    let stage = dir.join(format!(".staging-{}", std::process::id()));
    if stage.exists() {
        fs::remove_dir_all(&stage).map_err(io(&stage))?;
    }
    fs::create_dir_all(&stage).map_err(io(&stage))?;
    let result = stage_and_move(dir, &stage, res);
    let _ = fs::remove_dir_all(&stage);
    result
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
