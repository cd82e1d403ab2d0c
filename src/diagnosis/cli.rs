//! `qcar diagnose RECORDING.csv [--baseline PARAMS.json] [--validation-fraction F]
//! [--validate-with OTHER.csv] [--calibrate NAME[=TOL|free],...] [--sensor-gain CHANNEL=PRIOR]...
//! [--sensor-delay CHANNEL=PRIOR]... [--out DIR]`.

use std::path::PathBuf;
use std::time::Instant;

use crate::model::Params;
use crate::paramfile;

use super::{diagnose, priors, recording, report, Options};

/// Diagnose the mismatch between a recording and the model (docs/guide/diagnose.md; every field
/// of diagnosis.json: docs/reference/diagnosis-json.md).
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
    /// Baseline parameters to calibrate besides wear, payload, actuator and sensors, comma-separated FMI names (e.g. m1,spring.c1,tire.c3,damper.x2,damper.x3), each NAME, NAME=TOL (a prior of that tolerance around the baseline's value, e.g. 0.2 or 20%) or NAME=free (no prior). A bare NAME keeps its kind's prior: masses 15 %, spring and tire rates 30 %, damper coefficients 40 %.
    #[arg(long, value_delimiter = ',')]
    pub calibrate: Vec<String>,
    /// A channel's sensor gain: CHANNEL=free, fixed, or a tolerance such as 0.05 or 5% (repeatable). Without it: accelerometers within ±10 %, susp_travel within ±5 %, encoders (body_pos, wheel_pos) fixed at 1.
    #[arg(long = "sensor-gain", value_name = "CHANNEL=PRIOR")]
    pub sensor_gain: Vec<String>,
    /// A channel's sensor delay against the road: CHANNEL=free (±50 ms), fixed (0), or a number of samples (repeatable). Without it: within ±3 samples.
    #[arg(long = "sensor-delay", value_name = "CHANNEL=PRIOR")]
    pub sensor_delay: Vec<String>,
    /// Output directory (diagnosis.json, report.md, plots, improved.json, signals.csv).
    #[arg(long, default_value = "diagnosis")]
    pub out: PathBuf,
}

/// The files of a diagnosis, by name in the output directory, with their contents.
pub type Files = Vec<(String, Vec<u8>)>;

impl DiagnoseArgs {
    /// The arguments' defaults for `recording`, as the command line has them.
    pub fn new(recording: impl Into<PathBuf>) -> Self {
        Self {
            recording: recording.into(),
            baseline: None,
            validation_fraction: 0.3,
            validate_with: None,
            calibrate: vec![],
            sensor_gain: vec![],
            sensor_delay: vec![],
            out: PathBuf::from("diagnosis"),
        }
    }

    /// Runs the diagnosis and prints its summary, having written the files into `out`.
    pub fn run(self) -> anyhow::Result<()> {
        let start = Instant::now();
        let (d, files) = self.diagnose(start)?;
        report::write(&self.out, &files)?;
        print!("{}", summary(&d, &self.out, start.elapsed().as_secs_f64()));
        Ok(())
    }

    /// Reads the inputs, diagnoses and renders every file of the output directory in memory
    /// (`diagnosis.json`, `report.md`, ...), writing nothing: what `qcar diagnose` and the
    /// Python module's `qcar.diagnose` share. `start` is when the work began (for the report's
    /// elapsed time).
    pub fn diagnose(&self, start: Instant) -> anyhow::Result<(super::Diagnosis, Files)> {
        let baseline = match &self.baseline {
            Some(arg) => paramfile::load(arg)?,
            None => Params::plausible(),
        };
        self.diagnose_with(&baseline, start)
    }

    /// [`diagnose`](Self::diagnose) with the baseline parameters given (`baseline` ignored).
    pub fn diagnose_with(
        &self,
        baseline: &Params,
        start: Instant,
    ) -> anyhow::Result<(super::Diagnosis, Files)> {
        let rec = recording::read(&self.recording)?;
        let other = match &self.validate_with {
            Some(path) => Some(recording::read(path)?),
            None => None,
        };
        let invalid = |e: String| super::DiagnosisError::Input(e);
        let sensors = priors::Overrides {
            gain: self
                .sensor_gain
                .iter()
                .map(|a| priors::parse_gain(a))
                .collect::<Result<_, _>>()
                .map_err(invalid)?,
            delay: self
                .sensor_delay
                .iter()
                .map(|a| priors::parse_delay(a))
                .collect::<Result<_, _>>()
                .map_err(invalid)?,
            measured_delay: vec![],
        };
        let options = Options {
            sensors,
            validation_fraction: self.validation_fraction,
            calibrate: self
                .calibrate
                .iter()
                .map(|s| s.trim().to_string())
                .filter(|s| !s.is_empty())
                .collect(),
        };
        let d = diagnose(&rec, other.as_ref(), baseline, &options)?;
        let files = report::render(
            &d.recording,
            d.other.as_ref(),
            &d,
            start.elapsed().as_secs_f64(),
        )?;
        Ok((d, files))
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
        "validation NRMSE, model alone (improved.json on the recorded road between its samples): improved {}; baseline {}; calibrated (k1 {:.3}, k2 {:.3}, k3 {:.3}, payload {:.1} kg) {}\n",
        nrmse(&d.improved_alone),
        nrmse(&d.baseline),
        w.k1,
        w.k2,
        w.k3,
        w.payload_mass,
        nrmse(&d.calibrated_alone),
    );
    s.push_str(&format!(
        "validation NRMSE through the calibrated sensors: improved {}; calibrated {}\n",
        nrmse(&d.improved),
        nrmse(&d.calibrated)
    ));
    if let Some(held) = &d.improved_held {
        s.push_str(&format!(
            "improved.json with the recorded samples held over each interval (qcar simulate, an FMU stepping at the recording's rate): {}\n",
            held.iter()
                .map(|(c, e)| format!("{} {:.3}", c.name(), e))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let bounded: Vec<&str> = d
        .improved_estimates
        .iter()
        .filter(|e| e.at_bound.is_some())
        .map(|e| e.name.as_str())
        .collect();
    if !bounded.is_empty() {
        s.push_str(&format!("at a bound: {}\n", bounded.join(", ")));
    }
    if let Some(w) = &d.weighing {
        let e = &w.escalation;
        s.push_str(&format!(
            "the baseline looked off ({}): weighed the manual as given with the wear and the library's effects against the manual calibrated ({}) within its tolerances, and both\n",
            e.reasons.join("; "),
            e.parameters.join(", ")
        ));
        for h in &w.hypotheses {
            s.push_str(&format!(
                "  {}: {}; criterion {:.1}{}{}\n",
                h.name,
                if h.findings.is_empty() {
                    "no finding".to_string()
                } else {
                    h.findings.join(", ")
                },
                h.criterion,
                h.implausible
                    .as_ref()
                    .map_or(String::new(), |why| format!(", not plausible: {why}")),
                if std::ptr::eq(h, &w.hypotheses[w.kept]) {
                    " (kept)"
                } else {
                    ""
                }
            ));
        }
        if let Some(lost) = w.lost_to() {
            s.push_str(&format!("escalation lost to {lost}\n"));
        }
    }
    let beyond: Vec<String> = super::report::calibration_estimates(d)
        .into_iter()
        .filter_map(|e| {
            let p = e.prior.filter(|p| p.beyond_tolerance())?;
            Some(format!(
                "{} {} against the manual's {} ({:.1} tolerances of {:.0} %)",
                e.name,
                super::stats::round6(e.value),
                super::stats::round6(p.value),
                p.z.abs(),
                100.0 * p.tolerance
            ))
        })
        .collect();
    if !beyond.is_empty() {
        s.push_str(&format!(
            "beyond two tolerances of the manual: {}\n",
            beyond.join("; ")
        ));
    }
    for (i, (c, _)) in d.recording.channels.iter().enumerate() {
        if let Some((g, sd)) =
            super::suspect::suspect_gain(&d.calibration, &d.improved_estimates, i, c.name())
        {
            s.push_str(&format!(
                "suspect gain: {} reads {:+.2} % off ({:.5} ± {:.1e}; its gain is fixed by its kind): check its scale\n",
                c.name(),
                100.0 * (g - 1.0),
                g,
                sd
            ));
        }
    }
    for n in &d.calibration.not_identifiable {
        s.push_str(&format!("not identifiable: {n}\n"));
    }
    if let Some(w) = &d.split.excitation_warning {
        s.push_str(&format!("warning: {w}\n"));
    }
    for l in &d.band_limits {
        s.push_str(&format!(
            "band-limited: {} (bandwidth {:.1} Hz, {}): judged below {:.1} Hz\n",
            l.channel.name(),
            l.bandwidth_hz,
            l.how,
            l.band.trusted_hz
        ));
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
            "finding: {} ({p}), validation gain {:.2} (model alone {:.2}){}\n",
            f.effect,
            f.validation_gain,
            f.validation_gain_model,
            if f.confirmed() {
                ", confirmed"
            } else {
                ", NOT CONFIRMED by the validation data (kept in improved.json as chosen)"
            }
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
