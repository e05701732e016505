//! The mutators. TOML inputs (specs, parameter files) are mutated as trees, the way a user gets
//! them wrong: a value replaced by an extreme or a value of another type, a key dropped, an
//! unknown or misplaced key added, a nested key re-spelled as a quoted dotted key (so the same key
//! appears twice), strings with control characters and path separators, numbers scaled by powers
//! of ten; then, sometimes, the text itself is cut or has bytes flipped. Parquet inputs are
//! mutated as bytes: bit flips, overwritten ranges, cuts and splices.

use crate::rng::SplitMix64;
use crate::Target;
use toml::{Table, Value};

/// One mutated input from a seed.
pub fn mutate(target: Target, seed: &[u8], rng: &mut SplitMix64) -> Vec<u8> {
    match target {
        Target::Parquet => mutate_bytes(seed, rng),
        Target::Spec | Target::Params => mutate_toml(target, seed, rng),
    }
}

fn mutate_toml(target: Target, seed: &[u8], rng: &mut SplitMix64) -> Vec<u8> {
    let text = String::from_utf8_lossy(seed);
    let Ok(mut table) = toml::from_str::<Table>(&text) else {
        return mutate_bytes(seed, rng);
    };
    for _ in 0..1 + rng.below(3) {
        mutate_tree(target, &mut table, rng);
    }
    let mut out = toml::to_string(&table).unwrap_or_else(|_| text.into_owned());
    if rng.one_in(4) {
        respell_dotted(&mut out, rng);
    }
    let bytes = out.into_bytes();
    if rng.one_in(6) {
        mutate_bytes(&bytes, rng)
    } else {
        bytes
    }
}

/// Applies one tree mutation at a random place.
fn mutate_tree(target: Target, t: &mut Table, rng: &mut SplitMix64) {
    let paths = leaf_paths(t);
    match rng.below(6) {
        0 | 1 if !paths.is_empty() => {
            let p = rng.pick(&paths).clone();
            if let Some(v) = get_mut(t, &p) {
                *v = interesting_value(v, rng);
            }
        }
        2 if !paths.is_empty() => {
            let p = rng.pick(&paths).clone();
            remove(t, &p);
        }
        3 if !paths.is_empty() => {
            let p = rng.pick(&paths).clone();
            if let Some(v) = get_mut(t, &p) {
                scale_numbers(v, rng);
            }
        }
        _ => {
            let key = rng.pick(&dictionary(target)).to_string();
            let v = interesting_value(&Value::Float(1.0), rng);
            insert(t, &key, v);
        }
    }
}

/// Keys a user might write: spec tables and parameter keys in the places specs take them.
fn dictionary(target: Target) -> Vec<String> {
    let params = tether_runner::config::leaf_keys(&tether_runner::config::to_table(
        &tether_core::Params::default(),
    ));
    let mut out: Vec<String> = Vec::new();
    match target {
        Target::Params => {
            out.extend(params.iter().cloned());
            out.push("preset".into());
            out.push("tether.no_such_key".into());
        }
        _ => {
            for k in [
                "study.name",
                "study.description",
                "study.seed",
                "study.design",
                "study.cases",
                "study.replicates",
                "study.cases_per_part",
                "study.wall_limit_s",
                "base.preset",
                "base.config",
                "trajectories.sample_interval_s",
                "trajectories.first",
                "trajectories.ids",
                "trajectories.failed",
                "trajectories.slack",
                "study.no_such_key",
            ] {
                out.push(k.into());
            }
            for p in params.iter().step_by(3) {
                out.push(format!("base.set.{p}"));
                out.push(format!("sweep.{p}"));
                out.push(format!("sample.{p}"));
            }
        }
    }
    out
}

/// A value a user (or an attacker) might put where `old` was.
fn interesting_value(old: &Value, rng: &mut SplitMix64) -> Value {
    const FLOATS: &[f64] = &[
        0.0,
        -0.0,
        -1.0,
        1e-300,
        1e300,
        -1e300,
        f64::INFINITY,
        f64::NAN,
        0.5,
        1e9,
        3.0e5,
        1e-6,
    ];
    const INTS: &[i64] = &[
        0,
        1,
        -1,
        2,
        7,
        1 << 31,
        1 << 53,
        i64::MAX,
        i64::MIN,
        1_000_000_000_000,
    ];
    const STRINGS: &[&str] = &[
        "",
        "..",
        ".",
        "../x",
        "a/b",
        "line1\rline2",
        "a\u{0}b",
        "tab\there",
        "é ü 中",
        "normal",
        "uniform",
        "lognormal",
        "sobol",
        "latin_hypercube",
        "monte_carlo",
        "paper-fast",
        "no-such-preset",
        "\u{1b}[31mred",
    ];
    match rng.below(10) {
        0..=2 => Value::Float(*rng.pick(FLOATS)),
        3..=4 => Value::Integer(*rng.pick(INTS)),
        5..=6 => Value::String(rng.pick(STRINGS).to_string()),
        7 => Value::Boolean(rng.one_in(2)),
        8 => Value::Array(match rng.below(3) {
            0 => vec![],
            1 => vec![old.clone(), old.clone()],
            _ => vec![Value::Float(0.1), Value::String("x".into())],
        }),
        _ => Value::Table(distribution(rng)),
    }
}

/// A distribution or axis table, valid or nearly so.
fn distribution(rng: &mut SplitMix64) -> Table {
    let mut t = Table::new();
    let f = |x: f64| Value::Float(x);
    match rng.below(6) {
        0 => {
            t.insert("dist".into(), "normal".into());
            t.insert("mean".into(), f(1.0));
            t.insert("std".into(), f(*rng.pick(&[0.0, 0.6, 1e300, -1.0])));
        }
        1 => {
            t.insert("dist".into(), "uniform".into());
            t.insert("lo".into(), f(*rng.pick(&[-0.3, 1.0, f64::NAN])));
            t.insert("hi".into(), f(*rng.pick(&[0.3, -1.0, 1e300])));
        }
        2 => {
            t.insert("dist".into(), "lognormal".into());
            t.insert("mu".into(), f(0.0));
            t.insert("sigma".into(), f(*rng.pick(&[0.1, 50.0])));
        }
        3 => {
            t.insert("from".into(), f(0.25));
            t.insert("to".into(), f(0.45));
            t.insert(
                "steps".into(),
                Value::Integer(*rng.pick(&[0, 1, 5, 100_000, 1 << 40])),
            );
        }
        4 => {
            t.insert("dist".into(), "choice".into());
            t.insert("values".into(), Value::Array(vec![f(1.0), f(2.0)]));
            t.insert("weights".into(), Value::Array(vec![f(-1.0), f(0.0)]));
        }
        _ => {
            t.insert("values".into(), Value::Array(vec![]));
        }
    }
    t
}

fn scale_numbers(v: &mut Value, rng: &mut SplitMix64) {
    let k = *rng.pick(&[-300i32, -12, -3, 3, 6, 12, 300]);
    match v {
        Value::Float(x) => *x *= 10f64.powi(k),
        Value::Integer(i) => *i = i.saturating_mul(10i64.saturating_pow(k.unsigned_abs().min(18))),
        Value::Array(a) => a.iter_mut().for_each(|x| scale_numbers(x, rng)),
        Value::Table(t) => t.iter_mut().for_each(|(_, x)| scale_numbers(x, rng)),
        _ => {}
    }
}

/// Moves one `[a.b] c = …` line under a quoted dotted key of its parent table, so that a key
/// can appear twice in two spellings (`[sweep.thrusters] zeta` and `"thrusters.zeta"`).
fn respell_dotted(text: &mut String, rng: &mut SplitMix64) {
    let lines: Vec<&str> = text.lines().collect();
    let headers: Vec<usize> = (0..lines.len())
        .filter(|&i| {
            let l = lines[i].trim();
            l.starts_with('[') && l.matches('.').count() >= 1 && !l.starts_with("[[")
        })
        .collect();
    if headers.is_empty() {
        return;
    }
    let h = *rng.pick(&headers);
    let header = lines[h].trim().trim_matches(|c| c == '[' || c == ']');
    let Some((parent, child)) = header.split_once('.') else {
        return;
    };
    let Some(line) = lines.get(h + 1).filter(|l| l.contains('=')) else {
        return;
    };
    let (k, v) = line.split_once('=').unwrap_or((line, ""));
    let extra = format!("\n[{parent}]\n\"{child}.{}\" ={v}\n", k.trim());
    text.push_str(&extra);
}

/// Byte mutations: flips, overwrites, cuts, splices.
pub fn mutate_bytes(seed: &[u8], rng: &mut SplitMix64) -> Vec<u8> {
    let mut b = seed.to_vec();
    if b.is_empty() {
        return vec![rng.next_u64() as u8];
    }
    for _ in 0..1 + rng.below(4) {
        let len = b.len() as u64;
        let at = rng.below(len) as usize;
        match rng.below(6) {
            0 | 1 => b[at] ^= 1 << rng.below(8),
            2 => {
                let n = (1 + rng.below(8)) as usize;
                for x in b.iter_mut().skip(at).take(n) {
                    *x = *rng.pick(&[0x00, 0xff, 0x7f, 0x80, b'\n', b'"']);
                }
            }
            3 => b.truncate(at.max(1)),
            4 => {
                let from = rng.below(len) as usize;
                let n = (1 + rng.below(64)) as usize;
                let chunk: Vec<u8> = b.iter().skip(from).take(n).copied().collect();
                b.splice(at..at, chunk);
            }
            _ => {
                let n = (1 + rng.below(16)) as usize;
                let end = (at + n).min(b.len());
                b.drain(at..end);
            }
        }
        if b.is_empty() {
            b.push(0);
        }
    }
    b
}

fn leaf_paths(t: &Table) -> Vec<Vec<String>> {
    fn walk(prefix: &[String], t: &Table, out: &mut Vec<Vec<String>>) {
        for (k, v) in t {
            let mut p = prefix.to_vec();
            p.push(k.clone());
            if let Value::Table(sub) = v {
                if !sub.is_empty() {
                    walk(&p, sub, out);
                    continue;
                }
            }
            out.push(p);
        }
    }
    let mut out = Vec::new();
    walk(&[], t, &mut out);
    out
}

fn get_mut<'a>(t: &'a mut Table, path: &[String]) -> Option<&'a mut Value> {
    let (last, head) = path.split_last()?;
    let mut cur = t;
    for k in head {
        cur = cur.get_mut(k)?.as_table_mut()?;
    }
    cur.get_mut(last)
}

fn remove(t: &mut Table, path: &[String]) {
    let Some((last, head)) = path.split_last() else {
        return;
    };
    let mut cur = t;
    for k in head {
        match cur.get_mut(k).and_then(Value::as_table_mut) {
            Some(next) => cur = next,
            None => return,
        }
    }
    cur.remove(last);
}

fn insert(t: &mut Table, dotted: &str, v: Value) {
    let parts: Vec<&str> = dotted.split('.').collect();
    let Some((last, head)) = parts.split_last() else {
        return;
    };
    let mut cur = t;
    for k in head {
        let entry = cur
            .entry(k.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        if !entry.is_table() {
            *entry = Value::Table(Table::new());
        }
        cur = entry.as_table_mut().expect("just made a table");
    }
    cur.insert(last.to_string(), v);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutations_are_deterministic_and_change_the_input() {
        let seed = b"[study]\nseed = 1\ncases = 4\n[sample.initial]\nalpha_rad = { dist = \"uniform\", lo = -0.1, hi = 0.1 }\n";
        let mut a = SplitMix64::new(7);
        let mut b = SplitMix64::new(7);
        let mut changed = 0;
        for _ in 0..200 {
            let x = mutate(Target::Spec, seed, &mut a);
            assert_eq!(x, mutate(Target::Spec, seed, &mut b));
            changed += usize::from(x != seed);
        }
        assert!(
            changed > 150,
            "only {changed} of 200 mutations changed the input"
        );
    }

    #[test]
    fn respelling_duplicates_a_nested_key() {
        let mut text = "[sweep.thrusters]\nzeta = [5.0, 10.0]\n".to_string();
        respell_dotted(&mut text, &mut SplitMix64::new(1));
        assert!(text.contains("\"thrusters.zeta\" = [5.0, 10.0]"), "{text}");
    }
}
