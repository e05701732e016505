//! Proportions of binary outcomes: Wilson score and Clopper–Pearson exact intervals, one-sided
//! upper bounds for "P(event) ≤ c" constraints and the replicate count that can prove one,
//! Newcombe's hybrid-score interval for the difference of two independent proportions with the
//! pooled score test, and for paired binary data McNemar's exact test with Newcombe's paired
//! interval (his method 10).
//!
//! Bounds at 0 events and at n events are exactly 0 and 1 (set, not computed), so a report never
//! prints 1.39e-17.

use crate::special::{
    binomial_cdf, binomial_sf_inclusive, bisect_unit, normal_quantile, normal_sf,
};
use crate::{alpha_of, Estimate, Result, StatsError, TestResult};
use serde::Serialize;

fn check_counts(what: &'static str, k: u64, n: u64) -> Result<()> {
    if n == 0 {
        return Err(StatsError::TooFew {
            what,
            needed: 1,
            got: 0,
        });
    }
    if k > n {
        return Err(StatsError::Counts {
            what,
            count: k,
            trials: n,
        });
    }
    Ok(())
}

/// Wilson bounds for k of n with normal deviate z (two-sided use: z = Φ⁻¹(1 − α/2)).
fn wilson_bounds(k: u64, n: u64, z: f64) -> (f64, f64) {
    let (kf, nf) = (k as f64, n as f64);
    let p = kf / nf;
    let z2 = z * z;
    let denom = 1.0 + z2 / nf;
    let center = (p + z2 / (2.0 * nf)) / denom;
    let half = z / denom * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    let lower = if k == 0 {
        0.0
    } else {
        (center - half).max(0.0)
    };
    let upper = if k == n {
        1.0
    } else {
        (center + half).min(1.0)
    };
    (lower, upper)
}

/// Wilson score interval for k events in n trials, two-sided at `confidence` (Wilson 1927;
/// the same as SciPy's `binomtest(k, n).proportion_ci(confidence, method="wilson")`).
/// Coverage close to nominal on average over p, below it for some p near 0 and 1.
pub fn wilson(k: u64, n: u64, confidence: f64) -> Result<Estimate> {
    let alpha = alpha_of(confidence)?;
    check_counts("wilson", k, n)?;
    let (lower, upper) = wilson_bounds(k, n, normal_quantile(1.0 - alpha / 2.0));
    Ok(Estimate {
        estimate: k as f64 / n as f64,
        lower,
        upper,
        confidence,
        n: n as usize,
        method: "wilson",
    })
}

/// Clopper–Pearson lower bound: the p with P(X ≥ k | p) = tail (0 at k = 0).
fn cp_lower(k: u64, n: u64, tail: f64) -> f64 {
    if k == 0 {
        return 0.0;
    }
    // P(X ≥ k | p) increases with p; bisect_unit wants a decreasing function.
    bisect_unit(|p| -binomial_sf_inclusive(k, n, p), -tail)
}

/// Clopper–Pearson upper bound: the p with P(X ≤ k | p) = tail (1 at k = n).
fn cp_upper(k: u64, n: u64, tail: f64) -> f64 {
    if k == n {
        return 1.0;
    }
    bisect_unit(|p| binomial_cdf(k, n, p), tail)
}

/// Clopper–Pearson exact interval, two-sided at `confidence`: coverage ≥ nominal for every p
/// (Clopper & Pearson 1934; SciPy `proportion_ci(method="exact")`).
pub fn clopper_pearson(k: u64, n: u64, confidence: f64) -> Result<Estimate> {
    let alpha = alpha_of(confidence)?;
    check_counts("clopper_pearson", k, n)?;
    Ok(Estimate {
        estimate: k as f64 / n as f64,
        lower: cp_lower(k, n, alpha / 2.0),
        upper: cp_upper(k, n, alpha / 2.0),
        confidence,
        n: n as usize,
        method: "clopper_pearson",
    })
}

/// Which bound an upper-bound function uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum BoundMethod {
    /// Wilson score bound with z = Φ⁻¹(confidence).
    Wilson,
    /// Clopper–Pearson exact bound: coverage ≥ confidence for every p.
    ClopperPearson,
}

/// One-sided upper confidence bound on P(event) at `confidence`: lower = 0, upper = the bound.
/// Judges a constraint "P ≤ c": proven when `upper ≤ c`. (The two-sided 95 % Wilson interval's
/// upper end is the one-sided 97.5 % bound.)
pub fn upper_bound(k: u64, n: u64, confidence: f64, method: BoundMethod) -> Result<Estimate> {
    let alpha = alpha_of(confidence)?;
    check_counts("upper_bound", k, n)?;
    let (upper, name) = match method {
        BoundMethod::Wilson => (
            wilson_bounds(k, n, normal_quantile(confidence)).1,
            "wilson_upper_one_sided",
        ),
        BoundMethod::ClopperPearson => (cp_upper(k, n, alpha), "clopper_pearson_upper_one_sided"),
    };
    Ok(Estimate {
        estimate: k as f64 / n as f64,
        lower: 0.0,
        upper,
        confidence,
        n: n as usize,
        method: name,
    })
}

/// One-sided lower confidence bound on P(event) (upper = 1): judges "P ≥ c" or proves that a
/// constraint "P ≤ c" is violated when `lower > c`.
pub fn lower_bound(k: u64, n: u64, confidence: f64, method: BoundMethod) -> Result<Estimate> {
    let flipped = upper_bound(n.saturating_sub(k), n, confidence, method)?;
    Ok(Estimate {
        estimate: k as f64 / n as f64,
        lower: 1.0 - flipped.upper,
        upper: 1.0,
        method: match method {
            BoundMethod::Wilson => "wilson_lower_one_sided",
            BoundMethod::ClopperPearson => "clopper_pearson_lower_one_sided",
        },
        ..flipped
    })
}

/// The smallest n such that 0 events in n trials proves P < `c` with the one-sided bound at
/// `confidence` (Wilson: z²(1 − c)/c < n; Clopper–Pearson: (1 − c)ⁿ ≤ 1 − confidence).
pub fn zero_event_n(c: f64, confidence: f64, method: BoundMethod) -> Result<u64> {
    let alpha = alpha_of(confidence)?;
    if !(c > 0.0 && c < 1.0) {
        return Err(StatsError::Parameter {
            what: "zero_event_n: bound c",
            value: c,
            expected: "a probability in (0, 1)",
        });
    }
    let guess = match method {
        BoundMethod::Wilson => {
            let z = normal_quantile(confidence);
            z * z * (1.0 - c) / c
        }
        BoundMethod::ClopperPearson => alpha.ln() / (1.0 - c).ln(),
    };
    // Start below the closed form and step up with the bound itself, so rounding at the edge
    // is decided by the same function that judges constraints.
    let mut n = (guess.floor() as u64).saturating_sub(2).max(1);
    while upper_bound(0, n, confidence, method)?.upper >= c {
        n += 1;
    }
    Ok(n)
}

/// Difference p₁ − p₂ of two independent proportions with Newcombe's hybrid score interval
/// (Newcombe 1998, method 10: Wilson intervals of each proportion combined by square-and-add).
pub fn newcombe_difference(
    k1: u64,
    n1: u64,
    k2: u64,
    n2: u64,
    confidence: f64,
) -> Result<Estimate> {
    let w1 = wilson(k1, n1, confidence)?;
    let w2 = wilson(k2, n2, confidence)?;
    let (p1, p2) = (w1.estimate, w2.estimate);
    let d = p1 - p2;
    let lower = d - ((p1 - w1.lower).powi(2) + (w2.upper - p2).powi(2)).sqrt();
    let upper = d + ((w1.upper - p1).powi(2) + (p2 - w2.lower).powi(2)).sqrt();
    Ok(Estimate {
        estimate: d,
        lower: lower.max(-1.0),
        upper: upper.min(1.0),
        confidence,
        n: (n1 + n2) as usize,
        method: "newcombe_hybrid_score",
    })
}

/// Pooled two-proportion score test of p₁ = p₂, two-sided (the Pearson χ² test of the 2 × 2
/// table without continuity correction; statistic z, χ² = z²). p = 1 when both samples are all
/// events or all non-events.
pub fn two_proportion_score_test(k1: u64, n1: u64, k2: u64, n2: u64) -> Result<TestResult> {
    check_counts("two_proportion_score_test: sample 1", k1, n1)?;
    check_counts("two_proportion_score_test: sample 2", k2, n2)?;
    let (n1f, n2f) = (n1 as f64, n2 as f64);
    let pooled = (k1 + k2) as f64 / (n1f + n2f);
    let var = pooled * (1.0 - pooled) * (1.0 / n1f + 1.0 / n2f);
    let diff = k1 as f64 / n1f - k2 as f64 / n2f;
    let (z, p) = if var > 0.0 {
        let z = diff / var.sqrt();
        (z, (2.0 * normal_sf(z.abs())).min(1.0))
    } else {
        (0.0, 1.0)
    };
    Ok(TestResult {
        statistic: z,
        p_value: p,
        method: "two_proportion_score",
    })
}

/// A paired 2 × 2 table of binary outcomes over the same cases: `both` = event under A and B,
/// `only_a`, `only_b`, `neither`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct PairedTable {
    /// Event under both.
    pub both: u64,
    /// Event under A only.
    pub only_a: u64,
    /// Event under B only.
    pub only_b: u64,
    /// Event under neither.
    pub neither: u64,
}

impl PairedTable {
    /// Counts the table from two equally long outcome vectors.
    pub fn from_pairs(a: &[bool], b: &[bool]) -> Result<Self> {
        if a.len() != b.len() {
            return Err(StatsError::Length {
                what: "PairedTable::from_pairs",
                left: a.len(),
                right: b.len(),
            });
        }
        let mut t = PairedTable {
            both: 0,
            only_a: 0,
            only_b: 0,
            neither: 0,
        };
        for (&x, &y) in a.iter().zip(b) {
            match (x, y) {
                (true, true) => t.both += 1,
                (true, false) => t.only_a += 1,
                (false, true) => t.only_b += 1,
                (false, false) => t.neither += 1,
            }
        }
        Ok(t)
    }

    /// Number of pairs.
    pub fn n(&self) -> u64 {
        self.both + self.only_a + self.only_b + self.neither
    }
}

/// McNemar's exact test of P(A) = P(B) on paired data: the discordant pairs are
/// Binomial(b + c, ½) under the null; p = min(1, 2·P(X ≤ min(b, c))). Statistic: b − c.
pub fn mcnemar_exact(t: &PairedTable) -> TestResult {
    let (b, c) = (t.only_a, t.only_b);
    let p = if b + c == 0 {
        1.0
    } else {
        (2.0 * binomial_cdf(b.min(c), b + c, 0.5)).min(1.0)
    };
    TestResult {
        statistic: b as f64 - c as f64,
        p_value: p,
        method: "mcnemar_exact",
    }
}

/// P(A) − P(B) on paired data with Newcombe's paired hybrid score interval (Newcombe 1998,
/// paired method 10): Wilson intervals of both margins, combined with the correlation φ of the
/// table, which is shrunk towards 0 by n/2 when positive (his correction) and 0 when a margin is
/// empty.
pub fn newcombe_paired_difference(t: &PairedTable, confidence: f64) -> Result<Estimate> {
    let n = t.n();
    let (a, b, c, d) = (t.both, t.only_a, t.only_b, t.neither);
    let w1 = wilson(a + b, n, confidence)?;
    let w2 = wilson(a + c, n, confidence)?;
    let (p1, p2) = (w1.estimate, w2.estimate);
    let phi = paired_phi(a, b, c, d);
    let (dl1, du1) = (p1 - w1.lower, w1.upper - p1);
    let (dl2, du2) = (p2 - w2.lower, w2.upper - p2);
    let delta = (b as f64 - c as f64) / n as f64;
    let lower = delta
        - (dl1 * dl1 - 2.0 * phi * dl1 * du2 + du2 * du2)
            .max(0.0)
            .sqrt();
    let upper = delta
        + (du1 * du1 - 2.0 * phi * du1 * dl2 + dl2 * dl2)
            .max(0.0)
            .sqrt();
    Ok(Estimate {
        estimate: delta,
        lower: lower.max(-1.0),
        upper: upper.min(1.0),
        confidence,
        n: n as usize,
        method: "newcombe_paired_score",
    })
}

/// Newcombe's φ for the paired interval: (ad − bc − n/2)/√(margins) when ad − bc > n/2, 0 when
/// 0 ≤ ad − bc ≤ n/2, (ad − bc)/√(margins) when negative, 0 when a margin is 0.
fn paired_phi(a: u64, b: u64, c: u64, d: u64) -> f64 {
    let (a, b, c, d) = (a as f64, b as f64, c as f64, d as f64);
    let n = a + b + c + d;
    let margins = (a + b) * (c + d) * (a + c) * (b + d);
    if margins == 0.0 {
        return 0.0;
    }
    let cross = a * d - b * c;
    let corrected = if cross > n / 2.0 {
        cross - n / 2.0
    } else if cross < 0.0 {
        cross
    } else {
        0.0
    };
    corrected / margins.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol, "{a} vs {b}");
    }

    #[test]
    fn wilson_matches_published_values() {
        // Newcombe (1998a) Table I / SciPy binomtest(81, 263).proportion_ci(method="wilson"):
        // 81/263 → 0.2553 to 0.3662; 15/148 → 0.0624 to 0.1605; 0/20 → 0 to 0.1611;
        // 1/29 → 0.0061 to 0.1718.
        let w = wilson(81, 263, 0.95).unwrap();
        close(w.lower, 0.2553, 5e-5);
        close(w.upper, 0.3662, 5e-5);
        let w = wilson(15, 148, 0.95).unwrap();
        close(w.lower, 0.0624, 5e-5);
        close(w.upper, 0.1605, 5e-5);
        let w = wilson(0, 20, 0.95).unwrap();
        assert_eq!(w.lower, 0.0);
        close(w.upper, 0.1611, 5e-5);
        let w = wilson(1, 29, 0.95).unwrap();
        close(w.lower, 0.0061, 5e-5);
        close(w.upper, 0.1718, 5e-5);
    }

    #[test]
    fn bounds_are_exact_at_zero_and_all_events() {
        for n in [1, 2, 7, 16, 300, 6000] {
            for conf in [0.9, 0.95, 0.99] {
                assert_eq!(wilson(0, n, conf).unwrap().lower, 0.0);
                assert_eq!(wilson(n, n, conf).unwrap().upper, 1.0);
                assert_eq!(clopper_pearson(0, n, conf).unwrap().lower, 0.0);
                assert_eq!(clopper_pearson(n, n, conf).unwrap().upper, 1.0);
            }
        }
    }

    #[test]
    fn clopper_pearson_matches_closed_forms() {
        // At k = 0 the upper bound is 1 − (α/2)^{1/n}; at k = n the lower bound is (α/2)^{1/n}.
        let cp = clopper_pearson(0, 20, 0.95).unwrap();
        close(cp.upper, 1.0 - 0.025_f64.powf(1.0 / 20.0), 1e-12);
        let cp = clopper_pearson(20, 20, 0.95).unwrap();
        close(cp.lower, 0.025_f64.powf(1.0 / 20.0), 1e-12);
        // R binom.test(7, 20)$conf.int = 0.1539092 0.5921885 (Clopper–Pearson).
        let cp = clopper_pearson(7, 20, 0.95).unwrap();
        close(cp.lower, 0.153_909_2, 1e-7);
        close(cp.upper, 0.592_188_5, 1e-7);
    }

    #[test]
    fn fourteen_clean_replicates_and_the_n_needed() {
        // 0 of 14: the two-sided 95 % Wilson upper end (= one-sided 97.5 %) is
        // z²/(n + z²) = 3.8415/17.8415 = 0.2153 — the "below 21.5 %" of the tuning study.
        let b = upper_bound(0, 14, 0.975, BoundMethod::Wilson).unwrap();
        close(b.upper, 0.2153, 5e-5);
        close(b.upper, wilson(0, 14, 0.95).unwrap().upper, 1e-15);
        // P < 5 % from zero events: Wilson at 97.5 % needs n > z²·19 = 72.99 → 73 (the tuning
        // study's number); Clopper–Pearson at 97.5 %: n ≥ ln 0.025 / ln 0.95 = 71.9 → 72; at
        // 95 %: ln 0.05 / ln 0.95 = 58.4 → 59 (the "rule of three" neighbourhood: 3/59 ≈ 0.05).
        assert_eq!(zero_event_n(0.05, 0.975, BoundMethod::Wilson).unwrap(), 73);
        assert_eq!(
            zero_event_n(0.05, 0.975, BoundMethod::ClopperPearson).unwrap(),
            72
        );
        assert_eq!(
            zero_event_n(0.05, 0.95, BoundMethod::ClopperPearson).unwrap(),
            59
        );
        let cp = upper_bound(0, 14, 0.95, BoundMethod::ClopperPearson).unwrap();
        close(cp.upper, 1.0 - 0.05_f64.powf(1.0 / 14.0), 1e-12);
    }

    #[test]
    fn newcombe_difference_matches_newcombe_1998() {
        // Newcombe (1998a) Table II, method 10: 56/70 − 48/80 → 0.0524 to 0.3339;
        // 9/10 − 3/10 → 0.1705 to 0.8090; 6/7 − 2/7 → 0.0582 to 0.8062;
        // 5/56 − 0/29 → −0.0381 to 0.1926.
        let cases = [
            (56, 70, 48, 80, 0.0524, 0.3339),
            (9, 10, 3, 10, 0.1705, 0.8090),
            (6, 7, 2, 7, 0.0582, 0.8062),
            (5, 56, 0, 29, -0.0381, 0.1926),
        ];
        for (k1, n1, k2, n2, lo, hi) in cases {
            let d = newcombe_difference(k1, n1, k2, n2, 0.95).unwrap();
            close(d.lower, lo, 5e-5);
            close(d.upper, hi, 5e-5);
        }
    }

    #[test]
    fn score_test_is_pearson_chi_square() {
        // 56/70 vs 48/80: pooled p = 104/150; z² equals Pearson's χ² of the table
        // [[56, 14], [48, 32]] = 150·(56·32 − 14·48)² / (70·80·104·46) = 7.0234
        // (SciPy chi2_contingency(correction=False): 7.023411371237456, p 0.008045081368196585).
        let t = two_proportion_score_test(56, 70, 48, 80).unwrap();
        let chi2 = 150.0 * (56.0f64 * 32.0 - 14.0 * 48.0).powi(2) / (70.0 * 80.0 * 104.0 * 46.0);
        close(t.statistic * t.statistic, chi2, 1e-12);
        close(chi2, 7.023_411_371_237_456, 1e-12);
        close(t.p_value, 0.008_045_081_368_196_585, 1e-12);
    }

    #[test]
    fn mcnemar_exact_matches_binomial_sum() {
        // b = 1, c = 9: p = 2·(1 + 10)/2¹⁰ = 22/1024 = 0.021484375 (R mcnemar.exact,
        // binom.test(1, 10)).
        let t = PairedTable {
            both: 30,
            only_a: 1,
            only_b: 9,
            neither: 10,
        };
        close(mcnemar_exact(&t).p_value, 22.0 / 1024.0, 1e-14);
        let none = PairedTable {
            both: 3,
            only_a: 0,
            only_b: 0,
            neither: 4,
        };
        assert_eq!(mcnemar_exact(&none).p_value, 1.0);
    }

    #[test]
    fn paired_interval_reduces_to_unpaired_when_uncorrelated_and_is_zero_width_free() {
        // When φ = 0 (here ad − bc = 0) the paired interval is the square-and-add of the two
        // marginal Wilson intervals — Newcombe's construction.
        let t = PairedTable {
            both: 4,
            only_a: 6,
            only_b: 2,
            neither: 3,
        };
        assert_eq!(paired_phi(4, 6, 2, 3), 0.0);
        let n = t.n();
        let p = newcombe_paired_difference(&t, 0.95).unwrap();
        let w1 = wilson(10, n, 0.95).unwrap();
        let w2 = wilson(6, n, 0.95).unwrap();
        let lo = p.estimate
            - ((w1.estimate - w1.lower).powi(2) + (w2.upper - w2.estimate).powi(2)).sqrt();
        close(p.lower, lo, 1e-14);
        assert!(p.lower < p.estimate && p.estimate < p.upper);
    }

    #[test]
    fn paired_interval_covers_in_simulation() {
        // Correlated pairs: A = U < 0.30, B = U' < 0.25 with U' = U or independent with prob ½.
        // 4000 tables of n = 50; Newcombe reports coverage near nominal (0.95, slightly
        // conservative); require ≥ 0.93 (the simulation's sd is 0.0034).
        let mut g = crate::rng::SplitMix64::new(42);
        let truth = 0.30 - 0.25;
        let mut covered = 0;
        let reps = 4000;
        for _ in 0..reps {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for _ in 0..50 {
                let u = g.uniform();
                let v = if g.uniform() < 0.5 { u } else { g.uniform() };
                a.push(u < 0.30);
                b.push(v < 0.25);
            }
            let t = PairedTable::from_pairs(&a, &b).unwrap();
            let e = newcombe_paired_difference(&t, 0.95).unwrap();
            if e.lower <= truth && truth <= e.upper {
                covered += 1;
            }
        }
        let coverage = covered as f64 / reps as f64;
        assert!(coverage >= 0.93, "coverage {coverage}");
    }
}
