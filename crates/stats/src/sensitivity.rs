//! Sensitivity of outputs to sampled inputs: Spearman rank correlation and partial rank
//! correlation coefficients (PRCC) with Fisher-z intervals for any design, and first-order and
//! total Sobol indices from a Saltelli design — the Saltelli (2010) first-order and Jansen
//! (1999) total estimators that SALib's `sobol.analyze` uses, on the same row layout, with
//! bootstrap intervals.
//!
//! Saltelli layout (SALib's `calc_second_order=False` order): from a base matrix of N rows and
//! 2k columns in [0, 1) (A = first k columns, B = last k), the design has N·(k+2) rows; base row
//! j gives rows j(k+2) + 0 = A_j, j(k+2) + 1 + i = A_j with column i from B_j (i = 0…k−1), and
//! j(k+2) + k + 1 = B_j. Outputs are passed in that row order.

use crate::rng::SplitMix64;
use crate::special::{normal_quantile, t_two_sided_p};
use crate::{alpha_of, check_finite, check_len, Estimate, Result, StatsError};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Midranks 1…n (ties get the average of the ranks they span).
pub fn ranks(x: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && x[order[end]] == x[order[start]] {
            end += 1;
        }
        let mid = (start + end + 1) as f64 / 2.0; // average of ranks start+1 … end
        for &i in &order[start..end] {
            r[i] = mid;
        }
        start = end;
    }
    r
}

/// Pearson correlation; None when either vector is constant.
fn pearson(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        let (dx, dy) = (a - mx, b - my);
        sxy += dx * dy;
        sxx += dx * dx;
        syy += dy * dy;
    }
    (sxx > 0.0 && syy > 0.0).then(|| (sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0))
}

/// A (partial) rank correlation with its interval and test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Correlation {
    /// The coefficient and its Fisher-z interval.
    pub coefficient: Estimate,
    /// Two-sided p-value of "no correlation" (t test with n − 2 − q degrees of freedom, q the
    /// number of inputs partialled out; SciPy `spearmanr`'s p-value for q = 0).
    pub p_value: f64,
}

fn fisher_interval(r: f64, se: f64, confidence: f64) -> (f64, f64) {
    let z = normal_quantile(1.0 - (1.0 - confidence) / 2.0);
    let zr = r.clamp(-1.0 + 1e-15, 1.0 - 1e-15).atanh();
    ((zr - z * se).tanh(), (zr + z * se).tanh())
}

fn correlation_p(r: f64, df: f64) -> f64 {
    if r.abs() >= 1.0 {
        return 0.0;
    }
    t_two_sided_p(r * (df / (1.0 - r * r)).sqrt(), df)
}

/// Spearman's ρ (Pearson correlation of midranks) with the Fisher-z interval using Bonett &
/// Wright's (2000) standard error √((1 + ρ²/2)/(n − 3)). Needs n ≥ 4 and non-constant data.
pub fn spearman(x: &[f64], y: &[f64], confidence: f64) -> Result<Correlation> {
    alpha_of(confidence)?;
    if x.len() != y.len() {
        return Err(StatsError::Length {
            what: "spearman",
            left: x.len(),
            right: y.len(),
        });
    }
    check_len("spearman", x.len(), 4)?;
    check_finite("spearman: x", x)?;
    check_finite("spearman: y", y)?;
    let rho = pearson(&ranks(x), &ranks(y)).ok_or(StatsError::Degenerate {
        what: "spearman",
        why: "an input or the output is constant",
    })?;
    let n = x.len() as f64;
    let se = ((1.0 + rho * rho / 2.0) / (n - 3.0)).sqrt();
    let (lower, upper) = fisher_interval(rho, se, confidence);
    Ok(Correlation {
        coefficient: Estimate {
            estimate: rho,
            lower,
            upper,
            confidence,
            n: x.len(),
            method: "spearman_fisher_z_bonett_wright",
        },
        p_value: correlation_p(rho, n - 2.0),
    })
}

/// Partial rank correlation of each input column with the output (Iman & Conover 1980;
/// Marino et al. 2008): rank-transform everything, regress the ranks of input j and of the
/// output on the ranks of the other inputs (with intercept, least squares by QR), correlate
/// the residuals. Interval: Fisher z with standard error 1/√(n − 3 − q), q = k − 1 (Fisher
/// 1924 for partial correlations). Needs n ≥ k + 4.
pub fn prcc(inputs: &[&[f64]], output: &[f64], confidence: f64) -> Result<Vec<Correlation>> {
    alpha_of(confidence)?;
    let k = inputs.len();
    check_len("prcc: inputs", k, 1)?;
    let n = output.len();
    check_len("prcc: rows", n, k + 4)?;
    check_finite("prcc: output", output)?;
    for col in inputs {
        if col.len() != n {
            return Err(StatsError::Length {
                what: "prcc: input column vs output",
                left: col.len(),
                right: n,
            });
        }
        check_finite("prcc: input", col)?;
    }
    let ranked: Vec<Vec<f64>> = inputs.iter().map(|c| ranks(c)).collect();
    let ry = DVector::from_vec(ranks(output));
    let q = (k - 1) as f64;
    (0..k)
        .map(|j| {
            let others = DMatrix::from_fn(n, k, |r, c| match c {
                0 => 1.0,
                c if c <= j => ranked[c - 1][r],
                c => ranked[c][r],
            });
            let ex = residuals(&others, &DVector::from_column_slice(&ranked[j]))?;
            let ey = residuals(&others, &ry)?;
            let r = pearson(ex.as_slice(), ey.as_slice()).ok_or(StatsError::Degenerate {
                what: "prcc",
                why: "an input or the output is explained exactly by the other inputs",
            })?;
            let se = 1.0 / (n as f64 - 3.0 - q).sqrt();
            let (lower, upper) = fisher_interval(r, se, confidence);
            Ok(Correlation {
                coefficient: Estimate {
                    estimate: r,
                    lower,
                    upper,
                    confidence,
                    n,
                    method: "prcc_fisher_z",
                },
                p_value: correlation_p(r, n as f64 - 2.0 - q),
            })
        })
        .collect()
}

/// y minus its least-squares projection on the columns of x (thin QR; x must have full rank).
fn residuals(x: &DMatrix<f64>, y: &DVector<f64>) -> Result<DVector<f64>> {
    let qr = x.clone().qr();
    let r = qr.r();
    let scale = r.diagonal().amax().max(f64::MIN_POSITIVE);
    if r.diagonal().iter().any(|d| d.abs() <= 1e-10 * scale) {
        return Err(StatsError::Degenerate {
            what: "prcc",
            why: "the inputs are collinear (a constant or duplicated input column)",
        });
    }
    let q = qr.q();
    Ok(y - &q * (q.transpose() * y))
}

/// The Saltelli design's input rows (module doc for the order) from an N × 2k base matrix,
/// row-major; returns N·(k+2) rows of k values, row-major.
pub fn saltelli_layout(base: &[f64], n: usize, k: usize) -> Result<Vec<f64>> {
    check_len("saltelli_layout: base rows", n, 1)?;
    check_len("saltelli_layout: inputs", k, 1)?;
    if base.len() != n * 2 * k {
        return Err(StatsError::Length {
            what: "saltelli_layout: base length vs N·2k",
            left: base.len(),
            right: n * 2 * k,
        });
    }
    check_finite("saltelli_layout: base", base)?;
    let mut rows = Vec::with_capacity(n * (k + 2) * k);
    for j in 0..n {
        let (a, b) = base[j * 2 * k..(j + 1) * 2 * k].split_at(k);
        rows.extend_from_slice(a);
        for i in 0..k {
            rows.extend(
                a.iter()
                    .enumerate()
                    .map(|(c, &v)| if c == i { b[c] } else { v }),
            );
        }
        rows.extend_from_slice(b);
    }
    Ok(rows)
}

/// First-order and total indices of one input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SobolIndex {
    /// S₁ (Saltelli 2010) with its bootstrap interval.
    pub first_order: Estimate,
    /// S_T (Jansen 1999) with its bootstrap interval.
    pub total: Estimate,
    /// Bootstrap standard deviation of S₁.
    pub first_order_sd: f64,
    /// Bootstrap standard deviation of S_T.
    pub total_sd: f64,
}

/// Split outputs in layout order into A, B and the k AB columns (each N long).
fn split_layout(y: &[f64], n: usize, k: usize) -> (Vec<f64>, Vec<f64>, Vec<Vec<f64>>) {
    let step = k + 2;
    let a = (0..n).map(|j| y[j * step]).collect();
    let b = (0..n).map(|j| y[j * step + k + 1]).collect();
    let ab = (0..k)
        .map(|i| (0..n).map(|j| y[j * step + 1 + i]).collect())
        .collect();
    (a, b, ab)
}

/// S₁ = mean(f_B (f_ABᵢ − f_A)) / V and S_T = ½ mean((f_A − f_ABᵢ)²) / V over the base rows
/// `idx`, V the population variance of f_A ∪ f_B — SALib's `first_order`/`total_order`.
fn sobol_point(a: &[f64], b: &[f64], ab: &[f64], idx: &[usize]) -> (f64, f64) {
    let m = idx.len() as f64;
    let (mut s1, mut st, mut sum, mut sum2) = (0.0, 0.0, 0.0, 0.0);
    for &j in idx {
        s1 += b[j] * (ab[j] - a[j]);
        st += (a[j] - ab[j]).powi(2);
        sum += a[j] + b[j];
        sum2 += a[j] * a[j] + b[j] * b[j];
    }
    let mean = sum / (2.0 * m);
    let var = sum2 / (2.0 * m) - mean * mean;
    if var <= f64::EPSILON {
        return (0.0, 0.0);
    }
    (s1 / m / var, 0.5 * st / m / var)
}

/// First-order and total Sobol indices of each of the k inputs from outputs `y` in Saltelli
/// layout order (length N·(k+2)), as SALib's `sobol.analyze(calc_second_order=False)`: y is
/// standardised over all rows first; the interval is estimate ± z·sd over `resamples`
/// bootstrap resamples of the N base rows (SALib's normal-approximation interval). Resample r
/// draws its N row indices as the r-th block of `SplitMix64::new(seed)`.
pub fn sobol_indices(
    y: &[f64],
    k: usize,
    confidence: f64,
    resamples: usize,
    seed: u64,
) -> Result<Vec<SobolIndex>> {
    alpha_of(confidence)?;
    check_len("sobol_indices: inputs", k, 1)?;
    check_finite("sobol_indices: outputs", y)?;
    if !y.len().is_multiple_of(k + 2) || y.len() < 2 * (k + 2) {
        return Err(StatsError::Length {
            what: "sobol_indices: outputs vs a multiple N·(k+2), N ≥ 2",
            left: y.len(),
            right: k + 2,
        });
    }
    if resamples < 2 {
        return Err(StatsError::Parameter {
            what: "sobol_indices: resamples",
            value: resamples as f64,
            expected: "at least 2 (100–1000 usual)",
        });
    }
    let n = y.len() / (k + 2);
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let sd = (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / y.len() as f64).sqrt();
    if sd <= f64::EPSILON * mean.abs().max(1.0) {
        return Err(StatsError::Degenerate {
            what: "sobol_indices",
            why: "the output is constant",
        });
    }
    let ys: Vec<f64> = y.iter().map(|v| (v - mean) / sd).collect();
    let (a, b, ab) = split_layout(&ys, n, k);
    let all: Vec<usize> = (0..n).collect();
    let boot = bootstrap_sobol(&a, &b, &ab, resamples, seed);
    let z = normal_quantile(0.5 + confidence / 2.0);
    Ok(ab
        .iter()
        .enumerate()
        .map(|(i, abi)| {
            let (s1, st) = sobol_point(&a, &b, abi, &all);
            let sd1 = sample_sd(boot.iter().map(|r| r[i].0));
            let sdt = sample_sd(boot.iter().map(|r| r[i].1));
            let est = |v: f64, s: f64, method| Estimate {
                estimate: v,
                lower: v - z * s,
                upper: v + z * s,
                confidence,
                n,
                method,
            };
            SobolIndex {
                first_order: est(s1, sd1, "sobol_saltelli2010_bootstrap"),
                total: est(st, sdt, "sobol_jansen_bootstrap"),
                first_order_sd: sd1,
                total_sd: sdt,
            }
        })
        .collect())
}

/// (S₁, S_T) of every input for each bootstrap resample of the N base rows; one index
/// buffer is reused, so memory is O(N + resamples·k).
fn bootstrap_sobol(
    a: &[f64],
    b: &[f64],
    ab: &[Vec<f64>],
    resamples: usize,
    seed: u64,
) -> Vec<Vec<(f64, f64)>> {
    let n = a.len();
    let mut rng = SplitMix64::new(seed);
    let mut idx = vec![0usize; n];
    (0..resamples)
        .map(|_| {
            for v in idx.iter_mut() {
                *v = rng.index(n);
            }
            ab.iter().map(|abi| sobol_point(a, b, abi, &idx)).collect()
        })
        .collect()
}

fn sample_sd(values: impl Iterator<Item = f64> + Clone) -> f64 {
    let n = values.clone().count() as f64;
    let mean = values.clone().sum::<f64>() / n;
    (values.map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn midranks_average_ties() {
        assert_eq!(ranks(&[10.0, 20.0, 20.0, 5.0]), vec![2.0, 3.5, 3.5, 1.0]);
    }

    #[test]
    fn spearman_matches_textbook_example() {
        // Perfect monotone (non-linear) relation: ρ = 1 exactly.
        let x = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let y: Vec<f64> = x.iter().map(|v: &f64| v.powi(3)).collect();
        assert_eq!(spearman(&x, &y, 0.95).unwrap().coefficient.estimate, 1.0);
        // Without ties ρ = 1 − 6Σd²/(n(n² − 1)): ranks (1..5) vs (2, 1, 4, 3, 5): Σd² = 4,
        // ρ = 1 − 24/120 = 0.8; SciPy 1.17 spearmanr p-value 0.10408803866182788 (t with 3 df).
        let s = spearman(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 1.0, 4.0, 3.0, 5.0], 0.95).unwrap();
        assert!((s.coefficient.estimate - 0.8).abs() < 1e-15);
        assert!(
            (s.p_value - 0.104_088_038_661_827_88).abs() < 1e-12,
            "{}",
            s.p_value
        );
    }

    #[test]
    fn prcc_of_a_pure_additive_model_and_linear_confounding() {
        // y = x₀ + 0.001·u (u independent): PRCC of x₀ ≈ 1, of the noise-free decoy x₁ (which is
        // correlated with x₀) ≈ 0 — the partial removes x₀'s share.
        let mut g = SplitMix64::new(3);
        let n = 400;
        let x0: Vec<f64> = (0..n).map(|_| g.uniform()).collect();
        let x1: Vec<f64> = x0.iter().map(|v| v + 0.3 * g.uniform()).collect();
        let y: Vec<f64> = x0.iter().map(|v| v + 0.001 * g.uniform()).collect();
        let p = prcc(&[&x0, &x1], &y, 0.95).unwrap();
        assert!(p[0].coefficient.estimate > 0.99, "{:?}", p[0]);
        assert!(p[1].coefficient.estimate.abs() < 0.15, "{:?}", p[1]);
        let s = spearman(&x1, &y, 0.95).unwrap();
        assert!(
            s.coefficient.estimate > 0.8,
            "the raw rank correlation is confounded"
        );
    }

    #[test]
    fn layout_rows_follow_the_documented_order() {
        // N = 1, k = 2: base row (a0, a1, b0, b1).
        let rows = saltelli_layout(&[0.1, 0.2, 0.7, 0.8], 1, 2).unwrap();
        assert_eq!(rows, vec![0.1, 0.2, 0.7, 0.2, 0.1, 0.8, 0.7, 0.8]);
        assert!(saltelli_layout(&[0.1, 0.2, 0.7], 1, 2).is_err());
    }
}
