//! Ride metrics of one simulated or recorded run, as a ride engineer reads them: comfort
//! (ISO 2631-1 Wk rms, VDV, crest factor), suspension stroke, dynamic tire load and the share of
//! time the wheel would leave the road, and the modes of the car that ran. One function that the
//! study, `qcar metrics` and the fleet sweeps share.

use serde_json::{json, Value};

use crate::comfort::{comfort, comfort_wording, Comfort};
use crate::model::linear::linearize;
use crate::model::{static_equilibrium, ModelError, Params};

/// The columns of a run that the metrics need (`qcar metrics` reads them, besides `time`).
pub const RUN_COLUMNS: [&str; 3] = ["body_accel", "susp_travel", "tire_force"];

/// The metrics of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct RideMetrics {
    pub comfort: Comfort,
    /// rms of the suspension travel about its mean \[m\].
    pub rms_susp_travel: f64,
    /// rms of the tire force about its mean: the dynamic tire load \[N\].
    pub rms_dynamic_tire_load: f64,
    /// Dynamic tire load over the static wheel load `(m1 + M2) g`.
    pub relative_dynamic_tire_load: f64,
    /// Share of samples with total tire force `<= 0`: the wheel would leave the road.
    pub lift_off_share: f64,
    /// Modal natural frequencies of the linearization \[Hz\], body first (empty if overdamped).
    pub mode_frequencies_hz: Vec<f64>,
    /// Their damping ratios.
    pub mode_damping_ratios: Vec<f64>,
    /// Their names ("body", "wheel hop"), from the mode shapes.
    pub mode_names: Vec<&'static str>,
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len().max(1) as f64
}

/// Standard deviation (rms about the mean).
pub fn standard_deviation(x: &[f64]) -> f64 {
    let m = mean(x);
    (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

/// Metrics of a run of `params` sampled at `rate` Hz.
pub fn ride_metrics(
    params: &Params,
    rate: f64,
    body_accel: &[f64],
    susp_travel: &[f64],
    tire_force: &[f64],
) -> Result<RideMetrics, ModelError> {
    static_equilibrium(params)?;
    let modes = linearize(params)?.modes();
    let static_load = (params.m1 + params.sprung_mass()) * params.gravity;
    let dynamic = standard_deviation(tire_force);
    let lifted = tire_force.iter().filter(|f| **f <= 0.0).count();
    Ok(RideMetrics {
        comfort: comfort(body_accel, rate),
        rms_susp_travel: standard_deviation(susp_travel),
        rms_dynamic_tire_load: dynamic,
        relative_dynamic_tire_load: dynamic / static_load,
        lift_off_share: lifted as f64 / tire_force.len().max(1) as f64,
        mode_frequencies_hz: modes.iter().map(|m| m.frequency_hz).collect(),
        mode_damping_ratios: modes.iter().map(|m| m.damping_ratio).collect(),
        mode_names: modes.iter().map(|m| m.name).collect(),
    })
}

impl RideMetrics {
    pub fn to_json(&self) -> Value {
        json!({
            "weighted_rms_body_accel": self.comfort.weighted_rms,
            "vdv": self.comfort.vdv,
            "crest_factor": self.comfort.crest_factor,
            "comfort": comfort_wording(self.comfort.weighted_rms),
            "rms_susp_travel": self.rms_susp_travel,
            "rms_dynamic_tire_load": self.rms_dynamic_tire_load,
            "relative_dynamic_tire_load": self.relative_dynamic_tire_load,
            "lift_off_share": self.lift_off_share,
            "mode_frequencies_hz": self.mode_frequencies_hz,
            "mode_damping_ratios": self.mode_damping_ratios,
            "mode_names": self.mode_names,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dynamic_load_and_lift_off_share_follow_their_definitions() {
        let p = Params::plausible();
        let w = (p.m1 + p.m2) * p.gravity;
        // A tire force swinging +-1.5 static loads about the static load leaves the road for
        // part of each cycle: the share is counted here directly.
        let n = 1000;
        let force: Vec<f64> = (0..n)
            .map(|k| w + 1.5 * w * (2.0 * std::f64::consts::PI * k as f64 / n as f64).sin())
            .collect();
        let zeros = vec![0.0; n];
        let m = ride_metrics(&p, 100.0, &zeros, &zeros, &force).unwrap();
        let expected_share = force.iter().filter(|f| **f <= 0.0).count() as f64 / n as f64;
        assert!((m.lift_off_share - expected_share).abs() < 1e-12 && expected_share > 0.2);
        assert!((m.relative_dynamic_tire_load - 1.5 / 2f64.sqrt()).abs() < 1e-9);
        assert!((m.mode_frequencies_hz[0] - 2.04).abs() < 0.01);
    }
}
