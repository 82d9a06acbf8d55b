//! The grid of initial conditions: `x0` and `xdot0` axes with validated steps.

use serde::Serialize;

/// A rejected grid axis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    /// Step not positive or not finite.
    #[error(
        "grid step for {axis} must be a positive finite number, got {}",
        crate::text::number(*.step)
    )]
    Step {
        /// Axis name.
        axis: &'static str,
        /// Step given.
        step: f64,
    },
    /// Bounds not finite or reversed.
    #[error(
        "grid bounds for {axis} must be finite with min <= max, got [{}, {}]",
        crate::text::number(*.min),
        crate::text::number(*.max)
    )]
    Bounds {
        /// Axis name.
        axis: &'static str,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// More points than a study should hold.
    #[error(
        "grid axis {axis} would have {} points (at most 100000)",
        crate::text::number(*.count)
    )]
    TooLarge {
        /// Axis name.
        axis: &'static str,
        /// Points it would have.
        count: f64,
    },
}

/// One axis: points `min + i step` for `i = 0..=n` up to `max` (within 1e-9 of a step).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Axis {
    /// Axis name for messages.
    pub name: &'static str,
    /// First point.
    pub min: f64,
    /// Last point (inclusive).
    pub max: f64,
    /// Spacing.
    pub step: f64,
}

impl Axis {
    /// Validates and builds an axis.
    pub fn new(name: &'static str, min: f64, max: f64, step: f64) -> Result<Self, GridError> {
        if !(step.is_finite() && step > 0.0) {
            return Err(GridError::Step { axis: name, step });
        }
        if !(min.is_finite() && max.is_finite() && min <= max) {
            return Err(GridError::Bounds {
                axis: name,
                min,
                max,
            });
        }
        let count = ((max - min) / step + 1e-9).floor() + 1.0;
        if count > 100_000.0 {
            return Err(GridError::TooLarge { axis: name, count });
        }
        Ok(Self {
            name,
            min,
            max,
            step,
        })
    }

    /// The points, computed as `min + i step` (no accumulated rounding), cleaned of `-0.0`
    /// and of ulp noise at multiples of 1e-12.
    pub fn points(&self) -> Vec<f64> {
        let n = ((self.max - self.min) / self.step + 1e-9).floor() as usize;
        (0..=n)
            .map(|i| {
                let v = self.min + i as f64 * self.step;
                let r = (v * 1e12).round() / 1e12;
                if r == 0.0 {
                    0.0
                } else {
                    r
                }
            })
            .collect()
    }
}

/// The study grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Grid {
    /// Initial COM position axis, m.
    pub x0: Axis,
    /// Initial COM velocity axis, m/s.
    pub xd0: Axis,
}

impl Grid {
    /// The paper's grid: x0 in [-0.2, 0.2] step 0.02 m, xdot0 in [-0.5, 0.5] step 0.1 m/s.
    pub fn paper() -> Self {
        Self {
            x0: Axis {
                name: "x0",
                min: -0.2,
                max: 0.2,
                step: 0.02,
            },
            xd0: Axis {
                name: "xdot0",
                min: -0.5,
                max: 0.5,
                step: 0.1,
            },
        }
    }

    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.x0.points().len() * self.xd0.points().len()
    }

    /// Whether the grid is empty (never, once validated).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_grid_has_231_points() {
        let g = Grid::paper();
        assert_eq!(g.x0.points().len(), 21);
        assert_eq!(g.xd0.points().len(), 11);
        assert_eq!(g.len(), 231);
        assert_eq!(g.x0.points()[10], 0.0);
        assert_eq!(g.xd0.points()[8], 0.3);
    }

    #[test]
    fn bad_axes_are_rejected() {
        assert!(matches!(
            Axis::new("x0", 0.0, 1.0, 0.0),
            Err(GridError::Step { .. })
        ));
        assert!(matches!(
            Axis::new("x0", 0.0, 1.0, f64::NAN),
            Err(GridError::Step { .. })
        ));
        assert!(matches!(
            Axis::new("x0", 1.0, 0.0, 0.1),
            Err(GridError::Bounds { .. })
        ));
        assert!(matches!(
            Axis::new("x0", 0.0, 1.0, 1e-9),
            Err(GridError::TooLarge { .. })
        ));
    }
}
