//! The shift of a quantile between two independent samples, with a distribution-free interval.
//!
//! For samples X (baseline) and Y (candidate) the estimate is Q_Y(p) − Q_X(p) (type-7
//! quantiles). The interval combines the exact order-statistic intervals [x₍ₗ₎, x₍ᵤ₎] and
//! [y₍ₗ'₎, y₍ᵤ'₎], each at level √confidence: [y₍ₗ'₎ − x₍ᵤ₎, y₍ᵤ'₎ − x₍ₗ₎]. Because the samples are
//! independent, both intervals cover their quantiles at once with probability c_X·c_Y ≥
//! confidence (c the exact binomial coverages), and whenever both cover, the difference lies
//! in the combined interval — so its coverage is at least `confidence` for any continuous
//! distributions. It is conservative (wider than needed); when either sample is too small for
//! a √confidence order-statistic interval the shift has none and `min_n` says which n would.

use crate::quantiles::{quantile_interval, quantile_interval_min_n};
use crate::{alpha_of, Result};
use serde::Serialize;

/// A quantile shift Q_Y(p) − Q_X(p) with its interval, or the reason it has none.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct QuantileShift {
    /// The probability p.
    pub p: f64,
    /// Q_Y(p) − Q_X(p).
    pub estimate: f64,
    /// Lower bound (None: not attainable).
    pub lower: Option<f64>,
    /// Upper bound (None: not attainable).
    pub upper: Option<f64>,
    /// Nominal level of the interval.
    pub confidence: f64,
    /// Guaranteed coverage c_X·c_Y of the interval (None: not attainable).
    pub coverage: Option<f64>,
    /// The least size of each sample at which the interval is attainable.
    pub min_n: usize,
    /// `"order_statistic_product"`.
    pub method: &'static str,
}

/// The shift of the p-quantile from `x` (baseline) to `y` (candidate), see the module doc.
pub fn quantile_shift(x: &[f64], y: &[f64], p: f64, confidence: f64) -> Result<QuantileShift> {
    alpha_of(confidence)?;
    let each = confidence.sqrt();
    let qx = quantile_interval(x, p, each)?;
    let qy = quantile_interval(y, p, each)?;
    let (lower, upper, coverage) = match (qx.interval, qy.interval) {
        (Some(ix), Some(iy)) => (
            Some(iy.lower - ix.upper),
            Some(iy.upper - ix.lower),
            Some(ix.coverage * iy.coverage),
        ),
        _ => (None, None, None),
    };
    Ok(QuantileShift {
        p,
        estimate: qy.estimate - qx.estimate,
        lower,
        upper,
        confidence,
        coverage,
        min_n: quantile_interval_min_n(p, each)?,
        method: "order_statistic_product",
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    #[test]
    fn a_pure_location_shift_is_inside_the_interval() {
        let x: Vec<f64> = (1..=200).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|v| v + 10.0).collect();
        let s = quantile_shift(&x, &y, 0.5, 0.95).unwrap();
        assert!((s.estimate - 10.0).abs() < 1e-12);
        let (lo, hi) = (s.lower.unwrap(), s.upper.unwrap());
        assert!(lo < 10.0 && 10.0 < hi, "{lo} {hi}");
        assert!(s.coverage.unwrap() >= 0.95);
    }

    #[test]
    fn small_samples_are_not_attainable_with_the_n_needed() {
        // Each interval at √0.95 = 0.97468: for p = 0.05 the least n with
        // 1 − 0.95ⁿ − 0.05ⁿ ≥ 0.97468 is ⌈ln(0.02532)/ln(0.95)⌉ = 72.
        let x: Vec<f64> = (1..=30).map(f64::from).collect();
        let s = quantile_shift(&x, &x, 0.05, 0.95).unwrap();
        assert!(s.lower.is_none() && s.coverage.is_none());
        assert_eq!(s.min_n, 72);
    }

    #[test]
    fn simulated_coverage_is_at_least_nominal() {
        // Normal baseline N(0, 1), candidate N(0.3, 1.5²): true p90 shift
        // 0.3 + (1.5 − 1)·1.281552 = 0.940776 (Φ⁻¹(0.9) = 1.2815516). 2000 replications: a
        // coverage of 0.95 has a standard error 0.0049, so 0.94 is a 2-sigma floor; the method is
        // conservative and covers well above it.
        let mut rng = SplitMix64::new(42);
        let truth = 0.3 + 0.5 * 1.281_551_565_545;
        let mut covered = 0;
        let reps = 2000;
        for _ in 0..reps {
            let x: Vec<f64> = (0..80).map(|_| rng.normal()).collect();
            let y: Vec<f64> = (0..120).map(|_| 0.3 + 1.5 * rng.normal()).collect();
            let s = quantile_shift(&x, &y, 0.9, 0.95).unwrap();
            if s.lower.unwrap() <= truth && truth <= s.upper.unwrap() {
                covered += 1;
            }
        }
        let c = covered as f64 / reps as f64;
        assert!(c >= 0.95, "coverage {c}");
    }
}
