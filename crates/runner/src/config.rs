//! Parameter files and overrides: resolves a preset, an optional TOML parameter file and
//! `KEY=VALUE` overrides into validated [`Params`], and prints the resolved tree as commented
//! TOML or as the Markdown table of docs/parameters.md. Keys, types, ranges and the printed
//! documentation all come from the parameter table `tether_core::params::PARAMS`. Every error
//! names its origin (file or `--set`), the dotted key and what was expected.

use std::path::Path;
use tether_core::params::{param, Kind, Param, Params, Preset, Value, PARAMS, PRESETS, RELATIONS};

/// Error in a parameter source. The runner exits with code 2 on it.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// File could not be read.
    #[error("{file}: cannot read: {err}")]
    Read {
        /// File.
        file: String,
        /// OS error.
        err: std::io::Error,
    },
    /// TOML syntax error.
    #[error("{origin}: malformed TOML: {msg}")]
    Syntax {
        /// File or `--set`.
        origin: String,
        /// Parser message (with line and column).
        msg: String,
    },
    /// Unknown key.
    #[error("{origin}: unknown parameter key `{key}`{hint}")]
    UnknownKey {
        /// File or `--set`.
        origin: String,
        /// Dotted key.
        key: String,
        /// "; did you mean ...?" or empty.
        hint: String,
    },
    /// Wrong value type.
    #[error("{origin}: parameter `{key}`: expected {expected}, got `{got}`")]
    WrongType {
        /// File or `--set`.
        origin: String,
        /// Dotted key.
        key: String,
        /// Expected type and unit.
        expected: String,
        /// The value given.
        got: String,
    },
    /// Unknown preset.
    #[error("{origin}: unknown preset `{name}`; expected one of: {known}")]
    UnknownPreset {
        /// Where it was named.
        origin: String,
        /// The name.
        name: String,
        /// Known names.
        known: String,
    },
    /// Malformed `--set` argument.
    #[error("--set `{arg}`: expected KEY=VALUE, e.g. `tether.modes=4`")]
    BadSet {
        /// The argument.
        arg: String,
    },
    /// The same key given twice (e.g. as `"a.b" = ...` and as `[a] b = ...`).
    #[error("{origin}: parameter `{key}` is given twice (as a dotted key and in a table?): expected each key once")]
    DuplicateKey {
        /// File or `--set`.
        origin: String,
        /// Dotted key.
        key: String,
    },
    /// Out-of-range value.
    #[error("{origin}: {err}")]
    Invalid {
        /// File or `--set`.
        origin: String,
        /// The range error.
        err: tether_core::ParamError,
    },
}

/// Names of all presets, comma-separated.
pub fn preset_names() -> String {
    PRESETS
        .iter()
        .map(|p| p.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The preset of this name as a TOML table.
pub fn preset_table(name: &str, origin: &str) -> Result<toml::Table, ConfigError> {
    let preset = Preset::by_name(name).ok_or_else(|| ConfigError::UnknownPreset {
        origin: origin.to_string(),
        name: name.to_string(),
        known: preset_names(),
    })?;
    Ok(to_table(&(preset.build)()))
}

/// Serializes parameters to a TOML table.
pub fn to_table(p: &Params) -> toml::Table {
    match toml::Value::try_from(p) {
        Ok(toml::Value::Table(t)) => t,
        // Params is a struct of plain fields: it always serializes to a table.
        _ => unreachable!("Params serializes to a TOML table"),
    }
}

/// `prefix.k`, or `k` at the top level.
pub fn dotted(prefix: &str, k: &str) -> String {
    if prefix.is_empty() {
        k.to_string()
    } else {
        format!("{prefix}.{k}")
    }
}

/// Every leaf of a table with its dotted key, in order; an empty table counts as a leaf.
fn leaves(t: &toml::Table) -> Vec<(String, &toml::Value)> {
    fn walk<'a>(prefix: &str, t: &'a toml::Table, out: &mut Vec<(String, &'a toml::Value)>) {
        for (k, v) in t {
            let key = dotted(prefix, k);
            match v {
                toml::Value::Table(sub) if !sub.is_empty() => walk(&key, sub, out),
                _ => out.push((key, v)),
            }
        }
    }
    let mut out = Vec::new();
    walk("", t, &mut out);
    out
}

/// All dotted leaf keys of a table, in order.
pub fn leaf_keys(t: &toml::Table) -> Vec<String> {
    leaves(t).into_iter().map(|(k, _)| k).collect()
}

fn lookup_mut<'a>(t: &'a mut toml::Table, key: &str) -> Option<&'a mut toml::Value> {
    let mut parts = key.split('.');
    let first = parts.next()?;
    let mut v = t.get_mut(first)?;
    for p in parts {
        v = v.as_table_mut()?.get_mut(p)?;
    }
    Some(v)
}

/// What a `--set` or file value of this key must look like: type, unit, range and meaning.
fn expected_for(row: &Param) -> String {
    let unit = match row.unit {
        "" | "-" => String::new(),
        u => format!(" [{u}]"),
    };
    let what = match row.kind {
        Kind::Real { .. } => format!("a number{unit} in {}", row.range_text()),
        _ => format!("{}{unit}", row.expected()),
    };
    format!("{what} ({})", row.meaning)
}

/// The value, converted to the TOML type of the key, or given back if it does not fit: an
/// integer is accepted for a real-valued key; a choice must be one of the key's names.
fn coerce(row: &Param, v: toml::Value) -> Result<toml::Value, toml::Value> {
    match (row.kind, v) {
        (Kind::Real { .. }, toml::Value::Integer(i)) => Ok(toml::Value::Float(i as f64)),
        (Kind::Real { .. }, v @ toml::Value::Float(_)) => Ok(v),
        (Kind::Int { .. }, v @ toml::Value::Integer(0..)) => Ok(v),
        (Kind::Flag { .. }, v @ toml::Value::Boolean(_)) => Ok(v),
        (Kind::Choice { names, .. }, toml::Value::String(s)) if names.contains(&s.as_str()) => {
            Ok(toml::Value::String(s))
        }
        (_, v) => Err(v),
    }
}

/// The TOML form of a parameter value.
fn toml_value(v: Value<'_>) -> toml::Value {
    match v {
        Value::Real(x) => toml::Value::Float(x),
        Value::Int(i) => toml::Value::Integer(i64::try_from(i).unwrap_or(i64::MAX)),
        Value::Flag(b) => toml::Value::Boolean(b),
        Value::Choice(name) => toml::Value::String(name.to_string()),
    }
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// "; did you mean `x`?" for parameter keys close to `key` (edit distance, or the same last
/// part).
fn suggest(key: &str) -> String {
    let last = key.rsplit('.').next().unwrap_or(key);
    let mut close: Vec<(usize, &str)> = PARAMS
        .iter()
        .map(|row| row.key)
        .map(|k| {
            let same_last = k.rsplit('.').next() == Some(last);
            let d = if same_last || k.starts_with(key) {
                0
            } else {
                edit_distance(key, k)
            };
            (d, k)
        })
        .filter(|(d, _)| *d <= 3)
        .collect();
    close.sort();
    if close.is_empty() {
        String::new()
    } else {
        format!(
            "; did you mean {}?",
            close
                .iter()
                .take(3)
                .map(|(_, s)| format!("`{s}`"))
                .collect::<Vec<_>>()
                .join(" or ")
        )
    }
}

fn unknown_key(key: &str, origin: &str) -> ConfigError {
    ConfigError::UnknownKey {
        origin: origin.into(),
        key: key.into(),
        hint: suggest(key),
    }
}

/// Sets one dotted key in a full parameter table, checking that the key exists and the type
/// fits (the range is checked by [`finish`]). Integers are accepted for real-valued keys.
pub fn set_key(
    t: &mut toml::Table,
    key: &str,
    value: toml::Value,
    origin: &str,
) -> Result<(), ConfigError> {
    let row = param(key).ok_or_else(|| unknown_key(key, origin))?;
    let value = coerce(row, value).map_err(|got| ConfigError::WrongType {
        origin: origin.into(),
        key: key.into(),
        expected: expected_for(row),
        got: got.to_string(),
    })?;
    let slot = lookup_mut(t, key).ok_or_else(|| unknown_key(key, origin))?;
    *slot = value;
    Ok(())
}

/// Parses the VALUE of `--set KEY=VALUE`: a TOML value, or a bare word taken as a string.
pub fn parse_value(text: &str) -> toml::Value {
    let trimmed = text.trim();
    match toml::from_str::<toml::Table>(&format!("v = {trimmed}")) {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or(toml::Value::String(trimmed.to_string())),
        Err(_) => toml::Value::String(trimmed.to_string()),
    }
}

/// Applies every leaf of `overrides` (a possibly partial parameter tree) onto `base`. A key
/// may be given once, however spelled (`"a.b" = 1` and `[a] b = 2` name the same key); an
/// empty table must be a section of the tree.
pub fn apply_table(
    base: &mut toml::Table,
    overrides: &toml::Table,
    origin: &str,
) -> Result<(), ConfigError> {
    let mut seen = std::collections::BTreeSet::new();
    for (key, v) in leaves(overrides) {
        if v.is_table() {
            let section = format!("{key}.");
            if PARAMS.iter().any(|row| row.key.starts_with(&section)) {
                continue;
            }
            return Err(unknown_key(&key, origin));
        }
        if !seen.insert(key.clone()) {
            return Err(ConfigError::DuplicateKey {
                origin: origin.into(),
                key,
            });
        }
        set_key(base, &key, v.clone(), origin)?;
    }
    Ok(())
}

/// Converts a complete table into validated parameters.
pub fn finish(t: toml::Table, origin: &str) -> Result<Params, ConfigError> {
    let p: Params = toml::Value::Table(t)
        .try_into()
        .map_err(|e: toml::de::Error| {
            // Types and choices were checked by set_key: only a table not built from a
            // preset can fail here.
            ConfigError::Syntax {
                origin: origin.into(),
                msg: e.message().to_string(),
            }
        })?;
    p.validate().map_err(|err| ConfigError::Invalid {
        origin: origin.into(),
        err,
    })?;
    Ok(p)
}

/// Reads a parameter file: a TOML tree of parameter keys (full, as printed by `tether config`,
/// or partial), optionally with a top-level `preset = "NAME"` to start from (default
/// `paper-thrust`). Returns the merged table (not yet validated).
pub fn read_param_file(path: &Path) -> Result<toml::Table, ConfigError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|err| ConfigError::Read {
        file: file.clone(),
        err,
    })?;
    parse_param_text(&text, &file)
}

/// As [`read_param_file`] from text; `origin` names the source in errors.
pub fn parse_param_text(text: &str, origin: &str) -> Result<toml::Table, ConfigError> {
    let mut t: toml::Table = toml::from_str(text).map_err(|e| ConfigError::Syntax {
        origin: origin.into(),
        msg: e.to_string().trim().to_string(),
    })?;
    let preset = match t.remove("preset") {
        None => "paper-thrust".to_string(),
        Some(toml::Value::String(s)) => s,
        Some(v) => {
            return Err(ConfigError::WrongType {
                origin: origin.into(),
                key: "preset".into(),
                expected: format!("a preset name ({})", preset_names()),
                got: v.to_string(),
            })
        }
    };
    let mut base = preset_table(&preset, origin)?;
    apply_table(&mut base, &t, origin)?;
    Ok(base)
}

/// Applies `KEY=VALUE` overrides.
pub fn apply_sets(base: &mut toml::Table, sets: &[String]) -> Result<(), ConfigError> {
    for arg in sets {
        let (k, v) = arg
            .split_once('=')
            .ok_or_else(|| ConfigError::BadSet { arg: arg.clone() })?;
        set_key(base, k.trim(), parse_value(v), "--set")?;
    }
    Ok(())
}

/// Preset or file, then overrides, then validation.
pub fn resolve(
    preset: Option<&str>,
    file: Option<&Path>,
    sets: &[String],
) -> Result<Params, ConfigError> {
    let (mut t, origin) = match (preset, file) {
        (_, Some(f)) => (read_param_file(f)?, f.display().to_string()),
        (Some(name), None) => (preset_table(name, "--preset")?, "--preset".to_string()),
        (None, None) => (
            preset_table("paper-thrust", "default")?,
            "default".to_string(),
        ),
    };
    apply_sets(&mut t, sets)?;
    let origin = if sets.is_empty() {
        origin
    } else {
        format!("{origin} with --set")
    };
    finish(t, &origin)
}

/// The parameters as commented TOML: every key of the table with its unit, meaning, valid
/// values and source.
pub fn to_commented_toml(p: &Params, header: &str) -> String {
    let mut s = String::new();
    for line in header.lines() {
        s.push_str(&format!("# {line}\n"));
    }
    s.push_str(
        "# Every key: `# [unit] meaning; valid: values (source: ...)`, then its value. Pass back with --config FILE.\n",
    );
    let mut section = "";
    for row in PARAMS {
        let (sec, name) = row.key.split_once('.').unwrap_or(("", row.key));
        if sec != section {
            s.push_str(&format!("\n[{sec}]\n"));
            section = sec;
        }
        let unit = match row.unit {
            "" => String::new(),
            u => format!("[{u}] "),
        };
        s.push_str(&format!(
            "# {unit}{}; valid: {} (source: {})\n",
            row.meaning,
            row.range_text(),
            row.source
        ));
        s.push_str(&format!("{name} = {}\n", toml_value(row.get(p))));
    }
    s
}

/// The parameter table as Markdown (docs/parameters.md): one row per key with the value of `p`,
/// then the cross-key rules. `label` says where the values come from.
pub fn to_markdown(p: &Params, label: &str) -> String {
    let cell = |text: &str| text.replace('|', "\\|");
    let mut s = String::from(
        "# Parameters\n\n\
         <!-- Generated by `tether config --markdown` from the parameter table of \
         crates/core/src/params/table.rs; a test checks it. Do not edit by hand. -->\n\n\
         Every key of a parameter file (`tether config` prints one) and of a study's \
         `[base.set]`, `[sweep]` and `[sample]`: its SI unit (`-` dimensionless), the values \
         `Params::validate` accepts, the value in ",
    );
    s.push_str(&format!(
        "{label}, what it means and where that value comes from.\n\n"
    ));
    s.push_str("| key | unit | valid values | value | meaning | source |\n");
    s.push_str("|---|---|---|---|---|---|\n");
    for row in PARAMS {
        s.push_str(&format!(
            "| `{}` | {} | {} | `{}` | {} | {} |\n",
            row.key,
            cell(row.unit),
            cell(&row.range_text()),
            toml_value(row.get(p)),
            cell(row.meaning),
            cell(row.source)
        ));
    }
    s.push_str("\nRanges that depend on other keys, checked after every key's own range:\n\n");
    for rule in RELATIONS {
        s.push_str(&format!("- `{}` in {}\n", rule.key, rule.text));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table's keys are the tree's keys: every key of `Params` has one row (and so is
    /// validated, documented and settable) and every row is a key.
    #[test]
    fn the_table_lists_every_key_of_the_tree_once() {
        let keys = leaf_keys(&to_table(&Params::default()));
        let mut rows: Vec<&str> = PARAMS.iter().map(|row| row.key).collect();
        rows.sort_unstable();
        rows.dedup();
        assert_eq!(rows.len(), PARAMS.len(), "a key has two rows");
        assert_eq!(keys, rows, "toml tables list keys sorted");
    }

    /// Each key's accessor reads what serde writes, and a value set through `--set` reaches
    /// the field the accessor reads: the table is not matched to the tree by position.
    #[test]
    fn every_key_is_settable_and_round_trips_through_tether_config() {
        let base = Params::default();
        for row in PARAMS {
            let v = match row.kind {
                // Halfway from the default to an end, whichever satisfies the relational rules.
                Kind::Real { range, get, set } => {
                    let x = [range.lo, range.hi]
                        .map(|end| 0.5 * (end + get(&base)))
                        .into_iter()
                        .find(|x| {
                            let mut p = base.clone();
                            set(&mut p, *x);
                            p.validate().is_ok()
                        })
                        .unwrap();
                    toml::Value::Float(x)
                }
                Kind::Int { min, max, get, .. } => {
                    let i = if get(&base) == max { min } else { max };
                    toml::Value::Integer(i64::try_from(i).unwrap())
                }
                Kind::Flag { get, .. } => toml::Value::Boolean(!get(&base)),
                Kind::Choice { names, get, .. } => {
                    let other = names.iter().find(|n| **n != get(&base)).unwrap();
                    toml::Value::String(other.to_string())
                }
            };
            assert_ne!(
                toml_value(row.get(&base)),
                v,
                "{}: the test value is the default",
                row.key
            );
            let mut t = to_table(&base);
            set_key(&mut t, row.key, v.clone(), "test").unwrap();
            let p = finish(t, "test").unwrap_or_else(|e| panic!("{}: {e}", row.key));
            assert_eq!(
                toml_value(row.get(&p)),
                v,
                "{} reads the field set",
                row.key
            );
            let printed = to_commented_toml(&p, "test");
            let back = finish(parse_param_text(&printed, "mem").unwrap(), "mem").unwrap();
            assert_eq!(back, p, "{} round-trips", row.key);
            let mut changed = base.clone();
            row.set(&mut changed, row.get(&p)).unwrap();
            assert_eq!(changed, p, "{}: only this key changed", row.key);
        }
    }

    /// A value just outside a key's range, given as `--set`, is refused naming that key.
    #[test]
    fn a_set_just_outside_each_range_is_refused_naming_the_key() {
        for row in PARAMS {
            let bad = match row.kind {
                Kind::Real { range, .. } if range.hi_closed => range.hi.next_up().to_string(),
                Kind::Real { range, .. } => format!("{:e}", range.hi),
                Kind::Int { max, .. } => (max + 1).to_string(),
                Kind::Flag { .. } => "1".to_string(),
                Kind::Choice { .. } => "no_such_name".to_string(),
            };
            let e = resolve(None, None, &[format!("{}={bad}", row.key)])
                .map(|_| ())
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!("`{}`", row.key)),
                "{}={bad}: {e}",
                row.key
            );
        }
    }

    /// docs/parameters.md is the output of `tether config --markdown`.
    #[test]
    fn the_parameter_doc_is_generated() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/parameters.md");
        let doc = std::fs::read_to_string(path).unwrap_or_default();
        let fresh = to_markdown(&Params::default(), "preset paper-thrust");
        assert!(
            doc == fresh,
            "docs/parameters.md is stale: regenerate with `tether config --markdown > docs/parameters.md`"
        );
    }

    #[test]
    fn commented_toml_round_trips_bit_for_bit() {
        for preset in PRESETS {
            let p = (preset.build)();
            let text = to_commented_toml(&p, "test");
            let t = parse_param_text(&text, "mem").unwrap();
            let back = finish(t, "mem").unwrap();
            assert_eq!(back, p, "preset {}", preset.name);
        }
    }

    #[test]
    fn set_errors_name_the_key() {
        let mut t = to_table(&Params::default());
        let e = apply_sets(&mut t, &["tether.modez=3".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("tether.modez") && e.contains("tether.modes"),
            "{e}"
        );
        let e = apply_sets(&mut t, &["tether.modes=abc".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("tether.modes") && e.contains("integer"), "{e}");
        let e = resolve(None, None, &["tether.modes=12".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("tether.modes") && e.contains("1 to 8"), "{e}");
        let e = resolve(None, None, &["solver.method=rk4".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("rk4"), "{e}");
    }

    #[test]
    fn partial_file_with_preset() {
        let t = parse_param_text("preset = \"paper-fast\"\n[tether]\nmodes = 2\n", "mem").unwrap();
        let p = finish(t, "mem").unwrap();
        assert_eq!(p.tether.modes, 2);
        assert_eq!(p.control.retrieval_rate_per_s, 2.0e-4);
    }
}
