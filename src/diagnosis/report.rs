//! The outputs of `qcar diagnose` (docs/reference/diagnosis-json.md): `diagnosis.json` with the
//! contract's keys, `report.md` with its figures, `improved.json` (the final model: the baseline
//! with the calibration and every finding's parameters, a parameter file `paramfile::parse` reads
//! and the FMU takes as start values) and `signals.csv` (the recording beside the models).
//! Everything is rendered in memory first; [`write()`] then puts the files in place all or nothing.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::{json, Map, Value};

use crate::paramfile;
use crate::timeseries::format_number;

use super::calibrate::Estimate;
use super::compare::Comparison;
use super::error::DiagnosisError;
use super::fit::Bound;
use super::locate::{frfs, located_range, measured_travel, residual_forces, Mismatch};
use super::plot::{render_png, Panel, Series, COLORS, LIGHT_GREY};
use super::recording::Recording;
use super::signal::derivation_description;
use super::spectra::{psd, Frf};
use super::stats::{rms, round6};
use super::Diagnosis;
use crate::spectral::estimates::unwrap_radians;
use crate::spectral::welch::Complex64;

/// A JSON number, or null for a non-finite value (an undefined standard error).
fn number(v: f64) -> Value {
    serde_json::Number::from_f64(round6(v)).map_or(Value::Null, Value::Number)
}

fn nrmse_object(list: &[(super::recording::Channel, f64)]) -> Value {
    let mut m = Map::new();
    for (ch, e) in list {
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

fn bound_name(b: Option<Bound>) -> Value {
    match b {
        Some(Bound::Lower) => "lower".into(),
        Some(Bound::Upper) => "upper".into(),
        None => Value::Null,
    }
}

/// A channel's gain or delay (named `CHANNEL.gain`, `CHANNEL.delay_s`), not a model parameter.
fn is_sensor(e: &Estimate) -> bool {
    crate::variables::by_name(&e.name).is_none()
}

/// The final estimates of the calibration (model parameters, not the findings' effects).
pub fn calibration_estimates(d: &Diagnosis) -> Vec<&Estimate> {
    let effects: Vec<&str> = d
        .findings()
        .iter()
        .flat_map(|f| f.parameters.iter().map(|(n, _)| *n))
        .collect();
    d.improved_estimates
        .iter()
        .filter(|e| !effects.contains(&e.name.as_str()) && !is_sensor(e))
        .collect()
}

fn sensor_estimate<'a>(d: &'a Diagnosis, name: &str) -> Option<&'a Estimate> {
    d.improved_estimates.iter().find(|e| e.name == name)
}

/// The `calibration` block of diagnosis.json.
fn calibration_value(rec: &Recording, d: &Diagnosis) -> Value {
    let mut parameters = Map::new();
    for e in calibration_estimates(d) {
        parameters.insert(
            e.name.clone(),
            json!({
                "value": number(e.value),
                "sd": number(e.sd),
                "at_bound": e.at_bound.is_some(),
                "bound": bound_name(e.at_bound),
                "bounds": [number(e.lower), number(e.upper)],
                "prior": e.prior.map_or(Value::Null, |p| json!({
                    "value": number(p.value),
                    "tolerance": number(p.tolerance),
                    "z": number(p.z),
                })),
                "beyond_tolerance": e.prior.is_some_and(|p| p.beyond_tolerance()),
            }),
        );
    }
    let mut sensors = Map::new();
    for (i, (c, _)) in rec.channels.iter().enumerate() {
        let gain = sensor_estimate(d, &format!("{}.gain", c.name()));
        let delay = sensor_estimate(d, &format!("{}.delay_s", c.name()));
        sensors.insert(
            c.name().into(),
            json!({
                "gain": number(d.improved.sensors.gain[i]),
                "gain_sd": gain.map_or(Value::Null, |e| number(e.sd)),
                "delay_s": number(d.improved.sensors.delay_s[i]),
                "delay_sd": delay.map_or(Value::Null, |e| number(e.sd)),
                "offset": number(d.improved.fit.offsets[i]),
                "prior": d.calibration.priors[i].describe(rec.rate_hz),
                "at_bound": gain.is_some_and(|e| e.at_bound.is_some()) || delay.is_some_and(|e| e.at_bound.is_some()),
                "suspect_gain": super::suspect::suspect_gain(&d.calibration, &d.improved_estimates, i, c.name())
                    .map_or(Value::Null, |(value, sd)| json!({"value": number(value), "sd": number(sd)})),
            }),
        );
    }
    let mut held = Map::new();
    for h in &d.calibration.held {
        held.insert(h.name.clone(), number(h.value));
    }
    let escalated = d.weighing.as_ref().map_or(Value::Null, |w| {
        let hypotheses: Vec<Value> = w
            .hypotheses
            .iter()
            .enumerate()
            .map(|(i, h)| {
                json!({
                    "name": h.name,
                    "description": h.description,
                    "findings": h.findings,
                    "cost": number(h.cost),
                    "freed": h.freed,
                    "prior_penalty": number(h.prior_penalty),
                    "criterion": number(h.criterion),
                    "implausible": h.implausible,
                    "kept": i == w.kept,
                })
            })
            .collect();
        json!({
            "parameters": w.escalation.parameters,
            "reasons": w.escalation.reasons,
            "kept": w.escalation_kept(),
            "withdrawn": w.lost_to(),
            "effective_samples": number(w.effective_samples),
            "hypotheses": hypotheses,
        })
    });
    json!({
        "parameters": Value::Object(parameters),
        "sensors": Value::Object(sensors),
        "not_identifiable": d.calibration.not_identifiable,
        "held": Value::Object(held),
        "escalated": escalated,
    })
}

/// diagnosis.json as a value, keys in the contract's order.
pub fn diagnosis_json(rec: &Recording, d: &Diagnosis) -> Value {
    let findings: Vec<Value> = d
        .findings()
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
                "validation_gain_model": number(f.validation_gain_model),
                "confirmed": f.confirmed(),
            })
        })
        .collect();
    let w = &d.calibrated.params;
    let fin = &d.improved.params;
    let mut derived = Map::new();
    for (accel, from) in &d.derived {
        derived.insert(
            accel.name().into(),
            json!(format!(
                "from {}: {}",
                from.name(),
                derivation_description(rec.rate_hz)
            )),
        );
    }
    let split = match &d.split.validation_file {
        Some(file) => json!({
            "fit_s": [number(d.split.fit_s[0]), number(d.split.fit_s[1])],
            "validation_file": file,
            "excitation_warning": d.split.excitation_warning,
        }),
        None => json!({
            "fit_s": [number(d.split.fit_s[0]), number(d.split.fit_s[1])],
            "validation_s": [number(d.split.validation_s[0]), number(d.split.validation_s[1])],
            "excitation_warning": d.split.excitation_warning,
        }),
    };
    let mut band_limited = Map::new();
    for l in &d.band_limits {
        band_limited.insert(
            l.channel.name().into(),
            json!({
                "bandwidth_hz": number(l.bandwidth_hz),
                "trusted_hz": number(l.band.trusted_hz),
                "how": l.how,
            }),
        );
    }
    json!({
        "recording": {
            "file": rec.file,
            "samples": rec.len(),
            "rate_hz": number(rec.rate_hz),
            "channels": rec.names(),
            "derived": Value::Object(derived),
            "band_limited": Value::Object(band_limited),
        },
        "split": split,
        "baseline": {"validation_nrmse": nrmse_object(&d.baseline.validation_nrmse)},
        "degradation": {
            "k1": number(w.k1),
            "k2": number(w.k2),
            "k3": number(w.k3),
            "validation_nrmse": nrmse_object(&d.calibrated.validation_nrmse),
            "validation_nrmse_model": nrmse_object(&d.calibrated_alone.validation_nrmse),
        },
        "calibration": calibration_value(rec, d),
        "mismatch": mismatch_value(&d.mismatch),
        "findings": findings,
        "improved": {
            "degradation": {"k1": number(fin.k1), "k2": number(fin.k2), "k3": number(fin.k3)},
            "validation_nrmse": nrmse_object(&d.improved.validation_nrmse),
            "validation_nrmse_model": nrmse_object(&d.improved_alone.validation_nrmse),
            "validation_nrmse_model_held": d.improved_held.as_deref().map_or(Value::Null, nrmse_object),
            "residual_over_noise": nrmse_object(&d.noise.residual_over_noise),
        },
        "unexplained": d.unexplained,
    })
}

/// signals.csv for one recording: the measured channels (the final model's offsets removed)
/// beside each model's prediction of them (`CHANNEL.baseline`, `.calibrated`, `.improved`: the
/// simulation seen through the calibrated sensor's gain and delay; the baseline's through perfect
/// sensors). `segment` is `warmup`, `fit` or `validation`.
fn signals_for(
    rec: &Recording,
    models: [(&str, &super::compare::Evaluated); 3],
    segment: impl Fn(usize) -> &'static str,
) -> String {
    let offsets = &models[2].1.offsets;
    let n = models.iter().map(|m| m.1.sim.len()).min().unwrap_or(0);
    let mut s = String::from("time,segment,road_height");
    if rec.has_actuator {
        s.push_str(",actuator_force");
    }
    for (c, _) in &rec.channels {
        s.push_str(&format!(",{0}", c.name()));
        for (model, _) in &models {
            s.push_str(&format!(",{}.{model}", c.name()));
        }
    }
    s.push('\n');
    for k in 0..n {
        let _ = write!(
            s,
            "{},{},{}",
            format_number(rec.time[k]),
            segment(k),
            format_number(rec.road_height[k])
        );
        if rec.has_actuator {
            let _ = write!(s, ",{}", format_number(rec.actuator_force[k]));
        }
        for (i, (_, measured)) in rec.channels.iter().enumerate() {
            let _ = write!(s, ",{}", format_number(measured[k] - offsets[i]));
            for (_, e) in &models {
                let _ = write!(s, ",{}", format_number(e.pred[i][k]));
            }
        }
        s.push('\n');
    }
    s
}

/// signals.csv of the fit recording.
pub fn signals_csv(rec: &Recording, d: &Diagnosis) -> String {
    let split = &d.split;
    signals_for(
        rec,
        [
            ("baseline", &d.baseline.fit),
            ("calibrated", &d.calibrated.fit),
            ("improved", &d.improved.fit),
        ],
        |k| {
            if k < split.fit_start {
                "warmup"
            } else if k < split.fit_end {
                "fit"
            } else {
                "validation"
            }
        },
    )
}

/// validation_signals.csv: the same for the second recording (`--validate-with`).
pub fn validation_signals_csv(other: &Recording, d: &Diagnosis) -> Option<String> {
    let (b, c, i) = (
        d.baseline.other.as_ref()?,
        d.calibrated.other.as_ref()?,
        d.improved.other.as_ref()?,
    );
    let start = d.split.validation_start;
    Some(signals_for(
        other,
        [("baseline", b), ("calibrated", c), ("improved", i)],
        |k| if k < start { "warmup" } else { "validation" },
    ))
}

/// improved.json: every parameter of the final model (paramfile format).
pub fn improved_json(d: &Diagnosis) -> String {
    format!("{}\n", paramfile::to_json(&d.improved.params))
}

fn nrmse_row(c: &Comparison) -> String {
    c.validation_nrmse
        .iter()
        .map(|(ch, e)| format!("{} {:.3}", ch.name(), e))
        .collect::<Vec<_>>()
        .join(", ")
}

fn baseline_value(d: &Diagnosis, name: &str) -> f64 {
    crate::variables::by_name(name)
        .and_then(|v| match v.slot {
            crate::variables::Slot::Param(p) => Some(p.get(&d.baseline.params)),
            _ => None,
        })
        .unwrap_or(f64::NAN)
}

fn flag(e: &Estimate) -> &'static str {
    match e.at_bound {
        Some(Bound::Lower) => "**at its lower bound**",
        Some(Bound::Upper) => "**at its upper bound**",
        None => "",
    }
}

/// report.md.
pub fn report_md(rec: &Recording, d: &Diagnosis, elapsed_s: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Diagnosis of `{}`\n", rec.file);
    let validation = match &d.split.validation_file {
        Some(file) => format!(
            "validation on the second recording `{file}` ({:.1} to {:.1} s after its own warm-up), never used for fitting or deciding",
            d.split.validation_s[0], d.split.validation_s[1]
        ),
        None => format!(
            "validation segment {:.1} to {:.1} s, never used for fitting or deciding",
            d.split.validation_s[0], d.split.validation_s[1]
        ),
    };
    let _ = writeln!(
        s,
        "{} samples at {:.1} Hz ({:.1} s), channels {}{}. Fit segment {:.1} to {:.1} s (the first {:.1} s are warm-up; inside it, interleaved blocks of {:.1} s alternate between estimation and selection, where candidate effects are fitted and judged), {validation}. Diagnosed in {:.1} s.\n",
        rec.len(),
        rec.rate_hz,
        rec.duration(),
        rec.channels.iter().map(|(c, _)| format!("`{}`", c.name())).collect::<Vec<_>>().join(", "),
        if rec.has_actuator { ", actuator command `actuator_force`" } else { "" },
        d.split.fit_s[0],
        d.split.fit_s[1],
        rec.time[d.split.fit_start] - rec.time[0],
        d.split.block as f64 / rec.rate_hz,
        elapsed_s
    );
    if let Some(w) = &d.split.excitation_warning {
        let _ = writeln!(s, "> **Warning:** {w}.\n");
    }
    for (accel, from) in &d.derived {
        let _ = writeln!(
            s,
            "`{}` is not recorded: the restoring-force analysis derives it from `{}` ({}); the fit itself uses the recorded positions.\n",
            accel.name(),
            from.name(),
            derivation_description(rec.rate_hz)
        );
    }
    for l in &d.band_limits {
        let _ = writeln!(
            s,
            "`{}` is narrower than the recording ({}, bandwidth {:.1} Hz): a property of its sensor, not missing physics. It is judged below {:.1} Hz only: the channel and every model's prediction of it pass the same zero-phase low-pass there (a fourth-order Butterworth run forward and backward), in the fit, the noise level and every verdict.\n",
            l.channel.name(),
            l.how,
            l.bandwidth_hz,
            l.band.trusted_hz
        );
    }
    let _ = writeln!(s, "## Summary\n");
    let _ = writeln!(
        s,
        "| model | validation NRMSE, model alone (as its parameter file runs in an FMU) | through the calibrated sensors |\n|---|---|---|"
    );
    let _ = writeln!(
        s,
        "| baseline as given | {} | (perfect sensors) |",
        nrmse_row(&d.baseline)
    );
    let w = &d.calibrated.params;
    let _ = writeln!(
        s,
        "| calibrated: wear (k1 {:.3}, k2 {:.3}, k3 {:.3}), payload {:.1} kg, sensors{} | {} | {} |",
        w.k1,
        w.k2,
        w.k3,
        w.payload_mass,
        if d.calibration
            .estimates
            .iter()
            .any(|e| e.name.starts_with("actuator."))
        {
            ", actuator"
        } else {
            ""
        },
        nrmse_row(&d.calibrated_alone),
        nrmse_row(&d.calibrated)
    );
    let _ = writeln!(
        s,
        "| improved (calibration and findings refitted together): `improved.json` | {} | {} |\n",
        nrmse_row(&d.improved_alone),
        nrmse_row(&d.improved)
    );
    if let Some(held) = &d.improved_held {
        let _ = writeln!(
            s,
            "`improved.json` run with the validation recording's samples held over each interval (as `qcar simulate` or an FMU stepping at {:.0} Hz runs it): {}. A held input lags the recorded one by half a sample; finer steps or inputs interpolated between the samples reach the model-alone figure above.\n",
            d.recording.rate_hz,
            held.iter().map(|(c, e)| format!("{} {:.3}", c.name(), e)).collect::<Vec<_>>().join(", ")
        );
    }
    if let Some(w) = &d.split.excitation_warning {
        let _ = writeln!(s, "(The validation figures above extrapolate: {w}.)\n");
    }
    if d.findings().is_empty() {
        let _ = writeln!(
            s,
            "**No finding**: once the model is calibrated, no candidate effect improves the selection blocks of the fit segment significantly."
        );
    }
    for f in d.findings() {
        let params = f
            .parameters
            .iter()
            .map(|(n, v)| format!("`{n}` = {}", round6(*v)))
            .collect::<Vec<_>>()
            .join(", ");
        let _ = writeln!(
            s,
            "- **{}** ({params}): {}. Validation gain (body channel) {:.1} % ({:.1} % for the model alone): {}.",
            f.effect,
            f.evidence,
            100.0 * f.validation_gain,
            100.0 * f.validation_gain_model,
            if f.confirmed() {
                "confirmed by the validation data".to_string()
            } else {
                format!(
                    "**not confirmed** by the validation data (a gain below {:.0} %); it stays in `improved.json` as the fit data chose it",
                    100.0 * super::confirm::CONFIRMING_GAIN
                )
            }
        );
    }
    let _ = writeln!(
        s,
        "\nUnexplained structured mismatch: **{}**. The final model's validation residual over the recording's own noise level (a mismatch beyond {} on any channel, located somewhere, is unexplained): {}.\n",
        if d.unexplained { "yes" } else { "no" },
        super::locate::RESIDUAL_OVER_NOISE_LIMIT,
        d.noise
            .residual_over_noise
            .iter()
            .map(|(c, r)| format!("{} {:.2}", c.name(), r))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        s,
        "| channel | noise level (sensor) | road noise through the model | validation residual rms |\n|---|---|---|---|"
    );
    for (i, (c, ratio)) in d.noise.residual_over_noise.iter().enumerate() {
        let _ = writeln!(
            s,
            "| `{}` | {} {u} | {} {u} | {} {u} |",
            c.name(),
            round6(d.noise.sensor[i]),
            round6(d.noise.from_road[i]),
            round6(ratio * d.noise.total[i]),
            u = c.unit()
        );
    }
    let _ = writeln!(
        s,
        "\n(Noise from the recording itself: the smaller of the residual's part incoherent with the inputs and its white level from fourth differences; the road sensor's white noise propagated through the model.)\n"
    );
    let _ = writeln!(s, "## Calibration\n");
    let _ = writeln!(
        s,
        "Estimated on the whole fit segment before any effect is sought, and refitted with the findings (final values below; standard errors from the Jacobian at the optimum, inflated for the residuals' autocorrelation). Wear, calibration and sensor nuisances are not missing physics.\n"
    );
    if let Some(w) = &d.weighing {
        let e = &w.escalation;
        let _ = writeln!(
            s,
            "**The manual was weighed against missing physics.** The wear-only calibration said the baseline is off ({}): the manual may be off, physics may be missing that the wear stands in for, or both. Each was searched and refitted on the fit data, the base parameters {} calibrated within the manual's tolerances (soft priors around its values), and compared by `n_eff ln J + k ln n_eff + P` (J the fit's sum of squared NRMSE, k its free variables, P its priors' penalty, n_eff = {:.0} effective samples):\n",
            e.reasons.join("; "),
            e.parameters.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", "),
            w.effective_samples
        );
        let _ = writeln!(
            s,
            "| hypothesis | findings | J | k | P | criterion | |\n|---|---|---|---|---|---|---|"
        );
        for (i, h) in w.hypotheses.iter().enumerate() {
            let _ = writeln!(
                s,
                "| {} ({}) | {} | {:.5} | {} | {:.2} | {:.1} | {} |",
                h.name,
                h.description,
                if h.findings.is_empty() {
                    "none".to_string()
                } else {
                    h.findings.join(", ")
                },
                h.cost,
                h.freed,
                h.prior_penalty,
                h.criterion,
                if i == w.kept {
                    "**kept**".to_string()
                } else {
                    h.implausible
                        .as_ref()
                        .map_or(String::new(), |why| format!("not plausible: {why}"))
                }
            );
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(
        s,
        "| parameter | baseline | estimate | standard error | bounds | manual's prior | |\n|---|---|---|---|---|---|---|"
    );
    for e in calibration_estimates(d) {
        let prior = e.prior.map_or("–".to_string(), |p| {
            format!(
                "{} ± {:.0} % ({:+.1} tolerances{})",
                round6(p.value),
                100.0 * p.tolerance,
                p.z,
                if p.beyond_tolerance() {
                    ", **beyond two**"
                } else {
                    ""
                }
            )
        });
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {} | [{}, {}] | {prior} | {} |",
            e.name,
            round6(baseline_value(d, &e.name)),
            round6(e.value),
            if e.sd.is_finite() {
                format!("{}", round6(e.sd))
            } else {
                "–".into()
            },
            round6(e.lower),
            round6(e.upper),
            flag(e)
        );
    }
    let _ = writeln!(
        s,
        "\n| channel | gain | delay against the road [ms] | offset removed | prior | |\n|---|---|---|---|---|---|"
    );
    for (i, (c, _)) in rec.channels.iter().enumerate() {
        let gain = sensor_estimate(d, &format!("{}.gain", c.name()));
        let delay = sensor_estimate(d, &format!("{}.delay_s", c.name()));
        let sd = |e: Option<&Estimate>, scale: f64| {
            e.filter(|e| e.sd.is_finite())
                .map_or(String::new(), |e| format!(" ± {:.3}", scale * e.sd))
        };
        let mut flags: Vec<String> = [gain, delay]
            .iter()
            .flatten()
            .map(|e| flag(e).to_string())
            .filter(|f| !f.is_empty())
            .collect();
        if let Some((g, _)) =
            super::suspect::suspect_gain(&d.calibration, &d.improved_estimates, i, c.name())
        {
            flags.push(format!(
                "**suspect gain**: its fixed gain, freed within ±{:.0} %, reads {:+.2} % off and accounts for the mismatch (check its scale)",
                100.0 * super::calibrate::SUSPECT_GAIN,
                100.0 * (g - 1.0)
            ));
        }
        let _ = writeln!(
            s,
            "| `{}` | {:.4}{} | {:.3}{} | {} {} | {} | {} |",
            c.name(),
            d.improved.sensors.gain[i],
            sd(gain, 1.0),
            1e3 * d.improved.sensors.delay_s[i],
            sd(delay, 1e3),
            round6(d.improved.fit.offsets[i]),
            c.unit(),
            d.calibration.priors[i].describe(rec.rate_hz),
            flags.join(" ")
        );
    }
    if d.calibration.not_identifiable.is_empty() {
        let _ = writeln!(
            s,
            "\nEvery calibrated parameter is identifiable from this recording.\n"
        );
    } else {
        let _ = writeln!(s, "\nWhat this recording cannot tell apart:\n");
        for n in &d.calibration.not_identifiable {
            let _ = writeln!(s, "- {n}");
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(
        s,
        "## Where the calibrated model disagrees{}\n",
        if d.unexplained {
            " (and, unexplained, where the final model still does)"
        } else {
            ""
        }
    );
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
    let body = rec.body_channel().name();
    let _ = writeln!(
        s,
        "- Frequency bands where H road → {body} differs beyond its statistical error (magnitude by 3 standard errors plus {:.0} %, or phase by 3 standard errors plus {} rad once a remaining channel delay of {:.2} ms is removed) [Hz]: {}",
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
    let _ = writeln!(s, "Sparse regression of the residual suspension and tire forces (calibrated model's states, fit segment) on each candidate's term:\n");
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
    let _ = writeln!(s, "\nRefits with each candidate switched on (its parameters and the whole calibration free), on the estimation blocks. Kept only if the estimation-block BIC improves by more than 10, the likelihood ratio on the selection blocks exceeds the chi-square 0.1 % point, the selection-block cost (sum of NRMSE²) falls by at least 10 % of its part above the recording's noise and the body channel's selection-block NRMSE falls:\n");
    let _ = writeln!(s, "| round | effect | parameters | ΔBIC (estimation) | selection cost | LR | verdict |\n|---|---|---|---|---|---|---|");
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
            t.selection_cost[0],
            t.selection_cost[1],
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
        "The improved model is `improved.json` (every parameter; give it to the FMU as start values or to `qcar simulate --params`). `signals.csv` holds the recording (offsets removed) beside each model's prediction of it, sample by sample{}.",
        if d.split.separate() { "; `validation_signals.csv` the same for the second recording" } else { "" }
    );
    s
}

const FIGURES: [(&str, &str); 4] = [
    ("frf.png", "FRF road → body channel, magnitude and phase: measured (with its 95 % bounds from the coherence), baseline, calibrated, improved (as the calibrated sensors see them)"),
    ("restoring_force.png", "Residual suspension force against suspension velocity and travel, before and after the findings"),
    ("residual_spectra.png", "Residual spectra of the body channel against the noise floor"),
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
        ("calibrated", &d.calibrated),
        ("improved", &d.improved),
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
        title: format!(
            "FRF road_height → {}, |H1| (bands of mismatch shaded)",
            rec.body_channel().name()
        ),
        x_desc: "frequency [Hz]".into(),
        y_desc: format!("|H| [({})/m]", rec.body_channel().unit()),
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
    let range = located_range(rec, &d.improved, split);
    let mut vel_series = Vec::new();
    let mut travel_series = Vec::new();
    for (i, (name, c)) in models.iter().enumerate().skip(1) {
        let (susp, _) = residual_forces(rec, c, range.clone());
        let v: Vec<f64> = range
            .clone()
            .map(|k| -c.sim().compression_rate[k])
            .collect();
        // Travel as located (measured when recorded, see locate::locate).
        let x: Vec<f64> = measured_travel(rec, c).unwrap_or_else(|| c.sim().susp_travel.clone())
            [range.clone()]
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
        let r = c.residual(rec, c.body);
        if let Some((f, g)) = psd(&r[range.clone()], rec.rate_hz) {
            series.push(Series {
                label: format!("residual, {name}"),
                color: COLORS[i + 1],
                points: f.into_iter().zip(g).filter(|(f, _)| *f > 0.2).collect(),
                dots: false,
            });
        }
    }
    if let Some((m, _)) = frfs(rec, &d.calibrated, split) {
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
            title: format!(
                "PSD of the {} residual (measured - model - offset)",
                rec.body_channel().name()
            ),
            x_desc: "frequency [Hz]".into(),
            y_desc: format!("G [({})²/Hz]", rec.body_channel().unit()),
            log_y: true,
            series,
            spans: vec![],
        }])?,
    ));
    // Time windows: 0.5 s rms of the normalized body residual.
    let w = ((0.5 * rec.rate_hz).round() as usize).max(2);
    let body = rec.body();
    let scale = rms(&rec.channels[body].1[range.clone()]).max(1e-12);
    let mut series = Vec::new();
    for (i, (name, c)) in models.iter().enumerate().skip(1) {
        let r = c.residual(rec, body);
        let pts = range
            .clone()
            .step_by(w)
            .filter(|k| k + w <= range.end)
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
            title: if d.split.separate() {
                format!(
                    "{} residual rms over 0.5 s / rms(measured), fit recording",
                    rec.body_channel().name()
                )
            } else {
                format!(
                    "{} residual rms over 0.5 s / rms(measured); validation from {:.1} s",
                    rec.body_channel().name(),
                    d.split.validation_s[0]
                )
            },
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
    other: Option<&Recording>,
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
    ];
    if let Some(text) = other.and_then(|o| validation_signals_csv(o, d)) {
        files.push(("validation_signals.csv".to_string(), text.into_bytes()));
    }
    files.extend([(
        "report.md".to_string(),
        report_md(rec, d, elapsed_s).into_bytes(),
    )]);
    files.extend(
        figures(rec, d).map_err(|e| DiagnosisError::Output(format!("rendering figures: {e}")))?,
    );
    Ok(files)
}
