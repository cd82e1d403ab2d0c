//! The outputs of `qcar diagnose` (diagnosis.md): `diagnosis.json` with exactly the contract's
//! keys, `report.md` with its figures, and `improved.json` (the baseline with the re-estimated
//! wear and every finding's parameters, a parameter file `paramfile::parse` reads and the FMU
//! takes as start values). Everything is rendered in memory first; [`write`] then puts each file
//! in place atomically, so a failure leaves nothing behind.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::{json, Map, Value};

use crate::paramfile;
use crate::timeseries::format_number;

use super::compare::{psd, rms, Comparison, Frf};
use super::locate::{frfs, residual_forces, Mismatch};
use super::plot::{render_png, Panel, Series, COLORS, LIGHT_GREY};
use super::recording::{Channel, Recording};
use super::{Diagnosis, DiagnosisError};
use crate::spectral::estimates::unwrap_radians;
use crate::spectral::welch::Complex64;

/// `v` rounded to 6 significant digits (JSON readability; NaN as 0 never occurs in practice).
fn round6(v: f64) -> f64 {
    if !v.is_finite() || v == 0.0 {
        return if v.is_finite() { 0.0 } else { f64::NAN };
    }
    format!("{v:.5e}").parse().unwrap_or(v)
}

fn number(v: f64) -> Value {
    serde_json::Number::from_f64(round6(v)).map_or(Value::Null, Value::Number)
}

fn nrmse_object(c: &Comparison) -> Value {
    let mut m = Map::new();
    for (ch, e) in &c.validation_nrmse {
        m.insert(ch.name().into(), number(*e));
    }
    Value::Object(m)
}

fn mismatch_value(m: &Mismatch) -> Value {
    json!({
        "frequency_bands_hz": m.frequency_bands_hz.iter().map(|b| json!([number(b[0]), number(b[1])])).collect::<Vec<_>>(),
        "state_regions": m.state_regions.iter().map(|r| json!({"signal": r.signal, "from": number(r.from), "to": number(r.to)})).collect::<Vec<_>>(),
        "time_windows_s": m.time_windows_s.iter().map(|w| json!([number(w[0]), number(w[1])])).collect::<Vec<_>>(),
    })
}

/// diagnosis.json as a value, keys in the contract's order.
pub fn diagnosis_json(rec: &Recording, d: &Diagnosis) -> Value {
    let findings: Vec<Value> = d
        .outcome
        .findings
        .iter()
        .map(|f| {
            let mut p = Map::new();
            for (name, v) in &f.parameters {
                p.insert((*name).into(), number(*v));
            }
            json!({
                "effect": f.effect,
                "parameters": Value::Object(p),
                "evidence": f.evidence,
                "validation_gain": number(f.validation_gain),
            })
        })
        .collect();
    let w = &d.wear.params;
    json!({
        "recording": {
            "file": rec.file,
            "samples": rec.len(),
            "rate_hz": number(rec.rate_hz),
            "channels": rec.channels.iter().map(|(c, _)| c.name()).collect::<Vec<_>>(),
        },
        "split": {
            "fit_s": [number(d.split.fit_s[0]), number(d.split.fit_s[1])],
            "validation_s": [number(d.split.validation_s[0]), number(d.split.validation_s[1])],
        },
        "baseline": {"validation_nrmse": nrmse_object(&d.baseline)},
        "degradation": {
            "k1": number(w.k1),
            "k2": number(w.k2),
            "k3": number(w.k3),
            "validation_nrmse": nrmse_object(&d.wear),
        },
        "mismatch": mismatch_value(&d.mismatch),
        "findings": findings,
        "improved": {"validation_nrmse": nrmse_object(&d.outcome.improved)},
        "unexplained": d.unexplained,
    })
}

/// signals.csv: the recording beside the three models, sample by sample, for overlays in the
/// engineer's own tools. `segment` is `warmup`, `fit` or `validation`; the measured channels
/// have the final model's acceleration biases removed; `CHANNEL.baseline`, `.wear` and `.improved`
/// are the simulated outputs (physical, no sensor bias).
pub fn signals_csv(rec: &Recording, d: &Diagnosis) -> String {
    let models = [
        ("baseline", &d.baseline),
        ("wear", &d.wear),
        ("improved", &d.outcome.improved),
    ];
    let bias = &d.outcome.improved.biases;
    let mut s = String::from("time,segment,road_height");
    for (c, _) in &rec.channels {
        s.push_str(&format!(",{0}", c.name()));
        for (model, _) in &models {
            s.push_str(&format!(",{}.{model}", c.name()));
        }
    }
    s.push('\n');
    for k in 0..rec.len() {
        let segment = if k < d.split.fit_start {
            "warmup"
        } else if k < d.split.fit_end {
            "fit"
        } else {
            "validation"
        };
        let _ = write!(
            s,
            "{},{segment},{}",
            format_number(rec.time[k]),
            format_number(rec.road_height[k])
        );
        for (i, (c, measured)) in rec.channels.iter().enumerate() {
            let _ = write!(s, ",{}", format_number(measured[k] - bias[i]));
            for (_, cmp) in &models {
                let _ = write!(s, ",{}", format_number(cmp.sim.channel(*c)[k]));
            }
        }
        s.push('\n');
    }
    s
}

/// improved.json: every parameter of the final model (paramfile format).
pub fn improved_json(d: &Diagnosis) -> String {
    format!("{}\n", paramfile::to_json(&d.outcome.improved.params))
}

fn nrmse_row(c: &Comparison) -> String {
    c.validation_nrmse
        .iter()
        .map(|(ch, e)| format!("{} {:.3}", ch.name(), e))
        .collect::<Vec<_>>()
        .join(", ")
}

/// report.md.
pub fn report_md(rec: &Recording, d: &Diagnosis, elapsed_s: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Diagnosis of `{}`\n", rec.file);
    let _ = writeln!(
        s,
        "{} samples at {:.1} Hz ({:.1} s), channels {}. Fit segment {:.1} to {:.1} s (the first {:.1} s are warm-up), validation segment {:.1} to {:.1} s, never used for fitting. Diagnosed in {:.1} s.\n",
        rec.len(),
        rec.rate_hz,
        rec.duration(),
        rec.channels.iter().map(|(c, _)| format!("`{}`", c.name())).collect::<Vec<_>>().join(", "),
        d.split.fit_s[0],
        d.split.fit_s[1],
        rec.time[d.split.fit_start] - rec.time[0],
        d.split.validation_s[0],
        d.split.validation_s[1],
        elapsed_s
    );
    let _ = writeln!(s, "## Summary\n");
    let _ = writeln!(s, "| model | validation NRMSE |\n|---|---|");
    let _ = writeln!(s, "| baseline as given | {} |", nrmse_row(&d.baseline));
    let _ = writeln!(
        s,
        "| wear re-estimated (k1 {:.3}, k2 {:.3}, k3 {:.3}) | {} |",
        d.wear.params.k1,
        d.wear.params.k2,
        d.wear.params.k3,
        nrmse_row(&d.wear)
    );
    let _ = writeln!(
        s,
        "| improved (wear and findings) | {} |\n",
        nrmse_row(&d.outcome.improved)
    );
    if d.outcome.findings.is_empty() {
        let _ = writeln!(
            s,
            "**No finding**: no candidate effect improves the validation segment significantly once the wear is re-estimated."
        );
    }
    for f in &d.outcome.findings {
        let params = f
            .parameters
            .iter()
            .map(|(n, v)| format!("`{n}` = {}", round6(*v)))
            .collect::<Vec<_>>()
            .join(", ");
        let _ = writeln!(
            s,
            "- **{}** ({params}): {}. Validation gain (body_accel) {:.1} %.",
            f.effect,
            f.evidence,
            100.0 * f.validation_gain
        );
    }
    let _ = writeln!(
        s,
        "\nUnexplained structured mismatch: **{}** (share of the body_accel variance: not coherent with the road {:.4}, the noise floor; final residual spectrum in excess of twice the floor {:.4}, limit {}; final validation NRMSE² {:.4}).\n",
        if d.unexplained { "yes" } else { "no" },
        d.noise_floor,
        d.excess,
        super::locate::MIN_EXCESS,
        d.outcome.improved.body_validation_nrmse().powi(2)
    );
    let _ = writeln!(s, "Acceleration biases removed (mean of measured minus simulated on the fit segment), final model: {}.\n",
        rec.channels.iter().zip(&d.outcome.improved.biases).filter(|((c, _), _)| c.is_acceleration()).map(|((c, _), b)| format!("{} {:.4} m/s²", c.name(), b)).collect::<Vec<_>>().join(", "));
    let _ = writeln!(s, "## Where the wear-refitted model disagrees\n");
    let m = &d.mismatch;
    let bands = |b: &[[f64; 2]]| {
        if b.is_empty() {
            "none".to_string()
        } else {
            b.iter()
                .map(|b| format!("{:.2} to {:.2}", b[0], b[1]))
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    let _ = writeln!(
        s,
        "- Frequency bands where H road → body_accel differs beyond its statistical error (magnitude by 3 standard errors plus {:.0} %, or phase by 3 standard errors plus {} rad once a channel delay of {:.2} ms is removed) [Hz]: {}",
        100.0 * super::locate::FRF_TOLERANCE,
        super::locate::FRF_PHASE_TOLERANCE,
        1e3 * m.delay_s,
        bands(&m.frequency_bands_hz)
    );
    let regions = |m: &Mismatch| {
        if m.state_regions.is_empty() {
            "none".to_string()
        } else {
            m.state_regions
                .iter()
                .map(|r| {
                    format!(
                        "`{}` {:.4} to {:.4} ({:.0} % of the residual force energy)",
                        r.signal,
                        r.from,
                        r.to,
                        100.0 * r.share
                    )
                })
                .collect::<Vec<_>>()
                .join("; ")
        }
    };
    let _ = writeln!(
        s,
        "- State regions of concentrated residual force: {} (residual forces from the measured accelerations; states {})",
        regions(m),
        m.state_sources
            .iter()
            .map(|(signal, source)| format!("`{signal}` {source}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        s,
        "- Time windows of concentrated residual [s]: {}",
        bands(&m.time_windows_s)
    );
    let _ = writeln!(
        s,
        "\nAfter the findings: bands {}; regions {}; windows {}.\n",
        bands(&d.remaining.frequency_bands_hz),
        regions(&d.remaining),
        bands(&d.remaining.time_windows_s)
    );
    let _ = writeln!(s, "## Candidates\n");
    let _ = writeln!(s, "Sparse regression of the residual suspension and tire forces (wear-refitted model's states, fit segment) on each candidate's term:\n");
    let _ = writeln!(
        s,
        "| effect | signature | term | coefficient | t | explained share | kept |\n|---|---|---|---|---|---|---|"
    );
    let lib = super::library::library();
    for (name, r) in &d.ranking {
        let signature = lib
            .iter()
            .find(|e| e.name() == *name)
            .map_or("", |e| e.signature());
        let _ = writeln!(
            s,
            "| {name} | {signature} | `{}` | {} | {:.1} | {:.3} | {} |",
            r.term.label,
            round6(r.coefficient),
            r.t_stat,
            r.score,
            if r.kept { "yes" } else { "no" }
        );
    }
    let _ = writeln!(s, "\nRefits with each candidate switched on (its parameters and k1, k2, k3 free). Kept only if the fit-segment BIC improves by more than 10, the validation likelihood ratio exceeds the chi-square 0.1 % point, the validation cost (sum of NRMSE²) falls by at least 10 % and the body_accel NRMSE falls:\n");
    let _ = writeln!(s, "| round | effect | parameters | ΔBIC (fit) | validation cost | LR | verdict |\n|---|---|---|---|---|---|---|");
    for t in &d.outcome.trials {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.1} | {:.4} → {:.4} | {:.1} | {} |",
            t.round,
            t.effect,
            t.parameters
                .iter()
                .map(|(n, v)| format!("{n} = {}", round6(*v)))
                .collect::<Vec<_>>()
                .join(", "),
            t.delta_bic,
            t.validation_cost[0],
            t.validation_cost[1],
            t.likelihood_ratio,
            t.verdict
        );
    }
    let _ = writeln!(s, "\n## Figures\n");
    for (file, caption) in FIGURES {
        let _ = writeln!(s, "![{caption}]({file})\n");
    }
    let _ = writeln!(
        s,
        "The improved model is `improved.json` (every parameter; give it to the FMU as start values or to `qcar simulate --params`). `signals.csv` holds the recording (acceleration biases removed) beside the baseline, wear-refitted and improved simulations, sample by sample."
    );
    s
}

const FIGURES: [(&str, &str); 4] = [
    ("frf.png", "FRF road → body_accel, magnitude and phase: measured (with its 95 % bounds from the coherence), baseline, wear-refitted, improved"),
    ("restoring_force.png", "Residual suspension force against suspension velocity and travel, before and after the findings"),
    ("residual_spectra.png", "Residual spectra of body_accel against the noise floor"),
    ("time_windows.png", "Normalized residual over time, windows of concentrated residual shaded"),
];

/// Binned means of `y` against `x` (equal-count bins).
fn binned(x: &[f64], y: &[f64], bins: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    if n < bins {
        return vec![];
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let per = n / bins;
    (0..bins)
        .map(|b| {
            let idx = &order[b * per..if b + 1 == bins { n } else { (b + 1) * per }];
            let mx = idx.iter().map(|&i| x[i]).sum::<f64>() / idx.len() as f64;
            let my = idx.iter().map(|&i| y[i]).sum::<f64>() / idx.len() as f64;
            (mx, my)
        })
        .collect()
}

type Points = Vec<(f64, f64)>;

/// Every figure as (file name, PNG bytes).
pub fn figures(rec: &Recording, d: &Diagnosis) -> Result<Vec<(String, Vec<u8>)>, String> {
    let split = &d.split;
    let models: [(&str, &Comparison); 3] = [
        ("baseline", &d.baseline),
        ("wear re-estimated", &d.wear),
        ("improved", &d.outcome.improved),
    ];
    let mut out = Vec::new();
    // FRF: magnitude and phase (the measured phase with the channel delay removed).
    let f_max = (0.45 * rec.rate_hz).min(30.0);
    let delay = d.mismatch.delay_s;
    let mut magnitude = Vec::new();
    let mut phase = Vec::new();
    // `sigmas` shifts the curve by that many standard errors (confidence bounds).
    let curve = |frf: &Frf, delay_s: f64, sigmas: f64| -> (Points, Points) {
        let wrapped: Vec<Option<f64>> = frf
            .frequency_hz
            .iter()
            .zip(&frf.h1)
            .map(|(f, h)| {
                let shift = Complex64::from_polar(1.0, 2.0 * std::f64::consts::PI * f * delay_s);
                (h.norm() > 0.0).then(|| (h * shift).arg())
            })
            .collect();
        let error = |k: usize| {
            let e = frf.error[k];
            if sigmas == 0.0 {
                0.0
            } else if e.is_finite() {
                sigmas * e
            } else {
                f64::NAN
            }
        };
        let unwrapped = unwrap_radians(&wrapped);
        let keep = |f: f64| f > 0.2 && f <= f_max;
        let bins = (0..frf.frequency_hz.len()).filter(|&k| keep(frf.frequency_hz[k]));
        let mag = bins
            .clone()
            .map(|k| (frf.frequency_hz[k], frf.magnitude[k] * error(k).exp()))
            .collect();
        let ph = bins
            .filter_map(|k| {
                unwrapped[k].map(|p| (frf.frequency_hz[k], (p + error(k)).to_degrees()))
            })
            .collect();
        (mag, ph)
    };
    for (i, (name, c)) in models.iter().enumerate() {
        if let Some((m, s)) = frfs(rec, c, split) {
            let mut add = |label: String, color, (mag, ph): (Vec<_>, Vec<_>)| {
                magnitude.push(Series {
                    label: label.clone(),
                    color,
                    points: mag,
                    dots: false,
                });
                phase.push(Series {
                    label,
                    color,
                    points: ph,
                    dots: false,
                });
            };
            if i == 0 {
                // 95 % bounds of the measured FRF from its coherence (Bendat and Piersol).
                add("measured ±2σ".into(), LIGHT_GREY, curve(&m, delay, 2.0));
                add(String::new(), LIGHT_GREY, curve(&m, delay, -2.0));
                add("measured".into(), COLORS[0], curve(&m, delay, 0.0));
            }
            add(name.to_string(), COLORS[i + 1], curve(&s, 0.0, 0.0));
        }
    }
    let spans: Vec<(f64, f64)> = d
        .mismatch
        .frequency_bands_hz
        .iter()
        .map(|b| (b[0], b[1]))
        .collect();
    let frf_panel = Panel {
        title: "FRF road_height → body_accel, |H1| (bands of mismatch shaded)".into(),
        x_desc: "frequency [Hz]".into(),
        y_desc: "|H| [(m/s²)/m]".into(),
        log_y: true,
        series: magnitude,
        spans: spans.clone(),
    };
    let phase_panel = Panel {
        title: format!(
            "phase of H1 (measured with the channel delay of {:.2} ms removed)",
            1e3 * delay
        ),
        x_desc: "frequency [Hz]".into(),
        y_desc: "phase [deg]".into(),
        log_y: false,
        series: phase,
        spans,
    };
    out.push((
        "frf.png".to_string(),
        render_png(&[frf_panel, phase_panel])?,
    ));
    // Restoring-force maps.
    let range = split.fit_start..rec.len();
    let mut vel_series = Vec::new();
    let mut travel_series = Vec::new();
    for (i, (name, c)) in models.iter().enumerate().skip(1) {
        let (susp, _) = residual_forces(rec, c, range.clone());
        let v: Vec<f64> = range.clone().map(|k| -c.sim.compression_rate[k]).collect();
        // Travel as located (measured when recorded, see locate::locate).
        let x: Vec<f64> = rec
            .channel(Channel::SuspTravel)
            .unwrap_or(&c.sim.susp_travel)[range.clone()]
        .to_vec();
        vel_series.push(Series {
            label: name.to_string(),
            color: COLORS[i + 1],
            points: binned(&v, &susp, 40),
            dots: false,
        });
        travel_series.push(Series {
            label: name.to_string(),
            color: COLORS[i + 1],
            points: binned(&x, &susp, 40),
            dots: false,
        });
    }
    out.push((
        "restoring_force.png".to_string(),
        render_png(&[
            Panel {
                title: "Residual suspension force M2 (a2 measured - a2 model), binned mean".into(),
                x_desc: "susp_velocity [m/s]".into(),
                y_desc: "residual force [N]".into(),
                log_y: false,
                series: vel_series,
                spans: vec![],
            },
            Panel {
                title: "Residual suspension force against suspension travel, binned mean".into(),
                x_desc: "susp_travel [m] (positive in rebound)".into(),
                y_desc: "residual force [N]".into(),
                log_y: false,
                series: travel_series,
                spans: vec![],
            },
        ])?,
    ));
    // Residual spectra.
    let mut series = Vec::new();
    for (i, (name, c)) in models.iter().enumerate() {
        let r = c.residual(rec, 0);
        if let Some((f, g)) = psd(&r[range.clone()], rec.rate_hz) {
            series.push(Series {
                label: format!("residual, {name}"),
                color: COLORS[i + 1],
                points: f.into_iter().zip(g).filter(|(f, _)| *f > 0.2).collect(),
                dots: false,
            });
        }
    }
    if let Some((m, _)) = frfs(rec, &d.wear, split) {
        series.push(Series {
            label: "noise floor Gyy (1 - γ²)".into(),
            color: COLORS[0],
            points: m
                .frequency_hz
                .iter()
                .zip(&m.noise_floor)
                .filter(|(f, _)| **f > 0.2)
                .map(|(&f, &g)| (f, g))
                .collect(),
            dots: false,
        });
    }
    out.push((
        "residual_spectra.png".to_string(),
        render_png(&[Panel {
            title: "PSD of the body_accel residual (measured - model - bias)".into(),
            x_desc: "frequency [Hz]".into(),
            y_desc: "G [(m/s²)²/Hz]".into(),
            log_y: true,
            series,
            spans: vec![],
        }])?,
    ));
    // Time windows: 0.5 s rms of the normalized body residual.
    let w = ((0.5 * rec.rate_hz).round() as usize).max(2);
    let scale = rms(&rec.channels[0].1[range.clone()]).max(1e-12);
    let mut series = Vec::new();
    for (i, (name, c)) in models.iter().enumerate().skip(1) {
        let r = c.residual(rec, 0);
        let pts = range
            .clone()
            .step_by(w)
            .filter(|k| k + w <= rec.len())
            .map(|k| (rec.time[k + w / 2], rms(&r[k..k + w]) / scale))
            .collect();
        series.push(Series {
            label: name.to_string(),
            color: COLORS[i + 1],
            points: pts,
            dots: false,
        });
    }
    let spans: Vec<(f64, f64)> = d
        .mismatch
        .time_windows_s
        .iter()
        .map(|w| (w[0], w[1]))
        .collect();
    out.push((
        "time_windows.png".to_string(),
        render_png(&[Panel {
            title: format!(
                "body_accel residual rms over 0.5 s / rms(measured); validation from {:.1} s",
                d.split.validation_s[0]
            ),
            x_desc: "time [s]".into(),
            y_desc: "normalized residual [-]".into(),
            log_y: false,
            series,
            spans,
        }])?,
    ));
    Ok(out)
}

/// Writes every file into `dir` all or nothing ([`crate::output::write_all`]).
pub fn write(dir: &Path, files: &[(String, Vec<u8>)]) -> Result<(), DiagnosisError> {
    crate::output::write_all(dir, files).map_err(DiagnosisError::Output)
}

/// Every output file of a diagnosis, rendered in memory.
pub fn render(
    rec: &Recording,
    d: &Diagnosis,
    elapsed_s: f64,
) -> Result<Vec<(String, Vec<u8>)>, DiagnosisError> {
    let json = serde_json::to_string_pretty(&diagnosis_json(rec, d))
        .map_err(|e| DiagnosisError::Output(format!("diagnosis.json: {e}")))?;
    let mut files = vec![
        (
            "diagnosis.json".to_string(),
            format!("{json}\n").into_bytes(),
        ),
        ("improved.json".to_string(), improved_json(d).into_bytes()),
        ("signals.csv".to_string(), signals_csv(rec, d).into_bytes()),
        (
            "report.md".to_string(),
            report_md(rec, d, elapsed_s).into_bytes(),
        ),
    ];
    files.extend(
        figures(rec, d).map_err(|e| DiagnosisError::Output(format!("rendering figures: {e}")))?,
    );
    Ok(files)
}
