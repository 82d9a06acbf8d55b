//! Runs the study grid in parallel and collects sorted, deterministic results.

use rayon::prelude::*;
use serde::Serialize;

use super::bisect::{max_recoverable_velocity, Bisection};
use super::grid::Grid;
use super::theory::{band, Band};
use crate::models::ModelKind;
use crate::params::{ParamError, Params};
use crate::run::{run_case, NoObserver, Outcome, RunResult, SetupError};
use crate::strategy::{StrategyError, StrategySet};

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyConfig {
    /// Models, in order.
    pub models: Vec<ModelKind>,
    /// Strategy sets; `None` runs every set each model supports (except "none").
    pub sets: Option<Vec<StrategySet>>,
    /// Initial conditions.
    pub grid: Grid,
    /// Parameters.
    pub params: Params,
    /// Bisection tolerance for the largest recoverable velocity, m/s.
    pub bisection_tol: f64,
}

impl StudyConfig {
    /// The paper's study: every model, every applicable set, the 21 x 11 grid, Table 1 defaults.
    pub fn paper() -> Self {
        Self {
            models: ModelKind::ALL.to_vec(),
            sets: None,
            grid: Grid::paper(),
            params: Params::default(),
            bisection_tol: 1e-4,
        }
    }

    /// The (model, set) pairs to run, validated.
    pub fn combos(&self) -> Result<Vec<(ModelKind, StrategySet)>, StudyError> {
        let mut out = Vec::new();
        for &kind in &self.models {
            match &self.sets {
                None => out.extend(StrategySet::for_model(kind).into_iter().map(|s| (kind, s))),
                Some(sets) => {
                    for &s in sets {
                        match s.check(kind) {
                            Ok(()) => out.push((kind, s)),
                            // An explicit set a model lacks is skipped for that model only.
                            Err(_) if self.models.len() > 1 => {}
                            Err(e) => return Err(e.into()),
                        }
                    }
                }
            }
        }
        if out.is_empty() {
            return Err(StudyError::Empty);
        }
        // Every run's result is kept for the maps and tables: bound the whole study, not only
        // each axis.
        let runs = out.len().saturating_mul(self.grid.len());
        if runs > MAX_RUNS {
            return Err(StudyError::TooManyRuns {
                runs,
                pairs: out.len(),
                points: self.grid.len(),
            });
        }
        Ok(out)
    }
}

/// Most runs one study may hold (each keeps its result for the maps and tables: a few hundred
/// bytes apiece, so about 1 GB at this bound).
pub const MAX_RUNS: usize = 4_000_000;

/// Why a study could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StudyError {
    /// Bad parameters.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A strategy the model cannot use.
    #[error(transparent)]
    Strategy(#[from] StrategyError),
    /// A run could not be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// Nothing to run.
    #[error("no (model, strategy) pair to run: none of the given strategies applies to the given models")]
    Empty,
    /// Bad bisection tolerance.
    #[error("bisection tolerance must be a positive finite number, got {0}")]
    Tolerance(f64),
    /// More runs than a study may hold.
    #[error("the study would have {runs} runs ({pairs} model and strategy pairs x {points} grid points), more than the {max} allowed: use a coarser grid or fewer models", max = MAX_RUNS)]
    TooManyRuns {
        /// Runs it would have.
        runs: usize,
        /// (model, set) pairs.
        pairs: usize,
        /// Grid points per pair.
        points: usize,
    },
}

/// One grid point of one (model, set).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Case {
    /// Model.
    pub model: ModelKind,
    /// Strategy set.
    pub set: StrategySet,
    /// Initial COM position, m.
    pub x0: f64,
    /// Initial COM velocity, m/s.
    pub xd0: f64,
}

/// A case and its result.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CaseResult {
    /// The case.
    pub case: Case,
    /// Its result.
    pub result: RunResult,
}

impl CaseResult {
    /// Time to recover or to fall, s (the horizon when neither).
    pub fn time(&self, horizon: f64) -> f64 {
        match self.result.outcome {
            Outcome::Recovered { time } | Outcome::Fallen { time, .. } => time,
            Outcome::Running => horizon,
        }
    }
}

/// Per (model, set): its map data, theory band and bisection.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Combo {
    /// Model.
    pub model: ModelKind,
    /// Strategy set.
    pub set: StrategySet,
    /// Recovered grid points.
    pub recovered: usize,
    /// Grid points.
    pub total: usize,
    /// Capture-point theory.
    pub band: Band,
    /// Largest recoverable velocity at x0 = 0.
    pub bisection: Bisection,
    /// Grid points where the run disagrees with an exact band.
    pub theory_mismatches: usize,
}

/// Everything the study produced.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyResults {
    /// Parameters used.
    pub params: Params,
    /// Grid used.
    pub grid: Grid,
    /// Every case, sorted by model, set, x0, xdot0.
    pub cases: Vec<CaseResult>,
    /// Per (model, set) summaries, in run order.
    pub combos: Vec<Combo>,
}

/// Told how far a long computation has come, from any thread (the `ipm` command draws a progress
/// bar from it; the library draws nothing).
pub trait Progress: Sync {
    /// The work has `total` items.
    fn start(&self, _total: u64) {}
    /// One more item is done.
    fn advance(&self) {}
    /// All items are done.
    fn finish(&self) {}
}

/// Progress nobody watches.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}

/// Runs the study.
pub fn run_study(cfg: &StudyConfig) -> Result<StudyResults, StudyError> {
    run_study_with(cfg, &NoProgress)
}

/// Runs the study, reporting each finished run and bisection to `progress`.
pub fn run_study_with(
    cfg: &StudyConfig,
    progress: &dyn Progress,
) -> Result<StudyResults, StudyError> {
    cfg.params.validate()?;
    if !(cfg.bisection_tol.is_finite() && cfg.bisection_tol > 0.0) {
        return Err(StudyError::Tolerance(cfg.bisection_tol));
    }
    let combos = cfg.combos()?;
    let (xs, vs) = (cfg.grid.x0.points(), cfg.grid.xd0.points());
    let cases: Vec<Case> = combos
        .iter()
        .flat_map(|&(model, set)| {
            let vs = &vs;
            xs.iter().flat_map(move |&x0| {
                vs.iter().map(move |&xd0| Case {
                    model,
                    set,
                    x0,
                    xd0,
                })
            })
        })
        .collect();
    progress.start((cases.len() + combos.len()) as u64);
    let p = cfg.params;
    let results: Result<Vec<CaseResult>, SetupError> = cases
        .par_iter()
        .map(|&case| {
            let result = run_case(case.model, &p, case.set, case.x0, case.xd0, &mut NoObserver)?;
            progress.advance();
            Ok(CaseResult { case, result })
        })
        .collect();
    let results = results?;
    let bisections: Result<Vec<Bisection>, SetupError> = combos
        .par_iter()
        .map(|&(model, set)| {
            let b = max_recoverable_velocity(model, set, &p, 0.0, cfg.bisection_tol);
            progress.advance();
            b
        })
        .collect();
    let bisections = bisections?;
    progress.finish();

    let per_combo = xs.len() * vs.len();
    let summaries = combos
        .iter()
        .zip(bisections)
        .enumerate()
        .map(|(i, (&(model, set), bisection))| {
            let rows = &results[i * per_combo..(i + 1) * per_combo];
            let band = band(model, set, &p);
            let theory_mismatches = if band.exact {
                rows.iter()
                    .filter(|r| r.result.recovered() != band.contains(r.case.x0, r.case.xd0))
                    .count()
            } else {
                0
            };
            Combo {
                model,
                set,
                recovered: rows.iter().filter(|r| r.result.recovered()).count(),
                total: rows.len(),
                band,
                bisection,
                theory_mismatches,
            }
        })
        .collect();
    Ok(StudyResults {
        params: p,
        grid: cfg.grid,
        cases: results,
        combos: summaries,
    })
}
