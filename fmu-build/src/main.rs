//! `cargo run --release -p fmu-build`: builds the workspace in release mode and writes
//! `target/fmu/QuarterCar-fmi2.fmu` and `target/fmu/QuarterCar-fmi3.fmu`, the controller's
//! `target/fmu/SkyhookController-fmi2.fmu` and `-fmi3.fmu`, each with the licenses of the crates
//! linked into its library (from `cargo metadata`) in `documentation/licenses/`, and the
//! co-simulation archives `target/fmu/QuarterCarSkyhook-fmi2.ssp` and `-fmi3.ssp`
//! (`cosim/SystemStructure.ssd` with the FMUs of that version and their parameter sets).
//! `cargo run -p fmu-build -- --write-model-description`: regenerates the committed FMI 3.0
//! `modelDescription.xml` at the repository root (no library build).

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};
use fmu_build::licenses::{linked_crates, linked_crates_of};
use fmu_build::package::{contents, write_fmu, FmiVersion};
use fmu_build::{controller, ssp};
use qcar::model_description::fmi3_model_description;

const USAGE: &str = "usage: fmu-build [--write-model-description]\n\
  (no option)                  build the workspace in release mode and write target/fmu/*.fmu, *.ssp\n\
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

/// Builds the cdylibs with the same cargo that runs us (`CARGO`), so toolchain overrides hold.
/// The whole workspace is built, not `-p qcar --lib`: the same feature resolution as the
/// scripts' `cargo build --release --workspace`, so nothing is compiled twice. Returns the
/// release folder.
fn build_libraries(root: &Path) -> Result<PathBuf> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| OsString::from("cargo"));
    let status = Command::new(&cargo)
        .args(["build", "--release", "--workspace"])
        .current_dir(root)
        .status()
        .with_context(|| format!("cannot run {}", cargo.to_string_lossy()))?;
    if !status.success() {
        bail!("cargo build --release --workspace failed ({status})");
    }
    Ok(target_dir(root).join("release"))
}

fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))
}

fn build_fmus(root: &Path) -> Result<()> {
    // The binaries are filed under the x86_64 Linux platform folders: refuse to mislabel another
    // platform's library.
    if !(cfg!(target_os = "linux") && cfg!(target_arch = "x86_64")) {
        bail!("fmu-build packages x86_64 Linux binaries only; this host is not x86_64 Linux");
    }
    let release = build_libraries(root)?;
    let out_dir = target_dir(root).join("fmu");
    std::fs::create_dir_all(&out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;

    let car_library = read(&release.join("libqcar.so"))?;
    let car_linked = linked_crates(root).context("listing the crates linked into the library")?;
    let controller_library = read(&release.join(controller::LIBRARY_FILE))?;
    let controller_linked = linked_crates_of(root, controller::PACKAGE)
        .context("listing the crates linked into the controller's library")?;
    for version in FmiVersion::ALL {
        let car = out_dir.join(version.file_name());
        write_fmu(&car, &contents(version, &car_library, &car_linked))?;
        println!("wrote {}", car.display());
        let control = out_dir.join(controller::file_name(version));
        write_fmu(
            &control,
            &controller::contents(version, &controller_library, &controller_linked),
        )?;
        println!("wrote {}", control.display());
        let archive = out_dir.join(ssp::file_name(version));
        write_fmu(&archive, &ssp::contents(&read(&car)?, &read(&control)?))?;
        println!("wrote {}", archive.display());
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
