//! Least squares fits of a few model parameters to the recording's fit segment, and the first of
//! them: re-estimating the baseline's own wear factors k1, k2, k3 (a worn damper is not missing
//! physics).
//!
//! The fit is a small Levenberg-Marquardt (Marquardt's diagonal scaling) over scaled variables
//! with bounds (each trial point is clamped into them) and forward-difference Jacobians, whose
//! columns are simulated in parallel threads. The residuals are every measured channel over the
//! fit segment (after the warm-up), acceleration biases profiled out, each channel normalized by
//! its measured rms and by the square root of its length, so the cost is the sum of the channels'
//! squared NRMSE.

use nalgebra::{DMatrix, DVector};

use crate::model::Params;
use crate::variables::set_parameter;

use super::compare::{biases, rms, simulate};
use super::recording::Recording;
use super::split::Split;

/// One free parameter of a fit: its FMI name, start value, bounds and typical magnitude.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    pub name: &'static str,
    pub initial: f64,
    pub lower: f64,
    pub upper: f64,
    /// Typical magnitude: the unit of the scaled variable and of the difference step.
    pub scale: f64,
}

/// The three wear factors, started at the baseline's values.
pub fn wear_specs(base: &Params) -> Vec<ParamSpec> {
    [
        ("degradation.k1", base.k1),
        ("degradation.k2", base.k2),
        ("degradation.k3", base.k3),
    ]
    .into_iter()
    .map(|(name, v)| ParamSpec {
        name,
        initial: v.clamp(0.1, 2.0),
        lower: 0.1,
        upper: 2.0,
        scale: 0.1,
    })
    .collect()
}

/// `base` with `fixed` and the free parameters `specs` = `x` applied.
pub fn apply(
    base: &Params,
    fixed: &[(&'static str, f64)],
    specs: &[ParamSpec],
    x: &[f64],
) -> Option<Params> {
    let mut p = base.clone();
    for (name, v) in fixed {
        set_parameter(&mut p, name, *v).ok()?;
    }
    for (s, v) in specs.iter().zip(x) {
        set_parameter(&mut p, s.name, *v).ok()?;
    }
    p.validate().ok()?;
    Some(p)
}

/// The fit objective on the recording's fit segment.
pub struct Objective<'a> {
    pub rec: &'a Recording,
    pub split: &'a Split,
    pub base: Params,
    pub fixed: Vec<(&'static str, f64)>,
    pub specs: Vec<ParamSpec>,
    scales: Vec<f64>,
}

impl<'a> Objective<'a> {
    pub fn new(
        rec: &'a Recording,
        split: &'a Split,
        base: Params,
        fixed: Vec<(&'static str, f64)>,
        specs: Vec<ParamSpec>,
    ) -> Self {
        let scales = rec
            .channels
            .iter()
            .map(|(_, m)| rms(&m[split.fit()]).max(1e-12))
            .collect();
        Self {
            rec,
            split,
            base,
            fixed,
            specs,
            scales,
        }
    }

    pub fn params(&self, x: &[f64]) -> Option<Params> {
        apply(&self.base, &self.fixed, &self.specs, x)
    }

    /// Normalized residuals at `x`; `None` where the model cannot be simulated.
    pub fn residuals(&self, x: &[f64]) -> Option<Vec<f64>> {
        let p = self.params(x)?;
        let sim = simulate(&p, self.rec, self.split.fit_end).ok()?;
        let range = self.split.fit();
        let b = biases(self.rec, &sim, range.clone());
        let norm = (range.len() as f64).sqrt();
        let mut out = Vec::with_capacity(range.len() * self.rec.channels.len());
        for (i, (c, m)) in self.rec.channels.iter().enumerate() {
            let s = sim.channel(*c);
            let w = 1.0 / (self.scales[i] * norm);
            out.extend(range.clone().map(|k| (m[k] - s[k] - b[i]) * w));
        }
        Some(out)
    }
}

/// The result of a least squares fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitResult {
    pub x: Vec<f64>,
    /// Sum of squared normalized residuals (sum over channels of the fit-segment NRMSE^2).
    pub cost: f64,
    pub iterations: usize,
    pub evaluations: usize,
    /// Approximate standard errors of `x` from (J^T J)^-1 scaled by cost / dof (white noise
    /// assumption, optimistic for correlated residuals).
    pub std_error: Vec<f64>,
}

fn cost_of(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Runs closures in at most `available_parallelism` threads, results in order.
pub fn par_map<T: Send, F: Fn(usize) -> T + Sync>(n: usize, f: F) -> Vec<T> {
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .clamp(1, 8)
        .min(n.max(1));
    if threads <= 1 {
        return (0..n).map(&f).collect();
    }
    let mut out: Vec<Option<T>> = (0..n).map(|_| None).collect();
    std::thread::scope(|scope| {
        let chunks: Vec<_> = out.chunks_mut(n.div_ceil(threads)).enumerate().collect();
        let size = n.div_ceil(threads);
        for (ci, chunk) in chunks {
            let f = &f;
            scope.spawn(move || {
                for (j, slot) in chunk.iter_mut().enumerate() {
                    *slot = Some(f(ci * size + j));
                }
            });
        }
    });
    out.into_iter()
        .map(|v| v.expect("every slot filled"))
        .collect()
}

/// Levenberg-Marquardt on `objective` from its specs' initial values.
pub fn fit(objective: &Objective, max_iterations: usize) -> Option<FitResult> {
    let specs = &objective.specs;
    let m = specs.len();
    let clamp = |x: &mut [f64]| {
        for (v, s) in x.iter_mut().zip(specs) {
            *v = v.clamp(s.lower, s.upper);
        }
    };
    let mut x: Vec<f64> = specs.iter().map(|s| s.initial).collect();
    clamp(&mut x);
    let mut r = objective.residuals(&x)?;
    let mut cost = cost_of(&r);
    let mut evaluations = 1;
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut jtj_last = DMatrix::<f64>::zeros(m, m);
    let n = r.len();
    for _ in 0..max_iterations {
        iterations += 1;
        // Forward-difference Jacobian in scaled variables (column j: d r / d (x_j / scale_j)).
        let columns = par_map(m, |j| {
            let s = &specs[j];
            let mut step = 1e-4 * s.scale.max(x[j].abs() * 0.01);
            if x[j] + step > s.upper {
                step = -step;
            }
            let mut xp = x.clone();
            xp[j] += step;
            objective.residuals(&xp).map(|rp| {
                rp.iter()
                    .zip(&r)
                    .map(|(a, b)| (a - b) / step * s.scale)
                    .collect::<Vec<f64>>()
            })
        });
        evaluations += m;
        let mut jac = DMatrix::<f64>::zeros(n, m);
        for (j, col) in columns.into_iter().enumerate() {
            let col = col?;
            jac.set_column(j, &DVector::from_vec(col));
        }
        let jtj = jac.transpose() * &jac;
        let rv = DVector::from_column_slice(&r);
        let g = jac.transpose() * &rv;
        jtj_last = jtj.clone();
        let mut improved = false;
        for _ in 0..8 {
            let mut a = jtj.clone();
            for i in 0..m {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
            }
            let Some(delta) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let mut xn: Vec<f64> = (0..m).map(|i| x[i] + delta[i] * specs[i].scale).collect();
            clamp(&mut xn);
            let moved = (0..m).any(|i| (xn[i] - x[i]).abs() > 1e-9 * specs[i].scale);
            if !moved {
                break;
            }
            evaluations += 1;
            if let Some(rn) = objective.residuals(&xn) {
                let cn = cost_of(&rn);
                if cn < cost {
                    let relative = (cost - cn) / cost.max(1e-300);
                    let step: f64 = (0..m)
                        .map(|i| ((xn[i] - x[i]) / specs[i].scale).abs())
                        .fold(0.0, f64::max);
                    x = xn;
                    r = rn;
                    cost = cn;
                    lambda = (lambda / 3.0).max(1e-7);
                    improved = relative > 1e-7 && step > 1e-6;
                    break;
                }
            }
            lambda *= 4.0;
        }
        if !improved {
            break;
        }
    }
    let dof = (n.saturating_sub(m)).max(1) as f64;
    let std_error = jtj_last
        .clone()
        .try_inverse()
        .map(|inv| {
            (0..m)
                .map(|i| (inv[(i, i)].max(0.0) * cost / dof).sqrt() * specs[i].scale)
                .collect()
        })
        .unwrap_or_else(|| vec![f64::NAN; m]);
    Some(FitResult {
        x,
        cost,
        iterations,
        evaluations,
        std_error,
    })
}

/// Re-estimates k1, k2, k3 of `base` on the fit segment; returns the refitted parameters.
pub fn estimate_wear(rec: &Recording, split: &Split, base: &Params) -> Option<(Params, FitResult)> {
    let objective = Objective::new(rec, split, base.clone(), vec![], wear_specs(base));
    let result = fit(&objective, 20)?;
    Some((objective.params(&result.x)?, result))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::diagnosis::recording::Channel;

    /// splitmix64 normal noise for the synthetic recordings.
    pub struct Rng(u64);
    impl Rng {
        pub fn new(seed: u64) -> Self {
            Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03)
        }
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            (((z ^ (z >> 31)) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        pub fn normal(&mut self) -> f64 {
            let (u, v) = (self.next(), self.next());
            (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
        }
    }

    /// A random-phase multisine road (0.3 to 20 Hz, displacement amplitude ~ 1/f), faded in over
    /// 1 s, and its derivative, on the grid `k / rate`.
    pub fn road(duration: f64, rate: f64, rms_m: f64, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        use std::f64::consts::PI;
        let n = (duration * rate).round() as usize + 1;
        let mut rng = Rng::new(seed);
        let lines: Vec<(f64, f64, f64)> = (3..=200)
            .map(|k| k as f64 * 0.1)
            .map(|f| (f, 1.0 / f, 2.0 * PI * rng.next()))
            .collect();
        let t: Vec<f64> = (0..n).map(|k| k as f64 / rate).collect();
        let mut q = vec![0.0; n];
        let mut v = vec![0.0; n];
        for k in 0..n {
            for (f, a, ph) in &lines {
                let w = 2.0 * PI * f;
                q[k] += a * (w * t[k] + ph).sin();
                v[k] += a * w * (w * t[k] + ph).cos();
            }
        }
        let r = rms(&q);
        for k in 0..n {
            let (fade, dfade) = if t[k] < 1.0 {
                (0.5 - 0.5 * (PI * t[k]).cos(), 0.5 * PI * (PI * t[k]).sin())
            } else {
                (1.0, 0.0)
            };
            let s = rms_m / r;
            v[k] = s * (v[k] * fade + q[k] * dfade);
            q[k] *= s * fade;
        }
        (t, q, v)
    }

    /// A recording of `truth` simulated by the core with the road known at every integrator stage
    /// (1 ms substeps), sampled at `rate`, with white noise of `noise` times each channel's rms and
    /// a bias on the accelerations. Channels: body_accel, wheel_accel, susp_travel.
    pub fn synthetic(truth: &Params, duration: f64, rate: f64, noise: f64, seed: u64) -> Recording {
        use crate::model::{Inputs, Model};
        let stage_rate = 2000.0;
        let (_, q, v) = road(duration, stage_rate, 0.008, seed);
        let at = |t: f64| {
            let k = ((t * stage_rate).round() as usize).min(q.len() - 1);
            Inputs {
                road_height: q[k],
                road_velocity: v[k],
                actuator_force: 0.0,
            }
        };
        let p = Params {
            solver_step: 0.001,
            ..truth.clone()
        };
        let n = (duration * rate).round() as usize + 1;
        let mut model = Model::initialize(p, 0.0, at(0.0)).unwrap();
        let mut rows = vec![model.outputs()];
        let mut time = vec![0.0];
        for k in 1..n {
            let t = k as f64 / rate;
            model.set_time((k - 1) as f64 / rate);
            model.advance_with(t - (k - 1) as f64 / rate, &at).unwrap();
            rows.push(model.outputs());
            time.push(t);
        }
        let mut rng = Rng::new(seed ^ 77);
        let mut channel = |values: Vec<f64>, bias: f64| {
            let r = rms(&values);
            values
                .iter()
                .map(|v| v + bias + noise * r * rng.normal())
                .collect::<Vec<f64>>()
        };
        let pick = |f: &dyn Fn(&crate::model::Outputs) -> f64| -> Vec<f64> {
            rows.iter().map(f).collect()
        };
        let body = channel(pick(&|o| o.body_accel), 0.05);
        let wheel = channel(pick(&|o| o.wheel_accel), -0.1);
        let travel = channel(pick(&|o| o.susp_travel), 0.0);
        let road_height = time.iter().map(|&t| at(t).road_height).collect();
        Recording {
            file: "synthetic.csv".into(),
            metadata: vec![],
            actuator_force: vec![0.0; time.len()],
            time,
            road_height,
            channels: vec![
                (Channel::BodyAccel, body),
                (Channel::WheelAccel, wheel),
                (Channel::SuspTravel, travel),
            ],
            rate_hz: rate,
        }
    }

    #[test]
    fn wear_re_estimation_recovers_a_worn_damper() {
        let truth = Params {
            k2: 0.83,
            ..Params::plausible()
        };
        let rec = synthetic(&truth, 30.0, 100.0, 0.05, 3);
        let split = Split::new(&rec, 0.3).unwrap();
        let (p, fit) = estimate_wear(&rec, &split, &Params::plausible()).unwrap();
        assert!((p.k2 - 0.83).abs() < 0.02 * 0.83, "k2 = {} ({fit:?})", p.k2);
        assert!((p.k1 - 1.0).abs() < 0.02, "k1 = {}", p.k1);
    }
}
