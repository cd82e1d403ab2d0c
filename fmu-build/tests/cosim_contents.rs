//! The SkyhookController FMUs and the co-simulation archives as fmu-build writes them, read back
//! with an independent XML parser: the controller's files, its licenses against `cargo tree`,
//! and the committed system structure against both FMUs' variable tables.

use std::collections::{BTreeMap, BTreeSet};

use fmu_build::controller::{self, PARAMETER_SETS};
use fmu_build::licenses::{linked_crates_of, TARGET};
use fmu_build::package::FmiVersion;
use fmu_build::ssp::{self, CAR_SOURCE, CONTROLLER_SOURCE, SYSTEM_STRUCTURE};
use qcar_controller::variables as ctl;
use roxmltree::{Document, Node};

const SSD_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const SSC_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const SSV_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";

fn ssd(node: Node, name: &str) -> bool {
    node.tag_name().namespace() == Some(SSD_NS) && node.tag_name().name() == name
}

fn children<'a>(node: Node<'a, 'a>, name: &'a str) -> impl Iterator<Item = Node<'a, 'a>> {
    node.children().filter(move |n| ssd(*n, name))
}

fn child<'a>(node: Node<'a, 'a>, name: &'a str) -> Node<'a, 'a> {
    children(node, name)
        .next()
        .unwrap_or_else(|| panic!("no ssd:{name} in <{}>", node.tag_name().name()))
}

/// name -> kind of the `ssd:Connectors` of an element (each with an `ssc:Real` type).
fn connectors(node: Node) -> BTreeMap<String, String> {
    let Some(block) = children(node, "Connectors").next() else {
        return BTreeMap::new();
    };
    children(block, "Connector")
        .map(|c| {
            assert!(
                c.children()
                    .any(|t| t.tag_name().namespace() == Some(SSC_NS)
                        && t.tag_name().name() == "Real"),
                "connector {:?} has no ssc:Real type",
                c.attribute("name")
            );
            (
                c.attribute("name").unwrap().to_string(),
                c.attribute("kind").unwrap().to_string(),
            )
        })
        .collect()
}

/// The causality of a variable of the component's FMU, by name.
fn causality(component: &str, name: &str) -> Option<&'static str> {
    use qcar::variables::Causality as Q;
    match component {
        "car" => qcar::variables::by_name(name).map(|v| match v.causality {
            Q::Input => "input",
            Q::Output => "output",
            Q::Parameter => "parameter",
            Q::Independent => "independent",
            Q::Local => "local",
        }),
        "controller" => ctl::by_name(name).map(|v| match v.causality {
            ctl::Causality::Input => "input",
            ctl::Causality::Output => "output",
            ctl::Causality::Parameter => "parameter",
            ctl::Causality::Independent => "independent",
        }),
        other => panic!("unknown component {other}"),
    }
}

#[test]
fn the_system_structure_connects_the_variables_of_both_fmus() {
    let doc = Document::parse(SYSTEM_STRUCTURE).expect("well-formed SSD");
    let root = doc.root_element();
    assert!(ssd(root, "SystemStructureDescription"));
    assert_eq!(root.attribute("version"), Some("1.0"));
    let system = child(root, "System");
    let boundary = connectors(system);
    let mut components = BTreeMap::new();
    for comp in children(child(system, "Elements"), "Component") {
        let name = comp.attribute("name").unwrap();
        let source = comp.attribute("source").unwrap();
        assert_eq!(
            source,
            match name {
                "car" => CAR_SOURCE,
                _ => CONTROLLER_SOURCE,
            }
        );
        let conns = connectors(comp);
        for (connector, kind) in &conns {
            assert_eq!(
                causality(name, connector),
                Some(kind.as_str()),
                "{name}.{connector} is declared {kind}"
            );
        }
        components.insert(name.to_string(), conns);
    }
    assert_eq!(components.keys().collect::<Vec<_>>(), ["car", "controller"]);
    // Every connection runs from an output (or a system input) to an input (or a system output),
    // every connected component input is driven once.
    let mut driven = BTreeSet::new();
    let mut links = BTreeSet::new();
    for c in children(child(system, "Connections"), "Connection") {
        let (start, end) = (c.attribute("startElement"), c.attribute("endElement"));
        let (from, to) = (
            c.attribute("startConnector").unwrap(),
            c.attribute("endConnector").unwrap(),
        );
        let kind_of = |element: Option<&str>, connector: &str| match element {
            None => boundary[connector].clone(),
            Some(e) => components[e][connector].clone(),
        };
        let (from_kind, to_kind) = (kind_of(start, from), kind_of(end, to));
        match (start, end) {
            (None, Some(_)) => {
                assert_eq!((from_kind.as_str(), to_kind.as_str()), ("input", "input"))
            }
            (Some(_), None) => {
                assert_eq!((from_kind.as_str(), to_kind.as_str()), ("output", "output"))
            }
            (Some(_), Some(_)) => {
                assert_eq!((from_kind.as_str(), to_kind.as_str()), ("output", "input"))
            }
            (None, None) => panic!("a connection from the system to itself"),
        }
        if let Some(e) = end {
            assert!(driven.insert((e, to)), "{e}.{to} is driven twice");
        }
        links.insert((start.unwrap_or("system"), from, end.unwrap_or("system"), to));
    }
    for loop_link in [
        ("car", "body_vel", "controller", "body_vel"),
        ("car", "wheel_vel", "controller", "wheel_vel"),
        ("controller", "actuator_force", "car", "actuator_force"),
        ("system", "road_height", "car", "road_height"),
    ] {
        assert!(links.contains(&loop_link), "missing {loop_link:?}");
    }
    // the controller's inputs are all driven
    for v in ctl::VARIABLES
        .iter()
        .filter(|v| v.causality == ctl::Causality::Input)
    {
        assert!(driven.contains(&("controller", v.name)), "{}", v.name);
    }
}

#[test]
fn the_archives_hold_the_fmus_and_every_parameter_set_bound() {
    let entries = ssp::contents(b"car", b"controller");
    let names: BTreeSet<&str> = entries.iter().map(|e| e.path.as_str()).collect();
    assert!(names.contains("SystemStructure.ssd"));
    assert_eq!(
        entries.iter().find(|e| e.path == CAR_SOURCE).unwrap().data,
        b"car"
    );
    let doc = Document::parse(SYSTEM_STRUCTURE).unwrap();
    for comp in doc.descendants().filter(|n| ssd(*n, "Component")) {
        let component = comp.attribute("name").unwrap();
        for binding in comp.descendants().filter(|n| ssd(*n, "ParameterBinding")) {
            let source = binding.attribute("source").unwrap();
            let entry = entries
                .iter()
                .find(|e| e.path == source)
                .unwrap_or_else(|| panic!("{source} is bound but not in the archive"));
            let text = String::from_utf8(entry.data.clone()).unwrap();
            let set = Document::parse(&text).expect("well-formed SSV");
            let parameters: Vec<_> = set
                .descendants()
                .filter(|n| {
                    n.tag_name().namespace() == Some(SSV_NS) && n.tag_name().name() == "Parameter"
                })
                .collect();
            assert!(!parameters.is_empty(), "{source}");
            for p in parameters {
                let name = p.attribute("name").unwrap();
                assert_eq!(
                    causality(component, name),
                    Some("parameter"),
                    "{source}: {name}"
                );
            }
        }
    }
    for version in FmiVersion::ALL {
        assert!(ssp::file_name(version).ends_with(".ssp"));
    }
}

#[test]
fn the_controller_fmu_holds_its_description_documentation_and_parameter_sets() {
    for version in FmiVersion::ALL {
        let entries = controller::contents(version, b"lib", &[]);
        let find = |path: &str| {
            entries
                .iter()
                .find(|e| e.path == path)
                .unwrap_or_else(|| panic!("{path} is not in the FMU"))
        };
        let md = String::from_utf8(find("modelDescription.xml").data.clone()).unwrap();
        assert_eq!(md, controller::model_description(version));
        let binary = find(&format!(
            "binaries/{}/SkyhookController.so",
            version.platform_folder()
        ));
        assert!(binary.executable);
        let html = String::from_utf8(find("documentation/index.html").data.clone()).unwrap();
        let options = roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        };
        let page = Document::parse_with_options(&html, options).expect("well-formed page");
        let text: String = page.descendants().filter_map(|n| n.text()).collect();
        for v in &ctl::VARIABLES {
            assert!(text.contains(v.name), "{} not documented", v.name);
        }
        for (name, gains) in PARAMETER_SETS {
            let ssv =
                String::from_utf8(find(&format!("resources/{name}.ssv")).data.clone()).unwrap();
            let doc = Document::parse(&ssv).unwrap();
            let value = |parameter: &str| -> f64 {
                doc.descendants()
                    .find(|n| n.attribute("name") == Some(parameter))
                    .and_then(|p| p.first_element_child())
                    .and_then(|r| r.attribute("value"))
                    .unwrap()
                    .parse()
                    .unwrap()
            };
            assert_eq!(value("c_sky"), gains.c_sky);
            assert_eq!(value("c_ground"), gains.c_ground);
            assert_eq!(value("force.max"), gains.force_max);
        }
    }
}

#[test]
fn every_crate_linked_into_the_controller_has_its_license_in_the_fmu() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap();
    let linked = linked_crates_of(root, controller::PACKAGE).expect("cargo metadata");
    let out = std::process::Command::new(env!("CARGO"))
        .args([
            "tree",
            "-p",
            controller::PACKAGE,
            "-e",
            "normal,no-proc-macro",
            "--target",
            TARGET,
            "--prefix",
            "none",
            "--format",
            "{p}|{l}",
        ])
        .current_dir(root)
        .output()
        .expect("cargo tree runs");
    assert!(out.status.success());
    // cargo tree names the workspace's own packages with their path: those are not third-party.
    let tree: BTreeSet<String> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.split('|').next())
        .filter(|package| !package.trim().is_empty() && !package.contains('('))
        .map(|package| {
            let mut words = package.split_whitespace();
            format!(
                "{} {}",
                words.next().unwrap(),
                words.next().unwrap().trim_start_matches('v')
            )
        })
        .collect();
    let ours: BTreeSet<String> = linked
        .iter()
        .map(|c| format!("{} {}", c.name, c.version))
        .collect();
    assert_eq!(ours, tree);
    assert!(ours.iter().any(|c| c.starts_with("fmi-sys ")));
    let entries = controller::contents(FmiVersion::Fmi2, b"lib", &linked);
    let index = entries
        .iter()
        .find(|e| e.path == "documentation/licenses/README.txt")
        .unwrap();
    let index = String::from_utf8(index.data.clone()).unwrap();
    assert!(index.contains("SkyhookController") && index.contains(controller::PACKAGE));
    for c in &linked {
        let file = format!("documentation/licenses/{}-{}.txt", c.name, c.version);
        assert!(entries.iter().any(|e| e.path == file), "{file}");
    }
}
