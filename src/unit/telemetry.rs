//! The `telemetry.*` parameters every FMU has, declared once for all units: the rows of the
//! variable tables ([`telemetry_variables`]) and the values they hold ([`TelemetrySettings`]).
//!
//! They are wiring, not simulation: they say whether and where an FMU instance streams its
//! outputs over Zenoh, and nothing the unit computes depends on them. So the simulation units
//! carry the rows in their tables (the modelDescription.xml, the FMU's value-reference dispatch
//! and the docs derive from them) but do not hold the values: the FMU instance does, like its
//! logger settings, outside the FMU state. Nothing here knows Zenoh; the checks are plain text
//! rules (the FMU passes the values to `ipm::telemetry::Publisher`, which checks again).

use super::{Causality, Initial, Start, VarType, Variability, Variable};

/// Which telemetry parameter a row is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TelemetryField {
    /// `telemetry.enabled` (Boolean): stream or not.
    Enabled,
    /// `telemetry.endpoint` (String): the Zenoh endpoint to connect to.
    Endpoint,
    /// `telemetry.run` (String): the run id, a key chunk.
    Run,
    /// `telemetry.unit` (String): the unit name, a key chunk; empty means the instance name.
    Unit,
    /// `telemetry.wait` (Real, s): how long the start waits for a recorder to subscribe.
    Wait,
}

/// The value reference of every telemetry row (one per type; references are type-scoped, and
/// no unit uses 900 and above).
pub const TELEMETRY_VR: u32 = 900;

/// Default of `telemetry.endpoint`: where `ipm record` listens by default (loopback only).
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";
/// Default of `telemetry.run`.
pub const DEFAULT_RUN: &str = "fmu";
/// Default of `telemetry.wait`, s.
pub const DEFAULT_WAIT: f64 = 2.0;
/// Largest `telemetry.wait`, s.
pub const MAX_WAIT: f64 = 60.0;

/// How a telemetry row is read and written in [`TelemetrySettings`]; the FMI type follows from
/// the variant.
#[derive(Clone, Copy)]
enum Setting {
    /// A Boolean.
    Flag {
        /// Reads the value.
        get: fn(&TelemetrySettings) -> bool,
        /// Writes the value.
        set: fn(&mut TelemetrySettings, bool),
    },
    /// A String, written once `check` accepts it (else `check` says what is allowed).
    Text {
        /// Where the value is held.
        held: fn(&mut TelemetrySettings) -> &mut String,
        /// Reads the value.
        get: fn(&TelemetrySettings) -> &str,
        /// Why a value is refused, if it is.
        check: fn(&str) -> Result<(), &'static str>,
    },
    /// A Real number of seconds within the row's range.
    Seconds {
        /// Reads the value.
        get: fn(&TelemetrySettings) -> f64,
        /// Writes a checked value.
        set: fn(&mut TelemetrySettings, f64),
        /// What is allowed (the range, in words).
        rule: &'static str,
    },
}

/// One telemetry row: which parameter, name, value reference, start, unit, description, the
/// allowed range of a Real, and how the value is held.
struct Row {
    field: TelemetryField,
    name: &'static str,
    vr: u32,
    start: Start,
    unit: &'static str,
    description: &'static str,
    range: Option<(f64, f64)>,
    setting: Setting,
}

/// The telemetry rows, in the order of [`TelemetryField`] (one source for the tables, the
/// dispatch and the checks).
const ROWS: [Row; 5] = [
    Row {
        field: TelemetryField::Enabled,
        name: "telemetry.enabled",
        vr: TELEMETRY_VR,
        start: Start::Boolean(Some(false)),
        unit: "",
        description: "true: stream every Real output over Zenoh at the start and after every step (off by default; never fails or blocks a step, samples that cannot be sent are counted and reported at fmi2Terminate)",
        range: None,
        setting: Setting::Flag {
            get: |s| s.enabled,
            set: |s, v| s.enabled = v,
        },
    },
    Row {
        field: TelemetryField::Endpoint,
        name: "telemetry.endpoint",
        vr: TELEMETRY_VR,
        start: Start::String(Some(DEFAULT_ENDPOINT)),
        unit: "",
        description: "Zenoh endpoint to connect to, tcp/HOST:PORT (the default is where `ipm record` listens)",
        range: None,
        setting: Setting::Text {
            held: |s| &mut s.endpoint,
            get: |s| &s.endpoint,
            check: |v| {
                if is_tcp_endpoint(v) {
                    Ok(())
                } else {
                    Err("must be tcp/HOST:PORT, e.g. tcp/127.0.0.1:7447 (TCP is the only transport of the FMU)")
                }
            },
        },
    },
    Row {
        field: TelemetryField::Run,
        name: "telemetry.run",
        vr: TELEMETRY_VR + 1,
        start: Start::String(Some(DEFAULT_RUN)),
        unit: "",
        description: "run id of the key ipm/<run>/<unit>/...: non-empty, none of / * $ ? # or spaces",
        range: None,
        setting: Setting::Text {
            held: |s| &mut s.run,
            get: |s| &s.run,
            check: |v| {
                if is_key_chunk(v) {
                    Ok(())
                } else {
                    Err("must be a key chunk: non-empty, none of / * $ ? # or spaces")
                }
            },
        },
    },
    Row {
        field: TelemetryField::Unit,
        name: "telemetry.unit",
        vr: TELEMETRY_VR + 2,
        start: Start::String(Some("")),
        unit: "",
        description: "unit name of the key ipm/<run>/<unit>/...; empty: the FMI instance name (characters a key cannot hold become _)",
        range: None,
        setting: Setting::Text {
            held: |s| &mut s.unit,
            get: |s| &s.unit,
            check: |v| {
                if v.is_empty() || is_key_chunk(v) {
                    Ok(())
                } else {
                    Err("must be empty (the instance name) or a key chunk: none of / * $ ? # or spaces")
                }
            },
        },
    },
    Row {
        field: TelemetryField::Wait,
        name: "telemetry.wait",
        vr: TELEMETRY_VR,
        start: Start::Real(Some(DEFAULT_WAIT)),
        unit: "s",
        description: "at fmi2ExitInitializationMode, wait up to this long for a recorder to subscribe (so the first samples are not lost); streaming starts anyway",
        range: Some((0.0, MAX_WAIT)),
        setting: Setting::Seconds {
            get: |s| s.wait,
            set: |s, v| s.wait = v,
            rule: "must be a finite number of seconds in [0, 60]",
        },
    },
];

/// The row of `field` ([`ROWS`] is in the order of the fields; a test checks it).
fn row(field: TelemetryField) -> &'static Row {
    &ROWS[field as usize]
}

/// The telemetry rows of a variable table, each bound to `bind(field)`. Parameters, fixed:
/// settable before the end of initialisation only.
pub fn telemetry_variables<B>(bind: impl Fn(TelemetryField) -> B) -> Vec<Variable<B>> {
    ROWS.iter()
        .map(|r| Variable {
            name: r.name.to_string(),
            vr: r.vr,
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            initial: Initial::Exact,
            start: r.start.clone(),
            si_unit: r.unit,
            description: r.description.to_string(),
            min: r.range.map(|(lo, _)| lo),
            max: r.range.map(|(_, hi)| hi),
            nominal: None,
            binding: bind(r.field),
            depends_on: Vec::new(),
        })
        .collect()
}

/// The telemetry parameter of type `t` with reference `vr`, if it is one.
#[inline]
pub fn telemetry_field(t: VarType, vr: u32) -> Option<TelemetryField> {
    if vr < TELEMETRY_VR {
        return None;
    }
    ROWS.iter()
        .find(|r| r.vr == vr && r.start.var_type() == t)
        .map(|r| r.field)
}

/// The name of a telemetry parameter.
pub fn telemetry_name(field: TelemetryField) -> &'static str {
    row(field).name
}

/// A telemetry value that is refused: names the parameter, the value and the rule.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{name}` = \"{value}\" is invalid: {rule}")]
pub struct TelemetrySettingError {
    /// The parameter.
    pub name: &'static str,
    /// The value given (as text).
    pub value: String,
    /// What is allowed.
    pub rule: &'static str,
}

/// The values of the telemetry parameters of one FMU instance.
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetrySettings {
    /// `telemetry.enabled`.
    pub enabled: bool,
    /// `telemetry.endpoint`.
    pub endpoint: String,
    /// `telemetry.run`.
    pub run: String,
    /// `telemetry.unit` (empty: the instance name).
    pub unit: String,
    /// `telemetry.wait`, s.
    pub wait: f64,
}

impl Default for TelemetrySettings {
    /// The start values: off, loopback default endpoint, run `fmu`, unit = instance name, 2 s.
    fn default() -> Self {
        Self {
            enabled: false,
            endpoint: DEFAULT_ENDPOINT.to_string(),
            run: DEFAULT_RUN.to_string(),
            unit: String::new(),
            wait: DEFAULT_WAIT,
        }
    }
}

/// Whether `value` can be a Zenoh key chunk: non-empty, none of `/ * $ ? #`, no whitespace or
/// control characters (the rule `ipm::telemetry::keys::check_chunk` applies too).
pub fn is_key_chunk(value: &str) -> bool {
    !value.is_empty()
        && !value.chars().any(|c| {
            matches!(c, '/' | '*' | '$' | '?' | '#') || c.is_whitespace() || c.is_control()
        })
}

/// Turns any text into a key chunk (characters a chunk cannot hold become `_`).
pub fn to_key_chunk(value: &str) -> String {
    let s: String = value
        .chars()
        .map(|c| {
            if is_key_chunk(c.encode_utf8(&mut [0; 4])) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() {
        "_".into()
    } else {
        s
    }
}

/// Whether `value` is `tcp/HOST:PORT`: a host name, IPv4 address or bracketed IPv6 address
/// and a port 1..=65535 (the FMU binary has Zenoh's TCP transport only).
pub fn is_tcp_endpoint(value: &str) -> bool {
    let Some(rest) = value.strip_prefix("tcp/") else {
        return false;
    };
    let Some((host, port)) = rest.rsplit_once(':') else {
        return false;
    };
    let port_ok = port.parse::<u16>().is_ok_and(|p| p > 0);
    let host_ok = if let Some(inner) = host.strip_prefix('[') {
        inner
            .strip_suffix(']')
            .is_some_and(|ip| ip.parse::<std::net::Ipv6Addr>().is_ok())
    } else {
        !host.is_empty()
            && host
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '.' || c == '-')
    };
    port_ok && host_ok
}

impl TelemetrySettings {
    /// The unit name of the key: `telemetry.unit`, or the instance name made a key chunk.
    pub fn unit_name(&self, instance: &str) -> String {
        if self.unit.is_empty() {
            to_key_chunk(instance)
        } else {
            self.unit.clone()
        }
    }

    /// Reads a Boolean parameter (false for a field that is not one).
    pub fn get_boolean(&self, field: TelemetryField) -> bool {
        match row(field).setting {
            Setting::Flag { get, .. } => get(self),
            _ => false,
        }
    }

    /// Reads a String parameter (empty for a field that is not one).
    pub fn get_string(&self, field: TelemetryField) -> &str {
        match row(field).setting {
            Setting::Text { get, .. } => get(self),
            _ => "",
        }
    }

    /// Reads a Real parameter (0 for a field that is not one).
    pub fn get_real(&self, field: TelemetryField) -> f64 {
        match row(field).setting {
            Setting::Seconds { get, .. } => get(self),
            _ => 0.0,
        }
    }

    /// Writes a Boolean parameter (a field that is not one is left alone).
    pub fn set_boolean(&mut self, field: TelemetryField, value: bool) {
        if let Setting::Flag { set, .. } = row(field).setting {
            set(self, value);
        }
    }

    /// Writes a Real parameter, checked: `telemetry.wait` is a finite number in [0, 60] s.
    pub fn set_real(
        &mut self,
        field: TelemetryField,
        value: f64,
    ) -> Result<(), TelemetrySettingError> {
        let r = row(field);
        if let Setting::Seconds { set, rule, .. } = r.setting {
            let in_range = r.range.is_none_or(|(lo, hi)| (lo..=hi).contains(&value));
            if !(value.is_finite() && in_range) {
                return Err(TelemetrySettingError {
                    name: r.name,
                    value: value.to_string(),
                    rule,
                });
            }
            set(self, value);
        }
        Ok(())
    }

    /// Writes a String parameter, checked: the endpoint is `tcp/HOST:PORT`, the run id a key
    /// chunk, the unit name empty or a key chunk.
    pub fn set_string(
        &mut self,
        field: TelemetryField,
        value: &str,
    ) -> Result<(), TelemetrySettingError> {
        let r = row(field);
        if let Setting::Text { held, check, .. } = r.setting {
            check(value).map_err(|rule| TelemetrySettingError {
                name: r.name,
                value: value.to_string(),
                rule,
            })?;
            value.clone_into(held(self));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_field_has_its_own_row() {
        use TelemetryField::*;
        for field in [Enabled, Endpoint, Run, Unit, Wait] {
            assert_eq!(row(field).field, field);
        }
    }

    #[test]
    fn rows_are_typed_and_found_by_reference() {
        let rows = telemetry_variables(|f| f);
        for v in &rows {
            assert_eq!(telemetry_field(v.var_type(), v.vr), Some(v.binding));
            assert_eq!(telemetry_name(v.binding), v.name);
            assert!(v.name.starts_with("telemetry."));
            assert_eq!(v.causality, Causality::Parameter);
        }
        assert_eq!(telemetry_field(VarType::Integer, TELEMETRY_VR), None);
        assert_eq!(telemetry_field(VarType::String, 5), None);
        // The start values of the table are the defaults of the settings.
        let d = TelemetrySettings::default();
        for v in &rows {
            match &v.start {
                Start::Boolean(Some(b)) => assert_eq!(d.get_boolean(v.binding), *b),
                Start::String(Some(s)) => assert_eq!(d.get_string(v.binding), *s),
                Start::Real(Some(x)) => assert_eq!(d.get_real(v.binding), *x),
                other => panic!("{}: {other:?}", v.name),
            }
        }
    }

    #[test]
    fn every_unit_table_holds_the_same_rows_and_the_units_leave_them_to_the_instance() {
        use crate::unit::{model_variables, ModelUnit, Unit};
        let want: Vec<_> = telemetry_variables(|f| f)
            .into_iter()
            .map(|v| (v.name.clone(), v.vr, v.var_type()))
            .collect();
        let rows = |names: Vec<(String, u32, VarType)>| -> Vec<(String, u32, VarType)> {
            names
                .into_iter()
                .filter(|(n, ..)| n.starts_with("telemetry."))
                .collect()
        };
        for kind in crate::models::ModelKind::ALL {
            let got = model_variables(kind)
                .into_iter()
                .map(|v| (v.name.clone(), v.vr, v.var_type()))
                .collect();
            assert_eq!(rows(got), want, "{kind}");
        }
        let got = crate::engine::unit::engine_variables()
            .into_iter()
            .map(|v| (v.name.clone(), v.vr, v.var_type()))
            .collect();
        assert_eq!(rows(got), want, "engine");
        let mut u = ModelUnit::new(crate::models::ModelKind::Lipm);
        let e = Unit::get_string(&u, TELEMETRY_VR).unwrap_err().to_string();
        assert!(e.contains("telemetry.endpoint"), "{e}");
        assert!(Unit::set_boolean(&mut u, TELEMETRY_VR, true, false).is_err());
        let mut engine = crate::engine::unit::EngineUnit::new();
        assert!(Unit::set_string(&mut engine, TELEMETRY_VR + 1, "r", false).is_err());
    }

    #[test]
    fn endpoints_run_ids_and_waits_are_checked_by_name() {
        for ok in [
            "tcp/127.0.0.1:7447",
            "tcp/localhost:1",
            "tcp/[::1]:7447",
            "tcp/host-a.lan:65535",
        ] {
            assert!(is_tcp_endpoint(ok), "{ok}");
        }
        for bad in [
            "",
            "127.0.0.1:7447",
            "udp/127.0.0.1:7447",
            "tcp/127.0.0.1",
            "tcp/:7447",
            "tcp/127.0.0.1:0",
            "tcp/127.0.0.1:99999",
            "tcp/a b:1",
            "tcp/[::1:7447",
            "tcp/1.2.3.4:7447?x=1",
        ] {
            assert!(!is_tcp_endpoint(bad), "{bad}");
        }
        let mut s = TelemetrySettings::default();
        let e = s
            .set_string(TelemetryField::Endpoint, "nonsense")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("telemetry.endpoint") && e.contains("nonsense"),
            "{e}"
        );
        assert_eq!(s.endpoint, DEFAULT_ENDPOINT);
        assert!(s.set_string(TelemetryField::Run, "a/b").is_err());
        assert!(s.set_string(TelemetryField::Run, "").is_err());
        assert!(s.set_string(TelemetryField::Unit, "").is_ok());
        assert!(s.set_string(TelemetryField::Unit, "x y").is_err());
        assert!(s.set_real(TelemetryField::Wait, f64::NAN).is_err());
        assert!(s.set_real(TelemetryField::Wait, 61.0).is_err());
        assert!(s.set_real(TelemetryField::Wait, 0.0).is_ok());
        assert_eq!(s.unit_name("plant x"), "plant_x");
        s.set_string(TelemetryField::Unit, "lipm1").unwrap();
        assert_eq!(s.unit_name("plant x"), "lipm1");
    }

    #[cfg(feature = "telemetry-publish")]
    #[test]
    fn the_key_rule_is_the_telemetry_modules() {
        for text in ["run1", "a/b", "a*", "", "x y", "ankle+hip", "t\u{7}", "é"] {
            assert_eq!(
                is_key_chunk(text),
                crate::telemetry::keys::check_chunk("run id", text).is_ok(),
                "{text:?}"
            );
            assert_eq!(to_key_chunk(text), crate::telemetry::keys::sanitize(text));
        }
    }
}
