//! Everything measured on the runs directory, before any table or figure: per run the spectral
//! analysis road height -> body acceleration (the spectral library, paper-like settings for the
//! short record, at least 100 averages for the long one), the ISO 2631-1 comfort figures, rms
//! values and a few seconds of time history; per parameter set its linearization; the road's
//! PSD against ISO 8608; the mileage sweep.

use rayon::prelude::*;

use super::linear::{linear_model, LinearModel};
use super::manifest::{MileageEntry, ParamSet, Record, RunEntry, Study};
use super::{data, StudyError};
use crate::comfort::Comfort;
use crate::model::Params;
use crate::ride::{ride_metrics, standard_deviation};
use crate::spectral::report::{analyse, Analysis};
use crate::spectral::welch::{AutoSpectrum, Welch, WelchSettings};

/// Input and output of the spectral analysis (the paper's Figures 4 to 7).
pub const INPUT: &str = "road_height";
pub const OUTPUT: &str = "body_accel";
/// Cross-correlation lags, each side \[s\].
pub const MAX_LAG_S: f64 = 5.0;
/// The time-history window shown \[s\] (after the 1 s fade-in of the road).
pub const TRACE_WINDOW_S: (f64, f64) = (2.0, 6.0);
/// Columns read from a run.
const RUN_COLUMNS: [&str; 4] = [INPUT, OUTPUT, "susp_travel", "tire_force"];

/// Welch settings of a record: the paper-like 256-point segments for the 1024-point record
/// (7 averages), 1024-point segments for the long record (199 averages for 102 400 points).
pub fn settings(record: Record) -> WelchSettings {
    match record {
        Record::Short => WelchSettings {
            nperseg: 256,
            overlap: 0.5,
        },
        Record::Long => WelchSettings {
            nperseg: 1024,
            overlap: 0.5,
        },
    }
}

/// A few seconds of a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    pub time: Vec<f64>,
    pub body_accel: Vec<f64>,
    pub susp_travel: Vec<f64>,
    pub tire_force: Vec<f64>,
}

/// What one finished run measured.
#[derive(Debug, Clone, PartialEq)]
pub struct RunAnalysis {
    pub samples: usize,
    pub rate_hz: f64,
    /// Road height -> body acceleration.
    pub spectra: Analysis,
    /// ISO 2631-1 figures of the body acceleration (whole record).
    pub comfort: Comfort,
    /// rms of the body acceleration, unweighted [m/s^2].
    pub rms_body_accel: f64,
    /// rms of the suspension travel about the static equilibrium \[m\].
    pub rms_susp_travel: f64,
    /// Standard deviation of the tire force (the dynamic tire load) \[N\].
    pub rms_tire_load: f64,
    /// Largest |d / (3 sigma_dz)|, the argument of eq. 5's tanh (d = -susp_travel).
    pub max_tanh_argument: f64,
    pub trace: Trace,
}

/// One run of the parameter study.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub entry: RunEntry,
    pub params: Params,
    /// The analysis, or why the run has none (the simulator's message).
    pub outcome: Result<RunAnalysis, String>,
    pub linear: Result<LinearModel, String>,
}

/// What one finished mileage run measured.
#[derive(Debug, Clone, PartialEq)]
pub struct MileageAnalysis {
    pub comfort: Comfort,
    pub rms_susp_travel: f64,
    pub rms_tire_load: f64,
}

/// One run of the mileage sweep.
#[derive(Debug, Clone)]
pub struct MileageResult {
    pub entry: MileageEntry,
    pub params: Params,
    pub outcome: Result<MileageAnalysis, String>,
    pub linear: Result<LinearModel, String>,
}

/// The road: a time signal and its PSD against the ISO 8608 line.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadAnalysis {
    /// The short road's time and height.
    pub short_time: Vec<f64>,
    pub short_height: Vec<f64>,
    /// Welch PSD of the long road ([`settings`] of the long record).
    pub long_psd: AutoSpectrum,
    /// ISO 8608 Gd(n0) of the class [m^3].
    pub gd0: f64,
    pub speed_mps: f64,
    /// Line range of the multisine \[Hz\] (from the road file's comments; 0.1 to 50 if absent).
    pub f_min_hz: f64,
    pub f_max_hz: f64,
    pub rms_short_m: f64,
    pub rms_long_m: f64,
    /// rms of the ISO 8608 PSD over the line range \[m\].
    pub rms_iso_m: f64,
}

/// Everything measured.
#[derive(Debug, Clone)]
pub struct Results {
    pub study: Study,
    pub road: RoadAnalysis,
    pub runs: Vec<RunResult>,
    pub mileage: Vec<MileageResult>,
}

impl Results {
    /// The run of a set, group and record.
    pub fn run(&self, set: ParamSet, group: u8, record: Record) -> &RunResult {
        self.runs
            .iter()
            .find(|r| (r.entry.set, r.entry.group, r.entry.record) == (set, group, record))
            .expect("every combination is present")
    }

    /// Its analysis, if the run finished.
    pub fn ok(&self, set: ParamSet, group: u8, record: Record) -> Option<&RunAnalysis> {
        self.run(set, group, record).outcome.as_ref().ok()
    }
}

/// Analyses the whole study, using up to `threads` threads.
pub fn analyse_study(study: Study, threads: usize) -> Result<Results, StudyError> {
    let road = analyse_road(&study)?;
    let runs = par_map(&study.runs, threads, |(entry, params)| {
        analyse_run(&study, entry, params)
    })
    .into_iter()
    .collect::<Result<Vec<_>, _>>()?;
    let mileage = par_map(&study.mileage, threads, |(entry, params)| {
        analyse_mileage(&study, entry, params)
    })
    .into_iter()
    .collect::<Result<Vec<_>, _>>()?;
    Ok(Results {
        study,
        road,
        runs,
        mileage,
    })
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|a| a * a).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

fn check_rate(path: &str, rate: f64, expected: f64) -> Result<(), StudyError> {
    if (rate / expected - 1.0).abs() > 1e-6 {
        return Err(StudyError::Input(format!(
            "{path}: sampled at {rate} Hz, but the manifest's road is at {expected} Hz"
        )));
    }
    Ok(())
}

fn analyse_road(study: &Study) -> Result<RoadAnalysis, StudyError> {
    let m = &study.manifest;
    let short_path = study.path(&m.roads.short.file);
    let short = data::read_columns(&short_path, &[INPUT])?;
    check_rate(
        &short_path.display().to_string(),
        short.rate_hz,
        m.roads.short.rate_hz,
    )?;
    let long_path = study.path(&m.roads.long.file);
    let long = data::read_columns(&long_path, &[INPUT])?;
    let name = long_path.display().to_string();
    check_rate(&name, long.rate_hz, m.roads.long.rate_hz)?;
    let long_psd = Welch::new(settings(Record::Long), long.rate_hz)
        .and_then(|mut w| w.auto(&long.values[0]))
        .map_err(|e| StudyError::Input(format!("{name}: {e}")))?;
    let comment = |key: &str, default: f64| {
        long.comment(key)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(default)
    };
    let (f_min_hz, f_max_hz) = (comment("f_min_hz", 0.1), comment("f_max_hz", 50.0));
    let class = m.road_class.chars().next().unwrap_or('A');
    let gd0 = crate::road::class_gd0(class).expect("validated class");
    // The lines stay strictly below Nyquist.
    let top = f_max_hz.min(0.5 * long.rate_hz);
    let rms_iso_m = crate::road::analytic_variance(gd0, m.speed_mps, f_min_hz, top).sqrt();
    Ok(RoadAnalysis {
        rms_short_m: standard_deviation(&short.values[0]),
        rms_long_m: standard_deviation(&long.values[0]),
        short_time: short.time,
        short_height: short.values.into_iter().next().unwrap_or_default(),
        long_psd,
        gd0,
        speed_mps: m.speed_mps,
        f_min_hz,
        f_max_hz,
        rms_iso_m,
    })
}

fn analyse_run(study: &Study, entry: &RunEntry, params: &Params) -> Result<RunResult, StudyError> {
    let linear = linear_model(params).map_err(|e| e.to_string());
    let outcome = match (&entry.file, entry.failed()) {
        (_, Some(e)) => Err(e),
        (Some(file), None) => {
            let path = study.path(file);
            let name = path.display().to_string();
            let c = data::read_columns(&path, &RUN_COLUMNS)?;
            check_rate(
                &name,
                c.rate_hz,
                study.manifest.roads.of(entry.record).rate_hz,
            )?;
            let [x, y, travel, tire] = [0, 1, 2, 3].map(|i| &c.values[i]);
            let spectra = analyse(x, y, c.rate_hz, settings(entry.record), MAX_LAG_S)
                .map_err(|e| StudyError::Input(format!("{name}: {e}")))?;
            let in_window = |t: f64| t >= TRACE_WINDOW_S.0 && t <= TRACE_WINDOW_S.1;
            let pick = |v: &[f64]| -> Vec<f64> {
                c.time
                    .iter()
                    .zip(v)
                    .filter(|(t, _)| in_window(**t))
                    .map(|(_, v)| *v)
                    .collect()
            };
            let trace = Trace {
                time: c.time.iter().copied().filter(|t| in_window(*t)).collect(),
                body_accel: pick(y),
                susp_travel: pick(travel),
                tire_force: pick(tire),
            };
            let max_travel = travel.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            ride_metrics(params, c.rate_hz, y, travel, tire)
                .map(|ride| RunAnalysis {
                    samples: c.time.len(),
                    rate_hz: c.rate_hz,
                    comfort: ride.comfort,
                    rms_body_accel: rms(y),
                    // About the static equilibrium (travel 0), not the mean as in ride_metrics.
                    rms_susp_travel: rms(travel),
                    rms_tire_load: ride.rms_dynamic_tire_load,
                    max_tanh_argument: max_travel / (3.0 * params.sigma_dz),
                    spectra,
                    trace,
                })
                .map_err(|e| format!("no ride metrics: {e}"))
        }
        (None, None) => unreachable!("validated: a file or an error"),
    };
    Ok(RunResult {
        entry: entry.clone(),
        params: params.clone(),
        outcome,
        linear,
    })
}

fn analyse_mileage(
    study: &Study,
    entry: &MileageEntry,
    params: &Params,
) -> Result<MileageResult, StudyError> {
    let linear = linear_model(params).map_err(|e| e.to_string());
    let outcome = match (&entry.file, entry.failed()) {
        (_, Some(e)) => Err(e),
        (Some(file), None) => {
            let path = study.path(file);
            let c = data::read_columns(&path, &[OUTPUT, "susp_travel", "tire_force"])?;
            if let Some(road) = &study.manifest.roads.mileage {
                check_rate(&path.display().to_string(), c.rate_hz, road.rate_hz)?;
            }
            let [body, travel, tire] = [0, 1, 2].map(|i| &c.values[i]);
            ride_metrics(params, c.rate_hz, body, travel, tire)
                .map(|ride| MileageAnalysis {
                    comfort: ride.comfort,
                    // About the static equilibrium, as for the study's runs.
                    rms_susp_travel: rms(travel),
                    rms_tire_load: ride.rms_dynamic_tire_load,
                })
                .map_err(|e| format!("no ride metrics: {e}"))
        }
        (None, None) => unreachable!("validated: a file or an error"),
    };
    Ok(MileageResult {
        entry: entry.clone(),
        params: params.clone(),
        outcome,
        linear,
    })
}

/// `f` over `items` on a pool of `threads` threads (rayon's, work-stealing), results in item
/// order; in the calling thread if no pool can be started. No more threads are started than
/// there are items (`--threads 1000000000` starts as many as the runs).
fn par_map<T: Sync, R: Send>(items: &[T], threads: usize, f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    match rayon::ThreadPoolBuilder::new()
        .num_threads(threads.clamp(1, items.len().max(1)))
        .build()
    {
        Ok(pool) => pool.install(|| items.par_iter().map(&f).collect()),
        Err(_) => items.iter().map(f).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_give_the_paper_and_the_long_averages() {
        assert_eq!(settings(Record::Short).segments(1024), 7);
        assert_eq!(settings(Record::Long).segments(102_400), 199);
    }

    #[test]
    fn par_map_keeps_order() {
        let items: Vec<u32> = (0..50).collect();
        assert_eq!(
            par_map(&items, 3, |v| v * 2),
            (0..50).map(|v| v * 2).collect::<Vec<_>>()
        );
        assert!(par_map(&[] as &[u32], 2, |v| *v).is_empty());
    }
}
