//! `tether-stats`: the statistics every tether command reports — proportions, means, quantiles,
//! paired differences, two-sample tests, sensitivity indices, running estimates and
//! multiple-comparison adjustments — as pure functions: plain slices in, plain structs out, no
//! I/O, no threads, no global state. Every result carries `method: &'static str`, the name
//! printed in JSON reports, and enough (n, confidence, bounds) to report it without the inputs.
//! docs/statistics.md lists every estimator, its coverage and when it applies.
//!
//! Distribution functions come from `statrs` (Student t, regularised incomplete beta) and `libm`
//! (erfc);
//! quantiles that intervals rely on are polished here by bisection on those CDFs (`special`).
//! Resampling is deterministic: a bootstrap is a pure function of its inputs and its `seed`
//! (`rng::SplitMix64`).

pub mod means;
pub mod multiple;
pub mod planning;
pub mod proportions;
pub mod quantiles;
pub mod rng;
pub mod rqmc;
pub mod running;
pub mod sensitivity;
pub mod special;
pub mod twosample;

use serde::Serialize;

/// What can go wrong: every variant says which input and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatsError {
    /// A confidence level outside (0, 1).
    #[error("confidence level {value} is not in (0, 1)")]
    Confidence {
        /// The level given.
        value: f64,
    },
    /// Too few observations for the estimator.
    #[error("{what}: needs at least {needed} observations, got {got}")]
    TooFew {
        /// Which input.
        what: &'static str,
        /// Minimum count.
        needed: usize,
        /// Count given.
        got: usize,
    },
    /// A NaN or infinite value in the data.
    #[error("{what}: value {value} at index {index} is not finite")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Position in the slice (row-major for matrices).
        index: usize,
        /// The value.
        value: f64,
    },
    /// Slices that must have equal (or matching) lengths do not.
    #[error("{what}: lengths {left} and {right} do not match")]
    Length {
        /// Which inputs.
        what: &'static str,
        /// First length.
        left: usize,
        /// Second length.
        right: usize,
    },
    /// Counts that are impossible (more events than trials).
    #[error("{what}: {count} events out of {trials} trials")]
    Counts {
        /// Which input.
        what: &'static str,
        /// Events.
        count: u64,
        /// Trials.
        trials: u64,
    },
    /// A parameter outside its domain (a probability not in (0,1), zero resamples, …).
    #[error("{what} = {value}: expected {expected}")]
    Parameter {
        /// Which parameter.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// The data carry no information for the estimator (zero variance, a rank-deficient
    /// regression).
    #[error("{what}: {why}")]
    Degenerate {
        /// Which estimator.
        what: &'static str,
        /// Why.
        why: &'static str,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, StatsError>;

/// A point estimate with a confidence interval. One-sided bounds set the open side to the
/// parameter's natural limit (0 or 1 for a probability, ±∞ otherwise) and say so in `method`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// The point estimate.
    pub estimate: f64,
    /// Lower confidence bound.
    pub lower: f64,
    /// Upper confidence bound.
    pub upper: f64,
    /// Nominal confidence level of [lower, upper], e.g. 0.95.
    pub confidence: f64,
    /// Number of observations (cases, pairs or trials) the estimate is over.
    pub n: usize,
    /// Method name as printed in reports, e.g. `"wilson"`, `"student_t"`.
    pub method: &'static str,
}

impl Estimate {
    /// Half the interval's width (for two-sided intervals).
    pub fn half_width(&self) -> f64 {
        0.5 * (self.upper - self.lower)
    }
}

/// A hypothesis test's outcome.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TestResult {
    /// The test statistic (its meaning depends on `method`).
    pub statistic: f64,
    /// The p-value (two-sided unless `method` says otherwise).
    pub p_value: f64,
    /// Method name, e.g. `"mcnemar_exact"`, `"ks_2samp_exact"`.
    pub method: &'static str,
}

/// Checks a confidence level is in (0, 1) and returns α = 1 − level.
pub(crate) fn alpha_of(confidence: f64) -> Result<f64> {
    if confidence > 0.0 && confidence < 1.0 {
        Ok(1.0 - confidence)
    } else {
        Err(StatsError::Confidence { value: confidence })
    }
}

/// Checks every value is finite.
pub(crate) fn check_finite(what: &'static str, x: &[f64]) -> Result<()> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(StatsError::NonFinite {
            what,
            index,
            value: x[index],
        }),
        None => Ok(()),
    }
}

/// Checks there are at least `needed` values.
pub(crate) fn check_len(what: &'static str, len: usize, needed: usize) -> Result<()> {
    if len < needed {
        Err(StatsError::TooFew {
            what,
            needed,
            got: len,
        })
    } else {
        Ok(())
    }
}

/// Quantile shifts between two samples (appended; see the module).
pub mod shift;
