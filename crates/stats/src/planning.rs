//! Sample sizes before and during a study: the interval half-width a given number of cases will
//! give on a proportion (Wilson) or on a mean (Student t, from a pilot standard deviation), the
//! number of cases that reaches a target half-width, and the number of replicates that would
//! decide a constraint "P(event) ≤ c" if the observed proportion held (the answer to "undecided:
//! how many more?").
//!
//! Planning formulas evaluate the interval at the expected count k = p·n (a real number), so
//! they are smooth in n; the judgement itself always uses the integer count of the data.

use crate::proportions::{lower_bound, upper_bound, BoundMethod};
use crate::special::{normal_quantile, t_quantile};
use crate::{alpha_of, Result, StatsError};

/// Largest n the searches below consider (about 10¹² cases is beyond any study).
pub const MAX_PLANNED_N: u64 = 1 << 40;

fn check_probability(what: &'static str, p: f64, open: bool) -> Result<()> {
    let ok = if open {
        p > 0.0 && p < 1.0
    } else {
        (0.0..=1.0).contains(&p)
    };
    if ok {
        Ok(())
    } else {
        Err(StatsError::Parameter {
            what,
            value: p,
            expected: if open {
                "a probability in (0, 1)"
            } else {
                "a probability in [0, 1]"
            },
        })
    }
}

/// Half-width of the two-sided Wilson interval at `confidence` for a true proportion `p` and
/// `n` trials, evaluated at the expected count p·n (Wilson 1927; the same closed form as
/// [`crate::proportions::wilson`] with p̂ = p).
pub fn proportion_half_width(p: f64, n: u64, confidence: f64) -> Result<f64> {
    let alpha = alpha_of(confidence)?;
    check_probability("proportion_half_width: p", p, false)?;
    if n == 0 {
        return Err(StatsError::TooFew {
            what: "proportion_half_width",
            needed: 1,
            got: 0,
        });
    }
    let z = normal_quantile(1.0 - alpha / 2.0);
    let nf = n as f64;
    let z2 = z * z;
    Ok(z / (1.0 + z2 / nf) * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt())
}

/// Smallest n whose [`proportion_half_width`] at `p` is at most `half_width`.
pub fn n_for_proportion_half_width(p: f64, half_width: f64, confidence: f64) -> Result<u64> {
    if !(half_width > 0.0 && half_width < 0.5) {
        return Err(StatsError::Parameter {
            what: "n_for_proportion_half_width: half_width",
            value: half_width,
            expected: "a half-width in (0, 0.5)",
        });
    }
    smallest_n(|n| Ok(proportion_half_width(p, n, confidence)? <= half_width))?.ok_or(
        StatsError::Parameter {
            what: "n_for_proportion_half_width: half_width",
            value: half_width,
            expected: "a half-width reachable with at most 2^40 cases",
        },
    )
}

/// Half-width t_{1−α/2, n−1}·sd/√n of the Student t interval of a mean over `n` values with
/// standard deviation `sd` (n ≥ 2).
pub fn mean_half_width(sd: f64, n: u64, confidence: f64) -> Result<f64> {
    let alpha = alpha_of(confidence)?;
    if n < 2 {
        return Err(StatsError::TooFew {
            what: "mean_half_width",
            needed: 2,
            got: n as usize,
        });
    }
    if !(sd.is_finite() && sd >= 0.0) {
        return Err(StatsError::Parameter {
            what: "mean_half_width: sd",
            value: sd,
            expected: "a finite standard deviation ≥ 0",
        });
    }
    Ok(t_quantile(1.0 - alpha / 2.0, (n - 1) as f64) * sd / (n as f64).sqrt())
}

/// Smallest n ≥ 2 whose [`mean_half_width`] is at most `half_width`.
pub fn n_for_mean_half_width(sd: f64, half_width: f64, confidence: f64) -> Result<u64> {
    if !(half_width > 0.0 && half_width.is_finite()) {
        return Err(StatsError::Parameter {
            what: "n_for_mean_half_width: half_width",
            value: half_width,
            expected: "a positive half-width",
        });
    }
    smallest_n(|n| Ok(n >= 2 && mean_half_width(sd, n, confidence)? <= half_width))?.ok_or(
        StatsError::Parameter {
            what: "n_for_mean_half_width: half_width",
            value: half_width,
            expected: "a half-width reachable with at most 2^40 values",
        },
    )
}

/// Verdict of a constraint "P(event) ≤ c" from k events in n trials, judged on one-sided bounds
/// at `confidence`: feasible when the upper bound is ≤ c, infeasible when the lower bound is
/// > c, undecided otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The upper bound is at or below the limit.
    Feasible,
    /// The lower bound is above the limit.
    Infeasible,
    /// Neither: more trials needed.
    Undecided,
}

/// Judges "P(event) ≤ c" (see [`Verdict`]).
pub fn judge_at_most(
    k: u64,
    n: u64,
    c: f64,
    confidence: f64,
    method: BoundMethod,
) -> Result<Verdict> {
    check_probability("judge_at_most: c", c, false)?;
    if upper_bound(k, n, confidence, method)?.upper <= c {
        Ok(Verdict::Feasible)
    } else if lower_bound(k, n, confidence, method)?.lower > c {
        Ok(Verdict::Infeasible)
    } else {
        Ok(Verdict::Undecided)
    }
}

/// The number of trials that would decide "P(event) ≤ c" if the observed proportion k/n held
/// (events at the same rate, rounded down): the smallest n′ whose verdict is not undecided, or
/// None when k/n = c (no count decides it) or n′ would exceed [`MAX_PLANNED_N`]. With k = 0
/// this is the zero-event n of [`crate::proportions::zero_event_n`].
pub fn n_to_decide(
    k: u64,
    n: u64,
    c: f64,
    confidence: f64,
    method: BoundMethod,
) -> Result<Option<u64>> {
    check_probability("n_to_decide: c", c, true)?;
    if n == 0 || k > n {
        return Err(StatsError::Counts {
            what: "n_to_decide",
            count: k,
            trials: n,
        });
    }
    let p = k as f64 / n as f64;
    if p == c {
        return Ok(None);
    }
    smallest_n(|m| {
        let km = (p * m as f64).floor() as u64;
        Ok(judge_at_most(km.min(m), m, c, confidence, method)? != Verdict::Undecided)
    })
}

/// Smallest n in 1..=MAX_PLANNED_N with `ok(n)`, assuming `ok` is (essentially) monotone:
/// doubling, then bisection; None when even MAX_PLANNED_N fails.
fn smallest_n(ok: impl Fn(u64) -> Result<bool>) -> Result<Option<u64>> {
    let mut hi = 1u64;
    while !ok(hi)? {
        if hi >= MAX_PLANNED_N {
            return Ok(None);
        }
        hi = (hi * 2).min(MAX_PLANNED_N);
    }
    let mut lo = hi / 2; // ok(lo) is false (or lo = 0)
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if ok(mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(Some(hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proportions::{wilson, zero_event_n};

    #[test]
    fn planned_half_width_is_the_wilson_half_width_at_integer_counts() {
        // At p·n integral the planning formula is the interval of the data itself.
        for (k, n) in [(3u64, 30u64), (0, 16), (50, 100), (1, 1000)] {
            let w = wilson(k, n, 0.95).unwrap();
            let p = k as f64 / n as f64;
            let h = proportion_half_width(p, n, 0.95).unwrap();
            if k > 0 {
                assert!((h - w.half_width()).abs() < 1e-14, "{k}/{n}: {h} vs {w:?}");
            } else {
                // k = 0: the Wilson interval is [0, z²/(n + z²)], half of it is the formula.
                assert!((2.0 * h - w.upper).abs() < 1e-14, "{h} vs {w:?}");
            }
        }
    }

    #[test]
    fn n_for_half_width_inverts_the_half_width() {
        // Textbook normal-approximation n = z²p(1−p)/h² = 1.96²·0.25/0.05² ≈ 384.1 for p = 0.5,
        // h = 0.05; Wilson's half-width is slightly smaller than Wald's at the same n, so the
        // Wilson n is at most 385 and close to it.
        let n = n_for_proportion_half_width(0.5, 0.05, 0.95).unwrap();
        assert!((380..=385).contains(&n), "{n}");
        assert!(proportion_half_width(0.5, n, 0.95).unwrap() <= 0.05);
        assert!(proportion_half_width(0.5, n - 1, 0.95).unwrap() > 0.05);
    }

    #[test]
    fn mean_half_width_uses_student_t() {
        // t_{0.975, 15} = 2.131449545559323 (R qt(0.975, 15)); sd 4, n 16: 2.1314·4/4.
        let h = mean_half_width(4.0, 16, 0.95).unwrap();
        assert!((h - 2.131_449_545_559_323).abs() < 1e-9, "{h}");
        let n = n_for_mean_half_width(4.0, 1.0, 0.95).unwrap();
        assert!(mean_half_width(4.0, n, 0.95).unwrap() <= 1.0);
        assert!(mean_half_width(4.0, n - 1, 0.95).unwrap() > 1.0);
        // z²σ²/h² = 61.5 is the large-n limit; t makes it a little larger.
        assert!((62..=66).contains(&n), "{n}");
    }

    #[test]
    fn verdicts_and_the_n_that_decides() {
        let wl = BoundMethod::Wilson;
        // 0 of 16: one-sided 95 % Wilson upper bound z²/(n + z²) = 2.7055/18.7055 = 0.1446.
        assert_eq!(
            judge_at_most(0, 16, 0.05, 0.95, wl).unwrap(),
            Verdict::Undecided
        );
        assert_eq!(
            judge_at_most(0, 16, 0.2, 0.95, wl).unwrap(),
            Verdict::Feasible
        );
        assert_eq!(
            judge_at_most(10, 16, 0.2, 0.95, wl).unwrap(),
            Verdict::Infeasible
        );
        // k = 0 reduces to the zero-event n.
        let n0 = n_to_decide(0, 16, 0.05, 0.95, wl).unwrap().unwrap();
        assert_eq!(n0, zero_event_n(0.05, 0.95, wl).unwrap());
        // 2 of 16 (12.5 %) against c = 5 %: more replicates at 12.5 % prove infeasibility.
        let n1 = n_to_decide(2, 16, 0.05, 0.95, wl).unwrap().unwrap();
        let k1 = (0.125 * n1 as f64).floor() as u64;
        assert_eq!(
            judge_at_most(k1, n1, 0.05, 0.95, wl).unwrap(),
            Verdict::Infeasible
        );
        assert!(n1 > 16);
        // Exactly at the limit nothing decides.
        assert_eq!(n_to_decide(1, 20, 0.05, 0.95, wl).unwrap(), None);
    }
}
