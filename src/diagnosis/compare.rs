//! Simulating a parameter set with the recorded road and comparing it with the recording through
//! the sensors (gain, delay, offset per channel): NRMSE per channel, acceleration residuals for
//! the restoring-force analysis, spectra and FRFs (road -> body channel) with their statistical
//! errors.
//!
//! The road is interpolated between samples (cubic Hermite, Catmull-Rom tangents) at the
//! integrator's stages ([`Model::advance_with`]), `road_velocity` is its derivative, the actuator
//! force is interpolated linearly; the model takes one communication step per sample interval with
//! `solver.step` substeps.

use crate::model::forces::{
    evaluate_prepared, kinematic_outputs, output_values, AnyEffects, BaseModel, Effects, Prepared,
    KINEMATIC_OUTPUTS, N_STATES,
};
use crate::model::integrator::{advance_continuous, substep_count, Interval, Node};
use crate::model::{Equilibrium, Inputs, Model, ModelError, Outputs, Params, State};

use super::recording::{AccelSource, Channel, Recording};
use super::signal::derived_acceleration;
use super::split::{Part, Split};

/// The simulated quantities at every recording sample (up to the simulated end), and the
/// states with their rates there, so a channel can be read between samples (a sensor's delay).
#[derive(Debug, Clone, PartialEq)]
pub struct SimRun {
    pub params: Params,
    pub equilibrium: Equilibrium,
    /// The state at every RK4 substep node (`substeps` per sample interval, node `j * substeps`
    /// at sample `j`) and its time derivative there: cubic Hermite between nodes.
    pub states: Vec<State>,
    pub rates: Vec<State>,
    pub substeps: usize,
    pub body_accel: Vec<f64>,
    pub wheel_accel: Vec<f64>,
    pub susp_travel: Vec<f64>,
    pub body_pos: Vec<f64>,
    pub wheel_pos: Vec<f64>,
    /// Suspension compression rate `sdot = v1 - v2` [m/s] (friction's argument).
    pub compression_rate: Vec<f64>,
    /// Tire compression D (total) \[m\].
    pub tire_compression: Vec<f64>,
    /// Tire compression rate `Ddot = qdot - v1` [m/s].
    pub tire_rate: Vec<f64>,
    /// Total tire force \[N\].
    pub tire_force: Vec<f64>,
    /// The damper's force \[N\] (through the top mount when there is one).
    pub damper_force: Vec<f64>,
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

    fn new(m: &Model) -> Self {
        Self {
            params: m.params().clone(),
            equilibrium: *m.equilibrium(),
            states: vec![],
            rates: vec![],
            substeps: 1,
            body_accel: vec![],
            wheel_accel: vec![],
            susp_travel: vec![],
            body_pos: vec![],
            wheel_pos: vec![],
            compression_rate: vec![],
            tire_compression: vec![],
            tire_rate: vec![],
            tire_force: vec![],
            damper_force: vec![],
        }
    }

    /// The outputs at a sample, from its substep node.
    fn push(&mut self, node: &Node) {
        let o = Outputs::from_evaluation(&node.state, &node.evaluation);
        let x = &node.state;
        self.body_accel.push(o.body_accel);
        self.wheel_accel.push(o.wheel_accel);
        self.susp_travel.push(o.susp_travel);
        self.body_pos.push(o.body_pos);
        self.wheel_pos.push(o.wheel_pos);
        self.compression_rate.push(x[1] - x[3]);
        self.tire_compression.push(o.tire_compression);
        self.tire_rate.push(node.inputs.road_velocity - x[1]);
        self.tire_force.push(o.tire_force);
        self.damper_force.push(o.damper_force);
    }

    fn reserve(&mut self, samples: usize) {
        let nodes = (samples - 1) * self.substeps + 1;
        self.states.reserve(nodes);
        self.rates.reserve(nodes);
        for v in [
            &mut self.body_accel,
            &mut self.wheel_accel,
            &mut self.susp_travel,
            &mut self.body_pos,
            &mut self.wheel_pos,
            &mut self.compression_rate,
            &mut self.tire_compression,
            &mut self.tire_rate,
            &mut self.tire_force,
            &mut self.damper_force,
        ] {
            v.reserve(samples);
        }
    }
}

/// Simulates `p` over the recording's samples `0..end` with the recorded road.
pub fn simulate(p: &Params, rec: &Recording, end: usize) -> Result<SimRun, ModelError> {
    let end = end.min(rec.len()).max(2);
    let road = Road::new(&rec.road_height, rec.dt());
    let fa = &rec.actuator_force;
    let first = Inputs {
        road_height: rec.road_height[0],
        road_velocity: road.at(0, 0.0).1,
        actuator_force: fa[0],
    };
    let model = Model::initialize(p.clone(), rec.time[0], first)?;
    let mut run = SimRun::new(&model);
    // solver.step, or shorter where the stiffness needs it (model::stiffness).
    run.substeps = substep_count(rec.dt(), model.prepared().substep());
    run.reserve(end);
    // Which equations run is decided once per simulation.
    let prepared = model.prepared();
    if prepared.is_base_model() {
        simulate_as::<BaseModel>(prepared, model.state(), first, rec, &road, end, &mut run)?;
    } else {
        simulate_as::<AnyEffects>(prepared, model.state(), first, rec, &road, end, &mut run)?;
    }
    Ok(run)
}

/// The loop of [`simulate`] with the optional effects `E` may include: one communication step
/// per sample interval, the road interpolated at the stages. The road and the actuator force are
/// continuous at the substep nodes, so one evaluation per node serves the recorded outputs and
/// rates and the next substep's first stage.
#[allow(clippy::too_many_arguments)]
fn simulate_as<E: Effects>(
    prepared: &Prepared,
    x0: &State,
    first: Inputs,
    rec: &Recording,
    road: &Road,
    end: usize,
    run: &mut SimRun,
) -> Result<(), ModelError> {
    let (t, fa) = (&rec.time, &rec.actuator_force);
    let n = run.substeps;
    let mut node = Node::at::<E>(prepared, x0, first);
    run.states.push(node.state);
    run.rates.push(node.rate);
    run.push(&node);
    for k in 0..end - 1 {
        let (tk, h) = (t[k], t[k + 1] - t[k]);
        let (fk, df) = (fa[k], fa[k + 1] - fa[k]);
        let segment = road.segment(k);
        let input = |time: f64| {
            let s = ((time - tk) / h).clamp(0.0, 1.0);
            let (q, v) = segment.at(s);
            Inputs {
                road_height: q,
                road_velocity: v,
                actuator_force: fk + s * df,
            }
        };
        let step = Interval {
            start: tk,
            length: h,
            substeps: n,
        };
        let (states, rates) = (&mut run.states, &mut run.rates);
        node = advance_continuous::<E>(prepared, &node, step, &input, |x| {
            states.push(x.state);
            rates.push(x.rate);
        })?;
        run.push(&node);
    }
    Ok(())
}

/// Index of channel `c` in the model's outputs ([`crate::model::Outputs::NAMES`]).
fn output_index(c: Channel) -> usize {
    crate::model::Outputs::NAMES
        .iter()
        .position(|n| *n == c.name())
        .expect("every channel is a model output")
}

impl SimRun {
    /// Channel `c` read `delay_s` late at every sample: `y(t_k - delay)`, the state between
    /// samples from a cubic Hermite of the states and their rates, the inputs from the road's
    /// and the actuator's interpolation, the output from the model's own equations there.
    /// Before the first sample the initial output stays.
    pub fn delayed(&self, rec: &Recording, c: Channel, delay_s: f64) -> Vec<f64> {
        self.delayed_at(rec, c, delay_s, 0..self.len())
    }

    /// [`SimRun::delayed`] at the samples `samples` only (a fit's samples), in their order.
    pub fn delayed_at(
        &self,
        rec: &Recording,
        c: Channel,
        delay_s: f64,
        samples: impl IntoIterator<Item = usize>,
    ) -> Vec<f64> {
        let y = self.channel(c);
        if delay_s == 0.0 {
            return samples.into_iter().map(|k| y[k]).collect();
        }
        let n = self.len();
        let m = self.substeps;
        let h = rec.dt();
        let hn = h / m as f64;
        let road = Road::new(&rec.road_height, h);
        let index = output_index(c);
        let shift = delay_s * rec.rate_hz;
        let fa = &rec.actuator_force;
        let prepared = Prepared::new(self.params.clone(), self.equilibrium);
        samples
            .into_iter()
            .map(|k| {
                let position = k as f64 - shift;
                if position <= 0.0 {
                    return y[0];
                }
                if position >= (n - 1) as f64 {
                    return y[n - 1];
                }
                // The sample interval j and the substep node interval i within it.
                let j = (position.floor() as usize).min(n - 2);
                let within = (position - j as f64) * m as f64;
                let i = (within.floor() as usize).min(m - 1);
                let s = within - i as f64;
                let node = j * m + i;
                if s == 0.0 && i == 0 {
                    return y[j];
                }
                let (s2, s3) = (s * s, s * s * s);
                let (h00, h10, h01, h11) = (
                    2.0 * s3 - 3.0 * s2 + 1.0,
                    s3 - 2.0 * s2 + s,
                    -2.0 * s3 + 3.0 * s2,
                    s3 - s2,
                );
                let (x0, x1) = (&self.states[node], &self.states[node + 1]);
                let (f0, f1) = (&self.rates[node], &self.rates[node + 1]);
                let x: State = std::array::from_fn::<f64, N_STATES, _>(|q| {
                    h00 * x0[q] + h10 * hn * f0[q] + h01 * x1[q] + h11 * hn * f1[q]
                });
                if KINEMATIC_OUTPUTS.contains(&index) {
                    return kinematic_outputs(&x)[index - KINEMATIC_OUTPUTS.start];
                }
                let fraction = position - j as f64;
                let (q, v) = road.at(j, fraction);
                let u = Inputs {
                    road_height: q,
                    road_velocity: v,
                    actuator_force: fa[j] + fraction * (fa[j + 1] - fa[j]),
                };
                let e = evaluate_prepared(&prepared, &x, &u);
                output_values(&x, &e)[index]
            })
            .collect()
    }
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

/// The measurement nuisances of each recorded channel against the road: `measured(t) = gain *
/// true(t - delay) + offset + noise`. Offsets (an accelerometer's bias, an encoder's zero) are
/// profiled wherever a residual is formed; gains and delays are estimated by the calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensors {
    pub gain: Vec<f64>,
    pub delay_s: Vec<f64>,
}

impl Sensors {
    /// Perfect sensors for `n` channels.
    pub fn identity(n: usize) -> Self {
        Self {
            gain: vec![1.0; n],
            delay_s: vec![0.0; n],
        }
    }
}

/// Channel `i` of `rec` as its sensor would record the simulation `sim`: delayed and scaled.
pub fn predict_channel(rec: &Recording, sim: &SimRun, sensors: &Sensors, i: usize) -> Vec<f64> {
    predict_channel_at(rec, sim, sensors, i, 0..sim.len())
}

/// [`predict_channel`] at the samples `samples` only, in their order.
pub fn predict_channel_at(
    rec: &Recording,
    sim: &SimRun,
    sensors: &Sensors,
    i: usize,
    samples: impl IntoIterator<Item = usize>,
) -> Vec<f64> {
    let gain = sensors.gain[i];
    let channel = rec.channels[i].0;
    if rec.bands[i].is_some() {
        // A band-limited channel: its prediction passes the sensor's response and the
        // recording's own filter, which need the whole series.
        let judged = rec.judged(i, &sim.delayed(rec, channel, sensors.delay_s[i]), true);
        return samples.into_iter().map(|k| gain * judged[k]).collect();
    }
    sim.delayed_at(rec, channel, sensors.delay_s[i], samples)
        .into_iter()
        .map(|v| gain * v)
        .collect()
}

/// Every channel of `rec` as its sensor would record `sim`.
pub fn predict(rec: &Recording, sim: &SimRun, sensors: &Sensors) -> Vec<Vec<f64>> {
    (0..rec.channels.len())
        .map(|i| predict_channel(rec, sim, sensors, i))
        .collect()
}

/// Offset per channel: mean of measured minus predicted over `indices`, a nuisance parameter.
pub fn offsets(rec: &Recording, pred: &[Vec<f64>], indices: &[usize]) -> Vec<f64> {
    rec.channels
        .iter()
        .zip(pred)
        .map(|((_, m), p)| {
            if indices.is_empty() {
                return 0.0;
            }
            indices.iter().map(|&k| m[k] - p[k]).sum::<f64>() / indices.len() as f64
        })
        .collect()
}

/// NRMSE per channel over `indices`: rms(measured - predicted - offset) / rms(measured).
pub fn nrmse_over(
    rec: &Recording,
    pred: &[Vec<f64>],
    offsets: &[f64],
    indices: &[usize],
) -> Vec<(Channel, f64)> {
    rec.channels
        .iter()
        .enumerate()
        .map(|(i, (c, m))| {
            let (mut num, mut den) = (0.0, 0.0);
            for &k in indices {
                num += (m[k] - pred[i][k] - offsets[i]).powi(2);
                den += m[k] * m[k];
            }
            (*c, (num / den.max(f64::MIN_POSITIVE)).sqrt())
        })
        .collect()
}

/// A model simulated over one recording and seen through the sensors.
#[derive(Debug, Clone)]
pub struct Evaluated {
    pub sim: SimRun,
    /// Per channel, the prediction of the recorded signal (gain and delay applied, no offset).
    pub pred: Vec<Vec<f64>>,
    /// Per channel, the offset removed.
    pub offsets: Vec<f64>,
}

impl Evaluated {
    fn new(
        p: &Params,
        rec: &Recording,
        sensors: &Sensors,
        end: usize,
        offset_indices: &[usize],
    ) -> Result<Self, ModelError> {
        let sim = simulate(p, rec, end)?;
        let pred = predict(rec, &sim, sensors);
        let offsets = offsets(rec, &pred, offset_indices);
        Ok(Self { sim, pred, offsets })
    }

    /// The residual `measured - predicted - offset` of channel `i` (over the simulated samples).
    pub fn residual(&self, rec: &Recording, i: usize) -> Vec<f64> {
        let m = &rec.channels[i].1;
        self.pred[i]
            .iter()
            .zip(m)
            .map(|(p, m)| m - p - self.offsets[i])
            .collect()
    }
}

/// The recording and what each part of it is for.
pub struct Data<'a> {
    pub rec: &'a Recording,
    /// The second recording that validates (`--validate-with`), if any.
    pub other: Option<&'a Recording>,
    pub split: Split,
}

impl Data<'_> {
    /// The recording the validation samples belong to.
    pub fn validation_rec(&self) -> &Recording {
        self.other.unwrap_or(self.rec)
    }
}

/// A model's comparison with the recording: the simulation seen through the sensors, offsets
/// from the fit segment, NRMSE on the fit and validation data.
#[derive(Debug, Clone)]
pub struct Comparison {
    pub params: Params,
    pub sensors: Sensors,
    /// The fit recording (simulated through the validation segment when that is its own end).
    pub fit: Evaluated,
    /// The validation recording when it is a second file (offsets from its own validation
    /// samples: a re-zeroed sensor is no model error).
    pub other: Option<Evaluated>,
    pub fit_nrmse: Vec<(Channel, f64)>,
    pub validation_nrmse: Vec<(Channel, f64)>,
    /// Index of the body channel.
    pub body: usize,
}

impl Comparison {
    pub fn new(p: &Params, sensors: &Sensors, data: &Data) -> Result<Self, ModelError> {
        let (rec, split) = (data.rec, &data.split);
        let fit_indices = split.indices(Part::Fit);
        let fit = Evaluated::new(p, rec, sensors, split.simulated_end(), &fit_indices)?;
        let validation: Vec<usize> = split.validation().collect();
        let other = match data.other {
            Some(o) => Some(Evaluated::new(p, o, sensors, o.len(), &validation)?),
            None => None,
        };
        let val = other.as_ref().unwrap_or(&fit);
        let validation_nrmse =
            nrmse_over(data.validation_rec(), &val.pred, &val.offsets, &validation);
        Ok(Self {
            params: p.clone(),
            sensors: sensors.clone(),
            fit_nrmse: nrmse_over(rec, &fit.pred, &fit.offsets, &fit_indices),
            validation_nrmse,
            body: rec.body(),
            other,
            fit,
        })
    }

    /// The same parameters seen by perfect sensors (gain 1, no delay; offsets still profiled, an
    /// encoder's zero being arbitrary): the model alone, as its parameter file runs in an FMU.
    pub fn alone(&self, data: &Data) -> Result<Self, ModelError> {
        let perfect = Sensors::identity(self.sensors.gain.len());
        if self.sensors == perfect {
            return Ok(self.clone());
        }
        Self::new(&self.params, &perfect, data)
    }

    /// The simulation of the fit recording.
    pub fn sim(&self) -> &SimRun {
        &self.fit.sim
    }

    /// The evaluation of the validation recording.
    pub fn validation(&self) -> &Evaluated {
        self.other.as_ref().unwrap_or(&self.fit)
    }

    /// Sum of squared validation NRMSE over the channels.
    pub fn validation_cost(&self) -> f64 {
        self.validation_nrmse.iter().map(|(_, e)| e * e).sum()
    }

    /// Validation NRMSE of the body channel (body_accel, or body_pos for a rig).
    pub fn body_validation_nrmse(&self) -> f64 {
        self.validation_nrmse[self.body].1
    }

    /// Residual of channel `i` of the fit recording.
    pub fn residual(&self, rec: &Recording, i: usize) -> Vec<f64> {
        self.fit.residual(rec, i)
    }

    /// Sum over the channels of NRMSE^2 on `indices` of the fit recording, offsets profiled there.
    pub fn cost_over(&self, rec: &Recording, indices: &[usize]) -> f64 {
        let off = offsets(rec, &self.fit.pred, indices);
        nrmse_over(rec, &self.fit.pred, &off, indices)
            .iter()
            .map(|(_, e)| e * e)
            .sum()
    }

    /// Body-channel NRMSE on `indices` of the fit recording, offsets profiled there.
    pub fn body_nrmse_over(&self, rec: &Recording, indices: &[usize]) -> f64 {
        let off = offsets(rec, &self.fit.pred, indices);
        nrmse_over(rec, &self.fit.pred, &off, indices)[self.body].1
    }

    /// The measured acceleration of the body (`BodyAccel`) or wheel (`WheelAccel`) in physical
    /// units (offset removed, divided by the sensor gain), recorded or derived from the
    /// position; `None` if the recording has neither.
    pub fn measured_accel(&self, rec: &Recording, which: Channel) -> Option<Vec<f64>> {
        let n = self.fit.sim.len();
        Some(match rec.acceleration(which)? {
            AccelSource::Measured(i) => (0..n)
                .map(|k| (rec.channels[i].1[k] - self.fit.offsets[i]) / self.sensors.gain[i])
                .collect(),
            AccelSource::Derived(i) => {
                let x: Vec<f64> = (0..n)
                    .map(|k| (rec.channels[i].1[k] - self.fit.offsets[i]) / self.sensors.gain[i])
                    .collect();
                derived_acceleration(&x, rec.rate_hz)
            }
        })
    }

    /// The acceleration residual of the body or wheel in physical units: the measured
    /// acceleration (offset removed, gain divided out) minus the model's, both seen with the
    /// channel's delay; for a position channel the derivation of [`derived_acceleration`]
    /// applied to the position residual, so the model's acceleration passes the same filter.
    pub fn accel_residual(&self, rec: &Recording, which: Channel) -> Option<Vec<f64>> {
        let (AccelSource::Measured(i) | AccelSource::Derived(i)) = rec.acceleration(which)?;
        let r: Vec<f64> = self
            .fit
            .residual(rec, i)
            .into_iter()
            .map(|v| v / self.sensors.gain[i])
            .collect();
        Some(match rec.acceleration(which)? {
            AccelSource::Measured(_) => r,
            AccelSource::Derived(_) => derived_acceleration(&r, rec.rate_hz),
        })
    }
}

/// The validation NRMSE of `p` alone as `qcar simulate`, or an FMU stepping at the recording's
/// rate, runs it: each sample of the road and the actuator command held over its interval (road
/// velocity 0), the channels seen by perfect sensors (band-limited ones in their trusted band),
/// offsets removed as for every figure. A held input lags the recorded one by half a sample:
/// finer steps (or inputs interpolated between samples) reach the model-alone figure. `None` if
/// it cannot be simulated.
pub fn held_validation_nrmse(p: &Params, data: &Data) -> Option<Vec<(Channel, f64)>> {
    let rec = data.validation_rec();
    let series = crate::model::InputSeries {
        time: rec.time.clone(),
        inputs: (0..rec.len())
            .map(|k| Inputs {
                road_height: rec.road_height[k],
                road_velocity: 0.0,
                actuator_force: rec.actuator_force[k],
            })
            .collect(),
    };
    let run = crate::model::simulate(p, &series).ok()?;
    let pred: Vec<Vec<f64>> = rec
        .channels
        .iter()
        .enumerate()
        .map(|(i, (c, _))| {
            let index = output_index(*c);
            let values: Vec<f64> = run.outputs.iter().map(|o| o.values()[index]).collect();
            rec.judged(i, &values, true)
        })
        .collect();
    let validation: Vec<usize> = data.split.validation().collect();
    // Offsets as Comparison::new takes them: a second file's from its own validation samples.
    let offset_indices = if data.other.is_some() {
        validation.clone()
    } else {
        data.split.indices(Part::Fit)
    };
    let offsets = offsets(rec, &pred, &offset_indices);
    Some(nrmse_over(rec, &pred, &offsets, &validation))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnosis::stats::rms;
    use crate::diagnosis::synthetic::Setup;
    use crate::model::forces::derivatives;

    #[test]
    fn a_simulation_is_the_model_stepped_sample_by_sample_on_the_interpolated_road() {
        // The reference: `Model::advance_observed`, one communication step per sample interval
        // with the road and the actuator force read at every stage, the rates at the substep
        // nodes evaluated afresh; both the base model and every effect with an actuator lag.
        let effects = Params {
            friction_force: 40.0,
            bump_stop_gap: 0.01,
            bump_stop_stiffness: 4e5,
            top_mount_stiffness: 3e5,
            top_mount_damping: 800.0,
            actuator_gain: 0.8,
            actuator_lag: 0.004,
            tire_damping: 150.0,
            ..Params::plausible()
        };
        for p in [Params::plausible(), effects] {
            let mut setup = Setup::car(p.clone(), 10.0, 200.0, 0.0, 3);
            setup.actuator_rms = 150.0;
            let rec = setup.record();
            let run = simulate(&p, &rec, rec.len()).unwrap();
            assert_eq!(run.substeps, 5);
            let road = Road::new(&rec.road_height, rec.dt());
            let fa = &rec.actuator_force;
            let first = Inputs {
                road_height: rec.road_height[0],
                road_velocity: road.at(0, 0.0).1,
                actuator_force: fa[0],
            };
            let mut model = Model::initialize(p.clone(), rec.time[0], first).unwrap();
            let (mut states, mut outputs) = (vec![*model.state()], vec![model.outputs()]);
            for k in 0..rec.len() - 1 {
                let (tk, h) = (rec.time[k], rec.time[k + 1] - rec.time[k]);
                let segment = road.segment(k);
                let input = |time: f64| {
                    let s = ((time - tk) / h).clamp(0.0, 1.0);
                    let (q, v) = segment.at(s);
                    Inputs {
                        road_height: q,
                        road_velocity: v,
                        actuator_force: fa[k] + s * (fa[k + 1] - fa[k]),
                    }
                };
                model.set_time(tk);
                model
                    .advance_observed(h, &input, |x| states.push(*x))
                    .unwrap();
                outputs.push(model.outputs());
            }
            assert_eq!(run.states.len(), states.len());
            let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-9 * scale;
            for (i, (x, y)) in run.states.iter().zip(&states).enumerate() {
                for q in 0..N_STATES {
                    assert!(close(x[q], y[q], 1.0 + y[q].abs()), "node {i} state {q}");
                }
            }
            // The rates are the model's derivatives at the nodes and their inputs.
            let n = run.substeps;
            for (i, (x, f)) in run.states.iter().zip(&run.rates).enumerate() {
                let (k, within) = (i / n, (i % n) as f64 / n as f64);
                let (k, s) = if k == rec.len() - 1 {
                    (k - 1, 1.0)
                } else {
                    (k, within)
                };
                let (q, v) = road.at(k, s);
                let u = Inputs {
                    road_height: q,
                    road_velocity: v,
                    actuator_force: fa[k] + s * (fa[k + 1] - fa[k]),
                };
                let expected = derivatives(&p, &run.equilibrium, x, &u);
                for q in 0..N_STATES {
                    let scale = 1.0 + expected[q].abs();
                    assert!(close(f[q], expected[q], scale), "node {i} rate {q}");
                }
            }
            for c in Channel::ALL {
                let index = output_index(c);
                for (k, o) in outputs.iter().enumerate() {
                    let y = o.values()[index];
                    assert!(
                        close(run.channel(c)[k], y, 1.0 + y.abs()),
                        "{} at {k}",
                        c.name()
                    );
                }
            }
            let damper: Vec<f64> = outputs.iter().map(|o| o.damper_force).collect();
            let tire: Vec<f64> = outputs.iter().map(|o| o.tire_force).collect();
            for (a, b) in run
                .damper_force
                .iter()
                .zip(&damper)
                .chain(run.tire_force.iter().zip(&tire))
            {
                assert!(close(*a, *b, 1.0 + b.abs()));
            }
        }
    }

    #[test]
    fn a_delayed_channel_is_the_simulation_read_between_samples() {
        // The reference: the same car on the same interpolated road, integrated to the middle of
        // each sample interval and read there.
        let rec = Setup::car(Params::plausible(), 20.0, 100.0, 0.0, 2).record();
        let p = Params::plausible();
        let run = simulate(&p, &rec, rec.len()).unwrap();
        let road = Road::new(&rec.road_height, rec.dt());
        let input = |time: f64| {
            let x = (time * rec.rate_hz).clamp(0.0, (rec.len() - 1) as f64);
            let k = (x.floor() as usize).min(rec.len() - 2);
            let (q, v) = road.at(k, x - k as f64);
            Inputs {
                road_height: q,
                road_velocity: v,
                actuator_force: 0.0,
            }
        };
        let mut model = Model::initialize(p.clone(), 0.0, input(0.0)).unwrap();
        let h = rec.dt();
        let mut middle = Vec::new();
        for k in 0..rec.len() - 1 {
            model.set_time(k as f64 * h);
            model.advance_with(0.5 * h, &input).unwrap();
            middle.push(model.outputs());
            model.advance_with(0.5 * h, &input).unwrap();
        }
        for c in [Channel::BodyAccel, Channel::WheelAccel, Channel::SuspTravel] {
            // y(t_k + h/2): a lead of half a sample.
            let early = run.delayed(&rec, c, -0.5 * h);
            let index = output_index(c);
            let exact: Vec<f64> = middle.iter().map(|o| o.values()[index]).collect();
            let scale = rms(&exact[200..]);
            let worst = (200..exact.len())
                .map(|k| (early[k] - exact[k]).abs())
                .fold(0.0, f64::max);
            assert!(
                worst < 2e-3 * scale,
                "{}: {worst} against rms {scale}",
                c.name()
            );
        }
        // Whole samples are exact shifts.
        let y = run.delayed(&rec, Channel::BodyAccel, 0.02);
        assert_eq!(y[300], run.body_accel[298]);
        // Read at some samples only (a fit's), in their order: the same values.
        let samples = [1500, 0, 7, 1999, 8, 300];
        for delay in [0.0, 0.0123, -0.5 * h] {
            let all = run.delayed(&rec, Channel::WheelAccel, delay);
            let some = run.delayed_at(&rec, Channel::WheelAccel, delay, samples);
            let expected: Vec<f64> = samples.iter().map(|&k| all[k]).collect();
            assert_eq!(some, expected, "delay {delay}");
        }
    }
}
