//! Ranking the candidates by evidence: sparse regression (sequentially thresholded least
//! squares) of the residual suspension and tire forces on the candidates' terms.
//!
//! Rows are the samples of the fit segment, the suspension residual and (if recorded) the tire
//! residual stacked, each normalized by its rms. Per effect the best variant (e.g. the bump stop
//! gap) is chosen by its own fit; then all effects are fitted jointly, and terms with a
//! non-physical (negative) coefficient or a t statistic below [`T_MIN`] (with the effective
//! number of independent samples of correlated residuals) are removed until none is. An effect's
//! score is the fraction of the residual force's variance that its term explains in the final
//! joint fit (0 when removed).

use super::library::{Context, Effect, Term};
use super::stats::{autocorrelation_time, least_squares, rms};

/// Smallest t statistic a term keeps in the sparse regression.
pub const T_MIN: f64 = 3.0;

/// One effect's standing in the regression.
#[derive(Debug, Clone, PartialEq)]
pub struct Ranked {
    /// Index into the library.
    pub effect: usize,
    pub term: Term,
    /// The term's coefficient (jointly if kept, alone otherwise), in the parameter's unit.
    pub coefficient: f64,
    /// Fraction of the residual-force variance explained (0 when removed).
    pub score: f64,
    pub t_stat: f64,
    pub kept: bool,
}

struct Design {
    y: Vec<f64>,
    weights: (f64, f64),
    has_tire: bool,
}

impl Design {
    fn column(&self, t: &Term) -> Vec<f64> {
        let mut c: Vec<f64> = t.susp.iter().map(|v| v * self.weights.0).collect();
        if self.has_tire {
            c.extend(t.tire.iter().map(|v| v * self.weights.1));
        }
        c
    }
}

/// Ranks the library's effects on the residual forces of `ctx`, best first.
pub fn rank(ctx: &Context, library: &[Box<dyn Effect>]) -> Vec<Ranked> {
    let ws = 1.0 / rms(&ctx.susp_residual).max(1e-12);
    let (has_tire, wt) = match &ctx.tire_residual {
        Some(t) => (true, 1.0 / rms(t).max(1e-12)),
        None => (false, 0.0),
    };
    let mut y: Vec<f64> = ctx.susp_residual.iter().map(|v| v * ws).collect();
    if let Some(t) = &ctx.tire_residual {
        y.extend(t.iter().map(|v| v * wt));
    }
    let design = Design {
        y,
        weights: (ws, wt),
        has_tire,
    };
    let tau = autocorrelation_time(&ctx.susp_residual);
    let n_eff = design.y.len() as f64 / tau;
    let ss_y: f64 = design.y.iter().map(|v| v * v).sum::<f64>().max(1e-300);

    // The best variant of each effect, alone.
    let mut candidates: Vec<Ranked> = Vec::new();
    for (i, effect) in library.iter().enumerate() {
        let mut best: Option<(f64, Ranked)> = None;
        for term in effect.terms(ctx) {
            let col = design.column(&term);
            if col.iter().all(|v| *v == 0.0) {
                continue;
            }
            let Some((b, t, ssr)) = least_squares(&design.y, &[col], n_eff) else {
                continue;
            };
            let explained = if b[0] > 0.0 { 1.0 - ssr / ss_y } else { 0.0 };
            if best.as_ref().is_none_or(|(e, _)| explained > *e) {
                best = Some((
                    explained,
                    Ranked {
                        effect: i,
                        term,
                        coefficient: b[0],
                        score: 0.0,
                        t_stat: t[0],
                        kept: true,
                    },
                ));
            }
        }
        if let Some((_, r)) = best {
            candidates.push(r);
        }
    }
    // Sequentially thresholded joint least squares.
    loop {
        let active: Vec<usize> = (0..candidates.len())
            .filter(|&i| candidates[i].kept)
            .collect();
        if active.is_empty() {
            break;
        }
        let columns: Vec<Vec<f64>> = active
            .iter()
            .map(|&i| design.column(&candidates[i].term))
            .collect();
        let Some((b, t, ssr)) = least_squares(&design.y, &columns, n_eff) else {
            break;
        };
        let mut changed = false;
        for (j, &i) in active.iter().enumerate() {
            if b[j] <= 0.0 || t[j] < T_MIN {
                candidates[i].kept = false;
                candidates[i].score = 0.0;
                changed = true;
            }
        }
        if !changed {
            for (j, &i) in active.iter().enumerate() {
                candidates[i].coefficient = b[j];
                candidates[i].t_stat = t[j];
                let others: Vec<Vec<f64>> = (0..active.len())
                    .filter(|&k| k != j)
                    .map(|k| columns[k].clone())
                    .collect();
                let ssr_without = if others.is_empty() {
                    ss_y
                } else {
                    least_squares(&design.y, &others, n_eff).map_or(ss_y, |r| r.2)
                };
                candidates[i].score = ((ssr_without - ssr) / ss_y).max(0.0);
            }
            break;
        }
    }
    candidates.sort_by(|a, b| {
        b.score
            .total_cmp(&a.score)
            .then(b.t_stat.total_cmp(&a.t_stat))
    });
    candidates
}
