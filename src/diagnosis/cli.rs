//! `qcar diagnose RECORDING.csv [--baseline PARAMS.json] [--validation-fraction F]
//! [--validate-with OTHER.csv] [--calibrate NAME,...] [--out DIR]`.

use std::path::PathBuf;
use std::time::Instant;

use crate::model::Params;
use crate::paramfile;

use super::{diagnose, recording, report, Options};

/// Diagnose the mismatch between a recording and the model (../shared/spec/diagnosis.md).
#[derive(clap::Args, Debug)]
pub struct DiagnoseArgs {
    /// Recording CSV: time, road_height, body_accel or body_pos [, wheel_accel, susp_travel, actuator_force, wheel_pos].
    pub recording: PathBuf,
    /// Baseline parameter file (JSON object of FMI names to numbers) or a built-in set name (default: plausible).
    #[arg(long)]
    pub baseline: Option<String>,
    /// Fraction of the recording at its end used only for validation (without --validate-with).
    #[arg(long, default_value_t = 0.3)]
    pub validation_fraction: f64,
    /// A second recording of the same vehicle or rig that validates: the whole RECORDING then fits.
    #[arg(long)]
    pub validate_with: Option<PathBuf>,
    /// Baseline parameters to calibrate besides wear, payload, actuator and sensors, comma-separated FMI names (e.g. m1,spring.c1,tire.c3,damper.x2,damper.x3).
    #[arg(long, value_delimiter = ',')]
    pub calibrate: Vec<String>,
    /// Output directory (diagnosis.json, report.md, plots, improved.json, signals.csv).
    #[arg(long, default_value = "diagnosis")]
    pub out: PathBuf,
}

impl DiagnoseArgs {
    pub fn run(self) -> anyhow::Result<()> {
        let start = Instant::now();
        let baseline = match &self.baseline {
            Some(arg) => paramfile::load(arg)?,
            None => Params::plausible(),
        };
        let rec = recording::read(&self.recording)?;
        let other = match &self.validate_with {
            Some(path) => Some(recording::read(path)?),
            None => None,
        };
        let options = Options {
            validation_fraction: self.validation_fraction,
            calibrate: self
                .calibrate
                .iter()
                .map(|s| s.trim().to_string())
                .filter(|s| !s.is_empty())
                .collect(),
        };
        let d = diagnose(&rec, other.as_ref(), &baseline, &options)?;
        let files = report::render(&rec, other.as_ref(), &d, start.elapsed().as_secs_f64())?;
        report::write(&self.out, &files)?;
        print!("{}", summary(&d, &self.out, start.elapsed().as_secs_f64()));
        Ok(())
    }
}

fn nrmse(c: &super::compare::Comparison) -> String {
    c.validation_nrmse
        .iter()
        .map(|(ch, e)| format!("{} {:.3}", ch.name(), e))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The short human summary printed on success.
pub fn summary(d: &super::Diagnosis, out: &std::path::Path, elapsed: f64) -> String {
    let w = &d.calibrated.params;
    let mut s = format!(
        "validation NRMSE: baseline {}; calibrated (k1 {:.3}, k2 {:.3}, k3 {:.3}, payload {:.1} kg) {}; improved {}\n",
        nrmse(&d.baseline),
        w.k1,
        w.k2,
        w.k3,
        w.payload_mass,
        nrmse(&d.calibrated),
        nrmse(&d.improved)
    );
    let bounded: Vec<&str> = d
        .improved_estimates
        .iter()
        .filter(|e| e.at_bound.is_some())
        .map(|e| e.name.as_str())
        .collect();
    if !bounded.is_empty() {
        s.push_str(&format!("at a bound: {}\n", bounded.join(", ")));
    }
    for n in &d.calibration.not_identifiable {
        s.push_str(&format!("not identifiable: {n}\n"));
    }
    if let Some(w) = &d.split.excitation_warning {
        s.push_str(&format!("warning: {w}\n"));
    }
    if d.findings().is_empty() {
        s.push_str("no finding\n");
    }
    for f in d.findings() {
        let p = f
            .parameters
            .iter()
            .map(|(n, v)| format!("{n} = {v:.4}"))
            .collect::<Vec<_>>()
            .join(", ");
        s.push_str(&format!(
            "finding: {} ({p}), validation gain {:.2}\n",
            f.effect, f.validation_gain
        ));
    }
    s.push_str(&format!(
        "unexplained mismatch: {}\nwritten to {} in {:.1} s\n",
        d.unexplained,
        out.display(),
        elapsed
    ));
    s
}
