//! Input distributions against their parameter's valid range, from the outside: a normal that
//! can draw outside the range is refused by `study check` and `study run` naming the key and the
//! probability outside (checked against Φ computed here independently), accepted with
//! `truncate = true` (no case then fails for its range) or with `on_invalid = "fail"` (exactly
//! the out-of-range draws become failed rows).

use assert_cmd::Command;
use std::path::{Path, PathBuf};
use tether_runner::study::dataset::{read_cases, Cell};

fn tether() -> Command {
    Command::cargo_bin("tether").expect("tether binary")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Short cases (10 km, 3000 s time limit): a few ms each; `OPTION` is replaced per test.
const SPEC: &str = r#"
[study]
name = "honest"
seed = 11
cases = 48
cases_per_part = 16

[base]
preset = "paper-thrust"
[base.set]
"initial.length_m" = 10000.0
"events.time_limit_s" = 3000.0

[sample]
"environment.density_scale" = { dist = "normal", mean = 1.0, std = 0.6OPTION }
"#;

fn write_spec(dir: &Path, option: &str) -> PathBuf {
    let p = dir.join("honest.toml");
    std::fs::write(&p, SPEC.replace("OPTION", option)).unwrap();
    p
}

/// Φ(x) for x < 0 by Marsaglia's series Φ(x) = ½ + φ(x)·Σ x^(2n+1)/(1·3·…·(2n+1)) (Marsaglia
/// 2004, J. Stat. Softw. 11(4)); converges to double precision for |x| < 5.
fn phi(x: f64) -> f64 {
    let (mut term, mut sum, mut n) = (x, x, 1.0);
    while term.abs() > 1e-18 * sum.abs() {
        n += 2.0;
        term *= x * x / n;
        sum += term;
    }
    0.5 + sum * (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// The number just before `marker` in `text`.
fn number_before(text: &str, marker: &str) -> f64 {
    let at = text
        .find(marker)
        .unwrap_or_else(|| panic!("{marker:?} in {text}"));
    let head = text[..at].trim_end();
    let start = head
        .rfind(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
        .map_or(0, |i| i + 1);
    head[start..].parse().unwrap()
}

fn density_rows(out: &Path) -> Vec<(f64, bool, Option<String>)> {
    let (names, rows) = read_cases(out).unwrap();
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    let (d, o, e) = (
        col("environment__density_scale"),
        col("outcome"),
        col("error"),
    );
    rows.iter()
        .map(|r| {
            let Cell::F(bits) = r[d] else {
                panic!("density_scale is a float column")
            };
            let x = f64::from_bits(bits);
            let err = match &r[e] {
                Cell::S(t) => Some(t.clone()),
                _ => None,
            };
            (x, r[o] == Cell::S("failed".into()), err)
        })
        .collect()
}

#[test]
fn a_normal_that_can_leave_its_range_is_refused_naming_key_and_fraction() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(t.path(), "");
    // density_scale >= 0: P(normal(1, 0.6) < 0) = Φ(−1/0.6) = 0.04779.
    let expected = phi(-1.0 / 0.6);
    assert!((expected - 0.04779).abs() < 1e-5, "{expected}");
    let out = t.path().join("out");
    for cmd in [
        vec!["study", "check", s(&spec), "--pilot", "0"],
        vec!["study", "run", s(&spec), "--out", s(&out), "--quiet"],
    ] {
        let o = tether().args(&cmd).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("sample.environment.density_scale"), "{err}");
        assert!(
            err.contains("truncate = true") && err.contains("on_invalid"),
            "{err}"
        );
        let percent = number_before(&err, "% below 0");
        assert!(
            (percent - 100.0 * expected).abs() < 6e-4,
            "{percent} vs {expected}"
        );
    }
    assert!(!out.exists(), "nothing written");
}

#[test]
fn truncate_true_samples_inside_the_range_and_no_case_fails_for_it() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(t.path(), ", truncate = true");
    let o = tether()
        .args(["study", "check", s(&spec), "--pilot", "0"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let words = String::from_utf8_lossy(&o.stdout);
    assert!(
        words.contains("truncated to the parameter's valid range [0, inf]"),
        "{words}"
    );
    let out = t.path().join("out");
    let r = tether()
        .args(["study", "run", s(&spec), "--out", s(&out), "--quiet"])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let canonical = std::fs::read_to_string(out.join("study.toml")).unwrap();
    assert!(canonical.contains("truncate = true"), "{canonical}");
    let rows = density_rows(&out);
    assert_eq!(rows.len(), 48);
    for (x, _, err) in &rows {
        assert!(*x >= 0.0, "{x}");
        assert!(
            !err.as_deref().unwrap_or("").contains("density_scale"),
            "{err:?}"
        );
    }
    // 48 draws of the untruncated normal would hold about 2.3 below 0; the truncated ones still
    // reach the lower tail: some draw lies below the 20 % quantile 1 − 0.6·0.8416 = 0.495.
    assert!(rows.iter().any(|(x, _, _)| *x < 0.495));
}

#[test]
fn on_invalid_fail_keeps_out_of_range_draws_as_failed_rows() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(t.path(), ", on_invalid = \"fail\"");
    let o = tether()
        .args(["study", "check", s(&spec), "--pilot", "0"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let words = String::from_utf8_lossy(&o.stdout);
    assert!(words.contains("run as failed cases"), "{words}");
    let out = t.path().join("out");
    let r = tether()
        .args(["study", "run", s(&spec), "--out", s(&out), "--quiet"])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let rows = density_rows(&out);
    assert!(
        rows.iter().any(|(x, _, _)| *x < 0.0),
        "seed 11 draws some below 0"
    );
    for (x, failed, err) in &rows {
        let named = err.as_deref().unwrap_or("").contains("density_scale");
        assert_eq!(*x < 0.0, *failed && named, "density {x}: {err:?}");
    }
}
