//! Synthetic recordings for the diagnosis's unit tests: the core simulates a known car on a
//! smooth road (known at every integrator stage) on a fine grid; each channel is then sampled
//! through its sensor (gain, delay, offset, white noise).

use crate::model::{Inputs, Model, Outputs, Params};

use super::recording::{Channel, Recording};
use super::stats::rms;

/// splitmix64 normal noise for the synthetic recordings.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03)
    }

    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (((z ^ (z >> 31)) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    pub fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// A random-phase multisine (0.3 to 20 Hz lines every 0.1 Hz, or to a higher top, amplitude
/// ~ 1/f), faded in over 1 s, with `rms` and its derivative, as functions of time.
pub struct Multisine {
    lines: Vec<(f64, f64, f64)>,
}

impl Multisine {
    pub fn new(rms_value: f64, seed: u64) -> Self {
        Self::between_lines(rms_value, seed, 0.0, 20.0)
    }

    /// Its lines shifted by `offset_hz` (half the spacing: a second input, as an actuator's
    /// command, that no spectral estimate takes for coherent with the first), up to `top_hz`.
    pub fn between_lines(rms_value: f64, seed: u64, offset_hz: f64, top_hz: f64) -> Self {
        use std::f64::consts::PI;
        let mut rng = Rng::new(seed);
        let top = (10.0 * top_hz).round() as usize;
        let mut lines: Vec<(f64, f64, f64)> = (3..=top)
            .map(|k| k as f64 * 0.1 + offset_hz)
            .map(|f| (f, 1.0 / f, 2.0 * PI * rng.uniform()))
            .collect();
        // Each line's mean square is a^2 / 2.
        let total: f64 = lines.iter().map(|l| 0.5 * l.1 * l.1).sum();
        let scale = rms_value / total.sqrt();
        for l in &mut lines {
            l.1 *= scale;
        }
        Self { lines }
    }

    pub fn at(&self, t: f64) -> (f64, f64) {
        use std::f64::consts::PI;
        let (mut q, mut v) = (0.0, 0.0);
        for (f, a, ph) in &self.lines {
            let w = 2.0 * PI * f;
            q += a * (w * t + ph).sin();
            v += a * w * (w * t + ph).cos();
        }
        let (fade, dfade) = if t < 1.0 {
            (0.5 - 0.5 * (PI * t).cos(), 0.5 * PI * (PI * t).sin())
        } else {
            (1.0, 0.0)
        };
        (q * fade, v * fade + q * dfade)
    }
}

/// What a synthetic recording holds and how it is measured.
#[derive(Debug, Clone)]
pub struct Setup {
    pub truth: Params,
    pub duration: f64,
    pub rate: f64,
    /// White noise as a fraction of each channel's rms.
    pub noise: f64,
    pub seed: u64,
    /// Recorded channels with their sensor gain, delay [s] and offset.
    pub channels: Vec<(Channel, f64, f64, f64)>,
    /// rms of the actuator command (a second multisine), 0 for none.
    pub actuator_rms: f64,
    pub road_rms: f64,
    /// The road multisine's highest line [Hz].
    pub road_top_hz: f64,
    /// Humps on the road: (start [s], duration [s], height [m]) of `h sin^2(pi (t - start) /
    /// duration)`.
    pub humps: Vec<(f64, f64, f64)>,
}

impl Setup {
    /// A car on a rough road: body_accel, wheel_accel, susp_travel with accelerometer biases and
    /// perfect gains and delays.
    pub fn car(truth: Params, duration: f64, rate: f64, noise: f64, seed: u64) -> Self {
        Self {
            truth,
            duration,
            rate,
            noise,
            seed,
            channels: vec![
                (Channel::BodyAccel, 1.0, 0.0, 0.05),
                (Channel::WheelAccel, 1.0, 0.0, -0.1),
                (Channel::SuspTravel, 1.0, 0.0, 0.0),
            ],
            actuator_rms: 0.0,
            road_rms: 0.008,
            road_top_hz: 20.0,
            humps: vec![],
        }
    }

    /// The road's height and velocity at `t`: the multisine and the humps.
    fn road_at(&self, road: &Multisine, t: f64) -> (f64, f64) {
        use std::f64::consts::PI;
        let (mut q, mut v) = road.at(t);
        for &(start, duration, height) in &self.humps {
            let x = (t - start) / duration;
            if (0.0..=1.0).contains(&x) {
                q += height * (PI * x).sin().powi(2);
                v += height * PI / duration * (2.0 * PI * x).sin();
            }
        }
        (q, v)
    }

    /// Simulates and measures.
    pub fn record(&self) -> Recording {
        let road = Multisine::between_lines(self.road_rms, self.seed, 0.0, self.road_top_hz);
        let command = Multisine::between_lines(self.actuator_rms, self.seed ^ 0x5eed, 0.05, 20.0);
        let input = |t: f64| {
            let (q, v) = self.road_at(&road, t);
            Inputs {
                road_height: q,
                road_velocity: v,
                actuator_force: if self.actuator_rms > 0.0 {
                    command.at(t).0
                } else {
                    0.0
                },
            }
        };
        let fine = 2000.0;
        let p = Params {
            solver_step: 0.5 / fine,
            ..self.truth.clone()
        };
        let n_fine = (self.duration * fine).round() as usize + 1;
        let mut model = Model::initialize(p, 0.0, input(0.0)).unwrap();
        let mut rows: Vec<Outputs> = vec![model.outputs()];
        for k in 1..n_fine {
            model.set_time((k - 1) as f64 / fine);
            model.advance_with(1.0 / fine, &input).unwrap();
            rows.push(model.outputs());
        }
        let n = (self.duration * self.rate).round() as usize + 1;
        let time: Vec<f64> = (0..n).map(|k| k as f64 / self.rate).collect();
        // Linear interpolation of the fine grid at t (0.5 ms spacing: 5e-4 relative at 20 Hz).
        let sample = |f: &dyn Fn(&Outputs) -> f64, t: f64| {
            let x = (t * fine).clamp(0.0, (n_fine - 1) as f64);
            let i = (x.floor() as usize).min(n_fine - 2);
            let s = x - i as f64;
            (1.0 - s) * f(&rows[i]) + s * f(&rows[i + 1])
        };
        let mut rng = Rng::new(self.seed ^ 77);
        let channels: Vec<(Channel, Vec<f64>)> = self
            .channels
            .iter()
            .map(|&(c, gain, delay, offset)| {
                let pick: Box<dyn Fn(&Outputs) -> f64> = match c {
                    Channel::BodyAccel => Box::new(|o: &Outputs| o.body_accel),
                    Channel::WheelAccel => Box::new(|o: &Outputs| o.wheel_accel),
                    Channel::SuspTravel => Box::new(|o: &Outputs| o.susp_travel),
                    Channel::BodyPos => Box::new(|o: &Outputs| o.body_pos),
                    Channel::WheelPos => Box::new(|o: &Outputs| o.wheel_pos),
                };
                let clean: Vec<f64> = time.iter().map(|&t| sample(&*pick, t - delay)).collect();
                let r = rms(&clean);
                let values = clean
                    .iter()
                    .map(|v| gain * v + offset + self.noise * r * rng.normal())
                    .collect();
                (c, values)
            })
            .collect();
        let actuator_force: Vec<f64> = time.iter().map(|&t| input(t).actuator_force).collect();
        Recording {
            bands: vec![None; channels.len()],
            filter_restart: None,
            file: "synthetic.csv".into(),
            metadata: vec![],
            road_height: time.iter().map(|&t| input(t).road_height).collect(),
            has_actuator: self.actuator_rms > 0.0,
            actuator_force,
            channels,
            time,
            rate_hz: self.rate,
        }
    }
}

/// A car recording with accelerometer biases and noise (the tests' usual recording).
pub fn synthetic(truth: &Params, duration: f64, rate: f64, noise: f64, seed: u64) -> Recording {
    Setup::car(truth.clone(), duration, rate, noise, seed).record()
}
