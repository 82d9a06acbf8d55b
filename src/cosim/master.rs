//! The master algorithm: fixed communication step, Jacobi exchange, CSV results.
//!
//! Step order at every communication point `t_k = start + k h`: (1) read every connected output
//! of every instance at `t_k`; (2) set all the connected inputs; (3) record one CSV row at `t_k`;
//! (4) call fmi2DoStep(t_k, h) on every instance in file order. Every input therefore sees its
//! source's output of the same communication point, one step late for the source's own reaction
//! (Jacobi). The system is checked before the first step: unknown instances or variables,
//! connections that do not go from an output to an input of the same type, inputs driven twice,
//! and `set` of an output are rejected with the connection file's line.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use super::connections::{ConnectionError, SystemSpec};
use super::description::{ScalarVariable, VarKind};
use super::importer::{Fmu, ImportError, Instance};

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
    #[error("line {line}: {message}")]
    Check {
        /// Line of the connection file.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Writing results.
    #[error("cannot write {path}: {source}")]
    Io {
        /// Path.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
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

fn lookup<'a>(
    fmus: &'a BTreeMap<String, Fmu>,
    inst: &str,
    var: &str,
    line: usize,
) -> Result<&'a ScalarVariable, CosimError> {
    let fmu = fmus.get(inst).ok_or_else(|| CosimError::Check {
        line,
        message: format!("unknown instance `{inst}`"),
    })?;
    fmu.description
        .variables
        .get(var)
        .ok_or_else(|| CosimError::Check {
            line,
            message: format!(
                "instance `{inst}` ({}) has no variable `{var}`",
                fmu.description.model_identifier
            ),
        })
}

fn get(inst: &Instance, v: &ScalarVariable) -> Result<f64, ImportError> {
    match v.kind {
        VarKind::Real => inst.get_real(v.vr),
        VarKind::Integer => inst.get_integer(v.vr).map(f64::from),
        VarKind::Boolean => inst.get_boolean(v.vr).map(|b| if b { 1.0 } else { 0.0 }),
        VarKind::String => Ok(f64::NAN),
    }
}

fn set(inst: &mut Instance, v: &ScalarVariable, value: f64) -> Result<(), ImportError> {
    match v.kind {
        VarKind::Real => inst.set_real(v.vr, value),
        VarKind::Integer => inst.set_integer(v.vr, value as i32),
        VarKind::Boolean => inst.set_boolean(v.vr, value != 0.0),
        VarKind::String => Ok(()),
    }
}

fn set_text(
    inst: &mut Instance,
    v: &ScalarVariable,
    text: &str,
    line: usize,
) -> Result<(), CosimError> {
    let bad = |what: &str| CosimError::Check {
        line,
        message: format!("`{}` needs {what}, got `{text}`", v.name),
    };
    match v.kind {
        VarKind::Real => inst.set_real(v.vr, text.parse().map_err(|_| bad("a number"))?)?,
        VarKind::Integer => inst.set_integer(v.vr, text.parse().map_err(|_| bad("an integer"))?)?,
        VarKind::Boolean => {
            let b = match text {
                "true" | "1" => true,
                "false" | "0" => false,
                _ => return Err(bad("true or false")),
            };
            inst.set_boolean(v.vr, b)?
        }
        VarKind::String => inst.set_string(v.vr, text.trim_matches('"'))?,
    }
    Ok(())
}

/// Checks names, types and causalities of every statement against the loaded FMUs.
fn check(spec: &SystemSpec, fmus: &BTreeMap<String, Fmu>) -> Result<(), CosimError> {
    let mut driven = BTreeSet::new();
    for c in &spec.connections {
        let from = lookup(fmus, &c.from_instance, &c.from_var, c.line)?;
        let to = lookup(fmus, &c.to_instance, &c.to_var, c.line)?;
        let fail = |message: String| {
            Err(CosimError::Check {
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
        let v = lookup(fmus, inst, var, *line)?;
        if !matches!(v.causality.as_str(), "parameter" | "input") {
            return Err(CosimError::Check {
                line: *line,
                message: format!("`{inst}.{var}` is a {}: it cannot be set", v.causality),
            });
        }
    }
    for (inst, var) in &spec.record {
        lookup(fmus, inst, var, 0)?;
    }
    Ok(())
}

/// Loads, checks and runs the system; writes the CSV to `out_csv`. FMUs are extracted below
/// `work`.
pub fn run_system(
    spec: &SystemSpec,
    out_csv: &Path,
    work: &Path,
) -> Result<CosimResult, CosimError> {
    let mut fmus = BTreeMap::new();
    for (name, path) in &spec.fmus {
        fmus.insert(name.clone(), Fmu::load(path, &work.join(name))?);
    }
    check(spec, &fmus)?;
    let mut instances: Vec<(String, Instance)> = Vec::new();
    for (name, _) in &spec.fmus {
        instances.push((name.clone(), fmus[name].instantiate(name)?));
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
                    set_text(inst, v, text, 0)?;
                }
            }
        }
    }
    for (inst, var, text, line) in &spec.sets {
        let v = &fmus[inst].description.variables[var];
        if let Some(i) = index(inst) {
            set_text(&mut instances[i].1, v, text, *line)?;
        }
    }
    for (_, inst) in &mut instances {
        inst.setup(spec.start, Some(spec.stop))?;
        inst.exit_init()?;
    }
    let record: Vec<(usize, ScalarVariable)> = if spec.record.is_empty() {
        spec.fmus
            .iter()
            .enumerate()
            .flat_map(|(i, (name, _))| {
                fmus[name]
                    .description
                    .variables
                    .values()
                    .filter(|v| v.causality == "output" && v.kind != VarKind::String)
                    .map(move |v| (i, v.clone()))
            })
            .collect()
    } else {
        spec.record
            .iter()
            .filter_map(|(inst, var)| {
                Some((index(inst)?, fmus[inst].description.variables[var].clone()))
            })
            .collect()
    };
    let links: Vec<(usize, ScalarVariable, usize, ScalarVariable)> = spec
        .connections
        .iter()
        .filter_map(|c| {
            Some((
                index(&c.from_instance)?,
                fmus[&c.from_instance].description.variables[&c.from_var].clone(),
                index(&c.to_instance)?,
                fmus[&c.to_instance].description.variables[&c.to_var].clone(),
            ))
        })
        .collect();
    let columns: Vec<String> = record
        .iter()
        .map(|(i, v)| format!("{}.{}", instances[*i].0, v.name))
        .collect();
    let mut csv = String::from("time");
    for c in &columns {
        csv.push(',');
        csv.push_str(c);
    }
    csv.push('\n');

    let n_steps = ((spec.stop - spec.start) / spec.step).round().max(0.0) as u64;
    let mut stopped_by = None;
    let mut steps = 0;
    let mut t = spec.start;
    loop {
        let values: Vec<f64> = links
            .iter()
            .map(|(i, v, _, _)| get(&instances[*i].1, v))
            .collect::<Result<_, _>>()?;
        for ((_, _, j, w), value) in links.iter().zip(values) {
            set(&mut instances[*j].1, w, value)?;
        }
        let _ = write!(csv, "{t}");
        for (i, v) in &record {
            let _ = write!(csv, ",{}", get(&instances[*i].1, v)?);
        }
        csv.push('\n');
        if steps == n_steps || stopped_by.is_some() {
            break;
        }
        for (name, inst) in &mut instances {
            if !inst.do_step(t, spec.step)? && stopped_by.is_none() {
                stopped_by = Some(name.clone());
            }
        }
        steps += 1;
        t = spec.start + steps as f64 * spec.step;
    }
    for (_, inst) in &mut instances {
        let _ = inst.terminate();
    }
    drop(instances);
    if let Some(dir) = out_csv.parent() {
        fs::create_dir_all(dir).map_err(|source| CosimError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let tmp = out_csv.with_extension("csv.tmp");
    fs::write(&tmp, csv).map_err(|source| CosimError::Io {
        path: tmp.clone(),
        source,
    })?;
    fs::rename(&tmp, out_csv).map_err(|source| CosimError::Io {
        path: out_csv.to_path_buf(),
        source,
    })?;
    Ok(CosimResult {
        csv: out_csv.to_path_buf(),
        steps,
        end_time: t,
        stopped_by,
        columns,
    })
}
