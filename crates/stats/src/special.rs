//! Distribution functions the intervals and tests need: the standard normal CDF and quantile,
//! Student's t CDF and quantile, and the binomial CDF. CDFs come from `statrs` (regularised
//! incomplete beta) and `libm` (erfc, correctly rounded to an ulp or so); the t quantile starts from `statrs`'s inverse and is polished by
//! bisection on the CDF, so it is accurate to a few ulps of the CDF (checked against R's `qt`).

use statrs::distribution::{ContinuousCDF, Normal, StudentsT};
use statrs::function::beta::beta_reg;

/// Standard normal CDF Φ(x).
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// Standard normal upper tail 1 − Φ(x), accurate far in the tail.
pub fn normal_sf(x: f64) -> f64 {
    0.5 * libm::erfc(x / std::f64::consts::SQRT_2)
}

/// Standard normal quantile Φ⁻¹(p) for p in (0, 1).
pub fn normal_quantile(p: f64) -> f64 {
    Normal::new(0.0, 1.0)
        .map(|n| n.inverse_cdf(p))
        .unwrap_or(f64::NAN)
}

/// Above this many degrees of freedom the t distribution is computed from its normal limit with
/// the first terms of its expansion in 1/df (Abramowitz & Stegun 26.7.5 for the quantile, the
/// Paulson–Wallace form for the CDF): the neglected terms are below 1e-12 there, and the exact
/// incomplete-beta routes slow to a crawl as df grows (a 10¹²-case study's df).
pub const T_LARGE_DF: f64 = 1e6;

/// Student t CDF with `df` > 0 degrees of freedom.
pub fn t_cdf(x: f64, df: f64) -> f64 {
    if df > T_LARGE_DF {
        return normal_cdf(x * (1.0 - 1.0 / (4.0 * df)) / (1.0 + x * x / (2.0 * df)).sqrt());
    }
    let ix = beta_reg(0.5 * df, 0.5, df / (df + x * x));
    if x >= 0.0 {
        1.0 - 0.5 * ix
    } else {
        0.5 * ix
    }
}

/// Two-sided p-value of a t statistic, P(|T| ≥ |t|).
pub fn t_two_sided_p(t: f64, df: f64) -> f64 {
    if !t.is_finite() {
        return 0.0;
    }
    beta_reg(0.5 * df, 0.5, df / (df + t * t))
}

/// Student t quantile for p in (0, 1) and `df` > 0.
pub fn t_quantile(p: f64, df: f64) -> f64 {
    if p == 0.5 {
        return 0.0;
    }
    if p < 0.5 {
        return -t_quantile(1.0 - p, df);
    }
    if df > T_LARGE_DF {
        let z = normal_quantile(p);
        let (z3, z5) = (z * z * z, z * z * z * z * z);
        return z + (z3 + z) / (4.0 * df) + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * df * df);
    }
    let guess = StudentsT::new(0.0, 1.0, df)
        .map(|t| t.inverse_cdf(p))
        .unwrap_or(f64::NAN);
    let start = if guess.is_finite() && guess > 0.0 {
        guess
    } else {
        1.0
    };
    bisect_increasing(|x| t_cdf(x, df) - p, start)
}

/// Root of an increasing function on (0, ∞) by bracketing around `start` then bisection to
/// machine precision.
fn bisect_increasing(f: impl Fn(f64) -> f64, start: f64) -> f64 {
    let (mut lo, mut hi) = (start * 0.5, start * 2.0);
    while f(lo) > 0.0 && lo > 1e-300 {
        lo *= 0.5;
    }
    while f(hi) < 0.0 && hi < 1e300 {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Binomial CDF P(X ≤ k) for X ~ Binomial(n, p).
pub fn binomial_cdf(k: u64, n: u64, p: f64) -> f64 {
    if k >= n {
        return 1.0;
    }
    if p <= 0.0 {
        return 1.0;
    }
    if p >= 1.0 {
        return 0.0;
    }
    // P(X ≤ k) = I_{1−p}(n − k, k + 1).
    beta_reg((n - k) as f64, (k + 1) as f64, 1.0 - p)
}

/// Binomial upper tail P(X ≥ k).
pub fn binomial_sf_inclusive(k: u64, n: u64, p: f64) -> f64 {
    if k == 0 {
        return 1.0;
    }
    if k > n {
        return 0.0;
    }
    if p <= 0.0 {
        return 0.0;
    }
    if p >= 1.0 {
        return 1.0;
    }
    // P(X ≥ k) = I_p(k, n − k + 1).
    beta_reg(k as f64, (n - k + 1) as f64, p)
}

/// The p with `g(p) = target` for g decreasing in p on [0, 1], by bisection (60 halvings reach
/// the last bit of a double in [0, 1]).
pub(crate) fn bisect_unit(g: impl Fn(f64) -> f64, target: f64) -> f64 {
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if g(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod large_df_tests {
    use super::*;

    #[test]
    fn large_df_joins_the_exact_route_and_reaches_the_normal_limit() {
        // Either side of the switch agrees to far better than any interval needs.
        let below = t_quantile(0.975, T_LARGE_DF);
        let above = t_quantile(0.975, T_LARGE_DF * (1.0 + 1e-9));
        assert!((below - above).abs() < 1e-9, "{below} vs {above}");
        let c_below = t_cdf(2.0, T_LARGE_DF);
        let c_above = t_cdf(2.0, T_LARGE_DF * (1.0 + 1e-9));
        assert!((c_below - c_above).abs() < 1e-11, "{c_below} vs {c_above}");
        // df = 10^12: the normal quantile 1.959963984540054 (A&S Table 26.1), at once.
        assert!((t_quantile(0.975, 1e12) - 1.959963984540054).abs() < 1e-11);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol * b.abs().max(1.0), "{a} vs {b}");
    }

    #[test]
    fn normal_quantiles_match_tables() {
        // Abramowitz & Stegun 26.2 / R qnorm: qnorm(0.975) = 1.959963984540054,
        // qnorm(0.95) = 1.644853626951472, qnorm(0.995) = 2.575829303548901.
        close(normal_quantile(0.975), 1.959_963_984_540_054, 1e-14);
        close(normal_quantile(0.95), 1.644_853_626_951_472, 1e-14);
        close(normal_quantile(0.995), 2.575_829_303_548_901, 1e-14);
        close(normal_cdf(1.959_963_984_540_054), 0.975, 1e-15);
    }

    #[test]
    fn t_quantiles_match_scipy() {
        // SciPy 1.17 stats.t.ppf (Boost's inverse): t.ppf(0.975, 1) = 12.706204736174694,
        // t.ppf(0.975, 15) = 2.131449545559776, t.ppf(0.975, 63) = 1.998340542520741,
        // t.ppf(0.995, 3) = 5.840909309733355.
        close(t_quantile(0.975, 1.0), 12.706_204_736_174_694, 1e-11);
        close(t_quantile(0.975, 15.0), 2.131_449_545_559_776, 1e-11);
        close(t_quantile(0.975, 63.0), 1.998_340_542_520_741, 1e-11);
        close(t_quantile(0.995, 3.0), 5.840_909_309_733_355, 1e-11);
        close(t_quantile(0.025, 15.0), -2.131_449_545_559_776, 1e-11);
        close(t_cdf(2.131_449_545_559_776, 15.0), 0.975, 1e-13);
    }

    #[test]
    fn binomial_cdf_matches_direct_sum() {
        // Direct sum of C(10, j) 0.3^j 0.7^(10-j) for j ≤ 3: R pbinom(3, 10, 0.3) = 0.6496107184.
        close(binomial_cdf(3, 10, 0.3), 0.649_610_718_4, 1e-9);
        close(
            binomial_sf_inclusive(4, 10, 0.3),
            1.0 - 0.649_610_718_4,
            1e-9,
        );
        assert_eq!(binomial_cdf(10, 10, 0.3), 1.0);
    }
}
