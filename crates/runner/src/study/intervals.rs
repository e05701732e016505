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
use tether_stats::rqmc::{block_fraction_interval, block_mean_interval};
use tether_stats::{means, proportions, Estimate};

/// Method name of the randomised-QMC intervals.
pub const RQMC_METHOD: &str = tether_stats::rqmc::METHOD;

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
    /// left out): the K independent block estimates; None when a block has no value.
    pub fn estimates(
        &self,
        rows: &[usize],
        value: impl Fn(usize) -> Option<f64>,
    ) -> Option<Vec<f64>> {
        self.block_means(rows, value).map(|(m, _)| m)
    }

    /// The block means of `value` over `rows` and the number of values; None when a block
    /// has none.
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
        self.interval_by(rows, value, confidence, block_mean_interval)
    }

    /// [`Self::interval`] of an event's block fractions, clipped to [0, 1]
    /// ([`block_fraction_interval`]).
    pub fn fraction_interval(
        &self,
        rows: &[usize],
        event: impl Fn(usize) -> bool,
        confidence: f64,
    ) -> tether_stats::Result<Option<Estimate>> {
        let value = |r| Some(f64::from(u8::from(event(r))));
        self.interval_by(rows, value, confidence, block_fraction_interval)
    }

    fn interval_by(
        &self,
        rows: &[usize],
        value: impl Fn(usize) -> Option<f64>,
        confidence: f64,
        estimator: fn(&[f64], f64) -> tether_stats::Result<Estimate>,
    ) -> tether_stats::Result<Option<Estimate>> {
        let Some((means, n)) = self.block_means(rows, value) else {
            return Ok(None);
        };
        let mut e = estimator(&means, confidence)?;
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

/// The fraction of `rows` with `event`: Wilson over the rows, or (with `blocks`) the RQMC
/// interval of the blocks' event fractions (None when a block has no rows). `n` is the number
/// of rows either way.
pub fn proportion(
    rows: &[usize],
    event: impl Fn(usize) -> bool,
    blocks: Option<&Blocks>,
    confidence: f64,
) -> tether_stats::Result<Option<Estimate>> {
    let wilson = || {
        let k = rows.iter().filter(|&&r| event(r)).count() as u64;
        proportions::wilson(k, rows.len() as u64, confidence).map(Some)
    };
    match blocks {
        // Blocks that all give the same fraction (e.g. no event anywhere) carry no information
        // on the error: the zero-width RQMC interval would claim certainty, so the Wilson
        // interval over the rows (conservative for a scrambled net) is reported instead.
        Some(b) => match b.fraction_interval(rows, &event, confidence)? {
            Some(e) if e.lower == e.upper => wilson(),
            other => Ok(other),
        },
        None => wilson(),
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
        // The upper end is the estimate plus the half-width; the lower end is clipped at 0.
        assert!(
            (e.upper - e.estimate - 3.182446 * 0.0816497).abs() < 1e-5,
            "{e:?}"
        );
        assert_eq!(e.lower, 0.0);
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

/// The analysis commands on a synthetic dataset with four scramblings.
#[cfg(test)]
mod commands {
    use super::*;
    use crate::study::{compare, envelope, rank, summarize};

    /// 4 scramblings × 8 rows, one sweep cell. Not completed ("slack") per block: rows 0 |
    /// 8, 9 | none | 24; the impulse of a completed row is 100·(block + 1) + replicate within
    /// the block, so the block means of the completed rows are known exactly.
    fn scrambled() -> Frame {
        let slack = [0, 8, 9, 24];
        let rows = 0..32u64;
        let u = |f: fn(u64) -> u64| rows.clone().map(|r| Cell::U(f(r))).collect::<Vec<_>>();
        let outcome = rows
            .clone()
            .map(|r| {
                let o = if slack.contains(&r) {
                    "slack"
                } else {
                    "completed"
                };
                Cell::S(o.into())
            })
            .collect();
        let impulse = rows
            .clone()
            .map(|r| Cell::F((100.0 * (r / 8 + 1) as f64 + (r % 8) as f64).to_bits()))
            .collect();
        let x = rows
            .clone()
            .map(|r| Cell::F((r as f64 / 32.0).to_bits()))
            .collect();
        Frame::from_columns(
            [
                "case_id",
                "cell_id",
                "replicate",
                "scrambling",
                "x",
                "outcome",
                "total_impulse_n_s",
            ]
            .map(String::from)
            .to_vec(),
            vec![
                u(|r| r),
                u(|_| 0),
                u(|r| r),
                u(|r| r / 8),
                x,
                outcome,
                impulse,
            ],
        )
    }

    /// t(0.975, 3) (t table).
    const T3: f64 = 3.182_446;

    #[test]
    fn summarize_gives_rqmc_intervals_over_the_block_estimates() {
        let f = scrambled();
        let rows: Vec<usize> = (0..32).collect();
        let g = summarize::summarize_rows(&f, &rows, &["total_impulse_n_s".into()], false).unwrap();
        // Block fractions 1/8, 2/8, 0, 1/8: mean 0.125, sd sqrt(2·0.125²/3) = 0.1020621.
        let p = g.not_completed.as_ref().unwrap();
        assert_eq!((p.count, p.estimate.n, p.blocks), (4, 32, Some(4)));
        assert_eq!(p.estimate.method, RQMC_METHOD);
        assert!((p.estimate.estimate - 0.125).abs() < 1e-15);
        // Upper end: estimate + t·s/√K; the lower end is clipped at 0.
        assert!((p.estimate.upper - 0.125 - T3 * 0.102_062_1 / 2.0).abs() < 1e-6);
        assert_eq!(p.estimate.lower, 0.0);
        assert!(
            p.population.contains("4 independent scramblings"),
            "{}",
            p.population
        );
        // Completed impulses (the retrieval outputs count completed cases only): block 0 rows
        // 1..=7 → 101..=107, mean 104; block 1 rows 10..=15 → 202..=207, mean 204.5; block 2 →
        // 303.5; block 3 rows 25..=31 → 404. Mean of the block means 254 (the pooled mean of
        // the 28 values, 257.54, is not the RQMC estimate).
        let m = g.outputs["total_impulse_n_s"].mean.unwrap();
        assert_eq!(m.method, RQMC_METHOD);
        assert_eq!(m.n, 28);
        assert!((m.estimate - 254.0).abs() < 1e-12);
        let bm = [104.0, 204.5, 303.5, 404.0];
        let sd = (bm.iter().map(|v| (v - 254.0_f64).powi(2)).sum::<f64>() / 3.0).sqrt();
        assert!((m.half_width() - T3 * sd / 2.0).abs() < 1e-3);
        let json = serde_json::to_string(&g).unwrap();
        assert!(json.contains("\"method\":\"rqmc_student_t\""), "{json}");
        let note = summarize::design_note(&f).unwrap().unwrap();
        assert!(note.contains("4 independent scramblings"), "{note}");
    }

    #[test]
    fn rank_and_envelope_use_the_block_estimates() {
        let f = scrambled();
        let args = rank::RankArgs {
            dir: "x".into(),
            minimize: Some("mean(total_impulse_n_s)".into()),
            maximize: None,
            subject_to: vec!["P(not completed) <= 0.5".into()],
            confidence: 0.95,
            baseline: None,
            json: true,
            figure: None,
            x: None,
            y: None,
            top: None,
        };
        let r = rank::rank(&f, &args).unwrap();
        let cell = &r.cells[0];
        // rank's mean(column) is over every row with a value: block means 103.5 … 403.5.
        assert_eq!(cell.objective.unwrap().method, RQMC_METHOD);
        assert!((cell.objective.unwrap().estimate - 253.5).abs() < 1e-12);
        // One-sided 95 % upper bound: 0.125 + t(0.95, 3)·se, t(0.95, 3) = 2.353363 (t table).
        let j = &cell.constraints[0];
        assert_eq!(j.method, "rqmc_student_t_one_sided");
        assert!(
            (j.upper - (0.125 + 2.353_363 * 0.051_031_0)).abs() < 1e-6,
            "{j:?}"
        );
        assert_eq!(j.verdict, tether_stats::planning::Verdict::Feasible);
        assert!(r.design_note.is_some());
        let e = envelope::envelope(
            &f,
            &envelope::EnvelopeArgs {
                dir: "x".into(),
                x: "x".into(),
                y: None,
                bins: Some(1),
                event: "not completed".into(),
                mean: None,
                rows: crate::study::frame::RowArgs {
                    filter: None,
                    confidence: 0.95,
                    json: true,
                },
                figure: None,
            },
        )
        .unwrap();
        assert_eq!(e.bins[0].probability.unwrap().method, RQMC_METHOD);
        assert!((e.bins[0].probability.unwrap().estimate - 0.125).abs() < 1e-15);
    }

    #[test]
    fn compare_differences_block_estimates_of_two_scrambled_runs() {
        let (a, b) = (scrambled(), scrambled());
        let c = compare::compare_tables(&a, &b, &compare::Tolerances::default()).unwrap();
        let nc = c
            .proportions
            .iter()
            .find(|p| p.outcome == "not_completed")
            .unwrap();
        assert_eq!(nc.baseline.estimate.method, RQMC_METHOD);
        assert_eq!(nc.difference.method, "rqmc_welch");
        assert_eq!(nc.difference.estimate, 0.0);
        let o = &c.outputs[0];
        assert_eq!(o.mean_baseline.unwrap().method, RQMC_METHOD);
        assert_eq!(o.mean_shift.unwrap().method, "rqmc_welch");
    }
}
