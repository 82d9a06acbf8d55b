//! modelDescription.xml, generated from a unit's variable table ([`model_variables`] or
//! [`engine_variables`]), never written by hand: the XML, the binary's value-reference dispatch
//! and the GUID all derive from the same table, so they cannot drift apart. One writer serves
//! every [`UnitKind`].
//!
//! The output is deterministic (fixed generation time, table order), which the GUID relies on:
//! it is a hash of this text with a placeholder in the `guid` attribute.

use std::fmt::Write as _;

use super::units;
use ipm::engine::unit::engine_variables;
use ipm::unit::{model_variables, Causality, Initial, Start, UnitKind, Variability, Variable};

/// The fixed `generationDateAndTime` (no wall-clock time, so the XML and its GUID are
/// reproducible).
pub const GENERATION_DATE_AND_TIME: &str = "2026-12-13T00:00:00Z";

/// Log categories the FMUs declare, with their meaning.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    (
        "logEvents",
        "model events: fall, recovery, termination requests (off unless loggingOn)",
    ),
    (
        "logStatusWarning",
        "messages of calls that return fmi2Warning (on by default)",
    ),
    (
        "logStatusError",
        "messages of calls that return fmi2Error (always delivered)",
    ),
    (
        "logStatusFatal",
        "messages of calls that return fmi2Fatal (always delivered)",
    ),
    (
        "logAll",
        "every message, including a trace of the lifecycle calls (off unless loggingOn)",
    ),
];

/// `DefaultExperiment`: start time, s.
pub const DEFAULT_START_TIME: f64 = 0.0;
/// `DefaultExperiment`: stop time of the model FMUs, s (long enough for the default push to be
/// recovered).
pub const DEFAULT_STOP_TIME: f64 = 5.0;
/// `DefaultExperiment`: stop time of the walking engine, s.
pub const ENGINE_STOP_TIME: f64 = 10.0;
/// `DefaultExperiment`: communication step, s (the internal RK4 step).
pub const DEFAULT_STEP_SIZE: f64 = 0.001;

/// Escapes text for an XML attribute value.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// Formats a Real for XML: Rust's shortest round-trip decimal form, valid `xs:double`.
fn real(x: f64) -> String {
    format!("{x}")
}

fn causality(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    }
}

fn variability(v: Variability) -> &'static str {
    match v {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

fn initial(i: Initial) -> Option<&'static str> {
    match i {
        Initial::Exact => Some("exact"),
        Initial::Calculated => Some("calculated"),
        Initial::Unset => None,
    }
}

/// The `description` attribute of a unit's FMU.
fn unit_summary(kind: UnitKind) -> String {
    match kind {
        UnitKind::Model(k) => format!("{}: push-recovery balance model with a capture-point controller (ankle, hip, height strategies) or external inputs", k.info().summary),
        UnitKind::WalkingEngine => "Hierarchical walking engine: state machine, footstep planner, Eq. 3 ZMP reference, preview control, swing feet, IK, ankle/hip/step push recovery; simulates one of the six balance models per axis or drives an external plant (plant.* in, cmd.* out)".into(),
    }
}

/// The modelDescription.xml text of `kind` with `guid` in the `guid` attribute.
pub(crate) fn render(kind: UnitKind, guid: &str) -> String {
    match kind {
        UnitKind::Model(k) => render_table(kind, &model_variables(k), guid),
        UnitKind::WalkingEngine => render_table(kind, &engine_variables(), guid),
    }
}

fn render_table<B>(kind: UnitKind, vars: &[Variable<B>], guid: &str) -> String {
    let id = kind.identifier();
    let stop = match kind {
        UnitKind::Model(_) => DEFAULT_STOP_TIME,
        UnitKind::WalkingEngine => ENGINE_STOP_TIME,
    };
    let version = env!("CARGO_PKG_VERSION");
    let mut x = String::with_capacity(32 * 1024);
    // `write!` into a String cannot fail; the results are ignored on purpose.
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{id}" guid="{guid}" description="{}" version="{version}" license="{}" generationTool="ipm {version}" generationDateAndTime="{GENERATION_DATE_AND_TIME}" variableNamingConvention="structured" numberOfEventIndicators="0">"#,
        escape(&unit_summary(kind)),
        escape(env!("CARGO_PKG_LICENSE")),
        guid = escape(guid),
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{id}" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>"#
    );
    write_units(&mut x, vars);
    let _ = writeln!(x, "  <LogCategories>");
    for (name, description) in LOG_CATEGORIES {
        let _ = writeln!(
            x,
            r#"    <Category name="{name}" description="{}"/>"#,
            escape(description)
        );
    }
    let _ = writeln!(x, "  </LogCategories>");
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="{}" stopTime="{}" stepSize="{}"/>"#,
        real(DEFAULT_START_TIME),
        real(stop),
        real(DEFAULT_STEP_SIZE)
    );
    let _ = writeln!(x, "  <ModelVariables>");
    for v in vars {
        write_variable(&mut x, v);
    }
    let _ = writeln!(x, "  </ModelVariables>");
    write_structure(&mut x, vars);
    let _ = writeln!(x, "</fmiModelDescription>");
    x
}

fn write_units<B>(x: &mut String, vars: &[Variable<B>]) {
    // Only the units used, in the order of the unit table, so the list is stable.
    let used: Vec<_> = units::UNITS
        .iter()
        .filter(|(name, _, _)| vars.iter().any(|v| v.si_unit == *name))
        .collect();
    if used.is_empty() {
        return;
    }
    let _ = writeln!(x, "  <UnitDefinitions>");
    for (name, base, display) in used {
        let _ = writeln!(x, r#"    <Unit name="{}">"#, escape(name));
        let mut attrs = String::new();
        for (symbol, exponent) in [
            ("kg", base.kg),
            ("m", base.m),
            ("s", base.s),
            ("rad", base.rad),
        ] {
            if exponent != 0 {
                let _ = write!(attrs, r#" {symbol}="{exponent}""#);
            }
        }
        let _ = writeln!(x, "      <BaseUnit{attrs}/>");
        for d in display.iter() {
            let _ = writeln!(
                x,
                r#"      <DisplayUnit name="{}" factor="{}"/>"#,
                escape(d.name),
                real(d.factor)
            );
        }
        let _ = writeln!(x, "    </Unit>");
    }
    let _ = writeln!(x, "  </UnitDefinitions>");
}

fn write_variable<B>(x: &mut String, v: &Variable<B>) {
    let mut head = format!(
        r#"    <ScalarVariable name="{}" valueReference="{}" description="{}" causality="{}" variability="{}""#,
        escape(&v.name),
        v.vr,
        escape(&v.description),
        causality(v.causality),
        variability(v.variability),
    );
    if let Some(init) = initial(v.initial) {
        let _ = write!(head, r#" initial="{init}""#);
    }
    let _ = writeln!(x, "{head}>");
    match &v.start {
        Start::Real(start) => {
            let mut attrs = String::new();
            if !v.si_unit.is_empty() {
                let _ = write!(attrs, r#" unit="{}""#, escape(v.si_unit));
            }
            for (name, value) in [
                ("min", v.min),
                ("max", v.max),
                ("nominal", v.nominal),
                ("start", *start),
            ] {
                if let Some(value) = value {
                    let _ = write!(attrs, r#" {name}="{}""#, real(value));
                }
            }
            let _ = writeln!(x, "      <Real{attrs}/>");
        }
        Start::Integer(start) => {
            let mut attrs = String::new();
            for (name, value) in [("min", v.min), ("max", v.max)] {
                if let Some(value) = value {
                    let _ = write!(attrs, r#" {name}="{}""#, value as i64);
                }
            }
            if let Some(value) = start {
                let _ = write!(attrs, r#" start="{value}""#);
            }
            let _ = writeln!(x, "      <Integer{attrs}/>");
        }
        Start::Boolean(start) => match start {
            Some(b) => {
                let _ = writeln!(x, r#"      <Boolean start="{b}"/>"#);
            }
            None => {
                let _ = writeln!(x, "      <Boolean/>");
            }
        },
        Start::String(Some(start)) => {
            let _ = writeln!(x, r#"      <String start="{}"/>"#, escape(start));
        }
        Start::String(None) => {
            let _ = writeln!(x, "      <String/>");
        }
    }
    let _ = writeln!(x, "    </ScalarVariable>");
}

/// `<ModelStructure>`: every output with its true direct dependencies (1-based indices of the
/// Real inputs it reads at the same instant, `""` for none), and as initial unknowns exactly the
/// outputs with `initial="calculated"` (FMI 2.0 section 2.2.8; there are no calculated
/// parameters and, for Co-Simulation, no declared states or derivatives). The initial unknowns
/// carry no `dependencies` attribute, which means "may depend on every known", the truth at
/// initialisation, where every parameter feeds every output.
fn write_structure<B>(x: &mut String, vars: &[Variable<B>]) {
    let index_of_input = |vr: u32| {
        vars.iter()
            .position(|v| {
                v.causality == Causality::Input && v.vr == vr && matches!(v.start, Start::Real(_))
            })
            .map(|i| i + 1)
    };
    let _ = writeln!(x, "  <ModelStructure>");
    let _ = writeln!(x, "    <Outputs>");
    for (i, v) in vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
    {
        let mut deps: Vec<usize> = v
            .depends_on
            .iter()
            .filter_map(|vr| index_of_input(*vr))
            .collect();
        deps.sort_unstable();
        deps.dedup();
        let deps: Vec<String> = deps.iter().map(|d| d.to_string()).collect();
        let _ = writeln!(
            x,
            r#"      <Unknown index="{}" dependencies="{}"/>"#,
            i + 1,
            deps.join(" ")
        );
    }
    let _ = writeln!(x, "    </Outputs>");
    let _ = writeln!(x, "    <InitialUnknowns>");
    for (i, _) in vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output && v.initial == Initial::Calculated)
    {
        let _ = writeln!(x, r#"      <Unknown index="{}"/>"#, i + 1);
    }
    let _ = writeln!(x, "    </InitialUnknowns>");
    let _ = writeln!(x, "  </ModelStructure>");
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipm::models::ModelKind;

    fn attr<'a>(xml: &'a str, element_start: &str, name: &str) -> Option<&'a str> {
        let at = xml.find(element_start)?;
        let rest = &xml[at..];
        let end = rest.find('>')?;
        let element = &rest[..end];
        let key = format!(" {name}=\"");
        let start = element.find(&key)? + key.len();
        let len = element[start..].find('"')?;
        Some(&element[start..start + len])
    }

    #[test]
    fn description_is_deterministic_and_names_the_model() {
        for kind in UnitKind::ALL {
            let a = render(kind, "{x}");
            assert_eq!(a, render(kind, "{x}"));
            assert_eq!(
                attr(&a, "<CoSimulation", "modelIdentifier"),
                Some(kind.identifier())
            );
            assert_eq!(
                attr(&a, "<fmiModelDescription", "generationDateAndTime"),
                Some(GENERATION_DATE_AND_TIME)
            );
            assert_eq!(
                attr(&a, "<fmiModelDescription", "variableNamingConvention"),
                Some("structured")
            );
        }
    }

    #[test]
    fn capability_flags_match_the_binary() {
        let xml = render(ModelKind::Lipm.into(), "{x}");
        for (flag, value) in [
            ("needsExecutionTool", "false"),
            ("canHandleVariableCommunicationStepSize", "true"),
            ("canGetAndSetFMUstate", "true"),
            ("canSerializeFMUstate", "true"),
            ("canNotUseMemoryManagementFunctions", "true"),
            ("canBeInstantiatedOnlyOncePerProcess", "false"),
            ("canInterpolateInputs", "false"),
            ("maxOutputDerivativeOrder", "0"),
        ] {
            assert_eq!(attr(&xml, "<CoSimulation", flag), Some(value), "{flag}");
        }
    }

    #[test]
    fn zmp_depends_on_the_cop_and_anchor_inputs_by_index() {
        let xml = render(ModelKind::Lipm.into(), "{x}");
        let vars = model_variables(ModelKind::Lipm);
        let cop = vars
            .iter()
            .position(|v| v.name == "input.cop")
            .map(|i| i + 1);
        let zmp = vars.iter().position(|v| v.name == "zmp").map(|i| i + 1);
        let anchor = vars
            .iter()
            .position(|v| v.name == "input.anchor")
            .map(|i| i + 1);
        let (Some(cop), Some(zmp), Some(anchor)) = (cop, zmp, anchor) else {
            panic!("table lacks input.cop, input.anchor or zmp")
        };
        assert!(xml.contains(&format!(
            r#"<Unknown index="{zmp}" dependencies="{cop} {anchor}"/>"#
        )));
        let cp = vars
            .iter()
            .position(|v| v.name == "cp")
            .map(|i| i + 1)
            .unwrap_or(0);
        assert!(xml.contains(&format!(r#"<Unknown index="{cp}" dependencies=""/>"#)));
    }

    #[test]
    fn every_output_is_an_initial_unknown_and_nothing_else() {
        for kind in ModelKind::ALL {
            let xml = render(kind.into(), "{x}");
            let vars = model_variables(kind);
            let outputs = vars
                .iter()
                .filter(|v| v.causality == Causality::Output)
                .count();
            let section = &xml[xml.find("<InitialUnknowns>").unwrap_or(0)..];
            assert_eq!(section.matches("<Unknown ").count(), outputs, "{kind}");
        }
        let xml = render(UnitKind::WalkingEngine, "{x}");
        let outputs = engine_variables()
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .count();
        let section = &xml[xml.find("<InitialUnknowns>").unwrap_or(0)..];
        assert_eq!(section.matches("<Unknown ").count(), outputs);
    }

    #[test]
    fn calculated_outputs_declare_no_start_and_integers_are_typed() {
        let xml = render(UnitKind::WalkingEngine, "{x}");
        for line in xml
            .lines()
            .filter(|l| l.contains(r#"initial="calculated""#))
        {
            assert!(!line.contains("start="), "{line}");
        }
        assert!(
            xml.contains(r#"<String/>"#),
            "the state output has no start"
        );
        assert!(xml.contains(r#"<Integer min="0" max="2147483647" start="305419896"/>"#));
        assert!(xml.contains(r#"name="state.code""#));
    }

    #[test]
    fn text_is_escaped() {
        assert_eq!(
            escape(r#"a<b & "c" 'd'>"#),
            "a&lt;b &amp; &quot;c&quot; &apos;d&apos;&gt;"
        );
        let xml = render(ModelKind::Elippfm.into(), "{x}");
        assert!(!xml.contains("+-<"));
        for line in xml.lines().filter(|l| l.contains("description=")) {
            let value = line.split("description=\"").nth(1).unwrap_or("");
            assert!(
                !value.split('"').next().unwrap_or("").contains('<'),
                "{line}"
            );
        }
    }
}
