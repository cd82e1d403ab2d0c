//! The controller's FMI 2.0 and FMI 3.0 `modelDescription.xml`, generated from the variable table
//! ([`crate::variables`]) and the log categories ([`LOG_CATEGORIES`]) only. Pure and
//! deterministic (no date, no host name), so two builds give the same bytes.

use crate::variables::{
    Causality, Variability, Variable, INSTANTIATION_TOKEN, MODEL_IDENTIFIER, MODEL_VERSION, UNITS,
    VARIABLES,
};

/// The model's one-line description.
pub const MODEL_DESCRIPTION: &str = "Active-suspension controller for the QuarterCar FMU: skyhook \
    damping of the body velocity and groundhook damping of the wheel velocity, saturated \
    (actuator_force = clamp(-c_sky*body_vel + c_ground*wheel_vel, -force.max, force.max))";
pub const AUTHOR: &str = "the qcar developers";
pub const COPYRIGHT: &str = "Copyright (c) 2026 the qcar developers";
pub const LICENSE: &str = env!("CARGO_PKG_LICENSE");
const GENERATION_TOOL: &str = concat!("qcar-controller ", env!("CARGO_PKG_VERSION"));

/// `DefaultExperiment`: the quarter car's (10.24 s, 1 ms steps).
pub const DEFAULT_STOP_TIME: f64 = 10.24;
pub const DEFAULT_STEP_SIZE: f64 = 0.001;

/// The log categories: (name, description). FMI 2 defines all seven, FMI 3 the first five.
pub const LOG_CATEGORIES: [(&str, &str); 7] = [
    ("logEvents", "Initialization, steps and parameter changes"),
    ("logStatusWarning", "Calls that return a Warning status"),
    ("logStatusDiscard", "Calls that return a Discard status"),
    ("logStatusError", "Calls that return an Error status"),
    ("logStatusFatal", "Calls that return a Fatal status"),
    ("logStatusPending", "Calls that return fmi2Pending"),
    ("logAll", "Every message"),
];
/// How many of [`LOG_CATEGORIES`] FMI 3 defines.
pub const FMI3_CATEGORIES: usize = 5;

/// Escapes text for element content or a double-quoted attribute value.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

/// A real as `xs:double` text (shortest round-trip decimal, no exponent).
pub fn real(value: f64) -> String {
    format!("{value}")
}

fn causality(v: &Variable) -> &'static str {
    match v.causality {
        Causality::Independent => "independent",
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    }
}

fn variability(v: &Variable) -> &'static str {
    match v.variability {
        Variability::Tunable => "tunable",
        Variability::Continuous => "continuous",
    }
}

/// The output is calculated (from the inputs and parameters); the others take the defaults.
fn initial(v: &Variable) -> Option<&'static str> {
    (v.causality == Causality::Output).then_some("calculated")
}

/// Attributes of the value: unit, min, start.
fn value_attributes(v: &Variable) -> String {
    let mut out = String::new();
    if let Some(unit) = v.unit {
        out += &format!(" unit=\"{}\"", escape(unit));
    }
    if let Some(min) = v.min {
        out += &format!(" min=\"{}\"", real(min));
    }
    if let Some(start) = v.start {
        out += &format!(" start=\"{}\"", real(start));
    }
    out
}

fn header(version: &str, token_attribute: &str) -> String {
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription\n  fmiVersion=\"{version}\"\n  \
         modelName=\"{MODEL_IDENTIFIER}\"\n  {token_attribute}=\"{INSTANTIATION_TOKEN}\"\n  \
         description=\"{}\"\n  author=\"{AUTHOR}\"\n  generationTool=\"{GENERATION_TOOL}\"\n  \
         version=\"{MODEL_VERSION}\"\n  copyright=\"{COPYRIGHT}\"\n  license=\"{LICENSE}\"\n  \
         variableNamingConvention=\"flat\"",
        escape(MODEL_DESCRIPTION)
    )
}

fn units() -> String {
    let mut out = String::from("  <UnitDefinitions>\n");
    for u in UNITS {
        let exponents: String = [("kg", u.kg), ("m", u.m), ("s", u.s)]
            .iter()
            .filter(|(_, e)| *e != 0)
            .map(|(k, e)| format!(" {k}=\"{e}\""))
            .collect();
        out += &format!(
            "    <Unit name=\"{}\">\n      <BaseUnit{exponents}/>\n    </Unit>\n",
            escape(u.name)
        );
    }
    out + "  </UnitDefinitions>\n"
}

fn categories(n: usize) -> String {
    let mut out = String::from("  <LogCategories>\n");
    for (name, description) in &LOG_CATEGORIES[..n] {
        out += &format!(
            "    <Category name=\"{name}\" description=\"{}\"/>\n",
            escape(description)
        );
    }
    out + "  </LogCategories>\n"
}

fn default_experiment() -> String {
    format!(
        "  <DefaultExperiment startTime=\"0\" stopTime=\"{}\" stepSize=\"{}\"/>\n",
        real(DEFAULT_STOP_TIME),
        real(DEFAULT_STEP_SIZE)
    )
}

/// The inputs the output depends on (direct feedthrough), in table order.
fn inputs() -> impl Iterator<Item = &'static Variable> {
    VARIABLES.iter().filter(|v| v.causality == Causality::Input)
}

fn outputs() -> impl Iterator<Item = &'static Variable> {
    VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
}

/// FMI 2.0 index (1-based position in `ModelVariables`).
fn index(v: &Variable) -> usize {
    1 + VARIABLES
        .iter()
        .position(|w| w.vr == v.vr)
        .expect("a variable of the table")
}

/// The FMI 2.0 Co-Simulation `modelDescription.xml`.
pub fn fmi2_model_description() -> String {
    let mut out = header("2.0", "guid");
    out += "\n  numberOfEventIndicators=\"0\">\n";
    out += &format!(
        "  <CoSimulation\n    modelIdentifier=\"{MODEL_IDENTIFIER}\"\n    needsExecutionTool=\"false\"\n    \
         canHandleVariableCommunicationStepSize=\"true\"\n    canInterpolateInputs=\"false\"\n    \
         maxOutputDerivativeOrder=\"0\"\n    canRunAsynchronuously=\"false\"\n    \
         canBeInstantiatedOnlyOncePerProcess=\"false\"\n    canNotUseMemoryManagementFunctions=\"true\"\n    \
         canGetAndSetFMUstate=\"false\"\n    canSerializeFMUstate=\"false\"\n    \
         providesDirectionalDerivative=\"false\"/>\n"
    );
    out += &units();
    out += &categories(LOG_CATEGORIES.len());
    out += &default_experiment();
    out += "  <ModelVariables>\n";
    for v in &VARIABLES {
        out += &format!(
            "    <ScalarVariable name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{}\" variability=\"{}\"",
            escape(v.name),
            v.vr,
            escape(v.description),
            causality(v),
            variability(v)
        );
        if let Some(initial) = initial(v) {
            out += &format!(" initial=\"{initial}\"");
        }
        out += &format!(
            ">\n      <Real{}/>\n    </ScalarVariable>\n",
            value_attributes(v)
        );
    }
    out += "  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n";
    let dependencies: Vec<String> = inputs().map(|v| index(v).to_string()).collect();
    let kinds: Vec<&str> = inputs().map(|_| "dependent").collect();
    for v in outputs() {
        out += &format!(
            "      <Unknown index=\"{}\" dependencies=\"{}\" dependenciesKind=\"{}\"/>\n",
            index(v),
            dependencies.join(" "),
            kinds.join(" ")
        );
    }
    out += "    </Outputs>\n    <InitialUnknowns>\n";
    for v in outputs() {
        out += &format!("      <Unknown index=\"{}\"/>\n", index(v));
    }
    out += "    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n";
    out
}

/// The FMI 3.0 Co-Simulation `modelDescription.xml`.
pub fn fmi3_model_description() -> String {
    let mut out = header("3.0", "instantiationToken");
    out += ">\n";
    out += &format!(
        "  <CoSimulation\n    modelIdentifier=\"{MODEL_IDENTIFIER}\"\n    \
         canHandleVariableCommunicationStepSize=\"true\"\n    canGetAndSetFMUState=\"false\"\n    \
         canSerializeFMUState=\"false\"\n    providesDirectionalDerivatives=\"false\"\n    \
         providesAdjointDerivatives=\"false\"\n    hasEventMode=\"false\"\n    \
         providesIntermediateUpdate=\"false\"\n    canReturnEarlyAfterIntermediateUpdate=\"false\"/>\n"
    );
    out += &units();
    out += &categories(FMI3_CATEGORIES);
    out += &default_experiment();
    out += "  <ModelVariables>\n";
    for v in &VARIABLES {
        out += &format!(
            "    <Float64 name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{}\" variability=\"{}\"",
            escape(v.name),
            v.vr,
            escape(v.description),
            causality(v),
            variability(v)
        );
        if let Some(initial) = initial(v) {
            out += &format!(" initial=\"{initial}\"");
        }
        out += &format!("{}/>\n", value_attributes(v));
    }
    out += "  </ModelVariables>\n  <ModelStructure>\n";
    let dependencies: Vec<String> = inputs().map(|v| v.vr.to_string()).collect();
    let kinds: Vec<&str> = inputs().map(|_| "dependent").collect();
    for v in outputs() {
        out += &format!(
            "    <Output valueReference=\"{}\" dependencies=\"{}\" dependenciesKind=\"{}\"/>\n",
            v.vr,
            dependencies.join(" "),
            kinds.join(" ")
        );
    }
    for v in outputs() {
        out += &format!("    <InitialUnknown valueReference=\"{}\"/>\n", v.vr);
    }
    out += "  </ModelStructure>\n</fmiModelDescription>\n";
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use roxmltree::Document;

    fn attr<'a>(node: roxmltree::Node<'a, '_>, name: &str) -> &'a str {
        node.attribute(name)
            .unwrap_or_else(|| panic!("<{}> has no {name}", node.tag_name().name()))
    }

    #[test]
    fn fmi2_lists_the_table_with_indices_and_the_output_dependencies() {
        let text = fmi2_model_description();
        let doc = Document::parse(&text).expect("well-formed XML");
        let root = doc.root_element();
        assert_eq!(attr(root, "fmiVersion"), "2.0");
        assert_eq!(attr(root, "guid"), INSTANTIATION_TOKEN);
        let vars: Vec<_> = root
            .descendants()
            .filter(|n| n.has_tag_name("ScalarVariable"))
            .collect();
        assert_eq!(vars.len(), VARIABLES.len());
        for (node, v) in vars.iter().zip(&VARIABLES) {
            assert_eq!(attr(*node, "name"), v.name);
            assert_eq!(attr(*node, "valueReference"), v.vr.to_string());
            let real = node.children().find(|n| n.has_tag_name("Real")).unwrap();
            assert_eq!(
                real.attribute("start").map(str::parse::<f64>),
                v.start.map(Ok)
            );
        }
        let output = root
            .descendants()
            .find(|n| n.has_tag_name("Outputs"))
            .and_then(|n| n.children().find(|c| c.has_tag_name("Unknown")))
            .unwrap();
        // actuator_force (index 4) depends on body_vel (2) and wheel_vel (3)
        assert_eq!(attr(output, "index"), "4");
        assert_eq!(attr(output, "dependencies"), "2 3");
        let categories = root.descendants().filter(|n| n.has_tag_name("Category"));
        assert_eq!(categories.count(), 7);
    }

    #[test]
    fn fmi3_lists_the_table_by_value_reference() {
        let text = fmi3_model_description();
        let doc = Document::parse(&text).expect("well-formed XML");
        let root = doc.root_element();
        assert_eq!(attr(root, "fmiVersion"), "3.0");
        assert_eq!(attr(root, "instantiationToken"), INSTANTIATION_TOKEN);
        let vars: Vec<_> = root
            .descendants()
            .filter(|n| n.has_tag_name("Float64"))
            .collect();
        assert_eq!(vars.len(), VARIABLES.len());
        for (node, v) in vars.iter().zip(&VARIABLES) {
            assert_eq!(attr(*node, "name"), v.name);
            assert_eq!(attr(*node, "causality"), causality(v));
        }
        let output = root
            .descendants()
            .find(|n| n.has_tag_name("Output"))
            .unwrap();
        assert_eq!(attr(output, "valueReference"), "3");
        assert_eq!(attr(output, "dependencies"), "1 2");
        assert_eq!(
            root.descendants()
                .filter(|n| n.has_tag_name("Category"))
                .count(),
            FMI3_CATEGORIES
        );
    }
}
