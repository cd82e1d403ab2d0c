//! The one spectral core: Welch's averaged, modified periodogram, exactly as scipy.signal
//! computes it with `window='hann'` (periodic), `detrend='constant'`, `scaling='density'`,
//! `return_onesided=True`, `average='mean'`, `nfft = nperseg`, no padding and no boundary
//! extension.
//!
//! For a series of `n` samples at `rate` Hz, segment `s` covers samples `s * step ..
//! s * step + nperseg` with `step = nperseg - noverlap` and `noverlap = floor(overlap * nperseg)`;
//! there are `nd = (n - noverlap) / step` segments (integer division; the tail that does not fill
//! a segment is not used). Each segment has its own mean removed, is multiplied by the periodic
//! Hann window `w[j] = 0.5 + 0.5 cos(2 pi j / nperseg - pi)` and transformed with a real FFT of
//! length `nperseg` (`X`, `Y`: `nperseg / 2 + 1` bins, unnormalized). Per bin `k`:
//!
//! `Gxy[k] = c[k] / (rate * sum(w^2)) * mean over segments of conj(X[k]) * Y[k]`
//!
//! with `c[k] = 2` except `c[0] = 1` and, for even `nperseg`, `c[nperseg / 2] = 1` (one-sided
//! density in unit^2/Hz); `Gxx`, `Gyy` are the same with `|X|^2`, `|Y|^2`. The frequencies are
//! `k * rate / nperseg` (numpy's `rfftfreq`).
//!
//! Invariants of [`Welch`]: the FFT is planned once for `nperseg`; the window, the segment buffer,
//! both spectrum buffers and the FFT scratch are allocated once in [`Welch::new`] and reused for
//! every segment of every call (no allocation per segment).

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};

use super::SpectraError;

/// A complex spectral value.
pub type Complex64 = Complex<f64>;

/// The one window of the core, by scipy's name: the periodic Hann window.
pub const WINDOW: &str = "hann";

/// Segmenting settings of Welch's method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WelchSettings {
    /// Samples per segment (also the FFT length), at least 2.
    pub nperseg: usize,
    /// Overlap of consecutive segments as a fraction of `nperseg`, in `[0, 1)`.
    pub overlap: f64,
}

impl Default for WelchSettings {
    fn default() -> Self {
        Self {
            nperseg: 256,
            overlap: 0.5,
        }
    }
}

impl WelchSettings {
    /// Overlapping samples, `floor(overlap * nperseg)` (scipy's `noverlap`).
    pub fn noverlap(&self) -> usize {
        (self.overlap * self.nperseg as f64).floor() as usize
    }

    /// Samples between the starts of consecutive segments.
    pub fn step(&self) -> usize {
        self.nperseg - self.noverlap()
    }

    /// Number of frequency bins of the one-sided spectrum, `nperseg / 2 + 1`.
    pub fn bins(&self) -> usize {
        self.nperseg / 2 + 1
    }

    /// Number of segments (averages) for a series of `n` samples: 0 if `n < nperseg`.
    pub fn segments(&self, n: usize) -> usize {
        if n < self.nperseg {
            0
        } else {
            (n - self.noverlap()) / self.step()
        }
    }

    /// The settings of scipy.signal's arguments (`welch`, `csd`, `coherence`): `nperseg`,
    /// `noverlap` in samples (`None`: `nperseg // 2`, scipy's default) and the window's name,
    /// which must be [`WINDOW`] (the only window of the core). The overlap fraction is chosen so
    /// that [`noverlap`](Self::noverlap) gives back exactly `noverlap`.
    pub fn scipy(
        nperseg: usize,
        noverlap: Option<usize>,
        window: &str,
    ) -> Result<Self, SpectraError> {
        if window != WINDOW {
            return Err(SpectraError::Settings(format!(
                "window: unknown window {} (the spectral core has only {WINDOW:?}, the periodic Hann window)",
                crate::timeseries::quote(window)
            )));
        }
        let noverlap = noverlap.unwrap_or(nperseg / 2);
        if noverlap >= nperseg {
            return Err(SpectraError::Settings(format!(
                "noverlap must be less than nperseg, got noverlap = {noverlap}, nperseg = {nperseg}"
            )));
        }
        let mut settings = Self {
            nperseg,
            overlap: noverlap as f64 / nperseg as f64,
        };
        // The quotient may round below noverlap / nperseg: one ulp up restores the floor.
        if settings.noverlap() < noverlap {
            settings.overlap = settings.overlap.next_up();
        }
        settings.validate()?;
        debug_assert_eq!(settings.noverlap(), noverlap);
        Ok(settings)
    }

    /// Checks `2 <= nperseg <=` [`MAX_NPERSEG`] and `0 <= overlap < 1`.
    pub fn validate(&self) -> Result<(), SpectraError> {
        if self.nperseg < 2 {
            return Err(SpectraError::Settings(format!(
                "nperseg must be at least 2, got {}",
                self.nperseg
            )));
        }
        if self.nperseg > MAX_NPERSEG {
            return Err(SpectraError::Settings(format!(
                "nperseg must be at most {MAX_NPERSEG} (2^22 samples), got {}",
                self.nperseg
            )));
        }
        if !(self.overlap.is_finite() && (0.0..1.0).contains(&self.overlap)) {
            return Err(SpectraError::Settings(format!(
                "overlap must be a fraction in [0, 1), got {}",
                self.overlap
            )));
        }
        Ok(())
    }
}

/// The error of a series of `samples` samples shorter than one segment of `nperseg`.
fn shorter_than_a_segment(samples: usize, nperseg: usize) -> Result<(), SpectraError> {
    if samples < nperseg {
        return Err(SpectraError::Settings(format!(
            "the series has {samples} samples, fewer than one segment (nperseg = {nperseg})"
        )));
    }
    Ok(())
}

/// The longest segment the core plans an FFT for: 2^22 samples (35 minutes at 2 kHz), whose
/// window, buffers and spectra take about 200 MB. A longer one is refused before anything is
/// allocated.
pub const MAX_NPERSEG: usize = 1 << 22;

/// Averaged one-sided auto and cross spectral densities of an input `x` and an output `y`.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossSpectra {
    /// Bin frequencies \[Hz\], `k * rate / nperseg`.
    pub frequency_hz: Vec<f64>,
    /// Input auto spectral density Gxx [unit_x^2/Hz].
    pub gxx: Vec<f64>,
    /// Output auto spectral density Gyy [unit_y^2/Hz].
    pub gyy: Vec<f64>,
    /// Cross spectral density Gxy = conj(X) Y (scipy's `csd(x, y)`) [unit_x unit_y/Hz].
    pub gxy: Vec<Complex64>,
    /// Number of averaged segments nd.
    pub averages: usize,
}

/// Averaged one-sided auto spectral density of one signal (scipy's `welch`).
#[derive(Debug, Clone, PartialEq)]
pub struct AutoSpectrum {
    /// Bin frequencies \[Hz\].
    pub frequency_hz: Vec<f64>,
    /// Auto spectral density [unit^2/Hz].
    pub gxx: Vec<f64>,
    /// Number of averaged segments nd.
    pub averages: usize,
}

/// Welch's method for one segment length and sampling rate: plan and buffers made once, reused
/// for every segment and every call.
pub struct Welch {
    settings: WelchSettings,
    rate_hz: f64,
    window: Vec<f64>,
    /// Density scale `1 / (rate * sum(w^2))` times the one-sided factor, per bin.
    bin_scale: Vec<f64>,
    fft: Arc<dyn RealToComplex<f64>>,
    segment: Vec<f64>,
    spectrum_x: Vec<Complex64>,
    spectrum_y: Vec<Complex64>,
    scratch: Vec<Complex64>,
}

impl Welch {
    /// [`Welch::new`] for a series of `samples` samples: refused, before the FFT is planned and
    /// the buffers allocated, when the series is shorter than one segment.
    pub fn for_series(
        settings: WelchSettings,
        rate_hz: f64,
        samples: usize,
    ) -> Result<Self, SpectraError> {
        settings.validate()?;
        shorter_than_a_segment(samples, settings.nperseg)?;
        Self::new(settings, rate_hz)
    }

    /// Plans the FFT and allocates the buffers for `settings` at `rate_hz` samples per second.
    pub fn new(settings: WelchSettings, rate_hz: f64) -> Result<Self, SpectraError> {
        settings.validate()?;
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(SpectraError::Settings(format!(
                "the sampling rate must be positive and finite, got {rate_hz} Hz"
            )));
        }
        let n = settings.nperseg;
        let window = hann_periodic(n);
        let scale = 1.0 / (rate_hz * window.iter().map(|w| w * w).sum::<f64>());
        let bins = settings.bins();
        // Bins 1.. are doubled, except the Nyquist bin of an even length.
        let doubled_end = if n.is_multiple_of(2) { bins - 1 } else { bins };
        let bin_scale = (0..bins)
            .map(|k| {
                if (1..doubled_end).contains(&k) {
                    2.0 * scale
                } else {
                    scale
                }
            })
            .collect();
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
        let scratch = fft.make_scratch_vec();
        Ok(Self {
            settings,
            rate_hz,
            window,
            bin_scale,
            segment: fft.make_input_vec(),
            spectrum_x: fft.make_output_vec(),
            spectrum_y: fft.make_output_vec(),
            scratch,
            fft,
        })
    }

    /// The settings this estimator was made for.
    pub fn settings(&self) -> WelchSettings {
        self.settings
    }

    /// The sampling rate \[Hz\].
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The periodic Hann window of length `nperseg`.
    pub fn window(&self) -> &[f64] {
        &self.window
    }

    /// Bin frequencies `k * rate / nperseg`, computed as numpy's `rfftfreq(nperseg, 1 / rate)`.
    pub fn frequencies(&self) -> Vec<f64> {
        let val = 1.0 / (self.settings.nperseg as f64 * (1.0 / self.rate_hz));
        (0..self.settings.bins()).map(|k| k as f64 * val).collect()
    }

    /// Gxx, Gyy and Gxy of an input `x` and an output `y` of equal length.
    pub fn cross(&mut self, x: &[f64], y: &[f64]) -> Result<CrossSpectra, SpectraError> {
        if x.len() != y.len() {
            return Err(SpectraError::Settings(format!(
                "input and output differ in length ({} and {} samples)",
                x.len(),
                y.len()
            )));
        }
        let bins = self.settings.bins();
        let (mut gxx, mut gyy) = (vec![0.0; bins], vec![0.0; bins]);
        let mut gxy = vec![Complex64::new(0.0, 0.0); bins];
        let averages = self.core(x, Some((y, &mut gyy, &mut gxy)), &mut gxx)?;
        Ok(CrossSpectra {
            frequency_hz: self.frequencies(),
            gxx,
            gyy,
            gxy,
            averages,
        })
    }

    /// The auto spectral density of one signal (the same core, without a second signal).
    pub fn auto(&mut self, x: &[f64]) -> Result<AutoSpectrum, SpectraError> {
        let mut gxx = vec![0.0; self.settings.bins()];
        let averages = self.core(x, None, &mut gxx)?;
        Ok(AutoSpectrum {
            frequency_hz: self.frequencies(),
            gxx,
            averages,
        })
    }

    /// The core behind every estimator: segments, mean removal, window, FFT, accumulation of
    /// |X|^2 (and |Y|^2, conj(X) Y when `y` is given), then the mean and the density scaling.
    /// Returns the number of segments.
    fn core(
        &mut self,
        x: &[f64],
        mut y: Option<(&[f64], &mut [f64], &mut [Complex64])>,
        gxx: &mut [f64],
    ) -> Result<usize, SpectraError> {
        let s = self.settings;
        shorter_than_a_segment(x.len(), s.nperseg)?;
        let nd = s.segments(x.len());
        let fft = self.fft.as_ref();
        for seg in 0..nd {
            let range = seg * s.step()..seg * s.step() + s.nperseg;
            transform(
                fft,
                &self.window,
                &x[range.clone()],
                &mut self.segment,
                &mut self.spectrum_x,
                &mut self.scratch,
            );
            match y.as_mut() {
                None => {
                    for (g, xk) in gxx.iter_mut().zip(&self.spectrum_x) {
                        *g += xk.re * xk.re + xk.im * xk.im;
                    }
                }
                Some((y, gyy, gxy)) => {
                    transform(
                        fft,
                        &self.window,
                        &y[range],
                        &mut self.segment,
                        &mut self.spectrum_y,
                        &mut self.scratch,
                    );
                    for k in 0..self.spectrum_x.len() {
                        let (xk, yk) = (self.spectrum_x[k], self.spectrum_y[k]);
                        gxx[k] += xk.re * xk.re + xk.im * xk.im;
                        gyy[k] += yk.re * yk.re + yk.im * yk.im;
                        gxy[k] += xk.conj() * yk;
                    }
                }
            }
        }
        let inv_nd = 1.0 / nd as f64;
        for (k, g) in gxx.iter_mut().enumerate() {
            *g *= self.bin_scale[k] * inv_nd;
        }
        if let Some((_, gyy, gxy)) = y {
            for k in 0..gyy.len() {
                gyy[k] *= self.bin_scale[k] * inv_nd;
                gxy[k] *= self.bin_scale[k] * inv_nd;
            }
        }
        Ok(nd)
    }
}

/// One segment: mean removed, windowed, into `segment`, transformed into `out`.
fn transform(
    fft: &dyn RealToComplex<f64>,
    window: &[f64],
    data: &[f64],
    segment: &mut [f64],
    out: &mut [Complex64],
    scratch: &mut [Complex64],
) {
    let mean = data.iter().sum::<f64>() / data.len() as f64;
    for ((s, d), w) in segment.iter_mut().zip(data).zip(window) {
        *s = (d - mean) * w;
    }
    fft.process_with_scratch(segment, out, scratch)
        .expect("buffer lengths fixed at planning");
}

/// The periodic ("DFT-even") Hann window of length `n`, as scipy's `get_window('hann', n)`:
/// `0.5 + 0.5 cos(j * (2 pi / n) - pi)`.
pub fn hann_periodic(n: usize) -> Vec<f64> {
    use std::f64::consts::PI;
    let step = 2.0 * PI / n as f64;
    (0..n)
        .map(|j| 0.5 + 0.5 * (j as f64 * step - PI).cos())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectral::testutil::white_noise;
    use std::f64::consts::PI;

    fn welch(nperseg: usize, overlap: f64, rate: f64) -> Welch {
        Welch::new(WelchSettings { nperseg, overlap }, rate).unwrap()
    }

    #[test]
    fn hann_window_is_periodic() {
        let w = hann_periodic(8);
        assert_eq!(w[0], 0.0);
        assert!((w[4] - 1.0).abs() < 1e-15);
        assert!((w[2] - 0.5).abs() < 1e-15 && (w[6] - 0.5).abs() < 1e-15);
        for n in [7, 64, 255, 256] {
            let s2: f64 = hann_periodic(n).iter().map(|w| w * w).sum();
            assert!((s2 - 3.0 * n as f64 / 8.0).abs() < 1e-9, "{n}: {s2}");
        }
    }

    #[test]
    fn a_segment_past_the_limit_or_the_series_is_refused_before_the_fft_is_planned() {
        let at = WelchSettings::scipy(MAX_NPERSEG, None, WINDOW).unwrap();
        assert_eq!(at.nperseg, MAX_NPERSEG);
        let past = WelchSettings::scipy(MAX_NPERSEG + 1, None, WINDOW).unwrap_err();
        assert!(past.to_string().contains("at most 4194304"), "{past}");
        let s = WelchSettings::scipy(64, None, WINDOW).unwrap();
        let short = Welch::for_series(s, 100.0, 63).err().unwrap().to_string();
        assert!(
            short.contains("63 samples, fewer than one segment"),
            "{short}"
        );
        assert!(Welch::for_series(s, 100.0, 64).is_ok());
    }

    #[test]
    fn segment_count_follows_scipy() {
        let s = WelchSettings {
            nperseg: 255,
            overlap: 0.5,
        };
        assert_eq!((s.noverlap(), s.step(), s.bins()), (127, 128, 128));
        assert_eq!(s.segments(254), 0);
        assert_eq!(s.segments(255), 1);
        assert_eq!(s.segments(382), 1);
        assert_eq!(s.segments(383), 2);
        let s = WelchSettings {
            nperseg: 256,
            overlap: 0.0,
        };
        assert_eq!(s.segments(1024), 4);
        assert_eq!(s.segments(1023), 3);
    }

    #[test]
    fn white_noise_density_integrates_to_the_variance() {
        let rate = 100.0;
        let x = white_noise(200_000, 1);
        let spec = welch(256, 0.5, rate).auto(&x).unwrap();
        let df = rate / 256.0;
        let power: f64 = spec.gxx.iter().sum::<f64>() * df;
        assert!((power - 1.0).abs() < 0.02, "{power}");
        // A flat level 2 sigma^2 / rate.
        let mid = spec.gxx[10..118].iter().sum::<f64>() / 108.0;
        assert!((mid - 2.0 / rate).abs() < 0.01 * 2.0 / rate, "{mid}");
        assert_eq!(spec.averages, (200_000 - 128) / 128);
    }

    #[test]
    fn sine_power_appears_at_its_frequency() {
        let (rate, n) = (64.0, 64 * 50);
        let amplitude = 3.0;
        // 5 Hz: bin 20 of nperseg 256 at 64 Hz.
        let x: Vec<f64> = (0..n)
            .map(|i| amplitude * (2.0 * PI * 5.0 * i as f64 / rate).sin())
            .collect();
        let mut w = welch(256, 0.5, rate);
        let spec = w.auto(&x).unwrap();
        let peak = (0..spec.gxx.len())
            .max_by(|&a, &b| spec.gxx[a].total_cmp(&spec.gxx[b]))
            .unwrap();
        assert_eq!(spec.frequency_hz[peak], 5.0);
        let power: f64 = spec.gxx.iter().sum::<f64>() * rate / 256.0;
        assert!(
            (power - amplitude * amplitude / 2.0).abs() < 1e-9,
            "{power}"
        );
    }

    #[test]
    fn cross_spectrum_is_conj_x_times_y() {
        // y is x delayed by d samples: Gxy = Gxx exp(-i 2 pi f d / rate), a lagging phase.
        let (rate, d) = (100.0, 3);
        let x = white_noise(100_000, 2);
        let y: Vec<f64> = (0..x.len())
            .map(|i| if i >= d { x[i - d] } else { 0.0 })
            .collect();
        let mut w = welch(256, 0.5, rate);
        let s = w.cross(&x, &y).unwrap();
        for k in 1..20 {
            let expected = -2.0 * PI * s.frequency_hz[k] * d as f64 / rate;
            let phase = s.gxy[k].arg();
            assert!(
                (phase - expected).abs() < 0.05,
                "bin {k}: {phase} vs {expected}"
            );
        }
        // The auto spectra of the core's cross path equal the auto path.
        let a = w.auto(&x).unwrap();
        assert_eq!(a.gxx, s.gxx);
        // y = x: Gxy is Gxx, real.
        let same = w.cross(&x, &x).unwrap();
        for k in 0..same.gxx.len() {
            assert_eq!(same.gxy[k].re, same.gxx[k]);
            assert_eq!(same.gxy[k].im, 0.0);
        }
    }

    #[test]
    fn odd_segment_lengths_double_every_bin_but_dc() {
        let rate = 10.0;
        let x = white_noise(10_000, 3);
        for nperseg in [63, 64] {
            let mut w = welch(nperseg, 0.5, rate);
            let s = w.auto(&x).unwrap();
            assert_eq!(s.gxx.len(), nperseg / 2 + 1);
            let last = *s.frequency_hz.last().unwrap();
            assert!(last <= rate / 2.0 && last > rate / 2.0 - rate / nperseg as f64);
            let power: f64 = s.gxx.iter().sum::<f64>() * rate / nperseg as f64;
            assert!((power - 1.0).abs() < 0.05, "{nperseg}: {power}");
        }
    }

    #[test]
    fn scipy_arguments_give_back_their_noverlap() {
        for nperseg in 2..600 {
            for noverlap in 0..nperseg {
                let s = WelchSettings::scipy(nperseg, Some(noverlap), "hann").unwrap();
                assert_eq!(s.noverlap(), noverlap, "nperseg {nperseg}");
            }
            let s = WelchSettings::scipy(nperseg, None, "hann").unwrap();
            assert_eq!(s.noverlap(), nperseg / 2);
        }
        assert!(WelchSettings::scipy(256, Some(256), "hann").is_err());
        assert!(WelchSettings::scipy(1, None, "hann").is_err());
        let e = WelchSettings::scipy(256, None, "hamming").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("window: unknown window 'hamming'"),
            "{e}"
        );
    }

    #[test]
    fn rejects_bad_settings_and_short_series() {
        assert!(Welch::new(
            WelchSettings {
                nperseg: 1,
                overlap: 0.5
            },
            1.0
        )
        .is_err());
        for overlap in [1.0, -0.1, f64::NAN] {
            assert!(Welch::new(
                WelchSettings {
                    nperseg: 8,
                    overlap
                },
                1.0
            )
            .is_err());
        }
        assert!(Welch::new(WelchSettings::default(), 0.0).is_err());
        let mut w = welch(8, 0.5, 1.0);
        let e = w.auto(&[0.0; 7]).unwrap_err().to_string();
        assert!(e.contains("7 samples") && e.contains("nperseg = 8"), "{e}");
        assert!(w.cross(&[0.0; 8], &[0.0; 9]).is_err());
    }
}
