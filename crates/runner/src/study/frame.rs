//! The rows of a finished (or partial) dataset as columns, for the analysis commands `rank`,
//! `envelope` and `sensitivity`: verified and loaded in one place ([`super::integrity::open_verified`],
//! [`dataset::read_cases`]), with
//! the study as run (`DIR/study.toml`) and its full base parameter tree, column lookup by
//! column name or dotted parameter key, numeric views, the distinct outcomes present, and the
//! rows of each sweep cell in replicate order.

use super::dataset::{self, Cell};
use super::exec::existing_study;
use super::spec::{column_name, Study};
use crate::InputError;
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// A dataset's rows, column by column, sorted by `case_id`.
#[derive(Debug)]
pub struct Frame {
    names: Vec<String>,
    cols: Vec<Vec<Cell>>,
    rows: usize,
    /// The study as run, when `DIR/study.toml` exists.
    pub study: Option<Study>,
    /// `DIR/study.toml` as a TOML table (its `[base.set]` is the full parameter tree).
    pub spec: Option<toml::Table>,
}

impl Frame {
    /// Loads every case row of `dir` (a dataset directory with `cases/part-*.parquet`), after
    /// checking the dataset is complete and consistent (checksums).
    pub fn load(dir: &Path) -> Result<Frame> {
        super::integrity::open_verified(dir, false)?;
        let (names, rows) = dataset::read_cases(dir)?;
        if rows.is_empty() {
            return Err(InputError(format!(
                "{}: no cases/part-*.parquet rows: not a study dataset (or nothing finished yet)",
                dir.display()
            ))
            .into());
        }
        let mut cols = vec![Vec::with_capacity(rows.len()); names.len()];
        let n = rows.len();
        for row in rows {
            for (c, v) in cols.iter_mut().zip(row) {
                c.push(v);
            }
        }
        let study = existing_study(dir)?;
        let spec = match std::fs::read_to_string(dir.join("study.toml")) {
            Ok(text) => Some(
                toml::from_str::<toml::Table>(&text)
                    .with_context(|| format!("{}/study.toml: not TOML", dir.display()))?,
            ),
            Err(_) => None,
        };
        Ok(Frame {
            names,
            cols,
            rows: n,
            study,
            spec,
        })
    }

    /// Builds a frame from columns (tests).
    pub fn from_columns(names: Vec<String>, cols: Vec<Vec<Cell>>) -> Frame {
        let rows = cols.first().map_or(0, Vec::len);
        Frame {
            names,
            cols,
            rows,
            study: None,
            spec: None,
        }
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

    /// The values of a column; an error listing the columns when it does not exist.
    pub fn column(&self, name: &str) -> Result<&[Cell]> {
        let c = self.resolve(name).ok_or_else(|| {
            InputError(format!(
                "`{name}`: no such column; columns: {}",
                self.names.join(", ")
            ))
        })?;
        let i = self.names.iter().position(|n| *n == c).unwrap_or(0);
        Ok(&self.cols[i])
    }

    /// True when the column exists and holds only flags (and nulls).
    pub fn is_bool(&self, name: &str) -> bool {
        self.column(name)
            .is_ok_and(|c| c.iter().all(|v| matches!(v, Cell::B(_) | Cell::Null)))
    }

    /// A numeric column (reals, integers or flags as 0/1); None for nulls.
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

    /// The distinct values of the `outcome` column, sorted.
    pub fn outcomes(&self) -> Vec<String> {
        let mut out: Vec<String> = self
            .column("outcome")
            .map(|c| {
                c.iter()
                    .filter_map(|v| match v {
                        Cell::S(s) => Some(s.clone()),
                        _ => None,
                    })
                    .collect()
            })
            .unwrap_or_default();
        out.sort();
        out.dedup();
        out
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
