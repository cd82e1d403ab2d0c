//! The measured numbers the verdicts are computed from, each with its key, what it is, its unit
//! and the file it comes from (`tables/measurements`). The verdict rules
//! ([`super::verdicts`]) read only this table, so every number a verdict quotes is in it.

use super::analysis::{Results, RunAnalysis, MAX_LAG_S};
use super::bendat;
use super::manifest::{ParamSet, Record};
use super::resonance::{ModeRow, Status, WearRow};
use super::tables::{col, Cell, Format, Table};

/// Band of the short-record coherence dip \[Hz\] (the body mode's region).
pub const DIP_BAND_HZ: (f64, f64) = (0.5, 5.0);
/// Band where the genuine nonlinear coherence loss shows \[Hz\].
pub const HIGH_BAND_HZ: (f64, f64) = (10.0, 50.0);
/// The whole band of the paper's figures that carries road excitation \[Hz\].
pub const FULL_BAND_HZ: (f64, f64) = (0.5, 50.0);
/// Band of the phase comparison \[Hz\].
pub const PHASE_BAND_HZ: (f64, f64) = (0.5, 20.0);
/// Lags beyond which the cross-correlation counts as its tail \[s\].
pub const TAIL_LAG_S: f64 = 3.0;

/// The keys of the measurements.
pub mod key {
    pub const COH_SHORT_MODEL: &str = "coherence_dip_short_plausible_g1";
    pub const COH_SHORT_MODEL_HZ: &str = "coherence_dip_short_plausible_g1_hz";
    pub const COH_SHORT_MODEL_G2: &str = "coherence_dip_short_plausible_g2";
    pub const COH_SHORT_LINEAR: &str = "coherence_dip_short_linear_g1";
    pub const COH_SHORT_LINEAR_HZ: &str = "coherence_dip_short_linear_g1_hz";
    pub const COH_SHORT_PAPER: &str = "coherence_dip_short_paper_g1";
    pub const COH_SHORT_FULL: &str = "coherence_min_short_plausible_g1";
    pub const COH_SHORT_FULL_HZ: &str = "coherence_min_short_plausible_g1_hz";
    pub const COH_LONG_MODEL_LF: &str = "coherence_dip_long_plausible_g1";
    pub const COH_LONG_MODEL_HF: &str = "coherence_high_long_plausible_g1";
    pub const COH_LONG_MODEL_HF_HZ: &str = "coherence_high_long_plausible_g1_hz";
    pub const COH_LONG_LINEAR_HF: &str = "coherence_high_long_linear_g1";
    pub const COH_DIFF_LONG: &str = "coherence_wear_diff_long";
    pub const COH_DIFF_LONG_HZ: &str = "coherence_wear_diff_long_hz";
    pub const COH_DIFF_LONG_SIGMA: &str = "coherence_wear_diff_long_sigma";
    pub const COH_DIFF_SHORT: &str = "coherence_wear_diff_short";
    pub const COH_DIFF_SHORT_HZ: &str = "coherence_wear_diff_short_hz";
    pub const COH_DIFF_SHORT_SIGMA: &str = "coherence_wear_diff_short_sigma";
    pub const XCORR_PEAK_LONG: &str = "xcorr_peak_long_g1";
    pub const XCORR_PEAK_LAG_LONG: &str = "xcorr_peak_lag_long_g1";
    pub const XCORR_TAIL_LONG: &str = "xcorr_tail_long_g1";
    pub const XCORR_PEAK_SHORT: &str = "xcorr_peak_short_g1";
    pub const XCORR_TAIL_SHORT: &str = "xcorr_tail_short_g1";
    pub const XCORR_PEAK_PAPER: &str = "xcorr_peak_short_paper_g1";
    pub const XCORR_TAIL_PAPER: &str = "xcorr_tail_short_paper_g1";
    pub const XCORR_DIFF_LONG: &str = "xcorr_wear_diff_long";
    pub const ROAD_PERIOD_SHORT: &str = "road_period_short";
    pub const TAPER_SHORT: &str = "xcorr_taper_short_at_max_lag";
    pub const RMS_BODY_CHANGE: &str = "rms_body_accel_change_long";
    pub const BODY_PEAK_HZ: &str = "body_peak_long_g1_hz";
    pub const WHEEL_PEAK_HZ: &str = "wheel_peak_long_g1_hz";
    pub const BODY_MODE_HZ: &str = "body_mode_g1_hz";
    pub const WHEEL_MODE_HZ: &str = "wheel_mode_g1_hz";
    pub const BODY_ZETA_G1: &str = "body_zeta_g1";
    pub const BODY_ZETA_G2: &str = "body_zeta_g2";
    pub const PAPER_BODY_PEAK_HZ: &str = "paper_body_peak_short_g1_hz";
    pub const PAPER_WHEEL_PEAK_HZ: &str = "paper_wheel_peak_short_g1_hz";
    pub const PAPER_BODY_MODE_HZ: &str = "paper_body_mode_g1_hz";
    pub const PAPER_WHEEL_MODE_HZ: &str = "paper_wheel_mode_g1_hz";
    pub const PAPER_BODY_ZETA: &str = "paper_body_zeta_g1";
    pub const PAPER_WHEEL_ZETA: &str = "paper_wheel_zeta_g1";
    pub const PAPER_FAILED_RUNS: &str = "paper_failed_runs";
    pub const MASS_RATIO: &str = "mass_ratio";
    pub const MIN_MODE_RATIO: &str = "min_wheel_body_ratio";
    pub const UNCOUPLED_BODY_HZ: &str = "paper_uncoupled_body_hz";
    pub const UNCOUPLED_WHEEL_HZ: &str = "paper_uncoupled_wheel_hz";
    pub const BODY_DF_LONG: &str = "body_wear_df_long";
    pub const WHEEL_DF_LONG: &str = "wheel_wear_df_long";
    pub const BODY_DGAIN_LONG: &str = "body_wear_dgain_long";
    pub const BODY_DGAIN_SIGMA: &str = "body_wear_dgain_long_sigma";
    pub const WHEEL_DGAIN_LONG: &str = "wheel_wear_dgain_long";
    pub const WHEEL_DGAIN_SIGMA: &str = "wheel_wear_dgain_long_sigma";
    pub const BODY_DF_MODAL: &str = "body_wear_df_modal";
    pub const WHEEL_DF_MODAL: &str = "wheel_wear_df_modal";
    pub const BIN_LONG: &str = "bin_spacing_long";
    pub const BIN_SHORT: &str = "bin_spacing_short";
    pub const BODY_RESOLVED_SHORT: &str = "body_peaks_resolved_short";
    pub const BODY_DGAIN_DAMPER: &str = "body_dgain_damper_only_linear";
    pub const WHEEL_DGAIN_DAMPER: &str = "wheel_dgain_damper_only_linear";
    pub const WHEEL_DGAIN_TIRE: &str = "wheel_dgain_tire_only_linear";
    pub const AW_LIN_SPRING: &str = "aw_change_spring_only_linear";
    pub const AW_LIN_DAMPER: &str = "aw_change_damper_only_linear";
    pub const AW_LIN_TIRE: &str = "aw_change_tire_only_linear";
    pub const AW_LIN_ALL: &str = "aw_change_all_linear";
    pub const PHASE_DIFF: &str = "phase_wear_diff_long";
    pub const PHASE_DIFF_HZ: &str = "phase_wear_diff_long_hz";
    pub const PHASE_DIFF_SIGMA: &str = "phase_wear_diff_long_sigma";
    pub const ND_SHORT: &str = "averages_short";
    pub const PSD_ERR_SHORT: &str = "psd_random_short";
    pub const PSD_ERR_SHORT_EFF: &str = "psd_random_short_effective";
    pub const ND_LONG: &str = "averages_long";
    pub const PSD_ERR_LONG: &str = "psd_random_long";
    pub const H_ERR_BODY_SHORT: &str = "h_random_body_short";
    pub const LOWEST_BIN_SHORT: &str = "lowest_bin_short";
    pub const NYQUIST: &str = "nyquist";
    pub const CYCLES_AT_01: &str = "cycles_of_0_1_hz_short";
    pub const BP_100_PSD: &str = "bp_100_blocks_psd";
    pub const BP_100_CSD: &str = "bp_100_blocks_csd";
    pub const BP_100_BIAS_RECT: &str = "bp_100_blocks_bias_rect";
    pub const BP_100_BIAS_HANN: &str = "bp_100_blocks_bias_hann";
    pub const BP_LITERAL_PSD: &str = "bp_literal_256_averages_psd";
    pub const BP_LITERAL_NPERSEG: &str = "bp_literal_256_averages_nperseg";
    pub const AW_G1: &str = "aw_long_g1";
    pub const AW_G2: &str = "aw_long_g2";
    pub const AW_CHANGE: &str = "aw_change_long";
    pub const VDV_CHANGE: &str = "vdv_change_long";
    pub const STROKE_CHANGE: &str = "susp_travel_change_long";
    pub const TIRE_LOAD_CHANGE: &str = "tire_load_change_long";
    pub const TANH_ARG_PAPER: &str = "tanh_argument_max_paper";
    pub const TANH_ARG_PLAUSIBLE: &str = "tanh_argument_max_plausible";
    pub const CUBIC_AT_18: &str = "maclaurin_cubic_at_1_8";
    pub const TANH_AT_18: &str = "tanh_at_1_8";
}

/// One measured number.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    pub key: &'static str,
    pub quantity: String,
    /// `None` when it could not be measured (a failed run, an unresolved peak).
    pub value: Option<f64>,
    pub unit: &'static str,
    pub source: String,
}

/// The measurements, by key.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Measurements(pub Vec<Measurement>);

impl Measurements {
    /// The value of `key` (`None` if absent or not measured).
    pub fn get(&self, key: &str) -> Option<f64> {
        self.0.iter().find(|m| m.key == key).and_then(|m| m.value)
    }

    fn put(
        &mut self,
        key: &'static str,
        quantity: impl Into<String>,
        value: Option<f64>,
        unit: &'static str,
        source: impl Into<String>,
    ) {
        self.0.push(Measurement {
            key,
            quantity: quantity.into(),
            value: value.filter(|v| v.is_finite()),
            unit,
            source: source.into(),
        });
    }

    /// `tables/measurements`.
    pub fn table(&self) -> Table {
        let mut t = Table::new(
            "measurements",
            "The measured numbers the verdicts are computed from",
            vec![
                col("key", "key", "", Format::Int),
                col("quantity", "quantity", "", Format::Int),
                col("value", "value", "", Format::Sig(4)),
                col("unit", "unit", "", Format::Int),
                col("source", "source", "", Format::Int),
            ],
        );
        for m in &self.0 {
            t.push(vec![
                Cell::text(m.key),
                Cell::text(&m.quantity),
                Cell::maybe(m.value, "not measured"),
                Cell::text(m.unit),
                Cell::text(&m.source),
            ]);
        }
        t
    }
}

/// `spectra/<id>/spectra.json` of a run.
pub fn spectra_file(results: &Results, set: ParamSet, group: u8, record: Record) -> String {
    format!(
        "spectra/{}/spectra.json",
        results.run(set, group, record).entry.id
    )
}

/// The smallest defined value of `values` over the bins in `band`, with its frequency.
fn band_min(f: &[f64], values: &[Option<f64>], band: (f64, f64)) -> Option<(f64, f64)> {
    f.iter()
        .zip(values)
        .filter(|(f, _)| **f >= band.0 && **f <= band.1)
        .filter_map(|(f, v)| v.map(|v| (*f, v)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The largest |a - b| over the bins in `band` with the combined one-sigma error there
/// (`sigma(k)` gives the absolute error of each estimate at bin k).
fn band_max_diff(
    f: &[f64],
    a: &[Option<f64>],
    b: &[Option<f64>],
    band: (f64, f64),
    sigma: impl Fn(usize) -> Option<f64>,
) -> Option<(f64, f64, Option<f64>)> {
    (0..f.len().min(a.len()).min(b.len()))
        .filter(|&k| f[k] >= band.0 && f[k] <= band.1)
        .filter_map(|k| Some((k, (a[k]? - b[k]?).abs())))
        .max_by(|x, y| x.1.total_cmp(&y.1))
        .map(|(k, d)| (f[k], d, sigma(k)))
}

fn xcorr_peak_and_tail(a: &RunAnalysis) -> (Option<(f64, f64)>, Option<f64>) {
    let x = &a.spectra.xcorr;
    let peak = x
        .lag_s
        .iter()
        .zip(&x.r)
        .filter_map(|(t, r)| r.map(|r| (*t, r.abs())))
        .max_by(|a, b| a.1.total_cmp(&b.1));
    let tail = x
        .lag_s
        .iter()
        .zip(&x.r)
        .filter(|(t, _)| t.abs() >= TAIL_LAG_S)
        .filter_map(|(_, r)| r.map(f64::abs))
        .reduce(f64::max);
    (peak, tail)
}

/// Every measurement of the study.
pub fn measure(results: &Results, modes: &[ModeRow], wear: &[WearRow]) -> Measurements {
    use key::*;
    use ParamSet::{LinearCopy, PaperTable1, Plausible};
    use Record::{Long, Short};
    let mut m = Measurements::default();
    let file = |set, group, record| spectra_file(results, set, group, record);
    let freq = |a: &RunAnalysis| a.spectra.spectra.frequency_hz.clone();

    // Coherence: the minimum in a band of one run, for some also where it lies.
    let dip = |set, group, record, band| {
        results
            .ok(set, group, record)
            .and_then(|a| band_min(&freq(a), &a.spectra.coherence, band))
    };
    for (key, hz_key, set, group, record, band) in [
        (
            COH_SHORT_MODEL,
            Some(COH_SHORT_MODEL_HZ),
            Plausible,
            1,
            Short,
            DIP_BAND_HZ,
        ),
        (COH_SHORT_MODEL_G2, None, Plausible, 2, Short, DIP_BAND_HZ),
        (
            COH_SHORT_LINEAR,
            Some(COH_SHORT_LINEAR_HZ),
            LinearCopy,
            1,
            Short,
            DIP_BAND_HZ,
        ),
        (COH_SHORT_PAPER, None, PaperTable1, 1, Short, DIP_BAND_HZ),
        (
            COH_SHORT_FULL,
            Some(COH_SHORT_FULL_HZ),
            Plausible,
            1,
            Short,
            FULL_BAND_HZ,
        ),
        (COH_LONG_MODEL_LF, None, Plausible, 1, Long, DIP_BAND_HZ),
        (
            COH_LONG_MODEL_HF,
            Some(COH_LONG_MODEL_HF_HZ),
            Plausible,
            1,
            Long,
            HIGH_BAND_HZ,
        ),
        (COH_LONG_LINEAR_HF, None, LinearCopy, 1, Long, HIGH_BAND_HZ),
    ] {
        let d = dip(set, group, record, band);
        // The quantity's words, where the manifest's name has a hyphen.
        let set_words = match set {
            LinearCopy => "linear copy",
            _ => set.name(),
        };
        let (lo, hi, r) = (band.0, band.1, record.name());
        m.put(
            key,
            format!("minimum coherence {lo}-{hi} Hz, {set_words}, group {group}, {r} record"),
            d.map(|d| d.1),
            "",
            file(set, group, record),
        );
        if let Some(hz_key) = hz_key {
            let frequency = d.map(|d| d.0);
            m.put(
                hz_key,
                "its frequency",
                frequency,
                "Hz",
                file(set, group, record),
            );
        }
    }
    for (record, keys) in [
        (Long, [COH_DIFF_LONG, COH_DIFF_LONG_HZ, COH_DIFF_LONG_SIGMA]),
        (
            Short,
            [COH_DIFF_SHORT, COH_DIFF_SHORT_HZ, COH_DIFF_SHORT_SIGMA],
        ),
    ] {
        let diff = results
            .ok(Plausible, 1, record)
            .zip(results.ok(Plausible, 2, record))
            .and_then(|(a, b)| {
                let abs_error = |x: &RunAnalysis, k: usize| {
                    Some(x.spectra.errors.coherence[k]? * x.spectra.coherence[k]?)
                };
                band_max_diff(
                    &freq(a),
                    &a.spectra.coherence,
                    &b.spectra.coherence,
                    FULL_BAND_HZ,
                    |k| Some(abs_error(a, k)?.hypot(abs_error(b, k)?)),
                )
            });
        let r = record.name();
        let src = format!(
            "{}, {}",
            file(Plausible, 1, record),
            file(Plausible, 2, record)
        );
        m.put(
            keys[0],
            format!("largest |coherence group 2 - group 1| 0.5-50 Hz, plausible, {r} record"),
            diff.map(|d| d.1),
            "",
            src.clone(),
        );
        m.put(
            keys[1],
            "its frequency",
            diff.map(|d| d.0),
            "Hz",
            src.clone(),
        );
        m.put(
            keys[2],
            "one sigma of that difference (random errors of both estimates)",
            diff.and_then(|d| d.2),
            "",
            src,
        );
    }

    // Cross-correlation.
    for (record, keys) in [
        (Long, [XCORR_PEAK_LONG, XCORR_TAIL_LONG]),
        (Short, [XCORR_PEAK_SHORT, XCORR_TAIL_SHORT]),
    ] {
        let (peak, tail) = results
            .ok(Plausible, 1, record)
            .map(xcorr_peak_and_tail)
            .unwrap_or((None, None));
        let r = record.name();
        m.put(
            keys[0],
            format!("largest |r| of road height -> body accel, plausible, group 1, {r} record"),
            peak.map(|p| p.1),
            "",
            file(Plausible, 1, record),
        );
        if record == Long {
            m.put(
                XCORR_PEAK_LAG_LONG,
                "its lag",
                peak.map(|p| p.0),
                "s",
                file(Plausible, 1, record),
            );
        }
        m.put(
            keys[1],
            format!("largest |r| at lags beyond {TAIL_LAG_S} s, {r} record"),
            tail,
            "",
            file(Plausible, 1, record),
        );
    }
    let (peak, tail) = results
        .ok(PaperTable1, 1, Short)
        .map(xcorr_peak_and_tail)
        .unwrap_or((None, None));
    m.put(
        XCORR_PEAK_PAPER,
        "largest |r|, paper-table1, group 1, short record",
        peak.map(|p| p.1),
        "",
        file(PaperTable1, 1, Short),
    );
    m.put(
        XCORR_TAIL_PAPER,
        format!("largest |r| at lags beyond {TAIL_LAG_S} s, paper-table1, group 1, short record"),
        tail,
        "",
        file(PaperTable1, 1, Short),
    );
    let diff = results
        .ok(Plausible, 1, Long)
        .zip(results.ok(Plausible, 2, Long))
        .map(|(a, b)| {
            a.spectra
                .xcorr
                .r
                .iter()
                .zip(&b.spectra.xcorr.r)
                .filter_map(|(x, y)| Some((x.as_ref()? - y.as_ref()?).abs()))
                .fold(0.0, f64::max)
        });
    m.put(
        XCORR_DIFF_LONG,
        "largest |r group 2 - r group 1|, plausible, long record",
        diff,
        "",
        format!("{}, {}", file(Plausible, 1, Long), file(Plausible, 2, Long)),
    );
    let period = results.study.manifest.roads.short.duration_s;
    m.put(
        ROAD_PERIOD_SHORT,
        "period of the short multisine road (its line spacing 1/T)",
        Some(period),
        "s",
        "runs/manifest.json",
    );
    m.put(
        TAPER_SHORT,
        format!(
            "factor 1 - tau/T of the biased cross-correlation at tau = {MAX_LAG_S} s, short record"
        ),
        Some(1.0 - MAX_LAG_S / period),
        "",
        "runs/manifest.json",
    );
    let rms_change = results
        .ok(Plausible, 1, Long)
        .zip(results.ok(Plausible, 2, Long))
        .map(|(a, b)| 100.0 * (b.rms_body_accel / a.rms_body_accel - 1.0));
    m.put(
        RMS_BODY_CHANGE,
        "change of rms body acceleration, group 1 -> 2, plausible, long record",
        rms_change,
        "%",
        "tables/comfort.csv",
    );

    // Resonances.
    let row = |set, group, record, mode: &str| {
        modes
            .iter()
            .find(|r| (r.set, r.group, r.record, r.mode) == (set, group, record, mode))
    };
    let peak_hz = |set, group, record, mode| {
        row(set, group, record, mode).and_then(|r| r.peak.as_ref().map(|p| p.0.frequency_hz))
    };
    let modal = |set, group, mode| row(set, group, Long, mode).and_then(|r| r.modal);
    let res = "tables/resonances.csv";
    m.put(
        BODY_PEAK_HZ,
        "body peak of |H1| (peak rule), plausible, group 1, long record",
        peak_hz(Plausible, 1, Long, "body"),
        "Hz",
        res,
    );
    m.put(
        WHEEL_PEAK_HZ,
        "wheel peak of |H1| (peak rule), plausible, group 1, long record",
        peak_hz(Plausible, 1, Long, "wheel"),
        "Hz",
        res,
    );
    m.put(
        BODY_MODE_HZ,
        "body modal frequency, plausible, group 1",
        modal(Plausible, 1, "body").map(|m| m.0),
        "Hz",
        res,
    );
    m.put(
        WHEEL_MODE_HZ,
        "wheel modal frequency, plausible, group 1",
        modal(Plausible, 1, "wheel").map(|m| m.0),
        "Hz",
        res,
    );
    m.put(
        BODY_ZETA_G1,
        "body modal damping ratio, plausible, group 1",
        modal(Plausible, 1, "body").map(|m| m.1),
        "",
        res,
    );
    m.put(
        BODY_ZETA_G2,
        "body modal damping ratio, plausible, group 2",
        modal(Plausible, 2, "body").map(|m| m.1),
        "",
        res,
    );
    m.put(
        PAPER_BODY_PEAK_HZ,
        "body peak of |H1| (peak rule), paper-table1, group 1, short record",
        peak_hz(PaperTable1, 1, Short, "body"),
        "Hz",
        res,
    );
    m.put(
        PAPER_WHEEL_PEAK_HZ,
        "wheel peak of |H1| (peak rule), paper-table1, group 1, short record",
        peak_hz(PaperTable1, 1, Short, "wheel"),
        "Hz",
        res,
    );
    m.put(
        PAPER_BODY_MODE_HZ,
        "body modal frequency, paper-table1, group 1",
        modal(PaperTable1, 1, "body").map(|m| m.0),
        "Hz",
        res,
    );
    m.put(
        PAPER_WHEEL_MODE_HZ,
        "wheel modal frequency, paper-table1, group 1",
        modal(PaperTable1, 1, "wheel").map(|m| m.0),
        "Hz",
        res,
    );
    m.put(
        PAPER_BODY_ZETA,
        "body modal damping ratio, paper-table1, group 1",
        modal(PaperTable1, 1, "body").map(|m| m.1),
        "",
        res,
    );
    m.put(
        PAPER_WHEEL_ZETA,
        "wheel modal damping ratio, paper-table1, group 1",
        modal(PaperTable1, 1, "wheel").map(|m| m.1),
        "",
        res,
    );
    let failed = results
        .runs
        .iter()
        .filter(|r| r.entry.set == PaperTable1 && r.outcome.is_err())
        .count();
    m.put(
        PAPER_FAILED_RUNS,
        "paper-table1 runs the simulator could not finish (of 4)",
        Some(failed as f64),
        "",
        "runs/manifest.json",
    );
    let p = &results.run(PaperTable1, 1, Short).params;
    let mu = p.m1 / p.sprung_mass();
    m.put(
        MASS_RATIO,
        "mass ratio m1/m2",
        Some(mu),
        "",
        "runs/manifest.json (params)",
    );
    let s = (1.0 + mu).sqrt();
    m.put(MIN_MODE_RATIO, "smallest wheel/body frequency ratio of any linear quarter car with this mass ratio, sqrt((sqrt(1+mu)+1)/(sqrt(1+mu)-1))", Some(((s + 1.0) / (s - 1.0)).sqrt()), "", "runs/manifest.json (params)");
    let two_pi = 2.0 * std::f64::consts::PI;
    m.put(
        UNCOUPLED_BODY_HZ,
        "uncoupled body estimate sqrt(c1/m2)/2pi, paper-table1",
        Some((p.c1 / p.sprung_mass()).sqrt() / two_pi),
        "Hz",
        "runs/manifest.json (params)",
    );
    m.put(
        UNCOUPLED_WHEEL_HZ,
        "uncoupled wheel estimate sqrt((c1+c3)/m1)/2pi, paper-table1",
        Some(((p.c1 + p.c3) / p.m1).sqrt() / two_pi),
        "Hz",
        "runs/manifest.json (params)",
    );

    // Wear.
    let w = |record, mode: &str| {
        wear.iter()
            .find(|r| (r.set, r.record, r.mode) == (Plausible, record, mode))
    };
    let wear_src = "tables/wear.csv";
    for (mode, keys) in [
        (
            "body",
            [
                BODY_DF_LONG,
                BODY_DGAIN_LONG,
                BODY_DGAIN_SIGMA,
                BODY_DF_MODAL,
            ],
        ),
        (
            "wheel",
            [
                WHEEL_DF_LONG,
                WHEEL_DGAIN_LONG,
                WHEEL_DGAIN_SIGMA,
                WHEEL_DF_MODAL,
            ],
        ),
    ] {
        let r = w(Long, mode);
        let peak_rule = r.filter(|r| r.basis == "peak rule");
        m.put(
            keys[0],
            format!("{mode} peak frequency change, group 1 -> 2, plausible, long record"),
            peak_rule.and_then(|r| Some(r.f2? - r.f1?)),
            "Hz",
            wear_src,
        );
        m.put(
            keys[1],
            format!("{mode} peak |H1| change, group 1 -> 2, plausible, long record"),
            peak_rule.and_then(|r| r.gain_change_pct),
            "%",
            wear_src,
        );
        m.put(
            keys[2],
            "one sigma of that change",
            peak_rule.and_then(|r| r.gain_change_sigma_pct),
            "%",
            wear_src,
        );
        m.put(
            keys[3],
            format!("{mode} modal frequency change, group 1 -> 2, plausible"),
            r.and_then(|r| r.modal_f).map(|(a, b)| b - a),
            "Hz",
            wear_src,
        );
    }
    let bin = |record| {
        results
            .ok(Plausible, 1, record)
            .map(|a| a.spectra.spectra.frequency_hz[1])
    };
    m.put(
        BIN_LONG,
        "bin spacing, long record (rate/1024)",
        bin(Long),
        "Hz",
        file(Plausible, 1, Long),
    );
    m.put(
        BIN_SHORT,
        "bin spacing, short record (rate/256)",
        bin(Short),
        "Hz",
        file(Plausible, 1, Short),
    );
    let resolved = [1, 2]
        .iter()
        .filter(|&&g| {
            row(Plausible, g, Short, "body").is_some_and(|r| r.status == Status::Resolved)
        })
        .count();
    m.put(
        BODY_RESOLVED_SHORT,
        "plausible short records (of 2) whose body peak the peak rule resolves",
        Some(resolved as f64),
        "",
        res,
    );
    let attribution =
        super::resonance::attribution_table(&results.run(Plausible, 1, Long).params, &results.road);
    let attr = |case: &str, column: &str| {
        attribution
            .lookup("worn", case, column)
            .and_then(Cell::number)
    };
    let attr_src = "tables/wear_attribution.csv";
    m.put(
        BODY_DGAIN_DAMPER,
        "linearized body |H| peak change, damper worn only",
        attr("damper only", "body_delta_gain_pct"),
        "%",
        attr_src,
    );
    m.put(
        WHEEL_DGAIN_DAMPER,
        "linearized wheel |H| peak change, damper worn only",
        attr("damper only", "wheel_delta_gain_pct"),
        "%",
        attr_src,
    );
    m.put(
        WHEEL_DGAIN_TIRE,
        "linearized wheel |H| peak change, tire worn only",
        attr("tire only", "wheel_delta_gain_pct"),
        "%",
        attr_src,
    );
    for (k, case) in [
        (AW_LIN_SPRING, "spring only"),
        (AW_LIN_DAMPER, "damper only"),
        (AW_LIN_TIRE, "tire only"),
        (AW_LIN_ALL, "all (group 2)"),
    ] {
        m.put(
            k,
            format!("linearized a_w change, {case} worn"),
            attr(case, "aw_change_pct"),
            "%",
            attr_src,
        );
    }

    // Phase.
    let phase = results
        .ok(Plausible, 1, Long)
        .zip(results.ok(Plausible, 2, Long))
        .and_then(|(a, b)| {
            band_max_diff(
                &freq(a),
                &a.spectra.h1_phase_deg,
                &b.spectra.h1_phase_deg,
                PHASE_BAND_HZ,
                |k| {
                    // The phase's standard deviation [rad] equals the normalized error of |H|.
                    Some(
                        a.spectra.errors.h[k]?
                            .hypot(b.spectra.errors.h[k]?)
                            .to_degrees(),
                    )
                },
            )
        });
    let src = format!("{}, {}", file(Plausible, 1, Long), file(Plausible, 2, Long));
    m.put(
        PHASE_DIFF,
        "largest |phase group 2 - group 1| 0.5-20 Hz, plausible, long record",
        phase.map(|p| p.1),
        "deg",
        src.clone(),
    );
    m.put(
        PHASE_DIFF_HZ,
        "its frequency",
        phase.map(|p| p.0),
        "Hz",
        src.clone(),
    );
    m.put(
        PHASE_DIFF_SIGMA,
        "one sigma of that difference",
        phase.and_then(|p| p.2),
        "deg",
        src,
    );

    // Statistical errors.
    let short = results.ok(Plausible, 1, Short);
    let nd_short = short.map(|a| a.spectra.spectra.averages);
    m.put(
        ND_SHORT,
        "averages of the short record (nperseg 256, overlap 0.5)",
        nd_short.map(|n| n as f64),
        "",
        file(Plausible, 1, Short),
    );
    m.put(
        PSD_ERR_SHORT,
        "PSD random error 1/sqrt(nd), short record",
        nd_short.map(|n| 1.0 / (n as f64).sqrt()),
        "",
        "tables/errors.csv",
    );
    m.put(
        PSD_ERR_SHORT_EFF,
        "the same, corrected for the 50 % overlap",
        nd_short
            .map(|n| 1.0 / bendat::effective_averages(n, 256, 0.5, bendat::Window::Hann).sqrt()),
        "",
        "tables/errors.csv",
    );
    let nd_long = results
        .ok(Plausible, 1, Long)
        .map(|a| a.spectra.spectra.averages);
    m.put(
        ND_LONG,
        "averages of the long record (nperseg 1024, overlap 0.5)",
        nd_long.map(|n| n as f64),
        "",
        file(Plausible, 1, Long),
    );
    m.put(
        PSD_ERR_LONG,
        "PSD random error 1/sqrt(nd), long record",
        nd_long.map(|n| 1.0 / (n as f64).sqrt()),
        "",
        "tables/errors.csv",
    );
    let h_err = row(Plausible, 1, Short, "body")
        .and_then(|r| r.best())
        .and_then(|(b, _)| b.error_h);
    m.put(
        H_ERR_BODY_SHORT,
        "|H| random error at the body resonance, short record",
        h_err,
        "",
        file(Plausible, 1, Short),
    );
    m.put(
        LOWEST_BIN_SHORT,
        "lowest non-zero frequency bin, short record",
        bin(Short),
        "Hz",
        file(Plausible, 1, Short),
    );
    let rate = results.study.manifest.roads.short.rate_hz;
    m.put(
        NYQUIST,
        "Nyquist frequency",
        Some(0.5 * rate),
        "Hz",
        "runs/manifest.json",
    );
    m.put(
        CYCLES_AT_01,
        "cycles of 0.1 Hz in the short record",
        Some(0.1 * period),
        "",
        "runs/manifest.json",
    );
    let measured = measured_for_errors(results, modes);
    let cases = bendat::cases(&measured);
    let figure = |label: &str, window| {
        cases
            .iter()
            .find(|c| {
                c.label.starts_with(label) && c.window == window && c.br_source.contains("seed")
            })
            .map(|c| c.figures())
    };
    let hundred = figure("100 blocks", bendat::Window::Rectangular);
    let hann = figure("100 blocks", bendat::Window::Hann);
    m.put(
        BP_100_PSD,
        "1/sqrt(nd) for 100 blocks of 1024 points",
        hundred.map(|f| f.psd_random),
        "",
        "tables/errors.csv",
    );
    m.put(
        BP_100_CSD,
        "1/(|gamma| sqrt(nd)) for nd = 100, gamma^2 = 0.72",
        hundred.and_then(|f| f.csd_random),
        "",
        "tables/errors.csv",
    );
    m.put(
        BP_100_BIAS_RECT,
        "(1/3)(Be/Br)^2, Be = 1/10.24 s, Br = 1.03 Hz",
        hundred.and_then(|f| f.bias),
        "",
        "tables/errors.csv",
    );
    m.put(
        BP_100_BIAS_HANN,
        "(1/3)(Be/Br)^2, Hann Be = 1.5 rate/1024, Br = 1.03 Hz",
        hann.and_then(|f| f.bias),
        "",
        "tables/errors.csv",
    );
    let literal = &cases[0];
    m.put(
        BP_LITERAL_PSD,
        "1/sqrt(256): 256 averages taken literally",
        Some(literal.figures().psd_random),
        "",
        "tables/errors.csv",
    );
    m.put(
        BP_LITERAL_NPERSEG,
        "segment length that gives 256 averages from 1024 points",
        Some(literal.nperseg as f64),
        "samples",
        "tables/errors.csv",
    );

    // Comfort.
    let long = |g| results.ok(Plausible, g, Long);
    let comfort_src = "tables/comfort.csv";
    m.put(
        AW_G1,
        "a_w, plausible, group 1, long record",
        long(1).map(|a| a.comfort.weighted_rms),
        "m/s²",
        comfort_src,
    );
    m.put(
        AW_G2,
        "a_w, plausible, group 2, long record",
        long(2).map(|a| a.comfort.weighted_rms),
        "m/s²",
        comfort_src,
    );
    let change = |f: fn(&RunAnalysis) -> f64| {
        long(1)
            .zip(long(2))
            .map(|(a, b)| 100.0 * (f(b) / f(a) - 1.0))
    };
    m.put(
        AW_CHANGE,
        "change of a_w, group 1 -> 2, plausible, long record",
        change(|a| a.comfort.weighted_rms),
        "%",
        comfort_src,
    );
    m.put(
        VDV_CHANGE,
        "change of VDV, group 1 -> 2, plausible, long record",
        change(|a| a.comfort.vdv),
        "%",
        comfort_src,
    );
    m.put(
        STROKE_CHANGE,
        "change of rms suspension travel, group 1 -> 2, plausible, long record",
        change(|a| a.rms_susp_travel),
        "%",
        comfort_src,
    );
    m.put(
        TIRE_LOAD_CHANGE,
        "change of rms dynamic tire load, group 1 -> 2, plausible, long record",
        change(|a| a.rms_tire_load),
        "%",
        comfort_src,
    );

    // The damper's tanh.
    let tanh_max = |set| {
        results
            .runs
            .iter()
            .filter(|r| r.entry.set == set)
            .filter_map(|r| r.outcome.as_ref().ok().map(|a| a.max_tanh_argument))
            .reduce(f64::max)
    };
    m.put(
        TANH_ARG_PAPER,
        "largest |d/(3 sigma_dz)| in the finished paper-table1 runs",
        tanh_max(PaperTable1),
        "",
        "runs (susp_travel)",
    );
    m.put(
        TANH_ARG_PLAUSIBLE,
        "largest |d/(3 sigma_dz)| in the plausible runs",
        tanh_max(Plausible),
        "",
        "runs (susp_travel)",
    );
    m.put(
        CUBIC_AT_18,
        "Maclaurin cubic u - u^3/3 at u = 1.8",
        Some(1.8 - 1.8f64.powi(3) / 3.0),
        "",
        "formula",
    );
    m.put(TANH_AT_18, "tanh(1.8)", Some(1.8f64.tanh()), "", "formula");
    m
}

/// The measured inputs of the error table: the body peak of `plausible` group 1.
pub fn measured_for_errors(results: &Results, modes: &[ModeRow]) -> bendat::Measured {
    let row = |record| {
        modes.iter().find(|r| {
            (r.set, r.group, r.record, r.mode) == (ParamSet::Plausible, 1, record, "body")
        })
    };
    let long = row(Record::Long);
    let long_peak = long.and_then(|r| r.peak.as_ref());
    // The short record at the long record's body-peak frequency (its bin may differ).
    let gamma2_short = results
        .ok(ParamSet::Plausible, 1, Record::Short)
        .zip(long_peak.map(|p| p.0.frequency_hz))
        .and_then(|(a, f)| {
            let freqs = &a.spectra.spectra.frequency_hz;
            let k = (0..freqs.len())
                .min_by(|&i, &j| (freqs[i] - f).abs().total_cmp(&(freqs[j] - f).abs()))?;
            a.spectra.coherence[k]
        });
    let samples = |record| {
        results
            .ok(ParamSet::Plausible, 1, record)
            .map(|a| a.samples)
            .unwrap_or(0)
    };
    bendat::Measured {
        rate_hz: results.study.manifest.roads.short.rate_hz,
        short_samples: samples(Record::Short),
        long_samples: samples(Record::Long),
        br_long_hz: long_peak.map(|p| p.0.bandwidth_hz),
        gamma2_long: long_peak.and_then(|p| p.1.coherence),
        gamma2_short,
    }
}

/// The check against seed-findings.md (`tables/seed_check`): what the independent
/// re-implementation measured, what this study measures, and whether they agree within the
/// stated tolerance.
pub fn seed_check_table(m: &Measurements, wear: &[WearRow]) -> Table {
    use key::*;
    let mut t = Table::new(
        "seed_check",
        "This study against the seed findings (what the paper's printed parameters give, measured: docs/model.md)",
        vec![
            col("quantity", "quantity", "", Format::Int),
            col("seed_value", "seed findings", "", Format::Sig(3)),
            col("this_study", "this study", "", Format::Sig(3)),
            col("unit", "unit", "", Format::Int),
            col("tolerance", "tolerance", "", Format::Sig(2)),
            col("agrees", "agrees", "", Format::Int),
            col("source", "from", "", Format::Int),
        ],
    );
    let wear_of = |mode: &str| {
        wear.iter()
            .find(|r| (r.set, r.record, r.mode) == (ParamSet::Plausible, Record::Long, mode))
    };
    let wheel = wear_of("wheel");
    // (quantity, seed-findings value, this study, unit, tolerance, basis)
    type Row<'a> = (&'a str, f64, Option<f64>, &'a str, f64, &'a str);
    let rows: Vec<Row> = vec![
        (
            "body modal frequency, group 1",
            2.04,
            m.get(BODY_MODE_HZ),
            "Hz",
            0.01,
            "linearization",
        ),
        (
            "body modal damping ratio, group 1",
            0.21,
            m.get(BODY_ZETA_G1),
            "",
            0.01,
            "linearization",
        ),
        (
            "wheel modal frequency, group 1",
            14.3,
            m.get(WHEEL_MODE_HZ),
            "Hz",
            0.1,
            "linearization",
        ),
        (
            "body |H1| peak, group 1, long record",
            2.15,
            m.get(BODY_PEAK_HZ),
            "Hz",
            m.get(BIN_LONG).unwrap_or(0.1),
            "peak rule (one bin)",
        ),
        (
            "wheel |H1| peak, group 1, long record",
            14.3,
            m.get(WHEEL_PEAK_HZ),
            "Hz",
            0.5,
            "peak rule (flat peak)",
        ),
        (
            "body frequency change, group 1 -> 2 (modal)",
            -0.12,
            m.get(BODY_DF_MODAL),
            "Hz",
            0.03,
            "linearization",
        ),
        (
            "body frequency change, group 1 -> 2 (|H1| peak)",
            -0.12,
            m.get(BODY_DF_LONG),
            "Hz",
            m.get(BIN_LONG).unwrap_or(0.1),
            "peak rule (one bin)",
        ),
        (
            "body modal damping ratio, group 2",
            0.16,
            m.get(BODY_ZETA_G2),
            "",
            0.01,
            "linearization",
        ),
        (
            "body |H1| peak change, group 1 -> 2",
            9.0,
            m.get(BODY_DGAIN_LONG),
            "%",
            3.0,
            "peak rule",
        ),
        (
            "wheel modal frequency, group 2",
            12.8,
            wheel.and_then(|w| w.modal_f).map(|f| f.1),
            "Hz",
            0.1,
            "linearization",
        ),
        (
            "wheel |H1| peak change, group 1 -> 2",
            -24.0,
            m.get(WHEEL_DGAIN_LONG),
            "%",
            3.0,
            "peak rule",
        ),
        (
            "rms suspension travel change, group 1 -> 2",
            9.0,
            m.get(STROKE_CHANGE),
            "%",
            2.0,
            "long record",
        ),
        (
            "short-record coherence dip of the linear copy (0.8 to 1.2 Hz)",
            1.0,
            m.get(COH_SHORT_LINEAR_HZ),
            "Hz",
            m.get(BIN_SHORT).unwrap_or(0.4),
            "minimum bin (one bin)",
        ),
        (
            "short-record coherence dip of the model (0.8 to 1.2 Hz)",
            1.0,
            m.get(COH_SHORT_MODEL_HZ),
            "Hz",
            m.get(BIN_SHORT).unwrap_or(0.4),
            "minimum bin (one bin)",
        ),
        (
            "minimum coherence 10-50 Hz, long record (0.86 to 0.93)",
            0.895,
            m.get(COH_LONG_MODEL_HF),
            "",
            0.035,
            "long record",
        ),
    ];
    for (quantity, seed, ours, unit, tol, source) in rows {
        let agrees = match ours {
            Some(v) if (v - seed).abs() <= tol * (1.0 + 1e-9) => "yes",
            Some(_) => "no",
            None => "not measured",
        };
        t.push(vec![
            Cell::text(quantity),
            Cell::Num(seed),
            Cell::maybe(ours, "not measured"),
            Cell::text(unit),
            Cell::Num(tol),
            Cell::text(agrees),
            Cell::text(source),
        ]);
    }
    t
}
