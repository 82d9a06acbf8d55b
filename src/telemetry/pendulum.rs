//! The pendulum drawn in 3D by both recordings (Rerun's `/world`, MCAP's Foxglove scene): the
//! columns of a state batch it is drawn from and the rows that become poses.
//!
//! Frame: x forward, z up, sagittal plane y = 0; the ankle at the origin. The leg is the line
//! ankle -> COM; the CoP (`zmp`) and the capture point (`cp`) lie on the ground.

use super::format::StateBatch;

/// Simulation time between two drawn poses, s: 100 poses per simulated second are smooth to
/// watch and a tenth of the samples of a 1 kHz run.
pub const POSE_EVERY: f64 = 0.01;

/// Colour of the CoP on the ground (orange), in both recordings.
pub const COP_RGB: [u8; 3] = [230, 120, 20];
/// Colour of the capture point on the ground (blue), in both recordings.
pub const CP_RGB: [u8; 3] = [30, 120, 230];

/// Columns of a batch the pendulum is drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PendulumColumns {
    /// `com.x`.
    pub x: usize,
    /// `com.z`.
    pub z: usize,
    /// `zmp`, if streamed.
    pub zmp: Option<usize>,
    /// `cp`, if streamed.
    pub cp: Option<usize>,
}

impl PendulumColumns {
    /// The columns of `b`, or `None` if it lacks `com.x` or `com.z` (nothing to draw).
    pub fn of(b: &StateBatch) -> Option<Self> {
        let col = |name: &str| b.signals.iter().position(|s| s.name == name);
        Some(Self {
            x: col("com.x")?,
            z: col("com.z")?,
            zmp: col("zmp"),
            cp: col("cp"),
        })
    }
}

/// Rows of `times` drawn as poses: the first at or after `*last + POSE_EVERY`, then every
/// [`POSE_EVERY`]; `*last` becomes the time of the last row taken (start with
/// `f64::NEG_INFINITY`). Times a hair early by rounding (1e-12 s) still count.
pub fn pose_rows(times: &[f64], last: &mut f64) -> Vec<usize> {
    let mut rows = Vec::new();
    for (r, &t) in times.iter().enumerate() {
        if t >= *last + POSE_EVERY - 1e-12 {
            *last = t;
            rows.push(r);
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::telemetry::format::Signal;

    #[test]
    fn poses_are_taken_every_ten_milliseconds_across_batches() {
        let times: Vec<f64> = (0..25).map(|k| k as f64 * 1e-3).collect();
        let mut last = f64::NEG_INFINITY;
        assert_eq!(pose_rows(&times[..15], &mut last), vec![0, 10]);
        // The next batch goes on where the first stopped: 0.020 s is its sixth row.
        assert_eq!(pose_rows(&times[15..], &mut last), vec![5]);
        assert_eq!(last, times[20]);
    }

    #[test]
    fn a_batch_without_com_height_draws_nothing() {
        let batch = |names: &[&str]| StateBatch {
            run: "r".into(),
            unit: "u".into(),
            seq: 0,
            signals: names.iter().map(|n| Signal::new(*n, "m")).collect(),
            time: vec![],
            values: vec![vec![]; names.len()],
        };
        assert_eq!(PendulumColumns::of(&batch(&["com.x", "cp"])), None);
        assert_eq!(
            PendulumColumns::of(&batch(&["cp", "com.z", "com.x"])),
            Some(PendulumColumns {
                x: 2,
                z: 1,
                zmp: None,
                cp: Some(0)
            })
        );
    }
}
