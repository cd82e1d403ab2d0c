//! `qcar spectra`: reads a time-series CSV, runs every estimator and writes `DIR/spectra.json`,
//! `DIR/spectra.csv` and the PNG figures, all or nothing.
//!
//! # Input
//! A CSV with a header row holding `time` \[s\] and the signal columns (other columns are ignored),
//! optionally preceded by `# key: value` comment lines, as the simulators write it. Every value of
//! the three columns used must be a finite number, `time` must increase strictly and uniformly:
//! each step within [`UNIFORM_TOLERANCE`] (relative) of the median step. The sampling rate is
//! `(n - 1) / (t_last - t_first)`. Errors name the file, the line and the column.
//!
//! # Output (see [`Analysis::to_json`] for the keys)
//! - `spectra.json`: the keys of `spectra.md`; undefined values are `null`;
//! - `spectra.csv`: one row per frequency bin, the per-bin arrays as columns (undefined: `NaN`);
//! - `psd.png`, `coherence.png`, `transfer.png` (|H1| and |H2|), `phase.png`, `xcorr.png`.
//!
//! Everything is computed, rendered and encoded in memory first; the files are then written into
//! a staging directory and moved into place, so a failure at any step leaves the output
//! directory as it was (and does not create it).

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::estimates::{self, RandomErrors};
use super::peaks::{self, Peak, MIN_PROMINENCE_DB};
use super::welch::{CrossSpectra, Welch, WelchSettings};
use super::xcorr::{self, CrossCorrelation};
use super::{plot, SpectraError};
use crate::timeseries::{format_number, quote};

/// Largest relative deviation of a time step from the median step still taken as uniform
/// sampling.
pub const UNIFORM_TOLERANCE: f64 = 1e-6;

/// What `qcar spectra` does: the file, the two columns and the estimator settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectraOptions {
    /// The time-series CSV.
    pub file: PathBuf,
    /// Column of the input signal x (e.g. `road_height`).
    pub input: String,
    /// Column of the output signal y (e.g. `body_accel`).
    pub output: String,
    /// Samples per segment (default 256).
    pub nperseg: usize,
    /// Segment overlap fraction (default 0.5).
    pub overlap: f64,
    /// Cross-correlation lags up to this many seconds each side (default 5).
    pub max_lag_s: f64,
    /// Output directory (default `spectra`).
    pub out_dir: PathBuf,
}

impl SpectraOptions {
    /// The defaults of `spectra.md` for `file`, `input` and `output`.
    pub fn new(file: impl Into<PathBuf>, input: &str, output: &str) -> Self {
        Self {
            file: file.into(),
            input: input.to_string(),
            output: output.to_string(),
            nperseg: 256,
            overlap: 0.5,
            max_lag_s: 5.0,
            out_dir: PathBuf::from("spectra"),
        }
    }

    /// The Welch settings.
    pub fn settings(&self) -> WelchSettings {
        WelchSettings {
            nperseg: self.nperseg,
            overlap: self.overlap,
        }
    }
}

/// What a run produced, for the CLI's summary.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectraSummary {
    /// Samples read.
    pub samples: usize,
    /// Sampling rate \[Hz\].
    pub rate_hz: f64,
    /// Number of averaged segments nd.
    pub averages: usize,
    /// The resonance peaks of |H1|.
    pub peaks: Vec<Peak>,
    /// The files written, in the output directory.
    pub files: Vec<PathBuf>,
}

/// The two signals of a time-series file and its sampling rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Signals {
    /// Sample times \[s\].
    pub time: Vec<f64>,
    /// The input column x.
    pub input: Vec<f64>,
    /// The output column y.
    pub output: Vec<f64>,
    /// `(n - 1) / (t_last - t_first)` \[Hz\].
    pub rate_hz: f64,
}

/// Reads `time`, `input` and `output` from the CSV at `path` (see the module documentation).
pub fn read_signals(path: &Path, input: &str, output: &str) -> Result<Signals, SpectraError> {
    let text = crate::timeseries::read_text(path).map_err(|e| SpectraError::Input(e.0))?;
    parse_signals(&text, &path.display().to_string(), input, output)
}

/// [`read_signals`] on text in memory; `origin` names it in errors (the project's one column
/// reader, [`crate::timeseries::parse_columns`]: finite numbers, uniform time).
pub fn parse_signals(
    text: &str,
    origin: &str,
    input: &str,
    output: &str,
) -> Result<Signals, SpectraError> {
    let columns = crate::timeseries::parse_columns(text, origin, &[input, output])
        .map_err(|e| SpectraError::Input(e.0))?;
    let mut values = columns.values.into_iter();
    Ok(Signals {
        time: columns.time,
        input: values.next().unwrap_or_default(),
        output: values.next().unwrap_or_default(),
        rate_hz: columns.rate_hz,
    })
}

/// Every estimate of `spectra.md` for one input/output pair.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    /// Sampling rate \[Hz\].
    pub rate_hz: f64,
    /// Samples of each signal.
    pub samples: usize,
    /// The Welch settings.
    pub settings: WelchSettings,
    /// Gxx, Gyy, Gxy, frequencies and nd.
    pub spectra: CrossSpectra,
    /// Ordinary coherence per bin.
    pub coherence: Vec<Option<f64>>,
    /// |H1| per bin.
    pub h1_magnitude: Vec<Option<f64>>,
    /// Phase of H1 \[deg\], unwrapped from the lowest bin.
    pub h1_phase_deg: Vec<Option<f64>>,
    /// |H2| per bin.
    pub h2_magnitude: Vec<Option<f64>>,
    /// Bendat and Piersol random errors per bin.
    pub errors: RandomErrors,
    /// The normalized cross-correlation.
    pub xcorr: CrossCorrelation,
    /// Hann equivalent noise bandwidth Be \[Hz\] (for the bias errors).
    pub noise_bandwidth_hz: f64,
    /// Resonance peaks of |H1|.
    pub peaks: Vec<Peak>,
}

/// Runs the Welch core once and derives every estimate from it.
pub fn analyse(
    x: &[f64],
    y: &[f64],
    rate_hz: f64,
    settings: WelchSettings,
    max_lag_s: f64,
) -> Result<Analysis, SpectraError> {
    let max_lag = xcorr::max_lag_samples(max_lag_s, rate_hz, x.len())?;
    let spectra = Welch::for_series(settings, rate_hz, x.len())?.cross(x, y)?;
    let coherence = estimates::coherence(&spectra);
    let h1_magnitude = estimates::h1_magnitude(&spectra);
    let noise_bandwidth_hz = estimates::hann_noise_bandwidth(rate_hz, settings.nperseg);
    let errors = estimates::random_errors(&coherence, spectra.averages);
    let peaks = peaks::find_peaks(
        &spectra.frequency_hz,
        &h1_magnitude,
        &errors.h,
        noise_bandwidth_hz,
    );
    Ok(Analysis {
        rate_hz,
        samples: x.len(),
        settings,
        h1_phase_deg: estimates::h1_phase_deg(&spectra),
        h2_magnitude: estimates::h2_magnitude(&spectra),
        errors,
        xcorr: xcorr::normalized_xcorr(x, y, max_lag, rate_hz),
        coherence,
        h1_magnitude,
        noise_bandwidth_hz,
        peaks,
        spectra,
    })
}

/// The `peak_rule` text of `spectra.json`.
pub fn peak_rule() -> String {
    format!(
        "local maxima of h1_magnitude (not the first or last bin) whose prominence, as \
         scipy.signal.peak_prominences defines it, is at least {MIN_PROMINENCE_DB:.2} dB \
         (peak / base >= sqrt(2)), also after lowering the peak and raising the base by their \
         error_h_random: peak (1 - e_peak) >= sqrt(2) base (1 + e_base); bandwidth_hz between \
         the -3 dB crossings interpolated linearly, damping_ratio = bandwidth_hz / \
         (2 frequency_hz), psd_bias_error = (1/3) (Be / bandwidth_hz)^2 with Be = \
         noise_bandwidth_hz = 1.5 rate_hz / nperseg"
    )
}

impl Analysis {
    /// `spectra.json`: one top-level key per line, arrays inline, numbers in their shortest
    /// round-trip form, undefined values `null`. The keys of `spectra.md`, in its order:
    /// `rate_hz`, `nperseg`, `overlap`, `averages`, `frequency_hz`, `psd_input`, `psd_output`,
    /// `csd_re`, `csd_im` (scipy's `csd(x, y)`, conj(X) Y), `coherence`, `h1_magnitude`,
    /// `h1_phase_deg`, `h2_magnitude`, `xcorr_lag_s`, `xcorr`, `error_psd_random`,
    /// `error_csd_random`, `error_coherence_random`, `error_h_random`, `peaks` (objects with
    /// `frequency_hz`, `magnitude`, `bandwidth_hz`, `damping_ratio`, `psd_bias_error`); then
    /// `input`, `output` (the column names), `samples`, `noverlap`, `window` (`"hann"`,
    /// periodic), `noise_bandwidth_hz` (Be) and `peak_rule`.
    ///
    /// The peaks are picked by a prominence rule (see [`super::peaks`]): local maxima of |H1|
    /// whose prominence (scipy's definition) is at least 3.01 dB, a factor sqrt(2), so that both
    /// half-power crossings exist, and still so after lowering the peak and raising its base by
    /// their random errors `error_h_random` (`peak (1 - e_peak) >= sqrt(2) base (1 + e_base)`),
    /// so that noise ripples are not taken for resonances; the rule is also written out in
    /// `peak_rule`.
    pub fn to_json(&self, input: &str, output: &str) -> String {
        let s = &self.spectra;
        let mut out = JsonObject::default();
        out.field("rate_hz", &self.rate_hz);
        out.field("nperseg", &self.settings.nperseg);
        out.field("overlap", &self.settings.overlap);
        out.field("averages", &s.averages);
        out.field("frequency_hz", &s.frequency_hz);
        out.field("psd_input", &s.gxx);
        out.field("psd_output", &s.gyy);
        out.field("csd_re", &s.gxy.iter().map(|c| c.re).collect::<Vec<_>>());
        out.field("csd_im", &s.gxy.iter().map(|c| c.im).collect::<Vec<_>>());
        out.field("coherence", &self.coherence);
        out.field("h1_magnitude", &self.h1_magnitude);
        out.field("h1_phase_deg", &self.h1_phase_deg);
        out.field("h2_magnitude", &self.h2_magnitude);
        out.field("xcorr_lag_s", &self.xcorr.lag_s);
        out.field("xcorr", &self.xcorr.r);
        out.field("error_psd_random", &self.errors.psd);
        out.field("error_csd_random", &self.errors.csd);
        out.field("error_coherence_random", &self.errors.coherence);
        out.field("error_h_random", &self.errors.h);
        out.field("peaks", &self.peaks);
        out.field("input", &input);
        out.field("output", &output);
        out.field("samples", &self.samples);
        out.field("noverlap", &self.settings.noverlap());
        out.field("window", &"hann");
        out.field("noise_bandwidth_hz", &self.noise_bandwidth_hz);
        out.field("peak_rule", &peak_rule());
        out.finish()
    }

    /// `spectra.csv`: a header row, then one row per frequency bin with `frequency_hz`,
    /// `psd_input`, `psd_output`, `csd_re`, `csd_im`, `coherence`, `h1_magnitude`,
    /// `h1_phase_deg`, `h2_magnitude` and the four `error_*_random` columns; undefined `NaN`.
    pub fn to_csv(&self) -> String {
        let s = &self.spectra;
        let number = |v: f64| format_number(v);
        let maybe = |v: Option<f64>| v.map_or_else(|| "NaN".to_string(), format_number);
        let mut out = String::from(
            "frequency_hz,psd_input,psd_output,csd_re,csd_im,coherence,h1_magnitude,\
             h1_phase_deg,h2_magnitude,error_psd_random,error_csd_random,\
             error_coherence_random,error_h_random\n",
        );
        for k in 0..s.frequency_hz.len() {
            let row = [
                number(s.frequency_hz[k]),
                number(s.gxx[k]),
                number(s.gyy[k]),
                number(s.gxy[k].re),
                number(s.gxy[k].im),
                maybe(self.coherence[k]),
                maybe(self.h1_magnitude[k]),
                maybe(self.h1_phase_deg[k]),
                maybe(self.h2_magnitude[k]),
                maybe(self.errors.psd[k]),
                maybe(self.errors.csd[k]),
                maybe(self.errors.coherence[k]),
                maybe(self.errors.h[k]),
            ];
            out.push_str(&row.join(","));
            out.push('\n');
        }
        out
    }
}

/// A JSON object written one top-level key per line.
#[derive(Default)]
struct JsonObject {
    text: String,
}

impl JsonObject {
    fn field(&mut self, key: &str, value: &impl Serialize) {
        self.text.push_str(if self.text.is_empty() {
            "{\n  "
        } else {
            ",\n  "
        });
        self.text
            .push_str(&serde_json::to_string(key).expect("a string"));
        self.text.push_str(": ");
        // Non-finite numbers become null (serde_json's rule), like undefined values.
        self.text
            .push_str(&serde_json::to_string(value).expect("plain data serializes"));
    }

    fn finish(mut self) -> String {
        self.text.push_str("\n}\n");
        self.text
    }
}

/// Refuses an analysis whose spectra are not finite numbers: finite samples whose squares or
/// sums overflow (values beyond about 1e154) would otherwise come out as `null` everywhere, and
/// so would a density that underflows (values below about 1e-154). Names the column(s) at fault
/// and their largest magnitude.
pub fn check_finite(
    analysis: &Analysis,
    x_values: &[f64],
    y_values: &[f64],
    input: &str,
    output: &str,
) -> Result<(), String> {
    let peak = |v: &[f64]| v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let too_large = |columns: String, values: f64, what: &str| {
        format!(
            "{columns}: values up to {values:e} are too large for the spectral estimates (the \
             {what} is not finite): rescale the data (another unit)"
        )
    };
    let (x, y) = (quote(input), quote(output));
    let both = || format!("columns {x} and {y}");
    let peak_xy = peak(x_values).max(peak(y_values));
    let s = &analysis.spectra;
    if s.gxx.iter().any(|g| !g.is_finite()) {
        return Err(too_large(
            format!("column {x}"),
            peak(x_values),
            "power spectral density",
        ));
    }
    if s.gyy.iter().any(|g| !g.is_finite()) {
        return Err(too_large(
            format!("column {y}"),
            peak(y_values),
            "power spectral density",
        ));
    }
    if s.gxy
        .iter()
        .any(|g| !(g.re.is_finite() && g.im.is_finite()))
    {
        return Err(too_large(both(), peak_xy, "cross spectral density"));
    }
    // Underflow: a varying column whose density is subnormal somewhere, or zero everywhere,
    // has lost its spectrum (every ratio of it would be undefined).
    for (name, values, g) in [(&x, x_values, &s.gxx), (&y, y_values, &s.gyy)] {
        let varies = values.iter().any(|v| *v != values[0]);
        let subnormal = g.iter().any(|v| *v != 0.0 && !v.is_normal());
        if varies && (subnormal || g.iter().all(|v| *v == 0.0)) {
            return Err(format!(
                "column {name}: values up to {:e} are too small for the spectral estimates (the \
                 power spectral density underflows): rescale the data (another unit)",
                peak(values)
            ));
        }
    }
    let coherence_lost = (0..s.gxx.len())
        .any(|k| s.gxx[k] > 0.0 && s.gyy[k] > 0.0 && analysis.coherence[k].is_none());
    if coherence_lost {
        return Err(too_large(both(), peak_xy, "coherence"));
    }
    Ok(())
}

/// Reads the file, analyses it and writes every output (all or nothing).
pub fn run(opts: &SpectraOptions) -> Result<SpectraSummary, SpectraError> {
    let settings = opts.settings();
    settings.validate()?;
    if !(opts.max_lag_s.is_finite() && opts.max_lag_s >= 0.0) {
        return Err(SpectraError::Settings(format!(
            "--max-lag must be a non-negative number of seconds, got {}",
            opts.max_lag_s
        )));
    }
    let signals = read_signals(&opts.file, &opts.input, &opts.output)?;
    let analysis = analyse(
        &signals.input,
        &signals.output,
        signals.rate_hz,
        settings,
        opts.max_lag_s,
    )
    .map_err(|e| SpectraError::Settings(format!("{}: {e}", opts.file.display())))?;
    check_finite(
        &analysis,
        &signals.input,
        &signals.output,
        &opts.input,
        &opts.output,
    )
    .map_err(|e| SpectraError::Input(format!("{}: {e}", opts.file.display())))?;
    let mut files = vec![
        (
            "spectra.json".to_string(),
            analysis.to_json(&opts.input, &opts.output).into_bytes(),
        ),
        ("spectra.csv".to_string(), analysis.to_csv().into_bytes()),
    ];
    files.extend(plot::figures(&analysis, &opts.input, &opts.output)?);
    crate::output::write_all(&opts.out_dir, &files).map_err(SpectraError::Output)?;
    Ok(SpectraSummary {
        samples: analysis.samples,
        rate_hz: analysis.rate_hz,
        averages: analysis.spectra.averages,
        peaks: analysis.peaks,
        files: files
            .iter()
            .map(|(name, _)| opts.out_dir.join(name))
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv_of(rows: &[(f64, f64, f64)]) -> String {
        let mut s = String::from("# source: test\n# rate: 10\ntime,x,other,y\n");
        for (t, x, y) in rows {
            s.push_str(&format!("{t},{x},7,{y}\n"));
        }
        s
    }

    #[test]
    fn reads_columns_after_comments_and_the_rate() {
        let rows: Vec<(f64, f64, f64)> = (0..5).map(|k| (k as f64 * 0.1, k as f64, -1.0)).collect();
        let s = parse_signals(&csv_of(&rows), "a.csv", "x", "y").unwrap();
        assert_eq!(s.input, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.output, vec![-1.0; 5]);
        assert!((s.rate_hz - 10.0).abs() < 1e-12);
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = parse_signals("time,x\n0,1\n1,2\n", "a.csv", "x", "y")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("a.csv:1: missing column 'y'"), "{e}");
        let text = "# c\ntime,x,y\n0,1,2\n0.1,abc,2\n";
        let e = parse_signals(text, "a.csv", "x", "y")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("a.csv:4: column 'x'"), "{e}");
        let e = parse_signals("time,x,y\n0,1,2\n0.1,NaN,2\n", "a.csv", "x", "y")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("a.csv:3: column 'x'") && e.contains("not finite"),
            "{e}"
        );
        let e = parse_signals("time,x,y\n0,1,2\n0.1,1,2\n0.1,1,2\n", "a.csv", "x", "y")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("a.csv:4: column 'time'") && e.contains("increase"),
            "{e}"
        );
        // Non-uniform: the fourth sample comes late; a blank line is still counted.
        let e = parse_signals(
            "time,x,y\n0,1,2\n0.1,1,2\n\n0.2,1,2\n0.35,1,2\n",
            "a.csv",
            "x",
            "y",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("a.csv:6: column 'time'") && e.contains("non-uniform"),
            "{e}"
        );
        let e = parse_signals("time,x,y\n0,1,2\n0.1,1\n", "a.csv", "x", "y")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("a.csv:3: column 'y': missing value (2 fields, the header has 3)"),
            "{e}"
        );
        assert!(e.lines().count() == 1);
        let e = parse_signals("time,x,y\n0,1,2\n", "a.csv", "x", "y")
            .unwrap_err()
            .to_string();
        assert!(e.contains("at least two samples"), "{e}");
    }

    #[test]
    fn extreme_magnitudes_give_the_same_estimates_or_an_error_naming_the_column() {
        let x = crate::spectral::testutil::white_noise(2048, 7);
        let y: Vec<f64> = x.iter().zip(&x[1..]).map(|(a, b)| a + 0.5 * b).collect();
        let x = &x[..y.len()];
        let scaled = |v: &[f64], s: f64| v.iter().map(|a| a * s).collect::<Vec<f64>>();
        let reference = analyse(x, &y, 100.0, WelchSettings::default(), 1.0).unwrap();
        // 1e100: |Gxy|^2 and the energy product overflow, the estimates do not.
        for s in [1e100, 1e-100] {
            let (xs, ys) = (scaled(x, s), scaled(&y, s));
            let a = analyse(&xs, &ys, 100.0, WelchSettings::default(), 1.0).unwrap();
            check_finite(&a, &xs, &ys, "x", "y").unwrap();
            for (got, want) in a.coherence.iter().zip(&reference.coherence) {
                let (got, want) = (got.unwrap(), want.unwrap());
                assert!(
                    (got - want).abs() < 1e-12,
                    "coherence {got} vs {want} at {s}"
                );
            }
            for (got, want) in a.xcorr.r.iter().zip(&reference.xcorr.r) {
                let (got, want) = (got.unwrap(), want.unwrap());
                assert!((got - want).abs() < 1e-12, "xcorr {got} vs {want} at {s}");
            }
        }
        // 1e160 and 1.7976931348623157e308: the densities overflow; 1e-300: they underflow.
        for (sx, sy, column, what) in [
            (1e160, 1.0, "column 'x'", "too large"),
            (1.0, 1e-300, "column 'y'", "too small"),
            (f64::MAX / 8.0, 1.0, "column 'x'", "too large"),
        ] {
            let (xs, ys) = (scaled(x, sx), scaled(&y, sy));
            let a = analyse(&xs, &ys, 100.0, WelchSettings::default(), 1.0).unwrap();
            let e = check_finite(&a, &xs, &ys, "x", "y").unwrap_err();
            assert!(e.starts_with(column) && e.contains(what), "{e}");
        }
        // A constant (here zero) column is undefined, not an error.
        let zeros = vec![0.0; y.len()];
        let a = analyse(x, &zeros, 100.0, WelchSettings::default(), 1.0).unwrap();
        check_finite(&a, x, &zeros, "x", "y").unwrap();
    }

    #[test]
    fn json_has_the_contract_keys_and_nulls() {
        let x = crate::spectral::testutil::white_noise(2048, 5);
        let y: Vec<f64> = x.iter().map(|v| 0.5 * v).collect();
        let a = analyse(&x, &y, 100.0, WelchSettings::default(), 1.0).unwrap();
        let json: serde_json::Value = serde_json::from_str(&a.to_json("x", "y")).unwrap();
        let keys = [
            "rate_hz",
            "nperseg",
            "overlap",
            "averages",
            "frequency_hz",
            "psd_input",
            "psd_output",
            "csd_re",
            "csd_im",
            "coherence",
            "h1_magnitude",
            "h1_phase_deg",
            "h2_magnitude",
            "xcorr_lag_s",
            "xcorr",
            "error_psd_random",
            "error_csd_random",
            "error_coherence_random",
            "error_h_random",
            "peaks",
        ];
        for key in keys {
            assert!(json.get(key).is_some(), "{key}");
        }
        assert_eq!(json["averages"], 15);
        assert_eq!(json["frequency_hz"].as_array().unwrap().len(), 129);
        assert_eq!(json["xcorr"].as_array().unwrap().len(), 201);
        assert!((json["h1_magnitude"][10].as_f64().unwrap() - 0.5).abs() < 1e-12);
        // y = x / 2 exactly: no resonance.
        assert_eq!(json["peaks"], serde_json::json!([]));
        let csv = a.to_csv();
        assert_eq!(csv.lines().count(), 130);
        assert!(csv.starts_with("frequency_hz,psd_input,"));
    }
}
