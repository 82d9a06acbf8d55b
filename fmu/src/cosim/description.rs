//! What the master needs from an FMU's modelDescription.xml: identity and the variables.

use std::collections::BTreeMap;

/// The scalar type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarKind {
    /// fmi2Real.
    Real,
    /// fmi2Integer or an enumeration.
    Integer,
    /// fmi2Boolean.
    Boolean,
    /// fmi2String.
    String,
}

/// One ScalarVariable.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    /// Name.
    pub name: String,
    /// Value reference.
    pub vr: u32,
    /// Type.
    pub kind: VarKind,
    /// `parameter`, `input`, `output`, `local`, `independent` or `calculatedParameter`.
    pub causality: String,
    /// `fixed`, `tunable`, `constant`, `discrete` or `continuous`.
    pub variability: String,
    /// The unit of a Real (its `unit` attribute; empty without one).
    pub si_unit: String,
}

/// The parsed description.
#[derive(Debug, Clone, PartialEq)]
pub struct Description {
    /// `modelName`.
    pub model_name: String,
    /// `guid`.
    pub guid: String,
    /// `CoSimulation/@modelIdentifier`: a plain C identifier (checked), so the library name built
    /// from it stays inside the archive's `binaries/<platform>/` folder.
    pub model_identifier: String,
    /// `CoSimulation/@canHandleVariableCommunicationStepSize` (FMI 2.0 default: false).
    pub variable_step: bool,
    /// `DefaultExperiment/@stepSize`, if given.
    pub step_size: Option<f64>,
    /// Variables by name.
    pub variables: BTreeMap<String, ScalarVariable>,
}

/// A modelDescription.xml the master cannot use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DescriptionError {
    /// Not well-formed XML.
    #[error("modelDescription.xml is not well-formed XML: {0}")]
    Xml(String),
    /// A required element or attribute is missing or malformed.
    #[error("modelDescription.xml: {0}")]
    Missing(String),
}

impl Description {
    /// Parses the XML text.
    pub fn parse(xml: &str) -> Result<Self, DescriptionError> {
        let doc =
            roxmltree::Document::parse(xml).map_err(|e| DescriptionError::Xml(e.to_string()))?;
        let root = doc.root_element();
        if root.tag_name().name() != "fmiModelDescription"
            || root.attribute("fmiVersion") != Some("2.0")
        {
            return Err(DescriptionError::Missing(
                "root must be <fmiModelDescription fmiVersion=\"2.0\">".into(),
            ));
        }
        let attr = |name: &str| {
            root.attribute(name)
                .map(str::to_string)
                .ok_or_else(|| DescriptionError::Missing(format!("attribute `{name}` missing")))
        };
        let cs = root
            .children()
            .find(|n| n.has_tag_name("CoSimulation"))
            .ok_or_else(|| {
                DescriptionError::Missing(
                    "no <CoSimulation> element: not a Co-Simulation FMU".into(),
                )
            })?;
        let model_identifier = cs
            .attribute("modelIdentifier")
            .ok_or_else(|| {
                DescriptionError::Missing("CoSimulation/@modelIdentifier missing".into())
            })?
            .to_string();
        if !is_c_identifier(&model_identifier) {
            return Err(DescriptionError::Missing(format!(
                "CoSimulation/@modelIdentifier `{}` is not a C identifier (letters, digits and `_`, not starting with a digit): refused, it names the shared library to load",
                model_identifier.escape_debug()
            )));
        }
        let variable_step = match cs.attribute("canHandleVariableCommunicationStepSize") {
            None | Some("false") | Some("0") => false,
            Some("true") | Some("1") => true,
            Some(other) => {
                return Err(DescriptionError::Missing(format!(
                    "CoSimulation/@canHandleVariableCommunicationStepSize is `{}`, not a boolean",
                    other.escape_debug()
                )))
            }
        };
        let step_size = root
            .children()
            .find(|n| n.has_tag_name("DefaultExperiment"))
            .and_then(|n| n.attribute("stepSize"))
            .and_then(|s| s.parse().ok());
        let mut variables = BTreeMap::new();
        let mvars = root.children().find(|n| n.has_tag_name("ModelVariables"));
        for sv in mvars
            .into_iter()
            .flat_map(|m| m.children())
            .filter(|n| n.has_tag_name("ScalarVariable"))
        {
            let name = sv
                .attribute("name")
                .ok_or_else(|| DescriptionError::Missing("ScalarVariable without a name".into()))?
                .to_string();
            let vr = sv
                .attribute("valueReference")
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| {
                    DescriptionError::Missing(format!("variable `{name}`: bad valueReference"))
                })?;
            let (kind, unit) = sv
                .children()
                .find_map(|c| {
                    let kind = match c.tag_name().name() {
                        "Real" => VarKind::Real,
                        "Integer" | "Enumeration" => VarKind::Integer,
                        "Boolean" => VarKind::Boolean,
                        "String" => VarKind::String,
                        _ => return None,
                    };
                    Some((kind, c.attribute("unit").unwrap_or("").to_string()))
                })
                .ok_or_else(|| {
                    DescriptionError::Missing(format!("variable `{name}`: no type element"))
                })?;
            let var = ScalarVariable {
                name: name.clone(),
                vr,
                kind,
                causality: sv.attribute("causality").unwrap_or("local").to_string(),
                variability: sv
                    .attribute("variability")
                    .unwrap_or("continuous")
                    .to_string(),
                si_unit: unit,
            };
            variables.insert(name, var);
        }
        Ok(Self {
            model_name: attr("modelName")?,
            guid: attr("guid")?,
            model_identifier,
            variable_step,
            step_size,
            variables,
        })
    }
}

/// FMI 2.0 requires the modelIdentifier to be a valid C function-name prefix; anything else
/// (`..`, `/`, an absolute path, a NUL) could point the loader outside the extracted archive.
fn is_c_identifier(text: &str) -> bool {
    let mut chars = text.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_identity_and_variables() {
        let xml = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{abc}">
  <CoSimulation modelIdentifier="M"/>
  <DefaultExperiment stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="3" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="s" valueReference="0" causality="parameter" variability="fixed"><String start="a"/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;
        let d = Description::parse(xml).unwrap();
        assert_eq!(d.model_identifier, "M");
        assert_eq!(d.guid, "{abc}");
        assert_eq!(d.step_size, Some(0.001));
        assert_eq!(d.variables["u"].vr, 3);
        assert_eq!(d.variables["s"].kind, VarKind::String);
        assert!(!d.variable_step);
        assert!(Description::parse("<x/>").is_err());
        assert!(Description::parse("<fmiModelDescription").is_err());
    }

    #[test]
    fn model_identifiers_that_are_not_c_identifiers_are_refused() {
        let xml = |id: &str| {
            format!(
                r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g"><CoSimulation modelIdentifier="{id}" canHandleVariableCommunicationStepSize="true"/></fmiModelDescription>"#
            )
        };
        let d = Description::parse(&xml("Walking_Engine2")).unwrap();
        assert!(d.variable_step);
        for bad in [
            "../../x",
            "/tmp/evil",
            "a/b",
            "..",
            "",
            "9lives",
            "a.b",
            "a b",
            "a&#9;b",
            "é",
        ] {
            let e = Description::parse(&xml(bad)).expect_err(bad).to_string();
            assert!(e.contains("not a C identifier"), "{bad}: {e}");
        }
    }
}
