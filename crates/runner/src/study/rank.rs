//! `tether study rank DIR --minimize OBJECTIVE --subject-to CONSTRAINT …`: ranks the sweep
//! cells of a dataset by an objective (mean of an output or a probability, [`super::expr`])
//! under probabilistic constraints, and compares each cell with a baseline cell using the
//! common random numbers the design shares across cells.
//!
//! * Objective: Student t interval of the mean (or Wilson interval of a probability) per cell.
//! * Constraint `P(event) <= c`: feasible when the one-sided Wilson upper bound at the
//!   confidence level is ≤ c, infeasible when the one-sided lower bound is > c, undecided
//!   otherwise — with the replicates that would decide it if the observed rate held.
//!   `mean(x) <= c` is judged the same way on one-sided Student t bounds; `<` is judged as
//!   `<=` and `>`/`>=` mirror it.
//! * Ranking: feasible cells by objective, then undecided, then infeasible.
//! * Paired difference cell − baseline over the replicates both have (paired t for means,
//!   Newcombe's paired score interval for probabilities). The baseline is `--baseline` (a cell
//!   id or `KEY=VALUE,…`) or the cell whose swept values equal the base parameters' own. The
//!   picked best cell's difference is Bonferroni-adjusted for the m = cells − 1 comparisons it
//!   was picked from; the other rows' intervals are per-comparison.
//! * Figure (`--figure FILE.png`): the objective against one swept axis (points with interval
//!   bars) or two (heat map), other axes held at the best cell's values; × marks infeasible
//!   cells, ? undecided ones, a frame the best.

use super::dataset::Cell;
use super::expr::{parse_constraint, parse_term, Constraint, Term};
use super::frame::{labelled, Frame};
use super::intervals::{self, Blocks};
use super::plot::{self, Heat, Mark};
use crate::InputError;
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tether_stats::planning::{judge_at_most, n_for_mean_half_width, n_to_decide, Verdict};
use tether_stats::proportions::{lower_bound, upper_bound, wilson, BoundMethod, PairedTable};
use tether_stats::{means, multiple, proportions, Estimate};

/// `tether study rank` arguments.
#[derive(Debug, clap::Args)]
pub struct RankArgs {
    /// Dataset directory.
    pub dir: PathBuf,
    /// Objective to minimise: `mean(COLUMN)`, `COLUMN` or `P(EVENT)` (docs/study-spec.md).
    #[arg(long, value_name = "EXPR", required_unless_present = "maximize")]
    pub minimize: Option<String>,
    /// Objective to maximise.
    #[arg(long, value_name = "EXPR", conflicts_with = "minimize")]
    pub maximize: Option<String>,
    /// A constraint, e.g. "P(not completed) <= 0.01" (repeatable).
    #[arg(long = "subject-to", value_name = "CONSTRAINT")]
    pub subject_to: Vec<String>,
    /// Confidence level of intervals and one-sided bounds, in (0.5, 1).
    #[arg(long, default_value_t = 0.95)]
    pub confidence: f64,
    /// Baseline cell: a cell id or `KEY=VALUE,…`; default: the base parameters' own values.
    #[arg(long, value_name = "CELL|KEY=VALUE,...")]
    pub baseline: Option<String>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write a figure (PNG) of the objective against one or two swept axes.
    #[arg(long, value_name = "FILE.png")]
    pub figure: Option<PathBuf>,
    /// Swept key on the figure's x axis (default: the axis with most values).
    #[arg(long, value_name = "KEY")]
    pub x: Option<String>,
    /// Swept key on the figure's y axis (heat map); default: the next axis with most values.
    #[arg(long, value_name = "KEY")]
    pub y: Option<String>,
    /// Print only the first N ranked cells (the JSON always has all).
    #[arg(long, value_name = "N")]
    pub top: Option<usize>,
}

/// One constraint judged in one cell.
#[derive(Debug, Clone, Serialize)]
pub struct Judged {
    /// The constraint as written.
    pub constraint: String,
    /// Point estimate of the constrained quantity.
    pub estimate: f64,
    /// Event count (probabilities).
    pub count: Option<u64>,
    /// Rows the quantity is over.
    pub n: usize,
    /// One-sided lower bound at the confidence level.
    pub lower: f64,
    /// One-sided upper bound at the confidence level.
    pub upper: f64,
    /// Bound method.
    pub method: &'static str,
    /// Feasible, infeasible or undecided.
    pub verdict: Verdict,
    /// Undecided: the rows per cell that would decide it if the observed value held.
    pub replicates_to_decide: Option<u64>,
}

/// A paired comparison with the baseline.
#[derive(Debug, Clone, Serialize)]
pub struct Paired {
    /// cell − baseline with its interval (`method` names the estimator).
    pub difference: Estimate,
    /// Two-sided p-value (adjusted when `comparisons` > 1), when the method has one.
    pub p_value: Option<f64>,
    /// Number of comparisons the interval is adjusted for (1: none).
    pub comparisons: usize,
}

/// One ranked cell.
#[derive(Debug, Clone, Serialize)]
pub struct Ranked {
    /// Rank (1 = best).
    pub rank: usize,
    /// Sweep cell id.
    pub cell: u64,
    /// Swept values of the cell (column → value).
    pub values: BTreeMap<String, serde_json::Value>,
    /// Rows of the cell.
    pub cases: usize,
    /// Objective estimate and interval (None: too few values).
    pub objective: Option<Estimate>,
    /// Constraints.
    pub constraints: Vec<Judged>,
    /// Overall verdict.
    pub status: Verdict,
    /// Difference to the baseline.
    pub vs_baseline: Option<Paired>,
}

/// Everything `rank` reports.
#[derive(Debug, Serialize)]
pub struct Ranking {
    /// Objective as parsed, e.g. `mean(total_impulse_n_s)`.
    pub objective: String,
    /// `minimize` or `maximize`.
    pub direction: &'static str,
    /// Constraints as written.
    pub constraints: Vec<String>,
    /// Confidence level.
    pub confidence: f64,
    /// Baseline cell and how it was chosen.
    pub baseline: Option<(u64, String)>,
    /// Cells, best first.
    pub cells: Vec<Ranked>,
    /// Warnings (outcomes no row has, cells without a baseline pair, …).
    pub warnings: Vec<String>,
    /// The answer in one paragraph.
    pub answer: String,
    /// What the intervals mean for the dataset's design (absent for independent cases).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design_note: Option<String>,
}

struct Ctx<'a> {
    frame: &'a Frame,
    /// Independent scramblings (RQMC intervals) when the dataset has several.
    blocks: Option<Blocks>,
    objective: Term,
    constraints: Vec<Constraint>,
    confidence: f64,
    minimize: bool,
    warnings: Vec<String>,
}

/// Runs `tether study rank`.
pub fn run(a: &RankArgs) -> Result<()> {
    if let Some(p) = &a.figure {
        crate::atomic::check_destination("--figure", p, &["png"])?;
    }
    let frame = Frame::load(&a.dir)?;
    let ranking = rank(&frame, a)?;
    if let Some(path) = &a.figure {
        figure(&frame, &ranking, a, path)?;
    }
    if a.json {
        crate::outln!("{}", serde_json::to_string_pretty(&ranking)?);
    } else {
        crate::out!("{}", text(&frame, &ranking, a.top));
        if let Some(p) = &a.figure {
            crate::outln!("figure: {}", p.display());
        }
    }
    Ok(())
}

/// Ranks the cells of `frame` (see the module doc).
pub fn rank(frame: &Frame, a: &RankArgs) -> Result<Ranking> {
    if !(a.confidence > 0.5 && a.confidence < 1.0) {
        return Err(InputError(format!(
            "--confidence {}: expected a level in (0.5, 1), e.g. 0.95",
            a.confidence
        ))
        .into());
    }
    let (text, minimize) = match (&a.minimize, &a.maximize) {
        (Some(t), _) => (t, true),
        (None, Some(t)) => (t, false),
        (None, None) => return Err(InputError("give --minimize or --maximize".into()).into()),
    };
    let mut ctx = Ctx {
        frame,
        blocks: Blocks::of(frame)?,
        objective: parse_term(text)?,
        constraints: a
            .subject_to
            .iter()
            .map(|c| parse_constraint(c))
            .collect::<Result<_>>()?,
        confidence: a.confidence,
        minimize,
        warnings: Vec::new(),
    };
    let cells = frame.cells()?;
    let mut ranked = cells
        .iter()
        .map(|(&cell, rows)| ctx.judge_cell(cell, rows))
        .collect::<Result<Vec<_>>>()?;
    order(&mut ranked, minimize);
    let baseline = find_baseline(frame, &cells, a.baseline.as_deref())?;
    match &baseline {
        Some((b, _)) => ctx.compare_all(&mut ranked, &cells, *b)?,
        None => ctx.warnings.push(
            "no baseline: no cell has the base parameters' values of every swept key (give \
             --baseline CELL or KEY=VALUE,...)"
                .into(),
        ),
    }
    let answer = answer(&ctx, &ranked, baseline.as_ref());
    let design = frame
        .study
        .as_ref()
        .map(|s| s.design().as_str().to_string())
        .unwrap_or_default();
    Ok(Ranking {
        design_note: intervals::design_note(&design, ctx.blocks.as_ref()),
        objective: ctx.objective.to_string(),
        direction: if minimize { "minimize" } else { "maximize" },
        constraints: ctx.constraints.iter().map(|c| c.text.clone()).collect(),
        confidence: a.confidence,
        baseline,
        cells: ranked,
        warnings: ctx.warnings,
        answer,
    })
}

fn status_order(v: Verdict) -> u8 {
    match v {
        Verdict::Feasible => 0,
        Verdict::Undecided => 1,
        Verdict::Infeasible => 2,
    }
}

fn order(cells: &mut [Ranked], minimize: bool) {
    let key = |r: &Ranked| {
        let v = r.objective.map_or(f64::INFINITY, |e| {
            if minimize {
                e.estimate
            } else {
                -e.estimate
            }
        });
        (status_order(r.status), v)
    };
    cells.sort_by(|a, b| {
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0)
            .then(ka.1.total_cmp(&kb.1))
            .then(a.cell.cmp(&b.cell))
    });
    for (i, c) in cells.iter_mut().enumerate() {
        c.rank = i + 1;
    }
}

impl Ctx<'_> {
    fn values_of(&mut self, column: &str, rows: &[usize]) -> Result<Vec<f64>> {
        let col = self.frame.numeric(column)?;
        Ok(rows.iter().filter_map(|&i| col[i]).collect())
    }

    /// The event of a probability term in every row of the frame (empty for a mean).
    fn mask_of(&mut self, term: &Term) -> Result<Vec<bool>> {
        let Term::Probability(e) = term else {
            return Ok(Vec::new());
        };
        let mut w = Vec::new();
        let m = e.mask(self.frame, &mut w)?;
        for x in w {
            if !self.warnings.contains(&x) {
                self.warnings.push(x);
            }
        }
        Ok(m)
    }

    fn events_of(&mut self, term: &Term, rows: &[usize]) -> Result<Vec<bool>> {
        let m = self.mask_of(term)?;
        Ok(rows.iter().map(|&i| m[i]).collect())
    }

    /// A term's values in every row: the column (means) or the event as 0/1 (probabilities).
    fn term_values(&mut self, term: &Term) -> Result<Vec<Option<f64>>> {
        match term {
            Term::Mean(c) => self.frame.numeric(c),
            Term::Probability(_) => Ok(self
                .mask_of(term)?
                .into_iter()
                .map(|b| Some(f64::from(u8::from(b))))
                .collect()),
        }
    }

    fn objective_of(&mut self, rows: &[usize]) -> Result<Option<Estimate>> {
        let term = self.objective.clone();
        if let Some(b) = self.blocks.clone() {
            let v = self.term_values(&term)?;
            return Ok(b.interval(rows, |r| v[r], self.confidence)?);
        }
        Ok(match &term {
            Term::Mean(c) => {
                let v = self.values_of(c, rows)?;
                (v.len() >= 2)
                    .then(|| means::student_t(&v, self.confidence))
                    .transpose()?
            }
            Term::Probability(_) => {
                let ev = self.events_of(&term, rows)?;
                let k = ev.iter().filter(|b| **b).count() as u64;
                Some(wilson(k, ev.len() as u64, self.confidence)?)
            }
        })
    }

    fn judge_cell(&mut self, cell: u64, rows: &[usize]) -> Result<Ranked> {
        let objective = self.objective_of(rows)?;
        let constraints = self
            .constraints
            .clone()
            .iter()
            .map(|c| self.judge(c, rows))
            .collect::<Result<Vec<_>>>()?;
        let status = constraints
            .iter()
            .map(|j| j.verdict)
            .max_by_key(|v| status_order(*v))
            .unwrap_or(Verdict::Feasible);
        Ok(Ranked {
            rank: 0,
            cell,
            values: swept_values(self.frame, rows.first().copied()),
            cases: rows.len(),
            objective,
            constraints,
            status,
            vs_baseline: None,
        })
    }

    fn judge(&mut self, c: &Constraint, rows: &[usize]) -> Result<Judged> {
        if let Some(b) = self.blocks.clone() {
            let v = self.term_values(&c.term)?;
            let two = 2.0 * self.confidence - 1.0;
            let e = b.interval(rows, |r| v[r], two)?;
            let count = matches!(c.term, Term::Probability(_))
                .then(|| rows.iter().filter(|&&r| v[r] == Some(1.0)).count() as u64);
            return Ok(judge_rqmc(c, e, count, rows.len()));
        }
        match &c.term {
            Term::Probability(_) => {
                let ev = self.events_of(&c.term, rows)?;
                let k = ev.iter().filter(|b| **b).count() as u64;
                judge_probability(c, k, ev.len() as u64, self.confidence)
            }
            Term::Mean(col) => {
                let v = self.values_of(col, rows)?;
                judge_mean(c, &v, self.confidence)
            }
        }
    }

    fn compare_all(
        &mut self,
        ranked: &mut [Ranked],
        cells: &BTreeMap<u64, Vec<usize>>,
        baseline: u64,
    ) -> Result<()> {
        let m = cells.len().saturating_sub(1).max(1);
        let base_rows = &cells[&baseline];
        for (i, r) in ranked.iter_mut().enumerate() {
            if r.cell == baseline {
                continue;
            }
            let family = if i == 0 { m } else { 1 };
            r.vs_baseline = self.paired(&cells[&r.cell], base_rows, family)?;
        }
        Ok(())
    }

    /// Pairs rows of two cells by replicate and compares the objective.
    fn paired(&mut self, rows: &[usize], base: &[usize], family: usize) -> Result<Option<Paired>> {
        let rep = self.frame.column("replicate")?;
        let by_rep: BTreeMap<&Cell, usize> = base.iter().map(|&i| (&rep[i], i)).collect();
        let pairs: Vec<(usize, usize)> = rows
            .iter()
            .filter_map(|&i| by_rep.get(&rep[i]).map(|&j| (i, j)))
            .collect();
        let term = self.objective.clone();
        let level = multiple::bonferroni_confidence(self.confidence, family)?;
        if let Some(b) = self.blocks.clone() {
            let v = self.term_values(&term)?;
            let Some(mut d) = b.difference(rows, base, |r| v[r], level)? else {
                return Ok(None);
            };
            d.confidence = self.confidence;
            if family > 1 {
                d.method = "rqmc_student_t_bonferroni";
            }
            return Ok(Some(Paired {
                difference: d,
                p_value: None,
                comparisons: family,
            }));
        }
        match &term {
            Term::Mean(c) => {
                let col = self.frame.numeric(c)?;
                let (a, b): (Vec<f64>, Vec<f64>) = pairs
                    .iter()
                    .filter_map(|&(i, j)| Some((col[i]?, col[j]?)))
                    .unzip();
                if a.len() < 2 {
                    return Ok(None);
                }
                let d = if family > 1 {
                    multiple::best_of_m_paired_difference(&a, &b, family, self.confidence)?
                } else {
                    means::paired_difference(&a, &b, self.confidence)?
                };
                Ok(Some(Paired {
                    difference: d.difference,
                    p_value: Some(d.test.p_value),
                    comparisons: family,
                }))
            }
            Term::Probability(_) => {
                let all: Vec<usize> = pairs.iter().flat_map(|&(i, j)| [i, j]).collect();
                let ev = self.events_of(&term, &all)?;
                let (a, b): (Vec<bool>, Vec<bool>) = ev.chunks(2).map(|p| (p[0], p[1])).unzip();
                if a.is_empty() {
                    return Ok(None);
                }
                let t = PairedTable::from_pairs(&a, &b)?;
                let mut d = proportions::newcombe_paired_difference(&t, level)?;
                d.confidence = self.confidence;
                if family > 1 {
                    d.method = "newcombe_paired_bonferroni";
                }
                Ok(Some(Paired {
                    difference: d,
                    p_value: Some(
                        (proportions::mcnemar_exact(&t).p_value * family as f64).min(1.0),
                    ),
                    comparisons: family,
                }))
            }
        }
    }
}

fn judge_probability(c: &Constraint, k: u64, n: u64, confidence: f64) -> Result<Judged> {
    let wl = BoundMethod::Wilson;
    if n == 0 {
        return Err(InputError(format!("`{}`: a cell has no rows", c.text)).into());
    }
    // P(E) >= c is P(not E) <= 1 − c.
    let (kk, cc) = if c.op.is_upper() {
        (k, c.limit)
    } else {
        (n - k, 1.0 - c.limit)
    };
    let verdict = judge_at_most(kk, n, cc, confidence, wl)?;
    let needed = if verdict == Verdict::Undecided && cc > 0.0 && cc < 1.0 {
        n_to_decide(kk, n, cc, confidence, wl)?
    } else {
        None
    };
    Ok(Judged {
        constraint: c.text.clone(),
        estimate: k as f64 / n as f64,
        count: Some(k),
        n: n as usize,
        lower: lower_bound(k, n, confidence, wl)?.lower,
        upper: upper_bound(k, n, confidence, wl)?.upper,
        method: "wilson_one_sided",
        verdict,
        replicates_to_decide: needed,
    })
}

/// Feasible when the one-sided bound on the constraint's side meets the limit, infeasible when
/// the other one-sided bound is past it, undecided otherwise.
fn verdict_of(c: &Constraint, e: &Estimate) -> Verdict {
    let (ok, bad) = if c.op.is_upper() {
        (e.upper <= c.limit, e.lower > c.limit)
    } else {
        (e.lower >= c.limit, e.upper < c.limit)
    };
    match (ok, bad) {
        (true, _) => Verdict::Feasible,
        (_, true) => Verdict::Infeasible,
        _ => Verdict::Undecided,
    }
}

/// A constraint judged by the RQMC interval `e` (two-sided at 2·confidence − 1, so its ends are
/// the one-sided bounds); None (a block without values): undecided. Probability bounds are
/// clipped to [0, 1]. No replicate count is proposed: more scramblings, not more rows, narrow it.
fn judge_rqmc(c: &Constraint, e: Option<Estimate>, count: Option<u64>, rows: usize) -> Judged {
    let clip = |x: f64| {
        if count.is_some() {
            x.clamp(0.0, 1.0)
        } else {
            x
        }
    };
    Judged {
        constraint: c.text.clone(),
        estimate: e.map_or(f64::NAN, |e| e.estimate),
        count,
        n: e.map_or(rows, |e| e.n),
        lower: e.map_or(f64::NEG_INFINITY, |e| clip(e.lower)),
        upper: e.map_or(f64::INFINITY, |e| clip(e.upper)),
        method: "rqmc_student_t_one_sided",
        verdict: e.map_or(Verdict::Undecided, |e| verdict_of(c, &e)),
        replicates_to_decide: None,
    }
}

fn judge_mean(c: &Constraint, v: &[f64], confidence: f64) -> Result<Judged> {
    if v.len() < 2 {
        return Ok(Judged {
            constraint: c.text.clone(),
            estimate: v.first().copied().unwrap_or(f64::NAN),
            count: None,
            n: v.len(),
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            method: "student_t_one_sided",
            verdict: Verdict::Undecided,
            replicates_to_decide: None,
        });
    }
    // The two-sided interval at 1 − 2α has the one-sided 1 − α bounds as its ends.
    let two = 2.0 * confidence - 1.0;
    let e = means::student_t(v, two)?;
    let verdict = verdict_of(c, &e);
    let sd = means::mean_variance(v).1.sqrt();
    let gap = (e.estimate - c.limit).abs();
    let needed = (verdict == Verdict::Undecided && gap > 0.0)
        .then(|| n_for_mean_half_width(sd, gap, two))
        .transpose()?;
    Ok(Judged {
        constraint: c.text.clone(),
        estimate: e.estimate,
        count: None,
        n: v.len(),
        lower: e.lower,
        upper: e.upper,
        method: "student_t_one_sided",
        verdict,
        replicates_to_decide: needed,
    })
}

fn swept_values(frame: &Frame, row: Option<usize>) -> BTreeMap<String, serde_json::Value> {
    let mut out = BTreeMap::new();
    let (Some(study), Some(row)) = (&frame.study, row) else {
        return out;
    };
    for (key, _) in study.axes() {
        if let Ok(col) = frame.column(key) {
            out.insert(key.clone(), json_of(&col[row]));
        }
    }
    out
}

fn json_of(c: &Cell) -> serde_json::Value {
    match c {
        Cell::F(b) => serde_json::Number::from_f64(f64::from_bits(*b))
            .map_or(serde_json::Value::Null, serde_json::Value::Number),
        Cell::U(v) => (*v).into(),
        Cell::I(v) => (*v).into(),
        Cell::B(v) => (*v).into(),
        Cell::S(s) => s.clone().into(),
        Cell::Null => serde_json::Value::Null,
    }
}

fn same(c: &Cell, v: &toml::Value) -> bool {
    match (c, v) {
        (Cell::F(b), _) => v
            .as_float()
            .or_else(|| v.as_integer().map(|i| i as f64))
            .is_some_and(|x| {
                let y = f64::from_bits(*b);
                (x - y).abs() <= 1e-12 * x.abs().max(y.abs())
            }),
        (Cell::I(i), toml::Value::Integer(j)) => i == j,
        (Cell::B(a), toml::Value::Boolean(b)) => a == b,
        (Cell::S(a), toml::Value::String(b)) => a == b,
        _ => false,
    }
}

/// The baseline cell: `--baseline` (an id or `KEY=VALUE,…`) or the base parameters' values.
fn find_baseline(
    frame: &Frame,
    cells: &BTreeMap<u64, Vec<usize>>,
    spec: Option<&str>,
) -> Result<Option<(u64, String)>> {
    if let Some(s) = spec {
        if let Ok(id) = s.trim().parse::<u64>() {
            return match cells.contains_key(&id) {
                true => Ok(Some((id, format!("cell {id} (--baseline)")))),
                false => Err(InputError(format!(
                    "--baseline {id}: no such cell (cells 0..{})",
                    cells.len()
                ))
                .into()),
            };
        }
    }
    let wanted: Vec<(String, toml::Value)> = match spec {
        Some(s) => s
            .split(',')
            .map(|kv| {
                let (k, v) = kv.split_once('=').ok_or_else(|| {
                    InputError(format!(
                        "--baseline `{kv}`: expected a cell id or KEY=VALUE pairs separated by commas"
                    ))
                })?;
                Ok((k.trim().to_string(), crate::config::parse_value(v.trim())))
            })
            .collect::<Result<_>>()?,
        None => match &frame.study {
            Some(st) => st
                .axes()
                .iter()
                .filter_map(|(k, _)| frame.base_value(k).map(|v| (k.clone(), v.clone())))
                .collect(),
            None => Vec::new(),
        },
    };
    let how = if spec.is_some() {
        "--baseline"
    } else {
        "the base parameters' values"
    };
    if wanted.is_empty() {
        return Ok(None);
    }
    let cols = wanted
        .iter()
        .map(|(k, _)| frame.column(k))
        .collect::<Result<Vec<_>>>()?;
    for (&id, rows) in cells {
        let r = rows[0];
        if cols.iter().zip(&wanted).all(|(c, (_, v))| same(&c[r], v)) {
            let shown: Vec<String> = wanted.iter().map(|(k, v)| format!("{k} = {v}")).collect();
            return Ok(Some((
                id,
                format!("cell {id}: {} ({how})", shown.join(", ")),
            )));
        }
    }
    match spec {
        Some(s) => Err(InputError(format!("--baseline {s}: no cell has these values")).into()),
        None => Ok(None),
    }
}

/// Shortest decimal with 4 significant digits.
pub fn sig(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let e = x.abs().log10().floor() as i32;
    if (-3..6).contains(&e) {
        let d = (3 - e).max(0) as usize;
        format!("{x:.d$}")
    } else {
        format!("{x:.3e}")
    }
}

fn verdict_word(v: Verdict) -> &'static str {
    match v {
        Verdict::Feasible => "feasible",
        Verdict::Infeasible => "infeasible",
        Verdict::Undecided => "undecided",
    }
}

fn describe_cell(r: &Ranked) -> String {
    let v: Vec<String> = r.values.iter().map(|(k, v)| format!("{k} = {v}")).collect();
    format!("cell {} ({})", r.cell, v.join(", "))
}

fn answer(ctx: &Ctx<'_>, ranked: &[Ranked], baseline: Option<&(u64, String)>) -> String {
    let what = if ctx.minimize { "lowest" } else { "highest" };
    let pct = format!("{}", ctx.confidence * 100.0);
    let Some(best) = ranked.first() else {
        return "no cells".into();
    };
    let obj = best
        .objective
        .map(|e| {
            format!(
                "{} = {} [{}, {}]",
                ctx.objective,
                sig(e.estimate),
                sig(e.lower),
                sig(e.upper)
            )
        })
        .unwrap_or_else(|| format!("{} unavailable", ctx.objective));
    let feasible = ranked
        .iter()
        .filter(|r| r.status == Verdict::Feasible)
        .count();
    let undecided = ranked
        .iter()
        .filter(|r| r.status == Verdict::Undecided)
        .count();
    let infeasible = ranked.len() - feasible - undecided;
    let mut s = match best.status {
        Verdict::Feasible => format!(
            "{} of {} cells are feasible at {pct} % confidence; the {what} objective among them is {}: {obj}.",
            feasible,
            ranked.len(),
            describe_cell(best)
        ),
        Verdict::Undecided => {
            let need = best
                .constraints
                .iter()
                .filter_map(|j| j.replicates_to_decide)
                .max();
            format!(
                "No cell is proven feasible at {pct} % confidence ({undecided} undecided, {} infeasible). \
                 The {what} objective among the undecided cells is {}: {obj}; {}.",
                infeasible,
                describe_cell(best),
                match need {
                    Some(n) => format!("about {n} replicates per cell would decide its constraints if the observed rates held"),
                    None => "no replicate count decides it at the observed rate".into(),
                }
            )
        }
        Verdict::Infeasible => format!("Every cell is infeasible at {pct} % confidence."),
    };
    if let (Some(p), Some((_, how))) = (&best.vs_baseline, baseline) {
        let d = &p.difference;
        s.push_str(&format!(
            " Against the baseline {how}: difference {} [{}, {}] ({} {pct} %{}).",
            sig(d.estimate),
            sig(d.lower),
            sig(d.upper),
            d.method,
            if p.comparisons > 1 {
                format!(
                    ", adjusted for picking the best of {} comparisons",
                    p.comparisons
                )
            } else {
                String::new()
            }
        ));
    }
    s
}

/// The printed ranking: header, one line per cell (the first `top`), legend, warnings,
/// answer and the design note.
fn text(frame: &Frame, r: &Ranking, top: Option<usize>) -> String {
    let mut s = header(frame, r);
    for c in r.cells.iter().take(top.unwrap_or(usize::MAX)) {
        s.push_str(&cell_line(r, c));
    }
    if top.is_some_and(|t| t < r.cells.len()) {
        s.push_str(&format!(
            "… {} more cells (--json has all)\n",
            r.cells.len() - top.unwrap_or(0)
        ));
    }
    s.push_str("\nconstraint columns: events/rows, the deciding one-sided bound, verdict, (n: replicates per cell that would decide it at the observed rate)\n");
    for w in &r.warnings {
        s.push_str(&format!("warning: {w}\n"));
    }
    s.push_str(&format!("\nanswer: {}\n", r.answer));
    if let Some(n) = &r.design_note {
        s.push_str(&format!("note: {n}\n"));
    }
    s
}

/// The objective, constraints and baseline lines and the column headings.
fn header(frame: &Frame, r: &Ranking) -> String {
    let unit = match r
        .objective
        .strip_prefix("mean(")
        .and_then(|t| t.strip_suffix(')'))
    {
        Some(c) => format!(" [{}]", super::frame::unit_of(c)).replace(" []", ""),
        None => String::new(),
    };
    let mut s = format!(
        "{} {}{} over {} cells, {} rows; intervals {} %\n",
        r.direction,
        r.objective,
        unit,
        r.cells.len(),
        frame.rows(),
        r.confidence * 100.0
    );
    for c in &r.constraints {
        s.push_str(&format!(
            "subject to {c} (one-sided {} % bounds)\n",
            r.confidence * 100.0
        ));
    }
    if let Some((_, how)) = &r.baseline {
        s.push_str(&format!("baseline {how}\n"));
    }
    s.push('\n');
    s.push_str(&format!(
        "{:>4} {:>5} {:<40} {:>4} {:<32}",
        "rank", "cell", "swept values", "n", "objective [interval]"
    ));
    for (i, _) in r.constraints.iter().enumerate() {
        s.push_str(&format!(" {:<34}", format!("constraint {}", i + 1)));
    }
    s.push_str(" vs baseline [interval]\n");
    s
}

/// One ranked cell: rank, id, swept values, rows, objective, constraints, baseline difference.
fn cell_line(r: &Ranking, c: &Ranked) -> String {
    let vals: Vec<String> = c.values.values().map(|v| v.to_string()).collect();
    let obj = c
        .objective
        .map(|e| format!("{} [{}, {}]", sig(e.estimate), sig(e.lower), sig(e.upper)))
        .unwrap_or_else(|| "-".into());
    let mut s = format!(
        "{:>4} {:>5} {:<40} {:>4} {:<32}",
        c.rank,
        c.cell,
        vals.join(", "),
        c.cases,
        obj
    );
    for j in &c.constraints {
        let count = j.count.map(|k| format!("{k}/{} ", j.n)).unwrap_or_default();
        let bound = if j.verdict == Verdict::Infeasible {
            j.lower
        } else {
            j.upper
        };
        let need = j
            .replicates_to_decide
            .map(|n| format!(" (n {n})"))
            .unwrap_or_default();
        s.push_str(&format!(
            " {:<34}",
            format!("{count}{} {}{need}", sig(bound), verdict_word(j.verdict))
        ));
    }
    let d = match &c.vs_baseline {
        Some(p) => format!(
            "{} [{}, {}]{}",
            sig(p.difference.estimate),
            sig(p.difference.lower),
            sig(p.difference.upper),
            if p.comparisons > 1 {
                format!(" (Bonferroni, m = {})", p.comparisons)
            } else {
                String::new()
            }
        ),
        None if r.baseline.as_ref().is_some_and(|b| b.0 == c.cell) => "baseline".into(),
        None => "-".into(),
    };
    s + &format!(" {d}\n")
}

/// Which swept axes a figure shows: explicit keys or the axes with most values.
fn figure_axes(frame: &Frame, a: &RankArgs) -> Result<Vec<(String, Vec<toml::Value>)>> {
    let Some(study) = &frame.study else {
        return Err(
            InputError("--figure: the dataset has no study.toml (no swept axes)".into()).into(),
        );
    };
    let axes: Vec<(String, Vec<toml::Value>)> = study
        .axes()
        .iter()
        .filter(|(_, v)| v.len() > 1)
        .cloned()
        .collect();
    let find = |k: &str| {
        let col = super::spec::column_name(k);
        axes.iter()
            .find(|(key, _)| *key == k || super::spec::column_name(key) == col)
            .cloned()
            .ok_or_else(|| {
                InputError(format!(
                    "`{k}`: not a swept axis with several values; axes: {}",
                    axes.iter()
                        .map(|a| a.0.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })
    };
    let mut chosen = Vec::new();
    for k in [&a.x, &a.y].into_iter().flatten() {
        chosen.push(find(k)?);
    }
    if a.x.is_none() {
        let mut by_len = axes.clone();
        by_len.sort_by_key(|(_, v)| std::cmp::Reverse(v.len()));
        for ax in by_len {
            if chosen.len() >= 2 {
                break;
            }
            if !chosen.iter().any(|c| c.0 == ax.0) {
                chosen.push(ax);
            }
        }
    }
    if chosen.is_empty() {
        return Err(
            InputError("--figure: the study sweeps no axis with several values".into()).into(),
        );
    }
    Ok(chosen)
}

fn mark_of(c: &Ranked, best: u64) -> Mark {
    match c.status {
        _ if c.cell == best => Mark::Best,
        Verdict::Feasible => Mark::Plain,
        Verdict::Undecided => Mark::Undecided,
        Verdict::Infeasible => Mark::Infeasible,
    }
}

/// Swept axes of the figure with their values.
type Axes = [(String, Vec<toml::Value>)];

/// The objective against one swept axis (a curve) or two (a heat map); the other swept keys
/// are held at the best cell's values.
fn figure(frame: &Frame, r: &Ranking, a: &RankArgs, path: &Path) -> Result<()> {
    let axes = figure_axes(frame, a)?;
    let Some(best) = r.cells.first() else {
        return Ok(());
    };
    let held: Vec<String> = best
        .values
        .iter()
        .filter(|(k, _)| !axes.iter().any(|ax| &ax.0 == *k))
        .map(|(k, v)| format!("{k} = {v}"))
        .collect();
    let title = format!(
        "{} {}{}",
        r.direction,
        r.objective,
        if held.is_empty() {
            String::new()
        } else {
            format!(" at {}", held.join(", "))
        }
    );
    let y_label = match r
        .objective
        .strip_prefix("mean(")
        .and_then(|t| t.strip_suffix(')'))
    {
        Some(c) => format!("mean {}", labelled(c)),
        None => r.objective.clone(),
    };
    if axes.len() == 1 {
        figure_curve(r, &axes, path, &title, &y_label)
    } else {
        figure_map(r, &axes, path, &title, &y_label)
    }
}

/// True when cell `c` has the `fixed` values and, on the other swept keys that are not
/// figure axes, the best cell's values.
fn in_slice(best: &Ranked, axes: &Axes, c: &Ranked, fixed: &[(&str, &toml::Value)]) -> bool {
    best.values
        .iter()
        .all(|(k, v)| match fixed.iter().find(|f| f.0 == k) {
            Some((_, want)) => json_matches(v_of(c, k), want),
            None => axes.iter().any(|ax| &ax.0 == k) || v_of(c, k) == v,
        })
}

fn figure_curve(r: &Ranking, axes: &Axes, path: &Path, title: &str, y_label: &str) -> Result<()> {
    let best = &r.cells[0];
    let (k, vals) = &axes[0];
    let pts: Vec<plot::Point> = vals
        .iter()
        .filter_map(|v| {
            let c = r
                .cells
                .iter()
                .find(|c| in_slice(best, axes, c, &[(k.as_str(), v)]))?;
            let e = c.objective?;
            Some((
                v.as_float().or(v.as_integer().map(|i| i as f64))?,
                e.estimate,
                e.lower,
                e.upper,
                mark_of(c, best.cell),
            ))
        })
        .collect();
    plot::curve(
        path,
        title,
        &labelled(&super::spec::column_name(k)),
        y_label,
        &pts,
        false,
    )
}

fn figure_map(r: &Ranking, axes: &Axes, path: &Path, title: &str, y_label: &str) -> Result<()> {
    let best = &r.cells[0];
    let ((kx, vx), (ky, vy)) = (&axes[0], &axes[1]);
    let mut values = vec![vec![None; vx.len()]; vy.len()];
    let mut marks = vec![vec![Mark::Empty; vx.len()]; vy.len()];
    let mut notes = vec![vec![String::new(); vx.len()]; vy.len()];
    for (iy, y) in vy.iter().enumerate() {
        for (ix, x) in vx.iter().enumerate() {
            let fixed = [(kx.as_str(), x), (ky.as_str(), y)];
            if let Some(c) = r.cells.iter().find(|c| in_slice(best, axes, c, &fixed)) {
                values[iy][ix] = c.objective.map(|e| e.estimate);
                marks[iy][ix] = mark_of(c, best.cell);
                notes[iy][ix] = c.objective.map(|e| sig(e.estimate)).unwrap_or_default();
            }
        }
    }
    let ticks = |v: &[toml::Value]| v.iter().map(|x| x.to_string()).collect();
    plot::heatmap(
        path,
        &Heat {
            title,
            x_label: &labelled(&super::spec::column_name(kx)),
            y_label: &labelled(&super::spec::column_name(ky)),
            value_label: y_label,
            x_ticks: ticks(vx),
            y_ticks: ticks(vy),
            values,
            marks,
            notes,
        },
    )
}

fn v_of<'a>(c: &'a Ranked, k: &str) -> &'a serde_json::Value {
    c.values.get(k).unwrap_or(&serde_json::Value::Null)
}

fn json_matches(v: &serde_json::Value, t: &toml::Value) -> bool {
    match (v, t) {
        (serde_json::Value::Number(n), _) => match (
            n.as_f64(),
            t.as_float().or(t.as_integer().map(|i| i as f64)),
        ) {
            (Some(a), Some(b)) => (a - b).abs() <= 1e-12 * a.abs().max(b.abs()),
            _ => false,
        },
        (serde_json::Value::Bool(a), toml::Value::Boolean(b)) => a == b,
        (serde_json::Value::String(a), toml::Value::String(b)) => a == b,
        _ => false,
    }
}
