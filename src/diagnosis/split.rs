//! The fit / validation split (diagnosis.md): the last `validation_fraction` of the recording is
//! the validation segment, never used for fitting; the first seconds of the fit segment are a
//! warm-up (the simulation starts at rest, the recorded car may not) left out of every residual.

use super::recording::Recording;
use super::DiagnosisError;

/// Sample ranges of the segments (half-open, indices into the recording).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Split {
    /// First sample of the fit residuals (after the warm-up).
    pub fit_start: usize,
    /// End of the fit segment = first validation sample.
    pub fit_end: usize,
    /// End of the recording.
    pub end: usize,
    /// Times [s] of the segment boundaries: fit [t0, t_split], validation [t_split, t_end].
    pub fit_s: [f64; 2],
    pub validation_s: [f64; 2],
}

/// Warm-up excluded from the fit residuals [s] (at most a tenth of the fit segment).
pub const WARM_UP_S: f64 = 2.0;

impl Split {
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
        let warm = (WARM_UP_S.min(0.1 * (t_split - t0)) * rec.rate_hz).round() as usize;
        Ok(Self {
            fit_start: warm.min(fit_end / 2),
            fit_end,
            end: n,
            fit_s: [t0, rec.time[fit_end]],
            validation_s: [rec.time[fit_end], t_end],
        })
    }

    pub fn fit(&self) -> std::ops::Range<usize> {
        self.fit_start..self.fit_end
    }

    pub fn validation(&self) -> std::ops::Range<usize> {
        self.fit_end..self.end
    }
}
