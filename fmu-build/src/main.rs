//! `cargo run --release -p fmu-build`: builds the qcar library in release mode and writes
//! `target/fmu/QuarterCar-fmi2.fmu` and `target/fmu/QuarterCar-fmi3.fmu`, with the licenses of
//! the crates linked into the library (from `cargo metadata`) in `documentation/licenses/`.
//! `cargo run -p fmu-build -- --write-model-description`: regenerates the committed FMI 3.0
//! `modelDescription.xml` at the repository root (no library build).

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};
use fmu_build::licenses::linked_crates;
use fmu_build::package::{contents, write_fmu, FmiVersion};
use qcar::model_description::fmi3_model_description;

const USAGE: &str = "usage: fmu-build [--write-model-description]\n\
  (no option)                  build the library in release mode and write target/fmu/*.fmu\n\
  --write-model-description    regenerate modelDescription.xml at the repository root";

/// The workspace root: fmu-build is a workspace member one level below it, and it is only ever
/// run from its own checkout through cargo, so the compile-time manifest path is the right anchor.
fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("fmu-build sits inside the workspace")
        .to_path_buf()
}

/// Cargo's target directory, honouring `CARGO_TARGET_DIR` as the child cargo will.
fn target_dir(root: &Path) -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(dir) => root.join(dir),
        None => root.join("target"),
    }
}

fn write_model_description(root: &Path) -> Result<()> {
    let path = root.join("modelDescription.xml");
    std::fs::write(&path, fmi3_model_description())
        .with_context(|| format!("cannot write {}", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}

/// Builds the cdylib with the same cargo that runs us (`CARGO`), so toolchain overrides hold.
/// The whole workspace is built, not `-p qcar --lib`: the same feature resolution as the
/// scripts' `cargo build --release --workspace`, so nothing is compiled twice.
fn build_library(root: &Path) -> Result<PathBuf> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| OsString::from("cargo"));
    let status = Command::new(&cargo)
        .args(["build", "--release", "--workspace"])
        .current_dir(root)
        .status()
        .with_context(|| format!("cannot run {}", cargo.to_string_lossy()))?;
    if !status.success() {
        bail!("cargo build --release --workspace failed ({status})");
    }
    Ok(target_dir(root).join("release").join("libqcar.so"))
}

fn build_fmus(root: &Path) -> Result<()> {
    // The binaries are filed under the x86_64 Linux platform folders: refuse to mislabel another
    // platform's library.
    if !(cfg!(target_os = "linux") && cfg!(target_arch = "x86_64")) {
        bail!("fmu-build packages x86_64 Linux binaries only; this host is not x86_64 Linux");
    }
    let library_path = build_library(root)?;
    let linked = linked_crates(root).context("listing the crates linked into the library")?;
    let library = std::fs::read(&library_path)
        .with_context(|| format!("cannot read {}", library_path.display()))?;
    let out_dir = target_dir(root).join("fmu");
    std::fs::create_dir_all(&out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    for version in FmiVersion::ALL {
        let path = out_dir.join(version.file_name());
        write_fmu(&path, &contents(version, &library, &linked))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = workspace_root();
    match args
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>()
        .as_slice()
    {
        [] => build_fmus(&root),
        ["--write-model-description"] => write_model_description(&root),
        ["-h" | "--help"] => {
            println!("{USAGE}");
            Ok(())
        }
        _ => bail!("unexpected arguments {args:?}\n{USAGE}"),
    }
}
