//! Spectral post-processing of a time series (`qcar spectra`, `../shared/spec/spectra.md`): auto
//! and cross spectra, ordinary coherence, the H1 and H2 transfer-function estimates, the
//! normalized cross-correlation, resonance peaks and the Bendat and Piersol statistical errors.
//!
//! The layout follows scipy.signal's `_spectral_helper` pattern: one core, [`welch::Welch`],
//! does the segmenting, mean removal, windowing, FFT and density scaling and returns the averaged
//! Gxx, Gyy and Gxy with the number of averages; everything else is a small function of that
//! result:
//! - [`estimates`]: coherence, H1 (magnitude, unwrapped phase), H2, random and bias errors;
//! - [`peaks`]: resonance peaks of |H1| (prominence rule, half-power bandwidth, damping);
//! - [`xcorr`]: the biased normalized cross-correlation (FFT based for long signals);
//! - [`report`]: the CSV reader, `spectra.json` / `spectra.csv`, and the entry point [`run`];
//! - [`plot`]: the PNG figures; [`cli`]: the `qcar spectra` arguments.
//!
//! Conventions are scipy's (`scaling='density'`, `detrend='constant'`, `return_onesided=True`,
//! `average='mean'`, periodic Hann window, `noverlap = floor(overlap * nperseg)`), including the
//! cross spectrum `Gxy = conj(X) Y`, so that H1 = Gxy / Gxx has a negative phase for an output
//! that lags the input.

pub mod cli;
pub mod estimates;
pub mod peaks;
pub mod plot;
pub mod report;
pub mod welch;
pub mod xcorr;

pub use report::{run, SpectraOptions, SpectraSummary};
pub use welch::{CrossSpectra, Welch, WelchSettings, MAX_NPERSEG};

/// Everything that can go wrong in the spectral post-processing. Each message is one line and,
/// for input files, names the file, the line and the column.
#[derive(Debug, thiserror::Error)]
pub enum SpectraError {
    /// A bad time-series file (unreadable, missing column, not a number, bad time axis).
    #[error("{0}")]
    Input(String),
    /// Estimator settings that cannot be used (segment length, overlap, lag range).
    #[error("{0}")]
    Settings(String),
    /// Rendering or writing the outputs failed (nothing was left in the output directory).
    #[error("{0}")]
    Output(String),
}

/// `x` (sampled at `rate` Hz, taken as periodic) through the complex frequency `response` \[Hz\],
/// in the frequency domain: the DC and Nyquist bins of the real result kept real.
pub fn filter_periodic(
    x: &[f64],
    rate: f64,
    response: impl Fn(f64) -> welch::Complex64,
) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return x.to_vec();
    }
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let forward = planner.plan_fft_forward(n);
    let inverse = planner.plan_fft_inverse(n);
    let mut input = x.to_vec();
    let mut spectrum = forward.make_output_vec();
    forward
        .process(&mut input, &mut spectrum)
        .expect("buffer lengths come from the plan");
    for (k, bin) in spectrum.iter_mut().enumerate() {
        *bin *= response(k as f64 * rate / n as f64) / n as f64;
    }
    spectrum[0].im = 0.0;
    if n.is_multiple_of(2) {
        let last = spectrum.len() - 1;
        spectrum[last].im = 0.0;
    }
    let mut out = inverse.make_output_vec();
    inverse
        .process(&mut spectrum, &mut out)
        .expect("buffer lengths come from the plan");
    out
}

/// Deterministic test signals shared by the unit tests of the spectral modules.
#[cfg(test)]
pub(crate) mod testutil {
    /// splitmix64: a small, well-mixed generator, enough for test noise.
    pub struct Rng(u64);

    impl Rng {
        pub fn new(seed: u64) -> Self {
            Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03)
        }

        pub fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }

        /// Uniform in (0, 1).
        pub fn uniform(&mut self) -> f64 {
            ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }

        /// Standard normal (Box-Muller).
        pub fn normal(&mut self) -> f64 {
            let (u, v) = (self.uniform(), self.uniform());
            (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
        }
    }

    /// `n` samples of zero-mean, unit-variance Gaussian white noise.
    pub fn white_noise(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = Rng::new(seed);
        (0..n).map(|_| rng.normal()).collect()
    }

    /// A second-order IIR filter (direct form I):
    /// `y[n] = b0 x[n] + b1 x[n-1] + b2 x[n-2] - a1 y[n-1] - a2 y[n-2]`.
    pub fn biquad(b: [f64; 3], a: [f64; 2], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        for n in 0..x.len() {
            let xm = |k: usize| if n >= k { x[n - k] } else { 0.0 };
            let ym = |y: &[f64], k: usize| if n >= k { y[n - k] } else { 0.0 };
            y[n] = b[0] * x[n] + b[1] * xm(1) + b[2] * xm(2) - a[0] * ym(&y, 1) - a[1] * ym(&y, 2);
        }
        y
    }
}
