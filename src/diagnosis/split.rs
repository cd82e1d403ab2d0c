//! The data a diagnosis may use for what (docs/guide/diagnose.md, "6. Validation that
//! decides nothing"):
//!
//! - the **fit segment** of the recording: everything the tool estimates and decides comes from
//!   it. Inside it, interleaved blocks split the samples into **estimation** blocks (even ones)
//!   and **selection** blocks (odd ones): candidate effects are fitted on the first and judged on
//!   the second (an inner split), so the choice of findings is made on fit data alone. Short
//!   interleaved blocks see the same excitation, even for a swept sine;
//! - the **validation data**: the last fraction of the recording, or a second recording
//!   (`--validate-with`); it only measures the result;
//! - a **warm-up** at the start of each simulated file (the simulation starts at rest, the
//!   recorded car may not), left out of every residual.

use super::error::DiagnosisError;
use super::recording::Recording;
use super::spectra::welch_settings;
use crate::spectral::Welch;

/// Warm-up excluded from the residuals \[s\] (at most a tenth of the fit segment).
pub const WARM_UP_S: f64 = 2.0;
/// Number of inner blocks the fit segment is cut into (at least [`MIN_BLOCK_S`] each).
pub const INNER_BLOCKS: usize = 16;
/// Shortest inner block \[s\].
pub const MIN_BLOCK_S: f64 = 1.0;

/// Which fit samples a residual uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// Every fit sample after the warm-up.
    Fit,
    /// The even inner blocks: where candidates are fitted.
    Estimation,
    /// The odd inner blocks: where candidates are judged.
    Selection,
}

/// Sample ranges of the segments (half-open indices into the fit recording, and into the
/// validation recording for the validation range).
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    /// First sample of the fit residuals (after the warm-up).
    pub fit_start: usize,
    /// End of the fit segment.
    pub fit_end: usize,
    /// Validation samples: in the fit recording after `fit_end`, or in the other file.
    pub validation_start: usize,
    pub validation_end: usize,
    /// The validation recording's file, when it is not the fit recording.
    pub validation_file: Option<String>,
    /// Times \[s\]: fit segment [t0, t_split]; validation segment (in its own file's time).
    pub fit_s: [f64; 2],
    pub validation_s: [f64; 2],
    /// Length of an inner block \[samples\].
    pub block: usize,
    /// Set when the validation segment's excitation is not covered by the fit segment's.
    pub excitation_warning: Option<String>,
    /// The samples a simulation of the fit recording must reach: all the segments use, before
    /// any guard ([`Split::guarded`]) left the filters' edges out of them; a band-limited
    /// channel's prediction is filtered over the same extent as the recorded channel.
    pub simulated: usize,
}

impl Split {
    /// The last `validation_fraction` of `rec` validates.
    pub fn new(rec: &Recording, validation_fraction: f64) -> Result<Self, DiagnosisError> {
        if !(validation_fraction.is_finite() && (0.05..=0.8).contains(&validation_fraction)) {
            return Err(DiagnosisError::Input(format!(
                "--validation-fraction {validation_fraction} must be between 0.05 and 0.8"
            )));
        }
        let n = rec.len();
        let t0 = rec.time[0];
        let t_end = rec.time[n - 1];
        let t_split = t_end - validation_fraction * (t_end - t0);
        let fit_end = rec.time.partition_point(|&t| t < t_split).clamp(2, n - 2);
        let fit_start = warm_up(rec, t_split - t0).min(fit_end / 2);
        let mut split = Self {
            fit_start,
            fit_end,
            validation_start: fit_end,
            validation_end: n,
            validation_file: None,
            fit_s: [t0, rec.time[fit_end]],
            validation_s: [rec.time[fit_end], t_end],
            block: block_length(rec, fit_end - fit_start),
            excitation_warning: None,
            simulated: n,
        };
        split.excitation_warning = excitation_not_covered(rec, &split);
        Ok(split)
    }

    /// All of `rec` fits; all of `other` (after its warm-up) validates.
    pub fn with_other(rec: &Recording, other: &Recording) -> Self {
        let n = rec.len();
        let fit_start = warm_up(rec, rec.duration());
        let validation_start = warm_up(other, other.duration());
        Self {
            fit_start,
            fit_end: n,
            validation_start,
            validation_end: other.len(),
            validation_file: Some(other.file.clone()),
            fit_s: [rec.time[0], rec.time[n - 1]],
            validation_s: [other.time[0], other.time[other.len() - 1]],
            block: block_length(rec, n - fit_start),
            excitation_warning: None,
            simulated: n,
        }
    }

    /// The split with `margin` samples left out at the edges where a band-limited channel's
    /// filter restarts or ends ([`super::bandwidth`]): the end of the fit segment, the start of
    /// a validation segment that follows it, and the end of the validation data. `rec` is the
    /// fit recording, `other` the validation recording if it is a second file.
    pub fn guarded(&self, margin: usize, rec: &Recording, other: Option<&Recording>) -> Self {
        if margin == 0 {
            return self.clone();
        }
        let mut s = self.clone();
        s.fit_end = self.fit_end.saturating_sub(margin).max(self.fit_start + 2);
        s.fit_s[1] = rec.time[s.fit_end.min(rec.len() - 1)];
        let validation = other.unwrap_or(rec);
        if !self.separate() {
            s.validation_start = (self.validation_start + margin).min(self.validation_end - 2);
        }
        s.validation_end = self
            .validation_end
            .saturating_sub(margin)
            .max(s.validation_start + 2);
        s.validation_s = [
            validation.time[s.validation_start],
            validation.time[s.validation_end - 1],
        ];
        s
    }

    pub fn fit(&self) -> std::ops::Range<usize> {
        self.fit_start..self.fit_end
    }

    /// The validation samples (of the validation recording).
    pub fn validation(&self) -> std::ops::Range<usize> {
        self.validation_start..self.validation_end
    }

    /// Is the validation data a second file?
    pub fn separate(&self) -> bool {
        self.validation_file.is_some()
    }

    /// The fit samples of `part`, ascending.
    pub fn indices(&self, part: Part) -> Vec<usize> {
        self.fit()
            .filter(|&k| {
                let odd = ((k - self.fit_start) / self.block) % 2 == 1;
                match part {
                    Part::Fit => true,
                    Part::Estimation => !odd,
                    Part::Selection => odd,
                }
            })
            .collect()
    }

    /// The samples a simulation of the fit recording must reach ([`Split::simulated`]).
    pub fn simulated_end(&self) -> usize {
        self.simulated
    }
}

fn warm_up(rec: &Recording, span_s: f64) -> usize {
    (WARM_UP_S.min(0.1 * span_s) * rec.rate_hz).round() as usize
}

fn block_length(rec: &Recording, fit_samples: usize) -> usize {
    let min = (MIN_BLOCK_S * rec.rate_hz).round() as usize;
    (fit_samples / INNER_BLOCKS).max(min).max(1)
}

/// Smallest share of the validation segment's excitation variance outside the fit segment's band
/// that is warned about.
pub const UNCOVERED_SHARE: f64 = 0.05;

/// A warning when the validation segment's excitation (the road, and the actuator if recorded)
/// has power where the fit segment's has almost none (a tenth of it or less): the validation
/// figures then measure extrapolation to unseen frequencies.
fn excitation_not_covered(rec: &Recording, split: &Split) -> Option<String> {
    let fit = split.fit();
    let val = split.validation();
    let n = fit.len().min(val.len());
    let settings = welch_settings(n, rec.rate_hz);
    let mut welch = Welch::new(settings, rec.rate_hz).ok()?;
    let mut notes = Vec::new();
    let mut signals: Vec<(&str, &[f64])> = vec![("road_height", &rec.road_height)];
    if rec.has_actuator {
        signals.push(("actuator_force", &rec.actuator_force));
    }
    for (name, x) in signals {
        let gf = welch.auto(&x[fit.clone()]).ok()?;
        let gv = welch.auto(&x[val.clone()]).ok()?;
        let total: f64 = gv.gxx.iter().sum();
        let peak = gv.gxx.iter().copied().fold(0.0, f64::max);
        if total <= 0.0 {
            continue;
        }
        let uncovered: Vec<usize> = (1..gv.gxx.len())
            .filter(|&k| gv.gxx[k] > 0.01 * peak && gf.gxx[k] < 0.1 * gv.gxx[k])
            .collect();
        let share = uncovered.iter().map(|&k| gv.gxx[k]).sum::<f64>() / total;
        if share > UNCOVERED_SHARE {
            let f = &gv.frequency_hz;
            let (lo, hi) = (f[uncovered[0]], f[*uncovered.last().unwrap()]);
            notes.push(format!(
                "{name} has {:.0} % of its validation-segment variance between {lo:.2} and {hi:.2} Hz where the fit segment has less than a tenth of that power",
                100.0 * share
            ));
        }
    }
    (!notes.is_empty()).then(|| {
        format!(
            "the validation segment's excitation is not covered by the fit segment ({}): the validation figures measure extrapolation to an excitation the fit never saw (a swept sine?); give a second recording with --validate-with",
            notes.join("; ")
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnosis::recording::Channel;

    fn recording(road: impl Fn(f64) -> f64, duration: f64, rate: f64) -> Recording {
        let n = (duration * rate) as usize + 1;
        let time: Vec<f64> = (0..n).map(|k| k as f64 / rate).collect();
        Recording {
            file: "r.csv".into(),
            metadata: vec![],
            road_height: time.iter().map(|&t| road(t)).collect(),
            actuator_force: vec![0.0; n],
            has_actuator: false,
            channels: vec![(Channel::BodyAccel, vec![0.0; n])],
            bands: vec![None],
            filter_restart: None,
            time,
            rate_hz: rate,
        }
    }

    #[test]
    fn inner_blocks_alternate_and_cover_the_fit_segment() {
        let rec = recording(|t| t.sin(), 60.0, 100.0);
        let s = Split::new(&rec, 0.3).unwrap();
        let (e, v) = (s.indices(Part::Estimation), s.indices(Part::Selection));
        // Every fit sample after the warm-up in exactly one part, ascending.
        let mut all: Vec<usize> = e.iter().chain(&v).copied().collect();
        all.sort_unstable();
        assert_eq!(all, s.fit().collect::<Vec<_>>());
        assert!(e.windows(2).all(|w| w[0] < w[1]) && v.windows(2).all(|w| w[0] < w[1]));
        // The parts alternate in runs of one block (the last may be shorter), about
        // INNER_BLOCKS of them, none shorter than MIN_BLOCK_S.
        let mut runs: Vec<(bool, usize)> = Vec::new();
        for k in s.fit() {
            let estimation = e.binary_search(&k).is_ok();
            match runs.last_mut() {
                Some((part, n)) if *part == estimation => *n += 1,
                _ => runs.push((estimation, 1)),
            }
        }
        assert!(runs[0].0, "the first block estimates");
        assert!(runs.windows(2).all(|w| w[0].0 != w[1].0));
        assert!(
            runs[..runs.len() - 1].iter().all(|r| r.1 == s.block),
            "{runs:?}"
        );
        assert!(
            (INNER_BLOCKS..=INNER_BLOCKS + 1).contains(&runs.len()),
            "{runs:?}"
        );
        assert!(s.block as f64 >= MIN_BLOCK_S * rec.rate_hz);
        // Both parts see the whole fit segment (a swept sine's every frequency): each quarter of
        // it holds close to half of each part.
        let quarter = s.fit().len() / 4;
        for q in 0..4 {
            let range = s.fit_start + q * quarter..s.fit_start + (q + 1) * quarter;
            let in_e = e.iter().filter(|k| range.contains(k)).count() as f64;
            assert!(
                (in_e / quarter as f64 - 0.5).abs() < 0.15,
                "quarter {q}: {in_e}"
            );
        }
        assert!(s.excitation_warning.is_none());
        // A short fit segment keeps blocks of MIN_BLOCK_S: fewer of them.
        let short = recording(|t| t.sin(), 20.0, 100.0);
        let s = Split::new(&short, 0.3).unwrap();
        assert_eq!(s.block, (MIN_BLOCK_S * 100.0) as usize);
    }

    #[test]
    fn a_swept_sine_split_in_time_is_warned_about() {
        // 0.5 to 20 Hz, exponential sweep over 40 s: the last 30 % holds frequencies above 6 Hz
        // the first 70 % never reached.
        let (f0, f1, duration) = (0.5f64, 20.0f64, 40.0);
        let k = (f1 / f0).ln() / duration;
        let sweep =
            move |t: f64| (2.0 * std::f64::consts::PI * f0 * ((k * t).exp() - 1.0) / k).sin();
        let rec = recording(sweep, duration, 200.0);
        let s = Split::new(&rec, 0.3).unwrap();
        let w = s.excitation_warning.expect("a warning");
        assert!(
            w.contains("road_height") && w.contains("--validate-with"),
            "{w}"
        );
        // A stationary random-like multisine is covered.
        let multisine = |t: f64| {
            (1..40)
                .map(|i| ((i as f64 * 0.37 * t) + (i * i) as f64).sin() / i as f64)
                .sum::<f64>()
        };
        let rec = recording(multisine, duration, 200.0);
        assert!(Split::new(&rec, 0.3).unwrap().excitation_warning.is_none());
    }
}
