//! The paper's claims, one by one, against what this model measures: confirmed, contradicted
//! (and why) or not testable. Every verdict is a rule over [`Measurements`] with its threshold
//! written here, and its text quotes the numbers it used; nothing is decided in advance.

use super::measure::key::*;
use super::measure::Measurements;
use super::tables::{col, Cell, Format, Table};

/// The linear copy's short-record dip counts as "as low" as the model's within this margin of
/// coherence: then the dip is estimator bias, not nonlinearity.
pub const BIAS_MARGIN: f64 = 0.05;
/// The paper's coherence range "0.65 - 1" is reproduced when the minimum is within this of 0.65.
pub const RANGE_TOLERANCE: f64 = 0.10;
/// A group difference counts when it exceeds this many standard deviations of the estimates.
pub const SIGMAS: f64 = 2.0;
/// The cross-correlation "decays towards zero" when its tail stays below this part of its peak.
pub const DECAY_RATIO: f64 = 0.25;
/// A resonance is "at approx." a frequency within this relative distance.
pub const FREQUENCY_TOLERANCE: f64 = 0.10;
/// Smallest body damping ratio of a car whose parameters are "well chosen" (passenger cars
/// are designed for about 0.2 to 0.4).
pub const MIN_PLAUSIBLE_DAMPING: f64 = 0.10;
/// Smallest change [%] that counts as an influence on comfort or forced vibration.
pub const MIN_CHANGE_PCT: f64 = 1.0;
/// Change of a_w [%] that counts as a strong influence on comfort.
pub const STRONG_CHANGE_PCT: f64 = 10.0;
/// An error figure "is" the paper's 0.10 within this.
pub const ERROR_TOLERANCE: f64 = 0.02;
/// A PSD random error above this is not "small" (20 % standard deviation).
pub const SMALL_ERROR: f64 = 0.20;
/// Smallest phase difference \[deg\] that counts.
pub const MIN_PHASE_DEG: f64 = 1.0;
/// The paper's figures.
pub const PAPER_COHERENCE_MIN: f64 = 0.65;
pub const PAPER_BODY_HZ: f64 = 2.5;
pub const PAPER_WHEEL_HZ: f64 = 7.5;
pub const PAPER_LOW_HZ: f64 = 0.1;

/// The three verdicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Label {
    Confirmed,
    Contradicted,
    NotTestable,
}

impl Label {
    pub fn text(self) -> &'static str {
        match self {
            Self::Confirmed => "confirmed",
            Self::Contradicted => "contradicted",
            Self::NotTestable => "not testable",
        }
    }
}

/// One claim and its verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// What the paper states.
    pub claim: &'static str,
    /// Where (figure or section).
    pub source: &'static str,
    pub label: Label,
    /// Why, with the measured numbers.
    pub evidence: String,
}

/// A number for the text: fixed decimals (two significant digits in exponent form where that
/// would show only zeros), "n/a" if missing.
fn fx(v: Option<f64>, decimals: usize) -> String {
    match v {
        None => "n/a".into(),
        Some(v) if v != 0.0 && v.abs() < 0.5 * 10f64.powi(-(decimals as i32)) => format!("{v:.1e}"),
        Some(v) => format!("{v:.decimals$}"),
    }
}

/// "rises" or "falls" with the change.
fn direction(change: f64) -> &'static str {
    if change >= 0.0 {
        "rises"
    } else {
        "falls"
    }
}

/// A change for the text, with its sign.
fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| "n/a".into(), |v| format!("{v:+.1} %"))
}

/// A testable claim's verdict: confirmed if the rule holds, else contradicted.
fn judged(claim: &'static str, source: &'static str, confirmed: bool, evidence: String) -> Verdict {
    let label = if confirmed {
        Label::Confirmed
    } else {
        Label::Contradicted
    };
    Verdict {
        claim,
        source,
        label,
        evidence,
    }
}

fn untestable(claim: &'static str, source: &'static str, what: &str) -> Verdict {
    Verdict {
        claim,
        source,
        label: Label::NotTestable,
        evidence: format!(
            "{what} could not be measured (a run failed or a peak was not resolved)."
        ),
    }
}

/// Every verdict, in the paper's order.
pub fn verdicts(m: &Measurements) -> Vec<Verdict> {
    vec![
        frequency_range(m),
        tanh_cubic(m),
        coherence_range(m),
        coherence_nonlinear(m),
        coherence_wear(m),
        xcorr_decay(m),
        xcorr_stationary(m),
        forced_vibration_wear(m),
        resonance_body(m),
        resonance_wheel(m),
        well_chosen(m),
        resonance_wear(m),
        amplitude_wear(m),
        phase_wear(m),
        error_figures(m),
        errors_small(m),
        comfort_wear(m),
        comfort_strong(m),
        comfort_worse(m),
    ]
}

fn frequency_range(m: &Measurements) -> Verdict {
    let claim = "1024 points at 0.01 s give reliable results within 0.1-50 Hz";
    let source = "Method";
    let (Some(low), Some(nyq), Some(cycles)) =
        (m.get(LOWEST_BIN_SHORT), m.get(NYQUIST), m.get(CYCLES_AT_01))
    else {
        return untestable(claim, source, "the short record's bins");
    };
    let confirmed = low <= PAPER_LOW_HZ * 1.5;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "With the averaging the paper needs, the lowest non-zero bin is {} Hz (256-point \
             segments) and bins are that far apart; the whole record holds {} cycles of 0.1 Hz; \
             50 Hz is the Nyquist frequency ({} Hz) itself, where the anti-aliasing margin is \
             zero.",
            fx(Some(low), 3),
            fx(Some(cycles), 2),
            fx(Some(nyq), 0)
        ),
    )
}

fn tanh_cubic(m: &Measurements) -> Verdict {
    let claim =
        "the cubic Maclaurin tanh (u - u³/3) is acceptable over the argument range -1.8..+1.8";
    let source = "eq. 5 text";
    let (Some(cubic), Some(tanh)) = (m.get(CUBIC_AT_18), m.get(TANH_AT_18)) else {
        return untestable(claim, source, "the formula");
    };
    let confirmed = (cubic - tanh).abs() <= 0.1 * tanh.abs();
    judged(
        claim,
        source,
        confirmed,
        format!(
            "At u = 1.8 the cubic gives {} against tanh {}: wrong in sign beyond u = sqrt(3). \
             In these runs the largest |u| = |d/(3 sigma_dz)| is {} for paper-table1 and {} for \
             plausible.",
            fx(Some(cubic), 3),
            fx(Some(tanh), 3),
            fx(m.get(TANH_ARG_PAPER), 2),
            fx(m.get(TANH_ARG_PLAUSIBLE), 2)
        ),
    )
}

fn coherence_range(m: &Measurements) -> Verdict {
    let claim = "the ordinary coherence varies within 0.65-1";
    let source = "Fig. 4";
    let Some(min) = m.get(COH_SHORT_FULL) else {
        return untestable(claim, source, "the short-record coherence");
    };
    let confirmed = (min - PAPER_COHERENCE_MIN).abs() <= RANGE_TOLERANCE;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "With the paper's record (1024 points, 256-point segments, {} averages) the minimum \
             coherence over 0.5-50 Hz is {} at {} Hz (plausible, group 1); the long record's \
             minimum in 0.5-5 Hz is {}.",
            fx(m.get(ND_SHORT), 0),
            fx(Some(min), 3),
            fx(m.get(COH_SHORT_FULL_HZ), 2),
            fx(m.get(COH_LONG_MODEL_LF), 3)
        ),
    )
}

fn coherence_nonlinear(m: &Measurements) -> Verdict {
    let claim = "the coherence below 1 indicates that the vehicle model is nonlinear";
    let source = "Fig. 4 text";
    let (Some(model), Some(linear)) = (m.get(COH_SHORT_MODEL), m.get(COH_SHORT_LINEAR)) else {
        return untestable(
            claim,
            source,
            "the coherence of the model or of its linear copy",
        );
    };
    let high = format!(
        "Genuine nonlinear coherence loss shows only in the long record above 10 Hz: minimum {} \
         at {} Hz for the model against {} for the linear copy.",
        fx(m.get(COH_LONG_MODEL_HF), 3),
        fx(m.get(COH_LONG_MODEL_HF_HZ), 1),
        fx(m.get(COH_LONG_LINEAR_HF), 3)
    );
    // As low as the model: the dip is the estimator's bias, not nonlinearity.
    let bias = linear <= model + BIAS_MARGIN;
    let evidence = if bias {
        format!(
            "In the paper's short record the linear copy of the model dips as low ({} at {} \
             Hz) as the model ({} at {} Hz, 0.5-5 Hz): the dip is the bias of a {}-average, \
             256-point estimate, not nonlinearity. {high}",
            fx(Some(linear), 3),
            fx(m.get(COH_SHORT_LINEAR_HZ), 2),
            fx(Some(model), 3),
            fx(m.get(COH_SHORT_MODEL_HZ), 2),
            fx(m.get(ND_SHORT), 0)
        )
    } else {
        format!(
            "The model's short-record minimum {} (0.5-5 Hz) lies more than {BIAS_MARGIN} below \
             the linear copy's {}. {high}",
            fx(Some(model), 3),
            fx(Some(linear), 3)
        )
    };
    judged(claim, source, !bias, evidence)
}

fn coherence_wear(m: &Measurements) -> Verdict {
    let claim = "degradation of the parameters influences the ordinary coherence";
    let source = "Fig. 4 text";
    let (Some(d), Some(s)) = (m.get(COH_DIFF_LONG), m.get(COH_DIFF_LONG_SIGMA)) else {
        return untestable(claim, source, "the long-record coherence of both groups");
    };
    let short = match (m.get(COH_DIFF_SHORT), m.get(COH_DIFF_SHORT_SIGMA)) {
        (Some(ds), Some(ss)) if ds <= SIGMAS * ss => format!(
            " In the paper's short record the largest difference, {} at {} Hz, is within \
             {SIGMAS} sigma ({}) of the random error: the paper's record cannot show it.",
            fx(Some(ds), 3),
            fx(m.get(COH_DIFF_SHORT_HZ), 2),
            fx(Some(SIGMAS * ss), 3)
        ),
        (Some(ds), Some(ss)) => format!(
            " In the short record the largest difference is {} at {} Hz ({} sigma).",
            fx(Some(ds), 3),
            fx(m.get(COH_DIFF_SHORT_HZ), 2),
            fx(Some(ds / ss), 1)
        ),
        _ => String::new(),
    };
    let confirmed = d > SIGMAS * s;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "Long record: the largest |coherence group 2 - group 1| over 0.5-50 Hz is {} at {} Hz, \
             against one sigma of {} ({} sigma); the coherence stays near 1 in both groups \
             outside the resonances.{short}",
            fx(Some(d), 3),
            fx(m.get(COH_DIFF_LONG_HZ), 1),
            fx(Some(s), 4),
            fx(Some(d / s), 1)
        ),
    )
}

fn xcorr_decay(m: &Measurements) -> Verdict {
    let claim = "the cross-correlation decreases with the time shift towards zero";
    let source = "Fig. 5 text";
    let (Some(peak), Some(tail)) = (m.get(XCORR_PEAK_LONG), m.get(XCORR_TAIL_LONG)) else {
        return untestable(claim, source, "the cross-correlation");
    };
    let confirmed = tail <= DECAY_RATIO * peak;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "Plausible, long record: |r| peaks at {} (lag {} s) and stays below {} beyond {} s \
             (threshold {DECAY_RATIO} of the peak); short record: peak {}, tail {}. With Table 1 \
             as printed (nearly undamped) the correlation rings on: short-record peak {}, tail {}.",
            fx(Some(peak), 3),
            fx(m.get(XCORR_PEAK_LAG_LONG), 2),
            fx(Some(tail), 3),
            super::measure::TAIL_LAG_S,
            fx(m.get(XCORR_PEAK_SHORT), 3),
            fx(m.get(XCORR_TAIL_SHORT), 3),
            fx(m.get(XCORR_PEAK_PAPER), 3),
            fx(m.get(XCORR_TAIL_PAPER), 3)
        ),
    )
}

fn xcorr_stationary(m: &Measurements) -> Verdict {
    Verdict {
        claim: "the decaying cross-correlation indicates that the vibration process is stationary",
        source: "Fig. 5 text",
        label: Label::NotTestable,
        evidence: format!(
            "The inference does not follow. The excitation is a multisine, periodic with T = {} s \
             (lines 1/T apart): it is stationary by construction, and a decaying correlation only \
             reflects a broad spectrum. The biased estimator also forces a decay: at the largest \
             lag of the short record it is scaled by 1 - tau/T = {}.",
            fx(m.get(ROAD_PERIOD_SHORT), 2),
            fx(m.get(TAPER_SHORT), 2)
        ),
    }
}

fn forced_vibration_wear(m: &Measurements) -> Verdict {
    let claim = "degradation influences the forced vibration of the sprung mass";
    let source = "Fig. 5 text";
    let Some(change) = m.get(RMS_BODY_CHANGE) else {
        return untestable(claim, source, "the body acceleration of both groups");
    };
    let confirmed = change.abs() >= MIN_CHANGE_PCT;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "rms body acceleration group 1 -> 2: {} (long record, plausible); the \
             cross-correlation curves differ by at most {} in r.",
            pct(Some(change)),
            fx(m.get(XCORR_DIFF_LONG), 3)
        ),
    )
}

fn near(v: f64, target: f64) -> bool {
    (v / target - 1.0).abs() <= FREQUENCY_TOLERANCE
}

/// The |H1| peak and the linearization's mode of one mass, for the plausible set (long record)
/// and Table 1 as printed (short record).
struct PeakKeys {
    plausible_peak: &'static str,
    plausible_mode: &'static str,
    paper_peak: &'static str,
    paper_mode: &'static str,
}

/// A claim that `mass` ("Body", "Wheel") resonates near `target` Hz: confirmed when either
/// set's peak is within [`FREQUENCY_TOLERANCE`] of it; `remark` follows the measured peaks.
fn peak_claim(
    m: &Measurements,
    claim: &'static str,
    mass: &str,
    keys: PeakKeys,
    target: f64,
    remark: String,
) -> Verdict {
    let source = "Fig. 6 text";
    let (plausible, paper) = (m.get(keys.plausible_peak), m.get(keys.paper_peak));
    if plausible.is_none() && paper.is_none() {
        return untestable(claim, source, &format!("the {} peak", mass.to_lowercase()));
    }
    let hit = [plausible, paper]
        .iter()
        .flatten()
        .any(|&f| near(f, target));
    judged(
        claim,
        source,
        hit,
        format!(
            "{mass} peak of |H1|: {} Hz (plausible, long record; mode {} Hz) and {} Hz (Table 1 as \
             printed, short record; mode {} Hz). {remark}",
            fx(plausible, 2),
            fx(m.get(keys.plausible_mode), 2),
            fx(paper, 2),
            fx(m.get(keys.paper_mode), 2),
        ),
    )
}

fn resonance_body(m: &Measurements) -> Verdict {
    let remark = format!(
        "2.5 Hz is close only to the uncoupled estimate sqrt(c1/m2)/2pi = {} Hz.",
        fx(m.get(UNCOUPLED_BODY_HZ), 2)
    );
    let keys = PeakKeys {
        plausible_peak: BODY_PEAK_HZ,
        plausible_mode: BODY_MODE_HZ,
        paper_peak: PAPER_BODY_PEAK_HZ,
        paper_mode: PAPER_BODY_MODE_HZ,
    };
    let claim = "the sprung mass resonates at approx. 2.5 Hz";
    peak_claim(m, claim, "Body", keys, PAPER_BODY_HZ, remark)
}

fn resonance_wheel(m: &Measurements) -> Verdict {
    let remark = format!(
        "With m1/m2 = {} no linear quarter car has a wheel/body ratio below {}, so 2.5 and 7.5 Hz \
         (ratio 3) cannot both be resonances; 7.5 Hz matches only the uncoupled \
         sqrt((c1+c3)/m1)/2pi = {} Hz of the printed c3.",
        fx(m.get(MASS_RATIO), 3),
        fx(m.get(MIN_MODE_RATIO), 2),
        fx(m.get(UNCOUPLED_WHEEL_HZ), 2)
    );
    let keys = PeakKeys {
        plausible_peak: WHEEL_PEAK_HZ,
        plausible_mode: WHEEL_MODE_HZ,
        paper_peak: PAPER_WHEEL_PEAK_HZ,
        paper_mode: PAPER_WHEEL_MODE_HZ,
    };
    let claim = "the unsprung mass resonates at approx. 7.5 Hz";
    peak_claim(m, claim, "Wheel", keys, PAPER_WHEEL_HZ, remark)
}

fn well_chosen(m: &Measurements) -> Verdict {
    let claim = "the resonances confirm that the vehicle parameters (Table 1) are well chosen";
    let source = "Fig. 6 text";
    let (Some(zb), Some(zw)) = (m.get(PAPER_BODY_ZETA), m.get(PAPER_WHEEL_ZETA)) else {
        return untestable(claim, source, "the linearization of Table 1");
    };
    let failed = m.get(PAPER_FAILED_RUNS).unwrap_or(0.0);
    let confirmed = zb >= MIN_PLAUSIBLE_DAMPING;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "Table 1 as printed is effectively undamped: modal damping ratios {} (body) and {} \
             (wheel) against about 0.2-0.4 designed into a passenger car (threshold \
             {MIN_PLAUSIBLE_DAMPING}); its damper injects energy, and {} of its 4 runs could not \
             be finished. The resonance frequencies alone cannot show a good choice.",
            fx(Some(zb), 4),
            fx(Some(zw), 4),
            fx(Some(failed), 0)
        ),
    )
}

fn resonance_wear(m: &Measurements) -> Verdict {
    let claim = "degradation varies the resonance parameters of sprung and unsprung mass";
    let source = "Fig. 6 text";
    let (Some(db), Some(dw), Some(bin)) =
        (m.get(BODY_DF_MODAL), m.get(WHEEL_DF_MODAL), m.get(BIN_LONG))
    else {
        return untestable(claim, source, "the modes of both groups");
    };
    let confirmed = dw.abs() >= bin || db.abs() >= bin;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "Modal frequency change group 1 -> 2: body {} Hz, wheel {} Hz; |H1| peaks of the long \
             record (bins {} Hz apart): body {} Hz, wheel {} Hz; body damping ratio {} -> {}. \
             The paper's record has bins {} Hz apart and resolved {} of 2 body peaks, so it \
             cannot show the body shift.",
            fx(Some(db), 3),
            fx(Some(dw), 2),
            fx(Some(bin), 4),
            fx(m.get(BODY_DF_LONG), 3),
            fx(m.get(WHEEL_DF_LONG), 2),
            fx(m.get(BODY_ZETA_G1), 3),
            fx(m.get(BODY_ZETA_G2), 3),
            fx(m.get(BIN_SHORT), 3),
            fx(m.get(BODY_RESOLVED_SHORT), 0)
        ),
    )
}

fn amplitude_wear(m: &Measurements) -> Verdict {
    let claim = "reduced damping leads to a variation of the transfer-function amplitude";
    let source = "Fig. 6 text";
    let (Some(b), Some(bs)) = (m.get(BODY_DGAIN_LONG), m.get(BODY_DGAIN_SIGMA)) else {
        return untestable(claim, source, "the body peak of both groups");
    };
    let confirmed = b.abs() > SIGMAS * bs;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "Body peak |H1| {} (one sigma {}), wheel peak {} (one sigma {}), long record. Only \
             the body change is the damper's: linearized, the worn damper alone moves the body \
             peak by {} and the wheel peak by {}, while the softer tire alone moves the wheel \
             peak by {}: the wheel-peak drop comes from the tire, not from reduced damping.",
            pct(Some(b)),
            fx(Some(bs), 1),
            pct(m.get(WHEEL_DGAIN_LONG)),
            fx(m.get(WHEEL_DGAIN_SIGMA), 1),
            pct(m.get(BODY_DGAIN_DAMPER)),
            pct(m.get(WHEEL_DGAIN_DAMPER)),
            pct(m.get(WHEEL_DGAIN_TIRE))
        ),
    )
}

fn phase_wear(m: &Measurements) -> Verdict {
    let claim = "variation of the vibration parameters influences the phase angle";
    let source = "Fig. 7 text";
    let (Some(d), Some(s)) = (m.get(PHASE_DIFF), m.get(PHASE_DIFF_SIGMA)) else {
        return untestable(claim, source, "the phase of both groups");
    };
    let confirmed = d > SIGMAS * s && d >= MIN_PHASE_DEG;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "Largest phase difference group 1 -> 2 over 0.5-20 Hz: {} deg at {} Hz, against one \
             sigma of {} deg (long record).",
            fx(Some(d), 1),
            fx(m.get(PHASE_DIFF_HZ), 2),
            fx(Some(s), 2)
        ),
    )
}

fn error_figures(m: &Measurements) -> Verdict {
    let claim = "bias error 0.003, random error 0.10 (one signal) and 0.118 (two signals) for 1024 points and 256 averages";
    let source = "Method";
    let Some(short) = m.get(PSD_ERR_SHORT) else {
        return untestable(claim, source, "the short record's averages");
    };
    let confirmed = (short - 0.10).abs() <= ERROR_TOLERANCE;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "One record of 1024 points cannot give 256 averages: that needs {}-point segments \
             (25 Hz bins), and even then 1/sqrt(256) = {}, not 0.10. With 256-point segments it \
             gives nd = {} and 1/sqrt(nd) = {} ({} with the overlap correction). The three \
             figures are reproduced by 100 blocks of 1024 points (102 400 samples): \
             1/sqrt(100) = {}, 1/(sqrt(0.72) sqrt(100)) = {}, and (1/3)(Be/Br)^2 = {} with the \
             rectangular Be = 1/10.24 s and Br = 1.03 Hz (Hann's Be gives {}).",
            fx(m.get(BP_LITERAL_NPERSEG), 0),
            fx(m.get(BP_LITERAL_PSD), 4),
            fx(m.get(ND_SHORT), 0),
            fx(Some(short), 3),
            fx(m.get(PSD_ERR_SHORT_EFF), 3),
            fx(m.get(BP_100_PSD), 3),
            fx(m.get(BP_100_CSD), 3),
            fx(m.get(BP_100_BIAS_RECT), 4),
            fx(m.get(BP_100_BIAS_HANN), 4)
        ),
    )
}

fn errors_small(m: &Measurements) -> Verdict {
    let claim = "such small errors indicate that the results enable reliable analyses";
    let source = "Method";
    let Some(short) = m.get(PSD_ERR_SHORT) else {
        return untestable(claim, source, "the short record's averages");
    };
    let confirmed = short <= SMALL_ERROR;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "For the record the paper analyses the PSD random error is {} (one standard deviation \
             of {} % of the value) and the |H| random error at the body resonance {}; the long \
             record ({} averages) brings the PSD error to {}.",
            fx(Some(short), 3),
            fx(Some(100.0 * short), 0),
            fx(m.get(H_ERR_BODY_SHORT), 3),
            fx(m.get(ND_LONG), 0),
            fx(m.get(PSD_ERR_LONG), 3)
        ),
    )
}

fn comfort_wear(m: &Measurements) -> Verdict {
    let claim = "degradation of the vibration parameters influences vibration comfort";
    let source = "Conclusions";
    let (Some(g1), Some(g2), Some(change)) = (m.get(AW_G1), m.get(AW_G2), m.get(AW_CHANGE)) else {
        return untestable(claim, source, "the comfort of both groups");
    };
    let confirmed = change.abs() >= MIN_CHANGE_PCT;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "ISO 2631-1 weighted rms a_w {} from {} to {} m/s² ({}), VDV {}, rms suspension \
             travel {}, rms dynamic tire load {} (plausible, long record, group 1 -> 2).",
            direction(change),
            fx(Some(g1), 4),
            fx(Some(g2), 4),
            pct(Some(change)),
            pct(m.get(VDV_CHANGE)),
            pct(m.get(STROKE_CHANGE)),
            pct(m.get(TIRE_LOAD_CHANGE))
        ),
    )
}

fn comfort_worse(m: &Measurements) -> Verdict {
    let claim = "degradation may make the ride uncomfortable (worn shock absorbers)";
    let source = "Analysis, last paragraph";
    let (Some(aw), Some(vdv)) = (m.get(AW_CHANGE), m.get(VDV_CHANGE)) else {
        return untestable(claim, source, "the comfort of both groups");
    };
    let confirmed = aw >= MIN_CHANGE_PCT;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "By ISO 2631-1 the worn car rides {}: a_w {}, VDV {} (threshold {MIN_CHANGE_PCT} %). \
             Linearized on the same road, a_w changes by {} with the damper worn alone, {} with \
             the tire alone and {} with the spring alone ({} all together): {}. Wear shows \
             instead in the rms suspension travel ({}) and the rms dynamic tire load ({}).",
            if aw >= MIN_CHANGE_PCT {
                "worse"
            } else if aw <= -MIN_CHANGE_PCT {
                "better"
            } else {
                "the same"
            },
            pct(Some(aw)),
            pct(Some(vdv)),
            pct(m.get(AW_LIN_DAMPER)),
            pct(m.get(AW_LIN_TIRE)),
            pct(m.get(AW_LIN_SPRING)),
            pct(m.get(AW_LIN_ALL)),
            dominant(m),
            pct(m.get(STROKE_CHANGE)),
            pct(m.get(TIRE_LOAD_CHANGE))
        ),
    )
}

/// Which single element's wear moves the linearized a_w most.
fn dominant(m: &Measurements) -> String {
    let cases = [
        ("the worn damper", m.get(AW_LIN_DAMPER)),
        ("the softer tire", m.get(AW_LIN_TIRE)),
        ("the softer spring", m.get(AW_LIN_SPRING)),
    ];
    match cases
        .iter()
        .filter_map(|(name, v)| v.map(|v| (name, v)))
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    {
        Some((name, v)) => format!(
            "{name} dominates, and it {} a_w",
            if v < 0.0 { "lowers" } else { "raises" }
        ),
        None => "the linearized attribution is not available".into(),
    }
}

fn comfort_strong(m: &Measurements) -> Verdict {
    let claim = "the variation of the resonance parameters strongly influences vibration comfort";
    let source = "Analysis, last paragraph";
    let (Some(g1), Some(g2), Some(change)) = (m.get(AW_G1), m.get(AW_G2), m.get(AW_CHANGE)) else {
        return untestable(claim, source, "the comfort of both groups");
    };
    let (w1, w2) = (
        crate::comfort::comfort_wording(g1),
        crate::comfort::comfort_wording(g2),
    );
    let confirmed = change.abs() >= STRONG_CHANGE_PCT || w1 != w2;
    judged(
        claim,
        source,
        confirmed,
        format!(
            "a_w {} by {} % (threshold for \"strongly\": {STRONG_CHANGE_PCT} % or a change of \
             the ISO 2631-1 wording); the wording is \"{w1}\" before and \"{w2}\" after \
             200 000 km.",
            direction(change),
            fx(Some(change.abs()), 1)
        ),
    )
}

/// The verdict table (`tables/verdicts`).
pub fn verdict_table(verdicts: &[Verdict]) -> Table {
    let mut t = Table::new(
        "verdicts",
        "The paper's claims against this model",
        vec![
            col("claim", "the paper states", "", Format::Int),
            col("source", "where", "", Format::Int),
            col("verdict", "verdict", "", Format::Int),
            col("evidence", "what this model shows", "", Format::Int),
        ],
    );
    for v in verdicts {
        t.push(vec![
            Cell::text(v.claim),
            Cell::text(v.source),
            Cell::text(format!("**{}**", v.label.text())),
            Cell::text(&v.evidence),
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::measure::Measurement;

    fn with(values: &[(&'static str, f64)]) -> Measurements {
        Measurements(
            values
                .iter()
                .map(|&(key, v)| Measurement {
                    key,
                    quantity: String::new(),
                    value: Some(v),
                    unit: "",
                    source: String::new(),
                })
                .collect(),
        )
    }

    #[test]
    fn a_linear_copy_that_dips_as_low_makes_the_dip_bias() {
        let v = coherence_nonlinear(&with(&[
            (COH_SHORT_MODEL, 0.62),
            (COH_SHORT_LINEAR, 0.64),
            (COH_SHORT_MODEL_HZ, 0.78),
        ]));
        assert_eq!(v.label, Label::Contradicted);
        assert!(
            v.evidence.contains("0.640") && v.evidence.contains("0.620"),
            "{}",
            v.evidence
        );
        let v = coherence_nonlinear(&with(&[(COH_SHORT_MODEL, 0.62), (COH_SHORT_LINEAR, 0.95)]));
        assert_eq!(v.label, Label::Confirmed);
        assert_eq!(coherence_nonlinear(&with(&[])).label, Label::NotTestable);
    }

    #[test]
    fn group_differences_need_two_sigma() {
        let m = with(&[(COH_DIFF_LONG, 0.05), (COH_DIFF_LONG_SIGMA, 0.01)]);
        assert_eq!(coherence_wear(&m).label, Label::Confirmed);
        let m = with(&[(COH_DIFF_LONG, 0.015), (COH_DIFF_LONG_SIGMA, 0.01)]);
        assert_eq!(coherence_wear(&m).label, Label::Contradicted);
        let m = with(&[(PHASE_DIFF, 0.5), (PHASE_DIFF_SIGMA, 0.01)]);
        assert_eq!(phase_wear(&m).label, Label::Contradicted, "below 1 deg");
        let m = with(&[(PHASE_DIFF, 12.0), (PHASE_DIFF_SIGMA, 0.5)]);
        assert_eq!(phase_wear(&m).label, Label::Confirmed);
    }

    #[test]
    fn resonances_and_errors_follow_the_numbers() {
        let m = with(&[(BODY_PEAK_HZ, 2.15), (PAPER_BODY_PEAK_HZ, 1.95)]);
        assert_eq!(resonance_body(&m).label, Label::Contradicted);
        let m = with(&[(BODY_PEAK_HZ, 2.4)]);
        assert_eq!(resonance_body(&m).label, Label::Confirmed);
        let m = with(&[(PSD_ERR_SHORT, 1.0 / 7f64.sqrt())]);
        assert_eq!(error_figures(&m).label, Label::Contradicted);
        assert_eq!(errors_small(&m).label, Label::Contradicted);
        let m = with(&[(PSD_ERR_SHORT, 0.1)]);
        assert_eq!(error_figures(&m).label, Label::Confirmed);
        assert_eq!(errors_small(&m).label, Label::Confirmed);
    }

    #[test]
    fn comfort_strength_uses_the_threshold_or_the_wording() {
        let m = with(&[(AW_G1, 0.20), (AW_G2, 0.21), (AW_CHANGE, 5.0)]);
        assert_eq!(comfort_wear(&m).label, Label::Confirmed);
        assert_eq!(comfort_strong(&m).label, Label::Contradicted);
        let m = with(&[(AW_G1, 0.30), (AW_G2, 0.32), (AW_CHANGE, 6.7)]);
        assert_eq!(
            comfort_strong(&m).label,
            Label::Confirmed,
            "wording changes at 0.315"
        );
        let m = with(&[(AW_G1, 0.20), (AW_G2, 0.2001), (AW_CHANGE, 0.05)]);
        assert_eq!(comfort_wear(&m).label, Label::Contradicted);
        // Worse comfort needs a_w to rise.
        let m = with(&[(AW_CHANGE, -12.8), (VDV_CHANGE, -12.8)]);
        let v = comfort_worse(&m);
        assert_eq!(v.label, Label::Contradicted);
        assert!(
            v.evidence.contains("better") && v.evidence.contains("-12.8 %"),
            "{}",
            v.evidence
        );
        let m = with(&[(AW_CHANGE, 4.0), (VDV_CHANGE, 4.0)]);
        assert_eq!(comfort_worse(&m).label, Label::Confirmed);
    }

    #[test]
    fn every_claim_has_a_verdict_even_without_measurements() {
        let all = verdicts(&with(&[]));
        assert_eq!(all.len(), 19);
        // The stationarity inference is never testable with a periodic road.
        assert!(all
            .iter()
            .any(|v| v.source == "Fig. 5 text" && v.label == Label::NotTestable));
        let t = verdict_table(&all);
        assert_eq!(t.rows.len(), 19);
    }
}
