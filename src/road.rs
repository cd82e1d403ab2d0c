//! Road excitation: a random-phase multisine (polyharmonic) road from the ISO 8608 displacement
//! PSD of a road class, turned into a time signal at a given speed, plus optional discrete events.
//!
//! ISO 8608: `Gd(n) = Gd(n0) * (n / n0)^-w`, `n0 = 0.1 cycles/m`, waviness `w = 2`, with the
//! class's geometric-mean `Gd(n0)`. At speed `v` the temporal one-sided PSD is
//! `Gq(f) = Gd(f / v) / v` [m^2/Hz]. Lines at `f_k = k / duration` (so the road is periodic over
//! the record) in `[f_min, f_max]` and strictly below Nyquist, each with a phase uniform in
//! `[0, 2 pi)` drawn from a seeded ChaCha8 stream. Each line carries the exact ISO power of its
//! band (`A_k^2 / 2 = integral of Gq over [f_k - df/2, f_k + df/2]`, the outer bands stretched to
//! `f_min` and `f_max`), so the road's variance equals the analytic integral over the range
//! instead of a Riemann sum that misses up to a few per cent at the steep low-frequency end.

use std::f64::consts::PI;

use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// ISO 8608 reference spatial frequency n0 [cycles/m].
pub const N0: f64 = 0.1;
/// ISO 8608 waviness exponent used here.
pub const WAVINESS: f64 = 2.0;

/// ISO 8608 road classes A to H.
pub const CLASSES: [char; 8] = ['A', 'B', 'C', 'D', 'E', 'F', 'G', 'H'];

/// Geometric-mean `Gd(n0)` of an ISO 8608 class [m^3]: 16e-6 m^3 for A, times 4 per class.
pub fn class_gd0(class: char) -> Option<f64> {
    let index = CLASSES
        .iter()
        .position(|&c| c == class.to_ascii_uppercase())?;
    Some(16e-6 * 4f64.powi(index as i32))
}

/// A discrete road event: a raised-cosine bump (height > 0) or pothole (height < 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadEvent {
    /// Peak height \[m\]; negative for a pothole.
    pub height: f64,
    /// Length along the road \[m\].
    pub length: f64,
    /// Distance of the event's start from the record's start \[m\].
    pub position: f64,
}

/// Everything that defines a generated road.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadSpec {
    pub class: char,
    /// Vehicle speed [m/s].
    pub speed: f64,
    /// Record length \[s\]; also the line spacing's inverse.
    pub duration: f64,
    /// Sampling rate \[Hz\].
    pub rate: f64,
    pub seed: u64,
    /// Temporal frequency range of the lines \[Hz\].
    pub f_min: f64,
    pub f_max: f64,
    /// Fade-in time \[s\]: a half-cosine ramp from 0 so the record starts at rest.
    pub fade: f64,
    pub events: Vec<RoadEvent>,
}

impl Default for RoadSpec {
    fn default() -> Self {
        Self {
            class: 'A',
            speed: 30.0,
            duration: 10.24,
            rate: 100.0,
            seed: 1,
            f_min: 0.1,
            f_max: 50.0,
            fade: 1.0,
            events: Vec::new(),
        }
    }
}

impl RoadEvent {
    /// The events of `qcar road --bump` and `--pothole`: bumps as given (a raised cosine of
    /// `height`), then potholes, whose depth is given as a magnitude (`height` made negative).
    pub fn bumps_and_potholes(bumps: &[RoadEvent], potholes: &[RoadEvent]) -> Vec<RoadEvent> {
        bumps
            .iter()
            .copied()
            .chain(potholes.iter().map(|e| RoadEvent {
                height: -e.height.abs(),
                ..*e
            }))
            .collect()
    }
}

/// One spectral line of the multisine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    pub frequency: f64,
    pub amplitude: f64,
    pub phase: f64,
}

/// A sampled road: `road_height` \[m\] and `road_velocity` [m/s] at `time` \[s\].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Road {
    pub time: Vec<f64>,
    pub height: Vec<f64>,
    pub velocity: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("road: {0}")]
pub struct RoadError(pub String);

/// The ISO 8608 temporal PSD `Gq(f)` [m^2/Hz] of `class` at `speed`.
pub fn temporal_psd(gd0: f64, speed: f64, f: f64) -> f64 {
    let n = f / speed;
    gd0 * (n / N0).powf(-WAVINESS) / speed
}

/// Analytic variance [m^2] of the road over `[f_min, f_max]`: the integral of `Gq` (w = 2).
pub fn analytic_variance(gd0: f64, speed: f64, f_min: f64, f_max: f64) -> f64 {
    // Integral of Gd(n0) n0^2 n^-2 dn from n1 to n2 = Gd(n0) n0^2 (1/n1 - 1/n2).
    let (n1, n2) = (f_min / speed, f_max / speed);
    gd0 * N0 * N0 * (1.0 / n1 - 1.0 / n2)
}

/// Most samples of a road (`duration x rate`): 2^22 (35 minutes at 2 kHz), about 100 MB of
/// time, height and velocity and a second of CPU.
pub const MAX_ROAD_SAMPLES: usize = 1 << 22;

/// Most terms (samples times lines) of a road summed line by line, when `duration x rate` is not
/// a whole number of samples and the lines are not DFT bins: about a second of CPU.
const MAX_DIRECT_TERMS: f64 = 1e9;

impl RoadSpec {
    fn check(&self) -> Result<f64, RoadError> {
        let gd0 = class_gd0(self.class).ok_or_else(|| {
            RoadError(format!("unknown ISO 8608 class '{}' (A to H)", self.class))
        })?;
        let positive = [
            ("speed", self.speed),
            ("duration", self.duration),
            ("rate", self.rate),
            ("f_min", self.f_min),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(RoadError(format!("{name} = {v} must be finite and > 0")));
            }
        }
        let samples = self.duration * self.rate;
        if samples > MAX_ROAD_SAMPLES as f64 {
            return Err(RoadError(format!(
                "duration x rate = {samples:.4e} samples: at most {MAX_ROAD_SAMPLES} (2^22, e.g. 2000 s at 2 kHz)"
            )));
        }
        if !(self.f_max.is_finite() && self.f_max > self.f_min) {
            return Err(RoadError(format!(
                "f_max = {} must be above f_min = {}",
                self.f_max, self.f_min
            )));
        }
        if !(self.fade.is_finite() && self.fade >= 0.0 && self.fade < self.duration) {
            return Err(RoadError(format!(
                "fade = {} s must be in [0, duration)",
                self.fade
            )));
        }
        for e in &self.events {
            if !(e.height.is_finite()
                && e.length.is_finite()
                && e.length > 0.0
                && e.position.is_finite())
            {
                return Err(RoadError(format!(
                    "event {e:?} needs a finite height, a length > 0 and a position"
                )));
            }
        }
        Ok(gd0)
    }

    /// The multisine's lines, phases drawn from the seed.
    pub fn lines(&self) -> Result<Vec<Line>, RoadError> {
        let gd0 = self.check()?;
        let df = 1.0 / self.duration;
        let nyquist = 0.5 * self.rate;
        let first = (self.f_min / df - 1e-9).ceil().max(1.0) as u64;
        let frequencies: Vec<f64> = (first..)
            .map(|k| k as f64 * df)
            .take_while(|&f| f <= self.f_max * (1.0 + 1e-12) && f < nyquist)
            .collect();
        let Some(&last) = frequencies.last() else {
            return Err(RoadError(format!(
                "no spectral line between {} and {} Hz below Nyquist {nyquist} Hz with spacing {df} Hz",
                self.f_min, self.f_max
            )));
        };
        let top = self.f_max.min(last + 0.5 * df);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let lines = frequencies
            .iter()
            .enumerate()
            .map(|(i, &f)| {
                let lo = if i == 0 { self.f_min } else { f - 0.5 * df };
                let hi = if i + 1 == frequencies.len() {
                    top
                } else {
                    f + 0.5 * df
                };
                let power = analytic_variance(gd0, self.speed, lo, hi);
                // 53 random bits give a uniform phase in [0, 2 pi).
                let phase = 2.0 * PI * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64);
                Line {
                    frequency: f,
                    amplitude: (2.0 * power).sqrt(),
                    phase,
                }
            })
            .collect();
        Ok(lines)
    }

    /// Samples the road at `k / rate` for `k = 0 .. round(duration * rate)`. When the record
    /// holds a whole number of samples the lines fall on DFT bins and the multisine is summed by
    /// one inverse real FFT (a 1024 s record has 50 000 lines); otherwise line by line.
    pub fn generate(&self) -> Result<Road, RoadError> {
        let lines = self.lines()?;
        let exact = self.duration * self.rate;
        let n = exact.round() as usize;
        let time: Vec<f64> = (0..n).map(|k| k as f64 / self.rate).collect();
        let (sum, sum_rate) = if (exact - n as f64).abs() < 1e-9 * exact.max(1.0) {
            multisine_by_fft(&lines, n, self.duration)
        } else if n as f64 * lines.len() as f64 > MAX_DIRECT_TERMS {
            return Err(RoadError(format!(
                "duration x rate = {exact} is not a whole number of samples, and summing {} lines at {n} samples one by one takes more than {MAX_DIRECT_TERMS:e} terms: choose a duration of a whole number of samples",
                lines.len()
            )));
        } else {
            time.iter().map(|&t| multisine(&lines, t)).unzip()
        };
        let mut road = Road {
            time,
            height: Vec::with_capacity(n),
            velocity: Vec::with_capacity(n),
        };
        for k in 0..n {
            let (q, qd) = self.shape(road.time[k], sum[k], sum_rate[k]);
            road.height.push(q);
            road.velocity.push(qd);
        }
        // Inputs each finite but extreme together (a speed of 1e308 m/s, an event's height of
        // 1e300 m) can still overflow: no road with a value that is not a finite number.
        let not_finite =
            (0..n).find(|&k| !(road.height[k].is_finite() && road.velocity[k].is_finite()));
        if let Some(k) = not_finite {
            return Err(RoadError(format!(
                "the road's height or velocity at t = {} s is {} / {} m/s, not a finite number: speed = {} m/s, duration = {} s, rate = {} Hz and the events overflow together",
                road.time[k], road.height[k], road.velocity[k], self.speed, self.duration, self.rate
            )));
        }
        Ok(road)
    }

    /// Height and its time derivative at time `t`, exactly (fade and events included).
    pub fn evaluate(&self, lines: &[Line], t: f64) -> (f64, f64) {
        let (q, qd) = multisine(lines, t);
        self.shape(t, q, qd)
    }

    /// Applies the fade-in to the multisine value `q` (rate `qd`) at `t` and adds the events.
    fn shape(&self, t: f64, q: f64, qd: f64) -> (f64, f64) {
        let (ramp, ramp_rate) = fade_in(t, self.fade);
        let (mut height, mut velocity) = (ramp * q, ramp_rate * q + ramp * qd);
        let x = self.speed * t;
        for e in &self.events {
            let u = (x - e.position) / e.length;
            if (0.0..=1.0).contains(&u) {
                let w = 2.0 * PI * u;
                height += 0.5 * e.height * (1.0 - w.cos());
                velocity += 0.5 * e.height * w.sin() * 2.0 * PI * self.speed / e.length;
            }
        }
        (height, velocity)
    }
}

/// The multisine and its time derivative at `t`, line by line.
fn multisine(lines: &[Line], t: f64) -> (f64, f64) {
    let (mut q, mut qd) = (0.0, 0.0);
    for l in lines {
        let w = 2.0 * PI * l.frequency;
        let arg = w * t + l.phase;
        q += l.amplitude * arg.cos();
        qd -= l.amplitude * w * arg.sin();
    }
    (q, qd)
}

/// The multisine and its derivative at the `n` samples of a `duration` record whose lines sit on
/// the DFT bins `k = f * duration` (all below Nyquist): `A cos(wt + phi)` is bin `A e^{j phi} / 2`.
fn multisine_by_fft(lines: &[Line], n: usize, duration: f64) -> (Vec<f64>, Vec<f64>) {
    use realfft::num_complex::Complex;
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let inverse = planner.plan_fft_inverse(n);
    let mut height = inverse.make_input_vec();
    let mut rate = inverse.make_input_vec();
    for l in lines {
        let k = (l.frequency * duration).round() as usize;
        let bin = Complex::from_polar(0.5 * l.amplitude, l.phase);
        height[k] += bin;
        rate[k] += bin * Complex::new(0.0, 2.0 * PI * l.frequency);
    }
    let transform = |spectrum: &mut Vec<Complex<f64>>| {
        let mut out = inverse.make_output_vec();
        inverse
            .process(spectrum, &mut out)
            .expect("buffer lengths come from the plan");
        out
    };
    (transform(&mut height), transform(&mut rate))
}

/// Half-cosine ramp from 0 to 1 over `fade` seconds and its derivative.
fn fade_in(t: f64, fade: f64) -> (f64, f64) {
    if fade <= 0.0 || t >= fade {
        (1.0, 0.0)
    } else {
        let a = PI * t / fade;
        (0.5 * (1.0 - a.cos()), 0.5 * a.sin() * PI / fade)
    }
}

impl Road {
    /// CSV with `time`, `road_height`, `road_velocity` and metadata comment lines.
    pub fn to_csv(&self, spec: &RoadSpec) -> String {
        use crate::timeseries::format_number;
        let mut out = format!(
            "# generator: qcar road (ISO 8608 multisine)\n# class: {}\n# speed_mps: {}\n# seed: {}\n\
             # f_min_hz: {}\n# f_max_hz: {}\n# fade_s: {}\ntime,road_height,road_velocity\n",
            spec.class, spec.speed, spec.seed, spec.f_min, spec.f_max, spec.fade
        );
        for i in 0..self.time.len() {
            out.push_str(&format!(
                "{},{},{}\n",
                format_number(self.time[i]),
                format_number(self.height[i]),
                format_number(self.velocity[i])
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_road_past_its_sample_limit_or_that_overflows_is_refused() {
        let spec = |duration: f64, rate: f64, speed: f64| RoadSpec {
            duration,
            rate,
            speed,
            f_max: 10.0,
            ..RoadSpec::default()
        };
        let samples = MAX_ROAD_SAMPLES as f64;
        assert!(spec(samples / 1000.0, 1000.0, 20.0).check().is_ok());
        let past = spec(samples / 1000.0 + 0.01, 1000.0, 20.0)
            .check()
            .unwrap_err();
        assert!(past.0.contains("duration x rate"), "{}", past.0);
        // A line spacing that is no DFT bin and too many terms to sum one by one.
        let direct = spec(2000.0005, 1000.0, 20.0).generate().unwrap_err();
        assert!(direct.0.contains("whole number of samples"), "{}", direct.0);
        // Each input finite, the road's power not: refused, not NaN.
        let overflow = spec(4.0, 100.0, 1e308).generate().unwrap_err();
        assert!(overflow.0.contains("not a finite number"), "{}", overflow.0);
    }

    #[test]
    fn potholes_go_down_whatever_the_sign_of_their_depth() {
        let e = |height| RoadEvent {
            height,
            length: 0.5,
            position: 10.0,
        };
        let events = RoadEvent::bumps_and_potholes(&[e(0.02)], &[e(0.01), e(-0.03)]);
        let heights: Vec<f64> = events.iter().map(|e| e.height).collect();
        assert_eq!(heights, [0.02, -0.01, -0.03]);
    }

    #[test]
    fn class_values_follow_iso_8608() {
        assert_eq!(class_gd0('A'), Some(16e-6));
        assert!((class_gd0('c').unwrap() - 256e-6).abs() < 1e-18);
        assert!((class_gd0('H').unwrap() - 262144e-6).abs() < 1e-15);
        assert_eq!(class_gd0('I'), None);
    }

    #[test]
    fn rms_per_class_matches_the_analytic_integral() {
        for class in CLASSES {
            // No fade: the periodic multisine's mean square over the record is sum(A^2)/2.
            let spec = RoadSpec {
                class,
                duration: 20.48,
                rate: 125.0,
                fade: 0.0,
                ..RoadSpec::default()
            };
            let road = spec.generate().unwrap();
            let ms = road.height.iter().map(|q| q * q).sum::<f64>() / road.height.len() as f64;
            let expected = analytic_variance(
                class_gd0(class).unwrap(),
                spec.speed,
                spec.f_min,
                spec.f_max,
            );
            let rel = (ms.sqrt() / expected.sqrt() - 1.0).abs();
            assert!(
                rel < 1e-6,
                "class {class}: rms {} vs analytic {} ({rel})",
                ms.sqrt(),
                expected.sqrt()
            );
        }
    }

    #[test]
    fn seeded_roads_are_reproducible_and_distinct() {
        let a = RoadSpec::default().generate().unwrap();
        assert_eq!(a, RoadSpec::default().generate().unwrap());
        let b = RoadSpec {
            seed: 2,
            ..RoadSpec::default()
        }
        .generate()
        .unwrap();
        assert_ne!(a.height, b.height);
        assert_eq!(a.time.len(), 1024);
        assert_eq!(a.height[0], 0.0, "faded in from 0");
    }

    #[test]
    fn velocity_is_the_derivative_of_height() {
        let spec = RoadSpec {
            events: vec![RoadEvent {
                height: 0.02,
                length: 0.5,
                position: 60.0,
            }],
            ..RoadSpec::default()
        };
        let lines = spec.lines().unwrap();
        for t in [0.3, 0.7, 2.005, 2.01, 5.5] {
            let h = 1e-6;
            let numeric =
                (spec.evaluate(&lines, t + h).0 - spec.evaluate(&lines, t - h).0) / (2.0 * h);
            let analytic = spec.evaluate(&lines, t).1;
            assert!(
                (numeric - analytic).abs() < 1e-6 * analytic.abs().max(1e-3),
                "{t}: {numeric} {analytic}"
            );
        }
        // The bump at 60 m, 30 m/s: t = 2.0 to 2.0167 s, peak 20 mm above the multisine.
        let with = spec.evaluate(&lines, 2.0 + 0.25 / 30.0).0;
        let without = RoadSpec {
            events: vec![],
            ..spec.clone()
        }
        .evaluate(&lines, 2.0 + 0.25 / 30.0)
        .0;
        assert!((with - without - 0.02).abs() < 1e-12);
    }

    #[test]
    fn fft_synthesis_equals_the_line_by_line_sum() {
        let spec = RoadSpec {
            class: 'C',
            duration: 20.48,
            rate: 100.0,
            ..RoadSpec::default()
        };
        let road = spec.generate().unwrap();
        let lines = spec.lines().unwrap();
        let scale = road.height.iter().fold(0.0f64, |m, q| m.max(q.abs()));
        let rate_scale = road.velocity.iter().fold(0.0f64, |m, q| m.max(q.abs()));
        for k in (0..road.time.len()).step_by(97) {
            let (q, qd) = spec.evaluate(&lines, road.time[k]);
            assert!((q - road.height[k]).abs() < 1e-12 * scale, "{k}");
            assert!((qd - road.velocity[k]).abs() < 1e-12 * rate_scale, "{k}");
        }
    }

    #[test]
    fn bad_specs_are_refused() {
        assert!(RoadSpec {
            class: 'Z',
            ..RoadSpec::default()
        }
        .generate()
        .is_err());
        assert!(RoadSpec {
            speed: 0.0,
            ..RoadSpec::default()
        }
        .generate()
        .is_err());
        assert!(RoadSpec {
            f_min: 60.0,
            f_max: 70.0,
            ..RoadSpec::default()
        }
        .generate()
        .is_err());
    }
}
