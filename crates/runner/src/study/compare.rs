//! `tether study compare BASELINE CANDIDATE`: the regression gate between two runs.
//!
//! 1. Provenance diff: engine version, git revision, spec hash, seed, design, case count.
//! 2. Same spec and seed: are the rows bit-identical? If not, which cases and columns differ
//!    (a code change that moved results) — the statistics below then say by how much.
//! 3. Statistics (when the rows are not identical): for every outcome in either run and for
//!    "not completed", the two proportions over all cases (Wilson), the difference candidate −
//!    baseline with Newcombe's hybrid score interval and the pooled score test; for every
//!    real-valued output, the Welch interval of the mean shift, the shift of each quantile with
//!    a distribution-free interval, and the two-sample KS and Anderson–Darling tests.
//!
//! The gate ([`Tolerances`], from flags or a TOML file, defaults for the nightly job): a
//! probability of a non-completed outcome is a regression when its rise is proven larger
//! than the tolerance (the interval's lower end is above it); a gated mean or quantile when
//! its shift is proven outside ±tolerance × |baseline value| in either direction (an
//! unexplained improvement is a change of the engine too); the distributions when the KS test
//! rejects at the family-wise level `distribution_alpha` (Holm over every output). Exit code 0:
//! no regression, 1: regression, 2: bad input.

use super::frame::{population, values_where, Frame, Provenance, COMPLETED};
use super::intervals::{self, Blocks};
use super::summarize::{proportion_of, Proportion};
use crate::InputError;
use anyhow::Result;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tether_stats::means::MeanDifference;
use tether_stats::shift::QuantileShift;
use tether_stats::twosample::{AndersonResult, KsResult};
use tether_stats::{Estimate, TestResult};

/// Tolerances of the gate (TOML: see `docs/nightly.md`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Tolerances {
    /// Confidence level of every interval.
    pub confidence: f64,
    /// Family-wise level of the distribution gate (KS, Holm over the outputs); 0 turns it off.
    pub distribution_alpha: f64,
    /// Quantiles compared.
    pub quantiles: Vec<f64>,
    /// Largest allowed rise of P(outcome) (absolute, 0.005 = half a point), per outcome name or
    /// `not_completed`; `default` for the rest.
    pub proportion: BTreeMap<String, f64>,
    /// Largest allowed relative shift of the mean, per output column; `default` for the rest.
    pub mean: BTreeMap<String, f64>,
    /// Largest allowed relative shift of each compared quantile, per output; `default` for the rest.
    pub quantile: BTreeMap<String, f64>,
}

impl Default for Tolerances {
    fn default() -> Self {
        let map = |v: &[(&str, f64)]| v.iter().map(|(k, x)| (k.to_string(), *x)).collect();
        Tolerances {
            confidence: 0.95,
            distribution_alpha: 0.001,
            quantiles: vec![0.05, 0.5, 0.95],
            proportion: map(&[("default", 0.005)]),
            mean: map(&[("retrieval_time_s", 0.02), ("total_impulse_n_s", 0.02)]),
            quantile: BTreeMap::new(),
        }
    }
}

impl Tolerances {
    /// Reads a tolerance file (missing keys keep their defaults).
    pub fn from_file(path: &Path) -> Result<Tolerances> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError(format!("{}: cannot read: {e}", path.display())))?;
        let t: Tolerances = toml::from_str(&text)
            .map_err(|e| InputError(format!("{}: {}", path.display(), e.message())))?;
        t.validate(&path.display().to_string())?;
        Ok(t)
    }

    fn validate(&self, origin: &str) -> Result<()> {
        let bad = |key: &str, v: f64, expected: &str| -> anyhow::Error {
            InputError(format!("{origin}: `{key}` = {v}: expected {expected}")).into()
        };
        if !(self.confidence > 0.5 && self.confidence < 1.0) {
            return Err(bad("confidence", self.confidence, "a level in (0.5, 1)"));
        }
        if !(0.0..0.5).contains(&self.distribution_alpha) {
            return Err(bad(
                "distribution_alpha",
                self.distribution_alpha,
                "a level in [0, 0.5)",
            ));
        }
        if let Some(&p) = self.quantiles.iter().find(|p| !(**p > 0.0 && **p < 1.0)) {
            return Err(bad("quantiles", p, "probabilities in (0, 1)"));
        }
        for (table, m) in [
            ("proportion", &self.proportion),
            ("mean", &self.mean),
            ("quantile", &self.quantile),
        ] {
            if let Some((k, &v)) = m.iter().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
                return Err(bad(&format!("{table}.{k}"), v, "a non-negative number"));
            }
        }
        Ok(())
    }

    fn lookup(m: &BTreeMap<String, f64>, key: &str) -> Option<f64> {
        m.get(key).or_else(|| m.get("default")).copied()
    }
}

/// One provenance field of both runs.
#[derive(Debug, Clone, Serialize)]
pub struct FieldDiff {
    /// Field name.
    pub field: &'static str,
    /// Baseline value.
    pub baseline: String,
    /// Candidate value.
    pub candidate: String,
    /// Equal?
    pub same: bool,
}

/// Row-by-row comparison of two runs of the same spec and seed.
#[derive(Debug, Clone, Serialize)]
pub struct RowDiff {
    /// Every row equal bit for bit (and the same case ids).
    pub bit_identical: bool,
    /// Cases present in both.
    pub cases_compared: usize,
    /// Case ids whose rows differ (the first 50).
    pub differing_cases: Vec<u64>,
    /// How many cases differ.
    pub differing_count: usize,
    /// Columns with at least one difference.
    pub differing_columns: Vec<String>,
    /// Case ids in one run only.
    pub only_in_one: usize,
}

/// One outcome's proportions in both runs.
#[derive(Debug, Clone, Serialize)]
pub struct ProportionChange {
    /// Outcome name, or `not_completed`.
    pub outcome: String,
    /// Baseline P over all its cases.
    pub baseline: Proportion,
    /// Candidate P over all its cases.
    pub candidate: Proportion,
    /// Candidate − baseline, Newcombe hybrid score interval.
    pub difference: Estimate,
    /// Pooled score test of equality.
    pub test: TestResult,
    /// Allowed rise (None: not gated).
    pub tolerance: Option<f64>,
    /// Proven rise beyond the tolerance.
    pub regression: bool,
}

/// One output's distributions in both runs.
#[derive(Debug, Clone, Serialize)]
pub struct OutputChange {
    /// Column.
    pub output: String,
    /// The cases the baseline statistics are over.
    pub population_baseline: String,
    /// The cases the candidate statistics are over.
    pub population_candidate: String,
    /// Baseline cases with a value.
    pub n_baseline: usize,
    /// Candidate cases with a value.
    pub n_candidate: usize,
    /// Baseline mean (Student t).
    pub mean_baseline: Option<Estimate>,
    /// Candidate mean (Student t).
    pub mean_candidate: Option<Estimate>,
    /// Candidate − baseline mean, Welch interval and test.
    pub mean_shift: Option<Estimate>,
    /// Welch test of equal means.
    pub mean_test: Option<TestResult>,
    /// Shift relative to |baseline mean|.
    pub mean_shift_relative: Option<f64>,
    /// Allowed relative mean shift (None: not gated).
    pub mean_tolerance: Option<f64>,
    /// Quantile shifts.
    pub quantiles: Vec<QuantileShift>,
    /// Allowed relative quantile shift (None: not gated).
    pub quantile_tolerance: Option<f64>,
    /// Two-sample Kolmogorov–Smirnov.
    pub ks: Option<KsResult>,
    /// KS p-value after Holm over the outputs.
    pub ks_p_holm: Option<f64>,
    /// k-sample Anderson–Darling (midrank).
    pub anderson_darling: Option<AndersonResult>,
    /// Why this output is a regression (empty: it is not).
    pub regressions: Vec<String>,
}

/// The whole comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// Baseline provenance.
    pub baseline: Provenance,
    /// Candidate provenance.
    pub candidate: Provenance,
    /// Field by field.
    pub provenance_diff: Vec<FieldDiff>,
    /// Same spec hash and seed.
    pub same_spec_and_seed: bool,
    /// Row comparison (same spec and seed only).
    pub rows: Option<RowDiff>,
    /// The gate's tolerances.
    pub tolerances: Tolerances,
    /// Outcome proportions (empty when the rows are bit-identical).
    pub proportions: Vec<ProportionChange>,
    /// Output distributions (empty when the rows are bit-identical).
    pub outputs: Vec<OutputChange>,
    /// Every regression found, one sentence each.
    pub regressions: Vec<String>,
}

impl Comparison {
    /// True when the gate found a regression.
    pub fn regressed(&self) -> bool {
        !self.regressions.is_empty()
    }
}

fn provenance_diff(a: &Provenance, b: &Provenance) -> Vec<FieldDiff> {
    let f = |field, x: String, y: String| FieldDiff {
        field,
        same: x == y,
        baseline: x,
        candidate: y,
    };
    vec![
        f("study", a.study.clone(), b.study.clone()),
        f("engine", a.engine.join(" | "), b.engine.join(" | ")),
        f(
            "git_revision",
            a.git_revision.join(" | "),
            b.git_revision.join(" | "),
        ),
        f("spec_sha256", a.spec_sha256.clone(), b.spec_sha256.clone()),
        f("seed", a.seed.clone(), b.seed.clone()),
        f("design", a.design.clone(), b.design.clone()),
        f(
            "cases",
            a.cases_on_disk.to_string(),
            b.cases_on_disk.to_string(),
        ),
    ]
}

/// Row-by-row comparison by case id.
pub fn row_diff(a: &Frame, b: &Frame) -> RowDiff {
    let ids = |t: &Frame| -> BTreeMap<u64, usize> {
        t.get("case_id")
            .unwrap_or(&[])
            .iter()
            .enumerate()
            .filter_map(|(i, c)| c.as_f64().map(|v| (v as u64, i)))
            .collect()
    };
    let (ia, ib) = (ids(a), ids(b));
    let mut columns: Vec<String> = Vec::new();
    let mut cases = std::collections::BTreeSet::new();
    for name in a
        .names()
        .iter()
        .chain(b.names().iter().filter(|n| !a.names().contains(n)))
    {
        let (ca, cb) = (a.get(name), b.get(name));
        let mut differs = false;
        for (id, &ra) in &ia {
            let Some(&rb) = ib.get(id) else { continue };
            if ca.map(|c| &c[ra]) != cb.map(|c| &c[rb]) {
                differs = true;
                cases.insert(*id);
            }
        }
        if differs {
            columns.push(name.clone());
        }
    }
    let common = ia.keys().filter(|k| ib.contains_key(k)).count();
    let only = ia.len() + ib.len() - 2 * common;
    RowDiff {
        bit_identical: cases.is_empty() && only == 0,
        cases_compared: common,
        differing_count: cases.len(),
        differing_cases: cases.into_iter().take(50).collect(),
        differing_columns: columns,
        only_in_one: only,
    }
}

/// The blocks of both runs when each has several scramblings (their differences are then
/// compared block estimate against block estimate).
struct RunBlocks {
    a: Option<Blocks>,
    b: Option<Blocks>,
}

impl RunBlocks {
    fn of(a: &Frame, b: &Frame) -> Result<RunBlocks> {
        Ok(RunBlocks {
            a: Blocks::of(a)?,
            b: Blocks::of(b)?,
        })
    }

    /// Candidate − baseline from the block estimates of `value` in each run (Welch on the
    /// two sets of K independent estimates, method `rqmc_welch`); None unless both runs
    /// have blocks with values.
    fn welch(
        &self,
        (a, va): (&Frame, &dyn Fn(usize) -> Option<f64>),
        (b, vb): (&Frame, &dyn Fn(usize) -> Option<f64>),
        confidence: f64,
    ) -> Option<MeanDifference> {
        let (ba, bb) = (self.a.as_ref()?, self.b.as_ref()?);
        let ea = ba.estimates(&(0..a.rows()).collect::<Vec<_>>(), va)?;
        let eb = bb.estimates(&(0..b.rows()).collect::<Vec<_>>(), vb)?;
        let mut d = tether_stats::means::welch_difference(&eb, &ea, confidence).ok()?;
        d.difference.method = "rqmc_welch";
        Some(d)
    }
}

fn proportion_changes(a: &Frame, b: &Frame, tol: &Tolerances) -> Result<Vec<ProportionChange>> {
    let (oa, ob) = (a.outcome_of_rows(), b.outcome_of_rows());
    let (ra, rb): (Vec<usize>, Vec<usize>) = ((0..oa.len()).collect(), (0..ob.len()).collect());
    let blocks = RunBlocks::of(a, b)?;
    let mut names = super::summarize::outcomes_of(&[a, b]);
    names.push("not_completed".into());
    let pop = super::summarize::ALL_CASES.replace("the group", "the run");
    let mut out = Vec::new();
    for name in names {
        let is = |o: &String| {
            if name == "not_completed" {
                o != COMPLETED
            } else {
                *o == name
            }
        };
        let (Some(pa), Some(pb)) = (
            proportion_of(&ra, |r| is(&oa[r]), blocks.a.as_ref(), &pop),
            proportion_of(&rb, |r| is(&ob[r]), blocks.b.as_ref(), &pop),
        ) else {
            continue;
        };
        let c = tol.confidence;
        let ia = |r: usize| Some(f64::from(u8::from(is(&oa[r]))));
        let ib = |r: usize| Some(f64::from(u8::from(is(&ob[r]))));
        let (difference, test) = match blocks.welch((a, &ia), (b, &ib), c) {
            Some(d) => (d.difference, d.test),
            None => {
                let (ka, kb) = (pa.count, pb.count);
                let (na, nb) = (ra.len() as u64, rb.len() as u64);
                (
                    tether_stats::proportions::newcombe_difference(kb, nb, ka, na, c)?,
                    tether_stats::proportions::two_proportion_score_test(kb, nb, ka, na)?,
                )
            }
        };
        let tolerance = (name != COMPLETED)
            .then(|| Tolerances::lookup(&tol.proportion, &name))
            .flatten();
        let regression = tolerance.is_some_and(|t| difference.lower > t);
        out.push(ProportionChange {
            outcome: name,
            baseline: pa,
            candidate: pb,
            difference,
            test,
            tolerance,
            regression,
        });
    }
    Ok(out)
}

/// Proven outside ±band: the interval lies entirely above +band or below −band.
fn outside_band(lower: f64, upper: f64, band: f64) -> bool {
    lower > band || upper < -band
}

/// The means of an output in both runs and their difference.
struct Means {
    baseline: Option<Estimate>,
    candidate: Option<Estimate>,
    shift: Option<MeanDifference>,
}

/// Means over independent cases: Student t each, Welch for the difference.
fn case_means(x: &[f64], y: &[f64], c: f64) -> Means {
    Means {
        baseline: tether_stats::means::student_t(x, c).ok(),
        candidate: tether_stats::means::student_t(y, c).ok(),
        shift: tether_stats::means::welch_difference(y, x, c).ok(),
    }
}

/// The change over independent cases (the unit tests' entry point).
#[cfg(test)]
fn output_change(name: &str, x: &[f64], y: &[f64], tol: &Tolerances) -> OutputChange {
    output_change_with(name, x, y, tol, case_means(x, y, tol.confidence))
}

/// The change of output `name` from the baseline values `x` to the candidate values `y`,
/// with the means (and their difference) `m` as the design gives them.
fn output_change_with(
    name: &str,
    x: &[f64],
    y: &[f64],
    tol: &Tolerances,
    m: Means,
) -> OutputChange {
    let c = tol.confidence;
    let (welch, mb, mc) = (m.shift, m.baseline, m.candidate);
    let rel = match (&welch, &mb) {
        (Some(w), Some(m)) if m.estimate != 0.0 => Some(w.difference.estimate / m.estimate.abs()),
        _ => None,
    };
    let mean_tolerance = Tolerances::lookup(&tol.mean, name);
    let quantile_tolerance = Tolerances::lookup(&tol.quantile, name);
    let quantiles: Vec<QuantileShift> = tol
        .quantiles
        .iter()
        .filter_map(|&p| tether_stats::shift::quantile_shift(x, y, p, c).ok())
        .collect();
    let mut regressions = Vec::new();
    if let (Some(w), Some(m), Some(t)) = (&welch, &mb, mean_tolerance) {
        let d = &w.difference;
        if outside_band(d.lower, d.upper, t * m.estimate.abs()) {
            regressions.push(format!(
                "{name}: mean shifted {:+.2} % (95 % [{:+.2} %, {:+.2} %]; {:.6} -> {:.6}), beyond the ±{:.2} % tolerance",
                100.0 * d.estimate / m.estimate.abs(),
                100.0 * d.lower / m.estimate.abs(),
                100.0 * d.upper / m.estimate.abs(),
                m.estimate,
                m.estimate + d.estimate,
                100.0 * t
            ));
        }
    }
    if let Some(t) = quantile_tolerance {
        for q in &quantiles {
            let base = tether_stats::quantiles::sample_quantile(x, q.p)
                .unwrap_or(0.0)
                .abs();
            if let (Some(lo), Some(hi)) = (q.lower, q.upper) {
                if outside_band(lo, hi, t * base) {
                    regressions.push(format!(
                        "{name}: p{} shifted by {:.6} ([{lo:.6}, {hi:.6}]), beyond ±{:.2} % of {base:.6}",
                        (q.p * 100.0).round(),
                        q.estimate,
                        100.0 * t
                    ));
                }
            }
        }
    }
    OutputChange {
        output: name.to_string(),
        population_baseline: String::new(),
        population_candidate: String::new(),
        n_baseline: x.len(),
        n_candidate: y.len(),
        mean_baseline: mb,
        mean_candidate: mc,
        mean_shift: welch.as_ref().map(|w| w.difference),
        mean_test: welch.as_ref().map(|w| w.test),
        mean_shift_relative: rel,
        mean_tolerance,
        quantiles,
        quantile_tolerance,
        ks: tether_stats::twosample::ks_2samp(x, y).ok(),
        ks_p_holm: None,
        anderson_darling: tether_stats::twosample::anderson_ksamp(&[x, y], true).ok(),
        regressions,
    }
}

/// The means of an output column (`ca` in run `a`, `cb` in `b`): RQMC intervals in a run with
/// scramblings, the RQMC Welch difference when both have them, else over independent cases.
fn design_means(
    a: &Frame,
    ca: &[Option<f64>],
    b: &Frame,
    cb: &[Option<f64>],
    tol: &Tolerances,
    blocks: &RunBlocks,
) -> Means {
    let c = tol.confidence;
    let (x, y) = (values_where(ca, |_| true), values_where(cb, |_| true));
    let mut m = case_means(&x, &y, c);
    let rqmc = |f: &Frame, col: &[Option<f64>], bl: &Blocks| {
        let rows: Vec<usize> = (0..f.rows()).collect();
        intervals::mean(&rows, |r| col[r], Some(bl), c)
            .ok()
            .flatten()
    };
    if let Some(bl) = &blocks.a {
        m.baseline = rqmc(a, ca, bl);
    }
    if let Some(bl) = &blocks.b {
        m.candidate = rqmc(b, cb, bl);
    }
    if let Some(d) = blocks.welch((a, &|r| ca[r]), (b, &|r| cb[r]), c) {
        m.shift = Some(d);
    }
    m
}

fn output_changes(a: &Frame, b: &Frame, tol: &Tolerances) -> Result<Vec<OutputChange>> {
    let blocks = RunBlocks::of(a, b)?;
    let blocks = &blocks;
    let all = super::summarize::outcomes_of(&[a, b]);
    let names: Vec<String> = a
        .outputs()
        .into_iter()
        .filter(|n| b.outputs().contains(n))
        .collect();
    let mut out: Vec<OutputChange> = names
        .iter()
        .map(|n| {
            let (ca, cb) = (a.output(n), b.output(n));
            let (x, y) = (values_where(&ca, |_| true), values_where(&cb, |_| true));
            let mut c =
                output_change_with(n, &x, &y, tol, design_means(a, &ca, b, &cb, tol, blocks));
            c.population_baseline = population(&a.outcome_of_rows(), &ca, &all);
            c.population_candidate = population(&b.outcome_of_rows(), &cb, &all);
            c
        })
        .collect();
    let tested: Vec<usize> = (0..out.len()).filter(|&i| out[i].ks.is_some()).collect();
    let p: Vec<f64> = tested
        .iter()
        .map(|&i| out[i].ks.as_ref().map_or(1.0, |k| k.p_value))
        .collect();
    for (&i, ph) in tested.iter().zip(tether_stats::multiple::holm(&p)) {
        out[i].ks_p_holm = Some(ph);
        if tol.distribution_alpha > 0.0 && ph < tol.distribution_alpha {
            let ks = out[i].ks.as_ref().map_or(0.0, |k| k.statistic);
            let name = out[i].output.clone();
            out[i].regressions.push(format!(
                "{name}: distribution changed (KS D = {ks:.4}, Holm-adjusted p = {ph:.3e} < {})",
                tol.distribution_alpha
            ));
        }
    }
    Ok(out)
}

/// Compares two loaded runs.
pub fn compare_tables(a: &Frame, b: &Frame, tol: &Tolerances) -> Result<Comparison> {
    let (pa, pb) = (&a.provenance, &b.provenance);
    let same = pa.spec_sha256 == pb.spec_sha256 && pa.seed == pb.seed && !pa.spec_sha256.is_empty();
    let rows = same.then(|| row_diff(a, b));
    let identical = rows.as_ref().is_some_and(|r| r.bit_identical);
    let (proportions, outputs) = if identical {
        (Vec::new(), Vec::new())
    } else {
        (proportion_changes(a, b, tol)?, output_changes(a, b, tol)?)
    };
    let mut regressions: Vec<String> = proportions
        .iter()
        .filter(|p| p.regression)
        .map(|p| {
            format!(
                "P({}) rose by {:+.4} (95 % [{:+.4}, {:+.4}]; {:.4} -> {:.4}), beyond the {:.4} tolerance",
                p.outcome,
                p.difference.estimate,
                p.difference.lower,
                p.difference.upper,
                p.baseline.estimate.estimate,
                p.candidate.estimate.estimate,
                p.tolerance.unwrap_or(0.0)
            )
        })
        .collect();
    regressions.extend(outputs.iter().flat_map(|o| o.regressions.iter().cloned()));
    Ok(Comparison {
        baseline: pa.clone(),
        candidate: pb.clone(),
        provenance_diff: provenance_diff(pa, pb),
        same_spec_and_seed: same,
        rows,
        tolerances: tol.clone(),
        proportions,
        outputs,
        regressions,
    })
}

fn fmt_opt(e: &Option<Estimate>) -> String {
    e.map(|e| format!("{:.6}", e.estimate))
        .unwrap_or_else(|| "-".into())
}

/// The comparison as text.
pub fn to_text(c: &Comparison) -> String {
    let mut s = format!(
        "compare {} -> {}\n\nprovenance\n",
        c.baseline.dataset, c.candidate.dataset
    );
    for f in &c.provenance_diff {
        if f.same {
            s += &format!("  {:<14} {} (same)\n", f.field, f.baseline);
        } else {
            s += &format!("  {:<14} {} -> {}\n", f.field, f.baseline, f.candidate);
        }
    }
    match &c.rows {
        Some(r) if r.bit_identical => s += &format!("\nrows: same spec and seed: bit-identical ({} cases)\n", r.cases_compared),
        Some(r) => {
            s += &format!(
                "\nrows: same spec and seed, but {} of {} cases differ ({} in one run only), in columns {}; first cases: {}\n",
                r.differing_count,
                r.cases_compared,
                r.only_in_one,
                r.differing_columns.join(", "),
                r.differing_cases.iter().take(10).map(u64::to_string).collect::<Vec<_>>().join(", ")
            )
        }
        None => s += "\nrows: different spec or seed: compared statistically\n",
    }
    if !c.proportions.is_empty() {
        s += &format!("\nproportions over all cases (candidate - baseline: {:.0} % Newcombe interval; pooled score test)\n", 100.0 * c.tolerances.confidence);
        for p in &c.proportions {
            s +=
                &format!(
                "  P({:<14}) {:.4} -> {:.4}  diff {:+.4} [{:+.4}, {:+.4}]  p {:.3e}  tol {}{}\n",
                p.outcome,
                p.baseline.estimate.estimate,
                p.candidate.estimate.estimate,
                p.difference.estimate,
                p.difference.lower,
                p.difference.upper,
                p.test.p_value,
                p.tolerance.map(|t| format!("+{t}")).unwrap_or_else(|| "-".into()),
                if p.regression { "  REGRESSION" } else { "" }
            );
        }
    }
    if !c.outputs.is_empty() {
        s += "\noutputs (mean: Welch interval of the shift; quantiles: order-statistic shift intervals; KS with Holm over outputs; Anderson-Darling)\n";
        for o in &c.outputs {
            s += &output_text(o);
        }
    }
    if c.regressed() {
        s += "\nverdict: REGRESSION\n";
        for r in &c.regressions {
            s += &format!("  - {r}\n");
        }
    } else {
        s += "\nverdict: no regression\n";
    }
    s
}

fn output_text(o: &OutputChange) -> String {
    let rel = o
        .mean_shift_relative
        .map(|r| format!("{:+.2} %", 100.0 * r))
        .unwrap_or_else(|| "-".into());
    let ci = o
        .mean_shift
        .map(|d| format!("[{:.4e}, {:.4e}]", d.lower, d.upper))
        .unwrap_or_default();
    let mut s = format!(
        "  {:<24} n {} -> {}  mean {} -> {} ({rel} {ci}){}{}\n",
        o.output,
        o.n_baseline,
        o.n_candidate,
        fmt_opt(&o.mean_baseline),
        fmt_opt(&o.mean_candidate),
        o.mean_tolerance
            .map(|t| format!("  tol ±{:.1} %", 100.0 * t))
            .unwrap_or_default(),
        if o.regressions.is_empty() {
            ""
        } else {
            "  REGRESSION"
        }
    );
    let qs: Vec<String> = o
        .quantiles
        .iter()
        .map(|q| match (q.lower, q.upper) {
            (Some(lo), Some(hi)) => format!(
                "p{} {:+.4e} [{lo:.4e}, {hi:.4e}]",
                (q.p * 100.0).round(),
                q.estimate
            ),
            _ => format!(
                "p{} {:+.4e} (interval not attainable: n >= {})",
                (q.p * 100.0).round(),
                q.estimate,
                q.min_n
            ),
        })
        .collect();
    s += &format!("  {:<24} {}\n", "", qs.join("; "));
    let ks =
        o.ks.as_ref()
            .map(|k| {
                format!(
                    "KS D {:.4} p {:.3e} (Holm {:.3e})",
                    k.statistic,
                    k.p_value,
                    o.ks_p_holm.unwrap_or(1.0)
                )
            })
            .unwrap_or_else(|| "KS -".into());
    let ad = o
        .anderson_darling
        .as_ref()
        .map(|a| {
            format!(
                "AD {:.3} p {}{:.3e}",
                a.statistic,
                if a.p_capped { "~" } else { "" },
                a.p_value
            )
        })
        .unwrap_or_else(|| "AD -".into());
    s += &format!("  {:<24} {ks}; {ad}\n", "");
    s
}

/// `tether study compare` arguments.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// Baseline dataset directory (e.g. last night).
    pub baseline: PathBuf,
    /// Candidate dataset directory (e.g. tonight).
    pub candidate: PathBuf,
    /// Tolerance file (TOML; see docs/nightly.md); flags override it.
    #[arg(long, value_name = "FILE.toml")]
    pub tolerances: Option<PathBuf>,
    /// Allowed rise of P(not completed) and of every other non-completed outcome (absolute, e.g. 0.005).
    #[arg(long, value_name = "P")]
    pub max_proportion_rise: Option<f64>,
    /// Allowed relative shift of the mean retrieval time and total impulse (e.g. 0.02).
    #[arg(long, value_name = "FRACTION")]
    pub max_mean_shift: Option<f64>,
    /// Family-wise level of the KS distribution gate (0 turns it off).
    #[arg(long, value_name = "ALPHA")]
    pub distribution_alpha: Option<f64>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// The tolerances of the arguments: the file (or the defaults), then the flags.
pub fn tolerances_of(a: &CompareArgs) -> Result<Tolerances> {
    let mut t = match &a.tolerances {
        Some(p) => Tolerances::from_file(p)?,
        None => Tolerances::default(),
    };
    if let Some(v) = a.max_proportion_rise {
        t.proportion = [("default".to_string(), v)].into_iter().collect();
    }
    if let Some(v) = a.max_mean_shift {
        for k in super::frame::HEADLINE_OUTPUTS {
            t.mean.insert(k.to_string(), v);
        }
    }
    if let Some(v) = a.distribution_alpha {
        t.distribution_alpha = v;
    }
    t.validate("command line")?;
    Ok(t)
}

/// Loads a run for comparison; an unreadable dataset is bad input.
pub fn load(dir: &Path) -> Result<Frame> {
    Frame::load(dir).map_err(|e| InputError(format!("{e:#}")).into())
}

/// `tether study compare`: prints the comparison; returns whether it found a regression.
pub fn run(a: &CompareArgs) -> Result<bool> {
    let tol = tolerances_of(a)?;
    let (base, cand) = (load(&a.baseline)?, load(&a.candidate)?);
    let c = compare_tables(&base, &cand, &tol)?;
    if a.json {
        crate::outln!("{}", serde_json::to_string_pretty(&c)?);
    } else {
        crate::out!("{}", to_text(&c));
    }
    Ok(c.regressed())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerance_files_are_validated() {
        let d = tempfile::tempdir().unwrap();
        let ok = d.path().join("ok.toml");
        std::fs::write(
            &ok,
            "distribution_alpha = 0.01\n[mean]\ntotal_impulse_n_s = 0.05\n",
        )
        .unwrap();
        let t = Tolerances::from_file(&ok).unwrap();
        assert_eq!(t.mean["total_impulse_n_s"], 0.05);
        assert_eq!(t.confidence, 0.95);
        for (name, text) in [
            ("a.toml", "confidence = 2.0\n"),
            ("b.toml", "nonsense = 1\n"),
            ("c.toml", "[mean]\nx = -1.0\n"),
        ] {
            let p = d.path().join(name);
            std::fs::write(&p, text).unwrap();
            let e = Tolerances::from_file(&p).unwrap_err();
            assert!(e.to_string().contains(name), "{e}");
            assert_eq!(crate::exit_code(&e), 2);
        }
    }

    #[test]
    fn a_band_is_crossed_only_when_the_whole_interval_is_outside() {
        assert!(outside_band(0.03, 0.05, 0.02));
        assert!(outside_band(-0.05, -0.03, 0.02));
        assert!(!outside_band(0.01, 0.05, 0.02));
        assert!(!outside_band(-0.05, 0.05, 0.02));
    }

    #[test]
    fn a_location_shift_is_a_regression_and_noise_is_not() {
        // Deterministic samples: x = 1000 + 100·Φ⁻¹-spaced values (a smooth sample of N(1000,
        // 100²)), y the same shifted by −11 %: the mean gate (±2 %) must fire; y = x must not.
        let x: Vec<f64> = (1..=400)
            .map(|i| 1000.0 + 100.0 * ((i as f64 - 0.5) / 400.0 - 0.5) * 3.4)
            .collect();
        let y: Vec<f64> = x.iter().map(|v| v * 0.89).collect();
        let t = Tolerances::default();
        let c = output_change("total_impulse_n_s", &x, &y, &t);
        assert!(
            c.regressions
                .iter()
                .any(|r| r.contains("mean shifted -11.00 %")),
            "{:?}",
            c.regressions
        );
        let same = output_change("total_impulse_n_s", &x, &x, &t);
        assert!(same.regressions.is_empty());
        assert!(same.quantiles.iter().all(|q| q.estimate == 0.0));
    }
}
