//! The inputs of `design = "table"`: one case per row of a user's CSV or Parquet file (run
//! tables of other tools), or of the inline `columns`/`rows` that the canonical spec carries.
//!
//! A column header is a dotted parameter key (`initial.alpha_rad`) or the dataset's own column
//! name of it (`initial__alpha_rad`). Every cell is converted to its key's type (real, integer,
//! flag or choice name) and every row is checked as a whole against the parameter ranges, so a
//! table either gives valid cases throughout or is refused naming the file, the row, the column,
//! the value and what was expected. The canonical spec copies the values (sorted by key) with the
//! file's name and SHA-256, so a dataset's `study.toml` needs no outside file.
//!
//! CSV: RFC 4180 — comma-separated, fields optionally in double quotes (`""` inside quotes is a
//! quote), LF or CRLF line ends; blank lines are skipped. Parquet: numeric, boolean and string
//! columns, no nulls.

use super::{bad, column_name, kind_of, lookup, ValueKind};
use crate::config;
use arrow_array::{Array, BooleanArray, Float32Array, Float64Array, Int32Array, Int64Array};
use arrow_array::{LargeStringArray, StringArray, UInt32Array, UInt64Array};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeSet;
use std::path::Path;

/// Most rows of one table (the canonical spec carries every value).
pub const MAX_TABLE_ROWS: usize = 100_000;

/// Stage 1: `[table]`.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawTable {
    /// CSV or Parquet file of input values, relative to the spec file (the form users write).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// Columns of `file` that are not inputs (a run id, a note), skipped by name. The
    /// canonical spec does not carry them (its columns are the inputs only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ignore: Option<Vec<String>>,
    /// The file the values were read from, as given (canonical form; provenance only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// SHA-256 of that file's bytes, hex (canonical form; provenance, covered by the spec hash).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source_sha256: Option<String>,
    /// Parameter keys of the columns (inline form).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub columns: Option<Vec<String>>,
    /// One array of values per case, in column order (inline form).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rows: Option<Vec<Vec<toml::Value>>>,
}

/// Validated table inputs: keys sorted, one row of values per case.
#[derive(Debug, Clone, PartialEq)]
pub struct TableInput {
    /// File the values came from (None for an inline table written by hand).
    pub source: Option<String>,
    /// SHA-256 of the file's bytes, hex.
    pub sha256: Option<String>,
    /// Parameter keys, sorted.
    pub keys: Vec<String>,
    /// Values per row, in key order, each of its key's type.
    pub rows: Vec<Vec<toml::Value>>,
}

impl TableInput {
    /// The canonical `[table]`: the values inline, with the file's name and hash.
    pub fn to_raw(&self) -> RawTable {
        RawTable {
            file: None,
            ignore: None,
            source: self.source.clone(),
            source_sha256: self.sha256.clone(),
            columns: Some(self.keys.clone()),
            rows: Some(self.rows.clone()),
        }
    }
}

/// One cell as read, before its key's type is known.
#[derive(Debug, Clone)]
enum RawCell {
    Text(String),
    Value(toml::Value),
    Null,
}

impl RawCell {
    fn shown(&self) -> String {
        match self {
            RawCell::Text(s) => format!("{s:?}"),
            RawCell::Value(v) => v.to_string(),
            RawCell::Null => "an empty cell".into(),
        }
    }
}

/// A table as read: where it came from, its header and its cells.
struct Grid {
    /// Name in messages (the file, or the spec's `[table]`).
    name: String,
    source: Option<String>,
    sha256: Option<String>,
    header: Vec<String>,
    cells: Vec<Vec<RawCell>>,
    /// Line of the file where data row 0 starts (CSV), for messages.
    first_line: Option<usize>,
    /// Read from a user's file (so `ignore` can name a column that is not an input).
    from_file: bool,
}

impl Grid {
    fn at(&self, row: usize, column: &str) -> String {
        match self.first_line {
            Some(l) => format!(
                "{}: row {} (line {}), column `{column}`",
                self.name,
                row + 1,
                l + row
            ),
            None => format!("{}: row {}, column `{column}`", self.name, row + 1),
        }
    }
}

/// Reads and validates the `[table]` of a spec against the base parameters; `swept` are the
/// keys of `[sweep]` (a key is given in one place).
pub fn load(
    raw: &RawTable,
    base: &toml::Table,
    swept: &[String],
    origin: &str,
    dir: Option<&Path>,
) -> anyhow::Result<TableInput> {
    let grid = match (&raw.file, &raw.columns, &raw.rows) {
        (Some(f), None, None) => {
            let mut grid = read_file(f, origin, dir)?;
            drop_ignored(&mut grid, raw.ignore.as_deref().unwrap_or_default())?;
            grid
        }
        (None, Some(_), Some(_)) if raw.ignore.is_some() => {
            return Err(bad(
                origin,
                "table.ignore",
                "expected `ignore` only with `file` (an inline table lists its inputs alone)",
            ))
        }
        (None, Some(c), Some(r)) => Grid {
            name: format!("{origin} [table]"),
            source: raw.source.clone(),
            sha256: raw.source_sha256.clone(),
            header: c.clone(),
            cells: r
                .iter()
                .map(|row| row.iter().cloned().map(RawCell::Value).collect())
                .collect(),
            first_line: None,
            from_file: false,
        },
        _ => {
            return Err(bad(
                origin,
                "table",
                "expected `file = \"runs.csv\"` (or .parquet), or both `columns` and `rows`",
            ))
        }
    };
    let keys = header_keys(&grid, base, swept)?;
    let rows = typed_rows(&grid, &keys, base)?;
    check_rows(&grid, &keys, &rows, base)?;
    let mut order: Vec<usize> = (0..keys.len()).collect();
    order.sort_by(|a, b| keys[*a].cmp(&keys[*b]));
    Ok(TableInput {
        source: grid.source.clone(),
        sha256: grid.sha256.clone(),
        keys: order.iter().map(|i| keys[*i].clone()).collect(),
        rows: rows
            .into_iter()
            .map(|r| order.iter().map(|i| r[*i].clone()).collect())
            .collect(),
    })
}

fn read_file(file: &str, origin: &str, dir: Option<&Path>) -> anyhow::Result<Grid> {
    let path = dir.map(|d| d.join(file)).unwrap_or_else(|| file.into());
    let name = path.display().to_string();
    let bytes = std::fs::read(&path)
        .map_err(|e| bad(origin, "table.file", format!("{name}: cannot read: {e}")))?;
    let sha256: String = Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let (header, cells, first_line) = match ext.as_deref() {
        Some("csv") => {
            let text = String::from_utf8(bytes)
                .map_err(|_| bad(origin, "table.file", format!("{name}: expected UTF-8 text")))?;
            let (h, c, l) =
                parse_csv(&text).map_err(|e| bad(origin, "table.file", format!("{name}: {e}")))?;
            (h, c, Some(l))
        }
        Some("parquet" | "pq") => {
            let (h, c) = read_parquet(bytes, &name)
                .map_err(|e| bad(origin, "table.file", format!("{name}: {e}")))?;
            (h, c, None)
        }
        _ => {
            return Err(bad(
                origin,
                "table.file",
                format!("{name}: expected a `.csv` or `.parquet` file"),
            ))
        }
    };
    Ok(Grid {
        name,
        source: Some(file.to_string()),
        sha256: Some(sha256),
        header,
        cells,
        first_line,
        from_file: true,
    })
}

/// Removes the columns named in `ignore` from the grid; a name that is not a column is refused
/// (a misspelt name would otherwise leave the column in and fail further on, or hide nothing).
fn drop_ignored(grid: &mut Grid, ignore: &[String]) -> anyhow::Result<()> {
    for name in ignore {
        let Some(k) = grid.header.iter().position(|h| h == name) else {
            return Err(crate::InputError(format!(
                "{}: `table.ignore` names `{name}`, which is not a column: expected one of {}",
                grid.name,
                grid.header
                    .iter()
                    .map(|h| format!("`{h}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
            .into());
        };
        grid.header.remove(k);
        for row in &mut grid.cells {
            row.remove(k);
        }
    }
    Ok(())
}

/// The records of a CSV text (quoted fields may span lines), with the line each starts on.
fn csv_records(text: &str) -> Result<Vec<(usize, Vec<String>)>, String> {
    let (mut out, mut field, mut rec) = (Vec::new(), String::new(), Vec::new());
    let (mut quoted, mut line, mut start, mut chars) =
        (false, 1usize, 1usize, text.chars().peekable());
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (false, '"') if field.is_empty() => quoted = true,
            (false, ',') => rec.push(std::mem::take(&mut field)),
            (false, '\r') if chars.peek() == Some(&'\n') => {}
            (false, '\n') => {
                rec.push(std::mem::take(&mut field));
                out.push((start, std::mem::take(&mut rec)));
                line += 1;
                start = line;
            }
            (_, c) => {
                line += usize::from(c == '\n');
                field.push(c);
            }
        }
    }
    if quoted {
        return Err(format!("line {start}: a quoted field is not closed"));
    }
    if !field.is_empty() || !rec.is_empty() {
        rec.push(field);
        out.push((start, rec));
    }
    Ok(out
        .into_iter()
        .filter(|(_, r)| !(r.len() == 1 && r[0].trim().is_empty()))
        .collect())
}

type Cells = Vec<Vec<RawCell>>;

/// Header, cells and the line of the first data row of a CSV text.
fn parse_csv(text: &str) -> Result<(Vec<String>, Cells, usize), String> {
    let mut records = csv_records(text.strip_prefix('\u{feff}').unwrap_or(text))?.into_iter();
    let Some((_, header)) = records.next() else {
        return Err("empty file: expected a header of parameter keys and one row per case".into());
    };
    let header: Vec<String> = header.iter().map(|h| h.trim().to_string()).collect();
    let mut cells = Vec::new();
    let mut first = None;
    for (line, rec) in records {
        first.get_or_insert(line);
        if rec.len() != header.len() {
            return Err(format!(
                "line {line}: {} fields: expected {}, one per header column",
                rec.len(),
                header.len()
            ));
        }
        cells.push(
            rec.into_iter()
                .map(|s| match s.trim() {
                    "" => RawCell::Null,
                    t => RawCell::Text(t.to_string()),
                })
                .collect(),
        );
    }
    Ok((header, cells, first.unwrap_or(2)))
}

/// Header and cells of a Parquet file (every row group, in order), decoded through the
/// dataset reader (which turns a panic of the parquet crate into an error).
fn read_parquet(bytes: Vec<u8>, name: &str) -> Result<(Vec<String>, Cells), String> {
    let batches = super::super::dataset::read_bytes(bytes::Bytes::from(bytes), name)
        .map_err(|e| format!("not a readable Parquet file: {e:#}"))?;
    let mut header = None;
    let mut cells: Cells = Vec::new();
    for batch in batches {
        header.get_or_insert_with(|| {
            let schema = batch.schema();
            schema
                .fields()
                .iter()
                .map(|f| f.name().clone())
                .collect::<Vec<_>>()
        });
        let start = cells.len();
        cells.extend((0..batch.num_rows()).map(|_| Vec::with_capacity(batch.num_columns())));
        for (j, col) in batch.columns().iter().enumerate() {
            for (i, row) in cells[start..].iter_mut().enumerate() {
                row.push(arrow_cell(col.as_ref(), i).map_err(|t| {
                    format!(
                        "column {}: type {t}: expected numbers, flags or strings",
                        j + 1
                    )
                })?);
            }
        }
    }
    Ok((header.unwrap_or_default(), cells))
}

/// Cell `i` of an Arrow column; Err(type name) for a type a parameter cannot take.
fn arrow_cell(a: &dyn Array, i: usize) -> Result<RawCell, String> {
    use toml::Value as V;
    if a.is_null(i) {
        return Ok(RawCell::Null);
    }
    let any = a.as_any();
    let v = if let Some(x) = any.downcast_ref::<Float64Array>() {
        V::Float(x.value(i))
    } else if let Some(x) = any.downcast_ref::<Float32Array>() {
        V::Float(f64::from(x.value(i)))
    } else if let Some(x) = any.downcast_ref::<Int64Array>() {
        V::Integer(x.value(i))
    } else if let Some(x) = any.downcast_ref::<Int32Array>() {
        V::Integer(i64::from(x.value(i)))
    } else if let Some(x) = any.downcast_ref::<UInt32Array>() {
        V::Integer(i64::from(x.value(i)))
    } else if let Some(x) = any.downcast_ref::<UInt64Array>() {
        V::Integer(i64::try_from(x.value(i)).map_err(|_| "uint64 above 2^63".to_string())?)
    } else if let Some(x) = any.downcast_ref::<BooleanArray>() {
        V::Boolean(x.value(i))
    } else if let Some(x) = any.downcast_ref::<StringArray>() {
        return Ok(RawCell::Text(x.value(i).to_string()));
    } else if let Some(x) = any.downcast_ref::<LargeStringArray>() {
        return Ok(RawCell::Text(x.value(i).to_string()));
    } else {
        return Err(a.data_type().to_string());
    };
    Ok(RawCell::Value(v))
}

/// The parameter key of each header column: known, not swept, each once; at least one row.
fn header_keys(grid: &Grid, base: &toml::Table, swept: &[String]) -> anyhow::Result<Vec<String>> {
    let name = &grid.name;
    if grid.header.is_empty() || grid.header.iter().all(String::is_empty) {
        return Err(crate::InputError(format!(
            "{name}: no columns: expected a header of parameter keys"
        ))
        .into());
    }
    let mut seen = BTreeSet::new();
    let mut keys = Vec::new();
    for h in &grid.header {
        let key = h.replace("__", ".");
        if !seen.insert(key.clone()) {
            return Err(crate::InputError(format!(
                "{name}: column `{h}` given twice (as `{key}` or `{}`): expected each key once",
                column_name(&key)
            ))
            .into());
        }
        if lookup(base, &key).is_none_or(toml::Value::is_table) {
            let mut t = base.clone();
            let e = config::set_key(
                &mut t,
                &key,
                toml::Value::Float(0.0),
                &format!("{name}: column `{h}`"),
            )
            .err()
            .map_or_else(|| "not a parameter".to_string(), |e| e.to_string());
            let hint = if grid.from_file {
                format!(" (a column that is not an input: `[table] ignore = [\"{h}\"]`)")
            } else {
                String::new()
            };
            return Err(crate::InputError(format!("{e}{hint}")).into());
        }
        if swept.contains(&key) {
            return Err(crate::InputError(format!(
                "{name}: column `{h}` is also a [sweep] axis: give each key in one place"
            ))
            .into());
        }
        keys.push(key);
    }
    if grid.cells.is_empty() {
        return Err(crate::InputError(format!(
            "{name}: no rows: expected one row of values per case"
        ))
        .into());
    }
    if grid.cells.len() > MAX_TABLE_ROWS {
        return Err(crate::InputError(format!(
            "{name}: {} rows: expected at most {MAX_TABLE_ROWS} (split the table into several studies)",
            grid.cells.len()
        ))
        .into());
    }
    Ok(keys)
}

/// Every cell converted to its key's type, or the first that cannot be.
fn typed_rows(
    grid: &Grid,
    keys: &[String],
    base: &toml::Table,
) -> anyhow::Result<Vec<Vec<toml::Value>>> {
    let kinds: Vec<ValueKind> = keys
        .iter()
        .map(|k| lookup(base, k).map_or(ValueKind::Float, kind_of))
        .collect();
    let mut rows = Vec::with_capacity(grid.cells.len());
    for (r, row) in grid.cells.iter().enumerate() {
        if row.len() != keys.len() {
            return Err(crate::InputError(format!(
                "{}: row {}: {} values: expected {}, one per column",
                grid.name,
                r + 1,
                row.len(),
                keys.len()
            ))
            .into());
        }
        let typed = row
            .iter()
            .zip(&kinds)
            .enumerate()
            .map(|(j, (c, k))| {
                typed_cell(c, *k).ok_or_else(|| {
                    crate::InputError(format!(
                        "{}: {}: expected {}",
                        grid.at(r, &grid.header[j]),
                        c.shown(),
                        expected_kind(*k)
                    ))
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        rows.push(typed);
    }
    Ok(rows)
}

fn expected_kind(k: ValueKind) -> &'static str {
    match k {
        ValueKind::Float => "a finite number",
        ValueKind::Int => "an integer",
        ValueKind::Bool => "true or false",
        ValueKind::Str => "a name",
    }
}

/// A cell as a value of the kind, or None (NaN and infinities are no values).
fn typed_cell(c: &RawCell, kind: ValueKind) -> Option<toml::Value> {
    use toml::Value as V;
    let v = match (c, kind) {
        (RawCell::Null, _) => return None,
        (RawCell::Text(s), ValueKind::Float) => V::Float(s.parse::<f64>().ok()?),
        (RawCell::Text(s), ValueKind::Int) => V::Integer(s.parse::<i64>().ok()?),
        (RawCell::Text(s), ValueKind::Bool) => {
            V::Boolean(s.to_ascii_lowercase().parse::<bool>().ok()?)
        }
        (RawCell::Text(s), ValueKind::Str) => V::String(s.clone()),
        (RawCell::Value(V::Integer(i)), ValueKind::Float) => V::Float(*i as f64),
        (RawCell::Value(V::Float(x)), ValueKind::Int) if x.fract() == 0.0 && x.abs() < 9.0e15 => {
            V::Integer(*x as i64)
        }
        (RawCell::Value(v), k) if kind_of(v) == k => v.clone(),
        _ => return None,
    };
    match v {
        V::Float(x) if !x.is_finite() => None,
        v => Some(v),
    }
}

/// Each row applied to the base must give valid parameters; the first that does not is named
/// with its column and the range expected.
fn check_rows(
    grid: &Grid,
    keys: &[String],
    rows: &[Vec<toml::Value>],
    base: &toml::Table,
) -> anyhow::Result<()> {
    for (r, row) in rows.iter().enumerate() {
        let mut t = base.clone();
        for (j, (k, v)) in keys.iter().zip(row).enumerate() {
            config::set_key(&mut t, k, v.clone(), &grid.at(r, &grid.header[j]))?;
        }
        let err = match config::finish(t, &grid.name) {
            Ok(_) => continue,
            Err(config::ConfigError::Invalid { err, .. }) => err,
            Err(other) => {
                return Err(
                    crate::InputError(format!("{}: row {}: {other}", grid.name, r + 1)).into(),
                )
            }
        };
        let msg = match keys.iter().position(|k| *k == err.key) {
            Some(j) => format!(
                "{}: value {} out of range: expected {}",
                grid.at(r, &grid.header[j]),
                row[j],
                err.expected
            ),
            None => format!(
                "{}: row {}: with this row's values `{}` = {} is out of range: expected {}",
                grid.name,
                r + 1,
                err.key,
                err.value,
                err.expected
            ),
        };
        return Err(crate::InputError(msg).into());
    }
    Ok(())
}
