//! Running estimates for the report's convergence plots: after each case k = 1…n, the mean with
//! its Student-t band and the proportion with its Wilson band — "does the study have enough
//! cases?". Computed in one pass (Welford), O(n) plus one t quantile per point.

use crate::proportions::wilson;
use crate::special::t_quantile;
use crate::{alpha_of, check_finite, Result};
use serde::Serialize;

/// One point of a running estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RunningPoint {
    /// Number of cases so far.
    pub n: usize,
    /// Estimate over the first n cases.
    pub estimate: f64,
    /// Lower end of the band.
    pub lower: f64,
    /// Upper end of the band.
    pub upper: f64,
}

/// A running estimate with its method name.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunningEstimate {
    /// One point per case count, from n = 2 (mean) or n = 1 (proportion).
    pub points: Vec<RunningPoint>,
    /// Confidence level of the band.
    pub confidence: f64,
    /// `"student_t"` or `"wilson"`.
    pub method: &'static str,
}

/// Running mean of `x` in case order with its t band, from n = 2.
pub fn running_mean(x: &[f64], confidence: f64) -> Result<RunningEstimate> {
    let alpha = alpha_of(confidence)?;
    check_finite("running_mean", x)?;
    let (mut mean, mut m2) = (0.0, 0.0);
    let mut points = Vec::with_capacity(x.len().saturating_sub(1));
    for (i, &v) in x.iter().enumerate() {
        let d = v - mean;
        mean += d / (i + 1) as f64;
        m2 += d * (v - mean);
        let n = i + 1;
        if n >= 2 {
            let half = t_quantile(1.0 - alpha / 2.0, (n - 1) as f64)
                * (m2 / (n - 1) as f64 / n as f64).sqrt();
            points.push(RunningPoint {
                n,
                estimate: mean,
                lower: mean - half,
                upper: mean + half,
            });
        }
    }
    Ok(RunningEstimate {
        points,
        confidence,
        method: "student_t",
    })
}

/// Running proportion of `events` in case order with its Wilson band, from n = 1.
pub fn running_proportion(events: &[bool], confidence: f64) -> Result<RunningEstimate> {
    alpha_of(confidence)?;
    let mut k = 0u64;
    let mut points = Vec::with_capacity(events.len());
    for (i, &e) in events.iter().enumerate() {
        k += u64::from(e);
        let w = wilson(k, (i + 1) as u64, confidence)?;
        points.push(RunningPoint {
            n: i + 1,
            estimate: w.estimate,
            lower: w.lower,
            upper: w.upper,
        });
    }
    Ok(RunningEstimate {
        points,
        confidence,
        method: "wilson",
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::means::{mean_variance, student_t};

    #[test]
    fn running_points_equal_the_batch_estimates() {
        let x: Vec<f64> = (0..50)
            .map(|i| ((i * 37) % 11) as f64 + 0.5 * i as f64)
            .collect();
        let r = running_mean(&x, 0.95).unwrap();
        assert_eq!(r.points.len(), 49);
        for p in [&r.points[0], &r.points[20], &r.points[48]] {
            let batch = student_t(&x[..p.n], 0.95).unwrap();
            assert!((p.estimate - batch.estimate).abs() < 1e-12);
            assert!((p.lower - batch.lower).abs() < 1e-10);
        }
        assert_eq!(mean_variance(&x).0, r.points[48].estimate);
        let e: Vec<bool> = (0..30).map(|i| i % 7 == 0).collect();
        let r = running_proportion(&e, 0.95).unwrap();
        let last = r.points[29];
        let w = wilson(5, 30, 0.95).unwrap();
        assert_eq!(
            (last.estimate, last.lower, last.upper),
            (w.estimate, w.lower, w.upper)
        );
        // The first case is an event: 1 of 1 has an upper bound of exactly 1.
        assert_eq!(r.points[0].upper, 1.0);
    }
}
