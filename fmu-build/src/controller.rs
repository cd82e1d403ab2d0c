//! The SkyhookController FMUs: what goes into each (binary, description, documentation,
//! licenses, parameter sets), all generated from the `qcar-controller` crate's table.

use std::fmt::Write;

use qcar_controller::law::{Gains, DEFAULT_GAINS};
use qcar_controller::model_description::{
    escape, fmi2_model_description, fmi3_model_description, real, COPYRIGHT, LICENSE,
    MODEL_DESCRIPTION,
};
use qcar_controller::variables::{
    gain, Causality, INSTANTIATION_TOKEN, MODEL_IDENTIFIER, MODEL_VERSION, UNITS, VARIABLES,
};

use crate::licenses::{self, Binary, Crate};
use crate::package::{Entry, FmiVersion};

/// The workspace package whose library is the controller's binary.
pub const PACKAGE: &str = "qcar-controller-fmu";
/// The library cargo builds for it.
pub const LIBRARY_FILE: &str = "libskyhook_controller.so";

/// The parameter sets shipped in `resources/` (and in the `.ssp`): name and gains.
pub const PARAMETER_SETS: [(&str, Gains); 2] = [
    ("skyhook", DEFAULT_GAINS),
    (
        "passive",
        Gains {
            c_sky: 0.0,
            c_ground: 0.0,
            force_max: DEFAULT_GAINS.force_max,
        },
    ),
];

pub fn file_name(version: FmiVersion) -> String {
    match version {
        FmiVersion::Fmi2 => format!("{MODEL_IDENTIFIER}-fmi2.fmu"),
        FmiVersion::Fmi3 => format!("{MODEL_IDENTIFIER}-fmi3.fmu"),
    }
}

pub fn model_description(version: FmiVersion) -> String {
    match version {
        FmiVersion::Fmi2 => fmi2_model_description(),
        FmiVersion::Fmi3 => fmi3_model_description(),
    }
}

/// The licenses index of the controller's binary.
pub fn licenses_index(linked: &[Crate]) -> String {
    licenses::index_text_for(
        &Binary {
            name: MODEL_IDENTIFIER,
            package: PACKAGE,
            copyright: COPYRIGHT,
            license: LICENSE,
        },
        linked,
    )
}

/// Every file of the controller FMU for `version`.
pub fn contents(version: FmiVersion, library: &[u8], linked: &[Crate]) -> Vec<Entry> {
    let mut entries = vec![
        Entry::text("modelDescription.xml".into(), model_description(version)),
        Entry {
            path: format!(
                "binaries/{}/{MODEL_IDENTIFIER}.so",
                version.platform_folder()
            ),
            data: library.to_vec(),
            executable: true,
        },
        Entry::text("documentation/index.html".into(), index_html()),
    ];
    for (path, text) in licenses::files_with_index(licenses_index(linked), linked) {
        entries.push(Entry::text(path, text));
    }
    for (name, gains) in PARAMETER_SETS {
        entries.push(Entry::text(
            format!("resources/{name}.ssv"),
            parameter_set(name, &gains),
        ));
    }
    entries
}

const SSV_NAMESPACE: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
const SSC_NAMESPACE: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";

/// The SSP 1.0 parameter set `name` of the controller (every parameter, with its unit).
pub fn parameter_set(name: &str, gains: &Gains) -> String {
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        out,
        "<ssv:ParameterSet xmlns:ssv=\"{SSV_NAMESPACE}\" xmlns:ssc=\"{SSC_NAMESPACE}\" version=\"1.0\" \
         name=\"{}\" generationTool=\"fmu-build {}\">",
        escape(name),
        env!("CARGO_PKG_VERSION")
    );
    out += "  <ssv:Parameters>\n";
    let mut used = Vec::new();
    for v in VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        let value = gain(gains, v.slot).expect("a parameter");
        let unit = v.unit.expect("every parameter has a unit");
        if !used.contains(&unit) {
            used.push(unit);
        }
        let _ = writeln!(
            out,
            "    <ssv:Parameter name=\"{}\" description=\"{}\"><ssv:Real value=\"{}\" unit=\"{}\"/></ssv:Parameter>",
            escape(v.name),
            escape(v.description),
            real(value),
            escape(unit)
        );
    }
    out += "  </ssv:Parameters>\n  <ssv:Units>\n";
    for u in UNITS.iter().filter(|u| used.contains(&u.name)) {
        let exponents: String = [("kg", u.kg), ("m", u.m), ("s", u.s)]
            .iter()
            .filter(|(_, e)| *e != 0)
            .map(|(k, e)| format!(" {k}=\"{e}\""))
            .collect();
        let _ = writeln!(
            out,
            "    <ssc:Unit name=\"{}\"><ssc:BaseUnit{exponents}/></ssc:Unit>",
            escape(u.name)
        );
    }
    out += "  </ssv:Units>\n</ssv:ParameterSet>\n";
    out
}

/// `documentation/index.html`: the law, the sign convention and the variables.
pub fn index_html() -> String {
    let mut rows = String::new();
    for v in &VARIABLES {
        let _ = writeln!(
            rows,
            "<tr><td><code>{}</code></td><td class=\"num\">{}</td><td>{}</td><td>{}</td><td class=\"num\">{}</td><td>{}</td></tr>",
            escape(v.name),
            v.vr,
            match v.causality {
                Causality::Independent => "independent",
                Causality::Parameter => "parameter (tunable)",
                Causality::Input => "input",
                Causality::Output => "output",
            },
            escape(v.unit.unwrap_or("1")),
            v.start.map(real).unwrap_or_default(),
            escape(v.description)
        );
    }
    let mut sets = String::new();
    for (name, g) in PARAMETER_SETS {
        let _ = writeln!(
            sets,
            "<tr><td><code>resources/{name}.ssv</code></td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>",
            real(g.c_sky),
            real(g.c_ground),
            real(g.force_max)
        );
    }
    format!(
        r##"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8"/>
<title>{MODEL_IDENTIFIER}: active-suspension controller</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em;line-height:1.45}}
table{{border-collapse:collapse;margin:1em 0}}th,td{{border:1px solid #bbb;padding:.2em .5em;text-align:left;vertical-align:top}}
th{{background:#eee}}td.num{{text-align:right;font-family:monospace}}code{{background:#f6f6f6}}</style>
</head>
<body>
<h1>{MODEL_IDENTIFIER}: active-suspension controller for the QuarterCar FMU</h1>
<p>{description}.</p>
<p>Model version {MODEL_VERSION}, instantiation token (FMI 2.0 <code>guid</code>) <code>{INSTANTIATION_TOKEN}</code>.
FMI 2.0 and FMI 3.0 Co-Simulation, x86_64 Linux. The controller has no state: its output is the law
of its inputs and parameters at every moment (direct feedthrough), and a communication step only
advances its time.</p>
<h2>Law and sign convention</h2>
<p><code>actuator_force = clamp(-c_sky * body_vel + c_ground * wheel_vel, -force.max, force.max)</code></p>
<p>The QuarterCar's <code>actuator_force</code> input pushes body and wheel apart when positive: it
accelerates the body upward and the wheel downward. <code>-c_sky * body_vel</code> therefore acts on
the body as a damper to an inertial reference ("skyhook"), and <code>+c_ground * wheel_vel</code>
acts on the wheel as a damper to the ground ("groundhook"). Connect the car's <code>body_vel</code>
and <code>wheel_vel</code> outputs to the inputs of the same names and this FMU's
<code>actuator_force</code> to the car's; the SSP archive <code>QuarterCarSkyhook-fmi2.ssp</code>
(or <code>-fmi3.ssp</code>) that the project builds does exactly that.</p>
<h2>Variables</h2>
<table>
<tr><th>name</th><th>value reference</th><th>causality</th><th>unit</th><th>start</th><th>description</th></tr>
{rows}</table>
<h2>Parameter sets (SSP 1.0 <code>.ssv</code>)</h2>
<table>
<tr><th>file</th><th>c_sky [N s/m]</th><th>c_ground [N s/m]</th><th>force.max [N]</th></tr>
{sets}</table>
<p>Third-party crates linked into the binary and their licenses: <code>documentation/licenses/</code>.</p>
</body>
</html>
"##,
        description = escape(MODEL_DESCRIPTION)
    )
}
