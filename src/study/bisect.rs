//! Largest recoverable initial velocity at a fixed `x0`, by bisection.

use serde::Serialize;

use super::theory::band;
use crate::models::ModelKind;
use crate::params::Params;
use crate::run::{run_case, NoObserver, SetupError};
use crate::strategy::StrategySet;

/// Upper end of the velocity search, m/s.
const V_SEARCH_MAX: f64 = 5.0;

/// A bisection result.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bisection {
    /// Position the search ran at, m.
    pub x0: f64,
    /// Largest velocity found recoverable, m/s (`None` if even zero velocity falls).
    pub recovered: Option<f64>,
    /// Smallest velocity found not recoverable, m/s (`None` if the search maximum recovers).
    pub fallen: Option<f64>,
    /// Closed-form value from capture-point theory, m/s.
    pub theory: f64,
    /// Whether the theory value is exact for this model and set.
    pub theory_exact: bool,
    /// Runs it took.
    pub runs: u32,
}

impl Bisection {
    /// The estimate: midpoint of the bracket.
    pub fn estimate(&self) -> Option<f64> {
        match (self.recovered, self.fallen) {
            (Some(a), Some(b)) => Some(0.5 * (a + b)),
            _ => None,
        }
    }
}

/// Bisects `xdot0 >= 0` at `x0` until the bracket is narrower than `tol` m/s. Assumes
/// recoverability is monotone in the velocity, which holds for these stabilising controllers.
pub fn max_recoverable_velocity(
    kind: ModelKind,
    set: StrategySet,
    p: &Params,
    x0: f64,
    tol: f64,
) -> Result<Bisection, SetupError> {
    let b = band(kind, set, p);
    let mut runs = 0u32;
    let mut ok = |v: f64| -> Result<bool, SetupError> {
        runs += 1;
        Ok(run_case(kind, p, set, x0, v, &mut NoObserver)?.recovered())
    };
    let (mut lo, mut hi) = (0.0, V_SEARCH_MAX);
    let result = if !ok(lo)? {
        (None, Some(lo))
    } else if ok(hi)? {
        (Some(hi), None)
    } else {
        while hi - lo > tol {
            let mid = 0.5 * (lo + hi);
            // A tolerance below the float spacing would never be met: stop at adjacent floats.
            if mid <= lo || mid >= hi {
                break;
            }
            if ok(mid)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        (Some(lo), Some(hi))
    };
    Ok(Bisection {
        x0,
        recovered: result.0,
        fallen: result.1,
        theory: b.max_velocity(x0).max(0.0),
        theory_exact: b.exact,
        runs,
    })
}
