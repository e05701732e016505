//! The dataset directory: the row schema of `cases/part-*.parquet`, building a part's record
//! batch from finished cases, the long-format `trajectories/part-*.parquet`, and reading a
//! dataset back through one panic-guarded Parquet decode. Files are published by
//! `layout::publish` (under `.tmp/`, then `crate::atomic::write_via`).
//!
//! Layout of `DIR/`: `study.toml` (canonical spec as run), `manifest.json` (or
//! `manifest-shard-I-of-N.json`), `cases/part-NNNNNN.parquet` (part p holds case ids
//! p·k … p·k+k−1 in order, one row group, zstd), `trajectories/part-NNNNNN.parquet` (retained
//! cases of the same part), `.tmp/` (in-flight files).

use super::spec::{Study, ValueKind};
use anyhow::{Context, Result};
use arrow_array::builder::{BooleanBuilder, Float64Builder, StringBuilder, UInt64Builder};
use arrow_array::{
    new_null_array, Array, ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch,
    StringArray, UInt32Array, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::{ArrowWriter, ProjectionMask};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tether_core::{Outcome, Summary, Trajectory};

/// How a result column is read from a finished case.
#[derive(Clone, Copy)]
pub enum Getter {
    /// Text from the row (null when None).
    Text(fn(&CaseRow) -> Option<&str>),
    /// A flag of the summary (null when the case did not start).
    Flag(fn(&Summary) -> bool),
    /// A real of the summary (null when None, not finite, or the case did not start).
    Real(fn(&Summary) -> Option<f64>),
    /// A count of the summary (null when the case did not start).
    Count(fn(&Summary) -> u64),
}

impl Getter {
    /// Arrow type of the column.
    pub fn data_type(&self) -> DataType {
        match self {
            Getter::Text(_) => DataType::Utf8,
            Getter::Flag(_) => DataType::Boolean,
            Getter::Real(_) => DataType::Float64,
            Getter::Count(_) => DataType::UInt64,
        }
    }
}

/// One result column: its name and how it is read (all nullable except `outcome`).
#[derive(Clone, Copy)]
pub struct OutputColumn {
    /// Column name (SI unit suffix).
    pub name: &'static str,
    /// Reader.
    pub get: Getter,
}

const fn col(name: &'static str, get: Getter) -> OutputColumn {
    OutputColumn { name, get }
}

/// The result columns after the inputs, in order: the one table the schema and the batches are
/// built from. Which of them are null for each outcome: `tether_core::OUTCOMES`.
pub const OUTPUT_COLUMNS: &[OutputColumn] = &[
    col("outcome", Getter::Text(|r| Some(r.outcome()))),
    col("slack", Getter::Flag(|s| s.slack_time_s.is_some())),
    col("slack_time_s", Getter::Real(|s| s.slack_time_s)),
    col("slack_length_m", Getter::Real(|s| s.slack_length_m)),
    col("retrieval_time_s", Getter::Real(|s| s.retrieval_time_s)),
    col("end_time_s", Getter::Real(|s| Some(s.end_time_s))),
    col("final_length_m", Getter::Real(|s| Some(s.final_length_m))),
    col(
        "total_impulse_n_s",
        Getter::Real(|s| Some(s.total_impulse_n_s)),
    ),
    col(
        "impulse_inplane_n_s",
        Getter::Real(|s| Some(s.impulse_inplane_n_s)),
    ),
    col(
        "impulse_outofplane_n_s",
        Getter::Real(|s| Some(s.impulse_outofplane_n_s)),
    ),
    col(
        "impulse_axial_n_s",
        Getter::Real(|s| Some(s.impulse_axial_n_s)),
    ),
    col("min_tension_n", Getter::Real(|s| Some(s.min_tension_n))),
    col("max_tension_n", Getter::Real(|s| Some(s.max_tension_n))),
    col(
        "max_abs_alpha_rad",
        Getter::Real(|s| Some(s.max_abs_alpha_rad)),
    ),
    col(
        "max_abs_beta_rad",
        Getter::Real(|s| Some(s.max_abs_beta_rad)),
    ),
    col("max_length_m", Getter::Real(|s| Some(s.max_length_m))),
    col(
        "min_satellite_altitude_m",
        Getter::Real(|s| Some(s.min_satellite_altitude_m)),
    ),
    col("tether_end_count", Getter::Count(|s| s.tether_end_count)),
    col("first_tether_end_s", Getter::Real(|s| s.first_tether_end_s)),
    col(
        "first_fire_inplane_s",
        Getter::Real(|s| s.first_fire_inplane_s),
    ),
    col(
        "first_fire_outofplane_s",
        Getter::Real(|s| s.first_fire_outofplane_s),
    ),
    col("first_fire_axial_s", Getter::Real(|s| s.first_fire_axial_s)),
    col("axial_on_length_m", Getter::Real(|s| s.axial_on_length_m)),
    col("steps", Getter::Count(|s| s.steps)),
    col("rejected_steps", Getter::Count(|s| s.rejected_steps)),
    col("rhs_evals", Getter::Count(|s| s.rhs_evals)),
    col("error", Getter::Text(|r| r.error.as_deref())),
];

/// One finished case.
#[derive(Debug, Clone)]
pub struct CaseRow {
    /// Case id.
    pub case_id: u64,
    /// Sweep cell.
    pub cell: u64,
    /// Replicate.
    pub replicate: u64,
    /// Applied input values (the study's input columns).
    pub values: Vec<toml::Value>,
    /// The run's summary (None when the case could not start or panicked).
    pub summary: Option<Summary>,
    /// Error text of a failed case.
    pub error: Option<String>,
}

impl CaseRow {
    /// Outcome name.
    pub fn outcome(&self) -> &'static str {
        self.summary
            .as_ref()
            .map_or(Outcome::Failed.as_str(), |s| s.outcome.as_str())
    }
    /// True for a failed case.
    pub fn failed(&self) -> bool {
        self.outcome() == Outcome::Failed.as_str()
    }
    /// True for a completed retrieval.
    pub fn completed(&self) -> bool {
        self.summary
            .as_ref()
            .is_some_and(|s| s.outcome == Outcome::Completed)
    }
    /// True when the tension went slack.
    pub fn slack(&self) -> bool {
        self.summary
            .as_ref()
            .is_some_and(|s| s.slack_time_s.is_some())
    }
}

fn input_type(k: ValueKind) -> DataType {
    match k {
        ValueKind::Float => DataType::Float64,
        ValueKind::Int => DataType::Int64,
        ValueKind::Bool => DataType::Boolean,
        ValueKind::Str => DataType::Utf8,
    }
}

/// Column of a Sobol' study with `scramblings` = K > 1, after `replicate`: which of the K
/// independent scramblings (0 … K−1) the row's point belongs to (absent for every other study).
pub const SCRAMBLING: &str = "scrambling";

/// Arrow schema of the case rows of a study.
pub fn cases_schema(study: &Study) -> Arc<Schema> {
    let mut f = vec![
        Field::new("case_id", DataType::UInt64, false),
        Field::new("cell_id", DataType::UInt64, false),
        Field::new("replicate", DataType::UInt64, false),
    ];
    if study.scramblings() > 1 {
        f.push(Field::new(SCRAMBLING, DataType::UInt32, false));
    }
    for c in study.inputs() {
        f.push(Field::new(&c.column, input_type(c.kind), false));
    }
    for c in OUTPUT_COLUMNS {
        f.push(Field::new(c.name, c.get.data_type(), c.name != "outcome"));
    }
    Arc::new(Schema::new(f))
}

fn fin(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// The rows (in the order given) as one record batch.
pub fn cases_batch(study: &Study, rows: &[&CaseRow]) -> Result<RecordBatch> {
    let mut cols: Vec<ArrayRef> = vec![
        Arc::new(UInt64Array::from_iter_values(
            rows.iter().map(|r| r.case_id),
        )),
        Arc::new(UInt64Array::from_iter_values(rows.iter().map(|r| r.cell))),
        Arc::new(UInt64Array::from_iter_values(
            rows.iter().map(|r| r.replicate),
        )),
    ];
    if study.scramblings() > 1 {
        cols.push(Arc::new(UInt32Array::from_iter_values(
            rows.iter().map(|r| study.scrambling_of(r.replicate)),
        )));
    }
    for (i, c) in study.inputs().iter().enumerate() {
        let vals = rows.iter().map(|r| &r.values[i]);
        let a: ArrayRef = match c.kind {
            ValueKind::Float => Arc::new(Float64Array::from_iter_values(
                vals.map(|v| v.as_float().unwrap_or(f64::NAN)),
            )),
            ValueKind::Int => Arc::new(Int64Array::from_iter_values(
                vals.map(|v| v.as_integer().unwrap_or(0)),
            )),
            ValueKind::Bool => Arc::new(BooleanArray::from(
                vals.map(|v| v.as_bool().unwrap_or(false))
                    .collect::<Vec<_>>(),
            )),
            ValueKind::Str => Arc::new(StringArray::from_iter_values(
                vals.map(|v| v.as_str().unwrap_or("").to_string()),
            )),
        };
        cols.push(a);
    }
    for c in OUTPUT_COLUMNS {
        cols.push(output_array(c.get, rows));
    }
    Ok(RecordBatch::try_new(cases_schema(study), cols)?)
}

/// The column of one getter over the rows.
fn output_array(get: Getter, rows: &[&CaseRow]) -> ArrayRef {
    match get {
        Getter::Text(g) => {
            let mut b = StringBuilder::new();
            for r in rows {
                b.append_option(g(r));
            }
            Arc::new(b.finish())
        }
        Getter::Flag(g) => {
            let mut b = BooleanBuilder::with_capacity(rows.len());
            for r in rows {
                b.append_option(r.summary.as_ref().map(g));
            }
            Arc::new(b.finish())
        }
        Getter::Real(g) => {
            let mut b = Float64Builder::with_capacity(rows.len());
            for r in rows {
                b.append_option(r.summary.as_ref().and_then(g).and_then(fin));
            }
            Arc::new(b.finish())
        }
        Getter::Count(g) => {
            let mut b = UInt64Builder::with_capacity(rows.len());
            for r in rows {
                b.append_option(r.summary.as_ref().map(g));
            }
            Arc::new(b.finish())
        }
    }
}

/// Trajectory schema of a study: `case_id`, `kind`, the numeric columns, `q1_m`… up to the
/// study's largest mode count (null for cases with fewer modes).
pub fn trajectory_batch(study: &Study, trajs: &[(u64, Trajectory)]) -> Result<Option<RecordBatch>> {
    if trajs.is_empty() {
        return Ok(None);
    }
    let max = study
        .max_modes()
        .max(trajs.iter().map(|t| t.1.nu).max().unwrap_or(0));
    let base_names: Vec<String> =
        trajs[0].1.names[..trajs[0].1.names.len() - trajs[0].1.nu].to_vec();
    let mut fields = vec![
        Field::new("case_id", DataType::UInt64, false),
        Field::new("kind", DataType::Utf8, false),
    ];
    for n in &base_names {
        fields.push(Field::new(n, DataType::Float64, false));
    }
    for i in 0..max {
        fields.push(Field::new(format!("q{}_m", i + 1), DataType::Float64, true));
    }
    let schema = Arc::new(Schema::new(fields));
    let mut batches = Vec::new();
    for (id, t) in trajs {
        let b = crate::traj_io::to_batch(t, Some(*id))?;
        let mut cols: Vec<ArrayRef> = b.columns()[..2 + base_names.len()].to_vec();
        for i in 0..max {
            if i < t.nu {
                cols.push(b.column(2 + base_names.len() + i).clone());
            } else {
                cols.push(new_null_array(&DataType::Float64, t.len()));
            }
        }
        batches.push(RecordBatch::try_new(schema.clone(), cols)?);
    }
    Ok(Some(arrow_select_concat(&schema, &batches)?))
}

fn arrow_select_concat(schema: &Arc<Schema>, batches: &[RecordBatch]) -> Result<RecordBatch> {
    // Concatenate column by column through Float64/UInt64/String builders (arrow-select is not a dependency).
    let n: usize = batches.iter().map(|b| b.num_rows()).sum();
    let mut cols: Vec<ArrayRef> = Vec::new();
    for (c, f) in schema.fields().iter().enumerate() {
        let a: ArrayRef = match f.data_type() {
            DataType::UInt64 => {
                let mut b = UInt64Builder::with_capacity(n);
                for bt in batches {
                    let a = bt
                        .column(c)
                        .as_any()
                        .downcast_ref::<UInt64Array>()
                        .context("u64 column")?;
                    b.append_slice(a.values());
                }
                Arc::new(b.finish())
            }
            DataType::Utf8 => {
                let mut b = StringBuilder::new();
                for bt in batches {
                    let a = bt
                        .column(c)
                        .as_any()
                        .downcast_ref::<StringArray>()
                        .context("string column")?;
                    for v in a.iter() {
                        b.append_option(v);
                    }
                }
                Arc::new(b.finish())
            }
            _ => {
                let mut b = Float64Builder::with_capacity(n);
                for bt in batches {
                    let a = bt
                        .column(c)
                        .as_any()
                        .downcast_ref::<Float64Array>()
                        .context("f64 column")?;
                    for v in a.iter() {
                        b.append_option(v);
                    }
                }
                Arc::new(b.finish())
            }
        };
        cols.push(a);
    }
    Ok(RecordBatch::try_new(schema.clone(), cols)?)
}

/// Engine name and version.
pub fn engine() -> String {
    format!("tether {}", env!("CARGO_PKG_VERSION"))
}

/// Git revision of the build: `TETHER_GIT_REV` at compile time, else `git rev-parse HEAD` in the
/// source tree if it is still there, else `unknown`.
pub fn git_revision() -> String {
    static REV: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    REV.get_or_init(|| {
        if let Some(r) = option_env!("TETHER_GIT_REV") {
            return r.to_string();
        }
        std::process::Command::new("git")
            .args(["-C", env!("CARGO_MANIFEST_DIR"), "rev-parse", "HEAD"])
            .stderr(std::process::Stdio::null())
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .filter(|s| !s.is_empty())
            .unwrap_or_else(|| "unknown".into())
    })
    .clone()
}

/// Provenance key-value metadata of a part file (deterministic: no times, no thread count).
pub fn provenance(study: &Study, part: u64) -> Vec<(String, String)> {
    let r = study.part_range(part);
    vec![
        ("tether.engine".into(), engine()),
        ("tether.git_revision".into(), git_revision()),
        ("tether.study".into(), study.name().into()),
        ("tether.spec_sha256".into(), study.hash().into()),
        ("tether.seed".into(), study.seed().to_string()),
        ("tether.design".into(), study.design().as_str().into()),
        ("tether.part".into(), part.to_string()),
        ("tether.case_ids".into(), format!("{}..{}", r.start, r.end)),
        ("tether.study_toml".into(), study.study_toml()),
    ]
}

/// Parquet bytes of one batch.
pub fn parquet_bytes(batch: &RecordBatch, metadata: &[(String, String)]) -> Result<Vec<u8>> {
    let mut buf = Vec::new();
    let mut w = ArrowWriter::try_new(
        &mut buf,
        batch.schema(),
        Some(crate::traj_io::writer_properties(metadata)),
    )?;
    w.write(batch)?;
    w.close()?;
    Ok(buf)
}

/// File name of part `p`.
pub fn part_name(p: u64) -> String {
    format!("part-{p:06}.parquet")
}

/// Part number of a file name `part-NNNNNN.parquet`.
pub fn part_number(name: &str) -> Option<u64> {
    name.strip_prefix("part-")?
        .strip_suffix(".parquet")?
        .parse()
        .ok()
}

/// The part files in `dir` (a `cases/` or `trajectories/` folder), sorted by part number.
pub fn list_parts(dir: &Path) -> Result<Vec<(u64, PathBuf)>> {
    let mut out = Vec::new();
    let rd = match std::fs::read_dir(dir) {
        Ok(rd) => rd,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(e).with_context(|| format!("{}: cannot list", dir.display())),
    };
    for e in rd {
        let e = e?;
        if let Some(p) = part_number(&e.file_name().to_string_lossy()) {
            out.push((p, e.path()));
        }
    }
    out.sort();
    Ok(out)
}

/// Reads a Parquet file, optionally only the named columns (those present).
pub fn read_file(path: &Path, columns: Option<&[&str]>) -> Result<Vec<RecordBatch>> {
    let f =
        std::fs::File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
    guarded(&path.display().to_string(), || decode(f, columns))
        .with_context(|| format!("{}: cannot read", path.display()))
}

/// As [`read_file`] from bytes in memory; `origin` names them in errors.
pub fn read_bytes(bytes: bytes::Bytes, origin: &str) -> Result<Vec<RecordBatch>> {
    guarded(origin, || decode(bytes, None)).with_context(|| format!("{origin}: cannot read"))
}

/// Decodes every batch of a Parquet source, optionally only the named columns (those present).
fn decode<R: parquet::file::reader::ChunkReader + 'static>(
    src: R,
    columns: Option<&[&str]>,
) -> Result<Vec<RecordBatch>> {
    let mut b = ParquetRecordBatchReaderBuilder::try_new(src).context("not a Parquet file")?;
    if let Some(cols) = columns {
        let schema = b.schema().clone();
        let idx: Vec<usize> = cols
            .iter()
            .filter_map(|c| schema.index_of(c).ok())
            .collect();
        let mask = ProjectionMask::roots(b.parquet_schema(), idx);
        b = b.with_projection(mask);
    }
    let reader = b.with_batch_size(8192).build()?;
    Ok(reader.collect::<Result<Vec<_>, _>>()?)
}

/// Runs a Parquet decode so that a panic inside the parquet crate — it still has a few on
/// corrupt input, found by the fuzzer — becomes an error naming the file instead of ending the
/// program. Every Parquet read of the runner goes through here.
pub fn guarded<T>(origin: &str, decode: impl FnOnce() -> Result<T>) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(decode)).unwrap_or_else(|payload| {
        let msg = payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        Err(crate::InputError(format!(
            "{origin}: corrupt Parquet data: the decoder failed ({msg})"
        ))
        .into())
    })
}

/// One value of a row, comparable bit for bit.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Cell {
    /// Null.
    Null,
    /// Unsigned integer.
    U(u64),
    /// Signed integer.
    I(i64),
    /// Real, as its bits.
    F(u64),
    /// Flag.
    B(bool),
    /// Text.
    S(String),
}

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Cell::Null => write!(f, "null"),
            Cell::U(v) => write!(f, "{v}"),
            Cell::I(v) => write!(f, "{v}"),
            Cell::F(b) => write!(f, "{:?}", f64::from_bits(*b)),
            Cell::B(v) => write!(f, "{v}"),
            Cell::S(s) => write!(f, "{s:?}"),
        }
    }
}

impl Cell {
    /// The value as f64 (reals and integers).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Cell::F(b) => Some(f64::from_bits(*b)),
            Cell::U(v) => Some(*v as f64),
            Cell::I(v) => Some(*v as f64),
            _ => None,
        }
    }
}

/// Cell `i` of an array.
pub fn cell(a: &dyn Array, i: usize) -> Cell {
    if a.is_null(i) {
        return Cell::Null;
    }
    let any = a.as_any();
    if let Some(x) = any.downcast_ref::<UInt64Array>() {
        Cell::U(x.value(i))
    } else if let Some(x) = any.downcast_ref::<UInt32Array>() {
        Cell::U(u64::from(x.value(i)))
    } else if let Some(x) = any.downcast_ref::<Int64Array>() {
        Cell::I(x.value(i))
    } else if let Some(x) = any.downcast_ref::<Float64Array>() {
        Cell::F(x.value(i).to_bits())
    } else if let Some(x) = any.downcast_ref::<BooleanArray>() {
        Cell::B(x.value(i))
    } else if let Some(x) = any.downcast_ref::<StringArray>() {
        Cell::S(x.value(i).to_string())
    } else {
        Cell::S(format!("<{}>", a.data_type()))
    }
}

/// Rows of a batch as cells.
pub fn batch_rows(b: &RecordBatch) -> Vec<Vec<Cell>> {
    (0..b.num_rows())
        .map(|i| b.columns().iter().map(|c| cell(c.as_ref(), i)).collect())
        .collect()
}

/// Every case row of a dataset directory, sorted by `case_id` (first column), with the column
/// names. For tests and small datasets.
pub fn read_cases(dir: &Path) -> Result<(Vec<String>, Vec<Vec<Cell>>)> {
    let mut names = Vec::new();
    let mut rows = Vec::new();
    for (_, path) in list_parts(&dir.join("cases"))? {
        for b in read_file(&path, None)? {
            if names.is_empty() {
                names = b
                    .schema()
                    .fields()
                    .iter()
                    .map(|f| f.name().clone())
                    .collect();
            }
            rows.extend(batch_rows(&b));
        }
    }
    rows.sort();
    Ok((names, rows))
}
