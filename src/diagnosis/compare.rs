//! Simulating a parameter set with the recorded road and comparing it with the recording:
//! biases, NRMSE per channel, residual spectra against the noise floor, measured and simulated
//! FRFs (road -> body_accel) with their statistical errors.
//!
//! The road is interpolated between samples (cubic Hermite, Catmull-Rom tangents) at the
//! integrator's stages ([`Model::advance_with`]), `road_velocity` is its derivative, the actuator
//! force is interpolated linearly; the model takes one communication step per sample interval with
//! `solver.step` substeps.

use crate::model::{Inputs, Model, ModelError, Params};
use crate::spectral::welch::Complex64;
use crate::spectral::{estimates, Welch, WelchSettings};

use super::recording::{Channel, Recording};
use super::split::Split;

/// The simulated quantities at every recording sample (up to the simulated end).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SimRun {
    pub body_accel: Vec<f64>,
    pub wheel_accel: Vec<f64>,
    pub susp_travel: Vec<f64>,
    pub body_pos: Vec<f64>,
    pub wheel_pos: Vec<f64>,
    /// Suspension compression rate `sdot = v1 - v2` [m/s] (friction's argument).
    pub compression_rate: Vec<f64>,
    /// Tire compression D (total) [m].
    pub tire_compression: Vec<f64>,
    /// Tire compression rate `Ddot = qdot - v1` [m/s].
    pub tire_rate: Vec<f64>,
    /// Total tire force [N].
    pub tire_force: Vec<f64>,
}

impl SimRun {
    pub fn channel(&self, c: Channel) -> &[f64] {
        match c {
            Channel::BodyAccel => &self.body_accel,
            Channel::WheelAccel => &self.wheel_accel,
            Channel::SuspTravel => &self.susp_travel,
            Channel::BodyPos => &self.body_pos,
            Channel::WheelPos => &self.wheel_pos,
        }
    }

    pub fn len(&self) -> usize {
        self.body_accel.len()
    }

    pub fn is_empty(&self) -> bool {
        self.body_accel.is_empty()
    }

    /// `susp_velocity` of the state regions: the rate of `susp_travel` (positive in rebound).
    pub fn susp_velocity(&self) -> Vec<f64> {
        self.compression_rate.iter().map(|v| -v).collect()
    }

    fn push(&mut self, m: &Model) {
        let o = m.outputs();
        let x = m.state();
        self.body_accel.push(o.body_accel);
        self.wheel_accel.push(o.wheel_accel);
        self.susp_travel.push(o.susp_travel);
        self.body_pos.push(o.body_pos);
        self.wheel_pos.push(o.wheel_pos);
        self.compression_rate.push(x[1] - x[3]);
        self.tire_compression.push(o.tire_compression);
        self.tire_rate.push(m.inputs().road_velocity - x[1]);
        self.tire_force.push(o.tire_force);
    }
}

/// Simulates `p` over the recording's samples `0..end` with the recorded road.
pub fn simulate(p: &Params, rec: &Recording, end: usize) -> Result<SimRun, ModelError> {
    let (t, fa) = (&rec.time, &rec.actuator_force);
    let end = end.min(rec.len()).max(2);
    let road = Road::new(&rec.road_height, rec.dt());
    let first = Inputs {
        road_height: rec.road_height[0],
        road_velocity: road.at(0, 0.0).1,
        actuator_force: fa[0],
    };
    let mut model = Model::initialize(p.clone(), t[0], first)?;
    let mut run = SimRun::default();
    run.push(&model);
    for k in 0..end - 1 {
        let (tk, h) = (t[k], t[k + 1] - t[k]);
        let (fk, df) = (fa[k], fa[k + 1] - fa[k]);
        let segment = road.segment(k);
        model.set_time(tk);
        model.advance_with(h, &|time| {
            let s = ((time - tk) / h).clamp(0.0, 1.0);
            let (q, v) = segment.at(s);
            Inputs {
                road_height: q,
                road_velocity: v,
                actuator_force: fk + s * df,
            }
        })?;
        run.push(&model);
    }
    Ok(run)
}

/// The recorded road between samples: cubic Hermite with Catmull-Rom tangents (central
/// differences; one-sided at the ends), `road_velocity` its derivative.
pub struct Road<'a> {
    q: &'a [f64],
    h: f64,
}

/// One interval of [`Road`]: values and tangents (per interval length) at both ends.
#[derive(Clone, Copy)]
pub struct RoadSegment {
    p1: f64,
    p2: f64,
    m1: f64,
    m2: f64,
    h: f64,
}

impl RoadSegment {
    /// Height and velocity at the fraction `s` of the interval.
    #[inline]
    pub fn at(&self, s: f64) -> (f64, f64) {
        let (s2, s3) = (s * s, s * s * s);
        let q = (2.0 * s3 - 3.0 * s2 + 1.0) * self.p1
            + (s3 - 2.0 * s2 + s) * self.m1
            + (-2.0 * s3 + 3.0 * s2) * self.p2
            + (s3 - s2) * self.m2;
        let dq = (6.0 * s2 - 6.0 * s) * self.p1
            + (3.0 * s2 - 4.0 * s + 1.0) * self.m1
            + (-6.0 * s2 + 6.0 * s) * self.p2
            + (3.0 * s2 - 2.0 * s) * self.m2;
        (q, dq / self.h)
    }
}

impl<'a> Road<'a> {
    pub fn new(q: &'a [f64], h: f64) -> Self {
        Self { q, h }
    }

    /// Tangent at sample k times the interval length.
    fn tangent(&self, k: usize) -> f64 {
        let n = self.q.len();
        if k == 0 {
            self.q[1] - self.q[0]
        } else if k + 1 >= n {
            self.q[n - 1] - self.q[n - 2]
        } else {
            0.5 * (self.q[k + 1] - self.q[k - 1])
        }
    }

    pub fn segment(&self, k: usize) -> RoadSegment {
        let k = k.min(self.q.len() - 2);
        RoadSegment {
            p1: self.q[k],
            p2: self.q[k + 1],
            m1: self.tangent(k),
            m2: self.tangent(k + 1),
            h: self.h,
        }
    }

    pub fn at(&self, k: usize, s: f64) -> (f64, f64) {
        self.segment(k).at(s)
    }
}

/// Bias per recording channel (acceleration channels only, else 0): mean of measured minus mean
/// of simulated over `range` (the fit segment), a nuisance parameter.
pub fn biases(rec: &Recording, sim: &SimRun, range: std::ops::Range<usize>) -> Vec<f64> {
    rec.channels
        .iter()
        .map(|(c, m)| {
            if c.is_acceleration() {
                let s = sim.channel(*c);
                mean(&m[range.clone()]) - mean(&s[range.clone()])
            } else {
                0.0
            }
        })
        .collect()
}

/// The residual `measured - simulated - bias` of channel `i` of the recording.
pub fn residual(rec: &Recording, sim: &SimRun, biases: &[f64], i: usize) -> Vec<f64> {
    let (c, m) = &rec.channels[i];
    let s = sim.channel(*c);
    m.iter().zip(s).map(|(m, s)| m - s - biases[i]).collect()
}

/// NRMSE per channel over `range`: rms(measured - simulated - bias) / rms(measured).
pub fn nrmse(
    rec: &Recording,
    sim: &SimRun,
    biases: &[f64],
    range: std::ops::Range<usize>,
) -> Vec<(Channel, f64)> {
    rec.channels
        .iter()
        .enumerate()
        .map(|(i, (c, m))| {
            let s = sim.channel(*c);
            let r = range.clone();
            let num: f64 = r
                .clone()
                .map(|k| (m[k] - s[k] - biases[i]).powi(2))
                .sum::<f64>();
            let den: f64 = r.map(|k| m[k] * m[k]).sum::<f64>();
            (*c, (num / den.max(f64::MIN_POSITIVE)).sqrt())
        })
        .collect()
}

/// A model's comparison with the recording: the full simulation, biases from the fit segment,
/// NRMSE on both segments.
#[derive(Debug, Clone)]
pub struct Comparison {
    pub params: Params,
    pub sim: SimRun,
    pub biases: Vec<f64>,
    pub fit_nrmse: Vec<(Channel, f64)>,
    pub validation_nrmse: Vec<(Channel, f64)>,
}

impl Comparison {
    pub fn new(p: &Params, rec: &Recording, split: &Split) -> Result<Self, ModelError> {
        let sim = simulate(p, rec, rec.len())?;
        let b = biases(rec, &sim, split.fit());
        Ok(Self {
            params: p.clone(),
            fit_nrmse: nrmse(rec, &sim, &b, split.fit()),
            validation_nrmse: nrmse(rec, &sim, &b, split.validation()),
            sim,
            biases: b,
        })
    }

    /// Sum of squared validation NRMSE over the channels.
    pub fn validation_cost(&self) -> f64 {
        self.validation_nrmse.iter().map(|(_, e)| e * e).sum()
    }

    pub fn body_validation_nrmse(&self) -> f64 {
        self.validation_nrmse[0].1
    }

    pub fn residual(&self, rec: &Recording, i: usize) -> Vec<f64> {
        residual(rec, &self.sim, &self.biases, i)
    }
}

pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
    }
}

/// Welch settings for `n` samples at `rate`: a power-of-two segment of about an eighth of the
/// record (at most 10 s, at least 64 samples), half overlap.
pub fn welch_settings(n: usize, rate: f64) -> WelchSettings {
    let target = (n / 8).min((10.0 * rate) as usize).max(64);
    let mut nperseg = 64;
    while nperseg * 2 <= target {
        nperseg *= 2;
    }
    WelchSettings {
        nperseg: nperseg.min(n.max(2)),
        overlap: 0.5,
    }
}

/// A transfer function road -> output estimated from a record: H1, coherence, the normalized
/// random error of H (of |H| relative, and of its phase in radians: the same number, Bendat and
/// Piersol), and the output's incoherent part Gyy (1 - gamma^2) (noise floor).
#[derive(Debug, Clone, PartialEq)]
pub struct Frf {
    pub frequency_hz: Vec<f64>,
    /// H1 = Gxy / Gxx (0 where Gxx = 0).
    pub h1: Vec<Complex64>,
    pub magnitude: Vec<f64>,
    pub coherence: Vec<f64>,
    /// Normalized random error of |H1| (Bendat and Piersol), a standard deviation over |H|.
    pub error: Vec<f64>,
    /// Output auto spectrum Gyy.
    pub gyy: Vec<f64>,
    /// The part of Gyy not coherent with the road.
    pub noise_floor: Vec<f64>,
    pub averages: usize,
}

/// The FRF road -> `y` (both over the same samples).
pub fn frf(road: &[f64], y: &[f64], rate: f64) -> Option<Frf> {
    let settings = welch_settings(road.len(), rate);
    let mut welch = Welch::new(settings, rate).ok()?;
    let s = welch.cross(road, y).ok()?;
    let gamma2 = estimates::coherence(&s);
    let errors = estimates::random_errors(&gamma2, s.averages);
    let magnitude = estimates::h1_magnitude(&s);
    let bins = s.gxx.len();
    let coherence: Vec<f64> = gamma2.iter().map(|g| g.unwrap_or(0.0).min(1.0)).collect();
    let h1 = (0..bins)
        .map(|k| {
            let h = s.gxy[k] / s.gxx[k];
            if h.is_finite() {
                h
            } else {
                Complex64::new(0.0, 0.0)
            }
        })
        .collect();
    Some(Frf {
        frequency_hz: s.frequency_hz.clone(),
        h1,
        magnitude: magnitude.iter().map(|m| m.unwrap_or(0.0)).collect(),
        error: errors
            .h
            .iter()
            .map(|e| e.unwrap_or(f64::INFINITY))
            .collect(),
        noise_floor: (0..bins).map(|k| s.gyy[k] * (1.0 - coherence[k])).collect(),
        gyy: s.gyy,
        coherence,
        averages: s.averages,
    })
}

/// Auto spectrum of `x` with the same settings as [`frf`].
pub fn psd(x: &[f64], rate: f64) -> Option<(Vec<f64>, Vec<f64>)> {
    let mut welch = Welch::new(welch_settings(x.len(), rate), rate).ok()?;
    let s = welch.auto(x).ok()?;
    Some((s.frequency_hz, s.gxx))
}
