//! `documentation/licenses/` of both FMUs: the project's own licence texts (the repository's
//! `LICENSE-MIT` and `LICENSE-APACHE`), and the license of every third-party crate linked into
//! the model's shared library, taken from the dependency tree when the FMUs are built.
//!
//! The crates are the normal (not dev, not build) dependency closure of the `qcar` package for
//! x86_64 Linux, as `cargo metadata --format-version 1 --filter-platform x86_64-unknown-linux-gnu`
//! resolves it, with only the optional dependencies the enabled features switch on. Procedural
//! macros (and what only they depend on) run in the compiler and are not linked, so they are not
//! listed. For each crate: its name, version, license expression and the text of every
//! `LICENSE*`, `LICENCE*`, `COPYING*` and `NOTICE*` file (and the manifest's `license-file`) in
//! its source directory. A crate that ships no such file gets the standard text of each license
//! its expression names, from the copies in `fmu-build/licenses/` (MIT and Apache-2.0 only; any
//! other license without a file stops the build, so that a new dependency is looked at).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::ffi::OsString;
use std::path::Path;
use std::process::Command;

use anyhow::{anyhow, bail, Context, Result};
use serde_json::Value;

/// The platform the FMU binaries are built for, as cargo names it.
pub const TARGET: &str = "x86_64-unknown-linux-gnu";
/// The package whose library is the FMU binary.
pub const PACKAGE: &str = "qcar";
/// Where the files go inside the FMU.
pub const FOLDER: &str = "documentation/licenses";

/// Standard license texts for crates that ship none: (SPDX identifier, text).
const STANDARD_TEXTS: [(&str, &str); 2] = [
    ("MIT", include_str!("../licenses/MIT.txt")),
    ("Apache-2.0", include_str!("../licenses/Apache-2.0.txt")),
];

/// The project's own licence files, from the repository's root: (file in the FMU's licenses
/// folder, text). The package is `MIT OR Apache-2.0`, either at the user's option.
pub const OWN: [(&str, &str); 2] = [
    ("LICENSE-MIT.txt", include_str!("../../LICENSE-MIT")),
    ("LICENSE-APACHE.txt", include_str!("../../LICENSE-APACHE")),
];

/// Fewer characters than this are no license text (but, say, the path of one).
const MIN_TEXT: usize = 64;

/// One license text of a crate.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LicenseText {
    /// The file it came from, relative to the crate's source directory, or
    /// `standard text of SPDX-ID` for a bundled standard text.
    pub source: String,
    pub text: String,
}

/// A third-party crate linked into the library.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Crate {
    pub name: String,
    pub version: String,
    /// The SPDX license expression of its manifest (`NONE` if it gives none).
    pub license: String,
    pub repository: Option<String>,
    pub authors: Vec<String>,
    pub texts: Vec<LicenseText>,
    /// License files of the package that hold no license text (e.g. `LICENSE` containing only
    /// `../LICENSE`, a link in the crate's repository packaged as its target path).
    pub notes: Vec<String>,
}

impl Crate {
    /// The crate's file in the FMU, `documentation/licenses/NAME-VERSION.txt`.
    pub fn file_name(&self) -> String {
        format!("{}-{}.txt", self.name, self.version)
    }

    /// Its license file: a header (name, version, expression, where the texts come from),
    /// then each text.
    pub fn file_text(&self) -> String {
        let mut out = format!(
            "{} {}\nlicense: {}\n",
            self.name, self.version, self.license
        );
        if let Some(repository) = &self.repository {
            out.push_str(&format!("repository: {repository}\n"));
        }
        if !self.authors.is_empty() {
            out.push_str(&format!("authors: {}\n", self.authors.join(", ")));
        }
        if self
            .texts
            .iter()
            .any(|t| t.source.starts_with("standard text"))
        {
            out.push_str(
                "The crate's package holds no license file; below are the standard texts of \
                 the licenses its expression names.\n",
            );
        }
        for t in &self.texts {
            out.push_str(&format!("\n===== {} =====\n\n", t.source));
            out.push_str(t.text.trim_end());
            out.push('\n');
        }
        out
    }
}

/// The index, `documentation/licenses/README.txt`, of the QuarterCar FMUs.
pub fn index_text(crates: &[Crate]) -> String {
    index_text_for(
        &Binary {
            name: "QuarterCar",
            package: PACKAGE,
            copyright: qcar::model_description::COPYRIGHT,
            license: qcar::model_description::LICENSE,
        },
        crates,
    )
}

/// The FMU binary whose linked crates an index lists.
#[derive(Debug, Clone, Copy)]
pub struct Binary<'a> {
    /// The model identifier (the binary's name in the FMU).
    pub name: &'a str,
    /// The workspace package whose library is the binary.
    pub package: &'a str,
    pub copyright: &'a str,
    pub license: &'a str,
}

/// The index of the licenses folder of `binary`'s FMUs.
pub fn index_text_for(binary: &Binary, crates: &[Crate]) -> String {
    let Binary {
        name,
        package,
        copyright,
        license,
    } = *binary;
    let mut out = format!(
        "Third-party crates linked into the {name} binary\n\n\
         The model's shared library is built from the Rust package '{package}' ({copyright}, \
         license {license}) and the {} crates below: the normal dependency closure of \
         '{package}' for {TARGET}, without the project's own workspace packages, read from \
         `cargo metadata` when this FMU was built (procedural macros, build scripts and their \
         dependencies are not linked and not listed). Each crate's file holds its license \
         expression and the license texts found in its source.\n\n\
         The project's own licence texts, the repository's LICENSE-MIT and LICENSE-APACHE: {} \
         and {} (license {license}: either, at your option).\n\n",
        crates.len(),
        OWN[0].0,
        OWN[1].0
    );
    let width = crates
        .iter()
        .map(|c| c.name.len() + c.version.len() + 1)
        .max()
        .unwrap_or(0);
    for c in crates {
        let id = format!("{} {}", c.name, c.version);
        out.push_str(&format!(
            "{id:width$}  {:40}  {}\n",
            c.license,
            c.file_name()
        ));
    }
    out
}

/// Every file of the licenses folder: (path inside the FMU, text), the index first.
pub fn files(crates: &[Crate]) -> Vec<(String, String)> {
    files_with_index(index_text(crates), crates)
}

/// [`files`] with another binary's index.
pub fn files_with_index(index: String, crates: &[Crate]) -> Vec<(String, String)> {
    std::iter::once((format!("{FOLDER}/README.txt"), index))
        .chain(
            OWN.iter()
                .map(|(file, text)| (format!("{FOLDER}/{file}"), text.to_string())),
        )
        .chain(
            crates
                .iter()
                .map(|c| (format!("{FOLDER}/{}", c.file_name()), c.file_text())),
        )
        .collect()
}

/// Runs `cargo metadata` on the workspace at `root` (with the cargo that runs us) and returns
/// the crates linked into the QuarterCar library with their license texts, sorted by name and
/// version.
pub fn linked_crates(root: &Path) -> Result<Vec<Crate>> {
    linked_crates_of(root, PACKAGE)
}

/// [`linked_crates`] of another workspace package's library.
pub fn linked_crates_of(root: &Path, package: &str) -> Result<Vec<Crate>> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| OsString::from("cargo"));
    let output = Command::new(&cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--filter-platform",
            TARGET,
        ])
        .current_dir(root)
        .output()
        .with_context(|| format!("cannot run {} metadata", cargo.to_string_lossy()))?;
    if !output.status.success() {
        bail!(
            "cargo metadata failed ({}): {}",
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    let metadata: Value =
        serde_json::from_slice(&output.stdout).context("cargo metadata: not JSON")?;
    let mut crates = Vec::new();
    for dependency in closure(&metadata, package)? {
        crates.push(with_texts(dependency)?);
    }
    Ok(crates)
}

fn str_of<'a>(v: &'a Value, key: &str) -> Result<&'a str> {
    v[key]
        .as_str()
        .ok_or_else(|| anyhow!("cargo metadata: no '{key}' string"))
}

fn array_of<'a>(v: &'a Value, key: &str) -> Result<&'a Vec<Value>> {
    v[key]
        .as_array()
        .ok_or_else(|| anyhow!("cargo metadata: no '{key}' array"))
}

/// The packages (metadata `packages` entries) of the normal dependency closure of `root_name`,
/// without it, without procedural macros and without the workspace's own packages (those
/// without a `source`, whose dependencies are still followed), sorted by name and version.
pub fn closure<'a>(metadata: &'a Value, root_name: &str) -> Result<Vec<&'a Value>> {
    let mut packages = HashMap::new();
    for p in array_of(metadata, "packages")? {
        packages.insert(str_of(p, "id")?, p);
    }
    let mut nodes = HashMap::new();
    for n in array_of(&metadata["resolve"], "nodes")? {
        nodes.insert(str_of(n, "id")?, n);
    }
    let root = packages
        .values()
        .find(|p| p["name"] == root_name && p["source"].is_null())
        .ok_or_else(|| anyhow!("cargo metadata: no workspace package '{root_name}'"))?;
    let is_proc_macro = |p: &Value| {
        p["targets"].as_array().is_some_and(|targets| {
            targets.iter().any(|t| {
                t["kind"]
                    .as_array()
                    .is_some_and(|k| k.contains(&"proc-macro".into()))
            })
        })
    };
    let mut seen = BTreeSet::new();
    let mut stack = vec![str_of(root, "id")?];
    while let Some(id) = stack.pop() {
        let node = nodes
            .get(id)
            .ok_or_else(|| anyhow!("cargo metadata: {id} is not resolved"))?;
        let package = packages[id];
        for dep in active_normal_dependencies(package, node)? {
            let dep_package = packages
                .get(dep)
                .ok_or_else(|| anyhow!("cargo metadata: unknown package {dep}"))?;
            if !is_proc_macro(dep_package) && seen.insert(dep) {
                stack.push(dep);
            }
        }
    }
    let mut out: Vec<&Value> = seen
        .iter()
        .map(|id| packages[id])
        .filter(|p| !p["source"].is_null())
        .collect();
    out.sort_by_key(|p| {
        (
            p["name"].as_str().unwrap_or("").to_string(),
            semver_key(p["version"].as_str().unwrap_or("")),
        )
    });
    Ok(out)
}

/// Numeric ordering of `MAJOR.MINOR.PATCH[-pre]` (the pre-release part as text).
fn semver_key(version: &str) -> (Vec<u64>, String) {
    let (core, pre) = version.split_once('-').unwrap_or((version, ""));
    (
        core.split('.').map(|p| p.parse().unwrap_or(0)).collect(),
        pre.to_string(),
    )
}

/// The package ids `node` depends on through normal edges that are switched on: `cargo
/// metadata` also lists optional dependencies that only a weak feature (`dep?/feature`) names,
/// which the build does not link.
fn active_normal_dependencies<'a>(package: &Value, node: &'a Value) -> Result<Vec<&'a str>> {
    let features: BTreeSet<&str> = array_of(node, "features")?
        .iter()
        .filter_map(Value::as_str)
        .collect();
    // Dependency names the enabled features switch on (implicit features are dependency names).
    let mut enabled: BTreeSet<&str> = features.clone();
    for f in &features {
        for v in package["features"][*f].as_array().into_iter().flatten() {
            let v = v.as_str().unwrap_or("");
            if let Some(dep) = v.strip_prefix("dep:") {
                enabled.insert(dep);
            } else if let Some((dep, _)) = v.split_once('/') {
                if !dep.ends_with('?') {
                    enabled.insert(dep);
                }
            }
        }
    }
    // Manifest entries of normal dependencies by the name the code uses.
    let mut declared: BTreeMap<String, Vec<&Value>> = BTreeMap::new();
    for d in array_of(package, "dependencies")? {
        if d["kind"].is_null() {
            let name = d["rename"].as_str().unwrap_or(str_of(d, "name")?);
            declared.entry(name.replace('-', "_")).or_default().push(d);
        }
    }
    let mut out = Vec::new();
    for dep in array_of(node, "deps")? {
        let normal = array_of(dep, "dep_kinds")?
            .iter()
            .any(|k| k["kind"].is_null());
        if !normal {
            continue;
        }
        let entries = declared.get(str_of(dep, "name")?).map_or(&[][..], |v| v);
        let active = entries.iter().any(|d| {
            d["optional"] != true || {
                let name = d["rename"].as_str().or(d["name"].as_str()).unwrap_or("");
                enabled.contains(name)
            }
        });
        if active {
            out.push(str_of(dep, "pkg")?);
        }
    }
    Ok(out)
}

/// Whether a file name is a license file: `LICENSE*`, `LICENCE*`, `COPYING*`, `NOTICE*`.
pub fn is_license_file(name: &str) -> bool {
    let upper = name.to_ascii_uppercase();
    ["LICENSE", "LICENCE", "COPYING", "NOTICE"]
        .iter()
        .any(|p| upper.starts_with(p))
}

/// The crate of a metadata package, with the texts of its license files (or standard texts).
fn with_texts(package: &Value) -> Result<Crate> {
    let name = str_of(package, "name")?.to_string();
    let version = str_of(package, "version")?.to_string();
    let license = package["license"].as_str().unwrap_or("NONE").to_string();
    let manifest = Path::new(str_of(package, "manifest_path")?);
    let dir = manifest
        .parent()
        .ok_or_else(|| anyhow!("{}: no directory", manifest.display()))?;
    let mut names: BTreeSet<String> = BTreeSet::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("cannot list {}", dir.display()))? {
        let entry = entry?;
        let file_name = entry.file_name().to_string_lossy().into_owned();
        if is_license_file(&file_name) && entry.file_type()?.is_file() {
            names.insert(file_name);
        }
    }
    if let Some(file) = package["license_file"].as_str() {
        names.insert(file.to_string());
    }
    let mut texts = Vec::new();
    let mut notes = Vec::new();
    for file in names {
        let path = dir.join(&file);
        let bytes =
            std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let text = String::from_utf8_lossy(&bytes).into_owned();
        if text.trim().len() < MIN_TEXT {
            notes.push(format!(
                "the package's {file} holds no license text, only {:?}",
                text.trim()
            ));
        } else {
            texts.push(LicenseText { source: file, text });
        }
    }
    if texts.is_empty() {
        for id in spdx_identifiers(&license) {
            let (_, text) = STANDARD_TEXTS
                .iter()
                .find(|(known, _)| *known == id)
                .ok_or_else(|| {
                    anyhow!(
                        "{name} {version} ships no license file and its license '{license}' names \
                         '{id}', of which fmu-build has no standard text: add it to \
                         fmu-build/licenses/ after checking the crate"
                    )
                })?;
            texts.push(LicenseText {
                source: format!("standard text of {id}"),
                text: text.to_string(),
            });
        }
    }
    if texts.is_empty() {
        bail!("{name} {version}: no license file and no license expression");
    }
    let authors = package["authors"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|a| a.as_str().map(str::to_string))
        .collect();
    Ok(Crate {
        name,
        version,
        license,
        repository: package["repository"].as_str().map(str::to_string),
        authors,
        texts,
        notes,
    })
}

/// The license identifiers of an SPDX expression (also the old `MIT/Apache-2.0` form).
pub fn spdx_identifiers(expression: &str) -> Vec<&str> {
    let mut ids: Vec<&str> = expression
        .split(|c: char| c.is_whitespace() || matches!(c, '/' | '(' | ')'))
        .filter(|t| !t.is_empty() && !matches!(*t, "OR" | "AND" | "WITH"))
        .collect();
    ids.dedup();
    ids
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spdx_and_file_names() {
        assert_eq!(spdx_identifiers("MIT OR Apache-2.0"), ["MIT", "Apache-2.0"]);
        assert_eq!(spdx_identifiers("MIT/Apache-2.0"), ["MIT", "Apache-2.0"]);
        assert_eq!(
            spdx_identifiers("(MIT OR Apache-2.0) AND Unicode-3.0"),
            ["MIT", "Apache-2.0", "Unicode-3.0"]
        );
        for name in [
            "LICENSE",
            "license-mit",
            "LICENSE-APACHE.md",
            "COPYING",
            "NOTICE.txt",
        ] {
            assert!(is_license_file(name), "{name}");
        }
        assert!(!is_license_file("README.md"));
    }

    #[test]
    fn semver_order_is_numeric() {
        assert!(semver_key("0.10.0") > semver_key("0.9.1"));
    }
}
