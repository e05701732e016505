//! Multiple comparisons: Bonferroni and Holm adjusted p-values, and the "best of m cells"
//! helper — when the best of m sweep cells is picked from the data, its paired difference
//! against a baseline gets a Bonferroni-adjusted interval (level 1 − α/m), which covers
//! simultaneously for all m cells and so also for the picked one.

use crate::means::{paired_difference, MeanDifference};
use crate::{alpha_of, Result, StatsError};

/// Bonferroni-adjusted p-values min(1, m·pᵢ).
pub fn bonferroni(p: &[f64]) -> Vec<f64> {
    let m = p.len() as f64;
    p.iter().map(|&v| (v * m).min(1.0)).collect()
}

/// Holm's step-down adjusted p-values (Holm 1979; R `p.adjust(method = "holm")`): sorted
/// ascending, p₍ᵢ₎ × (m − i + 1), made monotone by a running maximum, capped at 1, returned in
/// the input order.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut adjusted = vec![0.0; m];
    let mut running = 0.0_f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

/// The per-comparison confidence level that makes m intervals hold simultaneously at
/// `family_confidence` (Bonferroni): 1 − (1 − family_confidence)/m.
pub fn bonferroni_confidence(family_confidence: f64, m: usize) -> Result<f64> {
    let alpha = alpha_of(family_confidence)?;
    if m == 0 {
        return Err(StatsError::Parameter {
            what: "bonferroni_confidence: m",
            value: 0.0,
            expected: "at least one comparison",
        });
    }
    Ok(1.0 - alpha / m as f64)
}

/// The paired mean difference picked − baseline for a cell picked as the best of `m`, with the
/// Bonferroni-adjusted t interval at `family_confidence` (method `"paired_t_bonferroni"`) and
/// the Bonferroni-adjusted p-value.
pub fn best_of_m_paired_difference(
    picked: &[f64],
    baseline: &[f64],
    m: usize,
    family_confidence: f64,
) -> Result<MeanDifference> {
    let level = bonferroni_confidence(family_confidence, m)?;
    let mut d = paired_difference(picked, baseline, level)?;
    d.difference.confidence = family_confidence;
    d.difference.method = "paired_t_bonferroni";
    d.test.p_value = (d.test.p_value * m as f64).min(1.0);
    d.test.method = "paired_t_bonferroni";
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holm_and_bonferroni_match_r_p_adjust() {
        // R: p.adjust(c(0.01, 0.04, 0.03, 0.005), "holm") = 0.03 0.06 0.06 0.02;
        //    p.adjust(..., "bonferroni") = 0.04 0.16 0.12 0.02.
        let p = [0.01, 0.04, 0.03, 0.005];
        let h = holm(&p);
        for (a, b) in h.iter().zip([0.03, 0.06, 0.06, 0.02]) {
            assert!((a - b).abs() < 1e-15, "{h:?}");
        }
        let b = bonferroni(&p);
        for (a, e) in b.iter().zip([0.04, 0.16, 0.12, 0.02]) {
            assert!((a - e).abs() < 1e-15, "{b:?}");
        }
        assert_eq!(bonferroni(&[0.5, 0.9]), vec![1.0, 1.0]);
    }

    #[test]
    fn best_of_m_interval_is_wider_than_the_single_one() {
        let a = [1.0, 2.5, 2.0, 3.1, 4.2, 3.3, 2.9, 3.8];
        let b = [0.5, 2.0, 2.2, 2.0, 3.0, 3.1, 2.0, 3.0];
        let single = paired_difference(&a, &b, 0.95).unwrap();
        let best = best_of_m_paired_difference(&a, &b, 72, 0.95).unwrap();
        assert!(best.difference.half_width() > single.difference.half_width());
        assert_eq!(best.difference.confidence, 0.95);
        // The 1 − 0.05/72 level uses t_{7, 1 − 0.05/144}: the half-width ratio equals the
        // quantile ratio.
        let ratio = best.difference.half_width() / single.difference.half_width();
        let q = crate::special::t_quantile(1.0 - 0.05 / 144.0, 7.0)
            / crate::special::t_quantile(0.975, 7.0);
        assert!((ratio - q).abs() < 1e-12);
    }
}
