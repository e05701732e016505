//! A study dataset in memory, loaded in one place for every analysis command (`summarize`,
//! `compare`, `report`, the history, `rank`, `envelope`, `sensitivity`, the stopping rule):
//! verified first ([`super::integrity::open_verified`]), then the case rows of every finished
//! part sorted by `case_id`, column by column, with the study as run (`DIR/study.toml`, also as
//! a TOML table whose `[base.set]` is the full parameter tree) and the run's [`Provenance`].
//!
//! Views: column lookup by column name or dotted parameter key, reals (lenient) and numeric
//! (strict, flags as 0/1) columns, outputs with their completed-only rule, the outcomes
//! present, which columns are sampled inputs and outputs (all taken from the data, so columns
//! and outcome values added by the engine appear without changes here), and the rows of each
//! sweep cell in replicate order.

use super::dataset::{self, Cell};
pub use super::provenance::Provenance;
use super::provenance::{add_part_metadata, provenance, PartMetadata};
use super::spec::{column_name, Study};
use crate::InputError;
use anyhow::{Context, Result};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The outcome that counts as success; "not completed" is every other outcome, `failed` included.
pub const COMPLETED: &str = "completed";

/// Output columns that the headline statistics (summaries, history rows, report figures) are
/// about, when present in the dataset.
pub const HEADLINE_OUTPUTS: &[&str] = &["retrieval_time_s", "total_impulse_n_s"];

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

/// Identifier columns before the inputs.
const ID_COLUMNS: &[&str] = &["case_id", "cell_id", "replicate"];

/// A dataset's rows, column by column, sorted by `case_id`.
#[derive(Debug)]
pub struct Frame {
    /// The dataset directory (empty for frames built from columns).
    pub dir: PathBuf,
    names: Vec<String>,
    cols: Vec<Vec<Cell>>,
    rows: usize,
    /// Provenance of the run.
    pub provenance: Provenance,
    /// The study as run, when `DIR/study.toml` exists.
    pub study: Option<Study>,
    /// `DIR/study.toml` as a TOML table (its `[base.set]` is the full parameter tree).
    pub spec: Option<toml::Table>,
}

impl Frame {
    /// Loads every case row of the complete dataset in `dir`.
    pub fn load(dir: &Path) -> Result<Frame> {
        Frame::load_allowing(dir, false)
    }

    /// Loads every case row of the dataset in `dir` (a directory with
    /// `cases/part-*.parquet`) after checking it is consistent (checksums); an incomplete one
    /// only if `allow_incomplete` (its finished parts).
    pub fn load_allowing(dir: &Path, allow_incomplete: bool) -> Result<Frame> {
        // Foreign, duplicate, corrupt or missing parts are refused with a message naming the file.
        let verified = super::integrity::open_verified(dir, allow_incomplete)?;
        warn_incomplete(&verified);
        let no_cases = || -> anyhow::Error {
            InputError(format!(
                "{}: no cases/part-*.parquet: not a study dataset (or nothing finished yet)",
                dir.display()
            ))
            .into()
        };
        let parts = verified.case_files();
        if parts.is_empty() {
            return Err(no_cases());
        }
        let mut meta = PartMetadata::new();
        let (names, rows) = read_rows(&parts, &mut meta)?;
        if rows.is_empty() {
            return Err(no_cases());
        }
        let mut f = Frame::from_columns(names, transpose(rows));
        f.provenance = provenance(dir, &meta, Some(&verified.study), f.rows)?;
        f.spec = Some(spec_table(dir)?);
        f.study = Some(verified.study);
        f.dir = dir.to_path_buf();
        Ok(f)
    }

    /// Builds a frame from columns (tests, and the loader).
    pub fn from_columns(names: Vec<String>, cols: Vec<Vec<Cell>>) -> Frame {
        let rows = cols.first().map_or(0, Vec::len);
        Frame {
            dir: PathBuf::new(),
            names,
            cols,
            rows,
            provenance: Provenance::default(),
            study: None,
            spec: None,
        }
    }

    /// Appends one row (a cell per column, in column order), so a frame can grow as parts
    /// arrive instead of being rebuilt.
    pub fn push_row(&mut self, row: Vec<Cell>) {
        debug_assert_eq!(row.len(), self.cols.len());
        for (c, v) in self.cols.iter_mut().zip(row) {
            c.push(v);
        }
        self.rows += 1;
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Column names in file order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The column name of `name` (a column name or a dotted parameter key), if present.
    pub fn resolve(&self, name: &str) -> Option<String> {
        let c = if name.contains('.') {
            column_name(name)
        } else {
            name.to_string()
        };
        self.names.contains(&c).then_some(c)
    }

    /// The cells of a column (by name or dotted key), if it exists.
    pub fn get(&self, name: &str) -> Option<&[Cell]> {
        let c = self.resolve(name)?;
        let i = self.names.iter().position(|n| *n == c)?;
        Some(&self.cols[i])
    }

    /// The values of a column; an error listing the columns when it does not exist.
    pub fn column(&self, name: &str) -> Result<&[Cell]> {
        self.get(name).ok_or_else(|| {
            InputError(format!(
                "`{name}`: no such column; columns: {}",
                self.names.join(", ")
            ))
            .into()
        })
    }

    /// True when the column exists and holds only flags (and nulls).
    pub fn is_bool(&self, name: &str) -> bool {
        self.get(name)
            .is_some_and(|c| c.iter().all(|v| matches!(v, Cell::B(_) | Cell::Null)))
    }

    /// A numeric column (reals, integers or flags as 0/1); None for nulls; an error for a
    /// missing or non-numeric column.
    pub fn numeric(&self, name: &str) -> Result<Vec<Option<f64>>> {
        let col = self.column(name)?;
        col.iter()
            .map(|v| match v {
                Cell::Null => Ok(None),
                Cell::B(b) => Ok(Some(f64::from(u8::from(*b)))),
                other => other.as_f64().map(Some).ok_or_else(|| {
                    InputError(format!("`{name}` is not a numeric column (value {other})")).into()
                }),
            })
            .collect()
    }

    /// A column as reals, leniently: None for null or non-numeric cells, all None for a
    /// missing column.
    pub fn reals(&self, name: &str) -> Vec<Option<f64>> {
        match self.get(name) {
            Some(c) => c.iter().map(Cell::as_f64).collect(),
            None => vec![None; self.rows],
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
        match self.get("outcome") {
            Some(c) => c
                .iter()
                .map(|v| match v {
                    Cell::S(s) => s.clone(),
                    other => other.to_string(),
                })
                .collect(),
            None => vec![String::new(); self.rows],
        }
    }

    /// Distinct outcomes in the data: `completed` first, the rest in alphabetical order.
    pub fn outcomes(&self) -> Vec<String> {
        let present = self.get("outcome").map_or_else(BTreeSet::new, |c| {
            c.iter()
                .filter_map(|v| match v {
                    Cell::S(s) => Some(s.clone()),
                    _ => None,
                })
                .collect()
        });
        order_outcomes(present)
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
        let Some(c) = self.get(name) else {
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
        self.get(name).is_some_and(|c| c.iter().any(|v| *v != c[0]))
    }

    /// Row indices per sweep cell (`cell_id`), each sorted by `replicate`.
    pub fn cells(&self) -> Result<BTreeMap<u64, Vec<usize>>> {
        let cell = self.column("cell_id")?;
        let rep = self.column("replicate")?;
        let mut out: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
        for (i, c) in cell.iter().enumerate() {
            if let Cell::U(c) = c {
                out.entry(*c).or_default().push(i);
            }
        }
        for rows in out.values_mut() {
            rows.sort_by_key(|&i| rep[i].clone());
        }
        Ok(out)
    }

    /// The base value of a parameter key as run (`[base.set]` of `DIR/study.toml`).
    pub fn base_value(&self, key: &str) -> Option<&toml::Value> {
        let mut v = self.spec.as_ref()?.get("base")?.get("set")?;
        for part in key.split('.') {
            v = v.get(part)?;
        }
        Some(v)
    }
}

/// The row filter, confidence level and JSON switch of the commands that map or correlate
/// rows (`envelope`, `sensitivity`).
#[derive(Debug, Clone, clap::Args)]
pub struct RowArgs {
    /// Keep only rows with this event (e.g. one value of a swept key).
    #[arg(long, value_name = "EVENT")]
    pub filter: Option<String>,
    /// Confidence level of the intervals.
    #[arg(long, default_value_t = 0.95)]
    pub confidence: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

impl RowArgs {
    /// An error unless the confidence level is in (0, 1).
    pub fn check(&self) -> Result<()> {
        if self.confidence > 0.0 && self.confidence < 1.0 {
            return Ok(());
        }
        Err(InputError(format!(
            "--confidence {}: expected a level in (0, 1)",
            self.confidence
        ))
        .into())
    }

    /// The rows of `f` that pass `--filter` (every row without one); warnings of the event
    /// language go to `warn`.
    pub fn keep(&self, f: &Frame, warn: &mut Vec<String>) -> Result<Vec<bool>> {
        match &self.filter {
            Some(t) => super::expr::parse_event(t)?.mask(f, warn),
            None => Ok(vec![true; f.rows()]),
        }
    }
}

/// Warns on standard error when a verified dataset has parts missing (it was opened with
/// `--allow-incomplete`).
pub fn warn_incomplete(d: &super::integrity::VerifiedDataset) {
    if d.missing > 0 {
        eprintln!(
            "warning: {}: incomplete: {} of {} cases on disk ({} parts missing)",
            d.layout.root.display(),
            d.rows(),
            d.study.total(),
            d.missing
        );
    }
}

/// The column names and case rows (sorted) of the part files, adding their metadata to `meta`.
fn read_rows(
    parts: &[(u64, PathBuf)],
    meta: &mut PartMetadata,
) -> Result<(Vec<String>, Vec<Vec<Cell>>)> {
    let mut names: Vec<String> = Vec::new();
    let mut rows: Vec<Vec<Cell>> = Vec::new();
    for (_, path) in parts {
        add_part_metadata(path, meta)?;
        for b in dataset::read_file(path, None)? {
            let these = column_names(&b);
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
    Ok((names, rows))
}

/// The column names of a record batch, in schema order.
pub fn column_names(b: &arrow_array::RecordBatch) -> Vec<String> {
    b.schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .collect()
}

/// Rows to columns.
fn transpose(rows: Vec<Vec<Cell>>) -> Vec<Vec<Cell>> {
    let width = rows.first().map_or(0, Vec::len);
    let mut cols: Vec<Vec<Cell>> = vec![Vec::with_capacity(rows.len()); width];
    for row in rows {
        for (c, v) in cols.iter_mut().zip(row) {
            c.push(v);
        }
    }
    cols
}

/// `DIR/study.toml` as a TOML table.
fn spec_table(dir: &Path) -> Result<toml::Table> {
    let path = dir.join("study.toml");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    toml::from_str::<toml::Table>(&text).with_context(|| format!("{}: not TOML", path.display()))
}

/// `completed` first, then the other outcomes in alphabetical order.
pub fn order_outcomes(set: BTreeSet<String>) -> Vec<String> {
    let mut v: Vec<String> = set.into_iter().collect();
    v.sort_by_key(|o| (o != COMPLETED, o.clone()));
    v
}

/// The values of `column` over the rows where `keep` is true and the value exists.
pub fn values_where(col: &[Option<f64>], keep: impl Fn(usize) -> bool) -> Vec<f64> {
    col.iter()
        .enumerate()
        .filter(|(i, _)| keep(*i))
        .filter_map(|(_, v)| *v)
        .collect()
}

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

/// The SI unit of a column from its suffix (`_n_s` → N·s, `_m_per_s` → m/s, …); empty when
/// dimensionless or unknown.
pub fn unit_of(column: &str) -> &'static str {
    const SUFFIXES: &[(&str, &str)] = &[
        ("_m_per_s", "m/s"),
        ("_rad_per_s", "rad/s"),
        ("_kg_per_m", "kg/m"),
        ("_m3_per_s2", "m³/s²"),
        ("_per_s", "1/s"),
        ("_n_s", "N·s"),
        ("_pa_s", "Pa·s"),
        ("_kg_m2", "kg·m²"),
        ("_pa", "Pa"),
        ("_rad", "rad"),
        ("_kg", "kg"),
        ("_m", "m"),
        ("_s", "s"),
        ("_n", "N"),
    ];
    SUFFIXES
        .iter()
        .find(|(s, _)| column.ends_with(s))
        .map_or("", |(_, u)| u)
}

/// `column [unit]` (or just the column when dimensionless), for axis labels and headers.
pub fn labelled(column: &str) -> String {
    match unit_of(column) {
        "" => column.to_string(),
        u => format!("{column} [{u}]"),
    }
}

/// A cell value as a short display string (reals in shortest round-trip form).
pub fn show(v: &Cell) -> String {
    match v {
        Cell::F(b) => format!("{}", f64::from_bits(*b)),
        Cell::S(s) => s.clone(),
        other => other.to_string(),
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

    #[test]
    fn units_follow_the_suffix_convention() {
        assert_eq!(unit_of("total_impulse_n_s"), "N·s");
        assert_eq!(unit_of("retrieval_time_s"), "s");
        assert_eq!(unit_of("control__retrieval_rate_per_s"), "1/s");
        assert_eq!(unit_of("tether__damping_pa_s"), "Pa·s");
        assert_eq!(unit_of("tether__elastic_modulus_pa"), "Pa");
        assert_eq!(unit_of("min_tension_n"), "N");
        assert_eq!(unit_of("environment__density_scale"), "");
        assert_eq!(labelled("initial__alpha_rad"), "initial__alpha_rad [rad]");
    }

    #[test]
    fn columns_by_name_or_key_and_cells_in_replicate_order() {
        let f = Frame::from_columns(
            vec![
                "cell_id".into(),
                "replicate".into(),
                "initial__alpha_rad".into(),
            ],
            vec![
                vec![Cell::U(1), Cell::U(0), Cell::U(1)],
                vec![Cell::U(1), Cell::U(0), Cell::U(0)],
                vec![
                    Cell::F(0.5f64.to_bits()),
                    Cell::Null,
                    Cell::F(2.0f64.to_bits()),
                ],
            ],
        );
        assert_eq!(
            f.numeric("initial.alpha_rad").unwrap(),
            vec![Some(0.5), None, Some(2.0)]
        );
        assert!(f.column("nope").is_err());
        let cells = f.cells().unwrap();
        assert_eq!(cells[&1], vec![2, 0]);
        assert_eq!(cells[&0], vec![1]);
    }
}
