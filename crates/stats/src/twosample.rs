//! Two- and k-sample distribution tests: Kolmogorov–Smirnov (two-sided, as SciPy's `ks_2samp`
//! with `method="auto"`) and the k-sample Anderson–Darling test of Scholz & Stephens (1987), as
//! SciPy's `anderson_ksamp` (its standardised statistic, its critical values and its p-value
//! from a quadratic fit of log(significance) against the critical values, capped to
//! [0.001, 0.25]), in the midrank form for ties (default) or the right-continuous form.

use crate::{check_finite, check_len, Result, StatsError};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Largest sample for which the KS p-value is computed exactly (SciPy's `MAX_AUTO_N`).
pub const KS_EXACT_MAX_N: usize = 10_000;

/// Outcome of the two-sample KS test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KsResult {
    /// D = sup |F₁ − F₂| over the pooled data.
    pub statistic: f64,
    /// Two-sided p-value P(D ≥ d) under "same continuous distribution".
    pub p_value: f64,
    /// `"ks_2samp_exact"` (lattice-path probability, max(n₁, n₂) ≤ 10 000) or
    /// `"ks_2samp_asymptotic"` (Kolmogorov limit with Stephens's correction).
    pub method: &'static str,
}

/// Two-sample two-sided Kolmogorov–Smirnov test. Exact p-value (ties treated as continuous, as
/// SciPy does) when max(n₁, n₂) ≤ [`KS_EXACT_MAX_N`], else the asymptotic Kolmogorov
/// distribution at (√m + 0.12 + 0.11/√m)·D with m = n₁n₂/(n₁+n₂) (Stephens 1970) — SciPy's
/// asymptotic branch uses `kstwo(round(m))`, which agrees to O(1/m) there.
pub fn ks_2samp(x: &[f64], y: &[f64]) -> Result<KsResult> {
    check_len("ks_2samp: sample 1", x.len(), 1)?;
    check_len("ks_2samp: sample 2", y.len(), 1)?;
    check_finite("ks_2samp: sample 1", x)?;
    check_finite("ks_2samp: sample 2", y)?;
    let (mut a, mut b) = (x.to_vec(), y.to_vec());
    a.sort_by(f64::total_cmp);
    b.sort_by(f64::total_cmp);
    let (m, n) = (a.len(), b.len());
    let (d_scaled, lcm) = ks_statistic_scaled(&a, &b);
    let d = d_scaled as f64 / lcm as f64;
    if m.max(n) <= KS_EXACT_MAX_N {
        return Ok(KsResult {
            statistic: d,
            p_value: ks_exact_p(m, n, d_scaled, lcm),
            method: "ks_2samp_exact",
        });
    }
    let en = (m as f64 * n as f64) / (m + n) as f64;
    let lambda = (en.sqrt() + 0.12 + 0.11 / en.sqrt()) * d;
    Ok(KsResult {
        statistic: d,
        p_value: kolmogorov_sf(lambda),
        method: "ks_2samp_asymptotic",
    })
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// D·lcm(m, n) as an integer (exact, so the p-value's boundary has no rounding) and lcm.
fn ks_statistic_scaled(a: &[f64], b: &[f64]) -> (u64, u64) {
    let (m, n) = (a.len(), b.len());
    let lcm = (m / gcd(m, n) * n) as u64;
    let (sa, sb) = (lcm / m as u64, lcm / n as u64);
    let (mut i, mut j, mut best) = (0usize, 0usize, 0u64);
    while i < m || j < n {
        // Step past every value equal to the next smallest one, in both samples.
        let v = match (a.get(i), b.get(j)) {
            (Some(&p), Some(&q)) => p.min(q),
            (Some(&p), None) => p,
            (None, Some(&q)) => q,
            (None, None) => break,
        };
        while i < m && a[i] <= v {
            i += 1;
        }
        while j < n && b[j] <= v {
            j += 1;
        }
        best = best.max((i as u64 * sa).abs_diff(j as u64 * sb));
    }
    (best, lcm)
}

/// P(D ≥ d) for samples of m and n: the probability that a uniformly random lattice path from
/// (0, 0) to (m, n) touches a point with |i·lcm/m − j·lcm/n| ≥ d·lcm. Computed as the mass a
/// Markov chain (step right with probability (m − i)/(m + n − i − j)) loses at that boundary,
/// so small p-values keep their relative precision. O(m·n) time, O(n) memory.
fn ks_exact_p(m: usize, n: usize, h: u64, lcm: u64) -> f64 {
    if h == 0 {
        return 1.0;
    }
    let (sa, sb) = (lcm / m as u64, lcm / n as u64);
    let mut row = vec![0.0_f64; n + 1];
    row[0] = 1.0;
    let mut absorbed = 0.0;
    for i in 0..=m {
        for j in 0..=n {
            if j > 0 {
                let rem = (m + n - i - (j - 1)) as f64;
                row[j] += row[j - 1] * (n - (j - 1)) as f64 / rem;
            }
            if (i as u64 * sa).abs_diff(j as u64 * sb) >= h {
                absorbed += row[j];
                row[j] = 0.0;
            }
        }
        if i < m {
            for (j, v) in row.iter_mut().enumerate() {
                let rem = m + n - i - j;
                *v = if rem > 0 {
                    *v * (m - i) as f64 / rem as f64
                } else {
                    0.0
                };
            }
        }
    }
    absorbed.clamp(0.0, 1.0)
}

/// Kolmogorov's limiting upper tail Q(λ) = 2 Σ_{k≥1} (−1)^{k−1} e^{−2k²λ²}; for small λ the
/// Jacobi-transformed series √(2π)/λ Σ e^{−(2k−1)²π²/(8λ²)} gives the CDF.
pub fn kolmogorov_sf(lambda: f64) -> f64 {
    if lambda <= 0.0 {
        return 1.0;
    }
    if lambda < 1.0 {
        let mut cdf = 0.0;
        for k in 1..=20 {
            let t = (2 * k - 1) as f64;
            cdf += (-(t * t) * std::f64::consts::PI.powi(2) / (8.0 * lambda * lambda)).exp();
        }
        return (1.0 - (std::f64::consts::TAU).sqrt() / lambda * cdf).clamp(0.0, 1.0);
    }
    let mut sf = 0.0;
    for k in 1..=100 {
        let kf = k as f64;
        let term = (-2.0 * kf * kf * lambda * lambda).exp();
        sf += if k % 2 == 1 { term } else { -term };
        if term < 1e-300 {
            break;
        }
    }
    (2.0 * sf).clamp(0.0, 1.0)
}

/// Outcome of the k-sample Anderson–Darling test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AndersonResult {
    /// Standardised statistic (A²_kN − (k − 1))/σ_N, as SciPy reports it.
    pub statistic: f64,
    /// Critical values at the significance levels of [`AD_SIGNIFICANCE`].
    pub critical_values: [f64; 7],
    /// Interpolated p-value, capped to [0.001, 0.25].
    pub p_value: f64,
    /// True when the p-value hit a cap (the true value is beyond it).
    pub p_capped: bool,
    /// `"anderson_ksamp_midrank"` or `"anderson_ksamp_right"`.
    pub method: &'static str,
}

/// Significance levels of the critical values (Scholz & Stephens 1987, Table 2).
pub const AD_SIGNIFICANCE: [f64; 7] = [0.25, 0.1, 0.05, 0.025, 0.01, 0.005, 0.001];

/// k-sample Anderson–Darling test (Scholz & Stephens 1987) of "all samples come from one
/// distribution". `midrank = true` is the version for ties (their A²akN, SciPy's default);
/// false is A²kN. Needs k ≥ 2 samples, each non-empty, and at least two distinct values.
pub fn anderson_ksamp(samples: &[&[f64]], midrank: bool) -> Result<AndersonResult> {
    check_len("anderson_ksamp: samples", samples.len(), 2)?;
    for s in samples {
        check_len("anderson_ksamp: sample", s.len(), 1)?;
        check_finite("anderson_ksamp", s)?;
    }
    let sorted: Vec<Vec<f64>> = samples
        .iter()
        .map(|s| {
            let mut v = s.to_vec();
            v.sort_by(f64::total_cmp);
            v
        })
        .collect();
    let mut pooled: Vec<f64> = sorted.iter().flatten().copied().collect();
    pooled.sort_by(f64::total_cmp);
    let mut distinct = pooled.clone();
    distinct.dedup();
    if distinct.len() < 2 {
        return Err(StatsError::Degenerate {
            what: "anderson_ksamp",
            why: "all observations are equal",
        });
    }
    let a2 = if midrank {
        ad_midrank(&sorted, &pooled, &distinct)
    } else {
        ad_right(&sorted, &pooled, &distinct)
    };
    let (statistic, critical_values) = ad_standardise(a2, &sorted, pooled.len());
    let (p_value, p_capped) = ad_p_value(statistic, &critical_values);
    Ok(AndersonResult {
        statistic,
        critical_values,
        p_value,
        p_capped,
        method: if midrank {
            "anderson_ksamp_midrank"
        } else {
            "anderson_ksamp_right"
        },
    })
}

/// Count of values < v (`strict`) or ≤ v in sorted data.
fn count_below(sorted: &[f64], v: f64, strict: bool) -> f64 {
    sorted.partition_point(|&x| if strict { x < v } else { x <= v }) as f64
}

fn ad_midrank(samples: &[Vec<f64>], pooled: &[f64], distinct: &[f64]) -> f64 {
    let big_n = pooled.len() as f64;
    let mut total = 0.0;
    for s in samples {
        let ni = s.len() as f64;
        let mut inner = 0.0;
        for &z in distinct {
            let left = count_below(pooled, z, true);
            let lj = count_below(pooled, z, false) - left;
            let bj = left + lj / 2.0;
            let fij = count_below(s, z, false) - count_below(s, z, true);
            let mij = count_below(s, z, false) - fij / 2.0;
            inner += lj / big_n * (big_n * mij - bj * ni).powi(2)
                / (bj * (big_n - bj) - big_n * lj / 4.0);
        }
        total += inner / ni;
    }
    total * (big_n - 1.0) / big_n
}

fn ad_right(samples: &[Vec<f64>], pooled: &[f64], distinct: &[f64]) -> f64 {
    let big_n = pooled.len() as f64;
    let mut total = 0.0;
    for s in samples {
        let ni = s.len() as f64;
        let mut inner = 0.0;
        let mut bj = 0.0;
        for &z in &distinct[..distinct.len() - 1] {
            let lj = count_below(pooled, z, false) - count_below(pooled, z, true);
            bj += lj;
            let mij = count_below(s, z, false);
            inner += lj / big_n * (big_n * mij - bj * ni).powi(2) / (bj * (big_n - bj));
        }
        total += inner / ni;
    }
    total
}

/// Scholz & Stephens's variance σ²_N and the standardised statistic with its critical values.
fn ad_standardise(a2: f64, samples: &[Vec<f64>], n_total: usize) -> (f64, [f64; 7]) {
    let k = samples.len() as f64;
    let big_n = n_total as f64;
    let hh: f64 = samples.iter().map(|s| 1.0 / s.len() as f64).sum();
    // h = Σ_{i=1}^{N−1} 1/i; g = Σ_{i=1}^{N−2} Σ_{j=i+1}^{N−1} 1/((N − i) j).
    let h: f64 = (1..n_total).map(|i| 1.0 / i as f64).sum();
    let mut g = 0.0;
    let mut tail = 0.0; // Σ_{i ≤ j−1} 1/(N − i) for the current j
    for j in 2..n_total {
        tail += 1.0 / (big_n - (j - 1) as f64);
        g += tail / j as f64;
    }
    let a = (4.0 * g - 6.0) * (k - 1.0) + (10.0 - 6.0 * g) * hh;
    let b = (2.0 * g - 4.0) * k * k + 8.0 * h * k + (2.0 * g - 14.0 * h - 4.0) * hh - 8.0 * h
        + 4.0 * g
        - 6.0;
    let c = (6.0 * h + 2.0 * g - 2.0) * k * k
        + (4.0 * h - 4.0 * g + 6.0) * k
        + (2.0 * h - 6.0) * hh
        + 4.0 * h;
    let d = (2.0 * h + 6.0) * k * k - 4.0 * h * k;
    let sigma2 = (a * big_n.powi(3) + b * big_n * big_n + c * big_n + d)
        / ((big_n - 1.0) * (big_n - 2.0) * (big_n - 3.0));
    let m = k - 1.0;
    let statistic = (a2 - m) / sigma2.sqrt();
    // Scholz & Stephens (1987) Table 2 interpolation coefficients (as in SciPy).
    const B0: [f64; 7] = [0.675, 1.281, 1.645, 1.96, 2.326, 2.573, 3.085];
    const B1: [f64; 7] = [-0.245, 0.25, 0.678, 1.149, 1.822, 2.364, 3.615];
    const B2: [f64; 7] = [-0.105, -0.305, -0.362, -0.391, -0.396, -0.345, -0.154];
    let mut crit = [0.0; 7];
    for i in 0..7 {
        crit[i] = B0[i] + B1[i] / m.sqrt() + B2[i] / m;
    }
    (statistic, crit)
}

/// SciPy's p-value: exp of the least-squares quadratic in the critical value fitted to
/// log(significance), capped at the table's ends.
fn ad_p_value(statistic: f64, crit: &[f64; 7]) -> (f64, bool) {
    let lo = crit.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = crit.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if statistic < lo {
        return (0.25, true);
    }
    if statistic > hi {
        return (0.001, true);
    }
    let x = DMatrix::from_fn(7, 3, |r, c| crit[r].powi(c as i32));
    let y = DVector::from_iterator(7, AD_SIGNIFICANCE.iter().map(|s| s.ln()));
    let coef = x
        .clone()
        .svd(true, true)
        .solve(&y, 1e-14)
        .unwrap_or_else(|_| DVector::zeros(3));
    let logp = coef[0] + coef[1] * statistic + coef[2] * statistic * statistic;
    (logp.exp(), false)
}

#[cfg(test)]
mod tests {
    use super::*;

    // Scholz & Stephens (1987) Example 1: smoothness of paper, four laboratories (also SciPy's
    // test_anderson_ksamp example).
    const T1: [f64; 8] = [38.7, 41.5, 43.8, 44.5, 45.5, 46.0, 47.7, 58.0];
    const T2: [f64; 8] = [39.2, 39.3, 39.7, 41.4, 41.8, 42.9, 43.3, 45.8];
    const T3: [f64; 8] = [34.0, 35.0, 39.0, 40.0, 43.0, 43.0, 44.0, 45.0];
    const T4: [f64; 8] = [34.0, 34.8, 34.8, 35.4, 37.2, 37.8, 41.2, 42.8];

    #[test]
    fn anderson_matches_scholz_stephens_example() {
        // Published: standardised A²kN = 4.449, A²akN = 4.480; SciPy's p-values 0.0021 and
        // 0.0020; critical values for k = 4 start 0.4985, 1.3237, 1.9158, 2.4930, 3.2459.
        let s: [&[f64]; 4] = [&T1, &T2, &T3, &T4];
        let r = anderson_ksamp(&s, false).unwrap();
        assert!((r.statistic - 4.449).abs() < 5e-4, "{}", r.statistic);
        assert!((r.p_value - 0.0021).abs() < 2.5e-4, "{}", r.p_value);
        let expected = [0.4985, 1.3237, 1.9158, 2.4930, 3.2459];
        for (c, e) in r.critical_values.iter().zip(expected) {
            assert!((c - e).abs() < 5e-5, "{c} vs {e}");
        }
        let r = anderson_ksamp(&s, true).unwrap();
        assert!((r.statistic - 4.480).abs() < 5e-4, "{}", r.statistic);
        assert!((r.p_value - 0.0020).abs() < 2.5e-4, "{}", r.p_value);
    }

    #[test]
    fn ks_statistic_and_exact_p_small_case() {
        // x = {1, 2, 3}, y = {4, 5, 6}: D = 1; P(D ≥ 1) = 2/C(6, 3) = 0.1 (the two extreme
        // paths) — SciPy ks_2samp gives pvalue 0.1.
        let r = ks_2samp(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]).unwrap();
        assert_eq!(r.statistic, 1.0);
        assert!((r.p_value - 0.1).abs() < 1e-14, "{}", r.p_value);
        // Interleaved: x = {1, 3, 5}, y = {2, 4, 6}: D = 1/3, p = 1.
        let r = ks_2samp(&[1.0, 3.0, 5.0], &[2.0, 4.0, 6.0]).unwrap();
        assert!((r.statistic - 1.0 / 3.0).abs() < 1e-15);
        assert!((r.p_value - 1.0).abs() < 1e-12);
    }

    #[test]
    fn ks_exact_agrees_with_brute_force_enumeration() {
        // All C(10, 5) = 252 orderings of 5 + 5 observations: P(D ≥ d) by counting.
        let (m, n) = (5usize, 5usize);
        let mut ds = Vec::new();
        for mask in 0u32..(1 << (m + n)) {
            if mask.count_ones() as usize != m {
                continue;
            }
            let (mut i, mut j, mut best) = (0i64, 0i64, 0i64);
            for bit in 0..(m + n) {
                if mask >> bit & 1 == 1 {
                    i += 1
                } else {
                    j += 1
                }
                best = best.max((i - j).abs());
            }
            ds.push(best);
        }
        for h in 1..=5 {
            let count = ds.iter().filter(|&&d| d >= h).count();
            let p = ks_exact_p(m, n, h as u64, 5);
            assert!((p - count as f64 / 252.0).abs() < 1e-14, "h {h}: {p}");
        }
    }

    #[test]
    fn kolmogorov_limit_matches_table() {
        // SciPy 1.17 stats.kstwobign.sf at 1.3581, 1.22385, 1.6276, 0.5, 0.9:
        // 0.04999963, 0.09999896, 0.01000154, 0.96394524, 0.39273071 (Smirnov's 5 %, 10 %, 1 %).
        let cases = [
            (1.358_1, 0.049_999_63),
            (1.223_85, 0.099_998_96),
            (1.627_6, 0.010_001_54),
            (0.5, 0.963_945_24),
            (0.9, 0.392_730_71),
        ];
        for (lambda, q) in cases {
            assert!((kolmogorov_sf(lambda) - q).abs() < 1e-8, "{lambda}");
        }
        // Both series agree where they meet (slope there is about −1.07).
        assert!((kolmogorov_sf(0.999_999) - kolmogorov_sf(1.0) - 1.07e-6).abs() < 2e-8);
    }
}
