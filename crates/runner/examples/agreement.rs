//! Outcome agreement of two solver settings over the same dispersed study: runs the first
//! `--cases` cases of a study spec twice, once with each list of `--a` / `--b` parameter
//! overrides (`key=value`, e.g. `solver.method=exprk43`, `solver.rtol=1e-12`), and prints how
//! many cases end with a different outcome and, over the cases that agree, the largest relative
//! difference of the retrieval (or slack) time and of the total impulse. A method change that
//! looks fine on the paper presets can still flip branched outcomes (slack or not, brake or not)
//! far from nominal; this counts them.
//!
//! ```sh
//! cargo run --release -p tether-runner --example agreement -- studies/robustness.toml \
//!     --cases 1000 --a solver.rtol=1e-6 --b solver.rtol=1e-12 [--json]
//! ```
//!
//! With `--row LABEL k=v,k=v` (repeatable) instead of `--a`, the reference `--b` is run once
//! and a Markdown table compares every row with it, with each row's right-hand-side
//! evaluations over the cases and their ratio to the first row's (docs/model.md §7 is
//! generated this way).

use anyhow::{bail, Context, Result};
use rayon::prelude::*;
use std::path::Path;
use tether_runner::study::exec::{run_case, CaseResult};
use tether_runner::study::spec::Study;

struct Args {
    spec: String,
    cases: u64,
    a: Vec<(String, String)>,
    b: Vec<(String, String)>,
    rows: Vec<(String, Vec<(String, String)>)>,
    json: bool,
}

fn parse_args() -> Result<Args> {
    let mut it = std::env::args().skip(1);
    let mut args = Args {
        spec: String::new(),
        cases: 1000,
        a: Vec::new(),
        b: Vec::new(),
        rows: Vec::new(),
        json: false,
    };
    while let Some(w) = it.next() {
        match w.as_str() {
            "--cases" => args.cases = it.next().context("--cases N")?.parse()?,
            "--a" | "--b" => {
                let kv = it.next().with_context(|| format!("{w} key=value"))?;
                let (k, v) = kv
                    .split_once('=')
                    .with_context(|| format!("{w} {kv}: expected key=value"))?;
                let side = if w == "--a" { &mut args.a } else { &mut args.b };
                side.push((k.trim().to_string(), v.trim().to_string()));
            }
            "--row" => {
                let label = it.next().context("--row LABEL k=v,k=v")?;
                let list = it.next().context("--row LABEL k=v,k=v")?;
                let mut kvs = Vec::new();
                for kv in list.split(',').filter(|kv| !kv.trim().is_empty()) {
                    let (k, v) = kv
                        .split_once('=')
                        .with_context(|| format!("--row {label}: {kv}: expected key=value"))?;
                    kvs.push((k.trim().to_string(), v.trim().to_string()));
                }
                args.rows.push((label, kvs));
            }
            "--json" => args.json = true,
            s if args.spec.is_empty() && !s.starts_with("--") => args.spec = s.to_string(),
            s => bail!("unknown argument {s}"),
        }
    }
    if args.spec.is_empty() {
        bail!("usage: agreement SPEC [--cases N] [--a key=value]... [--b key=value]... [--json]");
    }
    Ok(args)
}

/// The spec with `overrides` added to its `[base.set]` table (a TOML value where it parses as
/// one, else a string: `solver.method=exprk43`).
fn study_with(spec: &str, overrides: &[(String, String)]) -> Result<Study> {
    let text = std::fs::read_to_string(spec).with_context(|| format!("{spec}: cannot read"))?;
    let mut doc: toml::Table = toml::from_str(&text).with_context(|| format!("{spec}: TOML"))?;
    let base = doc
        .entry("base")
        .or_insert_with(|| toml::Value::Table(Default::default()))
        .as_table_mut()
        .context("[base] is not a table")?;
    let set = base
        .entry("set")
        .or_insert_with(|| toml::Value::Table(Default::default()))
        .as_table_mut()
        .context("[base.set] is not a table")?;
    for (k, v) in overrides {
        let value = toml::from_str::<toml::Table>(&format!("v = {v}"))
            .ok()
            .and_then(|t| t.get("v").cloned())
            .unwrap_or_else(|| toml::Value::String(v.clone()));
        set.insert(k.clone(), value);
    }
    let path = Path::new(spec);
    Study::from_text(
        &toml::to_string(&doc)?,
        spec,
        path.parent(),
        &path
            .file_stem()
            .map_or("study".into(), |s| s.to_string_lossy().to_string()),
    )
}

fn run_all(study: &Study, n: u64) -> Vec<CaseResult> {
    (0..n)
        .into_par_iter()
        .map(|i| run_case(study, i, false))
        .collect()
}

/// The relative difference the counts of differing cases are taken at (the accuracy the
/// performance work asks for).
const OVER: f64 = 1e-4;

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / b.abs().max(1e-300)
    }
}

/// How one setting's cases compare with the reference's.
struct Agreement {
    differ: Vec<(u64, &'static str, &'static str)>,
    compared: u64,
    d_time: f64,
    worst_time: u64,
    d_impulse: f64,
    worst_impulse: u64,
    over_time: u64,
    over_impulse: u64,
    /// Right-hand-side evaluations of the setting over all its cases.
    rhs_evals: u64,
}

fn compare(ra: &[CaseResult], rb: &[CaseResult]) -> Agreement {
    let mut g = Agreement {
        differ: Vec::new(),
        compared: 0,
        d_time: 0.0,
        worst_time: 0,
        d_impulse: 0.0,
        worst_impulse: 0,
        over_time: 0,
        over_impulse: 0,
        rhs_evals: 0,
    };
    for (x, y) in ra.iter().zip(rb) {
        g.rhs_evals += x.row.summary.as_ref().map_or(0, |s| s.rhs_evals);
        let (oa, ob) = (x.row.outcome(), y.row.outcome());
        if oa != ob {
            g.differ.push((x.row.case_id, oa, ob));
            continue;
        }
        let (Some(p), Some(q)) = (&x.row.summary, &y.row.summary) else {
            continue;
        };
        g.compared += 1;
        let time = |s: &tether_core::Summary| s.retrieval_time_s.or(s.slack_time_s);
        let id = x.row.case_id;
        if let (Some(t1), Some(t2)) = (time(p), time(q)) {
            let d = rel(t1, t2);
            g.over_time += u64::from(d > OVER);
            if d > g.d_time {
                (g.d_time, g.worst_time) = (d, id);
            }
        }
        let d = rel(p.total_impulse_n_s, q.total_impulse_n_s);
        g.over_impulse += u64::from(d > OVER);
        if d > g.d_impulse {
            (g.d_impulse, g.worst_impulse) = (d, id);
        }
    }
    g
}

fn side(o: &[(String, String)]) -> String {
    o.iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The Markdown table of `--row` settings against the reference.
fn table(args: &Args) -> Result<()> {
    let sb = study_with(&args.spec, &args.b)?;
    let n = args.cases.min(sb.total());
    let rb = run_all(&sb, n);
    println!("| setting | RHS evaluations | ratio to the first row | outcomes changed | cases off by > 1e-4 in time / impulse | largest time difference | largest impulse difference |");
    println!("|---|---|---|---|---|---|---|");
    let mut first = None;
    for (label, kvs) in &args.rows {
        let sa = study_with(&args.spec, kvs)?;
        let g = compare(&run_all(&sa, n), &rb);
        let base = *first.get_or_insert(g.rhs_evals);
        println!(
            "| {label} | {} | {:.2} | {} | {} / {} | {:.1e} (case {}) | {:.1e} (case {}) |",
            g.rhs_evals,
            base as f64 / g.rhs_evals.max(1) as f64,
            g.differ.len(),
            g.over_time,
            g.over_impulse,
            g.d_time,
            g.worst_time,
            g.d_impulse,
            g.worst_impulse
        );
    }
    Ok(())
}

fn main() -> Result<()> {
    let args = parse_args()?;
    if !args.rows.is_empty() {
        return table(&args);
    }
    let (sa, sb) = (
        study_with(&args.spec, &args.a)?,
        study_with(&args.spec, &args.b)?,
    );
    let n = args.cases.min(sa.total());
    let g = compare(&run_all(&sa, n), &run_all(&sb, n));
    if args.json {
        let ids: Vec<u64> = g.differ.iter().map(|d| d.0).collect();
        println!(
            "{}",
            serde_json::json!({
                "spec": args.spec, "cases": n, "a": side(&args.a), "b": side(&args.b),
                "outcome_disagreements": g.differ.len(), "disagreeing_case_ids": ids,
                "agreeing_compared": g.compared,
                "max_rel_diff_time": g.d_time, "max_rel_diff_impulse": g.d_impulse,
                "worst_case_time": g.worst_time, "worst_case_impulse": g.worst_impulse,
                "cases_over_1e-4_time": g.over_time, "cases_over_1e-4_impulse": g.over_impulse,
                "rhs_evals": g.rhs_evals,
            })
        );
    } else {
        println!(
            "{n} cases of {}: a = [{}], b = [{}]",
            args.spec,
            side(&args.a),
            side(&args.b)
        );
        println!("outcome disagreements: {}", g.differ.len());
        for (id, oa, ob) in &g.differ {
            println!("  case {id}: {oa} vs {ob}");
        }
        println!(
            "over {} agreeing cases: max relative difference {:.2e} in retrieval/slack time (case {}), {:.2e} in total impulse (case {})",
            g.compared, g.d_time, g.worst_time, g.d_impulse, g.worst_impulse
        );
        println!(
            "cases differing by more than {OVER:.0e}: {} in time, {} in total impulse; {} RHS evaluations in a",
            g.over_time, g.over_impulse, g.rhs_evals
        );
    }
    Ok(())
}
