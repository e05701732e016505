//! Means and differences of means: the Student-t interval of one mean, Welch's two-sample
//! difference (unequal variances) with its interval and test, the paired mean difference with
//! its t interval and test (the common-random-number comparison of sweep cells), and the BCa
//! bootstrap interval (Efron 1987) for skewed outputs such as impulse and retrieval time.
//!
//! The t quantile is `special::t_quantile` (statrs's inverse, polished by bisection on the
//! regularised-incomplete-beta CDF).

use crate::rng::SplitMix64;
use crate::special::{normal_cdf, normal_quantile, t_quantile, t_two_sided_p};
use crate::{alpha_of, check_finite, check_len, Estimate, Result, StatsError, TestResult};
use serde::Serialize;

/// Mean and unbiased (n − 1) variance, by Welford's update.
pub fn mean_variance(x: &[f64]) -> (f64, f64) {
    let (mut mean, mut m2) = (0.0, 0.0);
    for (i, &v) in x.iter().enumerate() {
        let d = v - mean;
        mean += d / (i + 1) as f64;
        m2 += d * (v - mean);
    }
    let var = if x.len() > 1 {
        m2 / (x.len() - 1) as f64
    } else {
        f64::NAN
    };
    (mean, var)
}

/// Student-t interval of the mean, two-sided: x̄ ± t_{n−1, 1−α/2} s/√n. Exact for normal data;
/// undercovers for skewed data at small n (use [`bca_mean`] there). Needs n ≥ 2.
pub fn student_t(x: &[f64], confidence: f64) -> Result<Estimate> {
    let alpha = alpha_of(confidence)?;
    check_len("student_t", x.len(), 2)?;
    check_finite("student_t", x)?;
    let n = x.len();
    let (mean, var) = mean_variance(x);
    let half = t_quantile(1.0 - alpha / 2.0, (n - 1) as f64) * (var / n as f64).sqrt();
    Ok(Estimate {
        estimate: mean,
        lower: mean - half,
        upper: mean + half,
        confidence,
        n,
        method: "student_t",
    })
}

/// A difference of means with its interval and the matching two-sided t test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanDifference {
    /// The difference and its interval (`method` names the estimator).
    pub difference: Estimate,
    /// Standard error of the difference.
    pub std_error: f64,
    /// Degrees of freedom of the t reference distribution.
    pub df: f64,
    /// t statistic and two-sided p-value of "difference = 0".
    pub test: TestResult,
}

/// Welch's difference x̄ − ȳ of two independent samples: Welch–Satterthwaite df, t interval
/// and test (SciPy `ttest_ind(x, y, equal_var=False)`). Needs n ≥ 2 in each sample.
pub fn welch_difference(x: &[f64], y: &[f64], confidence: f64) -> Result<MeanDifference> {
    let alpha = alpha_of(confidence)?;
    check_len("welch_difference: sample 1", x.len(), 2)?;
    check_len("welch_difference: sample 2", y.len(), 2)?;
    check_finite("welch_difference: sample 1", x)?;
    check_finite("welch_difference: sample 2", y)?;
    let (mx, vx) = mean_variance(x);
    let (my, vy) = mean_variance(y);
    let (ax, ay) = (vx / x.len() as f64, vy / y.len() as f64);
    let se = (ax + ay).sqrt();
    let df = if se > 0.0 {
        (ax + ay).powi(2) / (ax * ax / (x.len() - 1) as f64 + ay * ay / (y.len() - 1) as f64)
    } else {
        // Both samples constant: no variance to weigh; the interval has zero width anyway.
        (x.len() + y.len() - 2) as f64
    };
    difference_result(
        mx - my,
        se,
        df,
        alpha,
        confidence,
        x.len() + y.len(),
        "welch_t",
    )
}

/// Paired mean difference of a − b over the same cases (common random numbers): t interval and
/// test on the differences (SciPy `ttest_rel(a, b)`). Needs n ≥ 2 pairs.
pub fn paired_difference(a: &[f64], b: &[f64], confidence: f64) -> Result<MeanDifference> {
    let alpha = alpha_of(confidence)?;
    if a.len() != b.len() {
        return Err(StatsError::Length {
            what: "paired_difference",
            left: a.len(),
            right: b.len(),
        });
    }
    check_len("paired_difference", a.len(), 2)?;
    check_finite("paired_difference: a", a)?;
    check_finite("paired_difference: b", b)?;
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let (md, vd) = mean_variance(&d);
    let se = (vd / d.len() as f64).sqrt();
    difference_result(
        md,
        se,
        (d.len() - 1) as f64,
        alpha,
        confidence,
        d.len(),
        "paired_t",
    )
}

fn difference_result(
    diff: f64,
    se: f64,
    df: f64,
    alpha: f64,
    confidence: f64,
    n: usize,
    method: &'static str,
) -> Result<MeanDifference> {
    let half = t_quantile(1.0 - alpha / 2.0, df) * se;
    let (t, p) = if se > 0.0 {
        (diff / se, t_two_sided_p(diff / se, df))
    } else if diff == 0.0 {
        (f64::NAN, 1.0)
    } else {
        (diff.signum() * f64::INFINITY, 0.0)
    };
    Ok(MeanDifference {
        difference: Estimate {
            estimate: diff,
            lower: diff - half,
            upper: diff + half,
            confidence,
            n,
            method,
        },
        std_error: se,
        df,
        test: TestResult {
            statistic: t,
            p_value: p,
            method,
        },
    })
}

/// Mean of a slice (the statistic of [`bca_mean`]).
pub fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// BCa bootstrap interval of the mean (see [`bca`]).
pub fn bca_mean(x: &[f64], confidence: f64, resamples: usize, seed: u64) -> Result<Estimate> {
    bca(x, mean, confidence, resamples, seed)
}

/// Bias-corrected and accelerated bootstrap interval (Efron 1987; Efron & Tibshirani 1993
/// §14.3) of `statistic` over the sample `x`, as SciPy's `bootstrap(method="BCa")`: bias
/// z₀ = Φ⁻¹((#{θ*_b < θ̂} + #{θ*_b ≤ θ̂})/2B), acceleration from the jackknife, interval ends at the adjusted
/// percentiles of the B bootstrap values (linear interpolation, Hyndman–Fan type 7).
/// Deterministic: resample r is the r-th block of n indices of `SplitMix64::new(seed)`.
/// Needs n ≥ 3 and resamples ≥ 100 (≥ 2000 recommended for 95 % ends).
pub fn bca(
    x: &[f64],
    statistic: impl Fn(&[f64]) -> f64,
    confidence: f64,
    resamples: usize,
    seed: u64,
) -> Result<Estimate> {
    let alpha = alpha_of(confidence)?;
    check_len("bca", x.len(), 3)?;
    check_finite("bca", x)?;
    if resamples < 100 {
        return Err(StatsError::Parameter {
            what: "bca: resamples",
            value: resamples as f64,
            expected: "at least 100",
        });
    }
    let theta = statistic(x);
    let mut boot = bootstrap_values(x, &statistic, resamples, seed);
    let below = boot.iter().filter(|&&t| t < theta).count();
    let at_or_below = boot.iter().filter(|&&t| t <= theta).count();
    let z0 = normal_quantile((below + at_or_below) as f64 / (2 * resamples) as f64);
    let a = jackknife_acceleration(x, &statistic).ok_or(StatsError::Degenerate {
        what: "bca",
        why: "every leave-one-out statistic is equal (constant data?): no acceleration",
    })?;
    boot.sort_by(f64::total_cmp);
    let end = |z_alpha: f64| {
        let zs = z0 + z_alpha;
        let level = normal_cdf(z0 + zs / (1.0 - a * zs));
        crate::quantiles::type7_sorted(&boot, level)
    };
    let (lower, upper) = (
        end(normal_quantile(alpha / 2.0)),
        end(normal_quantile(1.0 - alpha / 2.0)),
    );
    if !(lower.is_finite() && upper.is_finite()) {
        return Err(StatsError::Degenerate {
            what: "bca",
            why: "all bootstrap values are on one side of the estimate (constant data?)",
        });
    }
    Ok(Estimate {
        estimate: theta,
        lower,
        upper,
        confidence,
        n: x.len(),
        method: "bca_bootstrap",
    })
}

fn bootstrap_values(
    x: &[f64],
    statistic: &impl Fn(&[f64]) -> f64,
    resamples: usize,
    seed: u64,
) -> Vec<f64> {
    let mut rng = SplitMix64::new(seed);
    let mut buf = vec![0.0; x.len()];
    (0..resamples)
        .map(|_| {
            for v in buf.iter_mut() {
                *v = x[rng.index(x.len())];
            }
            statistic(&buf)
        })
        .collect()
}

/// a = Σ(θ̄ − θ₍ᵢ₎)³ / (6 [Σ(θ̄ − θ₍ᵢ₎)²]^{3/2}) over the leave-one-out values θ₍ᵢ₎.
/// None when every θ₍ᵢ₎ is equal (SciPy returns NaN there).
fn jackknife_acceleration(x: &[f64], statistic: &impl Fn(&[f64]) -> f64) -> Option<f64> {
    let mut buf = Vec::with_capacity(x.len() - 1);
    let jack: Vec<f64> = (0..x.len())
        .map(|i| {
            buf.clear();
            buf.extend(
                x.iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, v)| *v),
            );
            statistic(&buf)
        })
        .collect();
    let jbar = mean(&jack);
    let (num, den) = jack.iter().fold((0.0, 0.0), |(n, d), &t| {
        let u = jbar - t;
        (n + u * u * u, d + u * u)
    });
    (den > 0.0).then(|| num / (6.0 * den.powf(1.5)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol * b.abs().max(1.0), "{a} vs {b}");
    }

    // Student's sleep data (Cushny & Peebles 1905, R `sleep`): extra hours of sleep under two
    // drugs, the same 10 patients.
    const SLEEP1: [f64; 10] = [0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0];
    const SLEEP2: [f64; 10] = [1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4];

    #[test]
    fn t_interval_matches_r_t_test() {
        // R t.test(sleep$extra[1:10]): mean 0.75, 95 % CI −0.5297804 to 2.0297804.
        let e = student_t(&SLEEP1, 0.95).unwrap();
        close(e.estimate, 0.75, 1e-14);
        close(e.lower, -0.529_780_4, 1e-7);
        close(e.upper, 2.029_780_4, 1e-7);
    }

    #[test]
    fn paired_and_welch_match_r_t_test() {
        // R t.test(extra ~ group, data = sleep, paired = TRUE): t = −4.0621, df = 9,
        // p = 0.002833, CI −2.4598858 to −0.7001142.
        let p = paired_difference(&SLEEP1, &SLEEP2, 0.95).unwrap();
        close(p.test.statistic, -4.062_128, 1e-6);
        close(p.test.p_value, 0.002_832_890, 1e-6);
        close(p.difference.lower, -2.459_885_8, 1e-7);
        close(p.difference.upper, -0.700_114_2, 1e-7);
        // Welch (R default t.test(extra ~ group)): t = −1.8608, df = 17.776, p = 0.07939,
        // CI −3.3654832 to 0.2054832.
        let w = welch_difference(&SLEEP1, &SLEEP2, 0.95).unwrap();
        close(w.test.statistic, -1.860_813, 1e-6);
        close(w.df, 17.776_4, 1e-4);
        close(w.test.p_value, 0.079_39, 1e-4);
        close(w.difference.lower, -3.365_483_2, 1e-7);
        close(w.difference.upper, 0.205_483_2, 1e-7);
    }

    #[test]
    fn bca_is_deterministic_and_brackets_the_mean() {
        let a = bca_mean(&SLEEP2, 0.95, 2000, 11).unwrap();
        let b = bca_mean(&SLEEP2, 0.95, 2000, 11).unwrap();
        assert_eq!(a, b);
        assert!(a.lower < a.estimate && a.estimate < a.upper);
        // The t interval of the same data is 0.8977 to 3.7623 (R t.test); the bootstrap one
        // is shorter by about √((n−1)/n) and t/z: expect ends within 0.4 of it.
        let t = student_t(&SLEEP2, 0.95).unwrap();
        assert!(
            (a.lower - t.lower).abs() < 0.4 && (a.upper - t.upper).abs() < 0.4,
            "{a:?}"
        );
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        assert!(student_t(&[1.0], 0.95).is_err());
        assert!(student_t(&[1.0, f64::NAN], 0.95).is_err());
        assert!(student_t(&[1.0, 2.0], 1.5).is_err());
        assert!(paired_difference(&[1.0, 2.0], &[1.0], 0.95).is_err());
        assert!(bca_mean(&[1.0, 1.0, 1.0, 1.0], 0.95, 1000, 1).is_err());
        let w = welch_difference(&[1.0, 1.0], &[2.0, 2.0, 2.0], 0.95).unwrap();
        assert_eq!(
            (w.difference.lower, w.difference.upper, w.test.p_value),
            (-1.0, -1.0, 0.0)
        );
    }
}
