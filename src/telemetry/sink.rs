//! Where recorded messages go: the [`Sink`] trait (MCAP, Rerun), a fan-out over several sinks,
//! and file creation that never overwrites.

use std::fs::{File, OpenOptions};
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use super::format::{Event, RunParams, StateBatch};
use super::TelemetryError;

/// A destination for telemetry messages.
pub trait Sink {
    /// A unit's parameters (may come before, after or between its batches).
    fn params(&mut self, p: &RunParams) -> Result<(), TelemetryError>;
    /// A batch of samples.
    fn state(&mut self, b: &StateBatch) -> Result<(), TelemetryError>;
    /// An event.
    fn event(&mut self, e: &Event) -> Result<(), TelemetryError>;
    /// Makes what was written so far survive a crash (called about once a second).
    fn checkpoint(&mut self) -> Result<(), TelemetryError>;
    /// Completes the file (index, footer); returns its path.
    fn finish(&mut self) -> Result<PathBuf, TelemetryError>;
}

/// Several sinks fed the same messages.
#[derive(Default)]
pub struct Sinks {
    sinks: Vec<Box<dyn Sink + Send>>,
}

impl Sinks {
    /// No sink yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a sink.
    pub fn push(&mut self, s: Box<dyn Sink + Send>) {
        self.sinks.push(s);
    }

    /// Whether there is no sink.
    pub fn is_empty(&self) -> bool {
        self.sinks.is_empty()
    }

    fn each(
        &mut self,
        mut f: impl FnMut(&mut (dyn Sink + Send)) -> Result<(), TelemetryError>,
    ) -> Result<(), TelemetryError> {
        // Every sink gets the message even if an earlier one fails; the first error is kept.
        let mut first = Ok(());
        for s in &mut self.sinks {
            if let Err(e) = f(s.as_mut()) {
                if first.is_ok() {
                    first = Err(e);
                }
            }
        }
        first
    }

    /// Finishes every sink; the paths written, or the first error.
    pub fn finish_all(&mut self) -> Result<Vec<PathBuf>, TelemetryError> {
        let mut paths = Vec::new();
        let mut first = None;
        for s in &mut self.sinks {
            match s.finish() {
                Ok(p) => paths.push(p),
                Err(e) => {
                    if first.is_none() {
                        first = Some(e);
                    }
                }
            }
        }
        match first {
            Some(e) => Err(e),
            None => Ok(paths),
        }
    }
}

impl Sink for Sinks {
    fn params(&mut self, p: &RunParams) -> Result<(), TelemetryError> {
        self.each(|s| s.params(p))
    }
    fn state(&mut self, b: &StateBatch) -> Result<(), TelemetryError> {
        self.each(|s| s.state(b))
    }
    fn event(&mut self, e: &Event) -> Result<(), TelemetryError> {
        self.each(|s| s.event(e))
    }
    fn checkpoint(&mut self) -> Result<(), TelemetryError> {
        self.each(|s| s.checkpoint())
    }
    fn finish(&mut self) -> Result<PathBuf, TelemetryError> {
        self.finish_all()
            .map(|p| p.into_iter().next().unwrap_or_default())
    }
}

/// Creates `path`, or, if it exists, the first free `stem-1.ext`, `stem-2.ext`, ...: a
/// restarted recorder never overwrites a file. Atomic (`create_new`), so two recorders never
/// share a file either.
pub fn create_new_file(path: &Path) -> Result<(File, PathBuf), TelemetryError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| TelemetryError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path.extension().map(|e| e.to_string_lossy().into_owned());
    for n in 0..10_000u32 {
        let candidate = if n == 0 {
            path.to_path_buf()
        } else {
            let name = match &ext {
                Some(e) => format!("{stem}-{n}.{e}"),
                None => format!("{stem}-{n}"),
            };
            path.with_file_name(name)
        };
        match OpenOptions::new()
            .write(true)
            .read(true)
            .create_new(true)
            .open(&candidate)
        {
            Ok(f) => {
                if n > 0 {
                    tracing::warn!(
                        "{} exists: writing {} instead",
                        path.display(),
                        candidate.display()
                    );
                }
                return Ok((f, candidate));
            }
            Err(e) if e.kind() == ErrorKind::AlreadyExists => continue,
            Err(source) => {
                return Err(TelemetryError::Io {
                    path: candidate,
                    source,
                })
            }
        }
    }
    Err(TelemetryError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(ErrorKind::AlreadyExists, "10000 numbered names taken"),
    })
}
