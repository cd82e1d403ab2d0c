//! The FMI 2.0 and FMI 3.0 `modelDescription.xml`, generated from the variable table
//! ([`crate::variables`]) and the log categories ([`crate::fmi::Category`]) and nothing else, so
//! that the descriptions, the FMI layers and the documentation can never disagree on a name, a
//! value reference, a unit, a start value or a log category.
//!
//! Both generators are pure and deterministic (no date, no host name): the FMI 3.0 output is
//! committed as `modelDescription.xml` at the repository root and a test compares it byte for byte.

use crate::fmi::{Category, Version};
use crate::variables::{
    by_name, start_value, Causality, Slot, VarType, Variability, Variable, INSTANTIATION_TOKEN,
    MODEL_IDENTIFIER, MODEL_VERSION, UNITS, VARIABLES,
};

/// `DefaultExperiment`: the paper's 10.24 s record (1024 samples at 100 Hz), communicated every
/// millisecond, which is also the default `solver.step` (one RK4 substep per communication step).
pub const DEFAULT_START_TIME: f64 = 0.0;
pub const DEFAULT_STOP_TIME: f64 = 10.24;
pub const DEFAULT_STEP_SIZE: f64 = 0.001;

/// The model's one-line description, written into both descriptions and the documentation.
pub const MODEL_DESCRIPTION: &str = "Nonlinear quarter car (wheel and body masses, cubic spring, \
    asymmetric damper, polynomial tire) with service-life degradation factors k1..k3 and optional \
    strut friction, bump stop, tire lift-off, tire damping and payload";

/// `author` and `copyright` of both descriptions; `license` is the crate's license expression.
pub const AUTHOR: &str = "the qcar developers";
pub const COPYRIGHT: &str = "Copyright (c) 2026 the qcar developers";
pub const LICENSE: &str = env!("CARGO_PKG_LICENSE");

/// `generationTool`: the crate that generated the XML (no date, so the output is reproducible).
const GENERATION_TOOL: &str = concat!("qcar ", env!("CARGO_PKG_VERSION"));

/// Escapes text for element content or a double-quoted attribute value (so `'` stays as is).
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

/// A real as `xs:double` text: Rust's `Display` gives the shortest decimal that reads back to the
/// same `f64`, without an exponent.
pub fn real(value: f64) -> String {
    format!("{value}")
}

/// A table value (Real, or the 0/1 codes of Integer and Boolean variables) in its XML type.
pub fn typed_value(ty: VarType, value: f64) -> String {
    match ty {
        VarType::Real => real(value),
        VarType::Integer => format!("{}", value as i64),
        VarType::Boolean => (value != 0.0).to_string(),
    }
}

/// The continuous state whose derivative `v` is, found through the FMI naming convention: the
/// variable `der(x)` is the derivative of the variable `x`. `None` for other variables.
///
/// # Panics
/// If a derivative slot is not named `der(<state>)` with `<state>` in the table: the table is then
/// broken, which the tests catch before any XML leaves the build.
pub fn state_of(v: &Variable) -> Option<&'static Variable> {
    let Slot::Derivative(_) = v.slot else {
        return None;
    };
    let state = v
        .name
        .strip_prefix("der(")
        .and_then(|s| s.strip_suffix(')'))
        .and_then(by_name);
    Some(state.unwrap_or_else(|| {
        panic!(
            "derivative '{}' does not name a state as der(<state>)",
            v.name
        )
    }))
}

/// The state derivatives in the order of the model's continuous state vector
/// (`[wheel_pos, wheel_vel, body_pos, body_vel]`): the order of `ModelStructure`, and so the order
/// in which importers exchange states with `Get/SetContinuousStates`.
pub fn state_derivatives() -> Vec<&'static Variable> {
    let mut derivatives: Vec<_> = VARIABLES
        .iter()
        .filter(|v| matches!(v.slot, Slot::Derivative(_)))
        .collect();
    derivatives.sort_by_key(|v| match v.slot {
        Slot::Derivative(i) => i,
        _ => unreachable!("filtered above"),
    });
    derivatives
}

/// The FMI 2.0 index of a variable: its 1-based position in `ModelVariables`.
pub fn fmi2_index(v: &Variable) -> usize {
    1 + VARIABLES
        .iter()
        .position(|w| w.vr == v.vr)
        .expect("a variable of the table")
}

/// Is `v` a continuous state (the target of some derivative)?
fn is_state(v: &Variable) -> bool {
    VARIABLES
        .iter()
        .any(|d| state_of(d).is_some_and(|s| s.vr == v.vr))
}

/// `initial`: outputs and derivatives are calculated at initialization (the static equilibrium);
/// parameters and inputs keep the default (`exact` with a start value); `time` has none.
fn initial(v: &Variable) -> Option<&'static str> {
    match v.causality {
        Causality::Output | Causality::Local => Some("calculated"),
        Causality::Independent | Causality::Parameter | Causality::Input => None,
    }
}

/// The unknowns of Initialization Mode both standards ask for: outputs, states and state
/// derivatives whose `initial` is calculated, in table order (= ascending FMI 2.0 index, as FMI 2.0
/// requires).
fn initial_unknowns() -> impl Iterator<Item = &'static Variable> {
    VARIABLES.iter().filter(|v| {
        let exposed = v.causality == Causality::Output
            || matches!(v.slot, Slot::Derivative(_))
            || is_state(v);
        exposed && initial(v) == Some("calculated")
    })
}

fn outputs() -> impl Iterator<Item = &'static Variable> {
    VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
}

fn causality(c: Causality) -> &'static str {
    match c {
        Causality::Independent => "independent",
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
    }
}

fn variability(v: Variability) -> &'static str {
    match v {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Continuous => "continuous",
    }
}

type Attrs = Vec<(&'static str, String)>;

/// A minimal indenting XML writer: elements on their own lines, attributes escaped. Elements with
/// many attributes (the root and the interface types) put one attribute per line for review diffs.
struct Xml {
    out: String,
    depth: usize,
}

impl Xml {
    fn new() -> Self {
        Self {
            out: String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"),
            depth: 0,
        }
    }

    fn start_tag(&mut self, name: &str, attrs: &Attrs, one_per_line: bool) {
        self.out.push_str(&"  ".repeat(self.depth));
        self.out.push('<');
        self.out.push_str(name);
        for (key, value) in attrs {
            if one_per_line {
                self.out.push('\n');
                self.out.push_str(&"  ".repeat(self.depth + 1));
            } else {
                self.out.push(' ');
            }
            self.out.push_str(&format!("{key}=\"{}\"", escape(value)));
        }
    }

    fn open(&mut self, name: &str, attrs: Attrs) {
        self.start_tag(name, &attrs, false);
        self.out.push_str(">\n");
        self.depth += 1;
    }

    fn open_long(&mut self, name: &str, attrs: Attrs) {
        self.start_tag(name, &attrs, true);
        self.out.push_str(">\n");
        self.depth += 1;
    }

    fn empty(&mut self, name: &str, attrs: Attrs) {
        self.start_tag(name, &attrs, false);
        self.out.push_str("/>\n");
    }

    fn empty_long(&mut self, name: &str, attrs: Attrs) {
        self.start_tag(name, &attrs, true);
        self.out.push_str("/>\n");
    }

    fn close(&mut self, name: &str) {
        self.depth -= 1;
        self.out.push_str(&"  ".repeat(self.depth));
        self.out.push_str(&format!("</{name}>\n"));
    }

    fn finish(self) -> String {
        assert_eq!(self.depth, 0, "unbalanced XML");
        self.out
    }
}

fn attrs(pairs: &[(&'static str, &str)]) -> Attrs {
    pairs.iter().map(|(k, v)| (*k, v.to_string())).collect()
}

fn root_attributes(version_attr: (&'static str, &'static str), token_attr: &'static str) -> Attrs {
    attrs(&[
        version_attr,
        ("modelName", MODEL_IDENTIFIER),
        (token_attr, INSTANTIATION_TOKEN),
        ("description", MODEL_DESCRIPTION),
        ("author", AUTHOR),
        ("generationTool", GENERATION_TOOL),
        ("version", MODEL_VERSION),
        ("copyright", COPYRIGHT),
        ("license", LICENSE),
        ("variableNamingConvention", "flat"),
    ])
}

fn unit_definitions(xml: &mut Xml) {
    xml.open("UnitDefinitions", vec![]);
    for unit in UNITS {
        xml.open("Unit", attrs(&[("name", unit.name)]));
        let exponents: Attrs = [("kg", unit.kg), ("m", unit.m), ("s", unit.s)]
            .into_iter()
            .filter(|(_, e)| *e != 0)
            .map(|(k, e)| (k, e.to_string()))
            .collect();
        if !exponents.is_empty() {
            xml.empty("BaseUnit", exponents);
        }
        for (name, factor) in unit.display {
            xml.empty(
                "DisplayUnit",
                vec![("name", name.to_string()), ("factor", real(*factor))],
            );
        }
        xml.close("Unit");
    }
    xml.close("UnitDefinitions");
}

/// A log category's description in the version's modelDescription.
fn category_description(category: Category, version: Version) -> String {
    let prefix = match version {
        Version::Fmi2 => "fmi2",
        Version::Fmi3 => "fmi3",
    };
    let status = |name: &str| format!("Calls that return {prefix}{name}");
    match category {
        Category::Events => "Initialization, steps, state changes and parameter changes".into(),
        Category::StatusWarning => status("Warning"),
        Category::StatusDiscard => status("Discard"),
        Category::StatusError => status("Error"),
        Category::StatusFatal => status("Fatal"),
        Category::StatusPending => status("Pending"),
        Category::All => "Every message".into(),
    }
}

fn log_categories(xml: &mut Xml, version: Version) {
    xml.open("LogCategories", vec![]);
    for category in Category::of(version) {
        xml.empty(
            "Category",
            attrs(&[
                ("name", category.name()),
                ("description", &category_description(*category, version)),
            ]),
        );
    }
    xml.close("LogCategories");
}

fn default_experiment(xml: &mut Xml) {
    xml.empty(
        "DefaultExperiment",
        vec![
            ("startTime", real(DEFAULT_START_TIME)),
            ("stopTime", real(DEFAULT_STOP_TIME)),
            ("stepSize", real(DEFAULT_STEP_SIZE)),
        ],
    );
}

/// The attributes common to both standards' variable elements.
fn variable_attributes(v: &Variable) -> Attrs {
    let mut a = vec![
        ("name", v.name.to_string()),
        ("valueReference", v.vr.to_string()),
        ("description", v.description.to_string()),
        ("causality", causality(v.causality).to_string()),
        ("variability", variability(v.variability).to_string()),
    ];
    if let Some(initial) = initial(v) {
        a.push(("initial", initial.to_string()));
    }
    a
}

/// The type-specific attributes (unit, range, start, derivative). `state_ref` maps the state of
/// a derivative to what the standard's `derivative` attribute holds.
fn type_attributes(v: &Variable, state_ref: impl Fn(&Variable) -> String) -> Attrs {
    let mut a = Attrs::new();
    if v.ty == VarType::Real {
        if let Some(unit) = v.unit {
            a.push(("unit", unit.to_string()));
        }
        if let Some(display) = v.display_unit {
            a.push(("displayUnit", display.to_string()));
        }
    }
    if v.ty != VarType::Boolean {
        if let Some(min) = v.min {
            a.push(("min", typed_value(v.ty, min)));
        }
        if let Some(max) = v.max {
            a.push(("max", typed_value(v.ty, max)));
        }
    }
    if let Some(start) = start_value(v) {
        a.push(("start", typed_value(v.ty, start)));
    }
    if let Some(state) = state_of(v) {
        a.push(("derivative", state_ref(state)));
    }
    a
}

/// The FMI 3.0 description (committed as the repository's `modelDescription.xml`).
pub fn fmi3_model_description() -> String {
    let mut xml = Xml::new();
    xml.open_long(
        "fmiModelDescription",
        root_attributes(("fmiVersion", "3.0"), "instantiationToken"),
    );
    xml.empty_long(
        "ModelExchange",
        attrs(&[
            ("modelIdentifier", MODEL_IDENTIFIER),
            ("needsCompletedIntegratorStep", "true"),
            ("providesDirectionalDerivatives", "true"),
            ("providesAdjointDerivatives", "true"),
            ("canGetAndSetFMUState", "true"),
            ("canSerializeFMUState", "true"),
        ]),
    );
    xml.empty_long(
        "CoSimulation",
        attrs(&[
            ("modelIdentifier", MODEL_IDENTIFIER),
            ("canHandleVariableCommunicationStepSize", "true"),
            ("providesDirectionalDerivatives", "true"),
            ("providesAdjointDerivatives", "true"),
            ("canGetAndSetFMUState", "true"),
            ("canSerializeFMUState", "true"),
            ("hasEventMode", "false"),
            ("providesIntermediateUpdate", "false"),
            ("canReturnEarlyAfterIntermediateUpdate", "false"),
        ]),
    );
    unit_definitions(&mut xml);
    log_categories(&mut xml, Version::Fmi3);
    default_experiment(&mut xml);

    xml.open("ModelVariables", vec![]);
    for v in VARIABLES {
        let element = match v.ty {
            VarType::Real => "Float64",
            VarType::Integer => "Int32",
            VarType::Boolean => "Boolean",
        };
        let mut a = variable_attributes(v);
        a.extend(type_attributes(v, |state| state.vr.to_string()));
        xml.empty(element, a);
    }
    xml.close("ModelVariables");

    let vr = |v: &Variable| vec![("valueReference", v.vr.to_string())];
    xml.open("ModelStructure", vec![]);
    for v in outputs() {
        xml.empty("Output", vr(v));
    }
    for v in state_derivatives() {
        xml.empty("ContinuousStateDerivative", vr(v));
    }
    for v in initial_unknowns() {
        xml.empty("InitialUnknown", vr(v));
    }
    xml.close("ModelStructure");
    xml.close("fmiModelDescription");
    xml.finish()
}

/// The FMI 2.0 description (packaged into the FMI 2.0 FMU only).
pub fn fmi2_model_description() -> String {
    let mut xml = Xml::new();
    let mut root = root_attributes(("fmiVersion", "2.0"), "guid");
    root.push(("numberOfEventIndicators", "0".to_string()));
    xml.open_long("fmiModelDescription", root);
    let common = [
        ("modelIdentifier", MODEL_IDENTIFIER),
        ("needsExecutionTool", "false"),
        ("canBeInstantiatedOnlyOncePerProcess", "false"),
        ("canNotUseMemoryManagementFunctions", "true"),
        ("canGetAndSetFMUstate", "true"),
        ("canSerializeFMUstate", "true"),
        ("providesDirectionalDerivative", "true"),
    ];
    let mut me = attrs(&common);
    me.insert(1, ("completedIntegratorStepNotNeeded", "false".to_string()));
    xml.empty_long("ModelExchange", me);
    let mut cs = attrs(&common);
    cs.extend(attrs(&[
        ("canHandleVariableCommunicationStepSize", "true"),
        ("canInterpolateInputs", "false"),
        ("maxOutputDerivativeOrder", "0"),
        ("canRunAsynchronuously", "false"),
    ]));
    xml.empty_long("CoSimulation", cs);
    unit_definitions(&mut xml);
    log_categories(&mut xml, Version::Fmi2);
    default_experiment(&mut xml);

    xml.open("ModelVariables", vec![]);
    for v in VARIABLES {
        xml.open("ScalarVariable", variable_attributes(v));
        let element = match v.ty {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
        };
        xml.empty(
            element,
            type_attributes(v, |state| fmi2_index(state).to_string()),
        );
        xml.close("ScalarVariable");
    }
    xml.close("ModelVariables");

    let index = |v: &Variable| vec![("index", fmi2_index(v).to_string())];
    xml.open("ModelStructure", vec![]);
    xml.open("Outputs", vec![]);
    for v in outputs() {
        xml.empty("Unknown", index(v));
    }
    xml.close("Outputs");
    xml.open("Derivatives", vec![]);
    for v in state_derivatives() {
        xml.empty("Unknown", index(v));
    }
    xml.close("Derivatives");
    xml.open("InitialUnknowns", vec![]);
    for v in initial_unknowns() {
        xml.empty("Unknown", index(v));
    }
    xml.close("InitialUnknowns");
    xml.close("ModelStructure");
    xml.close("fmiModelDescription");
    xml.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Inputs, Model, Params};

    const REGENERATE: &str =
        "regenerate it with `cargo run -p fmu-build -- --write-model-description` and commit it";

    #[test]
    fn committed_model_description_is_the_generated_one() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/modelDescription.xml");
        let committed =
            std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}; {REGENERATE}"));
        assert!(
            committed == fmi3_model_description(),
            "modelDescription.xml at the repository root differs from the generated FMI 3.0 description: {REGENERATE}"
        );
    }

    /// The derivative attributes must point at the states in the order the model integrates them;
    /// checked against the model's own state vector, not against the names the lookup uses.
    #[test]
    fn derivatives_point_at_the_model_states_in_state_order() {
        let mut model = Model::initialize(Params::plausible(), 0.0, Inputs::road(0.0)).unwrap();
        let state = [0.011, 0.022, 0.033, 0.044, 55.0, 0.0066];
        model.set_state(state).unwrap();
        let outputs = model.outputs().values();
        let derivatives = state_derivatives();
        assert_eq!(
            derivatives.iter().map(|v| v.vr).collect::<Vec<_>>(),
            [30, 31, 32, 33, 34, 35]
        );
        for (i, derivative) in derivatives.iter().enumerate() {
            assert_eq!(derivative.slot, Slot::Derivative(i));
            let state_var = state_of(derivative).unwrap();
            let value = match state_var.slot {
                Slot::Output(k) => outputs[k],
                Slot::State(k) => model.state()[k],
                _ => panic!("{} is not a state", state_var.name),
            };
            assert_eq!(value, state[i], "{} -> {}", derivative.name, state_var.name);
        }
        // FMI 2.0 indices are 1-based positions: time is 1, body_accel 2, ..., wheel_pos 5.
        assert_eq!(fmi2_index(by_name("time").unwrap()), 1);
        assert_eq!(fmi2_index(state_of(derivatives[0]).unwrap()), 5);
    }

    #[test]
    fn escaping_and_number_formats_are_valid_xml_values() {
        assert_eq!(
            escape(r#"a<b & "c" > 'd'"#),
            "a&lt;b &amp; &quot;c&quot; &gt; 'd'"
        );
        assert_eq!(real(1e-9), "0.000000001");
        assert_eq!(real(-300.0), "-300");
        assert_eq!(real(1.0 / 9.80665).parse::<f64>().unwrap(), 1.0 / 9.80665);
        assert_eq!(typed_value(VarType::Boolean, 1.0), "true");
        assert_eq!(typed_value(VarType::Integer, 1.0), "1");
    }

    #[test]
    fn both_descriptions_carry_every_variable_and_the_default_experiment() {
        for xml in [fmi2_model_description(), fmi3_model_description()] {
            for v in VARIABLES {
                let needle = format!("name=\"{}\" valueReference=\"{}\"", escape(v.name), v.vr);
                assert_eq!(xml.matches(&needle).count(), 1, "{}", v.name);
            }
            assert!(xml.contains(
                r#"<DefaultExperiment startTime="0" stopTime="10.24" stepSize="0.001"/>"#
            ));
        }
    }
}
