//! Sample quantiles and their distribution-free confidence intervals.
//!
//! The point estimate is Hyndman & Fan's type 7 (R's default, NumPy's `linear`): with sorted
//! x₁ ≤ … ≤ xₙ and h = (n − 1)p, Q(p) = x₍⌊h⌋₊₁₎ + (h − ⌊h⌋)(x₍⌊h⌋₊₂₎ − x₍⌊h⌋₊₁₎).
//!
//! The interval is [x₍ₗ₎, x₍ᵤ₎] with ranks from the binomial: for a continuous distribution
//! P(x₍ₗ₎ ≤ ξₚ ≤ x₍ᵤ₎) = P(l ≤ B ≤ u − 1), B ~ Binomial(n, p), whatever the distribution
//! (for ties the closed interval covers at least as often). The ranks are the narrowest pair
//! (smallest u − l) whose coverage is ≥ the nominal level, ties broken towards equal tails;
//! the widest possible interval [x₍₁₎, x₍ₙ₎] covers 1 − pⁿ − (1 − p)ⁿ, so when that is below
//! the level the interval is not attainable and the result says which n would make it so.

use crate::special::binomial_cdf;
use crate::{alpha_of, check_finite, check_len, Result, StatsError};
use serde::Serialize;

/// Type-7 quantile of already sorted data (n ≥ 1, p in [0, 1]).
pub fn type7_sorted(sorted: &[f64], p: f64) -> f64 {
    let n = sorted.len();
    if n == 1 || p <= 0.0 {
        return sorted[0];
    }
    if p >= 1.0 {
        return sorted[n - 1];
    }
    let h = (n - 1) as f64 * p;
    let lo = h.floor() as usize;
    let frac = h - lo as f64;
    if lo + 1 >= n {
        sorted[n - 1]
    } else {
        sorted[lo] + frac * (sorted[lo + 1] - sorted[lo])
    }
}

/// Type-7 sample quantile (see the module doc) of unsorted data.
pub fn sample_quantile(x: &[f64], p: f64) -> Result<f64> {
    check_len("sample_quantile", x.len(), 1)?;
    check_finite("sample_quantile", x)?;
    check_probability("sample_quantile: p", p)?;
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    Ok(type7_sorted(&s, p))
}

fn check_probability(what: &'static str, p: f64) -> Result<()> {
    if p > 0.0 && p < 1.0 {
        Ok(())
    } else {
        Err(StatsError::Parameter {
            what,
            value: p,
            expected: "a probability in (0, 1)",
        })
    }
}

/// Exact coverage P(x₍ₗ₎ ≤ ξₚ ≤ x₍ᵤ₎) = P(l ≤ B ≤ u − 1) for B ~ Binomial(n, p), 1 ≤ l < u ≤ n
/// (ranks 1-based), for a continuous distribution.
pub fn order_statistic_coverage(n: usize, p: f64, l: usize, u: usize) -> f64 {
    if l == 0 || u <= l || u > n {
        return 0.0;
    }
    let upper = binomial_cdf((u - 1) as u64, n as u64, p);
    upper - binomial_cdf((l - 1) as u64, n as u64, p)
}

/// The ranks (l, u), 1-based, of the narrowest order-statistic interval for the p-quantile
/// with coverage ≥ `confidence` (ties: most equal tails), or None when even [x₍₁₎, x₍ₙ₎] does
/// not reach it.
pub fn quantile_interval_ranks(
    n: usize,
    p: f64,
    confidence: f64,
) -> Result<Option<(usize, usize)>> {
    alpha_of(confidence)?;
    check_probability("quantile_interval_ranks: p", p)?;
    if n < 2 {
        return Ok(None);
    }
    // cdf[j] = P(B ≤ j − 1) for j = 0..=n+1, so P(l ≤ B ≤ u − 1) = cdf[u] − cdf[l]; the
    // lower tail P(B < l) is cdf[l], the upper tail P(B ≥ u) is 1 − cdf[u].
    let cdf: Vec<f64> = (0..=n + 1)
        .map(|j| {
            if j == 0 {
                0.0
            } else {
                binomial_cdf((j - 1) as u64, n as u64, p)
            }
        })
        .collect();
    let mut best: Option<(usize, usize, f64)> = None;
    let mut u = 2;
    for l in 1..n {
        u = u.max(l + 1);
        while u <= n && cdf[u] - cdf[l] < confidence {
            u += 1;
        }
        if u > n {
            break;
        }
        let imbalance = (cdf[l] - (1.0 - cdf[u])).abs();
        let better = match best {
            None => true,
            Some((bl, bu, bi)) => u - l < bu - bl || (u - l == bu - bl && imbalance < bi),
        };
        if better {
            best = Some((l, u, imbalance));
        }
    }
    Ok(best.map(|(l, u, _)| (l, u)))
}

/// The smallest n at which a two-sided order-statistic interval for the p-quantile can reach
/// `confidence`: the least n with 1 − pⁿ − (1 − p)ⁿ ≥ confidence.
pub fn quantile_interval_min_n(p: f64, confidence: f64) -> Result<usize> {
    alpha_of(confidence)?;
    check_probability("quantile_interval_min_n: p", p)?;
    // p^n + q^n ≤ α needs at least max(p, q)^n ≤ α: start just below that bound.
    let alpha = 1.0 - confidence;
    let start = (alpha.ln() / p.max(1.0 - p).ln()).floor() as usize;
    let mut n = start.saturating_sub(1).max(2);
    while p.powf(n as f64) + (1.0 - p).powf(n as f64) > alpha {
        n += 1;
    }
    Ok(n)
}

/// Which one-sided bound on a quantile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Side {
    /// ξₚ ≤ x₍ᵤ₎ with confidence ≥ the level ("p95 of impulse is below …").
    Upper,
    /// ξₚ ≥ x₍ₗ₎ with confidence ≥ the level.
    Lower,
}

/// One-sided order-statistic bound on the p-quantile: the rank (1-based) of the tightest
/// x₍ᵤ₎ with P(B ≤ u − 1) ≥ confidence (upper) or x₍ₗ₎ with P(B ≥ l) ≥ confidence (lower), with
/// its exact coverage; None when even x₍ₙ₎ (upper: 1 − pⁿ) or x₍₁₎ (lower: 1 − (1 − p)ⁿ) falls
/// short.
pub fn quantile_bound_rank(
    n: usize,
    p: f64,
    confidence: f64,
    side: Side,
) -> Result<Option<(usize, f64)>> {
    alpha_of(confidence)?;
    check_probability("quantile_bound_rank: p", p)?;
    let cover = |r: usize| match side {
        Side::Upper => binomial_cdf((r - 1) as u64, n as u64, p),
        Side::Lower => 1.0 - binomial_cdf((r - 1) as u64, n as u64, p),
    };
    let found = match side {
        Side::Upper => (1..=n).find(|&u| cover(u) >= confidence),
        Side::Lower => (1..=n).rev().find(|&l| cover(l) >= confidence),
    };
    Ok(found.map(|r| (r, cover(r))))
}

/// The least n at which a one-sided bound on the p-quantile can reach `confidence`:
/// n ≥ ln(1 − confidence)/ln p (upper) or /ln(1 − p) (lower).
pub fn quantile_bound_min_n(p: f64, confidence: f64, side: Side) -> Result<usize> {
    let alpha = alpha_of(confidence)?;
    check_probability("quantile_bound_min_n: p", p)?;
    let q = match side {
        Side::Upper => p,
        Side::Lower => 1.0 - p,
    };
    let mut n = ((alpha.ln() / q.ln()).floor() as usize)
        .saturating_sub(1)
        .max(1);
    while q.powf(n as f64) > alpha {
        n += 1;
    }
    Ok(n)
}

/// A sample quantile with its order-statistic interval, or the reason it has none.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QuantileEstimate {
    /// The probability p of the quantile.
    pub p: f64,
    /// Type-7 sample quantile.
    pub estimate: f64,
    /// Nominal confidence level.
    pub confidence: f64,
    /// Sample size.
    pub n: usize,
    /// The interval, None when not attainable at this n.
    pub interval: Option<OrderStatisticInterval>,
    /// The least n at which the interval is attainable (≤ n when it is).
    pub min_n: usize,
    /// `"order_statistic_exact"`.
    pub method: &'static str,
}

/// [x₍ₗ₎, x₍ᵤ₎] with its ranks and exact coverage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OrderStatisticInterval {
    /// Lower end x₍ₗ₎.
    pub lower: f64,
    /// Upper end x₍ᵤ₎.
    pub upper: f64,
    /// Rank l (1-based).
    pub lower_rank: usize,
    /// Rank u (1-based).
    pub upper_rank: usize,
    /// Exact coverage P(l ≤ B ≤ u − 1) ≥ confidence.
    pub coverage: f64,
}

/// The p-quantile of `x` with its distribution-free interval at `confidence` (module doc).
pub fn quantile_interval(x: &[f64], p: f64, confidence: f64) -> Result<QuantileEstimate> {
    check_len("quantile_interval", x.len(), 1)?;
    check_finite("quantile_interval", x)?;
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    let interval =
        quantile_interval_ranks(n, p, confidence)?.map(|(l, u)| OrderStatisticInterval {
            lower: s[l - 1],
            upper: s[u - 1],
            lower_rank: l,
            upper_rank: u,
            coverage: order_statistic_coverage(n, p, l, u),
        });
    Ok(QuantileEstimate {
        p,
        estimate: type7_sorted(&s, p),
        confidence,
        n,
        interval,
        min_n: quantile_interval_min_n(p, confidence)?,
        method: "order_statistic_exact",
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type7_matches_r_quantile() {
        // R quantile(c(1, 2, 3, 4, 10), c(0.05, 0.5, 0.9)) = 1.2, 3.0, 7.6 (type 7).
        let x = [4.0, 1.0, 10.0, 3.0, 2.0];
        assert!((sample_quantile(&x, 0.05).unwrap() - 1.2).abs() < 1e-14);
        assert_eq!(sample_quantile(&x, 0.5).unwrap(), 3.0);
        assert!((sample_quantile(&x, 0.9).unwrap() - 7.6).abs() < 1e-14);
    }

    /// Independent binomial pmf by the multiplicative recurrence, summed over l ≤ j ≤ u − 1
    /// (B = j: exactly j observations below ξₚ; x₍ₗ₎ ≤ ξₚ ⇔ B ≥ l, ξₚ ≤ x₍ᵤ₎ ⇔ B ≤ u − 1).
    fn coverage_by_recurrence(n: usize, p: f64, l: usize, u: usize) -> f64 {
        let mut pmf = (1.0 - p).powi(n as i32);
        let mut total = 0.0;
        for j in 0..=n {
            if j >= l && j < u {
                total += pmf;
            }
            pmf *= (n - j) as f64 / (j + 1) as f64 * p / (1.0 - p);
        }
        total
    }

    #[test]
    fn coverage_function_matches_independent_sum() {
        for (n, p, l, u) in [(16, 0.05, 1, 4), (35, 0.5, 12, 24), (200, 0.95, 184, 197)] {
            let a = order_statistic_coverage(n, p, l, u);
            let b = coverage_by_recurrence(n, p, l, u);
            assert!((a - b).abs() < 1e-12, "{n} {p} {l} {u}: {a} vs {b}");
        }
        // The audit's number: the shipped [x(1), x(4)] for p5 at n = 16 covers 0.553.
        let c = coverage_by_recurrence(16, 0.05, 1, 4);
        assert!((c - 0.553).abs() < 5e-4, "{c}");
    }

    #[test]
    fn exact_coverage_is_at_least_nominal_whenever_attainable() {
        for &conf in &[0.90, 0.95] {
            for &p in &[0.05, 0.5, 0.95] {
                let min_n = quantile_interval_min_n(p, conf).unwrap();
                for n in 5..=200 {
                    let widest = 1.0 - p.powi(n as i32) - (1.0 - p).powi(n as i32);
                    let ranks = quantile_interval_ranks(n, p, conf).unwrap();
                    match ranks {
                        Some((l, u)) => {
                            let c = coverage_by_recurrence(n, p, l, u);
                            assert!(c >= conf - 1e-12, "n {n} p {p} conf {conf}: {c}");
                            assert!(n >= min_n);
                        }
                        None => {
                            assert!(widest < conf, "n {n} p {p}: {widest} reachable");
                            assert!(n < min_n);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn minimum_sample_sizes() {
        // 1 − 0.95ⁿ − 0.05ⁿ ≥ 0.95 ⇔ n ≥ ln 0.05 / ln 0.95 = 58.4 → 59 (same for p95);
        // at 90 %: ln 0.1 / ln 0.95 = 44.9 → 45; the median at 95 %: 1 − 2·0.5ⁿ ≥ 0.95 → n ≥ 6.
        assert_eq!(quantile_interval_min_n(0.05, 0.95).unwrap(), 59);
        assert_eq!(quantile_interval_min_n(0.95, 0.95).unwrap(), 59);
        assert_eq!(quantile_interval_min_n(0.05, 0.90).unwrap(), 45);
        assert_eq!(quantile_interval_min_n(0.5, 0.95).unwrap(), 6);
        let x: Vec<f64> = (0..16).map(f64::from).collect();
        let q = quantile_interval(&x, 0.05, 0.95).unwrap();
        assert!(q.interval.is_none());
        assert_eq!(q.min_n, 59);
    }

    #[test]
    fn one_sided_bounds_have_exact_coverage_and_minimum_n() {
        // Upper bound on p95 at 95 %: attainable iff 1 − 0.95ⁿ ≥ 0.95 ⇔ n ≥ 59 (the classic
        // "59 runs, take the maximum" rule of Wilks 1941).
        assert_eq!(quantile_bound_min_n(0.95, 0.95, Side::Upper).unwrap(), 59);
        assert_eq!(quantile_bound_min_n(0.05, 0.95, Side::Lower).unwrap(), 59);
        assert_eq!(
            quantile_bound_rank(58, 0.95, 0.95, Side::Upper).unwrap(),
            None
        );
        let (u, c) = quantile_bound_rank(59, 0.95, 0.95, Side::Upper)
            .unwrap()
            .unwrap();
        assert_eq!(u, 59);
        assert!((c - (1.0 - 0.95_f64.powi(59))).abs() < 1e-12);
        for n in 5..=200 {
            for (p, side) in [(0.95, Side::Upper), (0.05, Side::Lower), (0.5, Side::Upper)] {
                let min_n = quantile_bound_min_n(p, 0.9, side).unwrap();
                match quantile_bound_rank(n, p, 0.9, side).unwrap() {
                    Some((r, c)) => {
                        let indep = match side {
                            Side::Upper => coverage_by_recurrence(n, p, 0, r),
                            Side::Lower => coverage_by_recurrence(n, p, r, n + 1),
                        };
                        assert!(indep >= 0.9 - 1e-12 && (indep - c).abs() < 1e-12);
                        assert!(n >= min_n);
                    }
                    None => assert!(n < min_n, "n {n} p {p}"),
                }
            }
        }
    }

    #[test]
    fn median_interval_matches_the_textbook_table() {
        // Conover (1999) §3.2 / Hollander & Wolfe: for n = 10 the 95 % interval for the
        // median is [x(2), x(9)] with exact coverage 1 − 2·11/1024 = 0.97852.
        let r = quantile_interval_ranks(10, 0.5, 0.95).unwrap();
        assert_eq!(r, Some((2, 9)));
        let c = order_statistic_coverage(10, 0.5, 2, 9);
        assert!((c - (1.0 - 22.0 / 1024.0)).abs() < 1e-12);
    }
}
