//! Engine configuration: the walking engine's own parameters, next to the core [`Params`].
//!
//! Values the paper does not give are named here with documented defaults, chosen for the
//! Table 1 robot (COM at 0.45 m, 0.10 m x 0.06 m feet, 0.28 m thigh and shin). Lengths in m,
//! times in s. [`EngineConfig::validate`] checks every range; the engine refuses an invalid one.

use super::estimator::EstimatorConfig;
use super::footsteps::{Step, StepLimits};
use super::recovery::RecoverySet;
use crate::models::ModelKind;
use crate::params::Params;

// The codes are stable: variable tables and saved states use them.
crate::codec::stable_codes! {
    /// Where the plant lives.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum PlantKind {
        /// One core model per axis inside the engine.
        Internal = 0,
        /// Outside: its state is set with `set_plant_state`, the engine sends `PlantCommand`s.
        External = 1,
    }
}

/// Walking-engine parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineConfig {
    /// Balance model of the plant and of the controller's LIPM view.
    pub model: ModelKind,
    /// Internal or external plant.
    pub plant: PlantKind,
    /// Recovery strategies allowed.
    pub recovery: RecoverySet,
    /// Default single-support duration `T_ss`, s.
    pub t_ss: f64,
    /// Default double-support duration `T_ds`, s.
    pub t_ds: f64,
    /// Initialize duration (COM onto the first support foot), s.
    pub t_init: f64,
    /// Peak swing-foot height, m.
    pub step_height: f64,
    /// Nominal lateral distance between the feet centres (ankles), m.
    pub foot_separation: f64,
    /// Lateral offset of each hip joint from the pelvis centre (the COM), m.
    pub hip_offset: f64,
    /// Largest commanded `|L_sx|`, m.
    pub max_step_x: f64,
    /// Largest commanded `|L_sy|`, m.
    pub max_step_y: f64,
    /// Smallest lateral distance between consecutive footholds, m.
    pub min_foot_distance: f64,
    /// Largest lateral distance between consecutive footholds, m.
    pub max_foot_distance: f64,
    /// Largest forward/backward reach of a recovery step from the stance ankle, m.
    pub max_recovery_x: f64,
    /// Allowed `T_ss` range, s.
    pub t_ss_min: f64,
    /// Allowed `T_ss` range, s.
    pub t_ss_max: f64,
    /// Allowed `T_ds` range, s.
    pub t_ds_min: f64,
    /// Allowed `T_ds` range, s.
    pub t_ds_max: f64,
    /// Preview-control step (a whole number of engine steps is expected), s.
    pub preview_dt: f64,
    /// Preview horizon, s (at least 1.0).
    pub preview_horizon: f64,
    /// Preview weight on the ZMP error.
    pub preview_qe: f64,
    /// Preview weight on the jerk increment.
    pub preview_r: f64,
    /// Predicted touch-down capture-point error (m) above which the step strategy re-aims.
    pub step_threshold: f64,
    /// No re-aiming when less than this single-support time is left, s.
    pub min_retarget_time: f64,
    /// Fallen when the COM ground projection is farther than this from the support polygon, m.
    pub fall_distance: f64,
    /// Whether the controller sees the estimator's output (else the true state).
    pub estimator: bool,
    /// Seed of the sensor noise.
    pub noise_seed: u64,
    /// IMU acceleration noise, m/s^2.
    pub accel_noise: f64,
    /// Encoder noise, rad.
    pub encoder_noise: f64,
    /// Largest knee flexion of the IK, rad.
    pub knee_max: f64,
    /// Largest |hip roll| of the IK, rad.
    pub roll_max: f64,
}

impl Default for EngineConfig {
    fn default() -> Self {
        Self {
            model: ModelKind::Lippfm,
            plant: PlantKind::Internal,
            recovery: RecoverySet::ALL,
            t_ss: 0.3,
            t_ds: 0.1,
            t_init: 0.5,
            step_height: 0.03,
            foot_separation: 0.10,
            hip_offset: 0.05,
            max_step_x: 0.10,
            max_step_y: 0.03,
            min_foot_distance: 0.07,
            max_foot_distance: 0.20,
            max_recovery_x: 0.16,
            t_ss_min: 0.1,
            t_ss_max: 2.0,
            t_ds_min: 0.02,
            t_ds_max: 1.0,
            preview_dt: 0.005,
            preview_horizon: 1.2,
            preview_qe: 1.0,
            preview_r: 1e-6,
            step_threshold: 0.005,
            min_retarget_time: 0.05,
            fall_distance: 0.15,
            estimator: true,
            noise_seed: 0x1234_5678,
            accel_noise: 0.05,
            encoder_noise: 2e-4,
            knee_max: 2.5,
            roll_max: 0.8,
        }
    }
}

/// A configuration value out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "engine setting `{name}` = {} is invalid: {allowed}",
    crate::text::number(*.value)
)]
pub struct ConfigError {
    /// Setting name.
    pub name: &'static str,
    /// Value given.
    pub value: f64,
    /// What is allowed.
    pub allowed: &'static str,
}

impl EngineConfig {
    /// Checks ranges and consistency (with the core parameters for the foot size).
    pub fn validate(&self, p: &Params) -> Result<(), ConfigError> {
        let positive: [(&'static str, f64); 14] = [
            ("t_ss_min", self.t_ss_min),
            ("t_ds_min", self.t_ds_min),
            ("t_init", self.t_init),
            ("foot_separation", self.foot_separation),
            ("min_foot_distance", self.min_foot_distance),
            ("max_foot_distance", self.max_foot_distance),
            ("preview_dt", self.preview_dt),
            ("preview_qe", self.preview_qe),
            ("preview_r", self.preview_r),
            ("step_threshold", self.step_threshold),
            ("fall_distance", self.fall_distance),
            ("knee_max", self.knee_max),
            ("roll_max", self.roll_max),
            ("max_recovery_x", self.max_recovery_x),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ConfigError {
                    name,
                    value,
                    allowed: "a finite number > 0",
                });
            }
        }
        let non_negative: [(&'static str, f64); 7] = [
            ("step_height", self.step_height),
            ("hip_offset", self.hip_offset),
            ("max_step_x", self.max_step_x),
            ("max_step_y", self.max_step_y),
            ("min_retarget_time", self.min_retarget_time),
            ("accel_noise", self.accel_noise),
            ("encoder_noise", self.encoder_noise),
        ];
        for (name, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ConfigError {
                    name,
                    value,
                    allowed: "a finite number >= 0",
                });
            }
        }
        let bad = |name, value, allowed| {
            Err(ConfigError {
                name,
                value,
                allowed,
            })
        };
        if !(self.preview_horizon.is_finite()
            && self.preview_horizon >= 1.0
            && self.preview_horizon <= 10.0)
        {
            return bad(
                "preview_horizon",
                self.preview_horizon,
                "between 1.0 and 10.0 s",
            );
        }
        if self.preview_dt < p.dt * (1.0 - 1e-9) || self.preview_dt > 0.05 {
            return bad("preview_dt", self.preview_dt, "between sim.dt and 0.05 s");
        }
        if !(self.t_ss_max >= self.t_ss_min && self.t_ss_max.is_finite()) {
            return bad("t_ss_max", self.t_ss_max, "finite and >= t_ss_min");
        }
        if !(self.t_ds_max >= self.t_ds_min && self.t_ds_max.is_finite()) {
            return bad("t_ds_max", self.t_ds_max, "finite and >= t_ds_min");
        }
        if !(self.t_ss >= self.t_ss_min && self.t_ss <= self.t_ss_max) {
            return bad("t_ss", self.t_ss, "within [t_ss_min, t_ss_max]");
        }
        if !(self.t_ds >= self.t_ds_min && self.t_ds <= self.t_ds_max) {
            return bad("t_ds", self.t_ds, "within [t_ds_min, t_ds_max]");
        }
        if self.min_foot_distance < p.foot_width {
            return bad(
                "min_foot_distance",
                self.min_foot_distance,
                "at least robot.foot_width (feet must not overlap)",
            );
        }
        if !(self.foot_separation >= self.min_foot_distance
            && self.foot_separation <= self.max_foot_distance)
        {
            return bad(
                "foot_separation",
                self.foot_separation,
                "within [min_foot_distance, max_foot_distance]",
            );
        }
        if self.t_ds_min < p.dt {
            return bad("t_ds_min", self.t_ds_min, "at least sim.dt");
        }
        Ok(())
    }

    /// The step limits.
    pub fn limits(&self) -> StepLimits {
        StepLimits {
            max_step_x: self.max_step_x,
            max_step_y: self.max_step_y,
            min_foot_distance: self.min_foot_distance,
            max_foot_distance: self.max_foot_distance,
            max_recovery_x: self.max_recovery_x,
            t_ss_range: (self.t_ss_min, self.t_ss_max),
            t_ds_range: (self.t_ds_min, self.t_ds_max),
        }
    }

    /// The default step: in place, default timing.
    pub fn default_step(&self) -> Step {
        Step {
            l_sx: 0.0,
            l_sy: 0.0,
            t_ss: self.t_ss,
            t_ds: self.t_ds,
        }
    }

    /// The estimator's noise settings; the position noise follows from the encoder noise
    /// through a leg of length `L_1 + L_2`.
    pub fn estimator_config(&self, p: &Params) -> EstimatorConfig {
        EstimatorConfig {
            accel_noise: self.accel_noise.max(1e-3),
            encoder_noise: self.encoder_noise,
            position_noise: (self.encoder_noise * (p.l_thigh + p.l_shin) * 2.0).max(1e-5),
        }
    }
}
