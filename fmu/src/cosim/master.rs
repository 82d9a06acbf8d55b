//! The master algorithm: fixed communication step, Jacobi exchange, CSV results streamed to disk.
//!
//! Step order at every communication point `t_k = start + k h`: (1) read every connected output
//! of every instance at `t_k`; (2) set all the connected inputs; (3) write one CSV row at `t_k`;
//! (4) call fmi2DoStep(t_k, h) on every instance in file order. Every input therefore sees its
//! source's output of the same communication point, one step late for the source's own reaction
//! (Jacobi). The system is checked before the first step: unknown instances or variables,
//! connections that do not go from an output to an input of the same type, inputs driven twice,
//! and `set` of an output are rejected with the connection file's line.
//!
//! The run ends on `stop` exactly, as the FMI reference master `fmusim` does: when `stop - start`
//! is not a whole number of steps (to one part in 1e9) the last step is shortened to land on
//! `stop`, and if an FMU declares `canHandleVariableCommunicationStepSize="false"` the file is
//! refused before the first step instead. More than [`MAX_STEPS`] steps, or a step longer than
//! the run, is refused before anything is loaded.
//!
//! Rows go to the CSV as they are made (buffered, so memory does not grow with the run), and the
//! file is flushed however the run ends: a failing call, an FMU error or an interrupt
//! (see [`run_system_with`]) leaves every row made so far, and the error says how many. The FMUs
//! are extracted into a private temporary folder that is removed when the run ends, whatever
//! the outcome.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use super::connections::{ConnectionError, SystemSpec};
use super::description::{ScalarVariable, VarKind};
use super::importer::{Fmu, FmuInstance, ImportError};
use ipm::telemetry::format::Signal;
use ipm::telemetry::keys::sanitize;
use ipm::telemetry::rows::UnitStream;
use ipm::telemetry::sink::{Sink, SinkOut};
use ipm::telemetry::TelemetryError;

/// The most communication steps a run may take: 1e8 is 27 hours of 1 ms steps (and a CSV of
/// tens of GB). More is a typo in `step` or `stop` (`stop 1e300`, `step 1e-300`), refused
/// before anything is loaded instead of running until killed.
pub const MAX_STEPS: f64 = 1e8;

/// Why a co-simulation failed.
#[derive(Debug, thiserror::Error)]
pub enum CosimError {
    /// The connection file.
    #[error(transparent)]
    Spec(#[from] ConnectionError),
    /// Loading or calling an FMU.
    #[error(transparent)]
    Import(#[from] ImportError),
    /// A wrong name, type or causality in the system.
    #[error("{file}:{line}: {message}")]
    Check {
        /// Connection file.
        file: String,
        /// Line of the connection file.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Step, start and stop do not make a run the master can take.
    #[error("{file}: {message}")]
    Grid {
        /// Connection file.
        file: String,
        /// What is wrong, with the values.
        message: String,
    },
    /// An FMI call made for a statement of the connection file failed.
    #[error("{file}:{line}: {context}: {source}")]
    Call {
        /// Connection file.
        file: String,
        /// Line of the statement (`set`, `connect`, `record` or `fmu`).
        line: usize,
        /// What the master was doing.
        context: String,
        /// The failed call, with the FMU's reason.
        source: Box<ImportError>,
    },
    /// fmi2DoStep failed.
    #[error("{file}:{line}: fmi2DoStep from t = {t} s by h = {h} s: {source}")]
    Step {
        /// Connection file.
        file: String,
        /// Line of the instance's `fmu` statement.
        line: usize,
        /// Communication point, s.
        t: f64,
        /// Step size, s.
        h: f64,
        /// The failed call, with the FMU's reason.
        source: Box<ImportError>,
    },
    /// SIGINT, SIGTERM or SIGHUP arrived (the stop flag was raised).
    #[error("interrupted (SIGINT, SIGTERM or SIGHUP) {}", match .t {
        Some(t) => format!("after the communication point t = {t} s"),
        None => "before the first step".into(),
    })]
    Interrupted {
        /// The last communication point written, s (none before the first).
        t: Option<f64>,
    },
    /// `--out` names one of the run's inputs.
    #[error("--out {} is {what}: refused, it would be overwritten", out.display())]
    OutputIsInput {
        /// The output path.
        out: PathBuf,
        /// Which input it is.
        what: String,
    },
    /// Writing results.
    #[error("cannot write {path}: {source}")]
    Io {
        /// Path.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The run stopped early; the rows made until then are in the CSV.
    #[error("{source}; {}", kept_text(*.rows, *.last_time, .csv))]
    Stopped {
        /// The CSV, complete up to the failure.
        csv: PathBuf,
        /// Data rows in it (after the header).
        rows: u64,
        /// Time of the last row, s.
        last_time: Option<f64>,
        /// Why the run stopped.
        source: Box<CosimError>,
    },
}

fn kept_text(rows: u64, last_time: Option<f64>, csv: &Path) -> String {
    match last_time {
        Some(t) if rows > 0 => format!(
            "the {rows} rows up to t = {t} s are kept in {}",
            csv.display()
        ),
        _ => format!("{} holds the header only", csv.display()),
    }
}

impl CosimError {
    /// For a run that stopped after writing rows: the CSV and how many data rows it holds.
    pub fn kept(&self) -> Option<(&Path, u64)> {
        match self {
            CosimError::Stopped { csv, rows, .. } if *rows > 0 => Some((csv, *rows)),
            _ => None,
        }
    }
}

/// What a co-simulation produced.
#[derive(Debug, Clone, PartialEq)]
pub struct CosimResult {
    /// The CSV written.
    pub csv: PathBuf,
    /// Communication steps taken.
    pub steps: u64,
    /// Time reached, s.
    pub end_time: f64,
    /// The instance that ended the run early (fmi2Discard), if any.
    pub stopped_by: Option<String>,
    /// Column names of the CSV (after `time`).
    pub columns: Vec<String>,
}

/// The communication points of a run: `whole` steps of `step` from `start`, then, when
/// `stop - start` is not a whole number of steps, one shorter step that ends on `stop`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepGrid {
    /// Start time, s.
    pub start: f64,
    /// Communication step, s.
    pub step: f64,
    /// Stop time, s.
    pub stop: f64,
    /// Steps of the full size.
    pub whole: u64,
    /// The shortened last step, s, if the run needs one.
    pub last: Option<f64>,
}

/// `x` as a person reads it: plain decimals in the usual range, exponent notation outside it
/// (`1e300`, not three hundred digits).
fn num(x: f64) -> String {
    ipm::text::number(x)
}

impl StepGrid {
    /// The grid of `spec`, or why it is not a run to take.
    pub fn new(spec: &SystemSpec) -> Result<Self, CosimError> {
        let (start, step, stop) = (spec.start, spec.step, spec.stop);
        let fail = |message: String| CosimError::Grid {
            file: spec.file.clone(),
            message,
        };
        let span = stop - start;
        if !(step.is_finite() && step > 0.0 && span.is_finite() && span > 0.0) {
            return Err(fail(format!(
                "`step` {} s, `start` {} s and `stop` {} s do not make a run: the step and stop - start must be finite and positive",
                num(step),
                num(start),
                num(stop)
            )));
        }
        let n = span / step;
        if n.is_nan() || n > MAX_STEPS {
            return Err(fail(format!(
                "`stop` - `start` = {} s over `step` {} s is {} communication steps, more than the {} allowed: check `step` and `stop`",
                num(span),
                num(step),
                num(n),
                num(MAX_STEPS)
            )));
        }
        let k = n.round();
        // A whole number of steps, up to the rounding of the decimal inputs (4 / 0.001 is
        // 4000.0000000000005): all steps equal, the FMUs see one step size.
        if (n - k).abs() <= 1e-9 * k.max(1.0) && k >= 1.0 {
            return Ok(Self {
                start,
                step,
                stop,
                whole: k as u64,
                last: None,
            });
        }
        if n < 1.0 {
            return Err(fail(format!(
                "`step` {} s is longer than the run (`stop` {} s - `start` {} s = {} s): not one communication step fits",
                num(step),
                num(stop),
                num(start),
                num(span)
            )));
        }
        let whole = n.floor();
        let last = stop - (start + whole * step);
        Ok(Self {
            start,
            step,
            stop,
            whole: whole as u64,
            last: (last > 0.0).then_some(last),
        })
    }

    /// Communication steps in all.
    pub fn steps(&self) -> u64 {
        self.whole + u64::from(self.last.is_some())
    }

    /// Time of communication point `k` (0 ..= steps), s: the last one of a shortened grid is
    /// `stop` itself.
    pub fn time(&self, k: u64) -> f64 {
        if k > self.whole {
            self.stop
        } else {
            self.start + k as f64 * self.step
        }
    }

    /// Size of the step from point `k` to `k + 1`, s.
    pub fn size(&self, k: u64) -> f64 {
        match self.last {
            Some(h) if k >= self.whole => h,
            _ => self.step,
        }
    }
}

fn lookup<'a>(
    spec: &SystemSpec,
    fmus: &'a BTreeMap<String, Fmu>,
    inst: &str,
    var: &str,
    line: usize,
) -> Result<&'a ScalarVariable, CosimError> {
    let fail = |message: String| CosimError::Check {
        file: spec.file.clone(),
        line,
        message,
    };
    let fmu = fmus
        .get(inst)
        .ok_or_else(|| fail(format!("unknown instance `{inst}`")))?;
    fmu.description.variables.get(var).ok_or_else(|| {
        fail(format!(
            "instance `{inst}` ({}) has no variable `{var}`",
            fmu.description.model_identifier
        ))
    })
}

fn get(inst: &FmuInstance, v: &ScalarVariable) -> Result<f64, ImportError> {
    match v.kind {
        VarKind::Real => inst.get_real(v.vr),
        VarKind::Integer => inst.get_integer(v.vr).map(f64::from),
        VarKind::Boolean => inst.get_boolean(v.vr).map(|b| if b { 1.0 } else { 0.0 }),
        VarKind::String => Ok(f64::NAN),
    }
}

fn set(inst: &mut FmuInstance, v: &ScalarVariable, value: f64) -> Result<(), ImportError> {
    match v.kind {
        VarKind::Real => inst.set_real(v.vr, value),
        VarKind::Integer => inst.set_integer(v.vr, value as i32),
        VarKind::Boolean => inst.set_boolean(v.vr, value != 0.0),
        VarKind::String => Ok(()),
    }
}

/// Sets `v` from the text of a `set` statement (or of `--publish`'s wiring, line 0).
fn set_text(
    spec: &SystemSpec,
    inst: &mut FmuInstance,
    v: &ScalarVariable,
    text: &str,
    line: usize,
) -> Result<(), CosimError> {
    let bad = |what: &str| CosimError::Check {
        file: spec.file.clone(),
        line,
        message: format!("`{}` needs {what}, got `{text}`", v.name),
    };
    let result = match v.kind {
        VarKind::Real => inst.set_real(v.vr, text.parse().map_err(|_| bad("a number"))?),
        VarKind::Integer => inst.set_integer(v.vr, text.parse().map_err(|_| bad("an integer"))?),
        VarKind::Boolean => {
            let b = match text {
                "true" | "1" => true,
                "false" | "0" => false,
                _ => return Err(bad("true or false")),
            };
            inst.set_boolean(v.vr, b)
        }
        VarKind::String => inst.set_string(v.vr, text.trim_matches('"')),
    };
    result.map_err(|source| CosimError::Call {
        file: spec.file.clone(),
        line,
        context: format!("setting `{}.{}` to `{text}`", inst.name, v.name),
        source: Box::new(source),
    })
}

/// Checks names, types and causalities of every statement against the loaded FMUs.
fn check(spec: &SystemSpec, fmus: &BTreeMap<String, Fmu>) -> Result<(), CosimError> {
    let mut driven = BTreeSet::new();
    for c in &spec.connections {
        let from = lookup(spec, fmus, &c.from_instance, &c.from_var, c.line)?;
        let to = lookup(spec, fmus, &c.to_instance, &c.to_var, c.line)?;
        let fail = |message: String| {
            Err(CosimError::Check {
                file: spec.file.clone(),
                line: c.line,
                message,
            })
        };
        if from.causality != "output" {
            return fail(format!(
                "`{}.{}` is a {}, not an output",
                c.from_instance, c.from_var, from.causality
            ));
        }
        if to.causality != "input" {
            return fail(format!(
                "`{}.{}` is a {}, not an input",
                c.to_instance, c.to_var, to.causality
            ));
        }
        if from.kind != to.kind || from.kind == VarKind::String {
            return fail(format!(
                "`{}` is {:?} but `{}` is {:?}",
                from.name, from.kind, to.name, to.kind
            ));
        }
        if !driven.insert((c.to_instance.clone(), c.to_var.clone())) {
            return fail(format!(
                "input `{}.{}` is connected twice",
                c.to_instance, c.to_var
            ));
        }
    }
    for (inst, var, _, line) in &spec.sets {
        let v = lookup(spec, fmus, inst, var, *line)?;
        if !matches!(v.causality.as_str(), "parameter" | "input") {
            return Err(CosimError::Check {
                file: spec.file.clone(),
                line: *line,
                message: format!("`{inst}.{var}` is a {}: it cannot be set", v.causality),
            });
        }
    }
    for (inst, var, line) in &spec.record {
        lookup(spec, fmus, inst, var, *line)?;
    }
    Ok(())
}

/// Whether `a` and `b` are the same existing file (also through links).
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (fs::metadata(a), fs::metadata(b)) {
            (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        matches!((fs::canonicalize(a), fs::canonicalize(b)), (Ok(x), Ok(y)) if x == y)
    }
}

/// Refuses an output CSV that is one of the run's inputs (an `.fmu` or the connection file).
fn check_output(spec: &SystemSpec, out_csv: &Path) -> Result<(), CosimError> {
    let inputs = spec
        .path
        .iter()
        .map(|p| (p, "the connection file".to_string()))
        .chain(
            spec.fmus
                .iter()
                .map(|(name, p)| (p, format!("the FMU of instance `{name}`"))),
        );
    for (path, what) in inputs {
        if same_file(out_csv, path) {
            return Err(CosimError::OutputIsInput {
                out: out_csv.to_path_buf(),
                what: format!("{what} ({})", path.display()),
            });
        }
    }
    Ok(())
}

/// Loads, checks and runs the system; streams the CSV to `out_csv`. The FMUs are extracted into
/// a private temporary folder created inside `work` (created if missing) and removed at the
/// end, whatever the outcome.
pub fn run_system(
    spec: &SystemSpec,
    out_csv: &Path,
    work: &Path,
) -> Result<CosimResult, CosimError> {
    run_system_with(spec, out_csv, work, None)
}

/// Where a run is recorded while it steps: every communication point of every instance, all of
/// its Real, Integer and Boolean outputs (not only the CSV's columns: a recording draws the
/// walking robot from its joint outputs), one telemetry unit per instance.
pub struct Recording<'a> {
    /// The sink (MCAP and Rerun files, a viewer); its first error stops the recording, the run
    /// and its CSV go on.
    out: SinkOut<'a>,
    /// Run id in the recording.
    run: String,
    /// Communication points recorded.
    samples: u64,
}

impl<'a> Recording<'a> {
    /// A recording of run `run` into `sink`.
    pub fn new(sink: &'a mut dyn Sink, run: impl Into<String>) -> Self {
        Self {
            out: SinkOut::new(sink),
            run: run.into(),
            samples: 0,
        }
    }

    /// Communication points recorded, and the sink's first error if one stopped the
    /// recording.
    pub fn finish(self) -> (u64, Option<TelemetryError>) {
        (self.samples, self.out.finish().err())
    }
}

/// Samples of one instance per batch handed to the sink.
const RECORD_BATCH: usize = 1000;

/// The rows of a recording in progress: per instance, its outputs and its unit stream.
struct LiveRows<'r, 'a> {
    rec: &'r mut Recording<'a>,
    units: Vec<(Vec<ScalarVariable>, UnitStream)>,
    values: Vec<f64>,
}

impl<'r, 'a> LiveRows<'r, 'a> {
    fn start(rec: &'r mut Recording<'a>, spec: &SystemSpec, fmus: &BTreeMap<String, Fmu>) -> Self {
        let mut units = Vec::new();
        for (name, _) in &spec.fmus {
            let d = &fmus[name].description;
            let mut outputs: Vec<ScalarVariable> = d
                .variables
                .values()
                .filter(|v| v.causality == "output" && v.kind != VarKind::String)
                .cloned()
                .collect();
            // In the FMU's own order (its value references), not by name: the COM comes first.
            outputs.sort_by_key(|v| (v.kind != VarKind::Real, v.vr));
            let signals: Vec<Signal> = outputs
                .iter()
                .map(|v| Signal::new(&v.name, &v.si_unit))
                .collect();
            let unit = sanitize(name);
            let mut params = serde_json::Map::new();
            params.insert("instance".into(), name.as_str().into());
            params.insert(
                "fmi.model_identifier".into(),
                d.model_identifier.as_str().into(),
            );
            params.insert("fmi.guid".into(), d.guid.as_str().into());
            params.insert("source".into(), spec.file.as_str().into());
            for (inst, var, text, _) in &spec.sets {
                if inst == name {
                    let value = text
                        .trim()
                        .parse::<f64>()
                        .map_or_else(|_| text.trim_matches('"').into(), serde_json::Value::from);
                    params.insert(var.clone(), value);
                }
            }
            let stream = UnitStream::new(&rec.run, &unit, signals, RECORD_BATCH);
            rec.out
                .params(&stream.announcement(serde_json::Value::Object(params)));
            units.push((outputs, stream));
        }
        Self {
            rec,
            units,
            values: Vec::new(),
        }
    }

    /// Records the outputs of every instance at `t`.
    fn row(&mut self, t: f64, instances: &[(String, FmuInstance)]) -> Result<(), ImportError> {
        if self.rec.out.failed() {
            return Ok(());
        }
        for ((outputs, stream), (_, inst)) in self.units.iter_mut().zip(instances) {
            self.values.clear();
            for v in outputs.iter() {
                self.values.push(get(inst, v)?);
            }
            stream.push(t, &self.values, &mut self.rec.out);
        }
        self.rec.samples += 1;
        Ok(())
    }

    /// Hands over what is buffered (however the run ended).
    fn finish(&mut self) {
        for (_, stream) in &mut self.units {
            stream.flush(&mut self.rec.out);
        }
    }
}

/// [`run_system`] that also ends, cleanly, when `stop` becomes true (a signal handler sets it):
/// the instances are terminated, the CSV keeps every row written and the error is
/// [`CosimError::Stopped`] around [`CosimError::Interrupted`]. Any failure after the first row
/// is likewise a [`CosimError::Stopped`] naming the rows kept.
pub fn run_system_with(
    spec: &SystemSpec,
    out_csv: &Path,
    work: &Path,
    stop: Option<&AtomicBool>,
) -> Result<CosimResult, CosimError> {
    run_system_recorded(spec, out_csv, work, stop, None)
}

/// [`run_system_with`] that also records the run as it steps into `recording` (see
/// [`Recording`]): the rows of a run cut short are recorded like a finished run's.
pub fn run_system_recorded(
    spec: &SystemSpec,
    out_csv: &Path,
    work: &Path,
    stop: Option<&AtomicBool>,
    recording: Option<&mut Recording<'_>>,
) -> Result<CosimResult, CosimError> {
    let grid = StepGrid::new(spec)?;
    check_output(spec, out_csv)?;
    let stopped = || stop.is_some_and(|s| s.load(Ordering::SeqCst));
    let fmu_line = |i: usize| spec.fmu_lines.get(i).copied().unwrap_or(0);
    fs::create_dir_all(work).map_err(|source| CosimError::Io {
        path: work.to_path_buf(),
        source,
    })?;
    // Declared before the FMUs, so it is dropped (removed) after their libraries are unloaded.
    let tmp = tempfile::Builder::new()
        .prefix(".ipm-cosim-")
        .tempdir_in(work)
        .map_err(|source| CosimError::Io {
            path: work.to_path_buf(),
            source,
        })?;
    let mut fmus = BTreeMap::new();
    for (i, (name, path)) in spec.fmus.iter().enumerate() {
        if stopped() {
            return Err(CosimError::Interrupted { t: None });
        }
        // Folders by position: the instance name never becomes part of a path.
        let dir = tmp.path().join(i.to_string());
        let fmu = Fmu::load(path, &dir).map_err(|source| CosimError::Call {
            file: spec.file.clone(),
            line: fmu_line(i),
            context: format!("loading `{name}`"),
            source: Box::new(source),
        })?;
        fmus.insert(name.clone(), fmu);
    }
    check(spec, &fmus)?;
    if grid.last.is_some() {
        for (i, (name, path)) in spec.fmus.iter().enumerate() {
            if !fmus[name].description.variable_step {
                return Err(CosimError::Grid {
                    file: spec.file.clone(),
                    message: format!(
                        "`step` {} s does not divide `stop` - `start` = {} s ({} steps), and the run would end with a shorter step, but instance `{name}` (line {}, {}) declares canHandleVariableCommunicationStepSize=\"false\": choose a step that divides the run, e.g. {} s",
                        num(grid.step),
                        num(grid.stop - grid.start),
                        num((grid.stop - grid.start) / grid.step),
                        fmu_line(i),
                        path.display(),
                        num((grid.stop - grid.start) / grid.steps() as f64)
                    ),
                });
            }
        }
    }
    let mut instances: Vec<(String, FmuInstance)> = Vec::new();
    for (i, (name, _)) in spec.fmus.iter().enumerate() {
        let inst = fmus[name]
            .instantiate(name)
            .map_err(|source| CosimError::Call {
                file: spec.file.clone(),
                line: fmu_line(i),
                context: format!("instantiating `{name}`"),
                source: Box::new(source),
            })?;
        instances.push((name.clone(), inst));
    }
    // Instances are in file order, so an instance's index is its position in `spec.fmus`.
    let index = |name: &str| spec.fmus.iter().position(|(n, _)| n == name);
    if let Some(w) = &spec.stream {
        // Before the file's own `set` lines, so those still win.
        for (name, inst) in &mut instances {
            let vars = &fmus[name.as_str()].description.variables;
            let wiring = [
                ("telemetry.enabled", "true"),
                ("telemetry.endpoint", w.endpoint.as_str()),
                ("telemetry.run", w.run.as_str()),
                ("telemetry.unit", name.as_str()),
            ];
            if !vars.contains_key("telemetry.enabled") {
                tracing::warn!("{name}: the FMU has no telemetry.* parameters; it is not streamed");
                continue;
            }
            for (var, text) in wiring {
                if let Some(v) = vars.get(var) {
                    set_text(spec, inst, v, text, 0)?;
                }
            }
        }
    }
    for (inst, var, text, line) in &spec.sets {
        let v = &fmus[inst].description.variables[var];
        if let Some(i) = index(inst) {
            set_text(spec, &mut instances[i].1, v, text, *line)?;
        }
    }
    for (i, (name, inst)) in instances.iter_mut().enumerate() {
        inst.setup(spec.start, Some(spec.stop))
            .and_then(|()| inst.exit_init())
            .map_err(|source| CosimError::Call {
                file: spec.file.clone(),
                line: fmu_line(i),
                context: format!(
                    "initialising `{name}` (start {} s, stop {} s)",
                    num(spec.start),
                    num(spec.stop)
                ),
                source: Box::new(source),
            })?;
    }
    // (instance index, variable, line of its `record` statement or 0 for every output)
    let record: Vec<(usize, ScalarVariable, usize)> = if spec.record.is_empty() {
        spec.fmus
            .iter()
            .enumerate()
            .flat_map(|(i, (name, _))| {
                fmus[name]
                    .description
                    .variables
                    .values()
                    .filter(|v| v.causality == "output" && v.kind != VarKind::String)
                    .map(move |v| (i, v.clone(), 0))
            })
            .collect()
    } else {
        spec.record
            .iter()
            .filter_map(|(inst, var, line)| {
                Some((
                    index(inst)?,
                    fmus[inst].description.variables[var].clone(),
                    *line,
                ))
            })
            .collect()
    };
    let links: Vec<Link> = spec
        .connections
        .iter()
        .filter_map(|c| {
            Some(Link {
                from: index(&c.from_instance)?,
                from_var: fmus[&c.from_instance].description.variables[&c.from_var].clone(),
                to: index(&c.to_instance)?,
                to_var: fmus[&c.to_instance].description.variables[&c.to_var].clone(),
                line: c.line,
            })
        })
        .collect();
    let columns: Vec<String> = record
        .iter()
        .map(|(i, v, _)| format!("{}.{}", instances[*i].0, v.name))
        .collect();

    let mut csv = CsvOut::create(out_csv)?;
    let mut header = String::from("time");
    for c in &columns {
        header.push(',');
        header.push_str(c);
    }
    header.push('\n');
    csv.write(header.as_bytes())?;

    let mut live = recording.map(|r| LiveRows::start(r, spec, &fmus));
    let mut run = Run {
        spec,
        grid,
        links: &links,
        record: &record,
        stop: &stopped,
        steps: 0,
        stopped_by: None,
    };
    let outcome = run.go(&mut instances, &mut csv, live.as_mut());
    if let Some(live) = &mut live {
        live.finish();
    }
    drop(live);
    // The rows written so far reach the file however the run ended.
    let flushed = csv.finish();
    let failed = match &outcome {
        Err(CosimError::Interrupted { .. }) | Ok(()) => None,
        Err(e) => failing_instance(e),
    };
    for (name, inst) in &mut instances {
        // FMI allows only fmi2FreeInstance (or fmi2Reset) after an Error: skip the culprit.
        if failed.as_deref() != Some(name.as_str()) {
            let _ = inst.terminate();
        }
    }
    drop(instances);
    drop(fmus);
    if let Err(e) = tmp.close() {
        tracing::warn!("could not remove the FMU extraction folder: {e}");
    }
    let rows = csv.rows;
    match (outcome, flushed) {
        (Ok(()), Ok(())) => Ok(CosimResult {
            csv: out_csv.to_path_buf(),
            steps: run.steps,
            end_time: grid.time(run.steps),
            stopped_by: run.stopped_by,
            columns,
        }),
        // A file that cannot be written is the error, and its row count would be a guess.
        (_, Err(e)) | (Err(e @ CosimError::Io { .. }), _) => Err(e),
        (Err(e), Ok(())) => Err(CosimError::Stopped {
            csv: out_csv.to_path_buf(),
            rows,
            last_time: csv.last_time,
            source: Box::new(e),
        }),
    }
}

/// The instance whose FMI call failed, if that is what `e` is.
fn failing_instance(e: &CosimError) -> Option<String> {
    let import = match e {
        CosimError::Import(e) => e,
        CosimError::Call { source: e, .. } | CosimError::Step { source: e, .. } => &**e,
        _ => return None,
    };
    match import {
        ImportError::Call { instance, .. } => Some(instance.clone()),
        _ => None,
    }
}

/// A connection resolved to instance indices and variables.
struct Link {
    from: usize,
    from_var: ScalarVariable,
    to: usize,
    to_var: ScalarVariable,
    line: usize,
}

/// The CSV being written: buffered, counting the rows handed to it.
struct CsvOut {
    path: PathBuf,
    out: BufWriter<fs::File>,
    rows: u64,
    last_time: Option<f64>,
}

impl CsvOut {
    fn create(path: &Path) -> Result<Self, CosimError> {
        let io = |p: &Path| {
            let path = p.to_path_buf();
            move |source| CosimError::Io { path, source }
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            fs::create_dir_all(dir).map_err(io(dir))?;
        }
        let file = fs::File::create(path).map_err(io(path))?;
        Ok(Self {
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(1 << 16, file),
            rows: 0,
            last_time: None,
        })
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), CosimError> {
        self.out.write_all(bytes).map_err(|source| CosimError::Io {
            path: self.path.clone(),
            source,
        })
    }

    fn row(&mut self, t: f64, text: &str) -> Result<(), CosimError> {
        self.write(text.as_bytes())?;
        self.rows += 1;
        self.last_time = Some(t);
        Ok(())
    }

    fn finish(&mut self) -> Result<(), CosimError> {
        self.out.flush().map_err(|source| CosimError::Io {
            path: self.path.clone(),
            source,
        })
    }
}

/// The stepping loop's state.
struct Run<'a, F: Fn() -> bool> {
    spec: &'a SystemSpec,
    grid: StepGrid,
    links: &'a [Link],
    record: &'a [(usize, ScalarVariable, usize)],
    stop: &'a F,
    steps: u64,
    stopped_by: Option<String>,
}

impl<F: Fn() -> bool> Run<'_, F> {
    fn go(
        &mut self,
        instances: &mut [(String, FmuInstance)],
        csv: &mut CsvOut,
        mut live: Option<&mut LiveRows<'_, '_>>,
    ) -> Result<(), CosimError> {
        let spec = self.spec;
        let call = |line: usize, context: String| {
            move |source| CosimError::Call {
                file: spec.file.clone(),
                line,
                context,
                source: Box::new(source),
            }
        };
        let names: Vec<String> = instances.iter().map(|(n, _)| n.clone()).collect();
        let mut row = String::new();
        loop {
            let t = self.grid.time(self.steps);
            for l in self.links {
                let what = || {
                    format!(
                        "`{}.{}` -> `{}.{}` at t = {t} s",
                        names[l.from], l.from_var.name, names[l.to], l.to_var.name
                    )
                };
                let value = get(&instances[l.from].1, &l.from_var)
                    .map_err(|e| call(l.line, format!("reading {}", what()))(e))?;
                set(&mut instances[l.to].1, &l.to_var, value)
                    .map_err(|e| call(l.line, format!("setting {} (value {value})", what()))(e))?;
            }
            row.clear();
            let _ = write!(row, "{t}");
            for (i, v, line) in self.record {
                let (name, inst) = &instances[*i];
                let value = get(inst, v).map_err(|e| {
                    call(*line, format!("reading `{name}.{}` at t = {t} s", v.name))(e)
                })?;
                let _ = write!(row, ",{value}");
            }
            row.push('\n');
            csv.row(t, &row)?;
            if let Some(live) = live.as_deref_mut() {
                live.row(t, instances).map_err(|e| {
                    call(0, format!("reading the outputs to record at t = {t} s"))(e)
                })?;
            }
            if self.steps == self.grid.steps() || self.stopped_by.is_some() {
                return Ok(());
            }
            if (self.stop)() {
                return Err(CosimError::Interrupted { t: Some(t) });
            }
            let h = self.grid.size(self.steps);
            for (i, (name, inst)) in instances.iter_mut().enumerate() {
                let completed = inst.do_step(t, h).map_err(|source| CosimError::Step {
                    file: spec.file.clone(),
                    line: spec.fmu_lines.get(i).copied().unwrap_or(0),
                    t,
                    h,
                    source: Box::new(source),
                })?;
                if !completed && self.stopped_by.is_none() {
                    let why = inst.take_log();
                    if !why.is_empty() {
                        tracing::info!("{name} ended the run at t = {t} s: {why}");
                    }
                    self.stopped_by = Some(name.clone());
                }
            }
            self.steps += 1;
        }
    }
}
