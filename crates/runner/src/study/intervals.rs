//! Design-aware intervals of proportions and means, the one place where `summarize`, `report`,
//! `rank`, `envelope` and `compare` choose how uncertain a probability or a mean is:
//!
//! - Cases drawn independently (Monte Carlo, sweeps of replicates): Wilson score intervals for
//!   proportions, Student t for means.
//! - K ≥ 2 independent Owen scramblings of one Sobol' point set (a `scrambling` column with
//!   values 0 … K−1): randomised-QMC intervals. Each scrambling is a block; the estimate is the
//!   mean of the K block estimates (event fractions or means of the block's rows), its standard
//!   error their sample standard deviation / √K, with Student t on K − 1 degrees of freedom
//!   (method `rqmc_student_t`). The rows of one scrambling are not independent, so nothing
//!   finer than the block is used.
//! - Latin hypercubes: the independent-case intervals, which are conservative for a stratified
//!   sample (its variance is at most the Monte Carlo one); the commands say so ([`design_note`]).

use super::dataset::Cell;
use super::frame::Frame;
use crate::InputError;
use anyhow::Result;
use tether_stats::{means, proportions, Estimate};

/// Method name of the randomised-QMC intervals.
pub const RQMC_METHOD: &str = "rqmc_student_t";

/// The scrambling (block) of every row of a dataset with K ≥ 2 independent scramblings.
#[derive(Debug, Clone, PartialEq)]
pub struct Blocks {
    /// K, the number of scramblings.
    pub count: usize,
    of_row: Vec<usize>,
}

impl Blocks {
    /// The blocks of `f` from its `scrambling` column; None when the column is absent or has
    /// a single value (one scrambling: no block spread to estimate from). An error when a cell
    /// is not an integer or the values are not 0 … K−1.
    pub fn of(f: &Frame) -> Result<Option<Blocks>> {
        let Some(col) = f.get("scrambling") else {
            return Ok(None);
        };
        let of_row = col
            .iter()
            .map(|c| match c {
                Cell::U(v) => usize::try_from(*v).ok(),
                _ => None,
            })
            .collect::<Option<Vec<usize>>>()
            .ok_or_else(|| {
                InputError(format!(
                    "{}: column `scrambling`: expected an unsigned integer in every row",
                    f.dir.display()
                ))
            })?;
        let count = of_row.iter().max().map_or(0, |m| m + 1);
        let mut seen = vec![false; count];
        for &b in &of_row {
            seen[b] = true;
        }
        if let Some(gap) = seen.iter().position(|s| !s) {
            return Err(InputError(format!(
                "{}: column `scrambling`: expected the values 0 … {}, scrambling {gap} has no rows",
                f.dir.display(),
                count - 1
            ))
            .into());
        }
        Ok((count >= 2).then_some(Blocks { count, of_row }))
    }

    /// Blocks from the scrambling of each row (tests).
    pub fn from_rows(of_row: Vec<usize>) -> Blocks {
        let count = of_row.iter().max().map_or(0, |m| m + 1);
        Blocks { count, of_row }
    }

    /// The mean of `value` over the rows of each block among `rows` (rows without a value
    /// left out), and the number of values; None when a block has none.
    fn block_means(
        &self,
        rows: &[usize],
        value: impl Fn(usize) -> Option<f64>,
    ) -> Option<(Vec<f64>, usize)> {
        let mut sums = vec![(0.0, 0usize); self.count];
        for &r in rows {
            if let Some(v) = value(r) {
                let s = &mut sums[self.of_row[r]];
                s.0 += v;
                s.1 += 1;
            }
        }
        let n = sums.iter().map(|s| s.1).sum();
        let means = sums
            .iter()
            .map(|&(sum, k)| (k > 0).then(|| sum / k as f64))
            .collect::<Option<Vec<f64>>>()?;
        Some((means, n))
    }

    /// The RQMC interval of the mean of `value` over `rows` ([`block_mean_interval`] of the
    /// block means; `n` the number of values); None when a block has no value.
    pub fn interval(
        &self,
        rows: &[usize],
        value: impl Fn(usize) -> Option<f64>,
        confidence: f64,
    ) -> tether_stats::Result<Option<Estimate>> {
        let Some((means, n)) = self.block_means(rows, value) else {
            return Ok(None);
        };
        let mut e = block_mean_interval(&means, confidence)?;
        e.n = n;
        Ok(Some(e))
    }

    /// The RQMC interval of the difference of the means of `value` over `rows` and over
    /// `base`: the K block differences are independent (each scrambling is run for both), so
    /// the interval is [`block_mean_interval`] of the differences; `n` is K.
    pub fn difference(
        &self,
        rows: &[usize],
        base: &[usize],
        value: impl Fn(usize) -> Option<f64>,
        confidence: f64,
    ) -> tether_stats::Result<Option<Estimate>> {
        let (Some((a, _)), Some((b, _))) = (
            self.block_means(rows, &value),
            self.block_means(base, &value),
        ) else {
            return Ok(None);
        };
        let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
        block_mean_interval(&d, confidence).map(Some)
    }

    /// How the population of an RQMC estimate is described in reports.
    pub fn population(&self, population: &str) -> String {
        format!(
            "{population}; randomised QMC: mean of {k} independent scramblings' estimates, \
             interval from their spread (Student t, {dof} degrees of freedom)",
            k = self.count,
            dof = self.count - 1
        )
    }
}

/// The randomised-QMC interval of the mean of independent block estimates: their mean, standard
/// error sd/√K, Student t with K − 1 degrees of freedom, method `rqmc_student_t`; `n` is K.
/// It has the semantics of `tether_stats::rqmc::block_mean_interval`, which replaces it when the
/// statistics crate provides it.
fn block_mean_interval(block_means: &[f64], confidence: f64) -> tether_stats::Result<Estimate> {
    let mut e = means::student_t(block_means, confidence)?;
    e.method = RQMC_METHOD;
    Ok(e)
}

/// The fraction of `rows` with `event`: Wilson over the rows, or (with `blocks`) the RQMC
/// interval of the blocks' event fractions (None when a block has no rows). `n` is the number
/// of rows either way.
pub fn proportion(
    rows: &[usize],
    event: impl Fn(usize) -> bool,
    blocks: Option<&Blocks>,
    confidence: f64,
) -> tether_stats::Result<Option<Estimate>> {
    match blocks {
        Some(b) => b.interval(rows, |r| Some(f64::from(u8::from(event(r)))), confidence),
        None => {
            let k = rows.iter().filter(|&&r| event(r)).count() as u64;
            proportions::wilson(k, rows.len() as u64, confidence).map(Some)
        }
    }
}

/// The mean of `value` over `rows` (rows without a value left out): Student t, or (with
/// `blocks`) the RQMC interval of the blocks' means (None when a block has no value). `n` is
/// the number of values either way.
pub fn mean(
    rows: &[usize],
    value: impl Fn(usize) -> Option<f64>,
    blocks: Option<&Blocks>,
    confidence: f64,
) -> tether_stats::Result<Option<Estimate>> {
    match blocks {
        Some(b) => b.interval(rows, value, confidence),
        None => {
            let v: Vec<f64> = rows.iter().filter_map(|&r| value(r)).collect();
            means::student_t(&v, confidence).map(Some)
        }
    }
}

/// What the intervals of a dataset of design `design` mean, as one sentence for the printed
/// output and the JSON; None for independent cases (the intervals apply as stated).
pub fn design_note(design: &str, blocks: Option<&Blocks>) -> Option<String> {
    if let Some(b) = blocks {
        return Some(format!(
            "randomised QMC: {} independent scramblings; proportion and mean intervals are \
             Student t over the {} block estimates ({RQMC_METHOD})",
            b.count, b.count
        ));
    }
    match design {
        "latin_hypercube" => Some(
            "Latin hypercube design: binomial (Wilson) and Student t intervals treat the rows \
             as independent draws, which is conservative for a stratified sample"
                .into(),
        ),
        "sobol" => Some(
            "Sobol' design with one scrambling: the rows are not independent trials; the \
             binomial (Wilson) and Student t intervals are a rough guide only (run \
             scramblings >= 2 for randomised-QMC intervals)"
                .into(),
        ),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rqmc_proportion_is_student_t_over_the_block_fractions() {
        // 4 blocks of 5 rows with 1, 2, 0, 1 events: fractions 0.2, 0.4, 0, 0.2, mean 0.2,
        // sample sd sqrt(((0)² + 0.2² + 0.2² + 0²)/3) = 0.163299, se 0.0816497; t(0.975, 3) =
        // 3.182446 (t table): half-width 0.259845.
        let blocks = Blocks::from_rows((0..20).map(|r| r / 5).collect());
        let events = [0, 5, 6, 15];
        let rows: Vec<usize> = (0..20).collect();
        let e = proportion(&rows, |r| events.contains(&r), Some(&blocks), 0.95)
            .unwrap()
            .unwrap();
        assert_eq!(e.method, RQMC_METHOD);
        assert_eq!(e.n, 20);
        assert!((e.estimate - 0.2).abs() < 1e-15);
        assert!(
            (e.half_width() - 3.182446 * 0.0816497).abs() < 1e-5,
            "{e:?}"
        );
        // Without blocks: Wilson over the 20 rows.
        let w = proportion(&rows, |r| events.contains(&r), None, 0.95)
            .unwrap()
            .unwrap();
        assert_eq!(w.method, "wilson");
    }

    #[test]
    fn rqmc_mean_averages_block_means_and_needs_every_block() {
        // Blocks 0 and 1 with means 1 and 3 (block 1 has an extra value): estimate 2, not the
        // pooled mean 7/3; sd sqrt(2), se 1, t(0.975, 1) = 12.7062 (t table).
        let blocks = Blocks::from_rows(vec![0, 0, 1, 1, 1]);
        let v = [0.0, 2.0, 2.0, 3.0, 4.0];
        let rows: Vec<usize> = (0..5).collect();
        let e = mean(&rows, |r| Some(v[r]), Some(&blocks), 0.95)
            .unwrap()
            .unwrap();
        assert_eq!((e.estimate, e.n), (2.0, 5));
        assert!((e.half_width() - 12.7062).abs() < 1e-3, "{e:?}");
        // A block without values: no RQMC estimate.
        let none = mean(&rows, |r| (r >= 2).then_some(v[r]), Some(&blocks), 0.95).unwrap();
        assert!(none.is_none());
        // Rows 2..5 all lie in block 1: no block-0 mean, no difference; against itself the
        // difference is exactly 0 in every block.
        assert!(blocks
            .difference(&rows[2..], &rows[..2], |r| Some(v[r]), 0.95)
            .unwrap()
            .is_none());
        let d = blocks
            .difference(&rows, &rows, |r| Some(v[r]), 0.95)
            .unwrap()
            .unwrap();
        assert_eq!((d.estimate, d.lower, d.upper, d.n), (0.0, 0.0, 0.0, 2));
    }

    #[test]
    fn scrambling_column_must_be_0_to_k_minus_1() {
        let frame = |v: &[u64]| {
            Frame::from_columns(
                vec!["scrambling".into()],
                vec![v.iter().map(|&x| Cell::U(x)).collect()],
            )
        };
        assert_eq!(Blocks::of(&frame(&[0, 1, 1, 0])).unwrap().unwrap().count, 2);
        assert!(Blocks::of(&frame(&[0, 0])).unwrap().is_none());
        assert!(Blocks::of(&frame(&[0, 2])).is_err());
        assert!(Blocks::of(&Frame::from_columns(vec![], vec![]))
            .unwrap()
            .is_none());
        let text = Frame::from_columns(vec!["scrambling".into()], vec![vec![Cell::Null]]);
        assert!(Blocks::of(&text).is_err());
        assert!(design_note("monte_carlo", None).is_none());
        assert!(design_note("latin_hypercube", None)
            .unwrap()
            .contains("conservative"));
    }
}
