//! Resonances of road height -> body acceleration per set, group and record: the spectral
//! library's peaks of |H1| (its prominence rule, half-power bandwidth, damping estimate) next to
//! the linearization's mode and its |H| peak, and how wear (group 1 -> group 2) moves them.
//!
//! A spectral peak belongs to a mode when it lies within a factor
//! [`super::linear::PEAK_SEARCH_FACTOR`] of the linearization's |H| peak of that mode (the mode's
//! frequency if the linear |H| has no peak there); the nearest in log frequency wins. A mode
//! without such a peak is "not resolved" (the body mode of a 7-average record usually is not);
//! for it the table also gives the |H1| maximum in that band, labelled as a band maximum, never
//! as a peak.

use super::analysis::{Results, RoadAnalysis, RunAnalysis};
use super::linear::{
    linear_model, nearest, weighted_rms, LinearModel, LinearPeak, PEAK_SEARCH_FACTOR,
};
use super::manifest::{ParamSet, Record};
use super::tables::{col, Cell, Format, Table};
use crate::model::Params;
use crate::road::temporal_psd;
use crate::spectral::peaks::Peak;

/// The two modes, by their linearization names, and how the report calls them.
pub const MODES: [(&str, &str); 2] = [("body", "body"), ("wheel hop", "wheel")];

/// What the peak rule found for a mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Resolved,
    NotResolved,
    RunFailed,
}

impl Status {
    pub fn text(self) -> &'static str {
        match self {
            Self::Resolved => "resolved",
            Self::NotResolved => "not resolved",
            Self::RunFailed => "run failed",
        }
    }
}

/// |H1| at one bin with its coherence and normalized random error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BinValue {
    pub frequency_hz: f64,
    pub magnitude: f64,
    pub coherence: Option<f64>,
    /// Normalized random error of |H| (Bendat and Piersol).
    pub error_h: Option<f64>,
}

/// One mode of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeRow {
    pub set: ParamSet,
    pub group: u8,
    pub record: Record,
    /// "body" or "wheel".
    pub mode: &'static str,
    pub averages: Option<usize>,
    /// Modal frequency |lambda|/2pi and damping ratio of the linearization.
    pub modal: Option<(f64, f64)>,
    /// The linearization's |H| peak of the mode.
    pub linear_peak: Option<LinearPeak>,
    pub status: Status,
    /// The spectral peak (peak rule) and the bin it sits on.
    pub peak: Option<(Peak, BinValue)>,
    /// The |H1| maximum within the mode's band.
    pub band_max: Option<BinValue>,
}

impl ModeRow {
    /// The resolved peak's bin, else the band maximum, with the basis named.
    pub fn best(&self) -> Option<(BinValue, &'static str)> {
        match (&self.peak, &self.band_max) {
            (Some((_, b)), _) => Some((*b, "peak rule")),
            (None, Some(b)) => Some((*b, "band maximum")),
            _ => None,
        }
    }
}

fn bin_value(a: &RunAnalysis, k: usize) -> Option<BinValue> {
    Some(BinValue {
        frequency_hz: a.spectra.spectra.frequency_hz[k],
        magnitude: a.spectra.h1_magnitude[k]?,
        coherence: a.spectra.coherence[k],
        error_h: a.spectra.errors.h[k],
    })
}

/// The bin of frequency `f` (exact bin frequencies only).
fn bin_of(a: &RunAnalysis, f: f64) -> Option<usize> {
    a.spectra
        .spectra
        .frequency_hz
        .iter()
        .position(|&b| (b - f).abs() <= 1e-9 * f.abs().max(1.0))
}

/// Every mode of every run, in set, group, record, mode order.
pub fn mode_rows(results: &Results) -> Vec<ModeRow> {
    let mut rows = Vec::new();
    for set in ParamSet::ALL {
        for group in [1, 2] {
            for record in Record::ALL {
                let run = results.run(set, group, record);
                for (name, label) in MODES {
                    let linear = run.linear.as_ref().ok();
                    let mode = linear.and_then(|l| l.mode(name));
                    let linear_peak = linear.and_then(|l| l.peak_near(name));
                    let reference = linear_peak
                        .map(|p| p.frequency_hz)
                        .or(mode.map(|m| m.frequency_hz));
                    let mut row = ModeRow {
                        set,
                        group,
                        record,
                        mode: label,
                        averages: None,
                        modal: mode.map(|m| (m.frequency_hz, m.damping_ratio)),
                        linear_peak,
                        status: Status::RunFailed,
                        peak: None,
                        band_max: None,
                    };
                    if let (Ok(a), Some(f_ref)) = (&run.outcome, reference) {
                        row.averages = Some(a.spectra.spectra.averages);
                        row.peak =
                            nearest(f_ref, &a.spectra.peaks, |p| p.frequency_hz).and_then(|p| {
                                Some((p.clone(), bin_value(a, bin_of(a, p.frequency_hz)?)?))
                            });
                        row.status = if row.peak.is_some() {
                            Status::Resolved
                        } else {
                            Status::NotResolved
                        };
                        row.band_max = band_max(a, f_ref);
                    } else if run.outcome.is_ok() {
                        row.status = Status::NotResolved;
                    }
                    rows.push(row);
                }
            }
        }
    }
    rows
}

/// The largest |H1| within a factor [`PEAK_SEARCH_FACTOR`] of `f`.
pub fn band_max(a: &RunAnalysis, f: f64) -> Option<BinValue> {
    let freqs = &a.spectra.spectra.frequency_hz;
    (0..freqs.len())
        .filter(|&k| freqs[k] > f / PEAK_SEARCH_FACTOR && freqs[k] < f * PEAK_SEARCH_FACTOR)
        .filter_map(|k| bin_value(a, k))
        .max_by(|x, y| x.magnitude.total_cmp(&y.magnitude))
}

/// The resonance table (`tables/resonances`).
pub fn resonance_table(rows: &[ModeRow]) -> Table {
    let mut t = Table::new(
        "resonances",
        "Resonances of road height -> body acceleration",
        vec![
            col("set", "set", "", Format::Int),
            col("group", "group", "", Format::Int),
            col("record", "record", "", Format::Int),
            col("mode", "mode", "", Format::Int),
            col("averages", "nd", "", Format::Int),
            col("modal_frequency_hz", "modal f", "Hz", Format::Fixed(3)),
            col("modal_damping_ratio", "modal ζ", "", Format::Sig(3)),
            col(
                "linear_peak_hz",
                "linearized |H| peak",
                "Hz",
                Format::Fixed(3),
            ),
            col(
                "linear_peak_gain",
                "linearized peak |H|",
                "(m/s²)/m",
                Format::Sig(4),
            ),
            col("status", "peak rule", "", Format::Int),
            col("peak_hz", "peak f", "Hz", Format::Fixed(3)),
            col("peak_gain", "peak |H1|", "(m/s²)/m", Format::Sig(4)),
            col("bandwidth_hz", "half-power band", "Hz", Format::Fixed(3)),
            col("damping_estimate", "ζ ≈ Br/2f", "", Format::Fixed(3)),
            col("peak_coherence", "γ² at peak", "", Format::Fixed(3)),
            col("band_max_hz", "band max f", "Hz", Format::Fixed(3)),
            col("band_max_gain", "band max |H1|", "(m/s²)/m", Format::Sig(4)),
        ],
    );
    for r in rows {
        let why = r.status.text();
        let (peak, bin) = match &r.peak {
            Some((p, b)) => (Some(p), Some(b)),
            None => (None, None),
        };
        t.push(vec![
            Cell::text(r.set.name()),
            Cell::Num(r.group as f64),
            Cell::text(r.record.name()),
            Cell::text(r.mode),
            Cell::maybe(r.averages.map(|n| n as f64), "run failed"),
            Cell::maybe(r.modal.map(|m| m.0), "no mode"),
            Cell::maybe(r.modal.map(|m| m.1), "no mode"),
            Cell::maybe(r.linear_peak.map(|p| p.frequency_hz), "no peak"),
            Cell::maybe(r.linear_peak.map(|p| p.magnitude), "no peak"),
            Cell::text(why),
            Cell::maybe(peak.map(|p| p.frequency_hz), why),
            Cell::maybe(peak.map(|p| p.magnitude), why),
            Cell::maybe(peak.map(|p| p.bandwidth_hz), why),
            Cell::maybe(peak.and_then(|p| p.damping_ratio), why),
            Cell::maybe(bin.and_then(|b| b.coherence), why),
            Cell::maybe(r.band_max.map(|b| b.frequency_hz), why),
            Cell::maybe(r.band_max.map(|b| b.magnitude), why),
        ]);
    }
    t
}

/// How wear moves one mode of one set and record (group 1 -> group 2).
#[derive(Debug, Clone, PartialEq)]
pub struct WearRow {
    pub set: ParamSet,
    pub record: Record,
    pub mode: &'static str,
    /// "peak rule", "band maximum" or why there is nothing.
    pub basis: String,
    pub f1: Option<f64>,
    pub f2: Option<f64>,
    pub gain_change_pct: Option<f64>,
    /// One standard deviation of the gain change from the random errors of both estimates [%].
    pub gain_change_sigma_pct: Option<f64>,
    pub modal_f: Option<(f64, f64)>,
    pub modal_zeta: Option<(f64, f64)>,
    pub linear_f: Option<(f64, f64)>,
    pub linear_gain_change_pct: Option<f64>,
}

/// Group 1 -> group 2 for every set, record and mode.
pub fn wear_rows(rows: &[ModeRow]) -> Vec<WearRow> {
    let find = |set, group, record, mode| {
        rows.iter()
            .find(|r| (r.set, r.group, r.record, r.mode) == (set, group, record, mode))
            .expect("every mode row exists")
    };
    let mut out = Vec::new();
    for set in ParamSet::ALL {
        for record in Record::ALL {
            for (_, mode) in MODES {
                let (a, b) = (find(set, 1, record, mode), find(set, 2, record, mode));
                let (best_a, best_b) = (a.best(), b.best());
                // Both on the same basis: two peaks, else two band maxima.
                let pair = match (&a.peak, &b.peak) {
                    (Some((_, x)), Some((_, y))) => Some((*x, *y, "peak rule".to_string())),
                    _ => match (a.band_max, b.band_max) {
                        (Some(x), Some(y)) => Some((x, y, "band maximum".to_string())),
                        _ => None,
                    },
                };
                let basis = match (&pair, best_a, best_b) {
                    (Some((_, _, basis)), _, _) => basis.clone(),
                    _ => "run failed".to_string(),
                };
                let both = |x: Option<f64>, y: Option<f64>| x.zip(y);
                out.push(WearRow {
                    set,
                    record,
                    mode,
                    basis,
                    f1: pair.as_ref().map(|p| p.0.frequency_hz),
                    f2: pair.as_ref().map(|p| p.1.frequency_hz),
                    gain_change_pct: pair
                        .as_ref()
                        .map(|p| 100.0 * (p.1.magnitude / p.0.magnitude - 1.0)),
                    gain_change_sigma_pct: pair.as_ref().and_then(|p| {
                        let (e1, e2) = (p.0.error_h?, p.1.error_h?);
                        Some(100.0 * p.1.magnitude / p.0.magnitude * e1.hypot(e2))
                    }),
                    modal_f: both(a.modal.map(|m| m.0), b.modal.map(|m| m.0)),
                    modal_zeta: both(a.modal.map(|m| m.1), b.modal.map(|m| m.1)),
                    linear_f: both(
                        a.linear_peak.map(|p| p.frequency_hz),
                        b.linear_peak.map(|p| p.frequency_hz),
                    ),
                    linear_gain_change_pct: both(
                        a.linear_peak.map(|p| p.magnitude),
                        b.linear_peak.map(|p| p.magnitude),
                    )
                    .map(|(x, y)| 100.0 * (y / x - 1.0)),
                });
            }
        }
    }
    out
}

/// The wear table (`tables/wear`).
pub fn wear_table(rows: &[WearRow]) -> Table {
    let mut t = Table::new(
        "wear",
        "How wear (group 1 -> group 2) moves the resonances",
        vec![
            col("set", "set", "", Format::Int),
            col("record", "record", "", Format::Int),
            col("mode", "mode", "", Format::Int),
            col("basis", "basis", "", Format::Int),
            col("f1_hz", "f group 1", "Hz", Format::Fixed(3)),
            col("f2_hz", "f group 2", "Hz", Format::Fixed(3)),
            col("delta_f_hz", "Δf", "Hz", Format::Signed(3)),
            col("delta_gain_pct", "Δ|H1|", "%", Format::Signed(1)),
            col("delta_gain_sigma_pct", "σ of Δ|H1|", "%", Format::Fixed(1)),
            col("modal_delta_f_hz", "modal Δf", "Hz", Format::Signed(3)),
            col("modal_zeta_1", "modal ζ group 1", "", Format::Sig(3)),
            col("modal_zeta_2", "modal ζ group 2", "", Format::Sig(3)),
            col(
                "linear_delta_f_hz",
                "linearized peak Δf",
                "Hz",
                Format::Signed(3),
            ),
            col(
                "linear_delta_gain_pct",
                "linearized Δ|H|",
                "%",
                Format::Signed(1),
            ),
        ],
    );
    for r in rows {
        let why = r.basis.as_str();
        t.push(vec![
            Cell::text(r.set.name()),
            Cell::text(r.record.name()),
            Cell::text(r.mode),
            Cell::text(why),
            Cell::maybe(r.f1, why),
            Cell::maybe(r.f2, why),
            Cell::maybe(r.f1.zip(r.f2).map(|(a, b)| b - a), why),
            Cell::maybe(r.gain_change_pct, why),
            Cell::maybe(r.gain_change_sigma_pct, why),
            Cell::maybe(r.modal_f.map(|(a, b)| b - a), "no mode"),
            Cell::maybe(r.modal_zeta.map(|z| z.0), "no mode"),
            Cell::maybe(r.modal_zeta.map(|z| z.1), "no mode"),
            Cell::maybe(r.linear_f.map(|(a, b)| b - a), "no peak"),
            Cell::maybe(r.linear_gain_change_pct, "no peak"),
        ]);
    }
    t
}

/// Which wear does what, by the linearization of `plausible`: the |H| peaks with only the
/// spring, only the damper, only the tire, and all three at their group 2 factors, against
/// group 1, and the Wk-weighted rms body acceleration of each linearization on the ISO 8608
/// road of the study (`tables/wear_attribution`).
pub fn attribution_table(base: &Params, road: &RoadAnalysis) -> Table {
    let mut t = Table::new(
        "wear_attribution",
        "Linearized |H| peaks of plausible with one element worn at a time",
        vec![
            col("worn", "worn (k1, k2, k3)", "", Format::Int),
            col("body_peak_hz", "body peak f", "Hz", Format::Fixed(3)),
            col("body_delta_gain_pct", "body Δ|H|", "%", Format::Signed(1)),
            col("body_zeta", "body modal ζ", "", Format::Fixed(3)),
            col("wheel_peak_hz", "wheel peak f", "Hz", Format::Fixed(3)),
            col("wheel_delta_gain_pct", "wheel Δ|H|", "%", Format::Signed(1)),
            col("wheel_zeta", "wheel modal ζ", "", Format::Fixed(3)),
            col("aw_linear", "linearized a_w", "m/s²", Format::Fixed(4)),
            col("aw_change_pct", "Δ linearized a_w", "%", Format::Signed(1)),
        ],
    );
    let g2 = crate::model::params::GROUP2_FACTORS;
    let cases = [
        ("none (1, 1, 1)", [1.0, 1.0, 1.0]),
        ("spring only", [g2[0], 1.0, 1.0]),
        ("damper only", [1.0, g2[1], 1.0]),
        ("tire only", [1.0, 1.0, g2[2]]),
        ("all (group 2)", g2),
    ];
    let model = |k: [f64; 3]| {
        let p = Params {
            k1: k[0],
            k2: k[1],
            k3: k[2],
            ..base.clone()
        };
        linear_model(&p).ok()
    };
    let reference = model([1.0, 1.0, 1.0]);
    let aw = |m: &Option<LinearModel>| {
        m.as_ref().map(|m| {
            weighted_rms(
                m,
                |f| temporal_psd(road.gd0, road.speed_mps, f),
                (road.f_min_hz, road.f_max_hz),
            )
        })
    };
    let aw0 = aw(&reference);
    for (label, k) in cases {
        let m = model(k);
        let mut row = vec![Cell::text(label)];
        for (name, _) in MODES {
            let peak = m.as_ref().and_then(|m| m.peak_near(name));
            let peak0 = reference.as_ref().and_then(|m| m.peak_near(name));
            row.push(Cell::maybe(peak.map(|p| p.frequency_hz), "no peak"));
            row.push(Cell::maybe(
                peak.zip(peak0)
                    .map(|(p, q)| 100.0 * (p.magnitude / q.magnitude - 1.0)),
                "no peak",
            ));
            row.push(Cell::maybe(
                m.as_ref()
                    .and_then(|m| m.mode(name))
                    .map(|m| m.damping_ratio),
                "no mode",
            ));
        }
        let a = aw(&m);
        row.push(Cell::maybe(a, "no linearization"));
        row.push(Cell::maybe(
            a.zip(aw0).map(|(a, b)| 100.0 * (a / b - 1.0)),
            "no linearization",
        ));
        t.push(row);
    }
    t
}
