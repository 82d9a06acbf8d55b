//! No-step recovery strategies: which actuators a run may use, and the capture-point controller.
//!
//! A [`StrategySet`] names the actuators (ankle, hip, height and their combinations); the
//! controller in [`balance`] turns a model state into inputs within every limit. Without the
//! ankle the CoP stays at the ankle (no ankle torque). This module knows nothing about files.

pub mod balance;

use crate::models::ModelKind;
use serde::Serialize;
use std::fmt;
use std::str::FromStr;

/// A set of no-step strategies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct StrategySet {
    /// CoP modulation within the foot.
    pub ankle: bool,
    /// Flywheel (hip) torque.
    pub hip: bool,
    /// Vertical COM acceleration.
    pub height: bool,
}

/// An unknown strategy name, or one a model cannot use.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StrategyError {
    /// Not a strategy name.
    #[error("unknown strategy `{0}`; expected none, ankle, hip, height or a `+` combination such as ankle+hip")]
    Unknown(String),
    /// The model lacks an actuator the set needs.
    #[error("model {model} has no {actuator} actuator, so strategy `{set}` does not apply to it")]
    Unsupported {
        /// The model.
        model: ModelKind,
        /// The set.
        set: String,
        /// The missing actuator.
        actuator: &'static str,
    },
}

impl StrategySet {
    /// No strategy: CoP at the ankle, no flywheel torque, no height change.
    pub const NONE: StrategySet = StrategySet {
        ankle: false,
        hip: false,
        height: false,
    };
    /// Ankle alone.
    pub const ANKLE: StrategySet = StrategySet {
        ankle: true,
        hip: false,
        height: false,
    };

    /// All eight sets, "none" first, in a fixed order.
    pub fn all() -> Vec<StrategySet> {
        (0u8..8)
            .map(|b| StrategySet {
                ankle: b & 1 != 0,
                hip: b & 2 != 0,
                height: b & 4 != 0,
            })
            .collect()
    }

    /// Every set (except "none") that `model` can use.
    pub fn for_model(model: ModelKind) -> Vec<StrategySet> {
        Self::all()
            .into_iter()
            .filter(|s| *s != Self::NONE && s.check(model).is_ok())
            .collect()
    }

    /// Whether `model` has every actuator this set needs.
    pub fn check(&self, model: ModelKind) -> Result<(), StrategyError> {
        let caps = model.capabilities();
        let missing = if self.hip && !caps.flywheel {
            Some("flywheel (hip)")
        } else if self.height && !caps.height {
            Some("vertical (height)")
        } else {
            None
        };
        match missing {
            Some(actuator) => Err(StrategyError::Unsupported {
                model,
                set: self.to_string(),
                actuator,
            }),
            None => Ok(()),
        }
    }
}

impl fmt::Display for StrategySet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<&str> = [
            (self.ankle, "ankle"),
            (self.hip, "hip"),
            (self.height, "height"),
        ]
        .into_iter()
        .filter_map(|(on, name)| on.then_some(name))
        .collect();
        if parts.is_empty() {
            f.write_str("none")
        } else {
            f.write_str(&parts.join("+"))
        }
    }
}

impl FromStr for StrategySet {
    type Err = StrategyError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let text = s.trim().to_ascii_lowercase();
        if text == "none" {
            return Ok(Self::NONE);
        }
        let mut set = Self::NONE;
        for part in text.split('+') {
            let flag = match part.trim() {
                "ankle" => &mut set.ankle,
                "hip" => &mut set.hip,
                "height" => &mut set.height,
                _ => return Err(StrategyError::Unknown(s.to_string())),
            };
            if *flag {
                return Err(StrategyError::Unknown(s.to_string()));
            }
            *flag = true;
        }
        Ok(set)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_names_fail() {
        for set in StrategySet::all() {
            assert_eq!(set.to_string().parse::<StrategySet>().unwrap(), set);
        }
        assert!("ankle+ankle".parse::<StrategySet>().is_err());
        assert!("walk".parse::<StrategySet>().is_err());
        assert!("".parse::<StrategySet>().is_err());
    }

    #[test]
    fn sets_follow_model_actuators() {
        assert_eq!(
            StrategySet::for_model(ModelKind::Lipm),
            vec![StrategySet::ANKLE]
        );
        assert_eq!(StrategySet::for_model(ModelKind::Lippfm).len(), 3);
        assert_eq!(StrategySet::for_model(ModelKind::Elippfm).len(), 7);
        assert!(StrategySet {
            hip: true,
            ..StrategySet::NONE
        }
        .check(ModelKind::Ip)
        .is_err());
    }
}
