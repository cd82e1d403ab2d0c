//! Static equilibrium at initialization (model.md): `s0` solves `Fs(s0) + k2*x1*x5 = M2*g`,
//! `D0` is the smallest positive root of `Ft(D0) = (m1 + M2)*g` at which `Ft` is increasing.

use super::forces::{static_suspension_force, tire_polynomial, Equilibrium};
use super::params::Params;
use super::ModelError;

/// Largest static compression searched for [m]: far beyond any physical suspension or tire.
const SEARCH_LIMIT: f64 = 1.0e3;

/// Real roots of the cubic `a0 + a1 x + a2 x^2 + a3 x^3` at which it is increasing, sorted.
///
/// The derivative's real roots split the line into monotone pieces; a root is bracketed on each
/// increasing piece and found by bisection to the last bit, so the result never depends on a
/// starting guess.
fn increasing_roots(a: [f64; 4]) -> Vec<f64> {
    let value = |x: f64| a[0] + x * (a[1] + x * (a[2] + x * a[3]));
    let slope = |x: f64| a[1] + x * (2.0 * a[2] + x * 3.0 * a[3]);
    // Critical points: roots of 3 a3 x^2 + 2 a2 x + a1.
    let (qa, qb, qc) = (3.0 * a[3], 2.0 * a[2], a[1]);
    let mut cuts = vec![-SEARCH_LIMIT];
    if qa != 0.0 {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc > 0.0 {
            let r = disc.sqrt();
            let mut c = [(-qb - r) / (2.0 * qa), (-qb + r) / (2.0 * qa)];
            c.sort_by(f64::total_cmp);
            cuts.extend(c.iter().filter(|x| x.abs() < SEARCH_LIMIT));
        }
    } else if qb != 0.0 {
        let c = -qc / qb;
        if c.abs() < SEARCH_LIMIT {
            cuts.push(c);
        }
    }
    cuts.push(SEARCH_LIMIT);

    let mut roots = Vec::new();
    for piece in cuts.windows(2) {
        let (mut lo, mut hi) = (piece[0], piece[1]);
        let mid = 0.5 * (lo + hi);
        if slope(mid) <= 0.0 || value(lo) > 0.0 || value(hi) < 0.0 {
            continue;
        }
        while hi - lo > 0.0 {
            let m = 0.5 * (lo + hi);
            if m <= lo || m >= hi {
                break;
            }
            if value(m) < 0.0 {
                lo = m;
            } else {
                hi = m;
            }
        }
        roots.push(if value(lo).abs() <= value(hi).abs() {
            lo
        } else {
            hi
        });
    }
    roots
}

/// The static equilibrium of `p` with the degradation factors in force.
pub fn static_equilibrium(p: &Params) -> Result<Equilibrium, ModelError> {
    p.validate()?;
    let sprung_weight = p.sprung_mass() * p.gravity;
    let total_weight = (p.m1 + p.sprung_mass()) * p.gravity;

    let s_offset = static_suspension_force(p, 0.0);
    let s_roots = increasing_roots([s_offset - sprung_weight, p.k1 * p.c1, 0.0, p.k1 * p.c2]);
    let s0 = s_roots
        .iter()
        .copied()
        .min_by(|a, b| a.abs().total_cmp(&b.abs()))
        .ok_or_else(|| {
            ModelError::NoEquilibrium(format!(
                "the suspension cannot carry the sprung weight {sprung_weight:.1} N: \
                 k1*(c1*s + c2*s^3) + k2*x1*x5 has no increasing root (k1 = {}, c1 = {}, c2 = {})",
                p.k1, p.c1, p.c2
            ))
        })?;

    let t = |d: f64| tire_polynomial(p, d);
    let d_roots = increasing_roots([-total_weight, p.k3 * p.c3, p.k3 * p.c4, p.k3 * p.c5]);
    let d0 = d_roots.iter().copied().find(|&d| d > 0.0).ok_or_else(|| {
        ModelError::NoEquilibrium(format!(
            "the tire cannot carry the total weight {total_weight:.1} N: \
             k3*(c3*D + c4*D^2 + c5*D^3) has no increasing positive root (k3 = {}, c3 = {}, c4 = {}, c5 = {})",
            p.k3, p.c3, p.c4, p.c5
        ))
    })?;
    debug_assert!((t(d0) - total_weight).abs() <= 1e-9 * total_weight.max(1.0));
    Ok(Equilibrium { s0, d0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_roots_against_known_factorization() {
        // (x - 1)(x - 2)(x - 3) = x^3 - 6x^2 + 11x - 6: increasing at 1 and 3, decreasing at 2.
        let r = increasing_roots([-6.0, 11.0, -6.0, 1.0]);
        assert_eq!(r.len(), 2);
        assert!(
            (r[0] - 1.0).abs() < 1e-12 && (r[1] - 3.0).abs() < 1e-12,
            "{r:?}"
        );
        // Linear and decreasing: none.
        assert!(increasing_roots([1.0, -1.0, 0.0, 0.0]).is_empty());
        // Quadratic x^2 - 4 increases at +2 only.
        let r = increasing_roots([-4.0, 0.0, 1.0, 0.0]);
        assert_eq!(r.len(), 1);
        assert!((r[0] - 2.0).abs() < 1e-12);
    }

    #[test]
    fn paper_table1_tire_deflection_matches_seed_findings() {
        // seed-findings.md: static deflection 66.9 mm with the printed tire.
        let eq = static_equilibrium(&Params::paper_table1()).unwrap();
        assert!((eq.d0 - 0.0669).abs() < 5e-4, "{}", eq.d0);
    }

    #[test]
    fn soft_tire_without_root_is_an_error() {
        let p = Params {
            c3: -1.0,
            c4: 0.0,
            c5: 0.0,
            ..Params::plausible()
        };
        let err = static_equilibrium(&p).unwrap_err().to_string();
        assert!(err.contains("tire"), "{err}");
        let p = Params {
            k1: 0.0,
            ..Params::plausible()
        };
        assert!(static_equilibrium(&p)
            .unwrap_err()
            .to_string()
            .contains("suspension"));
    }
}
