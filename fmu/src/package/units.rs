//! SI unit definitions for modelDescription.xml: each unit symbol of the variable tables with its
//! exponents of the SI base units (FMI 2.0 `<BaseUnit>`), so tools can check and convert units.

/// Exponents of one unit in the SI base units FMI 2.0 names (kg, m, s, rad); the others
/// (A, K, mol, cd) never occur in the balance models.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BaseUnit {
    /// Exponent of kg.
    pub kg: i8,
    /// Exponent of m.
    pub m: i8,
    /// Exponent of s.
    pub s: i8,
    /// Exponent of rad.
    pub rad: i8,
}

/// A display unit of a unit: `display = factor * value`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisplayUnit {
    /// Display unit symbol.
    pub name: &'static str,
    /// Factor from the unit to the display unit.
    pub factor: f64,
}

const DEG_PER_RAD: f64 = 180.0 / std::f64::consts::PI;

/// Every unit symbol the variable tables may use, with its base-unit exponents and display units.
pub const UNITS: &[(&str, BaseUnit, &[DisplayUnit])] = &[
    (
        "m",
        BaseUnit {
            kg: 0,
            m: 1,
            s: 0,
            rad: 0,
        },
        &[],
    ),
    (
        "m/s",
        BaseUnit {
            kg: 0,
            m: 1,
            s: -1,
            rad: 0,
        },
        &[],
    ),
    (
        "m/s2",
        BaseUnit {
            kg: 0,
            m: 1,
            s: -2,
            rad: 0,
        },
        &[],
    ),
    (
        "rad",
        BaseUnit {
            kg: 0,
            m: 0,
            s: 0,
            rad: 1,
        },
        &[DisplayUnit {
            name: "deg",
            factor: DEG_PER_RAD,
        }],
    ),
    (
        "rad/s",
        BaseUnit {
            kg: 0,
            m: 0,
            s: -1,
            rad: 1,
        },
        &[DisplayUnit {
            name: "deg/s",
            factor: DEG_PER_RAD,
        }],
    ),
    (
        "N",
        BaseUnit {
            kg: 1,
            m: 1,
            s: -2,
            rad: 0,
        },
        &[],
    ),
    (
        "N.m",
        BaseUnit {
            kg: 1,
            m: 2,
            s: -2,
            rad: 0,
        },
        &[],
    ),
    (
        "kg",
        BaseUnit {
            kg: 1,
            m: 0,
            s: 0,
            rad: 0,
        },
        &[],
    ),
    (
        "kg.m2",
        BaseUnit {
            kg: 1,
            m: 2,
            s: 0,
            rad: 0,
        },
        &[],
    ),
    (
        "s",
        BaseUnit {
            kg: 0,
            m: 0,
            s: 1,
            rad: 0,
        },
        &[],
    ),
];

/// The base-unit exponents and display units of a unit symbol, if it is known.
pub fn lookup(symbol: &str) -> Option<(BaseUnit, &'static [DisplayUnit])> {
    UNITS
        .iter()
        .find(|(name, _, _)| *name == symbol)
        .map(|(_, base, display)| (*base, *display))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipm::models::ModelKind;
    use ipm::unit::model_variables;

    #[test]
    fn every_table_unit_has_si_exponents() {
        for kind in ModelKind::ALL {
            for v in model_variables(kind) {
                assert!(
                    v.si_unit.is_empty() || lookup(v.si_unit).is_some(),
                    "{kind}: {} has unit {}",
                    v.name,
                    v.si_unit
                );
            }
        }
        for v in ipm::engine::unit::engine_variables() {
            assert!(
                v.si_unit.is_empty() || lookup(v.si_unit).is_some(),
                "engine: {} has unit {}",
                v.name,
                v.si_unit
            );
        }
    }

    #[test]
    fn newton_metre_is_kg_m2_per_s2() {
        assert_eq!(
            lookup("N.m").map(|u| u.0),
            Some(BaseUnit {
                kg: 1,
                m: 2,
                s: -2,
                rad: 0
            })
        );
        assert!(lookup("furlong").is_none());
    }
}
