//! Robot, limit, controller and simulation parameters: one flat table.
//!
//! Table 1 of the paper gives the masses, lengths and limits; every value the paper leaves out is
//! a named parameter here with a documented default (see `../shared/docs/paper-notes.md`, item 8).
//! The table [`PARAMS`] is the single source of truth: CLI overrides (`--param name=value`), the
//! FMU parameters, CSV columns and the summary all read it. This module owns validation and must
//! not know about files, FMI or the network.

use serde::Serialize;
use thiserror::Error;

/// A rejected parameter: names the culprit, the value given and what is allowed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    /// A value outside its documented range (or not finite).
    #[error("parameter `{name}` = {} is invalid: {allowed}", crate::text::number(*.value))]
    OutOfRange {
        /// Parameter name as in [`PARAMS`].
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// Human-readable allowed range.
        allowed: String,
    },
    /// A name that is not in [`PARAMS`].
    #[error("unknown parameter `{0}` (see `ipm params` for the list)")]
    Unknown(String),
    /// A `name=value` override that does not parse.
    #[error("cannot parse parameter override `{0}`: expected NAME=NUMBER")]
    Syntax(String),
    /// Values that are valid alone but inconsistent together.
    #[error("inconsistent parameters: {0}")]
    Inconsistent(String),
}

/// Whether the lower bound of a parameter is inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lower {
    /// `value >= min`.
    Inclusive,
    /// `value > min` (masses, lengths and steps that must be positive).
    Exclusive,
}

/// One row of the parameter table.
#[derive(Debug, Clone, Copy)]
pub struct ParamSpec {
    /// Structured name (`group.name`), used by the CLI, the FMU and the CSV header.
    pub name: &'static str,
    /// SI unit symbol, empty for dimensionless values.
    pub si_unit: &'static str,
    /// Default value.
    pub default: f64,
    /// Lower bound.
    pub min: f64,
    /// Whether `min` itself is allowed.
    pub lower: Lower,
    /// Upper bound (inclusive).
    pub max: f64,
    /// What the value means and where its default comes from.
    pub description: &'static str,
    get: fn(&Params) -> f64,
    set: fn(&mut Params, f64),
}

impl ParamSpec {
    /// Reads this parameter from `p`.
    pub fn get(&self, p: &Params) -> f64 {
        (self.get)(p)
    }

    /// Checks one value against this row's range.
    pub fn check(&self, value: f64) -> Result<(), ParamError> {
        let low_ok = match self.lower {
            Lower::Inclusive => value >= self.min,
            Lower::Exclusive => value > self.min,
        };
        if value.is_finite() && low_ok && value <= self.max {
            return Ok(());
        }
        let op = match self.lower {
            Lower::Inclusive => "<=",
            Lower::Exclusive => "<",
        };
        Err(ParamError::OutOfRange {
            name: self.name,
            value,
            allowed: format!(
                "must be a finite number with {} {op} value <= {} {}",
                crate::text::number(self.min),
                crate::text::number(self.max),
                self.si_unit
            ),
        })
    }
}

macro_rules! params {
    ($( $(#[$doc:meta])* $field:ident : $name:literal, $unit:literal, $default:expr, $min:expr, $lower:ident, $max:expr, $desc:literal; )*) => {
        /// Every parameter of a run; field docs give unit and meaning, [`PARAMS`] the ranges.
        #[derive(Debug, Clone, Copy, PartialEq, Serialize)]
        pub struct Params {
            $( $(#[$doc])* pub $field: f64, )*
        }

        impl Default for Params {
            fn default() -> Self {
                Self { $( $field: $default, )* }
            }
        }

        /// The parameter table, in a fixed order (CSV column order, FMU value references).
        pub const PARAMS: &[ParamSpec] = &[
            $( ParamSpec {
                name: $name,
                si_unit: $unit,
                default: $default,
                min: $min,
                lower: Lower::$lower,
                max: $max,
                description: $desc,
                get: |p| p.$field,
                set: |p, v| p.$field = v,
            }, )*
        ];
    };
}

params! {
    /// Upper-body (main) mass m_c in kg (Table 1).
    m_c: "robot.m_c", "kg", 7.0, 0.0, Exclusive, 1.0e4,
        "upper-body (main) mass m_c (Table 1)";
    /// Thigh mass m_1 in kg (Table 1); each leg.
    m_thigh: "robot.m_thigh", "kg", 1.5, 0.0, Inclusive, 1.0e4,
        "thigh mass m_1 of each leg (Table 1)";
    /// Shin mass m_2 in kg (Table 1); each leg.
    m_shin: "robot.m_shin", "kg", 1.5, 0.0, Inclusive, 1.0e4,
        "shin mass m_2 of each leg (Table 1)";
    /// Foot mass m_3 in kg (Table 1); each leg.
    m_foot: "robot.m_foot", "kg", 0.5, 0.0, Inclusive, 1.0e4,
        "foot mass m_3 of each leg (Table 1)";
    /// 1: lumped models (IP, LIPM, LIPPFM) carry m_c plus one leg's masses; 0: m_c only.
    lump_legs: "robot.lump_legs", "", 1.0, 0.0, Inclusive, 1.0,
        "1: the lumped mass m of IP, LIPM and LIPPFM (and the flywheel terms) is m_c plus one leg (10.5 kg by default); 0: m_c alone (not in the paper)";
    /// Height Z_c of the main mass above the ground in m (Table 1).
    zc: "robot.zc", "m", 0.45, 0.0, Exclusive, 10.0,
        "height Z_c of the (main) COM above the ground (Table 1)";
    /// Lowest COM height of the height strategy in m (Table 1).
    z_min: "robot.z_min", "m", 0.40, 0.0, Exclusive, 10.0,
        "lowest COM height the height strategy may reach (Table 1)";
    /// Highest COM height of the height strategy in m (Table 1).
    z_max: "robot.z_max", "m", 0.50, 0.0, Exclusive, 10.0,
        "highest COM height the height strategy may reach (Table 1)";
    /// Pendulum length L_0 in m: IP length, and the Enhanced LIPPFM's ankle-to-flywheel distance L.
    l0: "robot.l0", "m", 0.50, 0.0, Exclusive, 10.0,
        "pendulum length L_0 (Table 1): the IP's length and the Enhanced LIPPFM's ankle-to-flywheel distance L";
    /// Thigh length L_1 in m (Table 1).
    l_thigh: "robot.l_thigh", "m", 0.28, 0.0, Exclusive, 10.0,
        "thigh length L_1 (Table 1)";
    /// Shin length L_2 in m (Table 1).
    l_shin: "robot.l_shin", "m", 0.28, 0.0, Exclusive, 10.0,
        "shin length L_2 (Table 1)";
    /// Foot length delta in m (Table 1).
    foot_length: "robot.foot_length", "m", 0.10, 0.0, Exclusive, 10.0,
        "foot length delta (Table 1)";
    /// Distance from the heel to the ankle in m (not in the paper: the ankle sits mid-foot).
    ankle_from_heel: "robot.ankle_from_heel", "m", 0.05, 0.0, Inclusive, 10.0,
        "heel-to-ankle distance; the CoP range is [-ankle_from_heel, foot_length - ankle_from_heel] (not in the paper: ankle mid-foot)";
    /// Foot width in m for lateral motion (not in the paper).
    foot_width: "robot.foot_width", "m", 0.06, 0.0, Exclusive, 10.0,
        "foot width for lateral motion (not in the paper)";
    /// Flywheel (torso) inertia about its centre in kg m^2 (not in the paper).
    flywheel_inertia: "robot.flywheel_inertia", "kg.m2", 0.08, 0.0, Exclusive, 1.0e3,
        "flywheel (torso) inertia I_w about its centre: a 7 kg, 0.37 m torso as a rod, m h^2/12 (not in the paper)";
    /// Enhanced LIPPFM pendulum (stance leg) COM distance l from the ankle in m (not in the paper).
    pendulum_com: "robot.pendulum_com", "m", 0.25, 0.0, Inclusive, 10.0,
        "Enhanced LIPPFM: ankle-to-pendulum-COM distance l; the pendulum is the stance leg (not in the paper: L_0/2)";
    /// Enhanced LIPPFM pendulum inertia I_p about the ankle in kg m^2 (not in the paper).
    pendulum_inertia: "robot.pendulum_inertia", "kg.m2", 0.291_666_666_666_666_7, 0.0, Inclusive, 1.0e3,
        "Enhanced LIPPFM: pendulum inertia I_p about the ankle; a uniform 3.5 kg, 0.5 m rod about its end, m L_0^2/3 (not in the paper)";
    /// Height of the swing ankle above the ground while it is held, in m (not in the paper).
    swing_lift: "robot.swing_lift", "m", 0.05, 0.0, Inclusive, 10.0,
        "TMIPM/MMIPM: swing-ankle height above the ground, held during single support (not in the paper)";
    /// Horizontal swing-ankle position relative to the hip, in m (not in the paper).
    swing_foot_x: "robot.swing_foot_x", "m", 0.0, -10.0, Inclusive, 10.0,
        "TMIPM/MMIPM: swing-ankle x relative to the hip, held during single support; the hip sits at the main mass (not in the paper)";
    /// Gravity in m/s^2.
    g: "robot.g", "m/s2", 9.81, 0.0, Exclusive, 100.0,
        "gravitational acceleration";
    /// Flywheel (hip) torque limit in N m (Table 1).
    tau_max: "limits.tau_max", "N.m", 5.0, 0.0, Inclusive, 1.0e4,
        "flywheel (hip) torque limit, |tau_w| <= tau_max (Table 1, printed N/m)";
    /// Flywheel (hip) angle limit in rad (not in the paper).
    theta_max: "limits.theta_max", "rad", 0.6, 0.0, Inclusive, 3.1,
        "flywheel (hip) angle limit, |theta_w| <= theta_max (not in the paper: about 34 deg of hip pitch)";
    /// Vertical COM acceleration budget in m/s^2 (Table 1).
    zdd_max: "limits.zdd_max", "m/s2", 0.07, 0.0, Inclusive, 100.0,
        "vertical COM acceleration budget, |zdd| <= zdd_max (Table 1)";
    /// Gain k of the capture-point law: desired CMP = xi + k (xi - xi_ref).
    k_dcm: "control.k_dcm", "", 2.0, 0.0, Exclusive, 1.0e3,
        "capture-point feedback gain k: desired CMP = xi + k (xi - xi_ref)";
    /// Natural frequency of the flywheel's return to zero in rad/s.
    return_omega: "control.return_omega", "rad/s", 3.0, 0.0, Exclusive, 1.0e3,
        "natural frequency of the critically damped flywheel return to zero after recovery";
    /// Speed below which the COM, flywheel and height count as at rest.
    rest_tol: "control.rest_tol", "m/s", 1.0e-3, 0.0, Exclusive, 1.0,
        "rest tolerance: |xdot|, |zdot| (m/s) and |theta_w_dot| (rad/s) at or below it count as at rest";
    /// Internal RK4 step in s.
    dt: "sim.dt", "s", 1.0e-3, 1.0e-6, Inclusive, 0.1,
        "internal fixed RK4 step (1 kHz)";
    /// Horizon of a study run in s.
    horizon: "sim.horizon", "s", 10.0, 0.0, Exclusive, 1.0e4,
        "study run horizon: not recovered by then counts as not recovered";
}

impl Params {
    /// Sets a parameter by its table name, checking its range.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        let spec = PARAMS
            .iter()
            .find(|s| s.name == name || s.name.rsplit('.').next() == Some(name))
            .ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        spec.check(value)?;
        (spec.set)(self, value);
        Ok(())
    }

    /// Applies a `NAME=VALUE` override (`NAME` with or without its group prefix).
    pub fn apply_override(&mut self, text: &str) -> Result<(), ParamError> {
        let (name, value) = text
            .split_once('=')
            .ok_or_else(|| ParamError::Syntax(text.to_string()))?;
        let value: f64 = value
            .trim()
            .parse()
            .map_err(|_| ParamError::Syntax(text.to_string()))?;
        self.set(name.trim(), value)
    }

    /// Checks every range and the cross-parameter consistency rules.
    pub fn validate(&self) -> Result<(), ParamError> {
        for spec in PARAMS {
            spec.check(spec.get(self))?;
        }
        let bad = |msg: String| Err(ParamError::Inconsistent(msg));
        if !(self.z_min <= self.zc && self.zc <= self.z_max) {
            return bad(format!(
                "robot.z_min ({}) <= robot.zc ({}) <= robot.z_max ({}) does not hold",
                self.z_min, self.zc, self.z_max
            ));
        }
        if self.ankle_from_heel > self.foot_length {
            return bad(format!(
                "robot.ankle_from_heel ({}) exceeds robot.foot_length ({})",
                self.ankle_from_heel, self.foot_length
            ));
        }
        if self.pendulum_com > self.l0 {
            return bad(format!(
                "robot.pendulum_com ({}) exceeds robot.l0 ({})",
                self.pendulum_com, self.l0
            ));
        }
        if self.swing_lift >= self.zc {
            return bad(format!(
                "robot.swing_lift ({}) must be below the hip at robot.zc ({})",
                self.swing_lift, self.zc
            ));
        }
        let reach = (self.zc - self.swing_lift).hypot(self.swing_foot_x);
        if reach > self.l_thigh + self.l_shin {
            return bad(format!(
                "the held swing ankle is {reach:.4} m from the hip, beyond the leg length {} m",
                self.l_thigh + self.l_shin
            ));
        }
        if self.foot_length > self.l0.min(self.zc) {
            return bad(format!(
                "robot.foot_length ({}) must be shorter than the pendulum ({} m)",
                self.foot_length,
                self.l0.min(self.zc)
            ));
        }
        Ok(())
    }

    /// Mass of one leg (thigh + shin + foot) in kg.
    pub fn leg_mass(&self) -> f64 {
        self.m_thigh + self.m_shin + self.m_foot
    }

    /// Total robot mass of the multi-mass models, m_c plus one leg, in kg.
    pub fn total_mass(&self) -> f64 {
        self.m_c + self.leg_mass()
    }

    /// The mass m of the lumped models and of the flywheel terms, in kg.
    pub fn lumped_mass(&self) -> f64 {
        if self.lump_legs >= 0.5 {
            self.total_mass()
        } else {
            self.m_c
        }
    }

    /// Rearmost CoP position in m, stance-ankle frame.
    pub fn cop_min(&self) -> f64 {
        -self.ankle_from_heel
    }

    /// Foremost CoP position in m, stance-ankle frame.
    pub fn cop_max(&self) -> f64 {
        self.foot_length - self.ankle_from_heel
    }

    /// Centre of the foot in m, stance-ankle frame: where recovery brings the capture point.
    pub fn foot_centre(&self) -> f64 {
        0.5 * (self.cop_min() + self.cop_max())
    }

    /// `(name, value)` pairs in table order, for records.
    pub fn entries(&self) -> Vec<(&'static str, f64)> {
        PARAMS.iter().map(|s| (s.name, s.get(self))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_in_table_order() {
        let p = Params::default();
        p.validate().unwrap();
        assert_eq!(p.entries().len(), PARAMS.len());
        for spec in PARAMS {
            assert_eq!(spec.get(&p), spec.default, "{}", spec.name);
        }
    }

    #[test]
    fn bad_values_name_the_parameter() {
        let mut p = Params::default();
        for (name, v) in [
            ("robot.m_c", -1.0),
            ("m_c", f64::NAN),
            ("zc", 0.0),
            ("foot_length", 0.0),
        ] {
            let err = p.set(name, v).unwrap_err().to_string();
            assert!(err.contains(name.rsplit('.').next().unwrap()), "{err}");
        }
        assert!(matches!(p.set("nope", 1.0), Err(ParamError::Unknown(_))));
        assert!(matches!(p.apply_override("zc"), Err(ParamError::Syntax(_))));
        assert!(matches!(
            p.apply_override("zc=abc"),
            Err(ParamError::Syntax(_))
        ));
        p.apply_override("zc=0.47").unwrap();
        assert_eq!(p.zc, 0.47);
        p.zc = 0.6;
        assert!(matches!(p.validate(), Err(ParamError::Inconsistent(_))));
    }
}
