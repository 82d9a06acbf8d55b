//! The push-recovery study: every model and strategy set over a grid of initial conditions.
//!
//! The scenario is the paper's: single support, no stepping, the robot starts at `(x0, xdot0)`
//! (a push already applied) and must reach static balance. [`run_study`] runs the grid in
//! parallel (rayon) and bisects the largest recoverable velocity at `x0 = 0`; [`output`] writes
//! the maps, `runs.csv`/`runs.json`, `summary.md` and the bar chart. Results are sorted and
//! contain no timestamps, so the same arguments give the same bytes.

pub mod bisect;
pub mod figures;
pub mod grid;
pub mod output;
pub mod records;
pub mod runner;
pub mod summary;
pub mod theory;

pub use grid::{Axis, Grid, GridError};
pub use runner::{
    run_study, run_study_with, Case, CaseResult, Combo, NoProgress, Progress, StudyConfig,
    StudyError, StudyResults,
};
