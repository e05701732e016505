//! Randomised quasi-Monte Carlo (RQMC) error estimates: K independent randomisations of one
//! low-discrepancy point set (Owen-scrambled Sobol' blocks, design `sobol` with
//! `scramblings = K`) give K independent, identically distributed, unbiased block estimates;
//! their mean is the estimate and the sample standard deviation of the K block values over √K
//! its standard error, with a Student t reference distribution of K − 1 degrees of freedom
//! (Owen 1997, "Scrambled net variance for integrals of smooth functions", Ann. Stat. 25;
//! L'Ecuyer & Lemieux 2002, "Recent advances in randomized quasi-Monte Carlo methods").
//!
//! The interval is exact when the block estimates are normal and close to nominal for K ≥ 8
//! otherwise (a scrambled-net mean of many points is close to normal); it says nothing about the
//! spread of the outputs, only about the error of their mean over the input distribution.
//! Binomial intervals (Wilson) treat the rows of one scrambling as independent trials, which
//! they are not; these intervals are the ones that hold for a Sobol' study.

use crate::means::mean_variance;
use crate::special::t_quantile;
use crate::{alpha_of, check_finite, check_len, Estimate, Result, StatsError};

/// Method name of both intervals in reports.
pub const METHOD: &str = "rqmc_student_t";

/// The RQMC interval of a mean from its K ≥ 2 block means (one per independent scrambling,
/// each over the same number of points): estimate x̄ = mean of the blocks, two-sided interval
/// x̄ ± t_{K−1, 1−α/2} · s/√K with s the sample standard deviation of the block means.
/// `n` of the result is K (the number of independent estimates), `method` is
/// `"rqmc_student_t"`. Errors: a confidence level outside (0, 1), K < 2, a non-finite value.
pub fn block_mean_interval(block_means: &[f64], confidence: f64) -> Result<Estimate> {
    let alpha = alpha_of(confidence)?;
    check_len("rqmc block means", block_means.len(), 2)?;
    check_finite("rqmc block means", block_means)?;
    let k = block_means.len();
    let (mean, var) = mean_variance(block_means);
    let half = t_quantile(1.0 - alpha / 2.0, (k - 1) as f64) * (var / k as f64).sqrt();
    Ok(Estimate {
        estimate: mean,
        lower: mean - half,
        upper: mean + half,
        confidence,
        n: k,
        method: METHOD,
    })
}

/// The RQMC interval of a probability from its K ≥ 2 block fractions (events / points of each
/// scrambling, each in [0, 1]): [`block_mean_interval`] clipped to [0, 1]. When every block
/// gives the same fraction (for example no event in any block) the interval has zero width:
/// the blocks carry no information on the error then, and a caller reporting a zero count
/// should also print a binomial bound over all rows.
pub fn block_fraction_interval(block_fractions: &[f64], confidence: f64) -> Result<Estimate> {
    if let Some(index) = block_fractions
        .iter()
        .position(|p| !(0.0..=1.0).contains(p))
    {
        return Err(StatsError::Parameter {
            what: "rqmc block fraction",
            value: block_fractions[index],
            expected: "a fraction in [0, 1]",
        });
    }
    let e = block_mean_interval(block_fractions, confidence)?;
    Ok(Estimate {
        lower: e.lower.max(0.0),
        upper: e.upper.min(1.0),
        ..e
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    #[test]
    fn interval_matches_a_hand_computation() {
        // Blocks 1, 2, 3, 4: mean 2.5, s² = (2.25 + 0.25 + 0.25 + 2.25)/3 = 5/3, s/√4 =
        // 0.6454972; t(3, 0.975) = 3.182446305 (Student t table) → half-width 2.0542603.
        let e = block_mean_interval(&[1.0, 2.0, 3.0, 4.0], 0.95).unwrap();
        assert_eq!(e.estimate, 2.5);
        assert!((e.half_width() - 2.054_260_3).abs() < 1e-6, "{e:?}");
        assert_eq!((e.n, e.method), (4, "rqmc_student_t"));
        let p = block_fraction_interval(&[0.0, 0.0, 0.25, 0.0], 0.95).unwrap();
        // Mean 0.0625, s = 0.125, s/2 = 0.0625, half 0.198903 → lower clipped to 0.
        assert_eq!(p.lower, 0.0);
        assert!((p.upper - (0.0625 + 3.182_446_305 * 0.0625)).abs() < 1e-8);
    }

    #[test]
    fn bad_inputs_are_refused() {
        assert!(block_mean_interval(&[1.0], 0.95).is_err());
        assert!(block_mean_interval(&[1.0, f64::NAN], 0.95).is_err());
        assert!(block_mean_interval(&[1.0, 2.0], 1.0).is_err());
        assert!(block_fraction_interval(&[0.5, 1.5], 0.95).is_err());
    }

    /// Coverage of the interval on a real RQMC estimator: K = 8 Cranley–Patterson-shifted
    /// copies of the 144-point Fibonacci lattice (generator (1, 89)) estimate
    /// ∫∫ eˣ y² dx dy = (e − 1)/3. 4000 repetitions give a standard error of 0.0034 on the
    /// coverage; the normal-quantile (z) interval would cover about 0.92 at K = 8.
    #[test]
    fn simulated_coverage_is_nominal() {
        let truth = (std::f64::consts::E - 1.0) / 3.0;
        let mut rng = SplitMix64::new(20_240_601);
        let (reps, k) = (4000, 8);
        let mut covered = 0;
        for _ in 0..reps {
            let blocks: Vec<f64> = (0..k).map(|_| lattice_block(&mut rng)).collect();
            let e = block_mean_interval(&blocks, 0.95).unwrap();
            covered += usize::from(e.lower <= truth && truth <= e.upper);
        }
        let coverage = covered as f64 / reps as f64;
        assert!((0.94..=0.96).contains(&coverage), "coverage {coverage}");
    }

    /// The same on normal block means, where the t interval is exact: a z interval, or a
    /// standard error over K instead of √K, would fail.
    #[test]
    fn coverage_on_normal_blocks_is_exact() {
        let mut rng = SplitMix64::new(7);
        let (reps, k) = (8000, 5);
        let mut covered = 0;
        for _ in 0..reps {
            let blocks: Vec<f64> = (0..k).map(|_| 3.0 + 0.5 * rng.normal()).collect();
            let e = block_mean_interval(&blocks, 0.90).unwrap();
            covered += usize::from(e.lower <= 3.0 && 3.0 <= e.upper);
        }
        // Standard error sqrt(0.9 · 0.1 / 8000) = 0.0034; z would give about 0.84 at K = 5.
        let coverage = covered as f64 / reps as f64;
        assert!((0.89..=0.91).contains(&coverage), "coverage {coverage}");
    }

    fn lattice_block(rng: &mut SplitMix64) -> f64 {
        let (n, g) = (144u32, 89u32);
        let (sx, sy) = (rng.uniform(), rng.uniform());
        let sum: f64 = (0..n)
            .map(|i| {
                let x = (f64::from(i) / f64::from(n) + sx).fract();
                let y = (f64::from(i * g % n) / f64::from(n) + sy).fract();
                x.exp() * y * y
            })
            .sum();
        sum / f64::from(n)
    }
}
