//! A study dataset loaded once, column by column, for the commands that analyse it
//! (`summarize`, `compare`, `report`, the history): the case rows sorted by `case_id`, the
//! provenance of the run (part-file metadata, `study.toml`, the manifests), and which columns
//! are sampled inputs, numeric outputs and outcomes — all taken from the data, so columns and
//! outcome values added by the engine appear without changes here.
//!
//! This is the one place where these commands read a dataset directory: it goes through
//! [`dataset::list_parts`] and [`dataset::read_file`].

use super::dataset::{self, Cell};
use super::exec::existing_study;
use super::manifest::Manifest;
use super::spec::Study;
use crate::InputError;
use anyhow::{Context, Result};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The outcome that counts as success; "not completed" is every other outcome, `failed` included.
pub const COMPLETED: &str = "completed";

/// Output columns that the headline statistics (summaries, history rows, report figures) are
/// about, when present in the dataset.
pub const HEADLINE_OUTPUTS: &[&str] = &["retrieval_time_s", "total_impulse_n_s"];

/// Identifier columns before the inputs.
const ID_COLUMNS: &[&str] = &["case_id", "cell_id", "replicate"];

/// Where a run came from: one value per field, or every distinct value when parts disagree.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Provenance {
    /// Dataset directory.
    pub dataset: String,
    /// Study name.
    pub study: String,
    /// Engine name and version (`tether 0.1.0`); several when parts were written by different builds.
    pub engine: Vec<String>,
    /// Git revision(s) of the build(s) that wrote the parts.
    pub git_revision: Vec<String>,
    /// SHA-256 of the canonical spec.
    pub spec_sha256: String,
    /// Study seed.
    pub seed: String,
    /// Design name.
    pub design: String,
    /// Cases the spec defines.
    pub cases_total: Option<u64>,
    /// Case rows on disk.
    pub cases_on_disk: u64,
    /// Manifest status (`complete`, `interrupted`, …; several for shards).
    pub status: Vec<String>,
    /// First start time of the run (UTC).
    pub started_utc: Option<String>,
    /// Last finish time of the run (UTC).
    pub finished_utc: Option<String>,
}

/// A dataset in memory: columns of cells, rows sorted by case id.
#[derive(Debug)]
pub struct Table {
    /// The dataset directory.
    pub dir: PathBuf,
    /// Column names in schema order.
    pub names: Vec<String>,
    cols: Vec<Vec<Cell>>,
    /// Provenance of the run.
    pub provenance: Provenance,
    /// The spec as run (`study.toml`), when readable.
    pub study: Option<Study>,
}

impl Table {
    /// Loads every case row of the complete dataset in `dir`.
    pub fn load(dir: &Path) -> Result<Table> {
        Table::load_allowing(dir, false)
    }

    /// Loads every case row of the dataset in `dir`; an incomplete one only if
    /// `allow_incomplete` (its finished parts).
    pub fn load_allowing(dir: &Path, allow_incomplete: bool) -> Result<Table> {
        // Every reader verifies the dataset first: foreign, duplicate, corrupt or missing parts
        // are refused with a message naming the file.
        super::integrity::open_verified(dir, allow_incomplete)?;
        let parts = dataset::list_parts(&dir.join("cases"))?;
        if parts.is_empty() {
            return Err(InputError(format!(
                "{}: no cases/part-*.parquet: not a study dataset (or nothing finished yet)",
                dir.display()
            ))
            .into());
        }
        let mut names: Vec<String> = Vec::new();
        let mut rows: Vec<Vec<Cell>> = Vec::new();
        let mut meta: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (_, path) in &parts {
            for (k, v) in part_metadata(path)? {
                meta.entry(k).or_default().insert(v);
            }
            for b in dataset::read_file(path, None)? {
                let these: Vec<String> = b
                    .schema()
                    .fields()
                    .iter()
                    .map(|f| f.name().clone())
                    .collect();
                if names.is_empty() {
                    names = these;
                } else if names != these {
                    return Err(InputError(format!(
                        "{}: columns differ from the other parts",
                        path.display()
                    ))
                    .into());
                }
                rows.extend(dataset::batch_rows(&b));
            }
        }
        rows.sort();
        let mut cols: Vec<Vec<Cell>> = vec![Vec::with_capacity(rows.len()); names.len()];
        for r in rows {
            for (c, v) in cols.iter_mut().zip(r) {
                c.push(v);
            }
        }
        let study = existing_study(dir).ok().flatten();
        let provenance = provenance(dir, &meta, study.as_ref(), cols.first().map_or(0, Vec::len))?;
        Ok(Table {
            dir: dir.to_path_buf(),
            names,
            cols,
            provenance,
            study,
        })
    }

    /// Number of case rows.
    pub fn len(&self) -> usize {
        self.cols.first().map_or(0, Vec::len)
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The cells of a column.
    pub fn column(&self, name: &str) -> Option<&[Cell]> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(&self.cols[i])
    }

    /// A column as reals (None for null or non-numeric cells).
    pub fn reals(&self, name: &str) -> Vec<Option<f64>> {
        match self.column(name) {
            Some(c) => c.iter().map(Cell::as_f64).collect(),
            None => vec![None; self.len()],
        }
    }

    /// An output column as the analysis commands use it: the column's values, except that the
    /// outputs in [`COMPLETED_ONLY`] count only for completed cases.
    pub fn output(&self, name: &str) -> Vec<Option<f64>> {
        let col = self.reals(name);
        if !COMPLETED_ONLY.contains(&name) {
            return col;
        }
        col.into_iter()
            .zip(self.outcome_of_rows())
            .map(|(v, o)| if o == COMPLETED { v } else { None })
            .collect()
    }

    /// The outcome of every row.
    pub fn outcome_of_rows(&self) -> Vec<String> {
        match self.column("outcome") {
            Some(c) => c
                .iter()
                .map(|v| match v {
                    Cell::S(s) => s.clone(),
                    other => other.to_string(),
                })
                .collect(),
            None => vec![String::new(); self.len()],
        }
    }

    /// Distinct outcomes in the data: `completed` first, the rest in alphabetical order.
    pub fn outcomes(&self) -> Vec<String> {
        order_outcomes(self.outcome_of_rows().into_iter().collect())
    }

    /// Input columns (between the identifiers and `outcome`) whose values vary and are numeric.
    pub fn sampled_inputs(&self) -> Vec<String> {
        let end = self.names.iter().position(|n| n == "outcome").unwrap_or(0);
        self.names[..end]
            .iter()
            .filter(|n| !ID_COLUMNS.contains(&n.as_str()))
            .filter(|n| self.is_real(n) && self.varies(n))
            .cloned()
            .collect()
    }

    /// Real-valued output columns (after `outcome`) with at least one value.
    pub fn outputs(&self) -> Vec<String> {
        let start = self
            .names
            .iter()
            .position(|n| n == "outcome")
            .map_or(self.names.len(), |i| i + 1);
        self.names[start..]
            .iter()
            .filter(|n| self.is_real(n))
            .cloned()
            .collect()
    }

    /// True when every non-null cell of the column is a real and there is one.
    fn is_real(&self, name: &str) -> bool {
        let Some(c) = self.column(name) else {
            return false;
        };
        let mut any = false;
        for v in c {
            match v {
                Cell::F(_) => any = true,
                Cell::Null => {}
                _ => return false,
            }
        }
        any
    }

    fn varies(&self, name: &str) -> bool {
        self.column(name)
            .is_some_and(|c| c.iter().any(|v| *v != c[0]))
    }
}

/// `completed` first, then the other outcomes in alphabetical order.
pub fn order_outcomes(set: BTreeSet<String>) -> Vec<String> {
    let mut v: Vec<String> = set.into_iter().collect();
    v.sort_by_key(|o| (o != COMPLETED, o.clone()));
    v
}

/// The `tether.*` key-value metadata of a part file.
fn part_metadata(path: &Path) -> Result<Vec<(String, String)>> {
    let f =
        std::fs::File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
    let b = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .with_context(|| format!("{}: not a Parquet file", path.display()))?;
    Ok(b.metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .filter(|e| e.key.starts_with("tether.") && e.key != "tether.study_toml")
                .filter(|e| e.key != "tether.part" && e.key != "tether.case_ids")
                .filter_map(|e| Some((e.key.clone(), e.value.clone()?)))
                .collect()
        })
        .unwrap_or_default())
}

/// The manifest of a dataset directory (`manifest.json`; none while a first run is going on).
fn manifests(dir: &Path) -> Result<Vec<Manifest>> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Ok(out);
    };
    let mut paths: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .map(|n| n.to_string_lossy())
                .is_some_and(|n| n.starts_with("manifest") && n.ends_with(".json"))
        })
        .collect();
    paths.sort();
    for p in paths {
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("{}: cannot read", p.display()))?;
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| InputError(format!("{}: not a tether manifest: {e}", p.display())))?;
        out.push(m);
    }
    Ok(out)
}

fn provenance(
    dir: &Path,
    meta: &BTreeMap<String, BTreeSet<String>>,
    study: Option<&Study>,
    rows: usize,
) -> Result<Provenance> {
    let all = |k: &str| -> Vec<String> {
        meta.get(k)
            .map(|s| s.iter().cloned().collect())
            .unwrap_or_default()
    };
    let one = |k: &str| all(k).join(" | ");
    let ms = manifests(dir)?;
    Ok(Provenance {
        dataset: dir.display().to_string(),
        study: one("tether.study"),
        engine: all("tether.engine"),
        git_revision: all("tether.git_revision"),
        spec_sha256: one("tether.spec_sha256"),
        seed: one("tether.seed"),
        design: one("tether.design"),
        cases_total: study.map(|s| s.total()),
        cases_on_disk: rows as u64,
        status: ms
            .iter()
            .map(|m| m.status.clone())
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect(),
        started_utc: ms
            .iter()
            .flat_map(|m| m.runs.iter().map(|r| r.started_utc.clone()))
            .min(),
        finished_utc: ms
            .iter()
            .flat_map(|m| m.runs.iter().map(|r| r.finished_utc.clone()))
            .max(),
    })
}

/// The values of `column` over the rows where `keep` is true and the value exists.
pub fn values_where(col: &[Option<f64>], keep: impl Fn(usize) -> bool) -> Vec<f64> {
    col.iter()
        .enumerate()
        .filter(|(i, _)| keep(*i))
        .filter_map(|(_, v)| *v)
        .collect()
}

/// Outputs whose statistics are over completed cases only: a case that ended early (slack,
/// wrap-up, tether end, ...) has a partial impulse and no retrieval time, and mixing them in would
/// understate both. Every other output is over the cases that have a value.
pub const COMPLETED_ONLY: &[&str] = &[
    "retrieval_time_s",
    "total_impulse_n_s",
    "impulse_inplane_n_s",
    "impulse_outofplane_n_s",
    "impulse_axial_n_s",
];

/// Which outcomes have a value in a column: the population an output's statistics are over,
/// described for reports ("all cases", "completed cases only", "cases with outcome a, b").
pub fn population(outcomes: &[String], col: &[Option<f64>], all_outcomes: &[String]) -> String {
    let with: BTreeSet<&str> = outcomes
        .iter()
        .zip(col)
        .filter(|(_, v)| v.is_some())
        .map(|(o, _)| o.as_str())
        .collect();
    let missing = col.iter().filter(|v| v.is_none()).count();
    if missing == 0 {
        "all cases".into()
    } else if with.len() == 1 && with.contains(COMPLETED) {
        format!("completed cases only ({missing} other cases have no value)")
    } else {
        let names: Vec<&str> = all_outcomes
            .iter()
            .map(String::as_str)
            .filter(|o| with.contains(o))
            .collect();
        format!(
            "cases with a value: outcome {} ({missing} cases without)",
            names.join(", ")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outcomes_put_completed_first() {
        let set: BTreeSet<String> = ["timeout", "completed", "failed", "slack"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        assert_eq!(
            order_outcomes(set),
            vec!["completed", "failed", "slack", "timeout"]
        );
    }

    #[test]
    fn population_names_the_outcomes_with_values() {
        let o: Vec<String> = ["completed", "failed", "timeout"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        assert_eq!(population(&o, &[Some(1.0); 3], &o), "all cases");
        assert!(population(&o, &[Some(1.0), None, None], &o).starts_with("completed cases only"));
        assert_eq!(
            population(&o, &[Some(1.0), None, Some(2.0)], &o),
            "cases with a value: outcome completed, timeout (1 cases without)"
        );
    }
}
