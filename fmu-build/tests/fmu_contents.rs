//! The generated XML, SSV and HTML parsed back with an independent XML parser, and an FMU archive
//! written and read back: what an importer will see, checked against the variable table.

use std::collections::HashMap;
use std::io::Read;

use fmu_build::documentation::index_html;
use fmu_build::licenses::{self, linked_crates, Crate};
use fmu_build::package::{contents, write_fmu, FmiVersion};
use fmu_build::ssv::parameter_set;
use qcar::model::params::PARAMETER_SETS;
use qcar::model::Params;
use qcar::model_description::{fmi2_model_description, fmi3_model_description};
use qcar::variables::{by_name, parameters, set_parameter, Causality, Slot, VARIABLES};
use roxmltree::{Document, Node};

/// The crates linked into the library, from `cargo metadata` (once per test run).
fn linked() -> &'static [Crate] {
    static LINKED: std::sync::OnceLock<Vec<Crate>> = std::sync::OnceLock::new();
    LINKED.get_or_init(|| {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .unwrap();
        linked_crates(root).expect("cargo metadata")
    })
}

fn children<'a>(node: Node<'a, 'a>, name: &str) -> Vec<Node<'a, 'a>> {
    node.children().filter(|n| n.has_tag_name(name)).collect()
}

fn child<'a>(node: Node<'a, 'a>, name: &str) -> Node<'a, 'a> {
    let found = children(node, name);
    assert_eq!(
        found.len(),
        1,
        "exactly one <{name}> in <{}>",
        node.tag_name().name()
    );
    found[0]
}

fn attr<'a>(node: Node<'a, '_>, name: &str) -> &'a str {
    node.attribute(name)
        .unwrap_or_else(|| panic!("<{}> has no {name}", node.tag_name().name()))
}

/// The model's state vector order, `[wheel_pos, wheel_vel, body_pos, body_vel]`: the states the
/// derivative attributes must name, in `ModelStructure` order.
const STATES: [&str; 6] = [
    "wheel_pos",
    "wheel_vel",
    "body_pos",
    "body_vel",
    "actuator_applied_force",
    "top_mount_deflection",
];

#[test]
fn fmi3_lists_every_value_reference_once_and_points_derivatives_at_states() {
    let text = fmi3_model_description();
    let doc = Document::parse(&text).expect("well-formed FMI 3.0 XML");
    let root = doc.root_element();
    assert_eq!(attr(root, "fmiVersion"), "3.0");
    let variables: Vec<_> = child(root, "ModelVariables")
        .children()
        .filter(Node::is_element)
        .collect();
    let mut count: HashMap<u32, usize> = HashMap::new();
    let mut by_vr = HashMap::new();
    for v in &variables {
        let vr: u32 = attr(*v, "valueReference").parse().unwrap();
        *count.entry(vr).or_default() += 1;
        by_vr.insert(vr, *v);
        let table = by_name(attr(*v, "name")).expect("a table name");
        assert_eq!(table.vr, vr, "{}", table.name);
    }
    assert_eq!(variables.len(), VARIABLES.len());
    for v in VARIABLES {
        assert_eq!(count.get(&v.vr), Some(&1), "VR {} ({})", v.vr, v.name);
    }

    let structure = child(root, "ModelStructure");
    let derivative_vrs: Vec<u32> = children(structure, "ContinuousStateDerivative")
        .iter()
        .map(|n| attr(*n, "valueReference").parse().unwrap())
        .collect();
    assert_eq!(derivative_vrs, [30, 31, 32, 33, 34, 35]);
    for (vr, state) in derivative_vrs.iter().zip(STATES) {
        let target: u32 = attr(by_vr[vr], "derivative").parse().unwrap();
        assert_eq!(attr(by_vr[&target], "name"), state);
    }
    let outputs: Vec<u32> = children(structure, "Output")
        .iter()
        .map(|n| attr(*n, "valueReference").parse().unwrap())
        .collect();
    let expected: Vec<u32> = VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .map(|v| v.vr)
        .collect();
    assert_eq!(outputs, expected);
    let unknowns: Vec<u32> = children(structure, "InitialUnknown")
        .iter()
        .map(|n| attr(*n, "valueReference").parse().unwrap())
        .collect();
    // Outputs, the states that are not outputs (the actuator lag, the top mount), then the
    // derivatives.
    let expected: Vec<u32> = expected
        .into_iter()
        .chain([13, 14])
        .chain(derivative_vrs)
        .collect();
    assert_eq!(unknowns, expected);
}

#[test]
fn fmi2_indices_point_at_the_right_variables() {
    let text = fmi2_model_description();
    let doc = Document::parse(&text).expect("well-formed FMI 2.0 XML");
    let root = doc.root_element();
    assert_eq!(attr(root, "fmiVersion"), "2.0");
    let scalars = children(child(root, "ModelVariables"), "ScalarVariable");
    assert_eq!(scalars.len(), VARIABLES.len());
    let name_at = |index: &str| attr(scalars[index.parse::<usize>().unwrap() - 1], "name");
    let mut seen = HashMap::new();
    for (sv, table) in scalars.iter().zip(VARIABLES) {
        assert_eq!(attr(*sv, "name"), table.name);
        assert_eq!(attr(*sv, "valueReference"), table.vr.to_string());
        *seen.entry(table.vr).or_insert(0) += 1;
        let typed: Vec<_> = sv.children().filter(Node::is_element).collect();
        assert_eq!(typed.len(), 1, "{}", table.name);
        if let Slot::Derivative(i) = table.slot {
            assert_eq!(
                name_at(attr(typed[0], "derivative")),
                STATES[i],
                "{}",
                table.name
            );
        } else {
            assert!(typed[0].attribute("derivative").is_none());
        }
    }
    assert!(seen.values().all(|n| *n == 1));

    let structure = child(root, "ModelStructure");
    let indices = |list: &str| -> Vec<String> {
        children(child(structure, list), "Unknown")
            .iter()
            .map(|n| attr(*n, "index").to_string())
            .collect()
    };
    let derivatives: Vec<&str> = indices("Derivatives").iter().map(|i| name_at(i)).collect();
    assert_eq!(
        derivatives,
        [
            "der(wheel_pos)",
            "der(wheel_vel)",
            "der(body_pos)",
            "der(body_vel)",
            "der(actuator_applied_force)",
            "der(top_mount_deflection)"
        ]
    );
    let outputs: Vec<&str> = indices("Outputs").iter().map(|i| name_at(i)).collect();
    let expected: Vec<&str> = VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .map(|v| v.name)
        .collect();
    assert_eq!(outputs, expected);
    let initial: Vec<usize> = indices("InitialUnknowns")
        .iter()
        .map(|i| i.parse().unwrap())
        .collect();
    assert!(
        initial.windows(2).all(|w| w[0] < w[1]),
        "InitialUnknowns must ascend: {initial:?}"
    );
    // Outputs, the actuator lag and top mount states (locals) and the derivatives.
    assert_eq!(initial.len(), outputs.len() + 2 + derivatives.len());
}

#[test]
fn ssv_files_hold_every_parameter_and_read_back_to_the_set() {
    for name in PARAMETER_SETS {
        let params = Params::named(name).unwrap();
        let text = parameter_set(name, &params);
        let doc = Document::parse(&text).expect("well-formed SSV");
        let root = doc.root_element();
        assert_eq!(root.tag_name().name(), "ParameterSet");
        assert_eq!(attr(root, "name"), name);
        let defined_units: Vec<&str> = root
            .descendants()
            .filter(|n| n.has_tag_name("Unit"))
            .map(|n| attr(n, "name"))
            .collect();
        let mut read_back = Params::plausible();
        let entries: Vec<_> = root
            .descendants()
            .filter(|n| n.has_tag_name("Parameter"))
            .collect();
        assert_eq!(entries.len(), parameters().count());
        for entry in entries {
            let value = entry.children().find(Node::is_element).unwrap();
            if let Some(unit) = value.attribute("unit") {
                assert!(defined_units.contains(&unit), "{unit} is not defined");
            }
            let number = match attr(value, "value") {
                "true" => 1.0,
                "false" => 0.0,
                v => v.parse().unwrap(),
            };
            set_parameter(&mut read_back, attr(entry, "name"), number).unwrap();
        }
        assert_eq!(read_back, params, "{name}");
    }
}

#[test]
fn documentation_is_well_formed_and_names_every_variable() {
    let html = index_html();
    let options = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    let doc =
        Document::parse_with_options(&html, options).expect("index.html is well-formed (X)HTML");
    let text: String = doc.descendants().filter_map(|n| n.text()).collect();
    for v in VARIABLES
        .iter()
        .filter(|v| v.causality != Causality::Independent)
    {
        assert!(
            text.contains(v.name),
            "documentation does not mention {}",
            v.name
        );
    }
    for phrase in [
        "x86_64 Linux",
        "200000 km",
        "400000 km",
        "ceil(h / step - 1e-6)",
        "300 N",
    ] {
        assert!(text.contains(phrase), "documentation lacks '{phrase}'");
    }
    assert!(!html.contains("http://") && !html.contains("https://") && !html.contains("<script"));
}

#[test]
fn an_fmu_archive_reads_back_with_the_platform_folder_of_its_version() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    let linked = linked();
    for version in FmiVersion::ALL {
        let entries = contents(version, b"not a real library", linked);
        let path = dir.join(version.file_name());
        write_fmu(&path, &entries).unwrap();
        let mut zip = zip::ZipArchive::new(std::fs::File::open(&path).unwrap()).unwrap();
        let mut names: Vec<String> = zip.file_names().map(str::to_string).collect();
        names.sort();
        let binary = format!("binaries/{}/QuarterCar.so", version.platform_folder());
        let mut expected = vec![
            binary.clone(),
            "documentation/index.html".to_string(),
            "modelDescription.xml".to_string(),
            "resources/paper-table1.json".to_string(),
            "resources/paper-table1.ssv".to_string(),
            "resources/plausible.json".to_string(),
            "resources/plausible.ssv".to_string(),
            "documentation/licenses/README.txt".to_string(),
            "documentation/licenses/LICENSE-MIT.txt".to_string(),
            "documentation/licenses/LICENSE-APACHE.txt".to_string(),
        ];
        expected.extend(
            linked
                .iter()
                .map(|c| format!("documentation/licenses/{}-{}.txt", c.name, c.version)),
        );
        expected.sort();
        assert_eq!(names, expected);
        let mut xml = String::new();
        zip.by_name("modelDescription.xml")
            .unwrap()
            .read_to_string(&mut xml)
            .unwrap();
        assert_eq!(xml, version.model_description());
        let so = zip.by_name(&binary).unwrap();
        assert_eq!(so.unix_mode().map(|m| m & 0o777), Some(0o755));
    }
}

/// The crates `cargo tree` (an independent walk of the same graph) shows as linked into the qcar
/// library for the FMU's platform: normal edges, procedural macros left out. "name version" ->
/// license expression.
fn cargo_tree_crates() -> HashMap<String, String> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap();
    let out = std::process::Command::new(env!("CARGO"))
        .args([
            "tree",
            "-p",
            "qcar",
            "-e",
            "normal,no-proc-macro",
            "--target",
        ])
        .arg(licenses::TARGET)
        .args(["--prefix", "none", "--format", "{p}|{l}"])
        .current_dir(root)
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        // cargo tree names the workspace's own packages (qcar, qcar-fmi-plumbing) with their
        // path: those are not third-party.
        .filter(|l| !l.trim().is_empty() && !l.split('|').next().unwrap_or("").contains('('))
        .map(|l| {
            let (package, license) = l.split_once('|').expect("name version|license");
            let mut words = package.split_whitespace();
            let name = words.next().unwrap();
            let version = words.next().unwrap().trim_start_matches('v');
            let license = license.trim_end_matches("(*)").trim();
            (format!("{name} {version}"), license.to_string())
        })
        .collect()
}

#[test]
fn every_linked_crate_has_its_license_in_the_fmu() {
    let linked = linked();
    let tree = cargo_tree_crates();
    let ours: HashMap<String, String> = linked
        .iter()
        .map(|c| (format!("{} {}", c.name, c.version), c.license.clone()))
        .collect();
    let mut missing: Vec<_> = tree.keys().filter(|k| !ours.contains_key(*k)).collect();
    let mut extra: Vec<_> = ours.keys().filter(|k| !tree.contains_key(*k)).collect();
    missing.sort();
    extra.sort();
    assert!(
        missing.is_empty() && extra.is_empty(),
        "not listed: {missing:?}; listed but not linked: {extra:?}"
    );
    assert!(linked.len() > 20, "{} crates", linked.len());
    for (id, license) in &tree {
        assert_eq!(&ours[id], license, "{id}");
    }

    let entries = contents(FmiVersion::Fmi3, b"lib", linked);
    let text_of = |path: &str| {
        let e = entries
            .iter()
            .find(|e| e.path == path)
            .unwrap_or_else(|| panic!("{path} is not in the FMU"));
        String::from_utf8(e.data.clone()).unwrap()
    };
    let index = text_of("documentation/licenses/README.txt");
    // The project's own licence: the repository's root files, as they are.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap();
    for (root_file, file) in [
        ("LICENSE-MIT", "LICENSE-MIT.txt"),
        ("LICENSE-APACHE", "LICENSE-APACHE.txt"),
    ] {
        let on_disk = std::fs::read_to_string(root.join(root_file)).unwrap();
        assert_eq!(text_of(&format!("documentation/licenses/{file}")), on_disk);
        assert!(index.contains(file), "{file} not in the index");
    }
    for c in linked {
        let file = format!("{}-{}.txt", c.name, c.version);
        assert!(
            index
                .lines()
                .any(|l| l.starts_with(&format!("{} {} ", c.name, c.version))
                    && l.contains(&c.license)
                    && l.ends_with(&file)),
            "the index has no line for {} {}",
            c.name,
            c.version
        );
        let text = text_of(&format!("documentation/licenses/{file}"));
        assert!(text.starts_with(&format!(
            "{} {}\nlicense: {}\n",
            c.name, c.version, c.license
        )));
        assert!(!c.texts.is_empty(), "{} has no license text", c.name);
        for t in &c.texts {
            assert!(
                t.text.trim().len() > 100,
                "{} {}: a short text",
                c.name,
                t.source
            );
            assert!(
                text.contains(t.text.trim_end()),
                "{}: {} missing",
                c.name,
                t.source
            );
            // the texts are licenses, not some other file
            let lower = t.text.to_lowercase();
            assert!(
                [
                    "permission",
                    "license",
                    "licence",
                    "copyright",
                    "public domain"
                ]
                .iter()
                .any(|w| lower.contains(w)),
                "{} {}: not a license text",
                c.name,
                t.source
            );
        }
        // a crate's own files are used when it has them
        let dir_has_files = c
            .texts
            .iter()
            .all(|t| !t.source.starts_with("standard text"));
        if !dir_has_files {
            for id in licenses::spdx_identifiers(&c.license) {
                assert!(
                    c.texts
                        .iter()
                        .any(|t| t.source == format!("standard text of {id}")),
                    "{}: no text for {id}",
                    c.name
                );
            }
        }
    }
}

#[test]
fn both_descriptions_name_author_copyright_and_license() {
    let manifest = include_str!("../../Cargo.toml");
    let license = manifest
        .lines()
        .find_map(|l| l.strip_prefix("license = "))
        .expect("the qcar manifest has a license")
        .trim_matches('"');
    for text in [fmi2_model_description(), fmi3_model_description()] {
        let doc = Document::parse(&text).unwrap();
        let root = doc.root_element();
        assert_eq!(attr(root, "author"), "the qcar developers");
        assert_eq!(
            attr(root, "copyright"),
            "Copyright (c) 2026 the qcar developers"
        );
        assert_eq!(attr(root, "license"), license);
    }
}
