//! `tether study summarize`: per group of cases, the probability of every outcome, of not
//! completing and of a slack event, and the mean, spread and quantiles of chosen outputs —
//! every number from `tether-stats`, every estimator with its method and population.
//!
//! - Probabilities are over **all cases of the group**; `failed` is an outcome like the others
//!   (never dropped from a denominator). Interval: Wilson score (95 %), exactly 0 (or 1) at a
//!   zero (or full) count.
//! - Means: Student t interval; `--bca` adds the BCa bootstrap interval (2000 resamples,
//!   seed 1), better for skewed outputs such as the impulse and the times.
//! - Quantiles p5/p50/p95: type 7 with the exact order-statistic interval, or "not attainable"
//!   with the least n that would make it so.
//! - Each output's statistics are over the cases where it has a value; the population is
//!   named (e.g. "completed cases only" for the retrieval time).
//! - Designs ([`super::intervals`]): a dataset with K ≥ 2 Sobol' scramblings gets
//!   randomised-QMC intervals of its probabilities and means (`rqmc_student_t`, over the K
//!   block estimates); Latin-hypercube and single-scrambling Sobol' datasets carry a note on
//!   what their intervals mean (table and JSON; not CSV or Markdown).
//!
//! Groups: `--by` takes several keys (`cell`, a column or a dotted parameter key); `--bins
//! KEY=N` bins a continuous key into N equal-width bins over its range, `--bins KEY=a,b,c`
//! at explicit edges. Formats: an aligned table, CSV, JSON (with the run's provenance) and
//! Markdown; the flat formats are one row per (group, quantity).

use super::dataset::Cell;
use super::frame::{order_outcomes, population, Frame, Provenance, COMPLETED, HEADLINE_OUTPUTS};
use super::intervals::{self, Blocks};
use super::spec::column_name;
use crate::InputError;
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
use tether_stats::quantiles::QuantileEstimate;
use tether_stats::Estimate;

/// Confidence level of every interval the summaries print.
pub const CONFIDENCE: f64 = 0.95;
/// The quantiles summarised for each output.
pub const QUANTILES: [f64; 3] = [0.05, 0.5, 0.95];
/// BCa resamples and seed (deterministic).
const BCA_RESAMPLES: usize = 2000;
const BCA_SEED: u64 = 1;

/// A probability over a named population, with its interval and method.
#[derive(Debug, Clone, Serialize)]
pub struct Proportion {
    /// Cases with the event.
    pub count: u64,
    /// Estimate, interval, n (cases), confidence and method (`wilson`, or `rqmc_student_t`).
    #[serde(flatten)]
    pub estimate: Estimate,
    /// What the denominator is.
    pub population: String,
    /// Independent scramblings the RQMC interval is over (absent for other designs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub blocks: Option<usize>,
}

/// A proportion of `k` events in `n` cases with its Wilson interval (None when n = 0).
pub fn proportion(k: u64, n: u64, population: &str) -> Option<Proportion> {
    let estimate = tether_stats::proportions::wilson(k, n, CONFIDENCE).ok()?;
    Some(Proportion {
        count: k,
        estimate,
        population: population.to_string(),
        blocks: None,
    })
}

/// The fraction of `rows` with `event`, design-aware ([`intervals::proportion`]: Wilson, or
/// the RQMC interval over `blocks`); None when there are no rows (or a block is empty).
pub fn proportion_of(
    rows: &[usize],
    event: impl Fn(usize) -> bool,
    blocks: Option<&Blocks>,
    population: &str,
) -> Option<Proportion> {
    let count = rows.iter().filter(|&&r| event(r)).count() as u64;
    let estimate = intervals::proportion(rows, event, blocks, CONFIDENCE)
        .ok()
        .flatten()?;
    Some(Proportion {
        count,
        estimate,
        population: blocks.map_or_else(|| population.to_string(), |b| b.population(population)),
        blocks: blocks.map(|b| b.count),
    })
}

/// Statistics of one output over the cases where it has a value.
#[derive(Debug, Clone, Serialize)]
pub struct OutputStats {
    /// The cases the statistics are over.
    pub population: String,
    /// Values.
    pub n: usize,
    /// Mean with the Student t interval (n ≥ 2).
    pub mean: Option<Estimate>,
    /// Mean with the BCa bootstrap interval (`--bca`; n ≥ 3, non-constant data).
    pub mean_bca: Option<Estimate>,
    /// Sample standard deviation (n − 1).
    pub std: Option<f64>,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// p5, p50, p95 with order-statistic intervals (`interval` null: not attainable at this
    /// n; `min_n` says which n would do).
    pub quantiles: Vec<QuantileEstimate>,
    /// Independent scramblings the RQMC mean interval is over (absent for other designs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub blocks: Option<usize>,
}

/// Statistics of the values (None when there are none).
pub fn output_stats(values: &[f64], population: String, bca: bool) -> Option<OutputStats> {
    if values.is_empty() {
        return None;
    }
    let (_, var) = tether_stats::means::mean_variance(values);
    Some(OutputStats {
        population,
        n: values.len(),
        mean: tether_stats::means::student_t(values, CONFIDENCE).ok(),
        mean_bca: bca
            .then(|| {
                tether_stats::means::bca_mean(values, CONFIDENCE, BCA_RESAMPLES, BCA_SEED).ok()
            })
            .flatten(),
        std: (values.len() > 1).then(|| var.sqrt()),
        min: values.iter().copied().fold(f64::INFINITY, f64::min),
        max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        quantiles: QUANTILES
            .iter()
            .filter_map(|&p| tether_stats::quantiles::quantile_interval(values, p, CONFIDENCE).ok())
            .collect(),
        blocks: None,
    })
}

/// Summary of one group.
#[derive(Debug, Clone, Serialize)]
pub struct GroupSummary {
    /// Grouping keys and their values (bins as `[lo, hi)` labels; empty: the whole dataset).
    pub group: BTreeMap<String, serde_json::Value>,
    /// Cases in the group.
    pub cases: u64,
    /// Cases by outcome.
    pub outcomes: BTreeMap<String, u64>,
    /// P(outcome) for every outcome of the dataset, over all cases of the group.
    pub probabilities: BTreeMap<String, Proportion>,
    /// P(not completed): every outcome but `completed`, `failed` included.
    pub not_completed: Option<Proportion>,
    /// P(slack event) over all cases of the group.
    pub slack: Option<Proportion>,
    /// Statistics of each summarised output.
    pub outputs: BTreeMap<String, OutputStats>,
}

/// Population label of the probabilities.
pub const ALL_CASES: &str = "all cases of the group (failed counted as an outcome)";
const SLACK_POPULATION: &str =
    "all cases of the group (failed cases, which have no slack record, count as no slack)";

/// How to summarise: groups, bins, outputs, BCa.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// Grouping columns (already resolved to column names).
    pub by: Vec<String>,
    /// Binning of some of the grouping columns.
    pub bins: BTreeMap<String, Bins>,
    /// Outputs to summarise.
    pub outputs: Vec<String>,
    /// Add BCa intervals of the means.
    pub bca: bool,
}

/// Binning of a continuous key.
#[derive(Debug, Clone, PartialEq)]
pub enum Bins {
    /// N equal-width bins over the observed range.
    Count(usize),
    /// Explicit increasing edges (values outside go to the first/last bin's outside labels).
    Edges(Vec<f64>),
}

/// Summarises the rows `rows` (ascending) of the frame as one group; the intervals are
/// design-aware (RQMC over the scramblings when the dataset has several).
pub fn summarize_rows(
    t: &Frame,
    rows: &[usize],
    outputs: &[String],
    bca: bool,
) -> Result<GroupSummary> {
    let blocks = Blocks::of(t)?;
    let blocks = blocks.as_ref();
    let all_outcomes = t.outcomes();
    let outcome = t.outcome_of_rows();
    let mut counts: BTreeMap<String, u64> = all_outcomes.iter().map(|o| (o.clone(), 0)).collect();
    for &r in rows {
        *counts.entry(outcome[r].clone()).or_insert(0) += 1;
    }
    let probabilities = counts
        .keys()
        .filter_map(|o| {
            let p = proportion_of(rows, |r| outcome[r] == *o, blocks, ALL_CASES)?;
            Some((o.clone(), p))
        })
        .collect();
    let not_completed = proportion_of(rows, |r| outcome[r] != COMPLETED, blocks, ALL_CASES);
    let slack = t
        .get("slack")
        .and_then(|c| proportion_of(rows, |r| c[r] == Cell::B(true), blocks, SLACK_POPULATION));
    let group_outcomes: Vec<String> = rows.iter().map(|&r| outcome[r].clone()).collect();
    let mut stats = BTreeMap::new();
    for name in outputs {
        let col = t.output(name);
        let sub: Vec<Option<f64>> = rows.iter().map(|&r| col[r]).collect();
        let values: Vec<f64> = sub.iter().flatten().copied().collect();
        let pop = population(&group_outcomes, &sub, &all_outcomes);
        if let Some(mut s) = output_stats(&values, pop, bca) {
            if let Some(b) = blocks {
                s.mean = intervals::mean(rows, |r| col[r], Some(b), CONFIDENCE)
                    .ok()
                    .flatten();
                s.population = b.population(&s.population);
                s.blocks = Some(b.count);
            }
            stats.insert(name.clone(), s);
        }
    }
    Ok(GroupSummary {
        group: BTreeMap::new(),
        cases: rows.len() as u64,
        outcomes: counts,
        probabilities,
        not_completed,
        slack,
        outputs: stats,
    })
}

/// The whole frame as one group, summarising the headline outputs it has (the report's and
/// the history's summary).
pub fn headline_summary(t: &Frame) -> Result<GroupSummary> {
    let rows: Vec<usize> = (0..t.rows()).collect();
    let present = t.outputs();
    let headline: Vec<String> = HEADLINE_OUTPUTS
        .iter()
        .map(|s| s.to_string())
        .filter(|c| present.contains(c))
        .collect();
    summarize_rows(t, &rows, &headline, false)
}

/// Edges of a binned key over its values.
fn edges_of(bins: &Bins, values: &[f64], key: &str) -> Result<Vec<f64>> {
    match bins {
        Bins::Edges(e) => Ok(e.clone()),
        Bins::Count(n) => {
            let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(
                    InputError(format!("--bins {key}: the column has no numeric values")).into(),
                );
            }
            let w = if hi > lo { (hi - lo) / *n as f64 } else { 1.0 };
            Ok((0..=*n)
                .map(|i| {
                    if i == *n {
                        hi.max(lo + w)
                    } else {
                        lo + w * i as f64
                    }
                })
                .collect())
        }
    }
}

/// Bin index of `v` (0 = below the first edge, edges.len() = above the last; the last bin is
/// closed on the right) and its label.
fn bin_of(v: f64, edges: &[f64]) -> (usize, String) {
    let last = edges.len() - 1;
    if v < edges[0] {
        return (0, format!("< {}", edges[0]));
    }
    if v > edges[last] {
        return (edges.len(), format!("> {}", edges[last]));
    }
    let i = edges[1..].iter().position(|&e| v < e).unwrap_or(last - 1);
    let close = if i + 1 == last { "]" } else { ")" };
    (i + 1, format!("[{}, {}{close}", edges[i], edges[i + 1]))
}

/// Group value of one key for every row: (sort key, JSON label).
fn key_values(t: &Frame, key: &str, bins: Option<&Bins>) -> Result<Vec<(Cell, serde_json::Value)>> {
    let col = t.get(key).ok_or_else(|| {
        InputError(format!(
            "--by `{key}`: no such column; columns: {}",
            t.names().join(", ")
        ))
    })?;
    match bins {
        None => Ok(col.iter().map(|c| (c.clone(), cell_json(c))).collect()),
        Some(b) => {
            let reals: Vec<f64> = col.iter().filter_map(Cell::as_f64).collect();
            let edges = edges_of(b, &reals, key)?;
            Ok(col
                .iter()
                .map(|c| match c.as_f64() {
                    Some(v) => {
                        let (i, label) = bin_of(v, &edges);
                        (Cell::U(i as u64), label.into())
                    }
                    None => (Cell::Null, serde_json::Value::Null),
                })
                .collect())
        }
    }
}

/// Summaries of every group of the table.
pub fn summarize(t: &Frame, o: &Options) -> Result<Vec<GroupSummary>> {
    for k in o.bins.keys() {
        if !o.by.contains(k) {
            return Err(
                InputError(format!("--bins {k}: the key is not among the --by keys")).into(),
            );
        }
    }
    let keys: Vec<Vec<(Cell, serde_json::Value)>> =
        o.by.iter()
            .map(|k| key_values(t, k, o.bins.get(k)))
            .collect::<Result<_>>()?;
    let mut groups: BTreeMap<Vec<Cell>, Vec<usize>> = BTreeMap::new();
    for r in 0..t.rows() {
        groups
            .entry(keys.iter().map(|k| k[r].0.clone()).collect())
            .or_default()
            .push(r);
    }
    groups
        .into_values()
        .map(|rows| {
            let mut g = summarize_rows(t, &rows, &o.outputs, o.bca)?;
            g.group =
                o.by.iter()
                    .zip(&keys)
                    .map(|(k, v)| (k.clone(), v[rows[0]].1.clone()))
                    .collect();
            Ok(g)
        })
        .collect()
}

fn cell_json(c: &Cell) -> serde_json::Value {
    match c {
        Cell::Null => serde_json::Value::Null,
        Cell::U(v) => (*v).into(),
        Cell::I(v) => (*v).into(),
        Cell::F(b) => serde_json::Number::from_f64(f64::from_bits(*b))
            .map(serde_json::Value::Number)
            .unwrap_or(serde_json::Value::Null),
        Cell::B(v) => (*v).into(),
        Cell::S(s) => s.clone().into(),
    }
}

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Aligned text.
    Table,
    /// Comma-separated, one row per group and quantity.
    Csv,
    /// Structured, with provenance.
    Json,
    /// A Markdown table.
    Markdown,
}

/// One printed line of the flat formats.
struct FlatRow {
    group: String,
    quantity: String,
    estimate: String,
    lower: String,
    upper: String,
    n: String,
    method: String,
    population: String,
}

fn g6(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if (1e-3..1e6).contains(&x.abs()) {
        format!("{:.6}", x)
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("{x:.5e}")
    }
}

fn prop_row(group: &str, name: &str, p: &Proportion) -> FlatRow {
    FlatRow {
        group: group.into(),
        quantity: name.into(),
        estimate: format!(
            "{} of {} = {:.4}",
            p.count, p.estimate.n, p.estimate.estimate
        ),
        lower: g6(p.estimate.lower),
        upper: g6(p.estimate.upper),
        n: p.estimate.n.to_string(),
        method: p.estimate.method.into(),
        population: p.population.clone(),
    }
}

fn est_row(group: &str, name: &str, e: &Estimate, pop: &str) -> FlatRow {
    FlatRow {
        group: group.into(),
        quantity: name.into(),
        estimate: g6(e.estimate),
        lower: g6(e.lower),
        upper: g6(e.upper),
        n: e.n.to_string(),
        method: e.method.into(),
        population: pop.into(),
    }
}

fn quantile_row(group: &str, name: &str, q: &QuantileEstimate, pop: &str) -> FlatRow {
    let (lower, upper, method) = match &q.interval {
        Some(i) => (g6(i.lower), g6(i.upper), q.method.to_string()),
        None => (
            String::new(),
            String::new(),
            format!("{} (not attainable: needs n >= {})", q.method, q.min_n),
        ),
    };
    FlatRow {
        group: group.into(),
        quantity: format!("{name} p{}", (q.p * 100.0).round()),
        estimate: g6(q.estimate),
        lower,
        upper,
        n: q.n.to_string(),
        method,
        population: pop.into(),
    }
}

fn flat_rows(groups: &[GroupSummary]) -> Vec<FlatRow> {
    let mut out = Vec::new();
    for g in groups {
        let label = if g.group.is_empty() {
            "all".to_string()
        } else {
            g.group
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        for (o, p) in &g.probabilities {
            out.push(prop_row(&label, &format!("P({o})"), p));
        }
        if let Some(p) = &g.not_completed {
            out.push(prop_row(&label, "P(not completed)", p));
        }
        if let Some(p) = &g.slack {
            out.push(prop_row(&label, "P(slack)", p));
        }
        for (name, s) in &g.outputs {
            if let Some(m) = &s.mean {
                out.push(est_row(&label, &format!("{name} mean"), m, &s.population));
            }
            if let Some(m) = &s.mean_bca {
                out.push(est_row(&label, &format!("{name} mean"), m, &s.population));
            }
            for q in &s.quantiles {
                out.push(quantile_row(&label, name, q, &s.population));
            }
        }
    }
    out
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

const HEADER: [&str; 8] = [
    "group",
    "quantity",
    "estimate",
    "lower95",
    "upper95",
    "n",
    "method",
    "population",
];

fn fields(r: &FlatRow) -> [&str; 8] {
    [
        &r.group,
        &r.quantity,
        &r.estimate,
        &r.lower,
        &r.upper,
        &r.n,
        &r.method,
        &r.population,
    ]
}

/// Renders the groups as CSV.
pub fn to_csv(groups: &[GroupSummary]) -> String {
    let mut s = HEADER.join(",") + "\n";
    for r in flat_rows(groups) {
        s += &(fields(&r).map(csv_field).join(",") + "\n");
    }
    s
}

/// Renders the groups as a Markdown table.
pub fn to_markdown(groups: &[GroupSummary]) -> String {
    let mut s = format!(
        "| {} |\n|{}\n",
        HEADER.join(" | "),
        "---|".repeat(HEADER.len())
    );
    for r in flat_rows(groups) {
        s += &format!(
            "| {} |\n",
            fields(&r).map(|f| f.replace('|', "\\|")).join(" | ")
        );
    }
    s
}

/// Renders the groups as an HTML table (for the report).
pub fn to_html(groups: &[GroupSummary]) -> String {
    let esc = |s: &str| {
        s.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let mut s = String::from("<div class=\"wide\"><table class=\"summary\"><tr>");
    for h in HEADER {
        s += &format!("<th>{h}</th>");
    }
    s += "</tr>\n";
    for r in flat_rows(groups) {
        s += "<tr>";
        for f in fields(&r) {
            s += &format!("<td>{}</td>", esc(f));
        }
        s += "</tr>\n";
    }
    s + "</table></div>\n"
}

/// Renders the groups as aligned text, one block per group.
pub fn to_table(groups: &[GroupSummary]) -> String {
    let rows = flat_rows(groups);
    let w = |f: fn(&FlatRow) -> &str| rows.iter().map(|r| f(r).chars().count()).max().unwrap_or(0);
    let (wq, we) = (w(|r| &r.quantity), w(|r| &r.estimate));
    let mut s = String::new();
    let mut last = None;
    for r in &rows {
        if last != Some(&r.group) {
            s += &format!("\n[{}]\n", r.group);
            last = Some(&r.group);
        }
        let ci = if r.lower.is_empty() {
            "not attainable".to_string()
        } else {
            format!("[{}, {}]", r.lower, r.upper)
        };
        s += &format!(
            "  {:<wq$}  {:<we$}  95% {:<28} n {:<6} {} — {}\n",
            r.quantity, r.estimate, ci, r.n, r.method, r.population
        );
    }
    s
}

/// Parses `--bins KEY=N` or `--bins KEY=e0,e1,…` (key resolved to its column name).
pub fn parse_bins(spec: &str) -> Result<(String, Bins)> {
    let bad = |why: &str| {
        InputError(format!(
            "--bins {spec}: {why}; expected KEY=N (N ≥ 1 bins) or KEY=e0,e1,... (increasing edges)"
        ))
    };
    let (key, val) = spec.split_once('=').ok_or_else(|| bad("no `=`"))?;
    let key = resolve_key(key.trim());
    if !val.contains(',') {
        let n: usize = val.trim().parse().map_err(|_| bad("not a bin count"))?;
        if n == 0 || n > 10_000 {
            return Err(bad("bin count out of range").into());
        }
        return Ok((key, Bins::Count(n)));
    }
    let edges: Vec<f64> = val
        .split(',')
        .map(|e| e.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| bad("an edge is not a number"))?;
    if edges.len() < 2
        || edges.iter().any(|e| !e.is_finite())
        || edges.windows(2).any(|w| w[0] >= w[1])
    {
        return Err(bad("edges must be at least two finite, strictly increasing numbers").into());
    }
    Ok((key, Bins::Edges(edges)))
}

/// A `--by` key as a column name: dotted parameter keys become `a__b`.
pub fn resolve_key(k: &str) -> String {
    if k.contains('.') {
        column_name(k)
    } else {
        k.to_string()
    }
}

/// The `--by` keys as column names: `cell` expands to `cell_id` and the sweep axes; none
/// given: by cell when the study has several, else no grouping.
fn resolve_by(t: &Frame, by: &[String]) -> Vec<String> {
    let cell_keys = || -> Vec<String> {
        let mut v = vec!["cell_id".to_string()];
        if let Some(s) = &t.study {
            v.extend(s.axes().iter().map(|a| column_name(&a.0)));
        }
        v
    };
    if by.is_empty() {
        return match &t.study {
            Some(s) if s.cells() > 1 => cell_keys(),
            _ => Vec::new(),
        };
    }
    let mut out = Vec::new();
    for k in by.iter().flat_map(|k| k.split(',')).map(str::trim) {
        if k == "cell" || k == "cell_id" {
            out.extend(cell_keys());
        } else {
            out.push(resolve_key(k));
        }
    }
    out.dedup();
    out
}

/// Outputs to summarise: `all`, named ones, or (none given) the headline outputs present.
fn resolve_outputs(t: &Frame, names: &[String]) -> Result<Vec<String>> {
    let present = t.outputs();
    if names.iter().any(|n| n == "all") {
        return Ok(present);
    }
    if names.is_empty() {
        return Ok(HEADLINE_OUTPUTS
            .iter()
            .map(|s| s.to_string())
            .filter(|s| present.contains(s))
            .collect());
    }
    for n in names {
        if !present.contains(n) {
            return Err(InputError(format!(
                "--output `{n}`: not a real-valued output column; outputs: {}",
                present.join(", ")
            ))
            .into());
        }
    }
    Ok(names.to_vec())
}

/// `tether study summarize` arguments.
#[derive(Debug, clap::Args)]
pub struct SummarizeArgs {
    /// Dataset directory.
    pub dir: std::path::PathBuf,
    /// Summarize the finished parts of an incomplete dataset.
    #[arg(long)]
    pub allow_incomplete: bool,
    /// Group by columns (`cell`, a column name or a dotted parameter key); repeat or separate
    /// with commas for several keys. Default: by sweep cell.
    #[arg(long, value_name = "KEY")]
    pub by: Vec<String>,
    /// Bin a continuous --by key: `KEY=N` equal-width bins or `KEY=e0,e1,...` edges (repeatable).
    #[arg(long, value_name = "KEY=N|EDGES")]
    pub bins: Vec<String>,
    /// Output column to summarise (repeatable; `all` for every real-valued output); default
    /// the retrieval time and the total impulse.
    #[arg(long = "output", value_name = "COLUMN")]
    pub outputs: Vec<String>,
    /// Also give BCa bootstrap intervals of the means (for skewed outputs).
    #[arg(long)]
    pub bca: bool,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
    /// Same as `--format json`.
    #[arg(long)]
    pub json: bool,
}

/// The JSON document: provenance, grouping, the groups and (for designs whose intervals need
/// it) a note on what the intervals mean.
pub fn json_document(
    p: &Provenance,
    by: &[String],
    groups: &[GroupSummary],
    note: Option<&str>,
) -> serde_json::Value {
    let mut doc = serde_json::json!({
        "dataset": p.dataset,
        "study": p.study,
        "provenance": p,
        "confidence": CONFIDENCE,
        "by": by,
        "groups": groups,
    });
    if let Some(n) = note {
        doc["design_note"] = n.into();
    }
    doc
}

/// What the intervals of the frame's design mean ([`intervals::design_note`]).
pub fn design_note(t: &Frame) -> Result<Option<String>> {
    Ok(intervals::design_note(
        &t.provenance.design,
        Blocks::of(t)?.as_ref(),
    ))
}

/// `tether study summarize DIR …`.
pub fn run(a: &SummarizeArgs) -> Result<()> {
    let t = Frame::load_allowing(&a.dir, a.allow_incomplete)?;
    let by = resolve_by(&t, &a.by);
    let bins = a
        .bins
        .iter()
        .map(|b| parse_bins(b))
        .collect::<Result<BTreeMap<_, _>>>()?;
    let opts = Options {
        by: by.clone(),
        bins,
        outputs: resolve_outputs(&t, &a.outputs)?,
        bca: a.bca,
    };
    let groups = summarize(&t, &opts)?;
    let note = design_note(&t)?;
    let stopped = t.study.as_ref().and_then(|s| {
        let rec = super::stop::read_record(&super::layout::Layout::new(&a.dir), s);
        let rec = rec.ok().flatten();
        let complete = t.provenance.cases_total == Some(t.provenance.cases_on_disk);
        super::stop::describe(s, rec.as_ref(), complete).map(|text| (rec, text))
    });
    let format = if a.json { Format::Json } else { a.format };
    match format {
        Format::Json => {
            let mut doc = json_document(&t.provenance, &by, &groups, note.as_deref());
            if let Some((rec, text)) = &stopped {
                doc["stopped"] = serde_json::json!(rec);
                doc["stop"] = serde_json::json!(text);
            }
            crate::outln!("{}", serde_json::to_string_pretty(&doc)?)
        }
        Format::Csv => crate::out!("{}", to_csv(&groups)),
        Format::Markdown => crate::out!("{}", to_markdown(&groups)),
        Format::Table => {
            crate::outln!("{}", header_line(&a.dir, &t.provenance));
            if let Some((_, text)) = &stopped {
                crate::outln!("{text}");
            }
            crate::out!("{}", to_table(&groups));
            if let Some(n) = &note {
                crate::outln!("note: {n}");
            }
        }
    }
    Ok(())
}

/// The first line of the text output: the dataset, its study and provenance.
fn header_line(dir: &std::path::Path, p: &Provenance) -> String {
    format!(
        "{}: {} cases of study `{}`{} (design {}, seed {}, spec sha256 {:.12}, {})",
        dir.display(),
        p.cases_on_disk,
        p.study,
        p.cases_total
            .map(|n| format!(", {n} expected"))
            .unwrap_or_default(),
        p.design,
        p.seed,
        p.spec_sha256,
        p.engine.join(" | ")
    )
}

/// The distinct outcome names of several tables, `completed` first.
pub fn outcomes_of(tables: &[&Frame]) -> Vec<String> {
    order_outcomes(tables.iter().flat_map(|t| t.outcomes()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_parse_and_place_values() {
        let (k, b) = parse_bins("initial.alpha_rad=3").unwrap();
        assert_eq!(k, "initial__alpha_rad");
        assert_eq!(b, Bins::Count(3));
        let (_, b) = parse_bins("x=0,1,2").unwrap();
        assert_eq!(b, Bins::Edges(vec![0.0, 1.0, 2.0]));
        for bad in ["x", "x=0", "x=a", "x=2,1", "x=1,nan"] {
            assert!(parse_bins(bad).is_err(), "{bad}");
        }
        let e = [0.0, 1.0, 2.0];
        assert_eq!(bin_of(0.5, &e), (1, "[0, 1)".into()));
        assert_eq!(bin_of(1.0, &e), (2, "[1, 2]".into()));
        assert_eq!(bin_of(2.0, &e), (2, "[1, 2]".into()));
        assert_eq!(bin_of(-1.0, &e).0, 0);
        assert_eq!(bin_of(3.0, &e).0, 3);
        let edges = edges_of(&Bins::Count(4), &[0.0, 2.0, 4.0], "x").unwrap();
        assert_eq!(edges, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn zero_count_has_an_exact_zero_lower_bound() {
        // Wilson upper bound at k = 0: z²/(n + z²) (Wilson 1927, k = 0 case).
        let p = proportion(0, 20, ALL_CASES).unwrap();
        assert_eq!(p.estimate.lower, 0.0);
        let z: f64 = 1.959_963_984_540_054;
        assert!((p.estimate.upper - z * z / (20.0 + z * z)).abs() < 1e-12);
        assert_eq!(proportion(20, 20, ALL_CASES).unwrap().estimate.upper, 1.0);
        assert!(proportion(0, 0, ALL_CASES).is_none());
    }

    #[test]
    fn small_samples_say_the_tail_quantiles_are_not_attainable() {
        // 1 − 0.95¹⁶ − 0.05¹⁶ = 0.56 < 0.95: p5 and p95 have no 95 % interval at n = 16; the
        // least n with 1 − 0.95ⁿ − 0.05ⁿ ≥ 0.95 is 59.
        let v: Vec<f64> = (1..=16).map(f64::from).collect();
        let s = output_stats(&v, "all cases".into(), false).unwrap();
        assert!(s.quantiles[0].interval.is_none() && s.quantiles[2].interval.is_none());
        assert_eq!(s.quantiles[0].min_n, 59);
        assert!(s.quantiles[1].interval.is_some());
        assert_eq!(s.mean.unwrap().method, "student_t");
        let g = GroupSummary {
            group: BTreeMap::new(),
            cases: 16,
            outcomes: BTreeMap::new(),
            probabilities: BTreeMap::new(),
            not_completed: None,
            slack: None,
            outputs: [("x".to_string(), s)].into_iter().collect(),
        };
        let text = to_table(std::slice::from_ref(&g));
        assert!(text.contains("not attainable"), "{text}");
        let csv = to_csv(std::slice::from_ref(&g));
        assert!(csv.contains("needs n >= 59"), "{csv}");
        assert!(to_markdown(&[g]).starts_with("| group |"));
    }
}
