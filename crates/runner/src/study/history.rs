//! The nightly layout of `tether study run --history DIR`:
//!
//! ```text
//! DIR/2026-12-15/            one dataset per run, named by its UTC start date
//! DIR/2026-12-15T031502Z/    (a second run the same day: date and time)
//! DIR/<run>/compare.json     the comparison with the previous run (study compare --json)
//! DIR/<run>/report/          the HTML report, with the previous run's distributions
//! DIR/history.parquet        one row per run: provenance, verdict and headline statistics
//! DIR/tolerances.toml        optional: the gate's tolerances (docs/nightly.md)
//! ```
//!
//! The previous run is the latest (by name, which sorts by time) other subdirectory holding a
//! complete dataset. The history file is rewritten with the new row appended and renamed into
//! place, so a reader sees either the old or the new file, never a partial one.

use super::compare::{self, Tolerances};
use super::dataset;
use super::exec::utc;
use super::frame::{Frame, HEADLINE_OUTPUTS};
use super::html;
use super::summarize::{self, Proportion};
use crate::InputError;
use anyhow::{Context, Result};
use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::SystemTime;

/// File name of the history table.
pub const HISTORY_FILE: &str = "history.parquet";
/// Optional tolerance file of a history directory.
pub const TOLERANCES_FILE: &str = "tolerances.toml";

/// A fresh run directory under `history`: `YYYY-MM-DD`, or with the time when taken.
pub fn new_run_dir(history: &Path) -> Result<PathBuf> {
    std::fs::create_dir_all(history)
        .with_context(|| format!("{}: cannot create", history.display()))?;
    let now = utc(SystemTime::now());
    let date = &now[..10];
    let time: String = now
        .chars()
        .filter(|c| c.is_ascii_digit() || *c == 'T' || *c == 'Z')
        .collect();
    let stamp = format!("{date}{}", &time[8..]);
    let candidates = [date.to_string(), stamp.clone()].into_iter();
    for name in candidates.chain((2..100).map(|k| format!("{stamp}-{k:02}"))) {
        let dir = history.join(&name);
        if !dir.exists() {
            return Ok(dir);
        }
    }
    Err(InputError(format!(
        "{}: too many runs started this second",
        history.display()
    ))
    .into())
}

/// The latest complete run under `history` other than `current`.
pub fn previous_run(history: &Path, current: &Path) -> Result<Option<PathBuf>> {
    let mut runs: Vec<PathBuf> = std::fs::read_dir(history)
        .with_context(|| format!("{}: cannot list", history.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir() && p.file_name() != current.file_name())
        .filter(|p| p.join("cases").is_dir() && is_complete(&p.join("manifest.json")))
        .collect();
    runs.sort();
    Ok(runs.pop())
}

/// True when the manifest says the run completed.
fn is_complete(manifest: &Path) -> bool {
    std::fs::read_to_string(manifest)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| v["status"] == "complete")
}

fn prop_cols(name: &str, p: Option<&Proportion>) -> Vec<(String, Option<f64>)> {
    let e = p.map(|p| p.estimate);
    vec![
        (format!("p_{name}"), e.map(|e| e.estimate)),
        (format!("p_{name}_lower95"), e.map(|e| e.lower)),
        (format!("p_{name}_upper95"), e.map(|e| e.upper)),
    ]
}

/// A history row: text columns, the case count and real columns.
type HistoryRow = (
    Vec<(String, Option<String>)>,
    Vec<(String, Option<f64>)>,
    u64,
);

/// The history row of a run: text columns and real columns.
fn history_row(t: &Frame, run: &str, baseline: Option<&str>, verdict: &str) -> Result<HistoryRow> {
    let p = &t.provenance;
    let g = summarize::headline_summary(t)?;
    let text = vec![
        ("run".to_string(), Some(run.to_string())),
        ("started_utc".into(), p.started_utc.clone()),
        ("finished_utc".into(), p.finished_utc.clone()),
        ("study".into(), Some(p.study.clone())),
        ("engine".into(), Some(p.engine.join(" | "))),
        ("git_revision".into(), Some(p.git_revision.join(" | "))),
        ("spec_sha256".into(), Some(p.spec_sha256.clone())),
        ("seed".into(), Some(p.seed.clone())),
        ("design".into(), Some(p.design.clone())),
        ("baseline".into(), baseline.map(String::from)),
        ("verdict".into(), Some(verdict.to_string())),
        (
            "outcome_counts_json".into(),
            Some(serde_json::to_string(&g.outcomes)?),
        ),
    ];
    let mut reals = prop_cols("not_completed", g.not_completed.as_ref());
    reals.extend(prop_cols("slack", g.slack.as_ref()));
    for c in HEADLINE_OUTPUTS {
        let s = g.outputs.get(*c);
        let m = s.and_then(|s| s.mean);
        let q = |i: usize| s.and_then(|s| s.quantiles.get(i)).map(|q| q.estimate);
        reals.push((format!("{c}_mean"), m.map(|m| m.estimate)));
        reals.push((format!("{c}_mean_lower95"), m.map(|m| m.lower)));
        reals.push((format!("{c}_mean_upper95"), m.map(|m| m.upper)));
        for (i, p) in summarize::QUANTILES.iter().enumerate() {
            reals.push((format!("{c}_p{}", (p * 100.0).round()), q(i)));
        }
    }
    Ok((text, reals, t.rows() as u64))
}

/// Appends one row to `DIR/history.parquet` (rewritten and renamed into place).
fn append_history(history: &Path, row: HistoryRow) -> Result<()> {
    let (text, reals, cases) = row;
    let mut fields: Vec<Field> = text
        .iter()
        .map(|(n, _)| Field::new(n, DataType::Utf8, true))
        .collect();
    fields.push(Field::new("cases", DataType::UInt64, false));
    fields.extend(
        reals
            .iter()
            .map(|(n, _)| Field::new(n, DataType::Float64, true)),
    );
    let schema = Arc::new(Schema::new(fields));
    let mut cols: Vec<ArrayRef> = text
        .into_iter()
        .map(|(_, v)| Arc::new(StringArray::from(vec![v])) as ArrayRef)
        .collect();
    cols.push(Arc::new(UInt64Array::from(vec![cases])));
    cols.extend(
        reals
            .into_iter()
            .map(|(_, v)| Arc::new(Float64Array::from(vec![v])) as ArrayRef),
    );
    let new = RecordBatch::try_new(schema.clone(), cols)?;
    let path = history.join(HISTORY_FILE);
    let mut batches = if path.exists() {
        dataset::read_file(&path, None)?
    } else {
        Vec::new()
    };
    if let Some(b) = batches
        .iter()
        .find(|b| b.schema().fields() != schema.fields())
    {
        return Err(InputError(format!(
            "{}: its columns ({}) are not this version's; move it aside to start a new history",
            path.display(),
            b.schema()
                .fields()
                .iter()
                .map(|f| f.name().as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ))
        .into());
    }
    batches.push(new);
    let mut buf = Vec::new();
    let props = crate::traj_io::writer_properties(&[("tether.engine".into(), dataset::engine())]);
    let mut w = parquet::arrow::ArrowWriter::try_new(&mut buf, schema, Some(props))?;
    for b in &batches {
        w.write(b)?;
    }
    w.close()?;
    crate::atomic::write_atomic(&path, &buf)
}

/// After a run into `run_dir` under `history`: compare with the previous run, write the
/// comparison and the report, append the history row. Returns true on a regression.
pub fn record(history: &Path, run_dir: &Path, quiet: bool) -> Result<bool> {
    let cand = Frame::load(run_dir)?;
    let tol_path = history.join(TOLERANCES_FILE);
    let tol = if tol_path.exists() {
        Tolerances::from_file(&tol_path)?
    } else {
        Tolerances::default()
    };
    let previous = previous_run(history, run_dir)?;
    let mut verdict = "first run".to_string();
    let mut regressed = false;
    if let Some(prev) = &previous {
        let base = compare::load(prev)?;
        let c = compare::compare_tables(&base, &cand, &tol)?;
        regressed = c.regressed();
        verdict = if c.rows.as_ref().is_some_and(|r| r.bit_identical) {
            "bit-identical".into()
        } else if regressed {
            format!("regression: {}", c.regressions.join("; "))
        } else {
            "no regression".into()
        };
        std::fs::write(run_dir.join(html::COMPARE_FILE), html::comparison_json(&c)?)
            .with_context(|| format!("{}: cannot write the comparison", run_dir.display()))?;
        if !quiet {
            crate::out!("\n{}", compare::to_text(&c));
        }
    }
    let page = html::write_report(run_dir, &run_dir.join("report"), None)?;
    let name = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default()
    };
    let base_name = previous.as_deref().map(name);
    append_history(
        history,
        history_row(&cand, &name(run_dir), base_name.as_deref(), &verdict)?,
    )?;
    if !quiet {
        crate::outln!("  report: {}", page.display());
        crate::outln!(
            "  history: {} ({verdict})",
            history.join(HISTORY_FILE).display()
        );
    }
    Ok(regressed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_directories_sort_by_time() {
        let d = tempfile::tempdir().unwrap();
        let a = new_run_dir(d.path()).unwrap();
        assert_eq!(a.file_name().unwrap().len(), 10, "{a:?}");
        std::fs::create_dir(&a).unwrap();
        let b = new_run_dir(d.path()).unwrap();
        assert!(b.file_name() > a.file_name(), "{a:?} {b:?}");
        std::fs::create_dir(&b).unwrap();
        let c = new_run_dir(d.path()).unwrap();
        assert!(c.file_name() > b.file_name(), "{b:?} {c:?}");
    }
}
