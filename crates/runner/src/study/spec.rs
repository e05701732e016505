//! Study specifications: stage 1 reads the TOML into serde structs that reject unknown keys;
//! stage 2 validates everything into a [`Study`], whose fields are private so that it cannot
//! hold an invalid value. A `Study` computes each case's inputs from its case id alone, and
//! renders itself as a canonical, self-contained spec (`study.toml` of a dataset) whose SHA-256
//! is the spec hash that `--resume` compares.
//!
//! The format is documented in the [`super`] module.

use super::design::{
    outside_mass, truncated_mass, valid_z_interval, Design, Dist, Sampler, Tail,
    NEGLIGIBLE_OUTSIDE, SOBOL_MAX_DIMS,
};
use super::rank::sig;
use crate::config;
use crate::InputError;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeSet;
use std::path::Path;
use tether_core::Params;

mod table_file;
pub use table_file::{RawTable, TableInput, MAX_TABLE_ROWS};

/// Stage 1: the whole spec file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawSpec {
    /// `[study]`.
    pub study: RawStudy,
    /// `[base]`.
    #[serde(default)]
    pub base: RawBase,
    /// `[sample]`: key → distribution (nested tables or quoted dotted keys).
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub sample: toml::Table,
    /// `[sweep]`: key → axis values.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub sweep: toml::Table,
    /// `[table]`: the input values of `design = "table"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<RawTable>,
    /// `[trajectories]`: retention policy.
    #[serde(default)]
    pub trajectories: RawTrajectories,
}

/// Stage 1: `[study]`.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawStudy {
    /// Name (default: the file stem).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The question the study answers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Study seed.
    pub seed: u64,
    /// Design of the sampled keys (default monte_carlo).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design: Option<Design>,
    /// Independent Owen scramblings of a Sobol' design (default 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scramblings: Option<u32>,
    /// Number of cases (studies without `[sweep]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cases: Option<u64>,
    /// Replicates per sweep cell (studies with `[sweep]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replicates: Option<u64>,
    /// Cases per part file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cases_per_part: Option<u64>,
    /// Per-case wall-clock limit [s].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_limit_s: Option<f64>,
    /// Sequential stopping rule (see `stop`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop: Option<toml::Table>,
}

/// Stage 1: `[base]`.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawBase {
    /// Preset name.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Parameter file, relative to the spec file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub config: Option<String>,
    /// Overrides of any parameter key.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub set: toml::Table,
}

/// Stage 1: `[trajectories]`.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawTrajectories {
    /// Sample interval [s] (default 60).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sample_interval_s: Option<f64>,
    /// Keep the first K case ids.
    #[serde(default)]
    pub first: u64,
    /// Keep these case ids.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ids: Vec<u64>,
    /// Keep every case that did not complete (failed, slack, wrap-up, tether end, altitude
    /// floor, broken tether, timeout).
    #[serde(default)]
    pub failed: bool,
    /// Keep cases that went slack.
    #[serde(default)]
    pub slack: bool,
}

/// Stage 1: one distribution table.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "dist", rename_all = "snake_case", deny_unknown_fields)]
enum RawDist {
    Fixed {
        value: toml::Value,
    },
    Uniform {
        lo: f64,
        hi: f64,
    },
    Normal {
        mean: f64,
        std: f64,
        #[serde(default)]
        truncate: bool,
        on_invalid: Option<OnInvalid>,
    },
    TruncatedNormal {
        mean: f64,
        std: f64,
        lo: f64,
        hi: f64,
    },
    Lognormal {
        mu: f64,
        sigma: f64,
        #[serde(default)]
        truncate: bool,
        on_invalid: Option<OnInvalid>,
    },
    Choice {
        values: Vec<toml::Value>,
        weights: Option<Vec<f64>>,
    },
}

/// Stage 1: `on_invalid` of an unbounded distribution.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum OnInvalid {
    /// Draws outside the parameter's valid range run as failed cases.
    Fail,
}

/// Stage 1: one sweep axis given as a table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAxis {
    values: Option<Vec<toml::Value>>,
    from: Option<f64>,
    to: Option<f64>,
    steps: Option<u64>,
}

/// Arrow type of an input column (the type of its parameter key).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueKind {
    /// Real number.
    Float,
    /// Integer.
    Int,
    /// Flag.
    Bool,
    /// Choice (string).
    Str,
}

/// One swept or sampled input recorded in every row.
#[derive(Debug, Clone, PartialEq)]
pub struct InputColumn {
    /// Dotted parameter key.
    pub key: String,
    /// Column name: the key with `.` replaced by `__` (the unit suffix is the key's).
    pub column: String,
    /// Value type.
    pub kind: ValueKind,
}

/// Column name of a parameter key.
pub fn column_name(key: &str) -> String {
    key.replace('.', "__")
}

/// The values of a `{ from, to, steps }` axis as a person writes them: from + i·Δ,
/// Δ = (to − from)/(steps − 1), each rounded to the fewest decimals that represent `from`, `to`
/// and Δ (to 1e-9 of Δ), i.e. the shortest decimal the step's precision implies:
/// `{ from = 0.25, to = 0.45, steps = 5 }` gives 0.25, 0.3, 0.35, 0.4, 0.45. A step with no
/// short decimal is rounded at 1e-9 of itself (Δ = 1/3 gives 0.333333333); the last value is
/// always `to`.
pub fn axis_values(from: f64, to: f64, steps: u64) -> Vec<f64> {
    if steps <= 1 {
        return vec![from];
    }
    let delta = (to - from) / (steps - 1) as f64;
    let tol = 1e-9 * delta.abs();
    let decimals = (0..=17).find(|&d| {
        [from, to, delta]
            .iter()
            .all(|&x| (round_to(x, d) - x).abs() <= tol)
    });
    (0..steps)
        .map(|i| {
            let v = from + delta * i as f64;
            match decimals {
                _ if i + 1 == steps => to,
                Some(d) => round_to(v, d),
                None => v,
            }
        })
        .collect()
}

/// `x` rounded to `d` decimals, as the nearest double of that decimal.
fn round_to(x: f64, d: usize) -> f64 {
    format!("{x:.d$}").parse().unwrap_or(x)
}

/// Which time histories are kept.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Retention {
    first: u64,
    ids: BTreeSet<u64>,
    failed: bool,
    slack: bool,
}

impl Retention {
    /// True when some case may keep its history.
    pub fn any(&self) -> bool {
        self.first > 0 || !self.ids.is_empty() || self.failed || self.slack
    }
    /// True when the history of this case must be recorded (kept or decided after the run).
    pub fn record(&self, id: u64) -> bool {
        self.failed || self.slack || self.keep_by_id(id)
    }
    fn keep_by_id(&self, id: u64) -> bool {
        id < self.first || self.ids.contains(&id)
    }
    /// Whether to keep the history of a finished case (`incomplete`: any outcome but
    /// `completed`, kept by `failed = true`).
    pub fn keep(&self, id: u64, incomplete: bool, slack: bool) -> bool {
        self.keep_by_id(id) || (self.failed && incomplete) || (self.slack && slack)
    }
}

/// The inputs of one case.
#[derive(Debug, Clone)]
pub struct CaseInputs {
    /// Case id: cell · replicates + replicate.
    pub case_id: u64,
    /// Sweep cell (0 without a sweep).
    pub cell: u64,
    /// Replicate within the cell (its random numbers).
    pub replicate: u64,
    /// The applied value of every input column (same order as [`Study::inputs`]).
    pub values: Vec<toml::Value>,
    /// The parameters, or why they are invalid (such a case is a `failed` row).
    pub params: Result<Params, String>,
}

/// A validated study.
#[derive(Debug, Clone)]
pub struct Study {
    name: String,
    description: String,
    seed: u64,
    design: Design,
    scramblings: u32,
    replicates: u64,
    cells: u64,
    base: toml::Table,
    samples: Vec<(String, Dist)>,
    axes: Vec<(String, Vec<toml::Value>)>,
    table: Option<TableInput>,
    sampler: Sampler,
    retention: Retention,
    sample_interval_s: f64,
    wall_limit_s: Option<f64>,
    cases_per_part: u64,
    stop: Option<super::stop::StopRule>,
    inputs: Vec<InputColumn>,
    max_modes: usize,
    canonical: String,
    hash: String,
    warnings: Vec<String>,
}

/// Largest number of cases of one study.
pub const MAX_CASES: u64 = 1 << 40;

/// Most values of one sweep axis (each is validated as a parameter value; more than this is a
/// job for `[sample]`).
pub const MAX_AXIS_VALUES: u64 = 10_000;

/// Most independent scramblings of one Sobol' study.
pub const MAX_SCRAMBLINGS: u32 = 1024;

/// Longest study name (a directory name; file systems allow 255 bytes).
pub const MAX_NAME_LEN: usize = 100;

fn bad(origin: &str, key: &str, msg: impl std::fmt::Display) -> anyhow::Error {
    InputError(format!("{origin}: `{key}`: {msg}")).into()
}

fn finite(origin: &str, key: &str, v: f64) -> anyhow::Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(bad(origin, key, format!("{v}: expected a finite number")))
    }
}

fn lookup<'a>(t: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let mut v = t.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    Some(v)
}

fn kind_of(v: &toml::Value) -> ValueKind {
    match v {
        toml::Value::Integer(_) => ValueKind::Int,
        toml::Value::Boolean(_) => ValueKind::Bool,
        toml::Value::String(_) => ValueKind::Str,
        _ => ValueKind::Float,
    }
}

/// Flattens a nested table into (dotted key, leaf) pairs; `is_leaf` decides which tables are
/// leaves. Returns the first key that occurs twice, however spelled (`"a.b" = ...` beside
/// `[x.a] b = ...`), as an error.
fn flatten(
    prefix: &str,
    t: &toml::Table,
    is_leaf: &dyn Fn(&toml::Table) -> bool,
    out: &mut Vec<(String, toml::Value)>,
) -> Result<(), String> {
    fn walk(
        prefix: &str,
        t: &toml::Table,
        is_leaf: &dyn Fn(&toml::Table) -> bool,
        out: &mut Vec<(String, toml::Value)>,
    ) {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(sub) if !is_leaf(sub) => walk(&key, sub, is_leaf, out),
                _ => out.push((key, v.clone())),
            }
        }
    }
    walk(prefix, t, is_leaf, out);
    let mut seen = BTreeSet::new();
    match out.iter().find(|(k, _)| !seen.insert(k.as_str())) {
        Some((k, _)) => Err(k.clone()),
        None => Ok(()),
    }
}

/// The error for a key given twice in `section`.
fn duplicate(origin: &str, section: &str, key: &str) -> anyhow::Error {
    bad(
        origin,
        &format!("{section}.{key}"),
        "given twice (as a quoted dotted key and in a table?): expected each key once",
    )
}

/// Checks a study name: a plain file name (it names the default output directory
/// `runs/NAME`), so no path separators, no leading `.` (which also excludes `.` and `..`), at
/// most [`MAX_NAME_LEN`] characters.
fn check_name(origin: &str, name: &str) -> anyhow::Result<()> {
    let plain = !name.is_empty()
        && name.len() <= MAX_NAME_LEN
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
    if plain {
        return Ok(());
    }
    Err(bad(
        origin,
        "study.name",
        format!(
            "{name:?}: expected a plain file name of at most {MAX_NAME_LEN} letters, digits, \
             `-`, `_` or `.`, not starting with `.`"
        ),
    ))
}

/// `text` with every control character except line feed and tab written as a Rust-style
/// escape (`\r`, `\u{0}`), so that it can go into a TOML comment.
fn escape_controls(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_control() && c != '\n' && c != '\t' {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// The number of values of a sweep axis as written, without building them (so that an
/// oversize sweep is refused in time proportional to the number of axes).
fn axis_len(v: &toml::Value) -> u64 {
    match v {
        toml::Value::Array(a) => a.len() as u64,
        toml::Value::Table(t) => match (t.get("values"), t.get("steps")) {
            (Some(toml::Value::Array(a)), _) => a.len() as u64,
            (_, Some(toml::Value::Integer(n))) => (*n).max(1) as u64,
            _ => 1,
        },
        _ => 1,
    }
}

fn dist_to_value(d: &Dist) -> toml::Value {
    let mut t = toml::Table::new();
    let f = toml::Value::Float;
    match d {
        Dist::Fixed(v) => {
            t.insert("dist".into(), "fixed".into());
            t.insert("value".into(), v.clone());
        }
        Dist::Uniform { lo, hi } => {
            t.insert("dist".into(), "uniform".into());
            t.insert("lo".into(), f(*lo));
            t.insert("hi".into(), f(*hi));
        }
        Dist::Normal { mean, std, tail } => {
            t.insert("dist".into(), "normal".into());
            t.insert("mean".into(), f(*mean));
            t.insert("std".into(), f(*std));
            tail_to_table(tail, &mut t);
        }
        Dist::TruncatedNormal { mean, std, lo, hi } => {
            t.insert("dist".into(), "truncated_normal".into());
            t.insert("mean".into(), f(*mean));
            t.insert("std".into(), f(*std));
            t.insert("lo".into(), f(*lo));
            t.insert("hi".into(), f(*hi));
        }
        Dist::LogNormal { mu, sigma, tail } => {
            t.insert("dist".into(), "lognormal".into());
            t.insert("mu".into(), f(*mu));
            t.insert("sigma".into(), f(*sigma));
            tail_to_table(tail, &mut t);
        }
        Dist::Choice { values, weights } => {
            t.insert("dist".into(), "choice".into());
            t.insert("values".into(), toml::Value::Array(values.clone()));
            t.insert(
                "weights".into(),
                toml::Value::Array(weights.iter().map(|w| f(*w)).collect()),
            );
        }
    }
    toml::Value::Table(t)
}

/// The canonical form of a tail policy: `truncate = true`, `on_invalid = "fail"` or nothing.
fn tail_to_table(tail: &Tail, t: &mut toml::Table) {
    match tail {
        Tail::Inside => {}
        Tail::Fail { .. } => {
            t.insert("on_invalid".into(), "fail".into());
        }
        Tail::Truncate { .. } => {
            t.insert("truncate".into(), true.into());
        }
    }
}

/// Default cases per part file: ⌈total/16⌉ clamped to 16..=256, and never so few that the study
/// needs more than `MAX_PARTS` part files (then the next power of two that fits, so a power-of-two
/// study keeps power-of-two parts).
///
/// The cap bounds the writer's memory: an open part's rows and its Parquet encoding grow with the
/// part (about 1 kB per row in all), so a study's peak memory stops growing at 4096 cases.
pub fn default_cases_per_part(total: u64) -> u64 {
    let fits = total.div_ceil(super::exec::MAX_PARTS).next_power_of_two();
    total.div_ceil(16).clamp(16, 256).max(fits)
}

/// The case counts of a study.
struct Counts {
    /// Replicates per cell (the case count without a sweep; the row count of a table).
    replicates: u64,
    /// Sweep cells.
    cells: u64,
    /// All cases.
    total: u64,
    /// The spec key that sets the count, for messages.
    count_key: &'static str,
}

/// `[base]`: the preset or parameter file with `[base.set]` applied, checked as a whole.
fn base_table(b: &RawBase, origin: &str, dir: Option<&Path>) -> anyhow::Result<toml::Table> {
    let set_origin = format!("{origin} [base.set]");
    let mut base = match (&b.preset, &b.config) {
        (Some(_), Some(_)) => {
            return Err(bad(origin, "base", "give `preset` or `config`, not both"))
        }
        (Some(p), None) => config::preset_table(p, &format!("{origin} [base.preset]"))?,
        (None, Some(c)) => {
            let p = dir.map(|d| d.join(c)).unwrap_or_else(|| c.into());
            config::read_param_file(&p)?
        }
        (None, None) => config::preset_table("paper-thrust", origin)?,
    };
    config::apply_table(&mut base, &b.set, &set_origin)?;
    config::finish(base.clone(), &set_origin)?;
    Ok(base)
}

/// `[sweep]`: the axes, sorted by key, every value checked against the base.
fn sweep_axes(
    sweep: &toml::Table,
    base: &toml::Table,
    origin: &str,
) -> anyhow::Result<Vec<(String, Vec<toml::Value>)>> {
    let mut leaves = Vec::new();
    let is_axis = |t: &toml::Table| {
        ["values", "from", "to", "steps"]
            .iter()
            .any(|k| t.contains_key(*k))
    };
    flatten("", sweep, &is_axis, &mut leaves).map_err(|k| duplicate(origin, "sweep", &k))?;
    let written_cells = leaves
        .iter()
        .try_fold(1u64, |n, (_, v)| n.checked_mul(axis_len(v)));
    if written_cells.is_none_or(|c| c > MAX_CASES) {
        return Err(bad(
            origin,
            "sweep",
            format!("too many cells (more than {MAX_CASES})"),
        ));
    }
    let mut axes = Vec::new();
    for (key, v) in leaves {
        let k = format!("sweep.{key}");
        let values = axis_of(v, origin, &k)?;
        if values.is_empty() {
            return Err(bad(origin, &k, "expected at least one value"));
        }
        if values.len() as u64 > MAX_AXIS_VALUES {
            return Err(bad(origin, &k, format!("{} values: expected at most {MAX_AXIS_VALUES} per axis (sample the key instead)", values.len())));
        }
        for v in &values {
            check_value(base, &key, v, origin, &k)?;
        }
        axes.push((key, values));
    }
    axes.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(axes)
}

/// The values of one sweep axis: an array, `{ values = [...] }` or `{ from, to, steps }`.
fn axis_of(v: toml::Value, origin: &str, k: &str) -> anyhow::Result<Vec<toml::Value>> {
    let t = match v {
        toml::Value::Array(a) => return Ok(a),
        toml::Value::Table(t) => t,
        other => return Err(bad(origin, k, format!("{other}: expected an array of values, `{{ values = [...] }}` or `{{ from, to, steps }}`"))),
    };
    let ax: RawAxis = toml::Value::Table(t)
        .try_into()
        .map_err(|e: toml::de::Error| bad(origin, k, e.message()))?;
    match ax {
        RawAxis {
            values: Some(v),
            from: None,
            to: None,
            steps: None,
        } => Ok(v),
        RawAxis {
            values: None,
            from: Some(a),
            to: Some(b),
            steps: Some(n),
        } => {
            finite(origin, &format!("{k}.from"), a)?;
            finite(origin, &format!("{k}.to"), b)?;
            if n == 0 || (n == 1 && a != b) {
                return Err(bad(
                    origin,
                    &format!("{k}.steps"),
                    format!("{n}: expected at least 2 steps (1 only when from = to)"),
                ));
            }
            if n > MAX_AXIS_VALUES {
                return Err(bad(
                    origin,
                    &format!("{k}.steps"),
                    format!("{n}: expected at most {MAX_AXIS_VALUES}"),
                ));
            }
            Ok(axis_values(a, b, n)
                .into_iter()
                .map(toml::Value::Float)
                .collect())
        }
        _ => Err(bad(
            origin,
            k,
            "expected `values = [...]` or all of `from`, `to`, `steps`",
        )),
    }
}

/// `[sample]`: the distributions, sorted by key, each checked against its parameter.
fn sampled_keys(
    sample: &toml::Table,
    axes: &[(String, Vec<toml::Value>)],
    base: &toml::Table,
    origin: &str,
) -> anyhow::Result<Vec<(String, Dist)>> {
    let mut leaves = Vec::new();
    flatten("", sample, &|t| t.contains_key("dist"), &mut leaves)
        .map_err(|k| duplicate(origin, "sample", &k))?;
    let mut samples = Vec::new();
    for (key, v) in leaves {
        let k = format!("sample.{key}");
        if axes.iter().any(|(a, _)| a == &key) {
            return Err(bad(
                origin,
                &k,
                "is also a [sweep] axis: give each key in one place",
            ));
        }
        let dist = match v {
            toml::Value::Table(t) => {
                let rd: RawDist = toml::Value::Table(t)
                    .try_into()
                    .map_err(|e: toml::de::Error| bad(origin, &k, e.message()))?;
                to_dist(rd, origin, &k)?
            }
            toml::Value::Array(_) => {
                return Err(bad(
                    origin,
                    &k,
                    "expected a value or a distribution table `{ dist = \"...\", ... }`",
                ))
            }
            scalar => Dist::Fixed(scalar),
        };
        let dist = check_dist(dist, base, &key, origin, &k)?;
        samples.push((key, dist));
    }
    samples.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(samples)
}

/// A distribution against its parameter: the key exists, a continuous law is for a real key,
/// its ends (or values) are valid, and an unbounded law has its tail policy settled.
fn check_dist(
    dist: Dist,
    base: &toml::Table,
    key: &str,
    origin: &str,
    k: &str,
) -> anyhow::Result<Dist> {
    let Some(current) = lookup(base, key).filter(|c| !c.is_table()) else {
        // Let config produce the "unknown key; did you mean" message.
        let mut t = base.clone();
        config::set_key(
            &mut t,
            key,
            toml::Value::Float(0.0),
            &format!("{origin} [sample]"),
        )?;
        return Err(bad(origin, k, "unknown parameter key"));
    };
    let continuous = matches!(
        dist,
        Dist::Uniform { .. }
            | Dist::Normal { .. }
            | Dist::TruncatedNormal { .. }
            | Dist::LogNormal { .. }
    );
    if continuous && !current.is_float() {
        let takes = match kind_of(current) {
            ValueKind::Int => "integers",
            ValueKind::Bool => "true or false",
            _ => "a name",
        };
        return Err(bad(
            origin,
            k,
            format!("parameter takes {takes}: expected dist = \"choice\" or \"fixed\""),
        ));
    }
    let probes: Vec<toml::Value> = match &dist {
        Dist::Fixed(v) => vec![v.clone()],
        Dist::Choice { values, .. } => values.clone(),
        Dist::Uniform { lo, hi } | Dist::TruncatedNormal { lo, hi, .. } => {
            vec![toml::Value::Float(*lo), toml::Value::Float(*hi)]
        }
        // Checked against the whole valid range by `settle_tail`.
        Dist::Normal { .. } | Dist::LogNormal { .. } => vec![],
    };
    for v in &probes {
        check_value(base, key, v, origin, k)?;
    }
    settle_tail(dist, base, key, origin, k)
}

/// `[table]`: required by `design = "table"` and refused with any other design; the table's
/// keys are given nowhere else in `[sample]`.
fn table_input(
    design: Design,
    raw: &RawSpec,
    axes: &[(String, Vec<toml::Value>)],
    base: &toml::Table,
    origin: &str,
    dir: Option<&Path>,
) -> anyhow::Result<Option<TableInput>> {
    match (design, &raw.table) {
        (Design::Table, None) => Err(bad(origin, "table", "missing: design = \"table\" reads its cases from `[table] file = \"runs.csv\"` (or .parquet)")),
        (Design::Table, Some(t)) => {
            if !raw.sample.is_empty() {
                return Err(bad(origin, "sample", "design = \"table\" takes its inputs from the table: give fixed values in [base.set] and sampled ones as table columns"));
            }
            let swept: Vec<String> = axes.iter().map(|a| a.0.clone()).collect();
            table_file::load(t, base, &swept, origin, dir).map(Some)
        }
        (_, Some(_)) => Err(bad(origin, "table", format!("only with design = \"table\" (this study's design is {})", design.as_str()))),
        (_, None) => Ok(None),
    }
}

/// The case counts from `study.cases` / `study.replicates`, the sweep and the table.
fn counts(
    s: &RawStudy,
    axes: &[(String, Vec<toml::Value>)],
    table: Option<&TableInput>,
    origin: &str,
) -> anyhow::Result<Counts> {
    let has_sweep = !axes.is_empty();
    let count_key = if has_sweep {
        "study.replicates"
    } else {
        "study.cases"
    };
    let replicates = match table {
        Some(t) => table_count(s, count_key, t.rows.len() as u64, origin)?,
        None => written_count(s, has_sweep, origin)?,
    };
    if replicates == 0 {
        return Err(bad(origin, count_key, "0: expected at least 1"));
    }
    let too_many = || {
        bad(
            origin,
            "sweep",
            format!("too many cells (more than {MAX_CASES})"),
        )
    };
    let cells = axes.iter().try_fold(1u64, |c, (_, v)| {
        c.checked_mul(v.len() as u64)
            .filter(|c| *c <= MAX_CASES)
            .ok_or_else(too_many)
    })?;
    let total = cells
        .checked_mul(replicates)
        .filter(|t| *t <= MAX_CASES)
        .ok_or_else(|| {
            bad(
                origin,
                count_key,
                format!("{replicates}: expected at most {MAX_CASES} cases in all"),
            )
        })?;
    Ok(Counts {
        replicates,
        cells,
        total,
        count_key,
    })
}

/// The replicate count a spec writes: `cases` without a sweep, `replicates` with one.
fn written_count(s: &RawStudy, has_sweep: bool, origin: &str) -> anyhow::Result<u64> {
    match (has_sweep, s.cases, s.replicates) {
        (false, Some(n), None) => Ok(n),
        (true, None, Some(r)) => Ok(r),
        (false, _, Some(_)) => Err(bad(
            origin,
            "study.replicates",
            "only with a [sweep]; without one give `study.cases`",
        )),
        (false, None, None) => Err(bad(
            origin,
            "study.cases",
            if s.stop.is_some() {
                "missing: with `stop`, give the most cases to run (a stop rule alone may never end)"
            } else {
                "missing: give the number of cases"
            },
        )),
        (true, _, None) => Err(bad(
            origin,
            "study.replicates",
            "missing: a study with a [sweep] gives the replicates per cell",
        )),
        (true, Some(_), Some(_)) => Err(bad(
            origin,
            "study.cases",
            "with a [sweep] give `study.replicates` (cases = cells x replicates)",
        )),
    }
}

/// A table's replicate count is its row count; a count written beside it must agree.
fn table_count(s: &RawStudy, count_key: &str, rows: u64, origin: &str) -> anyhow::Result<u64> {
    for (key, n) in [("study.cases", s.cases), ("study.replicates", s.replicates)] {
        match n {
            Some(n) if key != count_key || n != rows => {
                return Err(bad(origin, key, format!("{n}: a table design has one case per row (per sweep cell): the table has {rows} rows; omit `{key}`")))
            }
            _ => {}
        }
    }
    Ok(rows)
}

/// The design against the counts and keys; returns the number of scramblings (1 unless a
/// Sobol' study asks for more).
fn check_design(
    design: Design,
    scramblings: Option<u32>,
    c: &Counts,
    samples: &[(String, Dist)],
    origin: &str,
) -> anyhow::Result<u32> {
    let (replicates, count_key) = (c.replicates, c.count_key);
    if matches!(design, Design::LatinHypercube | Design::Sobol) && replicates > 1 << 32 {
        return Err(bad(
            origin,
            count_key,
            format!(
                "{replicates}: {} supports at most 2^32 design points",
                design.as_str()
            ),
        ));
    }
    let random = samples.iter().filter(|(_, d)| d.is_random()).count();
    if design == Design::Sobol && random > SOBOL_MAX_DIMS {
        return Err(bad(
            origin,
            "sample",
            format!("{random} random keys: the Sobol' design supports at most {SOBOL_MAX_DIMS}"),
        ));
    }
    if design == Design::Saltelli {
        check_saltelli(origin, count_key, random, replicates)?;
    }
    let k = scramblings.unwrap_or(1);
    if scramblings.is_some() && design != Design::Sobol {
        return Err(bad(
            origin,
            "study.scramblings",
            format!(
                "only with design = \"sobol\" (this study's design is {})",
                design.as_str()
            ),
        ));
    }
    if !(1..=MAX_SCRAMBLINGS).contains(&k) {
        return Err(bad(
            origin,
            "study.scramblings",
            format!("{k}: expected 1 to {MAX_SCRAMBLINGS}"),
        ));
    }
    if k > 1 && !replicates.is_multiple_of(u64::from(k)) {
        return Err(bad(
            origin,
            count_key,
            format!(
                "{replicates}: with {k} scramblings expected a multiple of {k} (K·2^m, e.g. {})",
                u64::from(k) * (replicates / u64::from(k)).max(1).next_power_of_two()
            ),
        ));
    }
    Ok(k)
}

/// What `study check` and `study run` say about the design: a Latin hypercube's intervals are
/// conservative and it cannot be extended, nor can a table; a Sobol' block that is not a power
/// of two points loses accuracy.
fn design_warnings(design: Design, scramblings: u32, c: &Counts, origin: &str) -> Vec<String> {
    let per = c.replicates / u64::from(scramblings);
    match design {
        Design::LatinHypercube => {
            return vec![format!(
            "{origin}: design latin_hypercube: intervals that treat its rows as independent draws \
             are conservative (wider than the design's true error), and the study cannot be \
             extended: a new case count moves every stratum, so it is a new study"
        )]
        }
        Design::Table => {
            return vec![format!(
            "{origin}: design table: the {} rows are the design, so the study cannot be extended; \
             intervals treat the rows as independent draws, which holds only if the table was \
             drawn that way",
            c.replicates
        )]
        }
        Design::Sobol if !per.is_power_of_two() => {}
        _ => return Vec::new(),
    }
    let below = 1u64 << per.ilog2();
    let (what, unit) = match scramblings {
        1 => (String::new(), 1),
        k => (format!(" ({per} per scrambling)"), u64::from(k)),
    };
    vec![format!(
        "{origin}: `{}` = {}{what}: the Sobol' design is balanced only for a power of two points \
         (e.g. {} or {}); other counts lose part of its accuracy advantage over Monte Carlo",
        c.count_key,
        c.replicates,
        below * unit,
        below.saturating_mul(2) * unit
    )]
}

/// `study.cases_per_part`: at least 1, and at most `MAX_PARTS` part files in all.
fn parts(given: Option<u64>, total: u64, origin: &str) -> anyhow::Result<u64> {
    let cases_per_part = given.unwrap_or_else(|| default_cases_per_part(total));
    if cases_per_part == 0 {
        return Err(bad(
            origin,
            "study.cases_per_part",
            "0: expected at least 1",
        ));
    }
    let parts = total.div_ceil(cases_per_part);
    let max = super::exec::MAX_PARTS;
    if parts > max {
        return Err(bad(
            origin,
            "study.cases_per_part",
            format!(
                "{cases_per_part}: {total} cases would need {parts} part files: expected at \
                 most {max} (raise study.cases_per_part to at least {}, or split the study)",
                total.div_ceil(max)
            ),
        ));
    }
    Ok(cases_per_part)
}

/// `study.wall_limit_s`: a positive number of seconds, if given.
fn wall_limit(w: Option<f64>, origin: &str) -> anyhow::Result<Option<f64>> {
    match w {
        Some(w) if !(w.is_finite() && w > 0.0) => Err(bad(
            origin,
            "study.wall_limit_s",
            format!("{w}: expected a positive number of seconds"),
        )),
        w => Ok(w),
    }
}

/// `[trajectories]`: the retention policy and the sample interval.
fn trajectories(
    tr: &RawTrajectories,
    base: &toml::Table,
    total: u64,
    origin: &str,
) -> anyhow::Result<(Retention, f64)> {
    let sample_interval_s = tr.sample_interval_s.unwrap_or(60.0);
    if !(sample_interval_s.is_finite() && sample_interval_s > 0.0) {
        return Err(bad(
            origin,
            "trajectories.sample_interval_s",
            format!("{sample_interval_s}: expected a positive number of seconds"),
        ));
    }
    let time_limit_s = lookup(base, "events.time_limit_s")
        .and_then(|v| v.as_float())
        .unwrap_or(0.0);
    tether_core::check_trajectory_size(time_limit_s, sample_interval_s)
        .map_err(|e| bad(origin, "trajectories.sample_interval_s", e))?;
    if let Some(id) = tr.ids.iter().find(|id| **id >= total) {
        return Err(bad(
            origin,
            "trajectories.ids",
            format!("{id}: expected a case id below {total}"),
        ));
    }
    let retention = Retention {
        first: tr.first,
        ids: tr.ids.iter().copied().collect(),
        failed: tr.failed,
        slack: tr.slack,
    };
    Ok((retention, sample_interval_s))
}

/// The input columns: sweep axes, then sampled keys, then table keys.
fn input_columns(
    axes: &[(String, Vec<toml::Value>)],
    samples: &[(String, Dist)],
    table: Option<&TableInput>,
    base: &toml::Table,
) -> Vec<InputColumn> {
    let table_keys = table.map_or(&[][..], |t| &t.keys[..]);
    axes.iter()
        .map(|a| &a.0)
        .chain(samples.iter().map(|s| &s.0))
        .chain(table_keys)
        .map(|key| InputColumn {
            key: key.clone(),
            column: column_name(key),
            kind: lookup(base, key).map_or(ValueKind::Float, kind_of),
        })
        .collect()
}

/// The largest `tether.modes` any case can have (1 to 64).
fn max_modes(
    base: &toml::Table,
    axes: &[(String, Vec<toml::Value>)],
    samples: &[(String, Dist)],
    table: Option<&TableInput>,
) -> usize {
    let key = "tether.modes";
    let ints = |vals: &[toml::Value]| vals.iter().filter_map(toml::Value::as_integer).max();
    let mut m = lookup(base, key)
        .and_then(toml::Value::as_integer)
        .unwrap_or(1);
    for (_, v) in axes.iter().filter(|a| a.0 == key) {
        m = m.max(ints(v).unwrap_or(0));
    }
    for (_, d) in samples.iter().filter(|s| s.0 == key) {
        match d {
            Dist::Fixed(v) => m = v.as_integer().unwrap_or(m),
            Dist::Choice { values, .. } => m = ints(values).unwrap_or(m),
            _ => {}
        }
    }
    if let Some((j, t)) = table.and_then(|t| t.keys.iter().position(|k| k == key).map(|j| (j, t))) {
        let column: Vec<toml::Value> = t.rows.iter().map(|r| r[j].clone()).collect();
        m = ints(&column).unwrap_or(m);
    }
    m.clamp(1, 64) as usize
}

impl Study {
    /// Reads and validates a spec file (a `base.config` path is relative to it).
    pub fn from_file(path: &Path) -> anyhow::Result<Study> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError(format!("{origin}: cannot read: {e}")))?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "study".into());
        Study::from_text(&text, &origin, path.parent(), &stem)
    }

    /// Validates spec text; `origin` names it in errors, `dir` resolves `base.config`.
    pub fn from_text(
        text: &str,
        origin: &str,
        dir: Option<&Path>,
        default_name: &str,
    ) -> anyhow::Result<Study> {
        let raw: RawSpec = toml::from_str(text)
            .map_err(|e| InputError(format!("{origin}: {}", e.to_string().trim_end())))?;
        Study::validate(raw, origin, dir, default_name)
    }

    /// Stage 2: validation, one table of the spec at a time, then the canonical form.
    pub fn validate(
        raw: RawSpec,
        origin: &str,
        dir: Option<&Path>,
        default_name: &str,
    ) -> anyhow::Result<Study> {
        let s = &raw.study;
        let name = s.name.clone().unwrap_or_else(|| default_name.to_string());
        check_name(origin, &name)?;
        let design = s.design.unwrap_or(Design::MonteCarlo);
        let base = base_table(&raw.base, origin, dir)?;
        let axes = sweep_axes(&raw.sweep, &base, origin)?;
        let samples = sampled_keys(&raw.sample, &axes, &base, origin)?;
        let table = table_input(design, &raw, &axes, &base, origin, dir)?;
        let mut warnings: Vec<String> = samples
            .iter()
            .filter_map(|(key, dist)| mostly_invalid(&base, key, dist, origin))
            .collect();
        let counts = counts(s, &axes, table.as_ref(), origin)?;
        let scramblings = check_design(design, s.scramblings, &counts, &samples, origin)?;
        warnings.extend(design_warnings(design, scramblings, &counts, origin));
        let cases_per_part = parts(s.cases_per_part, counts.total, origin)?;
        let wall_limit_s = wall_limit(s.wall_limit_s, origin)?;
        let stop = match &s.stop {
            Some(t) => Some(super::stop::parse(t, origin)?),
            None => None,
        };
        if stop.is_some() {
            super::stop::check_design(counts.cells, design.as_str(), cases_per_part, origin)?;
        }
        let (retention, sample_interval_s) =
            trajectories(&raw.trajectories, &base, counts.total, origin)?;
        let inputs = input_columns(&axes, &samples, table.as_ref(), &base);
        let max_modes = max_modes(&base, &axes, &samples, table.as_ref());
        let sampler = Sampler::new(design, s.seed, counts.replicates, scramblings, &samples);
        let mut study = Study {
            name,
            description: s.description.clone().unwrap_or_default(),
            seed: s.seed,
            design,
            scramblings,
            replicates: counts.replicates,
            cells: counts.cells,
            base,
            samples,
            axes,
            table,
            sampler,
            retention,
            sample_interval_s,
            wall_limit_s,
            cases_per_part,
            stop,
            inputs,
            max_modes,
            canonical: String::new(),
            hash: String::new(),
            warnings,
        };
        let canon = study.canonical_form(&raw, origin)?;
        study.canonical = toml::to_string(&canon)
            .map_err(|e| anyhow::anyhow!("cannot render the canonical spec: {e}"))?;
        study.hash = Sha256::digest(study.canonical.as_bytes())
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        if let Some(rule) = &study.stop {
            let columns = super::dataset::cases_schema(&study)
                .fields()
                .iter()
                .map(|f| f.name().clone())
                .collect::<Vec<_>>();
            super::stop::check_columns(rule, &columns, origin)?;
        }
        Ok(study)
    }

    /// The canonical spec: every default filled in, the base as the full parameter tree, axes
    /// as value lists, distributions with their settled tail policies, a table's values inline.
    fn canonical_form(&self, raw: &RawSpec, origin: &str) -> anyhow::Result<RawSpec> {
        let has_sweep = !self.axes.is_empty();
        let r = &self.retention;
        Ok(RawSpec {
            study: RawStudy {
                name: Some(self.name.clone()),
                description: raw.study.description.clone(),
                seed: self.seed,
                design: Some(self.design),
                scramblings: (self.scramblings > 1).then_some(self.scramblings),
                cases: (!has_sweep).then_some(self.replicates),
                replicates: has_sweep.then_some(self.replicates),
                cases_per_part: Some(self.cases_per_part),
                wall_limit_s: self.wall_limit_s,
                stop: self.stop.as_ref().map(super::stop::to_table),
            },
            base: RawBase {
                preset: raw.base.preset.clone(),
                config: None,
                set: config::to_table(&config::finish(self.base.clone(), origin)?),
            },
            sample: self
                .samples
                .iter()
                .map(|(k, d)| (k.clone(), dist_to_value(d)))
                .collect(),
            sweep: self
                .axes
                .iter()
                .map(|(k, v)| {
                    let mut t = toml::Table::new();
                    t.insert("values".into(), toml::Value::Array(v.clone()));
                    (k.clone(), toml::Value::Table(t))
                })
                .collect(),
            table: self.table.as_ref().map(TableInput::to_raw),
            trajectories: RawTrajectories {
                sample_interval_s: Some(self.sample_interval_s),
                first: r.first,
                ids: r.ids.iter().copied().collect(),
                failed: r.failed,
                slack: r.slack,
            },
        })
    }

    /// Study name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The question the study answers.
    pub fn description(&self) -> &str {
        &self.description
    }
    /// Study seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }
    /// Design.
    pub fn design(&self) -> Design {
        self.design
    }
    /// Independent scramblings of a Sobol' design (1 for every other design).
    pub fn scramblings(&self) -> u32 {
        self.scramblings
    }
    /// The scrambling a replicate belongs to (the `scrambling` column): replicates are
    /// interleaved, r = K·i + s for point i of scrambling s, so any prefix of K·2^m replicates
    /// holds the first 2^m points of every scrambling.
    pub fn scrambling_of(&self, replicate: u64) -> u32 {
        (replicate % u64::from(self.scramblings)) as u32
    }
    /// The inputs of a table design.
    pub fn table(&self) -> Option<&TableInput> {
        self.table.as_ref()
    }
    /// Replicates per cell (the case count without a sweep).
    pub fn replicates(&self) -> u64 {
        self.replicates
    }
    /// Sweep cells (1 without a sweep).
    pub fn cells(&self) -> u64 {
        self.cells
    }
    /// Total cases.
    pub fn total(&self) -> u64 {
        self.cells * self.replicates
    }
    /// Cases per part file.
    pub fn cases_per_part(&self) -> u64 {
        self.cases_per_part
    }
    /// The sequential stopping rule, if any.
    pub fn stop(&self) -> Option<&super::stop::StopRule> {
        self.stop.as_ref()
    }
    /// Number of part files.
    pub fn parts(&self) -> u64 {
        self.total().div_ceil(self.cases_per_part)
    }
    /// Case ids of part `p`.
    pub fn part_range(&self, p: u64) -> std::ops::Range<u64> {
        let a = p * self.cases_per_part;
        a..(a + self.cases_per_part).min(self.total())
    }
    /// Sweep axes (sorted by key; the last varies fastest along the cell id).
    pub fn axes(&self) -> &[(String, Vec<toml::Value>)] {
        &self.axes
    }
    /// Sampled keys (sorted).
    pub fn samples(&self) -> &[(String, Dist)] {
        &self.samples
    }
    /// Input columns: axes, then sampled keys, then table keys.
    pub fn inputs(&self) -> &[InputColumn] {
        &self.inputs
    }
    /// Trajectory retention.
    pub fn retention(&self) -> &Retention {
        &self.retention
    }
    /// Trajectory sample interval [s].
    pub fn sample_interval_s(&self) -> f64 {
        self.sample_interval_s
    }
    /// Per-case wall-clock limit [s].
    pub fn wall_limit_s(&self) -> Option<f64> {
        self.wall_limit_s
    }
    /// Largest number of modes of any case (trajectory columns q1_m…).
    pub fn max_modes(&self) -> usize {
        self.max_modes
    }
    /// The canonical spec text (what the hash covers).
    pub fn canonical(&self) -> &str {
        &self.canonical
    }
    /// SHA-256 of the canonical spec, hex.
    pub fn hash(&self) -> &str {
        &self.hash
    }
    /// Legal inputs that are almost surely mistakes (printed by `study check` and `run`).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// `study.toml` of a dataset: a header, then the canonical spec.
    pub fn study_toml(&self) -> String {
        let mut s = String::new();
        for line in self.description.lines() {
            s.push_str(&format!("# {}\n", escape_controls(line)));
        }
        s.push_str(&format!(
            "# tether study `{}` as run: self-contained (the base is the full parameter tree).\n# spec sha256 {} (of the text below this header)\n",
            self.name, self.hash
        ));
        s.push_str(&self.canonical);
        s
    }

    /// The axis values of a sweep cell.
    pub fn cell_values(&self, cell: u64) -> Vec<toml::Value> {
        let mut rem = cell;
        let mut out = vec![toml::Value::Boolean(false); self.axes.len()];
        for (i, (_, vals)) in self.axes.iter().enumerate().rev() {
            let n = vals.len() as u64;
            out[i] = vals[(rem % n) as usize].clone();
            rem /= n;
        }
        out
    }

    /// The (key, value) pairs of a table design's row (nothing for other designs).
    fn table_row(&self, replicate: u64) -> Vec<(String, toml::Value)> {
        self.table.as_ref().map_or_else(Vec::new, |t| {
            t.keys
                .iter()
                .cloned()
                .zip(t.rows[replicate as usize].iter().cloned())
                .collect()
        })
    }

    /// The inputs of case `id` (< [`Study::total`]), computed from the id alone.
    pub fn case(&self, id: u64) -> CaseInputs {
        let cell = id / self.replicates;
        let replicate = id % self.replicates;
        let mut t = self.base.clone();
        let mut err: Option<String> = None;
        let settings = self
            .axes
            .iter()
            .map(|a| a.0.clone())
            .zip(self.cell_values(cell))
            .chain(
                self.samples
                    .iter()
                    .map(|s| s.0.clone())
                    .zip(self.sampler.values(replicate)),
            )
            .chain(self.table_row(replicate));
        for (key, v) in settings {
            let shown = v.to_string();
            if let Err(e) = config::set_key(&mut t, &key, v, "sample") {
                err.get_or_insert(format!("`{key}` = {shown}: {e}"));
            }
        }
        let values = self
            .inputs
            .iter()
            .map(|c| {
                lookup(&t, &c.key)
                    .cloned()
                    .unwrap_or(toml::Value::Boolean(false))
            })
            .collect();
        let params = match err {
            Some(e) => Err(e),
            None => config::finish(t, "case").map_err(|e| match e {
                config::ConfigError::Invalid { err, .. } => err.to_string(),
                other => other.to_string(),
            }),
        };
        CaseInputs {
            case_id: id,
            cell,
            replicate,
            values,
            params,
        }
    }
}

fn check_value(
    base: &toml::Table,
    key: &str,
    v: &toml::Value,
    origin: &str,
    spec_key: &str,
) -> anyhow::Result<()> {
    if let Some(f) = v.as_float() {
        finite(origin, spec_key, f)?;
    }
    let mut t = base.clone();
    config::set_key(
        &mut t,
        key,
        v.clone(),
        &format!("{origin} [{}]", spec_key.split('.').next().unwrap_or("")),
    )?;
    if let Err(e) = config::finish(t, origin) {
        let msg = match e {
            config::ConfigError::Invalid { err, .. } => {
                format!("value {v} out of range: expected {}", err.expected)
            }
            other => other.to_string(),
        };
        return Err(bad(origin, spec_key, msg));
    }
    Ok(())
}

/// Probabilities at which [`mostly_invalid`] probes a distribution: the midpoints of 64 equal
/// slices of probability.
const PROBES: u32 = 64;

/// A warning when most of a sampled key's probability mass lies outside the values its
/// parameter accepts (every such draw becomes a `failed` row): probes the quantiles at the
/// midpoints of [`PROBES`] equal slices of probability.
fn mostly_invalid(base: &toml::Table, key: &str, dist: &Dist, origin: &str) -> Option<String> {
    if !matches!(
        dist,
        Dist::Uniform { .. } | Dist::Normal { .. } | Dist::LogNormal { .. }
    ) {
        return None; // fixed values, choices and truncation bounds are checked one by one
    }
    let valid = (0..PROBES)
        .filter(|i| {
            let u = (f64::from(*i) + 0.5) / f64::from(PROBES);
            check_value(base, key, &dist.quantile(u), origin, key).is_ok()
        })
        .count();
    let invalid = 1.0 - valid as f64 / f64::from(PROBES);
    (invalid > 0.5).then(|| {
        format!(
            "{origin}: `sample.{key}`: about {:.0} % of the draws lie outside the values the \
             parameter accepts; each such case will be a `failed` row (narrow the distribution \
             or use a truncated one)",
            100.0 * invalid
        )
    })
}

/// A number > 0 (a standard deviation).
fn positive(origin: &str, key: &str, v: f64) -> anyhow::Result<f64> {
    finite(origin, key, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(bad(origin, key, format!("{v}: expected a number > 0")))
    }
}

/// Finite bounds with lo < hi.
fn ordered(origin: &str, k: &str, lo: f64, hi: f64) -> anyhow::Result<()> {
    finite(origin, &format!("{k}.lo"), lo)?;
    finite(origin, &format!("{k}.hi"), hi)?;
    if lo < hi {
        Ok(())
    } else {
        Err(bad(
            origin,
            k,
            format!(
                "lo = {lo}, hi = {hi}: expected lo < hi (for a single value use dist = \"fixed\")"
            ),
        ))
    }
}

/// Stage 2 of one distribution table (its parameter's range is checked later).
fn to_dist(rd: RawDist, origin: &str, k: &str) -> anyhow::Result<Dist> {
    let fin = |name: &str, v: f64| finite(origin, &format!("{k}.{name}"), v);
    let pos = |name: &str, v: f64| positive(origin, &format!("{k}.{name}"), v);
    Ok(match rd {
        RawDist::Fixed { value } => {
            if value.is_table() || value.is_array() {
                return Err(bad(
                    origin,
                    &format!("{k}.value"),
                    "expected a single value",
                ));
            }
            Dist::Fixed(value)
        }
        RawDist::Uniform { lo, hi } => {
            ordered(origin, k, lo, hi)?;
            Dist::Uniform { lo, hi }
        }
        RawDist::Normal {
            mean,
            std,
            truncate,
            on_invalid,
        } => Dist::Normal {
            mean: fin("mean", mean)?,
            std: pos("std", std)?,
            tail: requested_tail(truncate, on_invalid, origin, k)?,
        },
        RawDist::TruncatedNormal { mean, std, lo, hi } => {
            fin("mean", mean)?;
            pos("std", std)?;
            ordered(origin, k, lo, hi)?;
            let mass = truncated_mass(mean, std, lo, hi);
            if mass.is_nan() || mass <= 1e-12 {
                return Err(bad(origin, k, format!("[{lo}, {hi}] holds probability {mass:e} of the normal: expected an interval nearer the mean")));
            }
            Dist::TruncatedNormal { mean, std, lo, hi }
        }
        RawDist::Lognormal {
            mu,
            sigma,
            truncate,
            on_invalid,
        } => Dist::LogNormal {
            mu: fin("mu", mu)?,
            sigma: pos("sigma", sigma)?,
            tail: requested_tail(truncate, on_invalid, origin, k)?,
        },
        RawDist::Choice { values, weights } => choice(values, weights, origin, k)?,
    })
}

/// A choice: at least one value, one finite weight ≥ 0 per value (default equal), positive sum.
fn choice(
    values: Vec<toml::Value>,
    weights: Option<Vec<f64>>,
    origin: &str,
    k: &str,
) -> anyhow::Result<Dist> {
    let wk = format!("{k}.weights");
    if values.is_empty() {
        return Err(bad(
            origin,
            &format!("{k}.values"),
            "expected at least one value",
        ));
    }
    let weights = weights.unwrap_or_else(|| vec![1.0; values.len()]);
    if weights.len() != values.len() {
        let msg = format!(
            "{} weights for {} values: expected one per value",
            weights.len(),
            values.len()
        );
        return Err(bad(origin, &wk, msg));
    }
    if weights.iter().any(|w| !(w.is_finite() && *w >= 0.0)) || weights.iter().sum::<f64>() <= 0.0 {
        return Err(bad(
            origin,
            &wk,
            "expected finite weights >= 0 with a positive sum",
        ));
    }
    Ok(Dist::Choice { values, weights })
}

/// The tail policy a distribution table asks for, before the valid range is known: `Inside`
/// (no option: refused later if a draw can leave the range), `Fail` or `Truncate` (their numbers
/// are filled in by `settle_tail`).
fn requested_tail(
    truncate: bool,
    on_invalid: Option<OnInvalid>,
    origin: &str,
    k: &str,
) -> anyhow::Result<Tail> {
    match (truncate, on_invalid) {
        (true, Some(_)) => Err(bad(
            origin,
            k,
            "`truncate = true` and `on_invalid = \"fail\"`: expected one of them",
        )),
        (true, None) => Ok(Tail::Truncate {
            lo_z: f64::NAN,
            hi_z: f64::NAN,
        }),
        (false, Some(OnInvalid::Fail)) => Ok(Tail::Fail { outside: f64::NAN }),
        (false, None) => Ok(Tail::Inside),
    }
}

/// `x` rounded to nine significant digits of `scale`, in plain decimal form.
fn near(x: f64, scale: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let d = (8 - scale.abs().log10().floor() as i32).clamp(0, 30) as usize;
    let s = format!("{x:.d$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// Checks a normal or lognormal against its parameter's whole valid range (found by bisection on
/// the per-value check from the median outwards): refused when draws can leave it and the spec
/// gave no option; otherwise the policy gets its probability outside or its truncation bounds.
fn settle_tail(
    dist: Dist,
    base: &toml::Table,
    key: &str,
    origin: &str,
    k: &str,
) -> anyhow::Result<Dist> {
    let (what, centre, scale, log, tail) = match &dist {
        Dist::Normal { mean, std, tail } => (
            format!("normal(mean = {mean}, std = {std})"),
            *mean,
            *std,
            false,
            *tail,
        ),
        Dist::LogNormal { mu, sigma, tail } => (
            format!("lognormal(mu = {mu}, sigma = {sigma})"),
            *mu,
            *sigma,
            true,
            *tail,
        ),
        _ => return Ok(dist),
    };
    let x = |z: f64| {
        let y = centre + scale * z;
        if log {
            y.exp()
        } else {
            y
        }
    };
    check_value(base, key, &toml::Value::Float(x(0.0)), origin, k)?;
    let (lo_z, hi_z) = valid_z_interval(&mut |z| {
        let v = x(z);
        v.is_finite() && check_value(base, key, &toml::Value::Float(v), origin, k).is_ok()
    });
    let (below, above) = outside_mass(lo_z, hi_z);
    let outside = below + above;
    let at = |z: f64| near(x(z), if log { x(z) } else { scale });
    let tail = match tail {
        Tail::Inside if outside >= NEGLIGIBLE_OUTSIDE => {
            let mut parts = Vec::new();
            if below >= NEGLIGIBLE_OUTSIDE / 2.0 {
                parts.push(format!("{} % below {}", sig(100.0 * below), at(lo_z)));
            }
            if above >= NEGLIGIBLE_OUTSIDE / 2.0 {
                parts.push(format!("{} % above {}", sig(100.0 * above), at(hi_z)));
            }
            return Err(bad(origin, k, format!(
                "{what} draws outside the parameter's valid range with probability {} ({}): give `truncate = true` to sample it restricted to the valid range, or `on_invalid = \"fail\"` to run those draws as failed cases",
                sig(outside),
                parts.join(", ")
            )));
        }
        Tail::Inside => Tail::Inside,
        Tail::Fail { .. } => Tail::Fail { outside },
        Tail::Truncate { .. } => {
            if 1.0 - outside <= 1e-12 {
                return Err(bad(origin, k, format!("{what}: the parameter's valid range holds probability {:e} of it: expected a distribution nearer the range", 1.0 - outside)));
            }
            Tail::Truncate { lo_z, hi_z }
        }
    };
    Ok(match dist {
        Dist::Normal { mean, std, .. } => Dist::Normal { mean, std, tail },
        Dist::LogNormal { mu, sigma, .. } => Dist::LogNormal { mu, sigma, tail },
        other => other,
    })
}

/// A Saltelli design needs 1 to 16 random keys and N·(k+2) replicates with N a power of two.
fn check_saltelli(origin: &str, count_key: &str, k: usize, replicates: u64) -> anyhow::Result<()> {
    if k == 0 || k > super::saltelli::MAX_KEYS {
        return Err(bad(
            origin,
            "sample",
            format!(
                "{k} random keys: the saltelli design needs 1 to {}",
                super::saltelli::MAX_KEYS
            ),
        ));
    }
    let per = k as u64 + 2;
    let n = replicates / per;
    if !replicates.is_multiple_of(per) || n < 2 || !n.is_power_of_two() || n > 1 << 32 {
        let lo = (replicates / per).max(2).next_power_of_two() / 2;
        return Err(bad(
            origin,
            count_key,
            format!(
                "{replicates}: the saltelli design with k = {k} random keys needs N·(k+2) = N·{per} replicates with N a power of two ≥ 2, e.g. {} (N = {}) or {} (N = {})",
                lo.max(2) * per,
                lo.max(2),
                lo.max(2) * 2 * per,
                lo.max(2) * 2
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_axis_values_are_the_decimals_a_person_writes() {
        // Literal decimals as written: the naive from + i*(to - from)/(n - 1) gives
        // 0.30000000000000004 and 0.35000000000000003 here.
        assert_eq!(axis_values(0.25, 0.45, 5), [0.25, 0.3, 0.35, 0.4, 0.45]);
        assert_eq!(
            axis_values(-0.3, 0.3, 7),
            [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3]
        );
        assert_eq!(axis_values(1.27e-4, 2.0e-4, 3), [1.27e-4, 1.635e-4, 2.0e-4]);
        assert_eq!(axis_values(1.0e10, 1.5e11, 3), [1.0e10, 8.0e10, 1.5e11]);
        assert_eq!(axis_values(0.5, 0.5, 1), [0.5]);
        // No short decimal step: 9 decimals hold 1/3 to 1e-9 of the step.
        assert_eq!(
            axis_values(0.0, 1.0, 4),
            [0.0, 0.333333333, 0.666666667, 1.0]
        );
    }

    #[test]
    fn default_parts_are_small_powers_of_two_and_always_fit() {
        // Small and mid-sized studies: ⌈N/16⌉ within 16..=256.
        assert_eq!(default_cases_per_part(1), 16);
        assert_eq!(default_cases_per_part(1000), 63);
        assert_eq!(default_cases_per_part(4096), 256);
        assert_eq!(default_cases_per_part(100_000), 256);
        let max = super::super::exec::MAX_PARTS;
        for total in [
            1u64,
            255,
            4096,
            1 << 20,
            256 * max,
            256 * max + 1,
            1_000_000_000_000,
            1 << 40,
            u64::MAX / 2,
        ] {
            let cpp = default_cases_per_part(total);
            assert!(
                total.div_ceil(cpp) <= max,
                "{total} cases in parts of {cpp}"
            );
            if total.is_power_of_two() {
                assert!(cpp.is_power_of_two(), "{total} cases in parts of {cpp}");
            }
            if total <= 256 * max {
                assert!(cpp <= 256, "{total} cases in parts of {cpp}");
            }
        }
    }

    const SPEC: &str = r#"
[study]
seed = 5
cases = 10
[base]
preset = "paper-thrust"
[base.set]
"initial.length_m" = 10000
[sample]
"initial.alpha_rad" = { dist = "normal", mean = -0.1, std = 0.02 }
[sample.initial]
beta_rad = { dist = "uniform", lo = 0.05, hi = 0.15 }
[sample.tether]
modes = { dist = "choice", values = [2, 3] }
"#;

    fn study(text: &str) -> anyhow::Result<Study> {
        Study::from_text(text, "t.toml", None, "t")
    }

    #[test]
    fn parses_and_round_trips_canonical() {
        let s = study(SPEC).unwrap();
        assert_eq!(s.total(), 10);
        assert_eq!(s.inputs().len(), 3);
        assert_eq!(s.max_modes(), 3);
        let again = study(s.canonical()).unwrap();
        assert_eq!(again.hash(), s.hash());
        for id in 0..10 {
            assert_eq!(again.case(id).values, s.case(id).values);
        }
        let c = s.case(3);
        let p = c.params.unwrap();
        assert_eq!(p.initial.length_m, 10000.0);
        assert_eq!(c.values[0].as_float(), Some(p.initial.alpha_rad));
    }

    #[test]
    fn control_characters_are_escaped_in_the_study_toml_header() {
        let text = SPEC.replace(
            "seed = 5",
            "seed = 5\ndescription = \"a\\rb\\u0000c\\nd\\te\"",
        );
        let s = study(&text).unwrap();
        let toml = s.study_toml();
        assert!(toml.starts_with("# a\\rb\\u{0}c\n# d\te\n"), "{toml}");
        assert_eq!(study(&toml).unwrap().hash(), s.hash());
    }

    #[test]
    fn sweep_cells_and_common_random_numbers() {
        let text = SPEC.replace("cases = 10", "replicates = 4") + "[sweep]\n\"thrusters.zeta\" = [5.0, 10.0, 20.0]\n\"control.retrieval_rate_per_s\" = { from = 1e-4, to = 2e-4, steps = 2 }\n";
        let s = study(&text).unwrap();
        assert_eq!(s.cells(), 6);
        assert_eq!(s.total(), 24);
        // Replicate k draws the same dispersions in every cell.
        for k in 0..4 {
            let a = s.case(k);
            let b = s.case(5 * 4 + k);
            assert_eq!(a.values[2..], b.values[2..]);
            assert_ne!(a.values[..2], b.values[..2]);
        }
    }

    #[test]
    fn scrambling_zero_is_the_one_scrambling_point_set() {
        let spec = "[study]\nseed = 4\ndesign = \"sobol\"\nSCRAMBLINGScases = N\n[sample]\n\"initial.alpha_rad\" = { dist = \"uniform\", lo = -0.2, hi = 0.2 }\n";
        let one = study(&spec.replace("SCRAMBLINGS", "").replace("N", "8")).unwrap();
        let four = study(
            &spec
                .replace("SCRAMBLINGS", "scramblings = 4\n")
                .replace("N", "32"),
        )
        .unwrap();
        assert_eq!((one.scramblings(), four.scramblings()), (1, 4));
        // Interleaved: replicate 4i of the K = 4 study is point i of scrambling 0, which is
        // point i of the one-scrambling study (same Owen seed).
        for i in 0..8 {
            assert_eq!(four.scrambling_of(4 * i), 0);
            assert_eq!(four.case(4 * i).values, one.case(i).values, "point {i}");
            assert_ne!(four.case(4 * i + 1).values, one.case(i).values, "point {i}");
        }
        // The canonical form keeps K (and the hash changes with it); K = 1 writes nothing.
        assert!(four.canonical().contains("scramblings = 4"));
        assert!(!one.canonical().contains("scramblings"));
        assert_eq!(study(four.canonical()).unwrap().hash(), four.hash());
    }

    #[test]
    fn an_inline_table_round_trips_through_the_canonical_form() {
        let spec = "[study]\nseed = 1\ndesign = \"table\"\n[table]\ncolumns = [\"tether.modes\", \"initial.alpha_rad\"]\nrows = [[2, -0.1], [3, 0.05]]\n";
        let s = study(spec).unwrap();
        assert_eq!(s.total(), 2);
        // Keys sorted; values of each key's type.
        let t = s.table().unwrap();
        assert_eq!(t.keys, ["initial.alpha_rad", "tether.modes"]);
        assert_eq!(
            s.case(1).values,
            [toml::Value::Float(0.05), toml::Value::Integer(3)]
        );
        assert_eq!(s.max_modes(), 3);
        assert_eq!(study(s.canonical()).unwrap().hash(), s.hash());
    }

    #[test]
    fn bad_inputs_name_the_key() {
        let cases = [
            (
                SPEC.replace("std = 0.02", "std = -0.02"),
                "sample.initial.alpha_rad.std",
            ),
            (
                SPEC.replace("lo = 0.05, hi = 0.15", "lo = 0.15, hi = 0.05"),
                "lo < hi",
            ),
            (SPEC.replace("cases = 10", "cases = 0"), "study.cases"),
            (SPEC.replace("mean = -0.1", "mean = nan"), "finite"),
            (SPEC.replace("mean = -0.1", "mena = -0.1"), "mena"),
            (SPEC.replace("seed = 5", "seed = 5\nsed = 1"), "sed"),
            (SPEC.replace("seed = 5", "seed = \"x\""), "seed"),
            (
                SPEC.replace("values = [2, 3]", "values = [2, 12]"),
                "1 to 8",
            ),
            (
                SPEC.replace(
                    "\"initial.length_m\" = 10000",
                    "\"initial.lenght_m\" = 10000",
                ),
                "initial.lenght_m",
            ),
            (
                SPEC.replace("\"initial.alpha_rad\"", "\"initial.alpha\""),
                "initial.alpha",
            ),
            (SPEC.replace("[study]", "[study\n"), "TOML"),
            (
                SPEC.replace("[sample.initial]", "[sample.initial]\nalpha_rad = 0.1"),
                "sample.initial.alpha_rad`: given twice",
            ),
            (
                SPEC.replace("[base.set]", "[base.set]\ninitial = { length_m = 9000 }"),
                "`initial.length_m` is given twice",
            ),
            (
                SPEC.replace("seed = 5", "seed = 5\nname = \"..\""),
                "study.name",
            ),
            (
                SPEC.replace("seed = 5", "seed = 5\nname = \"a/b\""),
                "study.name",
            ),
            (
                SPEC.replace(
                    "\"initial.alpha_rad\" = { dist = \"normal\", mean = -0.1, std = 0.02 }",
                    "\"thrusters.inplane_threshold_rad\" = 0.3",
                ),
                "thrusters.inplane_threshold_rad",
            ),
            (
                SPEC.replace(
                    "modes = { dist = \"choice\", values = [2, 3] }",
                    "modes = { dist = \"uniform\", lo = 2, hi = 3 }",
                ),
                "choice",
            ),
        ];
        for (text, want) in cases {
            let e = format!("{:#}", study(&text).unwrap_err());
            assert!(e.contains(want), "{want}: {e}");
            assert!(e.contains("t.toml"), "{e}");
        }
    }
}
