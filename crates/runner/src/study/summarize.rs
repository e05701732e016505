//! `tether study summarize`: counts by outcome, the slack and completion probabilities with
//! Wilson 95% score intervals, and mean (normal 95% interval), standard deviation and
//! p5/p50/p95 (distribution-free order-statistic 95% intervals) of the retrieval time and the
//! total impulse — over the whole dataset, per sweep cell, or per value of any column.
//!
//! Reads only the columns it needs, part by part. Every statistic names its population
//! (`over`): probabilities are over the cases that started (rows whose `slack` is not null); the
//! retrieval time and the total impulse are over the completed cases (an impulse of a case that
//! ended early is not a cost of a retrieval).

use super::dataset::{self, Cell};
use super::exec::existing_study;
use super::spec::column_name;
use crate::InputError;
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;
use tether_core::Outcome;

/// z of a two-sided 95% interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// Wilson score interval of k successes in n trials.
pub fn wilson(k: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let center = (p + z2 / (2.0 * n)) / denom;
    let half = z / denom * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((center - half).max(0.0), (center + half).min(1.0))
}

/// A proportion with its interval.
#[derive(Debug, Clone, Serialize)]
pub struct Proportion {
    /// The population, e.g. "all 512 started cases".
    pub over: String,
    /// Successes.
    pub count: u64,
    /// Trials.
    pub n: u64,
    /// count / n (null when n = 0).
    pub p: Option<f64>,
    /// Wilson 95% interval.
    pub wilson95: [f64; 2],
}

fn proportion(k: u64, n: u64, over: String) -> Proportion {
    let (lo, hi) = wilson(k, n, Z95);
    Proportion {
        over,
        count: k,
        n,
        p: (n > 0).then(|| k as f64 / n as f64),
        wilson95: [lo, hi],
    }
}

/// A quantile with its interval.
#[derive(Debug, Clone, Serialize)]
pub struct Quantile {
    /// Estimate (linear interpolation between order statistics, "type 7").
    pub value: f64,
    /// Order-statistic 95% interval [x_(l), x_(u)] with l, u = n·q ∓ z·√(n·q·(1−q)).
    pub ci95: [f64; 2],
}

/// Statistics of one output over a named population.
#[derive(Debug, Clone, Serialize)]
pub struct Labelled {
    /// The population, e.g. "493 completed cases".
    pub over: String,
    /// The statistics.
    #[serde(flatten)]
    pub stats: Stats,
}

/// Statistics of one output.
#[derive(Debug, Clone, Serialize)]
pub struct Stats {
    /// Values.
    pub n: u64,
    /// Mean.
    pub mean: f64,
    /// Normal 95% interval of the mean, mean ± z·s/√n.
    pub mean_ci95: [f64; 2],
    /// Sample standard deviation.
    pub std: f64,
    /// 5th percentile.
    pub p5: Quantile,
    /// Median.
    pub p50: Quantile,
    /// 95th percentile.
    pub p95: Quantile,
}

fn quantile(sorted: &[f64], q: f64) -> Quantile {
    let n = sorted.len();
    let h = (n - 1) as f64 * q;
    let (i, f) = (h.floor() as usize, h - h.floor());
    let value = if i + 1 < n {
        sorted[i] + f * (sorted[i + 1] - sorted[i])
    } else {
        sorted[n - 1]
    };
    let nf = n as f64;
    let s = Z95 * (nf * q * (1.0 - q)).sqrt();
    let lo = ((nf * q - s).floor() as i64).clamp(1, n as i64) as usize;
    let hi = ((nf * q + s).ceil() as i64 + 1).clamp(1, n as i64) as usize;
    Quantile {
        value,
        ci95: [sorted[lo - 1], sorted[hi - 1]],
    }
}

/// Statistics of the values (None when empty).
pub fn stats(values: &mut [f64]) -> Option<Stats> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = if values.len() > 1 {
        values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    let std = var.sqrt();
    let half = Z95 * std / n.sqrt();
    Some(Stats {
        n: values.len() as u64,
        mean,
        mean_ci95: [mean - half, mean + half],
        std,
        p5: quantile(values, 0.05),
        p50: quantile(values, 0.5),
        p95: quantile(values, 0.95),
    })
}

/// Summary of one group.
#[derive(Debug, Clone, Serialize)]
pub struct GroupSummary {
    /// Grouping column values (empty: the whole dataset).
    pub group: BTreeMap<String, serde_json::Value>,
    /// Rows.
    pub cases: u64,
    /// Rows by outcome.
    pub outcomes: BTreeMap<String, u64>,
    /// Slack probability.
    pub slack: Proportion,
    /// Completion probability.
    pub completed: Proportion,
    /// Retrieval time of completed cases [s].
    pub retrieval_time_s: Option<Labelled>,
    /// Total impulse of completed cases [N·s].
    pub total_impulse_n_s: Option<Labelled>,
}

#[derive(Default)]
struct Acc {
    label: BTreeMap<String, serde_json::Value>,
    n: u64,
    outcomes: BTreeMap<String, u64>,
    started: u64,
    slack: u64,
    completed: u64,
    rt: Vec<f64>,
    imp: Vec<f64>,
}

fn json(c: &Cell) -> serde_json::Value {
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

/// Summarizes the dataset in `dir`, grouped by the columns `by` (empty: no grouping).
pub fn summarize_dir(dir: &Path, by: &[String]) -> Result<Vec<GroupSummary>> {
    let parts = dataset::list_parts(&dir.join("cases"))?;
    if parts.is_empty() {
        return Err(InputError(format!(
            "{}: no cases/part-*.parquet: not a study dataset (or nothing finished yet)",
            dir.display()
        ))
        .into());
    }
    let schema_names: Vec<String> = match dataset::read_file(&parts[0].1, None)?.first() {
        Some(b) => b
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect(),
        None => Vec::new(),
    };
    for b in by {
        if !schema_names.contains(b) {
            return Err(InputError(format!(
                "--by `{b}`: no such column; columns: {}",
                schema_names.join(", ")
            ))
            .into());
        }
    }
    let fixed = ["outcome", "slack", "retrieval_time_s", "total_impulse_n_s"];
    let mut cols: Vec<&str> = fixed.to_vec();
    cols.extend(by.iter().map(|s| s.as_str()));
    let mut groups: BTreeMap<Vec<Cell>, Acc> = BTreeMap::new();
    for (_, path) in &parts {
        for b in dataset::read_file(path, Some(&cols))? {
            let schema = b.schema();
            let idx = |name: &str| schema.index_of(name).ok();
            let (io, is, ir, ii) = (
                idx("outcome"),
                idx("slack"),
                idx("retrieval_time_s"),
                idx("total_impulse_n_s"),
            );
            let ib: Vec<Option<usize>> = by.iter().map(|n| idx(n)).collect();
            for r in 0..b.num_rows() {
                let get = |i: Option<usize>| {
                    i.map(|i| dataset::cell(b.column(i).as_ref(), r))
                        .unwrap_or(Cell::Null)
                };
                let key: Vec<Cell> = ib.iter().map(|i| get(*i)).collect();
                let acc = groups.entry(key.clone()).or_default();
                if acc.n == 0 {
                    acc.label = by.iter().cloned().zip(key.iter().map(json)).collect();
                }
                acc.n += 1;
                let outcome = match get(io) {
                    Cell::S(s) => s,
                    other => other.to_string(),
                };
                let completed = outcome == Outcome::Completed.as_str();
                acc.completed += u64::from(completed);
                *acc.outcomes.entry(outcome).or_insert(0) += 1;
                if let Cell::B(s) = get(is) {
                    acc.started += 1;
                    acc.slack += u64::from(s);
                }
                if let Some(v) = get(ir).as_f64() {
                    acc.rt.push(v);
                }
                if let (true, Some(v)) = (completed, get(ii).as_f64()) {
                    acc.imp.push(v);
                }
            }
        }
    }
    Ok(groups
        .into_values()
        .map(|mut a| {
            let started = format!("all {} started cases", a.started);
            let completed = format!("{} completed cases", a.completed);
            let label = |s: Option<Stats>| {
                s.map(|stats| Labelled {
                    over: completed.clone(),
                    stats,
                })
            };
            GroupSummary {
                slack: proportion(a.slack, a.started, started.clone()),
                completed: proportion(a.completed, a.started, started),
                retrieval_time_s: label(stats(&mut a.rt)),
                total_impulse_n_s: label(stats(&mut a.imp)),
                group: a.label,
                cases: a.n,
                outcomes: a.outcomes,
            }
        })
        .collect())
}

fn fmt_stats(name: &str, s: &Option<Labelled>) -> String {
    match s {
        None => format!("  {name:<18} - (no completed case)\n"),
        Some(Labelled { over, stats: s }) => format!(
            "  {name:<18} over {over}: n {}, mean {:.6e} [{:.6e}, {:.6e}], std {:.4e}\n  {:<18} p5 {:.6e} [{:.6e}, {:.6e}], p50 {:.6e} [{:.6e}, {:.6e}], p95 {:.6e} [{:.6e}, {:.6e}]\n",
            s.n, s.mean, s.mean_ci95[0], s.mean_ci95[1], s.std, "", s.p5.value, s.p5.ci95[0], s.p5.ci95[1], s.p50.value, s.p50.ci95[0], s.p50.ci95[1], s.p95.value, s.p95.ci95[0], s.p95.ci95[1]
        ),
    }
}

fn fmt_prop(name: &str, p: &Proportion) -> String {
    match p.p {
        None => format!("  {name:<18} -\n"),
        Some(v) => format!(
            "  {name:<18} {} of {} = {v:.4} (Wilson 95% [{:.4}, {:.4}]) over {}\n",
            p.count, p.n, p.wilson95[0], p.wilson95[1], p.over
        ),
    }
}

/// `tether study summarize DIR [--by KEY] [--json]`.
pub fn run(dir: &Path, by: Option<&str>, as_json: bool) -> Result<()> {
    let study = existing_study(dir).ok().flatten();
    let by: Vec<String> = match by {
        Some("cell") | Some("cell_id") => {
            let mut v = vec!["cell_id".to_string()];
            if let Some(s) = &study {
                v.extend(s.axes().iter().map(|a| column_name(&a.0)));
            }
            v
        }
        Some(k) => vec![if k.contains('.') {
            column_name(k)
        } else {
            k.to_string()
        }],
        None => match &study {
            Some(s) if s.cells() > 1 => std::iter::once("cell_id".to_string())
                .chain(s.axes().iter().map(|a| column_name(&a.0)))
                .collect(),
            _ => Vec::new(),
        },
    };
    let groups = summarize_dir(dir, &by)?;
    if as_json {
        let v = serde_json::json!({
            "dataset": dir.display().to_string(),
            "study": study.as_ref().map(|s| s.name().to_string()),
            "by": by,
            "groups": groups,
        });
        crate::outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let total: u64 = groups.iter().map(|g| g.cases).sum();
    crate::outln!(
        "{}: {} cases{}",
        dir.display(),
        total,
        study
            .as_ref()
            .map(|s| format!(" of study `{}` ({} expected)", s.name(), s.total()))
            .unwrap_or_default()
    );
    for g in &groups {
        if !g.group.is_empty() {
            let label: Vec<String> = g.group.iter().map(|(k, v)| format!("{k} = {v}")).collect();
            crate::outln!("\n[{}]", label.join(", "));
        }
        // In the taxonomy's order, then anything unknown (a dataset of another version).
        let known = Outcome::ALL.iter().map(|o| o.as_str());
        let oc: Vec<String> = known
            .filter_map(|k| g.outcomes.get(k).map(|v| format!("{k} {v}")))
            .chain(
                g.outcomes
                    .iter()
                    .filter(|(k, _)| !Outcome::ALL.iter().any(|o| o.as_str() == k.as_str()))
                    .map(|(k, v)| format!("{k} {v}")),
            )
            .collect();
        crate::out!(
            "  {:<18} {} ({})\n{}{}{}{}",
            "cases",
            g.cases,
            oc.join(", "),
            fmt_prop("P(slack)", &g.slack),
            fmt_prop("P(completed)", &g.completed),
            fmt_stats("retrieval_time_s", &g.retrieval_time_s),
            fmt_stats("total_impulse_n_s", &g.total_impulse_n_s)
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_known_values() {
        let (lo, hi) = wilson(10, 100, Z95);
        assert!(
            (lo - 0.05523).abs() < 1e-4 && (hi - 0.17437).abs() < 1e-4,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson(0, 20, Z95);
        assert_eq!(lo, 0.0);
        assert!((hi - Z95 * Z95 / (20.0 + Z95 * Z95)).abs() < 1e-12);
    }

    #[test]
    fn quantiles_and_intervals() {
        let mut v: Vec<f64> = (1..=100).map(f64::from).collect();
        let s = stats(&mut v).unwrap();
        assert_eq!(s.mean, 50.5);
        assert!((s.p50.value - 50.5).abs() < 1e-12);
        assert!(s.p50.ci95[0] <= 50.5 && s.p50.ci95[1] >= 50.5);
        assert!(s.p95.ci95[0] <= s.p95.value && s.p95.value <= s.p95.ci95[1]);
    }
}
