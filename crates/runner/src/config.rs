//! Parameter files and overrides: resolves a preset, an optional TOML parameter file and
//! `KEY=VALUE` overrides into validated [`Params`], and prints the resolved tree as commented
//! TOML. Every error names its origin (file or `--set`), the dotted key and what was expected.

use std::path::Path;
use tether_core::params::{param_doc, Params, Preset, PRESETS};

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

/// All dotted leaf keys of a table, in order.
pub fn leaf_keys(t: &toml::Table) -> Vec<String> {
    let mut out = Vec::new();
    fn walk(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(sub) => walk(&key, sub, out),
                _ => out.push(key),
            }
        }
    }
    walk("", t, &mut out);
    out
}

fn lookup<'a>(t: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let first = parts.next()?;
    let mut v = t.get(first)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    Some(v)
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

fn type_name(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::Float(_) => "a number",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Boolean(_) => "true or false",
        toml::Value::String(_) => "a string",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
        toml::Value::Datetime(_) => "a date",
    }
}

fn expected_for(key: &str, current: &toml::Value) -> String {
    let doc = param_doc(key);
    let base = type_name(current);
    match doc {
        Some(d) if !d.unit.is_empty() && d.unit != "-" => {
            format!("{base} in {} ({})", d.unit, d.meaning)
        }
        Some(d) => format!("{base} ({})", d.meaning),
        None => base.to_string(),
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

/// "; did you mean `x`?" for known keys close to `key` (edit distance, or the same last part).
fn suggest(key: &str, known: &[String]) -> String {
    let last = key.rsplit('.').next().unwrap_or(key);
    let mut close: Vec<(usize, &String)> = known
        .iter()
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

/// Every dotted parameter key (computed once: `set_key` runs for every input of every case).
fn known_keys() -> &'static [String] {
    static KEYS: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
    KEYS.get_or_init(|| leaf_keys(&to_table(&Params::default())))
}

/// Sets one dotted key in a parameter table, checking that the key exists and the type fits.
/// Integers are accepted for real-valued keys.
pub fn set_key(
    t: &mut toml::Table,
    key: &str,
    value: toml::Value,
    origin: &str,
) -> Result<(), ConfigError> {
    let known = known_keys();
    if !known.iter().any(|k| k == key) {
        return Err(ConfigError::UnknownKey {
            origin: origin.into(),
            key: key.into(),
            hint: suggest(key, known),
        });
    }
    let slot = lookup_mut(t, key).ok_or_else(|| ConfigError::UnknownKey {
        origin: origin.into(),
        key: key.into(),
        hint: String::new(),
    })?;
    let coerced = match (&*slot, value) {
        (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
        (toml::Value::Float(_), v @ toml::Value::Float(_)) => v,
        (toml::Value::Integer(_), v @ toml::Value::Integer(_)) => v,
        (toml::Value::Boolean(_), v @ toml::Value::Boolean(_)) => v,
        (toml::Value::String(_), v @ toml::Value::String(_)) => v,
        (cur, v) => {
            return Err(ConfigError::WrongType {
                origin: origin.into(),
                key: key.into(),
                expected: expected_for(key, cur),
                got: v.to_string(),
            })
        }
    };
    let is_choice = coerced.is_str();
    let previous = std::mem::replace(slot, coerced);
    if is_choice {
        // Choices (enums) are checked by deserializing the tree: the message lists the variants.
        if let Err(e) = toml::Value::Table(t.clone()).try_into::<Params>() {
            let got = lookup(t, key).map(|v| v.to_string()).unwrap_or_default();
            if let Some(slot) = lookup_mut(t, key) {
                *slot = previous;
            }
            return Err(ConfigError::WrongType {
                origin: origin.into(),
                key: key.into(),
                expected: e.message().to_string(),
                got,
            });
        }
    }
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
/// may be given once, however spelled (`"a.b" = 1` and `[a] b = 2` name the same key).
pub fn apply_table(
    base: &mut toml::Table,
    overrides: &toml::Table,
    origin: &str,
) -> Result<(), ConfigError> {
    fn walk(
        prefix: &str,
        t: &toml::Table,
        base: &mut toml::Table,
        origin: &str,
        seen: &mut std::collections::BTreeSet<String>,
    ) -> Result<(), ConfigError> {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(sub) => {
                    if lookup(base, &key).map(|v| v.is_table()) != Some(true) {
                        let known = leaf_keys(&to_table(&Params::default()));
                        return Err(ConfigError::UnknownKey {
                            origin: origin.into(),
                            hint: suggest(&key, &known),
                            key,
                        });
                    }
                    walk(&key, sub, base, origin, seen)?
                }
                _ => {
                    if !seen.insert(key.clone()) {
                        return Err(ConfigError::DuplicateKey {
                            origin: origin.into(),
                            key,
                        });
                    }
                    set_key(base, &key, v.clone(), origin)?
                }
            }
        }
        Ok(())
    }
    walk("", overrides, base, origin, &mut Default::default())
}

/// Converts a complete table into validated parameters.
pub fn finish(t: toml::Table, origin: &str) -> Result<Params, ConfigError> {
    let p: Params = toml::Value::Table(t)
        .try_into()
        .map_err(|e: toml::de::Error| {
            // Only enum variants can fail here (types were checked by set_key).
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

/// The parameters as commented TOML: every key with its unit, meaning and source.
pub fn to_commented_toml(p: &Params, header: &str) -> String {
    let t = to_table(p);
    let mut s = String::new();
    for line in header.lines() {
        s.push_str(&format!("# {line}\n"));
    }
    s.push_str(
        "# Every key: value, then `# [unit] meaning (source)`. Pass back with --config FILE.\n",
    );
    for (section, v) in &t {
        if let toml::Value::Table(sub) = v {
            s.push_str(&format!("\n[{section}]\n"));
            for (k, val) in sub {
                let key = format!("{section}.{k}");
                if let Some(d) = param_doc(&key) {
                    let unit = if d.unit.is_empty() {
                        String::new()
                    } else {
                        format!("[{}] ", d.unit)
                    };
                    s.push_str(&format!("# {unit}{} (source: {})\n", d.meaning, d.source));
                }
                s.push_str(&format!("{k} = {val}\n"));
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_documented_and_every_doc_a_key() {
        let keys = leaf_keys(&to_table(&Params::default()));
        for k in &keys {
            assert!(param_doc(k).is_some(), "undocumented key {k}");
        }
        for d in tether_core::params::PARAM_DOCS {
            assert!(
                keys.iter().any(|k| k == d.key),
                "doc for missing key {}",
                d.key
            );
        }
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
