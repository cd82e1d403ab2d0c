//! The study's figures (PNG), built from the measured results with [`super::plot`]:
//! - `road.png`: the short road in time and the long road's PSD against ISO 8608 (Fig. 2);
//! - `coherence.png`, `xcorr.png`, `transfer.png`, `phase.png`, `psd_body_accel.png`: road
//!   height -> body acceleration, group 1 and group 2 overlaid, one panel per set (rows:
//!   plausible, paper-table1) and record (columns: short, long) (Figs. 4 to 7);
//! - `time_histories.png`: body acceleration, suspension travel and tire force;
//! - `mileage.png`: comfort, rms responses and the body mode against mileage.

use plotters::style::RGBColor;

use super::analysis::{Results, RunAnalysis, TRACE_WINDOW_S};
use super::manifest::{ParamSet, Record};
use super::plot::{linear_axis, log_axis, render, Axis, Band, Chart, Line};
use super::StudyError;

const G1: RGBColor = RGBColor(31, 119, 180);
const G2: RGBColor = RGBColor(214, 39, 40);
const LINEAR_G1: RGBColor = RGBColor(110, 110, 110);
const LINEAR_G2: RGBColor = RGBColor(255, 150, 40);
const MODEL_G1: RGBColor = RGBColor(20, 20, 20);
const MODEL_G2: RGBColor = RGBColor(160, 160, 160);
/// One panel of a 2 x 2 figure [px].
const PANEL: (u32, u32) = (800, 480);
/// Frequency axis of the spectral panels [Hz].
const FREQ_AXIS: Axis = Axis::Log(0.3, 50.0);
/// The sets shown (the linear copy appears inside the plausible panels).
const SETS: [ParamSet; 2] = [ParamSet::Plausible, ParamSet::PaperTable1];

fn group_color(group: u8) -> RGBColor {
    if group == 1 {
        G1
    } else {
        G2
    }
}

fn set_title(set: ParamSet) -> &'static str {
    set.name()
}

fn record_title(results: &Results, record: Record) -> String {
    let a = [1, 2]
        .iter()
        .find_map(|&g| results.ok(ParamSet::Plausible, g, record));
    let road = results.study.manifest.roads.of(record);
    let n = (road.duration_s * road.rate_hz).round();
    match a {
        Some(a) => format!(
            "{} record: {n:.0} points, nperseg {}, nd {}",
            record.name(),
            a.spectra.settings.nperseg,
            a.spectra.spectra.averages
        ),
        None => format!("{} record: {n:.0} points", record.name()),
    }
}

/// (frequency, value) pairs of a per-bin array.
fn per_bin(a: &RunAnalysis, values: &[Option<f64>]) -> Vec<Option<(f64, f64)>> {
    a.spectra
        .spectra
        .frequency_hz
        .iter()
        .zip(values)
        .map(|(&f, v)| v.map(|v| (f, v)))
        .collect()
}

/// The note for the failed runs of a panel.
fn failure_note(results: &Results, set: ParamSet, record: Record) -> Option<String> {
    let failed: Vec<String> = [1u8, 2]
        .iter()
        .filter(|&&g| results.ok(set, g, record).is_none())
        .map(|g| format!("group {g}"))
        .collect();
    (!failed.is_empty()).then(|| format!("{}: run failed, no data", failed.join(" and ")))
}

/// A 2 x 2 figure: one chart per set (rows) and record (columns).
fn grid(
    results: &Results,
    mut panel: impl FnMut(ParamSet, Record, String) -> Chart,
) -> Result<Vec<u8>, String> {
    let mut charts = Vec::new();
    for set in SETS {
        for record in Record::ALL {
            let title = format!("{} — {}", set_title(set), record_title(results, record));
            let mut chart = panel(set, record, title);
            chart.note = chart.note.or_else(|| failure_note(results, set, record));
            charts.push(chart);
        }
    }
    render(&charts, 2, PANEL)
}

/// Every analysis of a panel: (group, analysis) for the set's finished runs.
fn runs_of(results: &Results, set: ParamSet, record: Record) -> Vec<(u8, &RunAnalysis)> {
    [1u8, 2]
        .iter()
        .filter_map(|&g| results.ok(set, g, record).map(|a| (g, a)))
        .collect()
}

fn coherence(results: &Results) -> Result<Vec<u8>, String> {
    grid(results, |set, record, title| {
        let mut c = Chart::new(
            format!("coherence: {title}"),
            "frequency [Hz]",
            "ordinary coherence γ² [-]",
            FREQ_AXIS,
            Axis::Linear(0.0, 1.05),
        );
        c.legend_below = true;
        for (g, a) in runs_of(results, set, record) {
            c.lines.push(Line::new(
                &format!("group {g}"),
                group_color(g),
                per_bin(a, &a.spectra.coherence),
            ));
        }
        if set == ParamSet::Plausible {
            for (g, a) in runs_of(results, ParamSet::LinearCopy, record) {
                let color = if g == 1 { LINEAR_G1 } else { LINEAR_G2 };
                c.lines.push(
                    Line::new(
                        &format!("linear copy, group {g}"),
                        color,
                        per_bin(a, &a.spectra.coherence),
                    )
                    .dashed(),
                );
            }
        }
        c
    })
}

fn xcorr(results: &Results) -> Result<Vec<u8>, String> {
    grid(results, |set, record, title| {
        let runs = runs_of(results, set, record);
        let values = runs
            .iter()
            .flat_map(|(_, a)| a.spectra.xcorr.r.iter().flatten().copied());
        let y = match linear_axis(values) {
            Axis::Linear(lo, hi) => {
                let m = lo.abs().max(hi.abs());
                Axis::Linear(-m, m)
            }
            other => other,
        };
        let max_lag = super::analysis::MAX_LAG_S;
        let mut c = Chart::new(
            format!("cross-correlation: {title}"),
            "lag τ [s] (positive: body follows road)",
            "normalized r(τ) [-]",
            Axis::Linear(-max_lag, max_lag),
            y,
        );
        for (g, a) in runs {
            let x = &a.spectra.xcorr;
            c.lines.push(Line::new(
                &format!("group {g}"),
                group_color(g),
                x.lag_s
                    .iter()
                    .zip(&x.r)
                    .map(|(&t, r)| r.map(|r| (t, r)))
                    .collect(),
            ));
        }
        c
    })
}

fn transfer(results: &Results) -> Result<Vec<u8>, String> {
    grid(results, |set, record, title| {
        let runs = runs_of(results, set, record);
        let y = log_axis(
            runs.iter().flat_map(|(_, a)| {
                a.spectra
                    .h1_magnitude
                    .iter()
                    .chain(&a.spectra.h2_magnitude)
                    .zip(a.spectra.spectra.frequency_hz.iter().cycle())
                    .filter(|(_, f)| FREQ_AXIS.contains(**f))
                    .filter_map(|(v, _)| *v)
            }),
            5.0,
        );
        let mut c = Chart::new(
            format!("|H|: {title}"),
            "frequency [Hz]",
            "|H| [(m/s²)/m]",
            FREQ_AXIS,
            y,
        );
        c.legend_below = true;
        for (g, a) in &runs {
            let color = group_color(*g);
            c.bands.push(Band {
                label: Some(format!("group {g}: ±1σ of |H1|")),
                color,
                points: a
                    .spectra
                    .spectra
                    .frequency_hz
                    .iter()
                    .zip(&a.spectra.h1_magnitude)
                    .zip(&a.spectra.errors.h)
                    .filter_map(|((&f, h), e)| {
                        let (h, e) = ((*h)?, (*e)?);
                        Some((f, h * (1.0 - e), h * (1.0 + e)))
                    })
                    .collect(),
            });
            c.lines.push(Line::new(
                &format!("group {g}: |H1|"),
                color,
                per_bin(a, &a.spectra.h1_magnitude),
            ));
            c.lines.push(
                Line::new(
                    &format!("group {g}: |H2|"),
                    color,
                    per_bin(a, &a.spectra.h2_magnitude),
                )
                .dashed()
                .width(1),
            );
            c.marker_label = Some("peaks (peak rule)".into());
            c.markers.extend(
                a.spectra
                    .peaks
                    .iter()
                    .map(|p| (p.frequency_hz, p.magnitude)),
            );
        }
        for g in [1u8, 2] {
            if let Ok(l) = &results.run(set, g, record).linear {
                let color = if g == 1 { MODEL_G1 } else { MODEL_G2 };
                c.lines.push(
                    Line::new(
                        &format!("group {g}: linearization"),
                        color,
                        l.response.iter().map(|&p| Some(p)).collect(),
                    )
                    .width(1),
                );
            }
        }
        c
    })
}

fn phase(results: &Results) -> Result<Vec<u8>, String> {
    grid(results, |set, record, title| {
        let runs = runs_of(results, set, record);
        let y = linear_axis(runs.iter().flat_map(|(_, a)| {
            a.spectra
                .h1_phase_deg
                .iter()
                .zip(&a.spectra.spectra.frequency_hz)
                .filter(|(_, f)| FREQ_AXIS.contains(**f))
                .filter_map(|(v, _)| *v)
        }));
        let mut c = Chart::new(
            format!("phase of H1: {title}"),
            "frequency [Hz]",
            "phase [deg] (unwrapped)",
            FREQ_AXIS,
            y,
        );
        for (g, a) in runs {
            c.lines.push(Line::new(
                &format!("group {g}"),
                group_color(g),
                per_bin(a, &a.spectra.h1_phase_deg),
            ));
        }
        c
    })
}

fn psd(results: &Results) -> Result<Vec<u8>, String> {
    grid(results, |set, record, title| {
        let runs = runs_of(results, set, record);
        let y = log_axis(
            runs.iter().flat_map(|(_, a)| {
                a.spectra
                    .spectra
                    .gyy
                    .iter()
                    .zip(&a.spectra.spectra.frequency_hz)
                    .filter(|(_, f)| FREQ_AXIS.contains(**f))
                    .map(|(v, _)| *v)
            }),
            8.0,
        );
        let mut c = Chart::new(
            format!("PSD of body accel: {title}"),
            "frequency [Hz]",
            "G [(m/s²)²/Hz]",
            FREQ_AXIS,
            y,
        );
        c.legend_below = true;
        for (g, a) in runs {
            let values: Vec<Option<f64>> = a.spectra.spectra.gyy.iter().map(|&v| Some(v)).collect();
            c.lines.push(Line::new(
                &format!("group {g}"),
                group_color(g),
                per_bin(a, &values),
            ));
        }
        c
    })
}

fn time_histories(results: &Results) -> Result<Vec<u8>, String> {
    type Pick = fn(&RunAnalysis) -> &[f64];
    let quantities: [(&str, &str, f64, Pick); 3] = [
        ("body acceleration", "body accel [m/s²]", 1.0, |a| {
            &a.trace.body_accel
        }),
        (
            "suspension travel",
            "susp travel [mm] (+ rebound)",
            1e3,
            |a| &a.trace.susp_travel,
        ),
        ("tire force", "tire force [N]", 1.0, |a| &a.trace.tire_force),
    ];
    let mut charts = Vec::new();
    for (name, unit, scale, pick) in quantities {
        for set in SETS {
            let runs = runs_of(results, set, Record::Short);
            let y = linear_axis(
                runs.iter()
                    .flat_map(|(_, a)| pick(a).iter().map(move |v| v * scale)),
            );
            let mut c = Chart::new(
                format!("{name}, {}, short record", set_title(set)),
                "time [s]",
                unit,
                Axis::Linear(TRACE_WINDOW_S.0, TRACE_WINDOW_S.1),
                y,
            );
            for (g, a) in runs {
                c.lines.push(
                    Line::new(
                        &format!("group {g}"),
                        group_color(g),
                        a.trace
                            .time
                            .iter()
                            .zip(pick(a))
                            .map(|(&t, &v)| Some((t, v * scale)))
                            .collect(),
                    )
                    .width(if g == 1 { 2 } else { 1 }),
                );
            }
            c.note = failure_note(results, set, Record::Short);
            charts.push(c);
        }
    }
    render(&charts, 2, (800, 380))
}

fn road(results: &Results) -> Result<Vec<u8>, String> {
    let r = &results.road;
    let m = &results.study.manifest;
    let mut time = Chart::new(
        format!(
            "Road height, short record ({:.2} s, class {}, {} m/s, seed {})",
            m.roads.short.duration_s, m.road_class, m.speed_mps, m.seed
        ),
        "time [s]",
        "road height [mm]",
        Axis::Linear(0.0, m.roads.short.duration_s),
        linear_axis(r.short_height.iter().map(|v| v * 1e3)),
    );
    time.lines.push(Line::new(
        "",
        G1,
        r.short_time
            .iter()
            .zip(&r.short_height)
            .map(|(&t, &q)| Some((t, q * 1e3)))
            .collect(),
    ));
    let f = &r.long_psd.frequency_hz;
    let iso: Vec<Option<(f64, f64)>> = f
        .iter()
        .filter(|&&f| f >= r.f_min_hz && f <= r.f_max_hz && f > 0.0)
        .map(|&f| Some((f, crate::road::temporal_psd(r.gd0, r.speed_mps, f))))
        .collect();
    let welch: Vec<Option<(f64, f64)>> = f
        .iter()
        .zip(&r.long_psd.gxx)
        .filter(|(f, _)| **f > 0.0)
        .map(|(&f, &g)| Some((f, g)))
        .collect();
    let y = log_axis(iso.iter().chain(&welch).flatten().map(|p| p.1), 8.0);
    let mut psd = Chart::new(
        format!(
            "Road PSD: Welch of the long record ({} averages of {} points) against ISO 8608",
            r.long_psd.averages,
            2 * (f.len() - 1)
        ),
        "frequency [Hz]",
        "Gq [m²/Hz]",
        Axis::Log(0.09, 55.0),
        y,
    );
    psd.lines.push(Line::new("Welch estimate", G1, welch));
    psd.lines.push(
        Line::new(
            &format!("ISO 8608 class {}: Gd(f/v)/v", m.road_class),
            MODEL_G1,
            iso,
        )
        .dashed(),
    );
    render(&[time, psd], 1, (1100, 440))
}

fn mileage(results: &Results) -> Result<Vec<u8>, String> {
    type Pick = fn(&super::analysis::MileageResult) -> Option<f64>;
    let panels: [(&str, &str, Pick); 4] = [
        (
            "ISO 2631-1 weighted rms body acceleration",
            "a_w [m/s²]",
            |m| m.outcome.as_ref().ok().map(|a| a.comfort.weighted_rms),
        ),
        ("rms suspension travel", "rms susp travel [mm]", |m| {
            m.outcome.as_ref().ok().map(|a| 1e3 * a.rms_susp_travel)
        }),
        ("rms dynamic tire load", "rms dyn tire load [N]", |m| {
            m.outcome.as_ref().ok().map(|a| a.rms_tire_load)
        }),
        (
            "body mode (linearization)",
            "body mode frequency [Hz]",
            |m| {
                m.linear
                    .as_ref()
                    .ok()
                    .and_then(|l| l.mode("body"))
                    .map(|m| m.frequency_hz)
            },
        ),
    ];
    let max_km = results
        .mileage
        .iter()
        .map(|m| m.entry.km)
        .fold(0.0, f64::max)
        .max(1.0);
    let charts: Vec<Chart> = panels
        .iter()
        .map(|(title, unit, pick)| {
            let points: Vec<Option<(f64, f64)>> = results
                .mileage
                .iter()
                .map(|m| pick(m).map(|v| (m.entry.km / 1e3, v)))
                .collect();
            let mut c = Chart::new(
                format!("{title} against mileage (plausible)"),
                "mileage [1000 km]",
                unit,
                Axis::Linear(0.0, max_km / 1e3),
                linear_axis(points.iter().flatten().map(|p| p.1)),
            );
            c.markers = points.iter().flatten().copied().collect();
            c.lines.push(Line::new("", G1, points));
            c
        })
        .collect();
    render(&charts, 2, (800, 420))
}

/// Every figure as (path under the output directory, PNG bytes).
pub fn figures(results: &Results) -> Result<Vec<(String, Vec<u8>)>, StudyError> {
    type Build = fn(&Results) -> Result<Vec<u8>, String>;
    let mut all: Vec<(&str, Build)> = vec![
        ("road.png", road),
        ("coherence.png", coherence),
        ("xcorr.png", xcorr),
        ("transfer.png", transfer),
        ("phase.png", phase),
        ("psd_body_accel.png", psd),
        ("time_histories.png", time_histories),
    ];
    if !results.mileage.is_empty() {
        all.push(("mileage.png", mileage));
    }
    all.into_iter()
        .map(|(name, build)| {
            build(results)
                .map(|png| (format!("figures/{name}"), png))
                .map_err(|e| StudyError::Output(format!("rendering figures/{name}: {e}")))
        })
        .collect()
}
