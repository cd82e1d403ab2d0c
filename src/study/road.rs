//! The road against ISO 8608 (`tables/road`): its rms against the analytic integral of the
//! class's PSD, and the Welch estimate of the long road against the ISO line.

use super::analysis::Results;
use super::tables::{col, Cell, Format, Table};
use crate::road::temporal_psd;

/// Band of the PSD comparison \[Hz\].
pub const COMPARE_BAND_HZ: (f64, f64) = (1.0, 20.0);

/// Geometric mean, smallest and largest of Welch / ISO over [`COMPARE_BAND_HZ`].
pub fn psd_ratio(results: &Results) -> Option<(f64, f64, f64)> {
    let r = &results.road;
    let ratios: Vec<f64> = r
        .long_psd
        .frequency_hz
        .iter()
        .zip(&r.long_psd.gxx)
        .filter(|(f, _)| **f >= COMPARE_BAND_HZ.0 && **f <= COMPARE_BAND_HZ.1)
        .map(|(&f, &g)| g / temporal_psd(r.gd0, r.speed_mps, f))
        .filter(|q| q.is_finite() && *q > 0.0)
        .collect();
    if ratios.is_empty() {
        return None;
    }
    let mean = (ratios.iter().map(|q| q.ln()).sum::<f64>() / ratios.len() as f64).exp();
    let lo = ratios.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ratios.iter().copied().fold(0.0, f64::max);
    Some((mean, lo, hi))
}

/// `tables/road`.
pub fn road_table(results: &Results) -> Table {
    let r = &results.road;
    let m = &results.study.manifest;
    let mut t = Table::new(
        "road",
        "The road against ISO 8608",
        vec![
            col("quantity", "quantity", "", Format::Int),
            col("value", "value", "", Format::Sig(4)),
            col("unit", "unit", "", Format::Int),
        ],
    );
    let ratio = psd_ratio(results);
    let rows: Vec<(String, Cell, &str)> = vec![
        ("ISO 8608 class".into(), Cell::text(&m.road_class), ""),
        (
            "Gd(n0), n0 = 0.1 cycles/m, waviness 2".into(),
            Cell::Num(r.gd0),
            "m³",
        ),
        ("speed".into(), Cell::Num(r.speed_mps), "m/s"),
        ("lowest line".into(), Cell::Num(r.f_min_hz), "Hz"),
        (
            "highest line (below Nyquist)".into(),
            Cell::Num(r.f_max_hz),
            "Hz",
        ),
        (
            "rms height, short road".into(),
            Cell::Num(1e3 * r.rms_short_m),
            "mm",
        ),
        (
            "rms height, long road".into(),
            Cell::Num(1e3 * r.rms_long_m),
            "mm",
        ),
        (
            "rms of the ISO 8608 PSD over the line range".into(),
            Cell::Num(1e3 * r.rms_iso_m),
            "mm",
        ),
        (
            format!(
                "Welch / ISO PSD, geometric mean over {}-{} Hz",
                COMPARE_BAND_HZ.0, COMPARE_BAND_HZ.1
            ),
            Cell::maybe(ratio.map(|q| q.0), "no bins"),
            "",
        ),
        (
            "Welch / ISO PSD, smallest in that band".into(),
            Cell::maybe(ratio.map(|q| q.1), "no bins"),
            "",
        ),
        (
            "Welch / ISO PSD, largest in that band".into(),
            Cell::maybe(ratio.map(|q| q.2), "no bins"),
            "",
        ),
        (
            "averages of the road PSD".into(),
            Cell::Num(r.long_psd.averages as f64),
            "",
        ),
    ];
    for (q, v, unit) in rows {
        t.push(vec![Cell::text(q), v, Cell::text(unit)]);
    }
    t
}
