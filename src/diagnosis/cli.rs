//! `qcar diagnose RECORDING.csv [--baseline PARAMS.json] [--validation-fraction F] [--out DIR]`.

use std::path::PathBuf;
use std::time::Instant;

use crate::model::Params;
use crate::paramfile;

use super::{diagnose, recording, report};

/// Diagnose the mismatch between a recording and the model (../shared/spec/diagnosis.md).
#[derive(clap::Args, Debug)]
pub struct DiagnoseArgs {
    /// Recording CSV: time, road_height, body_accel [, wheel_accel, susp_travel, actuator_force, body_pos, wheel_pos].
    pub recording: PathBuf,
    /// Baseline parameter file (JSON object of FMI names to numbers) or a built-in set name (default: plausible).
    #[arg(long)]
    pub baseline: Option<String>,
    /// Fraction of the recording at its end used only for validation.
    #[arg(long, default_value_t = 0.3)]
    pub validation_fraction: f64,
    /// Output directory (diagnosis.json, report.md, plots, improved.json).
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
        let d = diagnose(&rec, &baseline, self.validation_fraction)?;
        let files = report::render(&rec, &d, start.elapsed().as_secs_f64())?;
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
    let mut s = format!(
        "validation NRMSE: baseline {}; wear (k1 {:.3}, k2 {:.3}, k3 {:.3}) {}; improved {}\n",
        nrmse(&d.baseline),
        d.wear.params.k1,
        d.wear.params.k2,
        d.wear.params.k3,
        nrmse(&d.wear),
        nrmse(&d.outcome.improved)
    );
    if d.outcome.findings.is_empty() {
        s.push_str("findings: none\n");
    }
    for f in &d.outcome.findings {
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
