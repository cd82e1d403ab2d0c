//! The `qcar spectra` command-line arguments (the subcommand itself lives in `src/main.rs`).

use std::path::PathBuf;
use std::time::Instant;

use super::report::{self, SpectraOptions};
use super::welch::Welch;
use super::{estimates, xcorr};

/// Spectral post-processing of a time-series CSV (`spectra.md`): PSDs, cross spectrum,
/// coherence, H1/H2, cross-correlation, resonance peaks and Bendat & Piersol errors, written to
/// DIR/spectra.json, DIR/spectra.csv and PNG plots.
#[derive(Debug, Clone, clap::Args)]
pub struct SpectraArgs {
    /// Time-series CSV: a `time` column [s, uniform] and signal columns (leading `# key: value`
    /// comment lines allowed).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Column of the input signal x (e.g. road_height).
    #[arg(long, value_name = "COL")]
    pub input: String,
    /// Column of the output signal y (e.g. body_accel).
    #[arg(long, value_name = "COL")]
    pub output: String,
    /// Samples per segment (and FFT length).
    #[arg(long, value_name = "N", default_value_t = 256)]
    pub nperseg: usize,
    /// Overlap of consecutive segments, a fraction in [0, 1); noverlap = floor(overlap * nperseg).
    #[arg(
        long,
        value_name = "F",
        default_value_t = 0.5,
        allow_negative_numbers = true
    )]
    pub overlap: f64,
    /// Cross-correlation lags up to S seconds on each side.
    #[arg(
        long = "max-lag",
        value_name = "S",
        default_value_t = 5.0,
        allow_negative_numbers = true
    )]
    pub max_lag: f64,
    /// Output directory.
    #[arg(long = "out", value_name = "DIR", default_value = "spectra")]
    pub out: PathBuf,
    /// Benchmark instead of writing: read FILE once, then time the estimators REPEATS times
    /// in memory (CSV parsing excluded) and print the best times as JSON on stdout
    /// (`scripts/bench_spectra.py` uses it).
    #[arg(long, value_name = "REPEATS", hide = true)]
    pub bench: Option<usize>,
}

impl SpectraArgs {
    /// The library options of these arguments.
    pub fn options(&self) -> SpectraOptions {
        SpectraOptions {
            file: self.file.clone(),
            input: self.input.clone(),
            output: self.output.clone(),
            nperseg: self.nperseg,
            overlap: self.overlap,
            max_lag_s: self.max_lag,
            out_dir: self.out.clone(),
        }
    }

    /// Runs the analysis and prints a short summary (or the benchmark times with `--bench`).
    pub fn run(self) -> anyhow::Result<()> {
        let opts = self.options();
        if let Some(repeats) = self.bench {
            println!("{}", benchmark(&opts, repeats.max(1))?);
            return Ok(());
        }
        let summary = report::run(&opts)?;
        println!(
            "spectra: {}: {} samples at {} Hz, {} averages of {} samples (overlap {})",
            opts.file.display(),
            summary.samples,
            summary.rate_hz,
            summary.averages,
            opts.nperseg,
            opts.overlap
        );
        if summary.peaks.is_empty() {
            println!("  no resonance peak of |H1| (prominence >= 3 dB)");
        }
        for p in &summary.peaks {
            let show = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.4}"));
            println!(
                "  peak {:.4} Hz: |H1| {:.6e}, half-power bandwidth {:.4} Hz, damping {}, PSD bias {}",
                p.frequency_hz,
                p.magnitude,
                p.bandwidth_hz,
                show(p.damping_ratio),
                show(p.psd_bias_error)
            );
        }
        println!(
            "  wrote {} files to {}",
            summary.files.len(),
            opts.out_dir.display()
        );
        Ok(())
    }
}

/// Best-of-`repeats` wall times [s] of the estimators on the file's signals, as a JSON object:
/// `spectra_s` (planning, Gxx, Gyy, Gxy, coherence, H1 magnitude and phase, H2, random errors:
/// the counterpart of scipy's welch + csd + coherence), `xcorr_s` (the cross-correlation over
/// the lag range) and `read_s` (reading the CSV once, not repeated).
fn benchmark(opts: &SpectraOptions, repeats: usize) -> anyhow::Result<String> {
    let start = Instant::now();
    let s = report::read_signals(&opts.file, &opts.input, &opts.output)?;
    let read_s = start.elapsed().as_secs_f64();
    let (x, y) = (&s.input, &s.output);
    let max_lag = xcorr::max_lag_samples(opts.max_lag_s, s.rate_hz, x.len())?;
    let mut best = [f64::INFINITY; 2];
    let mut averages = 0;
    let mut checksum = 0.0;
    for _ in 0..repeats {
        let start = Instant::now();
        let spectra = Welch::for_series(opts.settings(), s.rate_hz, x.len())?.cross(x, y)?;
        let coherence = estimates::coherence(&spectra);
        let h1 = estimates::h1_magnitude(&spectra);
        let phase = estimates::h1_phase_deg(&spectra);
        let h2 = estimates::h2_magnitude(&spectra);
        let errors = estimates::random_errors(&coherence, spectra.averages);
        best[0] = best[0].min(start.elapsed().as_secs_f64());
        averages = spectra.averages;
        checksum += [&coherence, &h1, &phase, &h2, &errors.h]
            .iter()
            .map(|v| v.iter().flatten().sum::<f64>())
            .sum::<f64>();

        let start = Instant::now();
        let r = xcorr::normalized_xcorr(x, y, max_lag, s.rate_hz);
        best[1] = best[1].min(start.elapsed().as_secs_f64());
        checksum += r.r.iter().flatten().sum::<f64>();
    }
    Ok(serde_json::json!({
        "samples": x.len(),
        "nperseg": opts.nperseg,
        "overlap": opts.overlap,
        "averages": averages,
        "max_lag_samples": max_lag,
        "repeats": repeats,
        "read_s": read_s,
        "spectra_s": best[0],
        "xcorr_s": best[1],
        "checksum": checksum,
    })
    .to_string())
}
