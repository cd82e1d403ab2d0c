//! What goes into each FMU, and writing it as a zip archive.
//!
//! The archive is reproducible: entries in a fixed order, the zip format's default timestamp
//! (1980-01-01, the `time` feature of the zip crate is off) and fixed permissions, so two builds of
//! the same library give the same bytes.

use std::fs::File;
use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};
use qcar::model::params::PARAMETER_SETS;
use qcar::model::Params;
use qcar::model_description::{fmi2_model_description, fmi3_model_description};
use qcar::paramfile::to_json;
use qcar::variables::MODEL_IDENTIFIER;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

use crate::documentation::index_html;
use crate::licenses::{self, Crate};
use crate::ssv::parameter_set;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    Fmi2,
    Fmi3,
}

impl FmiVersion {
    pub const ALL: [FmiVersion; 2] = [FmiVersion::Fmi2, FmiVersion::Fmi3];

    /// The binaries folder for x86_64 Linux, the one platform built: FMI 2.0 names it `linux64`,
    /// FMI 3.0 by its platform tuple `x86_64-linux`.
    pub fn platform_folder(self) -> &'static str {
        match self {
            FmiVersion::Fmi2 => "linux64",
            FmiVersion::Fmi3 => "x86_64-linux",
        }
    }

    pub fn file_name(self) -> String {
        match self {
            FmiVersion::Fmi2 => format!("{MODEL_IDENTIFIER}-fmi2.fmu"),
            FmiVersion::Fmi3 => format!("{MODEL_IDENTIFIER}-fmi3.fmu"),
        }
    }

    pub fn model_description(self) -> String {
        match self {
            FmiVersion::Fmi2 => fmi2_model_description(),
            FmiVersion::Fmi3 => fmi3_model_description(),
        }
    }
}

/// One file of an FMU archive.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// Path inside the archive, with forward slashes.
    pub path: String,
    pub data: Vec<u8>,
    pub executable: bool,
}

impl Entry {
    pub fn text(path: String, text: String) -> Self {
        Self {
            path,
            data: text.into_bytes(),
            executable: false,
        }
    }
}

/// Every file of the FMU for `version`, `library` being the bytes of the shared library and
/// `linked` the third-party crates in it (their licenses go to `documentation/licenses/`).
pub fn contents(version: FmiVersion, library: &[u8], linked: &[Crate]) -> Vec<Entry> {
    let mut entries = vec![
        Entry::text("modelDescription.xml".into(), version.model_description()),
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
    for (path, text) in licenses::files(linked) {
        entries.push(Entry::text(path, text));
    }
    for name in PARAMETER_SETS {
        let params = Params::named(name).expect("PARAMETER_SETS names built-in sets");
        entries.push(Entry::text(
            format!("resources/{name}.ssv"),
            parameter_set(name, &params),
        ));
        entries.push(Entry::text(
            format!("resources/{name}.json"),
            to_json(&params) + "\n",
        ));
    }
    entries
}

/// Writes `entries` as a deflated zip archive at `path`.
pub fn write_fmu(path: &Path, entries: &[Entry]) -> Result<()> {
    let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut zip = ZipWriter::new(file);
    for entry in entries {
        let mode = if entry.executable { 0o755 } else { 0o644 };
        let options = SimpleFileOptions::default()
            .compression_method(CompressionMethod::Deflated)
            .unix_permissions(mode);
        zip.start_file(entry.path.as_str(), options)
            .and_then(|()| zip.write_all(&entry.data).map_err(Into::into))
            .with_context(|| format!("cannot write {} into {}", entry.path, path.display()))?;
    }
    zip.finish()
        .with_context(|| format!("cannot finish {}", path.display()))?;
    Ok(())
}
