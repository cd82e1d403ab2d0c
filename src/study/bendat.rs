//! The Bendat and Piersol error figures the paper quotes (bias 0.003, random 0.10 for one signal,
//! 0.118 for two, "for the signal of 1024 points ... number of averaging 256"), recomputed for
//! each record length, number of averages and bandwidth convention that could be meant, so the
//! reader sees which reproduces which figure.
//!
//! Formulas (Bendat and Piersol, Random Data, Table 9.6; the spectral library's
//! [`crate::spectral::estimates`]): PSD random error `1/sqrt(nd)`, cross-spectrum magnitude
//! `1/(|gamma| sqrt(nd))`, PSD bias at a resonance `(1/3)(Be/Br)^2`. Be is the analysis
//! bandwidth: `1/T` of a segment for a rectangular window (the bin spacing), `1.5 rate/nperseg`
//! for Hann. Overlapping Hann segments are correlated, so with 50 % overlap the effective
//! number of averages is below nd (Welch 1967):
//! `nd_eff = nd / (1 + 2 sum_j (1 - j/nd) rho_j)`, `rho_j = (sum w[n] w[n + j step])^2 /
//! (sum w^2)^2`.

use super::tables::{col, Cell, Format, Table};
use crate::spectral::estimates::{hann_noise_bandwidth, psd_bias_error, random_errors};
use crate::spectral::welch::hann_periodic;

/// The paper's quoted figures.
pub const PAPER_BIAS: f64 = 0.003;
pub const PAPER_RANDOM_PSD: f64 = 0.10;
pub const PAPER_RANDOM_CSD: f64 = 0.118;
/// The paper's "number of averaging".
pub const PAPER_AVERAGES: usize = 256;
/// Coherence and half-power bandwidth with which seed-findings.md reproduces 0.118 and 0.003.
pub const SEED_GAMMA2: f64 = 0.72;
pub const SEED_BR_HZ: f64 = 1.03;

/// The window of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Window {
    /// Be = 1/T of a segment (the bin spacing).
    Rectangular,
    /// Be = 1.5 rate/nperseg.
    Hann,
}

/// One way of reading the paper's error statement.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    pub label: String,
    /// Samples of the record.
    pub samples: usize,
    pub nperseg: usize,
    pub overlap: f64,
    pub window: Window,
    pub rate_hz: f64,
    /// Half-power bandwidth of the resonance and where it comes from.
    pub br_hz: Option<f64>,
    pub br_source: String,
    /// Coherence used for the cross-spectrum error and where it comes from.
    pub gamma2: Option<f64>,
    pub gamma2_source: String,
}

/// The figures of a case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Figures {
    pub averages: usize,
    pub effective_averages: f64,
    pub be_hz: f64,
    pub psd_random: f64,
    pub psd_random_effective: f64,
    pub csd_random: Option<f64>,
    pub bias: Option<f64>,
}

/// Segments of `nperseg` with `overlap` in `samples` (as Welch and scipy count them).
pub fn averages(samples: usize, nperseg: usize, overlap: f64) -> usize {
    crate::spectral::WelchSettings { nperseg, overlap }.segments(samples)
}

/// The effective number of averages of `nd` Hann segments of `nperseg` with `overlap`
/// (Welch 1967); `nd` for no overlap.
pub fn effective_averages(nd: usize, nperseg: usize, overlap: f64, window: Window) -> f64 {
    let settings = crate::spectral::WelchSettings { nperseg, overlap };
    let step = settings.step();
    if nd == 0 || step >= nperseg {
        return nd as f64;
    }
    let w = match window {
        Window::Hann => hann_periodic(nperseg),
        Window::Rectangular => vec![1.0; nperseg],
    };
    let energy: f64 = w.iter().map(|v| v * v).sum();
    let mut factor = 1.0;
    for j in 1..nd {
        let shift = j * step;
        if shift >= nperseg {
            break;
        }
        let c: f64 = (0..nperseg - shift).map(|n| w[n] * w[n + shift]).sum();
        factor += 2.0 * (1.0 - j as f64 / nd as f64) * (c / energy).powi(2);
    }
    nd as f64 / factor
}

impl Case {
    /// The analysis bandwidth Be \[Hz\].
    pub fn be_hz(&self) -> f64 {
        match self.window {
            Window::Rectangular => self.rate_hz / self.nperseg as f64,
            Window::Hann => hann_noise_bandwidth(self.rate_hz, self.nperseg),
        }
    }

    /// The error figures.
    pub fn figures(&self) -> Figures {
        let nd = averages(self.samples, self.nperseg, self.overlap);
        let eff = effective_averages(nd, self.nperseg, self.overlap, self.window);
        let errors = random_errors(&[self.gamma2], nd);
        let be = self.be_hz();
        Figures {
            averages: nd,
            effective_averages: eff,
            be_hz: be,
            psd_random: errors.psd[0].unwrap_or(f64::NAN),
            psd_random_effective: 1.0 / eff.sqrt(),
            csd_random: errors.csd[0],
            bias: self.br_hz.and_then(|br| psd_bias_error(be, br)),
        }
    }
}

/// Which quoted figures a case reproduces at the paper's precision.
pub fn reproduces(f: &Figures) -> Vec<&'static str> {
    let mut out = Vec::new();
    if (f.psd_random - PAPER_RANDOM_PSD).abs() < 0.005 {
        out.push("0.10");
    }
    if f.csd_random
        .is_some_and(|e| (e - PAPER_RANDOM_CSD).abs() < 0.0005)
    {
        out.push("0.118");
    }
    if f.bias.is_some_and(|b| (b - PAPER_BIAS).abs() < 0.0005) {
        out.push("0.003");
    }
    out
}

/// What was measured and enters the cases.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    pub rate_hz: f64,
    pub short_samples: usize,
    pub long_samples: usize,
    /// Half-power bandwidth of the body peak in the long record (plausible, group 1).
    pub br_long_hz: Option<f64>,
    /// Coherence at the body peak, long record, and at the same frequency in the short record.
    pub gamma2_long: Option<f64>,
    pub gamma2_short: Option<f64>,
}

/// The cases of the error table.
pub fn cases(m: &Measured) -> Vec<Case> {
    let short = m.short_samples;
    let measured_br = "measured: body peak, long record";
    let mut cases = vec![
        Case {
            label: "paper's words taken literally: 1024 points, 256 averages".into(),
            samples: short,
            nperseg: short / PAPER_AVERAGES,
            overlap: 0.0,
            window: Window::Rectangular,
            rate_hz: m.rate_hz,
            br_hz: m.br_long_hz,
            br_source: measured_br.into(),
            gamma2: Some(SEED_GAMMA2),
            gamma2_source: "0.72 (seed findings, docs/model.md)".into(),
        },
        Case {
            label: "paper's record as analysed here: 1024 points, nperseg 256".into(),
            samples: short,
            nperseg: 256,
            overlap: 0.5,
            window: Window::Hann,
            rate_hz: m.rate_hz,
            br_hz: m.br_long_hz,
            br_source: measured_br.into(),
            gamma2: m.gamma2_short,
            gamma2_source: "measured: short record at the body peak".into(),
        },
    ];
    let hundred = 100 * 1024;
    for (window, br, br_source, gamma2, gamma2_source) in [
        (
            Window::Rectangular,
            Some(SEED_BR_HZ),
            "1.03 Hz (seed findings, docs/model.md)".to_string(),
            Some(SEED_GAMMA2),
            "0.72 (seed findings, docs/model.md)".to_string(),
        ),
        (
            Window::Hann,
            Some(SEED_BR_HZ),
            "1.03 Hz (seed findings, docs/model.md)".to_string(),
            Some(SEED_GAMMA2),
            "0.72 (seed findings, docs/model.md)".to_string(),
        ),
        (
            Window::Rectangular,
            m.br_long_hz,
            measured_br.to_string(),
            m.gamma2_long,
            "measured: long record at the body peak".to_string(),
        ),
    ] {
        cases.push(Case {
            label: "100 blocks of 1024 points, no overlap".into(),
            samples: hundred,
            nperseg: 1024,
            overlap: 0.0,
            window,
            rate_hz: m.rate_hz,
            br_hz: br,
            br_source,
            gamma2,
            gamma2_source,
        });
    }
    cases.push(Case {
        label: "this study's long record: nperseg 1024, overlap 0.5".into(),
        samples: m.long_samples,
        nperseg: 1024,
        overlap: 0.5,
        window: Window::Hann,
        rate_hz: m.rate_hz,
        br_hz: m.br_long_hz,
        br_source: measured_br.into(),
        gamma2: m.gamma2_long,
        gamma2_source: "measured: long record at the body peak".into(),
    });
    cases
}

/// The error table (`tables/errors`), the paper's quoted figures first.
pub fn error_table(m: &Measured) -> Table {
    let mut t = Table::new(
        "errors",
        "Bendat and Piersol normalized errors: the paper's figures and what reproduces them",
        vec![
            col("case", "case", "", Format::Int),
            col("samples", "samples", "", Format::Int),
            col("nperseg", "nperseg", "", Format::Int),
            col("overlap", "overlap", "", Format::Fixed(1)),
            col("averages", "nd", "", Format::Int),
            col("window", "window (Be)", "", Format::Int),
            col("be_hz", "Be", "Hz", Format::Sig(3)),
            col("br_hz", "Br", "Hz", Format::Fixed(3)),
            col("br_source", "Br from", "", Format::Int),
            col("gamma2", "γ²", "", Format::Fixed(3)),
            col("gamma2_source", "γ² from", "", Format::Int),
            col("psd_random", "PSD random 1/√nd", "", Format::Sig(3)),
            col(
                "psd_random_effective",
                "PSD random, overlap-corrected",
                "",
                Format::Sig(3),
            ),
            col(
                "csd_random",
                "cross-spectrum random 1/(|γ|√nd)",
                "",
                Format::Sig(3),
            ),
            col("bias", "PSD bias (1/3)(Be/Br)²", "", Format::Sig(2)),
            col("reproduces", "reproduces the paper's", "", Format::Int),
        ],
    );
    t.push(vec![
        Cell::text("the paper, as quoted"),
        Cell::Num(1024.0),
        Cell::Missing("not stated".into()),
        Cell::Missing("not stated".into()),
        Cell::Num(PAPER_AVERAGES as f64),
        Cell::Missing("not stated".into()),
        Cell::Missing("not stated".into()),
        Cell::Missing("not stated".into()),
        Cell::text(""),
        Cell::Missing("not stated".into()),
        Cell::text(""),
        Cell::Num(PAPER_RANDOM_PSD),
        Cell::Missing("not stated".into()),
        Cell::Num(PAPER_RANDOM_CSD),
        Cell::Num(PAPER_BIAS),
        Cell::text("(quoted)"),
    ]);
    for case in cases(m) {
        let f = case.figures();
        let matched = reproduces(&f);
        t.push(vec![
            Cell::text(&case.label),
            Cell::Num(case.samples as f64),
            Cell::Num(case.nperseg as f64),
            Cell::Num(case.overlap),
            Cell::Num(f.averages as f64),
            Cell::text(match case.window {
                Window::Rectangular => "rectangular (1/T)",
                Window::Hann => "Hann (1.5 rate/nperseg)",
            }),
            Cell::Num(f.be_hz),
            Cell::maybe(case.br_hz, "not measured"),
            Cell::text(&case.br_source),
            Cell::maybe(case.gamma2, "not measured"),
            Cell::text(&case.gamma2_source),
            Cell::Num(f.psd_random),
            Cell::Num(f.psd_random_effective),
            Cell::maybe(f.csd_random, "not measured"),
            Cell::maybe(f.bias, "not measured"),
            Cell::text(if matched.is_empty() {
                "none".to_string()
            } else {
                matched.join(", ")
            }),
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seed_case(window: Window) -> Case {
        Case {
            label: "100 blocks".into(),
            samples: 102_400,
            nperseg: 1024,
            overlap: 0.0,
            window,
            rate_hz: 100.0,
            br_hz: Some(SEED_BR_HZ),
            br_source: String::new(),
            gamma2: Some(SEED_GAMMA2),
            gamma2_source: String::new(),
        }
    }

    #[test]
    fn hundred_blocks_reproduce_the_papers_three_figures() {
        let f = seed_case(Window::Rectangular).figures();
        assert_eq!(f.averages, 100);
        assert!((f.psd_random - 0.10).abs() < 1e-12);
        assert!((f.csd_random.unwrap() - 0.118).abs() < 5e-4);
        assert!((f.bias.unwrap() - 0.003).abs() < 1e-4);
        assert_eq!(reproduces(&f), ["0.10", "0.118", "0.003"]);
        // No overlap: nothing to correct.
        assert_eq!(f.effective_averages, 100.0);
        // Hann's wider bandwidth: 0.0067, no longer the paper's bias.
        let f = seed_case(Window::Hann).figures();
        assert!((f.bias.unwrap() - 0.0067).abs() < 1e-4);
        assert_eq!(reproduces(&f), ["0.10", "0.118"]);
    }

    #[test]
    fn the_papers_record_gives_seven_averages_and_about_039() {
        let m = Measured {
            rate_hz: 100.0,
            short_samples: 1024,
            long_samples: 102_400,
            br_long_hz: Some(1.0),
            gamma2_long: Some(0.99),
            gamma2_short: Some(0.9),
        };
        let c = cases(&m);
        let literal = c[0].figures();
        assert_eq!((c[0].nperseg, literal.averages), (4, 256));
        assert!((literal.psd_random - 0.0625).abs() < 1e-12);
        let short = c[1].figures();
        assert_eq!(short.averages, 7);
        assert!((short.psd_random - 1.0 / 7f64.sqrt()).abs() < 1e-12);
        // 50 % overlapped Hann: rho_1 = (1/6)^2 ... the effective error is about 0.39.
        assert!(
            (short.psd_random_effective - 0.387).abs() < 0.002,
            "{short:?}"
        );
        let long = c.last().unwrap().figures();
        assert_eq!(long.averages, 199);
        let t = error_table(&m);
        assert_eq!(t.rows.len(), 1 + c.len());
        assert_eq!(
            t.lookup("case", "the paper, as quoted", "psd_random"),
            Some(&Cell::Num(0.10))
        );
    }
}
